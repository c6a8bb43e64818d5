//! A quadrotor as a 6-DOF rigid body, for the VTOL landing on the T.
//!
//! The data are those of the 3DR Iris as PX4's simulator models it (mass 1.5 kg, inertia
//! 0.029/0.029/0.055 kg m^2, rotor thrust constant 5.84e-6 N s^2, torque 0.06 m per newton of
//! thrust, rotors up to 1100 rad/s with a first-order lag), in the X configuration with the
//! rotors 0.13 m fore/aft and 0.22 m left/right of the centre of gravity; rotor drag is a linear
//! force against the air-relative velocity.
//!
//! State: position in NED (metres), velocity in NED (m/s), attitude `world_from_body`
//! (CONVENTIONS.md body axes: x forward, y right, z down), body rates (rad/s), rotor speeds
//! (rad/s). Input: commanded rotor speeds.

use crate::fixed_wing::GRAVITY;
use crate::rk4;
use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3, Vector4};

/// Mass, geometry and rotor data of a quadrotor (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadrotor {
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia about body x, y, z, kg m^2.
    pub inertia: Vector3<f64>,
    /// Rotor positions (body x, y), metres; rotors 0 and 1 turn one way, 2 and 3 the other.
    pub rotors: [[f64; 2]; 4],
    /// Spin direction of each rotor: +1 when its reaction torque is about +z (body down).
    pub spin: [f64; 4],
    /// Thrust per squared rotor speed, N s^2.
    pub k_thrust: f64,
    /// Reaction torque per newton of thrust, metres.
    pub k_torque: f64,
    /// Rotor speed range, rad/s.
    pub rotor_speed: (f64, f64),
    /// Time constant of a rotor's speed, seconds.
    pub rotor_tau_s: f64,
    /// Linear drag against the air-relative velocity, N per m/s.
    pub drag: f64,
    /// Height of the landing gear's feet below the centre of gravity, metres.
    pub gear_height_m: f64,
}

impl Quadrotor {
    /// The 3DR Iris of PX4's simulator.
    pub fn iris() -> Self {
        Quadrotor {
            mass: 1.5,
            inertia: Vector3::new(0.029125, 0.029125, 0.055225),
            // front right, rear left (one spin); front left, rear right (the other)
            rotors: [[0.13, 0.22], [-0.13, -0.2], [0.13, -0.22], [-0.13, 0.2]],
            spin: [1.0, 1.0, -1.0, -1.0],
            k_thrust: 5.84e-6,
            k_torque: 0.06,
            rotor_speed: (100.0, 1100.0),
            rotor_tau_s: 0.02,
            drag: 0.25,
            gear_height_m: 0.1,
        }
    }

    /// The allocation: `[thrust N, roll, pitch, yaw torque N m] = A * [rotor thrusts N]`.
    pub fn allocation(&self) -> Matrix4<f64> {
        let mut a = Matrix4::zeros();
        for (i, (r, s)) in self.rotors.iter().zip(self.spin).enumerate() {
            // thrust along -z at (x, y): torque r x F = (-y T, x T, 0)
            a[(0, i)] = 1.0;
            a[(1, i)] = -r[1];
            a[(2, i)] = r[0];
            a[(3, i)] = s * self.k_torque;
        }
        a
    }

    /// Rotor speed for a thrust, rad/s, within the rotors' range.
    pub fn speed_for(&self, thrust_n: f64) -> f64 {
        (thrust_n.max(0.0) / self.k_thrust)
            .sqrt()
            .clamp(self.rotor_speed.0, self.rotor_speed.1)
    }

    /// Rotor speed that hovers, rad/s.
    pub fn hover_speed(&self) -> f64 {
        self.speed_for(self.mass * GRAVITY / 4.0)
    }
}

/// The state of a quadrotor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadState {
    /// Position, NED, metres.
    pub position: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub velocity: Vector3<f64>,
    /// `world_from_body`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates (p, q, r), rad/s.
    pub rates: Vector3<f64>,
    /// Rotor speeds, rad/s.
    pub rotor_speeds: Vector4<f64>,
}

impl QuadState {
    /// Hovering at `position` heading `yaw` (radians), rotors at the hover speed.
    pub fn hovering(q: &Quadrotor, position: Vector3<f64>, yaw: f64) -> Self {
        QuadState {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            rates: Vector3::zeros(),
            rotor_speeds: Vector4::repeat(q.hover_speed()),
        }
    }
}

#[derive(Clone, Copy)]
struct Rate {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    rates_now: Vector3<f64>,
    rates: Vector3<f64>,
    rotor_speeds: Vector4<f64>,
}

/// Total force (NED, newtons, gravity included) and body torque (N m) on the vehicle.
pub fn forces_torques(
    q: &Quadrotor,
    s: &QuadState,
    wind_ned: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let thrusts = s.rotor_speeds.map(|w| q.k_thrust * w * w);
    let wrench = q.allocation() * thrusts;
    let thrust_ned = s.attitude * Vector3::new(0.0, 0.0, -wrench[0]);
    let force =
        thrust_ned + Vector3::new(0.0, 0.0, q.mass * GRAVITY) - (s.velocity - wind_ned) * q.drag;
    (force, Vector3::new(wrench[1], wrench[2], wrench[3]))
}

fn rate_of(q: &Quadrotor, s: &QuadState, command: &Vector4<f64>, wind_ned: &Vector3<f64>) -> Rate {
    let (force, torque) = forces_torques(q, s, wind_ned);
    let j = Matrix3::from_diagonal(&q.inertia);
    let w = s.rates;
    // Euler's equations for a principal-axis body
    let w_dot = (torque - w.cross(&(j * w))).component_div(&q.inertia);
    let cmd = command.map(|c| c.clamp(q.rotor_speed.0, q.rotor_speed.1));
    Rate {
        position: s.velocity,
        velocity: force / q.mass,
        rates_now: w,
        rates: w_dot,
        rotor_speeds: (cmd - s.rotor_speeds) / q.rotor_tau_s,
    }
}

impl rk4::Advance<Rate> for QuadState {
    fn advanced(&self, d: &Rate, h: f64) -> QuadState {
        QuadState {
            position: self.position + d.position * h,
            velocity: self.velocity + d.velocity * h,
            attitude: self.attitude * UnitQuaternion::from_scaled_axis(d.rates_now * h),
            rates: self.rates + d.rates * h,
            rotor_speeds: self.rotor_speeds + d.rotor_speeds * h,
        }
    }
}

impl rk4::Average for Rate {
    fn average(k: [&Self; 4]) -> Self {
        Rate {
            position: rk4::mean(k.map(|d| d.position)),
            velocity: rk4::mean(k.map(|d| d.velocity)),
            rates_now: rk4::mean(k.map(|d| d.rates_now)),
            rates: rk4::mean(k.map(|d| d.rates)),
            rotor_speeds: rk4::mean(k.map(|d| d.rotor_speeds)),
        }
    }
}

/// One classical Runge-Kutta step of `dt` seconds with rotor-speed command `command` (rad/s)
/// and wind `wind_ned` (m/s).
pub fn quad_step(
    q: &Quadrotor,
    s: &QuadState,
    command: &Vector4<f64>,
    wind_ned: &Vector3<f64>,
    dt: f64,
) -> QuadState {
    let mut next = rk4::step(s, dt, |x: &QuadState| rate_of(q, x, command, wind_ned));
    next.attitude.renormalize();
    next
}
