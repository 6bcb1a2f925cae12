# Paper-scale generation as a Kubernetes Indexed Job: 50 pods, each with JOB_COMPLETION_INDEX
# set by Kubernetes; the count is passed as --shard-count. All pods write into one shared volume.
# Afterwards run `cad2skill finalize /data/paper` once (for example as a second Job).
apiVersion: batch/v1
kind: Job
metadata:
  name: cad2skill-generate
spec:
  completionMode: Indexed
  completions: 50
  parallelism: 50
  backoffLimit: 10          # a failed pod is retried and resumes its unfinished scenes
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: generate
          image: registry.example/cad2skill:0.1.0   # an image with cad2skill and its configs
          command: ["cad2skill", "generate", "--config", "/opt/cad2skill/configs/paper.yaml",
                    "--scenes", "750", "--views", "25", "--shard-count", "50",
                    "--out", "/data/paper"]
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: cad2skill-data}
