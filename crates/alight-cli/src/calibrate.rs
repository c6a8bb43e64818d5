//! `alight calibrate --from-horizon FRAMES...`: a camera file for an unknown lens, its radial
//! distortion from the horizon's bow across many frames (`alight_geometry::lens`).
//!
//! Each frame's horizon (the region method) guides profiles across it every 6 px; the sky's edge
//! on each is a point of the horizon as the lens shows it. Frames whose horizon has fewer than
//! 30 such points, or spans less than half the frame's width, are left out. The division model
//! that makes the point sets straightest is converted to the camera file's `k1`, `k2` for the
//! focal length of `--hfov-deg` (one family of lines does not observe the focal length).

use alight_detect::horizon::profile::sky_edge_points;
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_geometry::lens::{brown_of_division, division_from_lines};
use alight_geometry::Camera;
use anyhow::{bail, Context, Result};
use clap::Args;
use nalgebra::Point2;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Frames whose horizon shows the lens's bow (image files, or folders of them): many, the
    /// horizon at many heights and tilts (a horizon through the image centre shows no bow).
    #[arg(long = "from-horizon", required = true, num_args = 1..)]
    frames: Vec<PathBuf>,
    /// The horizontal field of view, degrees (the focal length of the camera file).
    #[arg(long, default_value_t = 60.0, allow_hyphen_values = true)]
    hfov_deg: f64,
    /// Write the camera file (TOML) here.
    #[arg(short, long)]
    out: Option<PathBuf>,
    /// Print the estimate as one JSON object.
    #[arg(long)]
    json: bool,
}

/// Largest `|lambda|` searched, times the half-diagonal squared.
const KAPPA: f64 = 0.6;
/// Bootstrap draws for the uncertainty.
const RESAMPLES: usize = 50;

/// One horizon's sky-edge points, pixels.
type EdgePoints = Vec<Point2<f64>>;

/// The sky's edge points of each frame whose horizon is clear (confidence 0.5 or more) and
/// measured over half the frame's width at least, and the frames' size (all one size).
fn horizon_points(frames: &[PathBuf]) -> Result<(Vec<EdgePoints>, (u32, u32))> {
    let mut size = None;
    let mut det = None;
    let mut sets: Vec<Vec<Point2<f64>>> = Vec::new();
    let (files, errors) = crate::frames::files_of(frames);
    if let Some(e) = errors.first() {
        bail!("{e}");
    }
    for path in &files {
        let img = alight_image::io::read_gray(path)?;
        let dims = img.dimensions();
        if *size.get_or_insert(dims) != dims {
            bail!(
                "{}: {}x{}, the other frames are {}x{}",
                path.display(),
                dims.0,
                dims.1,
                size.unwrap_or_default().0,
                size.unwrap_or_default().1
            );
        }
        let d = det.get_or_insert_with(|| {
            RegionDetector::new(RegionParams::first_step_only(), dims.0, dims.1)
        });
        let Some(hz) = d
            .candidates(&img, 1)
            .with_context(|| path.display().to_string())?
            .into_iter()
            .next()
            .filter(|h| h.confidence >= 0.5)
        else {
            continue;
        };
        let pts = sky_edge_points(&img, &hz.line, &hz.sky_point, 6.0, 12, 6.0);
        let span = pts
            .iter()
            .flat_map(|p| pts.iter().map(move |q| (p - q).norm()))
            .fold(0.0, f64::max);
        if pts.len() >= 30 && span >= 0.5 * dims.0 as f64 {
            sets.push(pts);
        }
    }
    Ok((sets, size.context("no frames")?))
}

pub fn run(a: &CalibrateArgs) -> Result<()> {
    if !(a.hfov_deg.is_finite() && a.hfov_deg > 1.0 && a.hfov_deg < 179.0) {
        bail!(
            "--hfov-deg {}: must be between 1 and 179 degrees",
            a.hfov_deg
        );
    }
    let (sets, (w, h)) = horizon_points(&a.frames)?;
    let fit = division_from_lines(&sets, w, h, KAPPA, RESAMPLES, 1)
        .with_context(|| format!("{} frames with a horizon to measure", sets.len()))?;
    let mut cam = Camera::from_hfov(w, h, a.hfov_deg)?;
    let r_max = ((w as f64 - 1.0).powi(2) + (h as f64 - 1.0).powi(2)).sqrt() / 2.0;
    cam.dist = brown_of_division(fit.lambda, cam.fx, r_max)?;
    if let Some(out) = &a.out {
        std::fs::write(out, cam.to_toml_string()).with_context(|| out.display().to_string())?;
    }
    let r2 = r_max * r_max;
    let summary = json!({
        "frames": a.frames.len(),
        "horizons": fit.sets,
        "lambda_per_px2": fit.lambda,
        "lambda_sigma_per_px2": fit.lambda_sigma,
        "kappa": fit.lambda * r2,
        "kappa_sigma": fit.lambda_sigma * r2,
        "rms_px": fit.rms_px,
        "rms_px_as_is": fit.rms_px_undistorted_as_is,
        "reach_px": fit.reach_px,
        "k1": cam.dist.k1,
        "k2": cam.dist.k2,
        "hfov_deg": a.hfov_deg,
    });
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{} of {} frames with a horizon to measure; division model lambda {:.3e} +- {:.1e} \
             per px^2 (lambda r_max^2 = {:.4} +- {:.4}); horizon RMS {:.2} px as is, {:.2} px \
             undistorted; measured out to {:.0} px from the centre; k1 {:.5}, k2 {:.5} at \
             {:.1} deg",
            fit.sets,
            a.frames.len(),
            fit.lambda,
            fit.lambda_sigma,
            fit.lambda * r2,
            fit.lambda_sigma * r2,
            fit.rms_px_undistorted_as_is,
            fit.rms_px,
            fit.reach_px,
            cam.dist.k1,
            cam.dist.k2,
            a.hfov_deg
        );
    }
    Ok(())
}
