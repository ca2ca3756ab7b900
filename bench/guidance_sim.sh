#!/usr/bin/env bash
# Pose/guidance accuracy on simulated approaches: renders small scenarios with
# `glidepath sim` (truth.csv carries the corner pixels and the camera pose),
# runs glidepath-guidance on the truth corners (plus Gaussian corner noise)
# and prints the errors per distance bin; writes bench/out/guidance/errors.png.
# Usage: bench/guidance_sim.sh [NOISE_PX]   (default 1.0)
set -euo pipefail
cd "$(dirname "$0")/.."
noise="${1:-1.0}"
out=bench/out/guidance
mkdir -p "$out"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build -q -p glidepath-cli
bin="$CARGO_TARGET_DIR/debug/glidepath"
source bench/sim_textures.sh
dirs=()
for p in nominal crosswind off-track turn-onto-final; do
  d="$out/$p"
  if [ ! -f "$d/truth.csv" ]; then
    "$bin" sim "$d" --profile "$p" --seed 3 --frames 60 --size 640x360 --quiet
  fi
  dirs+=("$d")
done
cargo run -q -p glidepath-guidance --example sim_truth -- --mount 5 --noise "$noise" \
  --plot "$out/errors.png" "${dirs[@]}"
