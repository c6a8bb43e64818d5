//! The VTOL landing on the T in closed loop: the quadrotor ([`crate::multirotor`]) hovers over a
//! landing pad, its downward camera's frames are rendered from the true state, the landing-target
//! detector finds the T and its pose, an estimator fuses the fixes with the accelerometers, and
//! the cascade of [`alight_control::hover`] centres over the T and descends onto it.
//!
//! Frames: world NED with the origin where [`crate::scenario::target_scene`] puts it; positions
//! the controller uses are relative to the landing point, the T's area centroid. The camera is at
//! the centre of gravity, looking down (CONVENTIONS.md downward mount). The autopilot's attitude
//! and rates (its own estimator's, not vision's) are the truth with small errors drawn per run.

use crate::fixed_wing::GRAVITY;
use crate::landing::Outcome;
use crate::multirotor::{forces_torques, quad_step, QuadState, Quadrotor};
use crate::render::{CameraPose, RenderParams};
use crate::scenario::{frame_rng, shoot, target_scene, Scene, TargetOptions};
use crate::sensor::gaussian;
use crate::surface::Ground;
use crate::wind::{Dryden, Turbulence};
use crate::{micros, SimError};
use alight_control::hover::{
    HoverController, HoverEstimate, HoverGains, LandingGuidance, LandingParams, LandingPhase,
    Vehicle,
};
use alight_detect::target::bands::HeightBands;
use alight_detect::target::{Expected, Target, TargetParams};
use alight_estimate::vtol::{TargetFix, TargetRelativeFilter};
use alight_geometry::frames::Mount;
use alight_geometry::target::Marker;
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::{Point2, UnitQuaternion, Vector3, Vector4};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// A VTOL landing to fly.
#[derive(Clone, Debug, PartialEq)]
pub struct VtolScenario {
    /// Start height above the pad, metres.
    pub start_height_m: f64,
    /// Steady wind, NED, m/s.
    pub wind_ned: Vector3<f64>,
    /// Turbulence (frozen, carried by the steady wind).
    pub turbulence: Dryden,
    /// Camera frame rate, Hz.
    pub camera_hz: f64,
    /// Delay from exposure to the fix reaching the estimator, seconds.
    pub latency_s: f64,
    /// Control rate (the whole cascade), Hz.
    pub control_hz: f64,
    /// Standard deviation of the attitude estimate's error about each axis, degrees.
    pub attitude_error_deg: f64,
    /// Longest simulated time, seconds.
    pub max_time_s: f64,
    /// Landing guidance.
    pub landing: LandingParams,
    /// Controller gains.
    pub gains: HoverGains,
}

impl Default for VtolScenario {
    /// From 10 m over the pad in a 2 m/s breeze with light turbulence; camera at 10 Hz with
    /// 50 ms latency; control at 250 Hz.
    fn default() -> Self {
        VtolScenario {
            start_height_m: 10.0,
            wind_ned: Vector3::new(0.0, 2.0, 0.0),
            turbulence: Dryden::light(),
            camera_hz: 10.0,
            latency_s: 0.05,
            control_hz: 250.0,
            attitude_error_deg: 0.3,
            max_time_s: 90.0,
            landing: LandingParams::default(),
            gains: HoverGains::default(),
        }
    }
}

/// The downward camera of the VTOL loop: 480x360 with a 60 deg horizontal field of view.
pub fn vtol_camera() -> Camera {
    Camera::from_hfov(480, 360, 60.0).expect("a valid camera")
}

/// One control tick of the log.
#[derive(Clone, Copy, Debug)]
pub struct VtolTick {
    /// Time, seconds.
    pub time_s: f64,
    /// True state (world NED).
    pub state: QuadState,
    /// True position relative to the landing point, NED, metres.
    pub truth_rel: Vector3<f64>,
    /// Estimated position relative to the landing point, NED, metres.
    pub estimate_rel: Vector3<f64>,
    /// Estimated velocity, NED, m/s.
    pub estimate_vel: Vector3<f64>,
    /// Guidance phase.
    pub phase: LandingPhase,
    /// Seconds since the last fix (`None`: no fix yet).
    pub fix_age_s: Option<f64>,
    /// Rotor speed commands, rad/s.
    pub command: Vector4<f64>,
}

