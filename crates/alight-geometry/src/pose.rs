//! A rigid pose of a scene frame in the camera, ideal pinhole projection, and the robust
//! Levenberg-damped Gauss-Newton refinement shared by the runway and landing-target fits.
//!
//! Image points handed in here are *ideal* pinhole pixels (undistorted with
//! [`Camera::undistort_pixel`]); the projection applies no distortion.

use crate::{Camera, GeometryError, Line2};
use nalgebra::{Matrix3, Matrix6, Point2, Rotation3, Vector2, Vector3, Vector6};

/// Pose of a scene frame S in the camera: `X_cam = rotation * X_S + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// `R_cam_from_S`.
    pub rotation: Rotation3<f64>,
    /// `t_cam_m`: the origin of S in camera coordinates, metres.
    pub translation: Vector3<f64>,
}

impl Pose {
    /// A scene-frame point in camera coordinates, metres.
    pub fn to_cam(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The camera centre in the scene frame, metres.
    pub fn camera_position(&self) -> Vector3<f64> {
        -(self.rotation.inverse() * self.translation)
    }

    /// Ideal pinhole pixel of a scene-frame point; `None` behind the camera.
    pub fn project(&self, camera: &Camera, p: &Vector3<f64>) -> Option<Point2<f64>> {
        ideal_project(camera, &self.to_cam(p))
    }

    /// Image line (ideal pixels) of a 3D line `point + s * direction` in the scene frame;
    /// `None` when it passes through the camera centre.
    pub fn project_line(
        &self,
        camera: &Camera,
        point: &Vector3<f64>,
        direction: &Vector3<f64>,
    ) -> Option<Line2> {
        let k = intrinsics(camera);
        let a = k * self.to_cam(point);
        let d = k * (self.rotation * direction);
        line_from_homogeneous(&a.cross(&d))
    }

    /// Left-multiplied update: the camera turned by `delta[0..3]` (rotation vector, camera
    /// frame, radians) about its centre, then the scene origin moved by `delta[3..6]` (camera
    /// frame, metres).
    pub fn perturbed(&self, delta: &Vector6<f64>) -> Pose {
        let turn = Rotation3::new(Vector3::new(delta[0], delta[1], delta[2]));
        Pose {
            rotation: turn * self.rotation,
            translation: turn * self.translation + Vector3::new(delta[3], delta[4], delta[5]),
        }
    }

    /// Differentiation steps of the left perturbation for this pose: radians for the turn,
    /// metres scaled to the range for the shift.
    pub fn steps(&self) -> [f64; 6] {
        let scale = self.translation.norm().max(1.0);
        [1e-6, 1e-6, 1e-6, 1e-6 * scale, 1e-6 * scale, 1e-6 * scale]
    }
}

/// The pinhole intrinsic matrix `K` (no distortion).
pub fn intrinsics(camera: &Camera) -> Matrix3<f64> {
    Matrix3::new(
        camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0,
    )
}

/// Ideal pinhole projection of a camera-frame point (no distortion); `None` behind the camera.
pub fn ideal_project(camera: &Camera, p_cam: &Vector3<f64>) -> Option<Point2<f64>> {
    (p_cam.z > 1e-9)
        .then(|| camera.pinhole_pixel(&Vector2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z)))
}

/// Ray of an ideal pinhole pixel, camera frame (not normalised).
pub fn ideal_ray(camera: &Camera, p: &Point2<f64>) -> Vector3<f64> {
    Vector3::new(
        (p.x - camera.cx) / camera.fx,
        (p.y - camera.cy) / camera.fy,
        1.0,
    )
}

/// The image line `l . (u, v, 1) = 0` as a [`Line2`]; `None` for the line at infinity or NaN.
pub fn line_from_homogeneous(l: &Vector3<f64>) -> Option<Line2> {
    // a u + b v + c = 0 with unit (a, b): rho = -c
    let n = (l.x * l.x + l.y * l.y).sqrt();
    (n > 1e-12 && l.iter().all(|x| x.is_finite())).then(|| Line2::new(-l.z / n, l.y.atan2(l.x)))
}

