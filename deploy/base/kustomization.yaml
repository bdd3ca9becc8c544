# kcurve base: Deployment, Service, HorizontalPodAutoscaler, PodDisruptionBudget, settings,
# and the batch Indexed Job (suspended) with its volume claim.
# Render: kubectl kustomize deploy/overlays/<dev|prod>. Validated in CI by scripts/validate-deploy.sh.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: kcurve
    includeSelectors: true
resources:
  - configmap.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
  - batch-pvc.yaml
  - batch-job.yaml
