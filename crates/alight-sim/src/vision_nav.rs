//! The autopilot's estimates from vision, in the loop: frames rendered from the true state by
//! the scene renderer, the runway detector (2 Hz by default: the full pose) and the horizon
//! tracker (10 Hz: roll and pitch; the region method's search, then its refinement around the
//! last line) run on them, their fixes applied at capture time after a latency, and the estimate
//! propagated in between by the rate gyros and either the autopilot's satellite-aided velocity
//! (by default) or the airspeed and the wind the fixes imply. The truth is used only to draw the
//! frames and the gyro, airspeed and velocity readings (with noise); the estimator
//! (`alight_estimate::runway_nav`) is fed those readings and fixes alone, as on an aircraft.

use crate::fixed_wing::State;
use crate::micros;
use crate::render::{CameraPose, Rays};
use crate::scenario::{shoot_rays, shoot_rays_rows, Scene};
use crate::sensor::gaussian;
use alight_control::cascade::Estimate;
use alight_detect::approach::{ApproachParams, ApproachVision, NavHint};
use alight_detect::runway::RunwayParams;
use alight_estimate::runway_nav::{
    HorizonFix, HorizonOutcome, RunwayFix, RunwayNav, RunwayNavParams,
};
use alight_geometry::frames::Mount;
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

/// Rates, latency and sensor noise of the loop's vision, and the estimator's own parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisionParams {
    /// Runway detection rate, Hz.
    pub runway_hz: f64,
    /// Horizon detection rate, Hz (frames are rendered at the faster of the two).
    pub horizon_hz: f64,
    /// From capture to a fix's use, seconds.
    pub latency_s: f64,
    /// Rate gyro noise, rad/s (one sigma per reading).
    pub gyro_noise: f64,
    /// Airspeed sensor noise, m/s.
    pub airspeed_noise: f64,
    /// Which detector reads which frame.
    pub approach: ApproachParams,
    /// The camera's true mount against the nominal one the estimator assumes: a rotation vector
    /// in the body frame, radians (a misalignment the calibration missed).
    pub camera_misalignment: [f64; 3],
    /// Render a frame only the horizon tracker reads (not a runway frame) just in the band of
    /// rows a tracked step reads. When the track fails or reads outside the band, the whole
    /// frame is rendered and the step is run again on it, so the flight is the same bit for bit
    /// either way (a test holds it); only the time differs.
    pub band_frames: bool,
    /// The estimator's gates and gains, and the autopilot's velocity readings (their noise and
    /// rate are simulated as the estimator assumes them).
    pub nav: RunwayNavParams,
}

impl Default for VisionParams {
    fn default() -> Self {
        VisionParams {
            runway_hz: 2.0,
            horizon_hz: 10.0,
            latency_s: 0.05,
            gyro_noise: 0.002,
            airspeed_noise: 0.2,
            approach: ApproachParams::default(),
            camera_misalignment: [0.0; 3],
            band_frames: true,
            nav: RunwayNavParams::default(),
        }
    }
}

/// A fix waiting for its latency to pass: when it may be used (seconds) and the fix.
enum Pending {
    Runway(f64, RunwayFix),
    Horizon(f64, HorizonFix),
}

impl Pending {
    fn ready(&self) -> f64 {
        match self {
            Pending::Runway(t, _) | Pending::Horizon(t, _) => *t,
        }
    }
}

/// The forward camera's pose for an aircraft state (camera at the centre of gravity).
pub fn camera_pose(s: &State) -> CameraPose {
    camera_pose_misaligned(s, &nalgebra::Rotation3::identity())
}

/// The same with the camera turned by `misalignment` (body frame) off its nominal mount.
pub fn camera_pose_misaligned(s: &State, misalignment: &nalgebra::Rotation3<f64>) -> CameraPose {
    CameraPose {
        position_m: s.position,
        world_from_cam: nalgebra::Rotation3::from(s.attitude)
            * misalignment
            * Mount::Forward.body_from_cam(),
    }
}

/// Where the loop's frames come from when they are not the built-in renderer's: another
/// renderer's view (FlightGear's, [`crate::flightgear::eye`]) of a camera at a pose in the
/// runway frame.
pub trait FrameSource {
    /// The gray frame of the camera at `pose` (runway frame, metres), its size the loop's
    /// camera's.
    ///
    /// # Errors
    /// [`crate::SimError`] when the renderer fails; the flight stops on it.
    fn frame(&mut self, pose: &CameraPose) -> Result<GrayImage, crate::SimError>;
}

