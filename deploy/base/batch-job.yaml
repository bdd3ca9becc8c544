# Batch conversion as an Indexed Job: pod i converts the i-th share of the inputs
# (python -m service.batch reads JOB_COMPLETION_INDEX). Suspended in the base: fill the
# volume, set completions/parallelism and KCURVE_SHARDS to the number of shards, then
#   kubectl patch job kcurve-batch --type=merge -p '{"spec":{"suspend":false}}'
# Exit code 3 means inputs that fail deterministically (bad files): that index is failed at
# once instead of retried; other failures are retried up to backoffLimitPerIndex.
apiVersion: batch/v1
kind: Job
metadata:
  name: kcurve-batch
spec:
  suspend: true
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  maxFailedIndexes: 4
  podFailurePolicy:
    rules:
      - action: FailIndex
        onExitCodes:
          containerName: convert
          operator: In
          values: [3]
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
            status: "True"
  template:
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: convert
          image: kcurve:latest
          command: ["python", "-m", "service.batch", "/data/in", "/data/out", "--jobs", "2"]
          env:
            - name: KCURVE_SHARDS
              value: "4"
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: kcurve-batch-data
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
