//! Acquisition: runway hypotheses from the whole frame, given the horizon.
//!
//! The runway's edges are parallel on the ground, so in the image they meet at a vanishing point
//! on the ground's vanishing line, a few pixels above the visible horizon. The search:
//! 1. Canny edges below the horizon; each edge pixel's tangent is extended to the horizon and
//!    votes, weighted by its gradient, for where it meets it, in two tallies by polarity (brighter
//!    on the left or on the right of the line seen from below, i.e. a left or a right edge of a
//!    dark strip).
//! 2. For each vanishing-point candidate, the pencil of lines through it: the pixels whose tangent
//!    points at it vote for their line's slope, again by polarity.
//! 3. Each pair of a left-type and a right-type line is a strip; it is scored along its depth by
//!    how much darker its inside is than the ground beside it and by the edge support along both
//!    lines (every pair roughly first, a few samples a row, the best of each vanishing point in
//!    full). The strip's near end (the threshold) is where both stop.
//!
//! The best few strips go on to the pose refinement, which decides.

use crate::horizon::profile::bilinear;
use alight_image::canny::{Canny, CannyParams};
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// Tuning of the acquisition search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchParams {
    /// Canny thresholds (L1 Sobel units).
    pub canny: CannyParams,
    /// Bin of the vanishing-point tally along the horizon, pixels.
    pub vp_bin_px: f64,
    /// Vanishing-point candidates kept.
    pub vp_candidates: usize,
    /// More from the edge pixels within `near_band` of the frame's height below the horizon.
    pub near_vp_candidates: usize,
    /// Depth of that band, as a fraction of the frame's height.
    pub near_band: f64,
    /// A pixel's tangent must point within this angle of a candidate vanishing point, degrees.
    pub pencil_tolerance_deg: f64,
    /// Strips kept for refinement.
    pub strips: usize,
    /// Least darkness of a strip's inside against its sides, gray levels.
    pub min_contrast: f32,
    /// A vanishing point's line pairs scored in full, best first by a rough score (a few
    /// samples a row); `usize::MAX` scores every pair in full.
    pub full_per_vp: usize,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            canny: CannyParams {
                low: 24.0,
                high: 60.0,
                norm: alight_image::canny::Norm::L1,
            },
            vp_bin_px: 2.0,
            vp_candidates: 4,
            near_vp_candidates: 2,
            near_band: 0.2,
            pencil_tolerance_deg: 4.0,
            strips: 8,
            min_contrast: 5.0,
            // at most two strips of one vanishing point go on, so six is margin enough
            full_per_vp: 6,
        }
    }
}

/// Samples of a strip row's inside and sides in the full score, at most (about one a pixel).
const FULL_SAMPLES: usize = 64;
/// The same in the rough score that ranks a vanishing point's pairs first
/// ([`SearchParams::full_per_vp`]).
const ROUGH_SAMPLES: usize = 8;

/// A runway hypothesis: a vanishing point, two lines through it and the threshold depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strip {
    /// Vanishing point, pixels.
    pub vp: Point2<f64>,
    /// Left threshold corner, pixels.
    pub threshold_left: Point2<f64>,
    /// Right threshold corner, pixels.
    pub threshold_right: Point2<f64>,
    /// Score: mean darkness contrast (gray levels) times the square root of the depth (pixels).
    pub score: f64,
    /// Where a bright band across the dark run stops short of its near end, the band's near
    /// edge (left and right, pixels): the threshold's bars when paved ground goes on before the
    /// threshold (a blast pad, a displaced threshold), the other hypothesis of the threshold.
    pub bars: Option<(Point2<f64>, Point2<f64>)>,
}

impl Strip {
    /// The same strip with its threshold at the bars, when it has them.
    pub fn at_bars(&self) -> Option<Strip> {
        self.bars.map(|(l, r)| Strip {
            threshold_left: l,
            threshold_right: r,
            bars: None,
            ..*self
        })
    }
}

