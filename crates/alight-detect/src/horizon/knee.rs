//! The end of a thermal sky's ramp: the horizon on profiles averaged along the line.
//!
//! A thermal sky brightens toward the horizon, steepest just above it (the line of sight's path
//! through the warm air near the sea lengthens as it nears the horizon); at the horizon the rise
//! stops and the sea runs on flat. One column's profile holds too little of that knee to place it
//! against sensor noise and surf, and its first step is the ramp's steepening, 1-4 px above the
//! knee. Averaged along the line over the frame's width the profile is clean: its derivative
//! climbs with the sky, peaks, and falls to nothing where the sea begins. [`KneeSearch::find`]:
//! 1. averages the frame along lines parallel to a hint line (the region method's), at angles
//!    within 3 deg of it every 0.5 deg and every 8th pixel along them: the line-aligned profiles
//!    (a Radon transform near the hint's angle);
//! 2. scans their smoothed derivative from the sky side for the sky's first end, with the
//!    polarity of the two regions the hint splits (a visible sky brightens toward the horizon
//!    too, but the ground under it is darker). The end is either a step under a flat sky, at a
//!    quarter of the profile's strongest, which is the region method's to place, so the search
//!    gives up; or a *ramp's end*: the sky's derivative 6-20 px above the peak has its sign, is
//!    steady (its scatter under 35% of it) and is 15% of the peak or more, the peak stands 1.8
//!    times over it and three robust standard deviations of the scatter clear of it, the
//!    derivative falls to a third within 5 px after it (the sea is flat), and no neighbouring
//!    angle has more there;
//! 3. again within half a degree of that angle, every 1/8 deg and every pixel along;
//! 4. places the knee where the sea's trend ends, read from the ground side: [`StepOnset`] on the
//!    reversed profile, since at a ramp's end the smooth side is the sea's (sought further
//!    toward the sea when the fit lies on its search's end, [`StepOnset::locate_reaching`]:
//!    the fit's end is not the ramp's); but at the
//!    profile's crest when it crests within a few pixels below and then falls (the sea just
//!    below the horizon darker than the sky there: `crest_below`);
//! 5. places it again on eight segments of the line and fits those that agree (4 or more, within
//!    2 px) by total least squares: the line, its covariance and its points.
//!
//! Tracking runs 2-5 within the tracker's band of the last line, within half a degree of it.
//! On a hazy or thermal horizon the knee can lie a few pixels below the derivative's peak; a
//! person's label may lie anywhere between the two, so the rule is the knee (where the sky
//! ends), not a compromise fitted to labels.

use super::profile::{parabola_peak, smoothed_derivative_into, StepOnset};
use super::{Horizon, Method};
use alight_geometry::fit::fit_line_tls;
use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Point2, Rotation2, Vector2};

/// Parameters of the knee search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KneeParams {
    /// Half-range of the angles tried about the hint over the whole frame, degrees.
    pub angle_half_deg: f64,
    /// Their step, degrees.
    pub coarse_step_deg: f64,
    /// Half-range of the angles tried about the last line when tracking, degrees.
    pub track_angle_half_deg: f64,
    /// Step of the angles about a coarse peak and when tracking, degrees.
    pub fine_step_deg: f64,
    /// The sky's trend above a peak is read from this far above it...
    pub sky_from_px: usize,
    /// ...to this far above it, pixels.
    pub sky_to_px: usize,
    /// Share of the peak the sky's trend must reach for the peak to end a ramp.
    pub min_ramp_share: f32,
    /// Largest scatter of the sky's derivative about its trend, as a share of the trend, for
    /// the trend to be a steady ramp.
    pub max_ramp_scatter: f32,
    /// Share of the profile's strongest peak a step under a flat sky needs (as
    /// [`super::profile::sky_edge`]'s first step).
    pub min_step_share: f32,
    /// How many times the sky's trend the peak must be.
    pub min_peak_over_sky: f32,
    /// How far the peak must stand over the sky's trend, in robust standard deviations of the
    /// trend's scatter (1.4826 times its median absolute deviation).
    pub min_peak_over_scatter: f32,
    /// The derivative must fall within this many pixels after the peak...
    pub fall_px: usize,
    /// ...to this share of the peak.
    pub max_fall_share: f32,
    /// Segments of the line on which the knee is placed again.
    pub segments: usize,
    /// Fewest segments that must agree.
    pub min_segments: usize,
    /// Largest distance of a segment's knee from the whole line's, pixels.
    pub segment_agree_px: f64,
    /// A crest this far below the knee or nearer, pixels, ends the ramp instead when the profile
    /// falls after it (see `crest_fall_share`); 0: no such check.
    pub crest_reach_px: usize,
    /// ...by this share of the ramp's rise over the 10 px above the crest, within 3 px.
    pub crest_fall_share: f32,
    /// How much further toward the sky than toward the ground a tracked search seeks the ramp's
    /// end, pixels. A track slips onto a surf line below the horizon, never above the sky's first
    /// end, so a band as wide below as above follows the surf when the horizon jumps up.
    pub track_up_px: usize,
}

