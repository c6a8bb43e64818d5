//! The position of a VTOL relative to its landing point (a marker's centroid), NED, metres.
//!
//! A per-axis Kalman filter on the relative position, the velocity and the accelerometer's bias
//! (which also takes the attitude estimate's tilt error times gravity). It is driven by the
//! accelerometers put in NED by the autopilot's attitude, corrected by the autopilot's velocity
//! and by vision fixes that arrive after their exposure: a fix's innovation is measured against
//! the estimate kept for its capture time and applied now, so latency does not lag the estimate.

pub use alight_geometry::measurement::TargetFix;
use nalgebra::{Matrix3, RowVector3, Vector3};
use std::collections::VecDeque;

/// White acceleration noise of the model, m/s^2 per root hertz.
pub const ACCEL_NOISE: f64 = 0.3;
/// Random walk of the accelerometer bias, m/s^2 per root second.
pub const BIAS_WALK: f64 = 0.01;
/// How long the estimates kept for delayed fixes reach back, microseconds.
pub const HISTORY_US: i64 = 1_000_000;

/// The relative-position filter.
#[derive(Clone, Debug)]
pub struct TargetRelativeFilter {
    p: Vector3<f64>,
    v: Vector3<f64>,
    bias: Vector3<f64>,
    /// Per axis: covariance of (position, velocity, bias).
    cov: [Matrix3<f64>; 3],
    history: VecDeque<(i64, Vector3<f64>)>,
}

impl TargetRelativeFilter {
    /// Starts at `relative_ned_m` at rest, with 10 m of position uncertainty, 1 m/s of velocity
    /// and 0.1 m/s^2 of bias.
    pub fn new(relative_ned_m: Vector3<f64>) -> Self {
        TargetRelativeFilter {
            p: relative_ned_m,
            v: Vector3::zeros(),
            bias: Vector3::zeros(),
            cov: [Matrix3::from_diagonal(&Vector3::new(100.0, 1.0, 0.01)); 3],
            history: VecDeque::new(),
        }
    }

    /// Vehicle minus landing point, NED, metres.
    pub fn position(&self) -> Vector3<f64> {
        self.p
    }

