//! Document 000's cascaded autopilot for a runway approach.
//!
//! - Lateral: course (the lateral angle seen from the threshold) -> heading -> bank -> aileron,
//!   with roll-rate damping, and a yaw damper on the rudder.
//! - Longitudinal: elevation (the glide-path angle) -> pitch -> elevator, with pitch-rate
//!   damping; airspeed -> throttle.
//!
//! The document closes the outer loops on the angles with constant gains. An angle error of
//! one degree is 26 m off the path at 1.5 km but 1.7 m at 100 m, so the loop gain grows as the
//! runway nears and the approach oscillates before touchdown, as the document reports. With
//! [`Guidance::Scheduled`] the outer loops act on the offsets in metres (`distance * tan(angle)`),
//! which is a gain scheduled with distance: the lateral loop steers along a look-ahead
//! (`track = -atan(y / L)`; the ground track when the estimate knows it, so that a crosswind's
//! crab comes by itself, else the heading), the vertical loop corrects the height error. Below
//! the flare height the vertical loop tracks a sink rate proportional to the height instead;
//! the aircraft lands crabbed unless a decrab height is set (see [`Gains::decrab_height_m`] for
//! why). Both variants share the inner loops.

use crate::pi::{Pi, PiGains};
use crate::Controls;
use serde::{Deserialize, Serialize};

/// Which outer loops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guidance {
    /// Document 000: constant-gain PI on the lateral and elevation angles.
    Document,
    /// Offsets in metres (a gain scheduled with distance), look-ahead steering and a flare.
    Scheduled,
}

/// Gains of the cascade (the scenario file's `[autopilot.gains]` table; any field left out
/// keeps its default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// Bank error (rad) to aileron (rad), with roll-rate damping.
    pub bank: PiGains,
    /// Heading error (rad) to bank command (rad).
    pub heading: PiGains,
    /// Document guidance: lateral-angle error (rad) to heading command (rad).
    pub course: PiGains,
    /// Scheduled guidance: cross-track angle (rad: the offset over the look-ahead) to a
    /// heading correction (rad), integral only, which finds the crab angle a crosswind needs.
    pub crosstrack: PiGains,
    /// Scheduled guidance, below `decrab_height_m`: heading error (rad) to rudder (rad), the
    /// decrab.
    pub decrab: PiGains,
    /// Pitch error (rad) to elevator (rad, sign turned: nose-up error gives a negative
    /// elevator), with pitch-rate damping.
    pub pitch: PiGains,
    /// Document guidance: elevation error (rad) to pitch command offset (rad).
    pub elevation: PiGains,
    /// Scheduled guidance: height error (m) to pitch command offset (rad), damped (`kd`, rad per
    /// m/s) by the climb rate against the glide path's.
    pub height: PiGains,
    /// Scheduled guidance: sink-rate error (m/s) to pitch command offset (rad) in the flare.
    pub sink: PiGains,
    /// Airspeed error (m/s) to throttle offset.
    pub airspeed: PiGains,
    /// Yaw damper: rudder (rad) per yaw rate (rad/s).
    pub yaw_damper: f64,
    /// Scheduled guidance: look-ahead distance of the lateral steering, metres.
    pub look_ahead_m: f64,
    /// Scheduled guidance: below this height the bank command is held within
    /// `low_bank_limit`, metres.
    pub low_bank_height_m: f64,
    /// Scheduled guidance: the bank limit near the ground, radians.
    pub low_bank_limit: f64,
    /// Scheduled guidance: height of the flare, metres (of the wheels, [`Gains::gear_height_m`]).
    pub flare_height_m: f64,
    /// Scheduled guidance: how far the wheels hang below the point whose height the estimate
    /// gives, metres: the flare starts and rounds out on the wheels' height. 0 flies it on the
    /// estimate's own height (a gear as short as the Aerosonde's, a quarter metre, is within
    /// the flare's touchdown sink).
    pub gear_height_m: f64,
    /// Scheduled guidance: time constant of the flare's exponential (sink = height / tau), s.
    pub flare_tau_s: f64,
    /// Scheduled guidance: below this height the rudder turns the nose onto the runway's axis
    /// (the decrab), metres; 0: the aircraft lands crabbed. Decrabbed, a crosswind's sideslip
    /// must be held by a wing-low bank, and on the Aerosonde 3 deg of bank (what the tip
    /// clearance leaves after gusts) holds about 2 deg of it (`m g sin(bank) = q S |C_Y_beta|
    /// beta`): a decrab in a 5 m/s crosswind drifts it downwind and rolls it, so by default it
    /// lands crabbed, as small UAVs on skids or fixed gear do.
    pub decrab_height_m: f64,
    /// Go around when the position has not been fixed for this long at the decision height,
    /// seconds; higher up the coast allowed grows in proportion to the height.
    pub max_coast_s: f64,
    /// Below this height the landing is committed: coasting continues, metres.
    pub decision_height_m: f64,
    /// Go around when farther off the centreline than this at the decision height, metres.
    pub max_lateral_at_decision_m: f64,
    /// Pitch of the climb-out above the trim, radians.
    pub go_around_pitch: f64,
}

