//! Paved strips: a runway (or a road) found without its paint, its near end possibly below the
//! frame, as a real approach camera sees it.
//!
//! A runway is a strip of pavement whose two sides are straight on the ground and so meet, in the
//! image, near the horizon. The strip is read on a *surface* image in which pavement is lower
//! than the ground beside it: the chroma of a colour frame ([`alight_image::io::rgb_to_chroma`]:
//! asphalt and concrete are grey, grass and soil are not, and patches, stains and shadows on the
//! pavement are grey too), else the gray level (asphalt darker than grass).
//! 1. The surface is smoothed; its Canny edges below the horizon vote, weighted by their
//!    gradient, in two Hough accumulators by polarity: surface falling along the horizon's
//!    direction (a strip's left side) or rising (its right side).
//! 2. Each pair of a left and a right line that meet near the horizon, the left one to the left
//!    below the meeting point, is a strip. Across it at depths over its visible length: how much
//!    lower its inside is than both flanks; the strip is the longest run of depths where it is
//!    lower by at least `min_contrast`. Along each side: the share of stations with a step of
//!    the side's sign. Score: the run's mean contrast, times the lesser share, times the root of
//!    the run's depth.
//! 3. The best strips' sides are measured again on the surface smoothed less, at stations along
//!    each over the run: the sub-pixel position of the outermost rise out of the pavement within
//!    `reach_px`, then a total-least-squares line with outliers trimmed. The vanishing point is where they meet.
//! 4. The far end: where the contrast across the strip has fallen to half its value just
//!    inside the run, found in the strip's left and right parts apart (the end is slanted in
//!    the image unless the runway is straight ahead); the line through both meets the sides.
//!
//! The near end is cut when the run reaches the frame's border (the aircraft over or short of
//! the runway with the threshold below the frame); the far end is in view when the run stops
//! short of the vanishing point by more than `far_gap_px`.

use super::search::HorizonFrame;
use crate::horizon::profile::bilinear;
use crate::DetectError;
use alight_geometry::fit::fit_line_tls;
use alight_geometry::Line2;
use alight_image::canny::{Canny, CannyParams, Norm};
use alight_image::gaussian::{GaussianParams, Separable};
use alight_image::hough::{HoughAccumulator, HoughParams, PeakParams, Suppression};
use alight_image::{GrayF32, GrayImage};
use nalgebra::{Point2, Vector2};

/// Tuning of the strip detector; levels are those of the stretched surface (0-255).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripParams {
    /// Gaussian smoothing of the surface before its edges, pixels.
    pub smooth_sigma_px: f64,
    /// Gaussian smoothing of the surface the sides are measured on, pixels.
    pub edge_sigma_px: f64,
    /// Largest gain of the contrast stretch (see [`StripDetector::detect`]).
    pub max_gain: f32,
    /// Canny thresholds on the smoothed, stretched surface (L1 Sobel units).
    pub canny: CannyParams,
    /// Hough resolution of the side lines.
    pub hough: HoughParams,
    /// Lines kept per polarity.
    pub lines: usize,
    /// Where the vanishing point may lie across the horizon, as shares of the frame's height
    /// (negative above it): edges fitted over the near part of a strip seen through a lens with
    /// some distortion, or of a runway with a slope, meet off the horizon.
    pub vp_band: (f64, f64),
    /// Least angle of a side to the horizon, degrees: the sides of a runway ahead fall steeply
    /// toward the near end; a field's band across the view runs along the horizon.
    pub min_slant_deg: f64,
    /// Farthest the vanishing point may lie along the horizon from the frame's centre, as a
    /// share of the frame's width (a runway whose direction is far off the view's is crossed,
    /// not approached).
    pub max_vp_offset: f64,
    /// Least contrast of the inside against the lower of its flanks, surface levels.
    pub min_contrast: f32,
    /// Least share of stations along each side with a step of its sign.
    pub min_support: f64,
    /// Least step across a side for a station to count, surface levels.
    pub min_step: f32,
    /// Least depth of the run, pixels along the horizon's normal.
    pub min_depth_px: f64,
    /// Largest depth of the run's far end below the vanishing point, as a share of its near
    /// end's.
    pub max_far_share: f64,
    /// Least length of each side over the run, pixels.
    pub min_length_px: f64,
    /// Least width of the strip at the near end of its run, pixels.
    pub min_width_px: f64,
    /// The best this many strips of the search are measured again, best first; the first whose
    /// sides are found is the strip.
    pub refined: usize,
    /// Search across each side when it is measured again, pixels.
    pub reach_px: f64,
    /// Least share of a side's stations whose edge lies on the refitted line.
    pub min_measured: f64,
    /// Spacing of the stations along a side, pixels.
    pub station_px: f64,
    /// The far end is in view when the run stops this far short of the vanishing point, pixels.
    pub far_gap_px: f64,
}

