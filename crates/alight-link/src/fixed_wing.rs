//! The fixed wing beside its autopilot: the runway-relative estimate from the approach's fixes
//! (the same estimator as in simulation), and the messages it gives:
//! - SET_ATTITUDE_TARGET: the cascade's outer loops (bank, pitch, throttle) for an autopilot
//!   flying its own attitude loops (ArduPlane in GUIDED, PX4 in OFFBOARD); the yaw is left as the
//!   autopilot has it and the body rates are ignored;
//! - ODOMETRY: the vision position in the autopilot's local NED frame, for GPS-denied
//!   approaches, when the runway's threshold is known on the earth and the local frame's origin
//!   (GPS_GLOBAL_ORIGIN) has been said.
//!
//! The runway frame (CONVENTIONS.md) is turned into local NED by the runway's true heading and
//! placed by the threshold's position relative to the local origin, on a flat earth at the
//! origin's latitude (over 5 km the earth's curvature drops 2 m: an airfield's own origin keeps
//! it well under that).

use crate::dialect::{
    AttitudeTargetTypemask, MavEstimatorType, MavFrame, ODOMETRY_DATA, SET_ATTITUDE_TARGET_DATA,
};
use alight_control::cascade::{AttitudeTarget, Autopilot, Command};
use alight_detect::approach::{ApproachParams, ApproachVision, NavHint};
use alight_detect::horizon::Horizon;
use alight_detect::runway::{Runway, RunwayParams};
use alight_estimate::runway_nav::{HorizonOutcome, RunwayNav, RunwayNavParams, RunwayState};
use alight_estimate::Estimate;
use alight_geometry::frames::{Euler, EARTH_RADIUS_M};
use alight_geometry::measurement::{HorizonFix, RunwayFix};
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// A point on the earth: latitude and longitude in degrees, altitude above mean sea level in
/// metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
}

impl GeoPoint {
    /// This point in the local NED frame whose origin is `origin`, metres.
    pub fn ned_from(&self, origin: &GeoPoint) -> Vector3<f64> {
        let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        Vector3::new(
            (self.lat_deg - origin.lat_deg) * k,
            (self.lon_deg - origin.lon_deg) * k * origin.lat_deg.to_radians().cos(),
            origin.alt_m - self.alt_m,
        )
    }
}

/// Where the runway frame lies on the earth: its threshold's centre and the landing direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayThreshold {
    /// The threshold's centre.
    pub at: GeoPoint,
    /// The landing direction, degrees true (clockwise from north).
    pub heading_deg: f64,
}

impl RunwayThreshold {
    /// Parses `LAT,LON,ALT_M,HEADING_DEG`.
    ///
    /// # Errors
    /// A message naming the text when it is not four finite numbers in range.
    pub fn parse(s: &str) -> Result<RunwayThreshold, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("{s}: expected LAT,LON,ALT_M,HEADING_DEG"))?;
        match v[..] {
            [lat, lon, alt, hdg]
                if v.iter().all(|x| x.is_finite())
                    && lat.abs() <= 90.0
                    && lon.abs() <= 180.0
                    && (0.0..360.0).contains(&hdg) =>
            {
                Ok(RunwayThreshold {
                    at: GeoPoint {
                        lat_deg: lat,
                        lon_deg: lon,
                        alt_m: alt,
                    },
                    heading_deg: hdg,
                })
            }
            _ => Err(format!(
                "{s}: expected LAT (-90..90), LON (-180..180), ALT_M, HEADING_DEG (0..360)"
            )),
        }
    }

    /// `ned_from_runway`: the runway frame turned by the heading about the vertical.
    pub fn ned_from_runway(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.heading_deg.to_radians())
    }
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f32; 4] {
    [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
}

/// SET_ATTITUDE_TARGET for `target`, holding the autopilot's own `yaw` (radians, NED), stamped
/// `time_boot_ms` (the autopilot's clock when known), addressed to `system`/`component`.
pub fn set_attitude_target(
    target: &AttitudeTarget,
    yaw: f64,
    time_boot_ms: u32,
    system: u8,
    component: u8,
) -> SET_ATTITUDE_TARGET_DATA {
    let q = UnitQuaternion::from_rotation_matrix(
        &Euler {
            roll: target.bank,
            pitch: target.pitch,
            yaw,
        }
        .world_from_body(),
    );
    SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: wxyz(&q),
        body_roll_rate: 0.0,
        body_pitch_rate: 0.0,
        body_yaw_rate: 0.0,
        thrust: target.throttle.clamp(0.0, 1.0) as f32,
        target_system: system,
        target_component: component,
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
            | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
            | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
        thrust_body: [0.0; 3],
    }
}

