//! LANDING_TARGET for precision landing, as each autopilot's receiver takes it.
//!
//! - PX4 (`mavlink_receiver`'s LANDING_TARGET handler, then `landing_target_estimator`) uses a
//!   message only with `position_valid = 1` in MAV_FRAME_LOCAL_NED: `x, y, z` are the target's
//!   position in the local frame, metres. It maps `time_usec` from the sender's clock into its own
//!   through its TIMESYNC estimate, so the time sent is ours (and we answer its TIMESYNC
//!   requests); a time already in its clock would be shifted twice.
//! - ArduPilot (AC_PrecLand's MAVLink backend) accepts MAV_FRAME_BODY_FRD and MAV_FRAME_LOCAL_FRD
//!   only; with `position_valid = 1` it takes `x, y, z` over `distance` as the line of sight in
//!   the body frame (forward, right, down), otherwise `(-tan(angle_y), tan(angle_x), 1)`. Its
//!   offboard-timestamp correction takes any clock; the time sent is the capture time in its own
//!   clock when TIMESYNC knows it.
//!
//! `angle_x`, `angle_y` are the target's angles from the optical axis about the downward camera's
//! y and x axes (`atan(x / z)`, `atan(y / z)` in the camera frame: right and toward the tail,
//! CONVENTIONS.md's downward mount); `size_x`, `size_y` its angular size.

use crate::dialect::{LandingTargetType, MavBool, MavFrame, LANDING_TARGET_DATA};
use crate::timesync::ClockOffset;
use alight_geometry::frames::{Euler, Mount};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// Which autopilot the messages are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autopilot {
    /// PX4: LOCAL_NED positions, our clock in `time_usec`.
    Px4,
    /// ArduPilot: BODY_FRD positions, its clock in `time_usec`.
    Ardupilot,
}

/// The landing point seen in one frame: where it is and how the marker lies, in the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    /// The landing point (the marker's area centroid) in camera coordinates, metres.
    pub point_cam_m: Vector3<f64>,
    /// The marker frame's orientation in the camera (`R_cam_from_target`).
    pub cam_from_target: Rotation3<f64>,
    /// The marker's largest extent, metres (for the angular size).
    pub extent_m: f64,
}

/// What the autopilot says of the vehicle at the frame's capture time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleAtCapture {
    /// Attitude, Z-Y-X Euler, radians.
    pub attitude: Euler,
    /// Local position, NED, metres.
    pub position_ned_m: Vector3<f64>,
}

impl Autopilot {
    /// The `time_usec` a message about a frame captured at `capture_us` (our clock) carries for
    /// this autopilot: ours for PX4 (it maps it through TIMESYNC itself), its own for ArduPilot
    /// (`None` until TIMESYNC has an answer, so that every message carries one clock).
    pub fn stamp(self, capture_us: i64, clock: &ClockOffset) -> Option<i64> {
        match self {
            Autopilot::Px4 => Some(capture_us),
            Autopilot::Ardupilot => clock.to_remote_us(capture_us),
        }
    }
}

/// Why no message can be made for a sighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NotSent {
    /// PX4 needs the vehicle's attitude and local position at the capture time.
    #[error("no attitude or local position from the autopilot at the frame's capture time")]
    NoVehicleState,
    /// ArduPilot's messages wait for the first TIMESYNC answer, so that every one carries the
    /// autopilot's clock (its offboard-timestamp correction follows one clock, not a switch).
    #[error("no TIMESYNC answer from the autopilot yet")]
    NoClock,
    /// The landing point is not in front of the camera, or not finite.
    #[error("the landing point is not in front of the camera")]
    BadGeometry,
}

