//! A fixed-wing approach and landing flown by the cascaded autopilot: the loop of flight model,
//! wind, actuators and autopilot at the control rate, the estimates coming from a caller's
//! estimator (the truth in tests of the control laws, the vision pipeline in the full loop), and
//! the touchdown judged from the truth.
//!
//! The runway frame is the world frame here: origin at the threshold's centre, x north along the
//! centreline (the landing direction), y east, z down (CONVENTIONS.md). The gear's contact point
//! is `gear_height_m` below the centre of gravity.

use crate::fixed_wing::{air_data, rk4_step, trim, Actuators, Airframe, State};
use crate::wind::{Dryden, Turbulence, Wind, WindModel};
use crate::SimError;
use alight_control::cascade::{Autopilot, Command, Estimate, Gains, Guidance};
use alight_control::Controls;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// An approach to fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    /// Start: distance before the threshold along the centreline, metres.
    pub start_distance_m: f64,
    /// Start: offset right of the centreline, metres.
    pub start_lateral_m: f64,
    /// Start: height above the glide path, metres.
    pub start_height_offset_m: f64,
    /// Glide-path angle, radians.
    pub glide: f64,
    /// Approach airspeed, m/s.
    pub airspeed: f64,
    /// Aiming point of the glide path past the threshold, metres.
    pub aim_m: f64,
    /// Steady wind, NED m/s (east is a crosswind from the left).
    pub wind_ned: Vector3<f64>,
    /// Turbulence.
    pub turbulence: Dryden,
    /// Seed of the turbulence.
    pub seed: u64,
    /// Control rate, Hz.
    pub control_hz: f64,
    /// Height of the gear's contact point below the centre of gravity, metres.
    pub gear_height_m: f64,
    /// Longest simulated time, seconds.
    pub max_time_s: f64,
}

impl Default for Approach {
    /// The default scenario: 1.5 km out on a 3 deg path at 25 m/s, a 2 m/s crosswind from the
    /// left and light turbulence, 50 Hz control.
    fn default() -> Self {
        Approach {
            start_distance_m: 1500.0,
            start_lateral_m: 0.0,
            start_height_offset_m: 0.0,
            glide: 3f64.to_radians(),
            airspeed: 25.0,
            aim_m: 150.0,
            wind_ned: Vector3::new(0.0, 2.0, 0.0),
            turbulence: Dryden::light(),
            seed: 1,
            control_hz: 50.0,
            gear_height_m: 0.25,
            max_time_s: 200.0,
        }
    }
}

/// How a flight ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Touched down within the gear's and wings' limits.
    Landed,
    /// Climbed away (the approach was abandoned).
    GoAround,
    /// Touched down too hard, wing or nose first, or hit the ground before the runway.
    Crash,
    /// Stopped in the air by its operator (the flight was not finished).
    Aborted,
}

/// What the autopilot was doing at a tick: the phases of an approach.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Not engaged yet: the operator has not handed the approach over.
    Standby,
    /// No estimate yet: the runway is being searched for, the trim held.
    Search,
    /// On the approach, on the estimates.
    Track,
    /// The flare.
    Flare,
    /// The approach abandoned: the climb-out.
    GoAround,
}

/// The touchdown, from the truth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Touchdown {
    /// Past the threshold, metres.
    pub along_m: f64,
    /// Right of the centreline, metres.
    pub lateral_m: f64,
    /// Sink rate, m/s.
    pub sink_rate_mps: f64,
    /// Bank, degrees.
    pub bank_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Heading relative to the runway, degrees.
    pub heading_deg: f64,
    /// Time since the start, seconds.
    pub time_s: f64,
}

/// One control tick of the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tick {
    /// Time, seconds.
    pub time_s: f64,
    /// True state.
    pub state: State,
    /// True airspeed, m/s.
    pub airspeed_mps: f64,
    /// What the autopilot was told (nothing before the first estimate).
    pub estimate: Option<Estimate>,
    /// What it commanded.
    pub command: Controls,
    /// What the autopilot was doing.
    pub phase: Phase,
}

/// The flight's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    /// How it ended.
    pub outcome: Outcome,
    /// The touchdown, when there was one.
    pub touchdown: Option<Touchdown>,
    /// Largest |bank| over the last 100 m of ground track before touchdown, degrees.
    pub max_abs_bank_last_100m_deg: f64,
    /// The log, one entry per control tick.
    pub log: Vec<Tick>,
}

