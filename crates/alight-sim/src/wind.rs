//! Wind: a steady part, discrete gusts, and Dryden turbulence (MIL-F-8785C), all seeded.
//!
//! The Dryden gusts are filtered white noise with the spectra of Beard and McLain's section 4.4:
//! `H_u(s) = sigma_u sqrt(2 V / (pi L_u)) / (s + V / L_u)` along the body x axis and
//! `H_v(s) = sigma_v sqrt(3 V / (pi L_v)) (s + V / (sqrt(3) L_v)) / (s + V / L_v)^2` across (and the
//! same form with `w` vertically). Their variances are `sigma^2`. `u` is the first-order
//! Gauss-Markov process, stepped exactly; `v` and `w` are second order, stepped in sub-steps of
//! at most 5 ms by Euler-Maruyama on their state-space forms.

use crate::sensor::gaussian;
use nalgebra::{Matrix2, Vector2, Vector3};
use rand_chacha::ChaCha8Rng;

/// Turbulence intensities and scale lengths (MIL-F-8785C low altitude, Beard and McLain table
/// 4.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dryden {
    /// Standard deviations along body x, y, z, m/s.
    pub sigma: Vector3<f64>,
    /// Scale lengths along body x, y, z, metres.
    pub length: Vector3<f64>,
}

impl Dryden {
    /// Light turbulence at low altitude (50 m): sigma 1.06, 1.06, 0.7 m/s; L 200, 200, 50 m.
    pub fn light() -> Dryden {
        Dryden {
            sigma: Vector3::new(1.06, 1.06, 0.7),
            length: Vector3::new(200.0, 200.0, 50.0),
        }
    }

    /// Moderate turbulence at low altitude: sigma 2.12, 2.12, 1.4 m/s.
    pub fn moderate() -> Dryden {
        Dryden {
            sigma: Vector3::new(2.12, 2.12, 1.4),
            ..Dryden::light()
        }
    }

    /// No turbulence.
    pub fn calm() -> Dryden {
        Dryden {
            sigma: Vector3::zeros(),
            ..Dryden::light()
        }
    }
}

/// The state of the three gust filters.
#[derive(Clone, Debug)]
pub struct Turbulence {
    params: Dryden,
    u: f64,
    v: Vector2<f64>,
    w: Vector2<f64>,
    rng: ChaCha8Rng,
}

impl Turbulence {
    /// Filters at rest, drawing their noise from `rng`.
    pub fn new(params: Dryden, rng: ChaCha8Rng) -> Turbulence {
        Turbulence {
            params,
            u: 0.0,
            v: Vector2::zeros(),
            w: Vector2::zeros(),
            rng,
        }
    }

    /// Advances the filters by `dt` seconds at airspeed `va` (m/s); returns the body-frame gust,
    /// m/s.
    pub fn step(&mut self, va: f64, dt: f64) -> Vector3<f64> {
        let p = self.params;
        let va = va.max(1.0);
        // u: exact discretisation of the first-order Markov process of variance sigma^2 (its
        // filter driven by noise of intensity pi)
        let a = va / p.length.x;
        let phi = (-a * dt).exp();
        let n = gaussian(&mut self.rng);
        self.u = phi * self.u + p.sigma.x * (1.0 - phi * phi).sqrt() * n;
        let gv = second_order(&mut self.v, p.sigma.y, p.length.y, va, dt, &mut self.rng);
        let gw = second_order(&mut self.w, p.sigma.z, p.length.z, va, dt, &mut self.rng);
        Vector3::new(self.u, gv, gw)
    }
}

/// One step of `sigma sqrt(3V/(pi L)) (s + V/(sqrt3 L)) / (s + V/L)^2` in controllable
/// canonical form, driven by white noise of intensity pi (the spectra's convention: the output
/// variance is then `sigma^2`, as `(pi / 2 pi) * integral |H|^2 = sigma^2`); returns the output.
fn second_order(
    x: &mut Vector2<f64>,
    sigma: f64,
    length: f64,
    va: f64,
    dt: f64,
    rng: &mut ChaCha8Rng,
) -> f64 {
    let a = va / length;
    // x' = A x + B n(t), y = C x with A = [[0, 1], [-a^2, -2a]], B = [0, 1]
    let am = Matrix2::new(0.0, 1.0, -a * a, -2.0 * a);
    let k = sigma * (3.0 * va / (std::f64::consts::PI * length)).sqrt();
    let c = Vector2::new(k * a / 3f64.sqrt(), k);
    let steps = (dt / 0.005).ceil().max(1.0) as usize;
    let h = dt / steps as f64;
    for _ in 0..steps {
        // continuous white noise of two-sided density pi (the spectra's convention) over h
        let n = gaussian(rng);
        *x += am * *x * h + Vector2::new(0.0, n * (std::f64::consts::PI * h).sqrt());
    }
    c.dot(x)
}

/// Wind acting on the aircraft.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wind {
    /// Steady wind, NED m/s (the air's velocity over the ground).
    pub steady_ned: Vector3<f64>,
    /// Gust, body frame m/s.
    pub gust_body: Vector3<f64>,
}

/// A wind model: steady NED wind plus Dryden turbulence in the body frame.
#[derive(Clone, Debug)]
pub struct WindModel {
    /// Steady wind, NED m/s.
    pub steady_ned: Vector3<f64>,
    /// Turbulence filters.
    pub turbulence: Turbulence,
}

impl WindModel {
    /// The wind for the next `dt` seconds at airspeed `va`.
    pub fn step(&mut self, va: f64, dt: f64) -> Wind {
        Wind {
            steady_ned: self.steady_ned,
            gust_body: self.turbulence.step(va, dt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn dryden_gusts_have_their_variance_and_correlation_length() {
        let p = Dryden::light();
        let mut t = Turbulence::new(p, ChaCha8Rng::seed_from_u64(7));
        let (va, dt) = (25.0, 0.02);
        let n = 200_000; // 4000 s, 500 scale lengths of u
        let g: Vec<Vector3<f64>> = (0..n).map(|_| t.step(va, dt)).collect();
        for k in 0..3 {
            let var = g.iter().map(|x| x[k] * x[k]).sum::<f64>() / n as f64;
            let want = p.sigma[k] * p.sigma[k];
            assert!(
                (var / want - 1.0).abs() < 0.1,
                "axis {k}: variance {var}, {want}"
            );
        }
        // u decorrelates as exp(-V tau / L): at tau = L / V its correlation is 1/e
        let lag = (p.length.x / va / dt).round() as usize;
        let c = (0..n - lag).map(|i| g[i].x * g[i + lag].x).sum::<f64>() / (n - lag) as f64;
        let r = c / (p.sigma.x * p.sigma.x);
        assert!((r - (-1f64).exp()).abs() < 0.08, "correlation at L/V: {r}");
        // seeded: the same seed gives the same gusts
        let mut t2 = Turbulence::new(p, ChaCha8Rng::seed_from_u64(7));
        assert_eq!(t2.step(va, dt), g[0]);
    }
}
