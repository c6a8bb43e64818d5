//! The simulation's `report.html`: plots as inline SVG (no script, no network: it opens
//! offline) and a few camera frames annotated with what the runway detector found.

use crate::overlay;
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_geometry::Camera;
use alight_sim::landing::{Approach, Flight};
use alight_sim::render::RenderParams;
use alight_sim::scenario::{frame_rng, shoot, Scene};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// One series of a plot.
pub struct Series<'a> {
    /// Legend.
    pub name: &'a str,
    /// CSS colour.
    pub colour: &'a str,
    /// (x, y) in the axes' units.
    pub points: Vec<(f64, f64)>,
    /// Dashed line.
    pub dashed: bool,
}

/// A line chart, 640 x 260, with its axes' ranges from the data.
pub fn chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let (w, h, m) = (640.0, 260.0, 48.0);
    let all = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    // no data, or all on one value: a unit range
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let sx = |x: f64| m + (x - x0) / (x1 - x0) * (w - 1.5 * m);
    let sy = |y: f64| h - m + (y0 - y) / (y1 - y0) * (h - 1.5 * m);
    let mut s = String::new();
    let _ = write!(
        s,
        "<figure><svg viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" xmlns=\"http://www.w3.org/2000/svg\" font-family=\"sans-serif\" font-size=\"11\">"
    );
    let _ = write!(
        s,
        "<rect x=\"{m}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#999\"/>",
        m / 2.0,
        w - 1.5 * m,
        h - 1.5 * m
    );
    for k in 0..=4 {
        let xv = x0 + (x1 - x0) * k as f64 / 4.0;
        let yv = y0 + (y1 - y0) * k as f64 / 4.0;
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            sx(xv),
            h - m + 14.0,
            tick(xv)
        );
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            m - 4.0,
            sy(yv) + 4.0,
            tick(yv)
        );
    }
    let _ = write!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{x_label}</text>",
        w / 2.0,
        h - 6.0
    );
    let _ = write!(s, "<text x=\"12\" y=\"{:.1}\" transform=\"rotate(-90 12 {:.1})\" text-anchor=\"middle\">{y_label}</text>", h / 2.0, h / 2.0);
    for (i, se) in series.iter().enumerate() {
        let pts: Vec<String> = se
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let dash = if se.dashed {
            " stroke-dasharray=\"5 3\""
        } else {
            ""
        };
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.4\"{dash} points=\"{}\"/>",
            se.colour,
            pts.join(" ")
        );
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"{}\">{}</text>",
            m + 8.0 + 110.0 * i as f64,
            m / 2.0 + 14.0,
            se.colour,
            se.name
        );
    }
    let _ = write!(s, "</svg><figcaption>{title}</figcaption></figure>");
    s
}

