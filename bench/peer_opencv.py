#!/usr/bin/env python3
"""The seed paper's pipeline on OpenCV, as a peer for glidepath.

SIFT (cv2.SIFT_create, OpenCV defaults) on every reference once; per frame while
the landing waypoint is active: SIFT on the whole frame, BFMatcher 2-NN with
Lowe's ratio test against every reference, the reference with the most good
matches wins, findHomography with RANSAC maps the runway corners (or the whole
reference image) into the frame, TrackerCSRT follows the box, and detection is
refined every N frames (and at once when the tracker reports a loss). The
decision is the paper's counter: static point inside the box +1, outside -1,
counter < 0 -> ABORT, STANDBY while inactive.

With --stills the frames are taken as independent photographs (stills seconds
apart, as in the real-cockpit development split): detection runs on every
active frame, there is no tracker, and no box is carried from one frame to the
next; a frame without a detection reports no box. The decision counter is
kept exactly as above.

Writes results.csv with the columns of FORMATS.md (plus the optional polygon,
reference and inlier columns), and prints a one-line JSON summary on stdout.

Usage: peer_opencv.py SCENARIO --out results.csv [--refine-every 10]
       [--ratio 0.75] [--min-matches 10] [--threads 1] [--stills]

Needs OpenCV with SIFT and the CSRT tracker:
    pip install opencv-contrib-python-headless
"""

import argparse
import csv
import json
import os
import sys
import time

try:
    import cv2
    import numpy as np
except ImportError as e:
    sys.exit(f"peer_opencv.py: {e}; install OpenCV (with SIFT and the contrib trackers) and NumPy with\n"
             "    python3 -m pip install opencv-contrib-python-headless")


def load_json(path):
    with open(path) as f:
        return json.load(f)


def read_telemetry(path):
    if not os.path.exists(path):
        return None
    rows = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            rows[int(r["frame"])] = r
    return rows


