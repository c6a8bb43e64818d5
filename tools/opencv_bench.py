#!/usr/bin/env python3
"""Single-thread OpenCV timings of the kernels and chains alight benchmarks, on the same frames.

    .venv/bin/python tools/opencv_bench.py            # the synthetic frames: a table, us a frame
    .venv/bin/python tools/opencv_bench.py --frames DIR --kind runway --json

The first compares with `cargo bench -p alight-image --bench kernels` (criterion, same sizes and
inputs). The second times each frame of DIR (as `alight bench --save-frames` writes them) the
way `alight bench` does: one unrecorded pass, then `--repeat` passes, each frame one sample, the
median and 95th percentile (nearest rank) in milliseconds, one JSON object a row with the same
names: the kernels and `runway.paper` on runway frames, `horizon.edge` on horizon frames,
`target.paper` on target frames. A chain is the same filters, thresholds and Hough resolution as
alight's document pipeline up to its Hough peaks; what follows them (pairing a few dozen peak
lines, refining four lines, two vanishing points) is left out, since in Python it would time the
interpreter.
"""
import argparse
import json
import math
import pathlib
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


def kernel_ops(src):
    """The kernels of the table on one frame (docs/benchmarks.md gives their settings)."""
    _, binary = cv2.threshold(src, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    edges = cv2.Canny(src, 50, 150)
    k3 = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
    c5 = cv2.getStructuringElement(cv2.MORPH_CROSS, (5, 5))
    line_k = np.array([[-1, 2, -1]] * 3, np.float32)
    g11 = cv2.getGaussianKernel(11, 1.5)
    # the derivative of that Gaussian (radius ceil(3 sigma) = 5, as alight's), for the v pass
    x = np.arange(-5, 6, dtype=np.float64).reshape(-1, 1)
    dg11 = -x / 1.5**2 * g11
    return {
        "adaptive_mean11": lambda: cv2.adaptiveThreshold(src, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY, 11, 5),
        "canny": lambda: cv2.Canny(src, 50, 150),
        "components8": lambda: cv2.connectedComponentsWithStats(binary, connectivity=8),
        "dilate_rect3": lambda: cv2.dilate(src, k3),
        "dog_v_s1.5": lambda: cv2.sepFilter2D(src, cv2.CV_32F, g11, dg11),
        "erode_cross5": lambda: cv2.erode(src, c5),
        "gaussian_s1.5": lambda: cv2.GaussianBlur(src, (11, 11), 1.5),
        "hough_probabilistic": lambda: cv2.HoughLinesP(edges, 1, np.pi / 180, 50, minLineLength=30, maxLineGap=5),
        "hough_standard": lambda: cv2.HoughLines(edges, 1, np.pi / 180, 1),
        "line_mask_vertical": lambda: cv2.filter2D(src, cv2.CV_16S, line_k),
        "median3": lambda: cv2.medianBlur(src, 3),
        "median5": lambda: cv2.medianBlur(src, 5),
        "moments_binary": lambda: cv2.HuMoments(cv2.moments(binary, binaryImage=True)),
        "otsu": lambda: cv2.threshold(src, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU),
        "sobel": lambda: (cv2.Sobel(src, cv2.CV_16S, 1, 0), cv2.Sobel(src, cv2.CV_16S, 0, 1)),
        "threshold": lambda: cv2.threshold(src, 128, 255, cv2.THRESH_BINARY),
    }


K3 = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
LINE_MASKS = [
    np.array([[-1, 2, -1]] * 3, np.float32),
    np.array([[-1, -1, 2], [-1, 2, -1], [2, -1, -1]], np.float32),
    np.array([[2, -1, -1], [-1, 2, -1], [-1, -1, 2]], np.float32),
]


def runway_paper(f):
    """Document 000's runway pipeline to its Hough peaks: 3x3 dilation, Otsu, Sobel of the
    two-level image, edge regions under 20 px removed, the three line masks (response >= 510),
    the standard Hough transform (1 px, 1 deg), 20 peaks."""
    d = cv2.dilate(f, K3)
    _, b = cv2.threshold(d, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    gx = cv2.Sobel(b, cv2.CV_16S, 1, 0, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(b, cv2.CV_16S, 0, 1, borderType=cv2.BORDER_REPLICATE)
    e = cv2.bitwise_or(cv2.compare(gx, 0, cv2.CMP_NE), cv2.compare(gy, 0, cv2.CMP_NE))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(e, connectivity=8)
    keep = (stats[:, cv2.CC_STAT_AREA] >= 20).astype(np.uint8) * 255
    keep[0] = 0
    kept = keep[labels]
    r = [cv2.filter2D(kept, cv2.CV_16S, k) for k in LINE_MASKS]
    best = cv2.max(cv2.max(r[0], r[1]), r[2])
    lines = cv2.bitwise_and(cv2.compare(best, 510, cv2.CMP_GE), kept)
    peaks = cv2.HoughLines(lines, 1, np.pi / 180, 10)
    return None if peaks is None else peaks[:20]


def horizon_edge(f):
    """Document 000's horizon: a Gaussian (sigma 1.5, 11 taps), Canny L1 20/60, the L1 Sobel
    strengths of the edge points and their top 20%, the Hough transform weighted by strength
    (1 px, 0.25 deg), its strongest line."""
    bl = cv2.GaussianBlur(f, (11, 11), 1.5)
    e = cv2.Canny(bl, 20, 60)
    gx = cv2.Sobel(bl, cv2.CV_16S, 1, 0)
    gy = cv2.Sobel(bl, cv2.CV_16S, 0, 1)
    m = cv2.add(cv2.absdiff(gx, 0), cv2.absdiff(gy, 0), dtype=cv2.CV_32S)
    on = e != 0
    vals = m[on]
    if len(vals) < 40:
        return None
    rank = int(0.8 * (len(vals) - 1))
    cut = np.partition(vals, rank)[rank]
    strong = np.where(on & (m >= cut), np.minimum(m >> 3, 255), 0).astype(np.uint8)
    lines = cv2.HoughLines(strong, 1, np.pi / 720, 0, use_edgeval=True)
    return None if lines is None else lines[0]


def target_paper(settings):
    """Document 001's pipeline to its Hough peaks: a 5x5 median twice, the level at 70% of the
    maximum, 8-connected components with stats, the area filter (alight's range for the camera),
    Hu's invariants of each kept region and the best match to the marker's, Canny L1 100/250 and
    the Hough transform (1 px, 1 deg, 12 lines) on the chosen region's box."""
    lo, hi = settings["area_px"]
    ref = np.array(settings["reference_hu"][:4])

    def run(f):
        m = cv2.medianBlur(cv2.medianBlur(f, 5), 5)
        _, b = cv2.threshold(m, math.floor(0.7 * int(m.max())), 255, cv2.THRESH_BINARY)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(b, connectivity=8)
        best = None
        for i in range(1, n):
            x, y, w, h, area = stats[i]
            if not lo <= area <= hi:
                continue
            mask = (labels[y:y + h, x:x + w] == i).astype(np.uint8)
            hu = cv2.HuMoments(cv2.moments(mask, binaryImage=True)).ravel()[:4]
            err = float(np.mean(np.abs(hu - ref) / np.maximum(np.abs(ref), 1e-6)))
            if best is None or err < best[0]:
                best = (err, x, y, w, h)
        if best is None:
            return None
        _, x, y, w, h = best
        edges = cv2.Canny(m, 100, 250)
        x0, y0 = max(x - 3, 0), max(y - 3, 0)
        roi = edges[y0:y + h + 3, x0:x + w + 3]
        lines = cv2.HoughLines(roi, 1, np.pi / 180, 5)
        return None if lines is None else lines[:12]

    return run


def median_p95(samples):
    s = sorted(samples)
    at = lambda q: s[min(max(math.ceil(q * len(s)), 1), len(s)) - 1] * 1e3
    return at(0.5), at(0.95)


def per_frame(name, calls, size, repeat):
    """One unrecorded pass over `calls` (one a frame, its inputs bound), then `repeat` passes,
    each call one sample."""
    samples, found = [], 0
    for p in range(repeat + 1):
        for call in calls:
            t = time.perf_counter()
            out = call()
            dt = time.perf_counter() - t
            if p > 0:
                samples.append(dt)
                found += int(p == 1 and out is not None)
    med, p95 = median_p95(samples)
    return {"name": name, "size": list(size), "median_ms": med, "p95_ms": p95,
            "frames": len(calls), "threads": 1, "found": found}


def frames_rows(args):
    d = pathlib.Path(args.frames)
    paths = sorted(p for p in d.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".pgm"))
    if not paths:
        raise SystemExit(f"{d}: no image files")
    frames = []
    for p in paths:
        f = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if f is None:
            raise SystemExit(f"{p}: cannot read the image")
        frames.append(f)
    size = frames[0].shape[::-1]
    chain = lambda name, fn: per_frame(name, [lambda f=f: fn(f) for f in frames], size, args.repeat)
    rows = []
    if args.kind == "runway":
        # each kernel's inputs (the Otsu mask, the Canny edges) made outside the timing
        ops = [kernel_ops(f) for f in frames]
        for name in ops[0]:
            rows.append(per_frame(f"kernel.{name}", [o[name] for o in ops], size, args.repeat))
        rows.append(chain("runway.paper", runway_paper))
    elif args.kind == "horizon":
        rows.append(chain("horizon.edge", horizon_edge))
    elif args.kind == "target":
        settings = json.loads((d / "settings.json").read_text())
        rows.append(chain("target.paper", target_paper(settings)))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", help="a folder of frames (alight bench --save-frames DIR/<kind>)")
    ap.add_argument("--kind", choices=["runway", "horizon", "target"], help="what the frames show")
    ap.add_argument("--repeat", type=int, default=5, help="recorded passes over the frames")
    ap.add_argument("--json", action="store_true", help="one JSON object a row")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    if args.frames:
        if not args.kind:
            ap.error("--frames needs --kind")
        for r in frames_rows(args):
            if args.json:
                print(json.dumps(r))
            else:
                print(f"{r['name']:28s} {r['size'][0]}x{r['size'][1]:<6} {r['median_ms']:10.3f} {r['p95_ms']:10.3f} {r['found']:4d}")
        return
    print(f"OpenCV {cv2.__version__}, 1 thread, median of 7 runs, microseconds per frame")
    rows = {}
    for w, h in SIZES:
        ops = kernel_ops(frame(w, h))
        for name, fn in ops.items():
            rows.setdefault(name, []).append(bench(fn))
    print(f"{'kernel':24s}" + "".join(f"{w}x{h:>12}" for w, h in SIZES))
    for name, ts in rows.items():
        print(f"{name:24s}" + "".join(f"{t:15.1f}" for t in ts))


if __name__ == "__main__":
    main()
