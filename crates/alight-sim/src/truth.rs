//! Truth records written beside rendered frames (`truth.jsonl`), in CONVENTIONS.md's fields and
//! units: pixels for image quantities, degrees and metres at the edge, `R_cam_from_S` row-major.

use alight_geometry::Line2;
use nalgebra::{Matrix3, Point2, Vector3};
use serde::Serialize;

/// A line as CONVENTIONS.md puts it in JSON.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LineJson {
    /// Hesse distance, pixels.
    pub rho: f64,
    /// Hesse angle, radians in [0, pi).
    pub theta: f64,
    /// First end clipped to the image, pixels.
    pub p0: [f64; 2],
    /// Second end clipped to the image, pixels.
    pub p1: [f64; 2],
}

impl LineJson {
    /// The line clipped to a `width` x `height` image; `None` when it misses the image.
    pub fn clipped(line: &Line2, width: u32, height: u32) -> Option<LineJson> {
        let (a, b) = line.clip(width, height)?;
        Some(LineJson {
            rho: line.rho,
            theta: line.theta,
            p0: [a.x, a.y],
            p1: [b.x, b.y],
        })
    }
}

/// Row-major rows of a rotation matrix.
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

/// `[u, v]` of a point.
pub fn px(p: &Point2<f64>) -> [f64; 2] {
    [p.x, p.y]
}

/// `[x, y, z]` of a vector.
pub fn vec3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Truth of a horizon scene.
#[derive(Clone, Debug, Serialize)]
pub struct HorizonTruth {
    /// Image file name.
    pub frame: String,
    /// The horizon is in view and discernible (contrast >= 4 levels, less than 70% occluded).
    pub present: bool,
    /// Straight-line fit of the exact horizon curve, clipped to the image (absent when out of view).
    pub line: Option<LineJson>,
    /// Largest distance of the exact (conic) horizon from `line`, pixels.
    pub curvature_px: f64,
    /// Vehicle roll, degrees (forward camera).
    pub roll_deg: f64,
    /// Vehicle pitch, degrees.
    pub pitch_deg: f64,
    /// Vehicle yaw, degrees.
    pub yaw_deg: f64,
    /// Camera height above the surface, metres.
    pub height_m: f64,
    /// Dip of the horizon below the level, degrees.
    pub dip_deg: f64,
    /// Roll the attitude sensor reports (before vibration), degrees: the prior for detectors.
    pub prior_roll_deg: f64,
    /// Pitch the attitude sensor reports (before vibration), degrees.
    pub prior_pitch_deg: f64,
    /// Largest error of that prior in roll and in pitch, degrees (0 without vibration): what a
    /// detector's search band around the prior is derived from.
    pub prior_error_deg: f64,
    /// Gray-level difference across the horizon, without texture.
    pub contrast_levels: f64,
    /// Fraction of the horizon hidden by islands, coast, boats or cloud banks.
    pub occluded_fraction: f64,
    /// `visible` or `infrared`.
    pub look: &'static str,
    /// `sea` or `land`.
    pub surface: &'static str,
    /// `none`, `cloud`, `island`, `islands` or `coast`.
    pub occlusion: &'static str,
    /// +1 when the sky is brighter than the surface at the horizon, -1 otherwise.
    pub polarity: i32,
    /// The haze's extinction length, metres: the distance over which the ground's contrast
    /// falls to 1/e (the meteorological visibility, to 2%, is 3.9 times it).
    pub visibility_m: f64,
}

