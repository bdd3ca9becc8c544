apiVersion: v1
kind: ConfigMap
metadata:
  name: kcurve-settings
data:
  KCURVE_MAX_QUEUE: "8"
  KCURVE_REQUEST_TIMEOUT: "15"
  KCURVE_SIMPLIFY_BUDGET: "7"
  KCURVE_CORS_ORIGINS: "https://app.example.com"
