//! Kim et al.'s horizon: a band around the line the attitude prior predicts, "horixels" (the
//! strongest column-direction derivative-of-Gaussian response in the band, at a sampling interval),
//! RANSAC for the inliers, total least squares on them, and tracking of the inlier columns.
//!
//! Stages: (1) the prior line from roll, pitch, height and the camera (exact projection of the dip
//! cone, `alight_geometry::attitude::predicted_horizon`), or in tracking mode the last line;
//! (2) every `column_step_px` columns, the derivative of Gaussian along the normal direction at
//! offsets within `band_px` of the line, the strongest response kept as that column's horixel
//! (sub-pixel by a parabola through the peak); (3) RANSAC; (4) TLS on the inliers. In tracking mode
//! only the last inlier columns are searched, in a band around the last line, until the fit
//! degrades (then the whole band around the prior, in the same frame) or every `reinit_every`
//! frames, when all columns are searched again.
//!
//! [`PriorParams::paper`] is that method as published. [`PriorParams::default`] adds what
//! occluded and hazy horizons need (`docs/methods/horizon.md`): the horixel is the *first* strong
//! step from the sky side rather than the strongest (a treeline below the sky's end is stronger);
//! a column whose band has a stronger step just above it is left out (the band reaches into an
//! occluder: a near island's waterline lies a few pixels below the horizon it hides); each inlier
//! is moved to where its step begins ([`StepOnset`]: the derivative's peak is pulled toward hazy
//! ground; where that fit lies on its search's sky end, further up), and the moved points get a
//! consensus of their own at their own scatter; and the consensus of the horixels above
//! RANSAC's is taken when it leaves fewer of them in its sky (cloud banks and islands nearer
//! than the horizon show their feet below it: `upper_line`).

use super::profile::{bilinear, parabola_peak, sample, stations, Reach, StepOnset};
use super::{Horizon, Method};
use crate::DetectError;
use crate::Frames;
use alight_geometry::fit::{fit_line_tls, ransac_line, RansacParams};
use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// Parameters of the prior method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorParams {
    /// Half-width of the search band around the prior, pixels (the paper's 30).
    pub band_px: f64,
    /// Half-width of the band around the last line in tracking mode, pixels
    /// ([`PriorDetector::set_band_px`] sets it to twice the prior's band).
    pub track_band_px: f64,
    /// Sampling interval along the line, pixels.
    pub column_step_px: f64,
    /// Derivative-of-Gaussian sigma, pixels.
    pub sigma_px: f64,
    /// Smallest derivative response for a horixel, gray levels per pixel.
    pub min_response: f32,
    /// RANSAC threshold, pixels.
    pub inlier_px: f64,
    /// Share of horixels that must be inliers.
    pub min_inlier_fraction: f64,
    /// Re-run the full search every this many tracked frames.
    pub reinit_every: u32,
    /// Share of the last frame's inlier stations whose horixels must still agree for a tracked
    /// fit to stand; under it the fit has degraded, and the frame is searched in the whole band.
    pub track_min_share: f64,
    /// Half-width of the second, narrow pass around the first fit, pixels.
    pub refine_band_px: f64,
    /// The horixel is the first local maximum from the sky side at this share of the column's
    /// strongest response (`None`: the strongest, as in the paper).
    pub first_step_share: Option<f32>,
    /// A column is left out when the band's own width above the band holds a step (either sign)
    /// of this share of the horixel's response (`None`: no such check).
    pub occluder_share: Option<f32>,
    /// Move each final inlier to where its step begins and fit again (`StepOnset`).
    pub onset: bool,
    /// The moved points' consensus threshold in robust standard deviations of their scatter from
    /// station to station (at least 0.6 px); 0: none.
    pub onset_consensus_sigmas: f64,
    /// Share of the moved points a second consensus above the first needs to be taken instead
    /// (see `upper_consensus`).
    pub upper_share: f64,
    /// Take the consensus of the horixels above the first consensus instead, when it explains
    /// the horixels better (see `upper_line`).
    pub upper_line: bool,
}

impl Default for PriorParams {
    fn default() -> Self {
        PriorParams {
            band_px: 30.0,
            track_band_px: 8.0,
            column_step_px: 4.0,
            sigma_px: 1.5,
            min_response: 1.5,
            inlier_px: 1.5,
            min_inlier_fraction: 0.3,
            reinit_every: 10,
            track_min_share: 0.8,
            refine_band_px: 3.0,
            first_step_share: Some(0.25),
            occluder_share: Some(0.5),
            onset: true,
            onset_consensus_sigmas: 2.5,
            upper_share: 0.2,
            upper_line: true,
        }
    }
}

