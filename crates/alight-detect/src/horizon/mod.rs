//! Horizon detection: three methods and a tracker.
//!
//! * [`edge`]: document 000's edge-Hough (Canny, edge-strength histogram, Hough, strongest line);
//! * [`prior`]: Kim et al.'s prior band, column derivative-of-Gaussian "horixels", RANSAC, TLS,
//!   with tracking of the inlier columns;
//! * [`region`]: a whole-image search for the line that best splits the frame into two
//!   homogeneous regions (after Ettinger et al.), refined at full resolution to the sky's edge
//!   along profiles across the line, then RANSAC and TLS. The default, and the tracker's
//!   initialiser;
//! * [`knee`]: the end of a thermal sky's ramp on profiles averaged along the line, which the
//!   region method looks for near its line and keeps where there is one.
//!
//! Every result is a [`Horizon`]: the line (CONVENTIONS.md Hesse form, pixels), its covariance,
//! which side the sky is on, a confidence in [0, 1], and the points the fit used.

pub mod edge;
pub mod knee;
pub mod prior;
pub mod profile;
pub mod region;
pub mod tracker;

use alight_geometry::Line2;
use nalgebra::{Matrix2, Point2};

/// Which method produced a horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Edge-Hough (document 000).
    Edge,
    /// Prior band + horixels + RANSAC + TLS (Kim et al.).
    Prior,
    /// Region statistics + sky-edge profiles + RANSAC + TLS.
    Region,
}

impl Method {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Edge => "edge",
            Method::Prior => "prior",
            Method::Region => "region",
        }
    }
}

/// A detected horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct Horizon {
    /// The line, pixels (Hesse form).
    pub line: Line2,
    /// Covariance of `(rho, theta)`, pixels^2, pixel radians, radians^2.
    pub covariance: Matrix2<f64>,
    /// A pixel on the sky side of the line.
    pub sky_point: Point2<f64>,
    /// Confidence in [0, 1].
    pub confidence: f64,
    /// Points the final fit used (inliers), pixels.
    pub inliers: Vec<Point2<f64>>,
    /// Method that found it.
    pub method: Method,
}

impl Horizon {
    /// Unit normal pointing from the line into the sky.
    pub fn sky_normal(&self) -> nalgebra::Vector2<f64> {
        alight_geometry::attitude::toward_sky(&self.line, &self.sky_point)
    }
}
