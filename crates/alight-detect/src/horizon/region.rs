//! The region method: the line that splits the frame into the two most homogeneous regions,
//! refined to the sky's edge at full resolution.
//!
//! Stages: (1) shrink the frame by box averaging to about 96 px on its long side; (2) for every
//! normal angle (1 deg steps) bin the small pixels by their distance along the normal and, from
//! cumulative sums, score every split with Ettinger et al.'s criterion on (intensity, gradient)
//! features, `J = 1 / (|S_a| + |S_b| + (l_a + l_b)^2)` (`S` the feature covariance of a side, `l`
//! its largest eigenvalue); (3) take the smoother side as the sky; (4) at stations every 4 px
//! along the line, read a profile across it at full resolution and find where the sky ends (the
//! first step from the sky side at a quarter of the strongest, [`super::profile::sky_edge`]);
//! (5) RANSAC, then total least squares on the inliers; (6) repeat (4)-(5) once in a narrower
//! band around the refined line; (7) follow the sky's edge from the consensus to the stations
//! beyond it, a bounded move per station, and fit the whole traced skyline (a ridge is fitted as
//! a sky mask's boundary would be; an island's steep flank stops the trace).
//! Stage (4) has two locators of the sky's edge: the first step at a quarter of the profile's
//! strongest, and the same on the derivative's excess over the sky's own trend, for skies that
//! brighten steadily toward the horizon as thermal ones do (see [`RegionParams::sky_trend`]).
//! (8) Near the line's angle, the end of a thermal sky's ramp on profiles averaged along the line
//! ([`super::knee`]), kept when it lies at most 4 px below the line and the sky over it is
//! smooth ([`RegionParams::knee`]).
//! (9) When neither the best split refines nor a ramp's end is found from it, the next splits in
//! the criterion's order, until one refines ([`RegionParams::fallback_candidates`]).
//! Abstains (`Ok(None)`) when the two regions are not separated, the profiles find no edge, or
//! too few stations agree.

use super::knee::{KneeParams, KneeSearch};
use super::profile::{bilinear, sample, sky_edge, sky_edge_over_trend, stations};
use super::{Horizon, Method};
use crate::DetectError;
use alight_geometry::fit::{fit_line_tls, ransac_line, LineFit, RansacParams};
use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Matrix2, Point2, Vector2};

/// Parameters of the region method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionParams {
    /// Long side of the shrunken frame for the global search, pixels.
    pub coarse_size_px: u32,
    /// Angle step of the global search, degrees.
    pub theta_step_deg: f64,
    /// Smallest share of the frame either region may have.
    pub min_fraction: f64,
    /// Half-length of the profiles across the coarse line, full-resolution pixels
    /// (0: two coarse pixels plus 8, or `profile_half_share` of the frame's height if more).
    pub profile_half_px: i32,
    /// Least half-length of those profiles as a share of the frame's height (0: none): the
    /// coarse split can lie far below a haze band's top, where the sky ends, and profiles too
    /// long reach cloud and island tops above a horizon they hide.
    pub profile_half_share: f64,
    /// Spacing of the stations along the line, pixels.
    pub station_step_px: f64,
    /// Smallest gray-level change across the horizon on a profile.
    pub min_contrast: f32,
    /// Coarse splits refined and compared on the region criterion.
    pub candidates: usize,
    /// Further coarse splits, in the criterion's order, tried one by one when none of the
    /// compared ones refines and no ramp's end is found from them (a haze band or a cloud base
    /// can take the best split tens of pixels above a horizon the refine's profiles do not
    /// reach): the first that refines decides, its line kept at `fallback_min_confidence`.
    pub fallback_candidates: usize,
    /// Confidence a fallback split's line needs: it was not the frame's best split (on renders
    /// without a horizon, fog's fallback lines had 0.2; horizons found so, 0.5-0.8).
    pub fallback_min_confidence: f64,
    /// Separation `|mean_a - mean_b| / sqrt(var_a + var_b)` below which there is no horizon.
    pub min_separation: f64,
    /// Share of stations that must agree on the line.
    pub min_inlier_fraction: f64,
    /// RANSAC distance threshold, pixels.
    pub inlier_px: f64,
    /// Widest band around the RANSAC line from which the final fit takes its stations, pixels.
    /// The band is three robust standard deviations of the consensus residuals, so a gently curved
    /// skyline is fitted whole while a straight sea horizon keeps the RANSAC threshold.
    pub fit_band_px: f64,
    /// Largest move of the sky's edge from one station to the next when the fit follows a
    /// curved skyline beyond its straight consensus, pixels (0: no following).
    pub trace_step_px: f64,
    /// Where the first step's line has no clear jump across it (under 2.5 times the sky's
    /// scatter) or none is found, refine the split again with the first step over the sky's own
    /// trend ([`sky_edge_over_trend`]) and keep that line when it lies lower with the sky above
    /// it as smooth; false: the first step alone (the runway search and the closed loop).
    pub sky_trend: bool,
    /// Confidence below which the whole-frame search abstains: on renders every line it found
    /// under 0.1 was wrong (12-600 px off), and most lines on fog or ground are under it.
    pub min_confidence: f64,
    /// Whether the whole-frame search looks, near the split's angle, for the end of a thermal
    /// sky's ramp on profiles averaged along the line ([`super::knee`]) and keeps that line when
    /// there is one; the tracker then follows it the same way. False: the locators alone.
    pub knee: bool,
}

/// Confidence the line of the trend locator needs where the first step found none.
const TREND_ALONE_CONFIDENCE: f64 = 0.12;

