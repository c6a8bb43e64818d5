//! Scene rendering for alight: physically placed horizon, runway and landing-target scenes with
//! exact truth, for testing every detector against a known pose.
//!
//! A [`world::World`] (spherical earth, ground cover, sky, occluders, haze) is ray cast through
//! an [`alight_geometry::Camera`] with box-filtered supersampling ([`render`]), then passed through
//! a sensor model ([`sensor`]). [`scenario`] draws whole scenes from a seed and returns the frame
//! with its truth record ([`truth`]); a scene is a pure function of its options, seed and index.
//! [`fixed_wing`] is the aircraft (a 6-DOF rigid body with the Aerosonde's published data) and
//! [`wind`] the air it flies in (steady wind and Dryden turbulence); [`multirotor`] is the
//! quadrotor of the VTOL landing and [`vtol`] that landing's loop.
#![deny(missing_docs)]

pub mod fixed_wing;
pub mod flightgear;
pub mod jsbsim;
pub mod landing;
pub mod marker;
pub mod multirotor;
pub mod noise;
pub mod render;
pub mod rk4;
pub mod scenario;
pub mod sensor;
pub mod silhouette;
pub mod sky;
pub mod surface;
pub mod truth;
pub mod vision_nav;
pub mod vtol;
pub mod wind;
pub mod world;

/// A simulated time, seconds, in the estimators' microseconds (their fixes' `capture_us`).
pub fn micros(t_s: f64) -> i64 {
    (t_s * 1e6).round() as i64
}

/// What went wrong while making a scene.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Options or buffers that cannot be used.
    #[error("invalid scene option: {reason}")]
    Invalid {
        /// Why.
        reason: String,
    },
    /// A flight in real time (over a link) fell behind the wall clock by more than it allows:
    /// the machine was too busy, not the flight at fault, so the run can be flown again.
    #[error("the simulation fell {lag_s:.1} s behind real time at {at_s:.1} s: the machine is too busy for the link's flights (fewer --jobs)")]
    BehindRealTime {
        /// How far behind, seconds.
        lag_s: f64,
        /// Simulated time when it was found, seconds.
        at_s: f64,
    },
    /// The flight model in another process (JSBSim) failed or could not be started.
    #[error("{reason}")]
    FlightModel {
        /// What happened, naming the model.
        reason: String,
    },
    /// The link to the process beside the simulation failed (it exited, or stopped reading).
    #[error("the link: {reason}")]
    Link {
        /// What happened.
        reason: String,
    },
    /// The JPEG round trip of the sensor model failed.
    #[error("JPEG compression failed: {reason}")]
    Encode {
        /// The encoder's message.
        reason: String,
    },
}
