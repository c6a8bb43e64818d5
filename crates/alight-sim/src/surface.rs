//! What covers the ground: sea, land, an airfield with a marked runway, a landing pad.
//!
//! Every material is painted by the horizontal position `(north, east)` of the surface point in
//! metres; textures are filtered by the sample's footprint so far ground averages instead of
//! aliasing. With `texture` off (test scenes) every region is flat, so edges can be located exactly.

use crate::marker::Marker;
use crate::noise::{cell_value, fbm_filtered, Lattice};
use serde::Serialize;

/// Sea surface.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sea {
    /// Radiance looking steeply down (0..1).
    pub near: f32,
    /// Radiance at grazing angles, toward the horizon (0..1).
    pub far: f32,
    /// Contrast of the waves (0..1 of the radiance).
    pub wave_contrast: f32,
    /// Wavelength of the waves, metres.
    pub wavelength_m: f64,
    /// Sun glint: azimuth (radians from north) and strength (0 = none).
    pub glint_azimuth_rad: f64,
    /// Strength of the glint (0..1).
    pub glint: f32,
}

/// Land: fields of varying brightness with fine texture.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Land {
    /// Mean radiance (0..1).
    pub mean: f32,
    /// Spread of field brightness (0..1).
    pub field_contrast: f32,
    /// Size of a field, metres.
    pub field_m: f64,
    /// Contrast of the fine texture (0..1).
    pub texture_contrast: f32,
}

/// A runway with standard markings, in the runway frame (x along the landing direction from the
/// threshold centre, y to the right), which the world frame equals in runway scenes.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Runway {
    /// Width, metres.
    pub width_m: f64,
    /// Length, metres.
    pub length_m: f64,
    /// Pavement radiance.
    pub asphalt: f32,
    /// Paint radiance.
    pub paint: f32,
}

impl Runway {
    /// Radiance at runway-frame `(x, y)` metres; `None` off the pavement.
    pub fn paint_at(&self, x: f64, y: f64) -> Option<f32> {
        let (w2, l) = (self.width_m / 2.0, self.length_m);
        if !(0.0..=l).contains(&x) || y.abs() > w2 {
            return None;
        }
        let ay = y.abs();
        let paint = Some(self.paint);
        // side stripes, 0.9 m, along both edges
        if ay >= w2 - 0.9 {
            return paint;
        }
        // threshold bars: 30 m long from 6 m in, bars 1.8 m wide with 1.8 m gaps, centre gap 3.6 m
        if (6.0..36.0).contains(&x) {
            let from_centre = ay - 1.8;
            if from_centre >= 0.0 && ay <= w2 - 3.0 && (from_centre / 1.8).floor() as i64 % 2 == 0 {
                return paint;
            }
        }
        // aiming point: two 45 m x 6 m blocks from 300 m, inner edges 6 m from the centreline
        if (300.0..345.0).contains(&x) && (6.0..12.0).contains(&ay) && l > 800.0 {
            return paint;
        }
        // centreline: 30 m dashes, 20 m gaps, 0.9 m wide, from 60 m to 60 m before the end
        if ay <= 0.45 && x >= 60.0 && x <= l - 60.0 && ((x - 60.0) % 50.0) < 30.0 {
            return paint;
        }
        Some(self.asphalt)
    }
}

/// What covers the ground.
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ground {
    /// Open sea.
    Sea(Sea),
    /// Open land.
    Land(Land),
    /// Land with a runway.
    Airfield {
        /// The grass and fields around.
        land: Land,
        /// The runway.
        runway: Runway,
    },
    /// Land with a dark square pad and markers on it (landing target scenes).
    Pad {
        /// Ground around the pad.
        land: Land,
        /// Pad centre (north, east), metres.
        center_ne_m: [f64; 2],
        /// Half side of the pad, metres.
        half_side_m: f64,
        /// Pad orientation, radians from north.
        yaw_rad: f64,
        /// Pad radiance.
        radiance: f32,
        /// Markers painted on the pad and around it.
        markers: Vec<Marker>,
    },
}

/// Geometry of one surface sample, for filtering and the sea's angle dependence.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceSample {
    /// North, metres.
    pub north: f64,
    /// East, metres.
    pub east: f64,
    /// Range from the camera, metres.
    pub range_m: f64,
    /// Sine of the grazing angle between the ray and the surface.
    pub sin_grazing: f64,
    /// The ray's horizontal direction (north, east; not normalised): its azimuth, taken only
    /// where a material needs it (an arctangent per pixel is a tenth of a frame's time).
    pub dir_ne: [f64; 2],
    /// Size of the sample's footprint on the surface, metres.
    pub footprint_m: f64,
}

/// How a world's textures are painted: its seed, whether textures are on, and what follows
/// from the seed once per frame rather than per ray.
#[derive(Clone, Copy, Debug)]
pub struct Paint {
    /// Texture seed.
    pub seed: u32,
    /// Textures on (off: flat regions).
    pub texture: bool,
    /// Sine and cosine of the fields' grid angle.
    field_axes: (f64, f64),
}

impl Paint {
    /// The painting of seed `seed`.
    pub fn new(seed: u32, texture: bool) -> Paint {
        let angle = (seed % 6283) as f64 / 1000.0;
        Paint {
            seed,
            texture,
            field_axes: angle.sin_cos(),
        }
    }
}

