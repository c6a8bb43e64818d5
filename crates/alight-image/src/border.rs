//! Border index maps, as OpenCV names them.
//!
//! `reflect101`: `gfedcb|abcdefgh|gfedcba` (OpenCV's `BORDER_REFLECT_101`, its default for filters).
//! `replicate`: `aaaaaa|abcdefgh|hhhhhhh` (`BORDER_REPLICATE`, used by OpenCV's Canny and median).

/// How a kernel reads pixels outside the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Border {
    /// Mirror without repeating the edge pixel (`BORDER_REFLECT_101`).
    #[default]
    Reflect101,
    /// Repeat the edge pixel (`BORDER_REPLICATE`).
    Replicate,
}

impl Border {
    /// Maps a possibly out-of-range index `i` into `0..n` (`n >= 1`).
    #[inline]
    pub fn index(self, i: isize, n: usize) -> usize {
        match self {
            Border::Replicate => i.clamp(0, n as isize - 1) as usize,
            Border::Reflect101 => reflect101(i, n),
        }
    }
}

/// `BORDER_REFLECT_101` index map into `0..n` (`n >= 1`); repeats reflections for far indices.
#[inline]
pub fn reflect101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let mut i = i;
    loop {
        if i < 0 {
            i = -i;
        } else if i >= n {
            i = 2 * (n - 1) - i;
        } else {
            return i as usize;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv_pattern() {
        // gfedcb|abcdefgh|gfedcba with n = 8
        let got: Vec<usize> = (-3..11).map(|i| reflect101(i, 8)).collect();
        assert_eq!(got, vec![3, 2, 1, 0, 1, 2, 3, 4, 5, 6, 7, 6, 5, 4]);
        assert_eq!(reflect101(-5, 1), 0);
        assert_eq!(Border::Replicate.index(-4, 5), 0);
        assert_eq!(Border::Replicate.index(9, 5), 4);
    }
}
