#!/bin/bash
# Merging 64 partials of a 1920x1080 image stays under a fixed memory bound (300 MiB of
# peak resident memory, from /usr/bin/time) and equals the whole render.
#   tests/jobs/merge_memory.sh TURBORAY
set -euo pipefail
bin=$(realpath "$1")
work=$(mktemp -d /tmp/turboray-merge.XXXXXX)
trap 'rm -rf "$work"' EXIT
cat > "$work/hd.ray" <<'RAY'
<TurboRAY>
  <Materials><Material name="m"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.6" g="0.5" b="0.4"/></Material></Materials>
  <Scene>
    <Sphere radius="5" material="m"><Translate x="0" y="0" z="20"/></Sphere>
    <PointLight><Color r="1" g="1" b="1"/><Translate x="10" y="20" z="0"/></PointLight>
  </Scene>
  <Render width="1920" height="1080"><Camera fov="40"/></Render>
</TurboRAY>
RAY
seq 0 63 | xargs -P "$(nproc)" -I{} "$bin" render "$work/hd.ray" --shard {}/64 --shard-by tiles \
    --threads 1 --quiet -o "$work/part-{}.exr"
peak_kb=$(/usr/bin/time -f "%M" "$bin" merge "$work"/part-*.exr -o "$work/merged.png" 2>&1 >/dev/null | tail -1)
"$bin" render "$work/hd.ray" -o "$work/whole.png" --quiet
cmp "$work/merged.png" "$work/whole.png"
echo "merge of 64 partials of 1920x1080: peak $((peak_kb / 1024)) MiB"
[ "$peak_kb" -lt $((300 * 1024)) ] || { echo "over 300 MiB"; exit 1; }
