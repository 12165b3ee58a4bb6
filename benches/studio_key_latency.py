#!/usr/bin/env python3
"""Studio responsiveness while a full render runs (issue 4's target: keys answered
within 50 ms). Starts `turboray studio SCENE` in tmux, queues a full render with Enter,
then presses `5` (toggle 5D) N times and measures how long each press takes to change
the screen, polling capture-pane. Prints the latencies and their median.

    python3 benches/studio_key_latency.py target/release/turboray scenes/dof-front.ray
"""
import os
import subprocess
import sys
import tempfile
import time

def main():
    binary, scene = os.path.abspath(sys.argv[1]), sys.argv[2]
    presses = int(sys.argv[3]) if len(sys.argv) > 3 else 10
    out = tempfile.mkdtemp(prefix="turboray-keys-")
    name = f"turboray-keys-{os.getpid()}"
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "100", "-y", "30",
                    f"{binary} studio {os.path.abspath(scene)} --out-dir {out}"], check=True)
    screen = lambda: subprocess.run(["tmux", "capture-pane", "-p", "-t", name],
                                    capture_output=True, text=True).stdout
    def five_d_on():
        for line in screen().splitlines():
            if "5 5D" in line:
                return " on " in line
        return None
    try:
        time.sleep(2)
        subprocess.run(["tmux", "send-keys", "-t", name, "Enter"], check=True)
        time.sleep(2)
        lat = []
        for _ in range(presses):
            before = five_d_on()
            t = time.time()
            subprocess.run(["tmux", "send-keys", "-t", name, "5"], check=True)
            while five_d_on() == before:
                if time.time() - t > 5:
                    raise SystemExit("no answer to a key within 5 s")
            lat.append((time.time() - t) * 1000)
            time.sleep(0.3)
        job = [l for l in screen().splitlines() if "-001.png" in l]
        lat.sort()
        print("key latency ms:", [round(x, 1) for x in lat])
        print(f"median {lat[len(lat) // 2]:.1f} ms, max {lat[-1]:.1f} ms; job line: {job[0].strip() if job else '-'}")
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name])

if __name__ == "__main__":
    main()
