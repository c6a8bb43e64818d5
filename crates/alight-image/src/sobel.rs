//! 3x3 Sobel derivatives and gradient magnitude.
//!
//! `gx = [-1 0 1; -2 0 2; -1 0 1]` correlated with the image (positive where intensity grows to the
//! right), `gy` its transpose (positive where it grows downward), as OpenCV's
//! `Sobel(src, CV_16S, 1, 0, 3)` and `(0, 1, 3)`. Border selectable; OpenCV's default is
//! `BORDER_REFLECT_101`, its Canny uses `BORDER_REPLICATE`. Exact integer arithmetic.

use crate::{border::Border, check_not_empty, check_same_size, Gray16, GrayImage, ImageError};

/// Sobel derivatives of `src` into `gx` and `gy` (gray levels x 8 per pixel at most 1020 x 4).
///
/// # Errors
/// [`ImageError::SizeMismatch`], [`ImageError::Empty`].
pub fn sobel(
    src: &GrayImage,
    gx: &mut Gray16,
    gy: &mut Gray16,
    border: Border,
) -> Result<(), ImageError> {
    check_same_size(src, gx, "sobel gx")?;
    check_same_size(src, gy, "sobel gy")?;
    check_not_empty(src)?;
    let (w, h) = (src.width() as usize, src.height() as usize);
    let s = src.as_raw();
    let gxd: &mut [i16] = gx.as_mut();
    let gyd: &mut [i16] = gy.as_mut();
    for y in 0..h {
        let ya = border.index(y as isize - 1, h);
        let yc = border.index(y as isize + 1, h);
        let a = &s[ya * w..ya * w + w];
        let b = &s[y * w..y * w + w];
        let c = &s[yc * w..yc * w + w];
        let ox = &mut gxd[y * w..y * w + w];
        let oy = &mut gyd[y * w..y * w + w];
        // rows a, b, c above, at and below the pixel; columns l, x, r left of, at and right of it
        let grad = |l: usize, x: usize, r: usize| -> (i16, i16) {
            let gx = (a[r] as i16 - a[l] as i16)
                + 2 * (b[r] as i16 - b[l] as i16)
                + (c[r] as i16 - c[l] as i16);
            let gy = (c[l] as i16 - a[l] as i16)
                + 2 * (c[x] as i16 - a[x] as i16)
                + (c[r] as i16 - a[r] as i16);
            (gx, gy)
        };
        if w >= 3 {
            for x in 1..w - 1 {
                (ox[x], oy[x]) = grad(x - 1, x, x + 1);
            }
        }
        for x in [0, w - 1] {
            (ox[x], oy[x]) = grad(
                border.index(x as isize - 1, w),
                x,
                border.index(x as isize + 1, w),
            );
        }
    }
    Ok(())
}

/// L1 gradient magnitude `|gx| + |gy|` into `dst` (as Canny's default norm).
///
/// # Errors
/// [`ImageError::SizeMismatch`].
pub fn magnitude_l1(gx: &Gray16, gy: &Gray16, dst: &mut Gray16) -> Result<(), ImageError> {
    check_same_size(gx, gy, "gy")?;
    check_same_size(gx, dst, "magnitude output")?;
    for ((d, &a), &b) in dst.as_mut().iter_mut().zip(gx.as_raw()).zip(gy.as_raw()) {
        *d = a.abs() + b.abs();
    }
    Ok(())
}

/// L2 gradient magnitude `sqrt(gx^2 + gy^2)` into `dst` (`f32`).
///
/// # Errors
/// [`ImageError::SizeMismatch`].
pub fn magnitude_l2(gx: &Gray16, gy: &Gray16, dst: &mut crate::GrayF32) -> Result<(), ImageError> {
    check_same_size(gx, gy, "gy")?;
    check_same_size(gx, dst, "magnitude output")?;
    for ((d, &a), &b) in dst.as_mut().iter_mut().zip(gx.as_raw()).zip(gy.as_raw()) {
        *d = ((a as f32) * (a as f32) + (b as f32) * (b as f32)).sqrt();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_imageproc_with_replicate_border() {
        // imageproc's Sobel clamps at the border, i.e. BORDER_REPLICATE.
        let src = GrayImage::from_fn(45, 33, |x, y| {
            image::Luma([((x * x + 3 * y * y + x * y) % 256) as u8])
        });
        let (mut gx, mut gy) = (Gray16::new(45, 33), Gray16::new(45, 33));
        sobel(&src, &mut gx, &mut gy, Border::Replicate).unwrap();
        assert_eq!(gx, imageproc::gradients::horizontal_sobel(&src));
        assert_eq!(gy, imageproc::gradients::vertical_sobel(&src));
    }

    #[test]
    fn edge_cases() {
        let c = GrayImage::from_pixel(5, 4, image::Luma([9]));
        let (mut gx, mut gy) = (Gray16::new(5, 4), Gray16::new(5, 4));
        sobel(&c, &mut gx, &mut gy, Border::Reflect101).unwrap();
        assert!(gx.as_raw().iter().chain(gy.as_raw()).all(|&v| v == 0));
        // step edge to the right: gx = 4 * step at the two columns beside it
        let s = GrayImage::from_fn(6, 3, |x, _| image::Luma([if x < 3 { 0 } else { 100 }]));
        let (mut gx, mut gy) = (Gray16::new(6, 3), Gray16::new(6, 3));
        sobel(&s, &mut gx, &mut gy, Border::Reflect101).unwrap();
        assert_eq!(gx.get_pixel(2, 1)[0], 400);
        assert_eq!(gx.get_pixel(3, 1)[0], 400);
        assert_eq!(gx.get_pixel(0, 1)[0], 0);
        let one = GrayImage::from_pixel(1, 1, image::Luma([3]));
        let (mut a, mut b) = (Gray16::new(1, 1), Gray16::new(1, 1));
        sobel(&one, &mut a, &mut b, Border::Reflect101).unwrap();
        assert_eq!((a.get_pixel(0, 0)[0], b.get_pixel(0, 0)[0]), (0, 0));
        assert!(sobel(&one, &mut Gray16::new(2, 1), &mut b, Border::Reflect101).is_err());
    }
}