/// Run `i` of a Monte Carlo campaign of `seed` about `base`: its start offsets (+-100 m lateral,
/// +-30 m vertical), its crosswind (up to 5 m/s either way) and its turbulence seed, with the
/// run's generator left where these draws end (the campaign draws the rest of the run from it).
/// Reproducible from `seed` and `i` alone, whatever the number of parallel jobs.
pub fn campaign_draw(base: &Approach, seed: u64, i: usize) -> (Approach, ChaCha8Rng) {
    use rand::Rng;
    let run_seed = seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
    let mut rng = crate::scenario::frame_rng(run_seed, u64::MAX);
    let ap = Approach {
        start_lateral_m: rng.random_range(-100.0..=100.0),
        start_height_offset_m: rng.random_range(-30.0..=30.0),
        wind_ned: Vector3::new(0.0, rng.random_range(-5.0..=5.0), 0.0),
        seed: run_seed,
        ..*base
    };
    (ap, rng)
}

/// The true estimate of a state (what a perfect sensor would report).
pub fn true_estimate(s: &State, airspeed: f64) -> Estimate {
    let (roll, pitch, yaw) = s.attitude.euler_angles();
    let d = -s.position.x;
    let h = -s.position.z;
    let v_ned = s.attitude * s.velocity;
    Estimate {
        heading: yaw,
        bank: roll,
        pitch,
        elevation: h.atan2(d),
        lateral: s.position.y.atan2(d),
        distance_m: d,
        lateral_m: s.position.y,
        height_m: h,
        climb_mps: -v_ned.z,
        airspeed,
        rates: [s.rates.x, s.rates.y, s.rates.z],
        fix_age_s: 0.0,
        course: Some(v_ned.y.atan2(v_ned.x)),
        sigma_m: [0.0; 3],
    }
}

/// The trimmed start of an approach, or `None` when the airframe cannot trim at its airspeed
/// and glide.
pub fn start(a: &Airframe, ap: &Approach) -> Option<(State, Controls)> {
    let t = trim(a, ap.airspeed, -ap.glide)?;
    let mut s = t.state;
    s.position = start_position(ap, start_height_m(ap));
    // in the air mass: the ground velocity differs by the wind, the body keeps its air data
    s.velocity += s.attitude.inverse() * ap.wind_ned;
    Some((s, t.controls))
}

/// Where an approach starts in the runway frame, `height_m` up (its distance out and offset).
pub fn start_position(ap: &Approach, height_m: f64) -> Vector3<f64> {
    Vector3::new(-ap.start_distance_m, ap.start_lateral_m, -height_m)
}

/// The height an approach starts at, metres: on its glide path toward the aiming point, offset
/// by the approach's own height offset.
pub fn start_height_m(ap: &Approach) -> f64 {
    (ap.start_distance_m + ap.aim_m) * ap.glide.tan() + ap.start_height_offset_m
}

/// A flight's trimmed start, as a flight model gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// The state at the start (runway frame).
    pub state: State,
    /// The controls that trim it.
    pub controls: Controls,
    /// The trim's angle of attack, radians.
    pub alpha: f64,
}

/// What touches the ground: the gear's contact point below the centre of gravity and the wing
/// span, metres (for the touchdown's judgement).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// The gear's contact point below the centre of gravity, metres.
    pub gear_height_m: f64,
    /// Wing span, metres.
    pub span_m: f64,
}

/// The aircraft's flight model a flight is flown in: the built-in Aerosonde ([`Aerosonde`]) or
/// another simulator's (JSBSim's, [`crate::jsbsim`]). Time comes in with each step.
pub trait Dynamics {
    /// Trims the aircraft for `ap` and puts it at the approach's start.
    ///
    /// # Errors
    /// [`SimError::Invalid`] when it cannot trim; the model's own failures.
    fn start(&mut self, ap: &Approach) -> Result<Start, SimError>;

    /// The true state now (runway frame).
    fn state(&self) -> State;

    /// The true airspeed now, m/s.
    fn airspeed(&self) -> f64;

    /// Flies `dt` seconds on the autopilot's `command` (surfaces in radians as
    /// [`Controls`] has them, throttle 0-1) and returns the state reached.
    ///
    /// # Errors
    /// The model's failures (a process gone, a state that is not finite).
    fn step(&mut self, command: &Controls, dt: f64) -> Result<State, SimError>;

    /// What touches the ground.
    fn body(&self) -> Body;

    /// The gear is on the ground (a rigid gear's contact point at the runway frame's plane, or
    /// the model's own wheels' weight on them).
    fn on_ground(&self) -> bool {
        -self.state().position.z <= self.body().gear_height_m
    }
}