impl Default for KneeParams {
    fn default() -> Self {
        KneeParams {
            angle_half_deg: 3.0,
            coarse_step_deg: 0.5,
            track_angle_half_deg: 0.5,
            fine_step_deg: 0.125,
            sky_from_px: 20,
            sky_to_px: 6,
            min_ramp_share: 0.15,
            max_ramp_scatter: 0.35,
            min_step_share: 0.25,
            min_peak_over_sky: 1.8,
            min_peak_over_scatter: 3.0,
            fall_px: 5,
            max_fall_share: 0.35,
            segments: 8,
            min_segments: 4,
            segment_agree_px: 2.0,
            crest_reach_px: 4,
            crest_fall_share: 0.3,
            track_up_px: 4,
        }
    }
}

/// A peak of the aligned derivative that ends a ramp.
#[derive(Clone, Copy, Debug)]
struct Peak {
    /// Index of the angle.
    angle: usize,
    /// Sample along the profile (1 px from `t0`).
    at: usize,
    /// The derivative there, times the sign, gray levels per pixel.
    value: f32,
    /// +1 when the ground side is brighter.
    sign: f32,
    /// Whether the sky's trend runs into it (a ramp's end), not a step under a flat sky.
    ramp: bool,
}

/// The knee search with its buffers.
pub struct KneeSearch {
    p: KneeParams,
    onset: StepOnset,
    profiles: Vec<Vec<f32>>,
    valid: Vec<(usize, usize)>,
    sum: Vec<f32>,
    count: Vec<i32>,
    deriv: Vec<Vec<f32>>,
    /// Stages 4-5's profile, its derivative and the profile reversed.
    window: Vec<f32>,
    window_deriv: Vec<f32>,
    reversed: Vec<f32>,
    read: Option<(f64, f64)>,
    /// The sign of the mean gray level below the hint less that above it (0: either).
    sign: f32,
    /// The smallest gray-level change across a horizon, of the last call.
    min_contrast: f32,
}

impl KneeSearch {
    /// A search with parameters `p`.
    pub fn new(p: KneeParams) -> Self {
        KneeSearch {
            p,
            onset: StepOnset::default(),
            profiles: Vec::new(),
            valid: Vec::new(),
            sum: Vec::new(),
            count: Vec::new(),
            deriv: Vec::new(),
            window: Vec::new(),
            window_deriv: Vec::new(),
            reversed: Vec::new(),
            read: None,
            sign: 0.0,
            min_contrast: 0.0,
        }
    }

    /// The lowest and highest `v` the last [`KneeSearch::find`] sampled at, pixels (a bilinear
    /// sample reads the row below its own too).
    pub fn read(&self) -> Option<(f64, f64)> {
        self.read
    }

    /// How far beyond the tracking band a tracked [`KneeSearch::find`] reads toward the sky
    /// (the sky's trend above the peak), pixels.
    pub fn reach_above_px(&self) -> f64 {
        (self.p.track_up_px + self.sky_reach()) as f64
    }

    /// How far above a peak its sky's trend is read, with a margin, pixels.
    fn sky_reach(&self) -> usize {
        self.p.sky_from_px + 4
    }

