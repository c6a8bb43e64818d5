//! A scene: a spherical earth covered by a [`Ground`], a [`Sky`], standing [`Silhouette`]s and
//! haze, and the ray query that renders it.
//!
//! World frame: NED with its origin on the surface at the scene origin; the earth is a sphere of
//! radius [`EARTH_RADIUS_M`] centred at `(0, 0, R)`. Ground materials are painted by the
//! horizontal position of the surface point, so a scene frame (runway, target) is the tangent plane
//! at the origin and a painted point at horizontal distance `d` lies `d^2 / 2R` below it (0.18 m at
//! 1.5 km, 2e-6 m at 2 m): truth is projected from the painted points themselves.

use crate::noise::Lattice;
use crate::silhouette::Silhouette;
use crate::sky::Sky;
use crate::surface::{Ground, Paint, SurfaceSample};
use alight_geometry::frames::EARTH_RADIUS_M;
use nalgebra::Vector3;
use serde::Serialize;

/// Haze: the ground fades toward `radiance` with distance.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Haze {
    /// Distance at which contrast falls to 1/e, metres.
    pub visibility_m: f64,
    /// Radiance the haze tends to (usually the sky at the horizon).
    pub radiance: f32,
}

/// What a frame's rays share: the camera's position, its height above the surface, and how
/// the world's textures are painted.
#[derive(Clone, Copy, Debug)]
pub struct Eye {
    /// Camera centre, world frame, metres.
    pub origin: Vector3<f64>,
    /// Its height above the surface below it, metres.
    pub height_m: f64,
    /// The textures' painting.
    pub paint: Paint,
}

/// Everything a camera can see.
#[derive(Clone, Debug, Serialize)]
pub struct World {
    /// The sky.
    pub sky: Sky,
    /// The ground cover.
    pub ground: Ground,
    /// Standing occluders (horizon scenes), placed relative to the camera's foot point.
    pub silhouettes: Vec<Silhouette>,
    /// Haze.
    pub haze: Haze,
    /// Textures on (off gives flat regions, for exact edge tests).
    pub texture: bool,
    /// Texture seed.
    pub seed: u32,
}

/// The point below horizontal position `(north, east)` on the sphere, world frame, metres.
pub fn surface_point(north: f64, east: f64) -> Vector3<f64> {
    let d2 = north * north + east * east;
    let r = EARTH_RADIUS_M;
    // R - sqrt(R^2 - d^2), written to keep precision for small d
    Vector3::new(north, east, d2 / (r + (r * r - d2).max(0.0).sqrt()))
}

/// Distance along `dir` (unit) from `origin` to the sphere, if the ray meets it.
pub fn ray_sphere(origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
    let r = EARTH_RADIUS_M;
    let o = Vector3::new(origin.x, origin.y, origin.z - r);
    let b = o.dot(dir);
    // |o|^2 - R^2 expanded so that the large terms cancel exactly
    let c = origin.x * origin.x + origin.y * origin.y + origin.z * origin.z - 2.0 * origin.z * r;
    if c <= 0.0 {
        return Some(0.0); // at or below the surface
    }
    let disc = b * b - c;
    if disc < 0.0 || b >= 0.0 {
        return None;
    }
    Some(c / (-b + disc.sqrt()))
}

impl World {
    /// Height of a camera at `origin` above the surface below it, metres.
    pub fn height_above_surface(origin: &Vector3<f64>) -> f64 {
        surface_point(origin.x, origin.y).z - origin.z
    }

    /// The viewpoint of a camera at `origin` (computed once per frame by the renderer).
    pub fn eye(&self, origin: &Vector3<f64>) -> Eye {
        Eye {
            origin: *origin,
            height_m: World::height_above_surface(origin),
            paint: Paint::new(self.seed, self.texture),
        }
    }

    /// Radiance seen along the unit ray `dir` from `origin`; `pixel_angle` is the angular size of
    /// one sample, radians.
    pub fn radiance(&self, origin: &Vector3<f64>, dir: &Vector3<f64>, pixel_angle: f64) -> f32 {
        self.radiance_from(&self.eye(origin), dir, pixel_angle, &mut Lattice::default())
    }

