# posefair on Kubernetes: flags in a ConfigMap (a flagfile), a Deployment with native gRPC
# probes, a headless Service for client-side balancing, a ClusterIP Service, an HPA and a PDB.
# kubectl apply -f docker/k8s/posefair.yaml   (image: build docker/Dockerfile, push, set below)
apiVersion: v1
kind: ConfigMap
metadata:
  name: posefair-flags
  labels: {app: posefair}
data:
  # One flag per line (Abseil --flagfile). Sized from the benchmarks: a 1e6-frame Smooth call
  # holds ~400 B/frame (request, response, 272 B/frame solver scratch), so 1e6 frames per
  # request stay within the 1 GiB limit below with room for concurrent small calls.
  # --max_rss_mb below that limit: a pod past it drains and exits 75 before the OOM killer
  # would end it mid-call (docs/operations.md, "Under abuse"). Behind a proxy that sends every
  # call from one address, set --max_calls_per_peer=0. Metrics on 9090 for Prometheus: only the
  # pod network reaches that port (no Service publishes it), hence --metrics_allow_remote;
  # JSON log lines for the cluster's log collector.
  server.flags: |
    --listen=0.0.0.0:50051
    --worker_threads=2
    --max_frames_per_request=1000000
    --max_message_bytes=4194304
    --max_concurrent_rpcs=64
    --max_calls_per_peer=32
    --memory_quota_mb=512
    --max_rss_mb=900
    --grace_seconds=20
    --retained_heap_mb=32
    --auth_token_file=/etc/posefair/secrets/tokens
    --metrics_listen=0.0.0.0:9090
    --metrics_allow_remote
    --log_format=json
---
# Tokens clients must send ('authorization: Bearer TOKEN'; several lines let a new one roll
# out before the old is dropped), and slots for TLS material. Replace the values:
#   kubectl create secret generic posefair-secrets --from-file=tokens=./tokens \
#     --from-file=tls.crt=./server.pem --from-file=tls.key=./server.key --dry-run=client -o yaml
# TLS is left off at the pod here because the kubelet's native gRPC probes speak plaintext:
# terminate TLS at the mesh or ingress, or add --tls_cert=/etc/posefair/secrets/tls.crt and
# --tls_key=/etc/posefair/secrets/tls.key to the flags and turn the probes into exec probes
# running `posefair health --server 127.0.0.1:50051 --tls-ca ...`.
apiVersion: v1
kind: Secret
metadata:
  name: posefair-secrets
  labels: {app: posefair}
type: Opaque
stringData:
  tokens: |
    CHANGE-ME-to-a-long-random-token
  tls.crt: ""
  tls.key: ""
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: posefair
  labels: {app: posefair}
spec:
  replicas: 2
  selector:
    matchLabels: {app: posefair}
  template:
    metadata:
      labels: {app: posefair}
      # For a Prometheus with Kubernetes pod discovery; docker/prometheus/prometheus.yml finds
      # the pods through the headless Service's DNS instead.
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # The server's --grace_seconds (20) plus time for the last responses to leave.
      terminationGracePeriodSeconds: 25
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: posefair
          image: posefair:latest
          imagePullPolicy: IfNotPresent
          args: ["--flagfile=/etc/posefair/flags/server.flags"]
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          # One solve uses one core; 1e4-frame calls take ~8 ms, 1 kHz live streams 10-70 us
          # per frame (docs/performance.md, docs/cli.md "Live smoothing").
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          readinessProbe:
            grpc: {port: 50051, service: posefair.v1.MotionSmoother}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - name: flags
              mountPath: /etc/posefair/flags
              readOnly: true
            - name: secrets
              mountPath: /etc/posefair/secrets
              readOnly: true
      volumes:
        - name: flags
          configMap:
            name: posefair-flags
        - name: secrets
          secret:
            secretName: posefair-secrets
---
# Headless: DNS answers one address per ready pod, so clients with round_robin
# (dns:///posefair-headless:50051) spread batch calls over every replica.
apiVersion: v1
kind: Service
metadata:
  name: posefair-headless
  labels: {app: posefair}
spec:
  clusterIP: None
  selector: {app: posefair}
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
# The usual virtual IP, for clients without client-side balancing (one connection, one pod).
apiVersion: v1
kind: Service
metadata:
  name: posefair
  labels: {app: posefair}
spec:
  type: ClusterIP
  selector: {app: posefair}
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: posefair
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: posefair
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: posefair
spec:
  minAvailable: 1
  selector:
    matchLabels: {app: posefair}