    /// The horizon at a ramp's end on the line-aligned profiles near `hint` (its sky side the
    /// side of `sky`): over the whole frame when `band_px` is `None` (down to `deepest_px` below
    /// the hint, if given), else within `band_px` of the hint (tracking). `min_contrast` (gray
    /// levels) is the region method's: a step under a flat sky must change by a sixth of it a
    /// pixel to end the sky, and the confidence is scaled by it as the region method's is.
    /// `None` when the sky's first end is no ramp's, or too few segments agree.
    pub fn find(
        &mut self,
        frame: &GrayImage,
        hint: &Line2,
        sky: &Point2<f64>,
        band_px: Option<f64>,
        deepest_px: Option<f64>,
        min_contrast: f32,
    ) -> Option<Horizon> {
        self.read = None;
        let (w, h) = (frame.width() as f64, frame.height() as f64);
        if w < 16.0 || h < 16.0 {
            return None;
        }
        let up = alight_geometry::attitude::toward_sky(hint, sky);
        let down = -up;
        let centre = Point2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0);
        let origin = centre - hint.normal() * hint.signed_distance(&centre);
        // the sky ends with the polarity of the two regions the hint splits: a visible sky also
        // brightens toward the horizon, but the ground below it is darker
        self.sign = polarity(frame, hint, &up);
        self.min_contrast = min_contrast;
        let (angles, t0, peak) = self.peak_along(frame, &origin, &down, band_px, deepest_px)?;
        let angle = self.refined_angle(&angles, &peak);
        let d = rotate(&down, angle);
        let e = Vector2::new(-d.y, d.x);
        let t_peak = t0 + peak.at as f64;
        let across = frame_span(frame, &origin, &e);
        // the whole line's knee, at full density across
        let knee = self.knee_on(frame, &origin, &d, across, t_peak, peak.sign)?;
        let points = self.segment_knees(frame, &origin, &d, across, &knee, peak.sign);
        if points.len() < self.p.min_segments {
            return None;
        }
        let fit = fit_line_tls(&points).ok()?;
        let share = points.len() as f64 / self.p.segments as f64;
        let confidence = share * (knee.3 as f64 / (3.0 * min_contrast as f64)).min(1.0);
        let mid = points.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / points.len() as f64;
        Some(Horizon {
            line: fit.line,
            covariance: fit.covariance,
            sky_point: Point2::from(mid - d * 20.0),
            confidence,
            inliers: points,
            method: Method::Region,
        })
    }

    /// The sky's first end along lines about `down` through `origin`: over the whole frame
    /// (coarse angles and every 8th pixel across, then fine about the coarse peak) when
    /// `band_px` is `None`, down to `deepest_px` below the hint if given, else within `band_px`
    /// of the hint. The angles searched (radians about `down`), the profiles' start `t0`
    /// (pixels along `down`) and the peak.
    fn peak_along(
        &mut self,
        frame: &GrayImage,
        origin: &Point2<f64>,
        down: &Vector2<f64>,
        band_px: Option<f64>,
        deepest_px: Option<f64>,
    ) -> Option<(Vec<f64>, f64, Peak)> {
        let above = self.sky_reach() as f64;
        let below = (self.p.fall_px + 8) as f64;
        let fine_step = self.p.fine_step_deg;
        let fine_around = |a: f64, half: f64| grid(a, half, fine_step);
        Some(match band_px {
            None => {
                // coarse: the whole frame, wide angles, every 8th pixel along the lines (the fine
                // pass confirms)
                let (lo, hi) = frame_span(frame, origin, down);
                let hi = deepest_px.map_or(hi, |b| hi.min(b + below));
                let t0 = lo.floor();
                let coarse = grid(0.0, self.p.angle_half_deg, self.p.coarse_step_deg);
                let n = (hi - t0) as usize + 1;
                self.profiles(frame, origin, down, &coarse, 8.0, t0, n);
                let c = self.first_end(None)?;
                // fine: about the coarse angle, every pixel along, near the coarse peak
                let t_c = t0 + c.at as f64;
                let t0 = (t_c - above - 4.0).floor();
                let fine = fine_around(coarse[c.angle], self.p.coarse_step_deg);
                let n = (above + 4.0 + below + 4.0) as usize;
                self.profiles(frame, origin, down, &fine, 1.0, t0, n);
                let at = (t_c - t0).round() as usize;
                let f = self.first_end(Some((at.saturating_sub(2), at + 3)))?;
                (fine, t0, f)
            }
            Some(b) => {
                let up = b + self.p.track_up_px as f64;
                let t0 = (-up - above).floor();
                let n = (up + above + b + below) as usize + 1;
                let fine = fine_around(0.0, self.p.track_angle_half_deg);
                self.profiles(frame, origin, down, &fine, 2.0, t0, n);
                let at = (-t0) as usize;
                let f =
                    self.first_end(Some((at.saturating_sub(up as usize), at + b as usize + 1)))?;
                (fine, t0, f)
            }
        })
    }

    /// The peak's angle between the grid's, by a parabola through its value at its neighbours,
    /// radians about `down`.
    fn refined_angle(&self, angles: &[f64], peak: &Peak) -> f64 {
        let at_angle = |k: usize| {
            let (a0, a1) = self.valid[k];
            let (lo, hi) = (peak.at.saturating_sub(1).max(a0), (peak.at + 2).min(a1));
            (lo..hi)
                .map(|i| peak.sign * self.deriv[k][i])
                .fold(f32::MIN, f32::max) as f64
        };
        let mut angle = angles[peak.angle];
        if peak.angle > 0 && peak.angle + 1 < angles.len() {
            let (a, b, c) = (
                at_angle(peak.angle - 1),
                peak.value as f64,
                at_angle(peak.angle + 1),
            );
            angle += parabola_peak(a, b, c) * self.p.fine_step_deg.to_radians();
        }
        angle
    }

    /// The knee on each of the line's segments across `across` (pixels along the line) that
    /// agrees with the whole line's `knee`: image points.
    fn segment_knees(
        &mut self,
        frame: &GrayImage,
        origin: &Point2<f64>,
        d: &Vector2<f64>,
        (s_lo, s_hi): (f64, f64),
        knee: &(f64, f64, f32, f32, f64),
        sign: f32,
    ) -> Vec<Point2<f64>> {
        let e = Vector2::new(-d.y, d.x);
        let seg_len = (s_hi - s_lo) / self.p.segments as f64;
        let mut points = Vec::new();
        for i in 0..self.p.segments {
            let (a, b) = (s_lo + i as f64 * seg_len, s_lo + (i + 1) as f64 * seg_len);
            if let Some(ks) = self.knee_on(frame, origin, d, (a, b), knee.4, sign) {
                // a segment shows the knee when its peak is half the whole line's or more
                if (ks.0 - knee.0).abs() <= self.p.segment_agree_px && ks.2 >= 0.5 * knee.2 {
                    points.push(origin + e * ks.1 + d * ks.0);
                }
            }
        }
        points
    }

    /// Stage 1: the aligned profiles and their derivatives for `angles` (radians about `down`),
    /// `n` samples from `t0` along each, lines sampled every `s_step` pixels across.
    #[allow(clippy::too_many_arguments)]
    fn profiles(
        &mut self,
        frame: &GrayImage,
        origin: &Point2<f64>,
        down: &Vector2<f64>,
        angles: &[f64],
        s_step: f64,
        t0: f64,
        n: usize,
    ) {
        let (w, h) = (frame.width() as f64, frame.height() as f64);
        self.profiles.resize(angles.len(), Vec::new());
        self.deriv.resize(angles.len(), Vec::new());
        self.valid.clear();
        for (k, &a) in angles.iter().enumerate() {
            let d = rotate(down, a);
            // the lines cross the frame within its half-diagonal of the origin
            let r = 0.5 * (w * w + h * h).sqrt() + (origin - Point2::new(w / 2.0, h / 2.0)).norm();
            let mut prof = std::mem::take(&mut self.profiles[k]);
            let run = self.aligned(frame, origin, &d, (-r, r, s_step), t0, n, &mut prof);
            self.profiles[k] = prof;
            let mut der = std::mem::take(&mut self.deriv[k]);
            der.clear();
            der.resize(n, 0.0);
            if run.1 > run.0 {
                smoothed_derivative_into(&self.profiles[k][run.0..run.1], &mut der[run.0..run.1]);
            }
            self.deriv[k] = der;
            self.valid.push(run);
        }
    }

    /// The mean of the frame along lines `origin + s e + (t0 + i) d` (`e` = `d` turned a right
    /// angle) for `s` over `s_range` (lo, hi, step) and `i` in `0..n`, into `out`; returns the
    /// run of `i` whose lines lie in the frame over at least 60% of the longest.
    #[allow(clippy::too_many_arguments)]
    fn aligned(
        &mut self,
        frame: &GrayImage,
        origin: &Point2<f64>,
        d: &Vector2<f64>,
        (s_lo, s_hi, s_step): (f64, f64, f64),
        t0: f64,
        n: usize,
        out: &mut Vec<f32>,
    ) -> (usize, usize) {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        // samples keep within [0, w-2] x [0, h-2], so that the bilinear's second column and row
        // are in the frame without a check (the last column and row are left out)
        let (wf, hf) = ((w - 2) as f64, (h - 2) as f64);
        let raw = frame.as_raw();
        let e = Vector2::new(-d.y, d.x);
        self.sum.clear();
        self.sum.resize(n, 0.0);
        self.count.clear();
        self.count.resize(n + 1, 0);
        let mut s = s_lo;
        let (mut rlo, mut rhi) = (f64::MAX, f64::MIN);
        while s <= s_hi {
            let b = origin + e * s + d * t0;
            if let Some((i0, i1)) = samples_inside(&b, d, n, (wf, hf)) {
                add_line(&mut self.sum[i0..=i1], raw, w, &(b + d * i0 as f64), d);
                // the samples per line, as a difference: +1 from i0, -1 after i1
                self.count[i0] += 1;
                self.count[i1 + 1] -= 1;
                for i in [i0, i1] {
                    let y = b.y + i as f64 * d.y;
                    rlo = rlo.min(y);
                    rhi = rhi.max(y);
                }
            }
            s += s_step;
        }
        if rhi >= rlo {
            self.read = Some(
                self.read
                    .map_or((rlo, rhi), |(l, hh)| (l.min(rlo), hh.max(rhi))),
            );
        }
        self.means(n, out)
    }

    /// The means of the lines' sums into `out` (0 where no line reached), and the run of samples
    /// that at least 60% of the most lines reached.
    fn means(&mut self, n: usize, out: &mut Vec<f32>) -> (usize, usize) {
        let mut run = 0;
        for c in self.count.iter_mut() {
            run += *c;
            *c = run;
        }
        self.count.truncate(n);
        out.clear();
        out.extend(
            self.sum
                .iter()
                .zip(&self.count)
                .map(|(&s, &c)| if c > 0 { s / c as f32 } else { 0.0 }),
        );
        let most = self.count.iter().copied().max().unwrap_or(0);
        let enough = |c: i32| c > 0 && c as f64 >= 0.6 * most as f64;
        let a = self.count.iter().position(|&c| enough(c)).unwrap_or(n);
        let b = self
            .count
            .iter()
            .rposition(|&c| enough(c))
            .map_or(a, |b| b + 1);
        (a, b.max(a))
    }

    /// Stage 2: the first peak from the sky side (within `band`, sample indices, if given) that
    /// ends the sky, on any angle, with the polarity of the two regions the hint splits, when it
    /// is a ramp's end. The sky's
    /// first end may instead be a step under a flat sky (a quarter of the profile's strongest
    /// or more, and `min_contrast / 6` per pixel): then `None`, since a step is the region
    /// method's to place and anything below it is not the sky's end.
    fn first_end(&self, band: Option<(usize, usize)>) -> Option<Peak> {
        let p = &self.p;
        let mut best: Option<Peak> = None;
        let mut window = Vec::with_capacity(p.sky_from_px);
        let mut sorted = Vec::with_capacity(p.sky_from_px);
        for (k, der) in self.deriv.iter().enumerate() {
            let (a0, a1) = self.valid[k];
            let (lo, hi) = band.map_or((a0, a1), |(b0, b1)| (b0.max(a0), b1.min(a1)));
            let first = lo.max(a0 + p.sky_from_px + 2);
            let last = hi.min(a1.saturating_sub(p.fall_px + 3));
            let strongest = |sign: f32| der[a0..a1].iter().map(|v| sign * v).fold(0.0f32, f32::max);
            let strongest = [strongest(1.0), strongest(-1.0)];
            for i in first..last {
                if best.is_some_and(|b| b.at < i) {
                    break;
                }
                for (si, sign) in [1.0f32, -1.0].into_iter().enumerate() {
                    if sign * self.sign < 0.0 {
                        continue;
                    }
                    let x = sign * der[i];
                    if !(x > 0.0 && x >= sign * der[i - 1] && x > sign * der[i + 1]) {
                        continue;
                    }
                    window.clear();
                    window.extend((i - p.sky_from_px..=i - p.sky_to_px).map(|j| sign * der[j]));
                    // the trend's level, and its scatter about a straight trend (a ramp
                    // steepens toward its end)
                    let line = straight(&window);
                    sorted.clear();
                    sorted.extend_from_slice(&window);
                    let base = median(&mut sorted);
                    for (j, v) in window.iter_mut().enumerate() {
                        *v = (*v - (line.0 + line.1 * j as f32)).abs();
                    }
                    let scatter = median(&mut window) + 0.05;
                    // a ramp: the sky's own steady rise, a good share of the peak
                    let ramp = base > 0.0
                        && base >= p.min_ramp_share * x
                        && scatter <= p.max_ramp_scatter * base;
                    let stands = x >= p.min_peak_over_sky * base.max(0.0)
                        && x - base > (p.min_peak_over_scatter * 1.4826 * scatter).max(0.3)
                        && (ramp
                            || (x >= p.min_step_share * strongest[si]
                                && x >= self.min_contrast / 6.0));
                    let falls = (i..=i + p.fall_px)
                        .map(|j| sign * der[j])
                        .fold(f32::MAX, f32::min)
                        <= p.max_fall_share * x;
                    // a ramp ends where the derivative falls; any step that stands ends the sky
                    if !(stands && (falls || !ramp)) {
                        continue;
                    }
                    // no neighbouring angle has more there: this is the line's own angle
                    let beaten = [k.wrapping_sub(1), k + 1].iter().any(|&kk| {
                        kk < self.deriv.len()
                            && (i - 1..=i + 1).any(|j| {
                                let (b0, b1) = self.valid[kk];
                                (b0..b1).contains(&j) && sign * self.deriv[kk][j] > x
                            })
                    });
                    if beaten {
                        continue;
                    }
                    let better = best.is_none_or(|b| i < b.at || (i == b.at && x > b.value));
                    if better {
                        best = Some(Peak {
                            angle: k,
                            at: i,
                            value: x,
                            sign,
                            ramp,
                        });
                    }
                }
            }
        }
        // a step first is the region method's to place
        best.filter(|b| b.ramp)
    }

    /// Stages 4-5 on the lines `origin + s e + t d` for `s` in `s_range`, the derivative's peak
    /// (of `sign`) within 3 px of `t_near`: the knee's `t`, the middle `s`, the derivative's
    /// peak (times the sign), the rise over the 10 px before the knee (gray levels), and the
    /// peak's `t`.
    #[allow(clippy::too_many_arguments)]
    fn knee_on(
        &mut self,
        frame: &GrayImage,
        origin: &Point2<f64>,
        d: &Vector2<f64>,
        (s_lo, s_hi): (f64, f64),
        t_near: f64,
        sign: f32,
    ) -> Option<(f64, f64, f32, f32, f64)> {
        const HALF: usize = 16;
        let t0 = t_near.round() - HALF as f64;
        let n = 2 * HALF + 1;
        let mut prof = std::mem::take(&mut self.window);
        let (a0, a1) = self.aligned(frame, origin, d, (s_lo, s_hi, 1.0), t0, n, &mut prof);
        self.window = prof;
        if a0 > 2 || a1 < n - 2 {
            return None;
        }
        let (prof, der, rev) = (&self.window, &mut self.window_deriv, &mut self.reversed);
        der.clear();
        der.resize(n, 0.0);
        smoothed_derivative_into(prof, der);
        let r = 3;
        let (lo, hi) = (HALF - r, HALF + r);
        let (mut at, mut best) = (HALF, f32::MIN);
        for (i, &v) in der.iter().enumerate().take(hi + 1).skip(lo) {
            if sign * v > best {
                (at, best) = (i, sign * v);
            }
        }
        if best <= 0.0 || at == lo || at == hi {
            return None;
        }
        let v = |i: usize| (sign * der[i]) as f64;
        let peak = at as f64 + parabola_peak(v(at - 1), v(at), v(at + 1));
        // a ramp's end is read from the ground side: reversed, the sea's trend comes first
        rev.clear();
        rev.extend(prof.iter().rev());
        let pos = self
            .onset
            .locate_reaching(rev, (n - 1) as f64 - peak)
            .map_or(peak, |(s0, _)| (n - 1) as f64 - s0);
        let pos = crest_below(
            prof,
            pos,
            sign,
            self.p.crest_reach_px,
            self.p.crest_fall_share,
        )
        .unwrap_or(pos);
        let k = pos.round().clamp(10.0, (n - 3) as f64) as usize;
        let rise = sign * (prof[k + 2] - prof[k - 10]);
        Some((t0 + pos, (s_lo + s_hi) / 2.0, best, rise, t0 + peak))
    }
}