impl Default for Gains {
    /// Gains for the Aerosonde at 25 m/s (the inner loops from the book's successive loop
    /// closure: roll at about 8 rad/s, heading at 0.5 rad/s; pitch at about 6 rad/s).
    fn default() -> Self {
        let deg = |d: f64| d.to_radians();
        Gains {
            bank: PiGains {
                kp: 4.0,
                ki: 0.3,
                kd: 0.16,
                min: -deg(25.0),
                max: deg(25.0),
            },
            heading: PiGains {
                kp: 2.0,
                ki: 0.05,
                kd: 0.0,
                min: -deg(25.0),
                max: deg(25.0),
            },
            course: PiGains {
                kp: 3.0,
                ki: 0.1,
                kd: 0.0,
                min: -deg(30.0),
                max: deg(30.0),
            },
            crosstrack: PiGains {
                kp: 0.0,
                ki: 0.12,
                kd: 0.0,
                min: -deg(20.0),
                max: deg(20.0),
            },
            decrab: PiGains {
                kp: 1.0,
                ki: 0.2,
                kd: 0.0,
                min: -deg(20.0),
                max: deg(20.0),
            },
            pitch: PiGains {
                kp: 1.5,
                ki: 0.5,
                kd: 0.15,
                min: -deg(25.0),
                max: deg(25.0),
            },
            elevation: PiGains {
                kp: 3.0,
                ki: 0.3,
                kd: 0.0,
                min: -deg(10.0),
                max: deg(10.0),
            },
            height: PiGains {
                kp: 0.02,
                ki: 0.002,
                kd: 0.04,
                min: -deg(10.0),
                max: deg(10.0),
            },
            sink: PiGains {
                kp: 0.08,
                ki: 0.04,
                kd: 0.0,
                min: -deg(5.0),
                max: deg(12.0),
            },
            airspeed: PiGains {
                kp: 0.05,
                ki: 0.02,
                kd: 0.0,
                min: -1.0,
                max: 1.0,
            },
            yaw_damper: 0.2,
            look_ahead_m: 60.0,
            low_bank_height_m: 15.0,
            low_bank_limit: deg(3.0),
            flare_height_m: 4.0,
            gear_height_m: 0.0,
            flare_tau_s: 3.0,
            decrab_height_m: 0.0,
            max_coast_s: 6.0,
            decision_height_m: 12.0,
            max_lateral_at_decision_m: 12.0,
            go_around_pitch: deg(8.0),
        }
    }
}

/// What the autopilot knows: the estimator's, never the truth (defined by `alight-estimate`).
pub use alight_estimate::Estimate;

/// What the autopilot is asked to fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Glide-path angle, radians (3 deg usual).
    pub elevation: f64,
    /// Airspeed, m/s.
    pub airspeed: f64,
    /// Scheduled guidance: the glide path's aiming point, metres past the threshold.
    pub aim_m: f64,
    /// Scheduled guidance: sink rate held at touchdown, m/s.
    pub touchdown_sink_mps: f64,
}

/// The cascade's state: one PI element per loop, plus the trim it works around.
#[derive(Clone, Debug)]
pub struct Autopilot {
    /// Outer loops in use.
    pub guidance: Guidance,
    gains: Gains,
    bank: Pi,
    heading: Pi,
    course: Pi,
    crosstrack: Pi,
    decrab: Pi,
    pitch: Pi,
    elevation: Pi,
    height: Pi,
    sink: Pi,
    airspeed: Pi,
    trim: Controls,
    trim_pitch: f64,
    flaring: bool,
    going_around: bool,
}

