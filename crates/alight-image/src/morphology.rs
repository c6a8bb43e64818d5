//! Grey-level dilation and erosion with rectangular or cross structuring elements.
//!
//! Dilation is the maximum over the element, erosion the minimum; the anchor is the centre (odd
//! sizes). Pixels outside the image are ignored, which is OpenCV's default border for `dilate` and
//! `erode` (`BORDER_CONSTANT` with the neutral value); bit-exact with it. A rectangle is computed as
//! a row pass then a column pass; a cross as the pointwise max (min) of its two bars.

use crate::{check_not_empty, check_same_size, error::invalid, GrayImage, ImageError};

/// Shape of the structuring element; sizes in pixels, odd.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Element {
    /// `width` x `height` rectangle.
    Rect {
        /// Width, pixels (odd).
        width: u32,
        /// Height, pixels (odd).
        height: u32,
    },
    /// A horizontal bar `width` long and a vertical bar `height` long through the centre.
    Cross {
        /// Horizontal bar length, pixels (odd).
        width: u32,
        /// Vertical bar length, pixels (odd).
        height: u32,
    },
}

#[derive(Clone, Copy)]
enum Op {
    Max,
    Min,
}

/// Morphology with owned scratch for one frame size.
pub struct Morphology {
    tmp: GrayImage,
    tmp2: GrayImage,
}

impl Morphology {
    /// Scratch for `width` x `height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        Morphology {
            tmp: GrayImage::new(width, height),
            tmp2: GrayImage::new(width, height),
        }
    }

    /// Dilation (local maximum) of `src` into `dst`.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for an even or zero size; size errors.
    pub fn dilate(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        e: Element,
    ) -> Result<(), ImageError> {
        self.run(src, dst, e, Op::Max)
    }

    /// Erosion (local minimum) of `src` into `dst`.
    ///
    /// # Errors
    /// As [`Morphology::dilate`].
    pub fn erode(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        e: Element,
    ) -> Result<(), ImageError> {
        self.run(src, dst, e, Op::Min)
    }

    fn run(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        e: Element,
        op: Op,
    ) -> Result<(), ImageError> {
        check_same_size(src, dst, "morphology output")?;
        check_same_size(src, &self.tmp, "morphology scratch")?;
        check_not_empty(src)?;
        let (ew, eh) = match e {
            Element::Rect { width, height } | Element::Cross { width, height } => (width, height),
        };
        if ew % 2 == 0 || eh % 2 == 0 {
            return Err(invalid("element", format!("{ew}x{eh}: sizes must be odd")));
        }
        let (rx, ry) = ((ew / 2) as usize, (eh / 2) as usize);
        match e {
            Element::Rect { .. } => {
                rows(
                    src.as_raw(),
                    self.tmp.as_mut(),
                    src.width() as usize,
                    rx,
                    op,
                );
                cols(
                    self.tmp.as_raw(),
                    dst.as_mut(),
                    src.width() as usize,
                    src.height() as usize,
                    ry,
                    op,
                );
            }
            Element::Cross { .. } => {
                rows(
                    src.as_raw(),
                    self.tmp.as_mut(),
                    src.width() as usize,
                    rx,
                    op,
                );
                cols(
                    src.as_raw(),
                    self.tmp2.as_mut(),
                    src.width() as usize,
                    src.height() as usize,
                    ry,
                    op,
                );
                for ((d, &a), &b) in dst
                    .as_mut()
                    .iter_mut()
                    .zip(self.tmp.as_raw())
                    .zip(self.tmp2.as_raw())
                {
                    *d = match op {
                        Op::Max => a.max(b),
                        Op::Min => a.min(b),
                    };
                }
            }
        }
        Ok(())
    }
}

fn combine(dst: &mut [u8], src: &[u8], op: Op) {
    match op {
        Op::Max => dst.iter_mut().zip(src).for_each(|(d, &s)| *d = (*d).max(s)),
        Op::Min => dst.iter_mut().zip(src).for_each(|(d, &s)| *d = (*d).min(s)),
    }
}

fn rows(src: &[u8], dst: &mut [u8], w: usize, r: usize, op: Op) {
    for (s, d) in src.chunks_exact(w).zip(dst.chunks_exact_mut(w)) {
        d.copy_from_slice(s);
        for k in 1..=r.min(w - 1) {
            combine(&mut d[..w - k], &s[k..], op);
            combine(&mut d[k..], &s[..w - k], op);
        }
    }
}

fn cols(src: &[u8], dst: &mut [u8], w: usize, h: usize, r: usize, op: Op) {
    dst.copy_from_slice(src);
    for y in 0..h {
        let d = &mut dst[y * w..(y + 1) * w];
        for k in 1..=r {
            if y >= k {
                combine(d, &src[(y - k) * w..(y - k + 1) * w], op);
            }
            if y + k < h {
                combine(d, &src[(y + k) * w..(y + k + 1) * w], op);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imageproc::distance_transform::Norm;

    fn sample(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            image::Luma([((x * 53 + y * 101 + x * y * 7) % 256) as u8])
        })
    }

    #[test]
    fn rect_matches_imageproc_grayscale_dilate_erode() {
        let src = sample(41, 29);
        let mut m = Morphology::new(41, 29);
        let mut dst = GrayImage::new(41, 29);
        for r in [1u8, 2, 3] {
            let k = 2 * r as u32 + 1;
            let mask = imageproc::morphology::Mask::square(r);
            m.dilate(
                &src,
                &mut dst,
                Element::Rect {
                    width: k,
                    height: k,
                },
            )
            .unwrap();
            assert_eq!(
                dst,
                imageproc::morphology::grayscale_dilate(&src, &mask),
                "dilate r={r}"
            );
            m.erode(
                &src,
                &mut dst,
                Element::Rect {
                    width: k,
                    height: k,
                },
            )
            .unwrap();
            assert_eq!(
                dst,
                imageproc::morphology::grayscale_erode(&src, &mask),
                "erode r={r}"
            );
        }
        // binary 3x3 cross = L1 ball of radius 1
        let bin = GrayImage::from_fn(41, 29, |x, y| {
            image::Luma([if (x * 7 + y * 3) % 11 == 0 { 255 } else { 0 }])
        });
        m.dilate(
            &bin,
            &mut dst,
            Element::Cross {
                width: 3,
                height: 3,
            },
        )
        .unwrap();
        assert_eq!(dst, imageproc::morphology::dilate(&bin, Norm::L1, 1));
    }

    #[test]
    fn edge_cases() {
        let mut m = Morphology::new(1, 1);
        let one = GrayImage::from_pixel(1, 1, image::Luma([5]));
        let mut dst = GrayImage::new(1, 1);
        m.dilate(
            &one,
            &mut dst,
            Element::Rect {
                width: 5,
                height: 5,
            },
        )
        .unwrap();
        assert_eq!(dst, one);
        assert!(m
            .dilate(
                &one,
                &mut dst,
                Element::Rect {
                    width: 4,
                    height: 5
                }
            )
            .is_err());
        let src = sample(9, 3);
        let mut m = Morphology::new(9, 3);
        let mut dst = GrayImage::new(9, 3);
        m.erode(
            &src,
            &mut dst,
            Element::Cross {
                width: 21,
                height: 9,
            },
        )
        .unwrap();
        for x in 0..9 {
            for y in 0..3 {
                let row_min = (0..9).map(|i| src.get_pixel(i, y)[0]).min().unwrap();
                let col_min = (0..3).map(|j| src.get_pixel(x, j)[0]).min().unwrap();
                assert_eq!(dst.get_pixel(x, y)[0], row_min.min(col_min));
            }
        }
    }
}