    /// Velocity, NED, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.v
    }

    /// Accelerometer bias, NED, m/s^2.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Standard deviation of the position on each axis, metres.
    pub fn position_sigma_m(&self) -> Vector3<f64> {
        Vector3::new(
            self.cov[0][(0, 0)].sqrt(),
            self.cov[1][(0, 0)].sqrt(),
            self.cov[2][(0, 0)].sqrt(),
        )
    }

    /// Propagates by `dt_s` seconds with the measured acceleration `accel_ned` (m/s^2, gravity
    /// removed), ending at `now_us`, and keeps the estimate for fixes exposed then.
    pub fn predict(&mut self, now_us: i64, accel_ned: &Vector3<f64>, dt_s: f64) {
        let dt = dt_s;
        let a = accel_ned - self.bias;
        self.p += self.v * dt + a * (0.5 * dt * dt);
        self.v += a * dt;
        let f = Matrix3::new(1.0, dt, -0.5 * dt * dt, 0.0, 1.0, -dt, 0.0, 0.0, 1.0);
        let qa = ACCEL_NOISE * ACCEL_NOISE;
        let q = Matrix3::new(
            qa * dt.powi(4) / 4.0,
            qa * dt.powi(3) / 2.0,
            0.0,
            qa * dt.powi(3) / 2.0,
            qa * dt * dt,
            0.0,
            0.0,
            0.0,
            BIAS_WALK * BIAS_WALK * dt,
        );
        for c in &mut self.cov {
            *c = f * *c * f.transpose() + q;
        }
        self.history.push_back((now_us, self.p));
        while self.history.len() > 1 && self.history[0].0 < now_us - HISTORY_US {
            self.history.pop_front();
        }
    }

    /// A velocity measurement (the autopilot's satellite-aided velocity), NED, m/s, with
    /// standard deviation `sigma_mps` on each axis.
    pub fn correct_velocity(&mut self, v: &Vector3<f64>, sigma_mps: f64) {
        let r = sigma_mps * sigma_mps;
        for k in 0..3 {
            let c = self.cov[k];
            let gain = c.column(1) / (c[(1, 1)] + r);
            let y = v[k] - self.v[k];
            self.p[k] += gain[0] * y;
            self.v[k] += gain[1] * y;
            self.bias[k] += gain[2] * y;
            // measures the velocity: H = [0 1 0]
            self.cov[k] = (Matrix3::identity() - gain * RowVector3::new(0.0, 1.0, 0.0)) * c;
        }
    }

    /// A vision fix, fused against the estimate kept nearest its capture time.
    pub fn correct(&mut self, fix: &TargetFix) {
        let then = self
            .history
            .iter()
            .min_by_key(|h| (h.0 - fix.capture_us).abs())
            .map_or(self.p, |h| h.1);
        let r = fix.sigma_m * fix.sigma_m;
        for k in 0..3 {
            let c = self.cov[k];
            let gain = c.column(0) / (c[(0, 0)] + r);
            let y = fix.relative_ned_m[k] - then[k];
            self.p[k] += gain[0] * y;
            self.v[k] += gain[1] * y;
            self.bias[k] += gain[2] * y;
            // measures the position: H = [1 0 0]
            self.cov[k] = (Matrix3::identity() - gain * RowVector3::new(1.0, 0.0, 0.0)) * c;
        }
        let d = self.p - then;
        for h in &mut self.history {
            h.1 += d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle moving at 1 m/s north from 5 m north of the point: exact accelerometers (none),
    /// fixes every 100 ms delivered 50 ms late.
    #[test]
    fn delayed_fixes_converge_on_a_moving_vehicle_without_lag() {
        let truth = |t_us: i64| Vector3::new(5.0 + t_us as f64 * 1e-6, 0.0, -3.0);
        let mut f = TargetRelativeFilter::new(Vector3::new(4.0, 1.0, -3.5));
        let dt_us = 4_000;
        let mut pending: VecDeque<(i64, TargetFix)> = VecDeque::new();
        for step in 1..=2500 {
            let now = step * dt_us;
            f.predict(now, &Vector3::zeros(), dt_us as f64 * 1e-6);
            if now % 100_000 == 0 {
                let fix = TargetFix {
                    capture_us: now,
                    relative_ned_m: truth(now),
                    sigma_m: 0.02,
                };
                pending.push_back((now + 50_000, fix));
            }
            while pending.front().is_some_and(|(at, _)| *at <= now) {
                let (_, fix) = pending.pop_front().unwrap();
                f.correct(&fix);
            }
        }
        let now = 2500 * dt_us;
        // a filter that fused the late fix as if taken now would lag by 1 m/s x 50 ms
        assert!(
            (f.position() - truth(now)).norm() < 0.01,
            "{}",
            f.position() - truth(now)
        );
        assert!((f.velocity() - Vector3::new(1.0, 0.0, 0.0)).norm() < 0.01);
        assert!(f.position_sigma_m().iter().all(|s| *s < 0.02));
    }

    #[test]
    fn a_constant_accelerometer_bias_is_learned_from_the_velocity() {
        // at rest, the accelerometer reads 0.05 m/s^2 east; the autopilot's velocity is zero
        let mut f = TargetRelativeFilter::new(Vector3::zeros());
        let bias = Vector3::new(0.0, 0.05, 0.0);
        for step in 1..=5000 {
            f.predict(step * 4_000, &bias, 0.004);
            if step % 50 == 0 {
                f.correct_velocity(&Vector3::zeros(), 0.1);
            }
        }
        assert!((f.bias() - bias).norm() < 0.005, "{}", f.bias());
    }
}
