//! `alight eval runway DIR`: scores a runway method on an `alight render runway` set.
//!
//! Frames count as "with a runway" when both threshold corners are in view (`present` in the
//! truth). Reported: the share found; the threshold-corner errors (both corners pooled, and the
//! worse of the two per frame); median absolute errors of heading, elevation and lateral angle
//! and the relative distance error, for the full pose and, beside it, for document 000's
//! vanishing-point angles from the same detection; false runways on frames without one. A strip
//! found without its threshold on a frame with one in view counts as partial, not found. Real
//! frames with runway labels (`--labels`) are scored in [`crate::eval_runway_real`].

use crate::camera_file::camera_for;
use crate::eval::{frames_bar, frames_out, mean, median, method_of, EvalArgs};
use crate::runway::{record, Found, RunwayDetectors, RunwayMethod};
use alight_geometry::runway::{ApproachState, RunwayModel};
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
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
    let text = std::fs::read_to_string(&truth).context("truth.jsonl")?;
    let mut rows = Vec::new();
    let mut model = None;
    for (i, line) in text.lines().enumerate() {
        let at = || format!("{} line {}", truth.display(), i + 1);
        let v: Value = serde_json::from_str(line).with_context(at)?;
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

pub fn run(a: &EvalArgs) -> Result<serde_json::Value> {
    if let Some(labels) = &a.labels {
        return crate::eval_runway_real::run(a, labels);
    }
    let method = method_of(&a.method, RunwayMethod::Default)?;
    let (rows, cam, model) = load(&a.dir)?;
    let mut det = RunwayDetectors::new(method, model);
    let mut frames_out = frames_out(a)?;
    let mut said = true;
    let (mut present, mut found, mut absent, mut false_runways) = (0usize, 0usize, 0usize, 0usize);
    let mut misplaced = 0usize;
    let mut partial = 0usize;
    let (mut corner, mut worse) = (Vec::new(), Vec::new());
    let mut full: [Vec<f64>; 4] = Default::default();
    let mut doc: [Vec<f64>; 3] = Default::default();
    let mut times = Vec::new();
    let bar = frames_bar(rows.len());
    for r in &rows {
        bar.inc(1);
        let path = a.dir.join(&r.frame);
        let (img, colour) = alight_image::io::read_frame(&path)?;
        let cam = camera_for(&Some(cam), img.width(), img.height(), &mut said)?;
        let t0 = std::time::Instant::now();
        let f = det.run(&img, colour.as_ref(), &cam, a.track)?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        if let Some(out) = frames_out.as_mut() {
            writeln!(
                out,
                "{}",
                serde_json::to_string(&record(&r.frame, &cam, f.as_ref()))?
            )?;
        }
        if !r.present {
            absent += 1;
            false_runways += f.is_some() as usize;
            continue;
        }
        present += 1;
        let Some(f) = f else { continue };
        if matches!(f, Found::Strip(_)) {
            // a strip without its threshold: a set with the threshold in view scores corners
            partial += 1;
            continue;
        }
        found += 1;
        let (pts, full_state, doc_state) = match &f {
            Found::Model(m) => (
                [m.corners_px[0].1, m.corners_px[1].1],
                Some(m.state),
                m.document_state,
            ),
            Found::Paper(p, s) => ([p.threshold_left, p.threshold_right], None, *s),
            Found::Strip(_) => unreachable!("counted as partial above"),
        };
        let e: Vec<f64> = pts
            .iter()
            .zip(&r.corners)
            .map(|(p, t)| ((p.x - t[0]).powi(2) + (p.y - t[1]).powi(2)).sqrt())
            .collect();
        corner.extend(&e);
        worse.push(e[0].max(e[1]));
        misplaced += usize::from(e[0].max(e[1]) > MISPLACED_PX);
        if let Some(s) = full_state {
            let [h, el, la] = angle_errors(&s, r);
            full[0].push(h);
            full[1].push(el);
            full[2].push(la);
            if let Some(d) = s.distance_m {
                full[3].push((d / r.distance - 1.0).abs() * 100.0);
            }
        }
        if let Some(s) = doc_state {
            for (v, x) in doc.iter_mut().zip(angle_errors(&s, r)) {
                v.push(x);
            }
        }
    }
    bar.finish_and_clear();
    let med = |v: &[f64]| median(&mut v.to_vec());
    let mut stdout = std::io::stdout().lock();
    let summary = json!({
        "set": a.dir.display().to_string(),
        "method": format!("{method:?}").to_lowercase(),
        "track": a.track,
        "frames": rows.len(),
        "with_runway": present,
        "found_rate": found as f64 / present.max(1) as f64,
        "partial_rate": partial as f64 / present.max(1) as f64,
        "misplaced_rate": misplaced as f64 / found.max(1) as f64,
        "without_runway": absent,
        "false_runway_rate": false_runways as f64 / absent.max(1) as f64,
        "median_corner_error_px": med(&corner),
        "median_worse_corner_error_px": med(&worse),
        "median_heading_error_deg": med(&full[0]),
        "median_elevation_error_deg": med(&full[1]),
        "median_lateral_error_deg": med(&full[2]),
        "median_distance_error_pct": med(&full[3]),
        "document_median_heading_error_deg": med(&doc[0]),
        "document_median_elevation_error_deg": med(&doc[1]),
        "document_median_lateral_error_deg": med(&doc[2]),
        "mean_ms_per_frame": mean(&times),
    });
    if a.json {
        writeln!(stdout, "{}", serde_json::to_string(&summary)?)?;
        return Ok(summary);
    }
    let f = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    writeln!(
        stdout,
        "{}: method {}, {} frames, {} with a runway, {} without",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        rows.len(),
        present,
        absent
    )?;
    writeln!(
        stdout,
        "  found                      {:.1}%",
        100.0 * f("found_rate")
    )?;
    writeln!(
        stdout,
        "  misplaced (corner > {MISPLACED_PX} px) {:.1}% of those found",
        100.0 * f("misplaced_rate")
    )?;
    writeln!(
        stdout,
        "  false runways              {:.1}%",
        100.0 * f("false_runway_rate")
    )?;
    writeln!(
        stdout,
        "  threshold corner error     median {:.2} px (worse corner {:.2} px)",
        f("median_corner_error_px"),
        f("median_worse_corner_error_px")
    )?;
    writeln!(
        stdout,
        "  median errors              full pose   document (vanishing point)"
    )?;
    for (name, k) in [
        ("heading, deg", "heading"),
        ("elevation, deg", "elevation"),
        ("lateral angle, deg", "lateral"),
    ] {
        writeln!(
            stdout,
            "    {name:24} {:>9.3}   {:>9.3}",
            f(&format!("median_{k}_error_deg")),
            f(&format!("document_median_{k}_error_deg"))
        )?;
    }
    writeln!(
        stdout,
        "    {:24} {:>9.2}   {:>9}",
        "distance, %",
        f("median_distance_error_pct"),
        "-"
    )?;
    writeln!(
        stdout,
        "  time                       {:.1} ms a frame",
        f("mean_ms_per_frame")
    )?;
    Ok(summary)
}
