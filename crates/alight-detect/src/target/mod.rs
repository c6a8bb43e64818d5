//! The landing target: recognising a planar marker (the T by default) seen from above, and its
//! 6-DOF pose.
//!
//! Two methods:
//! - [`paper::PaperTargetDetector`]: document 001 stage by stage (median filter twice, threshold
//!   near the maximum, labelling, area filter, Hu moments, Canny and Hough on the target, the two
//!   sets of parallel edges and their vanishing points).
//! - [`TargetDetector`], the default:
//!   1. *filtering and thresholding*: the frame halved (2x2 means), then a local-mean threshold, so
//!      that a marker brighter than what surrounds it stands out under glare and uneven light;
//!   2. *labelling*: 8-connected components, kept within an area range derived from the camera,
//!      the marker, the altitude range and the tilt (with a margin either way);
//!   3. *moments*: Hu's invariants of each survivor against the marker's exact ones (reported,
//!      and used to try the likeliest first);
//!   4. *attitude*: each survivor's outer border becomes a polygon with the marker's vertex count;
//!      the cyclic correspondence with the best homography gives a first pose; sub-pixel edge
//!      points along every projected side (two rounds) refine it by robust Gauss-Newton. The region
//!      is the marker only when every side is seen, the edges fit, and the correspondence is
//!      clearly better than any other; the pose is withheld when its mirror-image planar solution
//!      fits about as well, since the data cannot tell them apart.

pub mod bands;
pub mod edges;
pub mod outline;
pub mod paper;

use crate::DetectError;
use alight_geometry::frames::{Euler, Mount};
use alight_geometry::pose::{LmParams, Pose, PoseFit};
use alight_geometry::target::{
    area_range_px, mirrored_pose, pose_from_homography, refine_marker_pose, side_residuals,
    vehicle_attitude, Marker, SidePoints,
};
use alight_geometry::Camera;
use alight_image::components::{ComponentStats, Components, Connectivity};
use alight_image::moments::Moments;
use alight_image::threshold::AdaptiveMean;
use alight_image::GrayImage;
use edges::{measure_sides, EdgeSearch, SideStats};
use nalgebra::{Point2, Vector3};
use outline::Corners;
use std::time::{Duration, Instant};

/// The edge refinement's Levenberg-Marquardt settings: a step of 1e-5 rad (0.0006 deg) is well
/// below what the edges resolve.
const EDGE_LM: LmParams = LmParams {
    iterations: 20,
    huber_px: 0.5,
    step_tol: 10.0,
};
/// The marker and the views of it to expect, which both methods derive their area range from.
#[derive(Clone, Debug, PartialEq)]
pub struct Expected {
    /// The marker (default: the T of CONVENTIONS.md).
    pub marker: Marker,
    /// Likely camera heights above the marker, metres (min, max).
    pub altitude_m: (f64, f64),
    /// Likely largest roll and pitch, degrees.
    pub max_tilt_deg: f64,
}

impl Default for Expected {
    /// The T at 2-5 m and up to 10 deg of tilt, as document 001.
    fn default() -> Self {
        Expected {
            marker: Marker::default_t(),
            altitude_m: (2.0, 5.0),
            max_tilt_deg: 10.0,
        }
    }
}

impl Expected {
    /// The range of the marker's image area in `camera` over these views, pixels.
    ///
    /// # Errors
    /// [`DetectError::Target`] when no such view shows the whole marker.
    pub fn area_range_px(&self, camera: &Camera) -> Result<(f64, f64), DetectError> {
        area_range_px(
            camera,
            &self.marker,
            self.altitude_m,
            self.max_tilt_deg.to_radians(),
        )
        .ok_or(DetectError::Target {
            reason: "no view in the altitude and tilt ranges shows the whole marker",
        })
    }

