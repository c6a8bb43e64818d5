//! Roll and pitch from a horizon line, and the horizon line a prior attitude predicts.
//!
//! The plane through the camera centre and an image line has the normal `n = K^T l` (camera
//! frame). Seen from a height `h`, the horizon lies at the dip `delta = acos(R / (R + h))` below the
//! level, so along the line's central ray `m` the true down direction is
//! `g = cos(delta) n + sin(delta) m` (`n` oriented toward the ground side); with no height the
//! line is taken as level (`delta = 0`). Roll and pitch follow from `g` in body axes through the
//! camera mount: `g_body = (-sin(pitch), sin(roll) cos(pitch), cos(roll) cos(pitch))`. Yaw is not
//! observable from the horizon. Uncertainties are propagated from the line's `(rho, theta)`
//! covariance by a numerical Jacobian.

use crate::frames::{dip_angle, Mount};
use crate::horizon::horizon_in_image;
use crate::{frames::world_from_cam, frames::Euler, Camera, Line2};
use nalgebra::{Matrix2, Point2, Vector2, Vector3};

/// Roll and pitch of the vehicle from the horizon, radians, with their covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonAttitude {
    /// Roll, radians.
    pub roll: f64,
    /// Pitch, radians (dip-corrected when a height was given).
    pub pitch: f64,
    /// Covariance of (roll, pitch), radians^2.
    pub covariance: Matrix2<f64>,
}

/// Which side of the image line is the sky: the side holding this pixel.
pub type SkyPoint = Point2<f64>;

fn down_in_camera(camera: &Camera, line: &Line2, sky: &SkyPoint, dip: f64) -> Option<Vector3<f64>> {
    // two points on the line, back-projected (undistorted) rays, plane normal by cross product
    let (p0, p1) = line.clip(camera.width, camera.height).or_else(|| {
        let foot = Point2::from(line.normal() * line.rho);
        Some((
            foot - line.direction() * 100.0,
            foot + line.direction() * 100.0,
        ))
    })?;
    let r0 = camera.back_project(&p0)?.into_inner();
    let r1 = camera.back_project(&p1)?.into_inner();
    let mut n = r0.cross(&r1).normalize();
    let rs = camera.back_project(sky)?.into_inner();
    if n.dot(&rs) > 0.0 {
        n = -n; // n points away from the sky
    }
    // central ray: the ray of the line's point nearest the principal point, in the plane
    let c = Point2::new(camera.cx, camera.cy);
    let foot = c - line.normal() * line.signed_distance(&c);
    let mut m = camera.back_project(&foot)?.into_inner();
    m = (m - n * n.dot(&m)).normalize();
    Some((n * dip.cos() + m * dip.sin()).normalize())
}

fn attitude_of_down(g_cam: &Vector3<f64>, mount: &Mount) -> (f64, f64) {
    let g = mount.body_from_cam() * g_cam;
    let pitch = (-g.x).clamp(-1.0, 1.0).asin();
    let roll = g.y.atan2(g.z);
    (roll, pitch)
}

