//! Guidance and control for alight: a PI element with limits and anti-windup ([`pi`]), and
//! document 000's cascades as an autopilot ([`cascade`]): lateral course -> heading -> bank ->
//! aileron, longitudinal elevation (glide path) -> pitch -> elevator, airspeed -> throttle; and
//! the multirotor cascade and landing guidance of the VTOL landing on the T ([`hover`]).
//! Angles in radians, rates in rad/s, speeds in m/s; surfaces follow the flight model's signs
//! (positive elevator pitches the nose down, positive aileron rolls right).
#![deny(missing_docs)]

pub mod cascade;
pub mod hover;
pub mod pi;

/// Actuator commands: surface deflections (radians) and throttle (0-1).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Controls {
    /// Elevator, radians (positive: trailing edge down, nose-down moment).
    pub elevator: f64,
    /// Aileron, radians (positive: right roll moment).
    pub aileron: f64,
    /// Rudder, radians.
    pub rudder: f64,
    /// Throttle, 0-1.
    pub throttle: f64,
}
