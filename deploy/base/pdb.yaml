# Voluntary evictions (kubectl drain, node upgrades) take one pod at a time; its sessions
# get the drain path (final checkpoint, UNAVAILABLE) and resume on another pod.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mocap-refine
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mocap-refine
