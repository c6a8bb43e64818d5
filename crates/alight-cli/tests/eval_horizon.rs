//! Horizon figures on real frames nobody on this project made: the committed subsets of
//! `fixtures/real/` (the full sets are scored with `alight eval --need` in `.ci/run`). A missing
//! fixture fails the test.

mod common;

use common::{alight, render, run_ok, tmp};
use std::path::PathBuf;

fn data(set: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/real")
        .join(set);
    assert!(p.exists(), "missing data set {}", p.display());
    p
}

fn eval(set: &str, method: &str, track: bool) -> serde_json::Value {
    let mut c = alight();
    c.args(["eval", "horizon"])
        .arg(data(set))
        .args(["--method", method, "--json"]);
    if track {
        c.arg("--track");
    }
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn region_method_on_horizon_uav() {
    // the subset's 13 frames: measured 100% pass, mean angle 0.43 deg, median rho 0.57 px, mean
    // rho 1.78 px (the full set's bars are in .ci/run)
    let s = eval("horizon-uav", "region", false);
    let f = |k: &str| s[k].as_f64().unwrap();
    assert_eq!(f("pass_rate"), 1.0, "{s}");
    assert!(f("mean_angle_error_deg") <= 0.5, "{s}");
    assert!(f("median_rho_error_px") <= 0.7, "{s}");
    assert!(f("mean_rho_error_px") <= 2.0, "{s}");
    assert_eq!(f("false_alarms"), 0.0);
}

#[test]
fn edge_hough_method_on_horizon_uav() {
    // document 000's method lands on the strongest edge (treelines, runway edges): on the
    // subset measured 77% pass with a mean angle error of 12 deg, against the region method's
    // 100% and 0.43 deg
    let s = eval("horizon-uav", "edge", false);
    let f = |k: &str| s[k].as_f64().unwrap();
    assert!(f("pass_rate") >= 0.6, "{s}");
    assert!(
        f("mean_angle_error_deg") > 5.0,
        "the edge method should not match the region method: {s}"
    );
}

#[test]
fn auto_on_the_infrared_frames_one_by_one() {
    // the authors' 13 points a frame, each frame alone: measured 11 of 13 within 2 px, median
    // 1.25 px
    let s = eval("infrared-horizon", "auto", false);
    let f = |k: &str| s[k].as_f64().unwrap();
    assert!(f("within_2px_rate") >= 0.8, "{s}");
    assert!(f("median_vertical_error_px") <= 1.5, "{s}");
    assert_eq!(f("missed"), 0.0);
}

#[test]
fn the_report_draws_each_frame_and_the_worst() {
    let out = std::env::temp_dir().join(format!("alight-eval-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = alight()
        .args(["eval", "horizon", "--track", "--json", "--report"])
        .arg(&out)
        .arg(data("infrared-horizon"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let found = s["with_horizon"].as_u64().unwrap() - s["missed"].as_u64().unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 2, "two charts");
    // the first chart's first polyline: one vertex per frame with a line
    let pts = html
        .split("<polyline")
        .nth(1)
        .and_then(|p| p.split("points=\"").nth(1))
        .and_then(|p| p.split('"').next())
        .unwrap();
    assert_eq!(pts.split_whitespace().count() as u64, found);
    // six worst frames, each the frame's size, named in the page
    for k in 1..=6 {
        let name = format!("worst-{k:02}.png");
        let img = image::open(out.join(&name)).unwrap();
        assert_eq!((img.width(), img.height()), (384, 288));
        assert!(html.contains(&name));
    }
    assert!(!out.join("worst-07.png").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_table_prints_counts_as_counts_and_a_mean_of_nothing_as_na() {
    // the labelled points have no Hesse line to score angles against: those means are of nothing
    let out = alight()
        .args(["eval", "horizon"])
        .arg(data("infrared-horizon"))
        .args(["--method", "region"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let row = |k: &str| -> Vec<String> {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(k))
            .unwrap_or_else(|| panic!("no {k} row in\n{text}"));
        line.split_whitespace().map(str::to_string).collect()
    };
    assert_eq!(row("frames"), ["frames", "13"], "{text}");
    assert_eq!(row("mean_angle_error_deg")[1], "n/a", "{text}");
    let rate: f64 = row("within_2px_rate")[1].parse().unwrap();
    assert!((0.0..=1.0).contains(&rate) && row("within_2px_rate")[1].len() == 6);
}

#[test]
fn a_horizon_under_a_cloud_base_is_found_by_the_next_split() {
    // in these two frames the best coarse split lies on a cloud base ~50 px above the horizon,
    // beyond the refine's profiles, so they had abstained; the next split refines onto the
    // horizon (a 15-level step). Scored against the authors' 13 points, as `eval` does
    let dir = data("infrared-horizon");
    let labels = std::fs::read_to_string(dir.join("labels.jsonl")).unwrap();
    for name in ["2021-08-29-20-54-12.png", "2021-08-29-20-54-13.png"] {
        let out = alight()
            .args(["horizon", "--json"])
            .arg(dir.join("images").join(name))
            .output()
            .unwrap();
        assert!(out.status.success());
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(r["found"], true, "{name}: {r}");
        let label: serde_json::Value = labels
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .find(|v| v["raw_file"].as_str().unwrap().ends_with(name))
            .unwrap();
        let (p0, p1) = (&r["line"]["p0"], &r["line"]["p1"]);
        let (x0, y0, x1, y1) = (
            p0[0].as_f64().unwrap(),
            p0[1].as_f64().unwrap(),
            p1[0].as_f64().unwrap(),
            p1[1].as_f64().unwrap(),
        );
        let xs = label["x_coordinate"].as_array().unwrap();
        let ys = label["y_coordinate"].as_array().unwrap();
        let err = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| {
                let x = x.as_f64().unwrap();
                (y0 + (x - x0) * (y1 - y0) / (x1 - x0) - y.as_f64().unwrap()).abs()
            })
            .sum::<f64>()
            / xs.len() as f64;
        // measured 1.04 and 1.47 px
        assert!(err <= 2.0, "{name}: mean vertical error {err:.2} px");
    }
}

#[test]
fn a_missed_need_exits_1_and_a_met_one_0() {
    let run = |need: &str| {
        alight()
            .args([
                "eval", "horizon", "--method", "region", "--json", "--need", need,
            ])
            .arg(data("horizon-uav"))
            .output()
            .unwrap()
    };
    assert_eq!(run("pass_rate>=0.5").status.code(), Some(0));
    let missed = run("mean_angle_error_deg<=0.01");
    assert_eq!(missed.status.code(), Some(1));
    let err = String::from_utf8_lossy(&missed.stderr);
    assert!(
        err.contains("horizon-uav") && err.contains("measured"),
        "{err}"
    );
    // the summary is still printed in full
    let s: serde_json::Value = serde_json::from_slice(&missed.stdout).unwrap();
    assert_eq!(s["frames"], 13);
    // a field the summary lacks is bad usage, not a pass
    assert_eq!(run("pas_rate>=0").status.code(), Some(2));
}

#[test]
fn a_runway_set_is_scored_for_its_horizon() {
    // a runway render's `present` is the runway's; its horizon comes from its own field, so a set
    // of clean approaches scores as a horizon set would (these six: median 0.15 px, roll 0.004
    // deg; a horizon a dip's worth off, 3 px at 50 m, would fail)
    let dir = tmp("eval-runway-horizon");
    render("runway", 5, &dir, 6, &["--clean"]);
    let out = run_ok(alight().args(["eval", "horizon", "--json"]).arg(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["with_horizon"], 6, "{s}");
    assert!(s["median_rho_error_px"].as_f64().unwrap() < 0.3, "{s}");
    assert!(s["median_roll_error_deg"].as_f64().unwrap() < 0.05, "{s}");
}
