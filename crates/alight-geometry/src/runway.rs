//! Runway-relative state of a fixed-wing approach (CONVENTIONS.md runway frame).
//!
//! Two estimates live here, side by side:
//! - [`vanishing_state`]: document 000's strategy. Pitch and bank come from the horizon; heading,
//!   elevation and course from the runway's vanishing point and the threshold centre under the
//!   small-angle, wings-level assumption; distance is not observed.
//! - [`refine_pose`]: the full 6-DOF pose `R_cam_from_runway`, `t_cam_m` by Gauss-Newton on
//!   image-plane distances of measured edge points to the projected model lines (side edges,
//!   threshold, far end) and of horizon points to the dip cone, started from [`initial_pose`].
//!
//! All image points handed in here are *ideal* pinhole pixels (undistorted with
//! [`Camera::undistort_pixel`]); the projection below applies no distortion.

use crate::frames::{attitude_from_world_from_cam, dip_angle, Mount};
use crate::pose::{self, LmParams};
pub use crate::pose::{ideal_project, ideal_ray, Pose, PoseFit};
use crate::{Camera, GeometryError, Line2};
use nalgebra::{Matrix3, Point2, Rotation3, Vector3};

/// Runway dimensions, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayModel {
    /// Width between the edge lines, metres.
    pub width_m: f64,
    /// Length from the threshold to the far end, metres.
    pub length_m: f64,
}

/// The four named corners of CONVENTIONS.md, in their JSON order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    /// Left end of the landing threshold.
    ThresholdLeft,
    /// Right end of the landing threshold.
    ThresholdRight,
    /// Right end of the far runway end.
    FarRight,
    /// Left end of the far runway end.
    FarLeft,
}

impl Corner {
    /// All corners in JSON order.
    pub const ALL: [Corner; 4] = [
        Corner::ThresholdLeft,
        Corner::ThresholdRight,
        Corner::FarRight,
        Corner::FarLeft,
    ];

    /// The JSON name.
    pub fn name(self) -> &'static str {
        match self {
            Corner::ThresholdLeft => "threshold_left",
            Corner::ThresholdRight => "threshold_right",
            Corner::FarRight => "far_right",
            Corner::FarLeft => "far_left",
        }
    }
}

impl RunwayModel {
    /// A corner in the runway frame, metres.
    pub fn corner(&self, c: Corner) -> Vector3<f64> {
        let w2 = self.width_m / 2.0;
        let l = self.length_m;
        match c {
            Corner::ThresholdLeft => Vector3::new(0.0, -w2, 0.0),
            Corner::ThresholdRight => Vector3::new(0.0, w2, 0.0),
            Corner::FarRight => Vector3::new(l, w2, 0.0),
            Corner::FarLeft => Vector3::new(l, -w2, 0.0),
        }
    }

    /// One of the runway's straight boundaries as a 3D line (point, direction), runway frame.
    pub fn boundary(&self, b: Boundary) -> (Vector3<f64>, Vector3<f64>) {
        let w2 = self.width_m / 2.0;
        match b {
            Boundary::Left => (Vector3::new(0.0, -w2, 0.0), Vector3::x()),
            Boundary::Right => (Vector3::new(0.0, w2, 0.0), Vector3::x()),
            Boundary::Threshold => (Vector3::zeros(), Vector3::y()),
            Boundary::FarEnd => (Vector3::new(self.length_m, 0.0, 0.0), Vector3::y()),
            Boundary::Centreline => (Vector3::zeros(), Vector3::x()),
        }
    }
}

/// A straight runway boundary (or the centreline).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Left edge, `y = -W/2`.
    Left,
    /// Right edge, `y = +W/2`.
    Right,
    /// The landing threshold, `x = 0`.
    Threshold,
    /// The far end, `x = L`.
    FarEnd,
    /// The centreline, `y = 0`.
    Centreline,
}

/// A camera pose in the runway frame: `X_cam = rotation * X_runway + translation`.
pub type RunwayPose = Pose;