/// How far below the refined line the ramp's end may lie, pixels.
const KNEE_BELOW_PX: f64 = 4.0;

/// How far the middle of `h`'s points lies below `line` (away from its sky side `sky`), pixels.
fn depth_below(line: &Line2, sky: &Point2<f64>, h: &Horizon) -> f64 {
    let up = alight_geometry::attitude::toward_sky(line, sky);
    let c = h.inliers.iter().fold(Vector2::zeros(), |s, p| s + p.coords)
        / h.inliers.len().max(1) as f64;
    -line.signed_distance(&Point2::from(c)) * line.normal().dot(&up)
}

/// Which locator of the sky's edge a profile gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Locator {
    /// [`sky_edge`]: the first step at a quarter of the strongest.
    Step,
    /// [`sky_edge_over_trend`]: the same on the excess over the sky's trend.
    Trend,
}

impl RegionParams {
    /// The first-step locator alone, no confidence floor and no fallback splits: the preset of
    /// the runway search and the closed loop's horizon tracker, whose own gates judge the line.
    pub fn first_step_only() -> Self {
        RegionParams {
            profile_half_share: 0.0,
            fallback_candidates: 0,
            sky_trend: false,
            min_confidence: 0.0,
            knee: false,
            ..RegionParams::default()
        }
    }
}

impl Default for RegionParams {
    fn default() -> Self {
        RegionParams {
            coarse_size_px: 96,
            theta_step_deg: 1.0,
            min_fraction: 0.04,
            profile_half_px: 0,
            profile_half_share: 1.0 / 16.0,
            station_step_px: 4.0,
            min_contrast: 6.0,
            candidates: 1,
            fallback_candidates: 2,
            fallback_min_confidence: 0.4,
            min_separation: 0.8,
            min_inlier_fraction: 0.3,
            inlier_px: 1.5,
            fit_band_px: 5.0,
            trace_step_px: 3.0,
            sky_trend: true,
            min_confidence: 0.1,
            knee: true,
        }
    }
}

/// A coarse split of the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoarseSplit {
    /// The line, full-resolution pixels.
    pub line: Line2,
    /// A pixel on the sky side.
    pub sky_point: Point2<f64>,
    /// Separation of the two regions' intensities (see [`RegionParams::min_separation`]).
    pub separation: f64,
}

/// Region-method detector owning its buffers for one frame size.
pub struct RegionDetector {
    p: RegionParams,
    width: u32,
    height: u32,
    factor: u32,
    small: Vec<f32>,
    grad: Vec<f32>,
    sw: usize,
    sh: usize,
    bins: Vec<[f64; 6]>,
    /// `i cos(theta)` of each coarse column at the current angle.
    column_offsets: Vec<f64>,
    profile: Vec<f32>,
    /// Lowest and highest `v` the last [`RegionDetector::refine`] sampled at, pixels.
    read: Option<(f64, f64)>,
    /// The locator [`RegionDetector::refine`] uses: the one the last whole search kept.
    locator: Locator,
    knee: KneeSearch,
    /// Whether the last whole search kept a ramp's end, so [`RegionDetector::follow`] tracks one.
    follows_knee: bool,
}

/// The best `count` splits of `per_angle` (best first) whose angles lie more than 10 deg apart.
fn distinct_angles(per_angle: Vec<Split>, count: usize) -> Vec<Split> {
    let mut chosen: Vec<Split> = Vec::new();
    for c in per_angle {
        let far = |o: &Split| {
            let dt = (c.1 - o.1).abs();
            dt.min(std::f64::consts::PI - dt) > 10f64.to_radians()
        };
        if chosen.iter().all(far) {
            chosen.push(c);
            if chosen.len() == count {
                break;
            }
        }
    }
    chosen
}

impl RegionDetector {
    /// A detector for `width` x `height` frames.
    pub fn new(p: RegionParams, width: u32, height: u32) -> Self {
        let factor =
            ((width.max(height) as f64 / p.coarse_size_px.max(16) as f64).round() as u32).max(1);
        let (sw, sh) = ((width / factor) as usize, (height / factor) as usize);
        RegionDetector {
            p,
            width,
            height,
            factor,
            small: vec![0.0; sw * sh],
            grad: vec![0.0; sw * sh],
            sw,
            sh,
            bins: Vec::new(),
            column_offsets: Vec::new(),
            profile: Vec::new(),
            read: None,
            locator: Locator::Step,
            knee: KneeSearch::new(KneeParams::default()),
            follows_knee: false,
        }
    }

    /// The rows of the frame the last [`RegionDetector::refine`] read (bilinear samples read the
    /// row below their own too), within the frame; `None` before any refine read one.
    pub fn rows_read(&self) -> Option<std::ops::Range<u32>> {
        let h = self.height as f64;
        self.read.map(|(lo, hi)| {
            lo.floor().clamp(0.0, h) as u32..(hi.floor() + 2.0).clamp(0.0, h) as u32
        })
    }

    /// Half-length of the profiles across a coarse split, pixels
    /// ([`RegionParams::profile_half_px`]).
    fn profile_half(&self) -> i32 {
        if self.p.profile_half_px > 0 {
            return self.p.profile_half_px;
        }
        let share = (self.p.profile_half_share * self.height as f64).round() as i32;
        (2 * self.factor as i32 + 8).max(share)
    }

