//! What the autopilot says of the vehicle: attitude, local position and velocity, range to the
//! ground, kept with the times they were valid, so that a frame is put in the local frame by the
//! attitude at its capture time (latency compensation) and never by a stale one.

use crate::dialect::MavMessage;
use crate::timesync::ClockOffset;
use alight_geometry::frames::Euler;
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// Attitude samples kept, seconds of history at the usual 50 Hz.
const HISTORY: usize = 100;

/// A sample the autopilot sent: when it was valid (the autopilot's `time_boot_ms`) and when we
/// received it (our clock, microseconds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamped<T> {
    /// The autopilot's time of the sample, microseconds since its boot.
    pub remote_us: i64,
    /// When it reached us, microseconds (our clock).
    pub received_us: i64,
    /// The value.
    pub value: T,
}

/// Local position and velocity, NED, metres and m/s (LOCAL_POSITION_NED).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalPosition {
    /// Position, NED, metres.
    pub position_ned_m: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: Vector3<f64>,
}

/// How old a sample may be to be used, microseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaxAge {
    /// Attitude: farther than this from a frame's capture time, no attitude for it.
    pub attitude_us: i64,
    /// Position and range.
    pub position_us: i64,
}

impl Default for MaxAge {
    /// 100 ms for the attitude (five samples at 50 Hz), 500 ms for position and range.
    fn default() -> Self {
        MaxAge {
            attitude_us: 100_000,
            position_us: 500_000,
        }
    }
}

/// The vehicle as the autopilot reports it.
#[derive(Clone, Debug, Default)]
pub struct VehicleState {
    attitude: VecDeque<Stamped<Euler>>,
    /// The last local position.
    pub local: Option<Stamped<LocalPosition>>,
    /// The last downward range, metres (DISTANCE_SENSOR facing down).
    pub range_m: Option<Stamped<f64>>,
    /// When the last HEARTBEAT arrived (our clock, microseconds).
    pub heartbeat_us: Option<i64>,
    /// The autopilot's system id, from its HEARTBEAT.
    pub system_id: Option<u32>,
}

fn finite3(v: [f32; 3]) -> Option<Vector3<f64>> {
    v.iter()
        .all(|x| x.is_finite())
        .then(|| Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64))
}