/// Truth of a runway approach scene (world frame = runway frame).
#[derive(Clone, Debug, Serialize)]
pub struct RunwayTruth {
    /// Image file name.
    pub frame: String,
    /// Both threshold corners are in view (and the runway is there).
    pub present: bool,
    /// The ground has a runway (false on the frames made without one; the corners are then
    /// where it would be).
    pub paved: bool,
    /// Corners in pixels: threshold_left, threshold_right, far_right, far_left (may lie outside).
    pub corners_px: [[f64; 2]; 4],
    /// Which corners are on the image.
    pub corners_in_view: [bool; 4],
    /// Left edge line (threshold_left to far_left), clipped.
    pub left_edge: Option<LineJson>,
    /// Right edge line, clipped.
    pub right_edge: Option<LineJson>,
    /// Vanishing point of the runway direction, pixels (absent when behind the camera).
    pub vanishing_point_px: Option<[f64; 2]>,
    /// Body yaw relative to the runway axis, degrees.
    pub heading_deg: f64,
    /// Angle of the camera above the threshold centre, degrees.
    pub elevation_deg: f64,
    /// Angle of the camera right of the centreline from the threshold, degrees.
    pub lateral_deg: f64,
    /// Camera position along -x of the runway frame, metres.
    pub distance_m: f64,
    /// Camera position along y, metres.
    pub lateral_m: f64,
    /// Camera position along -z, metres.
    pub height_m: f64,
    /// Vehicle roll, degrees.
    pub roll_deg: f64,
    /// Vehicle pitch, degrees.
    pub pitch_deg: f64,
    /// Roll the attitude sensor reports (before vibration), degrees.
    pub prior_roll_deg: f64,
    /// Pitch the attitude sensor reports (before vibration), degrees.
    pub prior_pitch_deg: f64,
    /// Rotation from the runway frame to the camera frame, row-major.
    #[serde(rename = "R_cam_from_runway")]
    pub r_cam_from_runway: [[f64; 3]; 3],
    /// Runway origin in camera coordinates, metres.
    pub t_cam_m: [f64; 3],
    /// Runway width, metres.
    pub runway_width_m: f64,
    /// Runway length, metres.
    pub runway_length_m: f64,
    /// The sea-level horizon at `horizon_height_m` (straight-line fit of the exact curve,
    /// clipped; absent when out of view): what `alight eval horizon` scores on a runway set.
    pub horizon: Option<LineJson>,
    /// Camera height above the sea (the surface the horizon's dip is measured from), metres.
    pub horizon_height_m: f64,
}

/// One distractor in a target scene.
#[derive(Clone, Debug, Serialize)]
pub struct DistractorTruth {
    /// Kind of shape.
    pub kind: crate::marker::Distractor,
    /// Projection of its centre, pixels.
    pub center_px: [f64; 2],
}

/// Truth of a landing-target scene.
#[derive(Clone, Debug, Serialize)]
pub struct TargetTruth {
    /// Image file name.
    pub frame: String,
    /// The T is painted in the scene and at least partly in view.
    pub present: bool,
    /// All eight outline corners are on the image.
    pub fully_in_view: bool,
    /// Projection of the target origin, pixels.
    pub origin_px: Option<[f64; 2]>,
    /// Projection of the T's area centroid, pixels.
    pub centroid_px: Option<[f64; 2]>,
    /// The eight outline corners in the order of the marker polygon, pixels.
    pub outline_px: Vec<[f64; 2]>,
    /// Rotation from the target frame to the camera frame, row-major.
    #[serde(rename = "R_cam_from_target")]
    pub r_cam_from_target: Option<[[f64; 3]; 3]>,
    /// Target origin in camera coordinates, metres.
    pub t_cam_m: Option<[f64; 3]>,
    /// Vehicle roll relative to the target frame, degrees (downward mount).
    pub roll_deg: Option<f64>,
    /// Vehicle pitch relative to the target frame, degrees.
    pub pitch_deg: Option<f64>,
    /// Vehicle yaw relative to the target frame, degrees.
    pub yaw_deg: Option<f64>,
    /// Camera height above the ground, metres.
    pub altitude_m: f64,
    /// Distractor shapes.
    pub distractors: Vec<DistractorTruth>,
    /// Sun glare blobs.
    pub glare: Vec<crate::sensor::Glare>,
}
