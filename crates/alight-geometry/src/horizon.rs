//! Where the sea horizon lies in the image, exactly.
//!
//! From a height `h` over a spherical earth of radius R, the horizon is the circle of tangency,
//! seen at the dip `acos(R / (R + h))` below the level in every azimuth: a cone of rays. Its image
//! is a conic, close to a line for the fields of view and heights of this project. This module
//! samples that curve and fits the straight line the detectors report, with the curve's largest
//! distance from it, so a caller knows how straight the truth is.

use crate::{fit::fit_line_tls, frames::dip_angle, Camera, Line2};
use nalgebra::{Point2, Rotation3, Vector3};

/// The horizon as the image shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonCurve {
    /// Points of the exact curve inside the image, pixels, ordered by azimuth.
    pub points: Vec<Point2<f64>>,
    /// Total-least-squares line through them.
    pub line: Line2,
    /// Largest distance of the curve from `line`, pixels.
    pub max_deviation_px: f64,
}

/// Unit ray (world, NED) toward the horizon at azimuth `azimuth` (radians from north) for a
/// camera `height_m` above the surface.
pub fn horizon_ray(azimuth: f64, height_m: f64) -> Vector3<f64> {
    let d = dip_angle(height_m);
    Vector3::new(d.cos() * azimuth.cos(), d.cos() * azimuth.sin(), d.sin())
}

/// The horizon in the image of `camera` with orientation `world_from_cam` at `height_m`;
/// `None` when fewer than two of its points fall on the image.
pub fn horizon_in_image(
    camera: &Camera,
    world_from_cam: &Rotation3<f64>,
    height_m: f64,
) -> Option<HorizonCurve> {
    let cam_from_world = world_from_cam.inverse();
    let in_view = |i: usize, n: usize| {
        let az = i as f64 / n as f64 * std::f64::consts::TAU;
        let r = cam_from_world * horizon_ray(az, height_m);
        if r.z <= 1e-6 {
            return None;
        }
        camera
            .project(&r)
            .filter(|p| camera.contains(p))
            .map(|p| (az, p))
    };
    // 4096 azimuths, but only those near one of 128 coarse ones in view are projected (the
    // attitude fit calls this a few dozen times a frame); a view narrower than two coarse
    // steps (5.6 deg) is sampled whole
    const COARSE: usize = 128;
    let (n, coarse) = (4096, COARSE);
    let seen: [bool; COARSE] = std::array::from_fn(|k| in_view(k, coarse).is_some());
    let narrow = seen.iter().filter(|&&v| v).count() < 2;
    let near = |i: usize| {
        let k = i * coarse / n;
        narrow || seen[k] || seen[(k + 1) % coarse] || seen[(k + coarse - 1) % coarse]
    };
    let mut points: Vec<(f64, Point2<f64>)> = (0..n)
        .filter(|&i| near(i))
        .filter_map(|i| in_view(i, n))
        .collect();
    if points.len() < 2 {
        return None;
    }
    // Order along the curve: start after the largest azimuth gap (the curve may wrap through 0).
    let mut gap_at = 0;
    let mut gap = 0.0;
    for k in 0..points.len() {
        let next = if k + 1 < points.len() {
            points[k + 1].0
        } else {
            points[0].0 + std::f64::consts::TAU
        };
        if next - points[k].0 > gap {
            gap = next - points[k].0;
            gap_at = (k + 1) % points.len();
        }
    }
    points.rotate_left(gap_at);
    let pts: Vec<Point2<f64>> = points.into_iter().map(|p| p.1).collect();
    let fit = fit_line_tls(&pts).ok()?;
    let max_dev = pts
        .iter()
        .map(|p| fit.line.signed_distance(p).abs())
        .fold(0.0, f64::max);
    Some(HorizonCurve {
        points: pts,
        line: fit.line,
        max_deviation_px: max_dev,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{world_from_cam, Euler, Mount};

    #[test]
    fn level_camera_sees_the_horizon_below_centre_by_the_dip() {
        let cam = Camera::from_hfov(1280, 1280, 20.0).unwrap();
        let h = 20.0;
        let c =
            horizon_in_image(&cam, &world_from_cam(&Euler::default(), &Mount::Forward), h).unwrap();
        let v = c.line.v_at(cam.cx).unwrap();
        let expect = cam.cy + cam.fy * dip_angle(h).tan();
        assert!((v - expect).abs() < 0.05, "{v} vs {expect}");
        assert!(
            c.max_deviation_px < 0.1,
            "nearly straight: {}",
            c.max_deviation_px
        );
    }

    #[test]
    fn roll_tilts_the_line_by_the_roll_angle() {
        let cam = Camera::horizon_reference();
        let att = Euler::from_degrees(12.0, 3.0, 40.0);
        let c = horizon_in_image(&cam, &world_from_cam(&att, &Mount::Forward), 1.0).unwrap();
        // line direction angle in the image: right roll -> the horizon rises to the right
        let d = c.line.direction();
        let slope_angle = (d.y / d.x).atan();
        assert!(
            (slope_angle + 12f64.to_radians()).abs() < 0.01,
            "{}",
            slope_angle.to_degrees()
        );
    }

    #[test]
    fn looking_at_the_ground_shows_no_horizon() {
        let cam = Camera::horizon_reference();
        let att = Euler::from_degrees(0.0, -60.0, 0.0);
        assert!(horizon_in_image(&cam, &world_from_cam(&att, &Mount::Forward), 100.0).is_none());
    }

    #[test]
    fn sampling_near_the_view_gives_the_curve_every_azimuth_gives() {
        // the reference projects all 4096 azimuths and keeps those in view
        let all = |cam: &Camera, wfc: &Rotation3<f64>, h: f64| -> Vec<Point2<f64>> {
            let cfw = wfc.inverse();
            (0..4096)
                .filter_map(|i| {
                    let r = cfw * horizon_ray(i as f64 / 4096.0 * std::f64::consts::TAU, h);
                    (r.z > 1e-6).then(|| cam.project(&r)).flatten()
                })
                .filter(|p| cam.contains(p))
                .collect()
        };
        for (hfov, att, h) in [
            (60.0, Euler::from_degrees(12.0, 3.0, 40.0), 1.0),
            (20.0, Euler::from_degrees(-30.0, -2.0, 359.0), 500.0),
            (90.0, Euler::from_degrees(5.0, 10.0, 180.0), 20.0),
            (4.0, Euler::from_degrees(0.0, 0.0, 0.0), 50.0),
        ] {
            let cam = Camera::from_hfov(640, 480, hfov).unwrap();
            let wfc = world_from_cam(&att, &Mount::Forward);
            let c = horizon_in_image(&cam, &wfc, h).unwrap();
            let mut want = all(&cam, &wfc, h);
            let mut got = c.points.clone();
            let key = |p: &Point2<f64>| (p.x * 1e6) as i64;
            want.sort_by_key(key);
            got.sort_by_key(key);
            assert_eq!(got, want, "hfov {hfov}");
        }
    }
}