impl Default for StripParams {
    fn default() -> Self {
        StripParams {
            smooth_sigma_px: 2.5,
            edge_sigma_px: 1.0,
            max_gain: 8.0,
            canny: CannyParams {
                low: 20.0,
                high: 50.0,
                norm: Norm::L1,
            },
            hough: HoughParams {
                rho_res_px: 1.0,
                theta_res_rad: 0.5f64.to_radians(),
                ..HoughParams::default()
            },
            lines: 12,
            vp_band: (-0.15, 0.3),
            min_slant_deg: 12.0,
            max_vp_offset: 1.0,
            min_contrast: 30.0,
            min_support: 0.4,
            min_step: 8.0,
            min_depth_px: 24.0,
            min_length_px: 40.0,
            max_far_share: 0.6,
            min_width_px: 4.0,
            refined: 4,
            reach_px: 6.0,
            station_px: 2.0,
            min_measured: 0.6,
            far_gap_px: 12.0,
        }
    }
}

/// A paved strip, in the frame's pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct PavedStrip {
    /// Left side (the image's left looking from the near end toward the far end).
    pub left_edge: Line2,
    /// Right side.
    pub right_edge: Line2,
    /// Where the sides meet, pixels.
    pub vanishing_point: Point2<f64>,
    /// Both sides at the near end of the run (on the frame's border when `near_end_cut`), pixels.
    pub near: [Point2<f64>; 2],
    /// Both sides at the far end of the run, pixels.
    pub far: [Point2<f64>; 2],
    /// True when the run reaches the frame's border: the strip goes on below the frame.
    pub near_end_cut: bool,
    /// True when the run stops short of the vanishing point: the strip's far end is in view.
    pub far_end_visible: bool,
    /// Mean contrast of the inside against its flanks over the run, surface levels.
    pub contrast: f64,
    /// Share of the stations along the weaker side with a step of its sign.
    pub support: f64,
    /// Score of the search (contrast times support times the root of the depth).
    pub score: f64,
    /// RMS distance of the measured side points from their lines, pixels.
    pub edge_rms_px: f64,
    /// The measured side points, left then right, pixels.
    pub edge_points: [Vec<Point2<f64>>; 2],
}

/// A side line with its direction pointing away from the horizon.
#[derive(Clone, Copy, Debug)]
struct Side {
    line: Line2,
    /// Unit direction along the line, toward the ground (away from the horizon).
    down: Vector2<f64>,
}

/// The strip detector, owning its buffers for one frame size.
pub struct StripDetector {
    p: StripParams,
    width: u32,
    height: u32,
    blur: Separable,
    fine_blur: Separable,
    smooth_f: GrayF32,
    fine: GrayF32,
    smooth: GrayImage,
    canny: Canny,
    edges: GrayImage,
    hough: [HoughAccumulator; 2],
    points: [Vec<(f32, f32, f32)>; 2],
    levels: Vec<f32>,
}

impl StripDetector {
    /// A detector for `width` x `height` surface images.
    ///
    /// # Errors
    /// [`DetectError::Kernel`] for an invalid smoothing or Hough resolution.
    pub fn new(p: StripParams, width: u32, height: u32) -> Result<Self, DetectError> {
        let k = |stage| move |source| DetectError::Kernel { stage, source };
        let blur = Separable::gaussian(&GaussianParams {
            sigma_px: p.smooth_sigma_px,
            ..GaussianParams::default()
        })
        .map_err(k("strip blur"))?;
        let fine_blur = Separable::gaussian(&GaussianParams {
            sigma_px: p.edge_sigma_px,
            ..GaussianParams::default()
        })
        .map_err(k("strip blur"))?;
        Ok(StripDetector {
            p,
            width,
            height,
            blur,
            fine_blur,
            smooth_f: GrayF32::new(width, height),
            fine: GrayF32::new(width, height),
            smooth: GrayImage::new(width, height),
            canny: Canny::new(width, height),
            edges: GrayImage::new(width, height),
            hough: [
                HoughAccumulator::new(p.hough, width, height).map_err(k("strip hough"))?,
                HoughAccumulator::new(p.hough, width, height).map_err(k("strip hough"))?,
            ],
            points: [Vec::new(), Vec::new()],
            levels: Vec::new(),
        })
    }

