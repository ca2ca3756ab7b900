#!/usr/bin/env python3
"""Score runway detections on the real-cockpit development split.

The split's frames are independent stills, each with one axis-aligned truth box
(truth.csv) and no distance, so every frame counts alike. For each scenario
SCEN of DATA_DIR the results of every method are read from
RESULTS_DIR/SCEN/METHOD.csv (the results.csv columns of FORMATS.md: frame,
detected, x0, y0, x1, y1, ms, ...). Per frame:

  class     detected == visible
  located   visible and IoU >= 0.5 with the truth box, or not visible and not
            detected
  IoU       of the reported box with the truth box (0 when nothing is reported)
  false box a reported box with IoU < 0.3, or any box on a frame without a
            runway

Pooled over all frames: class %, located %, mean IoU over the visible frames,
false-box % (of all frames) and the mean of the `ms` column. A truth frame
with no row in a results file counts as "nothing reported" and is named on
stderr. Only scenarios for which every method has a results file are scored,
so all methods are pooled over the same frames; those with some of the files
are named, those with none (not run) are passed over.

For the first method (glidepath by default) the frames it fails to locate are
split by cause: "no detection" (a runway in view, no box) and "wrong box" (a
box with IoU < 0.5, or a box where there is no runway).

Splits: the scenarios of DATA_DIR sorted by their numeric suffix; even
positions (0, 2, 4, ...) are "tune", odd ones "holdout". The split is fixed by
the whole of DATA_DIR, so it does not move when only some scenarios were run.

Usage: real_score.py DATA_DIR RESULTS_DIR [--methods glidepath,opencv]
                     [--split tune|holdout|all] [--limit N] [--json OUT]
       real_score.py DATA_DIR --list [--split ...] [--limit N]
                     (print the scenario names, one a line, and stop)
"""

import argparse
import csv
import json
import math
import os
import re
import sys

LOCATED_IOU = 0.5
FALSE_BOX_IOU = 0.3
SPLITS = ("tune", "holdout")


def numeric_key(name):
    """Sort key: the trailing number of a scenario name (real_7 < real_12), then the name."""
    m = re.search(r"(\d+)$", name)
    return (int(m.group(1)) if m else math.inf, name)


def scenario_names(data_dir):
    """The scenario folders of data_dir (those with a truth.csv), in numeric order."""
    names = [n for n in os.listdir(data_dir) if os.path.isfile(os.path.join(data_dir, n, "truth.csv"))]
    return sorted(names, key=numeric_key)


def split_of(data_dir):
    """Maps every scenario of data_dir to "tune" (even position) or "holdout" (odd)."""
    return {n: SPLITS[i % 2] for i, n in enumerate(scenario_names(data_dir))}


def select(data_dir, split="all", limit=None):
    """The scenario names of one split (or all), in numeric order, at most `limit` of them."""
    splits = split_of(data_dir)
    names = [n for n in splits if split == "all" or splits[n] == split]
    return names[:limit] if limit else names


def _box(row):
    vals = [float(row[k]) for k in ("x0", "y0", "x1", "y1")]
    if all(v == -1 for v in vals):
        return None
    return tuple(vals)


def _flag(text):
    return text.strip().lower() in ("1", "true")


def read_truth(path):
    """truth.csv -> {frame: (visible, box or None)}."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        return {int(r["frame"]): (_flag(r["visible"]), _box(r)) for r in csv.DictReader(f)}


def read_results(path):
    """results.csv -> {frame: (box or None, ms)}; a box counts only when `detected` is set."""
    out = {}
    with open(path, newline="", encoding="utf-8-sig") as f:
        for r in csv.DictReader(f):
            box = _box(r) if _flag(r["detected"]) else None
            out[int(r["frame"])] = (box, float(r["ms"]))
    return out


def iou(a, b):
    """Intersection over union of two (x0, y0, x1, y1) boxes; 0 when either is None."""
    if a is None or b is None:
        return 0.0
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def score_frame(visible, truth_box, box):
    """The per-frame figures of one method's box (None = nothing reported) against the truth."""
    detected = box is not None
    v = iou(box, truth_box) if visible else 0.0
    located = (visible and v >= LOCATED_IOU) or (not visible and not detected)
    cause = None
    if not located:
        cause = "no detection" if not detected else "wrong box"
    return {
        "detected": detected,
        "class": detected == visible,
        "located": located,
        "iou": v,
        "false_box": detected and (not visible or v < FALSE_BOX_IOU),
        "cause": cause,
        "box": list(box) if box else None,
    }


