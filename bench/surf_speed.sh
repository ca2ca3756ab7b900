#!/usr/bin/env bash
# SURF against SIFT, detect-and-describe on the same 1280x720 frame, one thread each
# (SiftParams::threads = 1, SURF is single-threaded; RAYON_NUM_THREADS=1 as well).
# Prints per detector the keypoints and min/median wall and thread-CPU ms, and the
# ratios SURF/SIFT of the medians (target <= 0.5). The frame is resized to 1280x720.
# Usage: bash bench/surf_speed.sh [IMG] [REPS] [extra surf_speed options...]
#   IMG defaults to the first frame of the first scenario in
#   $GLIDEPATH_DATA/real-cockpit/ (or ../shared/data/real-cockpit/).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${GLIDEPATH_DATA:-../shared/data}"
img=${1:-}
if [ -z "$img" ]; then
  img=$(find "$data/real-cockpit" -path '*/frames/*' \( -name '*.jpg' -o -name '*.png' \) 2>/dev/null | sort | head -1)
  [ -n "$img" ] || { echo "no frame found under $data/real-cockpit; give an image path" >&2; exit 1; }
fi
reps=${2:-9}
shift $(( $# > 2 ? 2 : $# )) || true
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p glidepath-features --example surf_speed
echo "image: $img"
RAYON_NUM_THREADS=1 "$CARGO_TARGET_DIR/release/examples/surf_speed" "$img" --size 1280x720 --reps "$reps" "$@"
