//! Document 001's landing-target recognition and attitude, stage by stage:
//! 1. gray frame; a 5x5 median filter applied twice;
//! 2. binary image: pixels within 30% of the maximum intensity (level `0.7 max`);
//! 3. 8-connected component labelling;
//! 4. regions outside the area range expected of the T at the likely altitudes and attitudes
//!    rejected (derived from the camera, the marker and the ranges; the paper quotes 1500-15000 px
//!    for its T and camera);
//! 5. Hu's invariants, the first four, against the marker's exact ones: the target is the region
//!    of smallest mean relative error, if a view of the marker in the expected ranges could
//!    have it there (the paper takes the smallest whatever it is; identification needs the
//!    test, see [`PaperParams::match_margin`]);
//! 6. Canny and the Hough transform on the target; the two strongest lines along each of the
//!    marker's axes are set A (crossbar, marker x) and set B (stem, marker y), each refined by a
//!    least-squares fit to its own edge pixels (the paper does not give its Hough resolution; at
//!    1 deg and 1 px the quantisation alone makes the vanishing points meaningless);
//! 7. each set's vanishing point gives that axis' direction in the camera (equations 8-9), z is
//!    their cross product, and equation 10 gives the angles.
//!
//! The paper does not say how sets A and B are told apart, nor which way each axis points: here
//! the region's principal axes do it (the stem lies along the principal axis of largest
//! third-order moment, pointing the way that moment is positive), with moments taken in
//! aspect-corrected coordinates since this camera's pixels are not square. Lens distortion is
//! ignored, as in the paper.

use super::{components_within, hu_of, marker_hu, match_error, Expected, StageTimes};
use crate::DetectError;
use alight_geometry::target::{vanishing_attitude, VanishingAttitude};
use alight_geometry::{Camera, Line2};
use alight_image::canny::{Canny, CannyParams};
use alight_image::components::Components;
use alight_image::hough::{HoughAccumulator, HoughParams, PeakParams, Suppression};
use alight_image::median::MedianFilter;
use alight_image::moments::Moments;
use alight_image::threshold::threshold_fraction_of_max;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2, Vector3};
use std::time::Instant;

/// Tuning of the paper's pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperParams {
    /// The marker and the views to expect (the paper: the T at 2-5 m, up to 10 deg).
    pub expected: Expected,
    /// Pixels within this share of the maximum intensity are foreground (the paper: 30%).
    pub from_max: f64,
    /// Canny thresholds.
    pub canny: CannyParams,
    /// How much farther than perspective alone ([`Expected::match_error_bound`] at its
    /// centroid) a region's identification error may be from the marker's and still be it: the
    /// median filter rounds the corners and the threshold moves the edges.
    pub match_margin: f64,
}

impl Default for PaperParams {
    fn default() -> Self {
        PaperParams {
            expected: Expected::default(),
            from_max: 0.3,
            canny: CannyParams {
                low: 100.0,
                high: 250.0,
                norm: alight_image::canny::Norm::L1,
            },
            match_margin: 0.25,
        }
    }
}

/// What the paper's pipeline found.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperTarget {
    /// Region centroid, pixels.
    pub centroid_px: Point2<f64>,
    /// Region area, pixels.
    pub area_px: f64,
    /// Hu's invariants of the region.
    pub hu: [f64; 7],
    /// Mean relative error of the first four from the marker's.
    pub match_error: f64,
    /// The most perspective alone gives a true marker there ([`Expected::match_error_bound`]).
    pub match_bound: f64,
    /// Set A (along the marker's x axis) and set B (along y), two lines each, when found.
    pub lines: Option<([Line2; 2], [Line2; 2])>,
    /// Vanishing points of sets A and B, homogeneous pixels.
    pub vanishing_points: Option<(Vector3<f64>, Vector3<f64>)>,
    /// The attitude from them.
    pub attitude: Option<VanishingAttitude>,
}

/// The region of least identification error when identification refused it.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    /// Region centroid, pixels.
    pub centroid_px: Point2<f64>,
    /// Its identification error ([`PaperTarget::match_error`]).
    pub match_error: f64,
    /// The most perspective alone gives a true marker there; `None` where no expected view
    /// shows the whole marker.
    pub match_bound: Option<f64>,
}

/// The outcome of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PaperFrame {
    /// The target, when a region passed the area filter and identification.
    pub target: Option<PaperTarget>,
    /// Regions that survived the area filter.
    pub candidates: usize,
    /// The best of them when identification refused it.
    pub refused: Option<Refused>,
    /// Time per stage.
    pub times: StageTimes,
}