/// ODOMETRY of the vision estimate in the local NED frame whose origin is `origin`, stamped
/// `time_usec`. The pose covariance's position terms are the estimate's variances; the rest is
/// unknown (NaN in the first element of the velocity covariance, as the message defines).
pub fn odometry(
    state: &RunwayState,
    threshold: &RunwayThreshold,
    origin: &GeoPoint,
    time_usec: u64,
) -> ODOMETRY_DATA {
    let r = threshold.ned_from_runway();
    let p = threshold.at.ned_from(origin) + r * state.position_m;
    let v = r * state.velocity_mps;
    let q = UnitQuaternion::from_rotation_matrix(&r) * state.attitude;
    let mut pose_covariance = [0.0f32; 21];
    // upper triangle, row-major: (0,0) x, (6) y, (11) z; the attitude's unknown
    pose_covariance[0] = state.variance_m2.x as f32;
    pose_covariance[6] = state.variance_m2.y as f32;
    pose_covariance[11] = state.variance_m2.z as f32;
    for i in [15, 18, 20] {
        pose_covariance[i] = f32::NAN;
    }
    let mut velocity_covariance = [0.0f32; 21];
    velocity_covariance[0] = f32::NAN;
    ODOMETRY_DATA {
        time_usec,
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        q: wxyz(&q),
        vx: v.x as f32,
        vy: v.y as f32,
        vz: v.z as f32,
        rollspeed: f32::NAN,
        pitchspeed: f32::NAN,
        yawspeed: f32::NAN,
        pose_covariance,
        velocity_covariance,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        reset_counter: 0,
        estimator_type: MavEstimatorType::MAV_ESTIMATOR_TYPE_VISION,
        quality: -1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_and_the_runway_frame_land_in_local_ned() {
        let origin = GeoPoint {
            lat_deg: 21.3,
            lon_deg: -157.9,
            alt_m: 4.0,
        };
        // a threshold 1 km north and 500 m east of the origin, 2 m lower, landing east
        let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        let th = RunwayThreshold {
            at: GeoPoint {
                lat_deg: 21.3 + 1000.0 / k,
                lon_deg: -157.9 + 500.0 / (k * 21.3f64.to_radians().cos()),
                alt_m: 2.0,
            },
            heading_deg: 90.0,
        };
        let ned = th.at.ned_from(&origin);
        assert!(
            (ned - Vector3::new(1000.0, 500.0, 2.0)).norm() < 1e-6,
            "{ned}"
        );
        // 800 m short of the threshold, 10 m right of the centreline, 40 m up: landing east,
        // that is 800 m west, 10 m south, 40 m above the threshold
        let state = RunwayState {
            position_m: Vector3::new(-800.0, 10.0, -40.0),
            velocity_mps: Vector3::new(25.0, 0.0, 1.3),
            attitude: UnitQuaternion::identity(),
            variance_m2: Vector3::new(400.0, 4.0, 9.0),
        };
        let m = odometry(&state, &th, &origin, 5);
        let p = Vector3::new(m.x as f64, m.y as f64, m.z as f64);
        assert!(
            (p - Vector3::new(990.0, -300.0, -38.0)).norm() < 1e-3,
            "{p}"
        );
        // flying the runway's direction: east at 25 m/s, sinking 1.3 m/s
        assert!((m.vy - 25.0).abs() < 1e-4 && m.vx.abs() < 1e-4 && (m.vz - 1.3).abs() < 1e-4);
        // level on the runway heading: yaw 90 deg
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(m
            .q
            .iter()
            .zip([h, 0.0, 0.0, h])
            .all(|(a, b)| (a - b).abs() < 1e-6));
        assert_eq!(m.pose_covariance[0], 400.0);
        assert_eq!(m.frame_id, MavFrame::MAV_FRAME_LOCAL_NED);
    }

    #[test]
    fn an_attitude_target_is_the_bank_and_pitch_at_the_autopilots_yaw() {
        let t = AttitudeTarget {
            bank: 10f64.to_radians(),
            pitch: 3f64.to_radians(),
            throttle: 1.4,
            decrab_rudder: 0.0,
        };
        let m = set_attitude_target(&t, 1.0, 77, 1, 1);
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            m.q[0] as f64,
            m.q[1] as f64,
            m.q[2] as f64,
            m.q[3] as f64,
        ));
        let e = Euler::from_world_from_body(&q.to_rotation_matrix());
        assert!((e.roll - t.bank).abs() < 1e-6 && (e.pitch - t.pitch).abs() < 1e-6);
        assert!((e.yaw - 1.0).abs() < 1e-6);
        assert_eq!(m.thrust, 1.0, "the throttle is clamped to 0-1");
        assert_eq!(m.type_mask.bits(), 7, "body rates ignored");
    }

    #[test]
    fn a_threshold_is_four_numbers_in_range() {
        assert!(RunwayThreshold::parse("21.3,-157.9,4,260").is_ok());
        for bad in [
            "21.3,-157.9,4",
            "91,0,0,0",
            "0,0,0,360",
            "a,b,c,d",
            "0,0,NaN,0",
        ] {
            assert!(RunwayThreshold::parse(bad).is_err(), "{bad}");
        }
    }
}