struct EdgePixel {
    p: Point2<f64>,
    tangent: Vector2<f64>,
    /// Gradient (dark to bright), Sobel units.
    grad: Vector2<f64>,
    mag: f64,
}

/// The search, owning its buffers for one frame size.
pub struct StripSearch {
    p: SearchParams,
    canny: Canny,
    edges: GrayImage,
    pixels: Vec<EdgePixel>,
}

/// Frame of the horizon: `origin` on it, `along` its unit direction (u increasing), `down` its
/// unit normal toward the ground.
#[derive(Clone, Copy, Debug)]
pub struct HorizonFrame {
    /// A point on the horizon, pixels.
    pub origin: Point2<f64>,
    /// Unit direction along the horizon.
    pub along: Vector2<f64>,
    /// Unit normal toward the ground.
    pub down: Vector2<f64>,
}

impl StripSearch {
    /// A search for `width` x `height` frames.
    pub fn new(p: SearchParams, width: u32, height: u32) -> Self {
        StripSearch {
            p,
            canny: Canny::new(width, height),
            edges: GrayImage::new(width, height),
            pixels: Vec::new(),
        }
    }

    /// Runway strips in `frame` below the horizon `hz`, best first.
    pub fn strips(&mut self, frame: &GrayImage, hz: &HorizonFrame) -> Vec<Strip> {
        if self
            .canny
            .detect(frame, &mut self.edges, &self.p.canny)
            .is_err()
        {
            return vec![];
        }
        self.collect_pixels(hz);
        let vps = self.vanishing_candidates(frame, hz);
        let mut strips = Vec::new();
        for vp in vps {
            strips.extend(self.strips_at(frame, hz, &vp));
        }
        strips.sort_by(|a, b| b.score.total_cmp(&a.score));
        // drop near-duplicates (the same strip from neighbouring candidates)
        let mut kept: Vec<Strip> = Vec::new();
        for s in strips {
            let dup = kept.iter().any(|k| {
                (k.threshold_left - s.threshold_left).norm() < 3.0
                    && (k.threshold_right - s.threshold_right).norm() < 3.0
            });
            // at most two strips from one vanishing point, so others get their turn
            let same_vp = kept.iter().filter(|k| (k.vp - s.vp).norm() < 1.0).count();
            if !dup && same_vp < 2 {
                kept.push(s);
            }
            if kept.len() == self.p.strips {
                break;
            }
        }
        kept
    }

    fn collect_pixels(&mut self, hz: &HorizonFrame) {
        self.pixels.clear();
        let (gx, gy) = self.canny.gradients();
        let (w, h) = self.edges.dimensions();
        for v in 1..h - 1 {
            for u in 1..w - 1 {
                if self.edges.get_pixel(u, v)[0] == 0 {
                    continue;
                }
                let p = Point2::new(u as f64, v as f64);
                if hz.down.dot(&(p - hz.origin)) < 2.0 {
                    continue;
                }
                let g = Vector2::new(gx.get_pixel(u, v)[0] as f64, gy.get_pixel(u, v)[0] as f64);
                let mag = g.norm();
                if mag < 1.0 {
                    continue;
                }
                self.pixels.push(EdgePixel {
                    p,
                    tangent: Vector2::new(-g.y, g.x) / mag,
                    grad: g,
                    mag,
                });
            }
        }
    }