    /// The largest identification error ([`match_error`]) of the marker's exact outline seen
    /// with its origin under pixel `at` of `camera`, over these heights, tilts up to the largest
    /// in roll and pitch and yaws an eighth of a turn apart: how far perspective alone takes a
    /// true marker's invariants from its own there. `None` when no such view shows the whole
    /// marker.
    pub fn match_error_bound(&self, camera: &Camera, at: &Point2<f64>) -> Option<f64> {
        let reference = marker_hu(&self.marker);
        let yaws_rad: [f64; 8] = std::array::from_fn(|k| k as f64 * std::f64::consts::FRAC_PI_4);
        let views = alight_geometry::target::Views {
            altitude_m: self.altitude_m,
            max_tilt_rad: self.max_tilt_deg.to_radians(),
            yaws_rad: &yaws_rad,
            positions: std::slice::from_ref(at),
        };
        let mut worst: Option<f64> = None;
        let mut scaled = Vec::with_capacity(self.marker.outline.len());
        alight_geometry::target::for_each_view(camera, &self.marker, &views, |_, pts| {
            // a region's invariants are taken on `x / fx`, `y / fy` ([`hu_of`])
            scaled.clear();
            scaled.extend(
                pts.iter()
                    .map(|p| Point2::new(p.x / camera.fx, p.y / camera.fy)),
            );
            let m = Moments::from_raw(alight_geometry::polygon::raw_moments(&scaled));
            let e = match_error(&m.hu(), &reference);
            worst = Some(worst.map_or(e, |w| w.max(e)));
        });
        worst
    }
}

/// Tuning of the default detector.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetParams {
    /// The marker and the views to expect.
    pub expected: Expected,
    /// Regions down to `area_margin` times the smallest expected area and up to its inverse
    /// times the largest are kept.
    pub area_margin: f64,
    /// Local-mean window of the threshold, as a share of the halved frame's width.
    pub window_share: f64,
    /// How much brighter than the local mean a marker pixel is, gray levels: a ladder tried in
    /// order until a marker is found (higher levels split a marker from glare beside it).
    pub threshold_offsets: Vec<f64>,
    /// Smallest contrast of an edge profile, gray levels.
    pub min_edge_contrast: f32,
    /// Largest RMS edge residual of an accepted marker, pixels.
    pub max_rms_px: f64,
    /// Smallest share of a side's stations with an edge point, on every side.
    pub min_side_support: f64,
    /// Smallest share over the visible sides' stations.
    pub min_support: f64,
    /// Sides that may be hidden (saturated or outside the frame) in a partial view.
    pub max_hidden_sides: usize,
    /// A mirror solution closer than this many squared sigmas in summed residual withholds the
    /// pose.
    pub ambiguity_chi2: f64,
    /// ... unless the two rotations are within this angle anyway, degrees.
    pub ambiguity_min_deg: f64,
}

impl Default for TargetParams {
    fn default() -> Self {
        TargetParams {
            expected: Expected::default(),
            area_margin: 0.4,
            window_share: 0.25,
            threshold_offsets: vec![20.0, 45.0, 80.0],
            min_edge_contrast: 20.0,
            max_rms_px: 0.6,
            min_side_support: 0.85,
            min_support: 0.7,
            max_hidden_sides: 2,
            ambiguity_chi2: 25.0,
            ambiguity_min_deg: 1.0,
        }
    }
}

/// Time spent in each stage of the last frame, in the paper's breakdown.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Filtering and thresholding.
    pub filter_threshold: Duration,
    /// Connected-component labelling and the area filter.
    pub labelling: Duration,
    /// Invariant moments.
    pub moments: Duration,
    /// Edges, lines and attitude (pose).
    pub attitude: Duration,
}

/// Why a recognised marker's pose is not reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PoseWithheld {
    /// The mirror-image planar solution fits within `ambiguity_chi2`; its rotation differs by
    /// `apart_deg`.
    Ambiguous {
        /// Angle between the two solutions' rotations, degrees.
        apart_deg: f64,
        /// Summed-residual difference, squared sigmas.
        chi2: f64,
    },
}

/// A recognised marker.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// The refined pose and covariance (also when withheld, for diagnostics).
    pub fit: PoseFit,
    /// Set when the pose must not be used.
    pub withheld: Option<PoseWithheld>,
    /// The mirror-image planar solution: its angle from the pose (degrees) and how much worse
    /// it fits (summed squared residual difference over the residual variance).
    pub mirror: Option<(f64, f64)>,
    /// The marker's vertices at the fitted pose, pixels (distorted, as in the frame).
    pub corners_px: Vec<Point2<f64>>,
    /// The marker origin's pixel.
    pub origin_px: Point2<f64>,
    /// The marker's area centroid's pixel.
    pub centroid_px: Point2<f64>,
    /// Image area of the fitted outline, pixels.
    pub area_px: f64,
    /// Hu's seven invariants of the region (pixel aspect corrected).
    pub hu: [f64; 7],
    /// Document 001's match error: the mean relative difference of the first four invariants from
    /// the marker's.
    pub match_error: f64,
    /// Share of the visible sides' edge stations that gave a point.
    pub support: f64,
    /// Per side: share of its observable stations with an edge point (`NaN` for a hidden side).
    pub side_support: Vec<f64>,
    /// Part of the outline was hidden (glare, occlusion, the frame's edge); the pose rests on
    /// the sides seen.
    pub partial: bool,
    /// RMS of the marker vertices mapped by the first homography from the region's polygon,
    /// pixels.
    pub outline_rms_px: f64,
    /// Edge points used in the fit (ideal pixels), for overlays.
    pub edge_points: Vec<Point2<f64>>,
    /// 0-1.
    pub confidence: f64,
}

