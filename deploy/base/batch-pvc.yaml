# Inputs (in/) and outputs (out/) of the batch Job; ReadWriteMany so every index mounts it.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: kcurve-batch-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 10Gi