    /// Stage 1: where the edge pixels' tangents meet the horizon, by polarity.
    fn vanishing_candidates(&self, frame: &GrayImage, hz: &HorizonFrame) -> Vec<Point2<f64>> {
        let (w, h) = frame.dimensions();
        let lo = -(w as f64) * 1.5;
        let hi = (w as f64) * 1.5;
        let bins = ((hi - lo) / self.p.vp_bin_px) as usize + 1;
        // two tallies: every edge pixel, and those near the horizon only, where a far runway's
        // short edges are not outvoted by the long edges of the fields in front
        let near = self.p.near_band * h as f64;
        let mut tally = [
            [vec![0.0f64; bins], vec![0.0f64; bins]],
            [vec![0.0f64; bins], vec![0.0f64; bins]],
        ];
        let min_sin = 8f64.to_radians().sin();
        let c = Point2::new(w as f64 / 2.0, 0.0);
        // horizon coordinate of the image centre column, so the tally is centred on the image
        let s_c = hz.along.dot(&(c - hz.origin));
        for e in &self.pixels {
            let mut t = e.tangent;
            if t.dot(&hz.down) > 0.0 {
                t = -t; // toward the horizon
            }
            let tn = t.dot(&hz.down);
            if -tn < min_sin {
                continue;
            }
            let y = hz.down.dot(&(e.p - hz.origin));
            let lambda = -y / tn;
            let s = hz.along.dot(&(e.p - hz.origin)) + lambda * t.dot(&hz.along) - s_c;
            if s < lo || s >= hi {
                continue;
            }
            let left_side = Vector2::new(t.y, -t.x);
            let b = ((s - lo) / self.p.vp_bin_px) as usize;
            let side = usize::from(e.grad.dot(&left_side) <= 0.0);
            // weighted by 1/depth, a line votes by the log of its extent in depth: a far
            // runway's short edges near the horizon count as much as a field's long ones
            let vote = e.mag / y.max(4.0);
            tally[0][side][b] += vote;
            if y <= near {
                tally[1][side][b] += vote;
            }
        }
        let sep = (10.0 / self.p.vp_bin_px) as usize;
        let mut out: Vec<usize> = Vec::new();
        for (k, [left, right]) in tally.iter().enumerate() {
            let (left, right) = (smooth(left, 3), smooth(right, 3));
            let score: Vec<f64> = left
                .iter()
                .zip(&right)
                .map(|(a, b)| (a * b).sqrt())
                .collect();
            let count = if k == 0 {
                self.p.vp_candidates
            } else {
                self.p.near_vp_candidates
            };
            for i in peaks(&score, count, sep) {
                if out.iter().all(|&o| o.abs_diff(i) >= sep) {
                    out.push(i);
                }
            }
        }
        out.into_iter()
            .map(|i| {
                let s = lo + (i as f64 + 0.5) * self.p.vp_bin_px + s_c;
                hz.origin + hz.along * s
            })
            .collect()
    }

    /// Stages 2-3 at one vanishing point.
    fn strips_at(&self, frame: &GrayImage, hz: &HorizonFrame, vp: &Point2<f64>) -> Vec<Strip> {
        // slope q = 100 * along / down of (p - vp): the line's offset at 100 px below the VP
        const QMAX: f64 = 400.0;
        const QBIN: f64 = 0.5;
        let bins = (2.0 * QMAX / QBIN) as usize;
        let mut left = vec![0.0f64; bins];
        let mut right = vec![0.0f64; bins];
        let tol = self.p.pencil_tolerance_deg.to_radians().sin();
        for e in &self.pixels {
            let r = e.p - vp;
            let y = r.dot(&hz.down);
            if y < 3.0 {
                continue;
            }
            let up = -r / r.norm();
            if (e.tangent.x * up.y - e.tangent.y * up.x).abs() > tol {
                continue;
            }
            let q = 100.0 * r.dot(&hz.along) / y;
            if q.abs() >= QMAX {
                continue;
            }
            let b = ((q + QMAX) / QBIN) as usize;
            let left_side = Vector2::new(up.y, -up.x);
            // by 1/depth, as the vanishing-point tally
            let vote = e.mag / y;
            if e.grad.dot(&left_side) > 0.0 {
                left[b] += vote;
            } else {
                right[b] += vote;
            }
        }
        let left = smooth(&left, 2);
        let right = smooth(&right, 2);
        let lp = peaks(&left, 8, 2);
        let rp = peaks(&right, 8, 2);
        let q_of = |i: usize| (i as f64 + 0.5) * QBIN - QMAX;
        // every pair scored with a few samples a row first, the best of them again in full
        let mut rough: Vec<(f64, f64, f64)> = lp
            .iter()
            .flat_map(|&i| rp.iter().map(move |&j| (q_of(i), q_of(j))))
            .filter(|(ql, qr)| qr - ql >= 1.0)
            .filter_map(|(ql, qr)| {
                let s = self.score_strip(frame, hz, vp, ql, qr, ROUGH_SAMPLES)?;
                Some((s.score, ql, qr))
            })
            .collect();
        rough.sort_by(|a, b| b.0.total_cmp(&a.0));
        rough
            .iter()
            .take(self.p.full_per_vp)
            .filter_map(|&(_, ql, qr)| self.score_strip(frame, hz, vp, ql, qr, FULL_SAMPLES))
            .collect()
    }

