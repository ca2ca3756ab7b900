#!/usr/bin/env python3
"""How much matching evidence a scenario's frames hold for its runway, measured
with OpenCV (the peer's SIFT and ratio test) against the truth.

    python3 bench/match_evidence.py SCENARIO FRAME [FRAME ...] [--back 3] [--draw OUT.png]

For every frame and reference, on the CLAHE-normalised grey images (the same
normalisation glidepath applies to both):

- `correct`: ratio-test matches (0.75) whose frame point lies within 4 px of
  where the truth homography (reference corners to the truth corners) puts the
  reference keypoint;
- `pooled`: distinct reference keypoints matched correctly in this frame or in
  the `--back` frames before it. Each frame is judged by its own truth, so this
  is the most that pooling matches over those frames could collect;
- `synth`: correct matches to the reference warped into the frame's view by the
  truth homography (view synthesis), a 3x enlargement of the runway region;
- `ncc`: masked normalised cross-correlation of the warped reference over the
  frame. It shows the peak at the truth's position, the best score elsewhere
  (more than 8 px away), and the peak with the warp scaled by 0.9 and by 1.1.

`--draw` writes one tile per frame: the CLAHE-normalised frame with the truth
polygon (blue) and the frame points of the best reference's correct matches
(green), labelled with their count.

This is the measurement behind docs/monitor.md, "Pooled matches (`detect.pool_frames`)".
Needs numpy and opencv-contrib-python-headless.
"""
import argparse
import csv
import json
import os

import cv2
import numpy as np

RATIO = 0.75
CORRECT_PX = 4.0


