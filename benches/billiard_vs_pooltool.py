#!/usr/bin/env python3
"""Billiards: a 16-ball break simulated to rest by pooltool (event-based, numba-compiled;
https://github.com/ekiefl/pooltool) and by turboray, in one run on the same machine.

The setups are alike, not identical: pooltool breaks its own 8-ball rack on its default
pocketed table with a cue at 8 m/s (its cue model sets the ball's speed); turboray breaks
its frozen 15-ball rack on the default pocketless table with the ball at 8 m/s
(`turboray bench billiard`). Compare the time per shot and per event. pooltool's first
call compiles its kernels (reported apart).

    python3 -m venv /tmp/pt && /tmp/pt/bin/pip install pooltool-billiards
    /tmp/pt/bin/python benches/billiard_vs_pooltool.py target/release/turboray [RUNS]
"""
import subprocess
import sys
import time

import pooltool as pt


def pooltool_break(runs):
    table = pt.Table.default()
    balls = pt.get_rack(pt.GameType.EIGHTBALL, table)
    shot = pt.System(table=table, balls=balls, cue=pt.Cue(cue_ball_id="cue"))
    shot.strike(V0=8, phi=pt.aim.at_ball(shot, "1"))
    t = time.perf_counter()
    pt.simulate(shot, inplace=False)
    first = time.perf_counter() - t
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        done = pt.simulate(shot, inplace=False)
        times.append(time.perf_counter() - t)
    times.sort()
    return first, times[len(times) // 2], len(done.events)


def main():
    binary = sys.argv[1]
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    first, med, events = pooltool_break(runs)
    out = subprocess.run([binary, "bench", "billiard"], capture_output=True, text=True, check=True)
    row = next(l for l in out.stdout.splitlines() if "16-ball break" in l)
    cells = [c.strip() for c in row.strip("|").split("|")]
    ours_ms = float(cells[1].split()[0])
    ours_events = int(cells[3].split()[0])
    print("| simulator | break to rest | events | per event |")
    print("|---|---:|---:|---:|")
    print(f"| pooltool {pt.__version__} (first call, compiling: {first:.1f} s) | {med * 1e3:.1f} ms | {events} | {med * 1e6 / events:.0f} µs |")
    print(f"| turboray | {ours_ms:.3f} ms | {ours_events} | {ours_ms * 1e3 / ours_events:.2f} µs |")
    print(f"\nturboray is {med * 1e3 / ours_ms:.0f}x faster per shot here.")


if __name__ == "__main__":
    main()
