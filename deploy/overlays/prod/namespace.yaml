apiVersion: v1
kind: Namespace
metadata:
  name: mocap-refine
  labels:
    pod-security.kubernetes.io/enforce: restricted
