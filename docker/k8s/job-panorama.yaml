# Batch rendering with the image's CLI: a Job renders sky panoramas (latitude-longitude EXR with
# the envmap attribute) for several sun elevations into a volume, one indexed completion each.
#   kubectl apply -f docker/k8s/job-panorama.yaml
#   kubectl wait --for=condition=complete job/cumulus-panoramas --timeout=30m
# The entrypoint is the server, so the Job names the CLI as its command; the LUT cache of the
# image is used as it is (CUMULUS_CACHE_DIR is set in the image).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: cumulus-renders
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 2Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cumulus-panoramas
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 2
  backoffLimit: 2
  ttlSecondsAfterFinished: 86400
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: render
          image: registry.example.com/cumulus:0.1.0
          command: ["/bin/bash", "-c"]
          # JOB_COMPLETION_INDEX 0..3 picks the sun elevation.
          args:
            - |
              set -euo pipefail
              elevations=(5 15 30 60)
              e=${elevations[$JOB_COMPLETION_INDEX]}
              printf '{"camera":{"kind":"equirect"},"sun":{"elevation_deg":%s},"output":{"width":4096,"format":"exr"}}' "$e" |
                cumulus render - -o "/renders/panorama_sun$e"
              ls -l /renders
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: renders
              mountPath: /renders
      volumes:
        - name: renders
          persistentVolumeClaim:
            claimName: cumulus-renders
