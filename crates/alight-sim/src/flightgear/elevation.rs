//! Heights of FlightGear's scenery from its own `fgelev` tool: the ground's truth under a
//! runway's corners, metres above the ellipsoid as the scenery has them.

use super::session::FlightGearError;
use alight_geometry::geodesy::Geodetic;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

/// The scenery's height at each point (latitude and longitude; the heights given are ignored),
/// metres, in the order given.
///
/// # Errors
/// [`FlightGearError`] when `fgelev` is missing, fails, or answers a point with no height
/// (outside the scenery that is installed).
pub fn scenery_heights(fg_root: &Path, points: &[Geodetic]) -> Result<Vec<f64>, FlightGearError> {
    let fgelev = super::session::require("fgelev", "flightgear")?;
    let mut child = Command::new(fgelev)
        .arg("--fg-root")
        .arg(fg_root)
        .arg("--fg-scenery")
        .arg(fg_root.join("Scenery"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|source| FlightGearError::Io {
            what: "starting fgelev".into(),
            source,
        })?;
    let mut input = String::new();
    for (i, p) in points.iter().enumerate() {
        input += &format!("p{i} {:.9} {:.9}\n", p.lon.to_degrees(), p.lat.to_degrees());
    }
    if let Some(mut stdin) = child.stdin.take() {
        stdin
            .write_all(input.as_bytes())
            .map_err(|source| FlightGearError::Io {
                what: "writing to fgelev".into(),
                source,
            })?;
    }
    let out = child
        .wait_with_output()
        .map_err(|source| FlightGearError::Io {
            what: "reading fgelev".into(),
            source,
        })?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut heights = vec![None; points.len()];
    for line in text.lines() {
        // "p3: 5.318"
        let Some((id, h)) = line.split_once(':') else {
            continue;
        };
        let (Some(i), Ok(h)) = (
            id.trim()
                .strip_prefix('p')
                .and_then(|k| k.parse::<usize>().ok()),
            h.trim().parse::<f64>(),
        ) else {
            continue;
        };
        if let Some(slot) = heights.get_mut(i) {
            *slot = Some(h).filter(|h| h.is_finite() && h.abs() < 10_000.0);
        }
    }
    heights
        .iter()
        .zip(points)
        .map(|(h, p)| {
            h.ok_or_else(|| FlightGearError::Stopped {
                what: format!(
                    "fgelev gave no height at {:.6} {:.6} (no scenery there?)",
                    p.lat.to_degrees(),
                    p.lon.to_degrees()
                ),
                log: "fgelev's standard error".into(),
            })
        })
        .collect()
}
