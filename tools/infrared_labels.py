#!/usr/bin/env python3
"""How precise are the infrared sequence's labels? What a line that were exactly right would score.

    target/release/alight horizon --track --json ../shared/data/infrared-horizon/images/*.png \
        > /tmp/ir.jsonl
    .venv/bin/python tools/infrared_labels.py /tmp/ir.jsonl

InfML-HDD's 13 points a frame are not 13 marks: its converter (utils/SSL_to_json.py in the
dataset's repository) takes the annotated line's heights at x = 0 and x = 383, two clicks, and
writes int(k x + b) at 13 columns. So the points are floored (0.5 px low on average) and lie on
one line, and each frame's label is as precise as two clicks. This script reads a detection file,
compares each found line with the label's line at its two ends (floor undone), and splits the
disagreement: the ends' *difference* is the two clicks' independent scatter (plus the detector's
own tilt, from its `roll_sigma_deg`), their *mean* the offset they share. It then draws labels
with that click scatter around an exactly right line and scores them as `alight eval horizon`
does (mean |error| over the 13 points <= 2 px): the rate a perfect detector would reach.
Needs numpy only.
"""
import json
import math
import pathlib
import sys

import numpy as np

# ../shared beside the project, as for the tests
LABELS = pathlib.Path(__file__).resolve().parents[2] / "shared/data/infrared-horizon/labels.jsonl"
WIDTH = 384
# `alight horizon`'s default camera when none is given: 60 deg horizontal field of view
FX = (WIDTH / 2) / math.tan(math.radians(30.0))


def robust_std(v):
    """1.4826 times the median absolute deviation."""
    v = np.asarray(v)
    return 1.4826 * np.median(np.abs(v - np.median(v)))


def main(path):
    labels = {}
    for line in LABELS.read_text().splitlines():
        d = json.loads(line)
        labels[pathlib.Path(d["raw_file"]).name] = d
    ys = [y for d in labels.values() for y in d["y_coordinate"]]
    xs = np.array(next(iter(labels.values()))["x_coordinate"], float)
    integers = all(float(y).is_integer() for y in ys)
    def off_line(y):
        return np.abs(np.array(y) - np.polyval(np.polyfit(xs, y, 1), xs)).max()

    worst = max(off_line(d["y_coordinate"]) for d in labels.values())
    print(f"{len(labels)} labelled frames; heights all integers: {integers}; "
          f"largest distance of a point from its frame's line: {worst:.2f} px (floors alone: < 1)")

    left, right, tilt_sd = [], [], []
    for line in pathlib.Path(path).read_text().splitlines():
        r = json.loads(line)
        d = labels.get(pathlib.Path(r["frame"]).name)
        if d is None or not r.get("found"):
            continue
        (x0, y0), (x1, y1) = r["line"]["p0"], r["line"]["p1"]
        ours = lambda x: y0 + (x - x0) * (y1 - y0) / (x1 - x0)
        k, b = np.polyfit(xs, d["y_coordinate"], 1)
        # the floor took 0.5 px on average
        el, er = ours(0.0) - (b + 0.5), ours(xs[-1]) - (k * xs[-1] + b + 0.5)
        # gross misses are another matter than the labels' precision
        if abs(el) < 8 and abs(er) < 8:
            left.append(el)
            right.append(er)
            tilt_sd.append(xs[-1] * math.tan(math.radians(r.get("roll_sigma_deg", 0.0))))
    if not left:
        sys.exit(f"{path}: no found lines on labelled frames")
    left, right = np.array(left), np.array(right)
    diff_sd = robust_std(right - left)
    ours_sd = float(np.median(tilt_sd))
    click = math.sqrt(max(diff_sd**2 - ours_sd**2, 0.0) / 2.0)
    shared = math.sqrt(max(robust_std((left + right) / 2) ** 2 - click**2 / 2, 0.0))
    print(f"{len(left)} frames compared (|end error| < 8 px)")
    print(f"  left end: median {np.median(left):+.2f} px, robust std {robust_std(left):.2f}")
    print(f"  right end: median {np.median(right):+.2f} px, robust std {robust_std(right):.2f}")
    print(f"  ends' difference: robust std {diff_sd:.2f} px, "
          f"the detector's tilt {ours_sd:.2f} of it")
    print(f"  => one click's scatter {click:.2f} px; offset the two ends share {shared:.2f} px")

    # labels drawn around an exactly right line: each end clicked with that scatter, the line's
    # heights floored at the 13 columns; the line's place within its pixel row and its slope as
    # the labels' own
    slopes = np.array([np.polyfit(xs, d["y_coordinate"], 1)[0] for d in labels.values()])
    rng = np.random.default_rng(3)
    u = xs / xs[-1]
    n = 200_000
    true = rng.uniform(0, 1, (n, 1)) + rng.choice(slopes, (n, 1)) * xs
    for sd in (click * 0.9, click, click * 1.1):
        clicked = true + rng.normal(0, sd, (n, 1)) * (1 - u) + rng.normal(0, sd, (n, 1)) * u
        err = true - np.floor(clicked)
        exact = float((np.abs(err).mean(axis=1) <= 2.0).mean())
        lowered = float((np.abs(err - 0.5).mean(axis=1) <= 2.0).mean())
        print(f"  click scatter {sd:.2f} px: the exact line is within 2 px of the labels on "
              f"{100 * exact:.1f}% of frames, the exact line 0.5 px up (the floor's mean) on "
              f"{100 * lowered:.1f}%")

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
