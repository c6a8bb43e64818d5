//! Gaussian blur and derivative-of-Gaussian filters, separable, in `f32`.
//!
//! Kernel: `g(i) = exp(-i^2 / (2 sigma^2))` for `|i| <= radius`, normalised to sum 1 (the same
//! sampled kernel as OpenCV's `getGaussianKernel` for `sigma > 0`). The derivative kernel is
//! `g'(i) = -i / sigma^2 * g(i)`, normalised so that it maps a unit ramp to exactly 1, so the
//! response is in gray levels per pixel. Border: `BORDER_REFLECT_101` (OpenCV's default).
//! The `u8` output of a smoothing (non-negative) kernel is computed as OpenCV computes its 8-bit
//! Gaussian: both kernels in 8-bit fixed point summing to 256, exact integer passes, rounding at
//! the end; it agrees with OpenCV within one gray level (fixtures). Kernels with negative taps
//! take the `f32` path and round at the end.

use crate::{
    border::reflect101, check_not_empty, check_same_size, error::invalid, GrayF32, GrayImage,
    ImageError,
};

/// Parameters of a Gaussian filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianParams {
    /// Standard deviation, pixels (> 0).
    pub sigma_px: f64,
    /// Half-width of the kernel, pixels; `None` takes `ceil(3 sigma)` (at least 1).
    pub radius_px: Option<usize>,
}

impl Default for GaussianParams {
    fn default() -> Self {
        GaussianParams {
            sigma_px: 1.0,
            radius_px: None,
        }
    }
}

impl GaussianParams {
    /// The kernel's half-width, pixels: `radius_px`, else `ceil(3 sigma)` (at least 1).
    pub fn radius(&self) -> usize {
        self.radius_px
            .unwrap_or((3.0 * self.sigma_px).ceil().max(1.0) as usize)
    }
}

/// Which image axis a derivative is taken along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Along `u` (columns to the right): responds to vertical edges.
    U,
    /// Along `v` (rows downward): responds to horizontal edges such as the horizon.
    V,
}

/// Sampled Gaussian kernel of the parameters, normalised to sum 1.
///
/// # Errors
/// [`ImageError::InvalidParameter`] for a non-positive or non-finite sigma.
pub fn gaussian_kernel(p: &GaussianParams) -> Result<Vec<f32>, ImageError> {
    if !(p.sigma_px.is_finite() && p.sigma_px > 0.0) {
        return Err(invalid(
            "sigma_px",
            format!("{} must be positive", p.sigma_px),
        ));
    }
    let r = p.radius() as i64;
    let s2 = 2.0 * p.sigma_px * p.sigma_px;
    let raw: Vec<f64> = (-r..=r).map(|i| (-((i * i) as f64) / s2).exp()).collect();
    let sum: f64 = raw.iter().sum();
    Ok(raw.iter().map(|v| (v / sum) as f32).collect())
}

/// Derivative-of-Gaussian kernel, scaled so that `sum(i * k(i)) = 1` (a unit ramp gives 1).
/// Correlating with it gives `+` where intensity increases with the index.
///
/// # Errors
/// As [`gaussian_kernel`].
pub fn gaussian_derivative_kernel(p: &GaussianParams) -> Result<Vec<f32>, ImageError> {
    let g = gaussian_kernel(p)?;
    let r = (g.len() / 2) as i64;
    let raw: Vec<f64> = (-r..=r)
        .zip(&g)
        .map(|(i, &v)| i as f64 * v as f64)
        .collect();
    let norm: f64 = (-r..=r).zip(&raw).map(|(i, v)| i as f64 * v).sum();
    Ok(raw.iter().map(|v| (v / norm) as f32).collect())
}

/// Taps a kernel may have (radius up to 31 pixels).
const MAX_TAPS: usize = 63;