def score_scenario(data_dir, results_dir, name, methods):
    """Scores one scenario: a list of per-frame records (truth plus one entry per method).

    Returns None when a method has no results file for it."""
    truth = read_truth(os.path.join(data_dir, name, "truth.csv"))
    results = {}
    for m in methods:
        path = os.path.join(results_dir, name, m + ".csv")
        if not os.path.isfile(path):
            return None
        results[m] = read_results(path)
        missing = sorted(set(truth) - set(results[m]))
        if missing:
            print(f"{name}/{m}.csv: no row for frame(s) {missing} (counted as nothing reported)", file=sys.stderr)
    frames = []
    for fr in sorted(truth):
        visible, tbox = truth[fr]
        rec = {"scenario": name, "frame": fr, "visible": visible, "truth": list(tbox) if tbox else None}
        for m in methods:
            box, ms = results[m].get(fr, (None, None))
            rec[m] = score_frame(visible, tbox, box)
            rec[m]["ms"] = ms
        frames.append(rec)
    return frames


def score_all(data_dir, results_dir, methods, names):
    """Scores the named scenarios that have results.

    Returns ({scenario: frames}, [scenarios with results from only some methods]); scenarios
    with no results at all (not run) are left out silently."""
    scored, skipped = {}, []
    for n in names:
        have = [os.path.isfile(os.path.join(results_dir, n, m + ".csv")) for m in methods]
        if not any(have):
            continue
        frames = score_scenario(data_dir, results_dir, n, methods)
        if frames is None:
            skipped.append(n)
        else:
            scored[n] = frames
    return scored, skipped


def pooled(frames, method):
    """Pooled figures of one method over a list of per-frame records."""
    n = len(frames)
    vis = [f for f in frames if f["visible"]]
    ms = [f[method]["ms"] for f in frames if f[method]["ms"] is not None]

    def pct(key):
        return 100.0 * sum(f[method][key] for f in frames) / n if n else 0.0

    return {
        "frames": n,
        "visible": len(vis),
        "class_pct": pct("class"),
        "located_pct": pct("located"),
        "located": sum(f[method]["located"] for f in frames),
        "mean_iou_visible": sum(f[method]["iou"] for f in vis) / len(vis) if vis else 0.0,
        "false_box_pct": pct("false_box"),
        "no_detection": sum(f[method]["cause"] == "no detection" for f in frames),
        "wrong_box": sum(f[method]["cause"] == "wrong box" for f in frames),
        "ms_mean": sum(ms) / len(ms) if ms else 0.0,
    }


def report(scored, splits, methods, split):
    """Builds the machine-readable report: pooled figures per split and method, per-scenario rows."""
    groups = [s for s in SPLITS if split in ("all", s)] + (["all"] if split == "all" else [])
    pooled_out = {}
    for g in groups:
        names = [n for n in scored if g == "all" or splits[n] == g]
        frames = [f for n in names for f in scored[n]]
        pooled_out[g] = {"scenarios": len(names), **{m: pooled(frames, m) for m in methods}}
    scenarios = [{"scenario": n, "split": splits[n], "frames": len(fr), **{m: pooled(fr, m) for m in methods}}
                 for n, fr in scored.items()]
    return {"methods": methods, "split": split, "pooled": pooled_out, "scenarios": scenarios,
            "frames": [f for fr in scored.values() for f in fr]}


