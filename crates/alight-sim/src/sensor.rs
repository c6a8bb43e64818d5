//! The sensor and optics between radiance and pixels: vignetting, glare, blur, noise, quantisation,
//! JPEG compression. Each effect is optional and seeded.

use crate::SimError;
use alight_image::gaussian::{GaussianParams, Separable};
use alight_image::{GrayF32, GrayImage};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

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

/// Standard normal deviate (Box-Muller). A frame's sensor noise draws one per pixel, and its
/// logarithm and cosine are about a tenth of a frame's render; rand_distr's ziggurat is faster
/// but draws another sequence, and every rendered set and its test bars would move with it.
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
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
    let (w, h) = radiance.dimensions();
    let mut img = radiance.clone();
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let rmax2 = cx * cx + cy * cy;
    if p.vignetting > 0.0 || !p.glare.is_empty() {
        for (x, y, px) in img.enumerate_pixels_mut() {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            let mut v =
                px[0] * (1.0 - p.vignetting * ((dx * dx + dy * dy) / rmax2.max(1.0)) as f32);
            for g in &p.glare {
                let d2 = (x as f64 - g.center_px[0]).powi(2) + (y as f64 - g.center_px[1]).powi(2);
                v += g.strength * (-d2 / (2.0 * g.radius_px * g.radius_px)).exp() as f32;
            }
            px[0] = v;
        }
    }
    if p.blur_sigma_px > 0.0 {
        let mut blurred = GrayF32::new(w, h);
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
    for (o, &v) in out.as_mut().iter_mut().zip(img.as_raw()) {
        let mut level = v as f64 * p.gain as f64;
        if p.noise_sigma > 0.0 {
            level += p.noise_sigma * gaussian(rng);
        }
        *o = level.round().clamp(0.0, 255.0) as u8;
    }
    if let Some(q) = p.jpeg_quality {
        if !(1..=100).contains(&q) {
            return Err(SimError::Invalid {
                reason: format!("jpeg quality {q} must be 1..100"),
            });
        }
        let mut buf = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q)
            .encode_image(&out)
            .map_err(|e| SimError::Encode {
                reason: e.to_string(),
            })?;
        out = image::load_from_memory(&buf)
            .map_err(|e| SimError::Encode {
                reason: e.to_string(),
            })?
            .to_luma8();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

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
