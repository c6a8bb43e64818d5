//! Order statistics of samples.

use std::cmp::Ordering;

/// Numbers with a total order (IEEE 754's `totalOrder`: NaN sorts above every number).
pub trait TotalOrder: Copy {
    /// The total order's comparison.
    fn total_order(&self, other: &Self) -> Ordering;
}

impl TotalOrder for f64 {
    fn total_order(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

impl TotalOrder for f32 {
    fn total_order(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

/// The upper median of `v`: the element at index `len / 2` of `v` in order (for an even count
/// the upper of the two middle ones). Reorders `v`; `None` when it is empty.
pub fn median<T: TotalOrder>(v: &mut [T]) -> Option<T> {
    if v.is_empty() {
        return None;
    }
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, T::total_order);
    Some(*m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_upper_median_as_sorting_gives_it() {
        assert_eq!(median::<f64>(&mut []), None);
        assert_eq!(median(&mut [3.0]), Some(3.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(3.0));
        assert_eq!(median(&mut [5.0f32, -1.0, 2.0]), Some(2.0));
        // against a sort, on scrambled samples
        let mut v: Vec<f64> = (0..101)
            .map(|i| ((i * 37) % 101) as f64 * 0.5 - 7.0)
            .collect();
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(median(&mut v), Some(sorted[50]));
    }
}