/// Roll and pitch from a horizon `line` (pixels) with covariance `line_cov` of `(rho, theta)`,
/// the sky being on the side of `sky`; `height_m` enables the dip correction.
/// `None` when the line does not back-project (degenerate geometry).
pub fn attitude_from_horizon(
    camera: &Camera,
    mount: &Mount,
    line: &Line2,
    line_cov: &Matrix2<f64>,
    sky: &SkyPoint,
    height_m: Option<f64>,
) -> Option<HorizonAttitude> {
    let dip = height_m.map_or(0.0, dip_angle);
    let first =
        |l: &Line2| down_in_camera(camera, l, sky, dip).map(|g| attitude_of_down(&g, mount));
    // The image of the horizon is a conic; the detected line is its straight fit. With a
    // height, match the straight fit that (roll, pitch) predicts to the measured line:
    // Gauss-Newton on the principal point's distance to the line and the line's angle, its
    // Jacobian taken once at the start (each evaluation projects the horizon curve, and the
    // map is nearly linear over the step from the closed-form start).
    let c = Point2::new(camera.cx, camera.cy);
    let residual = |l: &Line2, r: f64, p: f64, h: f64| {
        let (pl, _) = predicted_horizon(camera, mount, r, p, h)?;
        let same = pl.normal().dot(&l.normal()) > 0.0;
        let (pd, ld) = (pl.signed_distance(&c), l.signed_distance(&c));
        let dt = (pl.theta - l.theta + std::f64::consts::FRAC_PI_2)
            .rem_euclid(std::f64::consts::PI)
            - std::f64::consts::FRAC_PI_2;
        Some(Vector2::new(if same { pd - ld } else { -pd - ld }, dt))
    };
    let refine =
        |l: &Line2, (mut roll, mut pitch): (f64, f64), h: f64, inv: &Matrix2<f64>, steps| {
            for _ in 0..steps {
                let step = inv * residual(l, roll, pitch, h)?;
                roll -= step.x;
                pitch -= step.y;
            }
            Some((roll, pitch))
        };
    let start = first(line)?;
    let chord = match height_m {
        None => None,
        Some(h) => {
            let (r0, p0) = start;
            let e0 = residual(line, r0, p0, h)?;
            let e = 1e-5;
            let jr = (residual(line, r0 + e, p0, h)? - e0) / e;
            let jp = (residual(line, r0, p0 + e, h)? - e0) / e;
            Some((h, Matrix2::from_columns(&[jr, jp]).try_inverse()?))
        }
    };
    let (roll, pitch) = match &chord {
        None => start,
        Some((h, inv)) => refine(line, start, *h, inv, 4)?,
    };
    // a nearby line starts from this solution: one step reaches it
    let solve = |l: &Line2| match &chord {
        None => first(l),
        Some((h, inv)) => refine(l, (roll, pitch), *h, inv, 1),
    };
    // numerical Jacobian d(roll, pitch) / d(rho, theta), each side solved alike (what is left
    // of the solution's residual cancels)
    let (hr, ht) = (0.01, 1e-5);
    let (r0, p0) = solve(line)?;
    let (r1, p1) = solve(&Line2 {
        rho: line.rho + hr,
        ..*line
    })?;
    let (r2, p2) = solve(&Line2 {
        theta: line.theta + ht,
        ..*line
    })?;
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    let j = Matrix2::new(
        wrap(r1 - r0) / hr,
        wrap(r2 - r0) / ht,
        (p1 - p0) / hr,
        (p2 - p0) / ht,
    );
    Some(HorizonAttitude {
        roll,
        pitch,
        covariance: j * line_cov * j.transpose(),
    })
}

/// The horizon line a prior attitude (`roll`, `pitch`, radians; yaw irrelevant) predicts at
/// `height_m`, and the side of it where the sky is; `None` when it is out of view.
pub fn predicted_horizon(
    camera: &Camera,
    mount: &Mount,
    roll: f64,
    pitch: f64,
    height_m: f64,
) -> Option<(Line2, SkyPoint)> {
    let wfc = world_from_cam(
        &Euler {
            roll,
            pitch,
            yaw: 0.0,
        },
        mount,
    );
    let curve = horizon_in_image(camera, &wfc, height_m)?;
    // a pixel well above the horizon: project a ray pointing 20 deg above the level ahead
    let up = wfc.inverse() * Vector3::new(1.0, 0.0, -0.35);
    let sky = if up.z > 0.0 {
        camera.project(&up).unwrap_or(Point2::new(camera.cx, 0.0))
    } else {
        let n = curve.line.normal();
        Point2::from(curve.points[curve.points.len() / 2].coords - n * 10.0 * n.y.signum())
    };
    Some((curve.line, sky))
}

/// Sensitivity of the predicted horizon's image row at the principal point to the prior's
/// inputs, for the analysis of Kim et al.: pixels moved by changing height from `h0` to `h1`.
pub fn horizon_shift_px_for_height(camera: &Camera, h0: f64, h1: f64) -> f64 {
    camera.fy * (dip_angle(h1).tan() - dip_angle(h0).tan())
}

/// Pixels the horizon moves near the principal point for an elevation (pitch) error `de` radians.
pub fn horizon_shift_px_for_elevation(camera: &Camera, h: f64, de: f64) -> f64 {
    let d = dip_angle(h);
    camera.fy * ((d + de).tan() - d.tan())
}

/// The foot of the perpendicular from the principal point to a line (pixels).
pub fn foot(camera: &Camera, line: &Line2) -> Point2<f64> {
    let c = Point2::new(camera.cx, camera.cy);
    c - line.normal() * line.signed_distance(&c)
}

