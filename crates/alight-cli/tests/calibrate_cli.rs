//! `alight calibrate --from-horizon` against rendered horizons through lenses of known
//! distortion, and its bad inputs.

mod common;
use common::{alight, json_lines, tmp};
use std::path::{Path, PathBuf};

fn render(dir: &Path, camera: &str) -> Vec<PathBuf> {
    std::fs::write(dir.join("lens.toml"), camera).unwrap();
    let out = dir.join("frames");
    common::run_ok(
        alight()
            .args([
                "render", "horizon", "--count", "24", "--seed", "3", "--camera",
            ])
            .arg(dir.join("lens.toml"))
            .arg("--out")
            .arg(&out),
    );
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    frames.sort();
    frames
}

fn kappa(frames: &[PathBuf], out: Option<&Path>) -> serde_json::Value {
    let mut c = alight();
    c.args(["calibrate", "--hfov-deg", "90", "--json", "--from-horizon"])
        .args(frames);
    if let Some(o) = out {
        c.arg("-o").arg(o);
    }
    json_lines(&mut c).remove(0)
}

#[test]
fn a_barrel_lens_is_read_from_the_horizons_bow_and_a_pinhole_is_not() {
    // the lens k1 -0.15, k2 0.01 at 90 deg straightens best, on exact lines, at lambda r_max^2
    // about -0.29 (alight_geometry::lens's test); measured here -0.25 +- 0.09 from 13 horizons,
    // and a pinhole camera's +0.05 +- 0.02 (curved skylines read as a little pincushion)
    let d = tmp("calibrate-barrel");
    let frames = render(
        &d,
        "width = 640\nheight = 480\nhfov_deg = 90\ndist = [-0.15, 0.01, 0, 0, 0]\n",
    );
    let s = kappa(&frames, Some(&d.join("camera.toml")));
    let k = s["kappa"].as_f64().unwrap();
    assert!((-0.45..=-0.15).contains(&k), "{s}");
    assert!(
        s["rms_px"].as_f64().unwrap() < s["rms_px_as_is"].as_f64().unwrap(),
        "{s}"
    );
    assert!(s["k1"].as_f64().unwrap() < -0.08, "{s}");
    // the camera file it writes is one alight reads
    let text = std::fs::read_to_string(d.join("camera.toml")).unwrap();
    let cam = alight_geometry::Camera::from_toml_str(&text).unwrap();
    assert!(cam.dist.k1 < -0.08 && (cam.hfov().to_degrees() - 90.0).abs() < 1e-6);

    let d = tmp("calibrate-pinhole");
    let frames = render(&d, "width = 640\nheight = 480\nhfov_deg = 90\n");
    let s = kappa(&frames, None);
    assert!(s["kappa"].as_f64().unwrap().abs() < 0.1, "{s}");
}

#[test]
fn bad_frames_are_named_in_one_line() {
    let d = tmp("calibrate-bad");
    let bad = d.join("broken.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let out = alight()
        .args(["calibrate", "--from-horizon"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.png") && err.lines().count() == 1,
        "{err}"
    );
    let out = alight()
        .args(["calibrate", "--hfov-deg", "0", "--from-horizon"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--hfov-deg"));
}
