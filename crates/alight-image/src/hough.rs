//! Standard and probabilistic Hough transforms for lines.
//!
//! Lines are in Hesse normal form `u cos(theta) + v sin(theta) = rho` (CONVENTIONS.md), theta in
//! `[theta_min, theta_max)` with `theta_max <= pi`. The accumulator follows OpenCV's `HoughLines`:
//! `num_rho = round((2 (w + h) + 1) / rho_res)`, bin of a point `round(u cos + v sin) / rho_res`
//! offset by `(num_rho - 1) / 2`, `f32` trigonometric tables, round half to even. Votes may be
//! weighted (e.g. by edge strength). Peaks: OpenCV's 4-neighbour local maximum, or a wider window
//! of non-maximum suppression that, over the full `[0, pi)` range, wraps from the last theta bin to
//! the first with `rho` mirrored (the line `(rho, pi)` is the line `(-rho, 0)`). Ties: higher votes
//! first, then lower accumulator index, as OpenCV sorts.
//! The probabilistic transform is the progressive probabilistic Hough of Matas, Galambos and Kittler
//! (2000), with a seeded generator so a run is reproducible.

use crate::{check_not_empty, error::invalid, GrayF32, GrayImage, ImageError};

/// Accumulator geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoughParams {
    /// Rho resolution, pixels.
    pub rho_res_px: f64,
    /// Theta resolution, radians (sub-degree allowed).
    pub theta_res_rad: f64,
    /// First theta, radians (>= 0).
    pub theta_min_rad: f64,
    /// End of the theta range, radians (<= pi).
    pub theta_max_rad: f64,
}

impl Default for HoughParams {
    fn default() -> Self {
        HoughParams {
            rho_res_px: 1.0,
            theta_res_rad: std::f64::consts::PI / 180.0,
            theta_min_rad: 0.0,
            theta_max_rad: std::f64::consts::PI,
        }
    }
}

/// How peaks are told apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Suppression {
    /// OpenCV's rule: greater than the left and upper neighbours, not less than right and lower.
    OpenCv,
    /// Maximum of a `(2 theta_bins + 1) x (2 rho_bins + 1)` window, wrapping at theta = 0/pi.
    Window {
        /// Half-height of the window in theta bins.
        theta_bins: usize,
        /// Half-width of the window in rho bins.
        rho_bins: usize,
    },
}

/// Peak extraction parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeakParams {
    /// Votes a peak must exceed (strictly, as OpenCV).
    pub min_votes: f32,
    /// At most this many lines, strongest first.
    pub max_lines: usize,
    /// Non-maximum suppression rule.
    pub suppression: Suppression,
}

impl Default for PeakParams {
    fn default() -> Self {
        PeakParams {
            min_votes: 0.0,
            max_lines: 16,
            suppression: Suppression::Window {
                theta_bins: 3,
                rho_bins: 3,
            },
        }
    }
}

/// A line found by the Hough transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoughLine {
    /// Distance of the line from the image origin, pixels (may be negative).
    pub rho_px: f64,
    /// Normal angle, radians in `[theta_min, theta_max)`.
    pub theta_rad: f64,
    /// Votes (sum of weights for a weighted accumulator).
    pub votes: f32,
}

/// A Hough accumulator for one frame size, reused frame after frame.
pub struct HoughAccumulator {
    params: HoughParams,
    num_theta: usize,
    num_rho: usize,
    cos_tab: Vec<f32>,
    sin_tab: Vec<f32>,
    /// `(num_theta + 2) x (num_rho + 2)`, a zero frame around the bins.
    acc: Vec<f32>,
    full_range: bool,
    /// The rho bin of the point in hand at each theta.
    bins: Vec<i32>,
}

