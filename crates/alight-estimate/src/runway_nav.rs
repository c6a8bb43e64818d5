//! The fixed wing's runway-relative state from vision: the runway detector's pose fixes and the
//! horizon's roll and pitch, each fused against the estimate kept for its capture time, with the
//! rate gyros and the autopilot's satellite-aided velocity (or the airspeed and a wind the fixes
//! imply) in between.
//!
//! Frames: the runway frame of CONVENTIONS.md (x along the centreline in the landing direction,
//! origin at the threshold's centre, z down); the aircraft's attitude relative to it. Times:
//! microseconds of the caller's clock, as the readings carry them.
//!
//! Rules:
//! - A pose fix is a Kalman update per axis (the dead reckoning's variance against the fix's,
//!   the distance's sigma floored at a share of the estimated distance: a runway a few pixels
//!   wide gives its range from its width). It is refused whole when any axis is beyond five
//!   sigmas of both, or its attitude is more than a gate off the gyro-held one: a range that fails
//!   and a height that passes come from one misfit. A refused fix fixes nothing: the coast counts
//!   from the last fix taken.
//! - Three fresh detections on one straight track that the estimate refuses mean the estimate is
//!   what is wrong (it began on a strip taken for the runway): it starts again from them. A fix
//!   far from the gyro-held attitude is no restart.
//! - The estimate starts from two detections on one track, with an attitude level with the
//!   horizon seen just before it (a single false detection, or two of a strip seen askew, must not
//!   start it).
//! - A horizon fix more than a gate off the gyro-held roll or pitch is something else (a
//!   treeline, a runway edge) and is refused; with the threshold under the nose, where no runway
//!   fix mends the attitude, refused horizons that keep agreeing on one offset correct it by that
//!   offset.

use crate::Estimate;
use alight_geometry::frames::Mount;
pub use alight_geometry::measurement::{HorizonFix, RunwayFix};
use alight_geometry::Camera;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// Gates, gains and noise of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayNavParams {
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
    /// Within this distance of the threshold (estimated), metres, with a threshold corner below
    /// the image, the threshold is under the nose.
    pub under_nose_m: f64,
    /// Floor of a runway fix's distance sigma, as a share of the distance.
    pub range_sigma: f64,
    /// Largest attitude difference (rotation angle) of a runway fix from the estimate, radians:
    /// a pose that far from the gyro-held attitude fitted something else, and is refused whole.
    pub pose_attitude_gate: f64,
    /// Largest attitude difference of a refused fresh fix from the estimate that may still count
    /// toward a restart, radians.
    pub restart_attitude_gate: f64,
    /// Share of a horizon fix's roll and pitch difference taken.
    pub horizon_gain: f64,
    /// Refused horizons (threshold under the nose) that must agree on one offset to correct the
    /// attitude by it whole.
    pub horizon_restart_fixes: usize,
    /// Largest offset of such a correction, radians.
    pub horizon_restart_max: f64,
    /// Largest spread of those offsets about their median, radians.
    pub horizon_restart_spread: f64,
    /// Noise of the autopilot's satellite-aided velocity, m/s, one sigma per reading (0: no such
    /// velocity; the dead reckoning flies on the airspeed and the wind estimate).
    pub velocity_sigma_mps: f64,
    /// Rate of those velocity readings, Hz.
    pub velocity_hz: f64,
}

impl Default for RunwayNavParams {
    fn default() -> Self {
        RunwayNavParams {
            drift_m2_per_s: 4.0,
            attitude_gain: 0.5,
            alpha_trim: 0.0,
            wind_gain: 0.1,
            // the tracked horizon agrees with the gyro-held attitude to well under a degree; a
            // near field's edge can pass a wider gate and roll the estimate off
            horizon_gate: 2.5f64.to_radians(),
            pose_attitude_gate: 3f64.to_radians(),
            restart_attitude_gate: 15f64.to_radians(),
            under_nose_m: 300.0,
            range_sigma: 0.1,
            horizon_gain: 0.3,
            horizon_restart_fixes: 5,
            horizon_restart_max: 5f64.to_radians(),
            horizon_restart_spread: 0.5f64.to_radians(),
            velocity_sigma_mps: 0.1,
            velocity_hz: 5.0,
        }
    }
}

