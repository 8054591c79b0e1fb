# Scales on mocap_active_sessions per pod (served by the Prometheus adapter under
# custom.metrics.k8s.io, see prometheus-adapter-rules.yaml) and on CPU as a fallback:
# the HPA takes the larger of the two proposals, and still acts on CPU when the
# custom metric is unavailable. Scale-down evicts live sessions (they resume on
# another pod), so it is slow and one pod at a time.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mocap-refine
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: mocap-refine
  minReplicas: 3
  maxReplicas: 30
  metrics:
    - type: Pods
      pods:
        metric:
          name: mocap_active_sessions
        target:
          type: AverageValue
          averageValue: "32"
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Pods
          value: 4
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 600
      selectPolicy: Min
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
