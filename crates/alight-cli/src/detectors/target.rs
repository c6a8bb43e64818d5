//! The landing-target methods behind one front (`--method`), the JSON record of a frame, its
//! overlay and stage times: what `alight target`, `alight eval target` and `alight bench` run.

use crate::overlay;
use alight_detect::target::paper::{PaperFrame, PaperParams, PaperTargetDetector};
use alight_detect::target::{
    Expected, StageTimes, Target, TargetDetector, TargetFrame, TargetParams,
};
use alight_geometry::frames::Mount;
use alight_geometry::pose::{propagate, Pose};
use alight_geometry::target::{vehicle_attitude, Marker};
use alight_geometry::{Camera, Line2};
use alight_image::GrayImage;
use anyhow::{Context, Result};
use clap::ValueEnum;
use nalgebra::{Point2, Vector3};
use serde_json::{json, Value};
use std::time::Duration;

/// Target method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TargetMethod {
    /// Outline polygon, homography, pose refined on sub-pixel edges (default).
    Default,
    /// Document 001: median filter, threshold, labelling, area filter, Hu moments, Hough,
    /// vanishing points.
    Paper,
}

/// What either method found in a frame.
pub enum Outcome {
    /// The default method.
    Model(Box<TargetFrame>),
    /// Document 001's method.
    Paper(Box<PaperFrame>),
}

impl Outcome {
    /// Stage times of the frame.
    pub fn times(&self) -> StageTimes {
        match self {
            Outcome::Model(f) => f.times,
            Outcome::Paper(f) => f.times,
        }
    }
}

/// The detectors, made for the first frame's camera.
pub struct TargetDetectors {
    method: TargetMethod,
    expected: Expected,
    camera: Option<Camera>,
    default: Option<TargetDetector>,
    paper: Option<PaperTargetDetector>,
    /// What the last detector set up derived (the area range), for `--timings`.
    pub said: String,
}

impl TargetDetectors {
    /// Detectors for `method`, `marker` and the likely altitudes.
    pub fn new(method: TargetMethod, marker: Marker, altitude_m: (f64, f64)) -> Self {
        TargetDetectors {
            method,
            expected: Expected {
                marker,
                altitude_m,
                ..Expected::default()
            },
            camera: None,
            default: None,
            paper: None,
            said: String::new(),
        }
    }

    /// Runs the chosen method on a frame seen by `cam`.
    pub fn run(&mut self, img: &GrayImage, cam: &Camera) -> Result<Outcome> {
        if self.camera.as_ref() != Some(cam) {
            self.camera = Some(*cam);
            let e = &self.expected;
            let context = || {
                format!(
                    "marker {} at {}-{} m is never wholly in this camera's view",
                    e.marker.name, e.altitude_m.0, e.altitude_m.1
                )
            };
            self.default = None;
            self.paper = None;
            match self.method {
                TargetMethod::Default => {
                    let p = TargetParams {
                        expected: e.clone(),
                        ..TargetParams::default()
                    };
                    let d = TargetDetector::new(cam, p).with_context(context)?;
                    let (lo, hi) = d.area_range_px();
                    self.said = format!("regions of {lo:.0}-{hi:.0} px are tried");
                    self.default = Some(d);
                }
                TargetMethod::Paper => {
                    let p = PaperParams {
                        expected: e.clone(),
                        ..PaperParams::default()
                    };
                    let d = PaperTargetDetector::new(cam, p).with_context(context)?;
                    let (lo, hi) = d.area_range_px();
                    self.said = format!("area filter {lo:.0}-{hi:.0} px");
                    self.paper = Some(d);
                }
            }
        }
        Ok(match self.method {
            TargetMethod::Default => Outcome::Model(Box::new(
                self.default
                    .as_mut()
                    .context("target detector")?
                    .detect(img)?,
            )),
            TargetMethod::Paper => Outcome::Paper(Box::new(
                self.paper.as_mut().context("paper detector")?.detect(img)?,
            )),
        })
    }
}