impl HoughAccumulator {
    /// An accumulator for `width` x `height` images.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for non-positive resolutions or a range outside `[0, pi]`.
    pub fn new(params: HoughParams, width: u32, height: u32) -> Result<Self, ImageError> {
        let p = params;
        if !(p.rho_res_px.is_finite() && p.rho_res_px > 0.0) {
            return Err(invalid(
                "rho_res_px",
                format!("{} must be positive", p.rho_res_px),
            ));
        }
        if !(p.theta_res_rad.is_finite() && p.theta_res_rad > 0.0) {
            return Err(invalid(
                "theta_res_rad",
                format!("{} must be positive", p.theta_res_rad),
            ));
        }
        let pi = std::f64::consts::PI;
        if !(p.theta_min_rad >= 0.0
            && p.theta_max_rad <= pi + 1e-12
            && p.theta_min_rad < p.theta_max_rad)
        {
            return Err(invalid(
                "theta range",
                format!(
                    "[{}, {}) is not inside [0, pi]",
                    p.theta_min_rad, p.theta_max_rad
                ),
            ));
        }
        let mut num_theta =
            ((p.theta_max_rad - p.theta_min_rad) / p.theta_res_rad).floor() as usize + 1;
        // Drop a last bin that would repeat theta_min + pi (the same line seen twice).
        if num_theta > 1
            && ((p.theta_max_rad - p.theta_min_rad) - (num_theta - 1) as f64 * p.theta_res_rad)
                .abs()
                < p.theta_res_rad / 2.0
        {
            num_theta -= 1;
        }
        let max_rho = (width + height) as f64;
        let num_rho = ((2.0 * max_rho + 1.0) / p.rho_res_px).round() as usize;
        let irho = 1.0 / p.rho_res_px;
        let mut cos_tab = Vec::with_capacity(num_theta);
        let mut sin_tab = Vec::with_capacity(num_theta);
        for n in 0..num_theta {
            let a = p.theta_min_rad + n as f64 * p.theta_res_rad;
            cos_tab.push((a.cos() * irho) as f32);
            sin_tab.push((a.sin() * irho) as f32);
        }
        let full_range = p.theta_min_rad.abs() < 1e-12
            && (num_theta as f64 * p.theta_res_rad - pi).abs() < p.theta_res_rad / 2.0;
        Ok(HoughAccumulator {
            params,
            num_theta,
            num_rho,
            cos_tab,
            sin_tab,
            acc: vec![0.0; (num_theta + 2) * (num_rho + 2)],
            full_range,
            bins: vec![0; num_theta],
        })
    }

    /// Number of theta bins.
    pub fn num_theta(&self) -> usize {
        self.num_theta
    }
    /// Number of rho bins.
    pub fn num_rho(&self) -> usize {
        self.num_rho
    }

    /// Zeroes the votes.
    pub fn clear(&mut self) {
        self.acc.fill(0.0);
    }

    /// Votes of bin `(theta_bin, rho_bin)`.
    pub fn votes(&self, theta_bin: usize, rho_bin: usize) -> f32 {
        self.acc[(theta_bin + 1) * (self.num_rho + 2) + rho_bin + 1]
    }

    /// A point's votes: its rho bin at every theta first (a loop the compiler vectorises), then
    /// the adds into the accumulator (scattered, one by one).
    #[inline]
    fn vote(&mut self, u: f32, v: f32, weight: f32) {
        let stride = self.num_rho + 2;
        let off = ((self.num_rho - 1) / 2) as f32;
        for ((r, &c), &s) in self.bins.iter_mut().zip(&self.cos_tab).zip(&self.sin_tab) {
            // the cast saturates, so a point far outside the frame lands out of range
            *r = ((u * c + v * s).round_ties_even() + off) as i32;
        }
        for (n, &r) in self.bins.iter().enumerate() {
            if r >= 0 && (r as usize) < self.num_rho {
                self.acc[(n + 1) * stride + r as usize + 1] += weight;
            }
        }
    }

    /// Adds one vote per non-zero pixel of `edges`.
    ///
    /// # Errors
    /// [`ImageError::Empty`].
    pub fn accumulate(&mut self, edges: &GrayImage) -> Result<(), ImageError> {
        check_not_empty(edges)?;
        let w = edges.width() as usize;
        for (y, row) in edges.as_raw().chunks_exact(w).enumerate() {
            for (x, &p) in row.iter().enumerate() {
                if p != 0 {
                    self.vote(x as f32, y as f32, 1.0);
                }
            }
        }
        Ok(())
    }

