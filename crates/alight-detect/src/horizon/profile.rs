//! Sampling the image along lines and locating the sky's edge on a profile.

use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// Bilinear sample at `(u, v)` pixels (pixel centres at integers) of an 8-bit or float gray
/// image; `None` outside the image.
#[inline]
pub fn bilinear<P>(img: &image::ImageBuffer<image::Luma<P>, Vec<P>>, u: f64, v: f64) -> Option<f32>
where
    P: image::Primitive + Into<f32>,
{
    let (w, h) = (img.width() as f64, img.height() as f64);
    if !(u >= 0.0 && v >= 0.0 && u <= w - 1.0 && v <= h - 1.0) {
        return None;
    }
    // u, v >= 0: truncation is the floor; the next column and row are the last ones again at
    // the far border, where the weight on them is 0
    let (x0, y0) = (u as u32 as usize, v as u32 as usize);
    let width = img.width() as usize;
    let dx = usize::from(x0 + 1 < width);
    let dy = if y0 + 1 < img.height() as usize {
        width
    } else {
        0
    };
    let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
    let raw = img.as_raw();
    let i = y0 * width + x0;
    let (p00, p10): (f32, f32) = (raw[i].into(), raw[i + dx].into());
    let (p01, p11): (f32, f32) = (raw[i + dy].into(), raw[i + dy + dx].into());
    let top = p00 + (p10 - p00) * fx;
    let bottom = p01 + (p11 - p01) * fx;
    Some(top + (bottom - top) * fy)
}

/// Points along `line` inside the image every `step_px`, keeping `margin_px` from the border.
pub fn stations(
    line: &Line2,
    width: u32,
    height: u32,
    step_px: f64,
    margin_px: f64,
) -> Vec<Point2<f64>> {
    let Some((a, b)) = line.clip(width, height) else {
        return vec![];
    };
    let len = (b - a).norm();
    let dir = (b - a) / len.max(1e-9);
    let n = (len / step_px).floor() as usize;
    (0..=n)
        .map(|i| a + dir * (i as f64 * step_px))
        .filter(|p| {
            p.x >= margin_px
                && p.y >= margin_px
                && p.x <= width as f64 - 1.0 - margin_px
                && p.y <= height as f64 - 1.0 - margin_px
        })
        .collect()
}

/// Samples `img` from `start` along `dir` (unit) at offsets `s = -r..=r` (1 px) into `out`;
/// false when any sample is outside the image.
pub fn sample(
    img: &GrayImage,
    start: &Point2<f64>,
    dir: &Vector2<f64>,
    r: i32,
    out: &mut Vec<f32>,
) -> bool {
    out.clear();
    for s in -r..=r {
        let p = start + dir * s as f64;
        match bilinear(img, p.x, p.y) {
            Some(v) => out.push(v),
            None => return false,
        }
    }
    true
}

/// The sky's edge ([`sky_edge`]) on profiles across `line` every `step_px`, each running
/// `half_px` either side of it from the sky (the side of `sky`) into the ground, pixels: the
/// horizon's own points, curved as the lens shows it, not their line.
pub fn sky_edge_points(
    img: &GrayImage,
    line: &Line2,
    sky: &Point2<f64>,
    step_px: f64,
    half_px: i32,
    min_contrast: f32,
) -> Vec<Point2<f64>> {
    let to_sky = alight_geometry::attitude::toward_sky(line, sky);
    let down = -to_sky;
    let mut prof = Vec::new();
    stations(line, img.width(), img.height(), step_px, 2.0)
        .into_iter()
        .filter_map(|p| {
            if !sample(img, &p, &down, half_px, &mut prof) {
                return None;
            }
            sky_edge(&prof, min_contrast).map(|(t, _)| p + down * (t - half_px as f64))
        })
        .collect()
}

/// Where the sky ends on a profile running from sky (index 0) into the ground.
///
/// The sky is smooth; where it ends the profile steps toward the ground's level, sharply at a sea
/// horizon, or by a first step onto a haze band over far land, with more steps (treelines) below.
/// The sky's edge is the *first* step from the sky side whose strength is a good share
/// (`relative`) of the profile's strongest, located sub-pixel by a parabola through the peak of the
/// smoothed derivative. Returns the position as an offset from the first sample and the contrast
/// across the step, or `None` when the profile has no step worth the name.
pub fn sky_edge(p: &[f32], min_contrast: f32) -> Option<(f64, f32)> {
    sky_edge_with(p, min_contrast, 0.25)
}

