//! Horizon scenes: sea or land, visible or infrared, with the occluders of Kim et al.'s sets.

use super::*;
use crate::render::CameraPose;
use crate::silhouette::{Profile, Silhouette};
use crate::sky::{Clouds, Sky};
use crate::surface::{Ground, Land, Sea};
use crate::truth::{HorizonTruth, LineJson};
use crate::world::{Haze, World};
use alight_geometry::frames::{dip_angle, world_from_cam, Euler, Mount};
use alight_geometry::horizon::{horizon_in_image, horizon_ray};
use alight_geometry::Camera;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Which occluders a horizon scene gets (the four sets of Kim et al., or none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
    let v = HorizonView {
        yaw,
        hfov,
        fy,
        height,
    };
    match kind {
        Occlusion::None | Occlusion::Mixed => {}
        Occlusion::Cloud => clouds(rng, &v, pal, seed, &mut out),
        Occlusion::Island | Occlusion::Islands => islands(rng, &v, pal, seed, kind, &mut out),
        Occlusion::Coast => coast(rng, &v, pal, seed, &mut out),
    }
    out
}

/// Where a horizon frame looks: its heading and horizontal field of view (radians), focal
/// length (pixels) and height (metres).
struct HorizonView {
    yaw: f64,
    hfov: f64,
    fy: f64,
    height: f64,
}

impl HorizonView {
    /// The azimuth of a span's centre, radians: within the view, with the span (`half` either
    /// side) inside it.
    fn place(&self, rng: &mut ChaCha8Rng, half: f64) -> f64 {
        let room = (self.hfov / 2.0 - half).max(0.0);
        self.yaw + uni(rng, -room, room)
    }

    /// The height (metres) at distance `d` (metres) that stands `px` pixels above the horizon.
    fn tall(&self, d: f64, px: f64) -> f64 {
        d * (px / self.fy - dip_angle(self.height)).tan().max(0.0)
            + d * d / (2.0 * alight_geometry::frames::EARTH_RADIUS_M)
            + self.height
    }
}

/// One to three banks of low cloud on the horizon, over a third of the view at most.
fn clouds(
    rng: &mut ChaCha8Rng,
    v: &HorizonView,
    pal: &Palette,
    seed: u32,
    out: &mut Vec<Silhouette>,
) {
    let hfov = v.hfov;
    let n = rng.random_range(1..=3);
    let mut budget = hfov / 3.0;
    for k in 0..n {
        let half = (uni(rng, 0.3, 1.0) * budget / (n - k) as f64 / 2.0).max(0.01);
        budget -= 2.0 * half;
        let d = uni(rng, 9_000.0, 25_000.0);
        out.push(Silhouette {
            profile: Profile::Bank,
            azimuth_rad: v.place(rng, half),
            half_width_rad: half,
            distance_m: d,
            height_m: v.tall(d, uni(rng, 8.0, 40.0)),
            radiance: pal.cloud,
            seed: seed.wrapping_add(k),
        });
    }
}

/// A near island over a quarter to a third of the view (`Occlusion::Island`), or a smaller one
/// and a remote one beyond the horizon (`Occlusion::Islands`).
fn islands(
    rng: &mut ChaCha8Rng,
    v: &HorizonView,
    pal: &Palette,
    seed: u32,
    kind: Occlusion,
    out: &mut Vec<Silhouette>,
) {
    let hfov = v.hfov;
    let near_share = if kind == Occlusion::Island {
        uni(rng, 0.25, 0.33)
    } else {
        uni(rng, 0.14, 0.2)
    };
    let half = near_share * hfov / 2.0;
    let d = uni(rng, 2_000.0, 6_000.0);
    out.push(Silhouette {
        profile: Profile::Dome,
        azimuth_rad: v.place(rng, half),
        half_width_rad: half,
        distance_m: d,
        height_m: v.tall(d, uni(rng, 15.0, 60.0)),
        radiance: pal.occluder,
        seed,
    });
    if kind == Occlusion::Islands {
        let half = uni(rng, 0.08, 0.13) * hfov / 2.0;
        let d = uni(rng, 25_000.0, 45_000.0);
        out.push(Silhouette {
            profile: Profile::Dome,
            azimuth_rad: v.place(rng, half),
            half_width_rad: half,
            distance_m: d,
            height_m: uni(rng, 150.0, 500.0),
            radiance: pal.occluder * 0.5 + pal.sky_horizon * 0.5,
            seed: seed ^ 0xBEEF,
        });
    }
}