/// `out[x] = sum_j coeffs[j] * inputs[j][x]`, in blocks of 64 running sums: they stay in
/// registers (four AVX-512 or eight AVX2 vectors), and as many independent multiply-adds in
/// flight hide their latency (a block of one vector waits on each). A row's last partial block is
/// done as a whole block ending at the row's end (the outputs it repeats come out the same);
/// only a row shorter than a block goes one pixel at a time.
fn weighted_sum(inputs: &[&[f32]], coeffs: &[f32], out: &mut [f32]) {
    const B: usize = 64;
    let n = out.len();
    let block = |x: usize, out: &mut [f32]| {
        let mut acc = [0f32; B];
        for (inp, &c) in inputs.iter().zip(coeffs) {
            let s = &inp[x..x + B];
            for t in 0..B {
                acc[t] += c * s[t];
            }
        }
        out[x..x + B].copy_from_slice(&acc);
    };
    if n < B {
        for (xx, o) in out.iter_mut().enumerate() {
            *o = inputs.iter().zip(coeffs).map(|(inp, &c)| c * inp[xx]).sum();
        }
        return;
    }
    let mut x = 0;
    while x + B <= n {
        block(x, out);
        x += B;
    }
    if x < n {
        block(n - B, out);
    }
}

/// A separable filter with owned scratch: one horizontal and one vertical 1-D kernel.
pub struct Separable {
    kx: Vec<f32>,
    ky: Vec<f32>,
    tmp: Vec<f32>,
    pad: Vec<f32>,
    /// Kernels in 8-bit fixed point (sum 256), when both are smoothing (non-negative) kernels.
    fixed: Option<(Vec<u16>, Vec<u16>)>,
    tmp16: Vec<u16>,
    pad8: Vec<u8>,
}

/// `row` into `pad` (as `f32`, or as it is), `r` pixels reflected (`BORDER_REFLECT_101`) at each side: the
/// middle in one converting copy, only the borders by [`reflect101`].
fn pad_row<T: Copy + Into<U>, U: Copy>(row: &[T], pad: &mut [U], r: usize) {
    let w = row.len();
    for (p, &v) in pad[r..r + w].iter_mut().zip(row) {
        *p = v.into();
    }
    for x in (0..r).chain(r + w..w + 2 * r) {
        pad[x] = row[reflect101(x as isize - r as isize, w)].into();
    }
}

/// A non-negative kernel as 8-bit fixed point summing to exactly 256 (the rounding residue goes
/// to the centre tap), as OpenCV's 8-bit Gaussian does; `None` for a kernel with a negative tap.
fn fixed_point(k: &[f32]) -> Option<Vec<u16>> {
    if k.iter().any(|&c| c < 0.0) {
        return None;
    }
    let mut q: Vec<i32> = k.iter().map(|&c| (c * 256.0).round() as i32).collect();
    let residue = 256 - q.iter().sum::<i32>();
    q[k.len() / 2] += residue;
    q.iter().map(|&v| u16::try_from(v).ok()).collect()
}

/// `out[x] = sum_j q[j] * inputs[j][x]` in integers, blocked like [`weighted_sum`].
fn weighted_sum_u16(inputs: &[&[u8]], q: &[u16], out: &mut [u16]) {
    const B: usize = 32;
    let n = out.len();
    let mut x = 0;
    while x + B <= n {
        let mut acc = [0u16; B];
        for (inp, &c) in inputs.iter().zip(q) {
            let s = &inp[x..x + B];
            for t in 0..B {
                acc[t] += c * s[t] as u16;
            }
        }
        out[x..x + B].copy_from_slice(&acc);
        x += B;
    }
    for (xx, o) in out.iter_mut().enumerate().skip(x) {
        *o = inputs.iter().zip(q).map(|(i, &c)| c * i[xx] as u16).sum();
    }
}

/// Vertical fixed-point pass: `(sum_j q[j] * rows[j][x] + 2^15) >> 16` as `u8`.
fn weighted_sum_u8(rows: &[&[u16]], q: &[u16], out: &mut [u8]) {
    const B: usize = 16;
    let n = out.len();
    let mut x = 0;
    while x + B <= n {
        let mut acc = [0u32; B];
        for (inp, &c) in rows.iter().zip(q) {
            let s = &inp[x..x + B];
            for t in 0..B {
                acc[t] += c as u32 * s[t] as u32;
            }
        }
        for t in 0..B {
            out[x + t] = ((acc[t] + (1 << 15)) >> 16) as u8;
        }
        x += B;
    }
    for (xx, o) in out.iter_mut().enumerate().skip(x) {
        let acc: u32 = rows
            .iter()
            .zip(q)
            .map(|(i, &c)| c as u32 * i[xx] as u32)
            .sum();
        *o = ((acc + (1 << 15)) >> 16) as u8;
    }
}

