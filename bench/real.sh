#!/usr/bin/env bash
# Real cockpit footage: glidepath and the OpenCV peer (bench/peer_opencv.py) on
# the real-cockpit development split, every frame a still detected on its own,
# scored against the truth boxes in the same call.
#
#   bench/real.sh DIR [--out OUTDIR] [--bin PATH] [--jobs N] [--split tune|holdout|all]
#                 [--limit N] [--count N] [--video] [--features sift|surf|both]
#                 [-- extra `glidepath run` flags]
#
# DIR holds the scenario folders (real_N/ with frames/, refs/, camera.json,
# truth.csv). Per scenario SCEN, one after the other on one thread each:
#   glidepath run DIR/SCEN --stills --quiet --threads 1 --out OUTDIR/SCEN/glidepath.csv
#   python3 bench/peer_opencv.py DIR/SCEN --stills --threads 1 --out OUTDIR/SCEN/opencv.csv
# (logs next to them), then bench/real_score.py prints the pooled and
# per-scenario tables (also OUTDIR/score.txt and OUTDIR/score.json) and the
# per-frame speed ratio of this run, and bench/real_worst.py draws the worst
# frames into OUTDIR/worst_frames.png.
#
# Options: --out (default target/real-bench), --bin (the glidepath binary,
# default target/release/glidepath, built in release when absent), --jobs
# (scenarios run at once, 1; each run stays on one thread), --split (tune =
# even positions of the scenarios in numeric order, holdout = odd ones; all by
# default, which reports both), --limit (only the first N scenarios of the
# split: OpenCV takes a second or more per 1920x1080 frame), --count
# (frames on the contact sheet, 12), --video (glidepath told the frames are a
# video, `[run] stills = false`, tracking between detections, instead of
# --stills, which is also its default for frames without a clock; OpenCV still
# detects on every frame), --features (the detector(s) of references and
# frames, `[features] kind` in the run's config; sift by default).
# Environment: GLIDEPATH_ARGS (split on spaces) replaces the default
# `--stills --config OUTDIR/no-cache.toml` (no reference cache is written into DIR), for example with a --config that stands in for it on a binary
# without the flag; the flags after `--` are added to it. PYTHON (python3).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
usage() { sed -n '\|^#   bench/real.sh|,/^#$/p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
data=""; out=""; bin=${GLIDEPATH:-}; jobs=1; split=all; limit=""; count=12; mode=--stills; video=0
features=sift
while (( $# )); do
  [[ $1 == --@(out|bin|jobs|split|limit|count|features) && $# -lt 2 ]] && { echo "real.sh: $1 needs a value" >&2; usage; }
  case $1 in
    --out) out=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --split) split=$2; shift 2 ;;
    --limit) limit=$2; shift 2 ;;
    --count) count=$2; shift 2 ;;
    --features) features=$2; shift 2 ;;
    --video) video=1; shift ;;
    --) shift; break ;;
    -h|--help) usage ;;
    -*) echo "real.sh: unknown option $1" >&2; usage ;;
    *) [[ -z $data ]] || { echo "real.sh: one DIR only ($data, $1)" >&2; usage; }; data=$1; shift ;;
  esac
done
[[ -n $data ]] || { echo "real.sh: DIR (the real-cockpit development split) is required" >&2; usage; }
if [[ ! -d $data ]]; then
  echo "real.sh: $data: no such directory; DIR must be the real-cockpit development split" \
    "(folders real_N/ with frames/, refs/, camera.json, truth.csv)" >&2
  exit 1
fi
data=$(cd "$data" && pwd)
case $split in tune|holdout|all) ;; *) echo "real.sh: --split is tune, holdout or all" >&2; exit 2 ;; esac
case $features in sift|surf|both) ;; *) echo "real.sh: --features is sift, surf or both" >&2; exit 2 ;; esac
out=${out:-${CARGO_TARGET_DIR:-$root/target}/real-bench}
python=${PYTHON:-python3}
if [[ -z $bin ]]; then
  bin=${CARGO_TARGET_DIR:-$root/target}/release/glidepath
  if [[ ! -x $bin ]]; then
    echo "building $bin" >&2
    (cd "$root" && cargo build --release -q -p glidepath-cli)
  fi