impl Autopilot {
    /// An autopilot about a trim (the controls and pitch of the trimmed descent), bumpless.
    pub fn new(guidance: Guidance, gains: Gains, trim: Controls, trim_pitch: f64) -> Autopilot {
        Autopilot {
            guidance,
            bank: Pi::new(gains.bank),
            heading: Pi::new(gains.heading),
            course: Pi::new(gains.course),
            crosstrack: Pi::new(gains.crosstrack),
            decrab: Pi::new(gains.decrab),
            pitch: Pi::new(gains.pitch),
            elevation: Pi::new(gains.elevation),
            height: Pi::new(gains.height),
            sink: Pi::new(gains.sink),
            airspeed: Pi::new(gains.airspeed),
            gains,
            trim,
            trim_pitch,
            flaring: false,
            going_around: false,
        }
    }

    /// True once the approach has been abandoned (vision lost too long above the decision
    /// height, or too far off the centreline there): the climb-out is flown.
    pub fn going_around(&self) -> bool {
        self.going_around
    }

    /// Abandons the approach now (an operator's command): the climb-out is flown from the next
    /// update on, whatever the height, and the approach is not taken up again.
    pub fn go_around(&mut self) {
        self.going_around = true;
    }

    /// True once the flare has begun (scheduled guidance).
    pub fn flaring(&self) -> bool {
        self.flaring
    }

    /// The actuator commands for the next `dt` seconds: the outer loops' [`AttitudeTarget`],
    /// then the inner loops to it.
    pub fn update(&mut self, e: &Estimate, c: &Command, dt: f64) -> Controls {
        let t = self.targets(e, c, dt);
        self.surfaces(&t, e, dt)
    }

    /// The outer loops alone: the bank, pitch and throttle to fly for the next `dt` seconds (what
    /// an autopilot that runs its own attitude loops is sent), and the go-around's and flare's
    /// decisions.
    pub fn targets(&mut self, e: &Estimate, c: &Command, dt: f64) -> AttitudeTarget {
        let g = self.gains;
        self.check_go_around(e);
        if self.going_around {
            // climb out on the runway heading, wings level, full power
            return AttitudeTarget {
                bank: self.heading.update(wrap(-e.heading), 0.0, dt),
                pitch: self.trim_pitch + g.go_around_pitch,
                throttle: 1.0,
                decrab_rudder: 0.0,
            };
        }
        let wheels_m = e.height_m - self.gains.gear_height_m;
        if self.guidance == Guidance::Scheduled && wheels_m < self.gains.flare_height_m {
            self.flaring = true;
        }
        let bank = self.bank(e, dt);
        let decrab_rudder =
            if self.flaring && g.decrab_height_m > 0.0 && e.height_m < g.decrab_height_m {
                // positive rudder yaws left with this airframe: a nose-right heading needs it
                self.decrab.update(e.heading, 0.0, dt)
            } else {
                0.0
            };
        let pitch_offset = self.pitch_offset(e, c, dt);
        // the airspeed is held through the flare: with the throttle closed this airframe's
        // speed (and lift) decays faster than the flare can round out
        let throttle = (self.trim.throttle
            + self.airspeed.update(c.airspeed - e.airspeed, 0.0, dt))
        .clamp(0.0, 1.0);
        AttitudeTarget {
            bank,
            pitch: self.trim_pitch + pitch_offset,
            throttle,
            decrab_rudder,
        }
    }

    /// Goes around when the runway has been lost longer than the coast allowed, or at the
    /// decision height too far off the centreline.
    fn check_go_around(&mut self, e: &Estimate) {
        let g = self.gains;
        // far out there is time to find the runway again: the coast allowed grows with height
        let coast = g.max_coast_s * (e.height_m / g.decision_height_m).max(1.0);
        if !self.flaring && e.height_m > g.decision_height_m && e.fix_age_s > coast {
            self.going_around = true;
        }
        if !self.flaring
            && e.height_m <= g.decision_height_m
            && e.lateral_m.abs() > g.max_lateral_at_decision_m
        {
            self.going_around = true;
        }
    }

