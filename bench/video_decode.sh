#!/usr/bin/env bash
# Decode speed of glidepath-video at 1280x720 against OpenCV (FFmpeg) on the same files.
# Usage: bash bench/video_decode.sh [SECONDS]   (needs ffmpeg and opencv-contrib-python-headless)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-10}
out=bench/out/video
mkdir -p "$out"
# A libx264 file (High profile, B-frames) like a user's recording, and a baseline one.
ffmpeg -hide_banner -loglevel error -y -f lavfi -i "testsrc2=size=1280x720:rate=30" -t "$secs" \
  -c:v libx264 -preset fast -crf 20 -pix_fmt yuv420p "$out/x264_high_720p.mp4"
ffmpeg -hide_banner -loglevel error -y -f lavfi -i "testsrc2=size=1280x720:rate=30" -t "$secs" \
  -c:v libx264 -profile:v baseline -preset fast -crf 20 -pix_fmt yuv420p "$out/x264_baseline_720p.mp4"
cargo build -q --profile test -p glidepath-video --example decode_bench
bin="${CARGO_TARGET_DIR:-target}/debug/examples/decode_bench"
for f in "$out/x264_high_720p.mp4" "$out/x264_baseline_720p.mp4"; do
  echo "== $f"
  ours=$("$bin" "$f" 3 | tee /dev/stderr | awk '/^decode/ {for(i=1;i<=NF;i++) if ($i=="fps") print $(i-1)}')
  peer=$(python3 bench/video_decode.py "$f" 3 | tee /dev/stderr | awk '{for(i=1;i<=NF;i++) if ($i=="fps") print $(i-1)}')
  python3 -c "print(f'ratio glidepath/opencv decode fps: {$ours/$peer:.2f}')"
done
