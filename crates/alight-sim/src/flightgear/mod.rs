//! FlightGear as the world's eye: its own rendered view of real airports' scenery, the camera
//! placed by alight ([`session`]), the runways' truth from FlightGear's airport data
//! ([`airport`]) and the heights of its scenery (`fgelev`, [`elevation`]).
//!
//! Frames: the runway frame of CONVENTIONS.md is a plane tangent to the WGS84 ellipsoid at the
//! landing threshold's centre ([`alight_geometry::geodesy::TangentFrame`]), x toward the far end.
//! FlightGear places the aircraft by geodetic latitude, longitude and height, its attitude
//! against the local NED frame where it is; [`placement`] turns a camera pose in the runway
//! frame into that.

pub mod airport;
pub mod elevation;
pub mod eye;
pub mod native_fdm;
pub mod session;
pub mod xwd;

use crate::render::CameraPose;
use alight_geometry::frames::{Euler, Mount};
use alight_geometry::geodesy::{Geodetic, TangentFrame};
use nalgebra::Vector3;
use native_fdm::Placement;

/// A runway of FlightGear's world: the landing direction, its frame on the earth and the far
/// end's centre in that frame (below the tangent plane by the scenery's slope and the earth's
/// curvature).
#[derive(Clone, Debug, PartialEq)]
pub struct Runway {
    /// The landing direction.
    pub end: airport::RunwayEnd,
    /// The runway frame, its origin at the threshold's centre on the scenery.
    pub frame: TangentFrame,
    /// The far end's centre in the runway frame, metres.
    pub far_centre_m: Vector3<f64>,
}

impl Runway {
    /// `end` with the scenery's heights of its threshold and far end (metres above the
    /// ellipsoid, as FlightGear's scenery has them).
    pub fn new(end: airport::RunwayEnd, threshold_height_m: f64, far_height_m: f64) -> Runway {
        let threshold = Geodetic {
            height_m: threshold_height_m,
            ..end.threshold
        };
        let far = Geodetic {
            height_m: far_height_m,
            ..end.far_end
        };
        let frame = TangentFrame::toward(threshold, &far);
        let far_centre_m = frame.from_ecef(&far.to_ecef());
        Runway {
            end,
            frame,
            far_centre_m,
        }
    }

    /// Length from the threshold to the far end, metres.
    pub fn length_m(&self) -> f64 {
        self.far_centre_m.x
    }

    /// Its corners in the runway frame, metres: threshold_left, threshold_right, far_right,
    /// far_left (CONVENTIONS.md's order).
    pub fn corners_m(&self) -> [Vector3<f64>; 4] {
        let w2 = self.end.width_m / 2.0;
        let f = self.far_centre_m;
        [
            Vector3::new(0.0, -w2, 0.0),
            Vector3::new(0.0, w2, 0.0),
            Vector3::new(f.x, w2, f.z),
            Vector3::new(f.x, -w2, f.z),
        ]
    }
}

/// Where FlightGear must put the aircraft for its forward camera (at the aircraft's reference
/// point, along its x axis) to be at `pose`, a camera pose in `frame`.
pub fn placement(frame: &TangentFrame, pose: &CameraPose) -> Placement {
    let at = Geodetic::from_ecef(&frame.to_ecef(&pose.position_m));
    let cam_from_body = Mount::Forward.body_from_cam().inverse();
    let ned_from_body = frame.ned_at_from_local(&at) * pose.world_from_cam * cam_from_body;
    let e = Euler::from_world_from_body(&ned_from_body);
    Placement {
        lon: at.lon,
        lat: at.lat,
        altitude_m: at.height_m,
        phi: e.roll,
        theta: e.pitch,
        psi: e.yaw.rem_euclid(std::f64::consts::TAU),
        tag: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_geometry::frames::Euler;

    #[test]
    fn a_camera_over_the_threshold_is_placed_over_it_with_the_runways_heading() {
        let o = Geodetic::from_degrees(21.325244, -157.907094, 3.3);
        let frame = TangentFrame::new(o, 270f64.to_radians());
        let att = Euler::from_degrees(5.0, -3.0, 2.0);
        let pose = CameraPose {
            position_m: Vector3::new(0.0, 0.0, -50.0),
            world_from_cam: att.world_from_body() * Mount::Forward.body_from_cam(),
        };
        let p = placement(&frame, &pose);
        assert!((p.lat - o.lat).abs() < 1e-12 && (p.lon - o.lon).abs() < 1e-12);
        assert!((p.altitude_m - 53.3).abs() < 1e-6);
        assert!((p.phi.to_degrees() - 5.0).abs() < 1e-9);
        assert!((p.theta.to_degrees() + 3.0).abs() < 1e-9);
        assert!((p.psi.to_degrees() - 272.0).abs() < 1e-9);
    }

    #[test]
    fn far_out_the_local_level_tilts_by_the_earths_curvature() {
        // 2 km east of a west-facing threshold, a camera level in the runway frame looks down
        // against its own local level by the arc 2 km subtends (about 0.018 deg): its local
        // level climbs toward the threshold over the earth's bulge
        let o = Geodetic::from_degrees(21.325244, -157.907094, 3.3);
        let frame = TangentFrame::new(o, 270f64.to_radians());
        let pose = CameraPose {
            position_m: Vector3::new(-2000.0, 0.0, -100.0),
            world_from_cam: Euler::from_degrees(0.0, 0.0, 0.0).world_from_body()
                * Mount::Forward.body_from_cam(),
        };
        let p = placement(&frame, &pose);
        let arc_deg = (2000.0 / 6_378_000.0f64).to_degrees();
        assert!(
            (p.theta.to_degrees() + arc_deg).abs() < 2e-4,
            "{}",
            p.theta.to_degrees()
        );
        assert!(p.lon > o.lon);
        // the tangent plane 100 m up is 100.3 m above the ellipsoid 2 km out
        assert!((p.altitude_m - 3.3 - 100.0 - 2000f64.powi(2) / (2.0 * 6_378_000.0)).abs() < 0.01);
    }
}