    /// Darkness and edge support of the strip between slopes `ql < qr` below `vp`, each row's
    /// inside and sides the means of up to `samples` samples.
    fn score_strip(
        &self,
        frame: &GrayImage,
        hz: &HorizonFrame,
        vp: &Point2<f64>,
        ql: f64,
        qr: f64,
        samples: usize,
    ) -> Option<Strip> {
        let (w, h) = frame.dimensions();
        let at = |y: f64, q: f64| vp + hz.down * y + hz.along * (q * y / 100.0);
        let inside = |p: &Point2<f64>| {
            p.x >= 1.0 && p.y >= 1.0 && p.x <= w as f64 - 2.0 && p.y <= h as f64 - 2.0
        };
        let mean = |y: f64, qa: f64, qb: f64| -> Option<f32> {
            let (a, b) = (at(y, qa), at(y, qb));
            let n = ((b - a).norm().ceil() as usize).clamp(2, samples);
            let mut sum = 0.0;
            for k in 0..n {
                let p = a + (b - a) * ((k as f64 + 0.5) / n as f64);
                sum += bilinear(frame, p.x, p.y)?;
            }
            Some(sum / n as f32)
        };
        let mut contrast = Vec::new();
        let mut y = 2.0;
        loop {
            let (a, b) = (at(y, ql), at(y, qr));
            if !inside(&a) || !inside(&b) {
                break;
            }
            let width_px = (b - a).norm();
            // flanks a strip-width wide (1 to 12 px), one pixel off the lines
            let f = (width_px.clamp(1.0, 12.0) + 1.0) * 100.0 / y;
            let g = 100.0 / y;
            let inner = if width_px > 2.5 { g } else { 0.0 };
            let (Some(mi), Some(ml), Some(mr)) = (
                mean(y, ql + inner, qr - inner),
                mean(y, ql - f, ql - g),
                mean(y, qr + g, qr + f),
            ) else {
                break;
            };
            contrast.push(ml.min(mr) - mi);
            y += 1.0;
        }
        let (first, last, sum) = darkest_run(&contrast, self.p.min_contrast)?;
        let len = last - first + 1;
        if len < 4 || first as f64 > 0.8 * last as f64 {
            return None;
        }
        let y_thr = 2.0 + last as f64 + 0.5;
        let bars = bright_band_before(&contrast, first, last).map(|k| {
            let y = 2.0 + k as f64 + 0.5;
            (at(y, ql), at(y, qr))
        });
        Some(Strip {
            vp: *vp,
            threshold_left: at(y_thr, ql),
            threshold_right: at(y_thr, qr),
            // mean contrast times the root of the depth: deep strips (big fields) do not crowd
            // out a small dark runway
            score: sum / (len as f64).sqrt(),
            bars,
        })
    }
}

