//! The sky: a brightness gradient with elevation and an optional cloud deck.

use crate::noise::{fbm_filtered, Lattice};
use nalgebra::Vector3;
use serde::Serialize;

/// Cloud deck: a fractal layer at a fixed altitude.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Clouds {
    /// Altitude of the deck above the surface, metres.
    pub altitude_m: f64,
    /// Fraction of sky covered, 0..1.
    pub coverage: f32,
    /// Radiance of the clouds (0 black, 1 white).
    pub radiance: f32,
    /// Horizontal size of a cloud cell, metres.
    pub scale_m: f64,
    /// Texture seed.
    pub seed: u32,
}

/// Sky radiance model.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sky {
    /// Radiance at the horizon (0..1).
    pub horizon: f32,
    /// Radiance toward the zenith (0..1).
    pub zenith: f32,
    /// Elevation scale of the gradient, radians.
    pub gradient_rad: f64,
    /// Optional cloud deck.
    pub clouds: Option<Clouds>,
}

impl Sky {
    /// Radiance of a ray `dir` (unit, NED) leaving a camera `height_m` above the surface;
    /// `pixel_angle` is the angular size of a sample, radians (for texture filtering); `lattice`
    /// caches the clouds' noise cells.
    pub fn radiance(
        &self,
        lattice: &mut Lattice,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        height_m: f64,
        pixel_angle: f64,
    ) -> f32 {
        let elev = (-dir.z).asin().max(0.0);
        let t = 1.0 - (-elev / self.gradient_rad).exp();
        let mut r = self.horizon + (self.zenith - self.horizon) * t as f32;
        if let Some(c) = self.clouds {
            if dir.z < -1e-4 {
                let dist = (c.altitude_m - height_m).max(1.0) / -dir.z;
                let (x, y) = (origin.x + dir.x * dist, origin.y + dir.y * dist);
                let footprint = dist * pixel_angle / (-dir.z).max(0.02) / c.scale_m;
                let n = fbm_filtered(
                    lattice,
                    c.seed,
                    x / c.scale_m,
                    y / c.scale_m,
                    5,
                    0.55,
                    footprint,
                );
                // coverage sets the threshold of the noise; the edge is soft over 0.15
                let density = ((n - (1.0 - c.coverage)) / 0.15).clamp(0.0, 1.0);
                // distant clouds fade into the horizon haze
                let fade = (-dist / 60_000.0).exp() as f32;
                r += (c.radiance - r) * density * fade;
            }
        }
        r
    }
}
