# A campaign as a Kubernetes Indexed Job: pod i runs shard i of N with `--shard k8s`
# (JOB_COMPLETION_INDEX is set by Kubernetes, GANTRY_SHARD_COUNT must equal `completions`).
# Every pod writes /results/shard-IIII-of-NNNN.csv atomically into a shared volume; when the Job
# has completed, run the merge (second Job below, or `gantry merge` anywhere the volume is
# mounted). A failed pod is retried by Kubernetes and rewrites only its own shard.
apiVersion: batch/v1
kind: Job
metadata:
  name: gantry-s1-mc
spec:
  completionMode: Indexed
  completions: 10          # N shards
  parallelism: 10          # pods at once
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/gantry:0.1.0   # an image with /usr/local/bin/gantry
          command: ["gantry", "sweep", "/campaign/s1-five-laws-mc.toml",
                    "--shard", "k8s", "--out", "/results", "--jobs", "4", "--quiet"]
          env:
            - name: GANTRY_SHARD_COUNT
              value: "10"    # = completions
          resources:
            requests: { cpu: "4", memory: "256Mi" }
            limits: { cpu: "4", memory: "512Mi" }
          volumeMounts:
            - { name: campaign, mountPath: /campaign, readOnly: true }
            - { name: results, mountPath: /results }
      volumes:
        - name: campaign
          configMap: { name: gantry-s1-mc }   # the sweep file and its base scenarios
        - name: results
          persistentVolumeClaim: { claimName: gantry-results }   # ReadWriteMany
---
# The merge, started once the Job above has succeeded
# (`kubectl wait --for=condition=complete job/gantry-s1-mc --timeout=2h && kubectl apply -f …`).
apiVersion: batch/v1
kind: Job
metadata:
  name: gantry-s1-mc-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/gantry:0.1.0
          command: ["gantry", "merge", "/results", "--out", "/results/results.csv"]
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: gantry-results }
