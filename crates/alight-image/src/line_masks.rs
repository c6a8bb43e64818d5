//! The 3x3 line-detection masks of the runway document (document 000), after Gonzalez & Woods.
//!
//! Each mask sums to zero and answers `6 * contrast` on a one-pixel-wide bright line in its
//! direction: horizontal `[-1 -1 -1; 2 2 2; -1 -1 -1]`, vertical `[-1 2 -1; -1 2 -1; -1 2 -1]`,
//! 45 degrees `[-1 -1 2; -1 2 -1; 2 -1 -1]` (rising to the right), 135 degrees
//! `[2 -1 -1; -1 2 -1; -1 -1 2]`. Correlation (as OpenCV's `filter2D`), `BORDER_REFLECT_101`,
//! exact `i16` output.

use crate::{border::reflect101, check_not_empty, check_same_size, Gray16, GrayImage, ImageError};

/// Which line direction a mask answers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineMask {
    /// Horizontal lines.
    Horizontal,
    /// Vertical lines.
    Vertical,
    /// Lines at +45 degrees (rising to the right in the image).
    Diagonal45,
    /// Lines at 135 degrees (falling to the right).
    Diagonal135,
}

impl LineMask {
    /// The mask, row-major, row 0 on top.
    pub fn kernel(self) -> [[i16; 3]; 3] {
        match self {
            LineMask::Horizontal => [[-1, -1, -1], [2, 2, 2], [-1, -1, -1]],
            LineMask::Vertical => [[-1, 2, -1], [-1, 2, -1], [-1, 2, -1]],
            LineMask::Diagonal45 => [[-1, -1, 2], [-1, 2, -1], [2, -1, -1]],
            LineMask::Diagonal135 => [[2, -1, -1], [-1, 2, -1], [-1, -1, 2]],
        }
    }
}

/// Correlates `src` with `mask` into `dst`.
///
/// # Errors
/// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
pub fn line_response(src: &GrayImage, dst: &mut Gray16, mask: LineMask) -> Result<(), ImageError> {
    check_same_size(src, dst, "line mask output")?;
    check_not_empty(src)?;
    let k = mask.kernel();
    let (w, h) = (src.width() as usize, src.height() as usize);
    let s = src.as_raw();
    let d: &mut [i16] = dst.as_mut();
    for y in 0..h {
        let rows = [
            reflect101(y as isize - 1, h),
            y,
            reflect101(y as isize + 1, h),
        ];
        let out = &mut d[y * w..(y + 1) * w];
        out.fill(0);
        if w >= 3 {
            // interior: nine shifted, scaled rows added tap by tap (vectorisable)
            for (kr, &ry) in k.iter().zip(&rows) {
                let row = &s[ry * w..(ry + 1) * w];
                for (j, &c) in kr.iter().enumerate() {
                    for (o, &p) in out[1..w - 1].iter_mut().zip(&row[j..j + w - 2]) {
                        *o += c * p as i16;
                    }
                }
            }
        }
        for x in [0, w - 1] {
            let cols = [
                reflect101(x as isize - 1, w),
                x,
                reflect101(x as isize + 1, w),
            ];
            let mut acc = 0i16;
            for (kr, &ry) in k.iter().zip(&rows) {
                for (&c, &cx) in kr.iter().zip(&cols) {
                    acc += c * s[ry * w + cx] as i16;
                }
            }
            out[x] = acc;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mask_prefers_its_own_direction() {
        type OnLine = fn(i32, i32) -> bool;
        let lines: [(LineMask, OnLine); 4] = [
            (LineMask::Horizontal, |_, y| y == 8),
            (LineMask::Vertical, |x, _| x == 8),
            (LineMask::Diagonal45, |x, y| x + y == 16),
            (LineMask::Diagonal135, |x, y| x == y),
        ];
        for (mask, on) in lines {
            let src = GrayImage::from_fn(17, 17, |x, y| {
                image::Luma([if on(x as i32, y as i32) { 110 } else { 10 }])
            });
            let mut best = (i16::MIN, mask);
            for other in [
                LineMask::Horizontal,
                LineMask::Vertical,
                LineMask::Diagonal45,
                LineMask::Diagonal135,
            ] {
                let mut dst = Gray16::new(17, 17);
                line_response(&src, &mut dst, other).unwrap();
                let r = dst.get_pixel(8, 8)[0];
                if other == mask {
                    assert_eq!(r, 600, "{mask:?} answers 6 x contrast");
                }
                if r > best.0 {
                    best = (r, other);
                }
            }
            assert_eq!(best.1, mask);
        }
    }

    #[test]
    fn zero_on_constant_and_matches_imageproc_inside() {
        let c = GrayImage::from_pixel(4, 3, image::Luma([200]));
        let mut d = Gray16::new(4, 3);
        line_response(&c, &mut d, LineMask::Diagonal45).unwrap();
        assert!(d.as_raw().iter().all(|&v| v == 0));
        let src = GrayImage::from_fn(30, 20, |x, y| {
            image::Luma([((x * 31 + y * 17 + x * y) % 256) as u8])
        });
        let mut ours = Gray16::new(30, 20);
        line_response(&src, &mut ours, LineMask::Diagonal135).unwrap();
        let k: Vec<i32> = LineMask::Diagonal135
            .kernel()
            .iter()
            .flatten()
            .map(|&v| v as i32)
            .collect();
        let theirs: image::ImageBuffer<image::Luma<i32>, Vec<i32>> =
            imageproc::filter::filter3x3(&src, &k);
        for y in 1..19 {
            for x in 1..29 {
                assert_eq!(ours.get_pixel(x, y)[0] as i32, theirs.get_pixel(x, y)[0]);
            }
        }
    }
}
