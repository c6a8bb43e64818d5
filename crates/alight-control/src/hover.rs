//! Multirotor control for the VTOL landing on the T: a cascade in the manner of PX4's
//! multicopter controllers (position -> velocity -> acceleration and thrust direction ->
//! attitude -> body rates -> torques), and the landing guidance that centres over the marker and
//! descends onto it.
//!
//! Frames: positions and velocities in NED relative to the landing point (metres, m/s);
//! attitude `world_from_body` (CONVENTIONS.md body axes); rates in rad/s about body axes.

use crate::pi::{Pi, PiGains};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// Standard gravity, m/s^2.
const G: f64 = 9.81;

/// What the cascade needs to know of the vehicle: mass, inertia and the largest tilt and thrust.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia, kg m^2.
    pub inertia: Vector3<f64>,
    /// Largest total thrust, newtons.
    pub max_thrust_n: f64,
    /// Largest tilt of the thrust from the vertical, radians.
    pub max_tilt: f64,
}

/// Gains of the cascade (PX4's defaults in spirit: a position P loop, a velocity PI loop, an
/// attitude P loop on the quaternion error, a rate PI loop).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoverGains {
    /// Position error to velocity, 1/s (horizontal, vertical).
    pub position: [f64; 2],
    /// Velocity error to acceleration, 1/s (horizontal, vertical).
    pub velocity_p: [f64; 2],
    /// Integral of the velocity error, 1/s^2 (horizontal, vertical).
    pub velocity_i: [f64; 2],
    /// Attitude error to body rate, 1/s.
    pub attitude: f64,
    /// Rate error to angular acceleration, 1/s.
    pub rate_p: f64,
    /// Integral of the rate error, 1/s^2.
    pub rate_i: f64,
    /// Largest horizontal speed, m/s.
    pub max_horizontal_mps: f64,
}

impl Default for HoverGains {
    fn default() -> Self {
        HoverGains {
            position: [0.95, 1.0],
            velocity_p: [1.8, 4.0],
            velocity_i: [0.4, 2.0],
            attitude: 6.5,
            rate_p: 20.0,
            rate_i: 5.0,
            max_horizontal_mps: 1.5,
        }
    }
}

/// What the controller believes of the vehicle: position and velocity relative to the landing
/// point (NED), attitude and body rates (from the autopilot's attitude estimator).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverEstimate {
    /// Position relative to the landing point, NED, metres.
    pub position: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub velocity: Vector3<f64>,
    /// `world_from_body`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates, rad/s.
    pub rates: Vector3<f64>,
}

/// A setpoint: position (NED, metres) with a feed-forward velocity (m/s); a vertical speed
/// replaces the vertical position when given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverSetpoint {
    /// Position, NED, metres.
    pub position: Vector3<f64>,
    /// Vertical speed (down positive), m/s, instead of holding `position.z`.
    pub climb_rate: Option<f64>,
    /// Heading, radians.
    pub yaw: f64,
}

/// Thrust and torques for the mixer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    /// Total thrust along body -z, newtons.
    pub thrust_n: f64,
    /// Torques about body x, y, z, N m.
    pub torque: Vector3<f64>,
}

/// The cascade's state.
#[derive(Clone, Debug)]
pub struct HoverController {
    v: Vehicle,
    g: HoverGains,
    vel_i: [Pi; 3],
    rate_i: [Pi; 3],
}

impl HoverController {
    /// A controller for vehicle `v` with gains `g`.
    pub fn new(v: Vehicle, g: HoverGains) -> Self {
        let vel = |k: usize| {
            let (p, i) = if k < 2 {
                (g.velocity_p[0], g.velocity_i[0])
            } else {
                (g.velocity_p[1], g.velocity_i[1])
            };
            Pi::new(PiGains {
                kp: p,
                ki: i,
                kd: 0.0,
                min: -6.0,
                max: 6.0,
            })
        };
        let rate = || {
            Pi::new(PiGains {
                kp: g.rate_p,
                ki: g.rate_i,
                kd: 0.0,
                min: -60.0,
                max: 60.0,
            })
        };
        HoverController {
            v,
            g,
            vel_i: [vel(0), vel(1), vel(2)],
            rate_i: [rate(), rate(), rate()],
        }
    }

