//! JSBSim as the flight model: its aircraft as shipped (the c172p by default), stepped by
//! alight in lock-step through a Python process beside it (the `jsbsim` package, 1.3.3), one
//! JSON request and answer a line on its stdin and stdout ([`bridge.py`](./bridge.py) says the
//! protocol). JSBSim runs only when asked, so a flight is repeatable; nothing listens on a
//! socket.
//!
//! Frames: JSBSim flies on the WGS84 earth; the runway frame is the tangent plane at the
//! threshold ([`TangentFrame`], CONVENTIONS.md), x along the landing direction. Each state
//! JSBSim gives (geodetic place, Euler angles against the local NED where the aircraft is,
//! body velocities over the ground, body rates) is turned into the runway frame's [`State`]
//! exactly, the local level's tilt over the earth's curvature included. The approach's wind is
//! given in the runway frame and turned into the true NED JSBSim takes.

use crate::fixed_wing::State;
use crate::landing::{start_height_m, start_position, Approach, Body, Dynamics, Start};
use crate::wind::Dryden;
use crate::SimError;
use alight_control::Controls;
use alight_geometry::frames::Euler;
use alight_geometry::geodesy::{Geodetic, TangentFrame};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;
use serde_json::json;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// The bridge's source, run by the Python interpreter the [`Config`] names.
pub const BRIDGE: &str = include_str!("bridge.py");

/// JSBSim's own integration step, seconds: the control period divided into steps no longer
/// than this (JSBSim's default rate is 120 Hz).
pub const MAX_STEP_S: f64 = 1.0 / 100.0;

/// Where JSBSim runs and what it flies.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The Python interpreter that has the `jsbsim` package.
    pub python: PathBuf,
    /// JSBSim's aircraft (a folder of its `aircraft/`: `c172p`, `c172x`).
    pub aircraft: String,
    /// The runway frame on the earth: its origin the threshold's centre on the ground.
    pub runway: TangentFrame,
    /// The aircraft's gear and span.
    pub body: Body,
}

impl Config {
    /// JSBSim's c172p (span 35.8 ft; the main gear's contact 52 in below the centre of gravity,
    /// from its `c172p.xml`) landing in `runway`.
    pub fn c172p(python: PathBuf, runway: TangentFrame) -> Config {
        Config {
            python,
            aircraft: "c172p".to_string(),
            runway,
            body: Body {
                gear_height_m: 52.0 * 0.0254,
                span_m: 35.8 * 0.3048,
            },
        }
    }
}

/// The wind at 20 ft (m/s) and the severity (1 light, 3 moderate) of JSBSim's MIL-F-8785C
/// turbulence nearest a Dryden setting: the standard's low-altitude table is set by the wind at
/// 20 ft (15 kt light, 30 kt moderate); `None` for calm air.
pub fn milspec_of(d: &Dryden) -> Option<(f64, u32)> {
    let light = Dryden::light();
    if d.sigma.max() <= 0.0 {
        None
    } else if d.sigma.z <= light.sigma.z * 1.5 {
        Some((15.0 * 0.514_444, 1))
    } else {
        Some((30.0 * 0.514_444, 3))
    }
}

#[derive(Debug, Deserialize)]
struct Answer {
    error: Option<String>,
    trim: Option<TrimAnswer>,
    state: Option<StateAnswer>,
}

#[derive(Debug, Deserialize)]
struct TrimAnswer {
    elevator_rad: f64,
    aileron_rad: f64,
    rudder_rad: f64,
    throttle: f64,
    alpha_rad: f64,
}

#[derive(Debug, Deserialize)]
struct StateAnswer {
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
    phi: f64,
    theta: f64,
    psi: f64,
    uvw_mps: [f64; 3],
    pqr_rps: [f64; 3],
    airspeed_mps: f64,
    on_ground: bool,
}

/// A JSBSim process flying one aircraft.
pub struct Jsbsim {
    config: Config,
    child: Child,
    to: ChildStdin,
    from: BufReader<ChildStdout>,
    state: State,
    airspeed_mps: f64,
    on_ground: bool,
}