/// The paper's detector, owning its scratch buffers for one camera.
pub struct PaperTargetDetector {
    p: PaperParams,
    camera: Camera,
    median: MedianFilter,
    once: GrayImage,
    filtered: GrayImage,
    binary: GrayImage,
    edges: GrayImage,
    comps: Components,
    canny: Canny,
    hough: HoughAccumulator,
    area_px: (f64, f64),
    reference_hu: [f64; 7],
}

impl PaperTargetDetector {
    /// A detector for frames of `camera`.
    ///
    /// # Errors
    /// [`DetectError::Target`] when no view in the ranges shows the whole marker.
    pub fn new(camera: &Camera, p: PaperParams) -> Result<Self, DetectError> {
        let area_px = p.expected.area_range_px(camera)?;
        let (w, h) = (camera.width, camera.height);
        let g = || GrayImage::new(w, h);
        Ok(PaperTargetDetector {
            reference_hu: marker_hu(&p.expected.marker),
            p,
            camera: *camera,
            median: MedianFilter::new(5, w).map_err(|source| DetectError::Kernel {
                stage: "median",
                source,
            })?,
            once: g(),
            filtered: g(),
            binary: g(),
            edges: g(),
            comps: Components::new(),
            canny: Canny::new(w, h),
            hough: HoughAccumulator::new(HoughParams::default(), w, h)
                .expect("default Hough parameters are valid"),
            area_px,
        })
    }

    /// The area range of stage 4, pixels.
    pub fn area_range_px(&self) -> (f64, f64) {
        self.area_px
    }

    /// The marker's own Hu invariants, stage 5's reference.
    pub fn reference_hu(&self) -> [f64; 7] {
        self.reference_hu
    }

    /// Runs stages 1-7 on `frame`.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size; [`DetectError::Kernel`].
    pub fn detect(&mut self, frame: &GrayImage) -> Result<PaperFrame, DetectError> {
        let cam = &self.camera;
        DetectError::check_size(frame, cam.width, cam.height)?;
        let k = |stage: &'static str| move |source| DetectError::Kernel { stage, source };
        let mut times = StageTimes::default();
        let t0 = Instant::now();
        self.median
            .apply(frame, &mut self.once)
            .map_err(k("median"))?;
        self.median
            .apply(&self.once, &mut self.filtered)
            .map_err(k("median"))?;
        threshold_fraction_of_max(&self.filtered, &mut self.binary, 1.0 - self.p.from_max, 255)
            .map_err(k("threshold"))?;
        times.filter_threshold = t0.elapsed();

        let t1 = Instant::now();
        let kept = components_within(&mut self.comps, &self.binary, self.area_px);
        times.labelling = t1.elapsed();

        let t2 = Instant::now();
        let best = kept
            .iter()
            .map(|s| {
                let m = self.comps.moments(s.label);
                let hu = hu_of(&m, cam);
                (*s, m, hu, match_error(&hu, &self.reference_hu))
            })
            .min_by(|a, b| a.3.total_cmp(&b.3));
        times.moments = t2.elapsed();

        let t3 = Instant::now();
        // identification: the region's invariants within what a true marker's can be there
        let mut refused = None;
        let target = match best {
            None => None,
            Some((s, m, hu, err)) => {
                let (cu, cv) = m.centroid().unwrap_or(s.centroid);
                let centroid_px = Point2::new(cu, cv);
                let bound = self.p.expected.match_error_bound(cam, &centroid_px);
                match bound.filter(|b| err <= b + self.p.match_margin) {
                    None => {
                        refused = Some(Refused {
                            centroid_px,
                            match_error: err,
                            match_bound: bound,
                        });
                        None
                    }
                    Some(b) => {
                        let mut t = PaperTarget {
                            centroid_px,
                            area_px: s.area_px as f64,
                            hu,
                            match_error: err,
                            match_bound: b,
                            lines: None,
                            vanishing_points: None,
                            attitude: None,
                        };
                        self.attitude(&m, (s.left, s.top, s.width, s.height), &mut t)?;
                        Some(t)
                    }
                }
            }
        };
        times.attitude = t3.elapsed();
        Ok(PaperFrame {
            target,
            candidates: kept.len(),
            refused,
            times,
        })
    }

