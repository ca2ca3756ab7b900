#!/usr/bin/env bash
# Frame rate of the simulator at 1280x720 on 2 threads, per weather, against a
# plain OpenCV homography-warp renderer doing the same job without texture filtering.
# Prints, per weather, wall frames/s and CPU-time frames/s per 2 cores (the fair
# figure on a shared machine), and the wall ratio against the peer of the same run.
# Usage: bash bench/sim_speed.sh [FRAMES] [WEATHER...]   (needs opencv-contrib-python-headless)
set -euo pipefail
cd "$(dirname "$0")/.."
frames=${1:-40}
shift || true
weathers=("$@")
[ ${#weathers[@]} -eq 0 ] && weathers=(clear haze rain dusk night)
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p glidepath-sim --example speed
source bench/sim_textures.sh
peer=$(python3 bench/sim_peer_opencv.py "$frames" | tee /dev/stderr | awk '{for(i=1;i<=NF;i++) if ($i=="fps") print $(i-1)}')
for w in "${weathers[@]}"; do
  line=$(RAYON_NUM_THREADS=2 "$CARGO_TARGET_DIR/release/examples/speed" "$frames" 1280 720 "$w" | tee /dev/stderr | grep 'frames/s;')
  wall=$(echo "$line" | awk '{for(i=1;i<=NF;i++) if ($i=="frames/s;") print $(i-1)}')
  cpu=$(echo "$line" | awk '{for(i=1;i<=NF;i++) if ($i=="per" && $(i+1)=="2") print $(i-2)}')
  python3 -c "print(f'$w: {$cpu} frames/s per 2 cores by CPU time (target 20); wall {$wall} frames/s = {$wall/$peer:.2f} x opencv-warp')"
done
