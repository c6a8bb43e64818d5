//! The classical fourth-order Runge-Kutta step, for the rigid bodies' states: each state says
//! how it advances along a derivative (the attitude on the rotation vector of the body rates),
//! each derivative how four of them average.

use std::ops::{Add, Div, Mul};

/// A state that advances along a derivative `D`.
pub trait Advance<D> {
    /// The state `h` seconds along `d`.
    fn advanced(&self, d: &D, h: f64) -> Self;
}

/// A derivative that RK4 averages.
pub trait Average: Sized {
    /// RK4's weighted mean of the four stages' derivatives, field by field ([`mean`]).
    fn average(k: [&Self; 4]) -> Self;
}

/// RK4's weighted mean of four stages' values, `(k1 + 2 k2 + 2 k3 + k4) / 6`.
pub fn mean<T>(k: [T; 4]) -> T
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T> + Div<f64, Output = T>,
{
    (k[0] + k[1] * 2.0 + k[2] * 2.0 + k[3]) / 6.0
}

/// One step of `dt` seconds from `s`, with `rate` the state's derivative (inputs held over the
/// step).
pub fn step<S: Advance<D>, D: Average>(s: &S, dt: f64, rate: impl Fn(&S) -> D) -> S {
    let k1 = rate(s);
    let k2 = rate(&s.advanced(&k1, dt / 2.0));
    let k3 = rate(&s.advanced(&k2, dt / 2.0));
    let k4 = rate(&s.advanced(&k3, dt));
    s.advanced(&D::average([&k1, &k2, &k3, &k4]), dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x' = x: one step of RK4 is the exponential's Taylor series to the fourth order.
    struct X(f64);
    impl Advance<f64> for X {
        fn advanced(&self, d: &f64, h: f64) -> X {
            X(self.0 + d * h)
        }
    }
    impl Average for f64 {
        fn average(k: [&f64; 4]) -> f64 {
            mean(k.map(|x| *x))
        }
    }

    #[test]
    fn a_step_of_exponential_growth_is_its_fourth_order_series() {
        let h = 0.1_f64;
        let x = step(&X(1.0), h, |x| x.0).0;
        let series = 1.0 + h + h * h / 2.0 + h.powi(3) / 6.0 + h.powi(4) / 24.0;
        assert!((x - series).abs() < 1e-15, "{x} against {series}");
        // and its error against e^h is of the fifth order
        assert!((x - h.exp()).abs() < h.powi(5) / 100.0);
    }
}
