//! Canny edge detector, following OpenCV's `Canny(src, low, high, apertureSize=3, L2gradient)`.
//!
//! Stages: 3x3 Sobel with `BORDER_REPLICATE`; magnitude `|gx|+|gy|` (L1) or `gx^2+gy^2` against
//! squared thresholds (L2); non-maximum suppression in four directions chosen with
//! `tan(22.5 deg)` in 15-bit fixed point, the comparisons asymmetric (`>` toward the lower
//! index, `>=` toward the higher) so a plateau keeps exactly one pixel; a pixel is strong when its
//! magnitude is `> high`, weak when `> low`; hysteresis keeps weak pixels 8-connected to strong ones.
//! Outside the image the magnitude is 0, so border pixels can be edges. No blur is applied: the
//! caller decides (as OpenCV). Output: 255 on edges, 0 elsewhere.

use crate::{
    border::Border, check_not_empty, check_same_size, error::invalid, sobel::sobel, Gray16,
    GrayImage, ImageError,
};

/// Gradient norm used for the magnitude.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Norm {
    /// `|gx| + |gy|` (OpenCV's default).
    #[default]
    L1,
    /// `sqrt(gx^2 + gy^2)`, compared as squares.
    L2,
}

/// Canny thresholds, on the Sobel magnitude scale (a step of `s` gray levels gives `4 s` in L1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CannyParams {
    /// Hysteresis low threshold (gradient units).
    pub low: f64,
    /// Hysteresis high threshold (gradient units), `>= low`.
    pub high: f64,
    /// Magnitude norm.
    pub norm: Norm,
}

impl Default for CannyParams {
    fn default() -> Self {
        CannyParams {
            low: 50.0,
            high: 150.0,
            norm: Norm::L1,
        }
    }
}

/// Canny detector owning its scratch buffers for one frame size.
pub struct Canny {
    width: usize,
    height: usize,
    gx: Gray16,
    gy: Gray16,
    /// Magnitude with a one-pixel zero border, row stride `width + 2`.
    mag: Vec<i32>,
    /// 0: weak candidate, 1: not an edge, 2: strong edge; one-pixel border of 1.
    map: Vec<u8>,
    stack: Vec<usize>,
}

const TG22: i32 = 13573; // tan(22.5 deg) * 2^15, rounded

