//! Sub-pixel edge points along a marker's projected sides.
//!
//! Each side is sampled at stations about a pixel apart, keeping clear of its corners; at each
//! station the image is read along the side's outward normal and the edge placed where the
//! profile crosses halfway between its inside and outside levels. For a blur that is symmetric
//! about the edge that crossing *is* the edge, whatever the blur's width, where the peak of a
//! derivative filter is biased by sampling; the levels come from each profile's own ends, so a
//! gradient of light across the marker (glare) does not move it.

use crate::horizon::profile::sample;
use alight_geometry::pose::Pose;
use alight_geometry::target::{Marker, SidePoints};
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// A gray level at which the sensor is taken to be saturated.
const SATURATED: f32 = 250.0;

/// How edges are searched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSearch {
    /// Half-length of the profile across the predicted side, pixels.
    pub reach_px: i32,
    /// Station spacing along a side, pixels.
    pub step_px: f64,
    /// Distance kept from the corners beyond the reach, pixels (a blurred corner rounds off
    /// over about twice the blur).
    pub corner_clear_px: f64,
    /// Smallest inside-minus-outside contrast of a profile, gray levels.
    pub min_contrast: f32,
}

/// What the stations of one side saw.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SideStats {
    /// Stations placed along the side.
    pub stations: usize,
    /// Stations where an edge could be seen: the profile inside the frame and not saturated.
    pub observable: usize,
    /// Stations that gave an edge point.
    pub found: usize,
}

impl SideStats {
    /// Share of the observable stations that gave a point (0 when none is observable).
    pub fn support(&self) -> f64 {
        if self.observable == 0 {
            0.0
        } else {
            self.found as f64 / self.observable as f64
        }
    }

    /// Share of the stations that were observable.
    pub fn coverage(&self) -> f64 {
        if self.stations == 0 {
            0.0
        } else {
            self.observable as f64 / self.stations as f64
        }
    }
}

/// Edge points of every side of `marker` seen at `pose` (distorted pixels are read from the
/// frame; the points returned are ideal pixels), and what each side's stations saw.
pub fn measure_sides(
    frame: &GrayImage,
    camera: &Camera,
    marker: &Marker,
    pose: &Pose,
    search: &EdgeSearch,
) -> (Vec<SidePoints>, Vec<SideStats>, Option<f64>) {
    let n = marker.outline.len();
    let view = SideView {
        frame,
        camera,
        marker,
        pose,
        search,
    };
    let mut sides = Vec::with_capacity(n);
    let mut support = Vec::with_capacity(n);
    let mut prof = Vec::new();
    let mut blurs = Vec::new();
    for s in 0..n {
        let (points, st) = view.side(s, &mut prof, &mut blurs);
        support.push(st);
        sides.push(SidePoints { side: s, points });
    }
    let blur = (blurs.len() >= 8).then(|| {
        blurs.sort_by(f64::total_cmp);
        blurs[blurs.len() / 2]
    });
    (sides, support, blur)
}

/// What the sides of a marker are measured on: the frame, its camera, the marker at `pose`,
/// the profiles' search.
struct SideView<'a> {
    frame: &'a GrayImage,
    camera: &'a Camera,
    marker: &'a Marker,
    pose: &'a Pose,
    search: &'a EdgeSearch,
}

impl SideView<'_> {
    /// Side `s`'s edge points (ideal pixels) and its statistics; `prof` is scratch, each
    /// profile's blur is added to `blurs`.
    fn side(
        &self,
        s: usize,
        prof: &mut Vec<f32>,
        blurs: &mut Vec<f64>,
    ) -> (Vec<Point2<f64>>, SideStats) {
        let SideView {
            frame,
            camera,
            marker,
            pose,
            search,
        } = *self;
        let r = search.reach_px;
        let straight = camera.dist.is_zero();
        let (a, d) = marker.side(s);
        let pix = |f: f64| camera.project(&pose.to_cam(&(a + d * f)));
        let (Some(p0), Some(p1)) = (pix(0.0), pix(1.0)) else {
            return (vec![], SideStats::default());
        };
        let len = (p1 - p0).norm();
        if !(len.is_finite() && len <= 2.0 * (frame.width() + frame.height()) as f64) {
            // a side longer than the frame's perimeter twice over is no side of this view
            return (vec![], SideStats::default());
        }
        // keep a profile's reach (and a pixel) away from the corners, where sides meet
        let clear = (r as f64 + search.corner_clear_px) / len.max(1e-9);
        let count = ((len * (1.0 - 2.0 * clear)) / search.step_px).floor() as usize;
        let mut points = Vec::with_capacity(count + 1);
        let mut st = SideStats::default();
        for k in 0..=count {
            let f = if count == 0 {
                0.5
            } else {
                clear + (1.0 - 2.0 * clear) * k as f64 / count as f64
            };
            if !(0.0..=1.0).contains(&f) {
                continue;
            }
            st.stations += 1;
            // without distortion the side is the straight segment p0 p1 (any point of it will
            // do for a station): no projection per station
            let (c, t) = if straight {
                (p0 + (p1 - p0) * f, (p1 - p0) / len)
            } else {
                let (Some(c), Some(c2)) = (pix(f), pix(f + 1e-3)) else {
                    continue;
                };
                (c, (c2 - c).normalize())
            };
            // outward normal of a clockwise outline on a y-down screen
            let out = Vector2::new(t.y, -t.x);
            if !sample(frame, &c, &out, r, prof) {
                continue;
            }
            // a saturated profile hides whatever edge there is (glare)
            let contrast = prof.iter().cloned().fold(f32::MIN, f32::max)
                - prof.iter().cloned().fold(f32::MAX, f32::min);
            if prof.iter().any(|&v| v >= SATURATED) && contrast < search.min_contrast {
                continue;
            }
            st.observable += 1;
            if let Some(off) = half_crossing(prof, search.min_contrast) {
                if let Some(b) = blur_of(prof, off) {
                    blurs.push(b);
                }
                let q = c + out * (off - r as f64);
                if let Some(ideal) = camera.undistort_pixel(&q) {
                    points.push(ideal);
                    st.found += 1;
                }
            }
        }
        (points, st)
    }
}

