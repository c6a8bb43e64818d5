//! The sensor and optics between radiance and pixels: vignetting, glare, blur, noise, quantisation,
//! JPEG compression. Each effect is optional and seeded.

use crate::SimError;
use alight_image::gaussian::{GaussianParams, Separable};
use alight_image::{GrayF32, GrayImage};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::ops::Range;

/// A bright flare added to the radiance (sun glare, a reflection), Gaussian in shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Glare {
    /// Centre, pixels.
    pub center_px: [f64; 2],
    /// Standard deviation, pixels.
    pub radius_px: f64,
    /// Peak added radiance (1 = full white).
    pub strength: f32,
}

/// Sensor settings; radiance 1.0 maps to `gain` gray levels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorParams {
    /// Gray levels per unit radiance.
    pub gain: f32,
    /// Darkening at the image corners, fraction (0 none; falls off with the square of the radius).
    pub vignetting: f32,
    /// Optical blur, standard deviation in pixels (0 none).
    pub blur_sigma_px: f64,
    /// Sensor noise, standard deviation in gray levels (0 none).
    pub noise_sigma: f64,
    /// JPEG quality 1..100 for a compression round trip (`None`: no compression).
    pub jpeg_quality: Option<u8>,
    /// Flares.
    pub glare: Vec<Glare>,
}

impl SensorParams {
    /// An ideal sensor: no effects at all.
    pub fn ideal() -> Self {
        SensorParams {
            gain: 255.0,
            vignetting: 0.0,
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
            jpeg_quality: None,
            glare: vec![],
        }
    }
}

/// Standard normal deviate (Box-Muller).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2) = box_muller_uniforms(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The two uniforms one [`gaussian`] draws, in its order.
#[inline]
fn box_muller_uniforms(rng: &mut ChaCha8Rng) -> (f64, f64) {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    (u1, rng.random())
}

/// Fills `out` with standard normal deviates: the sequence [`gaussian`] draws one by one, four at
/// a time through SIMD logarithm and cosine. A frame's sensor noise draws one per pixel, and
/// libm's scalar functions were a fifth of a closed-loop frame. `wide`'s functions agree with
/// libm's to about 1e-13 (a test holds them to 1e-12), far below the half gray level at which a
/// rounded pixel would change; rand_distr's faster ziggurat would draw another sequence, and every
/// rendered set and its test bars would move with it.
pub fn gaussians(rng: &mut ChaCha8Rng, out: &mut [f64]) {
    use wide::f64x4;
    for chunk in out.chunks_mut(4) {
        // a short last chunk draws only its own deviates; its idle lanes compute on 0.5
        let (mut u1, mut u2) = ([0.5f64; 4], [0.5f64; 4]);
        for k in 0..chunk.len() {
            (u1[k], u2[k]) = box_muller_uniforms(rng);
        }
        let r = (f64x4::from(-2.0) * f64x4::from(u1).ln()).sqrt();
        let z = r * (f64x4::from(std::f64::consts::TAU) * f64x4::from(u2)).cos();
        chunk.copy_from_slice(&z.to_array()[..chunk.len()]);
    }
}

/// Gray levels `radiance * gain + sigma * noise`, rounded half up and clamped to 0..=255, into
/// `out` (all four slices one length). Written without branches or saturating casts so that it
/// vectorises: as a scalar loop it was a tenth of a closed-loop frame.
fn quantise(radiance: &[f32], noise: &[f64], gain: f64, sigma: f64, out: &mut [u8]) {
    let n = out.len();
    let (radiance, noise) = (&radiance[..n], &noise[..n]);
    for i in 0..n {
        let level = radiance[i] as f64 * gain + sigma * noise[i];
        // floor(x + 0.5) is f64::round for non-negative levels (negative ones clamp to 0)
        // but within an ulp below a half, where the addition rounds up
        out[i] = (level + 0.5).floor().clamp(0.0, 255.0) as i32 as u8;
    }
}

/// Turns a radiance image into an 8-bit frame.
///
/// # Errors
/// [`SimError::Invalid`] for bad parameters; [`SimError::Encode`] if the JPEG round trip fails.
pub fn expose(
    radiance: &GrayF32,
    p: &SensorParams,
    rng: &mut ChaCha8Rng,
) -> Result<GrayImage, SimError> {
    expose_rows(radiance, p, rng, 0..radiance.height())
}

/// Rows of a frame `height` rows high that hold the same pixels as [`expose`]'s frame when rows
/// `want` are exposed alone: `want` widened to whole 8-row JPEG blocks (each block is coded on
/// its own, so a band of whole blocks decodes as it does inside the frame), and the radiance rows
/// those need (the blur's reach above and below, cut at the frame's border, where the blur
/// reflects as it does for the whole frame). Returns `(exposed, radiance)`.
pub fn rows_needed(p: &SensorParams, height: u32, want: Range<u32>) -> (Range<u32>, Range<u32>) {
    let a = want.start.min(height);
    let b = want.end.min(height).max(a);
    let exposed = if p.jpeg_quality.is_some() {
        a / 8 * 8..b.div_ceil(8).saturating_mul(8).min(height)
    } else {
        a..b
    };
    let reach = if p.blur_sigma_px > 0.0 {
        blur_reach(p.blur_sigma_px)
    } else {
        0
    };
    let radiance =
        exposed.start.saturating_sub(reach)..exposed.end.saturating_add(reach).min(height);
    (exposed, radiance)
}

