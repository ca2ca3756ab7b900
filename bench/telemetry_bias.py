#!/usr/bin/env python3
"""Copies of scenarios whose telemetry is biased, to measure what the monitor
does when the autopilot's attitude or GNSS position is off (the simulator's
telemetry is exact).

    bench/telemetry_bias.py SRC_DIR... --out DIR [--heading DEG] [--pitch DEG]
        [--roll DEG] [--north M] [--east M] [--up M]

Each scenario is copied into DIR/NAME with its frames, references and truth
linked, not copied; only telemetry.csv is rewritten, every sample shifted by
the same bias (a constant error is the hard case: it does not average out).
"""
import argparse
import csv
import math
import os
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--out", required=True)
    for k in ("heading", "pitch", "roll"):
        ap.add_argument(f"--{k}", type=float, default=0.0, help=f"{k} bias, degrees")
    for k in ("north", "east", "up"):
        ap.add_argument(f"--{k}", type=float, default=0.0, help=f"position bias {k}, metres")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for src in a.scenarios:
        src = os.path.abspath(src.rstrip("/"))
        tel = os.path.join(src, "telemetry.csv")
        if not os.path.isfile(tel):
            sys.exit(f"{src}: no telemetry.csv")
        dst = os.path.join(a.out, os.path.basename(src))
        os.makedirs(dst, exist_ok=True)
        for name in os.listdir(src):
            if name == "telemetry.csv":
                continue
            link = os.path.join(dst, name)
            if not os.path.lexists(link):
                os.symlink(os.path.join(src, name), link)
        with open(tel, newline="") as f:
            rows = list(csv.DictReader(f))
            fields = list(rows[0].keys()) if rows else []
        for line, r in enumerate(rows, start=2):
            try:
                lat = float(r["lat_deg"])
                # Metres to degrees on the WGS84 ellipsoid's local radii.
                e2 = 0.00669437999014
                s = math.sin(math.radians(lat))
                m = 6378137.0 * (1 - e2) / (1 - e2 * s * s) ** 1.5
                n = 6378137.0 / math.sqrt(1 - e2 * s * s)
                r["lat_deg"] = f"{lat + math.degrees(a.north / m):.9f}"
                lon = float(r["lon_deg"])
                r["lon_deg"] = f"{lon + math.degrees(a.east / (n * math.cos(math.radians(lat)))):.9f}"
                r["alt_m"] = f"{float(r['alt_m']) + a.up:.3f}"
                r["heading_deg"] = f"{(float(r['heading_deg']) + a.heading) % 360.0:.3f}"
                r["pitch_deg"] = f"{float(r['pitch_deg']) + a.pitch:.3f}"
                r["roll_deg"] = f"{float(r['roll_deg']) + a.roll:.3f}"
            except (KeyError, ValueError) as err:
                sys.exit(f"{tel}: line {line}: {err}")
        with open(os.path.join(dst, "telemetry.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
        print(dst)


if __name__ == "__main__":
    main()