/// [`sky_edge`] with the share of the strongest step a first step needs.
pub fn sky_edge_with(p: &[f32], min_contrast: f32, relative: f32) -> Option<(f64, f32)> {
    let n = p.len();
    if n < 8 {
        return None;
    }
    let top = (p[0] + p[1] + p[2]) / 3.0;
    let bottom = (p[n - 1] + p[n - 2] + p[n - 3]) / 3.0;
    let _sign = (bottom - top).signum();
    let m = n.min(256);
    let mut d = smoothed_derivative(p);
    for v in &mut d[..m] {
        *v = v.abs();
    }
    let max = d[2..m - 2].iter().cloned().fold(0.0, f32::max);
    let threshold = (relative * max).max(min_contrast / 6.0);
    if max * 3.0 < min_contrast {
        return None;
    }
    first_peak(p, &d[..m], threshold)
}

/// The derivative of a profile (its first 256 samples) with [1 2 1] smoothing,
/// `(p[i+2] + p[i+1] - p[i-1] - p[i-2]) / 6`, gray levels per sample; 0 at the two ends.
fn smoothed_derivative(p: &[f32]) -> [f32; 256] {
    let m = p.len().min(256);
    let mut d = [0f32; 256];
    smoothed_derivative_into(&p[..m], &mut d[..m]);
    d
}

/// [`smoothed_derivative`] of a profile of any length into `d` (as long as `p`).
pub(super) fn smoothed_derivative_into(p: &[f32], d: &mut [f32]) {
    let m = p.len().min(d.len());
    d[..m].fill(0.0);
    for i in 2..m.saturating_sub(2) {
        d[i] = (p[i + 2] + p[i + 1] - p[i - 1] - p[i - 2]) / 6.0;
    }
}

