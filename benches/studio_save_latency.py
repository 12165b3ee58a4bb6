#!/usr/bin/env python3
"""Studio: time from a save to the changed preview on screen, end to end (issue 12's
target: under 20 ms at a 160x96 preview). Starts `turboray studio` on a copy of SCENE in
a tmux window sized so the preview pane is 160x96 half-block pixels, then N times writes
the scene with one material colour changed (written to a temporary file and renamed over
it, as editors save) and polls `tmux capture-pane` until the preview's cells change.
Prints each latency and the median. Polling adds about a millisecond per look.

    python3 benches/studio_save_latency.py target/release/turboray scenes/soft-shadows.ray [N]
"""
import os
import re
import subprocess
import sys
import tempfile
import time


def main():
    binary, scene = os.path.abspath(sys.argv[1]), sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 10
    work = tempfile.mkdtemp(prefix="turboray-save-")
    path = os.path.join(work, "scene.ray")
    text = open(scene).read()
    match = re.search(r'<Diffuse r="([0-9.]+)"', text)
    if not match:
        raise SystemExit("the scene needs a <Diffuse r=...> to edit")
    open(path, "w").write(text)
    name = f"turboray-save-{os.getpid()}"
    # 160 preview columns plus the side panel and borders; 48 rows of half blocks.
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "194", "-y", "51",
                    f"{binary} studio {path} --out-dir {work} " + os.environ.get("STUDIO_ARGS", "")], check=True)

    def preview():
        out = subprocess.run(["tmux", "capture-pane", "-e", "-p", "-t", name],
                             capture_output=True, text=True).stdout
        return out

    try:
        time.sleep(3)
        lat = []
        for k in range(n):
            before = preview()
            value = "%.3f" % (0.2 + 0.05 * (k % 10))
            edited = text[:match.start(1)] + value + text[match.end(1):]
            tmp = path + ".tmp"
            open(tmp, "w").write(edited)
            t = time.perf_counter()
            os.replace(tmp, path)
            while preview() == before:
                if time.perf_counter() - t > 5:
                    raise SystemExit("the screen did not change within 5 s of a save")
            lat.append((time.perf_counter() - t) * 1e3)
            time.sleep(1.0)
        print("save -> screen (ms), in order:", " ".join("%.1f" % x for x in lat))
        print("median %.1f ms" % sorted(lat)[len(lat) // 2])
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name])


if __name__ == "__main__":
    main()
