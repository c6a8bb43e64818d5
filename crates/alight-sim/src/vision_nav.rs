//! The autopilot's estimates from vision, in the loop: frames rendered from the true state by
//! the scene renderer, the runway detector (2 Hz by default: the full pose) and the horizon
//! tracker (10 Hz: roll and pitch; the region method's search, then its refinement around the
//! last line) run on them, their fixes applied at capture time after a latency, and the estimate
//! propagated in between by the rate gyros and either the autopilot's satellite-aided velocity
//! (by default) or the airspeed and the wind the fixes imply. The truth
//! is used only to draw the frames and the gyro, airspeed and velocity readings (with noise),
//! never handed to the autopilot; the position relative to the runway comes from vision alone.
//!
//! Delayed fixes: each fix is compared with the estimate kept for its capture time; the
//! difference is added to the current estimate (the propagation since capture is kept).

use crate::fixed_wing::State;
use crate::render::{CameraPose, Rays};
use crate::scenario::{shoot_rays, shoot_rays_rows, Scene};
use crate::sensor::gaussian;
use alight_control::cascade::Estimate;
use alight_detect::horizon::region::RegionParams;
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_geometry::attitude::attitude_from_horizon;
use alight_geometry::frames::{attitude_from_world_from_cam, Euler, Mount};
use alight_geometry::Camera;
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// Rates, latency and sensor noise of the vision estimator.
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
    /// Growth of the dead reckoning's position variance, m^2/s.
    pub drift_m2_per_s: f64,
    /// Share of a runway fix's attitude difference taken.
    pub attitude_gain: f64,
    /// The aircraft's angle of attack on the approach (from its trim), radians: the dead
    /// reckoning's flight path is the pitch minus it.
    pub alpha_trim: f64,
    /// Share of a fix's position difference per second since the last taken as wind.
    pub wind_gain: f64,
    /// Largest roll or pitch difference of a horizon fix from the estimate, radians.
    pub horizon_gate: f64,
    /// Within this distance of the threshold (estimated), metres, the runway is no longer
    /// looked for once the threshold is under the nose.
    pub under_nose_m: f64,
    /// Floor of a runway fix's distance sigma, as a share of the distance.
    pub range_sigma: f64,
    /// Runway fixes refused in a row before the runway is searched for afresh.
    pub refusals_before_search: usize,
    /// Largest attitude difference (rotation angle) of a runway fix from the estimate, radians:
    /// a pose that far from the gyro-held attitude fitted something else, and is refused whole.
    pub pose_attitude_gate: f64,
    /// Largest attitude difference (rotation angle) of a refused fresh fix from the estimate
    /// that may still count toward a restart of the estimate, radians.
    pub restart_attitude_gate: f64,
    /// Share of a horizon fix's roll and pitch difference taken.
    pub horizon_gain: f64,
    /// With the threshold under the nose (no runway fixes any more): this many refused horizon
    /// fixes since the last one taken, each offset from the gyro-held attitude by at most
    /// `horizon_restart_max` (farther ones are left out, not counted), that agree on one offset
    /// (within `horizon_restart_spread`) correct the attitude by it whole: the estimate, not the
    /// horizon, is then what is wrong.
    pub horizon_restart_fixes: usize,
    /// Largest offset of such a correction, radians.
    pub horizon_restart_max: f64,
    /// Largest spread of those offsets about their median, radians.
    pub horizon_restart_spread: f64,
    /// Tracked horizon frames between whole-frame searches. A tracked line the gate refuses
    /// starts a search at once, so this only bounds how long an accepted track goes unchecked.
    pub horizon_search_every: u32,
    /// Noise of the autopilot's satellite-aided velocity, m/s, one sigma per reading (0: no
    /// such velocity; the dead reckoning then flies on the airspeed and the wind estimate).
    pub velocity_sigma_mps: f64,
    /// Rate of those velocity readings, Hz.
    pub velocity_hz: f64,
    /// The camera's true mount against the nominal one the estimator assumes: a rotation vector
    /// in the body frame, radians (a misalignment the calibration missed).
    pub camera_misalignment: [f64; 3],
    /// Render a frame only the horizon tracker reads (not a runway frame) just in the band of
    /// rows a tracked step reads. When the track fails or reads outside the band, the whole
    /// frame is rendered and the step is run again on it, so the flight is the same bit for bit
    /// either way (a test holds it); only the time differs.
    pub band_frames: bool,
}