impl Target {
    /// The pose when it is reported.
    pub fn pose(&self) -> Option<&Pose> {
        self.withheld.is_none().then_some(&self.fit.pose)
    }

    /// Vehicle attitude relative to the marker frame through `mount`, when the pose is reported.
    pub fn attitude(&self, mount: &Mount) -> Option<Euler> {
        self.pose().map(|p| vehicle_attitude(p, mount))
    }
}

/// The outcome of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TargetFrame {
    /// The marker, when recognised.
    pub target: Option<Target>,
    /// Regions that survived the area filter.
    pub candidates: usize,
    /// Regions tried and refused: their centroid (pixels) and why.
    pub rejected: Vec<(Point2<f64>, &'static str)>,
    /// Time per stage.
    pub times: StageTimes,
}

/// Hu's invariants of `m` after correcting non-square pixels (`x / fx`, `y / fy`).
pub fn hu_of(m: &Moments, camera: &Camera) -> [f64; 7] {
    m.scaled(1.0 / camera.fx, 1.0 / camera.fy).hu()
}

/// The marker's exact invariants (from its polygon).
pub fn marker_hu(marker: &Marker) -> [f64; 7] {
    Moments::from_raw(alight_geometry::polygon::raw_moments(&marker.outline)).hu()
}

/// Document 001's identification error: the mean over the first four invariants of
/// `|phi - phi_ref| / |phi_ref|` (a reference of zero, as for a centrally symmetric marker's
/// odd-order invariants, counts as a small floor).
pub fn match_error(hu: &[f64; 7], reference: &[f64; 7]) -> f64 {
    (0..4)
        .map(|i| (hu[i] - reference[i]).abs() / reference[i].abs().max(1e-6))
        .sum::<f64>()
        / 4.0
}

/// The default detector, owning its scratch buffers for one camera.
pub struct TargetDetector {
    p: TargetParams,
    camera: Camera,
    half: GrayImage,
    binary: GrayImage,
    adaptive: AdaptiveMean,
    comps: Components,
    labels: Vec<u32>,
    area_px: (f64, f64),
    reference_hu: [f64; 7],
}

impl TargetDetector {
    /// A detector for frames of `camera`.
    ///
    /// # Errors
    /// [`DetectError::Target`] when no view within the altitude and tilt ranges shows the whole
    /// marker (the area range is then undefined).
    pub fn new(camera: &Camera, p: TargetParams) -> Result<Self, DetectError> {
        let (lo, hi) = p.expected.area_range_px(camera)?;
        let (hw, hh) = (camera.width / 2, camera.height / 2);
        Ok(TargetDetector {
            reference_hu: marker_hu(&p.expected.marker),
            area_px: (lo * p.area_margin, hi / p.area_margin),
            p,
            camera: *camera,
            half: GrayImage::new(hw, hh),
            binary: GrayImage::new(hw, hh),
            adaptive: AdaptiveMean::new(hw, hh),
            comps: Components::new(),
            labels: vec![0; (hw * hh) as usize],
        })
    }

    /// The kept range of region areas, full-frame pixels.
    pub fn area_range_px(&self) -> (f64, f64) {
        self.area_px
    }

    /// The parameters.
    pub fn params(&self) -> &TargetParams {
        &self.p
    }

