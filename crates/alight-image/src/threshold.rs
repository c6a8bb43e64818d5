//! Thresholds: Otsu's level, fixed and fraction-of-maximum levels, adaptive (local mean) threshold.
//!
//! Otsu: maximises the between-class variance over the 256-bin histogram in `f64`, skipping levels
//! where a class is empty, keeping the *first* level on ties: OpenCV's `THRESH_OTSU`, whose level it
//! equals. Binary output is `max_value` where `src > level`, else 0 (`THRESH_BINARY`).
//! Adaptive mean: the local mean over a `block` x `block` window with `BORDER_REPLICATE`, rounded to
//! an integer, and `dst = max_value` where `src > mean - c` (OpenCV's `ADAPTIVE_THRESH_MEAN_C` with
//! `THRESH_BINARY`, `c` rounded up to an integer as OpenCV does). Its sums: running column sums
//! down the frame (a row added, a row dropped, per output row), then each row's window along it
//! by doubling (a window of `2m` is two of `m`, one of `m + 1` a window of `m` and a column:
//! five passes for 11), every pass a loop over whole rows that the compiler vectorises; no
//! full-size intermediate.

use crate::{check_not_empty, check_same_size, error::invalid, GrayImage, ImageError};

/// 256-bin histogram of an image.
pub fn histogram(src: &GrayImage) -> [u32; 256] {
    // four tallies, one per pixel of a run of four, summed at the end: neighbouring pixels are
    // often equal, and one tally would make each increment wait for the last one's store
    let mut t = [[0u32; 256]; 4];
    let mut runs = src.as_raw().chunks_exact(4);
    for r in &mut runs {
        t[0][r[0] as usize] += 1;
        t[1][r[1] as usize] += 1;
        t[2][r[2] as usize] += 1;
        t[3][r[3] as usize] += 1;
    }
    for &p in runs.remainder() {
        t[0][p as usize] += 1;
    }
    std::array::from_fn(|i| t[0][i] + t[1][i] + t[2][i] + t[3][i])
}

/// Otsu's level of an image (the level itself belongs to the dark class).
///
/// # Errors
/// [`ImageError::Empty`] for an empty image.
pub fn otsu_level(src: &GrayImage) -> Result<u8, ImageError> {
    check_not_empty(src)?;
    Ok(otsu_level_of_histogram(&histogram(src)))
}

/// Otsu's level of a histogram (0 for an empty or single-valued one).
pub fn otsu_level_of_histogram(hist: &[u32; 256]) -> u8 {
    let total: u64 = hist.iter().map(|&c| c as u64).sum();
    if total == 0 {
        return 0;
    }
    let scale = 1.0 / total as f64;
    let mu: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64 * scale)
        .sum();
    let (mut mu1, mut q1) = (0.0f64, 0.0f64);
    let (mut best, mut best_sigma) = (0u8, 0.0f64);
    for (i, &c) in hist.iter().enumerate() {
        let p_i = c as f64 * scale;
        mu1 *= q1;
        q1 += p_i;
        let q2 = 1.0 - q1;
        if q1.min(q2) < f32::EPSILON as f64 || q1.max(q2) > 1.0 - f32::EPSILON as f64 {
            continue;
        }
        mu1 = (mu1 + i as f64 * p_i) / q1;
        let mu2 = (mu - q1 * mu1) / q2;
        let sigma = q1 * q2 * (mu1 - mu2) * (mu1 - mu2);
        if sigma > best_sigma {
            best_sigma = sigma;
            best = i as u8;
        }
    }
    best
}

/// `dst = max_value` where `src > level`, else 0.
///
/// # Errors
/// [`ImageError::SizeMismatch`].
pub fn threshold_binary(
    src: &GrayImage,
    dst: &mut GrayImage,
    level: u8,
    max_value: u8,
) -> Result<(), ImageError> {
    check_same_size(src, dst, "threshold output")?;
    for (d, &s) in dst.as_mut().iter_mut().zip(src.as_raw()) {
        *d = if s > level { max_value } else { 0 };
    }
    Ok(())
}

/// Level at `fraction` of the image's maximum, `floor(fraction * max)`: with 0.3, a pixel passes
/// when brighter than 30% of the brightest pixel. Returns the level used.
///
/// # Errors
/// [`ImageError::InvalidParameter`] for a fraction outside [0, 1] or NaN; size errors.
pub fn threshold_fraction_of_max(
    src: &GrayImage,
    dst: &mut GrayImage,
    fraction: f64,
    max_value: u8,
) -> Result<u8, ImageError> {
    if !(0.0..=1.0).contains(&fraction) {
        return Err(invalid("fraction", format!("{fraction} is not in [0, 1]")));
    }
    check_not_empty(src)?;
    let max = src.as_raw().iter().copied().max().unwrap_or(0);
    let level = (fraction * max as f64).floor() as u8;
    threshold_binary(src, dst, level, max_value)?;
    Ok(level)
}

