# aigd ingest as a Kubernetes Indexed Job, one shard per pod (docs/distributed.md):
#   kubectl apply -f deploy/kubernetes/ingest-job.yaml
# Kubernetes sets JOB_COMPLETION_INDEX in each pod; --shard-count repeats `completions`.
# The claim aigd-corpus (ReadWriteMany: NFS, CephFS) holds the sessions and the work dir.
apiVersion: batch/v1
kind: Job
metadata:
  name: aigd-ingest
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 3   # a failed shard is retried alone (Kubernetes 1.29 and later)
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: ingest
          image: registry.example.org/aigd:0.1.0   # aigd and FFmpeg 5.1's libraries
          # A shell expands the sessions' glob; exec hands it the pod's signals.
          command:
            - sh
            - -c
            - exec aigd ingest /data/sessions/*/ -o /data/work --shard-from-env --shard-count 4 --jobs 2
          resources:
            requests: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - { name: corpus, mountPath: /data }
      volumes:
        - name: corpus
          persistentVolumeClaim: { claimName: aigd-corpus }
