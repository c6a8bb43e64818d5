//! `alight simulate` end to end on a short approach: the output folder's contract
//! (`summary.json` fields, logs, report, frames) and errors on a bad scenario.

mod common;

use common::{alight, run_ok, tmp};

#[test]
fn simulate_writes_its_folder() {
    let d = tmp("simulate");
    let sc = d.join("short.toml");
    // 600 m out: the same loop as the default, in a third of the time
    std::fs::write(
        &sc,
        "seed = 3\n[approach]\nstart_distance_m = 600.0\nturbulence = \"calm\"\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = run_ok(alight().arg("simulate").arg(&sc).arg("--out").arg(&out));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("real time") && text.contains("report.html"),
        "{text}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "outcome",
        "touchdown_along_m",
        "touchdown_lateral_m",
        "sink_rate_mps",
        "bank_at_touchdown_deg",
        "max_abs_bank_last_100m_deg",
        "duration_s",
        "wall_s",
    ] {
        assert!(s.get(k).is_some(), "{k} in {s}");
    }
    assert!(["landed", "go_around", "crash"].contains(&s["outcome"].as_str().unwrap()));
    assert!(
        s["vision"]["runway_fixes"].as_u64().unwrap() > 20,
        "vision ran: {s}"
    );
    let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert!(csv.lines().count() > 1000 && csv.starts_with("time_s,"));
    let first = std::fs::read_to_string(out.join("log.jsonl")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(first.lines().next().unwrap()).unwrap();
    assert!(rec["truth"]["position_m"].is_array() && rec["command"]["elevator"].is_number());
    let report = common::report_data(&out);
    // the runway frames (every fifth), the runway drawn on them
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(
        frames.len() as u64,
        s["vision"]["frames"].as_u64().unwrap().div_ceil(5)
    );
    assert!(
        frames
            .iter()
            .filter(|f| f["header"]["overlay"]["runway"].is_object())
            .count()
            > 10
    );
}

#[test]
fn a_bad_scenario_is_named_in_one_line() {
    let d = tmp("simulate-bad");
    for (name, text) in [
        ("typo.toml", "[approach]\nstart_distanc_m = 600.0\n"),
        ("neg.toml", "[approach]\nairspeed_mps = -3.0\n"),
        ("turb.toml", "[approach]\nturbulence = \"storm\"\n"),
        (
            "nan.toml",
            "[autopilot.gains.bank]\nkp = nan\nki = 0.3\nmin = -0.4\nmax = 0.4\n",
        ),
    ] {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        let o = alight()
            .arg("simulate")
            .arg(&p)
            .arg("--out")
            .arg(d.join("o"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(name), "{err}");
    }
}

#[test]
fn a_campaign_of_no_runs_or_no_jobs_is_bad_usage() {
    let d = tmp("simulate-none");
    for (flag, rest) in [("--runs", None), ("--jobs", Some("--runs=2"))] {
        let o = alight()
            .args(["simulate", flag, "0"])
            .args(rest)
            .arg("--out")
            .arg(d.join("o"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(flag) && err.contains("0 is not in 1.."),
            "{err}"
        );
        assert!(!d.join("o").exists(), "{flag}: nothing written");
    }
}

#[test]
fn a_campaign_is_reproducible_whatever_the_jobs() {
    let d = tmp("campaign");
    let sc = d.join("short.toml");
    std::fs::write(&sc, "seed = 4\n[approach]\nstart_distance_m = 500.0\n").unwrap();
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let out = d.join(format!("out{jobs}"));
        let o = run_ok(
            alight()
                .arg("simulate")
                .arg(&sc)
                .args(["--runs", "2", "--jobs", jobs, "--out"])
                .arg(&out),
        );
        assert!(String::from_utf8_lossy(&o.stdout).contains("2 runs"));
        let c: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap())
                .unwrap();
        let n: u64 = ["landed", "go_around", "crash"]
            .iter()
            .map(|k| c["outcomes"][k].as_u64().unwrap())
            .sum();
        assert_eq!(n, 2);
        assert!(c["landed_within_limits"].is_u64() && c["dispersion"].is_object());
        // every column but the wall time
        let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let wall = header.iter().position(|h| *h == "wall_s").unwrap();
        let rows: Vec<Vec<String>> = csv
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| *i != wall)
                    .map(|(_, c)| c.to_string())
                    .collect()
            })
            .collect();
        assert_eq!(rows.len(), 2);
        tables.push(rows);
    }
    assert_eq!(tables[0], tables[1], "the same seed gives the same runs");
}