    /// The best strip of `surface` (pavement lower than the ground beside it) below the horizon
    /// `hz`, if one passes.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a surface of another size than the detector's.
    pub fn detect(
        &mut self,
        surface: &GrayImage,
        hz: &HorizonFrame,
    ) -> Result<Option<PavedStrip>, DetectError> {
        DetectError::check_size(surface, self.width, self.height)?;
        let k = |stage| move |source| DetectError::Kernel { stage, source };
        self.blur
            .apply_f32(surface, &mut self.smooth_f)
            .map_err(k("strip blur"))?;
        self.fine_blur
            .apply_f32(surface, &mut self.fine)
            .map_err(k("strip blur"))?;
        self.stretch(hz);
        for (d, s) in self.smooth.iter_mut().zip(self.smooth_f.iter()) {
            *d = s.round().clamp(0.0, 255.0) as u8;
        }
        self.canny
            .detect(&self.smooth, &mut self.edges, &self.p.canny)
            .map_err(k("strip canny"))?;
        let sides = self.side_lines(hz);
        let mut candidates: Vec<Candidate> = sides[0]
            .iter()
            .flat_map(|l| sides[1].iter().map(move |r| (l, r)))
            .filter_map(|(l, r)| self.score(hz, l, r))
            .collect();
        candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        Ok(candidates
            .iter()
            .take(self.p.refined)
            .find_map(|c| self.measure(hz, c)))
    }

    /// The smoothed surface stretched so that its 5th and 95th percentiles below the horizon
    /// are 0 and 255 (the gain at most `max_gain`): a hazy or dull frame's pavement and grass
    /// differ by a few levels where a clear one's differ by fifty, and the thresholds below
    /// are for the stretched levels.
    fn stretch(&mut self, hz: &HorizonFrame) {
        self.levels.clear();
        let w = self.width as usize;
        for (i, &x) in self.smooth_f.as_raw().iter().enumerate().step_by(3) {
            let p = Point2::new((i % w) as f64, (i / w) as f64);
            if hz.down.dot(&(p - hz.origin)) >= 3.0 {
                self.levels.push(x);
            }
        }
        let n = self.levels.len();
        if n < 100 {
            return;
        }
        let mut at = |q: f64| {
            let k = ((n - 1) as f64 * q).round() as usize;
            *self.levels.select_nth_unstable_by(k, f32::total_cmp).1
        };
        let (lo, hi) = (at(0.05), at(0.95));
        let gain = (255.0 / (hi - lo).max(1e-3)).min(self.p.max_gain);
        for x in self.smooth_f.iter_mut().chain(self.fine.iter_mut()) {
            *x = (*x - lo) * gain;
        }
    }

    /// Stage 1: the strongest lines of each polarity below the horizon.
    fn side_lines(&mut self, hz: &HorizonFrame) -> [Vec<Side>; 2] {
        let (gx, gy) = self.canny.gradients();
        for pts in &mut self.points {
            pts.clear();
        }
        let w = self.width;
        for (i, &e) in self.edges.as_raw().iter().enumerate() {
            if e == 0 {
                continue;
            }
            let (u, v) = ((i as u32 % w), (i as u32 / w));
            let p = Point2::new(u as f64, v as f64);
            if hz.down.dot(&(p - hz.origin)) < 3.0 {
                continue;
            }
            let g = Vector2::new(gx.get_pixel(u, v)[0] as f64, gy.get_pixel(u, v)[0] as f64);
            let along = g.dot(&hz.along);
            // falling along the horizon: the strip's left side; rising: its right side
            let k = usize::from(along > 0.0);
            self.points[k].push((u as f32, v as f32, g.norm() as f32));
        }
        let peaks = PeakParams {
            min_votes: 0.0,
            max_lines: self.p.lines,
            suppression: Suppression::Window {
                theta_bins: 4,
                rho_bins: 4,
            },
        };
        let min_slant = self.p.min_slant_deg.to_radians().sin();
        let mut out: [Vec<Side>; 2] = Default::default();
        for ((acc, pts), sides) in self.hough.iter_mut().zip(&self.points).zip(&mut out) {
            acc.clear();
            acc.accumulate_points(pts);
            for h in acc.peaks(&peaks) {
                let line = Line2::new(h.rho_px, h.theta_rad);
                let mut down = line.direction();
                if down.dot(&hz.down) < 0.0 {
                    down = -down;
                }
                if down.dot(&hz.down) >= min_slant {
                    sides.push(Side { line, down });
                }
            }
        }
        out
    }