    /// Stages 6-7 for the chosen region.
    fn attitude(
        &mut self,
        m: &Moments,
        bbox: (u32, u32, u32, u32),
        t: &mut PaperTarget,
    ) -> Result<(), DetectError> {
        let cam = &self.camera;
        let Some((x_pix, y_pix)) = axes(m, cam) else {
            return Ok(());
        };
        self.canny
            .detect(&self.filtered, &mut self.edges, &self.p.canny)
            .map_err(|source| DetectError::Kernel {
                stage: "canny",
                source,
            })?;
        let (l, tp, w, h) = bbox;
        let pad = 3;
        let (u0, v0) = (l.saturating_sub(pad), tp.saturating_sub(pad));
        let u1 = (l + w + pad).min(cam.width);
        let v1 = (tp + h + pad).min(cam.height);
        let mut pts = Vec::new();
        for v in v0..v1 {
            for u in u0..u1 {
                if self.edges.get_pixel(u, v)[0] != 0 {
                    pts.push((u as f32, v as f32, 1.0f32));
                }
            }
        }
        self.hough.clear();
        self.hough.accumulate_points(&pts);
        let peaks = self.hough.peaks(&PeakParams {
            min_votes: 5.0,
            max_lines: 12,
            suppression: Suppression::Window {
                theta_bins: 3,
                rho_bins: 3,
            },
        });
        // a line's direction is its normal turned by 90 degrees
        let along = |theta: f64, d: &Vector2<f64>| {
            let dir = Vector2::new(-theta.sin(), theta.cos());
            dir.dot(&d.normalize()).abs() > 20f64.to_radians().cos()
        };
        // each peak refined by total least squares on the edge pixels within 1.5 px of it: the
        // Hough bins alone (1 deg, 1 px) leave the two lines of a set up to a degree apart
        // by quantisation, which puts their vanishing point hundreds of pixels off
        let refine = |l: Line2| {
            let near: Vec<Point2<f64>> = pts
                .iter()
                .map(|p| Point2::new(p.0 as f64, p.1 as f64))
                .filter(|q| l.signed_distance(q).abs() <= 1.5)
                .collect();
            alight_geometry::fit::fit_line_tls(&near).map_or(l, |f| f.line)
        };
        // the strongest line along `d`, then the strongest other one at least 4 px from it at
        // the region's centroid (two peaks can refine onto the same edge)
        let c = t.centroid_px;
        let pick = |d: &Vector2<f64>| -> Option<[Line2; 2]> {
            let mut set = peaks
                .iter()
                .filter(|p| along(p.theta_rad, d))
                .map(|p| refine(Line2::new(p.rho_px, p.theta_rad)));
            let first = set.next()?;
            // the distance of `l` from `first` where `l` passes the centroid
            let gap = |l: &Line2| {
                let q = c - l.normal() * l.signed_distance(&c);
                first.signed_distance(&q).abs()
            };
            let second = set.find(|l| gap(l) >= 4.0)?;
            Some([first, second])
        };
        let (Some(a), Some(b)) = (pick(&x_pix), pick(&y_pix)) else {
            return Ok(());
        };
        let vp_a = a[0].homogeneous().cross(&a[1].homogeneous());
        let vp_b = b[0].homogeneous().cross(&b[1].homogeneous());
        t.lines = Some((a, b));
        t.vanishing_points = Some((vp_a, vp_b));
        t.attitude = vanishing_attitude(cam, &vp_a, &vp_b, &t.centroid_px, &x_pix, &y_pix);
        Ok(())
    }
}

/// Least scale-free skew along the stem's axis for [`axes`] to tell its way.
const MIN_SKEW: f64 = 1e-6;

