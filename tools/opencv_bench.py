#!/usr/bin/env python3
"""Single-thread OpenCV timings of the kernels alight benchmarks, on the same synthetic frames.

    .venv/bin/python tools/opencv_bench.py            # prints a table, microseconds per frame

Compare with `cargo bench -p alight-image --bench kernels` (criterion, same sizes and inputs).
"""
import time

import cv2
import numpy as np

SIZES = [(360, 240), (720, 480), (1280, 720)]


def frame(w, h):
    """Same frame as crates/alight-image/benches/kernels.rs (shading, shapes, hashed noise)."""
    y, x = np.mgrid[0:h, 0:w].astype(np.uint64)
    fx, fy = x.astype(np.float64), y.astype(np.float64)
    v = 90.0 + 40.0 * np.sin(fx / 23.0) * np.cos(fy / 17.0) + 0.1 * fx
    rect = (x >= w // 10) & (x < w * 35 // 100) & (y >= h // 5) & (y < h * 7 // 10)
    v[rect] = 220.0
    disc = (fx - w * 0.65) ** 2 + (fy - h * 0.45) ** 2 < (h * 0.2) ** 2
    v[disc] = 30.0
    with np.errstate(over="ignore"):
        s = (x * np.uint64(0x9E3779B97F4A7C15)) ^ (y * np.uint64(0xC2B2AE3D27D4EB4F))
        s ^= s >> np.uint64(29)
        s = s * np.uint64(0xBF58476D1CE4E5B9)
    v += ((s >> np.uint64(40)) % np.uint64(25)).astype(np.float64) - 12.0
    return np.clip(v, 0, 255).astype(np.uint8)


def bench(fn, min_time=0.5):
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < min_time:
        fn()
        n += 1
    times = []
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(max(1, n // 10)):
            fn()
        times.append((time.perf_counter() - t) / max(1, n // 10))
    return sorted(times)[3] * 1e6


def main():
    cv2.setNumThreads(1)
    print(f"OpenCV {cv2.__version__}, 1 thread, median of 7 runs, microseconds per frame")
    rows = {}
    for w, h in SIZES:
        src = frame(w, h)
        _, binary = cv2.threshold(src, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        edges = cv2.Canny(src, 50, 150)
        k3 = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
        c5 = cv2.getStructuringElement(cv2.MORPH_CROSS, (5, 5))
        line_k = np.array([[-1, 2, -1]] * 3, np.float32)
        ops = {
            "median3": lambda: cv2.medianBlur(src, 3),
            "median5": lambda: cv2.medianBlur(src, 5),
            "gaussian_s1.5": lambda: cv2.GaussianBlur(src, (11, 11), 1.5),
            "dog_v_s1.5": lambda: cv2.sepFilter2D(src, cv2.CV_32F, cv2.getGaussianKernel(11, 1.5), cv2.getGaussianKernel(11, 1.5)),
            "sobel": lambda: (cv2.Sobel(src, cv2.CV_16S, 1, 0), cv2.Sobel(src, cv2.CV_16S, 0, 1)),
            "canny": lambda: cv2.Canny(src, 50, 150),
            "otsu": lambda: cv2.threshold(src, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU),
            "threshold": lambda: cv2.threshold(src, 128, 255, cv2.THRESH_BINARY),
            "adaptive_mean11": lambda: cv2.adaptiveThreshold(src, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY, 11, 5),
            "dilate_rect3": lambda: cv2.dilate(src, k3),
            "erode_cross5": lambda: cv2.erode(src, c5),
            "components8": lambda: cv2.connectedComponentsWithStats(binary, connectivity=8),
            "moments_binary": lambda: cv2.HuMoments(cv2.moments(binary, binaryImage=True)),
            "line_mask_vertical": lambda: cv2.filter2D(src, cv2.CV_16S, line_k),
            "hough_standard": lambda: cv2.HoughLines(edges, 1, np.pi / 180, 1),
            "hough_probabilistic": lambda: cv2.HoughLinesP(edges, 1, np.pi / 180, 50, minLineLength=30, maxLineGap=5),
        }
        for name, fn in ops.items():
            rows.setdefault(name, []).append(bench(fn))
    print(f"{'kernel':24s}" + "".join(f"{w}x{h:>12}" for w, h in SIZES))
    for name, ts in rows.items():
        print(f"{name:24s}" + "".join(f"{t:15.1f}" for t in ts))


if __name__ == "__main__":
    main()