    /// [`sample`] into the profile buffer, noting the rows the profile spans.
    fn sample_noted(
        &mut self,
        frame: &GrayImage,
        centre: &Point2<f64>,
        dir: &Vector2<f64>,
        r: i32,
    ) -> bool {
        let (a, b) = (centre - dir * r as f64, centre + dir * r as f64);
        let (lo, hi) = (a.y.min(b.y), a.y.max(b.y));
        self.read = Some(self.read.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))));
        sample(frame, centre, dir, r, &mut self.profile)
    }

    /// The sky's edge on the profile buffer, by the current locator.
    fn locate(&self) -> Option<(f64, f32)> {
        match self.locator {
            Locator::Step => sky_edge(&self.profile, self.p.min_contrast),
            Locator::Trend => sky_edge_over_trend(&self.profile, self.p.min_contrast, 5.0),
        }
    }

    fn check(&self, frame: &GrayImage) -> Result<(), DetectError> {
        DetectError::check_size(frame, self.width, self.height)
    }

    /// Stages 1-6: the horizon of a frame, or `Ok(None)` when there is none.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size.
    pub fn detect(&mut self, frame: &GrayImage) -> Result<Option<Horizon>, DetectError> {
        self.detect_near(frame, None)
    }

    /// [`RegionDetector::detect`], with a line the horizon was last seen on (a tracker's, with
    /// its sky point): the ramp's end is also sought near its angle when not found near the
    /// refined line's (a line along surf or a bank of cloud can be several degrees off).
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size.
    pub fn detect_near(
        &mut self,
        frame: &GrayImage,
        last: Option<(Line2, Point2<f64>)>,
    ) -> Result<Option<Horizon>, DetectError> {
        self.check(frame)?;
        let half = self.profile_half();
        let mut best: Option<(f64, Horizon, Locator)> = None;
        let compared = self.p.candidates.max(1);
        let splits = self.coarse_candidates(frame, compared + self.p.fallback_candidates);
        for coarse in splits.iter().take(compared) {
            if coarse.separation < self.p.min_separation {
                continue;
            }
            let Some(h) = self.refine_split(frame, coarse, half) else {
                continue;
            };
            // the refined lines compete on the criterion that proposed them
            let j = self.criterion(&h.line);
            if best.as_ref().is_none_or(|(bj, _, _)| j > *bj) {
                best = Some((j, h, self.locator));
            }
        }
        self.follows_knee = false;
        // the refined line's angle and sky side guide the ramp-end search, else the best split's
        let refined = best.as_ref().map(|(_, h, _)| (h.line, h.sky_point));
        let first = refined.or_else(|| splits.first().map(|c| (c.line, c.sky_point)));
        if let Some(k) = self.knee_near(frame, first, refined.is_some(), last) {
            return Ok(Some(k));
        }
        if best.is_none() {
            // nothing at the compared splits: the next ones, in order, until one refines
            for coarse in splits.iter().skip(compared) {
                if coarse.separation < self.p.min_separation {
                    continue;
                }
                let Some(h) = self.refine_split(frame, coarse, half) else {
                    continue;
                };
                let hint = Some((h.line, h.sky_point));
                if let Some(k) = self.knee_near(frame, hint, true, None) {
                    return Ok(Some(k));
                }
                if h.confidence >= self.p.fallback_min_confidence {
                    best = Some((0.0, h, self.locator));
                }
                break;
            }
        }
        // tracking goes on with the locator of the line kept
        let Some((_, h, locator)) = best else {
            return Ok(None);
        };
        self.locator = locator;
        Ok(Some(h).filter(|h| h.confidence >= self.p.min_confidence))
    }

    /// The ramp's end a whole search keeps ([`super::knee`]), sought from `first` (a line and a
    /// pixel on its sky side; `refined`: a refined line, so the ramp's end is not far below it),
    /// then from the last line, if that lies over a degree off `first`; `None` when the knee
    /// search is off or finds none. Sets whether the track follows a ramp's end.
    fn knee_near(
        &mut self,
        frame: &GrayImage,
        first: Option<(Line2, Point2<f64>)>,
        refined: bool,
        last: Option<(Line2, Point2<f64>)>,
    ) -> Option<Horizon> {
        if !self.p.knee {
            return None;
        }
        let far = |(l, _): &(Line2, Point2<f64>)| {
            first.is_none_or(|(f, _)| f.angle_to(l) > 1f64.to_radians())
        };
        let hints = first.into_iter().chain(last.filter(far));
        // a refined line is the sky's edge, or lies below it (on surf) or just above it (on the
        // ramp's steepening): the ramp's end is not far below it
        let deepest = refined.then_some(KNEE_BELOW_PX);
        for (line, sky) in hints {
            let k = self
                .knee
                .find(frame, &line, &sky, None, deepest, self.p.min_contrast)
                .filter(|k| self.keeps_knee(frame, k))
                .filter(|k| {
                    !refined || first.is_none_or(|(l, s)| depth_below(&l, &s, k) <= KNEE_BELOW_PX)
                });
            if k.is_some() {
                self.follows_knee = true;
                return k;
            }
        }
        None
    }

    /// The tracked step near the last line (`line`, sky side `sky`), within `half_px` of it: the
    /// ramp's end when the last whole search kept one, else [`RegionDetector::refine`].
    pub fn follow(
        &mut self,
        frame: &GrayImage,
        line: &Line2,
        sky: &Point2<f64>,
        half_px: i32,
    ) -> Option<Horizon> {
        if !self.follows_knee {
            return self.refine(frame, line, sky, half_px);
        }
        let h = self
            .knee
            .find(
                frame,
                line,
                sky,
                Some(half_px as f64),
                None,
                self.p.min_contrast,
            )
            .filter(|k| self.smooth_sky_over(frame, k));
        self.read = self.knee.read();
        h
    }

    /// Whether the sky over a ramp's end is smooth: the band 2-12 px above it scatters about a
    /// straight trend by no more than `min_contrast` ([`sky_scatter`]): a thermal sky's ramp is
    /// smooth up to its end, where a cloud's edge taken for one has a textured sky over it.
    fn smooth_sky_over(&self, frame: &GrayImage, k: &Horizon) -> bool {
        sky_scatter(frame, k).is_some_and(|s| s <= self.p.min_contrast as f64)
    }

    /// Whether a whole search keeps a ramp's end: confident enough and a smooth sky over it.
    fn keeps_knee(&self, frame: &GrayImage, k: &Horizon) -> bool {
        k.confidence >= self.p.min_confidence && self.smooth_sky_over(frame, k)
    }

    /// When the last whole search kept a ramp's end: the ramp-end search over the whole frame
    /// from `line` (sky side `sky`), with the whole search's confidence and smooth-sky checks;
    /// `None` when there is no such track or the search finds none (then search the frame).
    pub fn recheck_knee(
        &mut self,
        frame: &GrayImage,
        line: &Line2,
        sky: &Point2<f64>,
    ) -> Option<Horizon> {
        if !(self.p.knee && self.follows_knee) {
            return None;
        }
        let k = self
            .knee
            .find(frame, line, sky, None, None, self.p.min_contrast)
            .filter(|k| self.keeps_knee(frame, k));
        self.follows_knee = k.is_some();
        k
    }

    /// How far toward the sky beyond its band a tracked step may read, pixels.
    pub fn follow_reach_px(&self) -> f64 {
        if self.follows_knee {
            self.knee.reach_above_px()
        } else {
            0.0
        }
    }

    /// Stages 1-6 for the `count` best coarse splits, whatever their separation: the refined
    /// horizons, best first by the region criterion (for callers that verify a horizon by what
    /// lies below it, such as the runway search).
    pub fn candidates(
        &mut self,
        frame: &GrayImage,
        count: usize,
    ) -> Result<Vec<Horizon>, DetectError> {
        self.check(frame)?;
        let half = self.profile_half();
        let mut out: Vec<(f64, Horizon)> = Vec::new();
        for coarse in self.coarse_candidates(frame, count.max(1)) {
            if let Some(h) = self.refine_split(frame, &coarse, half) {
                let j = self.criterion(&h.line);
                let dup = out.iter().any(|(_, o)| {
                    (o.line.theta - h.line.theta).abs() < 0.02
                        && (o.line.rho - h.line.rho).abs() < 3.0
                });
                if !dup {
                    out.push((j, h));
                }
            }
        }
        out.sort_by(|a, b| b.0.total_cmp(&a.0));
        Ok(out.into_iter().map(|(_, h)| h).collect())
    }

    /// Stages 4-6 for one coarse split: from the cues' sky side, then from the other side (from
    /// the wrong side the sky's edge is not found), then in a band a fifth of the frame high (a
    /// faint horizon under a sky gradient, as in thermal images, may lie away from the split).
    fn refine_split(
        &mut self,
        frame: &GrayImage,
        coarse: &CoarseSplit,
        half: i32,
    ) -> Option<Horizon> {
        let other = coarse.sky_point
            - alight_geometry::attitude::toward_sky(&coarse.line, &coarse.sky_point) * 40.0;
        let chain = |det: &mut Self, locator| {
            det.locator = locator;
            det.refine(frame, &coarse.line, &coarse.sky_point, half)
                .or_else(|| det.refine(frame, &coarse.line, &other, half))
                .or_else(|| {
                    let wide = half.max(frame.height() as i32 / 5);
                    det.refine(frame, &coarse.line, &coarse.sky_point, wide)
                })
        };
        let step = chain(self, Locator::Step);
        if !self.p.sky_trend {
            return step;
        }
        // a line with a clear jump across it stands: the second locator is for a first step
        // that may lie on the sky's own gradient (and for none); a jump of 2.5 times the sky's
        // own scatter is well clear of the scatter's noise
        if let Some(a) = &step {
            if let (Some(ja), Some(sa)) = (sky_jump(frame, a), sky_scatter(frame, a)) {
                if ja >= 2.5 * sa {
                    return step;
                }
            }
        }
        let trend = chain(self, Locator::Trend);
        let (keep, locator) = match (step, trend) {
            (Some(a), Some(b)) => {
                if self.lower_with_as_smooth_a_sky(frame, &a, &b) {
                    (Some(b), Locator::Trend)
                } else {
                    (Some(a), Locator::Step)
                }
            }
            (Some(a), None) => (Some(a), Locator::Step),
            // with no first step at all, the trend's line must be as confident as a thermal
            // horizon's, above what lines on fog and bare ground reach
            (None, Some(b)) if b.confidence >= TREND_ALONE_CONFIDENCE => (Some(b), Locator::Trend),
            (None, _) => (None, Locator::Step),
        };
        self.locator = locator;
        keep
    }

    /// Whether `b` lies below `a` (toward the ground, more than a pixel, nearly parallel) with
    /// the sky above it as smooth as above `a` and `a` itself no real jump: then the sky reaches
    /// down to `b`, and `a` lay on the sky's own gradient. The smoothness is the scatter of the
    /// band 2-12 px above a line about a straight trend across it ([`sky_scatter`]); the jump,
    /// [`sky_jump`].
    fn lower_with_as_smooth_a_sky(&self, frame: &GrayImage, a: &Horizon, b: &Horizon) -> bool {
        if a.line.angle_to(&b.line) > 2f64.to_radians() {
            return false;
        }
        if depth_below(&a.line, &a.sky_point, b) <= 1.0 {
            return false;
        }
        // and no jump at `a` worth half the one at `b`: a haze band's top is a jump, however
        // smooth the band below it
        match (sky_jump(frame, a), sky_jump(frame, b)) {
            (Some(ja), Some(jb)) if ja < 0.5 * jb => {}
            _ => return false,
        }
        match (sky_scatter(frame, a), sky_scatter(frame, b)) {
            (Some(sa), Some(sb)) => sb <= 1.25 * sa + 0.3,
            _ => false,
        }
    }

    /// Stages 1-3: the best split of the shrunken frame, in full-resolution pixels.
    pub fn coarse(&mut self, frame: &GrayImage) -> Option<CoarseSplit> {
        self.coarse_candidates(frame, 1).into_iter().next()
    }

    /// Stages 1-3 keeping up to `count` splits, best first, each the best of its angle and at
    /// least 10 deg from the others: a frame can hold several strong boundaries (a sky gradient,
    /// a cloud bank, a coast), and the refinement decides among them.
    pub fn coarse_candidates(&mut self, frame: &GrayImage, count: usize) -> Vec<CoarseSplit> {
        let (sw, sh) = (self.sw, self.sh);
        if sw < 4 || sh < 4 {
            return vec![];
        }
        self.shrink(frame);
        // every angle, every split: each pixel's moments (1, x, g, x^2, g^2, x g: x its level,
        // g its gradient) into the bin of its distance along the angle's normal
        let diag = ((sw * sw + sh * sh) as f64).sqrt().ceil() as usize;
        let min_n = self.p.min_fraction * (sw * sh) as f64;
        let steps = (180.0 / self.p.theta_step_deg).round() as usize;
        let mut per_angle: Vec<Split> = (0..steps)
            .filter_map(|t| {
                let theta = (t as f64 * self.p.theta_step_deg).to_radians();
                self.best_split_at(theta, diag, min_n)
            })
            .collect();
        per_angle.sort_by(|x, y| y.0.total_cmp(&x.0));
        distinct_angles(per_angle, count)
            .iter()
            .map(|c| self.split(frame, c))
            .collect()
    }

    /// The frame shrunk by the coarse factor (box means) and its gradient magnitude (L1 of the
    /// central differences, replicated at the border), into `small` and `grad`.
    fn shrink(&mut self, frame: &GrayImage) {
        let (k, sw, sh) = (self.factor as usize, self.sw, self.sh);
        // 1. shrink
        let w = frame.width() as usize;
        let src = frame.as_raw();
        let inv = 1.0 / (k * k) as f32;
        for j in 0..sh {
            for i in 0..sw {
                let mut acc = 0u32;
                for y in j * k..(j + 1) * k {
                    acc += src[y * w + i * k..y * w + (i + 1) * k]
                        .iter()
                        .map(|&v| v as u32)
                        .sum::<u32>();
                }
                self.small[j * sw + i] = acc as f32 * inv;
            }
        }
        for j in 0..sh {
            for i in 0..sw {
                let at = |ii: usize, jj: usize| self.small[jj * sw + ii];
                let gx = at((i + 1).min(sw - 1), j) - at(i.saturating_sub(1), j);
                let gy = at(i, (j + 1).min(sh - 1)) - at(i, j.saturating_sub(1));
                self.grad[j * sw + i] = gx.abs() + gy.abs();
            }
        }
    }

    /// The best split of the shrunk frame across lines of normal angle `theta` (radians): the
    /// bins of each pixel's distance along the normal (`diag` the frame's diagonal), both sides
    /// holding `min_n` pixels at least.
    fn best_split_at(&mut self, theta: f64, diag: usize, min_n: f64) -> Option<Split> {
        let sw = self.sw;
        let nb = 2 * diag + 2;
        let (c, s) = (theta.cos(), theta.sin());
        self.bins.clear();
        self.bins.resize(nb, [0.0; 6]);
        self.column_offsets.clear();
        self.column_offsets.extend((0..sw).map(|i| i as f64 * c));
        let rows = self.small.chunks_exact(sw).zip(self.grad.chunks_exact(sw));
        for (j, (xs, gs)) in rows.enumerate() {
            let sj = j as f64 * s;
            for ((&x, &g), ci) in xs.iter().zip(gs).zip(&self.column_offsets) {
                // the distance plus `diag` is not negative: truncation is the floor
                let b = (ci + sj + diag as f64) as u32 as usize;
                let (x, g) = (x as f64, g as f64);
                let e = &mut self.bins[b];
                e[0] += 1.0;
                e[1] += x;
                e[2] += g;
                e[3] += x * x;
                e[4] += g * g;
                e[5] += x * g;
            }
        }
        let mut all = [0.0; 6];
        for e in &self.bins {
            for q in 0..6 {
                all[q] += e[q];
            }
        }
        let mut a = [0.0; 6];
        let mut best: Option<Split> = None;
        for (b, e) in self.bins.iter().enumerate() {
            for q in 0..6 {
                a[q] += e[q];
            }
            let bside: [f64; 6] = std::array::from_fn(|q| all[q] - a[q]);
            if a[0] < min_n || bside[0] < min_n {
                continue;
            }
            let j = score(&a) + score(&bside);
            let lam = largest(&a) + largest(&bside);
            let jj = 1.0 / (j + lam * lam + 1e-9);
            if best.is_none_or(|bb| jj > bb.0) {
                let rho = (b + 1) as f64 - diag as f64;
                best = Some((jj, theta, rho, a, bside));
            }
        }
        best
    }

    /// A scored split as a full-resolution line with its sky side.
    fn split(&self, frame: &GrayImage, split: &Split) -> CoarseSplit {
        let k = self.factor as usize;
        let (_, theta, rho_s, a, b) = *split;
        // 3. sky side, by three cues of a forward camera's sky: it is up in the frame (unless the
        // aircraft is past 90 deg of roll), smoother, and (by day) brighter; up counts most
        let (ma, mb) = (a[1] / a[0], b[1] / b[0]);
        let (ga, gb) = (a[2] / a[0], b[2] / b[0]);
        let (va, vb) = (
            (a[3] / a[0] - ma * ma).max(0.0),
            (b[3] / b[0] - mb * mb).max(0.0),
        );
        let separation = (ma - mb).abs() / (va + vb).sqrt().max(1.0);
        let ny = theta.sin(); // the low side (a) is up when the normal points down the image
        let mut vote = 1.5 * (ny / 0.3).clamp(-1.0, 1.0);
        vote += if (ga - gb).abs() > 0.25 * (ga + gb) / 2.0 {
            if ga < gb {
                1.0
            } else {
                -1.0
            }
        } else {
            0.0
        };
        vote += if ma > mb { 1.0 } else { -1.0 };
        let sky_is_low = vote > 0.0;
        // back to full resolution: small pixel i covers full pixels k i .. k i + k - 1
        let o = (k as f64 - 1.0) / 2.0;
        let line = Line2::new(k as f64 * rho_s + o * (theta.cos() + theta.sin()), theta);
        let n = line.normal();
        let c = Point2::new(frame.width() as f64 / 2.0, frame.height() as f64 / 2.0);
        let foot = c - n * line.signed_distance(&c);
        let sky_point = foot + n * if sky_is_low { -20.0 } else { 20.0 };
        CoarseSplit {
            line,
            sky_point,
            separation,
        }
    }

    /// The region criterion `J` of a full-resolution line on the shrunken frame of the last
    /// [`RegionDetector::coarse_candidates`] call (higher is a better split).
    fn criterion(&self, line: &Line2) -> f64 {
        let (k, sw, sh) = (self.factor as f64, self.sw, self.sh);
        let o = (k - 1.0) / 2.0;
        let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
        for j in 0..sh {
            for i in 0..sw {
                let p = Point2::new(k * i as f64 + o, k * j as f64 + o);
                let (x, g) = (self.small[j * sw + i] as f64, self.grad[j * sw + i] as f64);
                let side = if line.signed_distance(&p) < 0.0 {
                    &mut a
                } else {
                    &mut b
                };
                for (q, v) in [1.0, x, g, x * x, g * g, x * g].into_iter().enumerate() {
                    side[q] += v;
                }
            }
        }
        let min_n = self.p.min_fraction * (sw * sh) as f64;
        if a[0] < min_n || b[0] < min_n {
            return 0.0;
        }
        let lam = largest(&a) + largest(&b);
        1.0 / (score(&a) + score(&b) + lam * lam + 1e-9)
    }

    /// Stages 4-6 around a given line: the sky's edge at stations along `line`, within `half_px`
    /// across it. `None` when too few stations agree.
    pub fn refine(
        &mut self,
        frame: &GrayImage,
        line: &Line2,
        sky: &Point2<f64>,
        half_px: i32,
    ) -> Option<Horizon> {
        // The first pass may see the edge over only part of the line (the coarse angle can be off
        // by a degree or two, more where occluders bias the split), so it asks for half the
        // usual agreement; the second, around the corrected line, asks for all of it.
        self.read = None;
        let share = self.p.min_inlier_fraction;
        let (first, first_share) = self.refine_once(frame, line, sky, half_px, share / 2.0)?;
        let second = self
            .refine_once(frame, &first.line, sky, (half_px / 2).max(6), share)
            .map(|r| r.0);
        if first_share < share {
            return second;
        }
        Some(second.unwrap_or(first))
    }

    /// The sky's edge at each station of `st`, within `half` pixels across along `down`: the
    /// points, their contrast (gray levels) and the index of the station each came from.
    fn sky_edges(
        &mut self,
        frame: &GrayImage,
        st: &[Point2<f64>],
        down: &Vector2<f64>,
        half: i32,
    ) -> (Vec<Point2<f64>>, Vec<f32>, Vec<usize>) {
        let mut pts = Vec::with_capacity(st.len());
        let mut contrast = Vec::with_capacity(st.len());
        let mut station_of = Vec::with_capacity(st.len());
        for (i, p) in st.iter().enumerate() {
            let start = p - down * half as f64;
            if !self.sample_noted(frame, &(start + down * half as f64), down, half) {
                continue;
            }
            if let Some((k, c)) = self.locate() {
                pts.push(start + down * k);
                contrast.push(c);
                station_of.push(i);
            }
        }
        (pts, contrast, station_of)
    }

    /// The line most of `pts` agree on (RANSAC, `least` inliers at the fewest), refitted by
    /// total least squares on the points within the consensus's own spread (twice, while the
    /// band keeps them all): the fit and the indices of its points.
    fn consensus(&self, pts: &[Point2<f64>], least: f64) -> Option<(LineFit, Vec<usize>)> {
        let r = ransac_line(
            pts,
            &RansacParams {
                inlier_threshold_px: self.p.inlier_px,
                max_iterations: 200,
                confidence: 0.999,
                min_inliers: 5,
                seed: 7,
            },
        )
        .ok()??;
        if (r.inliers.len() as f64) < least {
            return None;
        }
        let mut fit = r.fit;
        let mut chosen = r.inliers;
        // how far the sky boundary itself strays from a straight line (a curved skyline, noise):
        // three robust standard deviations of the consensus residuals, within the set limits
        let mut res: Vec<f64> = chosen
            .iter()
            .map(|&i| fit.line.signed_distance(&pts[i]).abs())
            .collect();
        res.sort_by(f64::total_cmp);
        let spread = 3.0 * 1.4826 * res[res.len() / 2];
        let band_px = spread.clamp(self.p.inlier_px, self.p.fit_band_px);
        for _ in 0..2 {
            let band: Vec<usize> = (0..pts.len())
                .filter(|&i| fit.line.signed_distance(&pts[i]).abs() <= band_px)
                .collect();
            if band.len() < chosen.len() {
                break;
            }
            let band_pts: Vec<Point2<f64>> = band.iter().map(|&i| pts[i]).collect();
            fit = fit_line_tls(&band_pts).ok()?;
            chosen = band;
        }
        Some((fit, chosen))
    }

    fn refine_once(
        &mut self,
        frame: &GrayImage,
        line: &Line2,
        sky: &Point2<f64>,
        half: i32,
        min_share: f64,
    ) -> Option<(Horizon, f64)> {
        let to_sky = alight_geometry::attitude::toward_sky(line, sky);
        let down: Vector2<f64> = -to_sky;
        let st = stations(
            line,
            frame.width(),
            frame.height(),
            self.p.station_step_px,
            1.0,
        );
        if st.len() < 5 {
            return None;
        }
        let (pts, contrast, station_of) = self.sky_edges(frame, &st, &down, half);
        if (pts.len() as f64) < min_share * st.len() as f64 || pts.len() < 5 {
            return None;
        }
        let (mut fit, chosen) = self.consensus(&pts, min_share * st.len() as f64)?;
        let mut cs: Vec<f32> = chosen.iter().map(|&i| contrast[i]).collect();
        let mut inliers: Vec<Point2<f64>> = chosen.iter().map(|&i| pts[i]).collect();
        if self.p.trace_step_px > 0.0 {
            let mut at: Vec<Option<Point2<f64>>> = vec![None; st.len()];
            for &i in &chosen {
                at[station_of[i]] = Some(pts[i]);
            }
            if self.trace(frame, &st, &down, &mut at) {
                let traced: Vec<Point2<f64>> = at.into_iter().flatten().collect();
                if let Ok(f) = fit_line_tls(&traced) {
                    fit = f;
                    inliers = traced;
                }
            }
        }
        cs.sort_by(f32::total_cmp);
        let median_contrast = cs[cs.len() / 2] as f64;
        let share = inliers.len() as f64 / st.len() as f64;
        // agreement along the line, discounted when the edge is barely above the contrast floor
        let confidence = (share * (median_contrast / (3.0 * self.p.min_contrast as f64)).min(1.0))
            .clamp(0.0, 1.0);
        let n = fit.line.normal();
        let centre =
            inliers.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / inliers.len() as f64;
        let side = if n.dot(&to_sky) > 0.0 { 1.0 } else { -1.0 };
        Some((
            Horizon {
                line: fit.line,
                covariance: fit.covariance,
                sky_point: Point2::from(centre + n * side * 20.0),
                confidence,
                inliers,
                method: Method::Region,
            },
            share,
        ))
    }

    /// Follows the sky's edge out from the fitted stations (`at`, per station) to the stations
    /// beyond them and in the gaps between them, each profile centred where the last edge was,
    /// accepting an edge no more than `trace_step_px` from it: a curved skyline (a ridge, a
    /// hill) is then fitted whole, as a mask of the sky would be, while an island or a boat,
    /// whose flank leaves the horizon steeply, stops the trace. True when a station was added.
    fn trace(
        &mut self,
        frame: &GrayImage,
        st: &[Point2<f64>],
        down: &Vector2<f64>,
        at: &mut [Option<Point2<f64>>],
    ) -> bool {
        let half = (2.0 * self.p.trace_step_px).ceil() as i32 + 4;
        let mut added = false;
        let n = st.len();
        for backward in [false, true] {
            let mut last: Option<f64> = None;
            let mut misses = 0;
            for k in 0..n {
                let i = if backward { n - 1 - k } else { k };
                if let Some(p) = at[i] {
                    last = Some((p - st[i]).dot(down));
                    misses = 0;
                    continue;
                }
                let Some(off) = last else { continue };
                if misses >= 2 {
                    continue;
                }
                let centre = st[i] + down * off;
                let start = centre - down * half as f64;
                let found = self
                    .sample_noted(frame, &centre, down, half)
                    .then(|| self.locate())
                    .flatten()
                    .map(|(k, _)| start + down * k)
                    .filter(|q| ((q - st[i]).dot(down) - off).abs() <= self.p.trace_step_px);
                match found {
                    Some(q) => {
                        at[i] = Some(q);
                        last = Some((q - st[i]).dot(down));
                        misses = 0;
                        added = true;
                    }
                    None => misses += 1,
                }
            }
        }
        added
    }
}