/// What the estimator did with a horizon fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HorizonOutcome {
    /// Taken (or kept to check the first pose's attitude).
    Taken,
    /// Refused by the gate: the line is something else, and a tracker following it should
    /// search afresh.
    Refused,
}

/// The navigation state.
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

/// The estimate in the runway frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayState {
    /// The aircraft's position, runway frame, metres.
    pub position_m: Vector3<f64>,
    /// Its velocity, runway frame, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Its attitude relative to the runway frame (`runway_from_body`).
    pub attitude: UnitQuaternion<f64>,
    /// The position's variance along x, y, z, m^2.
    pub variance_m2: Vector3<f64>,
}

/// A pose fix kept to confirm or restart: capture time (s), position, sigmas.
type Kept = (f64, Vector3<f64>, Vector3<f64>);

/// The estimator.
#[derive(Clone, Debug)]
pub struct RunwayNav {
    p: RunwayNavParams,
    camera: Camera,
    runway_width_m: f64,
    nav: Option<Nav>,
    history: VecDeque<(i64, Nav)>,
    last_runway_us: Option<i64>,
    velocity: Option<Vector3<f64>>,
    refusals: usize,
    recheck: Vec<Kept>,
    candidate: Option<Kept>,
    level_refused: Vec<(f64, f64)>,
    level_before: Option<(f64, f64, f64)>,
    /// Times the position estimate started again from fresh detections it had refused.
    pub restarts: usize,
    /// Times refused horizons agreeing on one offset corrected the attitude by it.
    pub horizon_restarts: usize,
}

/// Estimates kept for delayed fixes (at 50 Hz, four seconds).
const HISTORY: usize = 200;

fn seconds(us: i64) -> f64 {
    us as f64 * 1e-6
}

impl RunwayNav {
    /// An estimator for a forward `camera` on an aircraft landing on a runway `runway_width_m`
    /// wide; no estimate until two fixes agree.
    pub fn new(p: RunwayNavParams, camera: Camera, runway_width_m: f64) -> Self {
        RunwayNav {
            p,
            camera,
            runway_width_m,
            nav: None,
            history: VecDeque::new(),
            last_runway_us: None,
            velocity: None,
            refusals: 0,
            recheck: Vec::new(),
            candidate: None,
            level_refused: Vec::new(),
            level_before: None,
            restarts: 0,
            horizon_restarts: 0,
        }
    }

    /// Whether there is an estimate.
    pub fn has_estimate(&self) -> bool {
        self.nav.is_some()
    }

    /// Runway fixes refused in a row by the gate.
    pub fn refusals(&self) -> usize {
        self.refusals
    }

    /// The capture time of the last runway fix taken, microseconds.
    pub fn last_runway_us(&self) -> Option<i64> {
        self.last_runway_us
    }

    /// The state, when there is an estimate.
    pub fn state(&self) -> Option<RunwayState> {
        self.nav.map(|n| RunwayState {
            position_m: n.position,
            velocity_mps: n.velocity_ned,
            attitude: n.attitude,
            variance_m2: n.variance,
        })
    }

    /// Height above the runway, metres, when there is an estimate.
    pub fn height_m(&self) -> Option<f64> {
        self.nav.map(|n| -n.position.z)
    }

    /// The wind estimate, NED, m/s (zero without an estimate).
    pub fn wind_ned(&self) -> Vector3<f64> {
        self.nav.map_or(Vector3::zeros(), |n| n.wind_ned)
    }