    /// Stage 2: the strip between a left and a right line, if it is one.
    fn score(&self, hz: &HorizonFrame, l: &Side, r: &Side) -> Option<Candidate> {
        let vp = l.line.intersect(&r.line)?;
        let h = self.height as f64;
        let depth_vp = hz.down.dot(&(vp - hz.origin));
        if depth_vp < self.p.vp_band.0 * h || depth_vp > self.p.vp_band.1 * h {
            return None;
        }
        let centre = Point2::new(self.width as f64 / 2.0, self.height as f64 / 2.0);
        if hz.along.dot(&(vp - centre)).abs() > self.p.max_vp_offset * self.width as f64 {
            return None;
        }
        // both sides leave the meeting point downward, the left one to the left
        let at = |s: &Side, y: f64| vp + s.down * ((y - depth_vp) / s.down.dot(&hz.down));
        let y_test = depth_vp + 50.0;
        if hz.along.dot(&(at(r, y_test) - at(l, y_test))) <= 0.0 {
            return None;
        }
        let (y0, y1) = self.visible_depths(hz, vp, depth_vp, l, r)?;
        const DEPTHS: usize = 24;
        let step = (y1 - y0) / (DEPTHS - 1) as f64;
        let mut contrast = [f32::NAN; DEPTHS];
        for (k, c) in contrast.iter_mut().enumerate() {
            let y = y0 + step * k as f64;
            *c = self.across(hz, &at(l, y), &at(r, y)).unwrap_or(f32::NAN);
        }
        let (first, last, mean) = longest_run(&contrast, self.p.min_contrast)?;
        let (ya, yb) = (y0 + step * first as f64, y0 + step * last as f64);
        if yb - ya < self.p.min_depth_px {
            return None;
        }
        // a runway is long: its far end lies far closer to the vanishing point than its near
        // end, where a patch of field below the view's middle does not
        if ya - depth_vp > self.p.max_far_share * (yb - depth_vp) {
            return None;
        }
        // a runway ahead is seen along its length: both sides long, not a crossing's stubs
        if (at(l, yb) - at(l, ya))
            .norm()
            .min((at(r, yb) - at(r, ya)).norm())
            < self.p.min_length_px
        {
            return None;
        }
        if (at(r, yb) - at(l, yb)).norm() < self.p.min_width_px {
            return None;
        }
        let support = self
            .support(l, &at(l, ya), &at(l, yb), -1.0, hz)
            .min(self.support(r, &at(r, ya), &at(r, yb), 1.0, hz));
        if support < self.p.min_support {
            return None;
        }
        Some(Candidate {
            left: *l,
            right: *r,
            vp,
            depth_vp,
            run: (ya, yb),
            step,
            // cut when the run goes on to where the flanks leave the frame, not to grass
            cut: contrast[last + 1..].iter().all(|c| c.is_nan()),
            contrast: mean,
            support,
            score: mean * support * (yb - ya).sqrt(),
        })
    }

    /// Depths (along the horizon's normal) between which both lines are in the frame.
    fn visible_depths(
        &self,
        hz: &HorizonFrame,
        vp: Point2<f64>,
        depth_vp: f64,
        l: &Side,
        r: &Side,
    ) -> Option<(f64, f64)> {
        let (w, h) = (self.width as f64, self.height as f64);
        let inside = |p: &Point2<f64>| p.x >= 2.0 && p.y >= 2.0 && p.x <= w - 3.0 && p.y <= h - 3.0;
        let at = |s: &Side, y: f64| vp + s.down * ((y - depth_vp) / s.down.dot(&hz.down));
        let start = depth_vp.max(0.0) + 3.0;
        let mut first = None;
        let mut last = None;
        let mut y = start;
        let stop = start + 2.0 * (w + h);
        while y < stop {
            let ok = inside(&at(l, y)) && inside(&at(r, y));
            if ok {
                first.get_or_insert(y);
                last = Some(y);
            } else if last.is_some() {
                break;
            }
            y += 1.0;
        }
        Some((first?, last?))
    }

    /// Contrast across the strip at one depth: the lower flank's mean less the inside's mean,
    /// `None` where a flank leaves the frame.
    fn across(&self, hz: &HorizonFrame, a: &Point2<f64>, b: &Point2<f64>) -> Option<f32> {
        self.across_part(hz, a, b, (0.2, 0.8))
    }

