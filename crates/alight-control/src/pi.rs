//! A proportional-integral element with output limits and anti-windup.
//!
//! The integrator only runs while the output is inside its limits, or when the error would drive
//! it back inside (conditional integration): a saturated loop does not wind up, so it leaves the
//! limit as soon as the error changes sign. A derivative term acts on a measured rate rather than
//! on the error, so that a step in the command does not kick the output.

use serde::{Deserialize, Serialize};

/// Gains and limits of one PI element.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain, per second.
    pub ki: f64,
    /// Rate-damping gain on the measured rate of the controlled variable (0 for none).
    #[serde(default)]
    pub kd: f64,
    /// Lowest output.
    pub min: f64,
    /// Highest output.
    pub max: f64,
}

/// A PI element's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pi {
    /// Its gains and limits.
    pub gains: PiGains,
    integral: f64,
}

impl Pi {
    /// An element at rest.
    pub fn new(gains: PiGains) -> Pi {
        Pi {
            gains,
            integral: 0.0,
        }
    }

    /// The output for `error` (command minus measurement) over `dt` seconds, with the measured
    /// rate of the controlled variable for damping; clamped to the limits.
    pub fn update(&mut self, error: f64, rate: f64, dt: f64) -> f64 {
        let g = self.gains;
        if !error.is_finite() || !rate.is_finite() || dt.is_nan() || dt < 0.0 {
            return self.output(0.0, 0.0);
        }
        let unclamped = g.kp * error + g.ki * (self.integral + error * dt) - g.kd * rate;
        let inside = unclamped > g.min && unclamped < g.max;
        let unwinding = (unclamped >= g.max && error < 0.0) || (unclamped <= g.min && error > 0.0);
        if inside || unwinding {
            self.integral += error * dt;
        }
        self.output(error, rate)
    }

    fn output(&self, error: f64, rate: f64) -> f64 {
        let g = self.gains;
        (g.kp * error + g.ki * self.integral - g.kd * rate).clamp(g.min, g.max)
    }

    /// The integrator's value (error-seconds).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Sets the integrator so that the output is `output` at zero error and rate (a bumpless
    /// start from a trim).
    pub fn preset(&mut self, output: f64) {
        self.integral = if self.gains.ki != 0.0 {
            output / self.gains.ki
        } else {
            0.0
        };
    }

    /// Forgets the integrator.
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn gains() -> PiGains {
        PiGains {
            kp: 2.0,
            ki: 1.0,
            kd: 0.0,
            min: -1.0,
            max: 1.0,
        }
    }

    #[test]
    fn a_first_order_plant_settles_without_steady_error() {
        // x' = -x + u: PI control removes the steady error a P controller leaves
        let mut pi = Pi::new(PiGains {
            min: -10.0,
            max: 10.0,
            ..gains()
        });
        let (mut x, dt) = (0.0, 0.01);
        for _ in 0..2000 {
            let u = pi.update(1.0 - x, 0.0, dt);
            x += (-x + u) * dt;
        }
        assert!((x - 1.0).abs() < 1e-3, "{x}");
    }

    #[test]
    fn saturation_does_not_wind_up() {
        let mut pi = Pi::new(gains());
        for _ in 0..1000 {
            assert_eq!(pi.update(5.0, 0.0, 0.01), 1.0);
        }
        // the integrator stopped where the output met the limit
        assert!(pi.integral() <= 1.0 / pi.gains.ki + 1e-9);
        // a reversed error leaves the limit at once
        assert!(pi.update(-0.2, 0.0, 0.01) < 1.0);
    }

    #[test]
    fn bad_input_holds_the_output() {
        let mut pi = Pi::new(gains());
        pi.preset(0.5);
        assert_eq!(pi.update(f64::NAN, 0.0, 0.01), 0.5);
        assert_eq!(pi.update(0.1, f64::INFINITY, 0.01), 0.5);
    }

    proptest! {
        #[test]
        fn output_stays_within_limits(e in -100.0f64..100.0, r in -10.0f64..10.0, n in 1usize..50) {
            let mut pi = Pi::new(PiGains { kd: 0.3, ..gains() });
            for _ in 0..n {
                let u = pi.update(e, r, 0.02);
                prop_assert!((-1.0..=1.0).contains(&u));
            }
        }
    }
}