/// Rows above and below a pixel the sensor's blur reads (the Gaussian kernel's radius).
fn blur_reach(sigma_px: f64) -> u32 {
    GaussianParams {
        sigma_px,
        radius_px: None,
    }
    .radius() as u32
}

/// [`expose`] for part of a frame: the rows [`rows_needed`] names as exposed hold exactly what
/// [`expose`] would put there, every other row is 0, and `rng` ends where [`expose`] leaves it.
/// `radiance` is the whole frame's size and needs only the radiance rows [`rows_needed`] names.
/// The closed loop renders a frame only the horizon tracker reads like this: a tracked horizon
/// reads a band of rows, and the rest of the frame was most of its cost.
///
/// # Errors
/// As [`expose`].
pub fn expose_rows(
    radiance: &GrayF32,
    p: &SensorParams,
    rng: &mut ChaCha8Rng,
    rows: Range<u32>,
) -> Result<GrayImage, SimError> {
    let (w, h) = radiance.dimensions();
    let (exposed, src) = rows_needed(p, h, rows);
    let wu = w as usize;
    let row_span = |r: &Range<u32>| r.start as usize * wu..r.end as usize * wu;
    let mut img = GrayF32::from_raw(
        w,
        src.len() as u32,
        radiance.as_raw()[row_span(&src)].to_vec(),
    )
    .expect("a whole number of rows");
    if p.vignetting > 0.0 || !p.glare.is_empty() {
        vignette_and_glare(&mut img, p, (w, h), src.start);
    }
    if p.blur_sigma_px > 0.0 && !img.is_empty() {
        let mut blurred = GrayF32::new(img.width(), img.height());
        Separable::gaussian(&GaussianParams {
            sigma_px: p.blur_sigma_px,
            radius_px: None,
        })
        .and_then(|mut g| g.apply_f32_to_f32(&img, &mut blurred))
        .map_err(|e| SimError::Invalid {
            reason: e.to_string(),
        })?;
        img = blurred;
    }
    let mut out = GrayImage::new(w, h);
    let (gain, sigma) = (p.gain as f64, p.noise_sigma);
    // each pixel's deviate takes two u64 of the stream, four of its 32-bit words
    let words_per_row = 4 * w as u128;
    let first_word = rng.get_word_pos();
    if sigma > 0.0 {
        rng.set_word_pos(first_word + words_per_row * exposed.start as u128);
    }
    let mut noise = vec![0.0; wu];
    let skip = (exposed.start - src.start) as usize * wu;
    for (row_out, row_in) in out.as_mut()[row_span(&exposed)]
        .chunks_mut(wu)
        .zip(img.as_raw()[skip..].chunks(wu))
    {
        if sigma > 0.0 {
            gaussians(rng, &mut noise);
        }
        quantise(row_in, &noise, gain, sigma, row_out);
    }
    if sigma > 0.0 {
        rng.set_word_pos(first_word + words_per_row * h as u128);
    }
    if let Some(q) = p.jpeg_quality {
        if !(1..=100).contains(&q) {
            return Err(SimError::Invalid {
                reason: format!("jpeg quality {q} must be 1..100"),
            });
        }
        if !exposed.is_empty() {
            let band = &mut out.as_mut()[row_span(&exposed)];
            jpeg_round_trip(band, w, q)?;
        }
    }
    Ok(out)
}

/// Darkens `img` (rows from `first_row` of a `size` frame) toward the corners by the sensor's
/// vignetting and adds its glare spots.
fn vignette_and_glare(img: &mut GrayF32, p: &SensorParams, (w, h): (u32, u32), first_row: u32) {
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let rmax2 = cx * cx + cy * cy;
    for (x, y, px) in img.enumerate_pixels_mut() {
        let y = y + first_row;
        let (dx, dy) = (x as f64 - cx, y as f64 - cy);
        let mut v = px[0] * (1.0 - p.vignetting * ((dx * dx + dy * dy) / rmax2.max(1.0)) as f32);
        for g in &p.glare {
            let d2 = (x as f64 - g.center_px[0]).powi(2) + (y as f64 - g.center_px[1]).powi(2);
            v += g.strength * (-d2 / (2.0 * g.radius_px * g.radius_px)).exp() as f32;
        }
        px[0] = v;
    }
}

