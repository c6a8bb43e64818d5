//! The quadrotor model against Newton and Euler: hover, a thrust step, free fall and a yaw
//! torque, each with its closed-form answer; and the hover cascade flying the model.

use alight_control::hover::{HoverController, HoverEstimate, HoverGains, HoverSetpoint, Vehicle};
use alight_sim::fixed_wing::GRAVITY;
use alight_sim::multirotor::{quad_step, QuadState, Quadrotor};
use nalgebra::{Vector3, Vector4};

const DT: f64 = 0.004;

fn fly(q: &Quadrotor, s: &mut QuadState, command: &Vector4<f64>, seconds: f64) {
    for _ in 0..(seconds / DT).round() as usize {
        *s = quad_step(q, s, command, &Vector3::zeros(), DT);
    }
}

#[test]
fn hover_speed_holds_the_vehicle_still() {
    let q = Quadrotor::iris();
    let w = q.hover_speed();
    // four rotors carry the weight: 4 k w^2 = m g
    assert!((4.0 * q.k_thrust * w * w - q.mass * GRAVITY).abs() < 1e-9);
    let mut s = QuadState::hovering(&q, Vector3::new(0.0, 0.0, -10.0), 0.3);
    fly(&q, &mut s, &Vector4::repeat(w), 5.0);
    assert!((s.position - Vector3::new(0.0, 0.0, -10.0)).norm() < 1e-6);
    assert!(s.velocity.norm() < 1e-6 && s.rates.norm() < 1e-9);
}

#[test]
fn a_thrust_step_climbs_as_newton_and_the_drag_say() {
    let q = Quadrotor::iris();
    // 1.3 times the weight, the rotors already at speed (no lag): m v' = 0.3 m g - c v
    let w = (1.3 * q.mass * GRAVITY / (4.0 * q.k_thrust)).sqrt();
    let mut s = QuadState::hovering(&q, Vector3::zeros(), 0.0);
    s.rotor_speeds = Vector4::repeat(w);
    let t = 3.0;
    fly(&q, &mut s, &Vector4::repeat(w), t);
    let (a0, k) = (0.3 * GRAVITY, q.drag / q.mass);
    let v = a0 / k * (1.0 - (-k * t).exp());
    let z = a0 / k * (t - (1.0 - (-k * t).exp()) / k);
    assert!(
        (-s.velocity.z - v).abs() < 1e-6,
        "climb {} vs {v}",
        -s.velocity.z
    );
    assert!(
        (-s.position.z - z).abs() < 1e-5,
        "height {} vs {z}",
        -s.position.z
    );
    assert!(s.velocity.xy().norm() < 1e-9);
}

#[test]
fn rotors_at_idle_fall_nearly_freely() {
    let q = Quadrotor::iris();
    let idle = q.rotor_speed.0;
    let mut s = QuadState::hovering(&q, Vector3::zeros(), 0.0);
    s.rotor_speeds = Vector4::repeat(idle);
    fly(&q, &mut s, &Vector4::repeat(idle), 1.0);
    let a0 = GRAVITY - 4.0 * q.k_thrust * idle * idle / q.mass;
    let k = q.drag / q.mass;
    let v = a0 / k * (1.0 - (-k).exp());
    assert!((s.velocity.z - v).abs() < 1e-6, "{} vs {v}", s.velocity.z);
}

#[test]
fn a_yaw_torque_spins_the_vehicle_up_as_euler_says() {
    let q = Quadrotor::iris();
    // more thrust on the rotors of one spin, less on the others, the total kept: a yaw torque
    // from the rotors' reaction
    let t0 = q.mass * GRAVITY / 4.0;
    let d = 0.2;
    let thrusts = [t0 + d, t0 + d, t0 - d, t0 - d];
    let cmd = Vector4::from_fn(|i, _| (thrusts[i] / q.k_thrust).sqrt());
    let wrench = q.allocation() * Vector4::from(thrusts);
    assert!((wrench[0] - 4.0 * t0).abs() < 1e-12);
    let mut s = QuadState::hovering(&q, Vector3::zeros(), 0.0);
    s.rotor_speeds = cmd;
    fly(&q, &mut s, &cmd, 0.5);
    // rates grow as torque over inertia (the gyroscopic terms are second order in the rates);
    // the rear arms' 0.20 m against the front's 0.22 m add a small roll torque, also as allocated
    for k in 0..3 {
        let expected = wrench[k + 1] / q.inertia[k] * 0.5;
        assert!(
            (s.rates[k] - expected).abs() < 0.02 * wrench[3].abs() / q.inertia.z,
            "axis {k}: {} vs {expected}",
            s.rates[k]
        );
    }
    assert!(s.rates.z.abs() > 0.4, "yaw rate {}", s.rates.z);
}

#[test]
fn the_hover_cascade_moves_two_metres_and_settles() {
    let q = Quadrotor::iris();
    let v = Vehicle {
        mass: q.mass,
        inertia: q.inertia,
        max_thrust_n: 4.0 * q.k_thrust * q.rotor_speed.1.powi(2),
        max_tilt: 25f64.to_radians(),
    };
    let mut c = HoverController::new(v, HoverGains::default());
    let inv = q.allocation().try_inverse().unwrap();
    let mut s = QuadState::hovering(&q, Vector3::new(0.0, 0.0, -5.0), 0.0);
    let sp = HoverSetpoint {
        position: Vector3::new(2.0, -1.0, -6.0),
        climb_rate: None,
        yaw: 0.5,
    };
    let mut farthest = 0.0f64;
    for _ in 0..(12.0 / DT) as usize {
        let e = HoverEstimate {
            position: s.position,
            velocity: s.velocity,
            attitude: s.attitude,
            rates: s.rates,
        };
        let w = c.update(&e, &sp, DT);
        let f = inv * Vector4::new(w.thrust_n, w.torque.x, w.torque.y, w.torque.z);
        let cmd = f.map(|x| q.speed_for(x));
        s = quad_step(&q, &s, &cmd, &Vector3::zeros(), DT);
        farthest = farthest.max(s.position.x);
    }
    let err = (s.position - sp.position).norm();
    assert!(err < 0.02, "settled {err} m off");
    assert!(farthest < 2.0 * 1.15, "overshoot to {farthest}");
    let yaw = s.attitude.euler_angles().2;
    assert!((yaw - 0.5).abs() < 0.01, "yaw {yaw}");
}
