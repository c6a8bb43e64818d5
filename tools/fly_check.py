#!/usr/bin/env python3
"""`alight fly` against an autopilot played by pymavlink, on loopback.

VTOL (`--mode vtol`, the default):

Renders frames of the T with exact truth (`alight render target`), encodes them as an MP4 with
ffmpeg, and runs `alight fly` on that video while this script plays the autopilot: HEARTBEAT at
1 Hz, ATTITUDE at 50 Hz and LOCAL_POSITION_NED at 30 Hz in its own clock (CLOCK_MONOTONIC plus an
offset), answering alight's TIMESYNC requests and, as PX4 does, sending its own. Optionally
MAVProxy forwards between the two. Every LANDING_TARGET is decoded by pymavlink and checked
against the render's truth:

- the frame and fields the autopilot expects (PX4: MAV_FRAME_LOCAL_NED; ArduPilot:
  MAV_FRAME_BODY_FRD; position_valid 1; distance = |x, y, z|);
- the position: the T's landing point (its area centroid) from the truth's pose, through the
  downward mount, the autopilot's attitude and position, within 2% of the range (median);
- time_usec: the frame's capture time (from alight's log, CLOCK_MONOTONIC) in the autopilot's
  clock within 1 ms: for ArduPilot directly; for PX4 after mapping it as PX4's receiver does,
  through the offset this script's own TIMESYNC requests measured.

Fixed wing (`--mode fixed-wing`): a rendered straight-in approach (`alight render runway
--sequence-step-m 2.5`: 25 m/s at 10 frames a second), the autopilot sending ATTITUDE, VFR_HUD,
LOCAL_POSITION_NED (the approach's velocity) and GPS_GLOBAL_ORIGIN; `alight fly --control
--runway-threshold ...` must send SET_ATTITUDE_TARGET at 10 Hz or more once it has an estimate
(finite, body rates ignored, addressed to the autopilot) and ODOMETRY whose position, turned back
into the runway frame by this script's own geodesy, is the state alight logged (within 5 cm),
and whose errors against the render's truth, seen from the threshold, are within half an ILS
needle's full scale (medians: the lateral angle within 1.25 deg, the elevation within 0.35 deg),
and the distance within 10% (the estimator's floor on a fix's range sigma: a short clip keeps
most of the first fixes' range error).

Both: the video is 10 frames a second, so the capture times alight gives its frames (from the
stream's presentation times, put on its clock) must be 100 ms apart a frame, within 1 ms (median;
the 95th percentile is reported beside the arrival times' spacing, which carries the pipes'
jitter).

Prints one JSON summary line and exits 1 when a bar is missed.
"""

import argparse
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

# the default T of CONVENTIONS.md: crossbar 1.00 x 0.25 m centred on the origin, stem 0.25 m wide
# reaching 0.75 m below the crossbar; its area centroid is the landing point
CROSSBAR_AREA = 1.0 * 0.25
STEM_AREA = 0.25 * 0.75
CENTROID = (0.0, STEM_AREA * (0.125 + 0.375) / (CROSSBAR_AREA + STEM_AREA), 0.0)

