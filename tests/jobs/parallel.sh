#!/bin/bash
# The GNU parallel recipe against ":" (this machine as the SSH host), and the merged image
# compared with the whole render. Needs GNU parallel (.ci/run installs it).
#   tests/jobs/parallel.sh TURBORAY SCENE.ray N
set -euo pipefail
bin=$(realpath "$1"); scene=$(realpath "$2"); n=${3:-4}
repo=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/turboray-parallel.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/bin"
ln -s "$bin" "$work/bin/turboray"
export PATH="$work/bin:$PATH"
"$repo/recipes/parallel.sh" "$scene" "$n" "$work/out" "$work/image.png" :
turboray render "$scene" -o "$work/whole.png" --quiet
cmp "$work/image.png" "$work/whole.png"
echo "parallel: $n shards merged to the whole render's image"
