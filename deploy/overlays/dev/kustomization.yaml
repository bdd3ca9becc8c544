# dev: one replica, small requests, CORS open to a local playground or app.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: kcurve-dev
resources:
  - ../../base
patches:
  - path: settings.yaml
  - target:
      kind: Deployment
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/replicas
        value: 1
      - op: replace
        path: /spec/template/spec/containers/0/resources/requests/cpu
        value: 250m
  - target:
      kind: HorizontalPodAutoscaler
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/minReplicas
        value: 1
      - op: replace
        path: /spec/maxReplicas
        value: 2
  - target:
      kind: PodDisruptionBudget
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/minAvailable
        value: 0
