//! Whole scenes drawn from a seed: horizon (sea or land, visible or infrared, with occluders),
//! runway approaches and landing targets, each returned with its exact truth.
//!
//! Frame `index` of a set uses its own generator seeded from `(seed, index)`, so any frame can be
//! remade alone and a set does not depend on how it was split across threads.

use crate::marker::{Distractor, Marker, Shape};
use crate::render::{render_rays, render_rays_rows, CameraPose, Rays, RenderParams};
use crate::sensor::{expose, expose_rows, rows_needed, Glare, SensorParams};
use crate::silhouette::{wrap_pi, Profile, Silhouette};
use crate::sky::{Clouds, Sky};
use crate::surface::{Ground, Land, Runway, Sea};
use crate::truth::{
    px, rows, vec3, DistractorTruth, HorizonTruth, LineJson, RunwayTruth, TargetTruth,
};
use crate::world::{surface_point, Haze, World};
use crate::SimError;
use alight_geometry::frames::{
    attitude_from_world_from_cam, dip_angle, world_from_cam, Euler, Mount,
};
use alight_geometry::horizon::{horizon_in_image, horizon_ray};
use alight_geometry::{Camera, Line2};
use alight_image::{GrayF32, GrayImage};
use nalgebra::{Point2, Rotation3, Vector3};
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

/// Which occluders a horizon scene gets (the four sets of Kim et al., or none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Occlusion {
    /// Clear horizon.
    None,
    /// Banks of low cloud on the horizon.
    Cloud,
    /// A near island over about a third of the horizon.
    Island,
    /// A near island and a remote one beyond the horizon.
    Islands,
    /// A near coast with buildings, and boats.
    Coast,
    /// Any of the above, drawn per frame.
    Mixed,
}

impl Occlusion {
    fn name(self) -> &'static str {
        match self {
            Occlusion::None => "none",
            Occlusion::Cloud => "cloud",
            Occlusion::Island => "island",
            Occlusion::Islands => "islands",
            Occlusion::Coast => "coast",
            Occlusion::Mixed => "mixed",
        }
    }
}

/// Visible or infrared rendering.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    /// Daylight visible camera.
    Visible,
    /// Thermal infrared: gray, low contrast, either polarity.
    Infrared,
    /// Either, drawn per frame.
    Mixed,
}

/// What lies below the horizon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// Open sea.
    Sea,
    /// Land.
    Land,
    /// Either, drawn per frame.
    Mixed,
}

/// Options of a horizon set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonOptions {
    /// Occluders.
    pub occlusion: Occlusion,
    /// Camera look.
    pub look: Look,
    /// Surface.
    pub surface: Surface,
    /// Fraction of frames without a discernible horizon (camera looking at the ground, or fog).
    pub no_horizon_fraction: f64,
    /// Attitude-sensor noise as in Kim et al.: roll within +-0.5 deg and the horizon within +-3 px
    /// of where the reported attitude puts it.
    pub vibration: bool,
    /// Largest |roll|, degrees.
    pub max_roll_deg: f64,
    /// Sensor effects.
    pub sensor: SensorChoice,
}

impl Default for HorizonOptions {
    fn default() -> Self {
        HorizonOptions {
            occlusion: Occlusion::Mixed,
            look: Look::Mixed,
            surface: Surface::Mixed,
            no_horizon_fraction: 0.0,
            vibration: true,
            max_roll_deg: 15.0,
            sensor: SensorChoice::default(),
        }
    }
}

struct Palette {
    sky_horizon: f32,
    zenith: f32,
    surface_far: f32,
    surface_near: f32,
    cloud: f32,
    occluder: f32,
    texture: f32,
}

fn palette(rng: &mut ChaCha8Rng, infrared: bool) -> (Palette, i32) {
    if infrared {
        let base = uni32(rng, 0.3, 0.6);
        let polarity = if rng.random::<f64>() < 0.5 { 1 } else { -1 };
        let c = uni32(rng, 0.04, 0.14) * polarity as f32;
        (
            Palette {
                sky_horizon: base,
                zenith: base - uni32(rng, 0.03, 0.15),
                surface_far: base - c,
                surface_near: base - 1.4 * c,
                cloud: base + uni32(rng, 0.04, 0.15),
                occluder: base
                    + uni32(rng, 0.05, 0.2) * if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 },
                texture: uni32(rng, 0.01, 0.05),
            },
            polarity,
        )
    } else {
        let h = uni32(rng, 0.62, 0.85);
        let far = h - uni32(rng, 0.12, 0.35);
        (
            Palette {
                sky_horizon: h,
                zenith: h - uni32(rng, 0.1, 0.3),
                surface_far: far,
                surface_near: far - uni32(rng, 0.05, 0.15),
                cloud: uni32(rng, 0.85, 0.97),
                occluder: uni32(rng, 0.12, 0.4),
                texture: uni32(rng, 0.05, 0.15),
            },
            1,
        )
    }
}