#[test]
fn simulate_vtol_lands_on_the_t_and_writes_its_folder() {
    let d = tmp("simulate-vtol");
    let out = d.join("out");
    let o = run_ok(
        alight()
            .args(["simulate", "--scenario", "vtol", "--seed", "21", "--out"])
            .arg(&out),
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("T's centre") && text.contains("report.html"),
        "{text}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "outcome",
        "touchdown_error_m",
        "touchdown_north_m",
        "touchdown_east_m",
        "descent_rate_mps",
        "tilt_at_touchdown_deg",
        "duration_s",
        "wall_s",
    ] {
        assert!(s.get(k).is_some(), "{k} in {s}");
    }
    assert_eq!(s["outcome"], "landed", "{s}");
    assert!(s["touchdown_error_m"].as_f64().unwrap() <= 0.3, "{s}");
    assert!(
        s["vision"]["fixes"].as_u64().unwrap() > 50,
        "vision ran: {s}"
    );
    let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert!(csv.starts_with("time_s,phase,") && csv.lines().count() > 1000);
    let first = std::fs::read_to_string(out.join("log.jsonl")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(first.lines().next().unwrap()).unwrap();
    assert!(rec["truth"]["relative_ned_m"].is_array() && rec["phase"].is_string());
    let report = common::report_data(&out);
    let with_t = report["frames"].as_array().unwrap().iter();
    assert!(
        with_t
            .filter(|f| f["header"]["overlay"]["target"].is_object())
            .count()
            > 10
    );
    // a bad [vtol] table is named in one line, and no output folder is made for it
    for (name, text, key) in [
        (
            "bad.toml",
            "[vtol]\nstart_height_m = -2.0\n",
            "start_height_m",
        ),
        (
            "nan.toml",
            "[vtol.gains]\nrate_p = nan\n",
            "vtol.gains.rate_p",
        ),
    ] {
        let bad = d.join(name);
        std::fs::write(&bad, text).unwrap();
        let o = alight()
            .arg("simulate")
            .arg(&bad)
            .args(["--scenario", "vtol", "--out"])
            .arg(d.join("o"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(name) && err.contains(key), "{err}");
        assert!(!d.join("o").exists());
    }
}

/// One VTOL landing through the MAVLink loop (`alight fly` beside the simulated vehicle playing
/// `autopilot`), and the same seed in process: the link's landing must be the in-process one's
/// within a few centimetres of wander (the link's timing is the machine's, not the simulation's).
fn a_vtol_landing_over_mavlink(autopilot: &str, frame: &str, seed: &str) {
    let d = tmp(&format!("simulate-link-{autopilot}"));
    let read = |p: std::path::PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let mut summaries = Vec::new();
    for link in [true, false] {
        let out = d.join(if link { "link" } else { "in-process" });
        let mut cmd = alight();
        cmd.args(["simulate", "--scenario", "vtol", "--seed", seed, "--out"])
            .arg(&out);
        if link {
            cmd.args(["--through-mavlink", "--autopilot", autopilot]);
        }
        run_ok(&mut cmd);
        summaries.push(read(out.join("summary.json")));
    }
    let (s, inp) = (&summaries[0], &summaries[1]);
    assert_eq!(s["outcome"], "landed", "{s}");
    assert!(s["touchdown_error_m"].as_f64().unwrap() <= 0.3, "{s}");
    let off = |k: &str| s[k].as_f64().unwrap() - inp[k].as_f64().unwrap();
    let apart = off("touchdown_north_m").hypot(off("touchdown_east_m"));
    assert!(
        apart < 0.15,
        "{apart} m from the in-process touchdown: {s} {inp}"
    );
    // every fix came over the link, each LANDING_TARGET read
    let link = &s["link"];
    let targets = link["landing_targets"].as_u64().unwrap();
    assert!(targets > 100, "{link}");
    assert_eq!(link["unread"], 0, "{link}");
    assert_eq!(s["vision"]["fixes"].as_u64().unwrap(), targets, "{s}");
    // the runtime's own logs: frames stamped by the stream, messages in the autopilot's frame
    let dir = d.join("link").join("link").join("fly");
    let frames = std::fs::read_to_string(dir.join("frames.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(frames.lines().next().unwrap()).unwrap();
    assert_eq!(first["capture_from"], "stream", "{first}");
    let mavlink = std::fs::read_to_string(dir.join("mavlink.jsonl")).unwrap();
    let sent: Vec<serde_json::Value> = mavlink
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .filter(|m: &serde_json::Value| {
            m["dir"] == "tx" && m["message"]["type"] == "LANDING_TARGET"
        })
        .collect();
    assert_eq!(sent.len() as u64, targets);
    assert!(
        sent.iter().all(|m| m["message"]["frame"]["type"] == frame),
        "{}",
        sent[0]
    );
}

#[test]
fn a_vtol_landing_closed_over_mavlink_to_px4_lands_as_in_process() {
    a_vtol_landing_over_mavlink("px4", "MAV_FRAME_LOCAL_NED", "1");
}

#[test]
fn a_vtol_landing_closed_over_mavlink_to_ardupilot_lands_as_in_process() {
    a_vtol_landing_over_mavlink("ardupilot", "MAV_FRAME_BODY_FRD", "2");
}

#[test]
fn a_fixed_wing_landing_closed_over_mavlink_lands_within_the_limits() {
    // `alight fly --mode fixed-wing --control` estimates and steers; the simulated aircraft
    // plays the autopilot and flies its attitude targets with its own inner loops
    let d = tmp("simulate-link-fixed-wing");
    let out = d.join("out");
    run_ok(
        alight()
            .args(["simulate", "--through-mavlink", "--seed", "1", "--out"])
            .arg(&out),
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["outcome"], "landed", "{s}");
    let f = |k: &str| s[k].as_f64().unwrap();
    assert!(f("touchdown_lateral_m").abs() <= 3.0, "{s}");
    assert!((100.0..=400.0).contains(&f("touchdown_along_m")), "{s}");
    assert!(f("sink_rate_mps") <= 1.5, "{s}");
    // steered by the link alone: targets at 10 Hz or more once the estimate exists, none stale
    let link = &s["link"];
    let targets = link["attitude_targets"].as_f64().unwrap();
    assert!(targets >= 10.0 * 0.8 * f("duration_s"), "{link}");
    assert_eq!(link["stale_ticks"], 0, "{link}");
    let mavlink =
        std::fs::read_to_string(out.join("link").join("fly").join("mavlink.jsonl")).unwrap();
    let odometry = mavlink
        .lines()
        .filter(|l| l.contains("\"dir\":\"tx\"") && l.contains("\"type\":\"ODOMETRY\""))
        .count();
    assert!(odometry > 100, "{odometry} ODOMETRY sent");
}