/// The touchdown, from the truth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct VtolTouchdown {
    /// Horizontal distance of the centre of gravity from the T's centre, metres.
    pub error_m: f64,
    /// North and east of the T's centre, metres.
    pub north_m: f64,
    /// East of the T's centre, metres.
    pub east_m: f64,
    /// Descent speed at contact, m/s.
    pub descent_mps: f64,
    /// Horizontal speed at contact, m/s.
    pub horizontal_mps: f64,
    /// Tilt from level at contact, degrees.
    pub tilt_deg: f64,
}

/// The fastest descent at contact that lands, m/s.
pub const LANDING_MAX_DESCENT_MPS: f64 = 1.0;
/// The fastest horizontal speed at contact that lands, m/s.
pub const LANDING_MAX_HORIZONTAL_MPS: f64 = 1.0;
/// The largest tilt at contact that lands, degrees.
pub const LANDING_MAX_TILT_DEG: f64 = 15.0;

impl VtolTouchdown {
    /// Landed within the contact limits above, else a crash.
    pub fn outcome(&self) -> Outcome {
        if self.descent_mps <= LANDING_MAX_DESCENT_MPS
            && self.tilt_deg <= LANDING_MAX_TILT_DEG
            && self.horizontal_mps <= LANDING_MAX_HORIZONTAL_MPS
        {
            Outcome::Landed
        } else {
            Outcome::Crash
        }
    }
}

/// What the vision did in a flight.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct VtolVisionStats {
    /// Frames rendered and looked at.
    pub frames: usize,
    /// Frames with a pose of the T.
    pub fixes: usize,
    /// Median |fix - truth| of the landing point, metres.
    pub median_fix_error_m: f64,
}

/// A flown VTOL landing.
#[derive(Clone, Debug)]
pub struct VtolFlight {
    /// How it ended.
    pub outcome: Outcome,
    /// The touchdown, when the gear reached the ground.
    pub touchdown: Option<VtolTouchdown>,
    /// Every control tick.
    pub log: Vec<VtolTick>,
    /// Vision figures.
    pub vision: VtolVisionStats,
    /// The scene (pad, T, distractors), for report frames.
    pub scene: Scene,
    /// The landing point, world NED, metres.
    pub landing_point: Vector3<f64>,
}

/// Noise of the autopilot's velocity, m/s.
const VELOCITY_SIGMA: f64 = 0.1;

/// What the autopilot knows of the vehicle at a control tick, as a flight runtime beside it is
/// told: its own attitude estimate and local position, not the truth's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutopilotView {
    /// Simulated time, seconds.
    pub time_s: f64,
    /// The autopilot's attitude estimate, world NED from body.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates, rad/s.
    pub rates: Vector3<f64>,
    /// Local position, world NED, metres.
    pub position_ned_m: Vector3<f64>,
    /// Local velocity, world NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
    /// The relative filter's height above the landing point, metres.
    pub height_m: f64,
}

/// Where the VTOL loop's fixes of the T come from: the detector in this process
/// ([`DetectorVision`]), or a flight runtime on the other side of a MAVLink link.
pub trait TargetVision {
    /// Every control tick, before that tick's frame if it has one.
    ///
    /// # Errors
    /// [`SimError`] when the vision cannot go on (a link or a process gone).
    fn tick(&mut self, view: &AutopilotView) -> Result<(), SimError>;
    /// A frame of the downward camera ([`vtol_camera`]) exposed at `view.time_s`.
    ///
    /// # Errors
    /// As [`Self::tick`].
    fn frame(&mut self, img: &GrayImage, view: &AutopilotView) -> Result<(), SimError>;
    /// Fixes that have reached the vehicle by `t_s`, appended to `out` in order of arrival; their
    /// `capture_us` in simulated microseconds.
    fn fixes(&mut self, t_s: f64, out: &mut Vec<TargetFix>);

