#!/usr/bin/env python3
"""Simulate an approach, run the monitor on it frame by frame, score it and
plot it.

    pip install ./python matplotlib
    python3 examples/python/approach.py                     # a nominal approach
    python3 examples/python/approach.py --profile off-track # one that must ABORT
    python3 examples/python/approach.py --scenario my_approach --out plot.png

Without --scenario it renders a new one (640x360, 200 frames at 5 fps, with
references) into a temporary directory; --keep DIR keeps it there instead.
The plot shows, per frame, the distance to the landing point, where the
runway box is against the static point, the decision counter, the decision,
and the class and located accuracy per distance bin.
"""

import argparse
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import glidepath  # noqa: E402

COLOURS = {"LAND": "tab:green", "ABORT": "tab:red", "STANDBY": "tab:grey"}


def run(scenario: Path, config):
    runway = scenario / "runway.json"
    monitor = glidepath.Monitor(
        scenario / "camera.json",
        scenario / "refs",
        runway if runway.is_file() else None,
        config,
    )
    tel_path = scenario / "telemetry.csv"
    telemetry = glidepath.read_telemetry(tel_path) if tel_path.is_file() else []
    by_frame = {t["frame"]: t for t in telemetry}
    frames = sorted(
        p for p in (scenario / "frames").iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg")
    )
    records = []
    t0 = time.perf_counter()
    for i, path in enumerate(frames):
        rec = monitor.step(glidepath.read_frame(path), by_frame.get(i))
        records.append(rec)
        if i % 20 == 0 or i == len(frames) - 1:
            print(f"frame {i:4d}  {rec['decision']:7s}  {rec['source']:6s}  counter {rec['counter']}")
    secs = time.perf_counter() - t0
    print(f"{len(frames)} frames in {secs:.1f} s ({len(frames) / secs:.1f} frames/s)")
    return records


def plot(records, report, out: Path, title: str):
    frames = [r["frame"] for r in records]
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=False)

    ax = axes[0]
    dist = [r["distance_m"] if r["distance_m"] is not None else float("nan") for r in records]
    ax.plot(frames, dist, color="black", lw=1)
    for r in records:
        ax.axvspan(r["frame"] - 0.5, r["frame"] + 0.5, color=COLOURS[r["decision"]], alpha=0.25, lw=0)
    ax.set_ylabel("distance to the\nlanding point (m)")
    ax.set_title(f"{title}: decision per frame (green LAND, red ABORT, grey STANDBY)")

    ax = axes[1]
    xs = [(r["bbox"][0] + r["bbox"][2]) / 2 if r["bbox"] else float("nan") for r in records]
    sp = [r["flight_path_point"][0] if r["flight_path_point"] else r["static_point"][0] for r in records]
    ax.plot(frames, xs, ".", ms=3, label="runway box centre x")
    ax.plot(frames, sp, "-", lw=1, label="flight-path (or static) point x")
    ax.set_ylabel("pixels")
    ax.legend(loc="best", fontsize=8)

    ax = axes[2]
    ax.step(frames, [r["counter"] for r in records], where="mid", color="tab:blue")
    ax.set_ylabel("decision counter")
    ax.set_xlabel("frame")

    ax = axes[3]
    bins = report["bins"]
    names = [b.get("name", str(i)) for i, b in enumerate(bins)]
    cls = [b["class_accuracy"] * 100 if b.get("class_accuracy") is not None else 0 for b in bins]
    loc = [b["located_accuracy"] * 100 if b.get("located_accuracy") is not None else 0 for b in bins]
    x = range(len(bins))
    ax.bar([i - 0.2 for i in x], cls, width=0.4, label="class")
    ax.bar([i + 0.2 for i in x], loc, width=0.4, label="located (IoU >= 0.5)")
    ax.set_xticks(list(x), names)
    ax.set_ylim(0, 105)
    ax.set_ylabel("accuracy (%)")
    ax.legend(loc="lower right", fontsize=8)

    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"plot written to {out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", type=Path, help="an existing scenario directory (default: simulate one)")
    ap.add_argument("--profile", default="nominal", help="sim profile (nominal, crosswind, off-track, ...)")
    ap.add_argument("--weather", default="clear", help="sim weather (clear, haze, fog, rain, dusk, night)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--keep", type=Path, help="render the simulated scenario here and keep it")
    ap.add_argument("--config", help="a glidepath.toml (default: the built-in settings)")
    ap.add_argument("--out", type=Path, default=Path("approach.png"), help="the plot (PNG)")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        scenario = args.scenario
        if scenario is None:
            scenario = args.keep or Path(tmp) / "scenario"
            t0 = time.perf_counter()
            glidepath.sim(
                scenario, profile=args.profile, weather=args.weather, seed=args.seed,
                frames=args.frames, fps=5.0, width=640, height=360, refs=True,
            )
            print(f"simulated {args.profile} in {args.weather} into {scenario} "
                  f"in {time.perf_counter() - t0:.1f} s")
        records = run(scenario, args.config)
        title = scenario.name if args.scenario else f"{args.profile}, {args.weather}"
        if (scenario / "truth.csv").is_file():
            report = glidepath.evaluate(scenario, records)
            final = report["final_decision"]
            print(f"final decision {final['decision']} (correct: {final['correct']}); "
                  f"mean IoU {report['mean_iou']}")
            plot(records, report, args.out, title)
        else:
            print("no truth.csv: nothing to score; plotting the decisions only")
            plot(records, {"bins": []}, args.out, title)


if __name__ == "__main__":
    main()
