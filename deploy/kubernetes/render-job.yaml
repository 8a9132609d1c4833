# A Kubernetes Indexed Job: completion index i renders shard i of 8 into a
# shared volume; the merge Job below runs once all shards succeeded
# (kubectl wait --for=condition=complete job/snell-shards && kubectl apply -f merge-job.yaml).
apiVersion: batch/v1
kind: Job
metadata:
  name: snell-shards
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2        # a failed shard restarts and resumes its film
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: snell
          image: your-registry/snell:latest   # an image with snell and its plugins
          command: ["/bin/sh", "-c"]
          args:
            - >
              F=/work/out/film-shard-$JOB_COMPLETION_INDEX-of-8.snellck;
              R=""; [ -f "$F" ] && R=--resume;
              exec snell run /work/pipelines/cornell.toml --headless --out /work/out $R
              --shard-from-env JOB_COMPLETION_INDEX --shards 8
          resources:
            requests: { cpu: "4" }
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: snell-work }   # ReadWriteMany
