//! The default horizon. With an attitude prior, Kim et al.'s band around the predicted horizon
//! (which tracks on its own). Without one, the region method initialises, then the tracker follows
//! the last line, searching the whole frame again every `reinit_every` frames and whenever the
//! tracked fit degrades (a thermal sky's ramp end, when the whole search kept one, is followed on
//! line-aligned profiles, and checked every `reinit_every` frames by the ramp-end search over the
//! whole frame: [`super::knee`]). When a tracked frame yields no line at all (glare, a burst of
//! noise, a frame crushed by the sensor's gain) the tracker coasts: the last line moved on by its
//! last motion, with an uncertainty that grows a frame, for at most `max_coast` frames; it
//! abstains when there is no track, or the horizon stays gone longer.

use super::prior::{PriorDetector, PriorParams};
use super::region::{RegionDetector, RegionParams};
use super::Horizon;
use crate::DetectError;
use crate::Frames;
use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::Matrix2;

/// Auto-mode tracker.
pub struct HorizonTracker {
    region: RegionDetector,
    prior: PriorDetector,
    last: Option<Horizon>,
    /// The last measured line's motion a frame, `(rho px, theta rad)`.
    motion: (f64, f64),
    /// Frames coasted since the last measured line.
    coasted: u32,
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
    /// Most frames in a row the track coasts through without a line before it abstains.
    pub max_coast: u32,
    /// Growth of the coasted line's standard deviation a frame: `(rho px, theta rad)` (the
    /// line's motion is not known better than a tracked frame's largest move).
    pub coast_sigma: (f64, f64),
}

impl HorizonTracker {
    /// A tracker for `width` x `height` frames.
    pub fn new(p: RegionParams, width: u32, height: u32) -> Self {
        HorizonTracker {
            region: RegionDetector::new(p, width, height),
            prior: PriorDetector::new(PriorParams::default()),
            last: None,
            motion: (0.0, 0.0),
            coasted: 0,
            since_search: 0,
            width,
            height,
            track_half_px: 10,
            min_confidence: 0.4,
            reinit_every: 10,
            max_move_px: 5.0,
            max_coast: 15,
            coast_sigma: (2.5, 0.5f64.to_radians()),
        }
    }

    /// The line the track holds (the last frame's, coasted or measured: see
    /// [`Self::coasted`]), if any.
    pub fn last(&self) -> Option<&Horizon> {
        self.last.as_ref()
    }

    /// Sets the prior method's search band around the prior, pixels.
    pub fn set_prior_band_px(&mut self, band_px: f64) {
        self.prior.set_band_px(band_px);
    }

    /// Frames coasted since the last measured line: 0 when the last line returned was
    /// measured, `k` when it is the `k`-th coasted one.
    pub fn coasted(&self) -> u32 {
        self.coasted
    }

    /// Forgets the track.
    pub fn reset(&mut self) {
        self.last = None;
        self.motion = (0.0, 0.0);
        self.coasted = 0;
        self.prior.reset();
    }

    /// Keeps a measured line as the track's, with its motion from the last measured one.
    fn measured(&mut self, h: &Horizon) {
        let prev = if self.coasted == 0 {
            self.last.as_ref().map(|l| l.line)
        } else {
            None
        };
        // smoothed over the measured frames in a row: one frame's difference carries both
        // lines' noise, which coasting would add up frame after frame
        const SMOOTHING: f64 = 0.3;
        self.motion = match prev {
            // both lines' normals near each other (not across theta's wrap at 0 and pi)
            Some(p) if (h.line.theta - p.theta).abs() < 0.1 => (
                (1.0 - SMOOTHING) * self.motion.0 + SMOOTHING * (h.line.rho - p.rho),
                (1.0 - SMOOTHING) * self.motion.1 + SMOOTHING * (h.line.theta - p.theta),
            ),
            _ => (0.0, 0.0),
        };
        self.coasted = 0;
        self.last = Some(h.clone());
    }

