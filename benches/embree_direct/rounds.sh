#!/usr/bin/env bash
# Embree from C (its default ISA, AVX-512 here, and isa=avx2) against `turboray trace` on
# one thread, in alternating rounds; prints the best pass of each per ray set.
#
#   bash benches/embree_direct/rounds.sh TURBORAY RAYS_DIR [ROUNDS]
#
# MODELS is the folder of the meshes (MESH.obj), BENCH_EMBREE that of the Embree scripts
# (objio.py); RAYS_DIR holds MESH.KIND.rays (make_rays.py there); MESHES (bunny dragon)
# and KINDS (primary incoherent shadow) choose the rows; shadow rays are occlusion queries.
set -euo pipefail
BIN=$(realpath "$1"); RAYS=$(realpath "$2"); R=${3:-3}
HERE=$(cd "$(dirname "$0")" && pwd)
MODELS=$(realpath "${MODELS:?set MODELS to the folder of the meshes}")
HITS=$(mktemp); trap 'rm -f "$HITS"' EXIT
mr() { python3 -c "import json,sys; d=json.loads(sys.stdin.read().strip().splitlines()[-1]); print(d['rays']/d['trace_s_min']/1e6)"; }
for M in ${MESHES:-bunny dragon}; do for k in ${KINDS:-primary incoherent shadow}; do
  occ=""; [ "$k" = shadow ] && occ="--occlusion"
  A=(); B=(); O=()
  for _ in $(seq "$R"); do
    A+=("$(python3 "$HERE/embree_direct.py" "$MODELS/$M.obj" "$RAYS/$M.$k.rays" $occ | mr)")
    B+=("$(python3 "$HERE/embree_direct.py" "$MODELS/$M.obj" "$RAYS/$M.$k.rays" $occ --config isa=avx2 | mr)")
    O+=("$("$BIN" trace "$MODELS/$M.obj" "$RAYS/$M.$k.rays" "$HITS" $occ --threads 1 --repeat 5 | mr)")
  done
  python3 - "$M" "$k" "${A[*]}" "${B[*]}" "${O[*]}" <<'PY'
import sys
m, k = sys.argv[1:3]
A, B, O = [list(map(float, s.split())) for s in sys.argv[3:6]]
print(f"{m} {k} 1 thread, best Mrays/s: embree default {max(A):.2f}, embree avx2 {max(B):.2f},"
      f" ours {max(O):.2f}; ratio to default {max(O)/max(A):.3f}, to avx2 {max(O)/max(B):.3f}")
PY
done; done