/// Adds, for the band 2-12 px on the sky side (`up`, unit) of the station `p`, the sums
/// `(n, d, d^2, v, d v, v^2)` of the distance `d` and gray level `v` of its samples.
fn add_sky_band(frame: &GrayImage, p: &Point2<f64>, up: &Vector2<f64>, acc: &mut [f64; 6]) {
    for k in 2..=12 {
        let q = p + up * k as f64;
        if let Some(v) = bilinear(frame, q.x, q.y) {
            let (d, v) = (k as f64, v as f64);
            for (a, x) in acc.iter_mut().zip([1.0, d, d * d, v, d * v, v * v]) {
                *a += x;
            }
        }
    }
}

/// Scatter of the frame 2-12 px on the sky side of `h`'s line about a straight trend in the
/// distance from it (gray levels, RMS), at stations every 4 px; `None` without enough samples.
fn sky_scatter(frame: &GrayImage, h: &Horizon) -> Option<f64> {
    let up = h.sky_normal();
    let mut acc = [0.0; 6];
    for p in stations(&h.line, frame.width(), frame.height(), 4.0, 1.0) {
        add_sky_band(frame, &p, &up, &mut acc);
    }
    let [n, sd, sdd, sv, sdv, svv] = acc;
    if n < 50.0 {
        return None;
    }
    let (md, mv) = (sd / n, sv / n);
    let (var_d, cov, var_v) = (sdd / n - md * md, sdv / n - md * mv, svv / n - mv * mv);
    Some((var_v - cov * cov / var_d.max(1e-9)).max(0.0).sqrt())
}

