//! `alight eval runway DIR`: scores a runway method on an `alight render runway` set.
//!
//! Frames count as "with a runway" when both threshold corners are in view (`present` in the
//! truth). Reported: the share found; the threshold-corner errors (both corners pooled, and the
//! worse of the two per frame); median absolute errors of heading, elevation and lateral angle
//! and the relative distance error, for the full pose and, beside it, for document 000's
//! vanishing-point angles from the same detection; false runways on frames without one. A strip
//! found without its threshold on a frame with one in view counts as partial, not found. Real
//! frames with runway labels (`--labels`) are scored in [`super::runway_real`].

use super::{frames_out, method_of, percent, print_summary, EvalArgs};
use crate::camera_file::camera_for;
use crate::detectors::runway::{record, Found, RunwayDetectors, RunwayMethod};
use crate::progress::frames_bar;
use crate::stats::{mean, median};
use alight_detect::Frames;
use alight_geometry::runway::{ApproachState, RunwayModel};
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::io::Write;

struct Row {
    frame: String,
    present: bool,
    corners: [[f64; 2]; 2],
    heading: f64,
    elevation: f64,
    lateral: f64,
    distance: f64,
}

fn load(dir: &std::path::Path) -> Result<(Vec<Row>, alight_geometry::Camera, RunwayModel)> {
    let truth = dir.join("truth.jsonl");
    if !truth.exists() {
        bail!(
            "{}: no truth.jsonl (make a set with `alight render runway`)",
            dir.display()
        );
    }
    let cam = crate::camera_file::read(&dir.join("camera.toml"))?;
    let mut rows = Vec::new();
    let mut model = None;
    for (place, v) in crate::jsonl::read(&truth)? {
        let at = || place.clone();
        let num = |k: &str| v[k].as_f64().with_context(|| format!("{}: no {k}", at()));
        if v.get("corners_px").is_none() {
            bail!("{}: not a runway set (no corners_px)", at());
        }
        let c = &v["corners_px"];
        let corner = |k: usize| -> Result<[f64; 2]> {
            Ok([
                c[k][0].as_f64().with_context(at)?,
                c[k][1].as_f64().with_context(at)?,
            ])
        };
        model.get_or_insert(RunwayModel {
            width_m: num("runway_width_m")?,
            length_m: num("runway_length_m")?,
        });
        rows.push(Row {
            frame: v["frame"].as_str().with_context(at)?.to_string(),
            present: v["present"].as_bool().unwrap_or(false),
            corners: [
                corner(0).unwrap_or([f64::NAN; 2]),
                corner(1).unwrap_or([f64::NAN; 2]),
            ],
            heading: num("heading_deg")?,
            elevation: num("elevation_deg")?,
            lateral: num("lateral_deg")?,
            distance: num("distance_m")?,
        });
    }
    let model = model.with_context(|| format!("{}: empty", truth.display()))?;
    Ok((rows, cam, model))
}

/// Angle errors of a state against a row: (heading, elevation, lateral), degrees, absolute.
fn angle_errors(s: &ApproachState, r: &Row) -> [f64; 3] {
    [
        (s.heading.to_degrees() - r.heading).abs(),
        (s.elevation.to_degrees() - r.elevation).abs(),
        (s.lateral.to_degrees() - r.lateral).abs(),
    ]
}

/// A found runway whose worse threshold corner is further than this from the truth is counted
/// as misplaced (another strip taken for the runway), pixels.
const MISPLACED_PX: f64 = 5.0;

/// Runs `det` on `frame` of the set (read from `a.dir`, seen through `camera`, or the default
/// camera for its size), its record written to `frames_out`: what it found and the time it took,
/// milliseconds.
pub fn run_frame(
    a: &EvalArgs,
    frame: &str,
    camera: &Option<alight_geometry::Camera>,
    det: &mut RunwayDetectors,
    said: &mut bool,
    frames_out: &mut Option<std::fs::File>,
) -> Result<(Option<Found>, f64)> {
    let (img, colour) = alight_image::io::read_frame(&a.dir.join(frame))?;
    let cam = camera_for(camera, img.width(), img.height(), said)?;
    let t0 = std::time::Instant::now();
    let found = det.run(&img, colour.as_ref(), &cam, Frames::tracked(a.track))?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    if let Some(out) = frames_out.as_mut() {
        let rec = record(frame, &cam, found.as_ref());
        writeln!(out, "{}", serde_json::to_string(&rec)?)?;
    }
    Ok((found, ms))
}

