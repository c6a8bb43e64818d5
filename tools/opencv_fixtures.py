#!/usr/bin/env python3
"""Regenerate the OpenCV golden files that alight-image's parity tests read.

    python3 -m venv .venv && .venv/bin/pip install -r tools/requirements-opencv.txt
    .venv/bin/python tools/opencv_fixtures.py

Writes fixtures/opencv/: input images (PNG, made here from a fixed seed), OpenCV's
outputs (PNG for 8-bit, raw little-endian .i16 for 16-bit), and manifest.json with scalars, stats,
Hu moments, Hough lines and camera projections. The Rust tests state the tolerance of each.
"""
import json
import pathlib
import sys

import cv2
import numpy as np

OUT = pathlib.Path(__file__).resolve().parent.parent / "fixtures" / "opencv"


def scene(w, h, seed):
    """Smooth shading, a few sharp shapes, texture and noise: exercises every kernel."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 90 + 40 * np.sin(xx / 23.0) * np.cos(yy / 17.0) + 0.3 * xx
    cv_img = np.clip(img, 0, 255).astype(np.uint8)
    cv2.rectangle(cv_img, (int(w * 0.1), int(h * 0.2)), (int(w * 0.35), int(h * 0.7)), 220, -1)
    cv2.circle(cv_img, (int(w * 0.65), int(h * 0.45)), int(h * 0.2), 30, -1)
    pts = np.array([[w * 0.5, h * 0.9], [w * 0.9, h * 0.75], [w * 0.8, h * 0.95]], np.int32)
    cv2.fillPoly(cv_img, [pts], 180)
    cv2.line(cv_img, (0, int(h * 0.15)), (w - 1, int(h * 0.05)), 250, 2)
    noise = rng.normal(0, 6, (h, w))
    return np.clip(cv_img.astype(np.float64) + noise, 0, 255).astype(np.uint8)


def binary_blobs(w, h, seed):
    rng = np.random.default_rng(seed)
    img = (rng.random((h, w)) < 0.08).astype(np.uint8) * 255
    img = cv2.dilate(img, np.ones((3, 3), np.uint8))
    img[(rng.random((h, w)) < 0.03)] = 255
    return img


def t_shape(size, angle_deg, scale, skew=0.0):
    """The block T (crossbar 1.0 x 0.25, stem 0.25 x 0.75), rotated and scaled, as a filled polygon."""
    poly = np.array([[-0.5, -0.125], [0.5, -0.125], [0.5, 0.125], [0.125, 0.125],
                     [0.125, 0.875], [-0.125, 0.875], [-0.125, 0.125], [-0.5, 0.125]])
    a = np.radians(angle_deg)
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    m = r @ np.array([[1.0, skew], [0.0, 1.0]])
    pts = (poly @ m.T) * scale + size / 2
    img = np.zeros((size, size), np.uint8)
    cv2.fillPoly(img, [np.round(pts * 16).astype(np.int32)], 255, lineType=cv2.LINE_8, shift=4)
    return img


def save_png(name, img):
    cv2.imwrite(str(OUT / name), img)


def save_i16(name, arr):
    arr.astype("<i2").tofile(str(OUT / name))


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    cv2.setNumThreads(1)
    man = {"opencv": cv2.__version__, "numpy": np.__version__}

    s = scene(160, 120, 1)
    save_png("scene.png", s)
    for k in (3, 5, 7):
        save_png(f"median{k}.png", cv2.medianBlur(s, k))
    save_png("gauss_s1.5.png", cv2.GaussianBlur(s, (11, 11), 1.5, borderType=cv2.BORDER_REFLECT_101))
    save_i16("sobel_dx.i16", cv2.Sobel(s, cv2.CV_16S, 1, 0, ksize=3, borderType=cv2.BORDER_REFLECT_101))
    save_i16("sobel_dy.i16", cv2.Sobel(s, cv2.CV_16S, 0, 1, ksize=3, borderType=cv2.BORDER_REFLECT_101))
    save_png("canny_l1_50_150.png", cv2.Canny(s, 50, 150))
    save_png("canny_l2_40_120.png", cv2.Canny(s, 40, 120, L2gradient=True))
    blurred = cv2.GaussianBlur(s, (5, 5), 1.2)
    save_png("scene_blur.png", blurred)
    save_png("canny_blur_l1_20_60.png", cv2.Canny(blurred, 20, 60))
    save_png("adaptive_mean_11_5.png", cv2.adaptiveThreshold(s, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY, 11, 5))
    for name, kernel in (("rect3", cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))),
                         ("rect5x3", cv2.getStructuringElement(cv2.MORPH_RECT, (5, 3))),
                         ("cross5", cv2.getStructuringElement(cv2.MORPH_CROSS, (5, 5)))):
        save_png(f"dilate_{name}.png", cv2.dilate(s, kernel))
        save_png(f"erode_{name}.png", cv2.erode(s, kernel))

    otsu = {}
    for name, img in (("scene", s), ("scene_blur", blurred)):
        level, _ = cv2.threshold(img, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        otsu[name] = int(level)
    bimodal = np.where(np.random.default_rng(5).random((90, 110)) < 0.35, 60, 170).astype(np.uint8)
    bimodal = np.clip(bimodal + np.random.default_rng(6).normal(0, 15, bimodal.shape), 0, 255).astype(np.uint8)
    save_png("bimodal.png", bimodal)
    otsu["bimodal"] = int(cv2.threshold(bimodal, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)[0])
    man["otsu"] = otsu

    blobs = binary_blobs(150, 110, 2)
    save_png("blobs.png", blobs)
    cc = {}
    for conn in (4, 8):
        n, labels, stats, cents = cv2.connectedComponentsWithStats(blobs, connectivity=conn, ltype=cv2.CV_32S)
        cc[str(conn)] = [
            {"left": int(stats[i, 0]), "top": int(stats[i, 1]), "width": int(stats[i, 2]),
             "height": int(stats[i, 3]), "area": int(stats[i, 4]), "cx": float(cents[i, 0]), "cy": float(cents[i, 1])}
            for i in range(1, n)
        ]
    man["components"] = cc

    hu = {}
    shapes = {
        "t_upright": t_shape(200, 0, 120),
        "t_rot37": t_shape(200, 37, 110),
        "t_skew": t_shape(200, -70, 100, skew=0.25),
        "disc": cv2.circle(np.zeros((120, 120), np.uint8), (60, 58), 40, 255, -1),
        "bar": cv2.rectangle(np.zeros((120, 120), np.uint8), (20, 50), (100, 65), 255, -1),
    }
    for name, img in shapes.items():
        save_png(f"shape_{name}.png", img)
        m = cv2.moments(img, binaryImage=True)
        hu[name] = {"hu": [float(v) for v in cv2.HuMoments(m).flatten()],
                    "m00": m["m00"], "m10": m["m10"], "m01": m["m01"], "mu20": m["mu20"], "mu11": m["mu11"],
                    "mu02": m["mu02"], "nu30": m["nu30"], "nu03": m["nu03"]}
    gray_m = cv2.moments(s, binaryImage=False)
    hu["scene_gray"] = {"hu": [float(v) for v in cv2.HuMoments(gray_m).flatten()], "m00": gray_m["m00"],
                        "m10": gray_m["m10"], "m01": gray_m["m01"], "mu20": gray_m["mu20"], "mu11": gray_m["mu11"],
                        "mu02": gray_m["mu02"], "nu30": gray_m["nu30"], "nu03": gray_m["nu03"]}
    man["moments"] = hu

    edges = np.zeros((150, 200), np.uint8)
    for (p, q) in (((10, 140), (190, 20)), ((30, 0), (60, 149)), ((0, 75), (199, 80)), ((150, 0), (120, 149))):
        cv2.line(edges, p, q, 255, 1)
    rng = np.random.default_rng(3)
    edges[rng.random(edges.shape) < 0.01] = 255
    save_png("hough_edges.png", edges)
    lines = cv2.HoughLinesWithAccumulator(edges, 1, np.pi / 180, 40)
    man["hough"] = [{"rho": float(l[0]), "theta": float(l[1]), "votes": float(l[2])} for l in lines.reshape(-1, 3)[:8]]
    fine = cv2.HoughLinesWithAccumulator(edges, 0.5, np.pi / 720, 30, min_theta=0.2, max_theta=2.0)
    man["hough_fine_window"] = [{"rho": float(l[0]), "theta": float(l[1]), "votes": float(l[2])} for l in fine.reshape(-1, 3)[:4]]

    rgb = np.dstack([s, np.flipud(s), np.fliplr(s)])
    cv2.imwrite(str(OUT / "color.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    save_png("color_gray.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))

    k = np.array([[500.0, 0, 319.5], [0, 505.0, 239.5], [0, 0, 1]])
    dist = np.array([-0.28, 0.09, 0.0012, -0.0008, -0.01])
    pts3 = np.array([[0.0, 0.0, 1.0], [0.3, -0.2, 1.0], [-2.0, 1.1, 4.0], [0.5, 0.35, 1.0], [-0.4, -0.3, 2.0]])
    proj, _ = cv2.projectPoints(pts3, np.zeros(3), np.zeros(3), k, dist)
    und = cv2.undistortPoints(proj, k, dist, criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14))
    man["camera"] = {"fx": 500.0, "fy": 505.0, "cx": 319.5, "cy": 239.5, "dist": dist.tolist(),
                     "points": pts3.tolist(), "pixels": proj.reshape(-1, 2).tolist(),
                     "undistorted_normalised": und.reshape(-1, 2).tolist()}

    (OUT / "manifest.json").write_text(json.dumps(man, indent=1) + "\n")
    print(f"wrote {len(list(OUT.iterdir()))} files to {OUT} with OpenCV {cv2.__version__}", file=sys.stderr)


if __name__ == "__main__":
    main()