/// Counters of what vision did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VisionStats {
    /// Frames rendered and looked at.
    pub frames: usize,
    /// Runway fixes.
    pub runway_fixes: usize,
    /// Horizon fixes.
    pub horizon_fixes: usize,
    /// Seconds since the last runway fix (at the last step).
    pub since_runway_s: f64,
    /// The wind estimate at the last step, NED m/s.
    pub wind_ned: [f64; 3],
    /// Times the position estimate started again from fresh detections it had refused.
    pub restarts: usize,
    /// Runway frames given to the search afresh (the rest went to the tracker, which also
    /// searches when its refinement fails).
    pub runway_searches: usize,
    /// Wall time spent rendering frames, seconds.
    pub render_s: f64,
    /// Wall time in the runway detector, seconds.
    pub runway_s: f64,
    /// Wall time in the horizon tracker, seconds.
    pub horizon_s: f64,
    /// Frames rendered only in the horizon tracker's band of rows (`VisionParams::band_frames`).
    pub band_frames: usize,
    /// Band frames given up (the track failed, or read outside the band) and shot whole again.
    pub band_misses: usize,
    /// Times refused horizon fixes agreeing on one offset corrected the attitude by it.
    pub horizon_restarts: usize,
}

/// One frame the loop's vision looked at, and what its detectors found on it: what a ground
/// station shows.
#[derive(Clone, Debug)]
pub struct Look {
    /// Capture time, seconds since the start.
    pub time_s: f64,
    /// The frame.
    pub frame: GrayImage,
    /// The horizon found on it (a horizon frame, or a runway frame that went to the horizon).
    pub horizon: Option<alight_detect::horizon::Horizon>,
    /// The runway found on it (a runway frame).
    pub runway: Option<alight_detect::runway::Runway>,
    /// It was a runway frame.
    pub runway_frame: bool,
    /// Rendering it took, seconds of wall time.
    pub render_s: f64,
    /// Its detectors took, seconds of wall time.
    pub detect_s: f64,
}

/// The loop's vision: frames rendered from the truth, the detectors, the simulated sensors, and
/// the estimator fed by their readings.
pub struct VisionNav {
    p: VisionParams,
    scene: Scene,
    source: Option<Box<dyn FrameSource>>,
    failure: Option<crate::SimError>,
    rays: Rays,
    vision: ApproachVision,
    rng: ChaCha8Rng,
    nav: RunwayNav,
    pending: Vec<Pending>,
    next_frame: f64,
    next_runway: f64,
    last_t: f64,
    /// When the next satellite-aided velocity reading is due, seconds.
    next_velocity: f64,
    /// What vision did so far.
    pub stats: VisionStats,
    /// Every this many frames is kept as a [`Look`] (rendered whole: no band frame); 0 keeps none.
    keep_every: usize,
    /// Frames looked at, kept or not.
    looked: usize,
    look: Option<Look>,
    last_detect_s: f64,
}

impl VisionNav {
    /// An estimator looking through `camera` (forward mount) at `scene`'s world.
    pub fn new(p: VisionParams, camera: Camera, scene: Scene, rng: ChaCha8Rng) -> VisionNav {
        let runway_width_m = RunwayParams::default().model.width_m;
        VisionNav {
            p,
            vision: ApproachVision::new(p.approach, RunwayParams::default(), camera),
            nav: RunwayNav::new(p.nav, camera, runway_width_m),
            scene,
            source: None,
            failure: None,
            rays: Rays::one_per_pixel(&camera),
            rng,
            pending: Vec::new(),
            next_frame: 0.0,
            next_runway: 0.0,
            last_t: 0.0,
            next_velocity: 0.0,
            stats: VisionStats::default(),
            keep_every: 0,
            looked: 0,
            look: None,
            last_detect_s: 0.0,
        }
    }

