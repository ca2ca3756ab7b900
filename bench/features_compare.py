#!/usr/bin/env python3
"""Ours vs OpenCV, in one run: SIFT speed on 1280x720, matching speed 500 x 2000,
and quality on the graf sequence against the true homographies.

Usage: bench/features_compare.sh   (builds the Rust helper, then runs this)
   or: python3 bench/features_compare.py --bin target/release/examples/features_bench

Needs: pip install opencv-contrib-python-headless numpy
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "data"))


def run(bin_, *args):
    out = subprocess.run([bin_, *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cv_time(fn, reps):
    ts = []
    res = None
    for _ in range(reps):
        t = time.perf_counter()
        res = fn()
        ts.append((time.perf_counter() - t) * 1e3)
    ts.sort()
    return ts[0], ts[len(ts) // 2], res


def test_images(tmp):
    """Real 1280x720 gray frames: graf1 resized, and a mosaic of UC Merced runway tiles."""
    imgs = {}
    g = cv2.imread(os.path.join(DATA, "graf", "graf1.png"), cv2.IMREAD_GRAYSCALE)
    imgs["graf1 resized to 1280x720"] = cv2.resize(g, (1280, 720), interpolation=cv2.INTER_LINEAR)
    tiles = []
    for i in range(15):
        p = os.path.join(DATA, "ucmerced-runway", "runway%02d.png" % (i * 5))
        t = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
        if t is None:
            break
        tiles.append(cv2.resize(t, (256, 256)))
    if len(tiles) == 15:
        rows = [np.hstack(tiles[r * 5:(r + 1) * 5]) for r in range(3)]
        imgs["ucmerced 5x3 runway mosaic (1280x720)"] = np.vstack(rows)[:720]
    paths = {}
    for k, im in imgs.items():
        p = os.path.join(tmp, "frame_%d.png" % len(paths))
        cv2.imwrite(p, im)
        paths[k] = p
    return imgs, paths


def read_h(n):
    return np.loadtxt(os.path.join(DATA, "graf", "H1to%dp" % n))


def project(h, pts):
    p = np.hstack([pts, np.ones((len(pts), 1))]) @ h.T
    return p[:, :2] / p[:, 2:3]


def corner_error(h_est, h_true, w=800, hh=640):
    c = np.array([[0, 0], [w, 0], [w, hh], [0, hh]], float)
    return float(np.max(np.linalg.norm(project(h_est, c) - project(h_true, c), axis=1)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, help="path of the features_bench example binary")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1, help="our SIFT threads (OpenCV stays at 1)")
    a = ap.parse_args()
    cv2.setNumThreads(1)
    print("OpenCV", cv2.__version__, "single-threaded; ours:", a.bin, "threads", a.threads)
    tmp = tempfile.mkdtemp(prefix="features_bench_")
    sift = cv2.SIFT_create()

    print("\n== detect+describe, 1280x720, min of %d runs (median in brackets) ==" % a.reps)
    imgs, paths = test_images(tmp)
    for name, im in imgs.items():
        cmin, cmed, (kp, _) = cv_time(lambda: sift.detectAndCompute(im, None), a.reps)
        o = run(a.bin, "detect", paths[name], "--reps", a.reps, "--threads", a.threads)
        print("%-40s ours %7.1f ms (%7.1f) %5d kp | OpenCV %7.1f ms (%7.1f) %5d kp | ours/OpenCV %.2f"
              % (name, o["ms_min"], o["ms_median"], o["keypoints"], cmin, cmed, len(kp), o["ms_min"] / cmin))
        o = run(a.bin, "detect", paths[name], "--reps", a.reps, "--threads", a.threads, "--no-upsample")
        s2 = cv2.SIFT_create()
        # OpenCV has no switch for the 2x octave; report ours alone.
        print("%-40s ours %7.1f ms (%7.1f) %5d kp (no 2x octave)" % ("", o["ms_min"], o["ms_median"], o["keypoints"]))
        del s2

    print("\n== 2-NN matching, 500 x 2000 real SIFT descriptors (graf1 vs graf3), ratio 0.75 ==")
    g1 = cv2.imread(os.path.join(DATA, "graf", "graf1.png"), cv2.IMREAD_GRAYSCALE)
    g3 = cv2.imread(os.path.join(DATA, "graf", "graf3.png"), cv2.IMREAD_GRAYSCALE)
    _, d1 = sift.detectAndCompute(g1, None)
    _, d3 = sift.detectAndCompute(g3, None)
    q, t = d1[:500].copy(), d3[:2000].copy()
    qb, tb = os.path.join(tmp, "q.bin"), os.path.join(tmp, "t.bin")
    q.astype(np.uint8).tofile(qb)
    t.astype(np.uint8).tofile(tb)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    reps = max(a.reps, 10)
    cmin, cmed, knn = cv_time(lambda: bf.knnMatch(q, t, k=2), reps)
    cgood = sum(1 for m, n in knn if m.distance < 0.75 * n.distance)
    o = run(a.bin, "match", qb, tb, "--reps", reps)
    print("ours %.2f ms (%.2f) %d matches | OpenCV BFMatcher knnMatch %.2f ms (%.2f) %d matches | ours/OpenCV %.3f"
          % (o["ms_min"], o["ms_median"], o["matches"], cmin, cmed, cgood, o["ms_min"] / cmin))

    print("\n== graf quality: ratio 0.75, correct = within 3 px of the true homography ==")
    gpaths = {}
    for i in (1, 2, 3, 4):
        p = os.path.join(tmp, "graf%d.png" % i)
        cv2.imwrite(p, cv2.imread(os.path.join(DATA, "graf", "graf%d.png" % i), cv2.IMREAD_GRAYSCALE))
        gpaths[i] = p
    kp1, de1 = sift.detectAndCompute(cv2.imread(gpaths[1], cv2.IMREAD_GRAYSCALE), None)
    for n in (2, 3, 4):
        h = read_h(n)
        kpn, den = sift.detectAndCompute(cv2.imread(gpaths[n], cv2.IMREAD_GRAYSCALE), None)
        good = [m for m, m2 in bf.knnMatch(de1, den, k=2) if m.distance < 0.75 * m2.distance]
        src = np.array([kp1[m.queryIdx].pt for m in good], float)
        dst = np.array([kpn[m.trainIdx].pt for m in good], float)
        c_ok = int(np.sum(np.linalg.norm(project(h, src) - dst, axis=1) < 3))
        hc, _ = cv2.findHomography(src, dst, cv2.RANSAC, 3.0)
        c_err = corner_error(hc, h) if hc is not None else float("nan")
        o = run(a.bin, "pair", gpaths[1], gpaths[n])
        k1, k2 = np.array(o["kp1"]), np.array(o["kp2"])
        mm = np.array(o["matches"], int).reshape(-1, 2)
        o_ok = int(np.sum(np.linalg.norm(project(h, k1[mm[:, 0], :2]) - k2[mm[:, 1], :2], axis=1) < 3)) if len(mm) else 0
        o_err = corner_error(np.array(o["homography"]), h) if o["homography"] else float("nan")
        print("1->%d  ours: %4d kp1 %4d kp%d %4d matches %4d correct, corner err %7.2f px | "
              "OpenCV: %4d kp1 %4d kp%d %4d matches %4d correct, corner err %7.2f px | correct ours/OpenCV %.3f"
              % (n, len(k1), len(k2), n, len(mm), o_ok, o_err, len(kp1), len(kpn), n, len(good), c_ok, c_err,
                 o_ok / max(c_ok, 1)))


if __name__ == "__main__":
    sys.exit(main())