fn tick(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The ticks of a log at which the report shows a frame: early, half way and near the end, with
/// their order.
pub fn moments<T>(log: &[T]) -> Vec<(usize, &T)> {
    let n = log.len();
    [0.02, 0.5, 0.85]
        .iter()
        .filter_map(|share| log.get(((n as f64 * share) as usize).min(n.saturating_sub(1))))
        .enumerate()
        .collect()
}

/// Renders frames at a few moments of the flight, runs the runway detector on each and saves
/// them with its result drawn (`frame_N.png`); returns their file names and captions.
pub fn annotated_frames(
    out: &Path,
    f: &Flight,
    scene: &Scene,
    cam: &Camera,
) -> Result<Vec<(String, String)>> {
    let mut files = Vec::new();
    for (k, tick) in moments(&f.log) {
        let mut sc = scene.clone();
        sc.pose = alight_sim::vision_nav::camera_pose(&tick.state);
        let img = shoot(
            &sc,
            cam,
            &RenderParams::default(),
            &mut frame_rng(7, k as u64),
        )
        .context("render a report frame")?;
        let mut det = RunwayDetector::new(RunwayParams::default(), *cam);
        let found = det.detect(&img)?;
        let rec = found.map(|r| crate::runway::Found::Model(Box::new(r)));
        let rgb = crate::runway::draw(&img, None, rec.as_ref());
        let name = format!("frame_{k}.png");
        overlay::save(&rgb, out, &name)?;
        let d = -tick.state.position.x;
        files.push((
            name,
            format!(
                "t = {:.1} s, {:.0} m before the threshold, {:.1} m up: {}",
                tick.time_s,
                d,
                -tick.state.position.z,
                if rec.is_some() {
                    "runway found (green), its edge points (yellow), the horizon (cyan)"
                } else {
                    "no runway found"
                }
            ),
        ));
    }
    Ok(files)
}

/// Writes `report.html`.
pub fn write_html(
    out: &Path,
    f: &Flight,
    ap: &Approach,
    summary: &serde_json::Value,
    frames: &[(String, String)],
) -> Result<()> {
    let log = &f.log;
    let step = (log.len() / 800).max(1);
    let ticks: Vec<_> = log.iter().step_by(step).collect();
    let t = |k: &alight_sim::landing::Tick| k.time_s;
    let deg = |v: f64| v.to_degrees();
    let ideal = |x: f64| ((ap.aim_m - x).max(0.0)) * ap.glide.tan();
    let track = chart(
        "Ground track: offset from the centreline against distance along it (the runway starts at 0)",
        "x, m (past the threshold)",
        "y, m (right)",
        &[
            Series { name: "truth", colour: "#1565c0", points: ticks.iter().map(|k| (k.state.position.x, k.state.position.y)).collect(), dashed: false },
            Series { name: "estimate", colour: "#ef6c00", points: ticks.iter().filter_map(|k| k.estimate.map(|e| (-e.distance_m, e.lateral_m))).collect(), dashed: true },
            Series { name: "centreline", colour: "#555", points: vec![(ticks[0].state.position.x, 0.0), (ticks[ticks.len() - 1].state.position.x, 0.0)], dashed: true },
        ],
    );
    let glide = chart(
        "Glide path: height against distance, against the ideal path to the aiming point",
        "x, m (past the threshold)",
        "height, m",
        &[
            Series {
                name: "truth",
                colour: "#1565c0",
                points: ticks
                    .iter()
                    .map(|k| (k.state.position.x, -k.state.position.z))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "estimate",
                colour: "#ef6c00",
                points: ticks
                    .iter()
                    .filter_map(|k| k.estimate.map(|e| (-e.distance_m, e.height_m)))
                    .collect(),
                dashed: true,
            },
            Series {
                name: "ideal",
                colour: "#555",
                points: ticks
                    .iter()
                    .map(|k| (k.state.position.x, ideal(k.state.position.x)))
                    .collect(),
                dashed: true,
            },
        ],
    );
    let euler = |k: &alight_sim::landing::Tick| k.state.attitude.euler_angles();
    let attitude = chart(
        "Attitude: true (solid) and estimated (dashed)",
        "time, s",
        "deg",
        &[
            Series {
                name: "roll",
                colour: "#1565c0",
                points: ticks.iter().map(|k| (t(k), deg(euler(k).0))).collect(),
                dashed: false,
            },
            Series {
                name: "pitch",
                colour: "#2e7d32",
                points: ticks.iter().map(|k| (t(k), deg(euler(k).1))).collect(),
                dashed: false,
            },
            Series {
                name: "heading",
                colour: "#6a1b9a",
                points: ticks.iter().map(|k| (t(k), deg(euler(k).2))).collect(),
                dashed: false,
            },
            Series {
                name: "est. roll",
                colour: "#64b5f6",
                points: ticks
                    .iter()
                    .filter_map(|k| k.estimate.map(|e| (t(k), deg(e.bank))))
                    .collect(),
                dashed: true,
            },
            Series {
                name: "est. pitch",
                colour: "#81c784",
                points: ticks
                    .iter()
                    .filter_map(|k| k.estimate.map(|e| (t(k), deg(e.pitch))))
                    .collect(),
                dashed: true,
            },
        ],
    );
    let errors = chart(
        "Estimate minus truth",
        "time, s",
        "m",
        &[
            Series {
                name: "distance",
                colour: "#1565c0",
                points: ticks
                    .iter()
                    .filter_map(|k| {
                        k.estimate
                            .map(|e| (t(k), -e.distance_m - k.state.position.x))
                    })
                    .collect(),
                dashed: false,
            },
            Series {
                name: "lateral",
                colour: "#2e7d32",
                points: ticks
                    .iter()
                    .filter_map(|k| k.estimate.map(|e| (t(k), e.lateral_m - k.state.position.y)))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "height",
                colour: "#c62828",
                points: ticks
                    .iter()
                    .filter_map(|k| k.estimate.map(|e| (t(k), e.height_m + k.state.position.z)))
                    .collect(),
                dashed: false,
            },
        ],
    );
    let commands = chart(
        "Commands",
        "time, s",
        "deg, or throttle x 10",
        &[
            Series {
                name: "elevator",
                colour: "#1565c0",
                points: ticks
                    .iter()
                    .map(|k| (t(k), deg(k.command.elevator)))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "aileron",
                colour: "#2e7d32",
                points: ticks
                    .iter()
                    .map(|k| (t(k), deg(k.command.aileron)))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "rudder",
                colour: "#6a1b9a",
                points: ticks
                    .iter()
                    .map(|k| (t(k), deg(k.command.rudder)))
                    .collect(),
                dashed: false,
            },
            Series {
                name: "throttle",
                colour: "#c62828",
                points: ticks
                    .iter()
                    .map(|k| (t(k), 10.0 * k.command.throttle))
                    .collect(),
                dashed: false,
            },
        ],
    );
    let html = page(
        "alight simulate: vision-guided landing",
        summary,
        &[&track, &glide, &attitude, &errors, &commands],
        frames,
    );
    std::fs::write(out.join("report.html"), html)
        .with_context(|| format!("{}: cannot write report.html", out.display()))
}

/// The report page: a title, the summary as a table, the charts and the captioned frames.
pub fn page(
    title: &str,
    summary: &serde_json::Value,
    charts: &[&String],
    frames: &[(String, String)],
) -> String {
    let mut html = format!(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{title}</title><style>body{{font-family:sans-serif;max-width:1320px;margin:1em auto;color:#222}}figure{{display:inline-block;margin:6px}}figcaption{{font-size:12px;color:#555;max-width:640px}}table{{border-collapse:collapse}}td{{padding:2px 10px;border-bottom:1px solid #eee}}img{{width:640px}}</style></head><body><h1>{title}</h1>"
    );
    html.push_str("<table>");
    if let Some(o) = summary.as_object() {
        for (k, v) in o {
            let _ = write!(html, "<tr><td>{k}</td><td>{}</td></tr>", v);
        }
    }
    html.push_str("</table>");
    for c in charts {
        html.push_str(c);
    }
    html.push_str("<h2>Camera frames</h2>");
    for (file, caption) in frames {
        let _ = write!(html, "<figure><img src=\"{file}\" alt=\"{caption}\"><figcaption>{caption}</figcaption></figure>");
    }
    html.push_str("</body></html>\n");
    html
}