fn horizon_silhouettes(
    rng: &mut ChaCha8Rng,
    kind: Occlusion,
    yaw: f64,
    hfov: f64,
    fy: f64,
    height: f64,
    pal: &Palette,
) -> Vec<Silhouette> {
    let mut out = Vec::new();
    let seed = rng.random::<u32>();
    // azimuth of a span's centre: within the view, with the span inside it
    let place = |rng: &mut ChaCha8Rng, half: f64| {
        yaw + uni(
            rng,
            -(hfov / 2.0 - half).max(0.0),
            (hfov / 2.0 - half).max(0.0),
        )
    };
    // height at distance d standing `px` pixels above the horizon line
    let tall = |d: f64, px: f64| {
        d * (px / fy - dip_angle(height)).tan().max(0.0)
            + d * d / (2.0 * alight_geometry::frames::EARTH_RADIUS_M)
            + height
    };
    match kind {
        Occlusion::None | Occlusion::Mixed => {}
        Occlusion::Cloud => {
            let n = rng.random_range(1..=3);
            let mut budget = hfov / 3.0;
            for k in 0..n {
                let half = (uni(rng, 0.3, 1.0) * budget / (n - k) as f64 / 2.0).max(0.01);
                budget -= 2.0 * half;
                let d = uni(rng, 9_000.0, 25_000.0);
                out.push(Silhouette {
                    profile: Profile::Bank,
                    azimuth_rad: place(rng, half),
                    half_width_rad: half,
                    distance_m: d,
                    height_m: tall(d, uni(rng, 8.0, 40.0)),
                    radiance: pal.cloud,
                    seed: seed.wrapping_add(k),
                });
            }
        }
        Occlusion::Island | Occlusion::Islands => {
            let near_share = if kind == Occlusion::Island {
                uni(rng, 0.25, 0.33)
            } else {
                uni(rng, 0.14, 0.2)
            };
            let half = near_share * hfov / 2.0;
            let d = uni(rng, 2_000.0, 6_000.0);
            out.push(Silhouette {
                profile: Profile::Dome,
                azimuth_rad: place(rng, half),
                half_width_rad: half,
                distance_m: d,
                height_m: tall(d, uni(rng, 15.0, 60.0)),
                radiance: pal.occluder,
                seed,
            });
            if kind == Occlusion::Islands {
                let half = uni(rng, 0.08, 0.13) * hfov / 2.0;
                let d = uni(rng, 25_000.0, 45_000.0);
                out.push(Silhouette {
                    profile: Profile::Dome,
                    azimuth_rad: place(rng, half),
                    half_width_rad: half,
                    distance_m: d,
                    height_m: uni(rng, 150.0, 500.0),
                    radiance: pal.occluder * 0.5 + pal.sky_horizon * 0.5,
                    seed: seed ^ 0xBEEF,
                });
            }
        }
        Occlusion::Coast => {
            let share = uni(rng, 0.18, 0.24);
            let half = share * hfov / 2.0;
            let side = if rng.random::<f64>() < 0.5 { -1.0 } else { 1.0 };
            let centre = yaw + side * (hfov / 2.0 - half * 0.8);
            let d = uni(rng, 1_000.0, 3_000.0);
            out.push(Silhouette {
                profile: Profile::Dome,
                azimuth_rad: centre,
                half_width_rad: half,
                distance_m: d,
                height_m: tall(d, uni(rng, 10.0, 35.0)),
                radiance: pal.occluder,
                seed,
            });
            out.push(Silhouette {
                profile: Profile::Blocks,
                azimuth_rad: centre - side * half * 0.3,
                half_width_rad: half * uni(rng, 0.3, 0.5),
                distance_m: d - 50.0,
                height_m: tall(d, uni(rng, 20.0, 50.0)),
                radiance: pal.occluder * 0.8 + 0.2 * pal.sky_horizon,
                seed: seed ^ 0x51,
            });
            for k in 0..rng.random_range(1..=3u32) {
                let db = uni(rng, 400.0, 3_000.0);
                let half = (uni(rng, 15.0, 40.0) / 2.0) / db;
                out.push(Silhouette {
                    profile: Profile::Boat,
                    azimuth_rad: place(rng, half),
                    half_width_rad: half,
                    distance_m: db,
                    height_m: uni(rng, 4.0, 10.0),
                    radiance: pal.occluder * 0.7,
                    seed: seed ^ (0x900 + k),
                });
            }
        }
    }
    out
}

fn occluded(world: &World, dir: &Vector3<f64>, height: f64) -> bool {
    world.silhouettes.iter().any(|s| {
        s.hit(dir, height)
            .is_some_and(|(_, above, top)| s.opacity(above, top) > 0.5)
    })
}

/// Draws a horizon scene and its truth (without rendering it).
pub fn horizon_scene(
    camera: &Camera,
    o: &HorizonOptions,
    rng: &mut ChaCha8Rng,
    frame: &str,
) -> (Scene, HorizonTruth) {
    horizon_scene_in(camera, o, rng, None, frame)
}

