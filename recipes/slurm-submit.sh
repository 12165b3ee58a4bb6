#!/bin/bash
# A render in N array tasks, then its merge: prints the two job ids.
#   recipes/slurm-submit.sh SCENE.ray N OUT_DIR IMAGE.png
set -euo pipefail
here=$(dirname "$0")
scene=$1; n=$2; out=$3; image=$4
jid=$(sbatch --parsable --array=0-$((n - 1)) "$here/slurm-render.sbatch" "$scene" "$out")
mid=$(sbatch --parsable --dependency=afterok:"$jid" "$here/slurm-merge.sbatch" "$out" "$image")
echo "$jid $mid"