    /// Propagates by `dt_s` with the gyros' body rates (rad/s) and the airspeed (m/s); `velocity`
    /// is a new reading of the autopilot's velocity (NED, m/s) when one came, which is then
    /// flown on until the next.
    pub fn propagate(
        &mut self,
        dt_s: f64,
        gyro: &Vector3<f64>,
        airspeed_mps: f64,
        velocity: Option<Vector3<f64>>,
    ) {
        if velocity.is_some() {
            self.velocity = velocity;
        }
        let sv = self.p.velocity_sigma_mps;
        let Some(n) = self.nav.as_mut() else {
            return;
        };
        n.attitude *= UnitQuaternion::from_scaled_axis(gyro * dt_s);
        match self.velocity {
            // the autopilot's own velocity: the position drifts by its noise alone
            Some(v) => {
                n.velocity_ned = v;
                n.variance += Vector3::repeat(sv * sv * dt_s / self.p.velocity_hz.max(1e-3));
            }
            None => {
                // dead reckoning: the airspeed at the trim angle of attack in the body frame,
                // plus the wind so far (which also takes up what the angle of attack is off by)
                let (sa, ca) = self.p.alpha_trim.sin_cos();
                n.velocity_ned = n.attitude
                    * Vector3::new(airspeed_mps * ca, 0.0, airspeed_mps * sa)
                    + n.wind_ned;
                n.variance += Vector3::repeat(self.p.drift_m2_per_s * dt_s);
            }
        }
        n.position += n.velocity_ned * dt_s;
    }

