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

/// Mean and standard deviation (NaN for none: JSON's null).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_and_deviation_of_none_are_unknown_not_zero() {
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 1.0));
        let (m, s) = mean_std(&[]);
        assert!(m.is_nan() && s.is_nan());
        assert_eq!(serde_json::json!({ "m": m }).to_string(), r#"{"m":null}"#);
    }
}
