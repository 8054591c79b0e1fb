# dev: one replica, plaintext, no tokens, no proxy. Clients connect to
# mocap-refine.mocap-refine-dev.svc:50051 (or kubectl port-forward deploy/mocap-refine 50051).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: mocap-refine-dev
resources:
  - namespace.yaml
  - ../../base
labels:
  - pairs:
      app.kubernetes.io/instance: mocap-refine-dev
replicas:
  - name: mocap-refine
    count: 1
patches:
  - target:
      kind: Deployment
      name: mocap-refine
    patch: |-
      - op: replace
        path: /spec/template/spec/containers/0/resources
        value:
          requests: {cpu: 500m, memory: 128Mi}
          limits: {cpu: "1", memory: 512Mi}
  - target:
      kind: ConfigMap
      name: mocap-refine-flags
    patch: |-
      - op: replace
        path: /data/server.flags
        value: |
          --listen=0.0.0.0:50051
          --health_listen=0.0.0.0:50052
          --metrics_address=0.0.0.0:9464
          --workers=1
          --max_sessions=16
          --drain_timeout_s=45