impl Separable {
    /// A filter correlating rows with `kx` and columns with `ky` (odd lengths).
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for an empty or even-length kernel.
    pub fn new(kx: Vec<f32>, ky: Vec<f32>) -> Result<Self, ImageError> {
        for k in [&kx, &ky] {
            if k.is_empty() || k.len() % 2 == 0 || k.len() > MAX_TAPS {
                return Err(invalid(
                    "kernel",
                    format!("length {} must be odd and at most {MAX_TAPS}", k.len()),
                ));
            }
        }
        Ok(Separable {
            fixed: fixed_point(&kx).zip(fixed_point(&ky)),
            kx,
            ky,
            tmp: Vec::new(),
            pad: Vec::new(),
            tmp16: Vec::new(),
            pad8: Vec::new(),
        })
    }

    /// Gaussian blur of the parameters.
    ///
    /// # Errors
    /// As [`gaussian_kernel`].
    pub fn gaussian(p: &GaussianParams) -> Result<Self, ImageError> {
        let k = gaussian_kernel(p)?;
        Separable::new(k.clone(), k)
    }

    /// Derivative of Gaussian along `axis`, smoothing along the other axis.
    ///
    /// # Errors
    /// As [`gaussian_kernel`].
    pub fn gaussian_derivative(p: &GaussianParams, axis: Axis) -> Result<Self, ImageError> {
        let (g, d) = (gaussian_kernel(p)?, gaussian_derivative_kernel(p)?);
        match axis {
            Axis::U => Separable::new(d, g),
            Axis::V => Separable::new(g, d),
        }
    }

    /// Filters `src` into `dst` (`f32`, not rounded).
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
    pub fn apply_f32(&mut self, src: &GrayImage, dst: &mut GrayF32) -> Result<(), ImageError> {
        check_same_size(src, dst, "filter output")?;
        check_not_empty(src)?;
        let (w, h) = (src.width() as usize, src.height() as usize);
        self.rows_into(src.as_raw(), dst.as_mut(), w, h);
        Ok(())
    }

    /// Filters a float image into `dst` (`f32`), e.g. a rendered radiance image.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
    pub fn apply_f32_to_f32(&mut self, src: &GrayF32, dst: &mut GrayF32) -> Result<(), ImageError> {
        check_same_size(src, dst, "filter output")?;
        check_not_empty(src)?;
        let (w, h) = (src.width() as usize, src.height() as usize);
        self.rows_into(src.as_raw(), dst.as_mut(), w, h);
        Ok(())
    }

    /// Both passes a row at a time: each source row filtered along itself once, into a ring of
    /// `ky.len()` rows (row `i` in slot `i % len`: the rows an output row needs, reflected at
    /// the frame's top and bottom, lie within `len` consecutive rows, so they never share a
    /// slot), and each output row the column pass over the ring. The ring stays in the cache;
    /// a full-size intermediate image would go out to memory and back.
    fn rows_into<T: Copy + Into<f32>>(&mut self, src: &[T], out: &mut [f32], w: usize, h: usize) {
        let (kx, ky) = (self.kx.len(), self.ky.len());
        let (rx, ry) = (kx / 2, ky / 2);
        self.tmp.resize(ky * w, 0.0);
        self.pad.resize(w + 2 * rx, 0.0);
        let mut held = [usize::MAX; MAX_TAPS];
        for y in 0..h {
            for j in 0..ky {
                let i = reflect101(y as isize + j as isize - ry as isize, h);
                if held[i % ky] == i {
                    continue;
                }
                held[i % ky] = i;
                pad_row(&src[i * w..(i + 1) * w], &mut self.pad, rx);
                let mut shifted: [&[f32]; MAX_TAPS] = [&[]; MAX_TAPS];
                for (t, sh) in shifted.iter_mut().enumerate().take(kx) {
                    *sh = &self.pad[t..t + w];
                }
                let slot = i % ky;
                weighted_sum(
                    &shifted[..kx],
                    &self.kx,
                    &mut self.tmp[slot * w..(slot + 1) * w],
                );
            }
            let mut rows: [&[f32]; MAX_TAPS] = [&[]; MAX_TAPS];
            for (j, r) in rows.iter_mut().enumerate().take(ky) {
                let slot = reflect101(y as isize + j as isize - ry as isize, h) % ky;
                *r = &self.tmp[slot * w..(slot + 1) * w];
            }
            weighted_sum(&rows[..ky], &self.ky, &mut out[y * w..(y + 1) * w]);
        }
    }