impl PriorParams {
    /// Kim et al.'s method as published: the strongest response per column, its parabola peak.
    pub fn paper() -> Self {
        PriorParams {
            first_step_share: None,
            occluder_share: None,
            onset: false,
            onset_consensus_sigmas: 0.0,
            upper_share: 0.0,
            upper_line: false,
            ..PriorParams::default()
        }
    }

    /// The search band's half-width for an attitude prior whose roll and pitch are each good to
    /// `error_rad`, on `camera`: the farthest the horizon can move within the frame under that
    /// error (a pitch error moves it by `fy tan e`, a roll error turns it about the principal
    /// point, by up to the half-diagonal times `sin e` at a corner), plus `margin_px` for the
    /// blur, the earth's curvature and the fit. Kim et al. take 30 px for their sensor.
    pub fn band_for_error(camera: &alight_geometry::Camera, error_rad: f64, margin_px: f64) -> f64 {
        let half_diag = 0.5 * (camera.width as f64).hypot(camera.height as f64);
        camera.fy * error_rad.tan() + half_diag * error_rad.sin() + margin_px
    }
}

/// Where a pass searches: `half_width_px` either side of `line` (pixels), the sky on `sky`'s
/// side, at the stations `only` keeps (their positions along the line), or at all of them.
#[derive(Clone, Copy)]
struct Band<'a> {
    line: Line2,
    sky: Point2<f64>,
    half_width_px: f64,
    only: Option<&'a [f64]>,
}

impl<'a> Band<'a> {
    fn new(line: Line2, sky: Point2<f64>, half_width_px: f64, only: Option<&'a [f64]>) -> Self {
        Band {
            line,
            sky,
            half_width_px,
            only,
        }
    }
}

/// A band's fit: the line fit, its inliers, the unit normal toward the sky, the inlier share.
type BandFit = (
    alight_geometry::fit::LineFit,
    Vec<Point2<f64>>,
    Vector2<f64>,
    f64,
);

/// The prior method with its tracking state.
pub struct PriorDetector {
    p: PriorParams,
    kernel: Vec<(f64, f64)>,
    onset: StepOnset,
    last: Option<(Line2, Point2<f64>, Vec<f64>)>,
    tracked: u32,
}

impl PriorDetector {
    /// A detector (frame-size independent).
    pub fn new(p: PriorParams) -> Self {
        let r = (3.0 * p.sigma_px).ceil() as i32;
        let s2 = p.sigma_px * p.sigma_px;
        // derivative of Gaussian taps (offset, weight), normalised to answer 1 on a unit ramp
        let raw: Vec<(f64, f64)> = (-r..=r)
            .map(|i| (i as f64, i as f64 * (-(i * i) as f64 / (2.0 * s2)).exp()))
            .collect();
        let norm: f64 = raw.iter().map(|(i, w)| i * w).sum();
        PriorDetector {
            kernel: raw.into_iter().map(|(i, w)| (i, w / norm)).collect(),
            onset: StepOnset::default(),
            p,
            last: None,
            tracked: 0,
        }
    }

    /// Sets the search band's half-width around the prior, pixels (see
    /// [`PriorParams::band_for_error`]), and the tracking band's to twice that: where the
    /// attitude sensor's error keeps each frame's horizon within the band of its prior, the
    /// horizon moves from one frame to the next by up to twice as much (the two frames' errors
    /// the opposite ways). Narrower, a vibrating camera's horizon left the band at the line's
    /// ends, and the tracked fit took the edge still in it.
    pub fn set_band_px(&mut self, band_px: f64) {
        self.p.band_px = band_px;
        self.p.track_band_px = 2.0 * band_px;
    }

    /// Forgets the track.
    pub fn reset(&mut self) {
        self.last = None;
        self.tracked = 0;
    }

    fn response(&self, img: &GrayImage, p: &Point2<f64>, down: &Vector2<f64>) -> Option<f32> {
        let mut acc = 0.0;
        for &(i, w) in &self.kernel {
            let q = p + down * i;
            acc += w * bilinear(img, q.x, q.y)? as f64;
        }
        Some(acc as f32)
    }