/// The built-in flight model: the Aerosonde ([`Airframe::aerosonde`] or another [`Airframe`])
/// with hobby servos ([`Actuators`]), in the approach's steady wind and Dryden turbulence.
pub struct Aerosonde {
    airframe: Airframe,
    actuators: Actuators,
    wind: WindModel,
    gust: Wind,
    surfaces: Controls,
    state: State,
    gear_height_m: f64,
}

impl Aerosonde {
    /// `airframe` before its start.
    pub fn new(airframe: &Airframe) -> Aerosonde {
        let zero = Vector3::zeros();
        Aerosonde {
            airframe: *airframe,
            actuators: Actuators::default(),
            wind: WindModel {
                steady_ned: zero,
                turbulence: Turbulence::new(Dryden::calm(), ChaCha8Rng::seed_from_u64(0)),
            },
            gust: Wind {
                steady_ned: zero,
                gust_body: zero,
            },
            surfaces: Controls::default(),
            state: State {
                position: zero,
                velocity: zero,
                attitude: nalgebra::UnitQuaternion::identity(),
                rates: zero,
            },
            gear_height_m: 0.0,
        }
    }
}

impl Dynamics for Aerosonde {
    fn start(&mut self, ap: &Approach) -> Result<Start, SimError> {
        let a = &self.airframe;
        let trimmed = trim(a, ap.airspeed, -ap.glide).ok_or_else(|| SimError::Invalid {
            reason: format!(
                "the airframe cannot trim at {} m/s on a {:.1} deg path",
                ap.airspeed,
                ap.glide.to_degrees()
            ),
        })?;
        let (state, controls) = start(a, ap).expect("trimmed above");
        self.wind = WindModel {
            steady_ned: ap.wind_ned,
            turbulence: Turbulence::new(ap.turbulence, ChaCha8Rng::seed_from_u64(ap.seed)),
        };
        self.gust = Wind {
            steady_ned: ap.wind_ned,
            gust_body: Vector3::zeros(),
        };
        self.surfaces = controls;
        self.state = state;
        self.gear_height_m = ap.gear_height_m;
        Ok(Start {
            state,
            controls,
            alpha: trimmed.alpha,
        })
    }

    fn state(&self) -> State {
        self.state
    }

    fn airspeed(&self) -> f64 {
        air_data(&self.state, &self.gust).airspeed
    }

    fn step(&mut self, command: &Controls, dt: f64) -> Result<State, SimError> {
        let va = self.airspeed();
        self.surfaces = self.actuators.step(&self.surfaces, command, dt);
        self.gust = self.wind.step(va, dt);
        self.state = rk4_step(&self.airframe, &self.state, &self.surfaces, &self.gust, dt);
        Ok(self.state)
    }

    fn body(&self) -> Body {
        Body {
            gear_height_m: self.gear_height_m,
            span_m: self.airframe.b,
        }
    }
}

/// One control tick as a pilot is given it.
#[derive(Clone, Copy, Debug)]
pub struct ControlTick<'a> {
    /// Time since the start, seconds.
    pub t: f64,
    /// The aircraft's true state (a pilot reads what its sensors would).
    pub state: &'a State,
    /// True airspeed, m/s.
    pub va: f64,
    /// The tick's length, seconds.
    pub dt: f64,
}

/// A pilot's answer for a tick: the actuator commands and the estimate they were made on, or
/// why it cannot go on.
pub type PilotResult = Result<(Controls, Option<Estimate>), SimError>;

/// What flies the aircraft at each control tick: the cascade on an estimate in this process
/// ([`fly`]), or an autopilot's own inner loops on the attitude a flight runtime sends it.
pub trait Pilot {
    /// The actuator commands for the next `tick.dt` seconds, and the estimate they were made on,
    /// for the log.
    ///
    /// # Errors
    /// [`SimError`] when the pilot cannot go on (a link or a process gone).
    fn control(&mut self, tick: &ControlTick) -> PilotResult;

    /// It has abandoned the approach (the flight ends once it has climbed back to the start's
    /// height).
    fn going_around(&self) -> bool;

    /// It is flaring.
    fn flaring(&self) -> bool {
        false
    }

    /// It has been told to stop: the flight ends now, [`Outcome::Aborted`].
    fn stopped(&self) -> bool {
        false
    }
}

/// The phase of a pilot that flew a tick on `estimate`.
pub fn phase_of(pilot: &dyn Pilot, estimate: &Option<Estimate>) -> Phase {
    if pilot.going_around() {
        Phase::GoAround
    } else if pilot.flaring() {
        Phase::Flare
    } else if estimate.is_none() {
        Phase::Search
    } else {
        Phase::Track
    }
}