/// A refined pose with its uncertainty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseFit {
    /// The pose.
    pub pose: Pose,
    /// Covariance of the left perturbation `(omega, dt)` (camera frame; radians and metres),
    /// scaled by the residuals' own variance.
    pub covariance: Matrix6<f64>,
    /// RMS image residual over the inlying points, pixels.
    pub rms_px: f64,
    /// Points counted as inliers (within 3 robust sigmas).
    pub inliers: usize,
    /// Points used.
    pub points: usize,
}

/// Iterations and robust weighting of [`refine`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmParams {
    /// Gauss-Newton iterations at most.
    pub iterations: usize,
    /// Huber threshold of the robust weights, pixels.
    pub huber_px: f64,
    /// Converged when every component of a step is below this multiple of the
    /// differentiation steps ([`Pose::steps`]: 1e-6 rad, 1e-6 of the range).
    pub step_tol: f64,
}

/// Levenberg-damped, Huber-weighted Gauss-Newton on a pose. `residuals(pose, out)` fills one
/// residual (pixels) per entry of `base_w` (the prior weights) and returns false when the pose
/// does not project. The Jacobian is by central differences of the left perturbation.
///
/// # Errors
/// [`GeometryError::Degenerate`] with `reason` when the initial pose does not project, and when
/// the normal equations are singular.
pub fn refine<F>(
    init: &Pose,
    base_w: &[f64],
    mut residuals: F,
    params: &LmParams,
    reason: &'static str,
) -> Result<PoseFit, GeometryError>
where
    F: FnMut(&Pose, &mut Vec<f64>) -> bool,
{
    let n = base_w.len();
    let bad = GeometryError::Degenerate { reason };
    let mut pose = *init;
    let mut r = Vec::with_capacity(n);
    let mut rp = Vec::with_capacity(n);
    let mut rm = Vec::with_capacity(n);
    if !residuals(&pose, &mut r) || r.len() != n {
        return Err(bad);
    }
    let steps = pose.steps();
    let mut lambda = 1e-3;
    let mut jac = vec![[0.0f64; 6]; n];
    let mut w = base_w.to_vec();
    let cost = |r: &[f64], w: &[f64]| r.iter().zip(w).map(|(a, b)| a * a * b).sum::<f64>();
    for _ in 0..params.iterations {
        huber_weights(&mut w, &r, base_w, params.huber_px);
        if !jacobian(&pose, &steps, &mut residuals, &mut jac, (&mut rp, &mut rm)) {
            return Err(bad);
        }
        let (h, g) = normal_equations(&jac, &r, &w);
        let c0 = cost(&r, &w);
        let mut improved = false;
        let mut converged = false;
        for _ in 0..8 {
            let mut hd = h;
            for k in 0..6 {
                hd[(k, k)] += lambda * h[(k, k)].max(1e-12);
            }
            let Some(step) = hd.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let cand = pose.perturbed(&step);
            if residuals(&cand, &mut rp) && cost(&rp, &w) < c0 {
                pose = cand;
                std::mem::swap(&mut r, &mut rp);
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                converged = step
                    .iter()
                    .zip(&steps)
                    .all(|(s, h)| s.abs() < h * params.step_tol);
                break;
            }
            lambda *= 10.0;
        }
        if !improved || converged {
            break;
        }
    }
    // covariance from the final Jacobian and the inliers' residual variance
    if !jacobian(&pose, &steps, &mut residuals, &mut jac, (&mut rp, &mut rm)) {
        return Err(bad);
    }
    let (h, _) = normal_equations(&jac, &r, &w);
    let (inliers, rms, sigma2) = inlier_statistics(&r, base_w, 3.0 * params.huber_px);
    let covariance = h.try_inverse().ok_or(GeometryError::Degenerate {
        reason: "pose normal equations are singular",
    })? * sigma2;
    Ok(PoseFit {
        pose,
        covariance,
        rms_px: rms,
        inliers,
        points: n,
    })
}

/// Huber's weights of residuals `r` (pixels) with prior weights `base_w`, into `w`: the prior
/// weight within `huber_px`, falling as its inverse beyond.
fn huber_weights(w: &mut [f64], r: &[f64], base_w: &[f64], huber_px: f64) {
    for (wi, (ri, bi)) in w.iter_mut().zip(r.iter().zip(base_w)) {
        let a = ri.abs() * bi.sqrt();
        *wi = bi * if a <= huber_px { 1.0 } else { huber_px / a };
    }
}