impl Canny {
    /// Scratch for `width` x `height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        let (w, h) = (width as usize, height as usize);
        Canny {
            width: w,
            height: h,
            gx: Gray16::new(width, height),
            gy: Gray16::new(width, height),
            mag: vec![0; (w + 2) * (h + 2)],
            map: vec![1; (w + 2) * (h + 2)],
            stack: Vec::with_capacity(w * h / 8),
        }
    }

    /// The Sobel derivatives of the last frame (`BORDER_REPLICATE`).
    pub fn gradients(&self) -> (&Gray16, &Gray16) {
        (&self.gx, &self.gy)
    }

    /// Edge magnitude of pixel `(u, v)` of the last frame (L1, or squared L2).
    pub fn magnitude_at(&self, u: u32, v: u32) -> i32 {
        self.mag[(v as usize + 1) * (self.width + 2) + u as usize + 1]
    }

    /// Runs the detector on `src`, writing 255/0 edges into `dst`.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`] when `src` or `dst` is not the size given to [`Canny::new`];
    /// [`ImageError::InvalidParameter`] for negative, NaN or crossed thresholds; [`ImageError::Empty`].
    pub fn detect(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        p: &CannyParams,
    ) -> Result<(), ImageError> {
        check_same_size(&self.gx, src, "canny input")?;
        check_same_size(src, dst, "canny output")?;
        check_not_empty(src)?;
        if !(p.low.is_finite() && p.high.is_finite() && p.low >= 0.0 && p.high >= p.low) {
            return Err(invalid(
                "thresholds",
                format!("need 0 <= low <= high, got {} and {}", p.low, p.high),
            ));
        }
        sobel(src, &mut self.gx, &mut self.gy, Border::Replicate)?;
        let (low, high) = match p.norm {
            Norm::L1 => (p.low.floor() as i64, p.high.floor() as i64),
            Norm::L2 => {
                let (l, hh) = (p.low.min(32767.0), p.high.min(32767.0));
                ((l * l).floor() as i64, (hh * hh).floor() as i64)
            }
        };
        self.magnitudes(p.norm);
        self.suppress(low, high);
        self.hysteresis();
        self.write_edges(dst);
        Ok(())
    }

    /// The gradient magnitude in the norm `norm` of every pixel, into the padded buffer.
    fn magnitudes(&mut self, norm: Norm) {
        let (w, h) = (self.width, self.height);
        let stride = w + 2;
        let gx = self.gx.as_raw();
        let gy = self.gy.as_raw();
        for y in 0..h {
            let row = &mut self.mag[(y + 1) * stride + 1..(y + 1) * stride + 1 + w];
            let (rx, ry) = (&gx[y * w..y * w + w], &gy[y * w..y * w + w]);
            match norm {
                Norm::L1 => {
                    for ((m, &a), &b) in row.iter_mut().zip(rx).zip(ry) {
                        *m = (a as i32).abs() + (b as i32).abs();
                    }
                }
                Norm::L2 => {
                    for ((m, &a), &b) in row.iter_mut().zip(rx).zip(ry) {
                        *m = a as i32 * a as i32 + b as i32 * b as i32;
                    }
                }
            }
        }
    }

    /// Non-maximum suppression and classification against `low` and `high` (in the norm's
    /// units, squared for L2), the strong pixels stacked for the hysteresis.
    fn suppress(&mut self, low: i64, high: i64) {
        let (w, h) = (self.width, self.height);
        let stride = w + 2;
        let gx = self.gx.as_raw();
        let gy = self.gy.as_raw();
        // a row at a time on row slices. Magnitudes
        // fit i32 comfortably: |g| <= 1020, so |g| << 15 < 2^25 and the tan products < 2^27.
        self.stack.clear();
        let (low, high) = (
            low.min(i32::MAX as i64) as i32,
            high.min(i32::MAX as i64) as i32,
        );
        for y in 0..h {
            let base = (y + 1) * stride;
            let prev = &self.mag[base - stride..base];
            let cur = &self.mag[base..base + stride];
            let next = &self.mag[base + stride..base + 2 * stride];
            let (rx, ry) = (&gx[y * w..y * w + w], &gy[y * w..y * w + w]);
            let map = &mut self.map[base..base + stride];
            // Branch-free over the row (the four neighbour tests are all computed and the one the
            // gradient direction picks is kept), so it vectorises; then a sparse pass collects
            // the strong pixels.
            for x in 0..w {
                let c = x + 1;
                let m = cur[c];
                let (dx, dy) = (rx[x] as i32, ry[x] as i32);
                let ax = dx.abs();
                let ay = dy.abs() << 15;
                let tg22x = ax * TG22;
                let horizontal = (m > cur[c - 1]) & (m >= cur[c + 1]);
                let vertical = (m > prev[c]) & (m >= next[c]);
                let anti = (m > prev[c + 1]) & (m > next[c - 1]);
                let diag = (m > prev[c - 1]) & (m > next[c + 1]);
                let is_h = ay < tg22x;
                let is_v = !is_h & (ay > tg22x + (ax << 16));
                let opposite = (dx ^ dy) < 0;
                let keep = (is_h & horizontal)
                    | (is_v & vertical)
                    | (!is_h & !is_v & ((opposite & anti) | (!opposite & diag)));
                let candidate = keep & (m > low);
                let strong = candidate & (m > high);
                // 1: not an edge, 0: weak, 2: strong
                map[c] = (!candidate) as u8 | ((strong as u8) << 1);
            }
            for (c, &v) in map.iter().enumerate().take(w + 1).skip(1) {
                if v == 2 {
                    self.stack.push(base + c);
                }
            }
        }
    }

    /// Grows the strong edges into 8-connected weak candidates.
    fn hysteresis(&mut self) {
        let stride = self.width + 2;
        let offsets = [
            -(stride as isize) - 1,
            -(stride as isize),
            -(stride as isize) + 1,
            -1,
            1,
            stride as isize - 1,
            stride as isize,
            stride as isize + 1,
        ];
        while let Some(i) = self.stack.pop() {
            for o in offsets {
                let j = (i as isize + o) as usize;
                if self.map[j] == 0 {
                    self.map[j] = 2;
                    self.stack.push(j);
                }
            }
        }
    }

    /// The edges as 255 (edge) and 0 into `dst`.
    fn write_edges(&self, dst: &mut GrayImage) {
        let (w, h) = (self.width, self.height);
        let stride = w + 2;
        let out: &mut [u8] = dst.as_mut();
        for y in 0..h {
            let m = &self.map[(y + 1) * stride + 1..(y + 1) * stride + 1 + w];
            for (o, &s) in out[y * w..y * w + w].iter_mut().zip(m) {
                *o = if s == 2 { 255 } else { 0 };
            }
        }
    }
}

