# Headless: DNS returns every ready pod, so an L7 proxy (Envoy, prod) or a client using
# dns:/// with round_robin balances streams over pods; kube-proxy would pin all streams
# of a connection to one pod.
apiVersion: v1
kind: Service
metadata:
  name: mocap-refine
spec:
  clusterIP: None
  publishNotReadyAddresses: false
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: health
      port: 50052
      targetPort: health
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
      appProtocol: http