    /// Recognises the marker in `frame` and fits its pose.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size than the camera's;
    /// [`DetectError::Kernel`] when a kernel refuses it.
    pub fn detect(&mut self, frame: &GrayImage) -> Result<TargetFrame, DetectError> {
        let cam = &self.camera;
        DetectError::check_size(frame, cam.width, cam.height)?;
        let mut times = StageTimes::default();
        let t0 = Instant::now();
        halve(frame, &mut self.half);
        times.filter_threshold += t0.elapsed();
        let mut out = TargetFrame::default();
        for level in 0..self.p.threshold_offsets.len() {
            let offset = self.p.threshold_offsets[level];
            let found = self.detect_at(frame, offset, &mut times, &mut out)?;
            if level == 0 {
                out.candidates = found;
            }
            if out.target.is_some() {
                break;
            }
        }
        out.times = times;
        Ok(out)
    }

    /// One threshold level: labelling, moments and verification; returns the number of
    /// regions that passed the area filter.
    fn detect_at(
        &mut self,
        frame: &GrayImage,
        offset: f64,
        times: &mut StageTimes,
        out: &mut TargetFrame,
    ) -> Result<usize, DetectError> {
        let k = |stage: &'static str| move |source| DetectError::Kernel { stage, source };
        let cam = &self.camera;
        let t0 = Instant::now();
        let hw = self.half.width();
        let block = ((hw as f64 * self.p.window_share) as u32 | 1).max(3);
        self.adaptive
            .apply(&self.half, &mut self.binary, block, -offset, 255)
            .map_err(k("threshold"))?;
        times.filter_threshold += t0.elapsed();

        let t1 = Instant::now();
        let (lo, hi) = (self.area_px.0 / 4.0, self.area_px.1 / 4.0);
        let (w, h) = (self.half.width(), self.half.height());
        let kept = components_within(&mut self.comps, &self.binary, (lo, hi));
        self.comps
            .write_labels(&mut self.labels, w, h)
            .map_err(k("labelling"))?;
        times.labelling += t1.elapsed();

        let t2 = Instant::now();
        let mut ranked: Vec<(ComponentStats, [f64; 7], f64)> = kept
            .iter()
            .map(|s| {
                let hu = hu_of(&self.comps.moments(s.label), cam);
                (*s, hu, match_error(&hu, &self.reference_hu))
            })
            .collect();
        ranked.sort_by(|a, b| a.2.total_cmp(&b.2));
        times.moments += t2.elapsed();

        let t3 = Instant::now();
        for (s, hu, err) in &ranked {
            let at = Point2::new(2.0 * s.centroid.0 + 0.5, 2.0 * s.centroid.1 + 0.5);
            match self.verify(frame, s, *hu, *err) {
                Ok(t) => {
                    if out
                        .target
                        .as_ref()
                        .is_none_or(|b| t.confidence > b.confidence)
                    {
                        out.target = Some(t);
                    }
                }
                Err(why) => out.rejected.push((at, why)),
            }
        }
        times.attitude += t3.elapsed();
        Ok(kept.len())
    }