/// Adaptive (local mean) threshold with owned scratch for one frame size.
pub struct AdaptiveMean {
    width: usize,
    height: usize,
    /// Column sums over the window's rows, replicated `r` columns at each side.
    col: Vec<u32>,
    /// Window sums along the row, two buffers in turn.
    sums: [Vec<u32>; 2],
}

/// Largest block: the sums and the comparison stay within 32 bits.
pub const MAX_ADAPTIVE_BLOCK: u32 = 1023;

impl AdaptiveMean {
    /// Scratch for `width` x `height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        AdaptiveMean {
            width: width as usize,
            height: height as usize,
            col: Vec::new(),
            sums: [Vec::new(), Vec::new()],
        }
    }

    /// Thresholds `src` against its local mean over `block` x `block` (odd, 3 to
    /// [`MAX_ADAPTIVE_BLOCK`]) minus `c` levels.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for an even, small or large block or non-finite `c`;
    /// size errors.
    pub fn apply(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        block: u32,
        c: f64,
        max_value: u8,
    ) -> Result<(), ImageError> {
        check_same_size(src, dst, "adaptive threshold output")?;
        check_not_empty(src)?;
        if (src.width() as usize, src.height() as usize) != (self.width, self.height) {
            return Err(invalid("size", "frame size differs from AdaptiveMean::new"));
        }
        if !(3..=MAX_ADAPTIVE_BLOCK).contains(&block) || block.is_multiple_of(2) {
            return Err(invalid(
                "block",
                format!("{block} must be odd, 3 to {MAX_ADAPTIVE_BLOCK}"),
            ));
        }
        if !c.is_finite() {
            return Err(invalid("c", "must be finite"));
        }
        let (w, h) = (self.width, self.height);
        let r = (block / 2) as usize;
        let pw = w + 2 * r;
        self.col.resize(pw, 0);
        for b in &mut self.sums {
            b.resize(pw, 0);
        }
        let s = src.as_raw();
        let row = |y: isize| {
            let y = y.clamp(0, h as isize - 1) as usize;
            &s[y * w..(y + 1) * w]
        };
        // the first output row's column sums, its rows replicated above the frame
        let inner = &mut self.col[r..r + w];
        inner.fill(0);
        for dy in -(r as isize)..=r as isize {
            add_row(inner, row(dy));
        }
        // round(sum / n) < src + c  <=>  2 sum < n (2 (src + c) - 1): n is odd, so the mean is
        // never exactly halfway and integer arithmetic decides exactly as OpenCV's rounding
        // does. Beyond +-256 levels `c` decides alone: clamped there, the terms stay in i32.
        let n = (block * block) as i32;
        let idelta = (c.ceil().clamp(-256.0, 256.0)) as i32;
        let base = n * (2 * idelta - 1);
        let out: &mut [u8] = dst.as_mut();
        for y in 0..h {
            let (left, right) = (self.col[r], self.col[r + w - 1]);
            self.col[..r].fill(left);
            self.col[r + w..].fill(right);
            let sums = window_sums(&self.col, &mut self.sums, block as usize);
            for ((o, &sv), &sum) in out[y * w..(y + 1) * w]
                .iter_mut()
                .zip(row(y as isize))
                .zip(&sums[..w])
            {
                // 2 sum < n (2 src) + base, all within i32 for blocks up to MAX_ADAPTIVE_BLOCK
                *o = if 2 * (sum as i32) < 2 * n * sv as i32 + base {
                    max_value
                } else {
                    0
                };
            }
            let y = y as isize;
            let inner = &mut self.col[r..r + w];
            add_row(inner, row(y + r as isize + 1));
            sub_row(inner, row(y - r as isize));
        }
        Ok(())
    }
}

fn add_row(col: &mut [u32], row: &[u8]) {
    col.iter_mut().zip(row).for_each(|(c, &v)| *c += v as u32);
}

fn sub_row(col: &mut [u32], row: &[u8]) {
    col.iter_mut().zip(row).for_each(|(c, &v)| *c -= v as u32);
}