/// A frame of a vibration sequence, Kim et al.'s tracking experiment: the world, the sensor and
/// the attitude the attitude sensor reports are drawn from `base` (the same generator for every
/// frame of the sequence); the camera's vibration about that attitude (with `o.vibration`) and
/// the sensor's noise from `rng` (this frame's own).
pub fn horizon_sequence_scene(
    camera: &Camera,
    o: &HorizonOptions,
    base: &ChaCha8Rng,
    rng: &mut ChaCha8Rng,
    frame: &str,
) -> (Scene, HorizonTruth) {
    let mut world_rng = base.clone();
    horizon_scene_in(camera, o, &mut world_rng, Some(rng), frame)
}

fn horizon_scene_in(
    camera: &Camera,
    o: &HorizonOptions,
    rng: &mut ChaCha8Rng,
    vibration: Option<&mut ChaCha8Rng>,
    frame: &str,
) -> (Scene, HorizonTruth) {
    let sensor = sample_sensor(rng, &o.sensor);
    let infrared = match o.look {
        Look::Infrared => true,
        Look::Visible => false,
        Look::Mixed => rng.random::<f64>() < 0.5,
    };
    let land = match o.surface {
        Surface::Land => true,
        Surface::Sea => false,
        Surface::Mixed => rng.random::<f64>() < 0.3,
    };
    let occlusion = match o.occlusion {
        Occlusion::Mixed => [
            Occlusion::None,
            Occlusion::Cloud,
            Occlusion::Island,
            Occlusion::Islands,
            Occlusion::Coast,
        ][rng.random_range(0..5)],
        k => k,
    };
    let (pal, polarity) = palette(rng, infrared);
    let height = if land {
        uni(rng, 20f64.ln(), 300f64.ln()).exp()
    } else {
        uni(rng, 5f64.ln(), 100f64.ln()).exp()
    };
    let vfov = camera.vfov();
    let roll = uni(rng, -o.max_roll_deg, o.max_roll_deg).to_radians();
    let yaw = uni(rng, -std::f64::consts::PI, std::f64::consts::PI);
    // keep the horizon inside the middle of the frame: pitch + dip within +-0.3 of the vertical fov
    let mut pitch = uni(rng, -0.3 * vfov, 0.3 * vfov) - dip_angle(height);
    let mut visibility = if infrared {
        uni(rng, 10_000.0, 40_000.0)
    } else {
        uni(rng, 15_000.0, 60_000.0)
    };
    let no_horizon = rng.random::<f64>() < o.no_horizon_fraction;
    let fog = no_horizon && rng.random::<f64>() < 0.5;
    if no_horizon {
        if fog {
            visibility = uni(rng, 30.0, 150.0);
        } else {
            pitch = -(vfov / 2.0 + uni(rng, 10f64.to_radians(), 40f64.to_radians()));
        }
    }
    let prior = Euler { roll, pitch, yaw };
    // Kim et al.'s experiment: +-0.5 deg of roll, +-3 px of horizon height
    let (roll_error, offset_error_px) = (0.5f64.to_radians(), 3.0);
    let (mut jr, mut jp) = (
        uni(rng, -roll_error, roll_error),
        uni(rng, -offset_error_px, offset_error_px) / camera.fy,
    );
    if let Some(v) = vibration {
        // drawn after the scene's own, so that the scene is the same whatever the frame
        (jr, jp) = (
            uni(v, -roll_error, roll_error),
            uni(v, -offset_error_px, offset_error_px) / camera.fy,
        );
    }
    let prior_error = if o.vibration {
        roll_error.max((offset_error_px / camera.fy).atan())
    } else {
        0.0
    };
    let truth_att = if o.vibration {
        Euler {
            roll: roll + jr,
            pitch: pitch + jp,
            yaw,
        }
    } else {
        prior
    };
    let wfc = world_from_cam(&truth_att, &Mount::Forward);
    let pose = CameraPose {
        position_m: Vector3::new(0.0, 0.0, -height),
        world_from_cam: wfc,
    };
    let clouds = (rng.random::<f64>() < 0.7).then(|| Clouds {
        altitude_m: uni(rng, 800.0, 3000.0),
        coverage: uni32(rng, 0.1, if infrared { 0.4 } else { 0.6 }),
        radiance: pal.cloud,
        scale_m: uni(rng, 300.0, 1500.0),
        seed: rng.random(),
    });
    let ground = if land {
        Ground::Land(Land {
            mean: pal.surface_far,
            field_contrast: uni32(rng, 0.1, 0.3) * if infrared { 0.4 } else { 1.0 },
            field_m: uni(rng, 50.0, 200.0),
            texture_contrast: pal.texture,
        })
    } else {
        Ground::Sea(Sea {
            near: pal.surface_near,
            far: pal.surface_far,
            wave_contrast: pal.texture,
            wavelength_m: uni(rng, 3.0, 12.0),
            glint_azimuth_rad: yaw + uni(rng, -0.5, 0.5),
            glint: if rng.random::<f64>() < 0.4 {
                uni32(rng, 0.1, 0.4)
            } else {
                0.0
            },
        })
    };
    let silhouettes =
        horizon_silhouettes(rng, occlusion, yaw, camera.hfov(), camera.fy, height, &pal);
    let world = World {
        sky: Sky {
            horizon: pal.sky_horizon,
            zenith: pal.zenith,
            gradient_rad: uni(rng, 0.2, 0.5),
            clouds,
        },
        ground,
        silhouettes,
        haze: Haze {
            visibility_m: visibility,
            radiance: pal.sky_horizon,
        },
        texture: !o.sensor.clean,
        seed: rng.random(),
    };
    let curve = horizon_in_image(camera, &wfc, height);
    // contrast and occlusion measured on the exact horizon, with textures off
    let flat = World {
        texture: false,
        silhouettes: vec![],
        ..world.clone()
    };
    let (mut contrast, mut hidden, mut total) = (Vec::new(), 0usize, 0usize);
    if let Some(c) = &curve {
        let dip = dip_angle(height);
        // just either side of the horizon: the jump, not the sky's gradient above it
        let eps = 0.05 / camera.fy;
        for p in c.points.iter().step_by(8) {
            let Some(ray) = camera.back_project(p) else {
                continue;
            };
            let d = wfc * ray.into_inner();
            let az = d.y.atan2(d.x);
            total += 1;
            if occluded(&world, &horizon_ray(az, height), height) {
                hidden += 1;
                continue;
            }
            let above = Vector3::new(
                az.cos() * (dip - eps).cos(),
                az.sin() * (dip - eps).cos(),
                (dip - eps).sin(),
            );
            let below = Vector3::new(
                az.cos() * (dip + eps).cos(),
                az.sin() * (dip + eps).cos(),
                (dip + eps).sin(),
            );
            let a = flat.radiance(&pose.position_m, &above, 1e-4);
            let b = flat.radiance(&pose.position_m, &below, 1e-4);
            contrast.push(((a - b) * sensor.gain) as f64);
        }
    }
    contrast.sort_by(f64::total_cmp);
    let contrast_levels = if contrast.is_empty() {
        0.0
    } else {
        contrast[contrast.len() / 2].abs()
    };
    let occluded_fraction = if total == 0 {
        0.0
    } else {
        hidden as f64 / total as f64
    };
    let line = curve
        .as_ref()
        .and_then(|c| LineJson::clipped(&c.line, camera.width, camera.height));
    let present = line.is_some() && contrast_levels >= 4.0 && occluded_fraction < 0.7;
    let truth = HorizonTruth {
        frame: frame.to_string(),
        present,
        line,
        curvature_px: curve.as_ref().map_or(0.0, |c| c.max_deviation_px),
        roll_deg: truth_att.roll.to_degrees(),
        pitch_deg: truth_att.pitch.to_degrees(),
        yaw_deg: truth_att.yaw.to_degrees(),
        height_m: height,
        dip_deg: dip_angle(height).to_degrees(),
        prior_roll_deg: prior.roll.to_degrees(),
        prior_pitch_deg: prior.pitch.to_degrees(),
        prior_error_deg: prior_error.to_degrees(),
        contrast_levels,
        occluded_fraction,
        look: if infrared { "infrared" } else { "visible" },
        surface: if land { "land" } else { "sea" },
        occlusion: occlusion.name(),
        polarity,
        visibility_m: visibility,
    };
    (
        Scene {
            world,
            pose,
            sensor,
        },
        truth,
    )
}

