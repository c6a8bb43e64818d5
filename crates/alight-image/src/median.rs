//! Median filter with square windows of 3, 5 or 7 pixels, by sorted columns and a pruned
//! selection network.
//!
//! Algorithm: each output row first sorts, for every image column, the `k` values of the window's
//! rows (a sorting network applied element-wise along the row, so one sort serves `k` windows).
//! A window is then `k` sorted columns, and its median comes from a selection network built by
//! `build.rs`: Batcher's odd-even merge sort, less the comparators that never exchange on sorted
//! columns (by the 0-1 principle restricted to such inputs) and those that cannot reach the median
//! (for 5x5: 85 comparators where the plain network needs 150). The network is generated as
//! straight-line code over 128 output pixels at once, element-wise `min`/`max` that the compiler
//! vectorises, its wires read straight from the sorted rows (the last block of a row ends at the
//! row's end; a frame narrower than 128 goes through rows padded that wide); no per-pixel sort. For 3x3 the sorted columns give the median directly as
//! `med3(max of lows, med3 of mids, min of highs)`, the columns sorted straight from the three
//! source rows in one pass.
//! Border: `BORDER_REPLICATE`, as OpenCV's `medianBlur`, with which the output is bit-exact.
//! Ties need no rule: the median of a multiset is unique.

use crate::{check_not_empty, check_same_size, error::invalid, GrayImage, ImageError};

include!(concat!(env!("OUT_DIR"), "/median_networks.rs"));

/// Output pixels processed together. Measured on 720x480, 5x5: 32 lanes 1.16 ms, 64 0.72 ms,
/// 128 0.51 ms, 256 0.77 ms (the wires then leave the L1 cache).
const LANES: usize = 128;

/// A median filter owning its row scratch for one frame width.
pub struct MedianFilter {
    ksize: usize,
    width: usize,
    /// `ksize` rows of `width + ksize - 1` bytes: the window rows, replicated at the sides, then
    /// sorted down each column.
    cols: Vec<u8>,
}

impl MedianFilter {
    /// A `ksize` x `ksize` filter (`ksize` 3, 5 or 7) for frames `width` pixels wide.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] for another `ksize`.
    pub fn new(ksize: u32, width: u32) -> Result<Self, ImageError> {
        if !matches!(ksize, 3 | 5 | 7) {
            return Err(invalid(
                "ksize",
                format!("{ksize}: the median takes 3, 5 or 7"),
            ));
        }
        let k = ksize as usize;
        Ok(MedianFilter {
            ksize: k,
            width: width as usize,
            cols: vec![0; k * (width as usize + k - 1)],
        })
    }

    /// Filters `src` into `dst`.
    ///
    /// # Errors
    /// [`ImageError::SizeMismatch`] when `dst` differs in size or `src` is not as wide as given to
    /// [`MedianFilter::new`]; [`ImageError::Empty`] for an empty image.
    pub fn apply(&mut self, src: &GrayImage, dst: &mut GrayImage) -> Result<(), ImageError> {
        check_same_size(src, dst, "median output")?;
        check_not_empty(src)?;
        if src.width() as usize != self.width {
            return Err(invalid(
                "width",
                format!(
                    "frame is {} wide, filter made for {}",
                    src.width(),
                    self.width
                ),
            ));
        }
        match self.ksize {
            3 => self.run(src, dst, select9, SORT3),
            5 => self.run(src, dst, select25, SORT5),
            _ => self.run(src, dst, select49, SORT7),
        }
        Ok(())
    }