    /// Adds, for each non-zero pixel of `edges`, a vote weighted by `weights` at that pixel.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
    pub fn accumulate_weighted(
        &mut self,
        edges: &GrayImage,
        weights: &GrayF32,
    ) -> Result<(), ImageError> {
        crate::check_same_size(edges, weights, "hough weights")?;
        check_not_empty(edges)?;
        let w = edges.width() as usize;
        for (i, (&p, &wt)) in edges.as_raw().iter().zip(weights.as_raw()).enumerate() {
            if p != 0 {
                self.vote((i % w) as f32, (i / w) as f32, wt);
            }
        }
        Ok(())
    }

    /// Adds weighted votes for explicit points `(u, v, weight)`, pixels.
    pub fn accumulate_points(&mut self, points: &[(f32, f32, f32)]) {
        for &(u, v, wt) in points {
            self.vote(u, v, wt);
        }
    }

    fn line_of(&self, n: usize, r: usize, votes: f32) -> HoughLine {
        HoughLine {
            rho_px: (r as f64 - (self.num_rho - 1) as f64 * 0.5) * self.params.rho_res_px,
            theta_rad: self.params.theta_min_rad + n as f64 * self.params.theta_res_rad,
            votes,
        }
    }

    /// Value of a neighbour bin, wrapping across theta = 0/pi when the range is full.
    fn neighbour(&self, n: isize, r: isize) -> f32 {
        let (nt, nr) = (self.num_theta as isize, self.num_rho as isize);
        let (mut n, mut r) = (n, r);
        if n < 0 || n >= nt {
            if !self.full_range {
                return 0.0;
            }
            n = n.rem_euclid(nt);
            r = nr - 1 - r;
        }
        if r < 0 || r >= nr {
            return 0.0;
        }
        self.acc[(n as usize + 1) * (self.num_rho + 2) + r as usize + 1]
    }

    /// Extracts peaks, strongest first.
    pub fn peaks(&self, p: &PeakParams) -> Vec<HoughLine> {
        let stride = self.num_rho + 2;
        let mut found: Vec<(f32, usize)> = Vec::new();
        for n in 0..self.num_theta {
            for r in 0..self.num_rho {
                let base = (n + 1) * stride + r + 1;
                let v = self.acc[base];
                if v <= p.min_votes || v <= 0.0 {
                    continue;
                }
                let is_peak = match p.suppression {
                    Suppression::OpenCv => {
                        v > self.acc[base - 1]
                            && v >= self.acc[base + 1]
                            && v > self.acc[base - stride]
                            && v >= self.acc[base + stride]
                    }
                    Suppression::Window {
                        theta_bins,
                        rho_bins,
                    } => {
                        let (tb, rb) = (theta_bins as isize, rho_bins as isize);
                        // the eight nearest first, straight from the framed accumulator: most
                        // bins fail there, before the window's far bins and their wrap tests
                        // (the same tests as the window's, so the same peaks)
                        if tb >= 1 && rb >= 1 && n >= 1 && n + 1 < self.num_theta {
                            let a = &self.acc;
                            let (up, down) = (base - stride, base + stride);
                            let earlier = [a[up - 1], a[up], a[up + 1], a[base - 1]];
                            let later = [a[base + 1], a[down - 1], a[down], a[down + 1]];
                            if earlier.iter().any(|&o| o >= v) || later.iter().any(|&o| o > v) {
                                continue;
                            }
                        }
                        let mut ok = true;
                        'win: for dn in -tb..=tb {
                            for dr in -rb..=rb {
                                if dn == 0 && dr == 0 {
                                    continue;
                                }
                                let o = self.neighbour(n as isize + dn, r as isize + dr);
                                // strictly greater than "earlier" bins, not less than "later" ones
                                let earlier = dn < 0 || (dn == 0 && dr < 0);
                                if (earlier && o >= v) || (!earlier && o > v) {
                                    ok = false;
                                    break 'win;
                                }
                            }
                        }
                        ok
                    }
                };
                if is_peak {
                    found.push((v, n * self.num_rho + r));
                }
            }
        }
        found.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        found.truncate(p.max_lines);
        found
            .iter()
            .map(|&(v, idx)| self.line_of(idx / self.num_rho, idx % self.num_rho, v))
            .collect()
    }
}

