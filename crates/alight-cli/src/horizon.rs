//! `alight horizon`: the horizon, and roll and pitch from it, in image files or a Y4M stream.

use crate::detectors::horizon::{Detectors, MethodArg};
use crate::{camera_file, frames, overlay};
use alight_detect::Frames;
use alight_geometry::attitude::predicted_horizon;
use alight_geometry::frames::Mount;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct HorizonArgs {
    /// Image files (PNG, JPEG, PGM/PPM), folders of them (their images in name order), or `-` for
    /// a Y4M stream on standard input.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Method.
    #[arg(long, value_enum, default_value = "auto")]
    method: MethodArg,
    /// Camera file (TOML); default: centred principal point, 60 deg horizontal field of view.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Camera height above the surface, metres: corrects pitch for the dip of the horizon.
    #[arg(long)]
    height_m: Option<f64>,
    /// Prior pitch from the attitude sensor, degrees (prior method).
    #[arg(long, allow_hyphen_values = true)]
    prior_pitch_deg: Option<f64>,
    /// Prior roll from the attitude sensor, degrees (prior method).
    #[arg(long, allow_hyphen_values = true)]
    prior_roll_deg: Option<f64>,
    /// Largest error of the prior's roll and pitch, degrees: the prior method's search band is
    /// derived from it (default: Kim et al.'s 30 px band).
    #[arg(long, allow_hyphen_values = true)]
    prior_error_deg: Option<f64>,
    /// Track from frame to frame (inputs are a sequence).
    #[arg(long)]
    track: bool,
    #[command(flatten)]
    output: frames::Output,
}

/// Refuses options out of their ranges, or that do not go together, naming them.
fn check(a: &HorizonArgs) -> Result<()> {
    if a.method == MethodArg::Prior
        && (a.prior_pitch_deg.is_none() || a.prior_roll_deg.is_none() || a.height_m.is_none())
    {
        bail!("--method prior needs --prior-pitch-deg, --prior-roll-deg and --height-m");
    }
    if let Some(h) = a.height_m {
        if !(h.is_finite() && h >= 0.0) {
            bail!("--height-m {h}: must be a height in metres, 0 or more");
        }
    }
    for (name, v, max) in [
        ("--prior-pitch-deg", a.prior_pitch_deg, 90.0),
        ("--prior-roll-deg", a.prior_roll_deg, 180.0),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v.abs() <= max) {
                bail!("{name} {v}: must be an angle in degrees within +-{max}");
            }
        }
    }
    // the prior line is the dip cone's, which needs all three; one missing would leave the
    // others unused without a word
    let priors = [a.prior_pitch_deg, a.prior_roll_deg, a.height_m];
    if priors[..2].iter().any(Option::is_some) && priors.iter().any(Option::is_none) {
        bail!("--prior-pitch-deg and --prior-roll-deg go together, with --height-m");
    }
    if let Some(e) = a.prior_error_deg {
        if !(e.is_finite() && e > 0.0 && e < 45.0) {
            bail!("--prior-error-deg {e}: must be an error bound in degrees, above 0 and below 45");
        }
    }
    Ok(())
}

pub fn run(a: &HorizonArgs) -> Result<()> {
    let camera_file = camera_file::read_opt(&a.camera)?;
    check(a)?;
    overlay::create_dir(&a.output.overlay)?;
    let mut det = Detectors::new(a.method);
    let mut said = false;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let errors = frames::for_each_frame(&a.inputs, |f| {
        let cam =
            camera_file::camera_for(&camera_file, f.image.width(), f.image.height(), &mut said)
                .with_context(|| f.name.clone())?;
        let prior = match (a.prior_roll_deg, a.prior_pitch_deg, a.height_m) {
            (Some(r), Some(p), Some(h)) => {
                predicted_horizon(&cam, &Mount::Forward, r.to_radians(), p.to_radians(), h)
            }
            _ => None,
        };
        if let Some(e) = a.prior_error_deg {
            det.set_prior_error(&cam, e.to_radians());
        }
        let h = det.run(f.image, prior, Frames::tracked(a.track))?;
        let record = det.record(&f.name, &cam, h.as_ref(), a.height_m);
        if a.output.json {
            writeln!(out, "{}", serde_json::to_string(&record)?)?;
        } else {
            match &h {
                Some(_) => writeln!(
                    out,
                    "{}: horizon roll {:.2} deg, pitch {:.2} deg, confidence {:.2}",
                    f.name,
                    record["roll_deg"].as_f64().unwrap_or(f64::NAN),
                    record["pitch_deg"].as_f64().unwrap_or(f64::NAN),
                    record["confidence"].as_f64().unwrap_or(0.0)
                )?,
                None => writeln!(out, "{}: no horizon", f.name)?,
            }
        }
        out.flush()?;
        if let Some(dir) = &a.output.overlay {
            let mut rgb = overlay::to_rgb(f.image);
            if let Some(h) = &h {
                for p in &h.inliers {
                    overlay::dot(&mut rgb, [p.x, p.y], overlay::YELLOW);
                }
                if let Some((p0, p1)) = h.line.clip(rgb.width(), rgb.height()) {
                    overlay::segment(&mut rgb, [p0.x, p0.y], [p1.x, p1.y], overlay::GREEN);
                }
            }
            overlay::save(&rgb, dir, &f.name)?;
        }
        Ok(())
    })?;
    frames::finish(&errors)
}