def clahe(g):
    # glidepath's default: 64-pixel tiles, clip limit 3.
    tiles = (max(1, g.shape[1] // 64), max(1, g.shape[0] // 64))
    return cv2.createCLAHE(3.0, tiles).apply(g)


def quad(t):
    return np.float32([[float(t[f"c{i}u"]), float(t[f"c{i}v"])] for i in range(4)])


def apply(h, p):
    v = h @ np.array([p[0], p[1], 1.0])
    return v[:2] / v[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("frames", type=int, nargs="+")
    ap.add_argument("--back", type=int, default=3, help="earlier frames pooled (default 3)")
    ap.add_argument("--draw", help="write the frames' runway regions with the correct matches here")
    a = ap.parse_args()
    sc = a.scenario
    truth = {int(r["frame"]): r for r in csv.DictReader(open(os.path.join(sc, "truth.csv")))}
    refs = json.load(open(os.path.join(sc, "refs", "references.json")))["references"]
    sift = cv2.SIFT_create()
    bf = cv2.BFMatcher()
    ref_imgs, ref_feats = [], []
    for r in refs:
        g = cv2.imread(os.path.join(sc, "refs", r["file"]), cv2.IMREAD_GRAYSCALE)
        ref_imgs.append(g)
        ref_feats.append(sift.detectAndCompute(clahe(g), None))
    frame_feats = {}

    def frame(f):
        if f not in frame_feats:
            p = os.path.join(sc, "frames", f"{f:06d}.jpg")
            if not os.path.exists(p):
                p = os.path.join(sc, "frames", f"{f:06d}.png")
            g = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
            frame_feats[f] = (g, sift.detectAndCompute(clahe(g), None))
        return frame_feats[f]

    def truth_h(f, ri):
        return cv2.getPerspectiveTransform(np.float32(refs[ri]["corners"]), quad(truth[f]))

    def correct(f, ri, kr=None, dr=None, h=None, points=None):
        """Reference keypoint indices matched within CORRECT_PX of the truth
        (their frame points appended to `points`, if given)."""
        if kr is None:
            kr, dr = ref_feats[ri]
            h = truth_h(f, ri)
        _, (kf, df) = frame(f)
        if dr is None or df is None or len(df) < 2:
            return set()
        out = set()
        for pair in bf.knnMatch(dr, df, k=2):
            if len(pair) == 2 and pair[0].distance < RATIO * pair[1].distance:
                m = pair[0]
                if np.linalg.norm(apply(h, kr[m.queryIdx].pt) - np.array(kf[m.trainIdx].pt)) < CORRECT_PX:
                    out.add(m.queryIdx)
                    if points is not None:
                        points.append(kf[m.trainIdx].pt)
        return out

    def visible(f):
        return f in truth and truth[f]["visible"] == "1"

    tiles = []
    for f in a.frames:
        if not visible(f):
            print(f"frame {f}: no runway in view")
            continue
        g, _ = frame(f)
        dst = quad(truth[f])
        best = (-1, 0, [])
        print(f"frame {f} ({float(truth[f]['distance_m']):.0f} m)")
        for ri in range(len(refs)):
            pts = []
            now = correct(f, ri, points=pts)
            if len(now) > best[1]:
                best = (ri, len(now), pts)
            pooled = set(now)
            for b in range(f - a.back, f):
                if visible(b):
                    pooled |= correct(b, ri)
            # View synthesis: the reference warped to the frame's view, runway region x3.
            c = dst.mean(0)
            s = np.array([[3, 0, 0], [0, 3, 0], [0, 0, 1]], float) @ np.array(
                [[1, 0, 40 - c[0]], [0, 1, 40 - c[1]], [0, 0, 1]], float
            )
            hs = s @ truth_h(f, ri)
            synth = cv2.warpPerspective(ref_imgs[ri], hs, (300, 300), flags=cv2.INTER_AREA)
            ks, ds = sift.detectAndCompute(clahe(synth), None)
            n_synth = len(correct(f, ri, ks, ds, truth_h(f, ri) @ np.linalg.inv(hs))) if ds is not None else 0
            ncc = [ncc_peak(g, ref_imgs[ri], refs[ri]["corners"], dst, k) for k in (1.0, 0.9, 1.1)]
            print(
                f"  reference {ri}: correct {len(now):2d}  pooled {len(pooled):2d}  synth {n_synth:2d}  "
                f"ncc at truth {ncc[0][0]:.3f}, elsewhere {ncc[0][1]:.3f}, scaled 0.9 / 1.1 {ncc[1][2]:.3f} / {ncc[2][2]:.3f}"
            )
        if a.draw:
            tiles.append(tile(clahe(g), dst, best, f, float(truth[f]["distance_m"])))
    if a.draw and tiles:
        cv2.imwrite(a.draw, np.hstack(tiles))
        print(f"wrote {a.draw}")


def tile(g, dst, best, f, dist):
    """The whole frame, polygon and correct matches drawn, scaled to 480 px wide."""
    im = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)
    cv2.polylines(im, [np.int32(np.round(dst))], True, (255, 128, 0), 2)
    for p in best[2]:
        cv2.circle(im, (int(round(p[0])), int(round(p[1]))), 5, (0, 200, 0), 2)
    k = 480.0 / im.shape[1]
    im = cv2.resize(im, None, fx=k, fy=k, interpolation=cv2.INTER_AREA)
    label = f"frame {f}, {dist:.0f} m: {best[1]} correct"
    cv2.rectangle(im, (0, 0), (im.shape[1], 22), (0, 0, 0), -1)
    cv2.putText(im, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.line(im, (im.shape[1] - 1, 0), (im.shape[1] - 1, im.shape[0]), (255, 255, 255), 2)
    return im


def ncc_peak(img, ref, corners, dst, scale):
    """(score at the truth, best score > 8 px from it, best score) of the
    reference warped onto `dst` scaled by `scale` about its centre, masked to
    the runway grown by 3 px, correlated over the frame."""
    img = img.astype(np.float32)
    c = dst.mean(0)
    d = (dst - c) * scale + c
    h = cv2.getPerspectiveTransform(np.float32(corners), np.float32(d))
    pad = 200
    t = np.array([[1, 0, pad], [0, 1, pad], [0, 0, 1]], float)
    hh, ww = img.shape[0] + 2 * pad, img.shape[1] + 2 * pad
    warped = cv2.warpPerspective(ref.astype(np.float32), t @ h, (ww, hh), flags=cv2.INTER_AREA)
    mask = np.zeros((hh, ww), np.uint8)
    cv2.fillConvexPoly(mask, np.int32(np.round(d + pad)), 1)
    mask = cv2.dilate(mask, np.ones((7, 7), np.uint8))
    x0, y0 = np.floor(d.min(0) + pad).astype(int) - 4
    x1, y1 = np.ceil(d.max(0) + pad).astype(int) + 4
    tpl, m = warped[y0:y1, x0:x1], mask[y0:y1, x0:x1].astype(np.float32)
    res = cv2.matchTemplate(img, tpl, cv2.TM_CCOEFF_NORMED, mask=m)
    res = np.nan_to_num(res, nan=-1.0, posinf=-1.0, neginf=-1.0)
    tx, ty = x0 - pad, y0 - pad
    at = float(res[ty, tx]) if 0 <= ty < res.shape[0] and 0 <= tx < res.shape[1] else float("nan")
    _, best, _, _ = cv2.minMaxLoc(res)
    away = res.copy()
    if 0 <= ty < res.shape[0] and 0 <= tx < res.shape[1]:
        cv2.circle(away, (int(tx), int(ty)), 8, -1.0, -1)
    _, other, _, _ = cv2.minMaxLoc(away)
    return at, other, best


if __name__ == "__main__":
    main()