# the autopilot's state while the frames play: fixed, so that each message's expected value is
# known whatever frame the attitude sample meets
ATTITUDE = (0.05, -0.03, 0.7)  # roll, pitch, yaw, rad
POSITION = (3.0, -2.0, -4.0)  # NED, m
CLOCK_OFFSET_NS = 123_456_789_000  # the autopilot's clock ahead of CLOCK_MONOTONIC


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def mat_vec(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def world_from_body(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rz = [[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]
    ry = [[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]
    rx = [[1, 0, 0], [0, cr, -sr], [0, sr, cr]]
    return mat_mul(rz, mat_mul(ry, rx))


BODY_FROM_CAM = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # CONVENTIONS.md, downward mount


def quat_to_mat(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def angle_between(a, b):
    # the angle of a^T b, degrees
    t = sum(a[k][i] * b[k][i] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (t - 1) / 2))))


def median(v):
    v = sorted(v)
    return v[len(v) // 2] if v else float("nan")


FRAME_US = 100_000  # the videos' frame spacing, 10 frames a second


def spacing(frames):
    """How far consecutive frames' capture and arrival times are from the video's own spacing,
    ms (median and 95th percentile of each), and whether every capture time came from the
    stream's timestamps; frames dropped while the detector was busy leave a gap of whole
    frames."""
    cap, arr = [], []
    for a, b in zip(frames, frames[1:]):
        expected = (b["frame"] - a["frame"]) * FRAME_US
        cap.append(abs(b["capture_us"] - a["capture_us"] - expected) / 1000.0)
        arr.append(abs(b["arrival_us"] - a["arrival_us"] - expected) / 1000.0)
    p95 = lambda v: sorted(v)[int(0.95 * (len(v) - 1))] if v else float("nan")
    return {
        "capture_from_timestamps": all(f["capture_from"] == "timestamps" for f in frames),
        "capture_spacing_error_ms": [median(cap), p95(cap)],
        "arrival_spacing_error_ms": [median(arr), p95(arr)],
    }


def spacing_ok(s):
    return s["capture_from_timestamps"] and s["capture_spacing_error_ms"][0] <= 1.0


def render(alight, work, count, seed):
    cam = os.path.join(work, "camera.toml")
    with open(cam, "w") as f:
        f.write("width = 640\nheight = 480\nhfov_deg = 80.0\n")
    out = os.path.join(work, "set")
    subprocess.run([alight, "render", "target", "--count", str(count), "--seed", str(seed),
                    "--camera", cam, "--out", out], check=True, stdout=subprocess.DEVNULL)
    video = os.path.join(work, "descent.mp4")
    subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-framerate", "10", "-i",
                    os.path.join(out, "%04d.png"), "-c:v", "libx264", "-pix_fmt", "yuv420p",
                    "-crf", "10", video], check=True)
    with open(os.path.join(out, "truth.jsonl")) as f:
        truth = [json.loads(line) for line in f]
    return cam, video, truth


# the runway on the earth for the fixed-wing run, and the autopilot's local origin 800 m south
# and 300 m west of its threshold (flat earth, as alight's conversion)
THRESHOLD = (21.3, -157.9, 4.0, 75.0)  # lat, lon, alt m, heading deg
EARTH_R = 6_371_000.0
ORIGIN = (21.3 - 800.0 / (EARTH_R * math.pi / 180),
          -157.9 + 300.0 / (EARTH_R * math.pi / 180 * math.cos(math.radians(21.3))), 2.0)


def threshold_ned():
    k = EARTH_R * math.pi / 180
    return ((THRESHOLD[0] - ORIGIN[0]) * k,
            (THRESHOLD[1] - ORIGIN[1]) * k * math.cos(math.radians(ORIGIN[0])),
            ORIGIN[2] - THRESHOLD[2])


def rz(a):
    c, s_ = math.cos(a), math.sin(a)
    return [[c, -s_, 0], [s_, c, 0], [0, 0, 1]]


def fixed_wing(a):
    os.makedirs(a.work)
    cam = os.path.join(a.work, "camera.toml")
    with open(cam, "w") as f:
        f.write("width = 480\nheight = 320\nhfov_deg = 50.0\n")
    out = os.path.join(a.work, "set")
    subprocess.run([a.alight, "render", "runway", "--count", str(a.count), "--seed", str(a.seed),
                    "--sequence-step-m", "2.5", "--camera", cam, "--out", out], check=True,
                   stdout=subprocess.DEVNULL)
    video = os.path.join(a.work, "approach.mp4")
    subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-framerate", "10", "-i",
                    os.path.join(out, "%04d.png"), "-c:v", "libx264", "-pix_fmt", "yuv420p",
                    "-crf", "10", video], check=True)
    truth = [json.loads(line) for line in open(os.path.join(out, "truth.jsonl"))]
    pos = [(-t["distance_m"], t["lateral_m"], -t["height_m"]) for t in truth]
    r_nr = rz(math.radians(THRESHOLD[3]))
    v_run = [(p1 - p0) * 10 for p0, p1 in zip(pos[0], pos[-1])]
    v_run = [v / (len(pos) - 1) for v in v_run]
    v_ned = mat_vec(r_nr, v_run)

    port = free_port()
    apm = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1,
                                     source_component=1, dialect="ardupilotmega")
    log = os.path.join(a.work, "log")
    fly = subprocess.Popen(
        [a.alight, "fly", "--mode", "fixed-wing", "--camera", cam, "--video", video,
         "--mavlink", f"udpout:127.0.0.1:{port}", "--autopilot", a.autopilot, "--control",
         "--runway-threshold", ",".join(str(x) for x in THRESHOLD), "--log", log],
        stdin=subprocess.DEVNULL, stderr=open(os.path.join(a.work, "fly.stderr"), "w"))
    mav = apm.mav
    targets, odos = [], []
    nxt = {"hb": 0.0, "att": 0.0, "pos": 0.0, "hud": 0.0, "origin": 0.0}
    t0 = time.monotonic()
    while fly.poll() is None and time.monotonic() - t0 < 120:
        now = time.monotonic()
        boot_ms = int((time.monotonic_ns() + CLOCK_OFFSET_NS) // 1_000_000) & 0xFFFFFFFF
        if apm.clients:
            if now >= nxt["hb"]:
                mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_FIXED_WING,
                                   mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0,
                                   mavutil.mavlink.MAV_STATE_ACTIVE)
                nxt["hb"] = now + 1.0
            if now >= nxt["att"]:
                mav.attitude_send(boot_ms, 0.0, 0.03, math.radians(THRESHOLD[3]), 0, 0, 0)
                nxt["att"] = now + 0.02
            if now >= nxt["pos"]:
                mav.local_position_ned_send(boot_ms, 0, 0, 0, *v_ned)
                nxt["pos"] = now + 0.05
            if now >= nxt["hud"]:
                mav.vfr_hud_send(25.0, 25.0, int(THRESHOLD[3]), 0, 0.0, 0.0)
                nxt["hud"] = now + 0.1
            if now >= nxt["origin"]:
                mav.gps_global_origin_send(int(ORIGIN[0] * 1e7), int(ORIGIN[1] * 1e7),
                                           int(ORIGIN[2] * 1e3))
                nxt["origin"] = now + 1.0
        m = apm.recv_match(blocking=True, timeout=0.005)
        if m is None:
            continue
        if m.get_type() == "TIMESYNC" and m.tc1 == 0:
            mav.timesync_send(time.monotonic_ns() + CLOCK_OFFSET_NS, m.ts1)
        elif m.get_type() == "SET_ATTITUDE_TARGET":
            targets.append((time.monotonic(), m))
        elif m.get_type() == "ODOMETRY":
            odos.append(m)
    if fly.poll() is None:
        fly.kill()
    fly_rc = fly.wait()
    frames = [json.loads(line) for line in open(os.path.join(log, "frames.jsonl"))]
    by_time = {f["time_usec"]: f for f in frames if f["sent"]}
    th = threshold_ned()
    r_rn = [[r_nr[j][i] for j in range(3)] for i in range(3)]
    errs, across, height, wrong = [], [], [], 0
    for m in odos:
        f = by_time.get(m.time_usec)
        if f is None:
            wrong += 1
            continue
        p_run = mat_vec(r_rn, [m.x - th[0], m.y - th[1], m.z - th[2]])
        logged = f["position_m"]
        if math.dist(p_run, logged) > 0.05:
            wrong += 1
        tr = pos[f["frame"]]
        errs.append(abs(p_run[0] - tr[0]) / abs(tr[0]))
        # angles seen from the threshold: atan2(lateral, distance), atan2(height, distance)
        across.append(abs(math.degrees(math.atan2(p_run[1], -p_run[0])
                                       - math.atan2(tr[1], -tr[0]))))
        height.append(abs(math.degrees(math.atan2(-p_run[2], -p_run[0])
                                       - math.atan2(-tr[2], -tr[0]))))
    span = targets[-1][0] - targets[0][0] if len(targets) > 1 else 0.0
    rate = (len(targets) - 1) / span if span > 0 else 0.0
    bad_targets = sum(1 for _, m in targets
                      if not (all(math.isfinite(x) for x in m.q) and 0 <= m.thrust <= 1
                              and m.type_mask == 7 and m.target_system == 1))
    summary = {
        "mode": "fixed-wing", "autopilot": a.autopilot, "fly_exit": fly_rc,
        "frames": len(frames), "runway_fixes": sum(1 for f in frames if f["found"]),
        "attitude_targets": len(targets), "attitude_target_hz": rate,
        "bad_attitude_targets": bad_targets, "odometry": len(odos),
        "odometry_not_the_estimate": wrong,
        "median_distance_error_pct": 100 * median(errs),
        "median_lateral_angle_error_deg": median(across),
        "median_elevation_error_deg": median(height),
        **spacing(frames),
    }
    print(json.dumps(summary))
    ok = (fly_rc == 0 and len(frames) >= 0.9 * len(truth) and len(targets) > 10 and rate >= 10
          and spacing_ok(summary)
          and bad_targets == 0 and len(odos) > 10 and wrong == 0
          and summary["median_distance_error_pct"] <= 10.0
          and summary["median_lateral_angle_error_deg"] <= 1.25
          and summary["median_elevation_error_deg"] <= 0.35)
    if not ok:
        print(f"fly_check: bar not met; see {a.work}", file=sys.stderr)
    sys.exit(0 if ok else 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--alight", required=True)
    ap.add_argument("--mode", choices=["vtol", "fixed-wing"], default="vtol")
    ap.add_argument("--autopilot", choices=["px4", "ardupilot"], required=True)
    ap.add_argument("--mavproxy", action="store_true", help="forward through MAVProxy")
    ap.add_argument("--work", required=True)
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=11)
    a = ap.parse_args()

    shutil.rmtree(a.work, ignore_errors=True)
    if a.mode == "fixed-wing":
        return fixed_wing(a)
    os.makedirs(a.work)
    cam, video, truth = render(a.alight, a.work, a.count, a.seed)

    ap_port = free_port()
    apm = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ap_port}", source_system=1,
                                     source_component=1, dialect="ardupilotmega")
    alight_port = ap_port
    mavproxy = None
    if a.mavproxy:
        alight_port = free_port()
        mavproxy = subprocess.Popen(
            [os.path.join(os.path.dirname(sys.executable), "mavproxy.py"),
             f"--master=udpout:127.0.0.1:{ap_port}", f"--out=udpin:127.0.0.1:{alight_port}",
             "--daemon", "--non-interactive", "--nowait",
             f"--state-basedir={a.work}", "--default-modules=", "--streamrate=-1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
        time.sleep(2.0)

    log = os.path.join(a.work, "log")
    fly = subprocess.Popen(
        [a.alight, "fly", "--mode", "vtol", "--camera", cam, "--video", video,
         "--mavlink", f"udpout:127.0.0.1:{alight_port}", "--autopilot", a.autopilot,
         "--log", log],
        stdin=subprocess.DEVNULL, stderr=open(os.path.join(a.work, "fly.stderr"), "w"))

    def ap_ns():
        return time.monotonic_ns() + CLOCK_OFFSET_NS

    mav = apm.mav
    autopilot_type = (mavutil.mavlink.MAV_AUTOPILOT_PX4 if a.autopilot == "px4"
                      else mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
    targets, bad, trips = [], 0, []
    next_hb = next_att = next_pos = next_ts = 0.0
    started = time.monotonic()
    while fly.poll() is None and time.monotonic() - started < 120:
        now = time.monotonic()
        boot_ms = (ap_ns() // 1_000_000) & 0xFFFFFFFF
        if apm.clients:  # the udpin side has heard from alight (or MAVProxy)
            if now >= next_hb:
                mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR, autopilot_type, 0, 0,
                                   mavutil.mavlink.MAV_STATE_ACTIVE)
                next_hb = now + 1.0
            if now >= next_att:
                mav.attitude_send(boot_ms, *ATTITUDE, 0.0, 0.0, 0.0)
                next_att = now + 0.02
            if now >= next_pos:
                mav.local_position_ned_send(boot_ms, *POSITION, 0.0, 0.0, 0.0)
                next_pos = now + 1 / 30
            if a.autopilot == "px4" and now >= next_ts:
                mav.timesync_send(0, ap_ns())
                next_ts = now + 0.2
        m = apm.recv_match(blocking=True, timeout=0.005)
        if m is None:
            continue
        t = m.get_type()
        if t == "BAD_DATA":
            bad += 1
        elif t == "TIMESYNC":
            if m.tc1 == 0:
                mav.timesync_send(ap_ns(), m.ts1)
            else:
                rx = ap_ns()
                trips.append((rx - m.ts1, m.tc1 - (m.ts1 + rx) // 2))  # rtt, alight's - ours
        elif t == "LANDING_TARGET":
            targets.append(m)
    if fly.poll() is None:
        fly.kill()
    fly_rc = fly.wait()
    if mavproxy:
        mavproxy.terminate()
        mavproxy.wait()

    frames = [json.loads(line) for line in open(os.path.join(log, "frames.jsonl"))]
    by_time = {}
    for f in frames:
        if f["sent"]:
            by_time[f["time_usec"]] = f
    # PX4's view of alight's clock: its own round trips' shortest
    px4_offset_ns = min(trips)[1] if trips else None

    frame_ok = {"px4": mavutil.mavlink.MAV_FRAME_LOCAL_NED,
                "ardupilot": mavutil.mavlink.MAV_FRAME_BODY_FRD}[a.autopilot]
    wrong_fields, pos_err, time_err, rot_err, unmatched = 0, [], [], [], 0
    r_wb = world_from_body(*ATTITUDE)
    for m in targets:
        # BODY_FRD's x, y, z are the line of sight, as long as the distance (ArduPilot divides
        # them by it); LOCAL_NED's are a place
        los = math.sqrt(m.x ** 2 + m.y ** 2 + m.z ** 2)
        if not (m.frame == frame_ok and m.position_valid == 1 and m.type == 2 and m.distance > 0
                and (a.autopilot == "px4" or abs(los - m.distance) < 1e-3 * m.distance + 1e-3)):
            wrong_fields += 1
        f = by_time.get(m.time_usec)
        if f is None:
            unmatched += 1
            continue
        tr = truth[f["frame"]]
        if not tr.get("present", True):
            pos_err.append(float("inf"))
            continue
        r_ct = tr["R_cam_from_target"]
        p_cam = [a_ + b_ for a_, b_ in zip(mat_vec(r_ct, CENTROID), tr["t_cam_m"])]
        body = mat_vec(BODY_FROM_CAM, p_cam)
        r_bt = mat_mul(BODY_FROM_CAM, r_ct)
        if a.autopilot == "px4":
            expected = [p + q for p, q in zip(POSITION, mat_vec(r_wb, body))]
            expected_r = mat_mul(r_wb, r_bt)
        else:
            expected = body
            expected_r = r_bt
        rng = math.sqrt(sum(x * x for x in p_cam))
        got = (m.x, m.y, m.z)
        pos_err.append(math.sqrt(sum((g - e) ** 2 for g, e in zip(got, expected))) / rng)
        rot_err.append(angle_between(quat_to_mat(m.q), expected_r))
        capture_ap_us = f["capture_us"] + CLOCK_OFFSET_NS / 1000
        if a.autopilot == "px4":
            # PX4's receiver: its time = the sender's time - (sender's clock - its clock)
            mapped = (m.time_usec - px4_offset_ns / 1000) if px4_offset_ns is not None else math.inf
        else:
            mapped = m.time_usec
        time_err.append(abs(mapped - capture_ap_us) / 1000.0)

    present = [i for i, t in enumerate(truth) if t.get("present", True)]
    found_present = sum(1 for f in frames if f["found"] and f["frame"] in present)
    summary = {
        "autopilot": a.autopilot,
        "mavproxy": a.mavproxy,
        "fly_exit": fly_rc,
        "frames": len(frames),
        "frames_with_t": len(present),
        "found_with_t": found_present,
        "landing_targets_logged": sum(1 for f in frames if f["sent"]),
        "landing_targets_decoded": len(targets),
        "bad_data": bad,
        "wrong_fields": wrong_fields,
        "unmatched": unmatched,
        "median_position_error_pct": 100 * median(pos_err),
        "max_time_error_ms": max(time_err) if time_err else None,
        "median_rotation_error_deg": median(rot_err),
        "timesync_round_trips": len(trips),
        **spacing(frames),
    }
    print(json.dumps(summary))
    # a frame that comes while the detector is busy is dropped, as from a live camera
    ok = (fly_rc == 0 and len(frames) >= 0.9 * len(truth) and len(targets) > 0
          and len(targets) == summary["landing_targets_logged"] and bad == 0
          and wrong_fields == 0 and unmatched == 0
          and summary["median_position_error_pct"] <= 2.0
          and summary["max_time_error_ms"] is not None and summary["max_time_error_ms"] <= 1.0
          and found_present >= 0.8 * len(present) and spacing_ok(summary))
    if not ok:
        print(f"fly_check: bar not met; see {a.work}", file=sys.stderr)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