impl Default for VisionParams {
    fn default() -> Self {
        VisionParams {
            runway_hz: 2.0,
            horizon_hz: 10.0,
            latency_s: 0.05,
            gyro_noise: 0.002,
            airspeed_noise: 0.2,
            drift_m2_per_s: 4.0,
            attitude_gain: 0.5,
            alpha_trim: 0.0,
            wind_gain: 0.1,
            // the tracked horizon agrees with the gyro-held attitude within 0.7 deg 98 times in
            // a hundred; a near field's edge taken for it 120 m out, 4.9 deg off in pitch, went
            // through a 5 deg gate and rolled the estimate off by 6 deg before touchdown
            horizon_gate: 2.5f64.to_radians(),
            pose_attitude_gate: 3f64.to_radians(),
            restart_attitude_gate: 15f64.to_radians(),
            under_nose_m: 300.0,
            range_sigma: 0.1,
            refusals_before_search: 3,
            horizon_gain: 0.3,
            horizon_restart_fixes: 5,
            horizon_restart_max: 5f64.to_radians(),
            horizon_restart_spread: 0.5f64.to_radians(),
            horizon_search_every: 100,
            velocity_sigma_mps: 0.1,
            velocity_hz: 5.0,
            camera_misalignment: [0.0; 3],
            band_frames: true,
        }
    }
}

/// The navigation estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Nav {
    position: Vector3<f64>,
    velocity_ned: Vector3<f64>,
    attitude: UnitQuaternion<f64>,
    /// Wind estimate, NED m/s (the drift the fixes show beyond the dead reckoning).
    wind_ned: Vector3<f64>,
    /// Position variance along x, y, z, m^2.
    variance: Vector3<f64>,
}

enum Fix {
    Pose {
        position: Vector3<f64>,
        /// One-sigma position uncertainty along x, y, z, metres.
        sigma: Vector3<f64>,
        attitude: Euler,
        /// From a detection afresh, not from tracking the last fix.
        fresh: bool,
    },
    Level {
        roll: f64,
        pitch: f64,
    },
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

/// The estimator.
pub struct VisionNav {
    p: VisionParams,
    camera: Camera,
    scene: Scene,
    rays: Rays,
    runway: RunwayDetector,
    /// Width of the runway the detector looks for, metres.
    runway_width_m: f64,
    horizon: HorizonTracker,
    rng: ChaCha8Rng,
    nav: Option<Nav>,
    history: VecDeque<(f64, Nav)>,
    pending: Vec<(f64, f64, Fix)>,
    next_frame: f64,
    next_runway: f64,
    last_runway: f64,
    last_t: f64,
    tracking: bool,
    /// The last satellite-aided velocity reading, NED m/s, and when the next is due.
    velocity: Option<Vector3<f64>>,
    next_velocity: f64,
    /// Runway fixes refused in a row by the outlier gate.
    refusals: usize,
    /// The fresh detections among them.
    recheck: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Before the estimate starts: the last fresh fix, waiting for a second to agree.
    candidate: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    /// The roll and pitch offsets (radians) of the last horizon fixes refused under the nose
    /// since one was taken (those within `horizon_restart_max`).
    level_refused: Vec<(f64, f64)>,
    /// Before the estimate starts: the last horizon's roll and pitch (radians) and its capture
    /// time, which the first pose's attitude must agree with.
    level_before: Option<(f64, f64, f64)>,
    /// What vision did so far.
    pub stats: VisionStats,
}

impl VisionNav {
    /// An estimator looking through `camera` (forward mount) at `scene`'s world.
    pub fn new(p: VisionParams, camera: Camera, scene: Scene, rng: ChaCha8Rng) -> VisionNav {
        VisionNav {
            p,
            runway: RunwayDetector::new(RunwayParams::default(), camera),
            runway_width_m: RunwayParams::default().model.width_m,
            horizon: {
                let mut h =
                    HorizonTracker::new(RegionParams::first_step(), camera.width, camera.height);
                h.reinit_every = p.horizon_search_every;
                // the estimator gates each horizon against the gyro-held attitude instead
                h.max_move_px = f64::INFINITY;
                h
            },
            camera,
            scene,
            rays: Rays::one_per_pixel(&camera),
            rng,
            nav: None,
            history: VecDeque::new(),
            pending: Vec::new(),
            next_frame: 0.0,
            next_runway: 0.0,
            last_runway: f64::NEG_INFINITY,
            last_t: 0.0,
            tracking: false,
            velocity: None,
            next_velocity: 0.0,
            refusals: 0,
            recheck: Vec::new(),
            candidate: None,
            level_before: None,
            level_refused: Vec::new(),
            stats: VisionStats::default(),
        }
    }