    /// [`Self::across`] with the inside's mean taken over the part `(from, to)` of the way from
    /// the left side `a` to the right side `b`.
    fn across_part(
        &self,
        hz: &HorizonFrame,
        a: &Point2<f64>,
        b: &Point2<f64>,
        (from, to): (f64, f64),
    ) -> Option<f32> {
        let width = (b - a).norm();
        if width < 1.0 {
            return None;
        }
        let u = hz.along;
        let mean = |from: Point2<f64>, to: Point2<f64>| -> Option<f32> {
            let n = ((to - from).norm().ceil() as usize).clamp(3, 24);
            let mut sum = 0.0;
            for k in 0..n {
                let p = from + (to - from) * ((k as f64 + 0.5) / n as f64);
                sum += at_point(&self.smooth_f, &p)?;
            }
            Some(sum / n as f32)
        };
        let flank = width.clamp(4.0, 12.0);
        let inside = mean(a + (b - a) * from, a + (b - a) * to)?;
        let left = mean(a - u * (1.5 + flank), a - u * 1.5)?;
        let right = mean(b + u * 1.5, b + u * (1.5 + flank))?;
        Some(left.min(right) - inside)
    }

    /// Share of stations between `a` and `b` on side `s` whose step from inside to outside
    /// (outside toward `sign` times the horizon's direction) is at least `min_step`.
    fn support(
        &self,
        s: &Side,
        a: &Point2<f64>,
        b: &Point2<f64>,
        sign: f64,
        hz: &HorizonFrame,
    ) -> f64 {
        let out = outward(s, sign, hz);
        let n = ((b - a).norm() / 3.0).ceil().max(1.0) as usize;
        let mut hits = 0usize;
        let mut seen = 0usize;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            let (Some(o), Some(i)) = (
                at_point(&self.smooth_f, &(p + out * 1.5)),
                at_point(&self.smooth_f, &(p - out * 1.5)),
            ) else {
                continue;
            };
            seen += 1;
            hits += usize::from(o - i >= self.p.min_step);
        }
        if seen == 0 {
            0.0
        } else {
            hits as f64 / seen as f64
        }
    }

    /// Stage 3: both sides measured again over the run and refitted.
    fn measure(&self, hz: &HorizonFrame, c: &Candidate) -> Option<PavedStrip> {
        let at = |s: &Side, y: f64| c.vp + s.down * ((y - c.depth_vp) / s.down.dot(&hz.down));
        let mut lines = [c.left.line; 2];
        let mut points: [Vec<Point2<f64>>; 2] = Default::default();
        let mut rms = 0.0f64;
        let mut steps = Vec::new();
        for (k, (s, sign)) in [(&c.left, -1.0), (&c.right, 1.0)].into_iter().enumerate() {
            let (a, b) = (at(s, c.run.0), at(s, c.run.1));
            let out = outward(s, sign, hz);
            let n = ((b - a).norm() / self.p.station_px).ceil() as usize;
            let mut pts = Vec::with_capacity(n + 1);
            for i in 0..=n {
                let p = a + (b - a) * (i as f64 / n.max(1) as f64);
                if let Some(q) = self.step_along(&p, &out, &mut steps) {
                    pts.push(q);
                }
            }
            let fit = trimmed_fit(pts)?;
            // a side is straight and clear along the run: most stations find it on the line
            if (fit.1.len() as f64) < self.p.min_measured * (n + 1) as f64 {
                return None;
            }
            rms = rms.max(fit.0.rms_px);
            lines[k] = fit.0.line;
            points[k] = fit.1;
        }
        let vp = lines[0].intersect(&lines[1])?;
        let depth_vp = hz.down.dot(&(vp - hz.origin));
        let h = self.height as f64;
        if depth_vp < self.p.vp_band.0 * h || depth_vp > self.p.vp_band.1 * h {
            return None;
        }
        let side = |line: &Line2| {
            let mut down = line.direction();
            if down.dot(&hz.down) < 0.0 {
                down = -down;
            }
            Side { line: *line, down }
        };
        let (l, r) = (side(&lines[0]), side(&lines[1]));
        let on = |s: &Side, y: f64| vp + s.down * ((y - depth_vp) / s.down.dot(&hz.down));
        let far = self.far_end(hz, [&l, &r], vp, depth_vp, c);
        let far_depth = hz
            .down
            .dot(&(far[0] - hz.origin))
            .min(hz.down.dot(&(far[1] - hz.origin)));
        Some(PavedStrip {
            left_edge: lines[0],
            right_edge: lines[1],
            vanishing_point: vp,
            near: [on(&l, c.run.1), on(&r, c.run.1)],
            far,
            near_end_cut: c.cut,
            far_end_visible: far_depth - depth_vp.max(0.0) > self.p.far_gap_px,
            contrast: c.contrast,
            support: c.support,
            score: c.score,
            edge_rms_px: rms,
            edge_points: points,
        })
    }

    /// The strip's far corners on the refitted sides `lr`. The run's first depth is a sample
    /// inside the pavement, up to a sample step short of its end. Across the end the contrast
    /// falls from the pavement's to none, spread by the smoothing alike on both sides; the end is
    /// where it has fallen to half the contrast just inside (the mean over the run's first
    /// step), found at half-pixel depths back toward the vanishing point and interpolated. The
    /// end is across the runway on the ground, which the image shows slanted against the horizon
    /// unless the runway is straight ahead: it is found so in the strip's left and right parts
    /// ([`FAR_PARTS`]), and the line through both meets the sides at the corners. Where a part
    /// shows no such fall within two steps, its end is the run's first depth.
    fn far_end(
        &self,
        hz: &HorizonFrame,
        lr: [&Side; 2],
        vp: Point2<f64>,
        depth_vp: f64,
        c: &Candidate,
    ) -> [Point2<f64>; 2] {
        let on = |s: &Side, y: f64| vp + s.down * ((y - depth_vp) / s.down.dot(&hz.down));
        let nearest = (depth_vp.max(0.0) + 3.0).max(c.run.0 - 2.0 * c.step);
        let ends = FAR_PARTS.map(|part| {
            let contrast = |y: f64| self.across_part(hz, &on(lr[0], y), &on(lr[1], y), part);
            let y = self
                .half_fall(contrast, c.run.0, c.step, nearest)
                .unwrap_or(c.run.0);
            let (a, b) = (on(lr[0], y), on(lr[1], y));
            a + (b - a) * (0.5 * (part.0 + part.1))
        });
        let end = Line2::through(ends[0], ends[1]);
        let corner = |s: &Side| {
            end.as_ref()
                .and_then(|e| e.intersect(&s.line))
                .unwrap_or_else(|| on(s, c.run.0))
        };
        [corner(lr[0]), corner(lr[1])]
    }

    /// The depth, from `from` back toward the vanishing point (not nearer than `nearest`), where
    /// `contrast` has fallen to half its mean over `from..from + step`; `None` when it is too
    /// low there to judge or does not fall so.
    fn half_fall(
        &self,
        contrast: impl Fn(f64) -> Option<f32>,
        from: f64,
        step: f64,
        nearest: f64,
    ) -> Option<f64> {
        const DY: f64 = 0.5;
        let inside: Vec<f32> = (0..=(step / DY) as usize)
            .filter_map(|k| contrast(from + k as f64 * DY))
            .collect();
        let half = 0.5 * inside.iter().sum::<f32>() / inside.len().max(1) as f32;
        if inside.is_empty() || half < 0.5 * self.p.min_contrast {
            return None;
        }
        let mut prev = (from, contrast(from).unwrap_or(half).max(half));
        let mut y = from - DY;
        while y >= nearest {
            let v = contrast(y)?;
            if v < half {
                // linear between the last sample at or above half and this one
                let t = ((prev.1 - half) / (prev.1 - v).max(1e-6)) as f64;
                return Some(prev.0 - t.clamp(0.0, 1.0) * DY);
            }
            prev = (y, v);
            y -= DY;
        }
        None
    }

    /// The sub-pixel position, within `reach_px` of `p` along `out`, of the pavement's edge on
    /// the lightly smoothed surface: the outermost rise toward `out` of at least half the largest
    /// (patches and stains on the pavement step too, less than its edge, and inside it); `None`
    /// when the largest is below `min_step` per 1.5 pixels or the edge is at the search's end.
    /// `d` holds the rises along the search (a buffer reused from station to station).
    fn step_along(
        &self,
        p: &Point2<f64>,
        out: &Vector2<f64>,
        d: &mut Vec<f32>,
    ) -> Option<Point2<f64>> {
        const DT: f64 = 0.25;
        let n = (2.0 * self.p.reach_px / DT).round() as usize;
        let t0 = -self.p.reach_px;
        d.clear();
        for i in 0..=n {
            let t = t0 + i as f64 * DT;
            let hi = at_point(&self.fine, &(p + out * (t + 0.75)))?;
            let lo = at_point(&self.fine, &(p + out * (t - 0.75)))?;
            d.push(hi - lo);
        }
        let top = d.iter().copied().fold(f32::MIN, f32::max);
        if top < self.p.min_step {
            return None;
        }
        let i = (1..n)
            .rev()
            .find(|&i| d[i] >= 0.5 * top && d[i] >= d[i - 1] && d[i] >= d[i + 1])?;
        let (a, b, c) = (d[i - 1] as f64, d[i] as f64, d[i + 1] as f64);
        let den = a - 2.0 * b + c;
        let frac = if den.abs() > 1e-9 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        Some(p + out * (t0 + (i as f64 + frac) * DT))
    }
}