    /// The same looking at `source`'s frames instead of the scene's (whole frames: no band
    /// frames), of a runway `runway_width_m` wide; `scene` is then only the scene's record.
    pub fn with_source(
        p: VisionParams,
        camera: Camera,
        scene: Scene,
        rng: ChaCha8Rng,
        source: Box<dyn FrameSource>,
        runway_width_m: f64,
    ) -> VisionNav {
        let mut params = RunwayParams::default();
        params.model.width_m = runway_width_m;
        let p = VisionParams {
            band_frames: false,
            ..p
        };
        VisionNav {
            vision: ApproachVision::new(p.approach, params, camera),
            nav: RunwayNav::new(p.nav, camera, runway_width_m),
            source: Some(source),
            ..VisionNav::new(p, camera, scene, rng)
        }
    }

    /// Why the frames stopped coming, once (the flight is to stop on it).
    pub fn take_failure(&mut self) -> Option<crate::SimError> {
        self.failure.take()
    }

    /// Keeps every `every`-th frame (1: all) and what was found on it, for
    /// [`VisionNav::take_look`]. A kept frame is rendered whole (the flight is the same bit for
    /// bit: see `band_frames`).
    pub fn keep_looks(&mut self, every: usize) {
        self.keep_every = every;
    }

    /// The frame looked at since the last call, if any (with [`VisionNav::keep_looks`]).
    pub fn take_look(&mut self) -> Option<Look> {
        self.look.take()
    }

    /// The estimator's state, when there is an estimate.
    pub fn state(&self) -> Option<alight_estimate::runway_nav::RunwayState> {
        self.nav.state()
    }

    /// The estimate at time `t` (seconds) for an aircraft truly in `truth` at airspeed `va`;
    /// `None` until the runway has been seen once.
    pub fn step(&mut self, t: f64, truth: &State, va: f64) -> Option<Estimate> {
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        // the sensors: what an autopilot reads, drawn from the truth
        let gyro = truth.rates
            + Vector3::new(
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
            ) * self.p.gyro_noise;
        let va_meas = va + gaussian(&mut self.rng) * self.p.airspeed_noise;
        let sv = self.p.nav.velocity_sigma_mps;
        let mut velocity = None;
        if sv > 0.0 && t + 1e-9 >= self.next_velocity {
            self.next_velocity += 1.0 / self.p.nav.velocity_hz.max(1e-3);
            let noise = Vector3::new(
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
            ) * sv;
            velocity = Some(truth.attitude * truth.velocity + noise);
        }
        self.nav.propagate(dt, &gyro, va_meas, velocity);
        if t + 1e-9 >= self.next_frame {
            let period = 1.0 / self.p.horizon_hz.max(self.p.runway_hz);
            self.next_frame += period;
            self.look(t, truth);
        }
        self.apply_ready(t);
        let estimate = self.nav.record(micros(t), &gyro, va_meas)?;
        self.stats.since_runway_s = estimate.fix_age_s;
        let w = self.nav.wind_ned();
        self.stats.wind_ned = [w.x, w.y, w.z];
        self.stats.restarts = self.nav.restarts;
        self.stats.horizon_restarts = self.nav.horizon_restarts;
        Some(estimate)
    }

    /// What the estimator says that steers the looking.
    fn hint(&self) -> NavHint {
        NavHint {
            has_estimate: self.nav.has_estimate(),
            refusals: self.nav.refusals(),
            threshold_in_view: self.nav.threshold_in_view(),
            height_m: self.nav.height_m(),
        }
    }

    /// Renders the camera's frame from the truth and runs the detectors due.
    fn look(&mut self, t: f64, truth: &State) {
        let m = nalgebra::Rotation3::from_scaled_axis(Vector3::from(self.p.camera_misalignment));
        self.scene.pose = camera_pose_misaligned(truth, &m);
        let ready = t + self.p.latency_s;
        let runway_due = t + 1e-9 >= self.next_runway;
        let keep = self.keep_every > 0 && self.looked.is_multiple_of(self.keep_every);
        self.looked += 1;
        if !runway_due && self.p.band_frames && !keep && self.look_at_band(ready, t) {
            return;
        }
        let clock = std::time::Instant::now();
        let shot = match self.source.as_mut() {
            Some(source) => source.frame(&self.scene.pose).map_err(|e| {
                self.failure.get_or_insert(e);
            }),
            None => shoot_rays(&self.scene, &self.rays, &mut self.rng).map_err(|_| ()),
        };
        let render_s = clock.elapsed().as_secs_f64();
        self.stats.render_s += render_s;
        let Ok(frame) = shot else {
            return;
        };
        self.stats.frames += 1;
        self.detect(t, ready, runway_due, &frame);
        if keep {
            let (horizon, runway) = self.vision.seen();
            let (horizon, runway) = (horizon.cloned(), runway.cloned());
            self.look = Some(Look {
                time_s: t,
                horizon,
                runway,
                runway_frame: runway_due,
                render_s,
                detect_s: self.last_detect_s,
                frame,
            });
        }
    }

