#!/usr/bin/env python3
"""Runway labels for Horizon-UAV from hand-picked hints.

Each approach frame's hint (`tools/runway_labels/hints.json`) holds two points per runway edge
(and the far end where it is in view), read by eye off the frame with a 40 px grid over it. This
script snaps each hint to the paved boundary and fits a line to it:

* the channel is chroma against grey, (R + G) / 2 - B: grass, green or dry, is far from grey and
  asphalt is near it, so the step is at the edge of the pavement, not at a patch or a stripe on it;
* stations every 2 px along the hint; at each, the largest rise of the channel out of the
  pavement within 10 px across it (the outermost of those at least half the largest) (sub-pixel by a parabola through the peak), then a total-least-squares line with residuals
  over 2.5 median (at least 1.5 px) dropped; a second pass within 2.5 px of that line.

Output: one JSON object a frame (`frame`, `clip`, `kind`, and for approach frames `left`, `right`,
`far_end` with their `line` [a, b, c] (a x + b y + c = 0, unit normal, frame pixels), the snapped
`points` every 6 px and their `rms_px`; `far_corners` where the far end is in view; `near_end_cut`).

    python3 tools/label_runways.py ../shared/data/horizon-uav/images \
        fixtures/labels/horizon-uav-runways.jsonl [--overlay DIR]
"""
import argparse
import json
import os
import re

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# Whole source videos held back from tuning: their frames are scored, never looked at while tuning.
HELD_OUT = ("c20-", "e11-")


def chroma(path):
    im = cv2.imread(path)
    if im is None:
        raise SystemExit(f"{path}: not an image")
    b, g, r = [c.astype(np.float32) for c in cv2.split(im)]
    return im, cv2.GaussianBlur(2.0 * ((r + g) / 2 - b), (0, 0), 1.0)


def sample(ch, x, y):
    h, w = ch.shape
    if not (0 <= x < w - 1 and 0 <= y < h - 1):
        return np.nan
    x0, y0 = int(x), int(y)
    fx, fy = x - x0, y - y0
    return (ch[y0, x0] * (1 - fx) * (1 - fy) + ch[y0, x0 + 1] * fx * (1 - fy)
            + ch[y0 + 1, x0] * (1 - fx) * fy + ch[y0 + 1, x0 + 1] * fx * fy)


def snap(ch, p0, p1, reach, inside):
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = np.linalg.norm(p1 - p0)
    t = (p1 - p0) / length
    n = np.array([-t[1], t[0]])
    # n points out of the pavement: the chroma rises along it at the edge
    if (np.asarray(inside) - (p0 + p1) / 2) @ n > 0:
        n = -n
    offs = np.arange(-reach, reach + 1e-9, 0.25)
    pts = []
    for s in np.arange(0.0, length + 1e-9, 2.0):
        c = p0 + t * s
        prof = np.array([sample(ch, *(c + n * o)) for o in offs])
        if np.isnan(prof).any():
            continue
        d = np.gradient(prof, 0.25)
        top = d.max()
        if top < 1.0:
            continue
        # the pavement's edge is its outermost rise: patches and stains on it step too
        peaks = [i for i in range(1, len(d) - 1)
                 if d[i] >= 0.5 * top and d[i] >= d[i - 1] and d[i] >= d[i + 1]]
        if not peaks:
            continue
        k = peaks[-1]
        den = d[k - 1] - 2 * d[k] + d[k + 1]
        dk = 0.5 * (d[k - 1] - d[k + 1]) / den if den != 0 else 0.0
        pts.append(c + n * (offs[k] + dk * 0.25))
    return pts


def tls(pts):
    p = np.asarray(pts)
    c = p.mean(0)
    n = np.linalg.svd(p - c)[2][1]
    return n, -n @ c


def trim(pts, floor, rounds):
    for _ in range(rounds):
        if len(pts) < 4:
            return pts
        n, d = tls(pts)
        r = np.abs(np.asarray(pts) @ n + d)
        pts = [p for p, r_ in zip(pts, r) if r_ < max(floor, 2.5 * np.median(r))]
    return pts


def fit(ch, hint, inside):
    pts = trim(snap(ch, hint[:2], hint[2:], 10.0, inside), 1.5, 4)
    if len(pts) < 4:
        return None
    n, d = tls(pts)
    p = np.asarray(pts)
    along = p @ np.array([n[1], -n[0]])
    foot = lambda q: q - (q @ n + d) * n
    pts = trim(snap(ch, foot(p[np.argmin(along)]), foot(p[np.argmax(along)]), 2.5, inside), 1.0, 3)
    if len(pts) < 4:
        return None
    n, d = tls(pts)
    r = np.asarray(pts) @ n + d
    return {
        "line": [round(float(n[0]), 6), round(float(n[1]), 6), round(float(d), 3)],
        "points": [[round(float(x), 2), round(float(y), 2)] for x, y in pts[::3]],
        "rms_px": round(float(np.sqrt((r ** 2).mean())), 3),
    }


def meet(l1, l2):
    a = np.array([l1[:2], l2[:2]])
    return np.linalg.solve(a, -np.array([l1[2], l2[2]])).round(2).tolist()


def draw(im, label):
    for key, colour in (("left", (0, 0, 255)), ("right", (255, 0, 0)), ("far_end", (255, 0, 255))):
        f = label.get(key)
        if not f:
            continue
        for x, y in f["points"]:
            cv2.circle(im, (int(round(x)), int(round(y))), 1, colour, -1)
        a, b, c = f["line"]
        t = np.array([b, -a])
        s = np.asarray(f["points"]) @ t
        foot = np.array([-a * c, -b * c])
        p, q = foot + t * (s.min() - 8), foot + t * (s.max() + 8)
        cv2.line(im, tuple(int(v) for v in p), tuple(int(v) for v in q), colour, 1)
    return im


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("images")
    ap.add_argument("out")
    ap.add_argument("--hints", default=os.path.join(HERE, "runway_labels", "hints.json"))
    ap.add_argument("--overlay", help="write each approach frame with its labels here")
    a = ap.parse_args()
    hints = json.load(open(a.hints))
    if a.overlay:
        os.makedirs(a.overlay, exist_ok=True)
    with open(a.out, "w") as out:
        for h in hints:
            label = {
                "frame": h["frame"],
                "clip": re.sub(r"_\d+\.jpg$", "", h["frame"]),
                "held_out": h["frame"].startswith(HELD_OUT),
                "kind": h["kind"],
            }
            if h["kind"] == "approach":
                im, ch = chroma(os.path.join(a.images, h["frame"]))
                mid = lambda k: (np.asarray(h[k][:2], float) + np.asarray(h[k][2:], float)) / 2
                inside = {
                    "left": mid("right"),
                    "right": mid("left"),
                    "far_end": (mid("left") + mid("right")) / 2 + [0.0, 20.0],
                }
                for key in ("left", "right", "far_end"):
                    if key in h:
                        f = fit(ch, h[key], inside[key])
                        if f is None:
                            raise SystemExit(f"{h['frame']}: the {key} hint found no edge")
                        label[key] = f
                if "far_end" in label:
                    label["far_corners"] = [
                        meet(label["far_end"]["line"], label[k]["line"]) for k in ("left", "right")
                    ]
                label["near_end_cut"] = h["near_end_cut"]
                if a.overlay:
                    cv2.imwrite(os.path.join(a.overlay, h["frame"]), draw(im, label))
            out.write(json.dumps(label) + "\n")


if __name__ == "__main__":
    main()
