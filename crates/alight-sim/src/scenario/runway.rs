//! Runway approaches: the runway ahead from a drawn approach pose, alone or as a sequence.

use super::*;
use crate::render::CameraPose;
use crate::sky::{Clouds, Sky};
use crate::surface::{Ground, Land, Runway};
use crate::truth::{px, rows, vec3, LineJson, RunwayTruth};
use crate::world::{surface_point, Haze, World};
use alight_geometry::frames::{world_from_cam, Euler, Mount, EARTH_RADIUS_M};
use alight_geometry::horizon::horizon_in_image;
use alight_geometry::{Camera, Line2};
use nalgebra::{Point2, Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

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

/// The world of an approach: sky with clouds or none, fields, and the runway of options `o`
/// on them when `paved`, hazy.
fn airfield_world(rng: &mut ChaCha8Rng, o: &RunwayOptions, paved: bool) -> World {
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
    World {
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
    }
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
    let world = airfield_world(rng, o, paved);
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
        0.0,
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
/// pose's angles. `size_m` is the runway's (width, length); `origin_above_sea_m` the runway
/// origin's height above the sea, a sphere of [`EARTH_RADIUS_M`] below it, for the horizon.
#[allow(clippy::too_many_arguments)]
pub fn runway_truth(
    camera: &Camera,
    pose: &CameraPose,
    attitude: &ApproachAttitude,
    corners: &[Vector3<f64>; 4],
    size_m: (f64, f64),
    paved: bool,
    frame: &str,
    origin_above_sea_m: f64,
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
    let (above_sea, local_from_runway) = local_level(&position, origin_above_sea_m);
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
        horizon: horizon_in_image(
            camera,
            &(local_from_runway * pose.world_from_cam),
            above_sea,
        )
        .and_then(|c| LineJson::clipped(&c.line, camera.width, camera.height)),
        horizon_height_m: above_sea,
    }
}

/// The camera's height above the sea sphere (its centre `origin_above_sea_m` + R below the
/// runway origin) and the turn from the runway frame to the camera's local level frame (z down
/// toward the centre): the two verticals part by the camera's distance from the origin over R,
/// which moves the horizon by that angle (held by `truth_on_edges`).
pub fn local_level(position: &Vector3<f64>, origin_above_sea_m: f64) -> (f64, Rotation3<f64>) {
    let centre = Vector3::new(0.0, 0.0, EARTH_RADIUS_M + origin_above_sea_m);
    let to_centre = centre - position;
    let turn = Rotation3::rotation_between(&Vector3::z(), &to_centre).unwrap_or_default();
    (to_centre.norm() - EARTH_RADIUS_M, turn.inverse())
}
