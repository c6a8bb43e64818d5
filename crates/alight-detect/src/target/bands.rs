//! Target detectors for bands of height: a detector's area filter and tilt gates follow its
//! altitude range, and one range from a descent's start down to the last metre would pass regions
//! a hundred times apart in area. Each band spans a factor of three in height, and neighbours
//! overlap by half of one, so that a vehicle between two bands is in both.

use super::{TargetDetector, TargetParams};
use crate::DetectError;
use alight_geometry::Camera;

/// Heights of one band's top over its bottom.
const SPAN: f64 = 3.0;
/// A band starts this factor below the top of the one before.
const OVERLAP: f64 = 1.5;
/// The last band reaches this factor above the highest height asked for.
const HEADROOM: f64 = 1.2;

/// Detectors of one marker and camera for bands of height, metres.
pub struct HeightBands {
    bands: Vec<((f64, f64), TargetDetector)>,
}

impl HeightBands {
    /// Bands from `params.expected.altitude_m.0` up past its `.1`, each a detector of `params`
    /// with that band's altitude range; a range of a factor of three or less is one band, itself.
    ///
    /// # Errors
    /// [`DetectError::Target`] when the heights are not finite and positive, or a band's
    /// detector cannot be set up for this camera and marker.
    pub fn new(camera: &Camera, params: &TargetParams) -> Result<Self, DetectError> {
        let (lo, hi) = params.expected.altitude_m;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
            return Err(DetectError::Target {
                reason: "the altitude range must be positive, finite and in order",
            });
        }
        let band = |range: (f64, f64)| -> Result<_, DetectError> {
            let mut p = params.clone();
            p.expected.altitude_m = range;
            Ok((range, TargetDetector::new(camera, p)?))
        };
        if hi <= lo * SPAN {
            return Ok(HeightBands {
                bands: vec![band((lo, hi))?],
            });
        }
        let mut bands = Vec::new();
        let mut bottom = lo;
        loop {
            let top = bottom * SPAN;
            bands.push(band((bottom, top))?);
            if top >= HEADROOM * hi {
                break;
            }
            bottom = top / OVERLAP;
        }
        Ok(HeightBands { bands })
    }

    /// How many bands.
    pub fn len(&self) -> usize {
        self.bands.len()
    }

    /// Never: there is at least one band.
    pub fn is_empty(&self) -> bool {
        self.bands.is_empty()
    }

    /// Band `k`'s heights, metres (bottom, top).
    pub fn heights(&self, k: usize) -> (f64, f64) {
        self.bands[k.min(self.bands.len() - 1)].0
    }

    /// The index of the band whose geometric middle is nearest `height_m`.
    pub fn index_for(&self, height_m: f64) -> usize {
        let h = height_m.max(0.1).ln();
        let d = |i: usize| {
            let (lo, hi) = self.bands[i].0;
            (h - 0.5 * (lo.ln() + hi.ln())).abs()
        };
        (0..self.bands.len())
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))
            .unwrap_or(0)
    }

    /// The detector for a vehicle `height_m` above the marker.
    pub fn for_height(&mut self, height_m: f64) -> &mut TargetDetector {
        let k = self.index_for(height_m);
        &mut self.bands[k].1
    }

    /// Band `k`'s detector (clamped to the last band).
    pub fn band(&mut self, k: usize) -> &mut TargetDetector {
        let k = k.min(self.bands.len() - 1);
        &mut self.bands[k].1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::Expected;

    fn bands(lo: f64, hi: f64) -> HeightBands {
        let cam = Camera::from_hfov(480, 360, 60.0).unwrap();
        let p = TargetParams {
            expected: Expected {
                altitude_m: (lo, hi),
                max_tilt_deg: 25.0,
                ..Expected::default()
            },
            ..TargetParams::default()
        };
        HeightBands::new(&cam, &p).unwrap()
    }

    #[test]
    fn bands_cover_the_range_with_overlap_and_the_nearest_is_chosen() {
        let b = bands(0.4, 10.0);
        assert!(b.len() > 1);
        assert_eq!(b.heights(0).0, 0.4);
        assert!(b.heights(b.len() - 1).1 >= 10.0);
        for k in 1..b.len() {
            let (prev, this) = (b.heights(k - 1), b.heights(k));
            assert!(this.0 < prev.1, "band {k} overlaps the one below");
            assert!((this.1 / this.0 - SPAN).abs() < 1e-9);
        }
        // every height in the range is inside the band chosen for it
        for h in [0.45, 0.9, 2.0, 3.3, 6.0, 9.5] {
            let (lo, hi) = b.heights(b.index_for(h));
            assert!(lo <= h && h <= hi, "{h} in {lo}-{hi}");
        }
    }

    #[test]
    fn a_narrow_range_is_one_band_and_nonsense_is_an_error() {
        let b = bands(2.0, 5.0);
        assert_eq!(b.len(), 1);
        assert_eq!(b.heights(0), (2.0, 5.0));
        let cam = Camera::from_hfov(480, 360, 60.0).unwrap();
        for r in [(0.0, 3.0), (3.0, 1.0), (f64::NAN, 2.0)] {
            let mut p = TargetParams::default();
            p.expected.altitude_m = r;
            assert!(HeightBands::new(&cam, &p).is_err(), "{r:?}");
        }
    }
}