/// Where a [`Cascade`] pilot's estimates come from: the estimate at time `t` (seconds) for an
/// aircraft truly in `state` at airspeed `va` (m/s); `None` holds the last one.
pub trait Estimator {
    /// The estimate now, if there is a new one.
    fn estimate(&mut self, t: f64, state: &State, va: f64) -> Option<Estimate>;

    /// Why it cannot go on (its frames stopped coming), if so: the flight stops on it.
    fn failure(&mut self) -> Option<SimError> {
        None
    }
}

impl<F: FnMut(f64, &State, f64) -> Option<Estimate>> Estimator for F {
    fn estimate(&mut self, t: f64, state: &State, va: f64) -> Option<Estimate> {
        self(t, state, va)
    }
}

/// The cascade in this process on an estimator's estimates; the trim is held until the first.
pub struct Cascade<E> {
    pilot: Autopilot,
    command: Command,
    /// Where the estimates come from.
    pub estimator: E,
    est: Option<Estimate>,
    trim: Controls,
}

impl<E: Estimator> Cascade<E> {
    /// The cascade with `guidance` and `gains` flying `ap` on `estimator`, bumpless from the
    /// approach's trim; `None` when the airframe cannot trim for it.
    pub fn new(
        a: &Airframe,
        ap: &Approach,
        guidance: Guidance,
        gains: Gains,
        estimator: E,
    ) -> Option<Self> {
        let (s, trim_controls) = start(a, ap)?;
        let trim = Start {
            state: s,
            controls: trim_controls,
            alpha: 0.0,
        };
        Some(Self::from_start(&trim, ap, guidance, gains, estimator))
    }

    /// The cascade flying `ap` from a flight model's trimmed `start`, bumpless from its trim.
    pub fn from_start(
        start: &Start,
        ap: &Approach,
        guidance: Guidance,
        gains: Gains,
        estimator: E,
    ) -> Self {
        let trim_pitch = start.state.attitude.euler_angles().1;
        Cascade {
            pilot: Autopilot::new(guidance, gains, start.controls, trim_pitch),
            command: command_of(ap),
            estimator,
            est: None,
            trim: start.controls,
        }
    }

    /// Abandons the approach now (an operator's go-around).
    pub fn go_around(&mut self) {
        self.pilot.go_around();
    }
}

impl<E: Estimator> Pilot for Cascade<E> {
    fn control(&mut self, tick: &ControlTick) -> PilotResult {
        let ControlTick { t, state, va, dt } = *tick;
        if let Some(e) = self.estimator.estimate(t, state, va) {
            self.est = Some(e);
        }
        if let Some(failure) = self.estimator.failure() {
            return Err(failure);
        }
        let cmd = match &self.est {
            Some(e) => self.pilot.update(e, &self.command, dt),
            None => self.trim,
        };
        Ok((cmd, self.est))
    }

    fn going_around(&self) -> bool {
        self.pilot.going_around()
    }

    fn flaring(&self) -> bool {
        self.pilot.flaring()
    }
}

/// The approach's command to the cascade: its glide path, airspeed and aiming point, and the
/// touchdown's sink, m/s.
pub fn command_of(ap: &Approach) -> Command {
    Command {
        elevation: ap.glide,
        airspeed: ap.airspeed,
        aim_m: ap.aim_m,
        touchdown_sink_mps: 0.15,
    }
}

/// Flies `ap` with `guidance`, the autopilot told whatever `estimator(time, state)` returns.
/// `None` from the estimator holds the last estimate, propagated by nothing (the caller's
/// estimator owns propagation). `None` when the airframe cannot trim for the approach.
pub fn fly(
    a: &Airframe,
    ap: &Approach,
    guidance: Guidance,
    gains: Gains,
    estimator: impl FnMut(f64, &State, f64) -> Option<Estimate>,
) -> Option<Flight> {
    let mut pilot = Cascade::new(a, ap, guidance, gains, estimator)?;
    fly_with(a, ap, &mut pilot).ok()
}

/// The fastest sink at touchdown that lands, m/s.
pub const LANDING_MAX_SINK_MPS: f64 = 3.0;
/// The most nose-down pitch at touchdown that lands, degrees.
pub const LANDING_MIN_PITCH_DEG: f64 = -3.0;