/// Where the vertex of the parabola through `(-1, a)`, `(0, b)`, `(1, c)` lies, within half a
/// sample of the middle one: the sub-sample position of a maximum at `b`; 0 when the three do
/// not bend down (no maximum there).
pub(crate) fn parabola_peak(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den < 0.0 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// The first local maximum of the step strength `d` (one per profile sample) at `threshold` or
/// more, sub-pixel by a parabola, with the profile's contrast across it over 6 samples.
fn first_peak(p: &[f32], d: &[f32], threshold: f32) -> Option<(f64, f32)> {
    let n = p.len();
    for i in 3..d.len().saturating_sub(3) {
        if d[i] >= threshold && d[i] >= d[i - 1] && d[i] > d[i + 1] {
            let off = parabola_peak(d[i - 1] as f64, d[i] as f64, d[i + 1] as f64);
            let lo = p[i.saturating_sub(3)];
            let hi = p[(i + 3).min(n - 1)];
            return Some((i as f64 + off, (hi - lo).abs()));
        }
    }
    None
}

/// [`sky_edge`] on the derivative's excess over the sky's own trend: the median derivative of
/// the profile's first quarter (taken to be sky), the first step needing a quarter of the
/// strongest excess or `k` robust standard deviations of the sky's derivative, whichever is less
/// (but at least the contrast floor). A thermal sky brightens steadily toward the horizon, and
/// the faint step where it ends is small beside the surf lines below it; without the trend, the
/// steady ramp itself passes for the first step.
pub fn sky_edge_over_trend(p: &[f32], min_contrast: f32, k: f32) -> Option<(f64, f32)> {
    let n = p.len();
    if n < 12 {
        return None;
    }
    let m = n.min(256);
    let ds = smoothed_derivative(p);
    let q = (m / 4).max(4).min(m - 4);
    let mut head: Vec<f32> = ds[2..q].to_vec();
    head.sort_by(f32::total_cmp);
    let trend = head[head.len() / 2];
    let mut dev: Vec<f32> = head.iter().map(|v| (v - trend).abs()).collect();
    dev.sort_by(f32::total_cmp);
    let noise = 1.4826 * dev[dev.len() / 2];
    let mut e = [0f32; 256];
    for i in 2..m - 2 {
        e[i] = (ds[i] - trend).abs();
    }
    let max = e[2..m - 2].iter().cloned().fold(0.0, f32::max);
    if max * 3.0 < min_contrast {
        return None;
    }
    let threshold = (0.25 * max)
        .min(k * noise.max(0.05))
        .max(min_contrast / 6.0);
    first_peak(p, &e[..m], threshold)
}

/// Locates where a blurred step begins on a profile: the sub-pixel stage of the horizon's points.
///
/// The peak of a derivative is pulled toward the ground whenever the ground keeps changing after
/// the step, as hazy ground below a horizon does (it grows out of the haze's brightness row by
/// row): the pull grows as the jump shrinks against the ramp after it. [`StepOnset::locate_reaching`] fits the profile near the peak with the sky
/// as a straight trend up to `s0`, there a jump, then a ground trend with its own slope and
/// curvature, all seen through a Gaussian blur, and takes the `s0` of least squares.
pub struct StepOnset {
    /// `(Phi, phi)` of `d / sigma` for `d` on the lattice, per sigma of [`ONSET_SIGMAS`].
    table: Vec<Vec<(f64, f64)>>,
}

/// Blur widths (Gaussian sigma, pixels) the fit tries: an optical blur of 0.3-1.0 px, a sharp
/// to a soft small camera's, combined with the pixel's own box (0.29 px, `1 / sqrt(12)`).
const ONSET_SIGMAS: [f64; 4] = [0.5, 0.7, 0.95, 1.25];
/// Positions of `s0` are multiples of this, pixels; so `k - s0` for a sample `k` is too, and the
/// blurred step's values come from a table.
const ONSET_LATTICE: f64 = 0.05;
/// Samples each side of the peak the fit reads.
const ONSET_HALF: i64 = 6;
/// How far above (sky side) and below the peak `s0` is sought, pixels.
const ONSET_UP: f64 = 2.5;
const ONSET_DOWN: f64 = 1.0;
/// How far above the peak [`StepOnset::locate_reaching`]'s second search seeks `s0`, its
/// window reaching as much further toward the sky: ground growing out of haze below a faint
/// horizon pulls the peak 2-4 px down.
const ONSET_UP_FAR: f64 = 4.5;

impl Default for StepOnset {
    fn default() -> Self {
        // a sample lies within ONSET_HALF + ONSET_UP_FAR + 1/2 of `s0` on the ground side, and
        // ONSET_HALF + (ONSET_UP_FAR - ONSET_UP + 1) + ONSET_DOWN + 1/2 on the sky side
        let reach = ONSET_HALF as f64 + ONSET_UP_FAR + ONSET_DOWN + 2.0;
        let n = (reach / ONSET_LATTICE).ceil() as i64;
        let table = ONSET_SIGMAS
            .iter()
            .map(|&sigma| {
                (-n..=n)
                    .map(|i| {
                        let z = i as f64 * ONSET_LATTICE / sigma;
                        (0.5 * libm::erfc(-z / std::f64::consts::SQRT_2), gauss(z))
                    })
                    .collect()
            })
            .collect();
        StepOnset { table }
    }
}

impl StepOnset {
    /// Where the step near the derivative peak `peak` (a position on the profile `p`, sampled
    /// every pixel from the sky side) begins, to 0.05 px, with which search found it: first
    /// within 2.5 px above and 1 px below the peak; where that fit lies on its sky end (the step
    /// may begin further up), again up to 4.5 px above `peak`, the window reaching as much
    /// further toward the sky. `None` when the window is short or the best fit lies on a
    /// search's end (no step of that form there), so that callers keep the peak.
    pub fn locate_reaching(&self, p: &[f32], peak: f64) -> Option<(f64, Reach)> {
        match self.search(p, peak, ONSET_UP)? {
            Fit::Inside(s0) => Some((s0, Reach::First)),
            Fit::SkyEnd => match self.search(p, peak, ONSET_UP_FAR)? {
                Fit::Inside(s0) => Some((s0, Reach::Far)),
                _ => None,
            },
            Fit::GroundEnd => None,
        }
    }

    /// The least-squares `s0` within `up` px above and [`ONSET_DOWN`] below `peak`, the window
    /// reaching `up - ONSET_UP` px further toward the sky than [`ONSET_HALF`].
    fn search(&self, p: &[f32], peak: f64, up: f64) -> Option<Fit> {
        let n = p.len() as i64;
        let c = peak.round() as i64;
        let extra = (up - ONSET_UP).ceil() as i64;
        let (lo, hi) = ((c - ONSET_HALF - extra).max(0), (c + ONSET_HALF).min(n - 1));
        if hi - lo < 8 {
            return None;
        }
        let pp: f64 = (lo..=hi).map(|k| (p[k as usize] as f64).powi(2)).sum();
        let half = (self.table[0].len() / 2) as i64;
        // s0 = q * lattice; the residual of the best linear fit of the five-term model
        let cost = |q: i64, si: usize| -> f64 {
            let sigma = ONSET_SIGMAS[si];
            let (mut ata, mut atb) = (
                nalgebra::Matrix5::<f64>::zeros(),
                nalgebra::Vector5::zeros(),
            );
            for k in lo..=hi {
                let d = k * (1.0 / ONSET_LATTICE).round() as i64 - q;
                let (cdf, pdf) = self.table[si][(d + half) as usize];
                let z = d as f64 * ONSET_LATTICE / sigma;
                let a = nalgebra::Vector5::new(
                    1.0,
                    d as f64 * ONSET_LATTICE,
                    cdf,
                    sigma * (z * cdf + pdf),
                    sigma * sigma * ((z * z + 1.0) * cdf + z * pdf),
                );
                ata.syger(1.0, &a, &a, 1.0);
                atb.axpy(p[k as usize] as f64, &a, 1.0);
            }
            match ata.cholesky() {
                Some(ch) => pp - atb.dot(&ch.solve(&atb)),
                None => f64::INFINITY,
            }
        };
        let per = (1.0 / ONSET_LATTICE).round() as i64;
        let (from, to) = (
            ((peak - up) / ONSET_LATTICE).ceil() as i64,
            ((peak + ONSET_DOWN) / ONSET_LATTICE).floor() as i64,
        );
        let coarse_step = per / 4;
        let (mut best, mut best_q, mut best_si) = (f64::INFINITY, from, 0);
        for si in 0..ONSET_SIGMAS.len() {
            let mut q = from;
            while q <= to {
                let e = cost(q, si);
                if e < best {
                    (best, best_q, best_si) = (e, q, si);
                }
                q += coarse_step;
            }
        }
        let coarse = best_q;
        for q in (coarse - coarse_step + 1)..(coarse + coarse_step) {
            if q != coarse && (from..=to).contains(&q) {
                let e = cost(q, best_si);
                if e < best {
                    (best, best_q) = (e, q);
                }
            }
        }
        Some(if best_q <= from + 1 {
            Fit::SkyEnd
        } else if best_q >= to - 1 {
            Fit::GroundEnd
        } else {
            Fit::Inside(best_q as f64 * ONSET_LATTICE)
        })
    }
}

/// Which search of [`StepOnset::locate_reaching`] found the step's beginning.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reach {
    /// The first, up to 2.5 px above the peak.
    First,
    /// The second, further up, after the first's best fit lay on its sky end.
    Far,
}