/// The approach state of CONVENTIONS.md from a pose; angles in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachState {
    /// Body yaw relative to the runway axis, radians (positive: nose right of the runway direction).
    pub heading: f64,
    /// `atan2(height, distance)`, radians.
    pub elevation: f64,
    /// `atan2(lateral, distance)`, radians.
    pub lateral: f64,
    /// Vehicle roll relative to the runway plane, radians.
    pub roll: f64,
    /// Vehicle pitch relative to the runway plane, radians.
    pub pitch: f64,
    /// Camera position along -x of the runway frame, metres (`None` when not observed).
    pub distance_m: Option<f64>,
    /// Camera position along y, metres.
    pub lateral_m: Option<f64>,
    /// Camera height above the runway plane, metres.
    pub height_m: Option<f64>,
}

/// The approach state of a full pose, through the camera `mount`.
pub fn approach_state(pose: &RunwayPose, mount: &Mount) -> ApproachState {
    let c = pose.camera_position();
    let (distance, lateral, height) = (-c.x, c.y, -c.z);
    let att = attitude_from_world_from_cam(&pose.rotation.inverse(), mount);
    ApproachState {
        heading: att.yaw,
        elevation: height.atan2(distance),
        lateral: lateral.atan2(distance),
        roll: att.roll,
        pitch: att.pitch,
        distance_m: Some(distance),
        lateral_m: Some(lateral),
        height_m: Some(height),
    }
}

/// Document 000's state: roll and pitch from the horizon (`roll`, `pitch` given, radians);
/// heading, elevation and course from the vanishing point `vp` and the threshold centre `thr`
/// (ideal pixels) with the small-angle approximation of a level aircraft: both points are turned
/// by the roll about the principal point, then their offsets read as angles.
pub fn vanishing_state(
    camera: &Camera,
    vp: &Point2<f64>,
    thr: &Point2<f64>,
    roll: f64,
    pitch: f64,
) -> ApproachState {
    let (s, c) = roll.sin_cos();
    // image rotated by -roll about the principal point (right roll tilts the scene left-down)
    let level = |p: &Point2<f64>| {
        let (du, dv) = (p.x - camera.cx, p.y - camera.cy);
        (c * du + s * dv, -s * du + c * dv)
    };
    let (uv, vv) = level(vp);
    let (ut, vt) = level(thr);
    let az_vp = (uv / camera.fx).atan();
    let az_thr = (ut / camera.fx).atan();
    ApproachState {
        heading: -az_vp,
        elevation: (vt / camera.fy).atan() - (vv / camera.fy).atan(),
        lateral: az_vp - az_thr,
        roll,
        pitch,
        distance_m: None,
        lateral_m: None,
        height_m: None,
    }
}

/// What a runway seen without its threshold tells (the near end below the frame): heading, roll
/// and pitch relative to the runway, and the camera's height and lateral offset. Angles in
/// radians, lengths in metres; `lateral_m` is the camera's position along the runway frame's y
/// (right of the centreline positive), `height_m` above the runway plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripState {
    /// Body yaw relative to the runway axis, radians (positive: nose right of the runway).
    pub heading: f64,
    /// Vehicle roll relative to the runway plane, radians.
    pub roll: f64,
    /// Vehicle pitch relative to the runway plane, radians.
    pub pitch: f64,
    /// Camera position along the runway frame's y, metres.
    pub lateral_m: f64,
    /// Camera height above the runway plane, metres.
    pub height_m: f64,
}