/// The crest of the profile `p` (times `sign`) within `reach` samples below the knee `pos`, when
/// the profile falls after it by `share` of its rise over the 10 samples above it, within 3: the
/// ramp's end, sub-sample by a parabola. A thermal sky brightens up to the horizon;
/// where the sea just below it is darker than the sky there (its grazing reflection of that sky
/// fading as its own emission grows), the profile peaks at the horizon and falls into the sea,
/// and the sea's trend read from the ground side may end on the far side of the crest.
fn crest_below(p: &[f32], pos: f64, sign: f32, reach: usize, share: f32) -> Option<f64> {
    if reach == 0 {
        return None;
    }
    let from = pos.floor().max(10.0) as usize;
    let to = (pos.floor() as usize + reach).min(p.len().checked_sub(4)?);
    if from >= to {
        return None;
    }
    let v = |i: usize| sign * p[i];
    let c = (from..=to).max_by(|&a, &b| v(a).total_cmp(&v(b)))?;
    // at either end of the reach the profile rises on (or the knee is past the crest)
    if c == from || c == to {
        return None;
    }
    let rise = v(c) - v(c - 10);
    let fall = v(c) - (c + 1..=c + 3).map(v).fold(f32::MAX, f32::min);
    if rise <= 0.0 || fall < share * rise {
        return None;
    }
    Some(c as f64 + parabola_peak(v(c - 1) as f64, v(c) as f64, v(c + 1) as f64))
}

