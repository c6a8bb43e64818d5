//! `alight eval horizon DIR`: score a horizon method on a labelled set and print the table.
//!
//! Sets are recognised by their label file: `label.csv` (Horizon-UAV: `filename,slope,offset`,
//! images in `images/`), `labels.jsonl` (InfML-HDD: 13 horizon points per frame), or `truth.jsonl`
//! (`alight render horizon`). Line errors: the angle between the lines; the Hesse-rho error, the
//! difference of the two lines' distances from the image centre (the peers' rho with the origin
//! at the centre, so it does not grow with the angle); the mean vertical error, the mean of
//! `|v_detected(u) - v_true(u)|` over the labelled points (InfML-HDD) or over all columns (renders).

mod report;
mod runway;
mod runway_real;
mod target;

use crate::camera_file::camera_for;
use crate::detectors::horizon::{Detectors, MethodArg};
use crate::stats::{mean, median};
use alight_detect::Frames;
use alight_geometry::attitude::predicted_horizon;
use alight_geometry::frames::Mount;
use alight_geometry::Line2;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use nalgebra::Point2;
use report::{Drawn, Report, Row};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum What {
    /// Horizon detection.
    Horizon,
    /// Runway detection and runway-relative pose (`alight render runway` sets).
    Runway,
    /// Landing-target identification and pose (`alight render target` sets).
    Target,
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// What to score.
    #[arg(value_enum)]
    what: What,
    /// The labelled set.
    pub dir: PathBuf,
    /// Method, as the subcommand takes it (horizon: auto, edge, prior, region; runway and
    /// target: default, paper).
    #[arg(long)]
    pub method: Option<String>,
    /// Track through the set in file order (a sequence).
    #[arg(long)]
    pub track: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Target: likely camera heights above the marker, metres, MIN,MAX.
    #[arg(long, default_value = "2,5")]
    pub altitude_range_m: String,
    /// Write per-frame results as JSON Lines to this file.
    #[arg(long)]
    pub frames_out: Option<PathBuf>,
    /// Horizon: write a page of the figures to this folder (`report.html`: each frame's error,
    /// the share within each error, the worst frames drawn).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Runway: labels of real frames in DIR (JSON Lines from `tools/label_runways.py`); the
    /// runway's side lines are scored against them.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// With `--labels`: the frames scored (the labels mark whole clips held out from tuning).
    #[arg(long, value_enum, default_value = "all")]
    pub split: Split,
    /// A bar on the summary, `FIELD>=X`, `FIELD<=X` or `FIELD==X` (repeatable): exit 1 when
    /// any is missed, naming the measured value.
    #[arg(long, value_parser = crate::need::parse)]
    pub need: Vec<crate::need::Need>,
}

/// Which labelled frames an evaluation scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Split {
    /// Every frame.
    All,
    /// The frames not held out.
    Tuning,
    /// The clips held out from tuning.
    HeldOut,
}

struct Item {
    path: PathBuf,
    name: String,
    truth: Truth,
}

enum Truth {
    /// A line (and, for renders, attitude truth and the prior).
    Line {
        line: Line2,
        roll_deg: Option<f64>,
        pitch_deg: Option<f64>,
        height_m: Option<f64>,
        prior: Option<(f64, f64)>,
        prior_error_deg: Option<f64>,
    },
    /// Labelled horizon points.
    Points(Vec<(f64, f64)>),
    /// No horizon to find: none in view (`faint` None), or one too faint or too hidden to count
    /// (`faint`, the exact line). A render's prior is kept: the attitude sensor still reports.
    Absent {
        faint: Option<Line2>,
        prior: Option<(f64, f64)>,
        prior_error_deg: Option<f64>,
        height_m: Option<f64>,
    },
}

fn load(dir: &Path) -> Result<(Vec<Item>, Option<alight_geometry::Camera>, &'static str)> {
    if dir.join("label.csv").exists() {
        return Ok((load_slope_offset(dir)?, None, "horizon-uav"));
    }
    if dir.join("labels.jsonl").exists() {
        return Ok((load_points(dir)?, None, "points"));
    }
    if dir.join("truth.jsonl").exists() {
        let cam = crate::camera_file::read(&dir.join("camera.toml"))?;
        return Ok((load_truth(dir)?, Some(cam), "render"));
    }
    bail!(
        "{}: no label.csv, labels.jsonl or truth.jsonl",
        dir.display()
    )
}