    /// The marker found on the last frame, when this vision sees it (not over a link).
    fn last_target(&self) -> Option<&Target> {
        None
    }

    /// It has stopped for good (its operator aborted): the flight ends now,
    /// [`Outcome::Aborted`].
    fn stopped(&self) -> bool {
        false
    }
}

/// What an operator asks of a flight at a control tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Directive {
    /// Go on.
    Continue,
    /// Abandon the landing: climb back to the start height (the flight ends there,
    /// [`Outcome::GoAround`]).
    GoAround,
    /// Stop now ([`Outcome::Aborted`]).
    Abort,
}

/// What watches a VTOL flight as it flies: a ground station.
pub trait VtolWatch {
    /// At the start of the control tick at `t_s` (seconds): what the operator asks.
    fn directive(&mut self, t_s: f64) -> Directive;
    /// A camera frame exposed at `t_s` and the marker found on it.
    fn frame(&mut self, t_s: f64, img: &GrayImage, found: Option<&Target>);
    /// A tick as logged.
    fn tick(&mut self, tick: &VtolTick);
}

/// The target detector in process: bands of height chosen by the filter's height, the landing
/// point put in NED by the autopilot's attitude, each fix delivered after the scenario's latency.
pub struct DetectorVision {
    bands: HeightBands,
    landing_point: Vector3<f64>,
    latency_s: f64,
    pending: VecDeque<(f64, TargetFix)>,
    last: Option<Target>,
}

impl DetectorVision {
    /// Detectors of the default T for `sc`'s heights (from 0.4 m up to its start) and latency.
    ///
    /// # Errors
    /// [`SimError::Invalid`] when a detector cannot be set up.
    pub fn new(sc: &VtolScenario) -> Result<Self, SimError> {
        let marker = Marker::default_t();
        let c = alight_geometry::polygon::centroid(&marker.outline).unwrap_or(Point2::origin());
        let params = TargetParams {
            expected: Expected {
                marker,
                altitude_m: (0.4, sc.start_height_m.max(0.4)),
                max_tilt_deg: 25.0,
            },
            ..TargetParams::default()
        };
        let bands = HeightBands::new(&vtol_camera(), &params).map_err(|e| SimError::Invalid {
            reason: format!("vtol target detector: {e}"),
        })?;
        Ok(DetectorVision {
            bands,
            landing_point: Vector3::new(c.x, c.y, 0.0),
            latency_s: sc.latency_s,
            pending: VecDeque::new(),
            last: None,
        })
    }
}

impl TargetVision for DetectorVision {
    fn tick(&mut self, _view: &AutopilotView) -> Result<(), SimError> {
        Ok(())
    }

    fn frame(&mut self, img: &GrayImage, view: &AutopilotView) -> Result<(), SimError> {
        let found = self
            .bands
            .for_height(view.height_m)
            .detect(img)
            .ok()
            .and_then(|f| f.target);
        // the fit's pose also when withheld for its mirror ambiguity: the two planar solutions
        // differ in tilt, hardly in where the T is, and the attitude comes from the autopilot,
        // not from vision
        if let Some(pose) = found.as_ref().map(|tg| tg.fit.pose) {
            let c_cam = pose.to_cam(&self.landing_point);
            let world_from_cam =
                view.attitude.to_rotation_matrix() * Mount::Downward.body_from_cam();
            let fix = TargetFix {
                capture_us: micros(view.time_s),
                relative_ned_m: -(world_from_cam * c_cam),
                sigma_m: fix_sigma_m(c_cam.norm()),
            };
            self.pending.push_back((view.time_s + self.latency_s, fix));
        }
        self.last = found;
        Ok(())
    }

    fn last_target(&self) -> Option<&Target> {
        self.last.as_ref()
    }

