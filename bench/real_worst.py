#!/usr/bin/env python3
"""Contact sheet of the worst frames of a real-cockpit run.

Scores RESULTS_DIR as bench/real_score.py does (RESULTS_DIR/SCEN/METHOD.csv
against DATA_DIR/SCEN/truth.csv) and picks the frames with the lowest IoU for
the first method (glidepath); among equal IoUs (most often 0: a miss) the
frames where the peer did best come first, so the sheet shows the losses that
another method shows to be avoidable, and a scenario that already gave
--per-scenario frames yields to the others so that one bad flight does not
fill the sheet. A lower IoU always ranks first.

Each tile is the frame downscaled, with the truth box in green, the first
method's box in red and the peer's (OpenCV) in blue, an inset that enlarges
the neighbourhood of the truth box (the runway is often a few pixels at tile
size), and a caption: scenario, frame, both IoUs. Frames without a runway
rank by whether a box was reported there (a false box counts as IoU 0).

Writes PICTURES/worst_frames.png.

Usage: real_worst.py DATA_DIR RESULTS_DIR --pictures DIR [--count 12]
                     [--methods glidepath,opencv] [--split all] [--limit N]
                     [--per-scenario 2] [--tile-width 480] [--columns 4]
"""

import argparse
import os
import sys

try:
    import cv2
    import numpy as np
except ImportError as e:
    sys.exit(f"real_worst.py: {e}; install OpenCV and NumPy with\n"
             "    python3 -m pip install opencv-contrib-python-headless")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import real_score  # noqa: E402  (the scoring rules live there)

GREEN, RED, BLUE, WHITE = (0, 200, 0), (0, 0, 255), (255, 64, 0), (255, 255, 255)
CAPTION_PX = 26
INSET_PX = 150


def quality(rec, method):
    """How well a method did on a frame: its IoU, or 1 (no box) / 0 (a box) on a frame without a runway."""
    r = rec[method]
    if rec["visible"]:
        return r["iou"]
    return 0.0 if r["detected"] else 1.0


def worst(frames, method, peer, count, per_scenario):
    """The `count` frames of lowest IoU for `method`.

    Among equal IoUs (mostly the misses, IoU 0) the frames where the peer did best
    come first, and a scenario that already gave `per_scenario` frames yields to the
    others; a strictly lower IoU always comes first."""
    def key(f):
        return (-quality(f, peer) if peer else 0.0, real_score.numeric_key(f["scenario"]), f["frame"])

    groups = {}
    for f in frames:
        groups.setdefault(quality(f, method), []).append(f)
    picked, per = [], {}
    for value in sorted(groups):
        first, rest = [], []  # within the tie: scenarios under the cap first, in peer order
        for f in sorted(groups[value], key=key):
            if not per_scenario or per.get(f["scenario"], 0) < per_scenario:
                first.append(f)
                per[f["scenario"]] = per.get(f["scenario"], 0) + 1
            else:
                rest.append(f)
        for f in first + rest:
            if len(picked) == count:
                return picked
            picked.append(f)
    return picked


def frame_path(data_dir, scenario, frame):
    """The image of frame number `frame` (the frames folder sorted by name, as the tools read it)."""
    fdir = os.path.join(data_dir, scenario, "frames")
    names = sorted(n for n in os.listdir(fdir) if n.lower().endswith((".png", ".jpg", ".jpeg")))
    return os.path.join(fdir, names[frame])


def draw_box(img, box, colour, thickness):
    if box:
        x0, y0, x1, y1 = (int(round(v)) for v in box)
        cv2.rectangle(img, (x0, y0), (x1, y1), colour, thickness, cv2.LINE_AA)


