# prod: TLS on the gRPC port, bearer tokens, an HPA on active sessions per pod with a CPU
# fallback, and Envoy as the L7 entry that balances each new stream over the pods.
# Clients connect to the envoy Service (port 443). Create the Secrets mocap-refine-tls and
# mocap-refine-tokens before applying (docs/deploy.md): prod does not ship placeholders.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: mocap-refine
resources:
  - namespace.yaml
  - ../../base
  - hpa.yaml
  - envoy.yaml
  - prometheus-adapter-rules.yaml
labels:
  - pairs:
      app.kubernetes.io/instance: mocap-refine-prod
configMapGenerator:
  - name: envoy-config
    files:
      - envoy.yaml=envoy-config.yaml
replicas:
  - name: mocap-refine
    count: 3
patches:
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
          --tls_cert=/etc/mocap-refine/tls/tls.crt
          --tls_key=/etc/mocap-refine/tls/tls.key
          --auth_tokens_file=/etc/mocap-refine/tokens/tokens
          --checkpoint_key_file=/etc/mocap-refine/checkpoint-key/key
          --workers=2
          --max_sessions=256
          --checkpoint_interval_frames=300
          --drain_timeout_s=45
  # TLS, tokens and the checkpoint key (shared by the replicas, so that one resumes the
  # checkpoints of another) are required in prod: a pod without them must not start.
  - target:
      kind: Deployment
      name: mocap-refine
    patch: |-
      - op: replace
        path: /spec/template/spec/volumes/1/secret
        value:
          secretName: mocap-refine-tls
          optional: false
          defaultMode: 288
          items:
            - {key: tls.crt, path: tls.crt}
            - {key: tls.key, path: tls.key}
            - {key: ca.crt, path: ca.crt}
      - op: replace
        path: /spec/template/spec/volumes/2/secret
        value:
          secretName: mocap-refine-tokens
          optional: false
          defaultMode: 288
          items:
            - {key: tokens, path: tokens}
      - op: replace
        path: /spec/template/spec/volumes/3/secret
        value:
          secretName: mocap-refine-checkpoint-key
          optional: false
          defaultMode: 288
          items:
            - {key: key, path: key}
  # The real Secrets are created out of band (docs/deploy.md); leaving the base's empty
  # placeholders in would make every `kubectl apply -k` overwrite them.
  - patch: |-
      $patch: delete
      apiVersion: v1
      kind: Secret
      metadata:
        name: mocap-refine-tls
  - patch: |-
      $patch: delete
      apiVersion: v1
      kind: Secret
      metadata:
        name: mocap-refine-tokens
  - patch: |-
      $patch: delete
      apiVersion: v1
      kind: Secret
      metadata:
        name: mocap-refine-checkpoint-key