fn quaternion_wxyz(r: &Rotation3<f64>) -> [f32; 4] {
    let q = UnitQuaternion::from_rotation_matrix(r);
    [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
}

/// The LANDING_TARGET message for `autopilot` of a sighting in a frame captured at `time_usec`
/// (in the clock that autopilot expects: see the module doc). `vehicle` is needed for PX4.
///
/// # Errors
/// [`NotSent`] when PX4 is given no vehicle state or the geometry is degenerate.
pub fn landing_target(
    autopilot: Autopilot,
    sighting: &Sighting,
    vehicle: Option<&VehicleAtCapture>,
    time_usec: u64,
) -> Result<LANDING_TARGET_DATA, NotSent> {
    let p = sighting.point_cam_m;
    if !(p.iter().all(|x| x.is_finite()) && p.z > 0.0) {
        return Err(NotSent::BadGeometry);
    }
    let distance = p.norm();
    let body_from_cam = Mount::Downward.body_from_cam();
    let p_body = body_from_cam * p;
    let body_from_target = body_from_cam * sighting.cam_from_target;
    let size = (2.0 * (0.5 * sighting.extent_m / distance).atan()) as f32;
    let (frame, xyz, q) = match autopilot {
        Autopilot::Ardupilot => (MavFrame::MAV_FRAME_BODY_FRD, p_body, body_from_target),
        Autopilot::Px4 => {
            let v = vehicle.ok_or(NotSent::NoVehicleState)?;
            let world_from_body = v.attitude.world_from_body();
            (
                MavFrame::MAV_FRAME_LOCAL_NED,
                v.position_ned_m + world_from_body * p_body,
                world_from_body * body_from_target,
            )
        }
    };
    Ok(LANDING_TARGET_DATA {
        time_usec,
        angle_x: (p.x / p.z).atan() as f32,
        angle_y: (p.y / p.z).atan() as f32,
        distance: distance as f32,
        size_x: size,
        size_y: size,
        target_num: 0,
        frame,
        x: xyz.x as f32,
        y: xyz.y as f32,
        z: xyz.z as f32,
        q: quaternion_wxyz(&q),
        mavtype: LandingTargetType::LANDING_TARGET_TYPE_VISION_FIDUCIAL,
        position_valid: MavBool::MAV_BOOL_TRUE,
    })
}

/// The vehicle's position relative to the landing point, NED, metres, as an autopilot's receiver
/// reads a LANDING_TARGET with `position_valid = 1`: in MAV_FRAME_LOCAL_NED the vehicle's local
/// position less the target's, in MAV_FRAME_BODY_FRD (and LOCAL_FRD, which ArduPilot reads as
/// the same line of sight) the line of sight turned into NED by the vehicle's attitude. `vehicle`
/// is the autopilot's own attitude and position at the message's `time_usec`. `None` for another
/// frame, no valid position, or a non-finite one.
pub fn vehicle_from_target(
    m: &LANDING_TARGET_DATA,
    vehicle: &VehicleAtCapture,
) -> Option<Vector3<f64>> {
    let xyz = Vector3::new(m.x as f64, m.y as f64, m.z as f64);
    if m.position_valid != MavBool::MAV_BOOL_TRUE || !xyz.iter().all(|v| v.is_finite()) {
        return None;
    }
    match m.frame {
        MavFrame::MAV_FRAME_LOCAL_NED => Some(vehicle.position_ned_m - xyz),
        MavFrame::MAV_FRAME_BODY_FRD | MavFrame::MAV_FRAME_LOCAL_FRD => {
            Some(-(vehicle.attitude.world_from_body() * xyz))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sighting(p: Vector3<f64>) -> Sighting {
        Sighting {
            point_cam_m: p,
            cam_from_target: Rotation3::identity(),
            extent_m: 1.0,
        }
    }

    #[test]
    fn ardupilot_gets_the_body_frd_line_of_sight_its_angles_agree_with() {
        // 0.5 m right and 0.3 m toward the tail in the image, 4 m below
        let m = landing_target(
            Autopilot::Ardupilot,
            &sighting(Vector3::new(0.5, 0.3, 4.0)),
            None,
            7,
        )
        .unwrap();
        assert_eq!(m.frame, MavFrame::MAV_FRAME_BODY_FRD);
        assert_eq!(m.position_valid, MavBool::MAV_BOOL_TRUE);
        assert_eq!(m.time_usec, 7);
        // body FRD: forward = -cam y, right = cam x, down = cam z
        assert!((m.x + 0.3).abs() < 1e-6 && (m.y - 0.5).abs() < 1e-6 && (m.z - 4.0).abs() < 1e-6);
        // AC_PrecLand's line of sight from the angles alone: (-tan(angle_y), tan(angle_x), 1)
        let los =
            Vector3::new(-(m.angle_y as f64).tan(), (m.angle_x as f64).tan(), 1.0).normalize();
        let xyz = Vector3::new(m.x as f64, m.y as f64, m.z as f64) / m.distance as f64;
        assert!((los - xyz).norm() < 1e-6, "{los} {xyz}");
        // seen straight down, upright: the T's frame is the camera's, so body from target is the
        // mount: q of [[0,-1,0],[1,0,0],[0,0,1]] is a +90 deg yaw
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            m.q.iter()
                .zip([h, 0.0, 0.0, h])
                .all(|(a, b)| (a - b).abs() < 1e-6),
            "{:?}",
            m.q
        );
    }

    #[test]
    fn px4_gets_the_local_ned_position_through_the_vehicles_attitude() {
        // yawed 90 deg (nose east), level, 10 m up at (2, 3): a target 4 m straight below,
        // 1 m ahead of the nose (toward the image's top: camera y = -1) is 1 m east
        let v = VehicleAtCapture {
            attitude: Euler::from_degrees(0.0, 0.0, 90.0),
            position_ned_m: Vector3::new(2.0, 3.0, -10.0),
        };
        let s = sighting(Vector3::new(0.0, -1.0, 4.0));
        let m = landing_target(Autopilot::Px4, &s, Some(&v), 9).unwrap();
        assert_eq!(m.frame, MavFrame::MAV_FRAME_LOCAL_NED);
        let xyz = Vector3::new(m.x as f64, m.y as f64, m.z as f64);
        assert!((xyz - Vector3::new(2.0, 4.0, -6.0)).norm() < 1e-5, "{xyz}");
        assert_eq!(
            landing_target(Autopilot::Px4, &s, None, 9),
            Err(NotSent::NoVehicleState)
        );
    }

    #[test]
    fn each_autopilots_reading_of_its_message_is_where_the_vehicle_is() {
        // banked, pitched and yawed, at (5, -2, -8): the landing point seen 0.7 m right, 0.4 m
        // toward the tail, 6 m down the optical axis
        let v = VehicleAtCapture {
            attitude: Euler::from_degrees(4.0, -3.0, 130.0),
            position_ned_m: Vector3::new(5.0, -2.0, -8.0),
        };
        let p_cam = Vector3::new(0.7, 0.4, 6.0);
        let truth = -(v.attitude.world_from_body() * Mount::Downward.body_from_cam() * p_cam);
        for ap in [Autopilot::Px4, Autopilot::Ardupilot] {
            let m = landing_target(ap, &sighting(p_cam), Some(&v), 0).unwrap();
            let rel = vehicle_from_target(&m, &v).unwrap();
            // f32 fields: a few micrometres at these ranges
            assert!((rel - truth).norm() < 1e-5, "{ap:?}: {rel} {truth}");
        }
        let mut m = landing_target(Autopilot::Px4, &sighting(p_cam), Some(&v), 0).unwrap();
        m.frame = MavFrame::MAV_FRAME_GLOBAL;
        assert!(vehicle_from_target(&m, &v).is_none());
        m.frame = MavFrame::MAV_FRAME_LOCAL_NED;
        m.position_valid = MavBool::MAV_BOOL_FALSE;
        assert!(vehicle_from_target(&m, &v).is_none());
    }

    #[test]
    fn a_point_behind_the_camera_or_nan_is_not_sent() {
        for p in [
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(f64::NAN, 0.0, 3.0),
        ] {
            assert_eq!(
                landing_target(Autopilot::Ardupilot, &sighting(p), None, 0),
                Err(NotSent::BadGeometry)
            );
        }
    }
}