    fn fixes(&mut self, t_s: f64, out: &mut Vec<TargetFix>) {
        while self
            .pending
            .front()
            .is_some_and(|(at, _)| *at <= t_s + 1e-9)
        {
            if let Some((_, fix)) = self.pending.pop_front() {
                out.push(fix);
            }
        }
    }
}

/// A fix's standard deviation at `range_m` from the camera, metres: a centimetre, and 0.6% of the
/// range (the detector's pose error grows with distance).
pub fn fix_sigma_m(range_m: f64) -> f64 {
    0.01 + 0.006 * range_m
}

/// The landing point (the T's area centroid) and the T in the scene.
fn landing_point(scene: &Scene, marker: &Marker) -> Option<(Vector3<f64>, Point2<f64>)> {
    let Ground::Pad { markers, .. } = &scene.world.ground else {
        return None;
    };
    let t = markers.first()?;
    let c = alight_geometry::polygon::centroid(&marker.outline)?;
    let ne = t.to_world(c.x, c.y);
    Some((crate::world::surface_point(ne[0], ne[1]), c))
}

/// The pad scene of a flight from `seed`: the T in view below the start, seen through `cam`;
/// the landing point (NED, metres) and the heading the scene drew (radians; the T was placed in
/// view for it).
fn pad_scene(
    sc: &VtolScenario,
    cam: &Camera,
    seed: u64,
) -> Result<(Scene, Vector3<f64>, f64), SimError> {
    let options = TargetOptions {
        altitude_m: (sc.start_height_m, sc.start_height_m),
        max_tilt_deg: 0.0,
        no_target_fraction: 0.0,
        glare_fraction: 0.0,
        ..TargetOptions::default()
    };
    let mut rng = frame_rng(seed, 0);
    let (scene, _) = target_scene(cam, &options, &mut rng, "");
    let (landing, _) =
        landing_point(&scene, &Marker::default_t()).ok_or_else(|| SimError::Invalid {
            reason: "vtol scene without its T".to_string(),
        })?;
    let yaw = alight_geometry::frames::attitude_from_world_from_cam(
        &scene.pose.world_from_cam,
        &Mount::Downward,
    )
    .yaw;
    Ok((scene, landing, yaw))
}

/// The vehicle in the air: the quadrotor and its true state, the air it flies in (a steady wind
/// and frozen turbulence carried by it), and the autopilot's attitude and accelerometer errors.
struct Airborne {
    quad: Quadrotor,
    /// Thrust and torques from the rotors' thrusts, inverted.
    alloc_inv: nalgebra::Matrix4<f64>,
    state: QuadState,
    attitude_bias: UnitQuaternion<f64>,
    accel_bias: Vector3<f64>,
    wind_ned: Vector3<f64>,
    gust_speed: f64,
    turbulence: Turbulence,
}

impl Airborne {
    /// Hovering at `position` (NED, m) heading `yaw` (rad), the autopilot's errors drawn from
    /// `sim_rng`, the turbulence from the seed's own generator.
    fn new(
        sc: &VtolScenario,
        seed: u64,
        sim_rng: &mut ChaCha8Rng,
        position: Vector3<f64>,
        yaw: f64,
    ) -> Result<Self, SimError> {
        let quad = Quadrotor::iris();
        let alloc_inv = quad
            .allocation()
            .try_inverse()
            .ok_or_else(|| SimError::Invalid {
                reason: "quadrotor allocation is singular".to_string(),
            })?;
        let attitude_bias = small_rotation(sim_rng, sc.attitude_error_deg.to_radians());
        let accel_bias = Vector3::new(gaussian(sim_rng), gaussian(sim_rng), 0.0) * 0.03;
        Ok(Airborne {
            state: QuadState::hovering(&quad, position, yaw),
            quad,
            alloc_inv,
            attitude_bias,
            accel_bias,
            wind_ned: sc.wind_ned,
            gust_speed: sc.wind_ned.norm().max(1.0),
            turbulence: Turbulence::new(sc.turbulence, frame_rng(seed, 2)),
        })
    }