    /// One control step of `dt` seconds: the wrench that drives `e` toward `sp`.
    pub fn update(&mut self, e: &HoverEstimate, sp: &HoverSetpoint, dt: f64) -> Wrench {
        let g = &self.g;
        // position -> velocity
        let err = sp.position - e.position;
        let mut v_sp = Vector3::new(err.x * g.position[0], err.y * g.position[0], 0.0);
        let h = v_sp.xy().norm();
        if h > g.max_horizontal_mps {
            v_sp.x *= g.max_horizontal_mps / h;
            v_sp.y *= g.max_horizontal_mps / h;
        }
        v_sp.z = sp
            .climb_rate
            .unwrap_or((err.z * g.position[1]).clamp(-2.0, 2.0));
        // velocity -> acceleration (PI with anti-windup in `Pi`)
        let a_sp = Vector3::from_fn(|k, _| self.vel_i[k].update(v_sp[k] - e.velocity[k], 0.0, dt));
        // the thrust vector: what gravity needs plus the acceleration, tilt limited
        let mut f = (a_sp - Vector3::new(0.0, 0.0, G)) * self.v.mass;
        let up = -f.z.min(-0.1 * self.v.mass * G);
        let lateral = f.xy().norm();
        let max_lateral = up * self.v.max_tilt.tan();
        if lateral > max_lateral {
            f.x *= max_lateral / lateral;
            f.y *= max_lateral / lateral;
        }
        f.z = -up;
        let body_z = -f.normalize();
        let thrust_n = (-(f.dot(&(e.attitude * Vector3::z())))).clamp(0.0, self.v.max_thrust_n);
        // attitude setpoint: body z along the thrust, body x toward the heading
        let heading = Vector3::new(sp.yaw.cos(), sp.yaw.sin(), 0.0);
        let body_y = body_z.cross(&heading).normalize();
        let body_x = body_y.cross(&body_z);
        let r_sp = Rotation3::from_basis_unchecked(&[body_x, body_y, body_z]);
        let q_sp = UnitQuaternion::from_rotation_matrix(&r_sp);
        // attitude error in the body frame -> rate setpoint
        let q_err = e.attitude.inverse() * q_sp;
        let sign = if q_err.w >= 0.0 { 1.0 } else { -1.0 };
        let rate_sp = q_err.imag() * (2.0 * g.attitude * sign);
        // rates -> angular acceleration -> torque (with the gyroscopic term)
        let w = e.rates;
        let alpha = Vector3::from_fn(|k, _| self.rate_i[k].update(rate_sp[k] - w[k], 0.0, dt));
        let j = self.v.inertia;
        let torque = alpha.component_mul(&j) + w.cross(&w.component_mul(&j));
        Wrench { thrust_n, torque }
    }
}

/// Phases of the landing on the marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LandingPhase {
    /// Holding until the marker is seen.
    Acquire,
    /// Centring over the marker at the start height.
    Centre,
    /// Descending, centred.
    Descend,
    /// Climbing back to the start height after losing the marker, to see it again.
    Reacquire,
    /// The landing abandoned (an operator's go-around): climbing back to the start height over
    /// where the vehicle is, and holding there.
    GoAround,
}

/// Tuning of the landing guidance.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandingParams {
    /// Centred: horizontal error within this, metres.
    pub centred_m: f64,
    /// Descent stops while the horizontal error is beyond this, metres.
    pub pause_m: f64,
    /// Descent speed above `slow_below_m`, m/s.
    pub descent_mps: f64,
    /// Descent speed below it, m/s.
    pub final_descent_mps: f64,
    /// Height where the descent slows, metres.
    pub slow_below_m: f64,
    /// The marker may go unseen this long above `blind_below_m` before climbing back, seconds.
    pub max_blind_s: f64,
    /// Below this height the marker may be out of view (too close): the descent goes on, on
    /// the last estimate, metres.
    pub blind_below_m: f64,
}

impl Default for LandingParams {
    fn default() -> Self {
        LandingParams {
            centred_m: 0.15,
            pause_m: 0.3,
            descent_mps: 0.8,
            final_descent_mps: 0.4,
            slow_below_m: 2.5,
            max_blind_s: 1.5,
            blind_below_m: 1.0,
        }
    }
}

/// The landing guidance: a phase and the setpoint it gives.
#[derive(Clone, Copy, Debug)]
pub struct LandingGuidance {
    p: LandingParams,
    /// The phase.
    pub phase: LandingPhase,
    start_height_m: f64,
    yaw: f64,
}

