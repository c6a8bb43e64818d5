//! `alight eval runway DIR --labels FILE`: scores a runway method on real frames against runway
//! labels (`tools/label_runways.py`: per frame its `kind`, `approach`, `side` or `none`, and
//! for approach frames the points of both side edges and the far corners where in view).
//!
//! Reported over the split asked for: on approach frames, the share found and the share placed
//! (both side lines within [`PLACED_PX`] of their labelled points, mean distance); the side
//! error, the mean distance of a side's labelled points from the detected line (over its
//! labelled length), as a median and the share within 3 px; the far corners' error where both
//! the labels and the detection have the far end; on frames without a runway, the false ones.
//! Frames of kind `side` (a runway in view but not ahead) are not scored.

use super::runway::run_frame;
use super::{frames_out, method_of, percent, print_summary, EvalArgs, Split};
use crate::detectors::runway::{Found, RunwayDetectors, RunwayMethod};
use crate::progress::frames_bar;
use crate::stats::{mean, median};
use alight_geometry::runway::RunwayModel;
use alight_geometry::Line2;
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use nalgebra::Point2;
use serde_json::{json, Value};
use std::path::Path;

/// A runway is placed on the labelled one when both its side lines are within this of their
/// labelled points (mean distance), pixels: another strip beside the runway (a taxiway, a
/// shoulder, a road) lies further off.
pub const PLACED_PX: f64 = 10.0;

/// One labelled frame.
struct Labelled {
    frame: String,
    kind: Kind,
    sides: [Vec<Point2<f64>>; 2],
    far_corners: Option<[Point2<f64>; 2]>,
}

#[derive(PartialEq)]
enum Kind {
    Approach,
    None,
}

fn load(path: &Path, split: Split) -> Result<Vec<Labelled>> {
    let mut out = Vec::new();
    for (place, v) in crate::jsonl::read(path)? {
        let at = || place.clone();
        let held_out = v["held_out"]
            .as_bool()
            .with_context(|| format!("{}: no held_out", at()))?;
        let keep = match split {
            Split::All => true,
            Split::Tuning => !held_out,
            Split::HeldOut => held_out,
        };
        let kind = match v["kind"].as_str() {
            Some("approach") => Kind::Approach,
            Some("none") => Kind::None,
            Some("side") => continue,
            _ => bail!("{}: kind must be approach, side or none", at()),
        };
        if !keep {
            continue;
        }
        let point = |p: &Value| -> Result<Point2<f64>> {
            Ok(Point2::new(
                p[0].as_f64().with_context(at)?,
                p[1].as_f64().with_context(at)?,
            ))
        };
        let points = |k: &str| -> Result<Vec<Point2<f64>>> {
            v[k]["points"]
                .as_array()
                .with_context(|| format!("{}: no {k} points", at()))?
                .iter()
                .map(point)
                .collect()
        };
        let (sides, far_corners) = if kind == Kind::Approach {
            let far = match v["far_corners"].as_array() {
                Some(c) if c.len() == 2 => Some([point(&c[0])?, point(&c[1])?]),
                _ => None,
            };
            ([points("left")?, points("right")?], far)
        } else {
            ([vec![], vec![]], None)
        };
        out.push(Labelled {
            frame: v["frame"].as_str().with_context(at)?.to_string(),
            kind,
            sides,
            far_corners,
        });
    }
    Ok(out)
}

/// The side lines of a result (left, right) and its far corners (left, right) when it has them.
fn sides_of(f: &Found) -> ([Line2; 2], Option<[Point2<f64>; 2]>) {
    match f {
        Found::Model(m) => {
            let far = |c| m.corners_px.iter().find(|(k, _)| *k == c).map(|(_, p)| *p);
            use alight_geometry::runway::Corner;
            let corners = far(Corner::FarLeft).zip(far(Corner::FarRight));
            ([m.left_edge, m.right_edge], corners.map(|(l, r)| [l, r]))
        }
        Found::Paper(p, _) => ([p.left_edge, p.right_edge], None),
        Found::Strip(s) => (
            [s.strip.left_edge, s.strip.right_edge],
            s.strip.far_end_visible.then_some(s.strip.far),
        ),
    }
}

fn mean_distance(line: &Line2, pts: &[Point2<f64>]) -> f64 {
    pts.iter()
        .map(|p| line.signed_distance(p).abs())
        .sum::<f64>()
        / pts.len().max(1) as f64
}