impl Jsbsim {
    /// Starts the bridge (the aircraft is loaded at [`Dynamics::start`]).
    ///
    /// # Errors
    /// [`SimError::FlightModel`] when the interpreter cannot be started.
    pub fn open(config: Config) -> Result<Jsbsim, SimError> {
        let mut child = Command::new(&config.python)
            .arg("-c")
            .arg(BRIDGE)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| SimError::FlightModel {
                reason: format!(
                    "JSBSim: cannot start {} ({e}); give a Python that has `pip install jsbsim==1.3.3`",
                    config.python.display()
                ),
            })?;
        let to = child.stdin.take().expect("piped");
        let from = BufReader::new(child.stdout.take().expect("piped"));
        let zero = Vector3::zeros();
        Ok(Jsbsim {
            config,
            child,
            to,
            from,
            state: State {
                position: zero,
                velocity: zero,
                attitude: UnitQuaternion::identity(),
                rates: zero,
            },
            airspeed_mps: 0.0,
            on_ground: false,
        })
    }

    fn ask(&mut self, request: serde_json::Value) -> Result<Answer, SimError> {
        let gone = |why: String| SimError::FlightModel {
            reason: format!("JSBSim ({}): {why}", self.config.aircraft),
        };
        writeln!(self.to, "{request}")
            .and_then(|_| self.to.flush())
            .map_err(|e| gone(format!("cannot write to it: {e}")))?;
        let mut line = String::new();
        let n = self
            .from
            .read_line(&mut line)
            .map_err(|e| gone(format!("cannot read from it: {e}")))?;
        if n == 0 {
            return Err(gone("it exited".to_string()));
        }
        let answer: Answer = serde_json::from_str(&line)
            .map_err(|e| gone(format!("an answer that is not its protocol ({e})")))?;
        match answer.error {
            Some(why) => Err(gone(why)),
            None => Ok(answer),
        }
    }

    /// The runway frame's state of JSBSim's `s`, or an error when it is not finite.
    fn take_state(&mut self, s: Option<StateAnswer>) -> Result<State, SimError> {
        let s = s.ok_or_else(|| SimError::FlightModel {
            reason: "JSBSim: an answer without a state".to_string(),
        })?;
        let at = Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.height_m);
        let ned_from_body = Euler {
            roll: s.phi,
            pitch: s.theta,
            yaw: s.psi,
        }
        .world_from_body();
        let frame = &self.config.runway;
        let world_from_body = frame.ned_at_from_local(&at).inverse() * ned_from_body;
        let state = State {
            position: frame.from_ecef(&at.to_ecef()),
            velocity: Vector3::from(s.uvw_mps),
            attitude: UnitQuaternion::from_rotation_matrix(&world_from_body),
            rates: Vector3::from(s.pqr_rps),
        };
        let finite = state.position.iter().all(|v| v.is_finite())
            && state.velocity.iter().all(|v| v.is_finite())
            && state.rates.iter().all(|v| v.is_finite())
            && s.airspeed_mps.is_finite();
        if !finite {
            return Err(SimError::FlightModel {
                reason: "JSBSim: a state that is not finite".to_string(),
            });
        }
        self.state = state;
        self.airspeed_mps = s.airspeed_mps;
        self.on_ground = s.on_ground;
        Ok(state)
    }
}

impl Drop for Jsbsim {
    fn drop(&mut self) {
        // its stdin closed, the bridge's loop ends; a bridge that does not is stopped
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Dynamics for Jsbsim {
    fn start(&mut self, ap: &Approach) -> Result<Start, SimError> {
        let frame = self.config.runway;
        let p = start_position(ap, start_height_m(ap));
        let at = Geodetic::from_ecef(&frame.to_ecef(&p));
        // the runway frame's directions at the start, in its local NED
        let ned_from_local = frame.ned_at_from_local(&at);
        let x = ned_from_local * Vector3::x();
        let wind = ned_from_local * ap.wind_ned;
        let turbulence = milspec_of(&ap.turbulence)
            .map(|(w20, severity)| json!({"w20_mps": w20, "severity": severity}));
        let answer = self.ask(json!({
            "op": "start",
            "aircraft": self.config.aircraft,
            "lat_deg": at.lat.to_degrees(),
            "lon_deg": at.lon.to_degrees(),
            "height_m": at.height_m,
            "terrain_m": frame.origin.height_m,
            "psi_deg": x.y.atan2(x.x).to_degrees().rem_euclid(360.0),
            "airspeed_mps": ap.airspeed,
            "gamma_deg": -ap.glide.to_degrees(),
            "wind_ned_mps": [wind.x, wind.y, wind.z],
            "turbulence": turbulence,
            "seed": ap.seed,
            "dt_s": step_of(ap.control_hz).1,
        }))?;
        let trim = answer.trim.ok_or_else(|| SimError::FlightModel {
            reason: "JSBSim: a start without its trim".to_string(),
        })?;
        let state = self.take_state(answer.state)?;
        Ok(Start {
            state,
            controls: Controls {
                elevator: trim.elevator_rad,
                aileron: trim.aileron_rad,
                rudder: trim.rudder_rad,
                throttle: trim.throttle,
            },
            alpha: trim.alpha_rad,
        })
    }

    fn state(&self) -> State {
        self.state
    }

    fn airspeed(&self) -> f64 {
        self.airspeed_mps
    }

    fn step(&mut self, command: &Controls, dt: f64) -> Result<State, SimError> {
        let c = [
            command.elevator,
            command.aileron,
            command.rudder,
            command.throttle,
        ];
        if !c.iter().all(|v| v.is_finite()) {
            return Err(SimError::Invalid {
                reason: format!("JSBSim: commands that are not finite: {c:?}"),
            });
        }
        let (steps, _) = step_of(1.0 / dt);
        let answer = self.ask(json!({"op": "step", "controls": c, "steps": steps}))?;
        self.take_state(answer.state)
    }

    fn body(&self) -> Body {
        self.config.body
    }

    fn on_ground(&self) -> bool {
        self.on_ground
    }
}

/// JSBSim steps a control period at `control_hz` is made of, and their length, seconds: the
/// fewest no longer than [`MAX_STEP_S`].
pub fn step_of(control_hz: f64) -> (u32, f64) {
    let period = 1.0 / control_hz;
    let n = (period / MAX_STEP_S - 1e-9).ceil().max(1.0) as u32;
    (n, period / f64::from(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_control_period_is_whole_steps_no_longer_than_the_largest() {
        assert_eq!(step_of(50.0), (2, 0.01));
        assert_eq!(step_of(100.0), (1, 0.01));
        let (n, dt) = step_of(30.0);
        assert_eq!(n, 4);
        assert!((dt * 4.0 - 1.0 / 30.0).abs() < 1e-15 && dt <= MAX_STEP_S);
    }

    #[test]
    fn the_turbulence_maps_onto_the_standards_severities() {
        assert_eq!(milspec_of(&Dryden::calm()), None);
        assert_eq!(milspec_of(&Dryden::light()).map(|m| m.1), Some(1));
        assert_eq!(milspec_of(&Dryden::moderate()).map(|m| m.1), Some(3));
    }
}