    /// The estimate at time `t` (seconds) for an aircraft truly in `truth` at airspeed `va`;
    /// `None` until the runway has been seen once.
    pub fn step(&mut self, t: f64, truth: &State, va: f64) -> Option<Estimate> {
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        let gyro = truth.rates
            + Vector3::new(
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
            ) * self.p.gyro_noise;
        let va_meas = va + gaussian(&mut self.rng) * self.p.airspeed_noise;
        let sv = self.p.velocity_sigma_mps;
        if sv > 0.0 && t + 1e-9 >= self.next_velocity {
            self.next_velocity += 1.0 / self.p.velocity_hz.max(1e-3);
            let noise = Vector3::new(
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
                gaussian(&mut self.rng),
            ) * sv;
            self.velocity = Some(truth.attitude * truth.velocity + noise);
        }
        if let Some(n) = self.nav.as_mut() {
            n.attitude *= UnitQuaternion::from_scaled_axis(gyro * dt);
            match self.velocity {
                // the autopilot's own velocity: the position drifts by its noise alone
                Some(v) => {
                    n.velocity_ned = v;
                    n.variance += Vector3::repeat(sv * sv * dt / self.p.velocity_hz.max(1e-3));
                }
                None => {
                    // dead reckoning: the airspeed at the trim angle of attack in the body
                    // frame, plus the wind so far (which also takes up what the angle of attack
                    // is off by); it drifts with the unknown wind and gusts
                    let (sa, ca) = self.p.alpha_trim.sin_cos();
                    n.velocity_ned =
                        n.attitude * Vector3::new(va_meas * ca, 0.0, va_meas * sa) + n.wind_ned;
                    n.variance += Vector3::repeat(self.p.drift_m2_per_s * dt);
                }
            }
            n.position += n.velocity_ned * dt;
        }
        if t + 1e-9 >= self.next_frame {
            let period = 1.0 / self.p.horizon_hz.max(self.p.runway_hz);
            self.next_frame += period;
            self.look(t, truth);
        }
        self.apply_ready(t);
        let n = self.nav?;
        self.history.push_back((t, n));
        while self.history.len() > 200 {
            self.history.pop_front();
        }
        self.stats.since_runway_s = t - self.last_runway;
        self.stats.wind_ned = [n.wind_ned.x, n.wind_ned.y, n.wind_ned.z];
        let (roll, pitch, yaw) = n.attitude.euler_angles();
        let (d, y, h) = (-n.position.x, n.position.y, -n.position.z);
        Some(Estimate {
            heading: yaw,
            bank: roll,
            pitch,
            elevation: h.atan2(d),
            lateral: y.atan2(d),
            distance_m: d,
            lateral_m: y,
            height_m: h,
            climb_mps: -n.velocity_ned.z,
            airspeed: va_meas,
            rates: [gyro.x, gyro.y, gyro.z],
            fix_age_s: t - self.last_runway,
            course: self
                .velocity
                .is_some()
                .then(|| n.velocity_ned.y.atan2(n.velocity_ned.x)),
        })
    }