    /// The vehicle as its controller knows it.
    fn vehicle(&self) -> Vehicle {
        let q = &self.quad;
        Vehicle {
            mass: q.mass,
            inertia: q.inertia,
            max_thrust_n: 4.0 * q.k_thrust * q.rotor_speed.1.powi(2),
            max_tilt: 25f64.to_radians(),
        }
    }

    /// The autopilot's attitude estimate: the true one off by its bias.
    fn estimated_attitude(&self) -> UnitQuaternion<f64> {
        self.state.attitude * self.attitude_bias
    }

    /// The rotor speeds (rad/s) that make `wrench`.
    fn rotor_command(&self, wrench: &alight_control::hover::Wrench) -> Vector4<f64> {
        let thrusts = self.alloc_inv
            * Vector4::new(
                wrench.thrust_n,
                wrench.torque.x,
                wrench.torque.y,
                wrench.torque.z,
            );
        thrusts.map(|f| self.quad.speed_for(f))
    }

    /// Flies `dt` seconds on rotor speeds `command`; the accelerometers' specific force over
    /// the step as the autopilot's attitude puts it in NED, m/s^2.
    fn step(&mut self, command: &Vector4<f64>, dt: f64) -> Vector3<f64> {
        let est_att = self.estimated_attitude();
        let gust = self.turbulence.step(self.gust_speed, dt);
        let wind = self.wind_ned + gust;
        let (force, _) = forces_torques(&self.quad, &self.state, &wind);
        self.state = quad_step(&self.quad, &self.state, command, &wind, dt);
        let specific_body = self.state.attitude.inverse() * (force / self.quad.mass - gravity());
        est_att * specific_body + gravity() + self.accel_bias
    }
}

/// The fixes of a flight as the estimator takes them, each scored against the truth.
struct Fixes {
    /// The target-relative filter: before the first fix it holds where it starts (its own dead
    /// reckoning), the first fix starts it anew.
    filter: TargetRelativeFilter,
    have_fix: bool,
    /// The last fix's capture time, seconds.
    last_s: Option<f64>,
    /// Each fix's error against the truth at its capture time, metres.
    errors_m: Vec<f64>,
}

impl Fixes {
    fn new(start_height_m: f64) -> Self {
        Fixes {
            filter: TargetRelativeFilter::new(Vector3::new(0.0, 0.0, -start_height_m)),
            have_fix: false,
            last_s: None,
            errors_m: Vec::new(),
        }
    }

    /// Takes `fix`, the truth at its capture time `truth_rel` (NED from the landing point, m).
    fn take(&mut self, fix: &TargetFix, truth_rel: &Vector3<f64>) {
        self.errors_m.push((fix.relative_ned_m - truth_rel).norm());
        if self.have_fix {
            self.filter.correct(fix);
        } else {
            self.filter = TargetRelativeFilter::new(fix.relative_ned_m);
            self.have_fix = true;
        }
        self.last_s = Some(fix.capture_us as f64 * 1e-6);
    }
}

/// The vehicle's own loops: the hover controller on the landing guidance, holding `hold` (NED
/// from the landing point, m) before the first fix.
struct VtolPilot {
    ctrl: HoverController,
    guide: LandingGuidance,
    hold: Vector3<f64>,
}

impl VtolPilot {
    /// The rotor speeds (rad/s) for the next `dt` seconds, on the filter's estimate (its last
    /// fix `fix_age_s` old) and the autopilot's attitude.
    fn command(
        &mut self,
        air: &Airborne,
        filter: &TargetRelativeFilter,
        fix_age_s: Option<f64>,
        dt: f64,
    ) -> Vector4<f64> {
        let estimate = HoverEstimate {
            position: filter.position(),
            velocity: filter.velocity(),
            attitude: air.estimated_attitude(),
            rates: air.state.rates,
        };
        let sp = self.guide.setpoint(&estimate, fix_age_s, &self.hold);
        let wrench = self.ctrl.update(&estimate, &sp, dt);
        air.rotor_command(&wrench)
    }