impl Touchdown {
    /// Landed: on the runway, not hard, nose not down, and neither wing tip on the ground
    /// (with `body`'s gear and span); else a crash.
    pub fn outcome(&self, body: &Body) -> Outcome {
        let on_runway = self.along_m >= 0.0;
        let hard = self.sink_rate_mps > LANDING_MAX_SINK_MPS;
        // a wing tip at span / 2 strikes before the gear beyond this bank
        let tip = (body.gear_height_m / (body.span_m / 2.0))
            .asin()
            .to_degrees();
        let wing = self.bank_deg.abs() > tip;
        let nose = self.pitch_deg < LANDING_MIN_PITCH_DEG;
        if on_runway && !hard && !wing && !nose {
            Outcome::Landed
        } else {
            Outcome::Crash
        }
    }
}

/// Flies `ap` with `pilot` at the approach's control rate in the built-in flight model of
/// airframe `a` ([`Aerosonde`]), whatever flies.
///
/// # Errors
/// [`SimError::Invalid`] when the airframe cannot trim for the approach; the pilot's errors.
pub fn fly_with(a: &Airframe, ap: &Approach, pilot: &mut dyn Pilot) -> Result<Flight, SimError> {
    let mut model = Aerosonde::new(a);
    model.start(ap)?;
    fly_in(&mut model, ap, pilot).map_err(|s| s.error)
}

/// A flight that stopped before its end because its pilot or its flight model failed: why,
/// and what was flown until then (for its log to be written all the same).
#[derive(Debug, thiserror::Error)]
#[error("the flight stopped at {at_s:.2} s")]
pub struct Stopped {
    /// Why.
    #[source]
    pub error: SimError,
    /// Simulated time of the failure, seconds.
    pub at_s: f64,
    /// The log up to it.
    pub log: Vec<Tick>,
}

/// Flies `ap` with `pilot` at the approach's control rate in `model`, started for `ap`
/// ([`Dynamics::start`]); the touchdown is judged from the model's truth and its [`Body`].
///
/// # Errors
/// [`Stopped`], with the log so far, on the pilot's errors and the model's.
pub fn fly_in(
    model: &mut dyn Dynamics,
    ap: &Approach,
    pilot: &mut dyn Pilot,
) -> Result<Flight, Stopped> {
    let body = model.body();
    let dt = 1.0 / ap.control_hz;
    let mut s = model.state();
    let mut log = Vec::new();
    let mut t = 0.0;
    // a go-around ends the flight once it has climbed back to the approach's start height
    let start_height = (ap.start_distance_m + ap.aim_m) * ap.glide.tan();
    while t < ap.max_time_s {
        let va = model.airspeed();
        let tick = ControlTick {
            t,
            state: &s,
            va,
            dt,
        };
        let stepped = pilot
            .control(&tick)
            .and_then(|(cmd, est)| Ok((model.step(&cmd, dt)?, cmd, est)));
        let (next, cmd, est) = match stepped {
            Ok(x) => x,
            Err(error) => {
                return Err(Stopped {
                    error,
                    at_s: t,
                    log,
                })
            }
        };
        s = next;
        t += dt;
        log.push(Tick {
            time_s: t,
            state: s,
            airspeed_mps: va,
            estimate: est,
            command: cmd,
            phase: phase_of(pilot, &est),
        });
        if model.on_ground() {
            let td = touchdown(&s, t);
            let last = max_bank_before(&log, s.position.x, 100.0);
            return Ok(Flight {
                outcome: td.outcome(&body),
                touchdown: Some(td),
                max_abs_bank_last_100m_deg: last,
                log,
            });
        }
        if pilot.going_around() && -s.position.z > start_height.max(50.0) {
            break;
        }
        if s.position.x > 2000.0 {
            break;
        }
        if pilot.stopped() {
            return Ok(Flight {
                outcome: Outcome::Aborted,
                touchdown: None,
                max_abs_bank_last_100m_deg: f64::NAN,
                log,
            });
        }
    }
    Ok(Flight {
        outcome: Outcome::GoAround,
        touchdown: None,
        max_abs_bank_last_100m_deg: f64::NAN,
        log,
    })
}

fn touchdown(s: &State, t: f64) -> Touchdown {
    let (roll, pitch, yaw) = s.attitude.euler_angles();
    let v_ned = s.attitude * s.velocity;
    Touchdown {
        along_m: s.position.x,
        lateral_m: s.position.y,
        sink_rate_mps: v_ned.z,
        bank_deg: roll.to_degrees(),
        pitch_deg: pitch.to_degrees(),
        heading_deg: yaw.to_degrees(),
        time_s: t,
    }
}

fn max_bank_before(log: &[Tick], x_td: f64, span_m: f64) -> f64 {
    log.iter()
        .filter(|k| k.state.position.x >= x_td - span_m)
        .map(|k| k.state.attitude.euler_angles().0.to_degrees().abs())
        .fold(0.0, f64::max)
}
