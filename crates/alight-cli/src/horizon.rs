//! `alight horizon`: the horizon, and roll and pitch from it, in image files or a Y4M stream.

use crate::{camera_file, frames, overlay};
use alight_detect::horizon::edge::{EdgeDetector, EdgeParams};
use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::horizon::Horizon;
use alight_geometry::attitude::{attitude_from_horizon, predicted_horizon};
use alight_geometry::frames::Mount;
use alight_geometry::Camera;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;

/// Horizon method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// With a prior, Kim et al.'s band with this project's horixels (first step from the sky,
    /// occluders left out, sub-pixel onset); else region search then tracking (default).
    Auto,
    /// Document 000: Canny, edge-strength histogram, Hough.
    Edge,
    /// Kim et al. as published: prior band, strongest horixels, RANSAC, TLS (needs
    /// --prior-*-deg and --height-m).
    Prior,
    /// Region statistics and sky-edge profiles, every frame from scratch.
    Region,
}

#[derive(Args, Debug)]
pub struct HorizonArgs {
    /// Image files (PNG, JPEG, PGM/PPM) or `-` for a Y4M stream on standard input.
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
    /// Write each frame with the line and its inliers drawn into this folder.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print one JSON object per frame (JSON Lines).
    #[arg(long)]
    json: bool,
}

/// What the prior method's band adds to the horizon's largest move under the prior's error, pixels:
/// the optics' blur, the earth's curvature against a straight line, the fit's own scatter.
pub(crate) const PRIOR_MARGIN_PX: f64 = 3.0;

/// The detectors, made lazily for the first frame's size.
pub struct Detectors {
    method: MethodArg,
    size: (u32, u32),
    edge: Option<EdgeDetector>,
    region: Option<RegionDetector>,
    tracker: Option<HorizonTracker>,
    prior: PriorDetector,
    prior_band_px: f64,
}

impl Detectors {
    pub fn new(method: MethodArg) -> Self {
        Detectors {
            method,
            size: (0, 0),
            edge: None,
            region: None,
            tracker: None,
            prior: PriorDetector::new(PriorParams::paper()),
            prior_band_px: PriorParams::default().band_px,
        }
    }

    /// Derives the prior method's search band from the prior's error bound (radians) on
    /// `camera`, for the frames from now on.
    pub fn set_prior_error(&mut self, camera: &Camera, error_rad: f64) {
        self.prior_band_px = PriorParams::band_for_error(camera, error_rad, PRIOR_MARGIN_PX);
    }

    /// How many frames the tracker has coasted through without a line, the last one returned
    /// included (0 when it was measured, or for a method that does not track).
    pub fn coasted(&self) -> u32 {
        match (self.method, &self.tracker) {
            (MethodArg::Auto, Some(t)) => t.coasted(),
            _ => 0,
        }
    }

    /// The JSON record of the frame just run ([`record`]), with `coasted` when the tracker
    /// coasted through it.
    pub fn record(
        &self,
        name: &str,
        cam: &Camera,
        h: Option<&Horizon>,
        height_m: Option<f64>,
    ) -> serde_json::Value {
        let mut rec = record(name, cam, h, height_m);
        if h.is_some() && self.coasted() > 0 {
            rec["coasted"] = serde_json::json!(self.coasted());
        }
        rec
    }

    /// Runs the chosen method on a frame; `prior` is the predicted line for the prior method.
    pub fn run(
        &mut self,
        img: &alight_image::GrayImage,
        prior: Option<(alight_geometry::Line2, nalgebra::Point2<f64>)>,
        track: bool,
    ) -> Result<Option<Horizon>> {
        if img.dimensions() != self.size {
            self.size = img.dimensions();
            let (w, h) = self.size;
            self.edge = Some(EdgeDetector::new(EdgeParams::default(), w, h)?);
            self.region = Some(RegionDetector::new(RegionParams::default(), w, h));
            self.tracker = Some(HorizonTracker::new(RegionParams::default(), w, h));
            self.prior.reset();
        }
        self.prior.set_band_px(self.prior_band_px);
        if let Some(t) = self.tracker.as_mut() {
            t.set_prior_band_px(self.prior_band_px);
        }
        Ok(match self.method {
            MethodArg::Edge => self
                .edge
                .as_mut()
                .map(|d| d.detect(img))
                .transpose()?
                .flatten(),
            MethodArg::Region => self
                .region
                .as_mut()
                .map(|d| d.detect(img))
                .transpose()?
                .flatten(),
            MethodArg::Auto => self
                .tracker
                .as_mut()
                .map(|d| d.step_with_prior(img, prior, track))
                .transpose()?
                .flatten(),
            MethodArg::Prior => self.prior.detect(img, prior, track)?,
        })
    }
}

pub fn run(a: &HorizonArgs) -> Result<()> {
    let camera_file = camera_file::read_opt(&a.camera)?;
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
    overlay::create_dir(&a.overlay)?;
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
        let h = det.run(f.image, prior, a.track)?;
        let record = det.record(&f.name, &cam, h.as_ref(), a.height_m);
        if a.json {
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
        if let Some(dir) = &a.overlay {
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

/// The JSON record of one frame (CONVENTIONS.md fields).
pub fn record(
    name: &str,
    cam: &Camera,
    h: Option<&Horizon>,
    height_m: Option<f64>,
) -> serde_json::Value {
    let Some(h) = h else {
        return serde_json::json!({"frame": name, "found": false});
    };
    let (p0, p1) = h
        .line
        .clip(cam.width, cam.height)
        .map_or(([f64::NAN; 2], [f64::NAN; 2]), |(a, b)| {
            ([a.x, a.y], [b.x, b.y])
        });
    let att = attitude_from_horizon(
        cam,
        &Mount::Forward,
        &h.line,
        &h.covariance,
        &h.sky_point,
        height_m,
    );
    let mut v = serde_json::json!({
        "frame": name,
        "found": true,
        "line": {"rho": h.line.rho, "theta": h.line.theta, "p0": p0, "p1": p1},
        "confidence": h.confidence,
        "method": h.method.name(),
        "inliers": h.inliers.len(),
    });
    if let Some(a) = att {
        v["roll_deg"] = a.roll.to_degrees().into();
        v["pitch_deg"] = a.pitch.to_degrees().into();
        v["roll_sigma_deg"] = a.covariance[(0, 0)].sqrt().to_degrees().into();
        v["pitch_sigma_deg"] = a.covariance[(1, 1)].sqrt().to_degrees().into();
    }
    v
}
