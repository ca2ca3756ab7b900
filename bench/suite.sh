#!/usr/bin/env bash
# The monitor benchmark (issue 6): render the simulator suite once, run
# glidepath on every scenario, and print the evaluation tables.
#
#   bench/suite.sh [SUITE_DIR] [OUT_DIR] [-- extra `glidepath run` flags]
#
# Environment: SIZE (640x360), FRAMES (200: 40 s at 5 fps, a realistic approach speed), GLIDEPATH (the binary; built in
# release by default), JOBS (scenarios run at once, 1), THREADS (per run, 1), GLIDEPATH_DATA or
# GLIDEPATH_SIM_TEXTURES (the real texture tiles; procedural without them, bench/sim_textures.sh).
# The suite is rendered only when SUITE_DIR has no scenarios yet, so repeated
# runs compare the monitor on the same frames.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
suite=${1:-$root/bench/out/suite}
out=${2:-$root/bench/out/suite-results}
shift $(( $# >= 2 ? 2 : $# )) || true
[[ ${1:-} == -- ]] && shift
size=${SIZE:-640x360}
frames=${FRAMES:-200}
jobs=${JOBS:-1}
threads=${THREADS:-1}
if [[ -z ${GLIDEPATH:-} ]]; then
  (cd "$root" && cargo build --release -q -p glidepath-cli)
  GLIDEPATH=${CARGO_TARGET_DIR:-$root/target}/release/glidepath
fi
source "$(dirname "${BASH_SOURCE[0]}")/sim_textures.sh"
if ! ls "$suite"/*/truth.csv >/dev/null 2>&1; then
  echo "rendering the suite ($size, $frames frames) into $suite" >&2
  "$GLIDEPATH" sim --suite "$suite" --size "$size" --frames "$frames"
fi
mkdir -p "$out"
run_one() {
  local sc=$1 name; name=$(basename "$sc")
  mkdir -p "$out/$name"
  ln -sf "$(cd "$sc" && pwd)/truth.csv" "$out/$name/truth.csv"
  ln -sf "$(cd "$sc" && pwd)/scenario.json" "$out/$name/scenario.json"
  "$GLIDEPATH" run "$sc" --out "$out/$name/results.csv" --threads "$threads" "${@:2}" \
    >"$out/$name/run.log" 2>&1 || { echo "FAILED: $name (see $out/$name/run.log)" >&2; return 1; }
  echo "$name: $(grep -m1 -i 'decision' "$out/$name/run.log" | tr -s ' ' || true)" >&2
}
export -f run_one; export GLIDEPATH out threads
start=$(date +%s.%N)
scenarios=$(for d in "$suite"/*/; do if [[ -f $d/truth.csv ]]; then echo "${d%/}"; fi; done)
echo "$scenarios" | xargs -P "$jobs" -I{} bash -c 'run_one "$@"' _ {} "$@"
end=$(date +%s.%N)
echo "wall time $(echo "$end - $start" | bc) s for $(echo "$scenarios" | wc -l) scenarios" >&2
"$GLIDEPATH" eval "$out" --plot "$out/accuracy.png"
