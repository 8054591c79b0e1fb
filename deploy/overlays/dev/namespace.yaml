apiVersion: v1
kind: Namespace
metadata:
  name: mocap-refine-dev
  labels:
    pod-security.kubernetes.io/enforce: restricted