    /// The next coasted line: the last one moved on by the last measured motion, its
    /// covariance grown by `coast_sigma` squared, its confidence falling toward 0 at
    /// `max_coast`; `None` with no track or when the track has coasted `max_coast` frames.
    fn coast(&mut self) -> Option<Horizon> {
        if self.coasted >= self.max_coast {
            return None;
        }
        let last = self.last.as_ref()?;
        let line = Line2::new(
            last.line.rho + self.motion.0,
            last.line.theta + self.motion.1,
        );
        // the sky point keeps its side and distance from the line
        let n_old = last.sky_normal();
        let off = last.line.signed_distance(&last.sky_point).abs().max(2.0);
        let foot = last.sky_point - n_old * off;
        let on_new = foot - line.normal() * line.signed_distance(&foot);
        let n_new = if line.normal().dot(&n_old) >= 0.0 {
            line.normal()
        } else {
            -line.normal()
        };
        let (sr, st) = self.coast_sigma;
        let left = 1.0 - (self.coasted + 1) as f64 / (self.max_coast + 1) as f64;
        let h = Horizon {
            line,
            covariance: last.covariance + Matrix2::new(sr * sr, 0.0, 0.0, st * st),
            sky_point: on_new + n_new * off,
            confidence: last.confidence * left / (left + 1.0 / (self.max_coast + 1) as f64),
            inliers: Vec::new(),
            method: last.method,
        };
        self.coasted += 1;
        self.last = Some(h.clone());
        Some(h)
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
        frames: Frames,
    ) -> Result<Option<Horizon>, DetectError> {
        match prior {
            Some(p) => {
                let h = self.prior.detect(frame, Some(p), frames)?;
                self.coasted = 0;
                self.last = h.clone();
                Ok(h)
            }
            None => self.step(frame, frames),
        }
    }

    /// One frame without a prior: track when there is a track, else search the whole frame.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size.
    pub fn step(
        &mut self,
        frame: &GrayImage,
        frames: Frames,
    ) -> Result<Option<Horizon>, DetectError> {
        let track = frames == Frames::Sequence;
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
        Ok(match h {
            Some(h) => {
                self.measured(&h);
                Some(h)
            }
            None if track => self.coast(),
            None => {
                self.last = None;
                self.coasted = 0;
                None
            }
        })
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
        self.measured(&h);
        Some(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const W: u32 = 320;
    const H: u32 = 240;

    /// The horizon of frame `k`: rising 0.05 px a column, 0.4 px lower each frame.
    fn truth_v(k: usize, x: f64) -> f64 {
        100.0 + 0.4 * k as f64 + 0.05 * (x - 160.0)
    }

    /// A bright sky over a darker, textured sea on the line of frame `k`; `crushed`: the
    /// frame as a sensor's gain leaves it in glare, one level with noise.
    fn frame(k: usize, crushed: bool, rng: &mut ChaCha8Rng) -> GrayImage {
        GrayImage::from_fn(W, H, |x, y| {
            let noise: f64 = rng.random_range(-4.0..4.0);
            let v = if crushed {
                128.0
            } else if (y as f64) < truth_v(k, x as f64) {
                190.0
            } else {
                90.0 + 15.0 * ((x as f64 * 0.7).sin() * (y as f64 * 1.3).cos())
            };
            image::Luma([(v + noise).round().clamp(0.0, 255.0) as u8])
        })
    }

    /// Largest vertical distance between the line and frame `k`'s horizon over the columns.
    fn off(h: &Horizon, k: usize) -> f64 {
        (0..W)
            .step_by(8)
            .map(|x| {
                let x = x as f64;
                let l = &h.line;
                ((l.rho - x * l.theta.cos()) / l.theta.sin() - truth_v(k, x)).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_track_coasts_on_its_motion_through_frames_without_a_line_and_then_abstains() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut t = HorizonTracker::new(RegionParams::default(), W, H);
        let mut sigma = 0.0;
        for k in 0..40 {
            let crushed = (15..18).contains(&k) || k >= 22;
            let h = t
                .step(&frame(k, crushed, &mut rng), Frames::Sequence)
                .unwrap();
            match k {
                0..15 | 18..22 => {
                    let h = h.expect("a measured line");
                    assert_eq!(t.coasted(), 0, "frame {k}");
                    assert!(off(&h, k) < 1.0, "frame {k}: {:.2} px", off(&h, k));
                }
                // coasted on the line's motion: the truth moves 0.4 px a frame
                15..18 | 22..37 => {
                    let h = h.expect("a coasted line");
                    let n = t.coasted();
                    assert_eq!(n, if k < 18 { k - 14 } else { k - 21 } as u32, "frame {k}");
                    assert!(h.inliers.is_empty());
                    assert!(h.covariance[(0, 0)] > sigma, "frame {k}: uncertainty grows");
                    sigma = h.covariance[(0, 0)];
                    if k < 18 {
                        assert!(off(&h, k) < 0.8, "frame {k}: {:.2} px", off(&h, k));
                    }
                }
                _ => assert!(h.is_none(), "frame {k}: coasted past max_coast"),
            }
            if t.coasted() == 0 {
                sigma = 0.0;
            }
        }
        // without tracking a frame without a line is simply none
        let mut once = HorizonTracker::new(RegionParams::default(), W, H);
        assert!(once
            .step(&frame(0, false, &mut rng), Frames::Independent)
            .unwrap()
            .is_some());
        assert!(once
            .step(&frame(1, true, &mut rng), Frames::Independent)
            .unwrap()
            .is_none());
    }
}