    fn run(
        &mut self,
        src: &GrayImage,
        dst: &mut GrayImage,
        select: fn(&[u8], usize, usize) -> [u8; LANES],
        sort: &[(u8, u8)],
    ) {
        let (w, h, k) = (self.width, src.height() as usize, self.ksize);
        let r = k / 2;
        let pw = w + 2 * r;
        let s = src.as_raw();
        let d: &mut [u8] = dst.as_mut();
        // a frame narrower than the lanes: its sorted rows copied into rows that are wide enough
        let narrow_pw = LANES + k - 1;
        let mut narrow = if w < LANES {
            vec![0u8; k * narrow_pw]
        } else {
            Vec::new()
        };
        for y in 0..h {
            if k == 3 {
                let row = |yy: usize| &s[yy * w..(yy + 1) * w];
                let (a, b, c) = (row(y.saturating_sub(1)), row(y), row((y + 1).min(h - 1)));
                median3_row(&mut self.cols, pw, [a, b, c], &mut d[y * w..(y + 1) * w]);
                continue;
            }
            for dy in 0..k {
                let yy = (y as isize + dy as isize - r as isize).clamp(0, h as isize - 1) as usize;
                let row = &s[yy * w..yy * w + w];
                let c = &mut self.cols[dy * pw..(dy + 1) * pw];
                c[..r].fill(row[0]);
                c[r..r + w].copy_from_slice(row);
                c[r + w..].fill(row[w - 1]);
            }
            for &(a, b) in sort {
                let (lo, hi) = self.cols.split_at_mut(b as usize * pw);
                let x = &mut lo[a as usize * pw..(a as usize + 1) * pw];
                let y2 = &mut hi[..pw];
                for (p, q) in x.iter_mut().zip(y2.iter_mut()) {
                    let (m, n) = (*p, *q);
                    *p = m.min(n);
                    *q = m.max(n);
                }
            }
            let out = &mut d[y * w..(y + 1) * w];
            if w < LANES {
                for rank in 0..k {
                    narrow[rank * narrow_pw..rank * narrow_pw + pw]
                        .copy_from_slice(&self.cols[rank * pw..(rank + 1) * pw]);
                }
                out.copy_from_slice(&select(&narrow, narrow_pw, 0)[..w]);
                continue;
            }
            // blocks of LANES outputs, read in place from the sorted rows; the last block ends
            // at the row's end (the outputs it repeats come out the same)
            let mut x0 = 0;
            loop {
                let x = x0.min(w - LANES);
                out[x..x + LANES].copy_from_slice(&select(&self.cols, pw, x));
                if x == w - LANES {
                    break;
                }
                x0 += LANES;
            }
        }
    }
}

/// Median filter of `src` into `dst` with a `ksize` x `ksize` window (`ksize` 3, 5 or 7); allocates
/// its row scratch (use [`MedianFilter`] in a video loop).
///
/// ```
/// use alight_image::{median::median_filter, GrayImage};
/// let src = GrayImage::from_raw(3, 3, vec![0, 0, 0, 0, 255, 0, 0, 0, 0]).unwrap();
/// let mut dst = GrayImage::new(3, 3);
/// median_filter(&src, &mut dst, 3).unwrap();
/// assert!(dst.as_raw().iter().all(|&p| p == 0)); // an isolated spike is removed
/// ```
///
/// # Errors
/// As [`MedianFilter::new`] and [`MedianFilter::apply`].
pub fn median_filter(src: &GrayImage, dst: &mut GrayImage, ksize: u32) -> Result<(), ImageError> {
    MedianFilter::new(ksize, src.width())?.apply(src, dst)
}

/// One output row of the 3x3 median from the window's rows `[a, b, c]` (replicated at the
/// frame's top and bottom by the caller). Each column's three values sorted in one pass into
/// `cols` (three rows of `pw = w + 2`, replicated one pixel at each side); the median of three
/// sorted columns is `med3(max of the lows, med3 of the mids, min of the highs)`, exactly. Both
/// passes are zipped slices, which the compiler vectorises whole.
fn median3_row(cols: &mut [u8], pw: usize, [a, b, c]: [&[u8]; 3], out: &mut [u8]) {
    let w = out.len();
    let (lo, rest) = cols.split_at_mut(pw);
    let (mid, hi) = rest.split_at_mut(pw);
    for ((((l, m), h), (&p, &q)), &r) in lo[1..=w]
        .iter_mut()
        .zip(&mut mid[1..=w])
        .zip(&mut hi[1..=w])
        .zip(a.iter().zip(b))
        .zip(c)
    {
        let (s, t) = (p.min(q), p.max(q));
        *l = s.min(r);
        *h = t.max(r);
        *m = s.max(t.min(r));
    }
    for v in [&mut *lo, &mut *mid, &mut *hi] {
        v[0] = v[1];
        v[w + 1] = v[w];
    }
    for (((o, (l0, l1, l2)), (m0, m1, m2)), (h0, h1, h2)) in out
        .iter_mut()
        .zip(three(lo, w))
        .zip(three(mid, w))
        .zip(three(hi, w))
    {
        let a = l0.max(l1).max(l2);
        let c = h0.min(h1).min(h2);
        *o = med3(a, med3(m0, m1, m2), c);
    }
}

/// Each pixel of `v[1..=w]` with its left and right neighbours.
fn three(v: &[u8], w: usize) -> impl Iterator<Item = (u8, u8, u8)> + '_ {
    let (x0, x1, x2) = (&v[..w], &v[1..=w], &v[2..w + 2]);
    x0.iter().zip(x1).zip(x2).map(|((&p, &q), &r)| (p, q, r))
}

#[inline(always)]
fn med3(a: u8, b: u8, c: u8) -> u8 {
    a.min(b).max(a.max(b).min(c))
}