    /// Detects around `prior` (sky on the side of `sky`); in a sequence, around the last
    /// detection when there is one.
    ///
    /// # Errors
    /// None at present; the signature matches the other detectors.
    pub fn detect(
        &mut self,
        frame: &GrayImage,
        prior: Option<(Line2, Point2<f64>)>,
        frames: Frames,
    ) -> Result<Option<Horizon>, DetectError> {
        let tracking = frames == Frames::Sequence && self.tracked < self.p.reinit_every;
        if let (true, Some((last, last_sky, cols))) = (tracking, &self.last) {
            let band = self.p.track_band_px;
            if let Some(f) = self.search(frame, Band::new(*last, *last_sky, band, Some(cols))) {
                if f.3 >= self.p.track_min_share {
                    return Ok(Some(self.keep(f, true)));
                }
            }
            // the tracked fit degraded (the horizon left the tracking band at some of the last
            // inliers' stations, or an occluder moved over them): the whole band, this frame
        }
        let (line, sky) = match (prior, &self.last) {
            (Some(p), _) => p,
            (None, Some((l, s, _))) => (*l, *s),
            (None, None) => return Ok(None),
        };
        match self.search(frame, Band::new(line, sky, self.p.band_px, None)) {
            Some(f) => Ok(Some(self.keep(f, false))),
            None => {
                self.reset();
                Ok(None)
            }
        }
    }

    /// Stages 2-4 in `band`, then the second pass in a narrow band around that fit and the
    /// onset: the fit, its inliers, the unit normal toward the sky and the first pass's inlier
    /// share.
    fn search(&self, frame: &GrayImage, band: Band) -> Option<BandFit> {
        let (mut fit, mut inliers, to_sky, share) = self.fit_band(frame, band)?;
        // a second pass in a narrow band around the first fit, at its inlier stations (the
        // tracking step of Kim et al., within the frame): the horixels of the faint horizon are
        // taken where the first fit says it is, and stray maxima of the wide band drop out
        let cols = along(&fit.line, &inliers);
        let near = Point2::from(inliers[0].coords + to_sky * 20.0);
        if let Some((f2, i2, _, _)) = self.fit_band(
            frame,
            Band::new(fit.line, near, self.p.refine_band_px, Some(&cols)),
        ) {
            if i2.len() * 10 >= inliers.len() * 8 {
                fit = f2;
                inliers = i2;
            }
        }
        if self.p.onset {
            if let Some((f, moved)) = self.onset_fit(frame, &fit.line, &to_sky, &inliers) {
                fit = f;
                inliers = moved;
            }
        }
        Some((fit, inliers, to_sky, share))
    }

    /// The horizon of a search, kept as the track (`tracked`: found in the tracking band).
    fn keep(&mut self, (fit, inliers, to_sky, share): BandFit, tracked: bool) -> Horizon {
        let n = fit.line.normal();
        let centre =
            inliers.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / inliers.len() as f64;
        let sky_point = Point2::from(centre + n * if n.dot(&to_sky) > 0.0 { 20.0 } else { -20.0 });
        let cols = along(&fit.line, &inliers);
        self.tracked = if tracked { self.tracked + 1 } else { 0 };
        self.last = Some((fit.line, sky_point, cols));
        Horizon {
            line: fit.line,
            covariance: fit.covariance,
            sky_point,
            confidence: share.min(1.0),
            inliers,
            method: Method::Prior,
        }
    }

