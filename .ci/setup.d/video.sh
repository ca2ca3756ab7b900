#!/usr/bin/env bash
# glidepath-video tests need ffmpeg (with libx264) as an independent encoder/decoder;
# nasm lets the openh264 crate build OpenH264's x86 SIMD assembly (about 2x faster
# decoding; without it the build silently falls back to plain C).
set -euo pipefail
missing=()
command -v ffmpeg >/dev/null 2>&1 || missing+=(ffmpeg)
command -v nasm >/dev/null 2>&1 || missing+=(nasm)
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >/dev/null
  apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi
encoders=$(ffmpeg -hide_banner -encoders 2>/dev/null || true)
grep -q libx264 <<<"$encoders" || { echo "ffmpeg has no libx264 encoder" >&2; exit 1; }
ffmpeg -version 2>/dev/null | sed -n 1p