/// Horizon-UAV's `label.csv` (`filename,slope,offset`, the images in `images/`): each frame's
/// line `y = slope x + offset * 480`.
fn load_slope_offset(dir: &Path) -> Result<Vec<Item>> {
    let text = std::fs::read_to_string(dir.join("label.csv")).context("label.csv")?;
    let mut items = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 3 {
            bail!("label.csv line {}: expected filename,slope,offset", i + 1);
        }
        let (slope, offset): (f64, f64) = (
            f[1].parse().context("slope")?,
            f[2].parse().context("offset")?,
        );
        // y = slope x + offset * 480  <=>  -slope x + y = 480 offset, normalised
        let n = (slope * slope + 1.0).sqrt();
        let line = Line2::from_normal_point(
            nalgebra::Vector2::new(-slope / n, 1.0 / n),
            Point2::new(0.0, offset * 480.0),
        );
        items.push(Item {
            path: dir.join("images").join(f[0]),
            name: f[0].to_string(),
            truth: Truth::Line {
                line,
                roll_deg: None,
                pitch_deg: None,
                height_m: None,
                prior: None,
                prior_error_deg: None,
            },
        });
    }
    Ok(items)
}

/// InfML-HDD's `labels.jsonl`: each frame's labelled horizon points, in file-name order.
fn load_points(dir: &Path) -> Result<Vec<Item>> {
    let mut items = Vec::new();
    for (_, v) in crate::jsonl::read(&dir.join("labels.jsonl"))? {
        let xs = v["x_coordinate"].as_array().context("x_coordinate")?;
        let ys = v["y_coordinate"].as_array().context("y_coordinate")?;
        let pts = xs
            .iter()
            .zip(ys)
            .filter_map(|(x, y)| Some((x.as_f64()?, y.as_f64()?)))
            .collect();
        let raw = v["raw_file"].as_str().context("raw_file")?;
        items.push(Item {
            path: dir.join(raw),
            name: raw.to_string(),
            truth: Truth::Points(pts),
        });
    }
    items.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(items)
}

/// A render's `truth.jsonl` (`alight render horizon`, or `alight render runway`'s horizon):
/// each frame's line or its absence, with its attitude, height and prior.
fn load_truth(dir: &Path) -> Result<Vec<Item>> {
    let mut items = Vec::new();
    for (at, v) in crate::jsonl::read(&dir.join("truth.jsonl"))? {
        let name = v["frame"].as_str().context("frame")?.to_string();
        // a runway set's horizon is its own field (its `present` is the runway's), its height
        // above the sea apart from the runway's
        let runway_set = v.get("corners_px").is_some();
        let (l, height_key) = match runway_set {
            true => (&v["horizon"], "horizon_height_m"),
            false => (&v["line"], "height_m"),
        };
        if runway_set && v.get("horizon_height_m").is_none() {
            bail!("{at}: a runway set without its horizon (rendered before alight had it)");
        }
        let line = l["rho"]
            .as_f64()
            .zip(l["theta"].as_f64())
            .map(|(rho, theta)| Line2::new(rho, theta));
        let prior = v["prior_roll_deg"]
            .as_f64()
            .zip(v["prior_pitch_deg"].as_f64());
        let prior_error_deg = v["prior_error_deg"].as_f64().filter(|&e| e > 0.0);
        let present = match runway_set {
            true => line.is_some(),
            false => v["present"].as_bool() == Some(true),
        };
        let truth = match (present, line) {
            (true, Some(line)) => Truth::Line {
                line,
                roll_deg: v["roll_deg"].as_f64(),
                pitch_deg: v["pitch_deg"].as_f64(),
                height_m: v[height_key].as_f64(),
                prior,
                prior_error_deg,
            },
            (true, None) => bail!("{at}: present without a line"),
            (false, faint) => Truth::Absent {
                faint,
                prior,
                prior_error_deg,
                height_m: v[height_key].as_f64(),
            },
        };
        items.push(Item {
            path: dir.join(&name),
            name,
            truth,
        });
    }
    Ok(items)
}