/// The real-runway evaluation's counts and errors over a split.
#[derive(Default)]
struct RealTally {
    /// Frames with a runway ahead; of those with a runway found, and placed (both sides within
    /// [`PLACED_PX`]).
    approach: usize,
    found: usize,
    placed: usize,
    /// Frames without a runway, and of those with one reported.
    none: usize,
    false_runways: usize,
    /// The placed sides' mean distances from their labels, and the far corners' errors, pixels.
    side_err: Vec<f64>,
    far_err: Vec<f64>,
    /// Detection times, milliseconds.
    times: Vec<f64>,
}

impl RealTally {
    /// Scores what was found in labelled frame `r`.
    fn score(&mut self, r: &Labelled, f: Option<&Found>) {
        if r.kind == Kind::None {
            self.none += 1;
            self.false_runways += usize::from(f.is_some());
            return;
        }
        self.approach += 1;
        let Some(f) = f else { return };
        self.found += 1;
        let (lines, far) = sides_of(f);
        let e = [
            mean_distance(&lines[0], &r.sides[0]),
            mean_distance(&lines[1], &r.sides[1]),
        ];
        if e[0].max(e[1]) > PLACED_PX {
            return;
        }
        self.placed += 1;
        self.side_err.extend(e);
        if let (Some(t), Some(d)) = (r.far_corners, far) {
            self.far_err.extend((0..2).map(|k| (t[k] - d[k]).norm()));
        }
    }

    /// The split's summary.
    fn summary(&self, a: &EvalArgs, labels: &Path, method: RunwayMethod) -> Value {
        let RealTally {
            approach,
            found,
            placed,
            none,
            false_runways,
            ref side_err,
            ref far_err,
            ref times,
        } = *self;
        let within3 = side_err.iter().filter(|&&e| e <= 3.0).count();
        json!({
            "set": a.dir.display().to_string(),
            "labels": labels.display().to_string(),
            "split": a.split.to_possible_value().map(|v| v.get_name().to_string()),
            "method": format!("{method:?}").to_lowercase(),
            "with_runway": approach,
            "found_rate": found as f64 / approach.max(1) as f64,
            "placed_rate": placed as f64 / approach.max(1) as f64,
            "median_side_error_px": median(&mut side_err.clone()),
            "sides_within_3px_rate": within3 as f64 / side_err.len().max(1) as f64,
            "far_corners": far_err.len(),
            "median_far_corner_error_px": median(&mut far_err.clone()),
            "without_runway": none,
            "false_runways": false_runways,
            "false_runways_per_30": 30.0 * false_runways as f64 / none.max(1) as f64,
            "mean_ms_per_frame": mean(times),
        })
    }
}

pub fn run(a: &EvalArgs, labels: &Path) -> Result<Value> {
    let method = method_of(&a.method, RunwayMethod::Default)?;
    let rows = load(labels, a.split)?;
    if rows.is_empty() {
        bail!("{}: no labelled frames in this split", labels.display());
    }
    let camera_file = crate::camera_file::read_opt(
        &a.dir
            .join("camera.toml")
            .exists()
            .then(|| a.dir.join("camera.toml")),
    )?;
    let mut det = RunwayDetectors::new(
        method,
        RunwayModel {
            width_m: 30.0,
            length_m: 1000.0,
        },
    );
    let mut frames_out = frames_out(a)?;
    let mut said = true;
    let mut t = RealTally::default();
    let bar = frames_bar(rows.len());
    for r in &rows {
        bar.inc(1);
        let (f, ms) = run_frame(
            a,
            &r.frame,
            &camera_file,
            &mut det,
            &mut said,
            &mut frames_out,
        )?;
        t.times.push(ms);
        t.score(r, f.as_ref());
    }
    bar.finish_and_clear();
    let summary = t.summary(a, labels, method);
    let (approach, none, false_runways) = (t.approach, t.none, t.false_runways);
    let far_err = &t.far_err;
    let f = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    let headline = format!(
        "{}: method {}, {} split, {approach} frames with a runway ahead, {none} without",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        summary["split"].as_str().unwrap_or("")
    );
    let lines = [
        ("found", percent(f("found_rate"))),
        (
            "placed",
            format!(
                "{} (both sides within {PLACED_PX} px)",
                percent(f("placed_rate"))
            ),
        ),
        (
            "side error",
            format!(
                "median {:.2} px, {} within 3 px",
                f("median_side_error_px"),
                percent(f("sides_within_3px_rate"))
            ),
        ),
        (
            "far corners",
            format!(
                "median {:.2} px over {}",
                f("median_far_corner_error_px"),
                far_err.len()
            ),
        ),
        (
            "false runways",
            format!(
                "{false_runways} of {none} ({:.2} per 30 frames)",
                f("false_runways_per_30")
            ),
        ),
        ("time", format!("{:.1} ms a frame", f("mean_ms_per_frame"))),
    ];
    print_summary(a.json, &summary, &headline, &lines)?;
    Ok(summary)
}