fi
[[ -x $bin ]] || { echo "real.sh: $bin: no glidepath binary" >&2; exit 1; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
"$python" -c 'import cv2; cv2.SIFT_create()' 2>/dev/null || {
  echo "real.sh: the OpenCV peer needs OpenCV with SIFT: $python -m pip install opencv-contrib-python-headless" >&2
  exit 1
}
# The data folder stays read-only: by default the runs write no reference cache
# (refs/.glidepath-cache) into it.
mkdir -p "$out"
printf '[sift]\ncache = false\n' >"$out/no-cache.toml"
# Written only when asked, so a binary older than the key still runs the default.
[[ $features == sift ]] || printf '[features]\nkind = "%s"\n' "$features" >>"$out/no-cache.toml"
config=$out/no-cache.toml
if (( video )); then
  mode=""; config=$out/video.toml
  printf '[sift]\ncache = false\n[run]\nstills = false\n' >"$config"
  [[ $features == sift ]] || printf '[features]\nkind = "%s"\n' "$features" >>"$config"
fi
# The glidepath flags reach the workers through the environment (one per line).
read -r -a flags <<<"${GLIDEPATH_ARGS-$mode --config $config}"
flags+=("$@")
RUN_FLAGS=""; (( ${#flags[@]} )) && RUN_FLAGS=$(printf '%s\n' "${flags[@]}")
if grep -qx -- --stills <<<"$RUN_FLAGS" && ! "$bin" run --help 2>/dev/null | grep -q -- '--stills'; then
  echo "real.sh: $bin has no \`run --stills\`; set GLIDEPATH_ARGS to flags that stand in for it" \
    "(e.g. GLIDEPATH_ARGS='--config stills.toml' with [track] tracker = \"none\", planar = false," \
    "refine_every = 1 and [detect] max_frame_width = 1920)" >&2
  exit 1
fi
lim=(); [[ -n $limit ]] && lim=(--limit "$limit")
scenarios=$("$python" "$root/bench/real_score.py" "$data" --list --split "$split" "${lim[@]}")
[[ -n $scenarios ]] || { echo "real.sh: no scenario (folder with truth.csv) in $data" >&2; exit 1; }
mkdir -p "$out"
one() {
  local name=$1 sc=$data/$1 dst=$out/$1
  mkdir -p "$dst"
  rm -f "$dst/glidepath.csv" "$dst/opencv.csv"
  local flags=(); [[ -n $RUN_FLAGS ]] && mapfile -t flags <<<"$RUN_FLAGS"
  "$bin" run "$sc" --quiet --threads 1 "${flags[@]}" --out "$dst/glidepath.csv" >"$dst/glidepath.log" 2>&1 \
    || { echo "FAILED: $name glidepath (see $dst/glidepath.log)" >&2; return 1; }
  "$python" "$root/bench/peer_opencv.py" "$sc" --stills --threads 1 --out "$dst/opencv.csv" \
    >"$dst/opencv.log" 2>&1 || { echo "FAILED: $name opencv (see $dst/opencv.log)" >&2; return 1; }
  local gp cv
  gp=$(grep -o 'ms/frame mean [0-9.]*' "$dst/glidepath.log" | grep -o '[0-9.]*$' || true)
  cv=$(grep -o '"ms_mean": [0-9.]*' "$dst/opencv.log" | grep -o '[0-9.]*$' || true)
  printf '%s: ms/frame glidepath %.0f, opencv %.0f\n' "$name" "${gp:-0}" "${cv:-0}" >&2
}
export -f one; export bin data out root python RUN_FLAGS
n=$(wc -l <<<"$scenarios")
echo "$n scenarios ($split), $jobs at once; glidepath run flags: $(tr '\n' ' ' <<<"$RUN_FLAGS")" >&2
start=$(date +%s.%N)
failed=0
xargs -P "$jobs" -I{} bash -c 'one "$@"' _ {} <<<"$scenarios" || failed=1
end=$(date +%s.%N)
echo "wall time $(echo "$end - $start" | bc) s for $n scenarios" >&2
"$python" "$root/bench/real_score.py" "$data" "$out" --split "$split" "${lim[@]}" --json "$out/score.json" \
  | tee "$out/score.txt"
"$python" - "$out/score.json" <<'EOF' | tee -a "$out/score.txt"
import json, sys
rep = json.load(open(sys.argv[1]))
p = rep["pooled"].get("all") or next(iter(rep["pooled"].values()))
gp, cv = p["glidepath"]["ms_mean"], p["opencv"]["ms_mean"]
if gp > 0:
    print(f"\nper-frame speed ratio, this run: opencv {cv:.1f} ms / glidepath {gp:.1f} ms = {cv / gp:.2f}x"
          f" over {p['glidepath']['frames']} frames")
EOF
"$python" "$root/bench/real_worst.py" "$data" "$out" --pictures "$out" --split "$split" "${lim[@]}" --count "$count"
exit $failed
