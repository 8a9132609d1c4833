apiVersion: batch/v1
kind: Job
metadata:
  name: snell-merge
spec:
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: your-registry/snell:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec snell merge /work/out/film-shard-*-of-8.snellck --pipeline /work/pipelines/cornell.toml --out /work/out
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: snell-work }
