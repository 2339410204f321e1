# The simulator of the aerial-ground network. Restarted in place if it
# crashes (the learner re-sends what the new one needs); done when the
# learner ends the run.
apiVersion: v1
kind: Pod
metadata:
  name: envsim
  labels: {app.kubernetes.io/name: envsim, app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: OnFailure
  containers:
    - name: envsim
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["envsim"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
        - name: TAG_ARGS
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: envsim_args}}
      resources:
        requests: {cpu: "1", memory: 512Mi}
        limits: {memory: 2Gi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "envsim"]}
        periodSeconds: 10
        failureThreshold: 3
