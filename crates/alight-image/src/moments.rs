//! Raw, central and normalised image moments up to order 3, and Hu's seven invariants.
//!
//! `m_pq = sum x^p y^q I(x, y)` over pixel centres (`x = u`, `y = v`); in binary mode every non-zero
//! pixel weighs 1. Central moments are derived from the raw ones, normalised ones are
//! `nu_pq = mu_pq / m00^(1 + (p+q)/2)`. The arithmetic follows OpenCV's `moments` and `HuMoments`
//! step for step (per-row sums, then the same expressions in the same order), so the invariants
//! agree with OpenCV to about 1e-12 relative (tested against fixtures at 1e-9).

use crate::GrayImage;

/// Moments of a region or image; spatial moments `m*`, central `mu*`, normalised `nu*`.
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub m00: f64,
    pub m10: f64,
    pub m01: f64,
    pub m20: f64,
    pub m11: f64,
    pub m02: f64,
    pub m30: f64,
    pub m21: f64,
    pub m12: f64,
    pub m03: f64,
    pub mu20: f64,
    pub mu11: f64,
    pub mu02: f64,
    pub mu30: f64,
    pub mu21: f64,
    pub mu12: f64,
    pub mu03: f64,
    pub nu20: f64,
    pub nu11: f64,
    pub nu02: f64,
    pub nu30: f64,
    pub nu21: f64,
    pub nu12: f64,
    pub nu03: f64,
}

/// Accumulates per-row sums into raw moments; call [`MomentAccumulator::finish`] at the end.
#[derive(Clone, Copy, Debug, Default)]
pub struct MomentAccumulator {
    m: Moments,
}

impl MomentAccumulator {
    /// Adds row `y` whose weighted sums are `s0 = sum I`, `s1 = sum x I`, `s2 = sum x^2 I`, `s3 = sum x^3 I`.
    #[inline]
    pub fn add_row(&mut self, y: f64, s0: f64, s1: f64, s2: f64, s3: f64) {
        let m = &mut self.m;
        let py = y * y;
        m.m00 += s0;
        m.m10 += s1;
        m.m20 += s2;
        m.m30 += s3;
        m.m01 += s0 * y;
        m.m11 += s1 * y;
        m.m21 += s2 * y;
        m.m02 += s0 * py;
        m.m12 += s1 * py;
        m.m03 += s0 * py * y;
    }

    /// Adds the run of unit-weight pixels `x0..x1` (exclusive) of row `y`.
    pub fn add_run(&mut self, y: u32, x0: u32, x1: u32) {
        let (mut s0, mut s1, mut s2, mut s3) = (0u64, 0u64, 0u64, 0u64);
        for x in x0 as u64..x1 as u64 {
            s0 += 1;
            s1 += x;
            s2 += x * x;
            s3 += x * x * x;
        }
        self.add_row(y as f64, s0 as f64, s1 as f64, s2 as f64, s3 as f64);
    }

    /// Completes central and normalised moments (all zero when `m00 == 0`).
    pub fn finish(self) -> Moments {
        let mut m = self.m;
        if m.m00.abs() > f64::EPSILON {
            let inv_m00 = 1.0 / m.m00;
            let cx = m.m10 * inv_m00;
            let cy = m.m01 * inv_m00;
            m.mu20 = m.m20 - m.m10 * cx;
            m.mu11 = m.m11 - m.m10 * cy;
            m.mu02 = m.m02 - m.m01 * cy;
            m.mu30 = m.m30 - cx * (3.0 * m.mu20 + cx * m.m10);
            m.mu21 = m.m21 - cx * (2.0 * m.mu11 + cx * m.m01) - cy * m.mu20;
            m.mu12 = m.m12 - cy * (2.0 * m.mu11 + cy * m.m10) - cx * m.mu02;
            m.mu03 = m.m03 - cy * (3.0 * m.mu02 + cy * m.m01);
            let inv_sqrt_m00 = inv_m00.abs().sqrt();
            let s2 = inv_m00 * inv_m00;
            let s3 = s2 * inv_sqrt_m00;
            m.nu20 = m.mu20 * s2;
            m.nu11 = m.mu11 * s2;
            m.nu02 = m.mu02 * s2;
            m.nu30 = m.mu30 * s3;
            m.nu21 = m.mu21 * s3;
            m.nu12 = m.mu12 * s3;
            m.nu03 = m.mu03 * s3;
        }
        m
    }
}