    /// Polygon, correspondence, pose and edge check of one region; the reason when it is not
    /// the marker.
    fn verify(
        &self,
        frame: &GrayImage,
        s: &ComponentStats,
        hu: [f64; 7],
        match_error: f64,
    ) -> Result<Target, &'static str> {
        let cam = &self.camera;
        let marker = &self.p.expected.marker;
        let n = marker.outline.len();
        let (homography, outline_rms, from_part) = self.outline_homography(s)?;
        let pose = pose_from_homography(cam, &homography).ok_or("homography has no pose")?;
        // the outline at this pose must cover about the region (a quarter-size count), or for
        // a partial view a part of it (the rest is glare or occluder merged with it)
        let region = 4.0 * s.area_px as f64;
        let least = if from_part { 0.1 } else { 0.5 };
        match alight_geometry::target::projected_area_px(cam, marker, &pose) {
            Some(a) if a > least * region && a < 2.0 * region => {}
            _ => return Err("pose does not match the region"),
        }
        let lm = EDGE_LM;
        let (fit, sides, stats) = self.refine_on_edges(frame, pose, &lm)?;
        if fit.rms_px > self.p.max_rms_px {
            return Err("edges do not fit the marker");
        }
        let (seen, mean_support) = self.sides_seen(&stats)?;
        let partial = from_part || seen < n;
        self.check_plausible(&fit)?;
        let (fit, withheld, mirror) = self.resolve_mirror(&fit, &sides, &lm);
        let corners_px: Vec<Point2<f64>> = (0..n)
            .map(|i| cam.project(&fit.pose.to_cam(&marker.vertex(i))))
            .collect::<Option<_>>()
            .ok_or("behind the camera")?;
        let origin_px = cam
            .project(&fit.pose.translation)
            .ok_or("behind the camera")?;
        let ctr =
            alight_geometry::polygon::centroid(&marker.outline).ok_or("marker has no area")?;
        let centroid_px = cam
            .project(&fit.pose.to_cam(&Vector3::new(ctr.x, ctr.y, 0.0)))
            .ok_or("behind the camera")?;
        let area_px = alight_geometry::polygon::signed_area(&corners_px).abs();
        let visible = seen as f64 / n as f64;
        let confidence =
            (mean_support * visible * (-(fit.rms_px / (2.0 * self.p.max_rms_px)).powi(2)).exp())
                .clamp(0.0, 1.0);
        Ok(Target {
            edge_points: sides
                .iter()
                .flat_map(|s| s.points.iter().copied())
                .collect(),
            fit,
            withheld,
            mirror,
            corners_px,
            origin_px,
            centroid_px,
            area_px,
            hu,
            match_error,
            support: mean_support,
            outline_rms_px: outline_rms,
            side_support: stats
                .iter()
                .map(|st| {
                    if st.coverage() >= 0.5 {
                        st.support()
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
            partial,
            confidence,
        })
    }

    /// The region's outline as the marker's: its border simplified to a polygon (the whole
    /// outline, or where glare, an occluder or the frame's edge hides part of it, a chain of its
    /// corners), matched to the marker's corners. The homography from the marker's plane to
    /// ideal pixels, its RMS residual (pixels), and whether it rests on a part only.
    fn outline_homography(
        &self,
        s: &ComponentStats,
    ) -> Result<(nalgebra::Matrix3<f64>, f64, bool), &'static str> {
        let cam = &self.camera;
        let marker = &self.p.expected.marker;
        let n = marker.outline.len();
        let stride = self.half.width() as usize;
        let border = outline::outer_border(
            &self.labels,
            stride,
            s.label,
            (s.left, s.top, s.width, s.height),
        );
        // a border much longer than the marker's perimeter for its area is ragged (ground
        // texture, noise): refuse it before simplifying, which costs the square of its length
        let q = marker_roundness(marker);
        if (border.len() as f64).powi(2) > 4.0 * q * s.area_px as f64 {
            return Err("ragged outline");
        }
        let corners = outline::corners_of(&border, 0.7).ok_or("outline too small")?;
        // half-frame pixel centres to full-frame ideal pixels
        let to_full = |pts: Vec<Point2<f64>>| -> Option<Vec<Point2<f64>>> {
            pts.iter()
                .map(|p| cam.undistort_pixel(&Point2::new(2.0 * p.x + 0.5, 2.0 * p.y + 0.5)))
                .collect()
        };
        let size = (4.0 * s.area_px as f64).sqrt();
        let tol = (0.06 * size).max(2.0);
        // the whole outline first, then (glare, occlusion, the frame's edge) a part of it
        let mut whole = Err("outline has fewer corners than the marker");
        let mut reduced = Corners {
            curve: corners.curve.clone(),
            idx: corners.idx.clone(),
        };
        if reduced.reduce_to(n) {
            let poly = to_full(reduced.refined()).ok_or("outline outside the camera model")?;
            whole = match outline::correspond(marker, &poly) {
                None => Err("no homography"),
                Some(c) if c.rms_px > tol => Err("outline is not the marker's shape"),
                Some(c) if c.runner_up_rms_px < 2.0 * c.rms_px => {
                    Err("outline matches the marker turned as well")
                }
                Some(c) => Ok((c.homography, c.rms_px, false)),
            };
        }
        match whole {
            Ok(h) => Ok(h),
            Err(why) => {
                // the hidden part's border (a glare halo) is ragged: simplify more coarsely,
                // and give up on a border that stays ragged
                let coarse = outline::corners_of(&border, 1.5).ok_or(why)?;
                if coarse.idx.len() > 3 * n + 8 {
                    return Err(why);
                }
                let poly = to_full(coarse.refined()).ok_or("outline outside the camera model")?;
                let chain = 5.min(n);
                let need = chain.max(n / 2 + 1);
                match outline::correspond_partial(marker, &poly, chain, tol) {
                    Some(m) if m.pairs.len() >= need && m.rms_px <= tol => {
                        Ok((m.homography, m.rms_px, true))
                    }
                    _ => Err(why),
                }
            }
        }
    }

    /// The pose refined on the marker's sub-pixel edges from `pose`: the fit, each side's edge
    /// points and their statistics.
    fn refine_on_edges(
        &self,
        frame: &GrayImage,
        mut pose: Pose,
        lm: &LmParams,
    ) -> Result<(PoseFit, Vec<SidePoints>, Vec<SideStats>), &'static str> {
        let cam = &self.camera;
        let marker = &self.p.expected.marker;
        let mut fit = None;
        let mut sides: Vec<SidePoints> = vec![];
        let mut stats = vec![];
        // round 1 with a wide reach from the outline's pose; then rounds centred on the refined
        // sides, their reach and corner clearance scaled to the blur round 1 measured, until a
        // round moves the pose by less than 0.01 deg and 0.01% of the range (at most four)
        let mut search = EdgeSearch {
            reach_px: 4,
            step_px: 1.0,
            corner_clear_px: 1.0,
            min_contrast: self.p.min_edge_contrast,
        };
        for round in 0..4 {
            let blur;
            (sides, stats, blur) = measure_sides(frame, cam, marker, &pose, &search);
            let f = refine_marker_pose(cam, marker, &pose, &sides, lm)
                .map_err(|_| "too few edge points")?;
            let turn =
                alight_geometry::pose::rotation_error(&f.pose.rotation, &pose.rotation).norm();
            let shift = (f.pose.translation - pose.translation).norm() / pose.translation.norm();
            pose = f.pose;
            fit = Some(f);
            if round == 0 {
                let b = blur.unwrap_or(1.0).clamp(0.5, 4.0);
                search.reach_px = (2.5 * b).ceil().max(3.0) as i32;
                search.corner_clear_px = 1.0 + 2.0 * b;
            } else if turn < 0.01f64.to_radians() && shift < 1e-4 {
                break;
            }
        }
        Ok((fit.ok_or("no fit")?, sides, stats))
    }

