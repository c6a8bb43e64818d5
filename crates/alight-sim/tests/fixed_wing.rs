//! The fixed-wing model against physics: trim holds, the longitudinal modes of its linearisation
//! are the classic ones (Lanchester's phugoid) and are what a control step excites, energy
//! behaves (conserved in a vacuum, never gained in an unpowered glide), actuators obey limits.

use alight_sim::fixed_wing::{
    energy, rk4_step, trim, Actuators, Airframe, Controls, State, Wind, GRAVITY,
};
use nalgebra::{Matrix4, UnitQuaternion, Vector3, Vector4};

const DT: f64 = 0.01;

fn fly(
    a: &Airframe,
    s: &State,
    u: &Controls,
    seconds: f64,
    mut each: impl FnMut(f64, &State),
) -> State {
    let mut x = *s;
    let n = (seconds / DT).round() as usize;
    for i in 0..n {
        x = rk4_step(a, &x, u, &Wind::default(), DT);
        each((i + 1) as f64 * DT, &x);
    }
    x
}

fn pitch(s: &State) -> f64 {
    s.attitude.euler_angles().1
}

#[test]
fn trim_holds_level_and_descending_flight() {
    let a = Airframe::aerosonde();
    for (va, gamma_deg) in [(25.0, 0.0), (35.0, 0.0), (25.0, -3.0)] {
        let gamma: f64 = f64::to_radians(gamma_deg);
        let t = trim(&a, va, gamma).expect("trims");
        assert!(t.alpha.abs() < 0.3 && (0.0..=1.0).contains(&t.controls.throttle));
        let end = fly(&a, &t.state, &t.controls, 20.0, |_, _| {});
        let expected_down = -va * gamma.sin() * 20.0;
        assert!(
            (end.position.z - expected_down).abs() < 0.2,
            "{va} m/s {gamma_deg} deg: height off by {}",
            end.position.z - expected_down
        );
        assert!((end.velocity.norm() - va).abs() < 0.01);
        assert!((pitch(&end) - pitch(&t.state)).abs() < 1e-3);
        // the flight path is the trimmed one
        let v_ned = end.attitude * end.velocity;
        let fpa = (-v_ned.z).atan2(v_ned.x);
        assert!((fpa - gamma).abs() < 1e-3, "flight path {fpa}");
    }
}

/// Longitudinal state (u, w, q, theta) of a wings-level state.
fn longitudinal(s: &State) -> Vector4<f64> {
    Vector4::new(s.velocity.x, s.velocity.z, s.rates.y, pitch(s))
}

fn from_longitudinal(x: &Vector4<f64>) -> State {
    State {
        position: Vector3::zeros(),
        velocity: Vector3::new(x[0], 0.0, x[1]),
        attitude: UnitQuaternion::from_euler_angles(0.0, x[3], 0.0),
        rates: Vector3::new(0.0, x[2], 0.0),
    }
}

/// The longitudinal equations `d(u, w, q, theta)/dt` at a state and controls.
fn f_long(a: &Airframe, x: &Vector4<f64>, u: &Controls) -> Vector4<f64> {
    let s = from_longitudinal(x);
    let (fo, mo) = alight_sim::fixed_wing::forces_moments(a, &s, u, &Wind::default());
    let d = alight_sim::fixed_wing::derivative(a, &s, &fo, &mo);
    Vector4::new(d.velocity.x, d.velocity.z, d.rates.y, s.rates.y)
}

/// The numerical Jacobian of the longitudinal equations at a trim, and the elevator column.
fn linearise(a: &Airframe, x0: &Vector4<f64>, u: &Controls) -> (Matrix4<f64>, Vector4<f64>) {
    let mut jac = Matrix4::zeros();
    for k in 0..4 {
        let mut xp = *x0;
        let mut xm = *x0;
        xp[k] += 1e-6;
        xm[k] -= 1e-6;
        let d = (f_long(a, &xp, u) - f_long(a, &xm, u)) / 2e-6;
        jac.set_column(k, &d);
    }
    let (mut up, mut um) = (*u, *u);
    up.elevator += 1e-6;
    um.elevator -= 1e-6;
    let b = (f_long(a, x0, &up) - f_long(a, x0, &um)) / 2e-6;
    (jac, b)
}

/// (natural frequency, damping) of the complex pairs, fastest first.
fn modes(m: &Matrix4<f64>) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im > 0.0)
        .map(|z| (z.norm(), -z.re / z.norm()))
        .collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0));
    v
}

