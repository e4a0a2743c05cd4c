# Several cumulus-server replicas behind a load-balanced Service.
# Each replica owns one Vulkan device (lavapipe: the pod's CPUs) and renders one request at a
# time behind a bounded queue, so throughput scales with replicas; a full queue answers 429 and
# the load balancer's next try usually lands on a less busy replica.
#   kubectl apply -f docker/k8s/deployment.yaml
#   kubectl scale deployment/cumulus --replicas=6
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cumulus
  labels:
    app.kubernetes.io/name: cumulus
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: cumulus
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cumulus
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM: the server stops accepting, finishes the requests in flight and queued, exits 0.
      # The grace period covers a full queue of large frames (CUMULUS_DEADLINE_MS bounds each).
      terminationGracePeriodSeconds: 90
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: cumulus
          image: registry.example.com/cumulus:0.1.0  # push the image built from docker/Dockerfile here
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: CUMULUS_QUEUE_DEPTH
              value: "8"
            - name: CUMULUS_DEADLINE_MS
              value: "60000"
            - name: CUMULUS_MAX_PIXELS
              value: "8294400"
            # lavapipe renders with one thread per CPU it sees; keep it to the pod's limit.
            - name: LP_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 3Gi
          # The tables are precomputed in the image, so a pod is ready within seconds.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            initialDelaySeconds: 1
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
---
apiVersion: v1
kind: Service
metadata:
  name: cumulus
  labels:
    app.kubernetes.io/name: cumulus
spec:
  type: LoadBalancer
  selector:
    app.kubernetes.io/name: cumulus
  ports:
    - name: http
      port: 80
      targetPort: http
---
# Keeps at least two replicas serving through node drains and rolling updates.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: cumulus
spec:
  minAvailable: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: cumulus
