# mocap-refine base: the server Deployment, its headless Service, the flags ConfigMap,
# the TLS and token Secrets (placeholders: see docs/deploy.md) and a PodDisruptionBudget.
# Render: kubectl kustomize deploy/overlays/dev (or prod); the base alone is plaintext.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: mocap-refine
      app.kubernetes.io/part-of: mocap-refine
    includeSelectors: true
resources:
  - deployment.yaml
  - service.yaml
  - configmap.yaml
  - secrets.yaml
  - pdb.yaml
images:
  - name: mocap-refine
    newName: ghcr.io/mocap-refine/mocap-refine
    newTag: 0.1.0
