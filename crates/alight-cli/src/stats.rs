//! Statistics of the summaries: NaN (`null` in JSON) where there is nothing to take them of.

/// The median of `v`; NaN (`null` in the JSON summary) for none.
pub fn median(v: &mut [f64]) -> f64 {
    alight_geometry::stats::median(v).unwrap_or(f64::NAN)
}

/// The mean of `v`; NaN (`null` in the JSON summary) when there is nothing to average, as
/// [`median`].
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Mean and standard deviation.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}