    /// Keeps the estimate at `now_us` for fixes captured then, and returns it for the autopilot
    /// with the gyro's rates and the airspeed; `None` before the estimate starts.
    pub fn record(
        &mut self,
        now_us: i64,
        gyro: &Vector3<f64>,
        airspeed_mps: f64,
    ) -> Option<Estimate> {
        let n = self.nav?;
        self.history.push_back((now_us, n));
        while self.history.len() > HISTORY {
            self.history.pop_front();
        }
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
            airspeed: airspeed_mps,
            rates: [gyro.x, gyro.y, gyro.z],
            fix_age_s: self
                .last_runway_us
                .map_or(f64::INFINITY, |l| seconds(now_us - l)),
            course: self
                .velocity
                .is_some()
                .then(|| n.velocity_ned.y.atan2(n.velocity_ned.x)),
            sigma_m: n.variance.map(|v| v.max(0.0).sqrt()).into(),
        })
    }

    /// The estimate kept for a capture time: the last at or before it.
    fn at(&self, capture_us: i64) -> Option<Nav> {
        self.history
            .iter()
            .rev()
            .find(|(t, _)| *t <= capture_us)
            .map(|(_, n)| *n)
    }

    /// False once the estimate puts the aircraft within `under_nose_m` of the threshold with a
    /// threshold corner below the image (passed under the nose); true without an estimate.
    pub fn threshold_in_view(&self) -> bool {
        let Some(n) = self.nav else {
            return true;
        };
        if -n.position.x > self.p.under_nose_m {
            return true;
        }
        let world_from_cam = Rotation3::from(n.attitude) * Mount::Forward.body_from_cam();
        let w2 = self.runway_width_m / 2.0;
        [-w2, w2].iter().all(|&y| {
            let c = world_from_cam.inverse() * (Vector3::new(0.0, y, 0.0) - n.position);
            self.camera
                .project(&c)
                .is_some_and(|p| p.y < self.camera.height as f64)
        })
    }

    /// A runway pose fix, fused against the estimate at its capture time.
    pub fn take_runway(&mut self, fix: &RunwayFix) {
        let taken = match (self.nav.is_some(), self.at(fix.capture_us)) {
            (true, Some(then)) => self.correct_with(fix, &then),
            _ => self.start_from(fix),
        };
        if taken {
            self.last_runway_us = Some(fix.capture_us);
        }
    }

    /// Corrects the estimate with `fix`, against the estimate `then` at its capture time: gated
    /// by the fix's attitude and five sigmas of its position (a run of consistent refused fresh
    /// fixes restarts the estimate on them). Whether the fix was taken.
    fn correct_with(&mut self, fix: &RunwayFix, then: &Nav) -> bool {
        let captured = seconds(fix.capture_us);
        let (position, attitude) = (fix.position_m, fix.attitude);
        let q_fix = UnitQuaternion::from_euler_angles(attitude.roll, attitude.pitch, attitude.yaw);
        let last_runway = self.last_runway_us.map_or(f64::NEG_INFINITY, seconds);
        let mut taken_fix = true;
        let Some(n) = self.nav.as_mut() else {
            return false;
        };
        let miss = position - then.position;
        let turned = q_fix.angle_to(&then.attitude);
        // the distance's sigma floored at a share of the estimated distance (the
        // estimate's, not the fix's own, which a misplaced threshold would widen to let
        // itself through)
        let mut sigma = fix.sigma_m;
        sigma.x = sigma.x.max(self.p.range_sigma * then.position.x.abs());
        let r = sigma.component_mul(&sigma);
        let refused = turned > self.p.pose_attitude_gate
            || (0..3).any(|k| miss[k].abs() > 5.0 * (n.variance[k] + r[k]).sqrt());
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
        // dead reckoning on the airspeed: what keeps being corrected is wind (the
        // satellite-aided velocity has the wind in it already)
        if self.velocity.is_none() {
            let since = (captured - last_runway).clamp(0.1, 5.0);
            n.wind_ned += taken * (self.p.wind_gain / since);
        }
        if !refused {
            self.refusals = 0;
            self.recheck.clear();
        } else {
            taken_fix = false;
            self.refusals += 1;
            if fix.fresh && turned <= self.p.restart_attitude_gate {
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
                    self.restarts += 1;
                    taken_fix = true;
                }
            }
        }
        taken_fix
    }

    /// Starts the estimate on `fix` when the one before agrees with it and the aircraft was
    /// level enough to trust both. Whether it started.
    fn start_from(&mut self, fix: &RunwayFix) -> bool {
        let captured = seconds(fix.capture_us);
        let (position, attitude) = (fix.position_m, fix.attitude);
        let q_fix = UnitQuaternion::from_euler_angles(attitude.roll, attitude.pitch, attitude.yaw);
        let sigma = fix.sigma_m;
        let gate = self.p.horizon_gate;
        let level = self.level_before.is_none_or(|(t0, roll, pitch)| {
            captured - t0 > 1.0
                || ((attitude.roll - roll).abs() < gate && (attitude.pitch - pitch).abs() < gate)
        });
        let confirmed = level
            && self
                .candidate
                .is_some_and(|c| agree(&c, &(captured, position, sigma)));
        self.candidate = Some((captured, position, sigma));
        if !confirmed {
            return false;
        }
        self.nav = Some(Nav {
            position,
            velocity_ned: Vector3::zeros(),
            attitude: q_fix,
            wind_ned: Vector3::zeros(),
            variance: sigma.component_mul(&sigma),
        });
        true
    }

    /// A horizon's roll and pitch, fused against the estimate at its capture time.
    pub fn take_horizon(&mut self, fix: &HorizonFix) -> HorizonOutcome {
        let (roll, pitch) = (fix.roll, fix.pitch);
        if self.nav.is_none() {
            self.level_before = Some((seconds(fix.capture_us), roll, pitch));
        }
        let under_nose = !self.threshold_in_view();
        let then = self.at(fix.capture_us);
        let (Some(n), Some(then)) = (self.nav.as_mut(), then) else {
            return HorizonOutcome::Taken;
        };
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
            return HorizonOutcome::Taken;
        }
        // only under the nose, where no runway fix mends the attitude; farther out a near
        // field's edge steady over a few frames must not pitch the estimate
        let near = self.p.horizon_restart_max;
        if under_nose && dr.abs() <= near && dp.abs() <= near {
            self.level_refused.push((dr, dp));
        }
        let k = self.p.horizon_restart_fixes.max(1);
        if self.level_refused.len() > k {
            self.level_refused.remove(0);
        }
        if self.level_refused.len() == k {
            if let Some((mr, mp)) =
                agreed_offset(&self.level_refused, self.p.horizon_restart_spread)
            {
                let fixed = UnitQuaternion::from_euler_angles(r0 + mr, p0 + mp, y0);
                n.attitude = fixed * then.attitude.inverse() * n.attitude;
                self.level_refused.clear();
                self.horizon_restarts += 1;
            }
        }
        HorizonOutcome::Refused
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
fn agree(a: &Kept, b: &Kept) -> bool {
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
fn consistent(fixes: &[Kept]) -> bool {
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
    use super::*;
    use alight_geometry::frames::Euler;

    fn camera() -> Camera {
        Camera::from_hfov(360, 240, 40.0).unwrap()
    }

    /// A runway fix of an aircraft on a 3 deg path at 25 m/s, `t_s` into the approach.
    fn fix_at(t_s: f64, fresh: bool) -> RunwayFix {
        let x = -1200.0 + 25.0 * t_s;
        RunwayFix {
            capture_us: (t_s * 1e6) as i64,
            position_m: Vector3::new(x, 2.0, x * 3f64.to_radians().tan()),
            sigma_m: Vector3::new(30.0, 2.0, 2.0),
            attitude: Euler::default(),
            fresh,
        }
    }

    /// Flies the estimator at 50 Hz from `from_s` to `to_s` on exact gyros and velocity.
    fn fly(nav: &mut RunwayNav, from_s: f64, to_s: f64) {
        let v = Vector3::new(25.0, 0.0, -25.0 * 3f64.to_radians().tan());
        let mut t = from_s;
        while t < to_s - 1e-9 {
            t += 0.02;
            nav.propagate(0.02, &Vector3::zeros(), 25.0, Some(v));
            nav.record((t * 1e6).round() as i64, &Vector3::zeros(), 25.0);
        }
    }

    #[test]
    fn two_fixes_on_one_track_start_it_and_a_misplaced_one_is_refused_whole() {
        let mut nav = RunwayNav::new(RunwayNavParams::default(), camera(), 30.0);
        nav.take_runway(&fix_at(0.0, true));
        assert!(!nav.has_estimate(), "one detection starts nothing");
        fly(&mut nav, 0.0, 0.5);
        nav.take_runway(&fix_at(0.5, true));
        assert!(nav.has_estimate());
        fly(&mut nav, 0.5, 1.0);
        let before = nav.record(1_000_000, &Vector3::zeros(), 25.0).unwrap();
        // a strip 800 m nearer taken for the runway: beyond five sigmas of the estimate's and
        // the fix's (its range floored at a tenth of the distance), refused, nothing moves
        let mut off = fix_at(1.0, false);
        off.position_m.x += 800.0;
        nav.take_runway(&off);
        assert_eq!(nav.refusals(), 1);
        let after = nav.record(1_000_000, &Vector3::zeros(), 25.0).unwrap();
        assert_eq!(before.distance_m, after.distance_m);
        assert_eq!(
            nav.last_runway_us(),
            Some(500_000),
            "a refused fix fixes nothing"
        );
        // the right one is taken
        nav.take_runway(&fix_at(1.0, false));
        assert_eq!(nav.refusals(), 0);
        let e = nav.record(1_000_000, &Vector3::zeros(), 25.0).unwrap();
        assert!((e.distance_m - 1175.0).abs() < 1.0, "{}", e.distance_m);
    }

    #[test]
    fn a_horizon_off_the_gyro_held_attitude_is_refused_and_a_near_one_taken_in_part() {
        let mut nav = RunwayNav::new(RunwayNavParams::default(), camera(), 30.0);
        nav.take_runway(&fix_at(0.0, true));
        fly(&mut nav, 0.0, 0.5);
        nav.take_runway(&fix_at(0.5, true));
        fly(&mut nav, 0.5, 1.0);
        let far = HorizonFix {
            capture_us: 900_000,
            roll: 5f64.to_radians(),
            pitch: 0.0,
        };
        assert_eq!(nav.take_horizon(&far), HorizonOutcome::Refused);
        let near = HorizonFix {
            roll: 1f64.to_radians(),
            ..far
        };
        assert_eq!(nav.take_horizon(&near), HorizonOutcome::Taken);
        let e = nav.record(1_000_000, &Vector3::zeros(), 25.0).unwrap();
        // the horizon's gain (0.3) of the 1 deg difference
        assert!(
            (e.bank.to_degrees() - 0.3).abs() < 0.01,
            "{}",
            e.bank.to_degrees()
        );
    }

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