/// Where a [`StepOnset`] search's least squares lies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fit {
    /// Inside the search, at this position on the profile.
    Inside(f64),
    /// On its sky end: the step may begin further up.
    SkyEnd,
    /// On its ground end: no step of that form.
    GroundEnd,
}

/// The standard normal density.
fn gauss(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile sampled every pixel from a continuous scene: sky `180 + 0.3 x` up to `s0`,
    /// then ground growing out of the haze, `120 + 40 exp(-(x - s0) / 2.5)` (not of the fit's
    /// form), blurred by a Gaussian `sigma` and averaged over each pixel, by quadrature.
    fn hazy_step(s0: f64, sigma: f64, n: usize) -> Vec<f32> {
        let scene = |x: f64| {
            if x < s0 {
                180.0 + 0.3 * x
            } else {
                120.0 + 40.0 * (-(x - s0) / 2.5).exp()
            }
        };
        blurred(scene, sigma, n)
    }

    /// `scene` sampled every pixel, blurred by a Gaussian `sigma` and averaged over each
    /// pixel, by quadrature.
    fn blurred(scene: impl Fn(f64) -> f64, sigma: f64, n: usize) -> Vec<f32> {
        (0..n)
            .map(|k| {
                let (mut acc, mut wsum) = (0.0, 0.0);
                for a in 0..20 {
                    let x = k as f64 - 0.5 + (a as f64 + 0.5) / 20.0;
                    for b in -60..=60 {
                        let d = b as f64 * sigma / 15.0;
                        let w = (-0.5 * (d / sigma).powi(2)).exp();
                        acc += w * scene(x + d);
                        wsum += w;
                    }
                }
                (acc / wsum) as f32
            })
            .collect()
    }

    /// On a planar ramp the bilinear sample is the plane itself, up to the far border (whose
    /// next column and row weigh nothing); outside the image there is none.
    #[test]
    fn bilinear_reproduces_a_plane_to_the_border_and_none_outside() {
        let (w, h) = (7u32, 5u32);
        let plane = |u: f64, v: f64| 3.0 * u + 11.0 * v + 2.0;
        let img = GrayImage::from_fn(w, h, |x, y| image::Luma([plane(x as f64, y as f64) as u8]));
        for k in 0..=60 {
            for j in 0..=40 {
                let (u, v) = (k as f64 * 0.1, j as f64 * 0.1);
                let got = bilinear(&img, u, v).unwrap() as f64;
                assert!((got - plane(u, v)).abs() < 1e-4, "({u}, {v}): {got}");
            }
        }
        for (u, v) in [
            (-0.01, 1.0),
            (6.01, 1.0),
            (1.0, -0.5),
            (1.0, 4.2),
            (f64::NAN, 1.0),
        ] {
            assert_eq!(bilinear(&img, u, v), None, "({u}, {v})");
        }
    }

    #[test]
    fn over_the_skys_trend_the_faint_step_is_found_before_the_surf() {
        // a thermal sky brightening 0.9 levels a row, a 2.5-level step at 14.5 onto a flat sea,
        // a surf line 24 levels up at 24.5: the faint step's derivative (1.73) is under a
        // quarter of the surf's (8), so the plain locator takes the surf; over the sky's trend
        // it stands out
        let sea = 120.0 + 0.9 * 14.5 + 2.5;
        let p: Vec<f32> = (0..33)
            .map(|i| {
                let v = i as f32;
                if v < 14.5 {
                    120.0 + 0.9 * v
                } else if v < 24.5 {
                    sea
                } else {
                    sea + 24.0
                }
            })
            .collect();
        let (k, _) = sky_edge_over_trend(&p, 3.0, 5.0).expect("a step");
        // measured 13.89: the flat sea after the ramp is itself an excess over the sky's trend,
        // which draws the peak 0.6 px toward the sky; the test is which step, 10 px apart
        assert!((k - 14.5).abs() <= 1.0, "the faint step: {k}");
        let (plain, _) = sky_edge(&p, 3.0).expect("a step");
        assert!(
            (plain - 24.5).abs() <= 0.6,
            "the plain locator takes the surf: {plain}"
        );
    }

    #[test]
    fn the_onset_is_where_a_hazy_step_begins_not_where_it_is_steepest() {
        let fit = StepOnset::default();
        for (s0, sigma) in [(8.3, 0.7), (8.0, 0.5), (7.65, 1.0), (8.9, 0.8)] {
            let p = hazy_step(s0, sigma, 17);
            // the peak of the steepest descent, by a parabola through it
            let d: Vec<f64> = (1..16)
                .map(|k| (p[k - 1] - p[k + 1]) as f64 / 2.0)
                .collect();
            let k = (0..d.len()).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap();
            let (a, b, c) = (d[k - 1], d[k], d[k + 1]);
            let peak = k as f64 + 1.0 + 0.5 * (a - c) / (a - 2.0 * b + c);
            let (onset, _) = fit.locate_reaching(&p, peak).expect("a step");
            // measured: onset 0.15-0.30 px from s0, the peak 0.35-0.52 px (ratio 0.43-0.58);
            // the ground's exponential is not of the fit's form, so some pull remains
            assert!(
                (onset - s0).abs() < 0.35 && (onset - s0).abs() < 0.65 * (peak - s0).abs(),
                "s0 {s0} sigma {sigma}: onset {onset:.3} (peak {peak:.3})"
            );
        }
        // a flat profile has no step: whatever position it gives, it must not fail on the
        // singular fit; a window under 9 samples gives none
        let flat = vec![100.0f32; 17];
        assert!(fit
            .locate_reaching(&flat, 8.0)
            .is_none_or(|(o, _)| o.is_finite()));
        assert!(
            fit.locate_reaching(&flat[..6], 3.0).is_none(),
            "too short a window"
        );
    }

    #[test]
    fn the_far_search_gives_back_the_onsets_a_faint_hazy_horizons_first_search_drops() {
        use rand::SeedableRng;
        // a faint horizon in haze, one column's profile: a 0.5-level jump at s0, then ground
        // growing out of the haze (slowly at first, 14 levels in all), under 3 levels of noise.
        // The first search reaches 2.5 px above the derivative's peak, which lies low below
        // such a horizon: the columns whose step seems to begin beyond that reach are dropped
        // (their fit lies on the search's sky end), so the onsets kept lie low. Sought again
        // further up, those columns' onsets lie above the kept ones, and the middle of all
        // moves toward s0.
        let fit = StepOnset::default();
        let s0 = 8.3;
        let clean = blurred(
            |x: f64| {
                let t = x - s0;
                let ground = 0.5 + 14.0 * (1.0 - (-(t / 2.5).powi(2)).exp());
                150.0 + 0.05 * x + if t < 0.0 { 0.0 } else { ground }
            },
            0.8,
            17,
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut first, mut far) = (Vec::new(), Vec::new());
        let mut sky_end = 0;
        for _ in 0..400 {
            let p: Vec<f32> = clean
                .iter()
                .map(|v| v + 3.0 * alight_sim::sensor::gaussian(&mut rng) as f32)
                .collect();
            let d: Vec<f32> = (1..16).map(|k| (p[k + 1] - p[k - 1]) / 2.0).collect();
            let k = (0..d.len()).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap();
            let peak = k as f64 + 1.0;
            if fit.search(&p, peak, ONSET_UP) == Some(Fit::SkyEnd) {
                sky_end += 1;
            }
            match fit.locate_reaching(&p, peak) {
                Some((o, Reach::First)) => first.push(o - s0),
                Some((o, Reach::Far)) => far.push(o - s0),
                None => {}
            }
        }
        let median = |v: &[f64]| alight_geometry::stats::median(&mut v.to_vec()).unwrap();
        let all: Vec<f64> = first.iter().chain(&far).copied().collect();
        let (m_first, m_far, m_all) = (median(&first), median(&far), median(&all));
        assert!(
            sky_end >= 30,
            "the sky end is a common case: {sky_end} of 400"
        );
        assert!(
            m_first > 0.8,
            "the first search's onsets lie low: {m_first:+.2}"
        );
        assert!(
            m_far < m_first - 1.5 && m_all < m_first - 0.1,
            "medians from s0: first {m_first:+.2}, far {m_far:+.2}, all {m_all:+.2}"
        );
    }

    #[test]
    fn finds_the_first_step_below_the_sky() {
        // sky at 200, a step to a haze band at 170 between 10 and 11, the treeline at 90 from 20
        let p: Vec<f32> = (0..33)
            .map(|i| {
                if i <= 10 {
                    200.0
                } else if i < 20 {
                    170.0
                } else {
                    90.0
                }
            })
            .collect();
        let (k, c) = sky_edge(&p, 10.0).unwrap();
        assert!(
            (k - 10.5).abs() <= 0.3,
            "the first step, not the strongest: {k}"
        );
        assert!((c - 30.0).abs() < 1.0, "{c}");
        // a sharp step between 15 and 16 (value midway at 15.5 after a one-pixel blur)
        let s: Vec<f32> = (0..33)
            .map(|i| {
                if i < 15 {
                    50.0
                } else if i == 15 {
                    100.0
                } else {
                    150.0
                }
            })
            .collect();
        let (k, _) = sky_edge(&s, 10.0).unwrap();
        assert!((k - 15.0).abs() < 0.3, "{k}");
        // no turn: nothing
        let flat = vec![90.0f32; 33];
        assert!(sky_edge(&flat, 10.0).is_none());
    }
}
