#!/usr/bin/env bash
# Frame rate of the simulator at 1280x720 on 2 threads, against a plain OpenCV
# homography-warp renderer doing the same job without texture filtering.
# Usage: bash bench/sim_speed.sh [FRAMES] [WEATHER]   (needs opencv-contrib-python-headless)
set -euo pipefail
cd "$(dirname "$0")/.."
frames=${1:-60}
weather=${2:-clear}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p glidepath-sim --example speed
ours=$(RAYON_NUM_THREADS=2 "$CARGO_TARGET_DIR/release/examples/speed" "$frames" 1280 720 "$weather" | tee /dev/stderr \
  | awk '/frames\/s;/ {for(i=1;i<=NF;i++) if ($i=="frames/s;") print $(i-1)}')
peer=$(python3 bench/sim_peer_opencv.py "$frames" | tee /dev/stderr | awk '{for(i=1;i<=NF;i++) if ($i=="fps") print $(i-1)}')
python3 -c "print(f'ratio glidepath-sim/opencv-warp fps (wall, 2 threads): {$ours/$peer:.2f}')"
