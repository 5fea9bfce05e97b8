# Grade a large batch as a Kubernetes indexed Job (one pod per shard), then merge.
#
#   kubectl apply -f docs/cluster/k8s-indexed-job.yaml          # both Jobs
#   kubectl wait --for=condition=complete job/grade-merge --timeout=2h
#
# The volume "work" (a ReadWriteMany PersistentVolumeClaim named grading-work) holds the
# lab under /data/lab, the submissions under /data/submissions, and receives the
# shards under /data/out/shards/I and the merged outputs under /data/out. The image
# is any Python >= 3.10 image with ecool-labs installed (pip install ecool-labs from
# a clone). Pods run as root without CAP_SYS_ADMIN, so the grader picks the
# "container" isolation tier (chroot tree, own user id, seccomp); `grader doctor`
# in the same image prints what it gets. Keep completions and the SHARDS of the
# merge equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: grade-shards
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed           # JOB_COMPLETION_INDEX = 0 .. completions-1
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: grade
          image: python:3.11-slim     # replace with your image holding ecool-labs
          command: ["sh", "-c"]
          args:
            - >-
              I=$((JOB_COMPLETION_INDEX + 1));
              grader -q grade /data/lab /data/submissions --out /data/out/shards/$I
              --jobs 2 --shard $I/8 && touch /data/out/shards/$I/.done
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 4Gi}
          securityContext:
            seccompProfile: {type: RuntimeDefault}
          volumeMounts:
            - {name: work, mountPath: /data}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: grading-work}
---
# The merge waits for every shard: it fails (and is retried) until every shard's pod has
# finished grading (its .done marker, written after grader exited 0), then merges.
apiVersion: batch/v1
kind: Job
metadata:
  name: grade-merge
spec:
  backoffLimit: 20                  # retried until the shards are all there
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: python:3.11-slim     # the same image as the shards
          command: ["sh", "-c"]
          args:
            - >-
              for i in 1 2 3 4 5 6 7 8; do
              test -e /data/out/shards/$i/.done || { echo "shard $i not done"; sleep 30; exit 1; };
              done;
              grader merge $(for i in 1 2 3 4 5 6 7 8; do echo /data/out/shards/$i; done) --out /data/out
          volumeMounts:
            - {name: work, mountPath: /data}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: grading-work}