    /// The lateral loops, course to heading to bank: the bank to fly, radians.
    fn bank(&mut self, e: &Estimate, dt: f64) -> f64 {
        let g = self.gains;
        // lateral: course -> heading -> bank
        let y = e.lateral_m;
        let heading_cmd = match self.guidance {
            Guidance::Document => self.course.update(-e.lateral, 0.0, dt),
            Guidance::Scheduled => {
                let intercept = (y / g.look_ahead_m).atan();
                // the integral on the angle, and only near the centreline (within the
                // look-ahead): joining it from 100 m out must not wind it up
                let near = y.abs() < g.look_ahead_m;
                -intercept
                    + self
                        .crosstrack
                        .update(if near { -intercept } else { 0.0 }, 0.0, dt)
            }
        };
        // on the ground track when it is known: the heading loop then holds the track, and the
        // crab a crosswind needs comes by itself (the integrator is left the rest)
        let track_error = match (self.guidance, e.course) {
            (Guidance::Scheduled, Some(course)) => wrap(heading_cmd - course),
            _ => wrap(heading_cmd - e.heading),
        };
        let mut bank = self.heading.update(track_error, 0.0, dt);
        if self.guidance == Guidance::Scheduled && e.height_m < self.gains.low_bank_height_m {
            // near the ground the wings stay nearly level: a tip strikes at about 10 deg
            let lim = self.gains.low_bank_limit;
            bank = bank.clamp(-lim, lim);
        }
        bank
    }

    /// The longitudinal loop, elevation (or height, or in the flare sink) to pitch: the pitch
    /// offset from trim, radians.
    fn pitch_offset(&mut self, e: &Estimate, c: &Command, dt: f64) -> f64 {
        match self.guidance {
            Guidance::Document => self.elevation.update(c.elevation - e.elevation, 0.0, dt),
            Guidance::Scheduled if self.flaring => {
                // |h|: an estimate at or below the ground while still flying is biased low by
                // at least that much, and floating on at the touchdown sink would land hundreds
                // of metres long. So the sink grows with |h| on both sides, and a bias b either
                // way meets the ground at `b / tau` plus the touchdown sink
                let wheels_m = e.height_m - self.gains.gear_height_m;
                let sink_cmd = wheels_m.abs() / self.gains.flare_tau_s + c.touchdown_sink_mps;
                // sinking faster than asked: pitch up
                self.sink.update(-e.climb_mps - sink_cmd, 0.0, dt)
            }
            Guidance::Scheduled => {
                let want = (e.distance_m + c.aim_m).max(0.0) * c.elevation.tan();
                // damping on the height error's rate: the climb against the path's own (the
                // airspeed stands for the ground speed; a headwind's share is left to the
                // integrator); without it the loop sags under the path near the threshold
                let path_climb = if e.distance_m + c.aim_m > 0.0 {
                    -e.airspeed * c.elevation.tan()
                } else {
                    0.0
                };
                self.height
                    .update(want - e.height_m, e.climb_mps - path_climb, dt)
            }
        }
    }

    /// The inner loops: aileron and elevator to the target's bank and pitch with rate damping,
    /// the yaw damper (and the decrab) on the rudder.
    pub fn surfaces(&mut self, t: &AttitudeTarget, e: &Estimate, dt: f64) -> Controls {
        let [p, q, r] = e.rates;
        let aileron = self.bank.update(t.bank - e.bank, p, dt);
        let elevator = self.trim.elevator - self.pitch.update(t.pitch - e.pitch, q, dt);
        Controls {
            elevator,
            aileron,
            rudder: self.trim.rudder + self.gains.yaw_damper * r + t.decrab_rudder,
            throttle: t.throttle,
        }
    }
}

/// What the outer loops ask of the inner ones.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AttitudeTarget {
    /// Bank, radians (right wing down positive).
    pub bank: f64,
    /// Pitch, radians (nose up positive).
    pub pitch: f64,
    /// Throttle, 0-1.
    pub throttle: f64,
    /// Rudder added by the decrab in the flare, radians (0 unless a decrab height is set).
    pub decrab_rudder: f64,
}

