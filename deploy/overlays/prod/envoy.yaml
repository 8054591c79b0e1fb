# Envoy: the L7 entry for gRPC streams. Clients open one HTTP/2 connection to Envoy;
# Envoy picks a server pod for every new stream (least active requests), so each
# station's session is balanced when it connects (and again when it reconnects after
# a drain) instead of every stream of a connection being pinned to one pod.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: envoy
  labels:
    app.kubernetes.io/component: proxy
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/component: proxy
  template:
    metadata:
      labels:
        app.kubernetes.io/component: proxy
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # SIGTERM ends Envoy and resets the streams through it; their clients reconnect
      # through the load balancer and resume from their last checkpoint (docs/deploy.md).
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 101
        runAsGroup: 101
        fsGroup: 101
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: envoy
          image: docker.io/envoyproxy/envoy:v1.28.7
          imagePullPolicy: IfNotPresent
          args:
            - --config-path
            - /etc/envoy/envoy.yaml
          ports:
            - name: grpc-tls
              containerPort: 8443
            - name: ready
              containerPort: 8081
          resources:
            requests:
              cpu: 250m
              memory: 128Mi
            limits:
              cpu: "1"
              memory: 512Mi
          readinessProbe:
            httpGet:
              path: /ready
              port: ready
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /ready
              port: ready
            initialDelaySeconds: 5
            periodSeconds: 10
          lifecycle:
            preStop:
              exec:
                command: ["/bin/sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/envoy
              readOnly: true
            - name: tls
              mountPath: /etc/envoy/tls
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: envoy-config
        - name: tls
          secret:
            secretName: mocap-refine-tls
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: envoy
  labels:
    app.kubernetes.io/component: proxy
spec:
  type: LoadBalancer
  selector:
    app.kubernetes.io/component: proxy
  ports:
    - name: grpc-tls
      port: 443
      targetPort: grpc-tls
      appProtocol: grpc
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: envoy
  labels:
    app.kubernetes.io/component: proxy
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/component: proxy
