//! The measurements detectors hand to the estimators: what was seen, when the frame was exposed
//! (microseconds of the caller's monotonic clock), and how uncertain it is. Frames are those of
//! CONVENTIONS.md.

use crate::frames::Euler;
use nalgebra::Vector3;

/// A runway detector's pose of the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayFix {
    /// Exposure time, microseconds.
    pub capture_us: i64,
    /// The camera's position in the runway frame, metres.
    pub position_m: Vector3<f64>,
    /// One-sigma uncertainty along the runway frame's x, y, z, metres.
    pub sigma_m: Vector3<f64>,
    /// The aircraft's attitude relative to the runway frame (through the camera's mount).
    pub attitude: Euler,
    /// From a detection afresh, not from tracking the last one.
    pub fresh: bool,
}

/// A horizon's roll and pitch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonFix {
    /// Exposure time, microseconds.
    pub capture_us: i64,
    /// Roll, radians.
    pub roll: f64,
    /// Pitch, radians.
    pub pitch: f64,
}

/// A landing marker's fix: the vehicle's position relative to the landing point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetFix {
    /// Exposure time, microseconds.
    pub capture_us: i64,
    /// Vehicle minus landing point, NED, metres.
    pub relative_ned_m: Vector3<f64>,
    /// Standard deviation of each axis, metres.
    pub sigma_m: f64,
}