/// (angle error deg, centre-rho error px) between two lines.
pub fn line_errors(a: &Line2, b: &Line2, w: u32, h: u32) -> (f64, f64) {
    let c = Point2::new((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let same = a.normal().dot(&b.normal()) >= 0.0;
    let (da, db) = (a.signed_distance(&c), b.signed_distance(&c));
    let rho = if same {
        (da - db).abs()
    } else {
        (da + db).abs()
    };
    (a.angle_to(b).to_degrees(), rho)
}

fn mean_vertical_error(det: &Line2, pts: &[(f64, f64)]) -> f64 {
    let errs: Vec<f64> = pts
        .iter()
        .map(|&(x, y)| det.v_at(x).map_or(f64::INFINITY, |v| (v - y).abs()))
        .collect();
    errs.iter().sum::<f64>() / errs.len().max(1) as f64
}

/// Writes a set's summary to standard output: one JSON line with `--json`; else `headline`,
/// then `lines` of (label, text), the labels aligned.
pub fn print_summary(
    json: bool,
    summary: &serde_json::Value,
    headline: &str,
    lines: &[(&str, String)],
) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if json {
        writeln!(out, "{}", serde_json::to_string(summary)?)?;
    } else {
        writeln!(out, "{headline}")?;
        let width = lines.iter().map(|(l, _)| l.len()).max().unwrap_or(0);
        for (label, text) in lines {
            writeln!(out, "  {label:width$}  {text}")?;
        }
    }
    out.flush()?;
    Ok(())
}

/// A rate (0 to 1) as a percentage to one place.
pub fn percent(rate: f64) -> String {
    format!("{:.1}%", 100.0 * rate)
}

/// The `--frames-out` file, created.
pub fn frames_out(a: &EvalArgs) -> Result<Option<std::fs::File>> {
    a.frames_out
        .as_ref()
        .map(|p| std::fs::File::create(p).with_context(|| format!("--frames-out {}", p.display())))
        .transpose()
}

pub fn run(a: &EvalArgs) -> Result<()> {
    if a.report.is_some() && !matches!(a.what, What::Horizon) {
        bail!("--report: horizon sets only (a runway or target set's figures are in its table)");
    }
    let summary = match a.what {
        What::Horizon => run_horizon(a)?,
        What::Runway => runway::run(a)?,
        What::Target => target::run(a)?,
    };
    crate::need::check(&a.dir.display().to_string(), &summary, &a.need)
}

/// Parses `--method` for a subcommand's method type.
pub fn method_of<M: ValueEnum>(s: &Option<String>, default: M) -> Result<M> {
    match s {
        None => Ok(default),
        Some(s) => M::from_str(s, true).map_err(|_| {
            let names: Vec<String> = M::value_variants()
                .iter()
                .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
                .collect();
            anyhow::anyhow!("--method {s}: expected one of {}", names.join(", "))
        }),
    }
}

fn run_horizon(a: &EvalArgs) -> Result<serde_json::Value> {
    let (items, camera, kind) = load(&a.dir)?;
    let method = method_of(&a.method, MethodArg::Auto)?;
    let mut det = Detectors::new(method);
    let mut said = true; // evaluation: the default camera is documented, no need to repeat it
    let mut frames_out = frames_out(a)?;
    let mut tally = HorizonTally::default();
    let mut rows = Vec::new();
    let mut frame_height = 0;
    for it in &items {
        let img = alight_image::io::read_gray(&it.path)?;
        let cam = camera_for(&camera, img.width(), img.height(), &mut said)?;
        let (prior, prior_error_deg, height) = it.truth.prior();
        let prior = prior.zip(height).and_then(|((r, p), h)| {
            predicted_horizon(&cam, &Mount::Forward, r.to_radians(), p.to_radians(), h)
        });
        if let Some(e) = prior_error_deg {
            det.set_prior_error(&cam, e.to_radians());
        }
        let t0 = std::time::Instant::now();
        let h = det.run(&img, prior, Frames::tracked(a.track))?;
        tally.times.push(t0.elapsed().as_secs_f64() * 1e3);
        let rec = det.record(&it.name, &cam, h.as_ref(), height);
        tally.coasted += usize::from(rec.get("coasted").is_some());
        if let Some(f) = frames_out.as_mut() {
            writeln!(f, "{}", serde_json::to_string(&rec)?)?;
        }
        let mut row = Row {
            name: it.name.clone(),
            path: it.path.clone(),
            present: !matches!(it.truth, Truth::Absent { .. }),
            error: None,
            found: h.as_ref().map(|d| d.line),
            truth: it.truth.drawn(),
        };
        let found = h.as_ref().map(|d| (&d.line, &rec));
        row.error = tally.score(&it.truth, found, img.dimensions(), kind);
        frame_height = img.height();
        rows.push(row);
    }
    let summary = tally.summary(a, kind, method, items.len());
    let headline = format!(
        "{} ({kind}), method {}, {} frames",
        a.dir.display(),
        summary["method"].as_str().unwrap_or(""),
        items.len()
    );
    // counts as counts, rates and errors to four places, a mean of nothing as n/a
    let lines: Vec<_> = summary
        .as_object()
        .into_iter()
        .flatten()
        .filter_map(|(k, v)| {
            let text = match (v.as_u64(), v.as_f64()) {
                (Some(n), _) => n.to_string(),
                (None, Some(x)) => format!("{x:.4}"),
                _ if v.is_null() => "n/a".to_string(),
                _ => return None,
            };
            Some((k.as_str(), text))
        })
        .collect();
    print_summary(a.json, &summary, &headline, &lines)?;
    if let Some(out) = &a.report {
        // each set's own bar: Horizon-UAV's rho within 5% of the height, the labelled points'
        // mean within 2 px, a render's line within 1 px
        let (metric, bar_px) = match kind {
            "horizon-uav" => ("rho error", 0.05 * frame_height as f64),
            "points" => ("mean vertical error", 2.0),
            _ => ("mean vertical error", 1.0),
        };
        let title = format!("alight eval horizon: {}", a.dir.display());
        let report = Report {
            title: &title,
            metric,
            bar_px,
        };
        report::write(out, &report, &summary, &rows)?;
        eprintln!("report: {}", out.join("report.html").display());
    }
    Ok(summary)
}

impl Truth {
    /// The prior the frame carries: roll and pitch (degrees), their error bound (degrees), the
    /// camera's height (metres).
    fn prior(&self) -> (Option<(f64, f64)>, Option<f64>, Option<f64>) {
        match self {
            Truth::Line {
                prior,
                prior_error_deg,
                height_m,
                ..
            }
            | Truth::Absent {
                prior,
                prior_error_deg,
                height_m,
                ..
            } => (*prior, *prior_error_deg, *height_m),
            Truth::Points(_) => (None, None, None),
        }
    }

    /// The truth as the report draws it.
    fn drawn(&self) -> Drawn {
        match self {
            Truth::Line { line, .. } => Drawn::Line(*line),
            Truth::Absent { faint: Some(t), .. } => Drawn::Line(*t),
            Truth::Absent { faint: None, .. } => Drawn::Nothing,
            Truth::Points(p) => Drawn::Points(p.clone()),
        }
    }
}

/// The horizon evaluation's counts and errors over a set.
#[derive(Default)]
struct HorizonTally {
    /// Angle errors, degrees, and rho errors, pixels, of the lines found on a labelled line.
    angle: Vec<f64>,
    rho: Vec<f64>,
    /// Mean vertical errors of the lines found, pixels.
    vert: Vec<f64>,
    /// Roll and pitch errors where the truth has them, degrees.
    roll: Vec<f64>,
    pitch: Vec<f64>,
    /// Frames within the set's own bar.
    pass: usize,
    /// Frames with a horizon, and of those without a line found.
    total: usize,
    missed: usize,
    /// Frames without a horizon, with a line found anyway, and a faint horizon found where it is.
    absent: usize,
    false_alarm: usize,
    faint_found: usize,
    /// Frames right: a line within 1 px, or no line where there is none.
    correct: usize,
    /// Frames the tracker coasted through (found, scored as any other).
    coasted: usize,
    /// Detection times, milliseconds.
    times: Vec<f64>,
}

impl HorizonTally {
    /// Scores a frame of size `(w, h)` against `truth`, with `found` the line and its record
    /// when one was: the frame's error in the set's own measure (pixels) when it has one.
    fn score(
        &mut self,
        truth: &Truth,
        found: Option<(&Line2, &serde_json::Value)>,
        (w, h): (u32, u32),
        kind: &str,
    ) -> Option<f64> {
        let columns = |line: &Line2| -> Vec<(f64, f64)> {
            (0..w)
                .step_by(4)
                .filter_map(|u| line.v_at(u as f64).map(|v| (u as f64, v)))
                .collect()
        };
        // the error of a line found on a horizon too faint to count
        let faint_error = match (truth, found) {
            (Truth::Absent { faint: Some(t), .. }, Some((d, _))) => {
                Some(mean_vertical_error(d, &columns(t)))
            }
            _ => None,
        };
        match (truth, found) {
            (Truth::Absent { .. }, None) => {
                self.absent += 1;
                self.correct += 1;
                None
            }
            // a horizon too faint to count, found where it is: right, and no false alarm
            (Truth::Absent { .. }, Some(_)) if faint_error.is_some_and(|e| e <= 1.0) => {
                self.absent += 1;
                self.faint_found += 1;
                self.correct += 1;
                faint_error
            }
            (Truth::Absent { .. }, Some(_)) => {
                self.absent += 1;
                self.false_alarm += 1;
                None
            }
            (_, None) => {
                self.total += 1;
                self.missed += 1;
                None
            }
            (
                Truth::Line {
                    line,
                    roll_deg,
                    pitch_deg,
                    ..
                },
                Some((d, rec)),
            ) => {
                self.total += 1;
                let (ae, re) = line_errors(d, line, w, h);
                self.angle.push(ae);
                self.rho.push(re);
                if ae <= 5.0 && re <= 0.05 * h as f64 {
                    self.pass += 1;
                }
                let mv = mean_vertical_error(d, &columns(line));
                self.vert.push(mv);
                if mv <= 1.0 {
                    self.correct += 1;
                }
                if let (Some(r), Some(p), Some(rr), Some(pp)) = (
                    roll_deg,
                    pitch_deg,
                    rec["roll_deg"].as_f64(),
                    rec["pitch_deg"].as_f64(),
                ) {
                    self.roll.push((rr - r).abs());
                    self.pitch.push((pp - p).abs());
                }
                // the set's own measure: Horizon-UAV's bar is on rho
                Some(if kind == "render" { mv } else { re })
            }
            (Truth::Points(pts), Some((d, _))) => {
                self.total += 1;
                let mv = mean_vertical_error(d, pts);
                self.vert.push(mv);
                if mv <= 2.0 {
                    self.pass += 1;
                }
                Some(mv)
            }
        }
    }

    /// The set's summary (CONVENTIONS.md's eval fields) over `frames` frames.
    fn summary(
        &self,
        a: &EvalArgs,
        kind: &str,
        method: MethodArg,
        frames: usize,
    ) -> serde_json::Value {
        let n_present = self.total.max(1) as f64;
        let detection_rate = if kind == "render" {
            self.correct as f64 / frames.max(1) as f64
        } else {
            (self.total - self.missed) as f64 / n_present
        };
        serde_json::json!({
            "set": a.dir.display().to_string(),
            "kind": kind,
            "method": format!("{method:?}").to_lowercase(),
            "track": a.track,
            "frames": frames,
            "with_horizon": self.total,
            "missed": self.missed,
            "coasted": self.coasted,
            "without_horizon": self.absent,
            "false_alarms": self.false_alarm,
            "faint_found": self.faint_found,
            "pass_rate": self.pass as f64 / n_present,
            "detection_rate": detection_rate,
            "mean_angle_error_deg": mean(&self.angle),
            "mean_rho_error_px": mean(&self.rho),
            "median_rho_error_px": median(&mut self.rho.clone()),
            "mean_vertical_error_px": mean(&self.vert),
            "median_vertical_error_px": median(&mut self.vert.clone()),
            "within_2px_rate": self.vert.iter().filter(|&&v| v <= 2.0).count() as f64 / n_present,
            "median_roll_error_deg": median(&mut self.roll.clone()),
            "median_pitch_error_deg": median(&mut self.pitch.clone()),
            "mean_ms_per_frame": mean(&self.times),
        })
    }
}
