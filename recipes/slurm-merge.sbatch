#!/bin/bash
# Merges the partials of a render once every shard is done (submit with
# --dependency=afterok:RENDER_JOB_ID).
#   sbatch --dependency=afterok:$jid recipes/slurm-merge.sbatch OUT_DIR IMAGE.png
#SBATCH --job-name=turboray-merge
#SBATCH --output=turboray-merge-%j.log
set -euo pipefail
turboray merge "$1"/part-*.exr -o "$2" --stats "$2.json"
