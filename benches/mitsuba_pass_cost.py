#!/usr/bin/env python3
"""Cost of a pass on the Mitsuba 3 peer scene (issue 12's target: a pass of one sample per
pixel costs turboray no more than Mitsuba's llvm variant), the two alternating in one
process, 2 threads each.

For each sample count (1, 4, 16), ROUNDS rounds: Mitsuba (llvm_ad_rgb, the peer's `direct`
integrator) renders with its independent and its low-discrepancy sampler, then, after a
pause (Dr.Jit's workers stay busy for a moment after a render, which took turboray's
one-sample pass from 34 to 38-46 ms without it), turboray renders the RAY twin with
`--samples N`; turboray's time is its stats' `render_s` (the scene built, the film made,
traced and summed), beside its whole process. (The ldsampler rounds one sample up to
four, so its column at 1 is a pass of four.)

    pip install mitsuba
    apt-get install libllvm19   # Dr.Jit picks the newest; LLVM 15 fails on AVX-512 CPUs
    python3 benches/mitsuba_pass_cost.py PEER_DIR TURBORAY [ROUNDS]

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
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(2)
    xml = os.path.join(peer, "scene_direct.xml")
    scenes = {s: mi.load_file(xml, sampler=s) for s in ("independent", "ldsampler")}
    for s in scenes.values():
        np.array(mi.render(s, spp=4, seed=9))
    out = tempfile.mkdtemp(prefix="turboray-pass-")
    png, stats = os.path.join(out, "p.png"), os.path.join(out, "p.json")
    ray = os.path.join(peer, "dof_area.ray")
    print("| samples | Mitsuba independent ms | Mitsuba ldsampler ms | turboray render ms | turboray process ms | turboray / independent |")
    print("|---:|---:|---:|---:|---:|---:|")
    for spp in (1, 4, 16):
        for r in range(rounds):
            m = {}
            for name, scene in scenes.items():
                t0 = time.perf_counter()
                np.array(mi.render(scene, spp=spp, seed=100 + r))
                m[name] = time.perf_counter() - t0
            time.sleep(0.3)
            t0 = time.perf_counter()
            cmd = [turboray, "render", ray, "-o", png, "--quiet", "--samples", str(spp), "--stats", stats]
            subprocess.run(cmd, check=True)
            whole = time.perf_counter() - t0
            render = json.load(open(stats))["render_s"]
            print(
                f"| {spp} | {m['independent'] * 1e3:.1f} | {m['ldsampler'] * 1e3:.1f} | "
                f"{render * 1e3:.1f} | {whole * 1e3:.1f} | {render / m['independent']:.2f} |"
            )


if __name__ == "__main__":
    main()
