# Batch work against the running service instead of a render in the Job's own pod: a Job that
# POSTs a cube map request to the cumulus Service (deployment.yaml) and stores the EXR in the
# volume of job-panorama.yaml. The Cumulus image has no curl, so this Job uses a curl image.
# A request must finish within the server's deadline (CUMULUS_DEADLINE_MS, 60 s by default);
# longer work belongs in job-panorama.yaml's CLI Job.
#   kubectl apply -f docker/k8s/job-client.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: cumulus-cubemap-client
spec:
  backoffLimit: 3
  ttlSecondsAfterFinished: 86400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: client
          image: curlimages/curl:8.8.0
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              curl -sS --fail --retry 5 --retry-all-errors -o /renders/cubemap.exr \
                -H 'Content-Type: application/json' \
                -d '{"camera":{"kind":"cubemap"},"output":{"width":512,"format":"exr"}}' \
                http://cumulus/v1/render
              ls -l /renders
          volumeMounts:
            - name: renders
              mountPath: /renders
      volumes:
        - name: renders
          persistentVolumeClaim:
            claimName: cumulus-renders