/// The strip's left and right parts in which its far end is found (shares of the way across
/// from the left side): apart, so that the end's slant is measured, and clear of the sides.
const FAR_PARTS: [(f64, f64); 2] = [(0.1, 0.45), (0.55, 0.9)];

/// A scored pair of side lines.
struct Candidate {
    left: Side,
    right: Side,
    vp: Point2<f64>,
    depth_vp: f64,
    /// Far and near depth of the run.
    run: (f64, f64),
    /// Depth between the run's samples.
    step: f64,
    cut: bool,
    contrast: f64,
    support: f64,
    score: f64,
}

/// Unit normal of side `s` pointing out of the strip: toward `sign` times the horizon's
/// direction (-1 for the left side, +1 for the right).
fn outward(s: &Side, sign: f64, hz: &HorizonFrame) -> Vector2<f64> {
    let n = Vector2::new(-s.down.y, s.down.x);
    if n.dot(&hz.along) * sign >= 0.0 {
        n
    } else {
        -n
    }
}

/// The longest run of values at least `tau` (one value below it, or missing, allowed inside a
/// run): its first and last index and its mean.
fn longest_run(v: &[f32], tau: f32) -> Option<(usize, usize, f64)> {
    let mut best: Option<(usize, usize, f64, usize)> = None;
    let mut start: Option<usize> = None;
    let mut misses = 0usize;
    let close = |s: usize, e: usize, best: &mut Option<(usize, usize, f64, usize)>| {
        let vals: Vec<f64> = v[s..=e]
            .iter()
            .filter(|x| x.is_finite() && **x >= tau)
            .map(|&x| x as f64)
            .collect();
        let len = e - s;
        if !vals.is_empty() && best.as_ref().is_none_or(|b| len > b.3) {
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            *best = Some((s, e, mean, len));
        }
    };
    let mut last_hit = 0usize;
    for (k, &x) in v.iter().enumerate() {
        if x.is_finite() && x >= tau {
            start.get_or_insert(k);
            last_hit = k;
            misses = 0;
        } else if let Some(s) = start {
            misses += 1;
            if misses > 1 {
                close(s, last_hit, &mut best);
                start = None;
                misses = 0;
            }
        }
    }
    if let Some(s) = start {
        close(s, last_hit, &mut best);
    }
    best.and_then(|(s, e, m, len)| (len >= 2).then_some((s, e, m)))
}

