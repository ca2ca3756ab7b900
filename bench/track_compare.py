#!/usr/bin/env python3
"""Compare glidepath's trackers with OpenCV's TrackerCSRT on the same sequences.

    python3 bench/track_compare.py --build [--trackers csrt,mosse] [--sim DIR ...]

Sequences: (b) synthetic moving-object sequences from bench/track_synth.py (generated into
bench/out/track/synth if missing), and (a) `glidepath sim` scenarios given with --sim
(scenario directories with frames/ and truth.csv; frames before the runway is visible are
skipped and the first visible truth box is the initial box).

For each sequence and tracker: OTB success curve (fraction of frames with IoU > t for t in
0..1, 101 thresholds) and its AUC, precision at 20 px (centre error), and frames per second
counting only the tracker's init/update calls, single-threaded (cv2.setNumThreads(1); ours
runs single-threaded). Prints a table with the ratios ours/OpenCV and writes
bench/out/track/success.png and bench/out/track/frames_*.png (truth green, ours red,
OpenCV blue).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "bench", "out", "track")
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
EXE = os.path.join(TARGET, "release", "examples", "track_seq")
THRESH = np.linspace(0, 1, 101)


def build():
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "glidepath-track", "--example", "track_seq"],
                   cwd=ROOT, check=True)


def list_frames(d):
    fd = os.path.abspath(os.path.join(d, "frames"))
    return [os.path.join(fd, f) for f in sorted(os.listdir(fd)) if f.lower().endswith((".png", ".jpg", ".jpeg"))]


def load_truth(d):
    """Returns {frame: (x, y, w, h)} for frames where the target is visible."""
    rows = list(csv.DictReader(open(os.path.join(d, "truth.csv"))))
    out = {}
    for r in rows:
        f = int(r["frame"])
        if "w" in r:
            out[f] = tuple(float(r[k]) for k in ("x", "y", "w", "h"))
        else:  # glidepath sim truth: x0,y0,x1,y1 and visible
            if int(float(r.get("visible", 1))) != 1:
                continue
            x0, y0, x1, y1 = (float(r[k]) for k in ("x0", "y0", "x1", "y1"))
            if x1 - x0 >= 2 and y1 - y0 >= 2:
                out[f] = (x0, y0, x1 - x0, y1 - y0)
    return out


def iou(a, b):
    ix = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    iy = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(ix, 0) * max(iy, 0)
    u = a[2] * a[3] + b[2] * b[3] - inter
    return inter / u if u > 0 and a[2] > 0 and b[2] > 0 else 0.0


def cerr(a, b):
    return float(np.hypot(a[0] + a[2] / 2 - b[0] - b[2] / 2, a[1] + a[3] / 2 - b[1] - b[3] / 2))


def metrics(boxes, truth, frames_used):
    ious, errs = [], []
    for f in frames_used[1:]:
        if f not in truth:
            continue
        b = boxes.get(f)
        if b is None or b[2] <= 0 or b[3] <= 0:
            ious.append(0.0)
            errs.append(1e9)
        else:
            ious.append(iou(b, truth[f]))
            errs.append(cerr(b, truth[f]))
    ious, errs = np.array(ious), np.array(errs)
    curve = np.array([(ious > t).mean() for t in THRESH])
    return dict(curve=curve, auc=float(curve.mean()), p20=float((errs <= 20).mean()), n=len(ious))


def run_ours(tracker, frames, start, init, tmp):
    # the driver reads a directory: link the used frames into one
    d = os.path.join(tmp, "frames")
    os.makedirs(d, exist_ok=True)
    for f in os.listdir(d):
        os.remove(os.path.join(d, f))
    for i, p in enumerate(frames):
        os.symlink(p, os.path.join(d, f"{i:06d}" + os.path.splitext(p)[1]))
    out = os.path.join(tmp, "boxes.csv")
    r = subprocess.run([EXE, d, ",".join(f"{v:.2f}" for v in init), tracker, out],
                       capture_output=True, text=True, env=dict(os.environ, RAYON_NUM_THREADS="1"))
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    info = json.loads(r.stdout.strip().splitlines()[-1])
    boxes, lost = {}, 0
    for row in csv.DictReader(open(out)):
        boxes[start + int(row["frame"])] = tuple(float(row[k]) for k in ("x", "y", "w", "h"))
        lost += int(row["lost"])
    return boxes, info["fps"], lost


def run_opencv(frames, start, init):
    cv2.setNumThreads(1)
    tr = cv2.TrackerCSRT_create()
    boxes, secs, lost = {}, 0.0, 0
    for i, p in enumerate(frames):
        img = cv2.imread(p)
        t0 = time.perf_counter()
        if i == 0:
            tr.init(img, tuple(int(round(v)) for v in init))
            b = init
        else:
            ok, b = tr.update(img)
            lost += int(not ok)
        secs += time.perf_counter() - t0
        boxes[start + i] = tuple(float(v) for v in b)
    return boxes, len(frames) / max(secs, 1e-9), lost


def draw(frames, start, truth, ours, cvb, path, picks=4):
    idx = np.linspace(1, len(frames) - 1, picks).astype(int)
    tiles = []
    for i in idx:
        img = cv2.imread(frames[i])
        f = start + i
        for boxes, col in ((truth, (0, 200, 0)), (cvb, (255, 80, 0)), (ours, (0, 0, 255))):
            b = boxes.get(f)
            if b is not None:
                cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[0] + b[2]), int(b[1] + b[3])), col, 2)
        cv2.putText(img, f"frame {f}", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (255, 255, 255), 2)
        scale = 480 / img.shape[0]
        tiles.append(cv2.resize(img, None, fx=scale, fy=scale))
    cv2.imwrite(path, np.hstack(tiles))


def sequences(args):
    synth = os.path.join(OUT, "synth")
    if not args.no_synth and (args.regen or not os.path.isdir(synth)):
        subprocess.run([sys.executable, os.path.join(ROOT, "bench", "track_synth.py"), synth], check=True)
    seqs = [] if args.no_synth else [("synth", os.path.join(synth, n)) for n in sorted(os.listdir(synth))]
    for d in args.sim or []:
        seqs.append(("sim", d))
    return seqs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", action="store_true", help="build the release driver first")
    ap.add_argument("--trackers", default="csrt,mosse")
    ap.add_argument("--sim", nargs="*", help="glidepath sim scenario directories")
    ap.add_argument("--regen", action="store_true", help="regenerate the synthetic sequences")
    ap.add_argument("--no-synth", action="store_true", help="only the --sim sequences")
    ap.add_argument("--max-frames", type=int, default=0)
    args = ap.parse_args()
    if args.build:
        build()
    os.makedirs(OUT, exist_ok=True)
    trackers = args.trackers.split(",")
    results = []
    tmp = os.path.join(OUT, "tmp")
    print(f"{'sequence':28s} {'tracker':8s} {'AUC':>6s} {'cvAUC':>6s} {'P@20':>5s} {'cvP20':>5s} "
          f"{'fps':>7s} {'cv fps':>7s} {'fps x':>6s} {'lost':>5s} {'cvlost':>6s}")
    for kind, d in sequences(args):
        frames = list_frames(d)
        truth = load_truth(d)
        if not truth:
            print(f"{d}: no visible truth, skipped")
            continue
        start = min(truth)
        frames = frames[start:]
        if args.max_frames:
            frames = frames[: args.max_frames]
        used = list(range(start, start + len(frames)))
        init = truth[start]
        cvb, cvfps, cvlost = run_opencv(frames, start, init)
        mc = metrics(cvb, truth, used)
        name = f"{kind}/{os.path.basename(os.path.normpath(d))}"
        for t in trackers:
            ob, fps, lost = run_ours(t, frames, start, init, tmp)
            mo = metrics(ob, truth, used)
            results.append(dict(kind=kind, name=name, tracker=t, ours=mo, cv=mc, fps=fps, cvfps=cvfps))
            print(f"{name:28s} {t:8s} {mo['auc']:6.3f} {mc['auc']:6.3f} {mo['p20']:5.2f} {mc['p20']:5.2f} "
                  f"{fps:7.1f} {cvfps:7.1f} {fps / cvfps:6.2f} {lost:5d} {cvlost:6d}")
            if t == trackers[0]:
                draw(frames, start, truth, ob, cvb, os.path.join(OUT, f"frames_{kind}_{os.path.basename(os.path.normpath(d))}.png"))
    print()
    print("summary (mean over sequences; fps ratio = geometric mean of per-sequence ratios)")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kinds = sorted(set(r["kind"] for r in results))
    fig, axes = plt.subplots(1, len(kinds), figsize=(6 * len(kinds), 4.5), squeeze=False)
    for ax, k in zip(axes[0], kinds):
        cvdone = False
        for t in trackers:
            rs = [r for r in results if r["kind"] == k and r["tracker"] == t]
            cur = np.mean([r["ours"]["curve"] for r in rs], 0)
            cvc = np.mean([r["cv"]["curve"] for r in rs], 0)
            auc, cvauc = float(cur.mean()), float(cvc.mean())
            p20 = np.mean([r["ours"]["p20"] for r in rs])
            cvp20 = np.mean([r["cv"]["p20"] for r in rs])
            ratio = float(np.exp(np.mean([np.log(r["fps"] / r["cvfps"]) for r in rs])))
            fps = np.mean([r["fps"] for r in rs])
            cvfps = np.mean([r["cvfps"] for r in rs])
            print(f"  {k:6s} {t:6s}: AUC {auc:.3f} vs OpenCV {cvauc:.3f} (x{auc / max(cvauc, 1e-9):.2f}); "
                  f"P@20 {p20:.3f} vs {cvp20:.3f}; fps {fps:.1f} vs {cvfps:.1f} (x{ratio:.2f}); {len(rs)} sequences")
            ax.plot(THRESH, cur, label=f"glidepath {t} [{auc:.3f}]")
            if not cvdone:
                ax.plot(THRESH, cvc, "k--", label=f"OpenCV CSRT [{cvauc:.3f}]")
                cvdone = True
        ax.set_title(f"success plot: {k} sequences")
        ax.set_xlabel("IoU threshold")
        ax.set_ylabel("success rate")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "success.png"), dpi=90)
    print(f"wrote {os.path.join(OUT, 'success.png')} and frames_*.png")


if __name__ == "__main__":
    main()