/// The jump across `h`'s line: the mean, over stations, of the gray level 2-5 px on the ground
/// side less the sky's straight trend (fitted 2-12 px on the sky side) extrapolated there, in
/// absolute value.
fn sky_jump(frame: &GrayImage, h: &Horizon) -> Option<f64> {
    let up = h.sky_normal();
    let mut jumps = Vec::new();
    for p in stations(&h.line, frame.width(), frame.height(), 4.0, 1.0) {
        let mut acc = [0.0; 6];
        add_sky_band(frame, &p, &up, &mut acc);
        let [n, sd, sdd, sv, sdv, _] = acc;
        if n < 8.0 {
            continue;
        }
        let slope = (n * sdv - sd * sv) / (n * sdd - sd * sd);
        let icpt = (sv - slope * sd) / n;
        let (mut m, mut c) = (0.0, 0.0);
        for k in 2..=5 {
            let q = p - up * k as f64;
            if let Some(v) = bilinear(frame, q.x, q.y) {
                m += v as f64 - (icpt - slope * k as f64);
                c += 1.0;
            }
        }
        if c > 0.0 {
            jumps.push(m / c);
        }
    }
    if jumps.len() < 5 {
        return None;
    }
    Some((jumps.iter().sum::<f64>() / jumps.len() as f64).abs())
}