    /// An abandoned landing has climbed back to the start height (`landing`: NED, m): the
    /// flight ends.
    fn climbed_back(&self, state: &QuadState, landing: &Vector3<f64>) -> bool {
        self.guide.phase == LandingPhase::GoAround
            && -(state.position.z - landing.z) >= self.guide.start_height_m() - 0.2
    }
}

/// The camera's frame from the vehicle's true `state`, the scene's pose moved to it.
fn camera_frame(
    scene: &mut Scene,
    cam: &Camera,
    state: &QuadState,
    rng: &mut ChaCha8Rng,
) -> Result<GrayImage, SimError> {
    scene.pose = CameraPose {
        position_m: state.position,
        world_from_cam: state.attitude.to_rotation_matrix() * Mount::Downward.body_from_cam(),
    };
    shoot(scene, cam, &RenderParams { supersample: 1 }, rng)
}

/// The truth a fix captured at `capture_us` is scored against: the logged tick of its capture
/// (ticks are logged one a step of `dt` seconds), or `now` (NED from the landing point, m).
fn truth_at(log: &[VtolTick], capture_us: i64, dt: f64, now: Vector3<f64>) -> Vector3<f64> {
    let k = (capture_us as f64 * 1e-6 / dt).round() as usize;
    log.get(k).map_or(now, |tick| tick.truth_rel)
}

/// The autopilot's satellite-aided velocity (NED, m/s): the truth with noise of
/// [`VELOCITY_SIGMA`] drawn from `rng`.
fn aided_velocity(state: &QuadState, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let noise = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * VELOCITY_SIGMA;
    state.velocity + noise
}

/// The touchdown, once the gear's feet reach the pad's plane (`landing`, NED metres).
fn contact(state: &QuadState, quad: &Quadrotor, landing: &Vector3<f64>) -> Option<VtolTouchdown> {
    let foot = state.position.z + quad.gear_height_m - landing.z;
    if foot < 0.0 {
        return None;
    }
    let rel = state.position - landing;
    let up = state.attitude * Vector3::z();
    Some(VtolTouchdown {
        error_m: rel.xy().norm(),
        north_m: rel.x,
        east_m: rel.y,
        descent_mps: state.velocity.z,
        horizontal_mps: state.velocity.xy().norm(),
        tilt_deg: up.z.clamp(-1.0, 1.0).acos().to_degrees(),
    })
}

fn small_rotation(rng: &mut ChaCha8Rng, sigma_rad: f64) -> UnitQuaternion<f64> {
    let v = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * sigma_rad;
    UnitQuaternion::from_scaled_axis(v)
}

/// Flies one VTOL landing from seed `seed`: the pad, the T's place and heading, the distractors,
/// the sensor, the turbulence and the attitude errors all drawn from it. `on_time` is told the
/// simulated time now and then (progress).
///
/// # Errors
/// [`SimError::Invalid`] when the scenario's numbers cannot be flown (rates, heights).
pub fn fly_vtol(
    sc: &VtolScenario,
    seed: u64,
    on_time: impl FnMut(f64),
) -> Result<VtolFlight, SimError> {
    check(sc)?;
    let mut vision = DetectorVision::new(sc)?;
    fly_vtol_with(sc, seed, &mut vision, None, on_time)
}

fn check(sc: &VtolScenario) -> Result<(), SimError> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if !(ok(sc.start_height_m)
        && ok(sc.camera_hz)
        && ok(sc.control_hz)
        && ok(sc.max_time_s)
        && sc.latency_s.is_finite()
        && sc.latency_s >= 0.0
        && sc.wind_ned.iter().all(|w| w.is_finite()))
    {
        return Err(SimError::Invalid {
            reason: "vtol scenario: heights, rates and times must be positive and finite"
                .to_string(),
        });
    }
    Ok(())
}

