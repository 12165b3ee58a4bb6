#!/usr/bin/env python3
"""Time to 1 % relative RMSE on the Mitsuba 3 peer scene (issue 13's target: turboray at
least 2 times faster than Mitsuba's llvm variant), the two alternating in one process.

Mitsuba (llvm_ad_rgb, the peer's `direct` integrator, ldsampler) renders SPP samples per
pixel after a warm-up, and its time is scaled to the MITSUBA_SPP its own sweep needs for
1 % against its reference (524 in the peer folder's TIME_TO_ERROR.md). turboray renders
the scene's RAY twin with `--target-error 0.01 --adaptive`, timed as a whole process; the
stats give its passes and estimate.

    pip install mitsuba
    python3 benches/mitsuba_time_to_error.py PEER_DIR TURBORAY [ROUNDS] [SPP] [MITSUBA_SPP]

PEER_DIR holds scene_direct.xml and dof_area.ray (the peers' mitsuba folder).
"""
import json
import os
import subprocess
import sys
import tempfile
import time

import drjit as dr
import mitsuba as mi
import numpy as np


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    peer, turboray = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    spp = int(sys.argv[4]) if len(sys.argv) > 4 else 256
    needed = int(sys.argv[5]) if len(sys.argv) > 5 else 524
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(2)
    scene = mi.load_file(os.path.join(peer, "scene_direct.xml"), sampler="ldsampler")
    np.array(mi.render(scene, spp=4, seed=999))
    out = tempfile.mkdtemp(prefix="turboray-ttoe-")
    exr, stats = os.path.join(out, "t.exr"), os.path.join(out, "t.json")
    for i in range(rounds):
        for who in ("mitsuba", "turboray") if i % 2 == 0 else ("turboray", "mitsuba"):
            if who == "mitsuba":
                t0 = time.perf_counter()
                np.array(mi.render(scene, spp=spp, seed=500 + i))
                dt = time.perf_counter() - t0
                print(f"round {i} mitsuba {spp} spp {dt:.2f} s -> {needed} spp "
                      f"{dt * needed / spp:.2f} s", flush=True)
            else:
                t0 = time.perf_counter()
                subprocess.run([turboray, "render", os.path.join(peer, "dof_area.ray"),
                                "-o", exr, "--quiet", "--seed", str(500 + i),
                                "--target-error", "0.01", "--adaptive", "--stats", stats],
                               check=True)
                dt = time.perf_counter() - t0
                st = json.load(open(stats))
                print(f"round {i} turboray --adaptive {dt:.2f} s ({st.get('passes')} passes, "
                      f"mean {st['samples_per_pixel']['mean']:.0f} spp, "
                      f"estimate {st.get('error_estimate'):.4f})", flush=True)


if __name__ == "__main__":
    main()