/// The [`StripState`] of a runway's side lines `left` and `right` (ideal pixels, the image's
/// left and right side looking toward the far end), the ground's `down` direction in the camera
/// frame (unit, e.g. from the horizon) and the runway's width.
///
/// The sides meet at the vanishing point, whose ray levelled by `down` is the runway's
/// direction x; y = down x x. Each side back-projects to a plane through the camera with
/// normal `n` (the image line pulled back through the intrinsics); the side's ground line at
/// `y_i` below a camera at height `h` lies on it, `n . (h down + y_i y) = 0`, so the two sides
/// give `y_i / h`, and the known width between them gives `h`. `None` when the sides do not meet
/// in front of the camera, are on the wrong sides of each other, or look along the ground.
pub fn strip_state(
    camera: &Camera,
    left: &Line2,
    right: &Line2,
    down: &Vector3<f64>,
    width_m: f64,
    mount: &Mount,
) -> Option<StripState> {
    let vp = left.intersect(right)?;
    let g = down.try_normalize(1e-12)?;
    let ray = ideal_ray(camera, &vp);
    let x = (ray - g * ray.dot(&g)).try_normalize(1e-9)?;
    let y = g.cross(&x);
    let plane = |l: &Line2| {
        let (a, b, c) = (l.theta.cos(), l.theta.sin(), -l.rho);
        Vector3::new(
            a * camera.fx,
            b * camera.fy,
            a * camera.cx + b * camera.cy + c,
        )
    };
    let ratio = |l: &Line2| {
        let n = plane(l);
        let across = n.dot(&y);
        (across.abs() > 1e-12).then(|| -n.dot(&g) / across)
    };
    let (rl, rr) = (ratio(left)?, ratio(right)?);
    if !(rr - rl > 1e-9 && width_m > 0.0) {
        return None;
    }
    let height = width_m / (rr - rl);
    let world_from_cam = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
        x.transpose(),
        y.transpose(),
        g.transpose(),
    ]));
    let att = attitude_from_world_from_cam(&world_from_cam, mount);
    Some(StripState {
        heading: att.yaw,
        roll: att.roll,
        pitch: att.pitch,
        lateral_m: -0.5 * (rl + rr) * height,
        height_m: height,
    })
}

/// A first pose from the runway direction `vp_ray` (camera frame, toward the far end), the two
/// threshold corners (ideal pixels) and the runway width. The runway's y axis is the direction of
/// the threshold line in 3D, which lies in the plane through the camera and its image and is
/// orthogonal to x; the height follows from the corners' separation on that plane. When a
/// ground `down` direction (camera frame, e.g. from the horizon) is given, it replaces the
/// threshold line's direction, which is poorly measured when the threshold is short in the image.
pub fn initial_pose(
    camera: &Camera,
    model: &RunwayModel,
    vp_ray: &Vector3<f64>,
    threshold_left: &Point2<f64>,
    threshold_right: &Point2<f64>,
    down: Option<&Vector3<f64>>,
) -> Option<RunwayPose> {
    let x = vp_ray.try_normalize(1e-12)?;
    let rl = ideal_ray(camera, threshold_left);
    let rr = ideal_ray(camera, threshold_right);
    let z = match down {
        Some(d) => (d - x * x.dot(d)).try_normalize(1e-9)?,
        None => {
            // y lies in the threshold plane and is orthogonal to x
            let n_thr = rl.cross(&rr);
            let mut y = n_thr.cross(&x).try_normalize(1e-9)?;
            if y.dot(&(rr - rl)) < 0.0 {
                y = -y;
            }
            x.cross(&y)
        }
    };
    // the ground is below the camera: the corners' rays must point to z's side
    if z.dot(&rl) <= 0.0 || z.dot(&rr) <= 0.0 {
        return None;
    }
    let y = z.cross(&x);
    // points on the plane z . X = h: X = h r / (z . r)
    let pl = rl / z.dot(&rl);
    let pr = rr / z.dot(&rr);
    let sep = (pr - pl).norm();
    if sep < 1e-12 {
        return None;
    }
    let h = model.width_m / sep;
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let translation = (pl + pr) * (h / 2.0);
    Some(RunwayPose {
        rotation,
        translation,
    })
}

/// Measurements for [`refine_pose`], ideal pixels.
#[derive(Clone, Debug, PartialEq)]
pub enum Feature {
    /// Points measured on the image of a runway boundary.
    Edge {
        /// Which boundary.
        boundary: Boundary,
        /// Measured points.
        points: Vec<Point2<f64>>,
    },
    /// Points on the visible horizon (the earth's dip cone at the camera's height).
    Horizon {
        /// Measured points.
        points: Vec<Point2<f64>>,
    },
    /// Points on the visible horizon whose common offset is free: only the horizon's tilt and
    /// curve constrain the pose. Haze hides the farthest ground, so the visible edge of the sky
    /// sits a fraction of a pixel below the geometric horizon, varying with visibility; its
    /// direction is not biased that way.
    HorizonTilt {
        /// Measured points.
        points: Vec<Point2<f64>>,
    },
}

