//! A fixed-wing aircraft as a 6-DOF rigid body: the Aerosonde small UAV of Beard and McLain,
//! *Small Unmanned Aircraft: Theory and Practice* (2012), chapters 3-5 and appendix E: its mass,
//! inertia, geometry, aerodynamic derivatives (with the blended post-stall lift), and its simple
//! propeller model; actuators with limits and rates; trim for a straight flight path.
//!
//! State: position in NED (metres), velocity in the body frame (m/s), attitude `world_from_body`
//! (unit quaternion; CONVENTIONS.md body axes), body rates (rad/s). Controls: elevator,
//! aileron, rudder (radians, the book's signs: positive elevator pitches the nose down) and
//! throttle (0-1). Wind is given in NED (steady part) and in the body frame (gusts), as in the
//! book's chapter 4.

use crate::rk4;
pub use crate::wind::Wind;
pub use alight_control::Controls;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.81;

/// Mass, geometry and aerodynamic data of an airframe (SI units, radians).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)] // the book's symbols, listed in its appendix E
pub struct Airframe {
    pub mass: f64,
    pub jx: f64,
    pub jy: f64,
    pub jz: f64,
    pub jxz: f64,
    pub s_wing: f64,
    pub b: f64,
    pub c: f64,
    pub s_prop: f64,
    pub rho: f64,
    pub k_motor: f64,
    pub c_prop: f64,
    pub e: f64,
    /// Steepness of the blend from linear to flat-plate lift.
    pub m_blend: f64,
    /// Stall angle of attack of the blend, radians.
    pub alpha0: f64,
    pub c_l_0: f64,
    pub c_l_alpha: f64,
    pub c_l_q: f64,
    pub c_l_delta_e: f64,
    pub c_d_p: f64,
    pub c_d_q: f64,
    pub c_d_delta_e: f64,
    pub c_m_0: f64,
    pub c_m_alpha: f64,
    pub c_m_q: f64,
    pub c_m_delta_e: f64,
    pub c_y_0: f64,
    pub c_y_beta: f64,
    pub c_y_p: f64,
    pub c_y_r: f64,
    pub c_y_delta_a: f64,
    pub c_y_delta_r: f64,
    pub c_ell_0: f64,
    pub c_ell_beta: f64,
    pub c_ell_p: f64,
    pub c_ell_r: f64,
    pub c_ell_delta_a: f64,
    pub c_ell_delta_r: f64,
    pub c_n_0: f64,
    pub c_n_beta: f64,
    pub c_n_p: f64,
    pub c_n_r: f64,
    pub c_n_delta_a: f64,
    pub c_n_delta_r: f64,
}

impl Airframe {
    /// The Aerosonde of Beard and McLain's appendix E.
    pub fn aerosonde() -> Airframe {
        Airframe {
            mass: 13.5,
            jx: 0.8244,
            jy: 1.135,
            jz: 1.759,
            jxz: 0.1204,
            s_wing: 0.55,
            b: 2.8956,
            c: 0.18994,
            s_prop: 0.2027,
            rho: 1.2682,
            k_motor: 80.0,
            c_prop: 1.0,
            e: 0.9,
            m_blend: 50.0,
            alpha0: 0.4712,
            c_l_0: 0.28,
            c_l_alpha: 3.45,
            c_l_q: 0.0,
            c_l_delta_e: -0.36,
            c_d_p: 0.0437,
            c_d_q: 0.0,
            c_d_delta_e: 0.0,
            c_m_0: -0.02338,
            c_m_alpha: -0.38,
            c_m_q: -3.6,
            c_m_delta_e: -0.5,
            c_y_0: 0.0,
            c_y_beta: -0.98,
            c_y_p: 0.0,
            c_y_r: 0.0,
            c_y_delta_a: 0.0,
            c_y_delta_r: -0.17,
            c_ell_0: 0.0,
            c_ell_beta: -0.12,
            c_ell_p: -0.26,
            c_ell_r: 0.14,
            c_ell_delta_a: 0.08,
            c_ell_delta_r: 0.105,
            c_n_0: 0.0,
            c_n_beta: 0.25,
            c_n_p: 0.022,
            c_n_r: -0.35,
            c_n_delta_a: 0.06,
            c_n_delta_r: -0.032,
        }
    }

