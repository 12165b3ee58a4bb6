#!/bin/sh
# Thesis figures 55-58 from a shot of `turboray billiard`: the white ball hits the purple
# one (billiard-shot.json, saved by the game's `w`), seen close up at the moment 0.32 s,
# 70 ms after the contact, with a 0.14 s shutter ending there.
#   sh scenes/billiard-figures.sh [TURBORAY] [OUT_DIR]
set -e
bin=${1:-target/release/turboray}
out=${2:-scenes}
here=$(dirname "$0")
moment() {
    "$bin" billiard --shot "$here/billiard-shot.json" --moment 0.32 \
        --eye 1.12,0.22,0.32 --target 1.27,0.68,0.0 --fov 45 --light-samples 3 \
        --size 640x480 "$@"
}
# Fig. 56: classical ray tracing, the last instant.
moment --export "$out/motion-classic.ray"
# Fig. 55: motion blur, 64 time rays.
moment --shutter 0.14 --ramp 0.2 --motion-samples 64 --export "$out/motion-blur.ray"
# Fig. 57: antialiasing 4x4 and 64 time rays where the motion mask says.
moment --shutter 0.14 --ramp 0.2 --motion-samples 64 --aa --mask --export "$out/motion-mask.ray"
# Fig. 58: motion blur and antialiasing by 5D ray tracing, 64 rays.
moment --shutter 0.14 --ramp 0.2 --five-d 64 --export "$out/motion-5d.ray"