/// A line segment, pixel coordinates of its two ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// First end `(u, v)`, pixels.
    pub p0: (f64, f64),
    /// Second end `(u, v)`, pixels.
    pub p1: (f64, f64),
}

impl Segment {
    /// Length, pixels.
    pub fn length(&self) -> f64 {
        ((self.p1.0 - self.p0.0).powi(2) + (self.p1.1 - self.p0.1).powi(2)).sqrt()
    }
}

/// Parameters of the progressive probabilistic Hough transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbabilisticParams {
    /// Accumulator geometry.
    pub hough: HoughParams,
    /// Votes a line must reach before a segment is sought along it.
    pub min_votes: u32,
    /// Shortest segment kept, pixels.
    pub min_length_px: f64,
    /// Longest gap bridged inside a segment, pixels.
    pub max_gap_px: f64,
    /// Seed of the point order; the same seed gives the same segments.
    pub seed: u64,
}

/// Progressive probabilistic Hough transform: segments of the edge map, in the order found.
///
/// # Errors
/// As [`HoughAccumulator::new`], and [`ImageError::Empty`].
pub fn probabilistic_segments(
    edges: &GrayImage,
    p: &ProbabilisticParams,
) -> Result<Vec<Segment>, ImageError> {
    check_not_empty(edges)?;
    let (w, h) = (edges.width() as i64, edges.height() as i64);
    let acc = HoughAccumulator::new(p.hough, edges.width(), edges.height())?;
    // 0: empty, 1: edge not yet voted, 2: edge that has voted
    let mask: Vec<u8> = edges.as_raw().iter().map(|&v| (v != 0) as u8).collect();
    let points = shuffled_points(&mask, w, p.seed);
    let mut pp = Progressive {
        off: ((acc.num_rho - 1) / 2) as i64,
        stride: acc.num_rho + 2,
        acc,
        mask,
        w,
        h,
    };
    let mut segments = Vec::new();
    for &(x, y) in &points {
        if pp.mask[(y * w + x) as usize] != 1 {
            continue;
        }
        pp.mask[(y * w + x) as usize] = 2;
        let (best_v, best_n) = pp.vote(x, y);
        if best_v < p.min_votes as f32 {
            continue;
        }
        let theta = p.hough.theta_min_rad + best_n as f64 * p.hough.theta_res_rad;
        let ends = pp.ends(x, y, theta, p.max_gap_px);
        let seg = Segment {
            p0: (ends[1].0 as f64, ends[1].1 as f64),
            p1: (ends[0].0 as f64, ends[0].1 as f64),
        };
        let good = seg.length() >= p.min_length_px;
        pp.clear(ends, (x, y), theta, good);
        if good {
            segments.push(seg);
        }
    }
    Ok(segments)
}

/// The edge pixels of `mask` (`w` wide) in a random order from `seed`: Fisher-Yates with a
/// 64-bit xorshift*, reproducible, no dependency for a shuffle.
fn shuffled_points(mask: &[u8], w: i64, seed: u64) -> Vec<(i64, i64)> {
    let mut points: Vec<(i64, i64)> = (0..mask.len())
        .filter(|&i| mask[i] != 0)
        .map(|i| (i as i64 % w, i as i64 / w))
        .collect();
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    for i in (1..points.len()).rev() {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let j = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) % (i as u64 + 1)) as usize;
        points.swap(i, j);
    }
    points
}

/// The progressive transform's state: the accumulator and the edge mask (0 empty, 1 an edge
/// not yet voted, 2 one that has voted), `w` x `h`.
struct Progressive {
    acc: HoughAccumulator,
    mask: Vec<u8>,
    w: i64,
    h: i64,
    /// The rho index of rho 0, and the accumulator's row stride.
    off: i64,
    stride: usize,
}

impl Progressive {
    /// The accumulator cell of point `(x, y)` at angle `n`.
    fn cell(&self, x: i64, y: i64, n: usize) -> usize {
        let a = &self.acc;
        let r = ((x as f32) * a.cos_tab[n] + (y as f32) * a.sin_tab[n]).round_ties_even() as i64
            + self.off;
        (n + 1) * self.stride + r as usize + 1
    }