/// The near edge (row index) of the bright band nearest the dark run's near end `last` that is
/// still some way short of it, scanning the run `first..=last` of `contrast` (the sides' gray
/// level less the inside's): a row brighter inside than the darker side. Short means at least
/// [`MIN_PAD_ROWS`] rows and a tenth of the run's depth before the end, so that a threshold at
/// the run's end, whose bars lie just inside it, gives none.
fn bright_band_before(contrast: &[f32], first: usize, last: usize) -> Option<usize> {
    let margin = MIN_PAD_ROWS.max((last - first) / 10);
    let end = last.checked_sub(margin)?;
    (first + 1..=end).rev().find(|&k| contrast[k] < 0.0)
}

/// Least depth of paved ground before a threshold (rows) for the bars to be a hypothesis of
/// their own.
const MIN_PAD_ROWS: usize = 3;

fn smooth(v: &[f64], r: usize) -> Vec<f64> {
    // triangular kernel of half-width r
    let n = v.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(r);
            let (s, wsum) =
                v[lo..(i + r + 1).min(n)]
                    .iter()
                    .enumerate()
                    .fold((0.0, 0.0), |(s, ws), (k, x)| {
                        let w = (r + 1 - i.abs_diff(lo + k)) as f64;
                        (s + x * w, ws + w)
                    });
            s / wsum
        })
        .collect()
}

/// Indices of up to `count` local maxima of `v`, largest first, at least `sep` bins apart and
/// above a tenth of the largest.
fn peaks(v: &[f64], count: usize, sep: usize) -> Vec<usize> {
    let max = v.iter().cloned().fold(0.0, f64::max);
    if max <= 0.0 {
        return vec![];
    }
    let mut idx: Vec<usize> = (1..v.len().saturating_sub(1))
        .filter(|&i| v[i] >= v[i - 1] && v[i] > v[i + 1] && v[i] > 0.1 * max)
        .collect();
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]));
    let mut out: Vec<usize> = Vec::new();
    for i in idx {
        if out.iter().all(|&o| o.abs_diff(i) >= sep) {
            out.push(i);
            if out.len() == count {
                break;
            }
        }
    }
    out
}

/// The dark run between the far end and the threshold: the run of rows whose `contrast` (gray
/// levels) exceeds `tau`, gaps of markings allowed (up to 3 rows or a quarter of the run), of
/// the most contrast in all (a stray dark blip nearer the vanishing point does not start it).
/// Its first and last rows and its summed contrast.
fn darkest_run(contrast: &[f32], tau: f32) -> Option<(usize, usize, f64)> {
    let mut best: Option<(usize, usize, f64)> = None;
    let mut run: Option<(usize, usize, f64)> = None;
    let mut gap = 0usize;
    for (k, &c) in contrast.iter().enumerate() {
        if c > tau {
            let r = run.get_or_insert((k, k, 0.0));
            r.1 = k;
            r.2 += c as f64;
            gap = 0;
        } else if let Some(r) = run {
            gap += 1;
            if gap > 3usize.max((k - r.0) / 4) {
                if best.is_none_or(|b| r.2 > b.2) {
                    best = Some(r);
                }
                run = None;
            }
        }
    }
    if let Some(r) = run {
        if best.is_none_or(|b| r.2 > b.2) {
            best = Some(r);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bars_are_a_hypothesis_only_short_of_the_dark_run_s_end() {
        // rows from the far end: dark runway, the bars bright (negative contrast), then the
        // pad dark again for 8 rows
        let mut c = vec![30.0f32; 40];
        for v in &mut c[28..31] {
            *v = -20.0;
        }
        assert_eq!(bright_band_before(&c, 0, 39), Some(30));
        // the bars at the run's very end (no pad): no second hypothesis
        let mut d = vec![30.0f32; 40];
        for v in &mut d[37..39] {
            *v = -20.0;
        }
        assert_eq!(bright_band_before(&d, 0, 39), None);
        // no bright row at all
        assert_eq!(bright_band_before(&[30.0; 40], 0, 39), None);
    }
}
