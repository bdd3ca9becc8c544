apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: kcurve
spec:
  minAvailable: 1
