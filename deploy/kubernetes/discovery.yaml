# The Fast DDS Discovery Server, which every other process reaches by the
# Service's name. Headless (clusterIP: None): the name resolves to the pod's
# own address, the one the server announces, with no proxy between DDS's
# unicast UDP and the server.
apiVersion: v1
kind: Service
metadata:
  name: discovery
  labels: {app.kubernetes.io/part-of: tag-mappo}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: discovery}
  ports:
    - {name: dds, port: 11811, protocol: UDP}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: discovery
  labels: {app.kubernetes.io/part-of: tag-mappo}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: discovery}
  template:
    metadata:
      labels: {app.kubernetes.io/name: discovery, app.kubernetes.io/part-of: tag-mappo}
    spec:
      containers:
        - name: server
          image: localhost/tag-mappo:latest
          imagePullPolicy: IfNotPresent
          args: ["discovery-server", "pod", "11811"]
          ports:
            - {containerPort: 11811, protocol: UDP}
          resources:
            requests: {cpu: 50m, memory: 32Mi}
            limits: {memory: 128Mi}
          livenessProbe:
            exec: {command: ["/opt/tag/deploy/alive.sh", "discovery-server"]}
            periodSeconds: 10
            failureThreshold: 3