    /// Filters `src` into `dst`, rounding and saturating to `u8`.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
    pub fn apply_u8(&mut self, src: &GrayImage, dst: &mut GrayImage) -> Result<(), ImageError> {
        check_same_size(src, dst, "filter output")?;
        check_not_empty(src)?;
        let (w, h) = (src.width() as usize, src.height() as usize);
        let out: &mut [u8] = dst.as_mut();
        if let Some((qx, qy)) = &self.fixed {
            // 8-bit fixed point in both passes, as OpenCV's 8-bit Gaussian: u8 x Q8 -> u16, then
            // u16 x Q8 -> u32 rounded back to u8. Exact integers, a quarter of the float traffic.
            let (rx, ry) = (qx.len() / 2, qy.len() / 2);
            self.tmp16.resize(w * h, 0);
            self.pad8.resize(w + 2 * rx, 0);
            let s = src.as_raw();
            for y in 0..h {
                pad_row(&s[y * w..(y + 1) * w], &mut self.pad8, rx);
                let mut shifted: [&[u8]; MAX_TAPS] = [&[]; MAX_TAPS];
                for (j, sh) in shifted.iter_mut().enumerate().take(qx.len()) {
                    *sh = &self.pad8[j..j + w];
                }
                weighted_sum_u16(
                    &shifted[..qx.len()],
                    qx,
                    &mut self.tmp16[y * w..(y + 1) * w],
                );
            }
            let mut rows: [&[u16]; MAX_TAPS] = [&[]; MAX_TAPS];
            for y in 0..h {
                for (j, r) in rows.iter_mut().enumerate().take(qy.len()) {
                    let yy = reflect101(y as isize + j as isize - ry as isize, h);
                    *r = &self.tmp16[yy * w..(yy + 1) * w];
                }
                weighted_sum_u8(&rows[..qy.len()], qy, &mut out[y * w..(y + 1) * w]);
            }
            return Ok(());
        }
        self.horizontal(src.as_raw(), w, h);
        let ry = self.ky.len() / 2;
        let mut acc = std::mem::take(&mut self.pad);
        acc.resize(w, 0.0);
        let mut rows: [&[f32]; MAX_TAPS] = [&[]; MAX_TAPS];
        for y in 0..h {
            for (j, r) in rows.iter_mut().enumerate().take(self.ky.len()) {
                let yy = reflect101(y as isize + j as isize - ry as isize, h);
                *r = &self.tmp[yy * w..(yy + 1) * w];
            }
            weighted_sum(&rows[..self.ky.len()], &self.ky, &mut acc[..w]);
            for (o, &a) in out[y * w..(y + 1) * w].iter_mut().zip(&acc) {
                *o = a.round().clamp(0.0, 255.0) as u8;
            }
        }
        self.pad = acc;
        Ok(())
    }