/// Flies one VTOL landing from seed `seed` as [`fly_vtol`] does, its fixes from `vision`: the
/// same scene, vehicle, air and estimator whatever makes the fixes; `watch`, when given, sees
/// every tick and frame and may abandon or stop the flight.
///
/// # Errors
/// [`SimError::Invalid`] when the scenario's numbers cannot be flown; `vision`'s errors.
pub fn fly_vtol_with(
    sc: &VtolScenario,
    seed: u64,
    vision: &mut dyn TargetVision,
    mut watch: Option<&mut dyn VtolWatch>,
    mut on_time: impl FnMut(f64),
) -> Result<VtolFlight, SimError> {
    check(sc)?;
    let mut run = VtolRun::new(sc, seed)?;
    let mut outcome = Outcome::GoAround;
    let mut touchdown = None;
    let steps = (sc.max_time_s * sc.control_hz).ceil() as usize;
    for step in 0..steps {
        let t = step as f64 * run.dt;
        if step % (sc.control_hz as usize).max(1) == 0 {
            on_time(t);
        }
        match watch
            .as_mut()
            .map_or(Directive::Continue, |w| w.directive(t))
        {
            Directive::Continue => {}
            Directive::GoAround => run.pilot.guide.go_around(),
            Directive::Abort => {
                outcome = Outcome::Aborted;
                break;
            }
        }
        // an abandoned landing ends back at the start height
        if run.pilot.climbed_back(&run.air.state, &run.landing) {
            break;
        }
        let view = run.view(t);
        vision.tick(&view)?;
        if vision.stopped() {
            outcome = Outcome::Aborted;
            break;
        }
        if step.is_multiple_of(run.frame_every) {
            run.look(t, &view, vision, watch.as_deref_mut())?;
        }
        run.take_fixes(t, vision);
        run.control(t, watch.as_deref_mut());
        if let Some(td) = run.advance(step, t) {
            outcome = td.outcome();
            touchdown = Some(td);
            break;
        }
    }
    Ok(run.finish(outcome, touchdown))
}

/// One VTOL flight in progress: the scene, the vehicle in its air, the estimator fed by the
/// fixes, the pilot, and what is logged; [`fly_vtol_with`] runs its stages each control tick.
struct VtolRun {
    cam: Camera,
    scene: Scene,
    landing: Vector3<f64>,
    air: Airborne,
    sim_rng: ChaCha8Rng,
    render_rng: ChaCha8Rng,
    fixes: Fixes,
    pilot: VtolPilot,
    arrived: Vec<TargetFix>,
    /// Control period, seconds.
    dt: f64,
    /// Control ticks between camera frames.
    frame_every: usize,
    /// Control ticks between the autopilot's velocity corrections (5 Hz).
    velocity_every: usize,
    log: Vec<VtolTick>,
    stats: VtolVisionStats,
}

impl VtolRun {
    fn new(sc: &VtolScenario, seed: u64) -> Result<Self, SimError> {
        let cam = vtol_camera();
        let (scene, landing, start_yaw) = pad_scene(sc, &cam, seed)?;
        let mut sim_rng = frame_rng(seed, 1);
        let air = Airborne::new(sc, seed, &mut sim_rng, scene.pose.position_m, start_yaw)?;
        let fixes = Fixes::new(sc.start_height_m);
        let pilot = VtolPilot {
            ctrl: HoverController::new(air.vehicle(), sc.gains),
            guide: LandingGuidance::new(sc.landing, sc.start_height_m, start_yaw),
            hold: fixes.filter.position(),
        };
        Ok(VtolRun {
            cam,
            scene,
            landing,
            air,
            sim_rng,
            render_rng: frame_rng(seed, 3),
            fixes,
            pilot,
            arrived: Vec::new(),
            dt: 1.0 / sc.control_hz,
            frame_every: (sc.control_hz / sc.camera_hz).round().max(1.0) as usize,
            velocity_every: (sc.control_hz / 5.0).round().max(1.0) as usize,
            log: Vec::new(),
            stats: VtolVisionStats::default(),
        })
    }

