# The learner (the GBS control plane) and its standby, sharing the run
# folder on one volume. Bare pods, as the run is one job: a learner that
# crashes is not restarted in place (restartPolicy Never) because its
# standby has then already taken over (about 1 s after the lease ran out)
# and two learners must never write one run folder (learner.fence: a
# learner that was only cut off while the standby took over finds the
# standby's claim there, writes nothing more and exits 4). The standby follows the
# active learner over DDS and writes nothing until it takes over; it leaves
# when the run is finished. With ReadWriteOnce storage both pods must share
# a node (the affinity below): the standby then covers a learner's crash,
# not its node's loss; with ReadWriteMany storage (NFS, CephFS) drop the
# affinity and it covers both.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: tag-mappo-runs
  labels: {app.kubernetes.io/part-of: tag-mappo}
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests: {storage: 2Gi}
---
apiVersion: v1
kind: Pod
metadata:
  name: learner
  labels: {app.kubernetes.io/name: learner, app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: Never
  containers:
    - name: learner
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      args: ["learner", "--ownership-strength", "1"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
        - name: TAG_ARGS
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: learner_args}}
      volumeMounts:
        - {name: runs, mountPath: /runs}
      resources:
        requests: {cpu: "1", memory: 1Gi}
        limits: {memory: 4Gi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "learner"]}
        periodSeconds: 10
        failureThreshold: 3
  volumes:
    - name: runs
      persistentVolumeClaim: {claimName: tag-mappo-runs}
---
apiVersion: v1
kind: Pod
metadata:
  name: learner-standby
  labels: {app.kubernetes.io/name: learner-standby, app.kubernetes.io/part-of: tag-mappo}
spec:
  restartPolicy: Never
  affinity:
    podAffinity:
      requiredDuringSchedulingIgnoredDuringExecution:
        - labelSelector:
            matchLabels: {app.kubernetes.io/name: learner}
          topologyKey: kubernetes.io/hostname
  containers:
    - name: learner
      image: localhost/tag-mappo:latest
      imagePullPolicy: IfNotPresent
      # A higher ownership strength: once it has taken over, DDS readers hear
      # it alone, even if the old learner comes back to life.
      args: ["learner", "--standby", "--ownership-strength", "2"]
      env:
        - name: TAG_DISCOVERY_SERVER
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: discovery_server}}
        - name: TAG_ARGS
          valueFrom: {configMapKeyRef: {name: tag-mappo, key: learner_args}}
      volumeMounts:
        - {name: runs, mountPath: /runs}
      resources:
        requests: {cpu: 100m, memory: 512Mi}
        limits: {memory: 4Gi}
      livenessProbe:
        exec: {command: ["/opt/tag/deploy/alive.sh", "learner"]}
        periodSeconds: 10
        failureThreshold: 3
  volumes:
    - name: runs
      persistentVolumeClaim: {claimName: tag-mappo-runs}