    /// The horixel at station `p`: the strongest step of polarity `sign` within `band` pixels
    /// along `down` (or the first that reaches its share of it), to a tenth of a pixel by a
    /// parabola; `None` when too weak or an occluder's step stands above it. `resp` is scratch.
    fn horixel(
        &self,
        frame: &GrayImage,
        p: &Point2<f64>,
        down: &Vector2<f64>,
        band: f64,
        sign: f32,
        resp: &mut Vec<(f64, f32)>,
    ) -> Option<Point2<f64>> {
        let (mut best, mut best_s) = (f32::MIN, None);
        resp.clear();
        let mut s = -band;
        while s <= band {
            if let Some(r) = self
                .response(frame, &(p + down * s), down)
                .map(|r| r * sign)
            {
                resp.push((s, r));
                if r > best {
                    best = r;
                    best_s = Some(s);
                }
            }
            s += 1.0;
        }
        if let Some(share) = self.p.first_step_share {
            let floor = (share * best).max(self.p.min_response);
            if let Some(w) = resp
                .windows(3)
                .find(|w| w[1].1 >= floor && w[1].1 >= w[0].1 && w[1].1 > w[2].1)
            {
                (best, best_s) = (w[1].1, Some(w[1].0));
            }
        }
        if let Some(share) = self.p.occluder_share {
            if self.step_above(frame, p, down, band) >= (share * best).max(self.p.min_response) {
                return None;
            }
        }
        let s0 = best_s.filter(|_| best >= self.p.min_response)?;
        // parabola through the peak and its neighbours
        let a = self
            .response(frame, &(p + down * (s0 - 1.0)), down)
            .map(|r| r * sign);
        let c = self
            .response(frame, &(p + down * (s0 + 1.0)), down)
            .map(|r| r * sign);
        let off = match (a, c) {
            (Some(a), Some(c)) => parabola_peak(a as f64, best as f64, c as f64),
            _ => 0.0,
        };
        Some(p + down * (s0 + off))
    }

    /// Stages 2-4 in band `b`: the fit, its inliers, the unit normal toward the sky and the
    /// inlier share.
    fn fit_band(&self, frame: &GrayImage, b: Band) -> Option<BandFit> {
        let Band {
            line,
            sky,
            half_width_px: band,
            only,
        } = b;
        let to_sky = alight_geometry::attitude::toward_sky(&line, &sky);
        let down = -to_sky;
        let dir = line.direction();
        let mut st = stations(
            &line,
            frame.width(),
            frame.height(),
            self.p.column_step_px,
            1.0,
        );
        // a fit needs its share of the whole line's stations, however few it searched: kept from
        // frame to frame, the tracked stations could dwindle to a handful that still agreed
        let needed = self.p.min_inlier_fraction * st.len() as f64;
        if let Some(cols) = only {
            // the inlier stations of the last frame, by their position along the line
            st.retain(|p| {
                let t = dir.dot(&p.coords);
                cols.iter()
                    .any(|&c| (c - t).abs() < self.p.column_step_px / 2.0)
            });
        }
        let sign = self.polarity(frame, &line, &down);
        let mut resp: Vec<(f64, f32)> = Vec::new();
        let pts: Vec<Point2<f64>> = st
            .iter()
            .filter_map(|p| self.horixel(frame, p, &down, band, sign, &mut resp))
            .collect();
        if pts.len() < 5 || (pts.len() as f64) < self.p.min_inlier_fraction * st.len().max(1) as f64
        {
            return None;
        }
        let r = ransac_line(&pts, &consensus(self.p.inlier_px, 3)).ok()??;
        let mut inliers: Vec<Point2<f64>> = r.inliers.iter().map(|&i| pts[i]).collect();
        if self.p.upper_line {
            let min_on = (self.p.min_inlier_fraction * st.len() as f64).ceil() as usize;
            if let Some(up) = upper_line(
                &pts,
                &inliers,
                &r.fit.line,
                &to_sky,
                self.p.inlier_px,
                min_on,
            ) {
                inliers = up;
            }
        }
        let share = inliers.len() as f64 / st.len().max(1) as f64;
        if share < self.p.min_inlier_fraction || (inliers.len() as f64) < needed {
            return None;
        }
        let fit = fit_line_tls(&inliers).ok()?;
        Some((fit, inliers, to_sky, share))
    }

    /// The strongest response, either sign, in the band's own width above the band at `p`.
    fn step_above(
        &self,
        frame: &GrayImage,
        p: &Point2<f64>,
        down: &Vector2<f64>,
        band: f64,
    ) -> f32 {
        let mut above = 0f32;
        let mut s = -2.0 * band;
        while s < -band {
            if let Some(r) = self.response(frame, &(p + down * s), down) {
                above = above.max(r.abs());
            }
            s += 1.0;
        }
        above
    }

