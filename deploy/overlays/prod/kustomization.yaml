# prod: three replicas at least, pinned image, tighter queue.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: kcurve
resources:
  - ../../base
images:
  - name: kcurve
    newName: registry.example.com/kcurve
    newTag: "0.1.0"
patches:
  - path: settings.yaml
  - target:
      kind: HorizontalPodAutoscaler
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/minReplicas
        value: 3
      - op: replace
        path: /spec/maxReplicas
        value: 20
  - target:
      kind: Deployment
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/replicas
        value: 3
  - target:
      kind: PodDisruptionBudget
      name: kcurve
    patch: |-
      - op: replace
        path: /spec/minAvailable
        value: 2