/// Options of a runway set; the approach geometry follows the runway issue's ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayOptions {
    /// Runway width, metres.
    pub width_m: f64,
    /// Runway length, metres.
    pub length_m: f64,
    /// Distance from the threshold, metres (min, max).
    pub distance_m: (f64, f64),
    /// Glide-path angle, degrees (min, max).
    pub glide_deg: (f64, f64),
    /// Largest lateral offset as a fraction of the distance.
    pub lateral_fraction: f64,
    /// Largest |heading|, degrees.
    pub max_heading_deg: f64,
    /// Largest |roll|, degrees.
    pub max_roll_deg: f64,
    /// Pitch range, degrees.
    pub pitch_deg: (f64, f64),
    /// Fraction of frames with no runway on the ground (the same fields, unpaved).
    pub no_runway_fraction: f64,
    /// Sensor effects.
    pub sensor: SensorChoice,
}

impl Default for RunwayOptions {
    fn default() -> Self {
        RunwayOptions {
            width_m: 30.0,
            length_m: 1000.0,
            distance_m: (150.0, 1500.0),
            glide_deg: (2.0, 6.0),
            lateral_fraction: 0.06,
            max_heading_deg: 10.0,
            max_roll_deg: 15.0,
            pitch_deg: (-6.0, 2.0),
            no_runway_fraction: 0.0,
            sensor: SensorChoice::default(),
        }
    }
}