def tile(img, rec, method, peer, width):
    """One annotated tile: downscaled frame, boxes, truth inset and caption."""
    h, w = img.shape[:2]
    scale = width / w
    # truth last and thinner, so that it still shows inside a box drawn on top of it
    layers = ([(rec[peer]["box"], BLUE, 2)] if peer else []) + [(rec[method]["box"], RED, 2), (rec["truth"], GREEN, 1)]
    out = cv2.resize(img, (width, int(round(h * scale))), interpolation=cv2.INTER_AREA)
    for box, colour, thick in layers:
        draw_box(out, [v * scale for v in box] if box else None, colour, thick)
    if rec["truth"]:
        x0, y0, x1, y1 = rec["truth"]
        side = max(x1 - x0, y1 - y0) * 3.0 + 40
        if side * scale < INSET_PX * 0.8:  # the runway is small at tile size: enlarge its surroundings
            a0 = max(0.0, min(w - side, (x0 + x1 - side) / 2))
            b0 = max(0.0, min(h - side, (y0 + y1 - side) / 2))
            crop = img[int(b0):int(b0 + side), int(a0):int(a0 + side)]
            k = INSET_PX / side
            inset = cv2.resize(crop, (INSET_PX, INSET_PX), interpolation=cv2.INTER_LINEAR)
            for box, colour, thick in layers:
                draw_box(inset, [(v - o) * k for v, o in zip(box, (a0, b0, a0, b0))] if box else None, colour, thick)
            cv2.rectangle(inset, (0, 0), (INSET_PX - 1, INSET_PX - 1), WHITE, 1)
            # in the tile corner farthest from the runway, so that the inset hides none of the boxes
            th, tw = out.shape[:2]
            corners = [(x, y) for x in (4, tw - INSET_PX - 4) for y in (4, th - INSET_PX - 4)]
            tx, ty = (x0 + x1) / 2 * scale, (y0 + y1) / 2 * scale
            ix, iy = max(corners, key=lambda c: (c[0] + INSET_PX / 2 - tx) ** 2 + (c[1] + INSET_PX / 2 - ty) ** 2)
            out[iy:iy + INSET_PX, ix:ix + INSET_PX] = inset
    bar = np.full((CAPTION_PX, width, 3), 32, np.uint8)
    text = f"{rec['scenario']} #{rec['frame']}  {method} IoU {rec[method]['iou']:.2f}"
    if peer:
        text += f"  {peer} {rec[peer]['iou']:.2f}"
    if not rec["visible"]:
        text += "  (no runway)"
    cv2.putText(bar, text, (6, CAPTION_PX - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, WHITE, 1, cv2.LINE_AA)
    return np.vstack([out, bar])


def legend(width, method, peer):
    bar = np.full((CAPTION_PX, width, 3), 0, np.uint8)
    x = 8
    for label, colour in [("truth", GREEN), (method, RED)] + ([(peer, BLUE)] if peer else []):
        cv2.rectangle(bar, (x, 7), (x + 24, CAPTION_PX - 7), colour, 2)
        cv2.putText(bar, label, (x + 30, CAPTION_PX - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, WHITE, 1, cv2.LINE_AA)
        x += 40 + 10 * len(label)
    return bar


def contact_sheet(data_dir, picked, method, peer, width, columns):
    """The tiles of the picked frames in a grid under a legend."""
    tiles = []
    for rec in picked:
        img = cv2.imread(frame_path(data_dir, rec["scenario"], rec["frame"]), cv2.IMREAD_COLOR)
        if img is None:
            print(f"{rec['scenario']} frame {rec['frame']}: cannot read the image", file=sys.stderr)
            continue
        tiles.append(tile(img, rec, method, peer, width))
    if not tiles:
        return None
    th = max(t.shape[0] for t in tiles)
    tiles = [np.vstack([t, np.zeros((th - t.shape[0], width, 3), np.uint8)]) for t in tiles]
    columns = min(columns, len(tiles))
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + columns]) for i in range(0, len(tiles), columns)]
    return np.vstack([legend(width * columns, method, peer)] + rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data_dir", help="the real-cockpit development split")
    ap.add_argument("results_dir", help="RESULTS_DIR/SCENARIO/METHOD.csv for every method")
    ap.add_argument("--pictures", required=True, metavar="DIR", help="where worst_frames.png goes")
    ap.add_argument("--count", type=int, default=12, help="frames on the sheet")
    ap.add_argument("--methods", default="glidepath,opencv",
                    help="comma-separated: the method ranked (red), then the peer drawn in blue")
    ap.add_argument("--split", choices=("tune", "holdout", "all"), default="all")
    ap.add_argument("--limit", type=int, help="only the first N scenarios of the split (numeric order)")
    ap.add_argument("--per-scenario", type=int, default=2, help="frames from one scenario at most (0 = any)")
    ap.add_argument("--tile-width", type=int, default=480)
    ap.add_argument("--columns", type=int, default=4)
    args = ap.parse_args()
    if not os.path.isdir(args.data_dir):
        sys.exit(f"real_worst.py: {args.data_dir}: no such directory (the real-cockpit development split)")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    method, peer = methods[0], (methods[1] if len(methods) > 1 else None)
    names = real_score.select(args.data_dir, args.split, args.limit)
    scored, _ = real_score.score_all(args.data_dir, args.results_dir, methods, names)
    frames = [f for fr in scored.values() for f in fr]
    if not frames:
        sys.exit(f"real_worst.py: no scenario of {args.results_dir} has results for all of {', '.join(methods)}")
    picked = worst(frames, method, peer, args.count, args.per_scenario)
    sheet = contact_sheet(args.data_dir, picked, method, peer, args.tile_width, args.columns)
    if sheet is None:
        sys.exit("real_worst.py: no frame image could be read")
    os.makedirs(args.pictures, exist_ok=True)
    path = os.path.join(args.pictures, "worst_frames.png")
    cv2.imwrite(path, sheet)
    print(f"{path}: {len(picked)} frames, {method} IoU "
          + ", ".join(f"{f['scenario']}#{f['frame']} {f[method]['iou']:.2f}" for f in picked))


if __name__ == "__main__":
    main()
