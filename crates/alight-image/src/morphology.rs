//! Grey-level dilation and erosion with rectangular or cross structuring elements.
//!
//! Dilation is the maximum over the element, erosion the minimum; the anchor is the centre (odd
//! sizes). Pixels outside the image are ignored, which is OpenCV's default border for `dilate` and
//! `erode` (`BORDER_CONSTANT` with the neutral value); bit-exact with it.
//!
//! One pass over the image, a row at a time: the vertical bar's extreme over the rows above and
//! below into a row buffer, then the horizontal bar's over that buffer (a rectangle) or over the
//! source row, met with the buffer (a cross). The buffer stays in the L1 cache, so the image is
//! read once per row of the element and written once; each step is a loop over whole rows that
//! the compiler vectorises (min/max of 16-64 bytes at a time). A separable two-pass version with
//! a full-size intermediate image reads and writes about twice as much.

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
    /// The vertical bar's extreme of the row in work.
    col: Vec<u8>,
    /// The frame size it is for.
    size: (u32, u32),
}

impl Morphology {
    /// Scratch for `width` x `height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        Morphology {
            col: vec![0; width as usize],
            size: (width, height),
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
        if src.dimensions() != self.size {
            return Err(ImageError::SizeMismatch {
                what: "morphology scratch",
                expected_width: self.size.0,
                expected_height: self.size.1,
                width: src.width(),
                height: src.height(),
            });
        }
        check_not_empty(src)?;
        let (ew, eh) = match e {
            Element::Rect { width, height } | Element::Cross { width, height } => (width, height),
        };
        if ew % 2 == 0 || eh % 2 == 0 {
            return Err(invalid("element", format!("{ew}x{eh}: sizes must be odd")));
        }
        let (rx, ry) = ((ew / 2) as usize, (eh / 2) as usize);
        let (w, h) = (src.width() as usize, src.height() as usize);
        let s = src.as_raw();
        let row = |k: usize| &s[k * w..(k + 1) * w];
        for (y, out) in dst.as_mut().chunks_exact_mut(w).enumerate() {
            let (lo, hi) = (y.saturating_sub(ry), (y + ry).min(h - 1));
            let col = &mut self.col;
            // the rows two at a time after the first (or first three): fewer passes over `col`
            let mut next = match hi - lo {
                0 => {
                    col.copy_from_slice(row(lo));
                    lo + 1
                }
                1 => {
                    extreme2(col, row(lo), row(lo + 1), op);
                    lo + 2
                }
                _ => {
                    extreme3(col, row(lo), row(lo + 1), row(lo + 2), op);
                    lo + 3
                }
            };
            while next < hi {
                combine2(col, row(next), row(next + 1), op);
                next += 2;
            }
            if next == hi {
                combine(col, row(hi), op);
            }
            match e {
                Element::Rect { .. } => {
                    out.copy_from_slice(col);
                    bar(col, out, rx, op);
                }
                Element::Cross { .. } => {
                    extreme2(out, row(y), col, op);
                    bar(row(y), out, rx, op);
                }
            }
        }
        Ok(())
    }
}

fn pick(op: Op) -> fn(u8, u8) -> u8 {
    match op {
        Op::Max => u8::max,
        Op::Min => u8::min,
    }
}

/// `dst = op(dst, src)`, pointwise.
fn combine(dst: &mut [u8], src: &[u8], op: Op) {
    // each arm its own loop, so that each vectorises with its own instruction
    match op {
        Op::Max => dst.iter_mut().zip(src).for_each(|(d, &s)| *d = (*d).max(s)),
        Op::Min => dst.iter_mut().zip(src).for_each(|(d, &s)| *d = (*d).min(s)),
    }
}

/// `dst = op(a, b)`, pointwise.
fn extreme2(dst: &mut [u8], a: &[u8], b: &[u8], op: Op) {
    match op {
        Op::Max => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&a, &b))| *d = a.max(b)),
        Op::Min => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&a, &b))| *d = a.min(b)),
    }
}

/// `dst = op(a, op(b, c))`, pointwise.
fn extreme3(dst: &mut [u8], a: &[u8], b: &[u8], c: &[u8], op: Op) {
    let abc = a.iter().zip(b).zip(c);
    match op {
        Op::Max => dst
            .iter_mut()
            .zip(abc)
            .for_each(|(d, ((&a, &b), &c))| *d = a.max(b.max(c))),
        Op::Min => dst
            .iter_mut()
            .zip(abc)
            .for_each(|(d, ((&a, &b), &c))| *d = a.min(b.min(c))),
    }
}

/// `dst = op(dst, op(a, b))`, pointwise.
fn combine2(dst: &mut [u8], a: &[u8], b: &[u8], op: Op) {
    match op {
        Op::Max => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&a, &b))| *d = (*d).max(a.max(b))),
        Op::Min => dst
            .iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&a, &b))| *d = (*d).min(a.min(b))),
    }
}

