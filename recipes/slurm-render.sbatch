#!/bin/bash
# One shard of a render per array task; partials go to OUT_DIR/part-I.exr.
#   sbatch --array=0-$((N-1)) recipes/slurm-render.sbatch SCENE.ray OUT_DIR
# (any array range works: shards count from the array's first index.)
#SBATCH --job-name=turboray-render
#SBATCH --cpus-per-task=2
#SBATCH --output=turboray-render-%A_%a.log
set -euo pipefail
scene=$1
out=$2
mkdir -p "$out"
turboray render "$scene" --shard slurm --threads "${SLURM_CPUS_PER_TASK:-0}" \
    --quiet -o "$out/part-{shard}.exr"