/// Unit normal of a line oriented toward the sky side.
pub fn toward_sky(line: &Line2, sky: &SkyPoint) -> Vector2<f64> {
    let n = line.normal();
    if line.signed_distance(sky) > 0.0 {
        n
    } else {
        -n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_covariance_follows_the_solutions_of_shifted_lines() {
        // with the line's rho alone uncertain (1 px^2), the pitch variance is the square of
        // d pitch / d rho: compare with two separately solved lines half a pixel either side
        let cam = Camera::from_hfov(360, 240, 50.0).unwrap();
        for &(r, p, h) in &[(0.0, 2.0, 40.0), (-10.0, -3.0, 8.0), (20.0, 5.0, 300.0)] {
            let (roll, pitch) = (f64::to_radians(r), f64::to_radians(p));
            let (line, sky) = predicted_horizon(&cam, &Mount::Forward, roll, pitch, h).unwrap();
            let at = |rho: f64, cov: &Matrix2<f64>| {
                let l = Line2 { rho, ..line };
                attitude_from_horizon(&cam, &Mount::Forward, &l, cov, &sky, Some(h)).unwrap()
            };
            let rho_only = Matrix2::new(1.0, 0.0, 0.0, 0.0);
            let a = at(line.rho, &rho_only);
            // over one pixel: half either side
            let slope = at(line.rho + 0.5, &rho_only).pitch - at(line.rho - 0.5, &rho_only).pitch;
            let sd = a.covariance[(1, 1)].sqrt();
            assert!(
                (sd - slope.abs()).abs() < 0.02 * slope.abs(),
                "{sd} vs {slope} at ({r}, {p}, {h})"
            );
        }
    }

    #[test]
    fn recovers_roll_and_pitch_with_dip_from_the_exact_horizon() {
        let cam = Camera::horizon_reference();
        for &(r, p, h) in &[
            (0.0, 0.0, 20.0),
            (12.0, -4.0, 100.0),
            (-25.0, 6.0, 300.0),
            (3.0, 1.0, 5.0),
        ] {
            let (roll, pitch) = (f64::to_radians(r), f64::to_radians(p));
            let (line, sky) = predicted_horizon(&cam, &Mount::Forward, roll, pitch, h).unwrap();
            let a = attitude_from_horizon(
                &cam,
                &Mount::Forward,
                &line,
                &Matrix2::identity(),
                &sky,
                Some(h),
            )
            .unwrap();
            // the fitted line approximates a slightly curved horizon: agree to 0.01 deg
            assert!(
                (a.roll - roll).abs().to_degrees() < 0.01,
                "roll {} vs {r}",
                a.roll.to_degrees()
            );
            assert!(
                (a.pitch - pitch).abs().to_degrees() < 0.01,
                "pitch {} vs {p}",
                a.pitch.to_degrees()
            );
            // without the height, the pitch is off by about the dip
            let naive = attitude_from_horizon(
                &cam,
                &Mount::Forward,
                &line,
                &Matrix2::identity(),
                &sky,
                None,
            )
            .unwrap();
            // (up to the curvature of the horizon, which the straight fit averages)
            let off = (naive.pitch - pitch) - dip_angle(h);
            assert!(
                off.abs().to_degrees() < 0.05,
                "naive pitch off by dip + {} deg at h = {h}",
                off.to_degrees()
            );
            assert!(a.covariance[(0, 0)] > 0.0 && a.covariance[(1, 1)] > 0.0);
        }
    }

    #[test]
    fn reproduces_kim_et_al_noise_analysis() {
        // 1280-pixel-high image, 20 deg vertical field of view, sensor at 20 m.
        let cam = Camera::from_fov(1280, 1280, 20.0, 20.0).unwrap();
        let dh = horizon_shift_px_for_height(&cam, 20.0, 30.0);
        assert!(
            (1.5..2.5).contains(&dh),
            "height 0->10 m: {dh} px (paper: about 2)"
        );
        let e1 = horizon_shift_px_for_elevation(&cam, 20.0, 0.005f64.to_radians());
        assert!(
            (0.25..0.35).contains(&e1),
            "0.005 deg: {e1} px (paper: about 0.3)"
        );
        let e2 = horizon_shift_px_for_elevation(&cam, 20.0, 0.5f64.to_radians());
        assert!(
            (28.0..34.0).contains(&e2),
            "0.5 deg: {e2} px (paper: about 30)"
        );
        // and the exact projection agrees with the small-angle figures
        let (l0, _) = predicted_horizon(&cam, &Mount::Forward, 0.0, 0.0, 20.0).unwrap();
        let (l1, _) = predicted_horizon(&cam, &Mount::Forward, 0.0, 0.0, 30.0).unwrap();
        let shift = l1.v_at(cam.cx).unwrap() - l0.v_at(cam.cx).unwrap();
        assert!((shift - dh).abs() < 0.05, "{shift} vs {dh}");
    }
}