    /// [`World::radiance`] from a viewpoint `eye` of this world; `lattice` caches texture noise
    /// between the rays of one renderer (a row of pixels shares most of its cells).
    pub fn radiance_from(
        &self,
        eye: &Eye,
        dir: &Vector3<f64>,
        pixel_angle: f64,
        lattice: &mut Lattice,
    ) -> f32 {
        let (origin, height, paint) = (&eye.origin, eye.height_m, &eye.paint);
        let hit = ray_sphere(origin, dir);
        // nearest standing object in front of the surface hit
        let mut best: Option<(f64, f32, f32)> = None; // (range, radiance, opacity)
        for s in &self.silhouettes {
            let Some((t, above_surface, top)) = s.hit(dir, height) else {
                continue;
            };
            if hit.is_some_and(|h| h < t) || best.is_some_and(|b| b.0 < t) {
                continue;
            }
            let shade = if self.texture {
                let n = crate::noise::fbm(
                    s.seed ^ 0x1234,
                    dir.y.atan2(dir.x) * 900.0,
                    above_surface / 6.0,
                    3,
                    0.5,
                ) - 0.5;
                s.radiance * (1.0 + 0.3 * n)
            } else {
                s.radiance
            };
            best = Some((t, shade, s.opacity(above_surface, top)));
        }
        let behind = match hit {
            Some(t) => {
                let p = origin + dir * t;
                // the surface normal is the hit's offset from the earth's centre over R
                let normal = Vector3::new(p.x, p.y, p.z - EARTH_RADIUS_M) / EARTH_RADIUS_M;
                let sin_grazing = (-dir.dot(&normal)).clamp(1e-6, 1.0);
                let sample = SurfaceSample {
                    north: p.x,
                    east: p.y,
                    range_m: t,
                    sin_grazing,
                    dir_ne: [dir.x, dir.y],
                    footprint_m: t * pixel_angle / sin_grazing.max(0.02),
                };
                let r = self.ground.radiance(&sample, paint, lattice);
                self.hazed(r, t)
            }
            None if self.texture => self.sky.radiance(lattice, origin, dir, height, pixel_angle),
            None => Sky {
                clouds: None,
                ..self.sky
            }
            .radiance(lattice, origin, dir, height, pixel_angle),
        };
        match best {
            Some((t, r, a)) => {
                let front = self.hazed(r, t);
                behind + (front - behind) * a
            }
            None => behind,
        }
    }

    fn hazed(&self, r: f32, range_m: f64) -> f32 {
        let f = (-(range_m / self.haze.visibility_m) as f32).exp();
        self.haze.radiance + (r - self.haze.radiance) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_geometry::frames::dip_angle;

    #[test]
    fn ray_sphere_finds_the_horizon_distance() {
        let h = 20.0;
        let o = Vector3::new(0.0, 0.0, -h);
        // straight down hits at h
        assert!((ray_sphere(&o, &Vector3::new(0.0, 0.0, 1.0)).unwrap() - h).abs() < 1e-6);
        // a ray just below the dip hits near the horizon distance sqrt(2Rh); just above misses
        let d = dip_angle(h);
        let below = Vector3::new((d + 1e-8).cos(), 0.0, (d + 1e-8).sin());
        let above = Vector3::new((d - 1e-8).cos(), 0.0, (d - 1e-8).sin());
        let t = ray_sphere(&o, &below).unwrap();
        let horizon = (h * (2.0 * EARTH_RADIUS_M + h)).sqrt();
        assert!((t - horizon).abs() / horizon < 0.02, "{t} vs {horizon}");
        assert!(ray_sphere(&o, &above).is_none());
        // the hit is on the sphere
        let p = o + below * t;
        assert!(
            ((p - Vector3::new(0.0, 0.0, EARTH_RADIUS_M)).norm() - EARTH_RADIUS_M).abs() < 1e-4
        );
    }

    #[test]
    fn surface_point_is_on_the_sphere() {
        for &(n, e) in &[(0.0, 0.0), (1500.0, -30.0), (2.0, 1.0)] {
            let p = surface_point(n, e);
            let r = (p - Vector3::new(0.0, 0.0, EARTH_RADIUS_M)).norm();
            assert!((r - EARTH_RADIUS_M).abs() < 1e-6);
        }
        assert!((surface_point(1500.0, 0.0).z - 0.1766).abs() < 1e-3);
    }
}
