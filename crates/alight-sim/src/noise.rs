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
    value_noise_with(seed, x, y, cell_corners)
}

/// The values at the corners `(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)` of a cell.
#[inline]
fn cell_corners(seed: u32, x: i32, y: i32) -> [f32; 4] {
    [
        cell_value(seed, x, y),
        cell_value(seed, x + 1, y),
        cell_value(seed, x, y + 1),
        cell_value(seed, x + 1, y + 1),
    ]
}

/// Value noise whose cell corner values (in the order of [`cell_corners`]) come from
/// `corners`.
#[inline(always)]
fn value_noise_with(
    seed: u32,
    x: f64,
    y: f64,
    corners: impl FnOnce(u32, i32, i32) -> [f32; 4],
) -> f32 {
    let (xf, yf) = (x.floor(), y.floor());
    let (xi, yi) = (xf as i32, yf as i32);
    let (tx, ty) = (fade((x - xf) as f32), fade((y - yf) as f32));
    let [a, b, c, d] = corners(seed, xi, yi);
    let top = a + (b - a) * tx;
    let bottom = c + (d - c) * tx;
    top + (bottom - top) * ty
}

/// The corner values of lattice cells recently visited, so that rays falling in the cell of an
/// earlier ray skip its four hashes (most of value noise's cost). Neighbouring pixels of a row
/// mostly share cells: every octave a filtered sum evaluates is at least about a pixel's
/// footprint across. A cache only: values are those computed without it, bit for bit.
#[derive(Clone, Debug)]
pub struct Lattice {
    slots: [Slot; LATTICE_SLOTS],
    /// Memo of [`tail_weight`] by `(gain's bits, octaves)`: a filtered sum ending early adds
    /// it, and its powers were a twentieth of a frame.
    tails: [Option<(u32, u32, f32)>; TAIL_SLOTS],
}

const LATTICE_SLOTS: usize = 64;
const TAIL_SLOTS: usize = 16;

/// `1 + gain + gain^2 + ...`, `octaves` terms: the weight of the octaves a filtered sum leaves
/// out, relative to the first of them.
fn tail_weight(gain: f32, octaves: u32) -> f32 {
    (0..octaves).map(|k| gain.powi(k as i32)).sum()
}

#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    filled: bool,
    seed: u32,
    x: i32,
    y: i32,
    corners: [f32; 4],
}

impl Default for Lattice {
    fn default() -> Self {
        Lattice {
            slots: [Slot::default(); LATTICE_SLOTS],
            tails: [None; TAIL_SLOTS],
        }
    }
}

impl Lattice {
    /// [`cell_corners`], from the cache when the cell is in it.
    #[inline]
    fn corners(&mut self, seed: u32, x: i32, y: i32) -> [f32; 4] {
        // direct-mapped on cheap bits: the octaves and channels of one ray land apart because
        // their seeds differ in the low bits, and so do a row's successive cells
        let k = (seed ^ (x as u32) ^ ((y as u32) << 3)) as usize % LATTICE_SLOTS;
        let slot = &mut self.slots[k];
        if !(slot.filled && slot.seed == seed && slot.x == x && slot.y == y) {
            *slot = Slot {
                filled: true,
                seed,
                x,
                y,
                corners: cell_corners(seed, x, y),
            };
        }
        slot.corners
    }

    /// [`tail_weight`], from the memo when it is there.
    #[inline]
    fn tail(&mut self, gain: f32, octaves: u32) -> f32 {
        let bits = gain.to_bits();
        let slot = &mut self.tails[(bits ^ octaves) as usize % TAIL_SLOTS];
        match *slot {
            Some((b, o, w)) if b == bits && o == octaves => w,
            _ => {
                let w = tail_weight(gain, octaves);
                *slot = Some((bits, octaves, w));
                w
            }
        }
    }
}

/// [`value_noise`] through the cache `lattice`.
#[inline]
pub fn value_noise_in(lattice: &mut Lattice, seed: u32, x: f64, y: f64) -> f32 {
    value_noise_with(seed, x, y, |seed, x, y| lattice.corners(seed, x, y))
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
/// `lattice` caches the cells' corner values between calls (any one cache, any seeds).
pub fn fbm_filtered(
    lattice: &mut Lattice,
    seed: u32,
    x: f64,
    y: f64,
    octaves: u32,
    gain: f32,
    footprint: f64,
) -> f32 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0f32, 1.0f32, 0.0f32, 1.0f64);
    for o in 0..octaves {
        // an octave of period 1/f is resolved while the footprint is below half its period
        let keep = (1.0 - (footprint * f - 0.25) / 0.5).clamp(0.0, 1.0) as f32;
        if keep <= 0.0 {
            // so is every finer one: they add their mean, 0.5 of their amplitudes
            let rest = lattice.tail(gain, octaves - o) * amp;
            return (sum + 0.5 * rest) / (norm + rest);
        }
        let v = value_noise_in(lattice, seed.wrapping_add(o * 0x9E37), x * f, y * f);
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
        assert!(
            (fbm_filtered(&mut Lattice::default(), 3, 10.2, 4.4, 6, 0.5, 100.0) - 0.5).abs() < 1e-6
        );
    }

    #[test]
    fn the_lattice_cache_changes_no_value() {
        // one cache shared by interleaved channels and octaves, over many cells, some revisited
        let mut lattice = Lattice::default();
        for i in 0..5000 {
            let (x, y) = ((i as f64 * 0.137).sin() * 40.0, i as f64 * 0.011 - 20.0);
            // against the uncached noise, which hashes every corner
            for seed in [7u32, 7 ^ 0x55] {
                let cached = value_noise_in(&mut lattice, seed, x, y);
                assert_eq!(cached.to_bits(), value_noise(seed, x, y).to_bits());
            }
            for (seed, fp) in [(7u32, 0.01), (7 ^ 0x55, 0.3), (1 << 20, 0.001)] {
                let cached = fbm_filtered(&mut lattice, seed, x, y, 5, 0.55, fp);
                let fresh = fbm_filtered(&mut Lattice::default(), seed, x, y, 5, 0.55, fp);
                assert_eq!(cached.to_bits(), fresh.to_bits());
            }
        }
    }
}
