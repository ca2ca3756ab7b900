#!/usr/bin/env bash
# glidepath-video tests need ffmpeg (with libx264) as an independent encoder/decoder.
set -euo pipefail
if ! command -v ffmpeg >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >/dev/null
  apt-get install -y -q --no-install-recommends ffmpeg >/dev/null
fi
encoders=$(ffmpeg -hide_banner -encoders 2>/dev/null || true)
grep -q libx264 <<<"$encoders" || { echo "ffmpeg has no libx264 encoder" >&2; exit 1; }
ffmpeg -version 2>/dev/null | sed -n 1p