/// The sign of the mean gray level of the frame below `line` (away from `up`) less that above
/// it, on a grid every 8 px: the two regions', so that a hint along a bright surf line, or along
/// either edge of it, reads the sea's polarity against the sky.
fn polarity(frame: &GrayImage, line: &Line2, up: &Vector2<f64>) -> f32 {
    let (mut below, mut above) = ((0.0f64, 0u32), (0.0f64, 0u32));
    let side = line.normal().dot(up);
    for y in (0..frame.height()).step_by(8) {
        for x in (0..frame.width()).step_by(8) {
            let v = frame.get_pixel(x, y)[0] as f64;
            let d = line.signed_distance(&Point2::new(x as f64, y as f64)) * side;
            let acc = if d > 0.0 { &mut above } else { &mut below };
            acc.0 += v;
            acc.1 += 1;
        }
    }
    if below.1 == 0 || above.1 == 0 {
        return 0.0;
    }
    let diff = below.0 / below.1 as f64 - above.0 / above.1 as f64;
    if diff > 0.0 {
        1.0
    } else if diff < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Angles `centre +- half` every `step` degrees, radians.
fn grid(centre: f64, half: f64, step: f64) -> Vec<f64> {
    let k = (half / step).round() as i32;
    (-k..=k)
        .map(|i| centre + (i as f64 * step).to_radians())
        .collect()
}

/// The samples `i` in `0..n` of the line `b + i d` inside `[0, max.0] x [0, max.1]` (pixels),
/// one interval per axis, rounded a sample inward so that every read is inside; `None` when
/// the line misses or the interval holds no whole sample.
fn samples_inside(
    b: &Point2<f64>,
    d: &Vector2<f64>,
    n: usize,
    (wf, hf): (f64, f64),
) -> Option<(usize, usize)> {
    let (mut lo, mut hi) = (0.0f64, (n - 1) as f64);
    for (p, dv, max) in [(b.x, d.x, wf), (b.y, d.y, hf)] {
        if dv.abs() < 1e-12 {
            if !(0.0..=max).contains(&p) {
                hi = -1.0;
            }
        } else {
            let (x0, x1) = ((0.0 - p) / dv, (max - p) / dv);
            lo = lo.max(x0.min(x1));
            hi = hi.min(x0.max(x1));
        }
    }
    if hi < lo {
        return None;
    }
    let (i0, i1) = (
        (lo + 1e-9).ceil() as usize,
        ((hi - 1e-9).floor() as usize).min(n - 1),
    );
    (i1 >= i0).then_some((i0, i1))
}

/// Adds the frame's bilinear samples at `start + k d` (pixels, inside the frame less its last
/// column and row) to `sum[k]`; `raw` is the frame's pixels, `w` wide.
fn add_line(sum: &mut [f32], raw: &[u8], w: usize, start: &Point2<f64>, d: &Vector2<f64>) {
    let (mut x, mut y) = (start.x as f32, start.y as f32);
    let (dx, dy) = (d.x as f32, d.y as f32);
    for acc in sum {
        // x, y >= 0 (to rounding: the interval is inward), so `as` floors
        let (xi, yi) = (x.max(0.0) as usize, y.max(0.0) as usize);
        let (fx, fy) = (x - xi as f32, y - yi as f32);
        // (the interval keeps k + w + 1 in the frame; the clamp only absorbs the f32 steps'
        // rounding)
        let k = (yi * w + xi).min(raw.len() - w - 2);
        let (a, bb, c, dd) = (
            raw[k] as f32,
            raw[k + 1] as f32,
            raw[k + w] as f32,
            raw[k + w + 1] as f32,
        );
        let top = a + (bb - a) * fx;
        let bot = c + (dd - c) * fx;
        *acc += top + (bot - top) * fy;
        x += dx;
        y += dy;
    }
}

/// The frame's extent along `v` from `origin`: the least and greatest projection of its corner
/// pixels, pixels.
fn frame_span(frame: &GrayImage, origin: &Point2<f64>, v: &Vector2<f64>) -> (f64, f64) {
    let (w, h) = (frame.width() as f64, frame.height() as f64);
    let corners = [
        Point2::new(0.0, 0.0),
        Point2::new(w - 1.0, 0.0),
        Point2::new(0.0, h - 1.0),
        Point2::new(w - 1.0, h - 1.0),
    ];
    corners.iter().fold((f64::MAX, f64::MIN), |(lo, hi), c| {
        let x = (c - origin).dot(v);
        (lo.min(x), hi.max(x))
    })
}

/// `v` turned by `a` radians.
fn rotate(v: &Vector2<f64>, a: f64) -> Vector2<f64> {
    Rotation2::new(a) * v
}

/// The least-squares line `(a, b)`, `v[j] ~ a + b j`.
fn straight(v: &[f32]) -> (f32, f32) {
    let n = v.len() as f32;
    let mj = (n - 1.0) / 2.0;
    let mv = v.iter().sum::<f32>() / n;
    let (mut sjv, mut sjj) = (0.0, 0.0);
    for (j, &x) in v.iter().enumerate() {
        let dj = j as f32 - mj;
        sjv += dj * (x - mv);
        sjj += dj * dj;
    }
    let b = if sjj > 0.0 { sjv / sjj } else { 0.0 };
    (mv - b * mj, b)
}

/// The median of `v` (reordered; 0 for none).
fn median(v: &mut [f32]) -> f32 {
    alight_geometry::stats::median(v).unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame whose gray level depends only on the signed distance `t` (pixels, positive toward
    /// the ground) from the line through `(w/2, v_mid)` tilted `tilt_deg`, as `scene(t)` seen
    /// through a Gaussian blur of `sigma` px and averaged over the pixel, by quadrature; plus
    /// Gaussian noise of `noise` gray levels from a fixed seed.
    fn frame(
        w: u32,
        h: u32,
        v_mid: f64,
        tilt_deg: f64,
        scene: impl Fn(f64) -> f64,
        noise: f64,
    ) -> (GrayImage, Line2) {
        let (s, c) = tilt_deg.to_radians().sin_cos();
        // normal pointing down the frame
        let n = Vector2::new(-s, c);
        let p = Point2::new(w as f64 / 2.0, v_mid);
        let line = Line2::from_normal_point(n, p);
        let sigma = 0.8;
        let blurred = |t: f64| {
            let (mut acc, mut wsum) = (0.0, 0.0);
            for a in 0..8 {
                let x = t - 0.5 + (a as f64 + 0.5) / 8.0;
                for b in -24..=24 {
                    let d = b as f64 * sigma / 8.0;
                    let wt = (-0.5 * (d / sigma).powi(2)).exp();
                    acc += wt * scene(x + d);
                    wsum += wt;
                }
            }
            acc / wsum
        };
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut gauss = move || {
            let mut u = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = (u().max(1e-12), u());
            (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
        };
        let img = GrayImage::from_fn(w, h, |x, y| {
            let t = line.signed_distance(&Point2::new(x as f64, y as f64));
            let v = blurred(t) + noise * gauss();
            image::Luma([v.round().clamp(0.0, 255.0) as u8])
        });
        (img, line)
    }

    /// A thermal sky rising 0.5 levels a pixel far above the horizon and steepening to 2 at it
    /// (`150 - 0.5 d - 3.75 (1 - exp(-d / 2.5))` at `d` px above, as the infrared sequence's
    /// skies do), a flat sea beyond, and a surf line 20 levels bright 25-28 px below.
    fn thermal(t: f64) -> f64 {
        if t < 0.0 {
            let d = -t;
            150.0 - 0.5 * d - 3.75 * (1.0 - (-d / 2.5).exp())
        } else if (25.0..28.0).contains(&t) {
            170.0
        } else {
            150.0
        }
    }

    /// The mean of `a - b` down the frame over its columns, pixels (negative: `a` is above).
    fn mean_offset(a: &Line2, b: &Line2, w: u32) -> f64 {
        (0..w)
            .step_by(8)
            .map(|u| a.v_at(u as f64).unwrap() - b.v_at(u as f64).unwrap())
            .sum::<f64>()
            / (w as f64 / 8.0).ceil()
    }

    #[test]
    fn a_thermal_skys_ramp_end_is_found_within_a_pixel_above_the_surf() {
        // the onset read from the ground side takes the ramp's last, steepest pixel for part of
        // a step: it lies up to a pixel above a pure knee (measured 0.70 px here, 0.07-0.57 px
        // in the tracking test), where the infrared sequence's labels lie too
        let (w, h) = (384, 288);
        let (img, truth) = frame(w, h, 120.3, 1.5, thermal, 1.5);
        let mut k = KneeSearch::new(KneeParams::default());
        // hinted by a line along the surf, 1 deg off: where the region method may land
        let surf = Line2::new(truth.rho + 26.0, truth.theta + 1f64.to_radians());
        let sky = Point2::new(w as f64 / 2.0, 10.0);
        let got = k
            .find(&img, &surf, &sky, None, None, 6.0)
            .expect("the ramp's end");
        let e = mean_offset(&got.line, &truth, w);
        assert!((-1.0..0.3).contains(&e), "mean offset {e:.2} px");
        // measured 0.017 deg
        assert!(got.line.angle_to(&truth).to_degrees() < 0.1);
        assert!(
            got.inliers.len() >= 6,
            "{} segments agree",
            got.inliers.len()
        );
        assert!(got.confidence > 0.4, "confidence {:.2}", got.confidence);
        // the sky point is on the sky side
        assert!(got.line.signed_distance(&got.sky_point) * got.line.signed_distance(&sky) > 0.0);
    }

    #[test]
    fn where_the_sea_below_the_horizon_is_darker_than_the_sky_the_crest_ends_the_ramp() {
        // the thermal sky up to the horizon, then a sea 6 levels darker, reached within ~3 px as
        // its grazing reflection of the horizon's sky fades (as in the infrared sequence's
        // frames with a bright band along the horizon), and the surf below
        let banded = |t: f64| {
            if t < 0.0 || (25.0..28.0).contains(&t) {
                thermal(t)
            } else {
                150.0 - 6.0 * (1.0 - (-t / 1.2).exp())
            }
        };
        let (w, h) = (384, 288);
        let (img, truth) = frame(w, h, 120.3, 1.5, banded, 1.5);
        let sky = Point2::new(w as f64 / 2.0, 10.0);
        let surf = Line2::new(truth.rho + 26.0, truth.theta + 1f64.to_radians());
        let offset = |p: KneeParams| {
            let got = KneeSearch::new(p)
                .find(&img, &surf, &sky, None, None, 6.0)
                .expect("the ramp's end");
            mean_offset(&got.line, &truth, w)
        };
        // measured -0.27 px
        let e = offset(KneeParams::default());
        assert!((-0.5..0.5).contains(&e), "mean offset {e:.2} px");
        // the sea's trend read from the ground side ends beyond the crest, up the sky's ramp
        // (measured -0.95 px; 1-2 px on the sequence's banded frames)
        let beyond = offset(KneeParams {
            crest_reach_px: 0,
            ..KneeParams::default()
        });
        assert!(
            beyond < e - 0.5,
            "without the crest {beyond:.2} px, with {e:.2}"
        );
    }

    #[test]
    fn tracking_holds_the_ramp_end_from_a_line_a_few_pixels_off() {
        let (w, h) = (384, 288);
        let (img, truth) = frame(w, h, 140.0, -2.0, thermal, 1.5);
        let mut k = KneeSearch::new(KneeParams::default());
        let sky = Point2::new(w as f64 / 2.0, 10.0);
        for off in [-4.0, 3.0] {
            let last = Line2::new(truth.rho + off, truth.theta);
            let got = k
                .find(&img, &last, &sky, Some(10.0), None, 6.0)
                .expect("tracked");
            let e = mean_offset(&got.line, &truth, w);
            assert!(
                (-1.0..0.3).contains(&e),
                "from {off} px: mean offset {e:.2} px"
            );
            let (lo, hi) = k.read().unwrap();
            let v = truth.v_at(w as f64 / 2.0).unwrap();
            assert!(
                lo > v - 50.0 && hi < v + 40.0,
                "read {lo:.0}..{hi:.0} about {v:.0}"
            );
        }
    }

    #[test]
    fn a_track_that_slipped_onto_surf_below_the_band_comes_back_up_to_the_horizon() {
        // the horizon 11 px above the last line, which lay along a surf line: the band of 10 px
        // about it does not hold the ramp's end, the band reaching 4 px further up does
        let surfy = |t: f64| {
            if (11.0..13.0).contains(&t) {
                170.0
            } else {
                thermal(t)
            }
        };
        let (w, h) = (384, 288);
        let (img, truth) = frame(w, h, 130.0, 0.8, surfy, 1.5);
        let sky = Point2::new(w as f64 / 2.0, 10.0);
        let last = Line2::new(truth.rho + 11.0, truth.theta);
        let got = KneeSearch::new(KneeParams::default())
            .find(&img, &last, &sky, Some(10.0), None, 6.0)
            .expect("the ramp's end");
        let e = mean_offset(&got.line, &truth, w);
        assert!((-1.0..0.3).contains(&e), "mean offset {e:.2} px");
        let level = KneeSearch::new(KneeParams {
            track_up_px: 0,
            ..KneeParams::default()
        })
        .find(&img, &last, &sky, Some(10.0), None, 6.0);
        assert!(
            level.is_none_or(|k| mean_offset(&k.line, &truth, w) > 5.0),
            "a band as far up as down reaches the horizon"
        );
    }

    #[test]
    fn a_flat_skys_step_fog_or_a_ramp_against_the_regions_polarity_is_left_alone() {
        let (w, h) = (384, 288);
        let sky = Point2::new(w as f64 / 2.0, 10.0);
        let mut k = KneeSearch::new(KneeParams::default());
        // a visible sea horizon: a flat bright sky over a darker sea
        let step = |t: f64| if t < 0.0 { 200.0 } else { 90.0 };
        let (img, truth) = frame(w, h, 130.0, 0.5, step, 1.5);
        assert!(k.find(&img, &truth, &sky, None, None, 6.0).is_none());
        // fog: a sky gradient all the way down
        let fog = |t: f64| 140.0 + 0.4 * t;
        let (img, truth) = frame(w, h, 130.0, 0.5, fog, 1.5);
        assert!(k.find(&img, &truth, &sky, None, None, 6.0).is_none());
        // a visible sky brightening into a haze band that ends 15 px lower on dark ground: the
        // sky's rise ends as a thermal one does, but against the polarity of the two regions
        // (the ground is darker), so it is no ramp's end; the first end of the regions' sign is
        // the band's foot, a step
        let hazy = |t: f64| if t < 15.0 { thermal(t) } else { 60.0 };
        let (img, truth) = frame(w, h, 130.0, 0.5, hazy, 1.5);
        let got = k.find(&img, &truth, &sky, None, None, 6.0);
        assert!(got.is_none(), "{got:?}");
    }
}
