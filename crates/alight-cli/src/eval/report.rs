//! `alight eval horizon DIR --report OUT`: the scores as a page to look at. `OUT/report.html`
//! holds the summary, the error of each frame in file order, the share of frames within each
//! error, and the worst frames drawn with the truth (green) and the detection (red), each saved
//! beside it as `worst-NN.png`.

use crate::overlay;
use crate::report::{chart, page, Series};
use alight_geometry::Line2;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The frames drawn in the report: the worst this many.
const WORST: usize = 6;

/// What a frame's truth draws as.
pub enum Drawn {
    /// A line (Horizon-UAV, renders; a render's faint horizon too).
    Line(Line2),
    /// Labelled points (InfML-HDD), pixels.
    Points(Vec<(f64, f64)>),
    /// No horizon in view.
    Nothing,
}

/// One frame's outcome.
pub struct Row {
    /// The frame's name.
    pub name: String,
    /// Its file.
    pub path: PathBuf,
    /// Whether the truth counts a horizon there.
    pub present: bool,
    /// The set's per-frame error, pixels (see [`Report::metric`]); `None` where nothing was
    /// found, or where no horizon counts and the line found is not on a faint one.
    pub error: Option<f64>,
    /// The detected line, if any.
    pub found: Option<Line2>,
    /// The truth to draw.
    pub truth: Drawn,
}

/// The page's framing of a set's figures.
pub struct Report<'a> {
    /// The set, as the summary names it.
    pub title: &'a str,
    /// What [`Row::error`] is, for the axes.
    pub metric: &'a str,
    /// The error a frame must stay within to count as right, pixels (the bar).
    pub bar_px: f64,
}

/// The `k`-th worst frame `row` drawn (truth green, detection red) into `out` as
/// `worst-NN.png`: the file's name and its caption.
fn worst_frame(out: &Path, r: &Report, k: usize, row: &Row) -> Result<(String, String)> {
    let img = alight_image::io::read_gray(&row.path)
        .with_context(|| format!("{}: cannot read", row.path.display()))?;
    let mut rgb = overlay::to_rgb(&img);
    let (w, h) = (img.width(), img.height());
    match &row.truth {
        Drawn::Line(l) => {
            if let Some((a, b)) = l.clip(w, h) {
                overlay::segment(&mut rgb, [a.x, a.y], [b.x, b.y], overlay::GREEN);
            }
        }
        Drawn::Points(pts) => {
            for &(x, y) in pts {
                overlay::dot(&mut rgb, [x, y], overlay::GREEN);
            }
        }
        Drawn::Nothing => {}
    }
    if let Some((a, b)) = row.found.as_ref().and_then(|l| l.clip(w, h)) {
        overlay::segment(&mut rgb, [a.x, a.y], [b.x, b.y], overlay::RED);
    }
    let file = format!("worst-{:02}.png", k + 1);
    rgb.save(out.join(&file))
        .with_context(|| format!("{}: cannot write", out.join(&file).display()))?;
    let what = match (row.present, row.error, &row.found) {
        (true, Some(e), _) => format!("{} {e:.2} px", r.metric),
        (true, None, _) => "abstained on a horizon".to_string(),
        (false, Some(e), _) => format!("a horizon too faint to count, found within {e:.2} px"),
        (false, None, Some(_)) => "a line where no horizon counts".to_string(),
        (false, None, None) => "no horizon, none found".to_string(),
    };
    Ok((
        file,
        format!("{}: {what} (truth green, detection red)", row.name),
    ))
}

