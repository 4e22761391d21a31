# A wmr sweep as a Kubernetes Indexed Job: one pod per shard, then a merge Job that waits for
# every shard file. Docs: docs/sweeps.md ("Shards and merge").
#
#   kubectl create configmap wmr-sweep --from-file=sweep.toml=my_sweep.toml   # + scenario files it names
#   kubectl apply -f docs/cluster/k8s_sweep_job.yaml
#   kubectl wait --for=condition=complete job/wmr-sweep-merge --timeout=24h
#   kubectl cp <a pod with the volume>:/results/merged ./merged
#
# Edit: the image (one with the `wmr` binary), SHARDS (in both `completions`/`parallelism` and
# the commands), the CPU requests (= --threads), and the results volume (a ReadWriteMany claim
# every pod can write, e.g. NFS or CephFS).
#
# Each pod runs shard $JOB_COMPLETION_INDEX (0-based, as `--shard I/N` expects) into
# /results/shards/runs.shard-I-of-N.csv: a folder of its own on the volume, since a fresh volume
# may hold lost+found and wmr writes only into folders it made (docs/output.md). A pod that is
# evicted or fails is retried for its index (backoffLimitPerIndex, Kubernetes >= 1.29; use
# backoffLimit on older clusters) and resumes its shard's .partial file, redoing nothing
# finished; a shard already complete exits at once.
apiVersion: batch/v1
kind: Job
metadata:
  name: wmr-sweep
  labels: { app: wmr-sweep }
spec:
  completionMode: Indexed
  completions: 16            # SHARDS
  parallelism: 16            # pods at a time (<= SHARDS)
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    metadata:
      labels: { app: wmr-sweep }
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.invalid/wmr:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec wmr sweep /config/sweep.toml --out /results/shards
              --shard "${JOB_COMPLETION_INDEX}/16" --threads 4 --quiet
          resources:
            requests: { cpu: "4", memory: 512Mi }
            limits: { cpu: "4", memory: 1Gi }
          volumeMounts:
            - { name: config, mountPath: /config, readOnly: true }
            - { name: results, mountPath: /results }
      volumes:
        - name: config
          configMap: { name: wmr-sweep }
        - name: results
          persistentVolumeClaim: { claimName: wmr-results }
---
# The merge: waits until all 16 complete shard files exist (a shard is renamed from .partial
# only when complete), checks they belong to one sweep, and writes /results/merged/runs.csv
# (byte-identical to an unsharded run), summary.csv and summary.json.
apiVersion: batch/v1
kind: Job
metadata:
  name: wmr-sweep-merge
  labels: { app: wmr-sweep }
spec:
  backoffLimit: 2
  template:
    metadata:
      labels: { app: wmr-sweep }
    spec:
      restartPolicy: Never
      initContainers:
        - name: wait-for-shards
          image: registry.example.invalid/wmr:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /results/shards/runs.shard-*-of-16.csv 2>/dev/null | wc -l)" -ge 16 ];
              do sleep 30; done
          volumeMounts:
            - { name: results, mountPath: /results }
      containers:
        - name: merge
          image: registry.example.invalid/wmr:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec wmr sweep merge /results/merged /results/shards/runs.shard-*-of-16.csv
          resources:
            requests: { cpu: "1", memory: 256Mi }
            limits: { cpu: "1", memory: 512Mi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: wmr-results }
