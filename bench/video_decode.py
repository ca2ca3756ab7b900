"""Peer for glidepath's video decoder: OpenCV (FFmpeg backend) decode of the same MP4.

Usage: python3 bench/video_decode.py FILE.mp4 [REPEATS]
Prints frames per second for VideoCapture.read() (decode + BGR conversion), best of REPEATS.
"""
import sys
import time

import cv2


def main() -> None:
    path = sys.argv[1]
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    cv2.setNumThreads(1)
    best = float("inf")
    n = 0
    for _ in range(repeats):
        cap = cv2.VideoCapture(path, cv2.CAP_FFMPEG)
        # One decoding thread, as glidepath's reader uses.
        cap.set(cv2.CAP_PROP_N_THREADS, 1) if hasattr(cv2, "CAP_PROP_N_THREADS") else None
        t = time.perf_counter()
        n = 0
        while True:
            ok, _ = cap.read()
            if not ok:
                break
            n += 1
        best = min(best, time.perf_counter() - t)
        cap.release()
    print(f"opencv decode: {n} frames in {best:.3f} s = {n / best:.1f} fps (best of {repeats})")


if __name__ == "__main__":
    main()
