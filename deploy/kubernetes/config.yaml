# What a run is: the one place to change it (kubectl apply -k reads it; under
# `podman kube play` pass a ConfigMap of your own with --configmap).
#   discovery_server  where every process finds the Fast DDS Discovery Server:
#                     the Service's DNS name on a cluster
#   learner_args      appended to the learner's command (run folder, length, settings)
#   envsim_args       appended to envsim's
apiVersion: v1
kind: ConfigMap
metadata:
  name: tag-mappo
  labels: {app.kubernetes.io/part-of: tag-mappo}
data:
  discovery_server: "discovery:11811"
  learner_args: "--run-dir /runs/k8s --episodes 5000 --envs 8"
  envsim_args: "--envs 8"
