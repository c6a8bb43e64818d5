#!/usr/bin/env python3
"""Runs `alight bench` and `tools/opencv_bench.py` on the same rendered frames and writes the
table beside OpenCV, with the ratio per row and the machine it ran on, into docs/benchmarks.md
(between its `bench_table` markers).

    .venv-opencv/bin/python tools/bench_table.py --alight target/release/alight
    .venv-opencv/bin/python tools/bench_table.py --alight A --alight-v2 B   # an x86-64-v2 build beside
    .venv-opencv/bin/python tools/bench_table.py --alight A --quick --out /tmp/b.md  # CI: it runs

Run it with the interpreter that has OpenCV (tools/requirements-opencv.txt); the OpenCV side runs
in a child process of the same interpreter. Nothing here asserts a time.
"""
import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile

BEGIN = "<!-- bench_table: begin (tools/bench_table.py writes this section) -->"
END = "<!-- bench_table: end -->"
KINDS = ("runway", "horizon", "target")


def jsonl(cmd, env=None):
    env = {**os.environ, **(env or {})}
    out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True, env=env).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def machine():
    model = "unknown CPU"
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    flags = ""
    try:
        text = pathlib.Path("/proc/cpuinfo").read_text()
        widest = [f for f in ("avx512f", "avx2", "sse4_2", "asimd") if f" {f}" in text]
        flags = widest[0] if widest else ""
    except OSError:
        pass
    rustc = subprocess.run(["rustc", "--version"], stdout=subprocess.PIPE, text=True).stdout.strip()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE,
                            text=True).stdout.strip()
    import cv2

    return (f"{model}, {os.cpu_count()} cores ({flags or 'no SIMD flag read'}), "
            f"{platform.system()} {platform.release()}; {rustc}; OpenCV {cv2.__version__}; "
            f"commit {commit or 'unknown'}")


# OpenCV picks its SIMD paths at run time; this keeps it to SSE, as an x86-64-v2 build of alight
OPENCV_WITHOUT_AVX = {"OPENCV_CPU_DISABLE": "AVX512-SKX,AVX512-CLX,AVX_VNNI,AVX2,AVX,FMA3,FP16"}


def measure(alight, sizes, count, repeat, jobs, with_opencv, tmp, opencv_env=None):
    """alight's rows and (optionally) OpenCV's on the same frames, keyed by (name, size, threads)."""
    ours, theirs = {}, {}
    for size in sizes:
        frames = pathlib.Path(tmp) / (size or "default")
        cmd = [alight, "bench", "--json", "--count", str(count), "--repeat", str(repeat),
               "--save-frames", str(frames)]
        if size:
            cmd += ["--size", size]
        if jobs and not size:
            cmd += ["--jobs", str(jobs)]
        for r in jsonl(cmd):
            ours[(r["name"], tuple(r["size"]), r["threads"])] = r
        if with_opencv:
            for kind in KINDS:
                cmd = [sys.executable, str(pathlib.Path(__file__).with_name("opencv_bench.py")),
                       "--frames", str(frames / kind), "--kind", kind, "--json",
                       "--repeat", str(repeat)]
                for r in jsonl(cmd, opencv_env):
                    theirs[(r["name"], tuple(r["size"]), 1)] = r
    return ours, theirs


def ms(x):
    return f"{x:.3f}" if x < 1 else f"{x:.2f}" if x < 100 else f"{x:.0f}"


def table(ours, theirs, v2, v2_cv):
    lines = []
    head = "| row | size | alight median ms | p95 ms | found | OpenCV median ms | alight / OpenCV |"
    rule = "| --- | --- | ---: | ---: | ---: | ---: | ---: |"
    if v2 is not None:
        head += " x86-64-v2 median ms | OpenCV without AVX | x86-64-v2 / OpenCV without AVX |"
        rule += " ---: | ---: | ---: |"
    lines += [head, rule]
    single = sorted((k for k in ours if k[2] == 1), key=lambda k: (k[1][0] * k[1][1], k[0]))
    for key in single:
        r = ours[key]
        cv = theirs.get(key)
        ratio = lambda x: f"{x['median_ms'] / cv['median_ms']:.2f}" if x and cv else ""
        row = (f"| `{key[0]}` | {key[1][0]}x{key[1][1]} | {ms(r['median_ms'])} | {ms(r['p95_ms'])} "
               f"| {r['found']}/{r['frames']} | {ms(cv['median_ms']) if cv else ''} | {ratio(r)} |")
        if v2 is not None:
            o, c = v2.get(key), v2_cv.get(key)
            both = f"{o['median_ms'] / c['median_ms']:.2f}" if o and c else ""
            row += f" {ms(o['median_ms']) if o else ''} | {ms(c['median_ms']) if c else ''} | {both} |"
        lines.append(row)
    batch = sorted(k for k in ours if k[2] > 1)
    if batch:
        lines += ["", "A batch over the same frames on several threads (wall time over frames):", "",
                  "| row | size | threads | ms a frame | one thread |", "| --- | --- | ---: | ---: | ---: |"]
        for key in batch:
            one = ours.get((key[0], key[1], 1))
            lines.append(f"| `{key[0]}` | {key[1][0]}x{key[1][1]} | {key[2]} | "
                         f"{ms(ours[key]['median_ms'])} | {ms(one['median_ms']) if one else ''} |")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alight", required=True, help="the alight binary (a release build)")
    ap.add_argument("--alight-v2", help="the same built with RUSTFLAGS='-C target-cpu=x86-64-v2'")
    ap.add_argument("--out", default="docs/benchmarks.md", help="the file whose section is written")
    ap.add_argument("--quick", action="store_true",
                    help="two frames, one pass, the default sizes only (so that CI runs it)")
    args = ap.parse_args()
    sizes = [None] if args.quick else [None, "1280x720", "1920x1080"]
    count, repeat = (2, 1) if args.quick else (8, 5)
    with tempfile.TemporaryDirectory() as tmp:
        ours, theirs = measure(args.alight, sizes, count, repeat, 2, True, tmp)
        v2 = v2_cv = None
        if args.alight_v2:
            v2, v2_cv = measure(args.alight_v2, sizes, count, repeat, None, True, tmp + "/v2",
                                OPENCV_WITHOUT_AVX)
    rerun = "tools/bench_table.py --alight target/release/alight"
    if args.alight_v2:
        rerun += " --alight-v2 ALIGHT_V2"
    section = [
        BEGIN,
        "## Every row of `alight bench` beside OpenCV",
        "",
        f"Measured on {machine()}, by `{rerun}`"
        f"{' (quick: two frames, one pass)' if args.quick else ''}. "
        f"Milliseconds a frame, one thread: the median and 95th percentile of single frames "
        f"({count} rendered frames a kind, `alight bench`'s defaults, {repeat} "
        f"pass{'es' if repeat != 1 else ''} after one unrecorded). OpenCV's rows are `tools/opencv_bench.py` on the same frames, "
        f"`cv2.setNumThreads(1)`; its chains stop at their Hough peaks. Found: the frames where "
        f"the detector found what it looks for. Below 1 in the ratio, alight is faster.",
        "",
        *table(ours, theirs, v2, v2_cv),
        END,
    ]
    out = pathlib.Path(args.out)
    text = out.read_text() if out.exists() else ""
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + "\n".join(section) + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + ("\n\n" if text else "") + "\n".join(section) + "\n"
    out.write_text(text)
    print(f"{out}: {len(ours)} rows of alight, {len(theirs)} of OpenCV")


if __name__ == "__main__":
    main()