    /// How many sides could be seen (at least half their length in view and unsaturated), and
    /// their mean edge support; the reason when the outline's edges do not hold.
    fn sides_seen(&self, stats: &[SideStats]) -> Result<(usize, f64), &'static str> {
        let n = self.p.expected.marker.outline.len();
        // every side that could be seen must show its edge; hidden ones (saturated, outside
        // the frame) are allowed, up to two
        let seen: Vec<&SideStats> = stats.iter().filter(|st| st.coverage() >= 0.5).collect();
        if seen.iter().any(|st| st.support() < self.p.min_side_support) {
            return Err("a visible side without its edge");
        }
        if seen.len() + self.p.max_hidden_sides < n {
            return Err("too much of the outline hidden");
        }
        let mean_support =
            seen.iter().map(|st| st.support()).sum::<f64>() / seen.len().max(1) as f64;
        if mean_support < self.p.min_support {
            return Err("sides without edges");
        }
        Ok((seen.len(), mean_support))
    }

    /// Refuses a fit no hovering vehicle could have seen.
    fn check_plausible(&self, fit: &PoseFit) -> Result<(), &'static str> {
        // a view a hovering vehicle can have: camera height within half the least to one and
        // a half times the most expected, tilt within the expected plus 25 deg
        let height = -fit.pose.camera_position().z;
        let (alo, ahi) = self.p.expected.altitude_m;
        if !(height >= 0.5 * alo && height <= 1.5 * ahi) {
            return Err("implausible height");
        }
        let att = vehicle_attitude(&fit.pose, &Mount::Downward);
        let tilt = (att.roll.cos() * att.pitch.cos())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        if tilt > self.p.expected.max_tilt_deg + 25.0 {
            return Err("implausible tilt");
        }
        // the marker must face the camera: its z axis (into the ground) points away
        if (fit.pose.rotation * Vector3::z()).dot(&fit.pose.translation) <= 0.0 {
            return Err("seen from below");
        }
        Ok(())
    }

    /// Refines the mirror-image planar solution too; keeps the better of the two and withholds
    /// the pose when the other is nearly as good and really different.
    fn resolve_mirror(
        &self,
        fit: &PoseFit,
        sides: &[SidePoints],
        lm: &LmParams,
    ) -> (PoseFit, Option<PoseWithheld>, Option<(f64, f64)>) {
        let cam = &self.camera;
        let marker = &self.p.expected.marker;
        let ctr = alight_geometry::polygon::centroid(&marker.outline)
            .map_or(Vector3::zeros(), |c| Vector3::new(c.x, c.y, 0.0));
        let seed = mirrored_pose(&fit.pose, &ctr);
        let Ok(alt) = refine_marker_pose(cam, marker, &seed, sides, lm) else {
            return (*fit, None, None);
        };
        let sse = |p: &Pose| {
            let mut r = Vec::new();
            if side_residuals(cam, marker, p, sides, &mut r) {
                huber_sum(&r, lm.huber_px)
            } else {
                f64::INFINITY
            }
        };
        let (a, b) = (sse(&fit.pose), sse(&alt.pose));
        let (best, other, sa, sb) = if b < a {
            (alt, *fit, b, a)
        } else {
            (*fit, alt, a, b)
        };
        let apart =
            alight_geometry::pose::rotation_error(&best.pose.rotation, &other.pose.rotation)
                .norm()
                .to_degrees();
        let sigma2 = (best.rms_px * best.rms_px).max(1e-4);
        let chi2 = (sb - sa) / sigma2;
        let withheld = (apart > self.p.ambiguity_min_deg && chi2 < self.p.ambiguity_chi2)
            .then_some(PoseWithheld::Ambiguous {
                apart_deg: apart,
                chi2,
            });
        (best, withheld, Some((apart, chi2)))
    }
}