    /// Point `(x, y)` votes at every angle: the most votes a cell has now, and its angle.
    fn vote(&mut self, x: i64, y: i64) -> (f32, usize) {
        let (mut best_v, mut best_n) = (0f32, 0usize);
        for n in 0..self.acc.num_theta {
            let i = self.cell(x, y, n);
            let cell = &mut self.acc.acc[i];
            *cell += 1.0;
            if *cell > best_v {
                best_v = *cell;
                best_n = n;
            }
        }
        (best_v, best_n)
    }

    /// The ends of the run of edge pixels through `(x, y)` along the line of normal angle
    /// `theta`, both ways, bridging gaps up to `max_gap_px`.
    fn ends(&self, x: i64, y: i64, theta: f64, max_gap_px: f64) -> [(i64, i64); 2] {
        let (dx, dy) = (-theta.sin(), theta.cos());
        let step = 1.0 / dx.abs().max(dy.abs());
        let (sx, sy) = (dx * step, dy * step);
        let mut ends = [(x, y), (x, y)];
        for (k, sign) in [1.0f64, -1.0].into_iter().enumerate() {
            let (mut fx, mut fy) = (x as f64, y as f64);
            let mut gap = 0.0;
            loop {
                fx += sign * sx;
                fy += sign * sy;
                let (ix, iy) = (fx.round() as i64, fy.round() as i64);
                if ix < 0 || iy < 0 || ix >= self.w || iy >= self.h {
                    break;
                }
                if self.mask[(iy * self.w + ix) as usize] != 0 {
                    gap = 0.0;
                    ends[k] = (ix, iy);
                } else {
                    gap += step.hypot(0.0);
                    if gap > max_gap_px {
                        break;
                    }
                }
            }
        }
        ends
    }

