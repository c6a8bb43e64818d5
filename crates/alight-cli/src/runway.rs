//! `alight runway`: the runway, its vanishing point and threshold, and the runway-relative
//! state (document 000's angles and the full 6-DOF pose) in image files or a Y4M stream.

use crate::camera_file::camera_for;
use crate::detectors::runway::{draw, model_of, record, RunwayDetectors, RunwayMethod};
use crate::{camera_file, frames, overlay};
use alight_detect::Frames;
use anyhow::{Context, Result};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RunwayArgs {
    /// Image files (PNG, JPEG, PGM/PPM), folders of them (their images in name order), or `-` for
    /// a Y4M stream on standard input.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Camera file (TOML); default: centred principal point, 60 deg horizontal field of view.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Runway width, metres.
    #[arg(long, default_value_t = 30.0, allow_hyphen_values = true)]
    runway_width_m: f64,
    /// Runway length, metres.
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    runway_length_m: f64,
    /// Method.
    #[arg(long, value_enum, default_value = "default")]
    method: RunwayMethod,
    /// Track from frame to frame (inputs are a sequence): the last fix predicts the next.
    #[arg(long)]
    track: bool,
    #[command(flatten)]
    output: frames::Output,
}

pub fn run(a: &RunwayArgs) -> Result<()> {
    let model = model_of(a.runway_width_m, a.runway_length_m)?;
    let camera_file = camera_file::read_opt(&a.camera)?;
    overlay::create_dir(&a.output.overlay)?;
    let mut det = RunwayDetectors::new(a.method, model);
    let mut said = false;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let errors = frames::for_each_frame(&a.inputs, |f| {
        let cam = camera_for(&camera_file, f.image.width(), f.image.height(), &mut said)
            .with_context(|| f.name.clone())?;
        let found = det.run(f.image, f.colour, &cam, Frames::tracked(a.track))?;
        let rec = record(&f.name, &cam, found.as_ref());
        if a.output.json {
            writeln!(out, "{}", serde_json::to_string(&rec)?)?;
        } else if rec["partial"].as_bool() == Some(true) {
            let num = |k: &str| rec[k].as_f64().unwrap_or(f64::NAN);
            writeln!(
                out,
                "{}: runway without its threshold, heading {:.2} deg, lateral {:.1} m, height {:.1} m",
                f.name,
                num("heading_deg"),
                num("lateral_m"),
                num("height_m")
            )?;
        } else if rec["found"].as_bool() == Some(true) {
            let num = |k: &str| rec[k].as_f64().unwrap_or(f64::NAN);
            write!(
                out,
                "{}: runway heading {:.2} deg, elevation {:.2} deg, lateral {:.2} deg",
                f.name,
                num("heading_deg"),
                num("elevation_deg"),
                num("lateral_deg")
            )?;
            if rec["distance_m"].is_number() {
                write!(
                    out,
                    ", distance {:.0} m, lateral {:.1} m, height {:.1} m",
                    num("distance_m"),
                    num("lateral_m"),
                    num("height_m")
                )?;
            }
            if rec["confidence"].is_number() {
                write!(out, ", confidence {:.2}", num("confidence"))?;
            }
            writeln!(out)?;
        } else {
            writeln!(out, "{}: no runway", f.name)?;
        }
        out.flush()?;
        if let Some(dir) = &a.output.overlay {
            let rgb = draw(f.image, f.colour, found.as_ref());
            overlay::save(&rgb, dir, &f.name)?;
        }
        Ok(())
    })?;
    frames::finish(&errors)
}