def frames_of(scenario):
    fdir = os.path.join(scenario, "frames")
    if os.path.isdir(fdir):
        names = sorted(n for n in os.listdir(fdir) if n.lower().endswith((".png", ".jpg", ".jpeg")))
        for i, n in enumerate(names):
            img = cv2.imread(os.path.join(fdir, n), cv2.IMREAD_COLOR)
            yield i, img
        return
    cap = cv2.VideoCapture(os.path.join(scenario, "video.mp4"))
    i = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        yield i, img
        i += 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--out", required=True)
    ap.add_argument("--refine-every", type=int, default=10)
    ap.add_argument("--ratio", type=float, default=0.75)
    ap.add_argument("--min-matches", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--stills", action="store_true",
                    help="frames are independent stills: detect on every frame, no tracker, no box carried over")
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)

    sc = args.scenario
    cam = load_json(os.path.join(sc, "camera.json"))
    sp = cam.get("static_point", [cam["cx"], cam["cy"]])
    refs_json = load_json(os.path.join(sc, "refs", "references.json"))["references"]
    tel = read_telemetry(os.path.join(sc, "telemetry.csv"))

    sift = cv2.SIFT_create()
    t0 = time.perf_counter()
    refs = []
    for i, e in enumerate(refs_json):
        img = cv2.imread(os.path.join(sc, "refs", e["file"]), cv2.IMREAD_GRAYSCALE)
        if img is None:
            print(f"reference {i} ({e['file']}): cannot read", file=sys.stderr)
            continue
        kp, des = sift.detectAndCompute(img, None)
        if des is None or len(kp) < 2:
            continue
        h, w = img.shape
        corners = e.get("corners") or [[0, h], [0, 0], [w, 0], [w, h]]
        refs.append((i, np.float32([k.pt for k in kp]), des, np.float32(corners).reshape(-1, 1, 2)))
    library_ms = (time.perf_counter() - t0) * 1e3
    if not refs:
        sys.exit("no usable reference")
    matcher = cv2.BFMatcher(cv2.NORM_L2)

    def detect(gray):
        kp, des = sift.detectAndCompute(gray, None)
        if des is None or len(kp) < 2:
            return None
        pts = np.float32([k.pt for k in kp])
        best = None
        for idx, rpts, rdes, corners in refs:
            pairs = matcher.knnMatch(rdes, des, k=2)
            good = [m for m, *rest in (p for p in pairs if len(p) == 2) if m.distance < args.ratio * rest[0].distance]
            if best is None or len(good) > len(best[1]):
                best = (idx, good, rpts, corners)
        idx, good, rpts, corners = best
        if len(good) < args.min_matches:
            return None
        src = rpts[[m.queryIdx for m in good]].reshape(-1, 1, 2)
        dst = pts[[m.trainIdx for m in good]].reshape(-1, 1, 2)
        H, mask = cv2.findHomography(src, dst, cv2.RANSAC, 3.0)
        if H is None:
            return None
        poly = cv2.perspectiveTransform(corners, H).reshape(-1, 2)
        hh, ww = gray.shape
        x0, y0 = max(0.0, float(poly[:, 0].min())), max(0.0, float(poly[:, 1].min()))
        x1, y1 = min(float(ww), float(poly[:, 0].max())), min(float(hh), float(poly[:, 1].max()))
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        return (x0, y0, x1, y1), poly, idx, int(mask.sum())

    header = ["frame", "detected", "x0", "y0", "x1", "y1", "source", "ms", "counter", "decision",
              "c0u", "c0v", "c1u", "c1v", "c2u", "c2v", "c3u", "c3v", "reference", "inliers"]
    out = open(args.out, "w", newline="")
    w = csv.writer(out)
    w.writerow(header)
    tracker = None
    since = 0
    counter = 0
    ms_all = []
    n = 0
    decision = "STANDBY"
    t_loop = time.perf_counter()
    for i, img in frames_of(sc):
        t = time.perf_counter()
        active = True
        if tel is not None:
            r = tel.get(i)
            active = r is not None and r["landing_active"].strip() in ("1", "true")
        box, poly, ref, inl, source = None, None, -1, -1, "none"
        if img is None:
            decision = "STANDBY" if not active else ("ABORT" if counter < 0 else "LAND")
        elif not active:
            tracker, since, counter = None, 0, 0
            decision = "STANDBY"
        else:
            tracked = None
            if tracker is not None:
                ok, rect = tracker.update(img)
                if ok:
                    x, y, bw, bh = rect
                    tracked = (float(x), float(y), float(x + bw), float(y + bh))
                else:
                    tracker = None
            since += 1
            if tracker is None or since >= args.refine_every:
                det = detect(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
                if det is not None:
                    box, poly, ref, inl = det
                    source = "detect"
                    if not args.stills:  # stills: no tracker, so every frame is detected afresh
                        tracker = cv2.TrackerCSRT.create()
                        x0, y0, x1, y1 = box
                        tracker.init(img, (int(x0), int(y0), max(1, int(x1 - x0)), max(1, int(y1 - y0))))
                    since = 0
                elif tracked is not None:
                    box, source = tracked, "track"
            elif tracked is not None:
                box, source = tracked, "track"
            if box is not None:
                inside = box[0] <= sp[0] <= box[2] and box[1] <= sp[1] <= box[3]
                counter += 1 if inside else -1
            decision = "ABORT" if counter < 0 else "LAND"
        ms = (time.perf_counter() - t) * 1e3
        ms_all.append(ms)
        n += 1
        row = [i, 1 if box else 0]
        row += [f"{v:.3f}" for v in box] if box else [-1, -1, -1, -1]
        row += [source, f"{ms:.3f}", counter, decision]
        row += [f"{v:.3f}" for v in poly.reshape(-1)] if poly is not None and len(poly) == 4 else [-1] * 8
        row += [ref, inl]
        w.writerow(row)
    out.close()
    wall = time.perf_counter() - t_loop
    ms_sorted = sorted(ms_all)
    p95 = ms_sorted[max(0, int(np.ceil(0.95 * len(ms_sorted))) - 1)] if ms_sorted else 0.0
    mean = sum(ms_all) / len(ms_all) if ms_all else 0.0
    print(json.dumps({"frames": n, "ms_mean": mean, "ms_p95": p95,
                      "monitor_fps": 1e3 / mean if mean > 0 else 0.0,
                      "wall_fps": n / wall if wall > 0 else 0.0,
                      "library_ms": library_ms, "final_decision": decision,
                      "results": args.out}))


if __name__ == "__main__":
    main()
