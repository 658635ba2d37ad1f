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
  server.flags: |
    --listen=0.0.0.0:50051
    --worker_threads=2
    --max_frames_per_request=1000000
    --max_message_bytes=4194304
    --max_concurrent_rpcs=64
    --grace_seconds=20
    --retained_heap_mb=128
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
          args: ["--flagfile=/etc/posefair/server.flags"]
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          # One solve uses one core; 1e4-frame calls take ~8 ms, 1 kHz live streams 10-70 us
          # per frame (README "Performance" and "Live smoothing").
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          readinessProbe:
            grpc: {port: 50051}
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
              mountPath: /etc/posefair
              readOnly: true
      volumes:
        - name: flags
          configMap:
            name: posefair-flags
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