    fn horizontal<T: Copy + Into<f32>>(&mut self, src: &[T], w: usize, h: usize) {
        self.tmp.resize(w * h, 0.0);
        let rx = self.kx.len() / 2;
        // one row padded by reflection, then tap-major accumulation: vectorisable, no branches
        self.pad.resize(w + 2 * rx, 0.0);
        for y in 0..h {
            pad_row(&src[y * w..(y + 1) * w], &mut self.pad, rx);
            let t = &mut self.tmp[y * w..(y + 1) * w];
            let mut shifted: [&[f32]; MAX_TAPS] = [&[]; MAX_TAPS];
            for (j, sh) in shifted.iter_mut().enumerate().take(self.kx.len()) {
                *sh = &self.pad[j..j + w];
            }
            weighted_sum(&shifted[..self.kx.len()], &self.kx, t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_properties() {
        let p = GaussianParams {
            sigma_px: 1.5,
            radius_px: None,
        };
        let g = gaussian_kernel(&p).unwrap();
        assert_eq!(g.len(), 11);
        assert!((g.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        let d = gaussian_derivative_kernel(&p).unwrap();
        assert!(d.iter().sum::<f32>().abs() < 1e-6);
        assert!(gaussian_kernel(&GaussianParams {
            sigma_px: 0.0,
            radius_px: None
        })
        .is_err());
        assert!(gaussian_kernel(&GaussianParams {
            sigma_px: f64::NAN,
            radius_px: None
        })
        .is_err());
    }

    #[test]
    fn derivative_of_a_ramp_is_its_slope() {
        // v-ramp of slope 2 levels/px: the V derivative is 2 away from the border, the U one 0.
        let src = GrayImage::from_fn(40, 60, |_, y| image::Luma([(2 * y + 10) as u8]));
        let p = GaussianParams {
            sigma_px: 2.0,
            radius_px: None,
        };
        let mut dv = GrayF32::new(40, 60);
        Separable::gaussian_derivative(&p, Axis::V)
            .unwrap()
            .apply_f32(&src, &mut dv)
            .unwrap();
        let mut du = GrayF32::new(40, 60);
        Separable::gaussian_derivative(&p, Axis::U)
            .unwrap()
            .apply_f32(&src, &mut du)
            .unwrap();
        for y in 6..54 {
            for x in 0..40 {
                assert!((dv.get_pixel(x, y)[0] - 2.0).abs() < 1e-3);
                assert!(du.get_pixel(x, y)[0].abs() < 1e-4);
            }
        }
    }

    #[test]
    fn step_edge_peaks_at_the_step_with_analytic_height() {
        // A step of 100 levels between rows 29 and 30: the DoG response peaks between them with
        // height 100 * g(0.5) summed... check symmetry and peak location instead of a constant.
        let src = GrayImage::from_fn(8, 60, |_, y| image::Luma([if y < 30 { 50 } else { 150 }]));
        let p = GaussianParams {
            sigma_px: 1.5,
            radius_px: None,
        };
        let mut dv = GrayF32::new(8, 60);
        Separable::gaussian_derivative(&p, Axis::V)
            .unwrap()
            .apply_f32(&src, &mut dv)
            .unwrap();
        let col: Vec<f32> = (0..60).map(|y| dv.get_pixel(3, y)[0]).collect();
        let (imax, _) =
            col.iter()
                .enumerate()
                .fold((0, f32::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        assert!(imax == 29 || imax == 30);
        assert!((col[29] - col[30]).abs() < 1e-3, "symmetric about the step");
        // Continuous model: 100 * G(0.5; sigma) * (1 / normaliser) -> the response integrates to 100.
        let total: f32 = col.iter().sum();
        assert!((total - 100.0).abs() < 1.0, "{total}");
    }

    #[test]
    fn blur_keeps_constant_and_matches_imageproc_inside() {
        let c = GrayImage::from_pixel(31, 17, image::Luma([123]));
        let mut out = GrayImage::new(31, 17);
        let mut g = Separable::gaussian(&GaussianParams {
            sigma_px: 2.0,
            radius_px: None,
        })
        .unwrap();
        g.apply_u8(&c, &mut out).unwrap();
        assert_eq!(out, c);
        let src = GrayImage::from_fn(64, 48, |x, y| {
            image::Luma([((x * 13 + y * 7 + x * y) % 256) as u8])
        });
        let mut ours = GrayImage::new(64, 48);
        // imageproc takes a radius of 2 sigma and rounds to u8 between its two passes.
        let mut g4 = Separable::gaussian(&GaussianParams {
            sigma_px: 2.0,
            radius_px: Some(4),
        })
        .unwrap();
        g4.apply_u8(&src, &mut ours).unwrap();
        let theirs = imageproc::filter::gaussian_blur_f32(&src, 2.0);
        // imageproc clamps at the border and sizes its kernel itself: compare away from the border.
        let mut worst = 0i32;
        for y in 8..40 {
            for x in 8..56 {
                worst = worst
                    .max((ours.get_pixel(x, y)[0] as i32 - theirs.get_pixel(x, y)[0] as i32).abs());
            }
        }
        // Two roundings (theirs) against one (ours): at most 2 levels apart.
        assert!(worst <= 2, "worst {worst}");
        assert!(g.apply_u8(&src, &mut GrayImage::new(3, 3)).is_err());
    }
}