/// Where frame `index` of an approach sequence is: `step_m` closer along a straight line to the
/// threshold each frame (the lateral angle and glide angle held), with slow swings of heading,
/// roll and pitch about the start's attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceStep {
    /// Frame index in the sequence.
    pub index: u64,
    /// Distance flown toward the threshold per frame, metres.
    pub step_m: f64,
}

/// Draws a runway approach scene and its truth. World frame = runway frame.
pub fn runway_scene(
    camera: &Camera,
    o: &RunwayOptions,
    rng: &mut ChaCha8Rng,
    frame: &str,
) -> (Scene, RunwayTruth) {
    runway_scene_in(camera, o, rng, None, frame)
}

/// Frame `step.index` of an approach sequence: the world and the start are drawn from
/// `base` (the same generator for every frame of the sequence), the sensor's noise and the
/// attitude sensor's vibration from `rng` (this frame's own).
pub fn runway_sequence_scene(
    camera: &Camera,
    o: &RunwayOptions,
    base: &ChaCha8Rng,
    rng: &mut ChaCha8Rng,
    step: SequenceStep,
    frame: &str,
) -> (Scene, RunwayTruth) {
    let mut world_rng = base.clone();
    runway_scene_in(camera, o, &mut world_rng, Some((rng, step)), frame)
}

/// An approach's start drawn from `o`'s ranges: distance (metres), glide angle (radians),
/// lateral offset (metres) and the attitude the sensor reports.
fn draw_approach(o: &RunwayOptions, rng: &mut ChaCha8Rng) -> (f64, f64, f64, Euler) {
    let dist0 = uni(rng, o.distance_m.0, o.distance_m.1);
    let glide = uni(rng, o.glide_deg.0, o.glide_deg.1).to_radians();
    let lateral0 = uni(rng, -o.lateral_fraction, o.lateral_fraction) * dist0;
    let prior = Euler {
        roll: uni(rng, -o.max_roll_deg, o.max_roll_deg).to_radians(),
        pitch: uni(rng, o.pitch_deg.0, o.pitch_deg.1).to_radians(),
        yaw: uni(rng, -o.max_heading_deg, o.max_heading_deg).to_radians(),
    };
    (dist0, glide, lateral0, prior)
}

/// A forward camera's pose on an approach drawn from `o`'s ranges (the runway frame), with the
/// attitude it was drawn at and the attitude sensor's report (vibrated from it unless the
/// sensor is clean): the frames of another renderer's approach set.
pub fn approach_pose(o: &RunwayOptions, rng: &mut ChaCha8Rng) -> (CameraPose, ApproachAttitude) {
    let (dist, glide, lateral, prior) = draw_approach(o, rng);
    let att = vibrate(rng, &prior, o.sensor.clean);
    let pose = CameraPose {
        position_m: Vector3::new(-dist, lateral, -dist * glide.tan()),
        world_from_cam: world_from_cam(&att, &Mount::Forward),
    };
    (pose, ApproachAttitude { att, prior })
}