/// The sums of `len` consecutive values of `c` from each place (`c.len() - len + 1` of them, at
/// the front of the returned buffer, one of `bufs`), by doubling: from the window of 1 (`c`),
/// a window of `m` makes one of `2m` (itself and itself `m` on), and one of `m + 1` (itself and
/// `c` `m` on), following the bits of `len` from its highest.
fn window_sums<'a>(c: &'a [u32], bufs: &'a mut [Vec<u32>; 2], len: usize) -> &'a [u32] {
    let n = c.len();
    let [a, b] = bufs;
    a[..n].copy_from_slice(c);
    let (mut cur, mut other) = (a, b);
    let mut m = 1usize;
    for bit in (0..usize::BITS - 1 - len.leading_zeros()).rev() {
        // 2m
        let k = n - 2 * m + 1;
        other[..k]
            .iter_mut()
            .zip(cur[..k].iter().zip(&cur[m..m + k]))
            .for_each(|(o, (&p, &q))| *o = p + q);
        std::mem::swap(&mut cur, &mut other);
        m *= 2;
        if len >> bit & 1 == 1 {
            let k = n - m;
            cur[..k]
                .iter_mut()
                .zip(&c[m..m + k])
                .for_each(|(o, &q)| *o += q);
            m += 1;
        }
    }
    debug_assert_eq!(m, len);
    &cur[..n - len + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Naive Otsu: try every level, between-class variance from scratch, first maximum wins.
    fn naive_otsu(img: &GrayImage) -> u8 {
        let px: Vec<f64> = img.as_raw().iter().map(|&p| p as f64).collect();
        let n = px.len() as f64;
        let (mut best, mut best_v) = (0u8, 0.0);
        for t in 0..=255u32 {
            let (a, b): (Vec<f64>, Vec<f64>) = px.iter().partition(|&&p| p <= t as f64);
            if a.is_empty() || b.is_empty() {
                continue;
            }
            let (ma, mb) = (
                a.iter().sum::<f64>() / a.len() as f64,
                b.iter().sum::<f64>() / b.len() as f64,
            );
            let v = (a.len() as f64 / n) * (b.len() as f64 / n) * (ma - mb) * (ma - mb);
            if v > best_v * (1.0 + 1e-12) {
                best_v = v;
                best = t as u8;
            }
        }
        best
    }

    proptest::proptest! {
        #[test]
        fn histogram_is_imageprocs(w in 1u32..40, h in 1u32..9, seed in 0u64..1000, levels in 1u32..256) {
            // sizes of every remainder of the four-pixel runs; few levels give long equal runs
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.random_range(0..levels) as u8]));
            proptest::prop_assert_eq!(histogram(&img), imageproc::stats::histogram(&img).channels[0]);
        }
    }

    #[test]
    fn otsu_on_bimodal_and_edge_cases() {
        let img = GrayImage::from_fn(50, 40, |x, y| {
            image::Luma([if (x + y) % 3 == 0 {
                40 + (x % 5) as u8
            } else {
                180 + (y % 7) as u8
            }])
        });
        let t = otsu_level(&img).unwrap();
        assert!((44..180).contains(&t), "{t}");
        assert_eq!(t, naive_otsu(&img));
        assert_eq!(
            otsu_level(&GrayImage::from_pixel(3, 3, image::Luma([9]))).unwrap(),
            0
        );
        assert!(otsu_level(&GrayImage::new(0, 4)).is_err());
        let noisy = GrayImage::from_fn(31, 29, |x, y| {
            image::Luma([((x * 131 + y * 71 + x * y * 3) % 256) as u8])
        });
        assert_eq!(otsu_level(&noisy).unwrap(), naive_otsu(&noisy));
    }

    #[test]
    fn fraction_of_max() {
        let img = GrayImage::from_fn(10, 1, |x, _| image::Luma([(x * 20) as u8]));
        let mut dst = GrayImage::new(10, 1);
        let level = threshold_fraction_of_max(&img, &mut dst, 0.3, 255).unwrap();
        assert_eq!(level, 54); // 0.3 * 180
        let on: Vec<u32> = (0..10).filter(|&x| dst.get_pixel(x, 0)[0] == 255).collect();
        assert_eq!(on, vec![3, 4, 5, 6, 7, 8, 9]);
        assert!(threshold_fraction_of_max(&img, &mut dst, 1.5, 255).is_err());
    }

    #[test]
    fn adaptive_mean_matches_naive() {
        let img = GrayImage::from_fn(37, 23, |x, y| {
            image::Luma([((x * 17 + y * 29 + x * y) % 256) as u8])
        });
        let mut dst = GrayImage::new(37, 23);
        let mut am = AdaptiveMean::new(37, 23);
        // wider than the frame, and far levels where `c` alone decides
        for (block, c) in [
            (3u32, 0.0),
            (7, 5.0),
            (11, -2.5),
            (31, 1.0),
            (61, -3.0),
            (3, 300.0),
            (5, -300.0),
        ] {
            am.apply(&img, &mut dst, block, c, 255).unwrap();
            let r = (block / 2) as i64;
            for y in 0..23i64 {
                for x in 0..37i64 {
                    let mut s = 0u32;
                    for dy in -r..=r {
                        for dx in -r..=r {
                            s += img.get_pixel(
                                (x + dx).clamp(0, 36) as u32,
                                (y + dy).clamp(0, 22) as u32,
                            )[0] as u32;
                        }
                    }
                    let mean = (s as f64 / (block * block) as f64).round() as i32;
                    let want = if (img.get_pixel(x as u32, y as u32)[0] as i32 - mean)
                        > -(c.ceil() as i32)
                    {
                        255
                    } else {
                        0
                    };
                    assert_eq!(dst.get_pixel(x as u32, y as u32)[0], want);
                }
            }
        }
        assert!(am.apply(&img, &mut dst, 4, 0.0, 255).is_err());
        assert!(am
            .apply(&img, &mut dst, MAX_ADAPTIVE_BLOCK + 2, 0.0, 255)
            .is_err());
    }
}