/// The `LANES` bytes of `cols` from `at` (the caller keeps `at + LANES` within it).
#[inline(always)]
fn lanes_at(cols: &[u8], at: usize) -> [u8; LANES] {
    let mut w = [0u8; LANES];
    w.copy_from_slice(&cols[at..at + LANES]);
    w
}

#[inline(always)]
fn ce(a: &mut [u8; LANES], b: &mut [u8; LANES]) {
    for t in 0..LANES {
        let (p, q) = (a[t], b[t]);
        a[t] = p.min(q);
        b[t] = p.max(q);
    }
}

#[inline(always)]
fn ce_min(a: &mut [u8; LANES], b: &mut [u8; LANES]) {
    for t in 0..LANES {
        a[t] = a[t].min(b[t]);
    }
}

#[inline(always)]
fn ce_max(a: &mut [u8; LANES], b: &mut [u8; LANES]) {
    for t in 0..LANES {
        b[t] = a[t].max(b[t]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Reference written to be as simple as possible: gather with clamped indices and sort.
    fn naive(src: &GrayImage, k: u32) -> GrayImage {
        let (w, h) = (src.width() as i64, src.height() as i64);
        let r = (k / 2) as i64;
        GrayImage::from_fn(src.width(), src.height(), |x, y| {
            let mut v = Vec::new();
            for dy in -r..=r {
                for dx in -r..=r {
                    let xx = (x as i64 + dx).clamp(0, w - 1) as u32;
                    let yy = (y as i64 + dy).clamp(0, h - 1) as u32;
                    v.push(src.get_pixel(xx, yy)[0]);
                }
            }
            v.sort_unstable();
            image::Luma([v[v.len() / 2]])
        })
    }

    #[test]
    fn networks_select_the_median_of_sorted_columns_by_the_zero_one_principle() {
        // On inputs of k sorted columns, a comparator network selects rank n/2 for all inputs iff it
        // does for all 0/1 inputs of that form: (k+1)^k of them.
        for (k, net) in [(3usize, NET9), (5, NET25)] {
            let n = k * k;
            for code in 0..crate::median_inputs::count(k) {
                let mut wires = vec![0u8; n];
                crate::median_inputs::fill(k, code, &mut wires);
                let mut sorted = wires.clone();
                sorted.sort_unstable();
                for &(a, b, _) in net {
                    let (p, q) = (wires[a as usize], wires[b as usize]);
                    wires[a as usize] = p.min(q);
                    wires[b as usize] = p.max(q);
                }
                assert_eq!(wires[n / 2], sorted[n / 2], "k={k} code={code}");
            }
        }
        assert!(
            NET25.len() < 100 && NET9.len() < 20,
            "pruned: {} and {}",
            NET25.len(),
            NET9.len()
        );
    }

    #[test]
    fn edge_cases() {
        for (w, h) in [(1, 1), (1, 9), (9, 1), (2, 3), (70, 3), (130, 5)] {
            let src =
                GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 37 + y * 91) % 251) as u8]));
            for k in [3, 5, 7] {
                let mut dst = GrayImage::new(w, h);
                median_filter(&src, &mut dst, k).unwrap();
                assert_eq!(dst, naive(&src, k), "{w}x{h} k={k}");
            }
        }
        let c = GrayImage::from_pixel(20, 20, image::Luma([77]));
        let mut d = GrayImage::new(20, 20);
        median_filter(&c, &mut d, 5).unwrap();
        assert_eq!(d, c);
        assert!(median_filter(&c, &mut GrayImage::new(19, 20), 5).is_err());
        assert!(median_filter(&c, &mut d, 4).is_err());
        assert!(MedianFilter::new(5, 19).unwrap().apply(&c, &mut d).is_err());
        assert!(median_filter(&GrayImage::new(0, 0), &mut GrayImage::new(0, 0), 3).is_err());
    }

    #[test]
    fn matches_imageproc() {
        let src = GrayImage::from_fn(97, 61, |x, y| {
            image::Luma([((x * x * 7 + y * 13 + x * y) % 256) as u8])
        });
        for k in [3u32, 5, 7] {
            let mut dst = GrayImage::new(97, 61);
            median_filter(&src, &mut dst, k).unwrap();
            let r = k / 2;
            assert_eq!(dst, imageproc::filter::median_filter(&src, r, r), "k={k}");
        }
    }

    proptest! {
        #[test]
        fn prop_matches_naive(w in 1u32..300, h in 1u32..12, seed in any::<u64>(), k in prop::sample::select(vec![3u32, 5, 7])) {
            let mut s = seed;
            let src = GrayImage::from_fn(w, h, |_, _| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                image::Luma([(s >> 56) as u8])
            });
            let mut dst = GrayImage::new(w, h);
            median_filter(&src, &mut dst, k).unwrap();
            prop_assert_eq!(dst, naive(&src, k));
        }
    }
}