fn runway_scene_in(
    camera: &Camera,
    o: &RunwayOptions,
    rng: &mut ChaCha8Rng,
    sequence: Option<(&mut ChaCha8Rng, SequenceStep)>,
    frame: &str,
) -> (Scene, RunwayTruth) {
    let mut sensor = sample_sensor(rng, &o.sensor);
    let (dist0, glide, lateral0, mut prior) = draw_approach(o, rng);
    let paved = rng.random::<f64>() >= o.no_runway_fraction;
    let (dist, att) = match sequence {
        None => (dist0, vibrate(rng, &prior, o.sensor.clean)),
        Some((frame_rng, step)) => {
            let k = step.index as f64;
            // at least 60 m out: the approach ends where the threshold leaves the view
            let dist = (dist0 - k * step.step_m).max(60.0);
            let phase = |period: f64| (2.0 * std::f64::consts::PI * k / period).sin();
            prior.yaw += 2f64.to_radians() * phase(40.0);
            prior.roll *= (2.0 * std::f64::consts::PI * k / 60.0).cos();
            prior.pitch += 0.5f64.to_radians() * phase(25.0);
            sensor = sample_sensor(frame_rng, &o.sensor);
            (dist, vibrate(frame_rng, &prior, o.sensor.clean))
        }
    };
    let lateral = lateral0 * dist / dist0;
    let height = dist * glide.tan();
    let wfc = world_from_cam(&att, &Mount::Forward);
    let position = Vector3::new(-dist, lateral, -height);
    let pose = CameraPose {
        position_m: position,
        world_from_cam: wfc,
    };
    let sky_h = uni32(rng, 0.65, 0.88);
    let land = Land {
        mean: uni32(rng, 0.28, 0.45),
        field_contrast: uni32(rng, 0.1, 0.3),
        field_m: uni(rng, 40.0, 150.0),
        texture_contrast: uni32(rng, 0.08, 0.2),
    };
    let runway = Runway {
        width_m: o.width_m,
        length_m: o.length_m,
        asphalt: uni32(rng, 0.1, 0.22),
        paint: uni32(rng, 0.75, 0.92),
    };
    let clouds = (rng.random::<f64>() < 0.6).then(|| Clouds {
        altitude_m: uni(rng, 800.0, 3000.0),
        coverage: uni32(rng, 0.1, 0.6),
        radiance: uni32(rng, 0.85, 0.97),
        scale_m: uni(rng, 300.0, 1500.0),
        seed: rng.random(),
    });
    let world = World {
        sky: Sky {
            horizon: sky_h,
            zenith: sky_h - uni32(rng, 0.1, 0.3),
            gradient_rad: uni(rng, 0.2, 0.5),
            clouds,
        },
        ground: if paved {
            Ground::Airfield { land, runway }
        } else {
            Ground::Land(land)
        },
        silhouettes: vec![],
        haze: Haze {
            visibility_m: uni(rng, 5_000.0, 30_000.0),
            radiance: sky_h,
        },
        texture: !o.sensor.clean,
        seed: rng.random(),
    };
    let (w2, l) = (o.width_m / 2.0, o.length_m);
    let corners = [(0.0, -w2), (0.0, w2), (l, w2), (l, -w2)].map(|(n, e)| surface_point(n, e));
    let truth = runway_truth(
        camera,
        &pose,
        &ApproachAttitude { att, prior },
        &corners,
        (o.width_m, o.length_m),
        paved,
        frame,
    );
    let scene = Scene {
        world,
        pose,
        sensor,
    };
    (scene, truth)
}

/// The attitude of an approach frame: the vehicle's, and what its attitude sensor reports
/// (before vibration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachAttitude {
    /// The vehicle's attitude.
    pub att: Euler,
    /// The attitude sensor's report.
    pub prior: Euler,
}

/// The truth of a runway frame seen from `pose` (world frame = runway frame) through `camera`:
/// the corners (threshold_left, threshold_right, far_right, far_left, metres in the runway
/// frame, on the ground as the world has it) projected, the edges, the vanishing point and the
/// pose's angles. `size_m` is the runway's (width, length).
pub fn runway_truth(
    camera: &Camera,
    pose: &CameraPose,
    attitude: &ApproachAttitude,
    corners: &[Vector3<f64>; 4],
    size_m: (f64, f64),
    paved: bool,
    frame: &str,
) -> RunwayTruth {
    let (att, prior) = (attitude.att, attitude.prior);
    let mut corners_px = [[f64::NAN; 2]; 4];
    let mut in_view = [false; 4];
    let mut pts = [None; 4];
    for (k, c) in corners.iter().enumerate() {
        if let Some(p) = pose.project(camera, c) {
            corners_px[k] = px(&p);
            in_view[k] = camera.contains(&p);
            pts[k] = Some(p);
        }
    }
    let edge = |a: Option<Point2<f64>>, b: Option<Point2<f64>>| {
        a.zip(b)
            .and_then(|(a, b)| Line2::through(a, b))
            .and_then(|l| LineJson::clipped(&l, camera.width, camera.height))
    };
    let cam_from_world = pose.world_from_cam.inverse();
    let axis = cam_from_world * Vector3::x();
    let vanishing_point_px = (axis.z > 1e-9)
        .then(|| camera.project(&axis))
        .flatten()
        .map(|p| px(&p));
    let position = pose.position_m;
    let (dist, lateral, height) = (-position.x, position.y, -position.z);
    RunwayTruth {
        frame: frame.to_string(),
        present: paved && in_view[0] && in_view[1],
        paved,
        corners_px,
        corners_in_view: in_view,
        left_edge: edge(pts[0], pts[3]),
        right_edge: edge(pts[1], pts[2]),
        vanishing_point_px,
        heading_deg: att.yaw.to_degrees(),
        elevation_deg: height.atan2(dist).to_degrees(),
        lateral_deg: lateral.atan2(dist).to_degrees(),
        distance_m: dist,
        lateral_m: lateral,
        height_m: height,
        roll_deg: att.roll.to_degrees(),
        pitch_deg: att.pitch.to_degrees(),
        prior_roll_deg: prior.roll.to_degrees(),
        prior_pitch_deg: prior.pitch.to_degrees(),
        r_cam_from_runway: rows(cam_from_world.matrix()),
        t_cam_m: vec3(&(cam_from_world * -position)),
        runway_width_m: size_m.0,
        runway_length_m: size_m.1,
    }
}

