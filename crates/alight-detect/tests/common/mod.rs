//! Helpers shared by the detectors' scene tests.

/// The upper median of `v` (at least one sample).
pub fn median(v: &mut [f64]) -> f64 {
    alight_geometry::stats::median(v).expect("samples to take the median of")
}
