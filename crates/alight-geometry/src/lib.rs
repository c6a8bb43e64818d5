//! Geometry for alight: the camera model, rotations and frames of CONVENTIONS.md, image lines,
//! robust line fits and vanishing points. All in `f64`, SI units and radians; pixels where a
//! name says `_px`.
#![deny(missing_docs)]

pub mod attitude;
pub mod camera;
pub mod error;
pub mod fit;
pub mod frames;
pub mod geodesy;
pub mod horizon;
pub mod lens;
pub mod line;
pub mod measurement;
pub mod polygon;
pub mod pose;
pub mod runway;
pub mod stats;
pub mod target;
pub mod vanishing;

pub use camera::{Camera, Distortion};
pub use error::GeometryError;
pub use line::Line2;