    /// Renders the camera's frame from the truth and runs the detectors due.
    fn look(&mut self, t: f64, truth: &State) {
        let m = nalgebra::Rotation3::from_scaled_axis(Vector3::from(self.p.camera_misalignment));
        self.scene.pose = camera_pose_misaligned(truth, &m);
        let ready = t + self.p.latency_s;
        let runway_due = t + 1e-9 >= self.next_runway;
        if !runway_due && self.p.band_frames && self.look_at_band(ready, t) {
            return;
        }
        let clock = std::time::Instant::now();
        let shot = shoot_rays(&self.scene, &self.rays, &mut self.rng);
        self.stats.render_s += clock.elapsed().as_secs_f64();
        let Ok(frame) = shot else {
            return;
        };
        self.stats.frames += 1;
        let clock = std::time::Instant::now();
        if runway_due {
            self.next_runway += 1.0 / self.p.runway_hz;
            if !self.threshold_in_view() {
                // the approach's last seconds: the threshold has left the view (under the
                // nose), the detector has nothing to fit; the horizon keeps the attitude
                self.tracking = false;
                let found = self.horizon.step(&frame, true);
                self.stats.horizon_s += clock.elapsed().as_secs_f64();
                self.take_horizon(found.ok().flatten(), ready, t);
                return;
            }
            let fresh = !(self.tracking && self.refusals < self.p.refusals_before_search);
            let found = if !fresh {
                self.runway.track(&frame)
            } else {
                self.stats.runway_searches += 1;
                // with an estimate, the tracked horizon has passed its attitude gate: the
                // runway is looked for below it alone
                match (self.nav.is_some(), self.horizon.last()) {
                    (true, Some(hz)) => self.runway.detect_under(&frame, hz),
                    _ => self.runway.detect(&frame),
                }
            };
            self.stats.runway_s += clock.elapsed().as_secs_f64();
            match found {
                Ok(Some(r)) => {
                    self.tracking = true;
                    let position = r.fit.pose.camera_position();
                    // runway-frame x, y, z sigmas from distance, lateral, height; doubled, as
                    // the fit's own covariance ignores correlated edge errors, and floored
                    let (_, lin) = r.sigmas;
                    let sigma = Vector3::new(lin[0], lin[1], lin[2]).map(|v| (2.0 * v).max(1.0));
                    let attitude = attitude_from_world_from_cam(
                        &r.fit.pose.rotation.inverse(),
                        &Mount::Forward,
                    );
                    self.pending.push((
                        ready,
                        t,
                        Fix::Pose {
                            position,
                            sigma,
                            attitude,
                            fresh,
                        },
                    ));
                    self.stats.runway_fixes += 1;
                }
                _ => self.tracking = false,
            }
            return;
        }
        let found = self.horizon.step(&frame, true);
        self.stats.horizon_s += clock.elapsed().as_secs_f64();
        self.take_horizon(found.ok().flatten(), ready, t);
    }

    /// A horizon-only frame rendered in the band of rows the tracker reads, and tracked: true
    /// when that settled the frame. False (a search due, the track lost, or rows read outside
    /// the band) leaves the generator where the frame began, for the whole frame to be shot.
    fn look_at_band(&mut self, ready: f64, t: f64) -> bool {
        // the second refine pass and the trace move at most a few pixels past the first band
        const MARGIN_PX: f64 = 6.0;
        let Some(want) = self.horizon.rows_to_follow(MARGIN_PX) else {
            return false;
        };
        let start = self.rng.get_word_pos();
        let clock = std::time::Instant::now();
        let shot = shoot_rays_rows(&self.scene, &self.rays, &mut self.rng, want);
        self.stats.render_s += clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let found = match &shot {
            Ok((frame, rows)) => self.horizon.follow_within(frame, rows.clone()),
            Err(_) => None,
        };
        self.stats.horizon_s += clock.elapsed().as_secs_f64();
        if found.is_none() {
            self.rng.set_word_pos(start);
            self.stats.band_misses += 1;
            return false;
        }
        self.stats.frames += 1;
        self.stats.band_frames += 1;
        self.take_horizon(found, ready, t);
        true
    }

    /// False once the estimate puts the aircraft within `under_nose_m` of the threshold and
    /// either threshold corner below the image (passed under the nose); true without an
    /// estimate. Farther out an estimate off to one side must not stop the looking.
    fn threshold_in_view(&self) -> bool {
        let Some(n) = self.nav else {
            return true;
        };
        if -n.position.x > self.p.under_nose_m {
            return true;
        }
        let pose = CameraPose {
            position_m: n.position,
            world_from_cam: nalgebra::Rotation3::from(n.attitude) * Mount::Forward.body_from_cam(),
        };
        let w2 = self.runway_width_m / 2.0;
        [-w2, w2].iter().all(|&y| {
            pose.project(&self.camera, &Vector3::new(0.0, y, 0.0))
                .is_some_and(|p| p.y < self.camera.height as f64)
        })
    }