/// Convenience: Canny with freshly allocated scratch (use [`Canny`] in a video loop).
///
/// # Errors
/// As [`Canny::detect`].
pub fn canny(src: &GrayImage, dst: &mut GrayImage, p: &CannyParams) -> Result<(), ImageError> {
    Canny::new(src.width(), src.height()).detect(src, dst, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_edge_gives_one_pixel_wide_line() {
        let src = GrayImage::from_fn(20, 10, |x, _| image::Luma([if x < 10 { 20 } else { 200 }]));
        let mut dst = GrayImage::new(20, 10);
        canny(&src, &mut dst, &CannyParams::default()).unwrap();
        for y in 0..10 {
            let cols: Vec<u32> = (0..20).filter(|&x| dst.get_pixel(x, y)[0] == 255).collect();
            assert_eq!(cols, vec![9], "row {y}");
        }
    }

    #[test]
    fn constant_and_tiny_images_have_no_edges() {
        for (w, h) in [(1, 1), (1, 7), (7, 1), (16, 16)] {
            let src = GrayImage::from_pixel(w, h, image::Luma([90]));
            let mut dst = GrayImage::from_pixel(w, h, image::Luma([7]));
            canny(&src, &mut dst, &CannyParams::default()).unwrap();
            assert!(dst.as_raw().iter().all(|&p| p == 0));
        }
        let src = GrayImage::new(8, 8);
        assert!(canny(&src, &mut GrayImage::new(8, 7), &CannyParams::default()).is_err());
        let bad = CannyParams {
            low: 200.0,
            high: 100.0,
            norm: Norm::L1,
        };
        assert!(canny(&src, &mut GrayImage::new(8, 8), &bad).is_err());
    }

    #[test]
    fn hysteresis_keeps_weak_pixels_connected_to_strong() {
        // A horizontal edge whose contrast fades from strong (left) to weak (right).
        let src = GrayImage::from_fn(40, 12, |x, y| {
            let c = 200 - 4 * x as i32;
            image::Luma([if y < 6 { 10 } else { (10 + c) as u8 }])
        });
        let mut dst = GrayImage::new(40, 12);
        canny(
            &src,
            &mut dst,
            &CannyParams {
                low: 100.0,
                high: 400.0,
                norm: Norm::L1,
            },
        )
        .unwrap();
        // Contrast above low = 100 (step 25) holds up to x < 40 - 25/4*..; all of them are linked.
        let linked = (0..40)
            .filter(|&x| (0..12).any(|y| dst.get_pixel(x, y)[0] == 255))
            .count();
        let mut strong_only = GrayImage::new(40, 12);
        canny(
            &src,
            &mut strong_only,
            &CannyParams {
                low: 400.0,
                high: 400.0,
                norm: Norm::L1,
            },
        )
        .unwrap();
        let strong = (0..40)
            .filter(|&x| (0..12).any(|y| strong_only.get_pixel(x, y)[0] == 255))
            .count();
        assert!(linked > strong + 10, "linked {linked} strong {strong}");
    }

    #[test]
    fn matches_imageproc_canny_mostly() {
        // imageproc's Canny blurs first and uses float NMS; compare on a pre-smoothed disc, where the
        // edge sets must nearly coincide.
        let src = GrayImage::from_fn(80, 80, |x, y| {
            let d = ((x as f32 - 40.0).powi(2) + (y as f32 - 38.0).powi(2)).sqrt();
            image::Luma([(40.0 + 160.0 / (1.0 + ((d - 25.0) * 1.5).exp())) as u8])
        });
        let mut ours = GrayImage::new(80, 80);
        canny(
            &src,
            &mut ours,
            &CannyParams {
                low: 40.0,
                high: 100.0,
                norm: Norm::L2,
            },
        )
        .unwrap();
        let theirs = imageproc::edges::canny(&src, 40.0, 100.0);
        let a: Vec<(i32, i32)> = ours
            .enumerate_pixels()
            .filter(|p| p.2[0] > 0)
            .map(|p| (p.0 as i32, p.1 as i32))
            .collect();
        let b: Vec<(i32, i32)> = theirs
            .enumerate_pixels()
            .filter(|p| p.2[0] > 0)
            .map(|p| (p.0 as i32, p.1 as i32))
            .collect();
        assert!(!a.is_empty() && !b.is_empty());
        let near = a
            .iter()
            .filter(|p| {
                b.iter()
                    .any(|q| (p.0 - q.0).abs() <= 1 && (p.1 - q.1).abs() <= 1)
            })
            .count();
        assert!(
            near as f64 >= 0.95 * a.len() as f64,
            "{near} of {}",
            a.len()
        );
    }
}
