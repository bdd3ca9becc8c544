# kcurve base: Deployment, Service, HorizontalPodAutoscaler, PodDisruptionBudget, settings.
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
