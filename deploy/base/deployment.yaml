apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocap-refine
spec:
  replicas: 2
  revisionHistoryLimit: 5
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  selector:
    matchLabels:
      app.kubernetes.io/name: mocap-refine
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mocap-refine
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # > preStop sleep (5 s) + --drain_timeout_s (45 s) + margin: the server exits by itself
      # before the kubelet's SIGKILL.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        fsGroup: 65532
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: mocap-refine
      containers:
        - name: server
          image: mocap-refine
          imagePullPolicy: IfNotPresent
          args:
            - --flagfile=/etc/mocap-refine/flags/server.flags
          ports:
            - name: grpc
              containerPort: 50051
            - name: health
              containerPort: 50052
            - name: metrics
              containerPort: 9464
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          # Native gRPC probes (stable since Kubernetes 1.27) on the plaintext health port;
          # both turn NOT_SERVING when the drain starts.
          readinessProbe:
            grpc:
              port: 50052
              service: mocap.refine.v1.Refiner
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50052
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            # Lets the endpoint removal reach Envoy and DNS before SIGTERM starts the drain.
            preStop:
              exec:
                command: ["/bin/sleep", "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            privileged: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: flags
              mountPath: /etc/mocap-refine/flags
              readOnly: true
            - name: tls
              mountPath: /etc/mocap-refine/tls
              readOnly: true
            - name: tokens
              mountPath: /etc/mocap-refine/tokens
              readOnly: true
            - name: checkpoint-key
              mountPath: /etc/mocap-refine/checkpoint-key
              readOnly: true
      volumes:
        - name: flags
          configMap:
            name: mocap-refine-flags
        - name: tls
          secret:
            secretName: mocap-refine-tls
            optional: true
            defaultMode: 288  # 0440: owner and fsGroup read
        - name: tokens
          secret:
            secretName: mocap-refine-tokens
            optional: true
            defaultMode: 288  # 0440: owner and fsGroup read
        - name: checkpoint-key
          secret:
            secretName: mocap-refine-checkpoint-key
            optional: true
            defaultMode: 288  # 0440: owner and fsGroup read
