#!/usr/bin/env python3
"""The simulation's real-time factor unpaced (`alight simulate --gcs ... --speed 0 --engaged`)
without a browser and with one on the station's page (Debian's Chromium, headless, as
tools/gcs_check.py drives it, but with no probe reading the page), in interleaved pairs so that
the machine's drift falls on both alike.

Prints one JSON object: each run's factor, the medians, the drop with a browser, and the
browser's CPU seconds by process kind. It reports; it asserts nothing (a timing is not a test).
"""
import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import tempfile
import time

from playwright.sync_api import sync_playwright

from gcs_check import CHROMIUM_ARGS, free_port


def chromium_cpu_s():
    """CPU seconds (user + system) of the running Chromium processes, by their --type."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmd = pathlib.Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
            stat = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if b"chrom" not in cmd.split(b" ")[0]:
            continue
        kind = "browser"
        if b"--type=" in cmd:
            kind = cmd.split(b"--type=", 1)[1].split(b" ")[0].decode()
        out[kind] = out.get(kind, 0.0) + (int(stat[11]) + int(stat[12])) / tick
    return out


def flight(a, browser):
    """One unpaced flight, watched by a page of `browser` when given: its real-time factor and
    the browser's CPU seconds over it."""
    out = pathlib.Path(tempfile.mkdtemp(prefix="alight-rtf-"))
    try:
        port = free_port()
        sim = subprocess.Popen(
            [a.alight, "simulate", "--scenario", a.scenario, "--gcs", f"127.0.0.1:{port}",
             "--out", str(out), "--speed", "0", "--engaged"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cpu = None
        if browser is not None:
            page = None
            while page is None and sim.poll() is None:
                try:
                    page = browser.new_page(viewport={"width": 1100, "height": 1000})
                    page.goto(f"http://127.0.0.1:{port}/", timeout=5000)
                except Exception:
                    page = None
                    time.sleep(0.05)
            before = chromium_cpu_s()
            sim.wait()
            after = chromium_cpu_s()
            cpu = {k: round(after[k] - before.get(k, 0.0), 2) for k in after}
            if page is not None:
                page.close()
        if sim.wait() != 0:
            raise RuntimeError(f"alight simulate exited with {sim.returncode}")
        summary = json.loads((out / "summary.json").read_text())
        return summary["real_time_factor"], cpu
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alight", default="target/release/alight")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--scenario", choices=["fixed-wing", "vtol"], default="fixed-wing")
    ap.add_argument("--pairs", type=int, default=6)
    a = ap.parse_args()
    alone, watched, cpu = [], [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=a.chromium, args=CHROMIUM_ARGS)
        try:
            for _ in range(a.pairs):
                alone.append(flight(a, None)[0])
                f, c = flight(a, browser)
                watched.append(f)
                cpu.append(c)
        finally:
            browser.close()
    m0, m1 = statistics.median(alone), statistics.median(watched)
    print(json.dumps({
        "scenario": a.scenario, "pairs": a.pairs, "cores": os.cpu_count(),
        "real_time_factor_alone": alone, "real_time_factor_watched": watched,
        "median_alone": m0, "median_watched": m1, "drop": 1.0 - m1 / m0,
        "browser_cpu_s": cpu,
    }))


if __name__ == "__main__":
    main()