    /// Queues the attitude of a horizon found on the frame captured at `t`, usable at `ready`.
    fn take_horizon(&mut self, found: Option<alight_detect::horizon::Horizon>, ready: f64, t: f64) {
        let height = self.nav.map(|n| -n.position.z);
        let Some(hz) = found else {
            return;
        };
        if let Some(a) = attitude_from_horizon(
            &self.camera,
            &Mount::Forward,
            &hz.line,
            &hz.covariance,
            &hz.sky_point,
            height,
        ) {
            self.pending.push((
                ready,
                t,
                Fix::Level {
                    roll: a.roll,
                    pitch: a.pitch,
                },
            ));
            self.stats.horizon_fixes += 1;
        }
    }

    /// Applies the fixes whose latency has passed, each against the estimate at its capture.
    fn apply_ready(&mut self, t: f64) {
        let mut i = 0;
        while i < self.pending.len() {
            if self.pending[i].0 > t + 1e-9 {
                i += 1;
                continue;
            }
            let (_, captured, fix) = self.pending.remove(i);
            let then = self
                .history
                .iter()
                .rev()
                .find(|(tt, _)| *tt <= captured + 1e-9)
                .map(|(_, n)| *n);
            match fix {
                Fix::Pose {
                    position,
                    sigma,
                    attitude,
                    fresh,
                } => {
                    let q_fix = UnitQuaternion::from_euler_angles(
                        attitude.roll,
                        attitude.pitch,
                        attitude.yaw,
                    );
                    // a refused fix fixes nothing: the coast (and the wind's share) counts
                    // from the last fix taken
                    let mut taken_fix = true;
                    match (self.nav.as_mut(), then) {
                        (Some(n), Some(then)) => {
                            // a Kalman update per axis: the dead reckoning's variance against
                            // the fix's. A fix beyond five sigmas of both on any axis, or turned
                            // off the gyro-held attitude by more than the gate, is refused whole:
                            // a range that fails and a height that passes come from one misfit
                            let miss = position - then.position;
                            let turned = q_fix.angle_to(&then.attitude);
                            // the distance's sigma floored at the share `range_sigma` of the
                            // estimated distance (a runway a few pixels wide gives its range
                            // from its width, a pixel of it a tenth); of the estimate's, not
                            // the fix's own, which a threshold found at the aiming point's
                            // paint would widen to let itself through
                            let mut sigma = sigma;
                            sigma.x = sigma.x.max(self.p.range_sigma * then.position.x.abs());
                            let r = sigma.component_mul(&sigma);
                            let refused = turned > self.p.pose_attitude_gate
                                || (0..3)
                                    .any(|k| miss[k].abs() > 5.0 * (n.variance[k] + r[k]).sqrt());
                            let mut taken = Vector3::zeros();
                            if !refused {
                                for k in 0..3 {
                                    let gain = n.variance[k] / (n.variance[k] + r[k]);
                                    taken[k] = gain * miss[k];
                                    n.variance[k] *= 1.0 - gain;
                                }
                                n.position += taken;
                                n.attitude = n.attitude.nlerp(
                                    &(q_fix * then.attitude.inverse() * n.attitude),
                                    self.p.attitude_gain,
                                );
                            }
                            // dead reckoning on the airspeed: what keeps being corrected is
                            // wind (the satellite-aided velocity has the wind in it already)
                            if self.velocity.is_none() {
                                let since = (captured - self.last_runway).clamp(0.1, 5.0);
                                n.wind_ned += taken * (self.p.wind_gain / since);
                            }
                            // three refusals in a row: the runway is looked for afresh, and
                            // three fresh detections on one track that the estimate refuses
                            // too mean the estimate is what is wrong (it began on a strip taken
                            // for the runway): it starts again from them
                            if !refused {
                                self.refusals = 0;
                                self.recheck.clear();
                            } else {
                                taken_fix = false;
                                self.refusals += 1;
                                // a fix far from the gyro-held attitude is no restart (a pose of
                                // the threshold under the nose, rolled over, had been taken and
                                // rolled the aircraft with it); a few degrees off may be the
                                // estimate's own error, which the restart mends
                                if fresh && turned <= self.p.restart_attitude_gate {
                                    self.recheck.push((captured, position, sigma));
                                    if self.recheck.len() > 3 {
                                        self.recheck.remove(0);
                                    }
                                    if consistent(&self.recheck) {
                                        n.position += position - then.position;
                                        n.attitude = q_fix * then.attitude.inverse() * n.attitude;
                                        n.variance = sigma.component_mul(&sigma);
                                        self.refusals = 0;
                                        self.recheck.clear();
                                        self.stats.restarts += 1;
                                        taken_fix = true;
                                    }
                                }
                            }
                        }
                        _ => {
                            // the estimate starts from two detections on one track (a single
                            // false one, a field taken for a runway far nearer, would start it
                            // low and turn the approach into a go-around)
                            // and its attitude level with the horizon seen just before (two
                            // agreeing detections of a strip seen askew had started it rolled
                            // 25 deg, and the autopilot flew that bank)
                            let level = self.level_before.is_none_or(|(t0, roll, pitch)| {
                                captured - t0 > 1.0
                                    || ((attitude.roll - roll).abs() < self.p.horizon_gate
                                        && (attitude.pitch - pitch).abs() < self.p.horizon_gate)
                            });
                            let confirmed = level
                                && self.candidate.is_some_and(|(t0, p0, s0)| {
                                    agree(&(t0, p0, s0), &(captured, position, sigma))
                                });
                            self.candidate = Some((captured, position, sigma));
                            if !confirmed {
                                continue;
                            }
                            self.nav = Some(Nav {
                                position,
                                velocity_ned: Vector3::zeros(),
                                attitude: q_fix,
                                wind_ned: Vector3::zeros(),
                                variance: sigma.component_mul(&sigma),
                            });
                        }
                    }
                    if taken_fix {
                        self.last_runway = captured;
                    }
                }
                Fix::Level { roll, pitch } => {
                    if self.nav.is_none() {
                        self.level_before = Some((captured, roll, pitch));
                    }
                    // only with the threshold under the nose is there no runway fix to mend
                    // an attitude the horizon walked off
                    let under_nose = !self.threshold_in_view();
                    if let (Some(n), Some(then)) = (self.nav.as_mut(), then) {
                        // a horizon that disagrees with the gyro-held attitude by more than the
                        // gate is something else (a treeline, the runway's edge): refused
                        let (r0, p0, y0) = then.attitude.euler_angles();
                        let gate = self.p.horizon_gate;
                        let (dr, dp) = (roll - r0, pitch - p0);
                        if dr.abs() < gate && dp.abs() < gate {
                            let fixed = UnitQuaternion::from_euler_angles(roll, pitch, y0);
                            n.attitude = n.attitude.nlerp(
                                &(fixed * then.attitude.inverse() * n.attitude),
                                self.p.horizon_gain,
                            );
                            self.level_refused.clear();
                        } else {
                            // the tracker follows that line: look for the horizon afresh
                            self.horizon.reset();
                            // horizons found afresh that keep agreeing on one offset, with the
                            // threshold under the nose, mean the estimate is off (in the flare,
                            // wrong lines within the gate had walked it 3.5 deg off in roll,
                            // and the right ones were refused from then on). Not farther out:
                            // a near field's edge, steady over five frames 120 m out, had been
                            // taken so and pitched the estimate 8 deg
                            let near = self.p.horizon_restart_max;
                            if under_nose && dr.abs() <= near && dp.abs() <= near {
                                self.level_refused.push((dr, dp));
                            }
                            let k = self.p.horizon_restart_fixes.max(1);
                            if self.level_refused.len() > k {
                                self.level_refused.remove(0);
                            }
                            if self.level_refused.len() == k {
                                if let Some((mr, mp)) = agreed_offset(
                                    &self.level_refused,
                                    self.p.horizon_restart_spread,
                                ) {
                                    let fixed =
                                        UnitQuaternion::from_euler_angles(r0 + mr, p0 + mp, y0);
                                    n.attitude = fixed * then.attitude.inverse() * n.attitude;
                                    self.level_refused.clear();
                                    self.stats.horizon_restarts += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The median roll and pitch offset of `offsets` (radians) when every one lies within
/// `spread` of it on both axes.
fn agreed_offset(offsets: &[(f64, f64)], spread: f64) -> Option<(f64, f64)> {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    if offsets.is_empty() {
        return None;
    }
    let mr = median(offsets.iter().map(|o| o.0).collect());
    let mp = median(offsets.iter().map(|o| o.1).collect());
    offsets
        .iter()
        .all(|o| (o.0 - mr).abs() <= spread && (o.1 - mp).abs() <= spread)
        .then_some((mr, mp))
}

/// Two fixes (capture time, position, sigmas), the second later, on one track: moved along the
/// runway by what 10-60 m/s flies in the time between, and across and in height by no more
/// than, each within three sigmas of both fixes and 5% of the distance.
fn agree(a: &(f64, Vector3<f64>, Vector3<f64>), b: &(f64, Vector3<f64>, Vector3<f64>)) -> bool {
    let (dt, d) = (b.0 - a.0, b.1 - a.1);
    if dt <= 1e-6 {
        return false;
    }
    let tol = |k: usize| 3.0 * (a.2[k] + b.2[k]) + 0.05 * b.1.x.abs();
    (10.0 * dt - tol(0)..=60.0 * dt + tol(0)).contains(&d.x)
        && d.y.abs() <= tol(1)
        && d.z.abs() <= tol(2)
}

/// Three fixes (capture time, position, sigmas) on one straight track at a speed an approach
/// flies (10-60 m/s along the runway): the middle one within three of its sigmas (and 2% of
/// the distance) of where the outer two put it.
fn consistent(fixes: &[(f64, Vector3<f64>, Vector3<f64>)]) -> bool {
    let [(t1, p1, _), (t2, p2, s2), (t3, p3, _)] = fixes else {
        return false;
    };
    if t3 - t1 <= 1e-6 {
        return false;
    }
    let speed = (p3.x - p1.x) / (t3 - t1);
    let at = p1 + (p3 - p1) * ((t2 - t1) / (t3 - t1));
    (10.0..=60.0).contains(&speed)
        && (0..3).all(|k| (p2[k] - at[k]).abs() <= 3.0 * s2[k] + 0.02 * p2.x.abs())
}

#[cfg(test)]
mod tests {
    use super::{agree, agreed_offset, consistent};
    use nalgebra::Vector3;

    #[test]
    fn refused_horizons_agree_on_one_offset_only_within_the_spread() {
        let d = |r: f64, p: f64| (r.to_radians(), p.to_radians());
        let spread = 0.5f64.to_radians();
        // five fresh horizons 3.4 deg right of the estimate in roll, 1.4 deg down in pitch
        let steady = [
            d(3.4, -1.4),
            d(3.6, -1.3),
            d(3.2, -1.5),
            d(3.5, -1.4),
            d(3.3, -1.2),
        ];
        let (r, p) = agreed_offset(&steady, spread).unwrap();
        assert!((r.to_degrees() - 3.4).abs() < 1e-9 && (p.to_degrees() + 1.4).abs() < 1e-9);
        // a near field's edge wandering from frame to frame is no offset to take
        let wandering = [
            d(-5.1, 4.9),
            d(-5.0, 5.0),
            d(-3.7, 4.6),
            d(-4.4, 5.3),
            d(-4.9, 4.8),
        ];
        assert!(agreed_offset(&wandering, spread).is_none());
        assert!(agreed_offset(&[], spread).is_none());
    }

    #[test]
    fn three_fixes_on_one_track_agree_and_a_misplaced_one_does_not() {
        let s = Vector3::new(20.0, 2.0, 2.0);
        let at = |t: f64| Vector3::new(-1200.0 + 25.0 * t, 3.0, 60.0 - 1.3 * t);
        let track = [(0.0, at(0.0), s), (0.5, at(0.5), s), (1.5, at(1.5), s)];
        assert!(consistent(&track));
        // the middle fix on a strip 300 m further on: the runway's threshold misplaced
        let mut off = track;
        off[1].1.x += 300.0;
        assert!(!consistent(&off));
        // standing still is no approach
        let still = [(0.0, at(0.0), s), (0.5, at(0.0), s), (1.0, at(0.0), s)];
        assert!(!consistent(&still));
        assert!(!consistent(&track[..2]));
    }

    #[test]
    fn a_second_detection_confirms_the_first_and_a_false_one_does_not() {
        let s = Vector3::new(20.0, 2.0, 3.0);
        let first = (0.0, Vector3::new(-1500.0, 54.0, -57.0), s);
        // half a second on at 25 m/s, a little noise
        let next = (0.5, Vector3::new(-1490.0, 55.0, -56.0), s);
        assert!(agree(&first, &next));
        // a field taken for the runway 535 m out, 11 m up (a campaign run's first fix)
        let field = (0.5, Vector3::new(-535.0, 46.0, -11.0), s);
        assert!(!agree(&first, &field));
        assert!(!agree(&field, &first));
        // the same instant, or going backwards, is no track
        assert!(!agree(&first, &(0.0, first.1, s)));
        assert!(!agree(&next, &first));
    }
}
