//! alight's state estimators: vision fixes fused at their capture time with the vehicle's own
//! sensors. The same code runs in simulation and in flight: it takes readings (the detector's
//! fixes with their covariance, the accelerometers, the autopilot's velocity), never the truth,
//! and time comes in with the data as monotonic microseconds.
//!
//! - [`vtol`]: the position relative to a landing marker (per-axis Kalman filter on position,
//!   velocity and accelerometer bias, with delayed fixes fused against the state at exposure).
//!
//! The fixed-wing runway-relative estimator is still `alight-sim::vision_nav`, where it renders
//! its own frames; moving it here is open work.
#![deny(missing_docs)]

pub mod vtol;
