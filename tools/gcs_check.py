#!/usr/bin/env python3
"""The ground station in a real browser: Debian's Chromium, headless, driven by Playwright
(the Chrome DevTools Protocol), against `alight simulate --gcs` on loopback.

Checks, against the simulation's own log (log.jsonl, camera/frames.jsonl, summary.json):
  - the page loads, connects, and Engage starts the approach;
  - the camera image and its overlay update (the canvas's pixels change from frame to frame);
  - the attitude indicator follows the roll: the bank it drew is the estimate's at that tick,
    and the estimate follows the simulated (true) roll;
  - Go around makes the simulated aircraft go around (the flight's phase and its outcome);
  - frame-to-screen latency (from the frame's capture on the wall clock to its draw in the page)
    at the camera's 10 frames a second: median and 95th percentile, against --max-latency-ms.

With --browsers N, N pages stay attached for the whole flight, and the simulation's frames are
counted against what it recorded (none lost) and its memory sampled (flat).

With --through-relay, the pages open a second station, `alight gcs --attach`, that serves the
flight's again: the same checks hold through it (the go-around goes back through it too).

Prints one JSON object; exits 1 when a check fails.
"""
import argparse
import json
import os
import pathlib
import shutil
import socket
import subprocess
import sys
import tempfile
import time

from playwright.sync_api import sync_playwright

CHROMIUM_ARGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port, proc, seconds=30):
    """Until something listens on loopback `port` (or `proc` ends, or `seconds` pass)."""
    deadline = time.time() + seconds
    while time.time() < deadline and proc.poll() is None:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError(f"nothing listens on 127.0.0.1:{port}")


def rss_kib(pid):
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return None


def canvas_digest(page, canvas_id):
    return page.evaluate(
        """(id) => { const c = document.getElementById(id);
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let h = 0; for (let i = 0; i < d.length; i += 61) h = (h * 31 + d[i]) >>> 0; return h; }""",
        canvas_id,
    )


