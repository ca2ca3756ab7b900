#!/usr/bin/env bash
# Generalisation check: approaches on 28 worlds outside the suite (other
# runways, airfields and landscapes; the weather and profile vary, fog and
# night included), rendered once and run with the default settings. Nothing
# in glidepath was tuned on them.
#
#   bench/worlds.sh [WORLDS_DIR] [OUT_DIR] [-- extra `glidepath run` flags]
#
# Environment: GLIDEPATH (the binary; built in release by default), JOBS (2),
# GLIDEPATH_DATA or GLIDEPATH_SIM_TEXTURES (the real texture tiles; procedural
# without them, bench/sim_textures.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
worlds=${1:-$root/bench/out/worlds}
out=${2:-$root/bench/out/worlds-results}
shift $(( $# >= 2 ? 2 : $# )) || true
[[ ${1:-} == -- ]] && shift
# Extra run flags reach the workers through the environment (one per line).
RUN_FLAGS=$(printf '%s\n' "$@")
jobs=${JOBS:-2}
if [[ -z ${GLIDEPATH:-} ]]; then
  (cd "$root" && cargo build --release -q -p glidepath-cli)
  GLIDEPATH=${CARGO_TARGET_DIR:-$root/target}/release/glidepath
fi
# seed profile weather (the seed also seeds the world)
list="101 nominal clear
102 crosswind haze
103 off-track rain
104 nominal fog
105 crosswind dusk
106 off-track night
107 nominal rain
108 crosswind clear
109 turn-onto-final haze
110 nominal night
111 off-track clear
112 crosswind rain
201 crosswind night
202 nominal dusk
203 off-track haze
204 crosswind fog
205 nominal haze
206 off-track dusk
207 crosswind rain
208 nominal clear
209 turn-onto-final clear
210 crosswind dusk
211 nominal rain
212 off-track rain
213 crosswind haze
214 nominal dusk
215 crosswind clear
216 off-track night"
source "$(dirname "${BASH_SOURCE[0]}")/sim_textures.sh"
one() {
  local seed=$1 profile=$2 weather=$3 name sc
  name=w${seed}_${profile}_${weather}
  sc=$worlds/$name
  if [[ ! -f $sc/truth.csv ]]; then
    "$GLIDEPATH" sim "$sc" --seed "$seed" --profile "$profile" --weather "$weather" \
      --frames 200 --fps 5 --size 640x360 --refs -q >/dev/null
  fi
  mkdir -p "$out/$name"
  ln -sf "$(cd "$sc" && pwd)/truth.csv" "$out/$name/truth.csv"
  ln -sf "$(cd "$sc" && pwd)/scenario.json" "$out/$name/scenario.json"
  local flags=(); [[ -n $RUN_FLAGS ]] && mapfile -t flags <<<"$RUN_FLAGS"
  "$GLIDEPATH" run "$sc" --out "$out/$name/results.csv" --threads 1 "${flags[@]}" >"$out/$name/run.log" 2>&1 \
    || { echo "FAILED: $name (see $out/$name/run.log)" >&2; return 1; }
  echo "$name: $(grep -m1 -i 'decision' "$out/$name/run.log" | tr -s ' ' || true)" >&2
}
export -f one; export GLIDEPATH worlds out RUN_FLAGS
mkdir -p "$worlds" "$out"
echo "$list" | xargs -P "$jobs" -L 1 bash -c 'one "$@"' _
"$GLIDEPATH" eval "$out" --plot "$out/accuracy.png"