/// `out` met with the extreme of `src` over `r` pixels either side of each (one row; `out`
/// holds `src` or more already). Inside, every shift at once in one pass for the usual radii (1
/// and 2), else a pass a shift meeting both neighbours (`src[x - k]` and `src[x + k]`); the `r`
/// pixels at each end, where some neighbours are outside, one by one.
fn bar(src: &[u8], out: &mut [u8], r: usize, op: Op) {
    let w = src.len();
    let r = r.min(w - 1);
    if r == 0 {
        return;
    }
    if w > 2 * r {
        let inner = &mut out[r..w - r];
        match r {
            1 => combine2(inner, &src[..w - 2], &src[2..], op),
            2 => combine4(
                inner,
                [&src[..w - 4], &src[1..w - 3], &src[3..w - 1], &src[4..]],
                op,
            ),
            _ => {
                for k in 1..=r {
                    combine2(inner, &src[r - k..w - r - k], &src[r + k..w - r + k], op);
                }
            }
        }
    }
    let f = pick(op);
    for x in (0..r.min(w)).chain(r.max(w - r)..w) {
        for k in 1..=r {
            if x >= k {
                out[x] = f(out[x], src[x - k]);
            }
            if x + k < w {
                out[x] = f(out[x], src[x + k]);
            }
        }
    }
}

/// `dst = op(dst, op(op(a, b), op(c, d)))`, pointwise, for `[a, b, c, d]`.
fn combine4(dst: &mut [u8], [a, b, c, d]: [&[u8]; 4], op: Op) {
    let abcd = a.iter().zip(b).zip(c.iter().zip(d));
    match op {
        Op::Max => dst
            .iter_mut()
            .zip(abcd)
            .for_each(|(o, ((&a, &b), (&c, &d)))| *o = (*o).max(a.max(b).max(c.max(d)))),
        Op::Min => dst
            .iter_mut()
            .zip(abcd)
            .for_each(|(o, ((&a, &b), (&c, &d)))| *o = (*o).min(a.min(b).min(c.min(d)))),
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
            let rect = Element::Rect {
                width: k,
                height: k,
            };
            m.dilate(&src, &mut dst, rect).unwrap();
            let oracle = imageproc::morphology::grayscale_dilate(&src, &mask);
            assert_eq!(dst, oracle, "dilate r={r}");
            m.erode(&src, &mut dst, rect).unwrap();
            let oracle = imageproc::morphology::grayscale_erode(&src, &mask);
            assert_eq!(dst, oracle, "erode r={r}");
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

    /// The extreme over the element by brute force: the independent truth for any size.
    fn brute(src: &GrayImage, e: Element, op: Op) -> GrayImage {
        let (w, h) = (src.width() as i64, src.height() as i64);
        let (rx, ry, cross) = match e {
            Element::Rect { width, height } => (width as i64 / 2, height as i64 / 2, false),
            Element::Cross { width, height } => (width as i64 / 2, height as i64 / 2, true),
        };
        GrayImage::from_fn(src.width(), src.height(), |x, y| {
            let (x, y) = (x as i64, y as i64);
            let mut v: Option<u8> = None;
            for dy in -ry..=ry {
                for dx in -rx..=rx {
                    let (u, t) = (x + dx, y + dy);
                    if (cross && dx != 0 && dy != 0) || u < 0 || t < 0 || u >= w || t >= h {
                        continue;
                    }
                    let p = src.get_pixel(u as u32, t as u32)[0];
                    v = Some(v.map_or(p, |v| pick(op)(v, p)));
                }
            }
            image::Luma([v.unwrap()])
        })
    }

    #[test]
    fn every_size_and_element_is_the_brute_force_extreme() {
        for (w, h) in [
            (1, 1),
            (1, 7),
            (2, 5),
            (3, 3),
            (4, 2),
            (5, 9),
            (6, 6),
            (17, 4),
            (40, 11),
        ] {
            let src = sample(w, h);
            let mut m = Morphology::new(w, h);
            let mut dst = GrayImage::new(w, h);
            for (ew, eh) in [(1, 1), (3, 3), (5, 5), (7, 3), (1, 5), (9, 9), (3, 11)] {
                for e in [
                    Element::Rect {
                        width: ew,
                        height: eh,
                    },
                    Element::Cross {
                        width: ew,
                        height: eh,
                    },
                ] {
                    m.dilate(&src, &mut dst, e).unwrap();
                    assert_eq!(dst, brute(&src, e, Op::Max), "dilate {w}x{h} {e:?}");
                    m.erode(&src, &mut dst, e).unwrap();
                    assert_eq!(dst, brute(&src, e, Op::Min), "erode {w}x{h} {e:?}");
                }
            }
        }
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
