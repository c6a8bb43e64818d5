//! `alight eval target DIR`: scores a target method on an `alight render target` set.
//!
//! A frame "has the marker" when it is painted and at least partly in view (`present`).
//! Identification: found, with the reported centroid within a third of the marker's image size
//! of the true one; a find elsewhere is a wrong target. False positives: finds on frames without
//! the marker. Rotation error: `log(R_est R_true^-1)` in the camera frame, its length (median),
//! and the RMS of its component about the optical axis (z) and of each image-plane component
//! (x, y). Position error: `|t_est - t_true| / |t_true|`. The paper method's figures are its
//! vanishing-point attitude (it estimates no position).

use super::{frames_out, method_of, percent, print_summary, EvalArgs};
use crate::detectors::target::{add_times, record, TargetDetectors, TargetMethod};
use crate::marker_file::marker_of;
use crate::progress::frames_bar;
use crate::stats::{mean, median};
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
    let mut rows = Vec::new();
    for (place, v) in crate::jsonl::read(&truth)? {
        let at = || place.clone();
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
    let mut tally = TargetTally::default();
    let bar = frames_bar(rows.len());
    for r in &rows {
        bar.inc(1);
        let img = alight_image::io::read_gray(&a.dir.join(&r.frame))?;
        let t0 = std::time::Instant::now();
        let out = det.run(&img, &cam)?;
        tally.ms.push(t0.elapsed().as_secs_f64() * 1e3);
        add_times(&mut tally.times, &out.times());
        let rec = record(&r.frame, &out, &marker);
        if let Some(f) = frames_out.as_mut() {
            writeln!(f, "{}", serde_json::to_string(&rec)?)?;
        }
        tally.score(r, &rec);
    }
    bar.finish_and_clear();
    let summary = tally.summary(a, method, &marker.name, rows.len());
    let TargetTally {
        present,
        absent,
        with_pose,
        withheld,
        ..
    } = tally;
    let f = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    let headline = format!(
        "{}: method {}, marker {}, {} frames, {present} with the marker, {absent} without",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        marker.name,
        rows.len(),
    );
    let g = |k: &str| summary["stage_ms"][k].as_f64().unwrap_or(f64::NAN);
    let lines = [
        ("identified", percent(f("identified_rate"))),
        ("wrong target", percent(f("wrong_target_rate"))),
        ("false positives", percent(f("false_positive_rate"))),
        ("poses", format!("{with_pose} reported, {withheld} withheld as ambiguous")),
        ("rotation error", format!(
            "median {:.3} deg; RMS about the optical axis {:.3} deg, image x {:.3} deg, image y {:.3} deg",
            f("median_rotation_error_deg"),
            f("rms_rotation_error_optical_axis_deg"),
            f("rms_rotation_error_image_x_deg"),
            f("rms_rotation_error_image_y_deg")
        )),
        ("position error", format!("median {:.2}% of range", f("median_position_error_pct"))),
        ("time", format!(
            "{:.2} ms a frame: filtering and thresholding {:.2}, labelling {:.2}, moments {:.2}, attitude {:.2}",
            f("mean_ms_per_frame"),
            g("filtering_thresholding"),
            g("labelling"),
            g("moments"),
            g("attitude")
        )),
    ];
    print_summary(a.json, &summary, &headline, &lines)?;
    Ok(summary)
}

/// The target evaluation's counts and errors over a set.
#[derive(Default)]
struct TargetTally {
    /// Frames with the marker; of those identified near its centroid, and found elsewhere.
    present: usize,
    identified: usize,
    wrong: usize,
    /// Frames without the marker, and of those with one reported.
    absent: usize,
    false_pos: usize,
    /// Identified frames with a pose, and with the pose withheld as ambiguous.
    with_pose: usize,
    withheld: usize,
    /// Rotation errors (degrees): the whole, and about the image x, y and optical axes; the
    /// position error, % of the range.
    total: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    ez: Vec<f64>,
    pos: Vec<f64>,
    /// Stage times summed, and each frame's time, milliseconds.
    times: StageTimes,
    ms: Vec<f64>,
}

impl TargetTally {
    /// Scores frame `r`'s record `rec` against its truth.
    fn score(&mut self, r: &Row, rec: &serde_json::Value) {
        let found = rec["found"].as_bool() == Some(true);
        if !r.present {
            self.absent += 1;
            self.false_pos += usize::from(found);
            return;
        }
        self.present += 1;
        if !found {
            return;
        }
        let c = &rec["centroid_px"];
        let near = match (r.centroid, c[0].as_f64(), c[1].as_f64()) {
            (Some(t), Some(u), Some(v)) => (u - t[0]).hypot(v - t[1]) < r.size_px / 3.0,
            _ => false,
        };
        if !near {
            self.wrong += 1;
            return;
        }
        self.identified += 1;
        if rec.get("pose_withheld").is_some_and(|w| !w.is_null()) {
            self.withheld += 1;
        }
        if let (Some(est), Some(truth)) = (rotation_of(&rec["R_cam_from_target"]), r.rotation) {
            self.with_pose += 1;
            let e = rotation_error(&est, &truth);
            self.total.push(e.norm().to_degrees());
            self.ex.push(e.x.to_degrees());
            self.ey.push(e.y.to_degrees());
            self.ez.push(e.z.to_degrees());
            if let (Some(t), Some(tt)) = (vec3_of(&rec["t_cam_m"]), r.t_cam) {
                self.pos.push((t - tt).norm() / tt.norm() * 100.0);
            }
        }
    }

    /// The set's summary over `frames` frames.
    fn summary(
        &self,
        a: &EvalArgs,
        method: TargetMethod,
        marker: &str,
        frames: usize,
    ) -> serde_json::Value {
        let (present, absent) = (self.present, self.absent);
        let n = frames.max(1) as f64;
        let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / n;
        json!({
            "set": a.dir.display().to_string(),
            "method": format!("{method:?}").to_lowercase(),
            "marker": marker,
            "frames": frames,
            "with_marker": present,
            "identified_rate": self.identified as f64 / present.max(1) as f64,
            "wrong_target_rate": self.wrong as f64 / present.max(1) as f64,
            "without_marker": absent,
            "false_positive_rate": self.false_pos as f64 / absent.max(1) as f64,
            "with_pose": self.with_pose,
            "pose_withheld": self.withheld,
            "median_rotation_error_deg": median(&mut self.total.clone()),
            "rms_rotation_error_optical_axis_deg": rms(&self.ez),
            "rms_rotation_error_image_x_deg": rms(&self.ex),
            "rms_rotation_error_image_y_deg": rms(&self.ey),
            "median_position_error_pct": median(&mut self.pos.clone()),
            "mean_ms_per_frame": mean(&self.ms),
            "stage_ms": {
                "filtering_thresholding": per(self.times.filter_threshold),
                "labelling": per(self.times.labelling),
                "moments": per(self.times.moments),
                "attitude": per(self.times.attitude),
            },
        })
    }
}