    /// Runs the detector due on a whole frame captured at `t`, its fixes ready at `ready`.
    fn detect(&mut self, t: f64, ready: f64, runway_due: bool, frame: &GrayImage) {
        let hint = self.hint();
        let clock = std::time::Instant::now();
        if runway_due {
            self.next_runway += 1.0 / self.p.runway_hz;
            let out = self.vision.runway_frame(frame, micros(t), &hint);
            let spent = clock.elapsed().as_secs_f64();
            self.last_detect_s = spent;
            if out.to_horizon {
                self.stats.horizon_s += spent;
            } else {
                self.stats.runway_s += spent;
            }
            self.stats.runway_searches += out.searched as usize;
            if let Some(fix) = out.runway {
                self.pending.push(Pending::Runway(ready, fix));
                self.stats.runway_fixes += 1;
            }
            if let Some(fix) = out.horizon {
                self.pending.push(Pending::Horizon(ready, fix));
                self.stats.horizon_fixes += 1;
            }
            return;
        }
        let found = self.vision.horizon_frame(frame, micros(t), &hint);
        self.last_detect_s = clock.elapsed().as_secs_f64();
        self.stats.horizon_s += self.last_detect_s;
        if let Some(fix) = found {
            self.pending.push(Pending::Horizon(ready, fix));
            self.stats.horizon_fixes += 1;
        }
    }

    /// A horizon-only frame rendered in the band of rows the tracker reads, and tracked: true
    /// when that settled the frame. False (a search due, the track lost, or rows read outside
    /// the band) leaves the generator where the frame began, for the whole frame to be shot.
    fn look_at_band(&mut self, ready: f64, t: f64) -> bool {
        // the second refine pass and the trace move at most a few pixels past the first band
        const MARGIN_PX: f64 = 6.0;
        let Some(want) = self.vision.horizon_mut().rows_to_follow(MARGIN_PX) else {
            return false;
        };
        let start = self.rng.get_word_pos();
        let clock = std::time::Instant::now();
        let shot = shoot_rays_rows(&self.scene, &self.rays, &mut self.rng, want);
        self.stats.render_s += clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let found = match &shot {
            Ok((frame, rows)) => self.vision.horizon_mut().follow_within(frame, rows.clone()),
            Err(_) => None,
        };
        self.stats.horizon_s += clock.elapsed().as_secs_f64();
        let Some(found) = found else {
            self.rng.set_word_pos(start);
            self.stats.band_misses += 1;
            return false;
        };
        self.stats.frames += 1;
        self.stats.band_frames += 1;
        if let Some(fix) = self
            .vision
            .horizon_fix(&found, micros(t), self.nav.height_m())
        {
            self.pending.push(Pending::Horizon(ready, fix));
            self.stats.horizon_fixes += 1;
        }
        true
    }

    /// Hands the estimator the fixes whose latency has passed, in the order they were made.
    fn apply_ready(&mut self, t: f64) {
        let mut i = 0;
        while i < self.pending.len() {
            if self.pending[i].ready() > t + 1e-9 {
                i += 1;
                continue;
            }
            match self.pending.remove(i) {
                Pending::Runway(_, fix) => self.nav.take_runway(&fix),
                Pending::Horizon(_, fix) => {
                    if self.nav.take_horizon(&fix) == HorizonOutcome::Refused {
                        self.vision.horizon_refused();
                    }
                }
            }
        }
    }
}

impl crate::landing::Estimator for VisionNav {
    fn estimate(&mut self, t: f64, state: &State, va: f64) -> Option<Estimate> {
        self.step(t, state, va)
    }

    fn failure(&mut self) -> Option<crate::SimError> {
        self.take_failure()
    }
}
