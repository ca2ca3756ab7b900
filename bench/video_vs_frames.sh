#!/usr/bin/env bash
# Does `glidepath run` give the same results on an MP4 of a scenario as on its image frames?
# Makes (or takes) a scenario with frames/, encodes the frames with ffmpeg/libx264 into a copy of
# the scenario that holds video.mp4 instead, runs the monitor on both and compares per frame.
# Usage: bash bench/video_vs_frames.sh [SCENARIO_DIR] [CRF]
#   GLIDEPATH=path/to/glidepath (default: target/release/glidepath, built if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
out=bench/out/video_vs_frames
mkdir -p "$out"
G=${GLIDEPATH:-${CARGO_TARGET_DIR:-target}/release/glidepath}
[ -x "$G" ] || cargo build -q --release -p glidepath-cli
source bench/sim_textures.sh
crf=${2:-18}
if [ -n "${1:-}" ]; then
  sc=$1
else
  sc=$out/sim_png
  [ -d "$sc/frames" ] || "$G" sim "$sc" --frames 80 --fps 5 --size 1280x720 --png --seed 3 --quiet
fi
fps=$(python3 - "$sc" <<'PY'
import csv, sys, os
p = os.path.join(sys.argv[1], "telemetry.csv")
t = [float(r["time_s"]) for r in csv.DictReader(open(p))] if os.path.exists(p) else []
print(round((len(t) - 1) / (t[-1] - t[0]), 6) if len(t) > 1 else 5)
PY
)
t0=$(python3 -c "import csv,sys;r=next(csv.DictReader(open('$sc/telemetry.csv')));print(r['time_s'])" 2>/dev/null || echo 0)
mp=$out/as_mp4_crf$crf
rm -rf "$mp"; mkdir -p "$mp"
for f in camera.json runway.json telemetry.csv scenario.json truth.csv; do [ -e "$sc/$f" ] && cp "$sc/$f" "$mp/"; done
cp -r "$sc/refs" "$mp/refs"
first=$(ls "$sc/frames" | head -1); ext=${first##*.}
ffmpeg -hide_banner -loglevel error -y -framerate "$fps" -i "$sc/frames/%06d.$ext" \
  -c:v libx264 -preset medium -crf "$crf" -pix_fmt yuv420p -output_ts_offset "$t0" "$mp/video.mp4"
echo "scenario $sc: $(ls "$sc/frames" | wc -l) frames at $fps fps from t=$t0 s; video.mp4 (libx264 CRF $crf) $(du -h "$mp/video.mp4" | cut -f1)"
"$G" run "$sc" --out "$out/res_frames.csv" --quiet --summary-json "$out/sum_frames.json"
"$G" run "$mp" --out "$out/res_mp4.csv" --quiet --summary-json "$out/sum_mp4.json"
python3 - "$out/res_frames.csv" "$out/res_mp4.csv" <<'PY'
import csv, sys
a = {int(r["frame"]): r for r in csv.DictReader(open(sys.argv[1]))}
b = {int(r["frame"]): r for r in csv.DictReader(open(sys.argv[2]))}
frames = sorted(set(a) | set(b))
def box(r):
    v = [float(r[k]) for k in ("x0", "y0", "x1", "y1")]
    return None if v[0] < 0 else v
def iou(p, q):
    ix = max(0, min(p[2], q[2]) - max(p[0], q[0])); iy = max(0, min(p[3], q[3]) - max(p[1], q[1]))
    u = (p[2]-p[0])*(p[3]-p[1]) + (q[2]-q[0])*(q[3]-q[1]) - ix*iy
    return ix*iy/u if u > 0 else 0
both = [f for f in frames if f in a and f in b]
det = sum(a[f]["detected"] == b[f]["detected"] for f in both)
dec = sum(a[f]["decision"] == b[f]["decision"] for f in both)
ious = [iou(box(a[f]), box(b[f])) for f in both if box(a[f]) and box(b[f])]
ious.sort()
print(f"frames: {len(a)} from images, {len(b)} from MP4")
print(f"detected agrees on {det}/{len(both)} frames; decision agrees on {dec}/{len(both)}")
if ious:
    print(f"box IoU images vs MP4 where both detected ({len(ious)} frames): mean {sum(ious)/len(ious):.3f}, min {ious[0]:.3f}, median {ious[len(ious)//2]:.3f}")
fa, fb = a[max(a)]["decision"], b[max(b)]["decision"]
print(f"final decision: images {fa}, MP4 {fb}")
PY
if [ -e "$sc/truth.csv" ]; then
  table() { sed -n '/^Per scenario/,/^Vision-only/p' | sed '/^Vision-only/d;/^$/d'; }
  echo "--- eval, images:"; "$G" eval "$sc" --results "$out/res_frames.csv" | table || true
  echo "--- eval, MP4:"; "$G" eval "$mp" --results "$out/res_mp4.csv" | table || true
fi
