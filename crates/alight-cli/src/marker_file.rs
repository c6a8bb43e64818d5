//! Reading `--marker` (a marker file or a built-in name) and `--altitude-range-m` at the edge of
//! the program.

use alight_geometry::target::Marker;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// Reads `--marker`: a file, or a built-in name.
pub fn marker_of(arg: &str) -> Result<Marker> {
    let p = Path::new(arg);
    if p.exists() {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("{}: cannot read marker file", p.display()))?;
        return Marker::from_toml_str(&text).with_context(|| p.display().to_string());
    }
    match arg.to_ascii_lowercase().as_str() {
        "t" => Ok(Marker::default_t()),
        "h" => Ok(Marker::helipad_h(1.0)?),
        _ => bail!("--marker {arg}: no such file (built-in markers: t, h)"),
    }
}

/// Reads `--altitude-range-m MIN,MAX`.
pub fn altitude_of(arg: &str) -> Result<(f64, f64)> {
    let v: Vec<f64> = arg
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--altitude-range-m {arg}: expected MIN,MAX in metres"))?;
    match v[..] {
        [lo, hi] if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo => Ok((lo, hi)),
        _ => bail!("--altitude-range-m {arg}: expected 0 < MIN <= MAX, metres"),
    }
}
