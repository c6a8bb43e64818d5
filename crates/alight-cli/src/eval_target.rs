//! `alight eval target DIR`: scores a target method on an `alight render target` set.
//!
//! A frame "has the marker" when it is painted and at least partly in view (`present`).
//! Identification: found, with the reported centroid within a third of the marker's image size
//! of the true one; a find elsewhere is a wrong target. False positives: finds on frames without
//! the marker. Rotation error: `log(R_est R_true^-1)` in the camera frame, its length (median),
//! and the RMS of its component about the optical axis (z) and of each image-plane component
//! (x, y). Position error: `|t_est - t_true| / |t_true|`. The paper method's figures are its
//! vanishing-point attitude (it estimates no position).

use crate::eval::{frames_bar, frames_out, mean, median, method_of, EvalArgs};
use crate::marker_file::marker_of;
use crate::target::{add_times, record, TargetDetectors, TargetMethod};
use alight_detect::target::StageTimes;
use alight_geometry::pose::rotation_error;
use alight_geometry::target::Marker;
use anyhow::{bail, Context, Result};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde_json::{json, Value};
use std::io::Write;

struct Row {
    frame: String,
    present: bool,
    centroid: Option<[f64; 2]>,
    size_px: f64,
    rotation: Option<Rotation3<f64>>,
    t_cam: Option<Vector3<f64>>,
}

fn rotation_of(v: &Value) -> Option<Rotation3<f64>> {
    let m = Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap_or(f64::NAN));
    m.iter()
        .all(|x| x.is_finite())
        .then(|| Rotation3::from_matrix_unchecked(m))
}

fn vec3_of(v: &Value) -> Option<Vector3<f64>> {
    let t = Vector3::from_fn(|i, _| v[i].as_f64().unwrap_or(f64::NAN));
    t.iter().all(|x| x.is_finite()).then_some(t)
}

fn load(dir: &std::path::Path) -> Result<(Vec<Row>, alight_geometry::Camera, Marker)> {
    let truth = dir.join("truth.jsonl");
    if !truth.exists() {
        bail!(
            "{}: no truth.jsonl (make a set with `alight render target`)",
            dir.display()
        );
    }
    let cam = crate::camera_file::read(&dir.join("camera.toml"))?;
    let marker_file = dir.join("marker.toml");
    let marker = if marker_file.exists() {
        marker_of(&marker_file.to_string_lossy())?
    } else {
        Marker::default_t()
    };
    let text = std::fs::read_to_string(&truth).context("truth.jsonl")?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let at = || format!("{} line {}", truth.display(), i + 1);
        let v: Value = serde_json::from_str(line).with_context(at)?;
        if v.get("outline_px").is_none() {
            bail!("{}: not a target set (no outline_px)", at());
        }
        let outline: Vec<[f64; 2]> = v["outline_px"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|p| Some([p[0].as_f64()?, p[1].as_f64()?]))
            .collect();
        let pts: Vec<nalgebra::Point2<f64>> = outline
            .iter()
            .map(|p| nalgebra::Point2::new(p[0], p[1]))
            .collect();
        rows.push(Row {
            frame: v["frame"].as_str().with_context(at)?.to_string(),
            present: v["present"].as_bool().unwrap_or(false),
            centroid: v["centroid_px"]
                .as_array()
                .and_then(|c| Some([c.first()?.as_f64()?, c.get(1)?.as_f64()?])),
            size_px: alight_geometry::polygon::signed_area(&pts).abs().sqrt(),
            rotation: rotation_of(&v["R_cam_from_target"]),
            t_cam: vec3_of(&v["t_cam_m"]),
        });
    }
    Ok((rows, cam, marker))
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

