apiVersion: v1
kind: ConfigMap
metadata:
  name: kcurve-settings
data:
  KCURVE_CORS_ORIGINS: "http://localhost:3000,http://localhost:5173"
  KCURVE_LOG_LEVEL: "debug"