def check_replay(a, browser, out, failures):
    """`alight gcs --replay OUT`: the slider moved to the middle of the flight shows that
    moment's frame and attitude."""
    port = free_port()
    gcs = subprocess.Popen([a.alight, "gcs", "--replay", str(out), "--listen", f"127.0.0.1:{port}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        page = browser.new_page(viewport={"width": 1100, "height": 1000})
        deadline = time.time() + 20
        while True:
            try:
                page.goto(f"http://127.0.0.1:{port}/", timeout=5000)
                break
            except Exception:
                if time.time() > deadline or gcs.poll() is not None:
                    raise
                time.sleep(0.3)
        page.wait_for_function("window.alightGcs && window.alightGcs.framesDrawn >= 1", timeout=10000)
        duration = float(page.get_attribute("#slider", "max"))
        frames = [json.loads(l) for l in (out / "camera" / "frames.jsonl").read_text().splitlines()]
        # between two frames, not on one's capture time
        t = round(frames[len(frames) // 2]["time_s"] + 0.03, 2)
        page.evaluate("""(t) => { const s = document.getElementById('slider'); s.value = String(t);
            s.dispatchEvent(new Event('input')); }""", t)
        page.wait_for_function(
            "(t) => window.alightGcs.rollDrawnAtS !== null && Math.abs(window.alightGcs.rollDrawnAtS - t) < 0.05",
            arg=t, timeout=10000)
        page.wait_for_timeout(500)
        s = page.evaluate("() => window.alightGcs")
        page.close()
    finally:
        gcs.kill()
        gcs.wait()
    log = [json.loads(l) for l in (out / "log.jsonl").read_text().splitlines() if l.strip()]
    k = max((k for k in log if k["time_s"] <= s["rollDrawnAtS"] + 1e-9), key=lambda k: k["time_s"])
    shown = k["truth"] if "north_m" in (k["estimate"] or {}) else k["estimate"]
    want_seq = max(f["seq"] for f in frames if f["time_s"] <= t + 1e-9)
    r = {"duration_s": duration, "at_s": t, "frame_seq": s["lastSeq"], "frame_seq_expected": want_seq,
         "roll_drawn_deg": s["rollDrawnDeg"],
         "roll_logged_deg": shown["roll_deg"] if shown else None}
    if s["lastSeq"] != want_seq or r["roll_logged_deg"] is None or abs(r["roll_drawn_deg"] - r["roll_logged_deg"]) > 1e-6:
        failures.append("the replay does not show the flight at the slider's time")
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alight", default="target/release/alight")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--scenario", choices=["fixed-wing", "vtol"], default="fixed-wing")
    ap.add_argument("--go-around-at-s", type=float,
                    help="simulated seconds into the landing at which Go around is pressed "
                         "(default 20 for the fixed wing, 8 for the VTOL)")
    ap.add_argument("--browsers", type=int, default=1)
    ap.add_argument("--no-go-around", action="store_true",
                    help="let the approach land (with --browsers: a whole flight watched)")
    ap.add_argument("--max-latency-ms", type=float, default=100.0)
    ap.add_argument("--through-relay", action="store_true",
                    help="open the pages on `alight gcs --attach` to the flight's station")
    ap.add_argument("--speed", type=float, default=1.0,
                    help="simulated seconds per wall second (0: as fast as it goes, engaged at once)")
    ap.add_argument("--screenshot", help="PNG of the page mid-approach")
    ap.add_argument("--screenshot-at-s", type=float, default=30.0)
    ap.add_argument("--out", help="the simulation's output folder (default: a temporary one)")
    a = ap.parse_args()
    vtol = a.scenario == "vtol"
    if a.go_around_at_s is None:
        a.go_around_at_s = 8.0 if vtol else 20.0

    out = pathlib.Path(a.out or tempfile.mkdtemp(prefix="alight-gcs-"))
    try:
        return watch(a, out)
    finally:
        if not a.out:
            shutil.rmtree(out, ignore_errors=True)


def watch(a, out):
    """Runs the simulation into `out` with the browsers on it; prints the result, returns the exit code."""
    vtol = a.scenario == "vtol"
    port = free_port()
    sim = subprocess.Popen(
        [a.alight, "simulate", "--scenario", a.scenario, "--gcs", f"127.0.0.1:{port}", "--out", str(out),
         "--speed", str(a.speed)]
        + (["--engaged"] if a.speed == 0 else []),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url = f"http://127.0.0.1:{port}/"
    result = {"scenario": a.scenario, "browsers": a.browsers}
    failures = []
    relay = None
    if a.through_relay:
        wait_for_port(port, sim)
        relay_port = free_port()
        relay = subprocess.Popen(
            [a.alight, "gcs", "--attach", url, "--listen", f"127.0.0.1:{relay_port}"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        url = f"http://127.0.0.1:{relay_port}/"
        result["through_relay"] = True
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=a.chromium, args=CHROMIUM_ARGS)
            pages = []
            deadline = time.time() + 30
            while not pages:
                try:
                    p = browser.new_page(viewport={"width": 1100, "height": 1000})
                    p.goto(url, timeout=5000)
                    pages.append(p)
                except Exception:
                    if time.time() > deadline or sim.poll() is not None:
                        raise
                    time.sleep(0.3)
            for _ in range(a.browsers - 1):
                p = browser.new_page(viewport={"width": 1100, "height": 1000})
                p.goto(url)
                pages.append(p)
            page = pages[0]
            for p in pages:
                p.wait_for_function("window.alightGcs && window.alightGcs.wsOpen", timeout=10000)
            rss = [(time.time() * 1000.0, rss_kib(sim.pid))]
            if a.speed != 0:
                page.click("#engage")
            page.wait_for_function("window.alightGcs.framesDrawn >= 5", timeout=20000)
            digests = set()
            samples = []
            shot = False
            pressed_at = None
            while sim.poll() is None:
                s = page.evaluate("""() => { const g = window.alightGcs;
                    return {t: g.rollDrawnAtS, roll: g.rollDrawnDeg, phase: g.phase,
                            frames: g.framesDrawn, open: g.wsOpen}; }""")
                if s["t"] is not None and s["roll"] is not None:
                    samples.append(s)
                if len(digests) < 50:
                    digests.add(canvas_digest(page, "camera"))
                if a.screenshot and not shot and s["t"] and s["t"] > a.screenshot_at_s:
                    page.screenshot(path=a.screenshot, full_page=True)
                    shot = True
                if (not a.no_go_around and pressed_at is None and s["t"]
                        and s["t"] >= a.go_around_at_s):
                    page.click("#go-around")
                    pressed_at = s["t"]
                if len(samples) % 20 == 0:
                    rss.append((time.time() * 1000.0, rss_kib(sim.pid)))
                if not s["open"]:
                    break
                time.sleep(0.1)
            seen = page.evaluate("() => window.alightGcs")
            others = [p.evaluate("() => window.alightGcs.framesDrawn") for p in pages[1:]]
            for p in pages:
                p.close()
            sim.wait(timeout=120)
            if sim.returncode == 0:
                result["replay"] = check_replay(a, browser, out, failures)
            browser.close()
    finally:
        try:
            sim.wait(timeout=120)
        except subprocess.TimeoutExpired:
            sim.kill()
        if relay:
            try:
                relay.wait(timeout=10)
            except subprocess.TimeoutExpired:
                relay.kill()
                relay.wait()
    if relay and relay.returncode != 0:
        failures.append(f"the relay exited {relay.returncode}: {relay.stderr.read()[-500:]}")
    stderr = sim.stderr.read() if sim.stderr else ""
    if sim.returncode != 0:
        print(json.dumps({"error": f"alight simulate exited {sim.returncode}", "stderr": stderr[-2000:]}))
        return 1

    summary = json.loads((out / "summary.json").read_text())
    log = [json.loads(l) for l in (out / "log.jsonl").read_text().splitlines() if l.strip()]
    recorded = sum(1 for l in (out / "camera" / "frames.jsonl").read_text().splitlines() if l.strip())
    by_time = {round(k["time_s"], 6): k for k in log}

    # the page: frames drawn, their pixels changing
    result["frames_drawn"] = seen["framesDrawn"]
    result["frames_recorded"] = recorded
    result["distinct_camera_images"] = len(digests)
    if seen["framesDrawn"] < 50 or len(digests) < 10:
        failures.append("the camera view did not update")
    # the view is the frame scaled alike both ways (the overlay is drawn in the frame's pixels)
    (fw, fh), (cw, ch) = seen["frameSize"], seen["canvasSize"]
    result["camera_scale"] = [cw / fw, ch / fh]
    if abs(cw / fw - ch / fh) > 0.01:
        failures.append("the camera view is not the frame's shape")

    # the attitude indicator: the bank drawn is the estimate's at that tick (the vehicle's own for
    # the VTOL, whose estimator has no attitude), and the estimate follows the truth
    drawn_err = []
    truth_err = []
    rolls = []
    for s in samples:
        # the fixed wing's log stamps a tick at its end, one control period (50 Hz) later
        k = by_time.get(round(s["t"] + (0 if vtol else 1 / 50), 6))
        if k is None or k["estimate"] is None:
            continue
        drawn_err.append(abs(s["roll"] - (k["truth"] if vtol else k["estimate"])["roll_deg"]))
        truth_err.append(abs(s["roll"] - k["truth"]["roll_deg"]))
        rolls.append(s["roll"])
    result["attitude_samples"] = len(drawn_err)
    if drawn_err:
        result["attitude_drawn_minus_estimate_max_deg"] = max(drawn_err)
        result["attitude_drawn_minus_truth_median_deg"] = sorted(truth_err)[len(truth_err) // 2]
        result["attitude_roll_span_deg"] = max(rolls) - min(rolls)
    if len(drawn_err) < 20:
        failures.append("too few attitude samples")
    elif max(drawn_err) > 1e-6 or result["attitude_drawn_minus_truth_median_deg"] > 2.0:
        failures.append("the attitude indicator does not follow the roll")

    # latency from capture to draw
    lat = sorted(seen["latenciesMs"])
    if lat:
        result["latency_ms_median"] = lat[len(lat) // 2]
        result["latency_ms_p95"] = lat[int(0.95 * (len(lat) - 1))]
        if a.browsers == 1 and result["latency_ms_median"] > a.max_latency_ms:
            failures.append(f"frame to screen latency over {a.max_latency_ms} ms")
    else:
        failures.append("no latency measured")

    # go-around
    result["outcome"] = summary["outcome"]
    result["real_time_factor"] = summary["real_time_factor"]
    if not a.no_go_around:
        result["go_around_pressed_at_s"] = pressed_at
        taken = [e for e in seen["events"] if e.get("control") == "go_around"]
        result["go_around_taken_at_s"] = taken[0]["time_s"] if taken else None
        result["go_around_round_trip_ms"] = taken[0].get("round_trip_ms") if taken else None
        first_ga = next((k["time_s"] for k in log if k.get("phase") == "go_around"), None)
        result["go_around_phase_from_s"] = first_ga
        if not taken or summary["outcome"] != "go_around" or first_ga is None:
            failures.append("Go around did not make the aircraft go around")
        elif first_ga > taken[0]["time_s"] + (0 if vtol else 1 / 50) + 1e-6:
            failures.append("the go-around did not reach the controller within one control period")

    if a.browsers > 1:
        result["frames_drawn_by_other_browsers_min"] = min(others) if others else None
        # memory while the flight is watched: from its first frame's capture to its last (wall
        # clock, as the frames record it); after that the simulation writes its report, which
        # is not the station's memory, while a page that lags may not yet know the flight is over
        captures = [json.loads(l)["capture_unix_ms"]
                    for l in (out / "camera" / "frames.jsonl").read_text().splitlines() if l.strip()]
        start, end = min(captures), max(captures)
        flying = [k for t, k in rss if k and start <= t <= end]
        result["rss_kib_first_last_max"] = [rss[0][1], flying[-1] if flying else None,
                                            max(flying) if flying else None]
        # over the flight's second half: flat once the queues and the history are full
        half = [k for t, k in rss if k and (start + end) / 2 <= t <= end]
        if len(half) < 3:
            failures.append("too few memory samples over the flight's second half")
        else:
            result["rss_kib_second_half_min_max"] = [min(half), max(half)]
            result["rss_kib_second_half"] = half
            if max(half) > min(half) + 4096:
                failures.append("memory grew over the flight's second half")
        if recorded != summary["vision"]["frames"]:
            failures.append("the simulation lost frames")
    result["failures"] = failures
    print(json.dumps(result))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
