# Made by `dic manifests --config deploy/system.yaml --out deploy`; change deploy/system.yaml and run it again
# (tests/launch/test_container_manifests.py checks that the files here are current).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-router
  labels:
    app.kubernetes.io/name: dic
    dic/role: router
    dic/part: router
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: router
        dic/part: router
    spec:
      containers:
      - name: router
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [router, --listen, 'tcp/0.0.0.0:7447']
        ports:
        - containerPort: 7447
          hostPort: 7447
          hostIP: 127.0.0.1
          protocol: TCP
      restartPolicy: Always
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-orchestrator
  labels:
    app.kubernetes.io/name: dic
    dic/role: orchestrator
    dic/part: orchestrator
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: orchestrator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: orchestrator
        dic/part: orchestrator
    spec:
      containers:
      - name: orchestrator
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [orchestrator, --config, /etc/dic/system.yaml]
        env:
        - name: DIC_CONNECT
          valueFrom:
            configMapKeyRef:
              name: dic-system
              key: connect
        volumeMounts:
        - name: system
          mountPath: /etc/dic
          readOnly: true
      restartPolicy: Always
      volumes:
      - name: system
        configMap:
          name: dic-system
          items:
          - key: system.yaml
            path: system.yaml
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-plant
  labels:
    app.kubernetes.io/name: dic
    dic/role: plant
    dic/part: plant
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: plant
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: plant
        dic/part: plant
    spec:
      containers:
      - name: plant
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [plant]
        env:
        - name: DIC_CONNECT
          valueFrom:
            configMapKeyRef:
              name: dic-system
              key: connect
      restartPolicy: Always
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-agent0
  labels:
    app.kubernetes.io/name: dic
    dic/role: agent
    dic/part: agent0
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: agent0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: agent
        dic/part: agent0
    spec:
      containers:
      - name: agent0
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [agent, --joint, '0']
        env:
        - name: DIC_CONNECT
          valueFrom:
            configMapKeyRef:
              name: dic-system
              key: connect
      restartPolicy: Always
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
          - weight: 100
            podAffinityTerm:
              topologyKey: kubernetes.io/hostname
              labelSelector:
                matchLabels:
                  dic/role: agent
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-agent1
  labels:
    app.kubernetes.io/name: dic
    dic/role: agent
    dic/part: agent1
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: agent1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: agent
        dic/part: agent1
    spec:
      containers:
      - name: agent1
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [agent, --joint, '1']
        env:
        - name: DIC_CONNECT
          valueFrom:
            configMapKeyRef:
              name: dic-system
              key: connect
      restartPolicy: Always
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
          - weight: 100
            podAffinityTerm:
              topologyKey: kubernetes.io/hostname
              labelSelector:
                matchLabels:
                  dic/role: agent
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dic-agent2
  labels:
    app.kubernetes.io/name: dic
    dic/role: agent
    dic/part: agent2
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      dic/part: agent2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dic
        dic/role: agent
        dic/part: agent2
    spec:
      containers:
      - name: agent2
        image: localhost/dic:0.1.0
        imagePullPolicy: IfNotPresent
        args: [agent, --joint, '2']
        env:
        - name: DIC_CONNECT
          valueFrom:
            configMapKeyRef:
              name: dic-system
              key: connect
      restartPolicy: Always
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
          - weight: 100
            podAffinityTerm:
              topologyKey: kubernetes.io/hostname
              labelSelector:
                matchLabels:
                  dic/role: agent
---
apiVersion: v1
kind: Service
metadata:
  name: dic-router
  labels:
    app.kubernetes.io/name: dic
    dic/role: router
spec:
  selector:
    dic/part: router
  ports:
  - name: zenoh
    port: 7447
    targetPort: 7447
    protocol: TCP
