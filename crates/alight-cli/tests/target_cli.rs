//! `alight target` and `alight eval target` end to end: the JSON contract on rendered frames,
//! both methods, stage timings, marker files, errors on bad input, and the evaluation summary.

mod common;

use common::{alight, json_lines, run_ok, tmp};
use std::path::{Path, PathBuf};

fn render(dir: &Path, count: u32, extra: &[&str]) {
    common::render("target", 21, dir, count, extra);
}

fn frames(d: &Path, n: u32) -> Vec<PathBuf> {
    (0..n).map(|i| d.join(format!("{i:04}.png"))).collect()
}

#[test]
fn target_prints_the_json_contract_with_timings() {
    let d = tmp("target-json");
    render(&d, 5, &["--no-target-fraction", "0"]);
    let ov = d.join("overlay-out");
    let out = run_ok(
        alight()
            .args(["target", "--json", "--timings", "--camera"])
            .arg(d.join("camera.toml"))
            .arg("--overlay")
            .arg(&ov)
            .args(frames(&d, 5)),
    );
    let recs: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(recs.len(), 5);
    let mut found = 0;
    for r in &recs {
        assert!(r["frame"].is_string() && r["found"].is_boolean(), "{r}");
        assert!(r["candidates"].is_number());
        if r["found"] == true {
            found += 1;
            for k in [
                "origin_px",
                "centroid_px",
                "area_px",
                "match_error",
                "R_cam_from_target",
                "t_cam_m",
                "roll_deg",
                "pitch_deg",
                "yaw_deg",
                "confidence",
            ] {
                assert!(!r[k].is_null(), "{k} missing in {r}");
            }
            assert_eq!(r["hu"].as_array().unwrap().len(), 7);
            assert_eq!(r["corners_px"].as_array().unwrap().len(), 8);
            assert_eq!(r["R_cam_from_target"].as_array().unwrap().len(), 3);
        }
        assert!(ov.join(r["frame"].as_str().unwrap()).exists(), "overlay");
    }
    assert!(found >= 4, "found {found} of 5");
    // the paper's stage breakdown, per frame and in total
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("filtering and thresholding") && err.contains("labelling"));
    assert!(err.contains("moments") && err.contains("attitude") && err.contains("mean over 5"));
    // document 001's pipeline answers in the same contract, with its own angles
    let paper = json_lines(
        alight()
            .args(["target", "--json", "--method", "paper", "--camera"])
            .arg(d.join("camera.toml"))
            .args(frames(&d, 5)),
    );
    assert!(paper.iter().any(|r| r["document"]["alpha_deg"].is_number()));
    for r in paper.iter().filter(|r| r["found"] == true) {
        assert_eq!(r["method"], "paper");
        assert_eq!(r["hu"].as_array().unwrap().len(), 7);
    }
}

#[test]
fn the_paper_method_says_which_region_identification_refused() {
    let d = tmp("target-paper-refused");
    render(&d, 6, &["--no-target-fraction", "1"]);
    let recs = json_lines(
        alight()
            .args(["target", "--json", "--method", "paper", "--camera"])
            .arg(d.join("camera.toml"))
            .args(frames(&d, 6)),
    );
    let margin = 0.25;
    let mut refused = 0;
    for r in &recs {
        let (e, b) = if r["found"] == true {
            (&r["match_error"], &r["match_bound"])
        } else if r["candidates"].as_u64().unwrap() > 0 {
            refused += 1;
            let x = &r["rejected"][0];
            assert_eq!(x["centroid_px"].as_array().unwrap().len(), 2);
            (&x["match_error"], &x["match_bound"])
        } else {
            continue;
        };
        let (e, b) = (e.as_f64().unwrap(), b.as_f64().unwrap_or(f64::NEG_INFINITY));
        // reported exactly when within the bound and the margin
        assert_eq!(r["found"] == true, e <= b + margin, "{r}");
    }
    // distractors alone: moments refuse some of them (not all: see docs/methods/target.md)
    assert!(refused >= 1, "{recs:?}");
}

#[test]
fn a_helipad_marker_says_its_yaw_ambiguity() {
    let d = tmp("target-h");
    render(&d, 3, &["--marker", "h", "--no-target-fraction", "0"]);
    assert!(d.join("marker.toml").exists());
    let out = run_ok(
        alight()
            .args(["target", "--json", "--camera"])
            .arg(d.join("camera.toml"))
            .arg("--marker")
            .arg(d.join("marker.toml"))
            .args(frames(&d, 3)),
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("modulo 180"));
    let recs: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let found: Vec<_> = recs.iter().filter(|r| r["found"] == true).collect();
    assert!(found.len() >= 2);
    for r in found {
        assert_eq!(r["yaw_ambiguity_deg"], 180.0);
        assert_eq!(r["marker"], "H");
    }
}

#[test]
fn target_bad_input_gives_one_line_error_and_keeps_output() {
    let d = tmp("target-bad");
    render(&d, 1, &[]);
    common::assert_bad_file_reported("target", &d);
    // a marker file that is no polygon, a nonsense altitude range, an unknown marker
    let m = d.join("bow.toml");
    std::fs::write(&m, "outline = [[0,0],[1,1],[1,0],[0,1]]\n").unwrap();
    for (flag, v) in [
        ("--marker", m.to_string_lossy().into_owned()),
        ("--altitude-range-m", "5,2".to_string()),
        ("--altitude-range-m", "nan,3".to_string()),
        ("--marker", "no-such-marker".to_string()),
    ] {
        let out = alight()
            .args(["target", flag, &v])
            .arg(d.join("0000.png"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag} {v}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.lines().count() == 1 && (err.contains(flag) || err.contains("bow.toml")),
            "{err}"
        );
    }
}

#[test]
fn eval_target_prints_the_summary() {
    let d = tmp("target-eval");
    render(&d, 6, &["--no-target-fraction", "0.3"]);
    for method in ["default", "paper"] {
        let s = json_lines(
            alight()
                .args(["eval", "target", "--json", "--method", method])
                .arg(&d),
        )
        .remove(0);
        for k in [
            "identified_rate",
            "false_positive_rate",
            "median_rotation_error_deg",
            "rms_rotation_error_optical_axis_deg",
            "rms_rotation_error_image_x_deg",
            "rms_rotation_error_image_y_deg",
            "mean_ms_per_frame",
        ] {
            assert!(s[k].is_number(), "{k} in {s}");
        }
        assert_eq!(s["frames"], 6);
        assert!(s["stage_ms"]["labelling"].is_number());
    }
    let out = alight()
        .args(["eval", "target", "/nonexistent-set"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nonexistent-set"));
}