/// An angle wrapped to (-pi, pi].
fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn autopilot() -> Autopilot {
        let trim = Controls {
            elevator: -0.05,
            aileron: 0.0,
            rudder: 0.0,
            throttle: 0.4,
        };
        Autopilot::new(Guidance::Scheduled, Gains::default(), trim, 0.02)
    }

    /// On the glide path 1 km out at 25 m/s, level, on the centreline, a fresh fix.
    fn on_path() -> (Estimate, Command) {
        let c = Command {
            elevation: 3f64.to_radians(),
            airspeed: 25.0,
            aim_m: 150.0,
            touchdown_sink_mps: 0.15,
        };
        let d = 1000.0;
        let h = (d + c.aim_m) * c.elevation.tan();
        let e = Estimate {
            elevation: h.atan2(d),
            distance_m: d,
            height_m: h,
            climb_mps: -25.0 * c.elevation.tan(),
            airspeed: 25.0,
            course: Some(0.0),
            ..Estimate::default()
        };
        (e, c)
    }

    #[test]
    fn the_outer_loops_steer_back_toward_the_centreline_and_the_path() {
        let (e, c) = on_path();
        // right of the centreline: bank left
        let right = Estimate {
            lateral_m: 20.0,
            lateral: (20.0f64).atan2(1000.0),
            ..e
        };
        assert!(autopilot().targets(&right, &c, 0.02).bank < -0.01);
        // above the path: pitch below the on-path target
        let on = autopilot().targets(&e, &c, 0.02);
        let high = Estimate {
            height_m: e.height_m + 15.0,
            ..e
        };
        assert!(autopilot().targets(&high, &c, 0.02).pitch < on.pitch - 0.01);
        // slow: more throttle than on speed
        let slow = Estimate {
            airspeed: 22.0,
            ..e
        };
        assert!(autopilot().targets(&slow, &c, 0.02).throttle > on.throttle);
        // on the path, on the centreline, on speed: level wings, the trim's pitch and throttle
        assert!(on.bank.abs() < 1e-9 && (on.pitch - 0.02).abs() < 1e-3);
        assert!((on.throttle - 0.4).abs() < 1e-9);
    }

    #[test]
    fn vision_lost_too_long_above_the_decision_height_goes_around() {
        let (e, c) = on_path();
        let mut ap = autopilot();
        let coasting = Estimate {
            fix_age_s: 6.0 * e.height_m / 12.0 + 0.1,
            heading: 0.1,
            ..e
        };
        let t = ap.targets(&coasting, &c, 0.02);
        assert!(ap.going_around());
        assert_eq!(t.throttle, 1.0);
        assert!((t.pitch - (0.02 + Gains::default().go_around_pitch)).abs() < 1e-12);
        // back to the runway heading: nose right of it, bank left
        assert!(t.bank < 0.0);
        // and it stays around once a fix comes back
        ap.targets(&e, &c, 0.02);
        assert!(ap.going_around());
    }

    #[test]
    fn a_commanded_go_around_climbs_out_on_the_glide_path_with_a_fresh_fix() {
        let (e, c) = on_path();
        let mut ap = autopilot();
        assert_eq!(ap.targets(&e, &c, 0.02).throttle, 0.4);
        ap.go_around();
        let t = ap.targets(&e, &c, 0.02);
        assert!(ap.going_around());
        assert_eq!(t.throttle, 1.0);
        assert!((t.pitch - (0.02 + Gains::default().go_around_pitch)).abs() < 1e-12);
    }

    #[test]
    fn the_flare_starts_and_rounds_out_on_the_wheels_height() {
        let (e, c) = on_path();
        let gains = Gains {
            gear_height_m: 1.32,
            flare_height_m: 6.0,
            ..Gains::default()
        };
        let trim = autopilot().trim;
        let at = |h: f64, climb: f64| {
            let mut ap = Autopilot::new(Guidance::Scheduled, gains, trim, 0.02);
            let low = Estimate {
                height_m: h,
                distance_m: -50.0,
                climb_mps: climb,
                ..e
            };
            let t = ap.targets(&low, &c, 0.02);
            (ap.flaring(), t.pitch)
        };
        // the estimate's point 7.5 m up is the wheels 6.18 m up: no flare yet; 7.2 m is 5.88
        assert!(!at(7.5, -1.7).0);
        assert!(at(7.2, -1.7).0);
        // on the ground the wheels are at 0, the camera 1.32 m up: sinking at the touchdown's
        // own sink there asks for no more pitch than the trim's, faster asks for more
        let (_, touch) = at(1.32, -c.touchdown_sink_mps);
        let (_, fast) = at(1.32, -1.0);
        assert!((touch - 0.02).abs() < 1e-9, "{touch}");
        assert!(fast > touch + 0.001);
    }

    #[test]
    fn the_inner_loops_roll_and_pitch_toward_the_target() {
        let (e, _) = on_path();
        let t = AttitudeTarget {
            bank: 0.2,
            pitch: 0.1,
            throttle: 0.5,
            decrab_rudder: 0.0,
        };
        let s = autopilot().surfaces(&t, &e, 0.02);
        // positive aileron rolls right; negative elevator (trailing edge up) pitches up
        assert!(s.aileron > 0.0);
        assert!(s.elevator < -0.05);
        assert_eq!(s.throttle, 0.5);
    }
}