/// Tuning of [`refine_pose`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineParams {
    /// Gauss-Newton iterations at most.
    pub iterations: usize,
    /// Huber threshold of the robust weights, pixels.
    pub huber_px: f64,
    /// Weight of a horizon point relative to an edge point (the horizon is a softer feature).
    pub horizon_weight: f64,
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams {
            iterations: 15,
            huber_px: 1.0,
            horizon_weight: 0.5,
        }
    }
}

fn residuals(
    camera: &Camera,
    model: &RunwayModel,
    pose: &RunwayPose,
    features: &[Feature],
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    for f in features {
        match f {
            Feature::Edge { boundary, points } => {
                let (p, d) = model.boundary(*boundary);
                let Some(line) = pose.project_line(camera, &p, &d) else {
                    return false;
                };
                out.extend(points.iter().map(|q| line.signed_distance(q)));
            }
            Feature::Horizon { points } | Feature::HorizonTilt { points } => {
                let down = pose.rotation * Vector3::z();
                let height = -pose.camera_position().z;
                let dip = dip_angle(height);
                let start = out.len();
                out.extend(points.iter().map(|q| {
                    let r = ideal_ray(camera, q).normalize();
                    (down.dot(&r).clamp(-1.0, 1.0).asin() - dip) * camera.fy
                }));
                if matches!(f, Feature::HorizonTilt { .. }) && !points.is_empty() {
                    let mean = out[start..].iter().sum::<f64>() / points.len() as f64;
                    out[start..].iter_mut().for_each(|r| *r -= mean);
                }
            }
        }
    }
    out.iter().all(|r| r.is_finite())
}

fn weights_of(features: &[Feature], params: &RefineParams) -> Vec<f64> {
    let mut w = Vec::new();
    for f in features {
        match f {
            Feature::Edge { points, .. } => w.extend(std::iter::repeat_n(1.0, points.len())),
            Feature::Horizon { points } | Feature::HorizonTilt { points } => {
                w.extend(std::iter::repeat_n(params.horizon_weight, points.len()))
            }
        }
    }
    w
}

/// Gauss-Newton (Levenberg-damped, Huber-weighted) refinement of `init` against `features`.
///
/// # Errors
/// [`GeometryError::Degenerate`] with fewer than seven points, or when the pose puts the runway
/// behind the camera or the normal equations are singular.
pub fn refine_pose(
    camera: &Camera,
    model: &RunwayModel,
    init: &RunwayPose,
    features: &[Feature],
    params: &RefineParams,
) -> Result<PoseFit, GeometryError> {
    let base_w = weights_of(features, params);
    if base_w.len() < 7 {
        return Err(GeometryError::Degenerate {
            reason: "a runway pose needs at least seven measured points",
        });
    }
    let lm = LmParams {
        iterations: params.iterations,
        huber_px: params.huber_px,
        step_tol: 0.1,
    };
    pose::refine(
        init,
        &base_w,
        |p, out| residuals(camera, model, p, features, out),
        &lm,
        "runway pose does not project",
    )
}

/// Standard deviations of the approach state from a pose covariance, by a numerical Jacobian:
/// `(heading, elevation, lateral, roll, pitch)` in radians and `(distance, lateral, height)` in
/// metres.
pub fn approach_sigmas(fit: &PoseFit, mount: &Mount) -> ([f64; 5], [f64; 3]) {
    let s = pose::propagate(fit, 0..5, |p| {
        let s = approach_state(p, mount);
        [
            s.heading,
            s.elevation,
            s.lateral,
            s.roll,
            s.pitch,
            s.distance_m.unwrap_or(0.0),
            s.lateral_m.unwrap_or(0.0),
            s.height_m.unwrap_or(0.0),
        ]
    });
    ([s[0], s[1], s[2], s[3], s[4]], [s[5], s[6], s[7]])
}
