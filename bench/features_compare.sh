#!/usr/bin/env bash
# Ours vs OpenCV for SIFT speed, matching speed and graf quality, in one run.
# Needs: pip install opencv-contrib-python-headless numpy
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p glidepath-features --example features_bench
exec python3 bench/features_compare.py --bin "$CARGO_TARGET_DIR/release/examples/features_bench" "$@"