fn land_radiance(l: &Land, s: &SurfaceSample, paint: &Paint, lattice: &mut Lattice) -> f32 {
    let (seed, texture) = (paint.seed, paint.texture);
    if !texture {
        return l.mean;
    }
    // Fields: a brightness per cell of a grid turned by a per-scene angle and warped by
    // low-frequency noise, so boundaries wander like hedges rather than a chessboard; cells fade
    // to the mean when they shrink below the footprint.
    let resolve = (1.0 - s.footprint_m / l.field_m).clamp(0.0, 1.0) as f32;
    let cell = if resolve > 0.0 {
        let (sn, cs) = paint.field_axes;
        let (a, b) = (cs * s.north + sn * s.east, -sn * s.north + cs * s.east);
        let big = 4.0 * l.field_m;
        let warp = l.field_m
            * (fbm_filtered(
                lattice,
                seed ^ 0x99,
                a / big,
                b / big,
                3,
                0.5,
                s.footprint_m / big,
            ) as f64
                - 0.5);
        let (fx, fy) = ((a + warp) / l.field_m, (b - 0.7 * warp) / (l.field_m * 1.7));
        cell_value(seed, fx.floor() as i32, fy.floor() as i32) - 0.5
    } else {
        0.0
    };
    let fine = fbm_filtered(
        lattice,
        seed ^ 0x55,
        s.north / 3.0,
        s.east / 3.0,
        5,
        0.55,
        s.footprint_m / 3.0,
    ) - 0.5;
    l.mean * (1.0 + l.field_contrast * cell * resolve * 2.0 + l.texture_contrast * fine * 2.0)
}

/// A paved surface's grain: `radiance` modulated by filtered noise of cell `scale_m` and relative
/// `amount` (flat when textures are off).
fn grain(
    lattice: &mut Lattice,
    radiance: f32,
    s: &SurfaceSample,
    seed: u32,
    scale_m: f64,
    amount: f32,
    texture: bool,
) -> f32 {
    if !texture {
        return radiance;
    }
    let n = fbm_filtered(
        lattice,
        seed,
        s.north / scale_m,
        s.east / scale_m,
        4,
        0.5,
        s.footprint_m / scale_m,
    ) - 0.5;
    radiance * (1.0 + amount * n)
}

impl Ground {
    /// Radiance of a surface sample before haze; `lattice` caches the textures' noise cells.
    pub fn radiance(&self, s: &SurfaceSample, paint: &Paint, lattice: &mut Lattice) -> f32 {
        let (seed, texture) = (paint.seed, paint.texture);
        match self {
            Ground::Sea(sea) => {
                // brighter toward grazing angles: the sea reflects more of the sky there
                let k = (-(s.sin_grazing.asin() / 0.04)).exp() as f32;
                let mut r = sea.near + (sea.far - sea.near) * k;
                if texture {
                    let wl = sea.wavelength_m;
                    let w = fbm_filtered(
                        lattice,
                        seed,
                        s.north / wl,
                        s.east / (wl * 0.6),
                        5,
                        0.6,
                        s.footprint_m / wl,
                    ) - 0.5;
                    r *= 1.0 + 2.0 * sea.wave_contrast * w;
                    if sea.glint > 0.0 {
                        let azimuth = s.dir_ne[1].atan2(s.dir_ne[0]);
                        let da = crate::silhouette::wrap_pi(azimuth - sea.glint_azimuth_rad).abs();
                        if da < 0.25 {
                            let n = fbm_filtered(
                                lattice,
                                seed ^ 0xA5,
                                s.north / (wl * 0.5),
                                s.east / (wl * 0.3),
                                3,
                                0.5,
                                s.footprint_m / (wl * 0.5),
                            );
                            let spark = ((n - 0.62) / 0.2).clamp(0.0, 1.0).powi(2);
                            r += sea.glint * spark * (1.0 - da / 0.25) as f32;
                        }
                    }
                }
                r
            }
            Ground::Land(l) => land_radiance(l, s, paint, lattice),
            Ground::Airfield { land, runway } => match runway.paint_at(s.north, s.east) {
                Some(p) => grain(lattice, p, s, seed ^ 0x77, 0.7, 0.12, texture),
                None => land_radiance(land, s, paint, lattice),
            },
            Ground::Pad {
                land,
                center_ne_m,
                half_side_m,
                yaw_rad,
                radiance,
                markers,
            } => {
                for m in markers {
                    if m.contains(s.north, s.east) {
                        return m.radiance;
                    }
                }
                let (sn, cs) = yaw_rad.sin_cos();
                let (dn, de) = (s.north - center_ne_m[0], s.east - center_ne_m[1]);
                let (px, py) = (cs * dn + sn * de, -sn * dn + cs * de);
                if px.abs() <= *half_side_m && py.abs() <= *half_side_m {
                    grain(lattice, *radiance, s, seed ^ 0x33, 0.2, 0.25, texture)
                } else {
                    land_radiance(land, s, paint, lattice)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runway_markings_are_where_the_standard_puts_them() {
        let r = Runway {
            width_m: 30.0,
            length_m: 1000.0,
            asphalt: 0.2,
            paint: 0.9,
        };
        assert_eq!(r.paint_at(-0.1, 0.0), None, "grass before the threshold");
        assert_eq!(
            r.paint_at(0.1, 0.0),
            Some(0.2),
            "pavement from the threshold"
        );
        assert_eq!(r.paint_at(100.0, 14.8), Some(0.9), "edge stripe");
        assert_eq!(r.paint_at(100.0, 15.1), None, "grass beyond the edge");
        assert_eq!(r.paint_at(20.0, 2.5), Some(0.9), "threshold bar");
        assert_eq!(r.paint_at(20.0, 4.2), Some(0.2), "gap between bars");
        assert_eq!(r.paint_at(70.0, 0.0), Some(0.9), "centreline dash");
        assert_eq!(r.paint_at(95.0, 0.0), Some(0.2), "centreline gap");
        assert_eq!(r.paint_at(320.0, -8.0), Some(0.9), "aiming point");
    }
}