    /// Moves each inlier to where its step begins along the normal ([`StepOnset`]), takes the
    /// moved points' own consensus at their own scatter, and fits them again; `None` (the
    /// inliers as they were) when fewer than half could be moved. An inlier whose step seems to
    /// begin beyond the search's reach toward the sky is sought again further up
    /// ([`StepOnset::locate_reaching`]: below a faint horizon the ground grows out of the haze and
    /// pulls the derivative's peak down), and joins the last fit where it agrees with it.
    /// `to_sky` is the unit normal toward the sky.
    fn onset_fit(
        &self,
        frame: &GrayImage,
        line: &Line2,
        to_sky: &Vector2<f64>,
        inliers: &[Point2<f64>],
    ) -> Option<(alight_geometry::fit::LineFit, Vec<Point2<f64>>)> {
        const HALF: i32 = 8;
        let down = -to_sky;
        let mut prof = Vec::with_capacity(2 * HALF as usize + 1);
        let mut moved = Vec::with_capacity(inliers.len());
        let mut far = Vec::new();
        for q in inliers {
            // the profile is centred on the line's foot, so that a stray point keeps its window
            let foot = q - line.normal() * line.signed_distance(q);
            if !sample(frame, &foot, &down, HALF, &mut prof) {
                continue;
            }
            let peak = HALF as f64 + (q - foot).dot(&down);
            match self.onset.locate_reaching(&prof, peak) {
                Some((o, Reach::First)) => moved.push(foot + down * (o - HALF as f64)),
                Some((o, Reach::Far)) => far.push(foot + down * (o - HALF as f64)),
                None => {}
            }
        }
        if moved.len() < 5 || moved.len() * 2 < inliers.len() {
            return None;
        }
        if self.p.upper_share > 0.0 {
            moved = upper_part(&moved, to_sky, self.p.upper_share)?;
        }
        if self.p.onset_consensus_sigmas > 0.0 {
            // the scatter from one station to the next is the points' own noise, free of the
            // offset between the horizon and an occluder's edge a few pixels from it
            let f0 = fit_line_tls(&moved).ok()?;
            let dir = f0.line.direction();
            let mut along: Vec<(f64, f64)> = moved
                .iter()
                .map(|q| (dir.dot(&q.coords), f0.line.signed_distance(q)))
                .collect();
            along.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut steps: Vec<f64> = along.windows(2).map(|w| (w[1].1 - w[0].1).abs()).collect();
            steps.sort_by(f64::total_cmp);
            let sigma = 1.4826 * steps[steps.len() / 2] / std::f64::consts::SQRT_2;
            let threshold = (self.p.onset_consensus_sigmas * sigma).max(0.6);
            moved = self.upper_consensus(&moved, threshold, to_sky)?;
        }
        let mut f = fit_line_tls(&moved).ok()?;
        // and without those the move left off the line
        let mut res: Vec<f64> = moved
            .iter()
            .map(|q| f.line.signed_distance(q).abs())
            .collect();
        res.sort_by(f64::total_cmp);
        let keep = (3.0 * 1.4826 * res[res.len() / 2]).max(0.5);
        // the points sought further up join only here: on a clean horizon under a steepening
        // sky a few of them land 2-3 px up together, and the upper consensus took them as an
        // occluder's second edge
        let within = |q: &&Point2<f64>| f.line.signed_distance(q).abs() <= keep;
        let moved_within = moved.iter().filter(within).count();
        let kept: Vec<Point2<f64>> = moved.iter().chain(&far).filter(within).copied().collect();
        if kept.len() >= 5 && (moved_within < moved.len() || kept.len() > moved_within) {
            f = fit_line_tls(&kept).ok()?;
            moved = kept;
        }
        Some((f, moved))
    }

    /// The consensus of `points` at `threshold_px`; but when the points left out hold a second
    /// consensus parallel to it (within 0.5 deg), more than a pixel toward the sky and with at
    /// least `upper_share` of the points, that one. An occluder standing on the sea (a near
    /// island, a coast, a boat) is nearer than the horizon, so its foot lies below the horizon
    /// it hides, and both edges are straight and parallel to within the noise.
    fn upper_consensus(
        &self,
        points: &[Point2<f64>],
        threshold_px: f64,
        to_sky: &Vector2<f64>,
    ) -> Option<Vec<Point2<f64>>> {
        let params = |seed| consensus(threshold_px, seed);
        let r = ransac_line(points, &params(5)).ok()??;
        let first: Vec<Point2<f64>> = r.inliers.iter().map(|&i| points[i]).collect();
        let rest: Vec<Point2<f64>> = points
            .iter()
            .enumerate()
            .filter(|(i, _)| r.inliers.binary_search(i).is_err())
            .map(|(_, q)| *q)
            .collect();
        let enough = |n: usize| n >= 5 && n as f64 >= self.p.upper_share * points.len() as f64;
        if !enough(rest.len()) {
            return Some(first);
        }
        let Ok(Some(r2)) = ransac_line(&rest, &params(6)) else {
            return Some(first);
        };
        let second: Vec<Point2<f64>> = r2.inliers.iter().map(|&i| rest[i]).collect();
        let centre =
            second.iter().fold(Vector2::zeros(), |a, q| a + q.coords) / second.len() as f64;
        let above =
            r.fit.line.signed_distance(&Point2::from(centre)) * r.fit.line.normal().dot(to_sky);
        let parallel = r2.fit.line.angle_to(&r.fit.line) < 0.5f64.to_radians();
        Some(if enough(second.len()) && parallel && above > 1.0 {
            second
        } else {
            first
        })
    }