/// TLS line through `pts` with residuals over 2.5 median (at least one pixel) dropped twice:
/// the fit and the points kept (at least 8).
fn trimmed_fit(
    mut pts: Vec<Point2<f64>>,
) -> Option<(alight_geometry::fit::LineFit, Vec<Point2<f64>>)> {
    for _ in 0..2 {
        if pts.len() < 8 {
            return None;
        }
        let line = fit_line_tls(&pts).ok()?.line;
        let r: Vec<f64> = pts.iter().map(|p| line.signed_distance(p).abs()).collect();
        let cut = (2.5 * alight_geometry::stats::median(&mut r.clone())?).max(1.0);
        let mut k = 0;
        pts.retain(|_| {
            k += 1;
            r[k - 1] <= cut
        });
    }
    if pts.len() < 8 {
        return None;
    }
    Some((fit_line_tls(&pts).ok()?, pts))
}

fn at_point(img: &GrayF32, p: &Point2<f64>) -> Option<f32> {
    bilinear(img, p.x, p.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const W: u32 = 320;
    const H: u32 = 240;
    const HORIZON_V: f64 = 80.0;

    /// Sky above the horizon, textured grass below, and pavement where `paved(u, v)`; each
    /// pixel the mean of 4x4 samples (edges anti-aliased as a lens and sensor would).
    fn scene(paved: impl Fn(f64, f64) -> bool, seed: u64) -> GrayImage {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let level = |x: f64, y: f64| {
            if y < HORIZON_V {
                200.0
            } else if paved(x, y) {
                70.0
            } else {
                130.0
            }
        };
        crate::antialiased::antialiased(W, H, level, |_, _| rng.random_range(-6.0..6.0))
    }

    fn level() -> HorizonFrame {
        HorizonFrame {
            origin: Point2::new(160.0, HORIZON_V),
            along: Vector2::new(1.0, 0.0),
            down: Vector2::new(0.0, 1.0),
        }
    }

    /// A strip whose sides meet at (170, 82) and cross the bottom row at u = 90 and 230,
    /// paved from `far_v` to `near_v`.
    fn strip_sides() -> (Line2, Line2) {
        let vp = Point2::new(170.0, 82.0);
        (
            Line2::through(vp, Point2::new(90.0, 239.0)).unwrap(),
            Line2::through(vp, Point2::new(230.0, 239.0)).unwrap(),
        )
    }

    fn paved_between(far_v: f64, near_v: f64) -> impl Fn(f64, f64) -> bool {
        paved_from_slanted_end(far_v, 0.0, near_v)
    }

    /// [`paved_between`] with the far end on the row `far_v + slope * (u - 170)`.
    fn paved_from_slanted_end(far_v: f64, slope: f64, near_v: f64) -> impl Fn(f64, f64) -> bool {
        let (l, r) = strip_sides();
        let (sl, sr) = (
            l.signed_distance(&Point2::new(300.0, 239.0)).signum(),
            r.signed_distance(&Point2::new(0.0, 239.0)).signum(),
        );
        move |x, y| {
            let p = Point2::new(x, y);
            y >= far_v + slope * (x - 170.0)
                && y <= near_v
                && l.signed_distance(&p) * sl > 0.0
                && r.signed_distance(&p) * sr > 0.0
        }
    }

    fn mean_offset(found: &Line2, truth: &Line2, v0: f64, v1: f64) -> f64 {
        (0..=20)
            .map(|k| {
                let v = v0 + (v1 - v0) * k as f64 / 20.0;
                let u = (truth.rho - v * truth.theta.sin()) / truth.theta.cos();
                found.signed_distance(&Point2::new(u, v)).abs()
            })
            .sum::<f64>()
            / 21.0
    }

    #[test]
    fn a_strip_running_off_the_frame_is_found_with_its_sides_and_cut_near_end() {
        let img = scene(paved_between(100.0, 1e9), 1);
        let mut det = StripDetector::new(StripParams::default(), W, H).unwrap();
        let s = det.detect(&img, &level()).unwrap().expect("a strip");
        let (l, r) = strip_sides();
        assert!(mean_offset(&s.left_edge, &l, 110.0, 230.0) < 0.3, "{s:?}");
        assert!(mean_offset(&s.right_edge, &r, 110.0, 230.0) < 0.3, "{s:?}");
        assert!(
            (s.vanishing_point - Point2::new(170.0, 82.0)).norm() < 2.0,
            "{s:?}"
        );
        assert!(s.near_end_cut, "{s:?}");
        assert!(s.far_end_visible, "{s:?}");
        // the far end, on row 100 (the run's first sample is up to a step of 7 px inside it);
        // where the strip is 16 px wide, the smoothing's spread across it moves the half-fall by
        // about a pixel
        for c in s.far {
            assert!((c.y - 100.0).abs() < 1.5, "{s:?}");
        }
    }

    #[test]
    fn a_far_end_slanted_against_the_horizon_is_found_at_both_corners() {
        // the end across a runway seen off its axis: 0.25 px lower a pixel to the right
        let img = scene(paved_from_slanted_end(105.0, 0.25, 1e9), 5);
        let mut det = StripDetector::new(StripParams::default(), W, H).unwrap();
        let s = det.detect(&img, &level()).unwrap().expect("a strip");
        let (l, r) = strip_sides();
        for (c, side) in s.far.iter().zip([l, r]) {
            assert!(side.signed_distance(c).abs() < 0.5, "{s:?}");
            let on_end = 105.0 + 0.25 * (c.x - 170.0);
            assert!((c.y - on_end).abs() < 1.0, "{c:?} {on_end} {s:?}");
        }
    }

    #[test]
    fn a_strip_ending_on_grass_in_view_is_not_cut() {
        let img = scene(paved_between(100.0, 200.0), 2);
        let mut det = StripDetector::new(StripParams::default(), W, H).unwrap();
        let s = det.detect(&img, &level()).unwrap().expect("a strip");
        assert!(!s.near_end_cut, "{s:?}");
        assert!((s.near[0].y - 200.0).abs() < 8.0, "{s:?}");
    }

    #[test]
    fn a_band_along_the_horizon_and_plain_ground_are_no_strip() {
        let mut det = StripDetector::new(StripParams::default(), W, H).unwrap();
        let band = scene(|_, y| (150.0..180.0).contains(&y), 3);
        assert!(det.detect(&band, &level()).unwrap().is_none());
        let plain = scene(|_, _| false, 4);
        assert!(det.detect(&plain, &level()).unwrap().is_none());
    }
}