/// The rows `band` (`w` wide) through a JPEG encoding at quality `q` and back.
fn jpeg_round_trip(band: &mut [u8], w: u32, q: u8) -> Result<(), SimError> {
    let encode = |e: image::ImageError| SimError::Encode {
        reason: e.to_string(),
    };
    let img = GrayImage::from_raw(w, (band.len() / w as usize) as u32, band.to_vec())
        .expect("a whole number of rows");
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q)
        .encode_image(&img)
        .map_err(encode)?;
    let decoded = image::load_from_memory(&buf).map_err(encode)?.to_luma8();
    band.copy_from_slice(decoded.as_raw());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn batched_deviates_are_the_scalar_sequence() {
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        // 4003: the short last chunk too
        let mut batch = vec![0.0; 4003];
        gaussians(&mut a, &mut batch);
        for (k, z) in batch.iter().enumerate() {
            let one = gaussian(&mut b);
            assert!(
                (z - one).abs() <= 1e-12 * one.abs().max(1.0),
                "{k}: {z} vs {one}"
            );
        }
        // both generators are at the same place afterwards
        assert_eq!(a.random::<u64>(), b.random::<u64>());
    }

    #[test]
    fn a_band_of_rows_is_the_whole_frame_s_rows_bit_for_bit() {
        // a textured radiance, so that blur and JPEG blocks carry real detail across band edges
        let (w, h) = (72u32, 61u32);
        let mut tex = ChaCha8Rng::seed_from_u64(3);
        let radiance = GrayF32::from_fn(w, h, |x, y| {
            image::Luma([0.2
                + 0.5 * ((x * 7 + y * 13) % 17) as f32 / 17.0
                + 0.1 * tex.random::<f32>()])
        });
        let mut cases = ChaCha8Rng::seed_from_u64(4);
        for case in 0..40 {
            let p = SensorParams {
                gain: 255.0,
                vignetting: if case % 2 == 0 { 0.2 } else { 0.0 },
                blur_sigma_px: [0.0, 0.3, 0.7, 1.0][case % 4],
                noise_sigma: [0.0, 2.5][case / 4 % 2],
                jpeg_quality: [None, Some(70), Some(95)][case % 3],
                glare: if case % 5 == 0 {
                    vec![Glare {
                        center_px: [30.0, 20.0],
                        radius_px: 9.0,
                        strength: 0.3,
                    }]
                } else {
                    vec![]
                },
            };
            let a = cases.random_range(0..h);
            let want = a..cases.random_range(a..=h);
            let (mut whole_rng, mut band_rng) = (
                ChaCha8Rng::seed_from_u64(case as u64),
                ChaCha8Rng::seed_from_u64(case as u64),
            );
            let whole = expose(&radiance, &p, &mut whole_rng).unwrap();
            // the band's radiance alone: every other row poisoned
            let (exposed, needed) = rows_needed(&p, h, want.clone());
            let partial = GrayF32::from_fn(w, h, |x, y| {
                image::Luma([if needed.contains(&y) {
                    radiance.get_pixel(x, y)[0]
                } else {
                    f32::NAN
                }])
            });
            let band = expose_rows(&partial, &p, &mut band_rng, want.clone()).unwrap();
            assert!(
                exposed.start <= want.start && exposed.end >= want.end,
                "{case}"
            );
            for y in exposed.clone() {
                for x in 0..w {
                    assert_eq!(
                        band.get_pixel(x, y),
                        whole.get_pixel(x, y),
                        "case {case} ({p:?}), rows {want:?}: pixel {x},{y}"
                    );
                }
            }
            assert_eq!(
                band_rng.random::<u64>(),
                whole_rng.random::<u64>(),
                "{case}"
            );
        }
        // rows past the frame's end: only rows of the frame (its last JPEG block) exposed
        for jpeg_quality in [None, Some(80)] {
            let p = SensorParams {
                jpeg_quality,
                blur_sigma_px: 0.7,
                ..SensorParams::ideal()
            };
            let (exposed, needed) = rows_needed(&p, h, h + 5..h + 9);
            assert!(
                exposed.end <= h && needed.end <= h,
                "{exposed:?} {needed:?}"
            );
            let none = expose_rows(&radiance, &p, &mut cases, h + 5..h + 9).unwrap();
            assert_eq!(none.dimensions(), (w, h));
        }
    }

    #[test]
    fn noise_has_the_requested_spread_and_jpeg_stays_close() {
        let flat = GrayF32::from_pixel(100, 80, image::Luma([0.5]));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = SensorParams {
            noise_sigma: 3.0,
            ..SensorParams::ideal()
        };
        let img = expose(&flat, &p, &mut rng).unwrap();
        let vals: Vec<f64> = img.as_raw().iter().map(|&v| v as f64).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
        assert!(
            (mean - 127.5).abs() < 0.3 && (sd - 3.0).abs() < 0.2,
            "{mean} {sd}"
        );
        let j = expose(
            &flat,
            &SensorParams {
                jpeg_quality: Some(80),
                ..SensorParams::ideal()
            },
            &mut rng,
        )
        .unwrap();
        assert!(j.as_raw().iter().all(|&v| (v as i32 - 128).abs() <= 2));
        let vig = expose(
            &flat,
            &SensorParams {
                vignetting: 0.3,
                ..SensorParams::ideal()
            },
            &mut rng,
        )
        .unwrap();
        assert!(vig.get_pixel(0, 0)[0] < vig.get_pixel(50, 40)[0]);
    }
}
