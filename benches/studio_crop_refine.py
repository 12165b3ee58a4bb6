#!/usr/bin/env python3
"""Studio: how fast a zoomed window refines (issue 17's target: a 1:1 crop of
soft-shadows.ray to an estimated error of 1 % within 1 s). Starts `turboray studio SCENE`
in a tmux window sized so the preview pane is 160x96 half-block pixels, lets the whole
preview settle, presses KEYS (default `1`: one render pixel a screen pixel), then reads the
error estimate on the status line every 20 ms and prints when it first reaches each of
4, 2, 1.5 and 1 %. Repeats ROUNDS times (`0` back to the whole frame in between).

    python3 benches/studio_crop_refine.py target/release/turboray scenes/soft-shadows.ray [KEYS] [ROUNDS]
"""
import os
import re
import subprocess
import sys
import tempfile
import time

ERROR = re.compile(r"error ([0-9.]+) %")
SPP = re.compile(r"([0-9]+) spp")
MARKS = [4.0, 2.0, 1.5, 1.0]


def main():
    binary, scene = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    keys = sys.argv[3] if len(sys.argv) > 3 else "1"
    rounds = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    work = tempfile.mkdtemp(prefix="turboray-crop-")
    name = f"turboray-crop-{os.getpid()}"
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "194", "-y", "51",
                    f"COLORTERM=truecolor {binary} studio {scene} --out-dir {work}"], check=True)

    def screen():
        return subprocess.run(["tmux", "capture-pane", "-p", "-t", name],
                              capture_output=True, text=True).stdout

    def status():
        """The status line's samples per pixel and error estimate (either may be None)."""
        lines = screen().splitlines()
        line = lines[-1] if lines else ""
        spp, err = SPP.search(line), ERROR.search(line)
        return (int(spp.group(1)) if spp else None), (float(err.group(1)) if err else None)

    try:
        time.sleep(2)
        for r in range(rounds):
            subprocess.run(["tmux", "send-keys", "-t", name, "0"], check=True)
            time.sleep(3)
            settled, _ = status()
            t = time.perf_counter()
            for k in keys:
                subprocess.run(["tmux", "send-keys", "-t", name, k], check=True)
            # The zoomed window's own passes: its samples start again from one.
            fresh = False
            reached = {}
            while len(reached) < len(MARKS) and time.perf_counter() - t < 10:
                spp, e = status()
                el = time.perf_counter() - t
                fresh = fresh or (spp is not None and settled is not None and spp < settled)
                if fresh and e is not None:
                    for m in MARKS:
                        if e <= m and m not in reached:
                            reached[m] = el
                time.sleep(0.02)
            title = screen().splitlines()[0].strip("┌─ ")
            marks = " ".join(f"{m:g} %: " + (f"{reached[m]:.2f} s" if m in reached else "not reached")
                             for m in MARKS)
            print(f"round {r + 1} ({title}): {marks}")
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name])


if __name__ == "__main__":
    main()
