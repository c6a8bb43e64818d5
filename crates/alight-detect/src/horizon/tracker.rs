//! The default horizon. With an attitude prior, Kim et al.'s band around the predicted horizon
//! (which tracks on its own). Without one, the region method initialises, then the tracker follows
//! the last line, searching the whole frame again every `reinit_every` frames and whenever the
//! tracked fit degrades (a thermal sky's ramp end, when the whole search kept one, is followed on
//! line-aligned profiles, and checked every `reinit_every` frames by the ramp-end search over the
//! whole frame: [`super::knee`]). Abstains when there is no horizon.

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
    width: u32,
    height: u32,
    /// Half-width of the band searched around the last line, pixels.
    pub track_half_px: i32,
    /// Confidence below which a tracked fit counts as degraded and the frame is searched whole.
    pub min_confidence: f64,
    /// Whole-frame search every this many tracked frames (a cut, a lost track).
    pub reinit_every: u32,
    /// Largest move of the line from one tracked frame to the next, where it meets the frame's
    /// border, pixels; a larger move is checked by a whole-frame search.
    pub max_move_px: f64,
}

impl HorizonTracker {
    /// A tracker for `width` x `height` frames.
    pub fn new(p: RegionParams, width: u32, height: u32) -> Self {
        HorizonTracker {
            region: RegionDetector::new(p, width, height),
            prior: PriorDetector::new(PriorParams::default()),
            last: None,
            since_search: 0,
            width,
            height,
            track_half_px: 10,
            min_confidence: 0.4,
            reinit_every: 10,
            max_move_px: 5.0,
        }
    }

    /// The line the track holds (the last frame's), if any.
    pub fn last(&self) -> Option<&Horizon> {
        self.last.as_ref()
    }

    /// Sets the prior method's search band around the prior, pixels.
    pub fn set_prior_band_px(&mut self, band_px: f64) {
        self.prior.set_band_px(band_px);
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
        let due = track && self.since_search >= self.reinit_every;
        if track {
            if let Some(h) = self.follow_within(frame, 0..frame.height()) {
                return Ok(Some(h));
            }
        }
        self.since_search = 0;
        let last = self.last.as_ref().map(|h| (h.line, h.sky_point));
        // the periodic check of a ramp's end held: the ramp-end search over the whole frame
        // from the last line (it finds the sky's first end, so a track on surf would move up);
        // the region method when that fails
        let rechecked = match (due, last) {
            (true, Some((line, sky))) => self.region.recheck_knee(frame, &line, &sky),
            _ => None,
        };
        let h = match rechecked {
            Some(h) => Some(h),
            None => self.region.detect_near(frame, last)?,
        };
        self.last = h.clone();
        Ok(h)
    }

    /// The rows a tracked step reads while the track holds: `track_half_px + margin_px` above
    /// and below the last line where it crosses the frame (a tracked refine reads along the
    /// line's normals, at most `track_half_px` from it, then closer round its new line; the
    /// margin covers how far that may move). `None` when the next step searches the whole frame:
    /// no track, or a search due.
    pub fn rows_to_follow(&self, margin_px: f64) -> Option<std::ops::Range<u32>> {
        if self.since_search >= self.reinit_every {
            return None;
        }
        let last = self.last.as_ref()?;
        let h = self.height;
        let (a, b) = last.line.clip(self.width, h)?;
        let reach = self.track_half_px as f64 + self.region.follow_reach_px() + margin_px;
        let lo = (a.y.min(b.y) - reach).floor().max(0.0) as u32;
        let hi = ((a.y.max(b.y) + reach).ceil() + 1.0).clamp(0.0, h as f64) as u32;
        Some(lo.min(hi)..hi)
    }

    /// The tracked step alone, on a frame of which only `rows` need hold the image: the horizon
    /// when the track holds and the refine read only those rows, so that it is what the whole
    /// frame gives. Otherwise `None`, with the tracker as it was; then [`HorizonTracker::step`]
    /// the whole frame.
    pub fn follow_within(
        &mut self,
        frame: &GrayImage,
        rows: std::ops::Range<u32>,
    ) -> Option<Horizon> {
        if self.since_search >= self.reinit_every {
            return None;
        }
        let last = self.last.as_ref()?;
        let (line, sky) = (last.line, last.sky_point);
        let h = self.region.follow(frame, &line, &sky, self.track_half_px)?;
        let inside = self
            .region
            .rows_read()
            .is_none_or(|r| r.start >= rows.start && r.end <= rows.end);
        // a line that moved more than half the band may have stepped onto another edge (a surf
        // line, a cloud bank): the whole frame decides
        let moved = line.clip(self.width, self.height).is_some_and(|(a, b)| {
            let d = h
                .line
                .signed_distance(&a)
                .abs()
                .max(h.line.signed_distance(&b).abs());
            d > self.max_move_px
        });
        if h.confidence < self.min_confidence || !inside || moved {
            return None;
        }
        self.since_search += 1;
        self.last = Some(h.clone());
        Some(h)
    }
}
