//! alight's state estimators: vision fixes fused at their capture time with the vehicle's own
//! sensors. The same code runs in simulation and in flight: it takes readings (the detector's
//! fixes with their covariance, the accelerometers, the autopilot's velocity), never the truth,
//! and time comes in with the data as monotonic microseconds.
//!
//! - [`runway_nav`]: the fixed wing's state relative to the runway, from runway pose fixes and
//!   horizon fixes at their capture times, the gyros and the autopilot's velocity;
//! - [`vtol`]: the position relative to a landing marker (per-axis Kalman filter on position,
//!   velocity and accelerometer bias, with delayed fixes fused against the state at exposure).
#![deny(missing_docs)]

pub mod runway_nav;
pub mod vtol;

/// What the autopilot knows (estimated, never the truth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Heading relative to the runway axis, radians (positive: nose right).
    pub heading: f64,
    /// Bank, radians (right wing down positive).
    pub bank: f64,
    /// Pitch, radians (nose up positive).
    pub pitch: f64,
    /// Elevation above the threshold, radians.
    pub elevation: f64,
    /// Lateral angle seen from the threshold, radians (positive: right of the centreline).
    pub lateral: f64,
    /// Distance to the threshold along the runway axis, metres (negative past it).
    pub distance_m: f64,
    /// Offset right of the centreline, metres.
    pub lateral_m: f64,
    /// Height above the runway, metres.
    pub height_m: f64,
    /// Vertical speed, m/s (positive climbing).
    pub climb_mps: f64,
    /// Airspeed, m/s.
    pub airspeed: f64,
    /// Body rates (roll, pitch, yaw), rad/s.
    pub rates: [f64; 3],
    /// Seconds since the last position fix (0 for a continuous source).
    pub fix_age_s: f64,
    /// Ground-track angle from north (the runway's direction), radians, when the velocity over
    /// the ground is known.
    pub course: Option<f64>,
    /// Standard deviations of the position (along x, y, z of the runway frame: distance,
    /// lateral offset, height), metres; zero for a source that knows it exactly.
    pub sigma_m: [f64; 3],
}
