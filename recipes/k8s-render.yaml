# A render as a Kubernetes Indexed Job (one pod per shard), and its merge. The image
# `turboray` holds the binary; the volume `render-data` holds the scene and receives the
# partials. Apply the first Job, wait for it, then apply the second:
#   kubectl apply -f recipes/k8s-render.yaml -l step=render
#   kubectl wait --for=condition=complete job/turboray-render --timeout=24h
#   kubectl apply -f recipes/k8s-render.yaml -l step=merge
apiVersion: batch/v1
kind: Job
metadata:
  name: turboray-render
  labels:
    step: render
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: turboray:latest
          command: ["turboray", "render", "/data/scene.ray", "--shard", "k8s/8",
                    "--quiet", "-o", "/data/part-{shard}.exr"]
          resources:
            requests:
              cpu: "2"
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: render-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: turboray-merge
  labels:
    step: merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: turboray:latest
          command: ["sh", "-c", "turboray merge /data/part-*.exr -o /data/image.png --stats /data/image.json"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: render-data