    /// Aspect ratio `b^2 / S`.
    pub fn aspect_ratio(&self) -> f64 {
        self.b * self.b / self.s_wing
    }

    /// Lift coefficient at angle of attack `alpha` (radians): linear below stall, blended
    /// into a flat plate's `2 sign(a) sin^2 a cos a` beyond `alpha0`.
    pub fn c_lift(&self, alpha: f64) -> f64 {
        let m = self.m_blend;
        let a0 = self.alpha0;
        let e1 = (-m * (alpha - a0)).exp();
        let e2 = (m * (alpha + a0)).exp();
        let sigma = (1.0 + e1 + e2) / ((1.0 + e1) * (1.0 + e2));
        let linear = self.c_l_0 + self.c_l_alpha * alpha;
        let plate = 2.0 * alpha.signum() * alpha.sin().powi(2) * alpha.cos();
        (1.0 - sigma) * linear + sigma * plate
    }

    /// Drag coefficient at `alpha`: parasitic plus induced by the linear lift.
    pub fn c_drag(&self, alpha: f64) -> f64 {
        let cl = self.c_l_0 + self.c_l_alpha * alpha;
        self.c_d_p + cl * cl / (std::f64::consts::PI * self.e * self.aspect_ratio())
    }

    fn inertia(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.jx, 0.0, -self.jxz, 0.0, self.jy, 0.0, -self.jxz, 0.0, self.jz,
        )
    }
}

/// Actuator limits and rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// Largest surface deflection, radians.
    pub max_deflection: f64,
    /// Largest surface rate, rad/s.
    pub max_rate: f64,
    /// Largest throttle rate, per second.
    pub max_throttle_rate: f64,
}

impl Default for Actuators {
    fn default() -> Self {
        // hobby servos on a small UAV: +-25 deg at 300 deg/s; the motor spools in 0.5 s
        Actuators {
            max_deflection: 25f64.to_radians(),
            max_rate: 300f64.to_radians(),
            max_throttle_rate: 2.0,
        }
    }
}

impl Actuators {
    /// The controls reached from `now` toward `command` in `dt` seconds.
    pub fn step(&self, now: &Controls, command: &Controls, dt: f64) -> Controls {
        let surface = |a: f64, b: f64| {
            let b = b.clamp(-self.max_deflection, self.max_deflection);
            a + (b - a).clamp(-self.max_rate * dt, self.max_rate * dt)
        };
        let t = command.throttle.clamp(0.0, 1.0);
        Controls {
            elevator: surface(now.elevator, command.elevator),
            aileron: surface(now.aileron, command.aileron),
            rudder: surface(now.rudder, command.rudder),
            throttle: now.throttle
                + (t - now.throttle)
                    .clamp(-self.max_throttle_rate * dt, self.max_throttle_rate * dt),
        }
    }
}

/// The rigid body's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Position, NED metres.
    pub position: Vector3<f64>,
    /// Velocity in the body frame (u, v, w), m/s.
    pub velocity: Vector3<f64>,
    /// `world_from_body`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates (p, q, r), rad/s.
    pub rates: Vector3<f64>,
}

/// Air data relative to the moving air.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirData {
    /// Airspeed, m/s.
    pub airspeed: f64,
    /// Angle of attack, radians.
    pub alpha: f64,
    /// Sideslip, radians.
    pub beta: f64,
}

/// Time derivative of a [`State`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivative {
    /// d position / dt, NED.
    pub position: Vector3<f64>,
    /// d velocity / dt, body.
    pub velocity: Vector3<f64>,
    /// Body rates (the attitude's derivative is `q * (0, rates) / 2`).
    pub rates_now: Vector3<f64>,
    /// d rates / dt.
    pub rates: Vector3<f64>,
}