/// The longest gap between two rate samples integrated as one step, seconds: across a longer
/// one (a link outage) the rates are unknown, and the estimate coasts on the last attitude rather
/// than on a rate held for seconds.
const MAX_STEP_S: f64 = 0.5;

/// The fixed wing's frame path and estimator, with no I/O: frames go to the approach's
/// detectors, their fixes to the estimator at once (they arrive after their latency already),
/// the autopilot's rates, airspeed and velocity propagate it, and the outer loops give the
/// attitude to fly.
pub struct FixedWingPath {
    vision: ApproachVision,
    nav: RunwayNav,
    control: Option<(Autopilot, Command)>,
    threshold: Option<RunwayThreshold>,
    runway_every: u64,
    frames: u64,
    last_propagated_us: Option<i64>,
    airspeed_mps: f64,
    velocity: Option<Vector3<f64>>,
    estimate: Option<Estimate>,
}

/// What one frame gave the estimator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FixedWingFrame {
    /// The runway's fix, when this frame went to the runway detector and found it.
    pub runway: Option<RunwayFix>,
    /// The horizon's.
    pub horizon: Option<HorizonFix>,
    /// The estimator refused the horizon.
    pub horizon_refused: bool,
    /// The frame went to the runway detector.
    pub runway_frame: bool,
}

impl FixedWingPath {
    /// A path for a forward `camera`: every `runway_every`-th frame to the runway detector, the
    /// rest to the horizon; with `control`, the cascade and the approach it flies; with a
    /// `threshold`, the autopilot's local velocity is used (turned into the runway frame),
    /// otherwise the estimator flies on the airspeed.
    pub fn new(
        camera: Camera,
        runway: RunwayParams,
        nav: RunwayNavParams,
        runway_every: u64,
        control: Option<(Autopilot, Command)>,
        threshold: Option<RunwayThreshold>,
    ) -> Self {
        let nav = RunwayNavParams {
            velocity_sigma_mps: if threshold.is_some() {
                nav.velocity_sigma_mps
            } else {
                0.0
            },
            ..nav
        };
        FixedWingPath {
            vision: ApproachVision::new(ApproachParams::default(), runway, camera),
            nav: RunwayNav::new(nav, camera, runway.model.width_m),
            control,
            threshold,
            runway_every: runway_every.max(1),
            frames: 0,
            last_propagated_us: None,
            airspeed_mps: 0.0,
            velocity: None,
            estimate: None,
        }
    }

