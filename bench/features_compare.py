#!/usr/bin/env python3
"""Ours vs OpenCV, in one run: SIFT speed on 1280x720, matching speed 500 x 2000,
and quality on the graf sequence against the true homographies.

Usage: GLIDEPATH_DATA=DIR bench/features_compare.sh   (builds the Rust helper, then runs this)
DIR holds graf/ and ucmerced-runway/ (outside data, not in the repository).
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
DATA = None  # the outside data folder (graf/, ucmerced-runway/), from --data or $GLIDEPATH_DATA


def run(bin_, *args):
    out = subprocess.run([bin_, *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cv_time(fn, reps):
    """Min wall and min thread-CPU time (ms) of `reps` calls, and the last result."""
    wall, cpu = [], []
    res = None
    for _ in range(reps):
        c = time.thread_time()
        t = time.perf_counter()
        res = fn()
        wall.append((time.perf_counter() - t) * 1e3)
        cpu.append((time.thread_time() - c) * 1e3)
    return min(wall), min(cpu), res


def med(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def alternate(rounds, cv_fn, ours_fn):
    """Runs OpenCV and ours alternately `rounds` times (each round: min of a few calls).
    Returns per-round lists of (cv_wall, cv_cpu), (ours_wall, ours_cpu) and the last results."""
    cv, ours = [], []
    cres = ores = None
    for _ in range(rounds):
        cw, cc, cres = cv_fn()
        ores = ours_fn()
        cv.append((cw, cc))
        ours.append((ores["ms_min"], ores.get("cpu_ms_min", float("nan"))))
    return cv, ours, cres, ores


def speed_line(name, cv, ours, extra=""):
    """Medians over rounds of the per-round minima; ratio of the medians and the range
    of the per-round ratios, for wall and CPU time."""
    out = []
    for k, label in ((0, "wall"), (1, "cpu")):
        c = [r[k] for r in cv]
        o = [r[k] for r in ours]
        rr = sorted(oo / cc for oo, cc in zip(o, c))
        out.append("%s ours %6.1f / OpenCV %6.1f ms = %.2f (rounds %.2f-%.2f)"
                   % (label, med(o), med(c), med(o) / med(c), rr[0], rr[-1]))
    print("%-40s %s%s" % (name, " | ".join(out), extra))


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
    ap.add_argument("--reps", type=int, default=3, help="calls per round (the round's time is their min)")
    ap.add_argument("--rounds", type=int, default=5, help="alternated OpenCV/ours rounds")
    ap.add_argument("--skip-kornia", action="store_true", help="skip the slow kornia-imgproc agreement")
    ap.add_argument("--threads", type=int, default=1, help="our SIFT threads (OpenCV stays at 1)")
    ap.add_argument("--data", default=os.environ.get("GLIDEPATH_DATA"),
                    help="the outside data folder holding graf/ and ucmerced-runway/ (default: $GLIDEPATH_DATA)")
    a = ap.parse_args()
    global DATA
    if not a.data:
        sys.exit("features_compare.py: no data: set GLIDEPATH_DATA (or --data) to the folder holding graf/ "
                 "and ucmerced-runway/; they are not part of the repository")
    if not os.path.isdir(os.path.join(a.data, "graf")):
        sys.exit(f"features_compare.py: {a.data}: no graf/ there")
    DATA = a.data
    cv2.setNumThreads(1)
    print("OpenCV", cv2.__version__, "single-threaded; ours:", a.bin, "threads", a.threads)
    tmp = tempfile.mkdtemp(prefix="features_bench_")
    sift = cv2.SIFT_create()

    print("\n== detect+describe, 1280x720, one thread: %d alternated rounds, each the min of %d calls;"
          " medians over rounds ==" % (a.rounds, a.reps))
    imgs, paths = test_images(tmp)
    for name, im in imgs.items():
        cv, ours, (kp, _), o = alternate(
            a.rounds,
            lambda: cv_time(lambda: sift.detectAndCompute(im, None), a.reps),
            lambda: run(a.bin, "detect", paths[name], "--reps", a.reps, "--threads", a.threads))
        speed_line(name, cv, ours, " | %d kp ours, %d OpenCV" % (o["keypoints"], len(kp)))
        o = run(a.bin, "detect", paths[name], "--reps", a.reps, "--threads", a.threads, "--no-upsample")
        # OpenCV has no switch for the 2x octave; report ours alone.
        print("%-40s ours without the 2x octave: wall %.1f ms, cpu %.1f ms, %d kp"
              % ("", o["ms_min"], o["cpu_ms_min"], o["keypoints"]))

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
    cv, ours, knn, o = alternate(a.rounds, lambda: cv_time(lambda: bf.knnMatch(q, t, k=2), reps),
                                 lambda: run(a.bin, "match", qb, tb, "--reps", reps))
    cgood = sum(1 for m, n in knn if m.distance < 0.75 * n.distance)
    speed_line("500 x 2000 (vs BFMatcher.knnMatch)", cv, ours,
               " | %d matches ours, %d OpenCV" % (o["matches"], cgood))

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

    print("\n== graf quality with photometric normalisation of both images (sift.normalize; "
          "ratio 0.75, correct = within 3 px) ==")
    for extra in (["--normalize", "stretch"], ["--normalize", "clahe", "--clip", "2"], ["--normalize", "clahe"],
                  ["--normalize", "clahe", "--clip", "4"], ["--normalize", "clahe", "--blur", "1"]):
        row = []
        for n in (2, 3, 4):
            h = read_h(n)
            o = run(a.bin, "pair", gpaths[1], gpaths[n], *extra)
            k1, k2 = np.array(o["kp1"]), np.array(o["kp2"])
            mm = np.array(o["matches"], int).reshape(-1, 2)
            ok = int(np.sum(np.linalg.norm(project(h, k1[mm[:, 0], :2]) - k2[mm[:, 1], :2], axis=1) < 3)) if len(mm) else 0
            row.append("1->%d %4d correct of %4d" % (n, ok, len(mm)))
        print("ours %-32s %s" % (" ".join(extra), " | ".join(row)))

    print("\n== normalisation speed (one thread): ours vs OpenCV createCLAHE, 64-px tiles, clip 3 ==")
    for size in ((640, 360), (1280, 720)):
        g = cv2.resize(g1, size, interpolation=cv2.INTER_LINEAR)
        p = os.path.join(tmp, "norm_%dx%d.png" % size)
        cv2.imwrite(p, g)
        cl = cv2.createCLAHE(clipLimit=3.0, tileGridSize=(-(-size[0] // 64), -(-size[1] // 64)))
        cv_ms = cv_time(lambda: cl.apply(g), 20)
        o = run(a.bin, "normalize", p, "--reps", 20)
        print("%4dx%-4d CLAHE ours %5.2f ms (OpenCV %5.2f ms, ratio %.2f) | stretch %5.2f ms | blur sigma 1 %5.2f ms | "
              "SIFT on the frame %6.1f ms: CLAHE adds %.1f %%"
              % (size[0], size[1], o["clahe"]["ms_min"], cv_ms[0], o["clahe"]["ms_min"] / cv_ms[0],
                 o["stretch"]["ms_min"], o["blur1"]["ms_min"], o["sift"]["ms_min"],
                 100 * o["clahe"]["ms_min"] / o["sift"]["ms_min"]))

    if a.skip_kornia:
        return 0
    print("\n== agreement with kornia-imgproc 0.2 SIFT (same gray image, one thread each, 1 run) ==")
    print("coincide = within 1 px and 5 % in size; octave/angle (within 1 deg)/descriptor agreement of those pairs")
    for name, path in (("graf1 800x640", gpaths[1]), ("graf1 resized to 1280x720", paths["graf1 resized to 1280x720"])):
        o = run(a.bin, "kornia", path)
        print("%-26s ours %4d kp, kornia %4d | coincide: ours %.4f kornia's %.4f (within 0.01 px: %.4f) | "
              "same octave %.4f, angle %.4f, identical descriptor %.4f (mean L2 %.2f) | cpu time ours %.0f ms, kornia %.0f ms"
              % (name, o["ours"], o["kornia"], o["ours_matched"], o["kornia_matched"], o["ours_exact"],
                 o["same_octave"], o["same_angle"], o["same_descriptor"], o["mean_descriptor_l2"],
                 o["ours_cpu_ms_min"], o["kornia_cpu_ms_min"]))


if __name__ == "__main__":
    sys.exit(main())
