//! Reading `--marker` (a marker file or a built-in name) and `--altitude-range-m` at the edge of
//! the program.

use alight_geometry::target::Marker;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// Reads `--marker`: a built-in name (`t`, `h`, in either case), else a marker file. A name
/// comes first so that a file of that name in the working directory does not change what a
/// command means; such a file is read as `./t`.
pub fn marker_of(arg: &str) -> Result<Marker> {
    match arg.to_ascii_lowercase().as_str() {
        "t" => return Ok(Marker::default_t()),
        "h" => return Ok(Marker::helipad_h(1.0)?),
        _ => {}
    }
    let p = Path::new(arg);
    if !p.exists() {
        bail!("--marker {arg}: no such file (built-in markers: t, h)");
    }
    let text = std::fs::read_to_string(p)
        .with_context(|| format!("{}: cannot read marker file", p.display()))?;
    Marker::from_toml_str(&text).with_context(|| p.display().to_string())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Removes a file when dropped, the test passed or not.
    struct Remove(std::path::PathBuf);
    impl Drop for Remove {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    #[test]
    fn a_built_in_name_is_the_built_in_marker_even_beside_a_file_of_that_name() {
        let h = Marker::helipad_h(1.0).unwrap();
        // a file named `t` in the working directory (the test's: the crate's folder), holding
        // the H: `t` is still the T, `./t` the file
        let here = Path::new("t");
        assert!(!here.exists(), "a file t is in the crate's folder");
        std::fs::write(here, h.to_toml_string()).unwrap();
        let _remove = Remove(here.to_path_buf());
        assert_eq!(marker_of("t").unwrap(), Marker::default_t());
        assert_eq!(marker_of("T").unwrap(), Marker::default_t());
        assert_eq!(marker_of("./t").unwrap(), h);
        assert_eq!(marker_of("h").unwrap(), h);
        let err = marker_of("none.toml").unwrap_err().to_string();
        assert!(
            err.contains("none.toml") && err.contains("no such file"),
            "{err}"
        );
    }
}