/// Options of a landing-target set; defaults follow the target issue's ranges.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetOptions {
    /// Camera height above the ground, metres (min, max).
    pub altitude_m: (f64, f64),
    /// Largest |roll| and |pitch|, degrees.
    pub max_tilt_deg: f64,
    /// Fraction of frames without the T.
    pub no_target_fraction: f64,
    /// Number of distractors (min, max).
    pub distractors: (u32, u32),
    /// Fraction of frames with sun glare.
    pub glare_fraction: f64,
    /// The marker outline in its frame, metres (default: the T of CONVENTIONS.md).
    pub outline: Vec<[f64; 2]>,
    /// Sensor effects.
    pub sensor: SensorChoice,
}

impl Default for TargetOptions {
    fn default() -> Self {
        TargetOptions {
            altitude_m: (2.0, 5.0),
            max_tilt_deg: 12.0,
            no_target_fraction: 0.15,
            distractors: (1, 3),
            glare_fraction: 0.3,
            outline: alight_geometry::target::Marker::default_t().outline_xy(),
            sensor: SensorChoice::default(),
        }
    }
}

fn ground_under_pixel(camera: &Camera, pose: &CameraPose, u: f64, v: f64) -> Option<[f64; 2]> {
    let ray = pose.world_from_cam * camera.back_project(&Point2::new(u, v))?.into_inner();
    (ray.z > 1e-6).then(|| {
        let t = -pose.position_m.z / ray.z;
        [pose.position_m.x + t * ray.x, pose.position_m.y + t * ray.y]
    })
}

fn polygon_centroid(v: &[[f64; 2]]) -> [f64; 2] {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..v.len() {
        let (p, q) = (v[i], v[(i + 1) % v.len()]);
        let cross = p[0] * q[1] - q[0] * p[1];
        a += cross;
        cx += (p[0] + q[0]) * cross;
        cy += (p[1] + q[1]) * cross;
    }
    [cx / (3.0 * a), cy / (3.0 * a)]
}

/// Frames `0..count` of the landing-target set `alight render target --seed seed` draws with the
/// default options, rendered at full quality (the benches' fixed workload).
///
/// # Errors
/// [`SimError`] when a frame cannot be rendered for `camera`.
pub fn target_frames(camera: &Camera, seed: u64, count: u64) -> Result<Vec<GrayImage>, SimError> {
    let o = TargetOptions::default();
    (0..count)
        .map(|i| {
            let mut rng = frame_rng(seed, i);
            let (scene, _) = target_scene(camera, &o, &mut rng, "f");
            shoot(&scene, camera, &RenderParams::default(), &mut rng)
        })
        .collect()
}