/// The residuals within `limit_px` (weighted by `base_w`): how many, their RMS (pixels), and
/// the residual variance with the pose's six degrees of freedom taken off.
fn inlier_statistics(r: &[f64], base_w: &[f64], limit_px: f64) -> (usize, f64, f64) {
    let inl: Vec<f64> = r
        .iter()
        .zip(base_w)
        .filter(|(ri, bi)| ri.abs() * bi.sqrt() <= limit_px)
        .map(|(ri, bi)| ri * ri * bi)
        .collect();
    let inliers = inl.len();
    let rms = (inl.iter().sum::<f64>() / inliers.max(1) as f64).sqrt();
    let sigma2 = inl.iter().sum::<f64>() / (inliers.saturating_sub(6).max(1)) as f64;
    (inliers, rms, sigma2)
}

/// Central-difference Jacobian of the residuals over the left perturbation; false when a
/// perturbed pose does not project. `scratch` holds the plus and minus residuals.
fn jacobian<F>(
    pose: &Pose,
    steps: &[f64; 6],
    residuals: &mut F,
    jac: &mut [[f64; 6]],
    scratch: (&mut Vec<f64>, &mut Vec<f64>),
) -> bool
where
    F: FnMut(&Pose, &mut Vec<f64>) -> bool,
{
    let (rp, rm) = scratch;
    for k in 0..6 {
        let mut d = Vector6::zeros();
        d[k] = steps[k];
        if !residuals(&pose.perturbed(&d), rp) || !residuals(&pose.perturbed(&-d), rm) {
            return false;
        }
        if rp.len() != jac.len() || rm.len() != jac.len() {
            return false;
        }
        for (row, (p, m)) in jac.iter_mut().zip(rp.iter().zip(rm.iter())) {
            row[k] = (p - m) / (2.0 * steps[k]);
        }
    }
    true
}

fn normal_equations(jac: &[[f64; 6]], r: &[f64], w: &[f64]) -> (Matrix6<f64>, Vector6<f64>) {
    let mut h = Matrix6::zeros();
    let mut g = Vector6::zeros();
    for ((j, ri), wi) in jac.iter().zip(r).zip(w) {
        let jv = Vector6::from_row_slice(j);
        h += jv * jv.transpose() * *wi;
        g += jv * (ri * wi);
    }
    (h, g)
}

/// Standard deviations of `N` functions of a pose from a fit's covariance, by a numerical
/// Jacobian of `f` over the left perturbation. Entries whose index is in `angles` are wrapped
/// to (-pi, pi] before differencing.
pub fn propagate<const N: usize>(
    fit: &PoseFit,
    angles: std::ops::Range<usize>,
    f: impl Fn(&Pose) -> [f64; N],
) -> [f64; N] {
    use std::f64::consts::PI;
    let steps = fit.pose.steps();
    let mut jac = nalgebra::SMatrix::<f64, N, 6>::zeros();
    for k in 0..6 {
        let mut d = Vector6::zeros();
        d[k] = steps[k];
        let a = f(&fit.pose.perturbed(&d));
        let b = f(&fit.pose.perturbed(&-d));
        for i in 0..N {
            let mut diff = a[i] - b[i];
            if angles.contains(&i) {
                diff = (diff + PI).rem_euclid(2.0 * PI) - PI;
            }
            jac[(i, k)] = diff / (2.0 * steps[k]);
        }
    }
    let cov = jac * fit.covariance * jac.transpose();
    std::array::from_fn(|i| cov[(i, i)].max(0.0).sqrt())
}

/// Rotation error of `estimate` against `truth` as a rotation vector in the camera frame,
/// radians: `log(estimate * truth^-1)`. Its z component is the error about the optical axis,
/// x and y about the image-plane axes.
pub fn rotation_error(estimate: &Rotation3<f64>, truth: &Rotation3<f64>) -> Vector3<f64> {
    // through the quaternion: robust where acos of the trace would leave [-1, 1] by rounding
    nalgebra::UnitQuaternion::from_rotation_matrix(&(estimate * truth.inverse())).scaled_axis()
}