    /// Clears the pixels between `ends` (found from `seed` at normal angle `theta`); when the
    /// segment is kept (`good`), its neighbours within a pixel of the line too, and those that
    /// had voted take their votes back.
    fn clear(&mut self, ends: [(i64, i64); 2], seed: (i64, i64), theta: f64, good: bool) {
        let (x, y) = seed;
        let n_steps = ((ends[0].0 - ends[1].0)
            .abs()
            .max((ends[0].1 - ends[1].1).abs())) as usize;
        for i in 0..=n_steps {
            let t = if n_steps == 0 {
                0.0
            } else {
                i as f64 / n_steps as f64
            };
            let ix = (ends[1].0 as f64 + t * (ends[0].0 - ends[1].0) as f64).round() as i64;
            let iy = (ends[1].1 as f64 + t * (ends[0].1 - ends[1].1) as f64).round() as i64;
            for (qx, qy) in [
                (ix, iy),
                (ix + 1, iy),
                (ix - 1, iy),
                (ix, iy + 1),
                (ix, iy - 1),
            ] {
                if qx < 0 || qy < 0 || qx >= self.w || qy >= self.h {
                    continue;
                }
                let q = (qy * self.w + qx) as usize;
                if self.mask[q] == 0 || ((qx, qy) != (ix, iy) && !good) {
                    continue;
                }
                // Neighbours off the exact line are taken only along a kept segment (edge width).
                if (qx, qy) != (ix, iy) {
                    let dist =
                        ((qx - x) as f64 * theta.cos() + (qy - y) as f64 * theta.sin()).abs();
                    if dist > 1.0 {
                        continue;
                    }
                }
                if good && self.mask[q] == 2 {
                    for n in 0..self.acc.num_theta {
                        let c = self.cell(qx, qy, n);
                        self.acc.acc[c] -= 1.0;
                    }
                }
                self.mask[q] = 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn draw_line(img: &mut GrayImage, rho: f64, theta: f64) {
        let (c, s) = (theta.cos(), theta.sin());
        for v in 0..img.height() {
            for u in 0..img.width() {
                if (u as f64 * c + v as f64 * s - rho).abs() < 0.5 {
                    img.put_pixel(u, v, image::Luma([255]));
                }
            }
        }
    }

    #[test]
    fn finds_lines_with_sub_degree_resolution() {
        let mut img = GrayImage::new(200, 150);
        draw_line(&mut img, 60.0, 0.3);
        draw_line(&mut img, 90.0, 1.9);
        let p = HoughParams {
            theta_res_rad: 0.25f64.to_radians(),
            ..Default::default()
        };
        let mut acc = HoughAccumulator::new(p, 200, 150).unwrap();
        acc.accumulate(&img).unwrap();
        let lines = acc.peaks(&PeakParams {
            min_votes: 50.0,
            max_lines: 2,
            ..Default::default()
        });
        assert_eq!(lines.len(), 2);
        let mut got: Vec<(f64, f64)> = lines.iter().map(|l| (l.rho_px, l.theta_rad)).collect();
        got.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert!(
            (got[0].0 - 60.0).abs() <= 1.0 && (got[0].1 - 0.3).abs() <= 0.005,
            "{got:?}"
        );
        assert!(
            (got[1].0 - 90.0).abs() <= 1.0 && (got[1].1 - 1.9).abs() <= 0.005,
            "{got:?}"
        );
    }

    /// Peaks by the window rule, bin by bin through `votes`: the independent truth for
    /// [`HoughAccumulator::peaks`] (wrapping across theta = 0/pi with rho mirrored).
    fn brute_peaks(
        acc: &HoughAccumulator,
        tb: isize,
        rb: isize,
        max: usize,
    ) -> Vec<(usize, usize)> {
        let (nt, nr) = (acc.num_theta() as isize, acc.num_rho() as isize);
        let at = |n: isize, r: isize| -> f32 {
            let (n, r) = if (0..nt).contains(&n) {
                (n, r)
            } else {
                (n.rem_euclid(nt), nr - 1 - r)
            };
            if (0..nr).contains(&r) {
                acc.votes(n as usize, r as usize)
            } else {
                0.0
            }
        };
        let mut found = Vec::new();
        for n in 0..nt {
            for r in 0..nr {
                let v = at(n, r);
                if v <= 0.0 {
                    continue;
                }
                let peak = (-tb..=tb).all(|dn| {
                    (-rb..=rb).all(|dr| {
                        let o = at(n + dn, r + dr);
                        let earlier = dn < 0 || (dn == 0 && dr < 0);
                        (dn == 0 && dr == 0) || if earlier { o < v } else { o <= v }
                    })
                });
                if peak {
                    found.push((v, n as usize, r as usize));
                }
            }
        }
        found.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        found
            .into_iter()
            .take(max)
            .map(|(_, n, r)| (n, r))
            .collect()
    }

    #[test]
    fn window_peaks_are_the_brute_force_window_peaks() {
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f32 / (1u64 << 31) as f32
        };
        let mut acc = HoughAccumulator::new(
            HoughParams {
                theta_res_rad: 3f64.to_radians(),
                ..HoughParams::default()
            },
            40,
            30,
        )
        .unwrap();
        // a few lines' worth of points and scattered ones, with weights: ties and plateaus too
        let pts: Vec<(f32, f32, f32)> = (0..300)
            .map(|_| (40.0 * next(), 30.0 * next(), (1.0 + 3.0 * next()).round()))
            .collect();
        acc.accumulate_points(&pts);
        for (tb, rb) in [(1, 1), (2, 3), (3, 3), (0, 2), (4, 1)] {
            let p = PeakParams {
                min_votes: 0.0,
                max_lines: 40,
                suppression: Suppression::Window {
                    theta_bins: tb,
                    rho_bins: rb,
                },
            };
            let got: Vec<(usize, usize)> = acc
                .peaks(&p)
                .iter()
                .map(|l| {
                    let n = ((l.theta_rad - acc.params.theta_min_rad) / acc.params.theta_res_rad)
                        .round() as usize;
                    let r = (l.rho_px / acc.params.rho_res_px + (acc.num_rho() - 1) as f64 * 0.5)
                        .round() as usize;
                    (n, r)
                })
                .collect();
            assert_eq!(
                got,
                brute_peaks(&acc, tb as isize, rb as isize, 40),
                "{tb} {rb}"
            );
        }
    }

    #[test]
    fn window_suppression_wraps_at_pi() {
        // A nearly vertical line with a small negative slope votes near theta = pi (rho < 0) and near
        // theta = 0: the full-range window must keep only one of the two.
        let mut img = GrayImage::new(120, 120);
        draw_line(&mut img, -40.0, PI - 0.004);
        let mut acc = HoughAccumulator::new(HoughParams::default(), 120, 120).unwrap();
        assert_eq!(acc.num_theta(), 180);
        acc.accumulate(&img).unwrap();
        let wrap = acc.peaks(&PeakParams {
            min_votes: 30.0,
            max_lines: 10,
            suppression: Suppression::Window {
                theta_bins: 3,
                rho_bins: 3,
            },
        });
        assert_eq!(wrap.len(), 1, "{wrap:?}");
        let l = wrap[0];
        let (c, s) = (l.theta_rad.cos(), l.theta_rad.sin());
        // it is the same line: u at v = 60 agrees
        let u_true = (-40.0 - 60.0 * (PI - 0.004).sin()) / (PI - 0.004).cos();
        assert!(((l.rho_px - 60.0 * s) / c - u_true).abs() < 1.5, "{l:?}");
    }

    #[test]
    fn theta_window_and_weights() {
        let mut img = GrayImage::new(100, 100);
        draw_line(&mut img, 50.0, 0.0);
        draw_line(&mut img, 50.0, PI / 2.0);
        let p = HoughParams {
            theta_min_rad: 1.2,
            theta_max_rad: 2.0,
            ..Default::default()
        };
        let mut acc = HoughAccumulator::new(p, 100, 100).unwrap();
        acc.accumulate(&img).unwrap();
        let lines = acc.peaks(&PeakParams {
            min_votes: 20.0,
            max_lines: 5,
            ..Default::default()
        });
        assert!(!lines.is_empty() && lines.iter().all(|l| (1.2..2.0).contains(&l.theta_rad)));
        assert!(
            (lines[0].theta_rad - PI / 2.0).abs() < 0.01 && (lines[0].rho_px - 50.0).abs() <= 1.0
        );
        let weights = GrayF32::from_pixel(100, 100, image::Luma([2.5]));
        let mut acc2 = HoughAccumulator::new(p, 100, 100).unwrap();
        acc2.accumulate_weighted(&img, &weights).unwrap();
        let l2 = acc2.peaks(&PeakParams {
            min_votes: 20.0,
            max_lines: 1,
            ..Default::default()
        });
        assert!((l2[0].votes - 2.5 * lines[0].votes).abs() < 1e-3);
        assert!(HoughAccumulator::new(
            HoughParams {
                rho_res_px: 0.0,
                ..Default::default()
            },
            10,
            10
        )
        .is_err());
        assert!(HoughAccumulator::new(
            HoughParams {
                theta_max_rad: 4.0,
                ..Default::default()
            },
            10,
            10
        )
        .is_err());
    }

    #[test]
    fn probabilistic_recovers_segment_ends() {
        let mut img = GrayImage::new(160, 120);
        for u in 20..=130 {
            img.put_pixel(u, 40, image::Luma([255]));
        }
        for v in 10..=100 {
            img.put_pixel(90, v, image::Luma([255]));
        }
        let p = ProbabilisticParams {
            hough: HoughParams::default(),
            min_votes: 30,
            min_length_px: 30.0,
            max_gap_px: 3.0,
            seed: 7,
        };
        let segs = probabilistic_segments(&img, &p).unwrap();
        assert_eq!(segs.len(), 2, "{segs:?}");
        let again = probabilistic_segments(&img, &p).unwrap();
        assert_eq!(segs, again, "seeded: reproducible");
        let near =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() <= 2.0 && (a.1 - b.1).abs() <= 2.0;
        let has = |a: (f64, f64), b: (f64, f64)| {
            segs.iter()
                .any(|s| (near(s.p0, a) && near(s.p1, b)) || (near(s.p0, b) && near(s.p1, a)))
        };
        assert!(has((20.0, 40.0), (130.0, 40.0)), "{segs:?}");
        // the vertical one may be split by the crossing; its ends still lie on it
        assert!(
            segs.iter()
                .any(|s| (s.p0.0 - 90.0).abs() < 1.0 && s.length() > 40.0),
            "{segs:?}"
        );
    }
}
