//! The default horizon. With an attitude prior, Kim et al.'s band around the predicted horizon
//! (which tracks on its own). Without one, the region method initialises, then the tracker follows
//! the last line, searching the whole frame again every `reinit_every` frames and whenever the
//! tracked fit degrades. Abstains when there is no horizon.

use super::prior::{PriorDetector, PriorParams};
use super::region::{RegionDetector, RegionParams};
use super::Horizon;
use crate::DetectError;
use alight_image::GrayImage;

/// Auto-mode tracker.
pub struct HorizonTracker {
    region: RegionDetector,
    prior: PriorDetector,
    last: Option<Horizon>,
    since_search: u32,
    /// Half-width of the band searched around the last line, pixels.
    pub track_half_px: i32,
    /// Confidence below which a tracked fit counts as degraded and the frame is searched whole.
    pub min_confidence: f64,
    /// Whole-frame search every this many tracked frames (a cut, a lost track).
    pub reinit_every: u32,
}

impl HorizonTracker {
    /// A tracker for `width` x `height` frames.
    pub fn new(p: RegionParams, width: u32, height: u32) -> Self {
        HorizonTracker {
            region: RegionDetector::new(p, width, height),
            prior: PriorDetector::new(PriorParams::default()),
            last: None,
            since_search: 0,
            track_half_px: 10,
            min_confidence: 0.4,
            reinit_every: 10,
        }
    }

    /// Forgets the track.
    pub fn reset(&mut self) {
        self.last = None;
        self.prior.reset();
    }

    /// One frame with an optional prior: the horizon line the attitude sensor predicts and a pixel
    /// on its sky side (`alight_geometry::attitude::predicted_horizon`).
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size.
    pub fn step_with_prior(
        &mut self,
        frame: &GrayImage,
        prior: Option<(alight_geometry::Line2, nalgebra::Point2<f64>)>,
        track: bool,
    ) -> Result<Option<Horizon>, DetectError> {
        match prior {
            Some(p) => {
                let h = self.prior.detect(frame, Some(p), track)?;
                self.last = h.clone();
                Ok(h)
            }
            None => self.step(frame, track),
        }
    }

    /// One frame without a prior: track when there is a track, else search the whole frame.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size.
    pub fn step(&mut self, frame: &GrayImage, track: bool) -> Result<Option<Horizon>, DetectError> {
        if track && self.since_search < self.reinit_every {
            if let Some(last) = &self.last {
                let (line, sky) = (last.line, last.sky_point);
                if let Some(h) = self.region.refine(frame, &line, &sky, self.track_half_px) {
                    if h.confidence >= self.min_confidence {
                        self.since_search += 1;
                        self.last = Some(h.clone());
                        return Ok(Some(h));
                    }
                }
            }
        }
        self.since_search = 0;
        let h = self.region.detect(frame)?;
        self.last = h.clone();
        Ok(h)
    }
}