/// The marker's x and y axes as image directions (pixels) from a region's moments: y along the
/// principal axis of largest third-order moment, toward its positive side; x a quarter turn
/// from y (clockwise on a y-down screen). `None` for a region without a clear skew.
pub fn axes(m: &Moments, cam: &Camera) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let n = m.scaled(1.0 / cam.fx, 1.0 / cam.fy);
    let theta = 0.5 * (2.0 * n.mu11).atan2(n.mu20 - n.mu02);
    let skew = |e: Vector2<f64>| {
        let (x, y) = (e.x, e.y);
        x * x * x * n.mu30
            + 3.0 * x * x * y * n.mu21
            + 3.0 * x * y * y * n.mu12
            + y * y * y * n.mu03
    };
    let e1 = Vector2::new(theta.cos(), theta.sin());
    let e2 = Vector2::new(-theta.sin(), theta.cos());
    let (s1, s2) = (skew(e1), skew(e2));
    let (axis, s) = if s1.abs() > s2.abs() {
        (e1, s1)
    } else {
        (e2, s2)
    };
    // the skew made scale-free (a third moment over the spread's 3/2 power, times the root of
    // the area): rounding leaves a symmetric region one many orders of magnitude below a T's
    let spread = n.mu20 + n.mu02;
    let clear = s.abs() * n.m00.sqrt() / spread.powf(1.5);
    if !clear.is_finite() || clear <= MIN_SKEW {
        return None;
    }
    let y = axis * s.signum();
    let x = Vector2::new(y.y, -y.x);
    // back to pixel directions
    let to_px = |d: Vector2<f64>| Vector2::new(d.x * cam.fx, d.y * cam.fy).normalize();
    Some((to_px(x), to_px(y)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_geometry::target::Marker;
    use nalgebra::{Point2, Vector2};

    /// Whether `p` is inside the polygon `v` (even-odd rule).
    fn inside(v: &[Point2<f64>], p: &Point2<f64>) -> bool {
        let mut c = false;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                c = !c;
            }
        }
        c
    }

    #[test]
    fn the_axes_of_a_t_come_from_its_moments_on_a_camera_with_oblong_pixels() {
        // the marker turned by `deg` in the normalised image plane, 0.3 of the focal length a
        // metre, drawn on pixels 1.25 times as tall as wide: the aspect must be undone
        let cam = Camera {
            fx: 400.0,
            fy: 500.0,
            cx: 160.0,
            cy: 160.0,
            ..Camera::from_hfov(320, 320, 40.0).unwrap()
        };
        let marker = Marker::default_t();
        for deg in [0.0f64, 30.0, 100.0, 200.0, 290.0] {
            let (s, c) = deg.to_radians().sin_cos();
            let turn = |d: Vector2<f64>| Vector2::new(c * d.x - s * d.y, s * d.x + c * d.y);
            let to_px = |d: Vector2<f64>| Vector2::new(cam.fx * d.x, cam.fy * d.y);
            let outline: Vec<Point2<f64>> = marker
                .outline
                .iter()
                .map(|p| {
                    let n = turn(p.coords * 0.3);
                    Point2::new(cam.cx + cam.fx * n.x, cam.cy + cam.fy * n.y)
                })
                .collect();
            let img = GrayImage::from_fn(cam.width, cam.height, |u, v| {
                image::Luma([if inside(&outline, &Point2::new(u as f64, v as f64)) {
                    255
                } else {
                    0
                }])
            });
            let m = Moments::of_image(&img, alight_image::moments::Weights::Binary);
            let (x, y) = axes(&m, &cam).unwrap();
            let truth_x = to_px(turn(Vector2::x())).normalize();
            let truth_y = to_px(turn(Vector2::y())).normalize();
            for (got, want, name) in [(x, truth_x, "x"), (y, truth_y, "y")] {
                let err = got.angle(&want).to_degrees();
                assert!(err < 1.0, "{deg} deg: {name} axis {err:.2} deg off");
            }
        }
    }

    /// A white polygon (pixels) on black in `cam`'s frame.
    fn drawn(cam: &Camera, outline: &[Point2<f64>]) -> GrayImage {
        GrayImage::from_fn(cam.width, cam.height, |u, v| {
            image::Luma([if inside(outline, &Point2::new(u as f64, v as f64)) {
                255
            } else {
                30
            }])
        })
    }

    #[test]
    fn a_region_no_view_of_the_marker_could_give_is_not_identified() {
        let cam = Camera::target_reference();
        let mut det = PaperTargetDetector::new(&cam, PaperParams::default()).unwrap();
        let (lo, hi) = det.area_range_px();
        let centre = Point2::new(cam.cx, cam.cy);
        // the T seen straight down from 3.5 m at the frame's centre: identified
        let marker = Marker::default_t();
        let s = cam.fx / 3.5;
        let t: Vec<Point2<f64>> = marker
            .outline
            .iter()
            .map(|p| centre + Vector2::new(p.x * s, p.y * cam.fy / 3.5))
            .collect();
        let found = det.detect(&drawn(&cam, &t)).unwrap();
        // seen square on, only the pixels move its invariants: the filter rounds its corners
        let e = found.target.unwrap().match_error;
        assert!(e < 0.1, "{e}");
        // a disc of the same area: its second- to fourth-order invariants are those of no T
        let r = ((lo * hi).sqrt() / std::f64::consts::PI).sqrt();
        let disc: Vec<Point2<f64>> = (0..90)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 90.0;
                centre + Vector2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let seen = det.detect(&drawn(&cam, &disc)).unwrap();
        assert_eq!(seen.candidates, 1);
        assert!(seen.target.is_none());
        let r = seen.refused.unwrap();
        assert!(r.match_error > r.match_bound.unwrap() + PaperParams::default().match_margin);
    }

    #[test]
    fn a_region_without_skew_has_no_axes() {
        // a centred rectangle's third-order moments vanish
        let cam = Camera::from_hfov(101, 101, 40.0).unwrap();
        let img = GrayImage::from_fn(101, 101, |u, v| {
            image::Luma([if (30..=70).contains(&u) && (40..=60).contains(&v) {
                255
            } else {
                0
            }])
        });
        let m = Moments::of_image(&img, alight_image::moments::Weights::Binary);
        assert!(axes(&m, &cam).is_none());
    }
}
