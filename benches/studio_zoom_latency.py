#!/usr/bin/env python3
"""Studio: time from the zoom key to the zoomed pixels on screen, end to end (issue 17's
target: under 30 ms at a 160x96 preview). Starts `turboray studio SCENE` in a tmux window
sized so the preview pane is 160x96 half-block pixels, lets the preview converge, then N
times presses `z` and polls `tmux capture-pane` until the preview's half-block colours
change (the title changes at once, so only the half-blocks are compared), then `z` again
to go back. Prints each latency and the median.

    python3 benches/studio_zoom_latency.py target/release/turboray scenes/soft-shadows.ray [N] [--last-rows]
"""
import os
import re
import subprocess
import sys
import tempfile
import time

SGR = re.compile(r"\x1b\[([0-9;]*)m")


def half_blocks(screen):
    """The (foreground, background) escape state of every half-block cell, in order."""
    cells, state = [], ""
    for line in screen.splitlines():
        pos = 0
        for m in SGR.finditer(line):
            cells += [state] * line[pos:m.start()].count("\u2580")
            state = m.group(1) if m.group(1) not in ("", "0") else ""
            pos = m.end()
        cells += [state] * line[pos:].count("\u2580")
    return cells


def main():
    args = [a for a in sys.argv[1:] if a != "--last-rows"]
    last_rows = len(args) < len(sys.argv) - 1
    binary, scene = os.path.abspath(args[0]), os.path.abspath(args[1])
    n = int(args[2]) if len(args) > 2 else 10
    work = tempfile.mkdtemp(prefix="turboray-zoom-")
    name = f"turboray-zoom-{os.getpid()}"
    # 160 preview columns plus the side panel and borders; 48 rows of half blocks.
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "194", "-y", "51",
                    f"COLORTERM=truecolor {binary} studio {scene} --out-dir {work} " + os.environ.get("STUDIO_ARGS", "")],
                   check=True)

    def capture(rows=None):
        span = ["-S", str(rows[0]), "-E", str(rows[1])] if rows else []
        return subprocess.run(["tmux", "capture-pane", "-e", "-p", "-t", name] + span,
                              capture_output=True, text=True).stdout

    # The rows a look reads: all of the pane, or with --last-rows the preview's two
    # bottom rows, the last a frame writes (ratatui writes the changed cells row by row),
    # so they change once the whole frame is on screen. A look at the whole pane costs
    # about 8 ms (140 kB parsed in tmux and here), two rows about 2 ms: that cost delays
    # the detection and takes a core from tmux and the studio while they work.
    rows = None

    def preview():
        return half_blocks(capture(rows))

    def settle():
        a = preview()
        while True:
            time.sleep(0.5)
            b = preview()
            if a == b:
                return b
            a = b

    try:
        time.sleep(2)
        if last_rows:
            lines = capture().splitlines()
            blocks = [i for i, line in enumerate(lines) if "\u2580" in line]
            rows = (blocks[-2], blocks[-1])
        lat = []
        for _ in range(n):
            before = settle()
            t = time.perf_counter()
            subprocess.run(["tmux", "send-keys", "-t", name, "z"], check=True)
            while preview() == before:
                if time.perf_counter() - t > 5:
                    raise SystemExit("the zoom changed no pixel within 5 s")
            lat.append((time.perf_counter() - t) * 1e3)
            subprocess.run(["tmux", "send-keys", "-t", name, "z"], check=True)
        looked = "rows %d-%d of the pane" % rows if rows else "the whole pane"
        print("looking at", looked)
        print("z -> zoomed pixels (ms), in order:", " ".join("%.1f" % x for x in lat))
        print("median %.1f ms" % sorted(lat)[len(lat) // 2])
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name])


if __name__ == "__main__":
    main()
