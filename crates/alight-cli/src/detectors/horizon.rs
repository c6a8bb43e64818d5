//! The horizon methods behind one front (`--method`), made for the frame's size, and the
//! JSON record of a frame (CONVENTIONS.md fields): what `alight horizon`, `alight eval` and
//! `alight bench` run.

use alight_detect::horizon::edge::{EdgeDetector, EdgeParams};
use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::horizon::Horizon;
use alight_detect::Frames;
use alight_geometry::attitude::attitude_from_horizon;
use alight_geometry::frames::Mount;
use alight_geometry::Camera;
use anyhow::Result;
use clap::ValueEnum;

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
        frames: Frames,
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
                .map(|d| d.step_with_prior(img, prior, frames))
                .transpose()?
                .flatten(),
            MethodArg::Prior => self.prior.detect(img, prior, frames)?,
        })
    }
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
