//! `alight runway` and `alight eval runway` end to end: the JSON contract on rendered frames,
//! errors on bad input, the evaluation summary, and no false runway on real frames.

mod common;

use common::{alight, json_lines, tmp};
use std::path::{Path, PathBuf};

fn render(dir: &Path, count: u32, extra: &[&str]) {
    common::render("runway", 12, dir, count, extra);
}

#[test]
fn runway_prints_the_json_contract() {
    let d = tmp("json");
    render(&d, 4, &[]);
    let frames: Vec<PathBuf> = (0..4).map(|i| d.join(format!("{i:04}.png"))).collect();
    let ov = d.join("overlay-out");
    let recs = json_lines(
        alight()
            .args(["runway", "--json", "--camera"])
            .arg(d.join("camera.toml"))
            .arg("--overlay")
            .arg(&ov)
            .args(&frames),
    );
    assert_eq!(recs.len(), 4);
    let mut found = 0;
    for r in &recs {
        assert!(r["frame"].is_string() && r["found"].is_boolean(), "{r}");
        if r["found"] == true {
            found += 1;
            for k in [
                "left_edge",
                "right_edge",
                "vanishing_point_px",
                "corners_px",
                "heading_deg",
                "elevation_deg",
                "lateral_deg",
                "distance_m",
                "lateral_m",
                "height_m",
                "R_cam_from_runway",
                "t_cam_m",
                "confidence",
            ] {
                assert!(!r[k].is_null(), "{k} missing in {r}");
            }
            for k in ["rho", "theta", "p0", "p1"] {
                assert!(!r["left_edge"][k].is_null(), "left_edge.{k}");
            }
            assert!(r["corners_px"].as_array().unwrap().len() >= 2);
            assert_eq!(r["R_cam_from_runway"].as_array().unwrap().len(), 3);
        }
        assert!(
            ov.join(r["frame"].as_str().unwrap()).exists(),
            "overlay written"
        );
    }
    assert!(found >= 3, "found {found} of 4");
    // the document's pipeline answers in the same contract
    let paper = json_lines(
        alight()
            .args(["runway", "--json", "--method", "paper", "--camera"])
            .arg(d.join("camera.toml"))
            .args(&frames),
    );
    for r in paper.iter().filter(|r| r["found"] == true) {
        assert!(r["vanishing_point_px"].is_array() && r["left_edge"]["rho"].is_number());
    }
}

#[test]
fn runway_bad_input_gives_one_line_error_and_keeps_output() {
    let d = tmp("bad");
    render(&d, 1, &[]);
    common::assert_bad_file_reported("runway", &d);
    for (flag, v) in [("--runway-width-m", "-3"), ("--runway-length-m", "nan")] {
        let out = alight()
            .args(["runway", flag, v])
            .arg(d.join("0000.png"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains(flag));
    }
}

#[test]
fn eval_runway_prints_the_summary() {
    let d = tmp("eval");
    render(&d, 6, &["--no-runway-fraction", "0.3"]);
    let s = json_lines(alight().args(["eval", "runway"]).arg(&d).arg("--json")).remove(0);

    for k in [
        "found_rate",
        "false_runway_rate",
        "median_corner_error_px",
        "median_heading_error_deg",
        "median_elevation_error_deg",
        "median_lateral_error_deg",
        "median_distance_error_pct",
        "document_median_heading_error_deg",
    ] {
        assert!(s[k].is_number(), "{k} in {s}");
    }
    assert_eq!(s["frames"], 6);
    // a horizon set is refused with a message naming it
    let out = alight()
        .args(["eval", "runway", "/nonexistent-set"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nonexistent-set"));
}

#[test]
fn real_runways_without_their_threshold_are_found_on_their_labelled_sides() {
    // Horizon-UAV frames with hand-made runway labels (tools/label_runways.py; the full set's
    // bars are in .ci/run): eight approaches with the near end below the frame, seven frames
    // of fields, tracks, roads and an apron. Measured: all eight found and placed, side error
    // median 1.17 px, no false runway
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/real/horizon-uav-runways");
    assert!(dir.exists(), "missing fixture {}", dir.display());
    let out = alight()
        .args(["eval", "runway"])
        .arg(&dir)
        .arg("--labels")
        .arg(dir.join("runways.jsonl"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = |k: &str| s[k].as_f64().unwrap();
    assert_eq!(f("with_runway"), 8.0, "{s}");
    assert_eq!(f("found_rate"), 1.0, "{s}");
    assert_eq!(f("placed_rate"), 1.0, "{s}");
    assert!(f("median_side_error_px") <= 2.0, "{s}");
    assert_eq!(f("false_runways"), 0.0, "{s}");
    // and each found frame says what a runway without its threshold tells
    let frames: Vec<PathBuf> = ["c2-converted.mp4-00.04.12.298-00.06.07.792_0.jpg"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let r = &json_lines(alight().args(["runway", "--json"]).args(&frames))[0];
    assert_eq!(r["found"], true, "{r}");
    assert_eq!(r["partial"], true, "{r}");
    assert_eq!(r["near_end_cut"], true, "{r}");
    assert!(r["distance_m"].is_null(), "{r}");
    assert!(
        r["heading_deg"].is_number() && r["height_m"].as_f64().unwrap() > 0.0,
        "{r}"
    );
}
