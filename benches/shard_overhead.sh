#!/bin/sh
# Shards on one machine against the whole render: total CPU time (user + sys) of N shards
# by samples and by tiles beside one render of the same scene, and the merge's time and
# peak memory. The merged image must equal the whole render's (checked with cmp).
#   sh benches/shard_overhead.sh TURBORAY SCENE.ray [N] [WxH]
set -e
bin=$1; scene=$2; n=${3:-8}; size=${4:-200x150}
w=${size%x*}; h=${size#*x}
dir=$(mktemp -d)
sed -e "0,/width=\"[0-9]*\"/s//width=\"$w\"/" -e "0,/height=\"[0-9]*\"/s//height=\"$h\"/" \
    "$scene" > "$dir/scene.ray"
for f in $(dirname "$scene")/*.obj; do [ -e "$f" ] && cp "$f" "$dir/"; done
cpu() { /usr/bin/time -f "%U %S" "$@" 2>&1 >/dev/null | tail -1 | awk '{print $1 + $2}'; }
whole=$(cpu "$bin" render "$dir/scene.ray" -o "$dir/whole.png" --quiet)
echo "| split | CPU s | against the whole render |"
echo "|---|---:|---:|"
echo "| whole | $whole | 1.00 |"
for by in samples tiles; do
    total=0
    i=0
    while [ $i -lt $n ]; do
        t=$(cpu "$bin" render "$dir/scene.ray" --shard $i/$n --shard-by $by -o "$dir/$by-$i.exr" --quiet)
        total=$(echo "$total + $t" | bc -l)
        i=$((i + 1))
    done
    "$bin" merge "$dir"/$by-*.exr -o "$dir/$by.png"
    cmp -s "$dir/$by.png" "$dir/whole.png" || { echo "the $by merge differs" >&2; exit 1; }
    echo "| $n by $by | $total | $(echo "scale=3; $total / $whole" | bc -l) |"
done
/usr/bin/time -f "merge of $n partials: %e s, %M kB peak" "$bin" merge "$dir"/samples-*.exr -o "$dir/m.png"
rm -rf "$dir"