/// A scored split: (J, theta, rho in coarse pixels, sums of the low side, sums of the high side);
/// the sums are (count, I, g, I^2, g^2, I g).
type Split = (f64, f64, f64, [f64; 6], [f64; 6]);

/// Determinant of a side's 2x2 feature covariance.
fn score(s: &[f64; 6]) -> f64 {
    let m = cov(s);
    m.determinant().max(0.0)
}

fn largest(s: &[f64; 6]) -> f64 {
    let m = cov(s);
    let (a, b, d) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
    (a + d) / 2.0 + (((a - d) / 2.0).powi(2) + b * b).sqrt()
}

fn cov(s: &[f64; 6]) -> Matrix2<f64> {
    let n = s[0].max(1.0);
    let (mx, mg) = (s[1] / n, s[2] / n);
    Matrix2::new(
        s[3] / n - mx * mx,
        s[5] / n - mx * mg,
        s[5] / n - mx * mg,
        s[4] / n - mg * mg,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bright sky over dark ground, the boundary level on the left half and rising 0.4 px a
    /// column on the right: a ridge.
    fn ridge(x: f64) -> f64 {
        if x < 240.0 {
            250.0
        } else {
            250.0 - 0.4 * (x - 240.0)
        }
    }

    #[test]
    fn the_fit_follows_a_ridge_to_the_least_squares_line_of_the_whole_skyline() {
        let img = GrayImage::from_fn(480, 480, |x, y| {
            image::Luma([if (y as f64 + 0.5) < ridge(x as f64 + 0.5) {
                200
            } else {
                80
            }])
        });
        // the least-squares line of the boundary over every column, the independent truth
        let pts: Vec<Point2<f64>> = (0..480)
            .map(|x| Point2::new(x as f64 + 0.5, ridge(x as f64 + 0.5)))
            .collect();
        let truth = fit_line_tls(&pts).unwrap().line;
        let at = |l: &Line2, x: f64| (l.rho - x * l.theta.cos()) / l.theta.sin();
        let traced = RegionDetector::new(RegionParams::default(), 480, 480)
            .detect(&img)
            .unwrap()
            .expect("a horizon");
        for x in [0.0, 240.0, 479.0] {
            let e = at(&traced.line, x) - at(&truth, x);
            assert!(e.abs() < 1.5, "traced fit {e:.2} px off at x = {x}");
        }
        // without following, the fit keeps to one straight piece and misses the whole line
        let straight = RegionDetector::new(
            RegionParams {
                trace_step_px: 0.0,
                ..RegionParams::default()
            },
            480,
            480,
        )
        .detect(&img)
        .unwrap()
        .expect("a horizon");
        let worst = [0.0, 479.0]
            .iter()
            .map(|&x| (at(&straight.line, x) - at(&truth, x)).abs())
            .fold(0.0, f64::max);
        assert!(
            worst > 5.0,
            "the straight fit should miss the ridge: {worst:.2}"
        );
    }
}
