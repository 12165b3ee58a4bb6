#!/usr/bin/env bash
# Embree against `turboray trace` in alternating rounds, for a shared, noisy machine.
#
#   bash benches/side_by_side_rounds.sh TURBORAY RAYS_DIR [ROUNDS]
#
# BENCH_EMBREE is the folder of the Embree scripts (embree_bench.py, make_rays.py) and
# MODELS the folder of the meshes (MESH.obj). RAYS_DIR holds
# MESH.{primary,incoherent,shadow}.rays made by make_rays.py (default meshes: bunny dragon,
# MESHES=...; threads 1 2, THREADS=...; kinds, KINDS=...). Per row, ROUNDS (3) rounds
# alternate embree_bench.py and `turboray trace`, each `--repeat 5` (a warm-up pass and
# 5 timed ones). Prints the best pass of each program over all rounds (interference
# only adds time) and the ratio of the medians of each run's median pass.
set -euo pipefail
BIN=$(realpath "$1"); RAYS=$(realpath "$2"); R=${3:-3}
BENCH=$(realpath "${BENCH_EMBREE:?set BENCH_EMBREE to the folder of embree_bench.py}")
MODELS=$(realpath "${MODELS:?set MODELS to the folder of the meshes}")
HITS=$(mktemp); trap 'rm -f "$HITS"' EXIT
field() { python3 -c "import json,sys; d=json.loads(sys.stdin.read().strip().splitlines()[-1]); print($1)"; }
for T in ${THREADS:-1 2}; do for M in ${MESHES:-bunny dragon}; do for k in ${KINDS:-primary incoherent shadow}; do
  occ=""; [ "$k" = shadow ] && occ="--occlusion"
  E=(); O=(); EM=(); OM=()
  for _ in $(seq "$R"); do
    j=$(cd "$BENCH" && python3 embree_bench.py "$MODELS/$M.obj" "$RAYS/$M.$k.rays" $occ --threads "$T" --repeat 5 2>/dev/null)
    E+=("$(echo "$j" | field "d['rays']/d['trace_s_min']/1e6")"); EM+=("$(echo "$j" | field "d['mrays_per_s']")")
    j=$("$BIN" trace "$MODELS/$M.obj" "$RAYS/$M.$k.rays" "$HITS" $occ --threads "$T" --repeat 5)
    O+=("$(echo "$j" | field "d['rays']/d['trace_s_min']/1e6")"); OM+=("$(echo "$j" | field "d['mrays_per_s']")")
  done
  python3 - "$M" "$k" "$T" "${E[*]}" "${O[*]}" "${EM[*]}" "${OM[*]}" <<'PY'
import sys, statistics as st
m, k, t = sys.argv[1:4]
E, O, EM, OM = [list(map(float, a.split())) for a in sys.argv[4:8]]
print(f"{m} {k} T={t} best: embree {max(E):.2f} ours {max(O):.2f} ratio {max(O)/max(E):.3f}"
      f" | median-of-medians: embree {st.median(EM):.2f} ours {st.median(OM):.2f}"
      f" ratio {st.median(OM)/st.median(EM):.3f}"
      f" | rounds E {' '.join(f'{x:.2f}' for x in EM)} O {' '.join(f'{x:.2f}' for x in OM)}")
PY
done; done; done