def print_report(rep, skipped, out=sys.stdout):
    """The text tables: pooled figures side by side for each split, speed ratio, per-scenario table."""
    methods = rep["methods"]
    first = methods[0]
    cw = max(12, 2 + max(len(m) for m in methods))  # column width of the side-by-side figures
    rows = [("class %", "class_pct", "{:.1f}"), ("located %", "located_pct", "{:.1f}"),
            ("mean IoU (visible)", "mean_iou_visible", "{:.3f}"), ("false box %", "false_box_pct", "{:.1f}"),
            ("ms mean", "ms_mean", "{:.1f}")]
    for g, p in rep["pooled"].items():
        n = p[first]["frames"]
        if n == 0:
            print(f"\n{g}: no scenario scored", file=out)
            continue
        print(f"\n{g}: {p['scenarios']} scenarios, {n} frames ({p[first]['visible']} with a runway)", file=out)
        print(f"  {'':<20}" + "".join(f"{m:>{cw}}" for m in methods), file=out)
        for label, key, fmt in rows:
            print(f"  {label:<20}" + "".join(f"{fmt.format(p[m][key]):>{cw}}" for m in methods), file=out)
        print(f"  {first} not located: {p[first]['no_detection']} no detection, "
              f"{p[first]['wrong_box']} wrong box", file=out)
        base = p[first]["ms_mean"]
        for m in methods[1:]:
            if base > 0:
                print(f"  speed: {m} ms mean / {first} ms mean = {p[m]['ms_mean'] / base:.2f}x", file=out)
    print("\nper scenario (located = frames with the runway boxed at IoU >= 0.5, or rightly empty)", file=out)
    head = f"  {'scenario':<12}{'split':<9}{'frames':>6}" + "".join(f"{'loc ' + m:>{cw + 4}}" for m in methods)
    head += f"{'no detection':>14}{'wrong box':>11}"
    print(head, file=out)
    for s in rep["scenarios"]:
        line = f"  {s['scenario']:<12}{s['split']:<9}{s['frames']:>6}"
        line += "".join(f"{str(s[m]['located']) + '/' + str(s['frames']):>{cw - 1}}{s[m]['located_pct']:>4.0f}%"
                        for m in methods)
        line += f"{s[first]['no_detection']:>14}{s[first]['wrong_box']:>11}"
        print(line, file=out)
    print(f"  (failure causes are {first}'s)", file=out)
    if skipped:
        print(f"\nnot scored (some method's results file is missing): {' '.join(skipped)}", file=out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data_dir", help="the real-cockpit development split (scenario folders with truth.csv)")
    ap.add_argument("results_dir", nargs="?", help="RESULTS_DIR/SCENARIO/METHOD.csv for every method")
    ap.add_argument("--methods", default="glidepath,opencv",
                    help="comma-separated method names, the file stems of the results (first: failure causes, "
                         "speed-ratio base)")
    ap.add_argument("--split", choices=("tune", "holdout", "all"), default="all")
    ap.add_argument("--limit", type=int, help="only the first N scenarios of the split (numeric order)")
    ap.add_argument("--json", metavar="OUT", help="also write the figures (pooled, per scenario, per frame) here")
    ap.add_argument("--list", action="store_true", help="print the selected scenario names and stop")
    args = ap.parse_args()
    if not os.path.isdir(args.data_dir):
        sys.exit(f"real_score.py: {args.data_dir}: no such directory (the real-cockpit development split)")
    names = select(args.data_dir, args.split, args.limit)
    if args.list:
        print("\n".join(names))
        return
    if not args.results_dir:
        ap.error("RESULTS_DIR is required (unless --list)")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    scored, skipped = score_all(args.data_dir, args.results_dir, methods, names)
    if not scored:
        sys.exit(f"real_score.py: no scenario of {args.results_dir} has results for all of {', '.join(methods)}")
    rep = report(scored, split_of(args.data_dir), methods, args.split)
    rep["skipped"] = skipped
    print_report(rep, skipped)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rep, f, indent=1)


if __name__ == "__main__":
    main()