/// A near coast at one side of the view with buildings on it, and one to three boats.
fn coast(
    rng: &mut ChaCha8Rng,
    v: &HorizonView,
    pal: &Palette,
    seed: u32,
    out: &mut Vec<Silhouette>,
) {
    let (yaw, hfov) = (v.yaw, v.hfov);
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
        height_m: v.tall(d, uni(rng, 10.0, 35.0)),
        radiance: pal.occluder,
        seed,
    });
    out.push(Silhouette {
        profile: Profile::Blocks,
        azimuth_rad: centre - side * half * 0.3,
        half_width_rad: half * uni(rng, 0.3, 0.5),
        distance_m: d - 50.0,
        height_m: v.tall(d, uni(rng, 20.0, 50.0)),
        radiance: pal.occluder * 0.8 + 0.2 * pal.sky_horizon,
        seed: seed ^ 0x51,
    });
    for k in 0..rng.random_range(1..=3u32) {
        let db = uni(rng, 400.0, 3_000.0);
        let half = (uni(rng, 15.0, 40.0) / 2.0) / db;
        out.push(Silhouette {
            profile: Profile::Boat,
            azimuth_rad: v.place(rng, half),
            half_width_rad: half,
            distance_m: db,
            height_m: uni(rng, 4.0, 10.0),
            radiance: pal.occluder * 0.7,
            seed: seed ^ (0x900 + k),
        });
    }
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

/// The attitude of a horizon frame: the `prior` (the drawn attitude), the true one (the prior
/// with a vibration drawn within Kim et al.'s bounds, +-0.5 deg of roll and +-3 px of horizon
/// height, when `vibrate`), and the prior's error bound, radians. The vibration comes from
/// `vibration` when given (drawn after the scene's own, so that the scene is the same whatever
/// the frame), else from `rng`.
fn horizon_attitude(
    rng: &mut ChaCha8Rng,
    vibration: Option<&mut ChaCha8Rng>,
    camera: &Camera,
    vibrate: bool,
    prior: Euler,
) -> (Euler, Euler, f64) {
    let (roll_error, offset_error_px) = (0.5f64.to_radians(), 3.0);
    let (mut jr, mut jp) = (
        uni(rng, -roll_error, roll_error),
        uni(rng, -offset_error_px, offset_error_px) / camera.fy,
    );
    if let Some(v) = vibration {
        (jr, jp) = (
            uni(v, -roll_error, roll_error),
            uni(v, -offset_error_px, offset_error_px) / camera.fy,
        );
    }
    let prior_error = if vibrate {
        roll_error.max((offset_error_px / camera.fy).atan())
    } else {
        0.0
    };
    let truth_att = if vibrate {
        Euler {
            roll: prior.roll + jr,
            pitch: prior.pitch + jp,
            yaw: prior.yaw,
        }
    } else {
        prior
    };
    (prior, truth_att, prior_error)
}

/// What a horizon frame's scene is made of.
struct HorizonLook<'a> {
    infrared: bool,
    land: bool,
    occlusion: Occlusion,
    palette: &'a Palette,
}

/// The world of a horizon frame seen from `height` metres looking toward `yaw` (radians): sky
/// and clouds, land or sea, the occluders, haze of `visibility` metres, textured when `texture`.
#[allow(clippy::too_many_arguments)]
fn horizon_world(
    rng: &mut ChaCha8Rng,
    look: &HorizonLook,
    camera: &Camera,
    yaw: f64,
    height: f64,
    visibility: f64,
    texture: bool,
) -> World {
    let HorizonLook {
        infrared,
        land,
        occlusion,
        palette: pal,
    } = *look;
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
        horizon_silhouettes(rng, occlusion, yaw, camera.hfov(), camera.fy, height, pal);
    World {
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
        texture,
        seed: rng.random(),
    }
}