impl VehicleState {
    /// No word from the autopilot yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one message from system `system_id` received at `received_us` (our clock). Returns
    /// whether it changed the state; a message with a non-finite field changes nothing.
    pub fn update(&mut self, system_id: u32, msg: &MavMessage, received_us: i64) -> bool {
        let push = |att: &mut VecDeque<Stamped<Euler>>, remote_ms: u32, e: Euler| {
            att.push_back(Stamped {
                remote_us: remote_ms as i64 * 1000,
                received_us,
                value: e,
            });
            while att.len() > HISTORY {
                att.pop_front();
            }
        };
        match msg {
            MavMessage::HEARTBEAT(_) => {
                self.heartbeat_us = Some(received_us);
                self.system_id = Some(system_id);
                true
            }
            MavMessage::ATTITUDE(a) => match finite3([a.roll, a.pitch, a.yaw]) {
                Some(v) => {
                    let e = Euler {
                        roll: v.x,
                        pitch: v.y,
                        yaw: v.z,
                    };
                    push(&mut self.attitude, a.time_boot_ms, e);
                    true
                }
                None => false,
            },
            MavMessage::ATTITUDE_QUATERNION(a) => {
                let q = [a.q1, a.q2, a.q3, a.q4];
                let n = q.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
                if !(n.is_finite() && n > 0.5) {
                    return false;
                }
                let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[0] as f64,
                    q[1] as f64,
                    q[2] as f64,
                    q[3] as f64,
                ));
                let e = Euler::from_world_from_body(&q.to_rotation_matrix());
                push(&mut self.attitude, a.time_boot_ms, e);
                true
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                match (finite3([p.x, p.y, p.z]), finite3([p.vx, p.vy, p.vz])) {
                    (Some(position_ned_m), Some(velocity_ned_mps)) => {
                        self.local = Some(Stamped {
                            remote_us: p.time_boot_ms as i64 * 1000,
                            received_us,
                            value: LocalPosition {
                                position_ned_m,
                                velocity_ned_mps,
                            },
                        });
                        true
                    }
                    _ => false,
                }
            }
            MavMessage::DISTANCE_SENSOR(d) => {
                // MAV_SENSOR_ROTATION_PITCH_270 = 25: facing down
                if d.orientation as u32 != 25 || d.current_distance == 0 {
                    return false;
                }
                self.range_m = Some(Stamped {
                    remote_us: d.time_boot_ms as i64 * 1000,
                    received_us,
                    value: d.current_distance as f64 / 100.0,
                });
                true
            }
            _ => false,
        }
    }

    /// The attitude nearest in time to `capture_us` (our clock): by the autopilot's own sample
    /// times once `clock` knows its offset, else by when the samples arrived. `None` when the
    /// nearest is more than `max_age.attitude_us` away.
    pub fn attitude_at(
        &self,
        capture_us: i64,
        clock: &ClockOffset,
        max_age: &MaxAge,
    ) -> Option<Euler> {
        // the autopilot's boot clock in microseconds: TIMESYNC's clock for ArduPilot and PX4
        let time = |s: &Stamped<Euler>| match clock.to_local_us(s.remote_us) {
            Some(local) => local,
            None => s.received_us,
        };
        self.attitude
            .iter()
            .min_by_key(|s| (time(s) - capture_us).abs())
            .filter(|s| (time(s) - capture_us).abs() <= max_age.attitude_us)
            .map(|s| s.value)
    }

    /// The local position when it arrived within `max_age.position_us` of `now_us`.
    pub fn local_at(&self, now_us: i64, max_age: &MaxAge) -> Option<LocalPosition> {
        self.local
            .filter(|s| (now_us - s.received_us).abs() <= max_age.position_us)
            .map(|s| s.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect::{ATTITUDE_DATA, LOCAL_POSITION_NED_DATA};

    fn attitude(ms: u32, roll: f32) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            roll,
            pitch: 0.1,
            yaw: -0.5,
            rollspeed: 0.0,
            pitchspeed: 0.0,
            yawspeed: 0.0,
        })
    }

    #[test]
    fn the_attitude_at_a_capture_time_is_the_nearest_sample_of_the_autopilots_clock() {
        let mut v = VehicleState::new();
        // samples at the autopilot's 1000, 1020, ... ms; they reach us 30 ms later, and the
        // autopilot's clock is 5 s behind ours
        for k in 0..10u32 {
            let remote_ms = 1000 + 20 * k;
            let rx = (remote_ms as i64 + 5000 + 30) * 1000;
            assert!(v.update(1, &attitude(remote_ms, k as f32 * 0.01), rx));
        }
        let mut clock = ClockOffset::new();
        let req = ClockOffset::request(100_000_000);
        let ans = ClockOffset::answer(&req, 100_000_000 - 5_000_000_000 + 1_000_000).unwrap();
        assert!(clock.take_answer(&ans, 102_000_000));
        let max_age = MaxAge::default();
        // a frame captured at our 6.061 s is the autopilot's 1.061 s: sample k = 3 (1.060 s)
        let e = v.attitude_at(6_061_000, &clock, &max_age).unwrap();
        assert!((e.roll - 0.03).abs() < 1e-6, "{e:?}");
        // by arrival times alone the same frame would take the sample that arrived nearest
        let e = v
            .attitude_at(6_061_000, &ClockOffset::new(), &max_age)
            .unwrap();
        assert!((e.roll - 0.02).abs() < 1e-6, "{e:?}");
        // nothing near a frame long after the last sample
        assert!(v.attitude_at(9_000_000, &clock, &max_age).is_none());
    }

    #[test]
    fn non_finite_fields_change_nothing() {
        let mut v = VehicleState::new();
        assert!(!v.update(1, &attitude(0, f32::NAN), 0));
        let p = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 0,
            x: 1.0,
            y: f32::INFINITY,
            z: -3.0,
            vx: 0.0,
            vy: 0.0,
            vz: 0.0,
        });
        assert!(!v.update(1, &p, 0));
        assert!(v.local.is_none());
        assert!(v
            .attitude_at(0, &ClockOffset::new(), &MaxAge::default())
            .is_none());
    }
}