/// Draws a landing-target scene (downward camera) and its truth.
pub fn target_scene(
    camera: &Camera,
    o: &TargetOptions,
    rng: &mut ChaCha8Rng,
    frame: &str,
) -> (Scene, TargetTruth) {
    let mut sensor = sample_sensor(rng, &o.sensor);
    let altitude = uni(rng, o.altitude_m.0, o.altitude_m.1);
    let tilt = o.max_tilt_deg;
    let att = Euler::from_degrees(
        uni(rng, -tilt, tilt),
        uni(rng, -tilt, tilt),
        uni(rng, -180.0, 180.0),
    );
    let wfc = world_from_cam(&att, &Mount::Downward);
    let pose = CameraPose {
        position_m: Vector3::new(0.0, 0.0, -altitude),
        world_from_cam: wfc,
    };
    let present = rng.random::<f64>() >= o.no_target_fraction;
    let (w, h) = (camera.width as f64, camera.height as f64);
    let t_radiance = uni32(rng, 0.8, 0.95);
    // place the T so that its outline is on the image, trying a few spots
    let mut t_marker = Marker {
        shapes: vec![Shape::Polygon(o.outline.clone())],
        origin_ne_m: [0.0, 0.0],
        yaw_rad: 0.0,
        radiance: t_radiance,
    };
    let project_marker = |m: &Marker, x: f64, y: f64| {
        let ne = m.to_world(x, y);
        pose.project(camera, &surface_point(ne[0], ne[1]))
    };
    for _ in 0..30 {
        let (u, v) = (uni(rng, 0.3 * w, 0.7 * w), uni(rng, 0.3 * h, 0.7 * h));
        let Some(ne) = ground_under_pixel(camera, &pose, u, v) else {
            continue;
        };
        t_marker.origin_ne_m = ne;
        t_marker.yaw_rad = uni(rng, -std::f64::consts::PI, std::f64::consts::PI);
        let inside = o.outline.iter().all(|c| {
            project_marker(&t_marker, c[0], c[1])
                .is_some_and(|p| p.x >= 3.0 && p.y >= 3.0 && p.x <= w - 4.0 && p.y <= h - 4.0)
        });
        if inside {
            break;
        }
    }
    let mut markers = Vec::new();
    if present {
        markers.push(t_marker.clone());
    }
    let n_distractors = rng.random_range(o.distractors.0..=o.distractors.1.max(o.distractors.0));
    let mut distractors = Vec::new();
    for _ in 0..n_distractors {
        let kind = Distractor::ALL[rng.random_range(0..Distractor::ALL.len())];
        let size = uni(rng, 0.5, 1.0);
        let radiance = uni32(rng, 0.6, 0.95);
        let yaw = uni(rng, -std::f64::consts::PI, std::f64::consts::PI);
        for _ in 0..30 {
            let Some(ne) = ground_under_pixel(
                camera,
                &pose,
                uni(rng, 0.05 * w, 0.95 * w),
                uni(rng, 0.05 * h, 0.95 * h),
            ) else {
                continue;
            };
            let m = Marker {
                shapes: vec![kind.shape(size)],
                origin_ne_m: ne,
                yaw_rad: yaw,
                radiance,
            };
            let clear_of = |other: &Marker| {
                let d = (other.origin_ne_m[0] - ne[0]).hypot(other.origin_ne_m[1] - ne[1]);
                d > other.extent() + m.extent() + 0.1
            };
            if clear_of(&t_marker) && markers.iter().all(clear_of) {
                let c = pose
                    .project(camera, &surface_point(ne[0], ne[1]))
                    .map(|p| px(&p))
                    .unwrap_or([f64::NAN; 2]);
                distractors.push(DistractorTruth { kind, center_px: c });
                markers.push(m);
                break;
            }
        }
    }
    if rng.random::<f64>() < o.glare_fraction && !o.sensor.clean {
        sensor.glare.push(Glare {
            center_px: [uni(rng, 0.0, w), uni(rng, 0.0, h)],
            radius_px: uni(rng, 20.0, 80.0),
            strength: uni32(rng, 0.3, 0.9),
        });
    }
    let pad_offset = [uni(rng, -0.3, 0.3), uni(rng, -0.3, 0.3)];
    let world = World {
        sky: Sky {
            horizon: 0.8,
            zenith: 0.6,
            gradient_rad: 0.3,
            clouds: None,
        },
        ground: Ground::Pad {
            land: Land {
                mean: uni32(rng, 0.3, 0.5),
                field_contrast: 0.1,
                field_m: 3.0,
                texture_contrast: uni32(rng, 0.05, 0.2),
            },
            center_ne_m: [
                t_marker.origin_ne_m[0] + pad_offset[0],
                t_marker.origin_ne_m[1] + pad_offset[1],
            ],
            half_side_m: uni(rng, 1.4, 2.0),
            yaw_rad: t_marker.yaw_rad + uni(rng, -0.2, 0.2),
            radiance: uni32(rng, 0.08, 0.2),
            markers,
        },
        silhouettes: vec![],
        haze: Haze {
            visibility_m: 1e9,
            radiance: 0.8,
        },
        texture: !o.sensor.clean,
        seed: rng.random(),
    };
    // truth: the target frame is x = marker x, y = marker y, z down, on the tangent plane
    let world_from_target = Rotation3::from_axis_angle(&Vector3::z_axis(), t_marker.yaw_rad);
    let cam_from_target = wfc.inverse() * world_from_target;
    let origin_world = surface_point(t_marker.origin_ne_m[0], t_marker.origin_ne_m[1]);
    let outline_px: Vec<[f64; 2]> = o
        .outline
        .iter()
        .filter_map(|c| project_marker(&t_marker, c[0], c[1]).map(|p| px(&p)))
        .collect();
    let fully = outline_px.len() == o.outline.len()
        && outline_px
            .iter()
            .all(|p| camera.contains(&Point2::new(p[0], p[1])));
    let any_in = outline_px
        .iter()
        .any(|p| camera.contains(&Point2::new(p[0], p[1])));
    let centroid = polygon_centroid(&o.outline);
    let rel = attitude_from_world_from_cam(&(world_from_target.inverse() * wfc), &Mount::Downward);
    let truth = TargetTruth {
        frame: frame.to_string(),
        present: present && any_in,
        fully_in_view: present && fully,
        origin_px: present
            .then(|| pose.project(camera, &origin_world).map(|p| px(&p)))
            .flatten(),
        centroid_px: present
            .then(|| project_marker(&t_marker, centroid[0], centroid[1]).map(|p| px(&p)))
            .flatten(),
        outline_px: if present { outline_px } else { vec![] },
        r_cam_from_target: present.then(|| rows(cam_from_target.matrix())),
        t_cam_m: present.then(|| vec3(&pose.to_cam(&origin_world))),
        roll_deg: present.then(|| rel.roll.to_degrees()),
        pitch_deg: present.then(|| rel.pitch.to_degrees()),
        yaw_deg: present.then(|| wrap_pi(rel.yaw).to_degrees()),
        altitude_m: altitude,
        distractors,
        glare: sensor.glare.clone(),
    };
    (
        Scene {
            world,
            pose,
            sensor,
        },
        truth,
    )
}