pub fn run(a: &EvalArgs) -> Result<serde_json::Value> {
    if let Some(labels) = &a.labels {
        return super::runway_real::run(a, labels);
    }
    let method = method_of(&a.method, RunwayMethod::Default)?;
    let (rows, cam, model) = load(&a.dir)?;
    let camera = Some(cam);
    let mut det = RunwayDetectors::new(method, model);
    let mut frames_out = frames_out(a)?;
    let mut said = true;
    let mut tally = RunwayTally::default();
    let bar = frames_bar(rows.len());
    for r in &rows {
        bar.inc(1);
        let (f, ms) = run_frame(a, &r.frame, &camera, &mut det, &mut said, &mut frames_out)?;
        tally.times.push(ms);
        tally.score(r, f);
    }
    bar.finish_and_clear();
    let summary = tally.summary(a, method, rows.len());
    let (present, absent) = (tally.present, tally.absent);
    let f = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    let headline = format!(
        "{}: method {}, {} frames, {present} with a runway, {absent} without",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        rows.len(),
    );
    let angle = |k: &str| {
        let (full, doc) = (
            f(&format!("median_{k}_error_deg")),
            f(&format!("document_median_{k}_error_deg")),
        );
        format!("{full:>9.3}   {doc:>9.3}")
    };
    let lines = [
        ("found", percent(f("found_rate"))),
        (
            "misplaced",
            format!(
                "{} of those found (a corner > {MISPLACED_PX} px)",
                percent(f("misplaced_rate"))
            ),
        ),
        ("false runways", percent(f("false_runway_rate"))),
        (
            "threshold corner error",
            format!(
                "median {:.2} px (worse corner {:.2} px)",
                f("median_corner_error_px"),
                f("median_worse_corner_error_px")
            ),
        ),
        (
            "median errors",
            "full pose   document (vanishing point)".to_string(),
        ),
        ("  heading, deg", angle("heading")),
        ("  elevation, deg", angle("elevation")),
        ("  lateral angle, deg", angle("lateral")),
        (
            "  distance, %",
            format!("{:>9.2}   {:>9}", f("median_distance_error_pct"), "-"),
        ),
        ("time", format!("{:.1} ms a frame", f("mean_ms_per_frame"))),
    ];
    print_summary(a.json, &summary, &headline, &lines)?;
    Ok(summary)
}

/// The rendered runway evaluation's counts and errors over a set.
#[derive(Default)]
struct RunwayTally {
    /// Frames with a runway; of those found with their threshold, found as a strip only, and
    /// found with a corner off by more than [`MISPLACED_PX`].
    present: usize,
    found: usize,
    partial: usize,
    misplaced: usize,
    /// Frames without a runway, and of those with one reported.
    absent: usize,
    false_runways: usize,
    /// Threshold corner errors, and each frame's worse corner, pixels.
    corner: Vec<f64>,
    worse: Vec<f64>,
    /// The full pose's heading, elevation and lateral angle errors (degrees) and distance
    /// error (%); the document's angles from the vanishing point.
    full: [Vec<f64>; 4],
    doc: [Vec<f64>; 3],
    /// Detection times, milliseconds.
    times: Vec<f64>,
}

impl RunwayTally {
    /// Scores what was found in frame `r` against its truth.
    fn score(&mut self, r: &Row, f: Option<Found>) {
        if !r.present {
            self.absent += 1;
            self.false_runways += usize::from(f.is_some());
            return;
        }
        self.present += 1;
        let (pts, full_state, doc_state) = match &f {
            None => return,
            // a strip without its threshold: a set with the threshold in view scores corners
            Some(Found::Strip(_)) => {
                self.partial += 1;
                return;
            }
            Some(Found::Model(m)) => (
                [m.corners_px[0].1, m.corners_px[1].1],
                Some(m.state),
                m.document_state,
            ),
            Some(Found::Paper(p, s)) => ([p.threshold_left, p.threshold_right], None, *s),
        };
        self.found += 1;
        let e: Vec<f64> = pts
            .iter()
            .zip(&r.corners)
            .map(|(p, t)| ((p.x - t[0]).powi(2) + (p.y - t[1]).powi(2)).sqrt())
            .collect();
        self.corner.extend(&e);
        self.worse.push(e[0].max(e[1]));
        self.misplaced += usize::from(e[0].max(e[1]) > MISPLACED_PX);
        if let Some(s) = full_state {
            let [h, el, la] = angle_errors(&s, r);
            self.full[0].push(h);
            self.full[1].push(el);
            self.full[2].push(la);
            if let Some(d) = s.distance_m {
                self.full[3].push((d / r.distance - 1.0).abs() * 100.0);
            }
        }
        if let Some(s) = doc_state {
            for (v, x) in self.doc.iter_mut().zip(angle_errors(&s, r)) {
                v.push(x);
            }
        }
    }

    /// The set's summary over `frames` frames.
    fn summary(&self, a: &EvalArgs, method: RunwayMethod, frames: usize) -> serde_json::Value {
        let med = |v: &[f64]| median(&mut v.to_vec());
        let (present, found, absent) = (self.present, self.found, self.absent);
        json!({
            "set": a.dir.display().to_string(),
            "method": format!("{method:?}").to_lowercase(),
            "track": a.track,
            "frames": frames,
            "with_runway": present,
            "found_rate": found as f64 / present.max(1) as f64,
            "partial_rate": self.partial as f64 / present.max(1) as f64,
            "misplaced_rate": self.misplaced as f64 / found.max(1) as f64,
            "without_runway": absent,
            "false_runway_rate": self.false_runways as f64 / absent.max(1) as f64,
            "median_corner_error_px": med(&self.corner),
            "median_worse_corner_error_px": med(&self.worse),
            "median_heading_error_deg": med(&self.full[0]),
            "median_elevation_error_deg": med(&self.full[1]),
            "median_lateral_error_deg": med(&self.full[2]),
            "median_distance_error_pct": med(&self.full[3]),
            "document_median_heading_error_deg": med(&self.doc[0]),
            "document_median_elevation_error_deg": med(&self.doc[1]),
            "document_median_lateral_error_deg": med(&self.doc[2]),
            "mean_ms_per_frame": mean(&self.times),
        })
    }
}
