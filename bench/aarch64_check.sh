#!/usr/bin/env bash
# Portability check for the companion computers' architecture: builds glidepath
# for aarch64-unknown-linux-gnu (Jetson, Raspberry Pi 4/5), runs it under
# qemu-user on a scenario, and compares it with the native x86_64 build: frame
# by frame, against the truth when the scenario has one, and the final
# decision (the exit status). Speed under qemu means nothing; this checks the
# portable kernels that run on aarch64 (no AVX2/AVX-512 there).
#
#   bench/aarch64_check.sh SCENARIO [OUT_DIR]
#
# Needs (installed when missing, Debian/Ubuntu): rustup target
# aarch64-unknown-linux-gnu, g++-aarch64-linux-gnu, qemu-user.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
scenario=${1:?usage: bench/aarch64_check.sh SCENARIO [OUT_DIR]}
out=${2:-$root/bench/out/aarch64}
mkdir -p "$out"
rustup target list --installed | grep -q aarch64-unknown-linux-gnu \
  || rustup target add aarch64-unknown-linux-gnu
command -v aarch64-linux-gnu-g++ >/dev/null && command -v qemu-aarch64 >/dev/null \
  || apt-get install -y -q g++-aarch64-linux-gnu qemu-user >/dev/null
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
target=${CARGO_TARGET_DIR:-$root/target}
(cd "$root" && cargo build --release -q -p glidepath-cli \
  && cargo build --release -q -p glidepath-cli --target aarch64-unknown-linux-gnu)
"$target/release/glidepath" run "$scenario" --out "$out/x86_64.csv" --threads 1 --quiet
qemu-aarch64 -L /usr/aarch64-linux-gnu "$target/aarch64-unknown-linux-gnu/release/glidepath" \
  run "$scenario" --out "$out/aarch64.csv" --threads 1 --quiet
python3 - "$out/x86_64.csv" "$out/aarch64.csv" "$scenario/truth.csv" <<'PY'
import csv, os, sys
a, b = (list(csv.DictReader(open(p))) for p in sys.argv[1:3])
if len(a) != len(b):
    sys.exit(f"frame counts differ: {len(a)} x86_64, {len(b)} aarch64")
box = lambda r: [float(r[k]) for k in ("x0", "y0", "x1", "y1")]
def same(x, y):
    if x["detected"] != y["detected"] or x["decision"] != y["decision"]:
        return False
    return all(abs(p - q) <= 0.5 for p, q in zip(box(x), box(y)))
n = sum(same(x, y) for x, y in zip(a, b))
print(f"{n} of {len(a)} frames: same detection, decision and box (within 0.5 px)")
# Floating-point sums in other orders (AVX2/FMA kernels against portable
# ones) move a keypoint now and then; a marginal detection can then go the
# other way and the runs part. So the check that matters is against the truth.
def iou(p, q):
    iw = max(0.0, min(p[2], q[2]) - max(p[0], q[0]))
    ih = max(0.0, min(p[3], q[3]) - max(p[1], q[1]))
    u = (p[2] - p[0]) * (p[3] - p[1]) + (q[2] - q[0]) * (q[3] - q[1]) - iw * ih
    return iw * ih / u if u > 0 else 0.0
if os.path.exists(sys.argv[3]):
    truth = list(csv.DictReader(open(sys.argv[3])))
    for name, rows in (("x86_64", a), ("aarch64", b)):
        cls = loc = 0
        for t, r in zip(truth, rows):
            vis, det = t["visible"] == "1", r["detected"] == "1"
            cls += vis == det
            loc += (not vis and not det) or (vis and det and iou(box(t), box(r)) >= 0.5)
        print(f"{name:8} class {100 * cls / len(truth):5.1f} %  located {100 * loc / len(truth):5.1f} %")
print(f"final decision: x86_64 {a[-1]['decision']}, aarch64 {b[-1]['decision']}")
sys.exit(0 if a[-1]["decision"] == b[-1]["decision"] else 1)
PY
