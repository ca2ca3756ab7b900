#!/usr/bin/env python3
"""Synthetic single-target tracking sequences with exact truth boxes.

A textured target (its own colours and texture) moves over a textured background, with
scale change, in-plane rotation, motion blur, partial occlusion and sensor noise. Each
sequence is written as OUT/<name>/frames/000000.png ... and OUT/<name>/truth.csv with
columns frame,x,y,w,h (the target's box: centre and scaled size, axis-aligned).

    python3 bench/track_synth.py OUT_DIR [--frames 120] [--seed 1]
"""
import argparse
import os
import zlib

import cv2
import numpy as np

W, H = 640, 480


def smooth_noise(rng, h, w, scales, weights):
    out = np.zeros((h, w), np.float32)
    for s, wt in zip(scales, weights):
        n = rng.standard_normal((h // s + 3, w // s + 3)).astype(np.float32)
        n = cv2.resize(n, (w + 3 * s, h + 3 * s), interpolation=cv2.INTER_CUBIC)[:h, :w]
        out += wt * n
    out -= out.min()
    out /= max(out.max(), 1e-6)
    return out


def background(rng):
    a = smooth_noise(rng, H, W, [64, 16, 4], [1.0, 0.5, 0.25])
    b = smooth_noise(rng, H, W, [96, 24], [1.0, 0.4])
    img = np.stack([60 + 120 * a, 70 + 110 * (0.6 * a + 0.4 * b), 50 + 90 * b], -1)
    return img.astype(np.float32)


def target_texture(rng, size=160):
    a = smooth_noise(rng, size, size, [20, 6, 2], [1.0, 0.6, 0.3])
    b = smooth_noise(rng, size, size, [30, 8], [1.0, 0.5])
    tex = np.stack([200 * a + 40, 120 * b + 30, 220 * (1 - a) * 0.7 + 30], -1).astype(np.float32)
    # a few strong structures (like markings) so gradients exist at every scale
    for _ in range(6):
        x0, y0 = rng.integers(10, size - 40, 2)
        ww, hh = rng.integers(8, 40, 2)
        tex[y0:y0 + hh, x0:x0 + ww] = rng.uniform(20, 240, 3)
    return tex


def render(bg, tex, cx, cy, w, h, angle_deg):
    """Warps `tex` (square) onto a w x h box centred at (cx, cy), rotated; returns frame."""
    th, tw = tex.shape[:2]
    sx, sy = w / tw, h / th
    a = np.deg2rad(angle_deg)
    ca, sa = np.cos(a), np.sin(a)
    # texture -> frame: translate to centre, scale, rotate
    m = np.array([[ca * sx, -sa * sy, 0], [sa * sx, ca * sy, 0]], np.float32)
    m[:, 2] = [cx, cy] - m[:, :2] @ np.array([tw / 2, th / 2], np.float32)
    warped = cv2.warpAffine(tex, m, (W, H), flags=cv2.INTER_LINEAR, borderValue=0)
    mask = cv2.warpAffine(np.ones((th, tw), np.float32), m, (W, H), flags=cv2.INTER_LINEAR)
    return bg * (1 - mask[..., None]) + warped * mask[..., None]


def motion_blur(img, dx, dy):
    n = int(max(abs(dx), abs(dy)))
    if n < 2:
        return img
    k = np.zeros((2 * n + 1, 2 * n + 1), np.float32)
    for t in np.linspace(-0.5, 0.5, 4 * n + 1):
        k[int(round(n + t * dy)), int(round(n + t * dx))] += 1
    k /= k.sum()
    return cv2.filter2D(img, -1, k)


SEQS = {
    # name: (initial w, h, path kind)
    "translate": dict(w=60, h=44),
    "scale": dict(w=50, h=36),
    "rotate": dict(w=64, h=48),
    "blur": dict(w=56, h=40),
    "occlusion": dict(w=60, h=44),
    "thin_approach": dict(w=40, h=10),
}


def generate(out, name, n, seed):
    rng = np.random.default_rng(seed * 1000 + zlib.crc32(name.encode()) % 1000)
    bg = background(rng)
    tex = target_texture(rng)
    occ_tex = target_texture(rng)[..., ::-1] * 0.6 + 40
    spec = SEQS[name]
    w0, h0 = spec["w"], spec["h"]
    d = os.path.join(out, name)
    os.makedirs(os.path.join(d, "frames"), exist_ok=True)
    rows = []
    cx, cy = W * 0.35, H * 0.45
    prev = (cx, cy)
    for i in range(n):
        t = i / max(n - 1, 1)
        s, ang = 1.0, 0.0
        if name == "thin_approach":
            # a far runway-like strip that grows 5 % a frame while drifting
            s = 1.05 ** min(i, 40)
            cx = W * 0.5 + 40 * np.sin(2 * np.pi * t)
            cy = H * 0.40 + 30 * t
        else:
            cx = W * 0.5 + 170 * np.sin(2 * np.pi * t) + 10 * np.sin(11 * t)
            cy = H * 0.5 + 110 * np.sin(4 * np.pi * t * 0.75)
        if name == "scale":
            s = 1.0 + 1.2 * np.sin(np.pi * t) ** 2  # grows to 2.2x and back
        if name == "rotate":
            ang = 25 * np.sin(3 * np.pi * t)
        w, h = w0 * s, h0 * s
        frame = render(bg, tex, cx, cy, w, h, ang)
        if name == "occlusion" and 0.35 < t < 0.6:
            # an occluder sweeps across, covering up to about half the target
            u = (t - 0.35) / 0.25
            ox = cx - w * 1.2 + u * w * 1.6
            frame = render(frame, occ_tex, ox, cy - h * 0.1, w * 0.7, h * 1.6, 0)
        if name == "blur" and (0.2 < t < 0.45 or 0.65 < t < 0.85):
            frame = motion_blur(frame, 2.5 * (cx - prev[0]), 2.5 * (cy - prev[1]))
        prev = (cx, cy)
        frame = frame + rng.normal(0, 3, frame.shape)
        frame = np.clip(frame, 0, 255).astype(np.uint8)
        cv2.imwrite(os.path.join(d, "frames", f"{i:06d}.png"), frame[..., ::-1])
        rows.append(f"{i},{cx - w / 2:.2f},{cy - h / 2:.2f},{w:.2f},{h:.2f}")
    with open(os.path.join(d, "truth.csv"), "w") as f:
        f.write("frame,x,y,w,h\n" + "\n".join(rows) + "\n")
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", nargs="*")
    a = ap.parse_args()
    for name in a.only or SEQS:
        n = 60 if name == "thin_approach" else a.frames
        print("wrote", generate(a.out, name, n, a.seed))


if __name__ == "__main__":
    main()