/// How an image's pixels weigh in its moments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// Every non-zero pixel as 1 (OpenCV's `binaryImage`).
    Binary,
    /// Each pixel by its gray level.
    Gray,
}

impl Moments {
    /// Completes the moments from raw ones `[m00, m10, m01, m20, m11, m02, m30, m21, m12, m03]`
    /// (for instance a polygon's exact moments).
    pub fn from_raw(r: [f64; 10]) -> Moments {
        MomentAccumulator {
            m: Moments {
                m00: r[0],
                m10: r[1],
                m01: r[2],
                m20: r[3],
                m11: r[4],
                m02: r[5],
                m30: r[6],
                m21: r[7],
                m12: r[8],
                m03: r[9],
                ..Moments::default()
            },
        }
        .finish()
    }

    /// The moments of the same region with its coordinates scaled by `sx` along x and `sy`
    /// along y (`m_pq` times `sx^(p+1) sy^(q+1)`): corrects non-square pixels before invariants.
    pub fn scaled(&self, sx: f64, sy: f64) -> Moments {
        let k = |p: i32, q: i32| sx.powi(p + 1) * sy.powi(q + 1);
        Moments::from_raw([
            self.m00 * k(0, 0),
            self.m10 * k(1, 0),
            self.m01 * k(0, 1),
            self.m20 * k(2, 0),
            self.m11 * k(1, 1),
            self.m02 * k(0, 2),
            self.m30 * k(3, 0),
            self.m21 * k(2, 1),
            self.m12 * k(1, 2),
            self.m03 * k(0, 3),
        ])
    }

    /// Moments of a whole image, its pixels weighed as `weights` says.
    pub fn of_image(src: &GrayImage, weights: Weights) -> Moments {
        let binary = weights == Weights::Binary;
        let w = src.width() as usize;
        let mut acc = MomentAccumulator::default();
        for (y, row) in src.as_raw().chunks_exact(w.max(1)).enumerate() {
            let (mut s0, mut s1, mut s2, mut s3) = (0u64, 0u64, 0u64, 0u64);
            for (x, &p) in row.iter().enumerate() {
                let v = if binary { (p != 0) as u64 } else { p as u64 };
                let x = x as u64;
                s0 += v;
                s1 += v * x;
                s2 += v * x * x;
                s3 += v * x * x * x;
            }
            acc.add_row(y as f64, s0 as f64, s1 as f64, s2 as f64, s3 as f64);
        }
        acc.finish()
    }

    /// Centroid `(u, v)`, pixels; `None` for an empty region.
    pub fn centroid(&self) -> Option<(f64, f64)> {
        (self.m00 > 0.0).then(|| (self.m10 / self.m00, self.m01 / self.m00))
    }

