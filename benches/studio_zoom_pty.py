#!/usr/bin/env python3
"""Studio: time from the zoom key to the end of the zoomed frame's bytes, on a bare
pseudo-terminal (no tmux, no terminal emulator): what the studio itself takes, apart from
how fast a terminal parses the frame. Runs `turboray studio SCENE --graphics halfblocks`
on a 194x51 pty (a 160x96 half-block preview), lets it settle, then N times writes `z`
and reads until a synchronized update of more than 100 kB (the whole pane redrawn) has
ended, then `z` again to go back. Also times writing that frame into a tmux pane, which is
what tmux adds. Prints the medians.

    python3 benches/studio_zoom_pty.py target/release/turboray scenes/soft-shadows.ray [N]
"""
import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import tempfile
import termios
import time

END = b"\x1b[?2026l"


def main():
    binary, scene = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 12
    work = tempfile.mkdtemp(prefix="turboray-zoom-pty-")
    pid, fd = pty.fork()
    if pid == 0:
        os.environ["COLORTERM"] = "truecolor"
        os.environ["TERM"] = "xterm-256color"
        os.execv(binary, [binary, "studio", scene, "--out-dir", work, "--graphics", "halfblocks"])
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 51, 194, 0, 0))

    def read_for(seconds):
        out, end = b"", time.perf_counter() + seconds
        while time.perf_counter() < end:
            r, _, _ = select.select([fd], [], [], 0.01)
            if r:
                try:
                    out += os.read(fd, 1 << 20)
                except OSError:
                    break
        return out

    def until_big_frame(timeout=5.0):
        """Reads until an update of over 100 kB ends; returns (seconds, that update)."""
        t, buf = time.perf_counter(), b""
        while time.perf_counter() - t < timeout:
            r, _, _ = select.select([fd], [], [], 0.005)
            if r:
                buf += os.read(fd, 1 << 20)
                while END in buf:
                    frame, buf = buf.split(END, 1)
                    if len(frame) > 100_000:
                        return time.perf_counter() - t, frame
        raise SystemExit("no full frame within 5 s")

    try:
        read_for(3)
        lat, frames = [], []
        for _ in range(n):
            read_for(0.7)
            t = time.perf_counter()
            os.write(fd, b"z")
            dt, frame = until_big_frame()
            lat.append(dt * 1e3)
            frames.append(frame)
            read_for(0.3)
            os.write(fd, b"z")
        print("z -> zoomed frame written (ms):", " ".join("%.1f" % x for x in lat))
        print("median %.1f ms, frame %d kB" % (sorted(lat)[n // 2], len(frames[-1]) // 1000))
    finally:
        os.kill(pid, 15)
    # What tmux adds: the same frame written into a tmux pane of the same size.
    path = os.path.join(work, "frame")
    with open(path, "wb") as f:
        f.write(frames[-1])
    times = os.path.join(work, "times")
    writer = (
        "import os,time\n"
        f"d=open({path!r},'rb').read()\n"
        "r=[]\n"
        "for i in range(10):\n"
        "    t=time.perf_counter(); os.write(1,d); r.append((time.perf_counter()-t)*1e3); time.sleep(0.05)\n"
        f"open({times!r},'w').write(' '.join('%.1f'%x for x in r))\n"
    )
    name = f"turboray-zoom-pty-{os.getpid()}"
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "194", "-y", "51",
                    f"python3 -c \"{writer}\"; sleep 1"], check=True)
    for _ in range(100):
        if os.path.exists(times):
            break
        time.sleep(0.1)
    subprocess.run(["tmux", "kill-session", "-t", name], capture_output=True)
    t = sorted(float(x) for x in open(times).read().split())
    print("tmux takes that frame in (ms): median %.1f" % t[len(t) // 2])


if __name__ == "__main__":
    main()
