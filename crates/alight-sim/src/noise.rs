//! Seeded procedural noise for textures: hashed lattice value noise and its fractal sum.
//!
//! Pure functions of `(seed, x, y)`: the same seed renders the same texture on any machine.
//! Value noise with a quintic fade, in [0, 1]; `fbm` sums octaves of halving amplitude and
//! normalises back to [0, 1].

#[inline]
fn hash(seed: u32, x: i32, y: i32) -> u32 {
    let mut h = seed ^ (x as u32).wrapping_mul(0x27d4_eb2d) ^ (y as u32).wrapping_mul(0x1656_67b1);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^ (h >> 15)
}

/// Uniform value in [0, 1) for a lattice cell.
#[inline]
pub fn cell_value(seed: u32, x: i32, y: i32) -> f32 {
    (hash(seed, x, y) >> 8) as f32 / (1u32 << 24) as f32
}

#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Smooth value noise in [0, 1] at `(x, y)` (lattice spacing 1).
pub fn value_noise(seed: u32, x: f64, y: f64) -> f32 {
    let (xf, yf) = (x.floor(), y.floor());
    let (xi, yi) = (xf as i32, yf as i32);
    let (tx, ty) = (fade((x - xf) as f32), fade((y - yf) as f32));
    let a = cell_value(seed, xi, yi);
    let b = cell_value(seed, xi + 1, yi);
    let c = cell_value(seed, xi, yi + 1);
    let d = cell_value(seed, xi + 1, yi + 1);
    let top = a + (b - a) * tx;
    let bottom = c + (d - c) * tx;
    top + (bottom - top) * ty
}

/// Fractal sum of `octaves` value-noise layers (frequency x2, amplitude x`gain`), in [0, 1].
pub fn fbm(seed: u32, x: f64, y: f64, octaves: u32, gain: f32) -> f32 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0f32, 1.0f32, 0.0f32, 1.0f64);
    for o in 0..octaves {
        sum += amp * value_noise(seed.wrapping_add(o * 0x9E37), x * f, y * f);
        norm += amp;
        amp *= gain;
        f *= 2.0;
    }
    sum / norm
}

/// Fractal noise whose octaves finer than `footprint` (same units as x, y) fade out, so a texture
/// seen from afar averages to its mean instead of aliasing. Returns a value in [0, 1].
pub fn fbm_filtered(seed: u32, x: f64, y: f64, octaves: u32, gain: f32, footprint: f64) -> f32 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0f32, 1.0f32, 0.0f32, 1.0f64);
    for o in 0..octaves {
        // an octave of period 1/f is resolved while the footprint is below half its period
        let keep = (1.0 - (footprint * f - 0.25) / 0.5).clamp(0.0, 1.0) as f32;
        if keep <= 0.0 {
            // so is every finer one: they add their mean, 0.5 of their amplitudes
            let rest: f32 = (o..octaves).map(|k| gain.powi((k - o) as i32)).sum::<f32>() * amp;
            return (sum + 0.5 * rest) / (norm + rest);
        }
        let v = value_noise(seed.wrapping_add(o * 0x9E37), x * f, y * f);
        sum += amp * (0.5 + keep * (v - 0.5));
        norm += amp;
        amp *= gain;
        f *= 2.0;
    }
    sum / norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_bounded_and_smooth() {
        let a = fbm(7, 3.3, -2.1, 5, 0.5);
        assert_eq!(a, fbm(7, 3.3, -2.1, 5, 0.5));
        assert_ne!(a, fbm(8, 3.3, -2.1, 5, 0.5));
        for i in 0..1000 {
            let v = value_noise(1, i as f64 * 0.37, i as f64 * -0.11);
            assert!((0.0..=1.0).contains(&v));
        }
        // continuity: small steps give small changes
        let d = (value_noise(3, 1.5, 1.5) - value_noise(3, 1.5001, 1.5)).abs();
        assert!(d < 0.01);
        // far-away footprint averages to the mean
        assert!((fbm_filtered(3, 10.2, 4.4, 6, 0.5, 100.0) - 0.5).abs() < 1e-6);
    }
}