    /// +1 when intensity grows from sky to ground along `down` near the line, -1 otherwise.
    fn polarity(&self, frame: &GrayImage, line: &Line2, down: &Vector2<f64>) -> f32 {
        // by the stations' majority, not the summed change: a dark island astride the line
        // outweighs a faint horizon along the rest of it
        let mut acc = 0i32;
        for p in stations(line, frame.width(), frame.height(), 16.0, 1.0) {
            let a = bilinear(frame, p.x - down.x * 6.0, p.y - down.y * 6.0);
            let b = bilinear(frame, p.x + down.x * 6.0, p.y + down.y * 6.0);
            if let (Some(a), Some(b)) = (a, b) {
                acc += if b >= a { 1 } else { -1 };
            }
        }
        if acc >= 0 {
            1.0
        } else {
            -1.0
        }
    }
}

/// The positions of `points` along `line` (their stations), pixels.
fn along(line: &Line2, points: &[Point2<f64>]) -> Vec<f64> {
    let dir = line.direction();
    points.iter().map(|p| dir.dot(&p.coords)).collect()
}

/// RANSAC's settings for a line of five horixels or more at `threshold_px`, drawn from `seed`.
fn consensus(threshold_px: f64, seed: u64) -> RansacParams {
    RansacParams {
        inlier_threshold_px: threshold_px,
        max_iterations: 300,
        confidence: 0.999,
        min_inliers: 5,
        seed,
    }
}

/// The consensus of the horixels `pts` above the consensus `first` (with `first_inliers`, at
/// `threshold_px`), when it explains them better. An occluder standing nearer than the horizon
/// (a cloud bank on the sea, an island) shows its foot below the horizon it hides, so a tilted
/// line through the feet of two or three of them and part of the horizon can hold more horixels
/// than the horizon does. But it leaves the horizon's horixels *above* it, in what it calls sky,
/// while the horizon has the feet below it. So a line scores the horixels on it less those
/// clearly above it, and the upper consensus is taken when it scores more, holds `min_on`
/// horixels (a horizon on its own) and has at most a tenth of `first_inliers` above it.
/// `to_sky` is the unit normal toward the sky.
fn upper_line(
    pts: &[Point2<f64>],
    first_inliers: &[Point2<f64>],
    first: &Line2,
    to_sky: &Vector2<f64>,
    threshold_px: f64,
    min_on: usize,
) -> Option<Vec<Point2<f64>>> {
    let up = |l: &Line2, q: &Point2<f64>| l.signed_distance(q) * l.normal().dot(to_sky).signum();
    let above: Vec<Point2<f64>> = pts
        .iter()
        .copied()
        .filter(|q| up(first, q) > threshold_px)
        .collect();
    if above.len() < 5 {
        return None;
    }
    let r = ransac_line(&above, &consensus(threshold_px, 4)).ok()??;
    let second = r.fit.line;
    let on: Vec<Point2<f64>> = pts
        .iter()
        .copied()
        .filter(|q| second.signed_distance(q).abs() <= threshold_px)
        .collect();
    let above_second = pts.iter().filter(|q| up(&second, q) > threshold_px).count();
    let over = first_inliers
        .iter()
        .filter(|q| up(&second, q) > threshold_px)
        .count();
    let score = |on: usize, above: usize| on as f64 - above as f64;
    (on.len() >= min_on.max(5)
        && score(on.len(), above_second) > score(first_inliers.len(), above.len())
        && over * 10 <= first_inliers.len())
    .then_some(on)
}

