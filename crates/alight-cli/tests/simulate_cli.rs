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
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("frame_0.png"));
    assert!(out.join("frame_0.png").exists());
}

#[test]
fn a_bad_scenario_is_named_in_one_line() {
    let d = tmp("simulate-bad");
    for (name, text) in [
        ("typo.toml", "[approach]\nstart_distanc_m = 600.0\n"),
        ("neg.toml", "[approach]\nairspeed_mps = -3.0\n"),
        ("turb.toml", "[approach]\nturbulence = \"storm\"\n"),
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
