#!/usr/bin/env python3
"""Peer for bench/sim_speed.sh: the same job done the plain way with OpenCV.

Renders FRAMES 1280x720 views of a flat textured ground plane along a 3-degree
approach by warpPerspective (one homography per frame, bilinear, no mip
filtering) from a 8192x4096 ground texture, composites a sky above the
horizon and encodes each frame as JPEG, on 2 threads. Prints frames/s.
"""
import sys, time
import numpy as np
import cv2

frames = int(sys.argv[1]) if len(sys.argv) > 1 else 60
w, h = 1280, 720
cv2.setNumThreads(2)
rng = np.random.default_rng(1)
# ground texture: 0.5 m texels over 4096 m x 2048 m
tex = cv2.resize(rng.integers(0, 255, (256, 512, 3), dtype=np.uint8), (8192, 4096), interpolation=cv2.INTER_CUBIC)
texel = 0.5
f = w / 2 / np.tan(np.radians(28))
K = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]])
sky = np.full((h, w, 3), (225, 205, 190), np.uint8)
t0 = time.perf_counter()
nbytes = 0
for i in range(frames):
    d = 1350.0 * (1 - i / max(frames - 1, 1)) + 20
    z = 2 + d * np.tan(np.radians(3))
    pitch = np.radians(4.0)
    # camera looking along +x (texture u), pitched down; world (x, y, 0) -> pixel
    R = np.array([[0, -1, 0], [np.sin(pitch) * 0, 0, -1], [1, 0, 0]], float)
    c, s = np.cos(pitch), np.sin(pitch)
    Rp = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    R = Rp @ np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float)
    C = np.array([-d, 0, z])
    # ground point (x, y) = (u * texel - 1700, v * texel - 1024) in texture pixels
    A = np.array([[texel, 0, -1700], [0, texel, -1024], [0, 0, 1.0]])
    Hg = K @ np.column_stack([R[:, 0], R[:, 1], -R @ C])
    H = Hg @ A
    img = cv2.warpPerspective(tex, H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    horizon = int(h / 2 - f * np.tan(pitch))
    img[: max(horizon, 0)] = sky[: max(horizon, 0)]
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
    nbytes += len(buf)
    if i == frames // 2 and len(sys.argv) > 2:
        cv2.imwrite(sys.argv[2], img)
dt = time.perf_counter() - t0
print(f"opencv warpPerspective+jpeg: {frames} frames {w}x{h} in {dt:.2f} s = {frames / dt:.1f} fps ({nbytes / frames / 1e3:.0f} kB/frame)")
