//! Whole scenes drawn from a seed: horizon (sea or land, visible or infrared, with occluders),
//! runway approaches and landing targets, each returned with its exact truth.
//!
//! Frame `index` of a set uses its own generator seeded from `(seed, index)`, so any frame can be
//! remade alone and a set does not depend on how it was split across threads.
//!
//! One module a kind of scene: [`horizon`], [`runway`], [`target`]; their items are re-exported
//! here.

mod horizon;
mod runway;
mod target;

pub use horizon::*;
pub use runway::*;
pub use target::*;

use crate::render::{render_rays, render_rays_rows, CameraPose, Rays, RenderParams};
use crate::sensor::{expose, expose_rows, rows_needed, SensorParams};
use crate::world::World;
use crate::SimError;
use alight_geometry::frames::Euler;
use alight_geometry::Camera;
use alight_image::{GrayF32, GrayImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The generator of frame `index` of a set made with `seed`.
pub fn frame_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(index);
    r
}

fn uni(rng: &mut ChaCha8Rng, a: f64, b: f64) -> f64 {
    a + (b - a) * rng.random::<f64>()
}

fn uni32(rng: &mut ChaCha8Rng, a: f32, b: f32) -> f32 {
    a + (b - a) * rng.random::<f32>()
}

/// A scene ready to shoot: what is there, where the camera is, and its sensor.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The world.
    pub world: World,
    /// The camera's pose.
    pub pose: CameraPose,
    /// The sensor.
    pub sensor: SensorParams,
}

/// Renders a scene through a camera into an 8-bit frame.
///
/// # Errors
/// As [`render_radiance`] and [`expose`].
pub fn shoot(
    scene: &Scene,
    camera: &Camera,
    quality: &RenderParams,
    rng: &mut ChaCha8Rng,
) -> Result<GrayImage, SimError> {
    shoot_rays(scene, &Rays::new(camera, quality)?, rng)
}

/// [`shoot`] through a camera's precomputed rays (for many frames through one camera).
///
/// # Errors
/// As [`render_rays`] and [`expose`].
pub fn shoot_rays(scene: &Scene, rays: &Rays, rng: &mut ChaCha8Rng) -> Result<GrayImage, SimError> {
    let (w, h) = rays.size();
    let mut radiance = GrayF32::new(w, h);
    render_rays(&scene.world, rays, &scene.pose, &mut radiance)?;
    expose(&radiance, &scene.sensor, rng)
}

/// [`shoot_rays`] for the rows `want` and what the sensor needs around them: returns the frame
/// and the rows of it that hold [`shoot_rays`]'s pixels bit for bit (`want` and more; every other
/// row is 0). `rng` ends where [`shoot_rays`] leaves it.
///
/// # Errors
/// As [`shoot_rays`].
pub fn shoot_rays_rows(
    scene: &Scene,
    rays: &Rays,
    rng: &mut ChaCha8Rng,
    want: std::ops::Range<u32>,
) -> Result<(GrayImage, std::ops::Range<u32>), SimError> {
    let (w, h) = rays.size();
    let (exposed, needed) = rows_needed(&scene.sensor, h, want.clone());
    let mut radiance = GrayF32::new(w, h);
    render_rays_rows(&scene.world, rays, &scene.pose, needed, &mut radiance)?;
    Ok((expose_rows(&radiance, &scene.sensor, rng, want)?, exposed))
}

/// Vibration of the camera against the attitude sensor: the true attitude is the reported one plus
/// up to +-0.3 deg about each axis (none for clean scenes). Truth holds both.
fn vibrate(rng: &mut ChaCha8Rng, reported: &Euler, clean: bool) -> Euler {
    let j: [f64; 3] = std::array::from_fn(|_| uni(rng, -0.3, 0.3).to_radians());
    if clean {
        return *reported;
    }
    Euler {
        roll: reported.roll + j[0],
        pitch: reported.pitch + j[1],
        yaw: reported.yaw + j[2],
    }
}

/// How sensor effects are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorChoice {
    /// No effects and no textures: flat regions, for exact edge tests.
    pub clean: bool,
    /// Fix the noise (gray levels) instead of drawing it.
    pub noise_sigma: Option<f64>,
    /// Fix the blur (pixels) instead of drawing it.
    pub blur_sigma_px: Option<f64>,
    /// Fix JPEG compression (`Some(0)` turns it off) instead of drawing it.
    pub jpeg_quality: Option<u8>,
}

fn sample_sensor(rng: &mut ChaCha8Rng, c: &SensorChoice) -> SensorParams {
    // Draw everything first so a fixed choice does not shift the rest of the scene's draws.
    let blur = uni(rng, 0.3, 1.0);
    let noise = uni(rng, 1.0, 4.0);
    let vig = uni32(rng, 0.0, 0.25);
    let jpeg = if rng.random::<f64>() < 0.5 {
        Some(rng.random_range(60..=95u8))
    } else {
        None
    };
    if c.clean {
        return SensorParams::ideal();
    }
    SensorParams {
        gain: 255.0,
        vignetting: vig,
        blur_sigma_px: c.blur_sigma_px.unwrap_or(blur),
        noise_sigma: c.noise_sigma.unwrap_or(noise),
        jpeg_quality: match c.jpeg_quality {
            Some(0) => None,
            Some(q) => Some(q),
            None => jpeg,
        },
        glare: vec![],
    }
}