fn rows(m: &nalgebra::Matrix3<f64>) -> Vec<Vec<f64>> {
    (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect()
}

fn pt(p: &Point2<f64>) -> [f64; 2] {
    [p.x, p.y]
}

/// Attitude fields of a pose through the downward mount, degrees.
fn attitude_json(v: &mut Value, pose: &Pose) {
    let e = vehicle_attitude(pose, &Mount::Downward);
    v["R_cam_from_target"] = json!(rows(pose.rotation.matrix()));
    v["roll_deg"] = json!(e.roll.to_degrees());
    v["pitch_deg"] = json!(e.pitch.to_degrees());
    v["yaw_deg"] = json!(e.yaw.to_degrees());
}

fn default_json(v: &mut Value, t: &Target, marker: &Marker) {
    v["found"] = json!(true);
    v["origin_px"] = json!(pt(&t.origin_px));
    v["centroid_px"] = json!(pt(&t.centroid_px));
    v["area_px"] = json!(t.area_px);
    v["hu"] = json!(t.hu);
    v["match_error"] = json!(t.match_error);
    v["corners_px"] = json!(t.corners_px.iter().map(pt).collect::<Vec<_>>());
    v["reprojection_rms_px"] = json!(t.fit.rms_px);
    v["edge_points"] = json!(t.fit.points);
    v["support"] = json!(t.support);
    v["side_support"] = json!(t
        .side_support
        .iter()
        .map(|x| if x.is_finite() { json!(x) } else { Value::Null })
        .collect::<Vec<_>>());
    v["partial"] = json!(t.partial);
    if let Some((apart, chi2)) = t.mirror {
        v["mirror_apart_deg"] = json!(apart);
        v["mirror_chi2"] = json!(chi2);
    }
    v["confidence"] = json!(t.confidence);
    if let Some(a) = marker.yaw_ambiguity_deg() {
        v["yaw_ambiguity_deg"] = json!(a);
    }
    match &t.withheld {
        Some(alight_detect::target::PoseWithheld::Ambiguous { apart_deg, chi2 }) => {
            v["R_cam_from_target"] = Value::Null;
            v["t_cam_m"] = Value::Null;
            v["roll_deg"] = Value::Null;
            v["pitch_deg"] = Value::Null;
            v["yaw_deg"] = Value::Null;
            v["pose_withheld"] = json!(format!(
                "two planar solutions {apart_deg:.1} deg apart fit alike (chi2 difference {chi2:.1})"
            ));
        }
        None => {
            let p = &t.fit.pose;
            attitude_json(v, p);
            let tr = p.translation;
            v["t_cam_m"] = json!([tr.x, tr.y, tr.z]);
            v["height_m"] = json!(-p.camera_position().z);
            // one-sigma rotation (camera frame) and position of the marker origin
            let c = &t.fit.covariance;
            let s = |i: usize| c[(i, i)].max(0.0).sqrt();
            v["rotation_sigma_deg"] =
                json!([s(0).to_degrees(), s(1).to_degrees(), s(2).to_degrees()]);
            let pos = propagate(&t.fit, 0..0, |q| {
                let t = q.translation;
                [t.x, t.y, t.z]
            });
            v["t_cam_sigma_m"] = json!(pos);
        }
    }
}

/// The midline of two nearly parallel lines (the centre line of a bar).
fn midline(a: &Line2, b: &Line2) -> Line2 {
    let (na, nb) = (a.normal(), b.normal());
    let (rb, nb) = if na.dot(&nb) < 0.0 {
        (-b.rho, -nb)
    } else {
        (b.rho, nb)
    };
    let n = (na + nb).normalize();
    Line2::new((a.rho + rb) / 2.0, n.y.atan2(n.x))
}

/// The JSON record of one frame (CONVENTIONS.md's fields, then the detector's own).
pub fn record(name: &str, outcome: &Outcome, marker: &Marker) -> Value {
    match outcome {
        Outcome::Model(f) => {
            let mut v = json!({
                "frame": name,
                "found": false,
                "method": "default",
                "marker": marker.name,
                "candidates": f.candidates,
                "rejected": f.rejected.iter().map(|(p, why)| json!({"centroid_px": pt(p), "reason": why})).collect::<Vec<_>>(),
            });
            if let Some(t) = &f.target {
                default_json(&mut v, t, marker);
            }
            v
        }
        Outcome::Paper(f) => {
            let mut v = json!({
                "frame": name,
                "found": f.target.is_some(),
                "method": "paper",
                "marker": marker.name,
                "candidates": f.candidates,
            });
            if let Some(r) = &f.refused {
                v["rejected"] = json!([{
                    "centroid_px": pt(&r.centroid_px),
                    "match_error": r.match_error,
                    "match_bound": r.match_bound,
                    "reason": "its invariants are farther from the marker's than any expected view gives there",
                }]);
            }
            if let Some(t) = &f.target {
                v["centroid_px"] = json!(pt(&t.centroid_px));
                v["area_px"] = json!(t.area_px);
                v["hu"] = json!(t.hu);
                v["match_error"] = json!(t.match_error);
                v["match_bound"] = json!(t.match_bound);
                if let Some((a, b)) = &t.lines {
                    // the origin: where the stem's centre line meets the crossbar's
                    if let Some(o) = midline(&a[0], &a[1]).intersect(&midline(&b[0], &b[1])) {
                        v["origin_px"] = json!(pt(&o));
                    }
                }
                if let (Some(att), Some((va, vb))) = (&t.attitude, &t.vanishing_points) {
                    attitude_json(
                        &mut v,
                        &Pose {
                            rotation: att.rotation,
                            translation: Vector3::zeros(),
                        },
                    );
                    v["document"] = json!({
                        "alpha_deg": att.angles[0].to_degrees(),
                        "beta_deg": att.angles[1].to_degrees(),
                        "gamma_deg": att.angles[2].to_degrees(),
                        "vanishing_point_a": [va.x, va.y, va.z],
                        "vanishing_point_b": [vb.x, vb.y, vb.z],
                    });
                }
            }
            v
        }
    }
}

/// Draws a result over a frame.
pub fn draw(img: &GrayImage, outcome: &Outcome, marker: &Marker, cam: &Camera) -> image::RgbImage {
    let mut rgb = overlay::to_rgb(img);
    let (w, h) = (rgb.width(), rgb.height());
    match outcome {
        Outcome::Model(f) => {
            for (p, _) in &f.rejected {
                overlay::point(&mut rgb, pt(p), overlay::YELLOW);
            }
            if let Some(t) = &f.target {
                for p in &t.edge_points {
                    overlay::dot(&mut rgb, [p.x, p.y], overlay::YELLOW);
                }
                let poly: Vec<[f64; 2]> = t.corners_px.iter().map(pt).collect();
                overlay::polygon(&mut rgb, &poly, overlay::GREEN);
                let p = &t.fit.pose;
                let axis = |d: Vector3<f64>| cam.project(&p.to_cam(&d)).map(|q| pt(&q));
                let o = pt(&t.origin_px);
                let len = marker.extent_m() * 0.6;
                if let Some(x) = axis(Vector3::new(len, 0.0, 0.0)) {
                    overlay::segment(&mut rgb, o, x, overlay::RED);
                }
                if let Some(y) = axis(Vector3::new(0.0, len, 0.0)) {
                    overlay::segment(&mut rgb, o, y, overlay::CYAN);
                }
                overlay::point(&mut rgb, o, overlay::RED);
            }
        }
        Outcome::Paper(f) => {
            if let Some(t) = &f.target {
                if let Some((a, b)) = &t.lines {
                    for (l, c) in a
                        .iter()
                        .map(|l| (l, overlay::RED))
                        .chain(b.iter().map(|l| (l, overlay::CYAN)))
                    {
                        if let Some((p, q)) = l.clip(w, h) {
                            overlay::segment(&mut rgb, pt(&p), pt(&q), c);
                        }
                    }
                }
                overlay::point(&mut rgb, pt(&t.centroid_px), overlay::GREEN);
            }
        }
    }
    rgb
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// `stage a ms (p%), ...` for a set of stage times.
pub fn timing_line(t: &StageTimes) -> String {
    let parts = [
        ("filtering and thresholding", t.filter_threshold),
        ("labelling", t.labelling),
        ("moments", t.moments),
        ("attitude", t.attitude),
    ];
    let total: f64 = parts.iter().map(|p| ms(p.1)).sum();
    let each: Vec<String> = parts
        .iter()
        .map(|(n, d)| {
            format!(
                "{n} {:.2} ms ({:.0}%)",
                ms(*d),
                100.0 * ms(*d) / total.max(1e-12)
            )
        })
        .collect();
    format!("{}; total {total:.2} ms", each.join(", "))
}

/// Adds stage times.
pub fn add_times(a: &mut StageTimes, b: &StageTimes) {
    a.filter_threshold += b.filter_threshold;
    a.labelling += b.labelling;
    a.moments += b.moments;
    a.attitude += b.attitude;
}