/// The marker's perimeter squared over its area (36.6 for the T; 4 pi for a disc, the least).
fn marker_roundness(marker: &Marker) -> f64 {
    alight_geometry::polygon::perimeter(&marker.outline).powi(2) / marker.area_m2()
}

/// Huber cost of residuals: `r^2` inside `k`, `2 k |r| - k^2` outside.
fn huber_sum(r: &[f64], k: f64) -> f64 {
    r.iter()
        .map(|x| {
            let a = x.abs();
            if a <= k {
                a * a
            } else {
                2.0 * k * a - k * k
            }
        })
        .sum()
}

/// 2x2 means of `src` into `dst` (half the size, rounded down), rounding to nearest.
pub fn halve(src: &GrayImage, dst: &mut GrayImage) {
    let (w, h) = (dst.width() as usize, dst.height() as usize);
    let sw = src.width() as usize;
    let s = src.as_raw();
    let d: &mut [u8] = dst.as_mut();
    for y in 0..h {
        let (r0, r1) = (&s[2 * y * sw..], &s[(2 * y + 1) * sw..]);
        let out = &mut d[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let sum =
                r0[2 * x] as u32 + r0[2 * x + 1] as u32 + r1[2 * x] as u32 + r1[2 * x + 1] as u32;
            *o = ((sum + 2) / 4) as u8;
        }
    }
}

/// The 8-connected components of `binary`'s set pixels whose area lies in `area_px` (pixels,
/// both ends kept): the area filter of document 001's stage 3.
pub(crate) fn components_within(
    comps: &mut Components,
    binary: &GrayImage,
    area_px: (f64, f64),
) -> Vec<ComponentStats> {
    let (lo, hi) = area_px;
    comps
        .label(binary, Connectivity::Eight)
        .iter()
        .filter(|s| (lo..=hi).contains(&(s.area_px as f64)))
        .copied()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perspective_alone_moves_the_invariants_only_when_the_camera_tilts_and_more_off_axis() {
        let cam = Camera::target_reference();
        let level = Expected {
            max_tilt_deg: 0.0,
            ..Expected::default()
        };
        let tilted = Expected::default();
        let centre = Point2::new(cam.cx, cam.cy);
        let corner = Point2::new(0.15 * cam.width as f64, 0.15 * cam.height as f64);
        // a plane parallel to the image is seen by a similarity, which keeps Hu's invariants
        for at in [centre, corner] {
            assert!(level.match_error_bound(&cam, &at).unwrap() < 1e-9);
        }
        let (c, k) = (
            tilted.match_error_bound(&cam, &centre).unwrap(),
            tilted.match_error_bound(&cam, &corner).unwrap(),
        );
        assert!(c > 0.05 && k > 2.0 * c, "centre {c}, corner {k}");
        // no view puts the whole marker with its origin on the frame's edge at 2 m
        let near = Expected {
            altitude_m: (2.0, 2.0),
            ..Expected::default()
        };
        assert!(near
            .match_error_bound(&cam, &Point2::new(0.0, cam.cy))
            .is_none());
    }
}
