//! Reports: a flight's `report.html` (the ground station's page replaying it from inline data:
//! it opens offline) and the evaluations' pages (plots as inline SVG).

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

/// The range of `series`' finite points, `(x0, x1, y0, y1)`: a unit range where there is no
/// data or all of it on one value, and the y range padded by 5% either way.
fn extent(series: &[Series]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let all = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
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
    (x0, x1, y0 - pad, y1 + pad)
}

/// A line chart, 640 x 260, with its axes' ranges from the data.
pub fn chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let (w, h, m) = (640.0, 260.0, 48.0);
    let (x0, x1, y0, y1) = extent(series);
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

/// Frames a report carries at most (evenly taken from the camera log): about 1.5 MB of JPEG.
const REPORT_FRAMES: usize = 160;

/// Ticks a report carries a second of flight.
const REPORT_TICK_HZ: f64 = 10.0;

/// A summary field shown in the report: its label, its JSON pointer in `summary.json`, its
/// unit and decimals.
pub type Field = (&'static str, &'static str, &'static str, usize);

/// A flight's summary as the report shows it: the outcome, the vehicle's own `touchdown` fields,
/// the flight's length and pace, its camera frames and the vehicle's own `vision` fields, the seed.
pub fn summary_fields(touchdown: &[Field], vision: &[Field]) -> Vec<Field> {
    let mut fields = vec![("outcome", "/outcome", "", 0)];
    fields.extend_from_slice(touchdown);
    fields.push(("flight", "/duration_s", "s", 1));
    fields.push(("real-time factor", "/real_time_factor", "x", 1));
    fields.push(("camera frames", "/vision/frames", "", 0));
    fields.extend_from_slice(vision);
    fields.push(("seed", "/seed", "", 0));
    fields
}

/// The fixed wing's touchdown fields.
pub const FIXED_WING_TOUCHDOWN: &[Field] = &[
    ("touchdown past the threshold", "/touchdown_along_m", "m", 0),
    (
        "touchdown right of the centreline",
        "/touchdown_lateral_m",
        "m",
        2,
    ),
    ("sink at touchdown", "/sink_rate_mps", "m/s", 2),
    ("bank at touchdown", "/bank_at_touchdown_deg", "deg", 1),
    (
        "largest bank over the last 100 m",
        "/max_abs_bank_last_100m_deg",
        "deg",
        1,
    ),
];

/// The fixed wing's vision and guidance fields.
pub const FIXED_WING_VISION: &[Field] = &[
    ("runway fixes", "/vision/runway_fixes", "", 0),
    ("horizon fixes", "/vision/horizon_fixes", "", 0),
    ("fresh runway searches", "/vision/runway_searches", "", 0),
    ("guidance", "/guidance", "", 0),
];

/// The VTOL's touchdown fields.
pub const VTOL_TOUCHDOWN: &[Field] = &[
    (
        "touchdown from the T's centre",
        "/touchdown_error_m",
        "m",
        3,
    ),
    ("north of it", "/touchdown_north_m", "m", 3),
    ("east of it", "/touchdown_east_m", "m", 3),
    ("descent at touchdown", "/descent_rate_mps", "m/s", 2),
    (
        "horizontal speed at touchdown",
        "/horizontal_speed_mps",
        "m/s",
        2,
    ),
    ("tilt at touchdown", "/tilt_at_touchdown_deg", "deg", 1),
];

/// The VTOL's vision fields.
pub const VTOL_VISION: &[Field] = &[
    ("fixes of the T", "/vision/fixes", "", 0),
    ("fixes' median error", "/vision/median_fix_error_m", "m", 3),
];

/// `summary`'s `fields` as rows of (label, value with its unit), rounded; absent ones left out.
fn summary_rows(summary: &serde_json::Value, fields: &[Field]) -> Vec<(String, String)> {
    fields
        .iter()
        .filter_map(|&(label, pointer, unit, decimals)| {
            let v = summary.pointer(pointer)?;
            let text = match v {
                serde_json::Value::Number(n) => {
                    let x = n.as_f64()?;
                    let sep = if unit.is_empty() || unit == "x" {
                        ""
                    } else {
                        " "
                    };
                    format!("{x:.decimals$}{sep}{unit}")
                }
                serde_json::Value::String(t) => t.replace('_', " "),
                _ => return None,
            };
            Some((label.to_string(), text))
        })
        .collect()
}

/// Writes `report.html`: the station's page replaying the flight from inline data (`ticks` at
/// [`REPORT_TICK_HZ`], at most [`REPORT_FRAMES`] frames of its camera log), its summary's
/// `fields` on top.
pub fn write_html(
    out: &Path,
    title: &str,
    hello: &serde_json::Value,
    summary: &serde_json::Value,
    fields: &[Field],
    ticks: impl IntoIterator<Item = serde_json::Value>,
) -> Result<()> {
    let rows = summary_rows(summary, fields);
    let mut hello = hello.clone();
    hello["outcome"] = summary["outcome"].clone();
    let mut picked = Vec::new();
    let mut next = f64::NEG_INFINITY;
    for t in ticks {
        let time = t["time_s"].as_f64().unwrap_or(0.0);
        if time + 1e-9 >= next {
            picked.push(t);
            next = time + 1.0 / REPORT_TICK_HZ;
        }
    }
    let frames = crate::station::read_camera_frames(out, REPORT_FRAMES)?;
    let path = out.join("report.html");
    let written = std::fs::File::create(&path).and_then(|f| {
        let w = std::io::BufWriter::new(f);
        alight_gcs::report::write_report(w, title, &hello, &rows, &picked, &frames)
    });
    written.with_context(|| format!("{}: cannot write", path.display()))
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
