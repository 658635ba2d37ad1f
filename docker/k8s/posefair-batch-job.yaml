# A farm batch on Kubernetes: every capture listed in /data/inputs.txt (one path per line,
# relative to /data) on a shared volume, smoothed against the posefair Deployment of
# posefair.yaml by an Indexed Job. Pod K of N runs the image's CLI on its share, every N-th line
# from the K-th (--share K/N), as files in parallel calls spread over every replica
# (dns:///posefair-headless, round robin), and writes /data/smoothed/NAME and
# /data/reports/NAME.json, each whole or not at all.
#   kubectl apply -f docker/k8s/posefair.yaml -f docker/k8s/posefair-batch-job.yaml
# A new batch: kubectl delete job posefair-batch, update inputs.txt, apply again. Set
# `completions` and the N of --share together (tests/deploy/batch_job_test.py checks they agree).
apiVersion: batch/v1
kind: Job
metadata:
  name: posefair-batch
  labels: {app: posefair-batch}
spec:
  completionMode: Indexed
  completions: 3
  parallelism: 3
  # Each index is retried on its own, up to twice (a pod lost, the service unreachable, a file
  # that failed: exit 1); a usage error (exit 2) fails its index at once; the Job stops after
  # more than one failed index. A retry smooths the index's whole share again.
  backoffLimitPerIndex: 2
  maxFailedIndexes: 1
  podFailurePolicy:
    rules:
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
      - action: FailIndex
        onExitCodes:
          containerName: smooth
          operator: In
          values: [2]
  activeDeadlineSeconds: 86400
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app: posefair-batch}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: smooth
          image: posefair:latest
          imagePullPolicy: IfNotPresent
          workingDir: /data
          env:
            - name: SHARE_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          command: ["posefair"]
          args: ["smooth", "--input-list", "/data/inputs.txt", "--share", "$(SHARE_INDEX)/3",
                 "-o", "/data/smoothed", "--report", "/data/reports", "--jobs", "4",
                 "--server", "dns:///posefair-headless:50051",
                 "--auth-token-file", "/etc/posefair/secrets/tokens"]
          # Parsing and writing only: the solves run on the service's pods.
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {cpu: "1", memory: 2Gi}
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - name: data
              mountPath: /data
            - name: secrets
              mountPath: /etc/posefair/secrets
              readOnly: true
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: posefair-captures
        - name: secrets
          secret:
            secretName: posefair-secrets
---
# The shared volume of captures: ReadWriteMany, so every pod of the Job reads its inputs and
# writes its outputs there (NFS, CephFS, a cloud file store; set the storage class).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: posefair-captures
  labels: {app: posefair-batch}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 100Gi}
