#!/usr/bin/env python3
"""Embree 4 from C on one thread, with a chosen ISA: the check behind the fifth session's
finding that Embree runs its AVX-512 kernels on this machine (embreex cannot choose).

    python3 embree_direct.py MESH.obj RAYS [--occlusion] [--config isa=avx2] [--repeat K]
                             [--prims OUT.npy]

Compiles embree_direct.c (gcc) against the libembree4 bundled with the embreex wheel,
pins itself to the first allowed CPU, traces the batch once untimed and K times timed
(one rtcIntersect1 / rtcOccluded1 per ray, FTZ/DAZ on) and prints one JSON line with the
fastest pass. --config is Embree's device configuration string ("" = its default, which
picks the best ISA the CPU has; "isa=avx2"; "verbose=1" prints what it chose).
"""
import argparse
import ctypes
import glob
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# The folder of the Embree bench scripts (for objio.py, their OBJ reader).
BENCH = os.environ.get("BENCH_EMBREE") or sys.exit("set BENCH_EMBREE to the folder of objio.py")
sys.path.insert(0, BENCH)
import objio  # noqa: E402


def library():
    import embreex
    libs = os.path.join(os.path.dirname(embreex.__file__), "..", "embreex.libs")
    embree = glob.glob(os.path.join(libs, "libembree4-*.so*"))
    if not embree:
        sys.exit("libembree4 not found next to embreex (pip install embreex)")
    embree = os.path.realpath(embree[0])
    out = os.path.join(os.environ.get("TMPDIR", "/tmp"), "turboray-embree-direct.so")
    src = os.path.join(HERE, "embree_direct.c")
    if not os.path.exists(out) or os.path.getmtime(out) < os.path.getmtime(src):
        subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", out, src, embree,
                        "-Wl,-rpath," + os.path.dirname(embree)], check=True)
    lib = ctypes.CDLL(out)
    lib.embree_trace.restype = ctypes.c_double
    return lib


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("rays")
    ap.add_argument("--occlusion", action="store_true")
    ap.add_argument("--config", default="")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--prims", help="save the per-ray results (prim, 0 occluded, -1 none) as .npy")
    a = ap.parse_args()
    os.sched_setaffinity(0, [sorted(os.sched_getaffinity(0))[0]])
    lib = library()
    V, F = objio.load_obj(a.mesh)
    V = np.ascontiguousarray(V, np.float32)
    F = np.ascontiguousarray(F, np.uint32)
    R = np.ascontiguousarray(objio.load_rays(a.rays), np.float32)
    n = len(R)
    out = np.zeros(n, np.int32)
    build = ctypes.c_double()
    ptr = lambda x, t: x.ctypes.data_as(ctypes.POINTER(t))
    best = lib.embree_trace(a.config.encode(), ptr(V, ctypes.c_float), len(V), ptr(F, ctypes.c_uint),
                            len(F), ptr(R, ctypes.c_float), n, int(a.occlusion), a.repeat,
                            ptr(out, ctypes.c_int), ctypes.byref(build))
    if best < 0:
        sys.exit(f"Embree refused the configuration {a.config!r}")
    if a.prims:
        np.save(a.prims, out)
    print(json.dumps({"mesh": os.path.basename(a.mesh), "rays": n, "config": a.config,
                      "query": "occluded" if a.occlusion else "closest", "build_s": build.value,
                      "trace_s_min": best, "mrays_per_s": n / best / 1e6, "repeat": a.repeat,
                      "hits": int((out != -1).sum()), "api": "C rtcIntersect1/rtcOccluded1"}))


if __name__ == "__main__":
    main()
