//! Median filter with square windows of 3, 5 or 7 pixels, by a pruned sorting network.
//!
//! Algorithm: Batcher's odd-even merge sort network for the next power of two above `k*k`, with
//! every comparator that touches a padding wire dropped (padding is `+inf`, so those comparators
//! are no-ops), then pruned backwards to the comparators that can reach the median wire; the
//! network is built at compile time. It runs on 64 output pixels at once as element-wise `min`/`max`
//! over short arrays, which the compiler vectorises; no per-pixel sort.
//! Border: `BORDER_REPLICATE`, as OpenCV's `medianBlur`, with which the output is bit-exact.
//! Ties need no rule: the median of a multiset is unique.

use crate::{check_not_empty, check_same_size, error::invalid, GrayImage, ImageError};

const MAX_COMPARATORS: usize = 600;
const OP_BOTH: u8 = 0;
const OP_MIN: u8 = 1;
const OP_MAX: u8 = 2;

/// A compare-exchange network selecting the median of `n` values.
#[derive(Clone, Copy)]
struct Network {
    /// (low wire, high wire, which outputs are needed)
    ops: [(u8, u8, u8); MAX_COMPARATORS],
    len: usize,
}

const fn median_network(n: usize) -> Network {
    let mut pow2 = 1;
    while pow2 < n {
        pow2 *= 2;
    }
    let mut all = [(0u8, 0u8); MAX_COMPARATORS];
    let mut count = 0;
    let mut p = 1;
    while p < pow2 {
        let mut k = p;
        while k >= 1 {
            let mut j = k % p;
            while j + k < pow2 {
                let mut i = 0;
                while i < k && i + j + k < pow2 {
                    if (i + j) / (2 * p) == (i + j + k) / (2 * p) {
                        let (a, b) = (i + j, i + j + k);
                        if b < n {
                            all[count] = (a as u8, b as u8);
                            count += 1;
                        }
                    }
                    i += 1;
                }
                j += 2 * k;
            }
            k /= 2;
        }
        p *= 2;
    }
    let mut live = [false; 64];
    live[n / 2] = true;
    let mut rev = [(0u8, 0u8, 0u8); MAX_COMPARATORS];
    let mut kept = 0;
    let mut idx = count;
    while idx > 0 {
        idx -= 1;
        let (a, b) = all[idx];
        let (la, lb) = (live[a as usize], live[b as usize]);
        if la || lb {
            let op = if la && lb {
                OP_BOTH
            } else if la {
                OP_MIN
            } else {
                OP_MAX
            };
            rev[kept] = (a, b, op);
            kept += 1;
            live[a as usize] = true;
            live[b as usize] = true;
        }
    }
    let mut ops = [(0u8, 0u8, 0u8); MAX_COMPARATORS];
    let mut t = 0;
    while t < kept {
        ops[t] = rev[kept - 1 - t];
        t += 1;
    }
    Network { ops, len: kept }
}

const NET9: Network = median_network(9);
const NET25: Network = median_network(25);
const NET49: Network = median_network(49);
// The table must have room to spare (the const fn would fail to build past it anyway).
const _: () = assert!(NET49.len < MAX_COMPARATORS);

/// Pixels processed together; 64 keeps the 49 lanes of a 7x7 window in 3 KiB of stack.
const LANES: usize = 64;

/// Median filter of `src` into `dst` with a `ksize` x `ksize` window (`ksize` 3, 5 or 7).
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
/// [`ImageError::InvalidParameter`] for another `ksize`, [`ImageError::SizeMismatch`] when `dst`
/// differs in size, [`ImageError::Empty`] for an empty image.
pub fn median_filter(src: &GrayImage, dst: &mut GrayImage, ksize: u32) -> Result<(), ImageError> {
    check_same_size(src, dst, "median output")?;
    check_not_empty(src)?;
    match ksize {
        3 => run::<9>(src, dst, 3, &NET9),
        5 => run::<25>(src, dst, 5, &NET25),
        7 => run::<49>(src, dst, 7, &NET49),
        _ => {
            return Err(invalid(
                "ksize",
                format!("{ksize}: the median takes 3, 5 or 7"),
            ))
        }
    }
    Ok(())
}

fn run<const N: usize>(src: &GrayImage, dst: &mut GrayImage, k: usize, net: &Network) {
    let (w, h) = (src.width() as usize, src.height() as usize);
    let r = k / 2;
    let s = src.as_raw();
    let d: &mut [u8] = dst.as_mut();
    let mut lanes = [[0u8; LANES]; N];
    let mut rows = [0usize; 7];
    for y in 0..h {
        for (dy, row) in rows.iter_mut().enumerate().take(k) {
            *row = (y as isize + dy as isize - r as isize).clamp(0, h as isize - 1) as usize * w;
        }
        let mut x0 = 0;
        while x0 < w {
            let len = LANES.min(w - x0);
            let interior = x0 >= r && x0 + len + r <= w;
            for dy in 0..k {
                let row = &s[rows[dy]..rows[dy] + w];
                for dx in 0..k {
                    let lane = &mut lanes[dy * k + dx];
                    if interior {
                        let start = x0 + dx - r;
                        lane[..len].copy_from_slice(&row[start..start + len]);
                    } else {
                        for (t, v) in lane[..len].iter_mut().enumerate() {
                            let xx = (x0 as isize + t as isize + dx as isize - r as isize)
                                .clamp(0, w as isize - 1)
                                as usize;
                            *v = row[xx];
                        }
                    }
                }
            }
            apply(&mut lanes, net);
            d[y * w + x0..y * w + x0 + len].copy_from_slice(&lanes[N / 2][..len]);
            x0 += len;
        }
    }
}

#[inline]
fn apply<const N: usize>(lanes: &mut [[u8; LANES]; N], net: &Network) {
    for &(a, b, op) in &net.ops[..net.len] {
        let (lo, hi) = lanes.split_at_mut(b as usize);
        let x = &mut lo[a as usize];
        let y = &mut hi[0];
        match op {
            OP_BOTH => {
                for t in 0..LANES {
                    let (p, q) = (x[t], y[t]);
                    x[t] = p.min(q);
                    y[t] = p.max(q);
                }
            }
            OP_MIN => {
                for t in 0..LANES {
                    x[t] = x[t].min(y[t]);
                }
            }
            _ => {
                for t in 0..LANES {
                    y[t] = x[t].max(y[t]);
                }
            }
        }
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
    fn networks_select_the_median_by_the_zero_one_principle() {
        // A comparator network selects rank m for all inputs iff it does for all 0/1 inputs.
        for (n, net) in [(9usize, &NET9)] {
            for bits in 0u32..(1 << n) {
                let mut v: Vec<u8> = (0..n).map(|i| ((bits >> i) & 1) as u8).collect();
                let ones = v.iter().filter(|&&b| b == 1).count();
                let mut lanes = vec![[0u8; 1]; n];
                for (l, &b) in lanes.iter_mut().zip(&v) {
                    l[0] = b;
                }
                for &(a, b, _) in &net.ops[..net.len] {
                    let (p, q) = (lanes[a as usize][0], lanes[b as usize][0]);
                    lanes[a as usize][0] = p.min(q);
                    lanes[b as usize][0] = p.max(q);
                }
                v.sort_unstable();
                assert_eq!(lanes[n / 2][0], v[n / 2], "bits {bits:b} ones {ones}");
            }
        }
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
        fn prop_matches_naive(w in 1u32..90, h in 1u32..12, seed in any::<u64>(), k in prop::sample::select(vec![3u32, 5, 7])) {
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