/// Air data of a state in a wind.
pub fn air_data(s: &State, wind: &Wind) -> AirData {
    let air = s.velocity - s.attitude.inverse() * wind.steady_ned - wind.gust_body;
    let va = air.norm();
    if va < 1e-6 {
        return AirData {
            airspeed: 0.0,
            alpha: 0.0,
            beta: 0.0,
        };
    }
    AirData {
        airspeed: va,
        alpha: air.z.atan2(air.x),
        beta: (air.y / va).clamp(-1.0, 1.0).asin(),
    }
}

/// Forces (body, newtons) and moments (body, newton-metres) on the airframe: gravity,
/// aerodynamics and the propeller.
pub fn forces_moments(
    a: &Airframe,
    s: &State,
    u: &Controls,
    wind: &Wind,
) -> (Vector3<f64>, Vector3<f64>) {
    let gravity = s.attitude.inverse() * Vector3::new(0.0, 0.0, a.mass * GRAVITY);
    let ad = air_data(s, wind);
    let va = ad.airspeed;
    let (p, q, r) = (s.rates.x, s.rates.y, s.rates.z);
    let qbar = 0.5 * a.rho * va * va;
    let (mut aero_f, mut aero_m) = (Vector3::zeros(), Vector3::zeros());
    if va > 1e-3 {
        let (sa, ca) = ad.alpha.sin_cos();
        let lift = qbar
            * a.s_wing
            * (a.c_lift(ad.alpha) + a.c_l_q * a.c * q / (2.0 * va) + a.c_l_delta_e * u.elevator);
        let drag = qbar
            * a.s_wing
            * (a.c_drag(ad.alpha) + a.c_d_q * a.c * q / (2.0 * va) + a.c_d_delta_e * u.elevator);
        let bv = a.b / (2.0 * va);
        let side = qbar
            * a.s_wing
            * (a.c_y_0
                + a.c_y_beta * ad.beta
                + a.c_y_p * bv * p
                + a.c_y_r * bv * r
                + a.c_y_delta_a * u.aileron
                + a.c_y_delta_r * u.rudder);
        aero_f = Vector3::new(-drag * ca + lift * sa, side, -drag * sa - lift * ca);
        let ell = qbar
            * a.s_wing
            * a.b
            * (a.c_ell_0
                + a.c_ell_beta * ad.beta
                + a.c_ell_p * bv * p
                + a.c_ell_r * bv * r
                + a.c_ell_delta_a * u.aileron
                + a.c_ell_delta_r * u.rudder);
        let m = qbar
            * a.s_wing
            * a.c
            * (a.c_m_0
                + a.c_m_alpha * ad.alpha
                + a.c_m_q * a.c * q / (2.0 * va)
                + a.c_m_delta_e * u.elevator);
        let n = qbar
            * a.s_wing
            * a.b
            * (a.c_n_0
                + a.c_n_beta * ad.beta
                + a.c_n_p * bv * p
                + a.c_n_r * bv * r
                + a.c_n_delta_a * u.aileron
                + a.c_n_delta_r * u.rudder);
        aero_m = Vector3::new(ell, m, n);
    }
    // the book's propeller: the momentum of the slipstream over the airspeed
    let thrust = 0.5 * a.rho * a.s_prop * a.c_prop * ((a.k_motor * u.throttle).powi(2) - va * va);
    (gravity + aero_f + Vector3::new(thrust, 0.0, 0.0), aero_m)
}

/// The equations of motion: `(d position, d velocity, d rates)` for given forces and moments.
pub fn derivative(a: &Airframe, s: &State, f: &Vector3<f64>, m: &Vector3<f64>) -> Derivative {
    let j = a.inertia();
    let w = s.rates;
    let j_inv = j.try_inverse().unwrap_or_else(Matrix3::identity);
    Derivative {
        position: s.attitude * s.velocity,
        velocity: -w.cross(&s.velocity) + f / a.mass,
        rates_now: w,
        rates: j_inv * (m - w.cross(&(j * w))),
    }
}

