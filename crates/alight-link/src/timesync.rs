//! The autopilot's clock, from MAVLink TIMESYNC round trips.
//!
//! A request carries `tc1 = 0` and `ts1` = the sender's time in nanoseconds; the answer carries
//! the same `ts1` and `tc1` = the answerer's time. From one round trip sent at `t0` and answered at
//! `t1` (our clock) with the remote time `r`, the offset `r - (t0 + t1) / 2` is exact when the two
//! legs take as long; the error is at most half the round trip. The estimate is the offset of the
//! round trip with the shortest time among the last [`WINDOW`] (the one least delayed by queues),
//! as NTP's clock filter does. Times come in as arguments: nothing here reads a clock.

use crate::dialect::TIMESYNC_DATA;
use std::collections::VecDeque;

/// Round trips the estimate chooses from.
pub const WINDOW: usize = 16;

/// Round trips longer than this are not used, nanoseconds: their offset is uncertain by half.
pub const MAX_ROUND_TRIP_NS: i64 = 50_000_000;

/// One round trip: its length and the offset it measured, nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct RoundTrip {
    rtt_ns: i64,
    offset_ns: i64,
}

/// The offset of the autopilot's clock from ours.
#[derive(Clone, Debug, Default)]
pub struct ClockOffset {
    trips: VecDeque<RoundTrip>,
}

impl ClockOffset {
    /// No round trip yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A TIMESYNC request to send at `now_ns` (our clock, nanoseconds).
    pub fn request(now_ns: i64) -> TIMESYNC_DATA {
        TIMESYNC_DATA {
            tc1: 0,
            ts1: now_ns,
            target_system: 0,
            target_component: 0,
        }
    }

    /// The answer to a peer's TIMESYNC request received at `now_ns`; `None` when `msg` is itself
    /// an answer.
    pub fn answer(msg: &TIMESYNC_DATA, now_ns: i64) -> Option<TIMESYNC_DATA> {
        (msg.tc1 == 0).then_some(TIMESYNC_DATA {
            tc1: now_ns,
            ts1: msg.ts1,
            target_system: 0,
            target_component: 0,
        })
    }

    /// Takes an answer to one of our requests, received at `now_ns` (our clock). Returns whether
    /// it was used: answers to another node's requests (a `ts1` not in our past), round trips
    /// longer than [`MAX_ROUND_TRIP_NS`] and requests are not.
    pub fn take_answer(&mut self, msg: &TIMESYNC_DATA, now_ns: i64) -> bool {
        let rtt_ns = now_ns - msg.ts1;
        if msg.tc1 == 0 || !(0..=MAX_ROUND_TRIP_NS).contains(&rtt_ns) {
            return false;
        }
        let mid = msg.ts1 + rtt_ns / 2;
        self.trips.push_back(RoundTrip {
            rtt_ns,
            offset_ns: msg.tc1 - mid,
        });
        while self.trips.len() > WINDOW {
            self.trips.pop_front();
        }
        true
    }

    /// `remote - ours`, nanoseconds, from the shortest recent round trip; `None` before the first.
    pub fn offset_ns(&self) -> Option<i64> {
        self.trips
            .iter()
            .min_by_key(|t| t.rtt_ns)
            .map(|t| t.offset_ns)
    }

    /// The bound on [`Self::offset_ns`]'s error, nanoseconds (half the round trip it came from).
    pub fn uncertainty_ns(&self) -> Option<i64> {
        self.trips.iter().map(|t| t.rtt_ns / 2).min()
    }

    /// A time of ours, microseconds, in the autopilot's clock.
    pub fn to_remote_us(&self, local_us: i64) -> Option<i64> {
        self.offset_ns().map(|o| local_us + o.div_euclid(1000))
    }

    /// A time of the autopilot's, microseconds, in our clock.
    pub fn to_local_us(&self, remote_us: i64) -> Option<i64> {
        self.offset_ns().map(|o| remote_us - o.div_euclid(1000))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A remote clock `offset` ahead of ours; legs of `out` and `back` nanoseconds.
    fn trip(c: &mut ClockOffset, t0: i64, offset: i64, out: i64, back: i64) -> bool {
        let req = ClockOffset::request(t0);
        let ans = ClockOffset::answer(&req, t0 + out + offset).unwrap();
        c.take_answer(&ans, t0 + out + back)
    }

    #[test]
    fn symmetric_legs_give_the_offset_exactly() {
        let mut c = ClockOffset::new();
        assert_eq!(c.offset_ns(), None);
        let offset = 1_234_567_890_123;
        assert!(trip(&mut c, 5_000_000, offset, 300_000, 300_000));
        assert_eq!(c.offset_ns(), Some(offset));
        assert_eq!(c.to_remote_us(10), Some(10 + offset / 1000));
        assert_eq!(c.to_local_us(10 + offset / 1000), Some(10));
    }

    #[test]
    fn the_shortest_round_trip_wins_and_bounds_the_error() {
        // queueing delays one leg by up to 20 ms; the shortest trip's error is within half of it
        let mut c = ClockOffset::new();
        let offset = -7_000_000_000;
        let delays = [20_000_000, 4_000_000, 11_000_000, 150_000, 9_000_000];
        for (k, d) in delays.iter().enumerate() {
            trip(
                &mut c,
                k as i64 * 1_000_000_000,
                offset,
                100_000 + d,
                100_000,
            );
        }
        let err = (c.offset_ns().unwrap() - offset).abs();
        assert_eq!(err, 75_000, "half the extra leg of the shortest trip");
        assert!(err <= c.uncertainty_ns().unwrap());
    }

    #[test]
    fn old_trips_leave_the_window() {
        let mut c = ClockOffset::new();
        trip(&mut c, 0, 1_000, 10, 10);
        for k in 1..=WINDOW as i64 {
            trip(&mut c, k * 1_000_000_000, 2_000_000, 5_000_000, 5_000_000);
        }
        assert_eq!(c.offset_ns(), Some(2_000_000));
    }

    #[test]
    fn requests_foreign_answers_and_long_trips_are_not_used() {
        let mut c = ClockOffset::new();
        let req = ClockOffset::request(100);
        assert!(!c.take_answer(&req, 200), "a request");
        assert!(ClockOffset::answer(&ClockOffset::answer(&req, 5).unwrap(), 9).is_none());
        let foreign = TIMESYNC_DATA {
            tc1: 50,
            ts1: 1_000,
            target_system: 0,
            target_component: 0,
        };
        assert!(!c.take_answer(&foreign, 500), "ts1 in our future");
        let slow = ClockOffset::answer(&ClockOffset::request(0), 10).unwrap();
        assert!(!c.take_answer(&slow, MAX_ROUND_TRIP_NS + 1));
        assert_eq!(c.offset_ns(), None);
    }
}