/// Writes `out/report.html` and the worst frames' pictures.
///
/// # Errors
/// A one-line error naming the file that cannot be read or written.
pub fn write(out: &Path, r: &Report, summary: &serde_json::Value, rows: &[Row]) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create report folder", out.display()))?;
    let per_frame = chart(
        &format!(
            "{} of each frame in file order (frames without a horizon or a detection are left \
             out); dashed: the bar, {} px",
            r.metric, r.bar_px
        ),
        "frame",
        "px",
        &[
            Series {
                name: "error",
                colour: "#1f5fbf",
                points: rows
                    .iter()
                    .enumerate()
                    .filter_map(|(i, row)| row.error.map(|e| (i as f64, e)))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "bar",
                colour: "#c0392b",
                points: vec![(0.0, r.bar_px), (rows.len().max(1) as f64 - 1.0, r.bar_px)],
                dashed: true,
            },
        ],
    );
    let cumulative = chart(
        &format!(
            "Share of the frames with a horizon whose {} is within x (an abstention never is); \
             dashed: the bar",
            r.metric
        ),
        "error, px",
        "share of frames",
        &[
            Series {
                name: "within",
                colour: "#1f5fbf",
                points: within_curve(rows, 4.0 * r.bar_px),
                dashed: false,
            },
            Series {
                name: "bar",
                colour: "#c0392b",
                points: vec![(r.bar_px, 0.0), (r.bar_px, 1.0)],
                dashed: true,
            },
        ],
    );
    let frames = worst(rows)
        .into_iter()
        .enumerate()
        .map(|(k, row)| worst_frame(out, r, k, row))
        .collect::<Result<Vec<_>>>()?;
    let html = page(r.title, summary, &[&per_frame, &cumulative], &frames);
    let path = out.join("report.html");
    std::fs::write(&path, html).with_context(|| format!("{}: cannot write", path.display()))
}

/// The share of the frames with a horizon whose error is within `x`, for `x` from 0 to
/// `reach` px (and to the largest error, if less).
fn within_curve(rows: &[Row], reach: f64) -> Vec<(f64, f64)> {
    let present: Vec<Option<f64>> = rows.iter().filter(|r| r.present).map(|r| r.error).collect();
    if present.is_empty() {
        return Vec::new();
    }
    let largest = present.iter().flatten().fold(0.0f64, |a, &e| a.max(e));
    let top = reach.min(largest).max(reach / 4.0);
    (0..=100)
        .map(|k| {
            let x = top * k as f64 / 100.0;
            let n = present.iter().filter(|e| e.is_some_and(|e| e <= x)).count();
            (x, n as f64 / present.len() as f64)
        })
        .collect()
}

/// The frames to draw, worst first: lines where no horizon counts (false alarms), abstentions
/// on a horizon, then the largest errors.
fn worst(rows: &[Row]) -> Vec<&Row> {
    let rank = |r: &Row| match (r.present, r.error, &r.found) {
        (false, None, Some(_)) => f64::INFINITY,
        (true, None, _) => f64::MAX,
        (_, Some(e), _) => e,
        (false, None, None) => f64::NEG_INFINITY,
    };
    let mut v: Vec<&Row> = rows
        .iter()
        .filter(|r| r.present || r.found.is_some())
        .collect();
    v.sort_by(|a, b| rank(b).total_cmp(&rank(a)));
    v.truncate(WORST);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(present: bool, error: Option<f64>, found: bool) -> Row {
        Row {
            name: String::new(),
            path: PathBuf::new(),
            present,
            error,
            found: found.then(|| Line2::new(10.0, 1.5)),
            truth: Drawn::Nothing,
        }
    }

    #[test]
    fn the_curve_counts_abstentions_as_never_within() {
        let rows = [
            row(true, Some(0.5), true),
            row(true, Some(1.5), true),
            row(true, None, false),
            row(false, None, false),
        ];
        let c = within_curve(&rows, 4.0);
        // three frames with a horizon: none within 0, one within 1, two from 1.5 on
        assert_eq!(c[0], (0.0, 0.0));
        let at = |x: f64| c.iter().rev().find(|p| p.0 <= x + 1e-9).unwrap().1;
        assert!((at(1.0) - 1.0 / 3.0).abs() < 1e-12);
        assert!((at(1.5) - 2.0 / 3.0).abs() < 1e-12);
        assert!((c.last().unwrap().1 - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn false_alarms_and_abstentions_come_first() {
        let rows = [
            row(true, Some(0.2), true),
            row(true, Some(3.0), true),
            row(true, None, false),
            row(false, None, true),
            row(false, None, false),
        ];
        let w = worst(&rows);
        assert_eq!(
            w.len(),
            4,
            "the frame without a horizon or a line is not drawn"
        );
        assert!(!w[0].present && w[0].found.is_some());
        assert!(w[1].present && w[1].error.is_none());
        assert_eq!(w[2].error, Some(3.0));
        assert_eq!(w[3].error, Some(0.2));
    }
}