impl LandingGuidance {
    /// Guidance that starts at height `start_height_m` above the landing point, heading `yaw`.
    pub fn new(p: LandingParams, start_height_m: f64, yaw: f64) -> Self {
        LandingGuidance {
            p,
            phase: LandingPhase::Acquire,
            start_height_m,
            yaw,
        }
    }

    /// Abandons the landing now: the climb back to the start height is flown, and the descent
    /// is not taken up again.
    pub fn go_around(&mut self) {
        self.phase = LandingPhase::GoAround;
    }

    /// The start height above the landing point, metres.
    pub fn start_height_m(&self) -> f64 {
        self.start_height_m
    }

    /// The setpoint for estimate `e` when the marker was last seen `fix_age_s` ago (`None`:
    /// never), with `hold` the position to hold before the first fix.
    pub fn setpoint(
        &mut self,
        e: &HoverEstimate,
        fix_age_s: Option<f64>,
        hold: &Vector3<f64>,
    ) -> HoverSetpoint {
        let p = self.p;
        let height = -e.position.z;
        let off = e.position.xy().norm();
        let seen = fix_age_s.is_some_and(|a| a <= p.max_blind_s);
        self.phase = match self.phase {
            LandingPhase::Acquire if fix_age_s.is_some() => LandingPhase::Centre,
            LandingPhase::Centre if off <= p.centred_m => LandingPhase::Descend,
            LandingPhase::Descend if !seen && height > p.blind_below_m => LandingPhase::Reacquire,
            LandingPhase::Reacquire if fix_age_s.is_some_and(|a| a < 0.2) => LandingPhase::Centre,
            ph => ph,
        };
        let over = Vector3::new(0.0, 0.0, -self.start_height_m);
        match self.phase {
            LandingPhase::Acquire => HoverSetpoint {
                position: *hold,
                climb_rate: None,
                yaw: self.yaw,
            },
            LandingPhase::Centre => HoverSetpoint {
                position: Vector3::new(0.0, 0.0, e.position.z),
                climb_rate: Some(0.0),
                yaw: self.yaw,
            },
            LandingPhase::Descend => {
                let rate = if off > p.pause_m {
                    0.0
                } else if height > p.slow_below_m {
                    p.descent_mps
                } else {
                    p.final_descent_mps
                };
                HoverSetpoint {
                    position: Vector3::zeros(),
                    climb_rate: Some(rate),
                    yaw: self.yaw,
                }
            }
            LandingPhase::Reacquire | LandingPhase::GoAround => HoverSetpoint {
                position: Vector3::new(e.position.x, e.position.y, over.z),
                climb_rate: None,
                yaw: self.yaw,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(north: f64, east: f64, height: f64) -> HoverEstimate {
        HoverEstimate {
            position: Vector3::new(north, east, -height),
            velocity: Vector3::zeros(),
            attitude: nalgebra::UnitQuaternion::identity(),
            rates: Vector3::zeros(),
        }
    }

    #[test]
    fn the_guidance_centres_descends_and_an_operators_go_around_climbs_back_for_good() {
        let mut g = LandingGuidance::new(LandingParams::default(), 10.0, 0.3);
        let hold = Vector3::new(1.0, 2.0, -10.0);
        // no fix yet: hold where it started
        let sp = g.setpoint(&at(1.0, 2.0, 10.0), None, &hold);
        assert_eq!((g.phase, sp.position), (LandingPhase::Acquire, hold));
        // seen, off centre: centre at this height; centred: descend over the point
        g.setpoint(&at(1.0, 2.0, 10.0), Some(0.0), &hold);
        assert_eq!(g.phase, LandingPhase::Centre);
        let sp = g.setpoint(&at(0.05, 0.0, 10.0), Some(0.0), &hold);
        assert_eq!(g.phase, LandingPhase::Descend);
        assert_eq!(sp.climb_rate, Some(LandingParams::default().descent_mps));
        // go around at 6 m: up to the start height over where it is, and it stays so with the
        // marker in plain view
        g.go_around();
        for _ in 0..3 {
            let sp = g.setpoint(&at(0.05, 0.0, 6.0), Some(0.0), &hold);
            assert_eq!(g.phase, LandingPhase::GoAround);
            assert_eq!(sp.position, Vector3::new(0.05, 0.0, -10.0));
            assert_eq!((sp.climb_rate, sp.yaw), (None, 0.3));
        }
    }
}