impl rk4::Advance<Derivative> for State {
    fn advanced(&self, d: &Derivative, h: f64) -> State {
        State {
            position: self.position + d.position * h,
            velocity: self.velocity + d.velocity * h,
            attitude: self.attitude * UnitQuaternion::from_scaled_axis(d.rates_now * h),
            rates: self.rates + d.rates * h,
        }
    }
}

impl rk4::Average for Derivative {
    fn average(k: [&Self; 4]) -> Self {
        Derivative {
            position: rk4::mean(k.map(|d| d.position)),
            velocity: rk4::mean(k.map(|d| d.velocity)),
            rates_now: rk4::mean(k.map(|d| d.rates_now)),
            rates: rk4::mean(k.map(|d| d.rates)),
        }
    }
}

/// One classical Runge-Kutta step of `dt` seconds with controls and wind held.
pub fn rk4_step(a: &Airframe, s: &State, u: &Controls, wind: &Wind, dt: f64) -> State {
    let mut next = rk4::step(s, dt, |x: &State| {
        let (fo, mo) = forces_moments(a, x, u, wind);
        derivative(a, x, &fo, &mo)
    });
    next.attitude.renormalize();
    next
}

/// A trimmed straight flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trim {
    /// The state (at the origin, heading north, wings level).
    pub state: State,
    /// The controls that hold it.
    pub controls: Controls,
    /// Angle of attack, radians.
    pub alpha: f64,
}

/// Trim for wings-level straight flight at airspeed `va` (m/s) on flight-path angle `gamma`
/// (radians, positive climbing) in still air: angle of attack, elevator and throttle from
/// Newton's method on the body accelerations and the pitch acceleration. `None` when it does
/// not converge or needs a throttle outside 0-1 or an elevator beyond 45 deg.
pub fn trim(a: &Airframe, va: f64, gamma: f64) -> Option<Trim> {
    let make = |x: &[f64; 3]| {
        let (alpha, de, dt) = (x[0], x[1], x[2]);
        let theta = alpha + gamma;
        let s = State {
            position: Vector3::zeros(),
            velocity: Vector3::new(va * alpha.cos(), 0.0, va * alpha.sin()),
            attitude: UnitQuaternion::from_euler_angles(0.0, theta, 0.0),
            rates: Vector3::zeros(),
        };
        let u = Controls {
            elevator: de,
            aileron: 0.0,
            rudder: 0.0,
            throttle: dt,
        };
        (s, u)
    };
    let residual = |x: &[f64; 3]| {
        let (s, u) = make(x);
        let (f, m) = forces_moments(a, &s, &u, &Wind::default());
        let d = derivative(a, &s, &f, &m);
        nalgebra::Vector3::new(d.velocity.x, d.velocity.z, d.rates.y)
    };
    let mut x = [0.05, 0.0, 0.5];
    for _ in 0..50 {
        let r = residual(&x);
        if r.norm() < 1e-10 {
            break;
        }
        let mut jac = Matrix3::zeros();
        for k in 0..3 {
            let mut xp = x;
            let h = 1e-7;
            xp[k] += h;
            let rp = residual(&xp);
            for i in 0..3 {
                jac[(i, k)] = (rp[i] - r[i]) / h;
            }
        }
        let step = jac.lu().solve(&(-r))?;
        for k in 0..3 {
            x[k] += step[k];
        }
    }
    let r = residual(&x);
    let ok = r.norm() < 1e-6 && (0.0..=1.0).contains(&x[2]) && x[1].abs() < 45f64.to_radians();
    ok.then(|| {
        let (state, controls) = make(&x);
        Trim {
            state,
            controls,
            alpha: x[0],
        }
    })
}

/// Total mechanical energy (kinetic, rotational and potential above NED z = 0), joules.
pub fn energy(a: &Airframe, s: &State) -> f64 {
    let j = a.inertia();
    0.5 * a.mass * s.velocity.norm_squared() + 0.5 * s.rates.dot(&(j * s.rates))
        - a.mass * GRAVITY * s.position.z
}