    /// Hu's seven invariants (`hu[0]` is Hu's phi_1), in OpenCV's order and arithmetic.
    pub fn hu(&self) -> [f64; 7] {
        let (nu20, nu11, nu02) = (self.nu20, self.nu11, self.nu02);
        let (nu30, nu21, nu12, nu03) = (self.nu30, self.nu21, self.nu12, self.nu03);
        let mut t0 = nu30 + nu12;
        let mut t1 = nu21 + nu03;
        let mut q0 = t0 * t0;
        let mut q1 = t1 * t1;
        let n4 = 4.0 * nu11;
        let s = nu20 + nu02;
        let d = nu20 - nu02;
        let mut hu = [0.0; 7];
        hu[0] = s;
        hu[1] = d * d + n4 * nu11;
        hu[3] = q0 + q1;
        hu[5] = d * (q0 - q1) + n4 * t0 * t1;
        t0 *= q0 - 3.0 * q1;
        t1 *= 3.0 * q0 - q1;
        q0 = nu30 - 3.0 * nu12;
        q1 = 3.0 * nu21 - nu03;
        hu[2] = q0 * q0 + q1 * q1;
        hu[4] = q0 * t0 + q1 * t1;
        hu[6] = q1 * t0 - q0 * t1;
        hu
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct definitions, as simple as possible.
    fn naive(src: &GrayImage) -> (f64, f64, f64, [[f64; 4]; 4]) {
        let mut m = [[0.0; 4]; 4];
        for (x, y, p) in src.enumerate_pixels() {
            for (i, row) in m.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += (x as f64).powi(i as i32) * (y as f64).powi(j as i32) * p[0] as f64;
                }
            }
        }
        let (cx, cy) = (m[1][0] / m[0][0], m[0][1] / m[0][0]);
        let mut mu = [[0.0; 4]; 4];
        for (x, y, p) in src.enumerate_pixels() {
            for (i, row) in mu.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += (x as f64 - cx).powi(i as i32)
                        * (y as f64 - cy).powi(j as i32)
                        * p[0] as f64;
                }
            }
        }
        (m[0][0], cx, cy, mu)
    }

    #[test]
    fn central_moments_match_definitions() {
        let src = GrayImage::from_fn(23, 17, |x, y| {
            image::Luma([((x * 7 + y * y * 3) % 200) as u8])
        });
        let m = Moments::of_image(&src, Weights::Gray);
        let (m00, cx, cy, mu) = naive(&src);
        assert_eq!(m.m00, m00);
        assert!(
            (m.centroid().unwrap().0 - cx).abs() < 1e-12
                && (m.centroid().unwrap().1 - cy).abs() < 1e-12
        );
        for (got, want) in [
            (m.mu20, mu[2][0]),
            (m.mu11, mu[1][1]),
            (m.mu02, mu[0][2]),
            (m.mu30, mu[3][0]),
            (m.mu21, mu[2][1]),
            (m.mu12, mu[1][2]),
            (m.mu03, mu[0][3]),
        ] {
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    #[test]
    fn hu_invariant_to_rotation_by_90_and_translation() {
        // An L shape, and the same L rotated by 90 degrees and shifted: Hu moments are equal.
        let l = |x: u32, y: u32| {
            (2..6).contains(&x) && (3..15).contains(&y)
                || (2..12).contains(&x) && (11..15).contains(&y)
        };
        let a = GrayImage::from_fn(30, 30, |x, y| image::Luma([if l(x, y) { 255 } else { 0 }]));
        let b = GrayImage::from_fn(30, 30, |x, y| {
            image::Luma([if y >= 5 && x <= 25 && l(y - 5, 25 - x) {
                255
            } else {
                0
            }])
        });
        let (ha, hb) = (
            Moments::of_image(&a, Weights::Binary).hu(),
            Moments::of_image(&b, Weights::Binary).hu(),
        );
        for i in 0..6 {
            assert!(
                (ha[i] - hb[i]).abs() <= 1e-12 + 1e-9 * ha[i].abs(),
                "hu[{i}] {} {}",
                ha[i],
                hb[i]
            );
        }
        // hu[6] is a pseudo-invariant: a mirror flips its sign, a rotation does not
        assert!((ha[6] - hb[6]).abs() <= 1e-12 + 1e-9 * ha[6].abs());
        let empty = Moments::of_image(&GrayImage::new(4, 4), Weights::Binary);
        assert_eq!(empty.centroid(), None);
        assert_eq!(empty.hu(), [0.0; 7]);
    }

    #[test]
    fn runs_equal_image() {
        let src = GrayImage::from_fn(12, 9, |x, y| {
            image::Luma([if x > y && x < 10 { 1 } else { 0 }])
        });
        let mut acc = MomentAccumulator::default();
        for y in 0..9 {
            acc.add_run(y, y + 1, 10);
        }
        assert_eq!(acc.finish(), Moments::of_image(&src, Weights::Binary));
    }
}
