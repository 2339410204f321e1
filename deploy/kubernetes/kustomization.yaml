# kubectl apply -k deploy/kubernetes      (kubectl delete -k to remove it all)
# The image: push the project's image to your registry and name it here.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: tag-mappo
resources:
  - namespace.yaml
  - config.yaml
  - discovery.yaml
  - learner.yaml
  - envsim.yaml
  - actors.yaml
images:
  - name: localhost/tag-mappo
    newName: localhost/tag-mappo   # e.g. registry.example.org/tag-mappo
    newTag: latest
