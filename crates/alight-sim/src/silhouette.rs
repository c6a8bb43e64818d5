//! Objects standing on the surface at a fixed range from the camera: islands, a coast with
//! buildings, boats, banks of low cloud. Each is a profile of heights over an azimuth span at one
//! horizontal distance, which is all a distant occluder of the horizon needs; the earth's drop
//! at that distance is applied, so a remote island sinks below the horizon as it should.

use crate::noise::{cell_value, fbm};
use serde::Serialize;

/// Profile of heights across the azimuth span.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// A rounded hill with a rough top (islands, coast).
    Dome,
    /// Flat-topped blocks of varying height (buildings on a coast).
    Blocks,
    /// A hull with a superstructure (boats).
    Boat,
    /// A soft-topped bank (low cloud, fog bank); semi-transparent near its top.
    Bank,
}

/// A standing occluder.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Silhouette {
    /// What kind of object.
    pub profile: Profile,
    /// Azimuth of its centre, radians from north.
    pub azimuth_rad: f64,
    /// Half its azimuth span, radians.
    pub half_width_rad: f64,
    /// Horizontal distance from the camera, metres.
    pub distance_m: f64,
    /// Greatest height above the surface, metres.
    pub height_m: f64,
    /// Radiance (0..1).
    pub radiance: f32,
    /// Texture seed.
    pub seed: u32,
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI {
        t - std::f64::consts::TAU
    } else {
        t
    }
}

impl Silhouette {
    /// Height of the top at `azimuth`, metres; `None` outside the span.
    pub fn top_at(&self, azimuth: f64) -> Option<f64> {
        let u = wrap_pi(azimuth - self.azimuth_rad) / self.half_width_rad;
        if u.abs() >= 1.0 {
            return None;
        }
        let s = self.seed;
        let h = match self.profile {
            Profile::Dome => {
                let base = (1.0 - u * u).sqrt();
                let rough = 0.75 + 0.5 * fbm(s, u * 6.0, 0.5, 4, 0.5) as f64;
                base * rough
            }
            Profile::Blocks => {
                let cell = ((u + 1.0) * 9.0).floor() as i32;
                0.3 + 0.7 * cell_value(s, cell, 0) as f64
            }
            Profile::Boat => {
                let hull = if u.abs() < 0.95 { 0.45 } else { 0.0 };
                let cabin = if (-0.45..0.15).contains(&u) { 1.0 } else { 0.0 };
                f64::max(hull, cabin)
            }
            Profile::Bank => {
                let base = (1.0 - u * u).sqrt().sqrt();
                base * (0.6 + 0.6 * fbm(s, u * 4.0, 1.5, 4, 0.55) as f64)
            }
        };
        (h > 0.0).then_some(h * self.height_m)
    }

    /// Where a ray from a camera `height_m` above the surface at the silhouettes' reference point
    /// meets this silhouette: `(range along the ray, height above the surface there, top height)`,
    /// metres; `None` when it passes beside or over it. The earth's drop at the silhouette's
    /// distance is applied.
    pub fn hit(&self, dir: &nalgebra::Vector3<f64>, height_m: f64) -> Option<(f64, f64, f64)> {
        let horiz = (dir.x * dir.x + dir.y * dir.y).sqrt();
        if horiz <= 1e-9 {
            return None;
        }
        let top = self.top_at(dir.y.atan2(dir.x))?;
        let t = self.distance_m / horiz;
        let drop =
            self.distance_m * self.distance_m / (2.0 * alight_geometry::frames::EARTH_RADIUS_M);
        let above = height_m - dir.z * t + drop;
        (above >= 0.0 && above <= top).then_some((t, above, top))
    }

    /// Opacity of the silhouette at relative height `above_surface_m` under the top `top_m`.
    pub fn opacity(&self, above_surface_m: f64, top_m: f64) -> f32 {
        match self.profile {
            Profile::Bank => {
                let soft = 0.35 * top_m;
                (((top_m - above_surface_m) / soft.max(1e-6)).clamp(0.0, 1.0) * 0.92) as f32
            }
            _ => 1.0,
        }
    }
}