    /// What the autopilot tells the vision at `t`: its attitude estimate, the true rates,
    /// position and velocity, and the estimator's height.
    fn view(&self, t: f64) -> AutopilotView {
        let state = self.air.state;
        AutopilotView {
            time_s: t,
            attitude: self.air.estimated_attitude(),
            rates: state.rates,
            position_ned_m: state.position,
            velocity_ned_mps: state.velocity,
            height_m: -self.fixes.filter.position().z,
        }
    }

    /// The camera's frame at `t`, to the vision and the watch.
    fn look(
        &mut self,
        t: f64,
        view: &AutopilotView,
        vision: &mut dyn TargetVision,
        watch: Option<&mut (dyn VtolWatch + '_)>,
    ) -> Result<(), SimError> {
        let img = camera_frame(
            &mut self.scene,
            &self.cam,
            &self.air.state,
            &mut self.render_rng,
        )?;
        self.stats.frames += 1;
        vision.frame(&img, view)?;
        if let Some(w) = watch {
            w.frame(t, &img, vision.last_target());
        }
        Ok(())
    }

    /// The fixes that arrived by `t`, into the estimator (each scored against the truth at its
    /// capture).
    fn take_fixes(&mut self, t: f64, vision: &mut dyn TargetVision) {
        self.arrived.clear();
        vision.fixes(t, &mut self.arrived);
        let now_rel = self.air.state.position - self.landing;
        for fix in &self.arrived {
            self.fixes
                .take(fix, &truth_at(&self.log, fix.capture_us, self.dt, now_rel));
            self.stats.fixes += 1;
        }
    }

    /// The pilot's command at `t`, logged and shown to the watch.
    fn control(&mut self, t: f64, watch: Option<&mut (dyn VtolWatch + '_)>) {
        let state = self.air.state;
        let fix_age = self.fixes.last_s.map(|f| t - f);
        let command = self
            .pilot
            .command(&self.air, &self.fixes.filter, fix_age, self.dt);
        let filter = &self.fixes.filter;
        self.log.push(VtolTick {
            time_s: t,
            state,
            truth_rel: state.position - self.landing,
            estimate_rel: filter.position(),
            estimate_vel: filter.velocity(),
            phase: self.pilot.guide.phase,
            fix_age_s: fix_age,
            command,
        });
        if let (Some(w), Some(k)) = (watch, self.log.last()) {
            w.tick(k);
        }
    }

    /// The vehicle and the estimator one control period on from tick `step` at `t` under the
    /// last command; the touchdown when it touches down.
    fn advance(&mut self, step: usize, t: f64) -> Option<VtolTouchdown> {
        let command = self.log.last()?.command;
        let accel = self.air.step(&command, self.dt);
        let filter = &mut self.fixes.filter;
        filter.predict(micros(t + self.dt), &accel, self.dt);
        let state = self.air.state;
        // the autopilot's velocity (satellite aided) at 5 Hz: it holds the vehicle before the
        // first fix and keeps the accelerometer bias observable when the T is out of view
        if step.is_multiple_of(self.velocity_every) {
            filter.correct_velocity(&aided_velocity(&state, &mut self.sim_rng), VELOCITY_SIGMA);
        }
        contact(&state, &self.air.quad, &self.landing)
    }

    fn finish(mut self, outcome: Outcome, touchdown: Option<VtolTouchdown>) -> VtolFlight {
        self.stats.median_fix_error_m =
            alight_geometry::stats::median(&mut self.fixes.errors_m).unwrap_or(f64::NAN);
        VtolFlight {
            outcome,
            touchdown,
            log: self.log,
            vision: self.stats,
            scene: self.scene,
            landing_point: self.landing,
        }
    }
}

fn gravity() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, GRAVITY)
}
