//! `alight target`: the landing marker (the T by default), its identification and the vehicle's
//! 6-DOF pose relative to it, in image files or a Y4M stream.

use crate::camera_file::camera_for;
use crate::detectors::target::{
    add_times, draw, record, timing_line, TargetDetectors, TargetMethod,
};
use crate::marker_file::{altitude_of, marker_of};
use crate::{camera_file, frames, overlay};
use alight_detect::target::StageTimes;
use anyhow::{Context, Result};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct TargetArgs {
    /// Image files (PNG, JPEG, PGM/PPM), folders of them (their images in name order), or `-` for
    /// a Y4M stream on standard input.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Camera file (TOML); default: centred principal point, 60 deg horizontal field of view.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// `t` (the default T), `h` (a 1 m helipad H), or a marker file (TOML: `name`, `outline` in
    /// metres; `./t` for a file named like a built-in).
    #[arg(long, default_value = "t")]
    marker: String,
    /// Likely camera heights above the marker, metres: MIN,MAX.
    #[arg(long, default_value = "2,5", allow_hyphen_values = true)]
    altitude_range_m: String,
    /// Method.
    #[arg(long, value_enum, default_value = "default")]
    method: TargetMethod,
    #[command(flatten)]
    output: frames::Output,
    /// Print the time of each stage (filtering and thresholding, labelling, moments, attitude)
    /// per frame and in total on standard error.
    #[arg(long)]
    timings: bool,
}

pub fn run(a: &TargetArgs) -> Result<()> {
    let marker = marker_of(&a.marker)?;
    let altitude = altitude_of(&a.altitude_range_m)?;
    let camera_file = camera_file::read_opt(&a.camera)?;
    overlay::create_dir(&a.output.overlay)?;
    if let Some(deg) = marker.yaw_ambiguity_deg() {
        eprintln!(
            "alight: marker {} has {}-fold symmetry: yaw is known modulo {deg} deg",
            marker.name, marker.symmetry
        );
    }
    let mut det = TargetDetectors::new(a.method, marker.clone(), altitude);
    let mut said = false;
    let mut total = StageTimes::default();
    let mut count = 0u32;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let errors = frames::for_each_frame(&a.inputs, |f| {
        let cam = camera_for(&camera_file, f.image.width(), f.image.height(), &mut said)
            .with_context(|| f.name.clone())?;
        let outcome = det.run(f.image, &cam)?;
        let rec = record(&f.name, &outcome, &marker);
        if a.timings && count == 0 {
            eprintln!(
                "alight: {} at {}-{} m: {}",
                marker.name, altitude.0, altitude.1, det.said
            );
        }
        if a.timings {
            eprintln!("{}: {}", f.name, timing_line(&outcome.times()));
            add_times(&mut total, &outcome.times());
            count += 1;
        }
        if a.output.json {
            writeln!(out, "{}", serde_json::to_string(&rec)?)?;
        } else if rec["found"].as_bool() == Some(true) {
            let num = |k: &str| rec[k].as_f64().unwrap_or(f64::NAN);
            write!(out, "{}: {} found", f.name, marker.name)?;
            if rec["roll_deg"].is_number() {
                write!(
                    out,
                    ", roll {:.2} deg, pitch {:.2} deg, yaw {:.2} deg",
                    num("roll_deg"),
                    num("pitch_deg"),
                    num("yaw_deg")
                )?;
            }
            if let Some(t) = rec["t_cam_m"].as_array() {
                let c = |i: usize| t[i].as_f64().unwrap_or(f64::NAN);
                write!(out, ", t_cam ({:.3}, {:.3}, {:.3}) m", c(0), c(1), c(2))?;
            }
            if let Some(why) = rec["pose_withheld"].as_str() {
                write!(out, ", pose withheld: {why}")?;
            }
            writeln!(out)?;
        } else {
            writeln!(out, "{}: no {}", f.name, marker.name)?;
        }
        out.flush()?;
        if let Some(dir) = &a.output.overlay {
            overlay::save(&draw(f.image, &outcome, &marker, &cam), dir, &f.name)?;
        }
        Ok(())
    })?;
    if a.timings && count > 0 {
        let n = count;
        let mean = StageTimes {
            filter_threshold: total.filter_threshold / n,
            labelling: total.labelling / n,
            moments: total.moments / n,
            attitude: total.attitude / n,
        };
        eprintln!("alight: mean over {n} frames: {}", timing_line(&mean));
    }
    frames::finish(&errors)
}
