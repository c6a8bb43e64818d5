//! Landing targets: the marker among distractors, seen from above.

use super::*;
use crate::marker::{Distractor, Marker, Shape};
use crate::render::{CameraPose, RenderParams};
use crate::sensor::Glare;
use crate::silhouette::wrap_pi;
use crate::sky::Sky;
use crate::surface::{Ground, Land};
use crate::truth::{px, rows, vec3, DistractorTruth, TargetTruth};
use crate::world::{surface_point, Haze, World};
use crate::SimError;
use alight_geometry::frames::{attitude_from_world_from_cam, world_from_cam, Euler, Mount};
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::{Point2, Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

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
    let t_marker = place_marker(rng, camera, &pose, &o.outline, t_radiance);
    let mut markers = Vec::new();
    if present {
        markers.push(t_marker.clone());
    }
    let distractors = place_distractors(rng, camera, &pose, o.distractors, &t_marker, &mut markers);
    if rng.random::<f64>() < o.glare_fraction && !o.sensor.clean {
        sensor.glare.push(Glare {
            center_px: [uni(rng, 0.0, w), uni(rng, 0.0, h)],
            radius_px: uni(rng, 20.0, 80.0),
            strength: uni32(rng, 0.3, 0.9),
        });
    }
    let world = pad_world(rng, &t_marker, markers, !o.sensor.clean);
    let mut truth = target_truth(camera, &pose, &o.outline, &t_marker, present);
    truth.frame = frame.to_string();
    truth.altitude_m = altitude;
    truth.distractors = distractors;
    truth.glare = sensor.glare.clone();
    (
        Scene {
            world,
            pose,
            sensor,
        },
        truth,
    )
}

/// Where marker point `(x, y)` (marker frame, metres) of `m` falls in the image from `pose`.
fn project_marker(
    camera: &Camera,
    pose: &CameraPose,
    m: &Marker,
    x: f64,
    y: f64,
) -> Option<Point2<f64>> {
    let ne = m.to_world(x, y);
    pose.project(camera, &surface_point(ne[0], ne[1]))
}

/// The T of `outline` (marker frame, metres) and `radiance`, placed on the ground with its
/// outline in the image from `pose` (a few spots tried, the last one kept).
fn place_marker(
    rng: &mut ChaCha8Rng,
    camera: &Camera,
    pose: &CameraPose,
    outline: &[[f64; 2]],
    radiance: f32,
) -> Marker {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut t_marker = Marker {
        shapes: vec![Shape::Polygon(outline.to_vec())],
        origin_ne_m: [0.0, 0.0],
        yaw_rad: 0.0,
        radiance,
    };
    for _ in 0..30 {
        let (u, v) = (uni(rng, 0.3 * w, 0.7 * w), uni(rng, 0.3 * h, 0.7 * h));
        let Some(ne) = ground_under_pixel(camera, pose, u, v) else {
            continue;
        };
        t_marker.origin_ne_m = ne;
        t_marker.yaw_rad = uni(rng, -std::f64::consts::PI, std::f64::consts::PI);
        let inside = outline.iter().all(|c| {
            project_marker(camera, pose, &t_marker, c[0], c[1])
                .is_some_and(|p| p.x >= 3.0 && p.y >= 3.0 && p.x <= w - 4.0 && p.y <= h - 4.0)
        });
        if inside {
            break;
        }
    }
    t_marker
}

/// Between `count.0` and `count.1` distractors in view from `pose`, each clear of the T and of
/// the `markers` placed before it (and added to them); their truth.
fn place_distractors(
    rng: &mut ChaCha8Rng,
    camera: &Camera,
    pose: &CameraPose,
    count: (u32, u32),
    t_marker: &Marker,
    markers: &mut Vec<Marker>,
) -> Vec<DistractorTruth> {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let n_distractors = rng.random_range(count.0..=count.1.max(count.0));
    let mut distractors = Vec::new();
    for _ in 0..n_distractors {
        let kind = Distractor::ALL[rng.random_range(0..Distractor::ALL.len())];
        let size = uni(rng, 0.5, 1.0);
        let radiance = uni32(rng, 0.6, 0.95);
        let yaw = uni(rng, -std::f64::consts::PI, std::f64::consts::PI);
        for _ in 0..30 {
            let Some(ne) = ground_under_pixel(
                camera,
                pose,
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
            if clear_of(t_marker) && markers.iter().all(clear_of) {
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
    distractors
}

/// The pad's world: a dark pad about the T on grass, the `markers` on it, textured when
/// `texture`.
fn pad_world(
    rng: &mut ChaCha8Rng,
    t_marker: &Marker,
    markers: Vec<Marker>,
    texture: bool,
) -> World {
    let pad_offset = [uni(rng, -0.3, 0.3), uni(rng, -0.3, 0.3)];
    World {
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
        texture,
        seed: rng.random(),
    }
}

/// The T's truth as seen from `pose` (`present`: drawn in the scene); frame name, altitude,
/// distractors and glare left to the caller.
fn target_truth(
    camera: &Camera,
    pose: &CameraPose,
    outline: &[[f64; 2]],
    t_marker: &Marker,
    present: bool,
) -> TargetTruth {
    let wfc = pose.world_from_cam;
    // truth: the target frame is x = marker x, y = marker y, z down, on the tangent plane
    let world_from_target = Rotation3::from_axis_angle(&Vector3::z_axis(), t_marker.yaw_rad);
    let cam_from_target = wfc.inverse() * world_from_target;
    let origin_world = surface_point(t_marker.origin_ne_m[0], t_marker.origin_ne_m[1]);
    let outline_px: Vec<[f64; 2]> = outline
        .iter()
        .filter_map(|c| project_marker(camera, pose, t_marker, c[0], c[1]).map(|p| px(&p)))
        .collect();
    let fully = outline_px.len() == outline.len()
        && outline_px
            .iter()
            .all(|p| camera.contains(&Point2::new(p[0], p[1])));
    let any_in = outline_px
        .iter()
        .any(|p| camera.contains(&Point2::new(p[0], p[1])));
    let centroid = polygon_centroid(outline);
    let rel = attitude_from_world_from_cam(&(world_from_target.inverse() * wfc), &Mount::Downward);
    TargetTruth {
        frame: String::new(),
        present: present && any_in,
        fully_in_view: present && fully,
        origin_px: present
            .then(|| pose.project(camera, &origin_world).map(|p| px(&p)))
            .flatten(),
        centroid_px: present
            .then(|| {
                project_marker(camera, pose, t_marker, centroid[0], centroid[1]).map(|p| px(&p))
            })
            .flatten(),
        outline_px: if present { outline_px } else { vec![] },
        r_cam_from_target: present.then(|| rows(cam_from_target.matrix())),
        t_cam_m: present.then(|| vec3(&pose.to_cam(&origin_world))),
        roll_deg: present.then(|| rel.roll.to_degrees()),
        pitch_deg: present.then(|| rel.pitch.to_degrees()),
        yaw_deg: present.then(|| wrap_pi(rel.yaw).to_degrees()),
        altitude_m: 0.0,
        distractors: vec![],
        glare: vec![],
    }
}
