# Server flags, read with abseil's --flagfile (one --flag=value per line, "#" comments).
# The Deployment's terminationGracePeriodSeconds must stay above
# preStop sleep + drain_timeout_s (tests/deploy/check_manifests.py checks it).
apiVersion: v1
kind: ConfigMap
metadata:
  name: mocap-refine-flags
data:
  server.flags: |
    # Refiner, health and reflection (probes reach the pod IP: listen on every interface).
    --listen=0.0.0.0:50051
    # Plaintext grpc.health.v1 for the kubelet's grpc probes (they cannot do TLS).
    --health_listen=0.0.0.0:50052
    --metrics_address=0.0.0.0:9464
    # One worker per CPU of the container's limit (0 would count the node's cores).
    --workers=2
    --max_sessions=256
    --checkpoint_interval_frames=300
    # SIGTERM -> final checkpoints, UNAVAILABLE -> cancelled after this many seconds.
    --drain_timeout_s=45