/// The points of the upper of two parallel edges, when `points` (one per station along a line)
/// are better told as two: those within one interval of stations offset from the rest by more
/// than a pixel. A near island, a coast or a boat hides the horizon over an interval and shows
/// its foot there instead, a few pixels below it and parallel to it; a single line through both
/// runs tilts between them. The offset is found by least squares over every interval (common
/// slope, two offsets; prefix sums make each interval O(1)); the two runs must each hold
/// `share` of the points and the split must explain most of the single line's residual.
fn upper_part(
    points: &[Point2<f64>],
    to_sky: &Vector2<f64>,
    share: f64,
) -> Option<Vec<Point2<f64>>> {
    let f = fit_line_tls(points).ok()?;
    let dir = f.line.direction();
    let up = if f.line.normal().dot(to_sky) > 0.0 {
        1.0
    } else {
        -1.0
    };
    let mut tr: Vec<(f64, f64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, q)| (dir.dot(&q.coords), up * f.line.signed_distance(q), i))
        .collect();
    tr.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = tr.len();
    let min_run = ((share * n as f64).ceil() as usize).max(5);
    if n < 2 * min_run {
        return Some(points.to_vec());
    }
    // prefix sums of 1, t, t^2, r, t r for the inside part
    let mut ps = vec![[0.0f64; 5]; n + 1];
    for (k, &(t, r, _)) in tr.iter().enumerate() {
        let c = [1.0, t, t * t, r, t * r];
        for j in 0..5 {
            ps[k + 1][j] = ps[k][j] + c[j];
        }
    }
    let all = ps[n];
    let rr: f64 = tr.iter().map(|&(_, r, _)| r * r).sum();
    // the single line's residual after its own slope and offset
    let single = {
        let (s1, st, stt, sr, str_) = (all[0], all[1], all[2], all[3], all[4]);
        let det = s1 * stt - st * st;
        let m = (s1 * str_ - st * sr) / det;
        let a = (sr - m * st) / s1;
        rr - (a * sr + m * str_)
    };
    let mut best: Option<(f64, usize, usize, f64)> = None;
    for i in 0..n {
        for j in (i + min_run)..=n {
            if n - (j - i) < min_run {
                continue;
            }
            let inside: [f64; 5] = std::array::from_fn(|k| ps[j][k] - ps[i][k]);
            let outside: [f64; 5] = std::array::from_fn(|k| all[k] - inside[k]);
            // unknowns (m, a, b): r = m t + a (outside) or m t + b (inside)
            let m3 = nalgebra::Matrix3::new(
                all[2], outside[1], inside[1], outside[1], outside[0], 0.0, inside[1], 0.0,
                inside[0],
            );
            let v3 = nalgebra::Vector3::new(all[4], outside[3], inside[3]);
            let Some(x) = m3.lu().solve(&v3) else {
                continue;
            };
            let res = rr - x.dot(&v3);
            if best.is_none_or(|b| res < b.0) {
                best = Some((res, i, j, x[2] - x[1]));
            }
        }
    }
    let Some((res, i, j, offset)) = best else {
        return Some(points.to_vec());
    };
    if offset.abs() <= 1.0 || res > 0.5 * single {
        return Some(points.to_vec());
    }
    // keep the run toward the sky: the inside when it is offset upward, else the outside
    let inside_up = offset > 0.0;
    Some(
        tr.iter()
            .enumerate()
            .filter(|(k, _)| ((i..j).contains(k)) == inside_up)
            .map(|(_, &(_, _, idx))| points[idx])
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_geometry::attitude::predicted_horizon;
    use alight_geometry::frames::Mount;
    use alight_geometry::Camera;

    #[test]
    fn the_band_holds_the_horizon_under_the_priors_error() {
        // the exact horizon of the perturbed attitude, against the band around the prior's
        let cam = Camera::horizon_reference();
        let e = 0.5f64.to_radians();
        let band = PriorParams::band_for_error(&cam, e, 0.0);
        let mut widest: f64 = 0.0;
        for (roll, pitch) in [(0.0, 0.0), (20.0, -5.0), (-35.0, 8.0), (10.0, 12.0)] {
            let (r, p) = (f64::to_radians(roll), f64::to_radians(pitch));
            let (prior, _) = predicted_horizon(&cam, &Mount::Forward, r, p, 50.0).unwrap();
            for (dr, dp) in [(e, e), (e, -e), (-e, e), (-e, -e)] {
                let (truth, _) =
                    predicted_horizon(&cam, &Mount::Forward, r + dr, p + dp, 50.0).unwrap();
                for u in (0..640).step_by(8) {
                    if let (Some(a), Some(b)) = (prior.v_at(u as f64), truth.v_at(u as f64)) {
                        if (0.0..480.0).contains(&a) {
                            // the band is measured along the normal
                            widest = widest.max((a - b).abs() * prior.theta.sin().abs());
                        }
                    }
                }
            }
        }
        assert!(
            widest <= band,
            "the horizon moved {widest:.2} px, band {band:.2}"
        );
        assert!(
            widest > 0.6 * band,
            "the band is loose: {widest:.2} of {band:.2}"
        );
    }

    /// A horixel every 4 px over 640 px, at `v(u)` with a fixed pattern of up to `scatter` px.
    fn stations_at(scatter: f64, v: impl Fn(f64) -> f64) -> Vec<Point2<f64>> {
        (0..160)
            .map(|i| {
                let u = 4.0 * i as f64;
                Point2::new(u, v(u) + scatter * ((i * 7919 % 13) as f64 / 6.0 - 1.0))
            })
            .collect()
    }

    #[test]
    fn the_horizon_above_two_banks_feet_is_taken_over_a_line_through_them() {
        // the horizon at v = 100 but where two cloud banks nearer than it show their feet 4.5
        // and 3.1 px below it (as on a rendered cloud frame); every 4 px, +-0.4 px of scatter
        let pts = stations_at(0.4, |u| match u {
            u if (50.0..150.0).contains(&u) => 104.5,
            u if (175.0..265.0).contains(&u) => 103.1,
            _ => 100.0,
        });
        let to_sky = Vector2::new(0.0, -1.0);
        let params = consensus(1.5, 3);
        // the case itself: a tilted line through both feet has the larger consensus
        let r = ransac_line(&pts, &params).unwrap().unwrap();
        let first: Vec<Point2<f64>> = r.inliers.iter().map(|&i| pts[i]).collect();
        let level = Line2::from_normal_point(Vector2::new(0.0, 1.0), Point2::new(0.0, 100.0));
        assert!(
            r.fit.line.angle_to(&level).to_degrees() > 0.3,
            "{:?}",
            r.fit.line
        );
        let kept = upper_line(&pts, &first, &r.fit.line, &to_sky, 1.5, 48).unwrap();
        assert!(kept.iter().all(|q| (q.y - 100.0).abs() < 0.5), "{kept:?}");
        assert!(kept.len() >= 160 - 48, "{}", kept.len());
        // the horizon with a remote island's flat top 6 px above it stays, with no support
        // asked of the upper line: all the horizon lies below that top, so only the score (15
        // horixels on it against the horizon's 145 less 15 above) keeps the horizon
        let island = stations_at(0.4, |u| {
            if (300.0..360.0).contains(&u) {
                94.0
            } else {
                100.0
            }
        });
        let r = ransac_line(&island, &params).unwrap().unwrap();
        let first: Vec<Point2<f64>> = r.inliers.iter().map(|&i| island[i]).collect();
        assert!(upper_line(&island, &first, &r.fit.line, &to_sky, 1.5, 5).is_none());
    }

    #[test]
    fn the_upper_of_two_parallel_edges_is_kept() {
        // the horizon at v = 100 but for columns 400-550, where an island's foot shows 3 px
        // below it; points every 4 px with +-0.3 px of scatter
        let foot = |u: f64| (400.0..550.0).contains(&u);
        let pts = stations_at(0.3, |u| if foot(u) { 103.0 } else { 100.0 });
        let up = Vector2::new(0.0, -1.0);
        let kept = upper_part(&pts, &up, 0.2).unwrap();
        assert!(kept.iter().all(|q| (q.y - 100.0).abs() < 0.5), "{kept:?}");
        assert_eq!(kept.len(), 160 - 38);
        // with the sky below (an upside-down view), the other run is the upper one
        let down = upper_part(&pts, &Vector2::new(0.0, 1.0), 0.2).unwrap();
        assert!(down.iter().all(|q| (q.y - 103.0).abs() < 0.5));
        // one straight edge stays whole
        let straight = stations_at(0.3, |u| 100.0 + 0.0025 * u);
        assert_eq!(upper_part(&straight, &up, 0.2).unwrap().len(), 160);
    }
}