    /// The autopilot's airspeed, m/s (VFR_HUD).
    pub fn on_airspeed(&mut self, airspeed_mps: f64) {
        if airspeed_mps.is_finite() {
            self.airspeed_mps = airspeed_mps;
        }
    }

    /// The autopilot's velocity in its local NED frame, m/s (used only with a threshold).
    pub fn on_velocity_ned(&mut self, v: &Vector3<f64>) {
        if let Some(t) = &self.threshold {
            self.velocity = Some(t.ned_from_runway().inverse() * v);
        }
    }

    /// The autopilot's body rates (rad/s) received at `now_us`: the estimate is propagated to
    /// then and kept for fixes captured then.
    pub fn on_rates(&mut self, rates: &Vector3<f64>, now_us: i64) -> Option<Estimate> {
        let dt = self
            .last_propagated_us
            .map_or(0.0, |l| ((now_us - l) as f64 * 1e-6).clamp(0.0, MAX_STEP_S));
        self.last_propagated_us = Some(now_us);
        self.nav
            .propagate(dt, rates, self.airspeed_mps, self.velocity.take());
        self.estimate = self.nav.record(now_us, rates, self.airspeed_mps);
        self.estimate
    }

    /// A frame exposed at `capture_us`.
    pub fn on_frame(&mut self, frame: &GrayImage, capture_us: i64) -> FixedWingFrame {
        let hint = NavHint {
            has_estimate: self.nav.has_estimate(),
            refusals: self.nav.refusals(),
            threshold_in_view: self.nav.threshold_in_view(),
            height_m: self.nav.height_m(),
        };
        let runway_due = self.frames.is_multiple_of(self.runway_every);
        self.frames += 1;
        let mut out = FixedWingFrame {
            runway_frame: runway_due,
            ..FixedWingFrame::default()
        };
        if runway_due {
            let r = self.vision.runway_frame(frame, capture_us, &hint);
            out.runway = r.runway;
            out.horizon = r.horizon;
        } else {
            out.horizon = self.vision.horizon_frame(frame, capture_us, &hint);
        }
        if let Some(f) = &out.runway {
            self.nav.take_runway(f);
        }
        if let Some(f) = &out.horizon {
            if self.nav.take_horizon(f) == HorizonOutcome::Refused {
                self.vision.horizon_refused();
                out.horizon_refused = true;
            }
        }
        out
    }

    /// The last estimate (at the last rates).
    pub fn estimate(&self) -> Option<&Estimate> {
        self.estimate.as_ref()
    }

    /// The estimate's state in the runway frame.
    pub fn state(&self) -> Option<RunwayState> {
        self.nav.state()
    }

    /// The attitude to fly for the next `dt_s`, when there is control and an estimate.
    pub fn control(&mut self, dt_s: f64) -> Option<AttitudeTarget> {
        let e = self.estimate?;
        let (autopilot, command) = self.control.as_mut()?;
        Some(autopilot.targets(&e, command, dt_s))
    }

    /// What the detectors found on the last frame: the horizon and the runway.
    pub fn seen(&self) -> (Option<&Horizon>, Option<&Runway>) {
        self.vision.seen()
    }

    /// Abandons the approach now (an operator's go-around): the climb-out is flown.
    pub fn go_around(&mut self) {
        if let Some((a, _)) = self.control.as_mut() {
            a.go_around();
        }
    }

    /// The cascade has abandoned the approach.
    pub fn going_around(&self) -> bool {
        self.control.as_ref().is_some_and(|(a, _)| a.going_around())
    }
}