pub fn run(a: &EvalArgs) -> Result<serde_json::Value> {
    let method = method_of(&a.method, TargetMethod::Default)?;
    let (rows, cam, marker) = load(&a.dir)?;
    let altitude = crate::marker_file::altitude_of(&a.altitude_range_m)?;
    let mut det = TargetDetectors::new(method, marker.clone(), altitude);
    let mut frames_out = frames_out(a)?;
    let (mut present, mut identified, mut wrong, mut absent, mut false_pos) = (0, 0, 0, 0, 0);
    let (mut with_pose, mut withheld) = (0usize, 0usize);
    let (mut total, mut ex, mut ey, mut ez, mut pos) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut times = StageTimes::default();
    let mut ms = Vec::new();
    let bar = frames_bar(rows.len());
    for r in &rows {
        bar.inc(1);
        let img = alight_image::io::read_gray(&a.dir.join(&r.frame))?;
        let t0 = std::time::Instant::now();
        let out = det.run(&img, &cam)?;
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        add_times(&mut times, &out.times());
        let rec = record(&r.frame, &out, &marker);
        if let Some(f) = frames_out.as_mut() {
            writeln!(f, "{}", serde_json::to_string(&rec)?)?;
        }
        let found = rec["found"].as_bool() == Some(true);
        if !r.present {
            absent += 1;
            false_pos += found as usize;
            continue;
        }
        present += 1;
        if !found {
            continue;
        }
        let c = &rec["centroid_px"];
        let near = match (r.centroid, c[0].as_f64(), c[1].as_f64()) {
            (Some(t), Some(u), Some(v)) => (u - t[0]).hypot(v - t[1]) < r.size_px / 3.0,
            _ => false,
        };
        if !near {
            wrong += 1;
            continue;
        }
        identified += 1;
        if rec.get("pose_withheld").is_some_and(|w| !w.is_null()) {
            withheld += 1;
        }
        if let (Some(est), Some(truth)) = (rotation_of(&rec["R_cam_from_target"]), r.rotation) {
            with_pose += 1;
            let e = rotation_error(&est, &truth);
            total.push(e.norm().to_degrees());
            ex.push(e.x.to_degrees());
            ey.push(e.y.to_degrees());
            ez.push(e.z.to_degrees());
            if let (Some(t), Some(tt)) = (vec3_of(&rec["t_cam_m"]), r.t_cam) {
                pos.push((t - tt).norm() / tt.norm() * 100.0);
            }
        }
    }
    bar.finish_and_clear();
    let n = rows.len().max(1) as f64;
    let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / n;
    let summary = json!({
        "set": a.dir.display().to_string(),
        "method": format!("{method:?}").to_lowercase(),
        "marker": marker.name,
        "frames": rows.len(),
        "with_marker": present,
        "identified_rate": identified as f64 / present.max(1) as f64,
        "wrong_target_rate": wrong as f64 / present.max(1) as f64,
        "without_marker": absent,
        "false_positive_rate": false_pos as f64 / absent.max(1) as f64,
        "with_pose": with_pose,
        "pose_withheld": withheld,
        "median_rotation_error_deg": median(&mut total.clone()),
        "rms_rotation_error_optical_axis_deg": rms(&ez),
        "rms_rotation_error_image_x_deg": rms(&ex),
        "rms_rotation_error_image_y_deg": rms(&ey),
        "median_position_error_pct": median(&mut pos.clone()),
        "mean_ms_per_frame": mean(&ms),
        "stage_ms": {
            "filtering_thresholding": per(times.filter_threshold),
            "labelling": per(times.labelling),
            "moments": per(times.moments),
            "attitude": per(times.attitude),
        },
    });
    let mut stdout = std::io::stdout().lock();
    if a.json {
        writeln!(stdout, "{}", serde_json::to_string(&summary)?)?;
        return Ok(summary);
    }
    let f = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    writeln!(
        stdout,
        "{}: method {}, marker {}, {} frames, {} with the marker, {} without",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        marker.name,
        rows.len(),
        present,
        absent
    )?;
    writeln!(
        stdout,
        "  identified                 {:.1}%",
        100.0 * f("identified_rate")
    )?;
    writeln!(
        stdout,
        "  wrong target               {:.1}%",
        100.0 * f("wrong_target_rate")
    )?;
    writeln!(
        stdout,
        "  false positives            {:.1}%",
        100.0 * f("false_positive_rate")
    )?;
    writeln!(
        stdout,
        "  poses                      {} reported, {} withheld as ambiguous",
        with_pose, withheld
    )?;
    writeln!(
        stdout,
        "  rotation error             median {:.3} deg; RMS about the optical axis {:.3} deg, image x {:.3} deg, image y {:.3} deg",
        f("median_rotation_error_deg"),
        f("rms_rotation_error_optical_axis_deg"),
        f("rms_rotation_error_image_x_deg"),
        f("rms_rotation_error_image_y_deg")
    )?;
    writeln!(
        stdout,
        "  position error             median {:.2}% of range",
        f("median_position_error_pct")
    )?;
    let s = &summary["stage_ms"];
    let g = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    writeln!(
        stdout,
        "  time                       {:.2} ms a frame: filtering and thresholding {:.2}, labelling {:.2}, moments {:.2}, attitude {:.2}",
        f("mean_ms_per_frame"),
        g("filtering_thresholding"),
        g("labelling"),
        g("moments"),
        g("attitude")
    )?;
    Ok(summary)
}