/// How discernible the exact horizon `c` is in `world` from `pose` at `height` metres: the
/// median jump of radiance across it in sensor levels (at `gain`, textures off), and the share
/// of it occluders hide.
fn horizon_visibility(
    camera: &Camera,
    world: &World,
    pose: &CameraPose,
    c: &alight_geometry::horizon::HorizonCurve,
    height: f64,
    gain: f32,
) -> (f64, f64) {
    // contrast and occlusion measured on the exact horizon, with textures off
    let flat = World {
        texture: false,
        silhouettes: vec![],
        ..world.clone()
    };
    let (mut contrast, mut hidden, mut total) = (Vec::new(), 0usize, 0usize);
    let dip = dip_angle(height);
    // just either side of the horizon: the jump, not the sky's gradient above it
    let eps = 0.05 / camera.fy;
    for p in c.points.iter().step_by(8) {
        let Some(ray) = camera.back_project(p) else {
            continue;
        };
        let d = pose.world_from_cam * ray.into_inner();
        let az = d.y.atan2(d.x);
        total += 1;
        if occluded(world, &horizon_ray(az, height), height) {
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
        contrast.push(((a - b) * gain) as f64);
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
    (contrast_levels, occluded_fraction)
}

/// What a horizon frame shows: infrared or visible, land or sea, which occluders.
struct HorizonKind {
    infrared: bool,
    land: bool,
    occlusion: Occlusion,
}

impl HorizonKind {
    /// The kind of a frame of options `o`, the mixed choices drawn from `rng`.
    fn draw(rng: &mut ChaCha8Rng, o: &HorizonOptions) -> Self {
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
        HorizonKind {
            infrared,
            land,
            occlusion,
        }
    }
}

/// Where a horizon frame is seen from: the camera's height (metres), its prior attitude
/// (radians; the horizon in the middle of the frame, or for a frame without a horizon, below
/// it or in fog) and the visibility (metres).
fn draw_view(
    rng: &mut ChaCha8Rng,
    o: &HorizonOptions,
    camera: &Camera,
    infrared: bool,
    land: bool,
) -> (f64, Euler, f64) {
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
    (height, Euler { roll, pitch, yaw }, visibility)
}

fn horizon_scene_in(
    camera: &Camera,
    o: &HorizonOptions,
    rng: &mut ChaCha8Rng,
    vibration: Option<&mut ChaCha8Rng>,
    frame: &str,
) -> (Scene, HorizonTruth) {
    let sensor = sample_sensor(rng, &o.sensor);
    let HorizonKind {
        infrared,
        land,
        occlusion,
    } = HorizonKind::draw(rng, o);
    let (pal, polarity) = palette(rng, infrared);
    let (height, Euler { roll, pitch, yaw }, visibility) =
        draw_view(rng, o, camera, infrared, land);
    let (prior, truth_att, prior_error) = horizon_attitude(
        rng,
        vibration,
        camera,
        o.vibration,
        Euler { roll, pitch, yaw },
    );
    let wfc = world_from_cam(&truth_att, &Mount::Forward);
    let pose = CameraPose {
        position_m: Vector3::new(0.0, 0.0, -height),
        world_from_cam: wfc,
    };
    let world = horizon_world(
        rng,
        &HorizonLook {
            infrared,
            land,
            occlusion,
            palette: &pal,
        },
        camera,
        yaw,
        height,
        visibility,
        !o.sensor.clean,
    );
    let curve = horizon_in_image(camera, &wfc, height);
    let (contrast_levels, occluded_fraction) = match &curve {
        Some(c) => horizon_visibility(camera, &world, &pose, c, height, sensor.gain),
        None => (0.0, 0.0),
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
