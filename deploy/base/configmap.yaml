# Every KCURVE_* setting the service reads (README "Configuration and limits").
apiVersion: v1
kind: ConfigMap
metadata:
  name: kcurve-settings
data:
  KCURVE_HOST: "0.0.0.0"
  KCURVE_PORT: "8080"
  KCURVE_WORKERS: "1"            # one process per pod; scale with replicas (metrics are per process)
  KCURVE_LOG_LEVEL: "info"
  KCURVE_EXECUTOR: "process"     # solves in worker processes (a dead worker costs one request)
  KCURVE_MAX_CONCURRENCY: "2"    # solve workers; match the CPU limit
  KCURVE_MAX_QUEUE: "16"
  KCURVE_MAX_POINTS: "10000"
  KCURVE_MAX_BODY_BYTES: "8388608"
  KCURVE_MAX_IMAGE_PIXELS: "16000000"
  KCURVE_MAX_PATHS: "2000"
  KCURVE_MAX_BATCH_ITEMS: "1000"
  KCURVE_BODY_TIMEOUT: "10"      # seconds the body may take to arrive after the headers (408 beyond)
  KCURVE_REQUEST_TIMEOUT: "20"
  KCURVE_SIMPLIFY_BUDGET: "10"   # seconds of a vectorize before `simplify` stops trying points
  KCURVE_FIT_BUDGET: "15"        # seconds of a vectorize before the fit inserts no more points
  KCURVE_THINNING_BUDGET: "1.5e9"  # pixel passes past which auto's reduced copy decides an outline
  KCURVE_FIT_THREADS: "2"        # threads fitting a path's pieces at once, per solve worker; at most the CPU limit
  KCURVE_RETRY_AFTER: "1"
  KCURVE_CORS_ORIGINS: ""        # comma-separated origins allowed to call the API from a browser
  KCURVE_WARMUP: "true"          # compile and run a solve before /readyz says ready
  NUMBA_CACHE_DIR: "/app/.numba-cache"