#[test]
fn linear_modes_are_the_short_period_and_lanchesters_phugoid() {
    let a = Airframe::aerosonde();
    for va in [25.0, 35.0] {
        let t = trim(&a, va, 0.0).unwrap();
        let (jac, _) = linearise(&a, &longitudinal(&t.state), &t.controls);
        let m = modes(&jac);
        assert_eq!(m.len(), 2, "two oscillatory modes at {va} m/s: {m:?}");
        let ((w_sp, z_sp), (w_ph, z_ph)) = (m[0], m[1]);
        // Lanchester: the phugoid's frequency is sqrt(2) g / V
        let lanchester = std::f64::consts::SQRT_2 * GRAVITY / va;
        assert!(
            (w_ph / lanchester - 1.0).abs() < 0.15,
            "{va} m/s: phugoid {w_ph} rad/s, Lanchester {lanchester}"
        );
        // the two-state phugoid approximation from the speed derivatives: w^2 = -g Z_u / u0,
        // 2 zeta w = -X_u (this propeller's thrust falls steeply with speed: a damped phugoid)
        let u0 = t.state.velocity.x;
        let (x_u, z_u) = (jac[(0, 0)], jac[(1, 0)]);
        let w_approx = (-GRAVITY * z_u / u0).sqrt();
        let z_approx = -x_u / (2.0 * w_approx);
        assert!(
            (w_ph / w_approx - 1.0).abs() < 0.15,
            "phugoid {w_ph} vs {w_approx}"
        );
        assert!(
            (z_ph / z_approx - 1.0).abs() < 0.25,
            "damping {z_ph} vs {z_approx}"
        );
        assert!(
            w_sp > 5.0 * w_ph && z_sp > 0.3,
            "short period {w_sp} rad/s, {z_sp}"
        );
    }
}

#[test]
fn an_elevator_step_follows_the_linear_model() {
    let a = Airframe::aerosonde();
    let t = trim(&a, 25.0, 0.0).unwrap();
    let x0 = longitudinal(&t.state);
    let (jac, b) = linearise(&a, &x0, &t.controls);
    let de = -0.2f64.to_radians();
    let mut u = t.controls;
    u.elevator += de;
    // the linear prediction, by RK4 on x' = A x + B de
    let lin = |x: &Vector4<f64>| jac * x + b * de;
    let mut dx = Vector4::zeros();
    let mut worst = [0.0f64; 4];
    let mut peak = [0.0f64; 4];
    fly(&a, &t.state, &u, 30.0, |_, s| {
        let k1 = lin(&dx);
        let k2 = lin(&(dx + k1 * (DT / 2.0)));
        let k3 = lin(&(dx + k2 * (DT / 2.0)));
        let k4 = lin(&(dx + k3 * DT));
        dx += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (DT / 6.0);
        let got = longitudinal(s) - x0;
        for k in 0..4 {
            worst[k] = worst[k].max((got[k] - dx[k]).abs());
            peak[k] = peak[k].max(dx[k].abs());
        }
    });
    for k in 0..4 {
        assert!(peak[k] > 0.0, "state {k} moves");
        assert!(
            worst[k] < 0.05 * peak[k],
            "state {k}: nonlinear and linear differ by {} of a peak {}",
            worst[k],
            peak[k]
        );
    }
}

#[test]
fn energy_is_conserved_in_a_vacuum_and_never_gained_gliding() {
    // no air: a tumbling body under gravity alone keeps its energy
    let vacuum = Airframe {
        rho: 0.0,
        ..Airframe::aerosonde()
    };
    let s0 = State {
        position: Vector3::new(0.0, 0.0, -100.0),
        velocity: Vector3::new(20.0, 1.0, -3.0),
        attitude: UnitQuaternion::from_euler_angles(0.2, 0.1, 0.5),
        rates: Vector3::new(1.0, -0.5, 0.7),
    };
    let e0 = energy(&vacuum, &s0);
    let end = fly(&vacuum, &s0, &Controls::default(), 10.0, |_, _| {});
    assert!(((energy(&vacuum, &end) - e0) / e0).abs() < 1e-7);
    // unpowered, controls fixed: drag only takes energy away
    let a = Airframe::aerosonde();
    let t = trim(&a, 25.0, 0.0).unwrap();
    let mut u = t.controls;
    u.throttle = 0.0;
    let mut last = energy(&a, &t.state);
    fly(&a, &t.state, &u, 30.0, |_, s| {
        let e = energy(&a, s);
        assert!(e <= last + 1e-9, "energy gained");
        last = e;
    });
}

#[test]
fn actuators_hold_their_limits_and_rates() {
    let act = Actuators::default();
    let now = Controls::default();
    let cmd = Controls {
        elevator: 1.0,
        aileron: -1.0,
        rudder: 0.1,
        throttle: 2.0,
    };
    let next = act.step(&now, &cmd, 0.02);
    assert!((next.elevator - act.max_rate * 0.02).abs() < 1e-12);
    assert!((next.aileron + act.max_rate * 0.02).abs() < 1e-12);
    assert!((next.throttle - act.max_throttle_rate * 0.02).abs() < 1e-12);
    let mut c = now;
    for _ in 0..100 {
        c = act.step(&c, &cmd, 0.02);
    }
    assert!((c.elevator - act.max_deflection).abs() < 1e-12);
    assert!((c.rudder - 0.1).abs() < 1e-12 && c.throttle == 1.0);
}
