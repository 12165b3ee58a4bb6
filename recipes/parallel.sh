#!/bin/bash
# A render in N shards over SSH hosts with GNU parallel, then the merge here. The scene
# and turboray must be at the same path on every host, OUT_DIR on a shared file system
# (or add --return/--cleanup to bring the partials back).
#   recipes/parallel.sh SCENE.ray N OUT_DIR IMAGE.png host1,host2,...   (":" is this machine)
set -euo pipefail
scene=$(realpath "$1"); n=$2; out=$(realpath -m "$3"); image=$4; hosts=${5:-:}
mkdir -p "$out"
seq 0 $((n - 1)) | parallel --will-cite --halt now,fail=1 -S "$hosts" \
    turboray render "$scene" --shard {}/"$n" --quiet -o "$out/part-{}.exr"
turboray merge "$out"/part-*.exr -o "$image"