/// Gaussian blur of a step from its profile: the steepest slope of an erf step of contrast `c`
/// is `c / (sigma sqrt(2 pi))`. The slope is the central difference at the sample nearest the
/// crossing `at`, which underestimates it for sharp edges (a floor, not a measurement, below
/// about 0.7 px).
fn blur_of(p: &[f32], at: f64) -> Option<f64> {
    let n = p.len();
    let k = (at.round() as usize).clamp(1, n - 2);
    let slope = ((p[k - 1] - p[k + 1]) / 2.0) as f64;
    let c = ((p[0] + p[1]) / 2.0 - (p[n - 1] + p[n - 2]) / 2.0) as f64;
    (slope > 0.0 && c > 0.0).then(|| c / (slope * (2.0 * std::f64::consts::PI).sqrt()))
}

/// Where a profile running from inside (bright) to outside (dark) crosses halfway between its
/// end levels, as an index offset from the first sample; `None` when the contrast is below
/// `min_contrast` or the crossing is not unique near the steepest descent.
fn half_crossing(p: &[f32], min_contrast: f32) -> Option<f64> {
    let n = p.len();
    if n < 5 {
        return None;
    }
    let inside = (p[0] + p[1]) / 2.0;
    let outside = (p[n - 1] + p[n - 2]) / 2.0;
    if inside - outside < min_contrast {
        return None;
    }
    let mid = (inside + outside) / 2.0;
    // the steepest descent, then the crossing next to it
    let (k, _) = (1..n - 1)
        .map(|i| (i, p[i - 1] - p[i + 1]))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let mut crossings = (0..n - 1).filter(|&i| (p[i] >= mid) != (p[i + 1] >= mid));
    let first = crossings.next()?;
    if crossings.next().is_some() {
        // a second crossing is another edge inside the reach (a nearby marking): not clean
        return None;
    }
    if first + 1 < k.saturating_sub(1) || first > k + 1 {
        return None;
    }
    let (a, b) = (p[first], p[first + 1]);
    // linear between the two samples: off by up to 0.025 px with the sub-pixel phase for a
    // 1 px blur (tested), which averages out along a side; a cubic did not change the poses
    Some(first as f64 + ((a - mid) / (a - b)) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_crossing_of_a_blurred_step_is_the_edge() {
        // a step at x0 blurred by a Gaussian of 1 px, sampled at integers
        for x0 in [3.0, 3.25, 3.5, 3.8] {
            let p: Vec<f32> = (0..9)
                .map(|i| {
                    let z = (i as f64 - x0) / (2f64.sqrt());
                    (200.0 - 150.0 * 0.5 * (1.0 + erf(z))) as f32
                })
                .collect();
            let got = half_crossing(&p, 20.0).unwrap();
            assert!((got - x0).abs() < 0.03, "{got} vs {x0}");
        }
    }

    fn erf(x: f64) -> f64 {
        // Abramowitz and Stegun 7.1.26, |error| < 1.5e-7
        let t = 1.0 / (1.0 + 0.3275911 * x.abs());
        let y = 1.0
            - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
                + 0.254829592)
                * t
                * (-x * x).exp();
        y.copysign(x)
    }

    #[test]
    fn low_contrast_and_double_edges_give_nothing() {
        assert!(half_crossing(&[100.0, 100.0, 95.0, 92.0, 92.0], 20.0).is_none());
        let double = [200.0, 200.0, 50.0, 50.0, 200.0, 200.0, 50.0, 50.0, 50.0];
        assert!(half_crossing(&double, 20.0).is_none());
    }
}
