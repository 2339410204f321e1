# One pod per UAV's actor (UAV k runs `actor k 4`), so that a pod is a UAV:
# deleting it, or losing its node, is that UAV's failure (envsim sees its
# DDS liveliness lapse about 0.5 s later). A crashed actor restarts in place
# (restartPolicy OnFailure) and its UAV serves again from the next episode.
# For another fleet size, change K_U in every pod's args and add or remove pods.
apiVersion: v1
kind: Pod
metadata:
  name: actor-0
  labels: {app.kubernetes.io/name: actor, tag-mappo/uav: "0", app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: OnFailure
  containers:
    - name: actor
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["actor", "0", "4"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
      resources:
        requests: {cpu: 100m, memory: 64Mi}
        limits: {memory: 256Mi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "actor"]}
        periodSeconds: 10
        failureThreshold: 3
---
apiVersion: v1
kind: Pod
metadata:
  name: actor-1
  labels: {app.kubernetes.io/name: actor, tag-mappo/uav: "1", app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: OnFailure
  containers:
    - name: actor
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["actor", "1", "4"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
      resources:
        requests: {cpu: 100m, memory: 64Mi}
        limits: {memory: 256Mi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "actor"]}
        periodSeconds: 10
        failureThreshold: 3
---
apiVersion: v1
kind: Pod
metadata:
  name: actor-2
  labels: {app.kubernetes.io/name: actor, tag-mappo/uav: "2", app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: OnFailure
  containers:
    - name: actor
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["actor", "2", "4"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
      resources:
        requests: {cpu: 100m, memory: 64Mi}
        limits: {memory: 256Mi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "actor"]}
        periodSeconds: 10
        failureThreshold: 3
---
apiVersion: v1
kind: Pod
metadata:
  name: actor-3
  labels: {app.kubernetes.io/name: actor, tag-mappo/uav: "3", app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: OnFailure
  containers:
    - name: actor
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["actor", "3", "4"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
      resources:
        requests: {cpu: 100m, memory: 64Mi}
        limits: {memory: 256Mi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "actor"]}
        periodSeconds: 10
        failureThreshold: 3
