//! A video stream's own frame timestamps on our clock.
//!
//! A stream's timestamps (a file's or an RTSP stream's presentation times, a device's) keep the
//! camera's spacing of its frames but count from their own origin; a frame's arrival on our
//! clock carries the pipeline's delay plus the jitter of buffers and pipes, which comes in bursts.
//! `arrival - stamp` is then the clocks' offset plus that delay: its least value over a recent
//! window is the offset plus the least delay, the frame that came through fastest. A frame's
//! capture time is its stamp on that offset, less the latency the user gives (exposure to the
//! least-delayed arrival): the stream's spacing, none of the jitter. The window slides, so a
//! camera clock that drifts against ours is followed; a stamp that steps back or jumps (a new
//! stream epoch, a reconnect) starts the window again. Times come in as arguments.

use std::collections::VecDeque;

/// How long the least offset is taken over, microseconds of arrival time.
pub const WINDOW_US: i64 = 10_000_000;

/// An offset this far from the window's least, either way, is a new epoch of the stream's
/// timestamps (a jump or a step back), microseconds: no pipe delays a frame by as much.
pub const EPOCH_JUMP_US: i64 = 2_000_000;

/// The map from a stream's timestamps to our clock.
#[derive(Clone, Debug, Default)]
pub struct StreamClock {
    /// `(arrival_us, arrival_us - stamp_us)` of recent frames, offsets increasing from the
    /// front (a monotonic queue: the front is the window's least).
    offsets: VecDeque<(i64, i64)>,
    /// The last frame's stamp, microseconds of the stream's clock.
    last_stamp_us: Option<i64>,
}

impl StreamClock {
    /// The capture time on our clock, microseconds, of a frame stamped `stamp_us` by its stream
    /// that arrived at `arrival_us` (our clock), given the latency from exposure to the
    /// least-delayed arrival, `latency_us`.
    pub fn capture_us(&mut self, stamp_us: i64, arrival_us: i64, latency_us: i64) -> i64 {
        let offset = arrival_us - stamp_us;
        let stepped_back = self.last_stamp_us.is_some_and(|s| stamp_us < s);
        let jumped = self
            .offsets
            .front()
            .is_some_and(|&(_, least)| (offset - least).abs() > EPOCH_JUMP_US);
        if stepped_back || jumped {
            self.offsets.clear();
        }
        self.last_stamp_us = Some(stamp_us);
        while self
            .offsets
            .front()
            .is_some_and(|&(at, _)| at < arrival_us - WINDOW_US)
        {
            self.offsets.pop_front();
        }
        while self.offsets.back().is_some_and(|&(_, o)| o >= offset) {
            self.offsets.pop_back();
        }
        self.offsets.push_back((arrival_us, offset));
        let least = self.offsets.front().map_or(offset, |&(_, o)| o);
        stamp_us + least - latency_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A camera at 30 frames a second whose clock starts at `origin_us` and runs `drift` fast;
    /// each frame arrives `latency_us` after exposure plus a jitter of 0-40 ms, in bursts (a
    /// frame held in a buffer takes the next ones with it).
    fn stream(origin_us: i64, drift: f64, seed: u64) -> Vec<(i64, i64, i64)> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut held = 0i64;
        (0..900)
            .map(|k| {
                let exposure = 5_000_000 + k * 33_333;
                let stamp = origin_us + ((exposure - 5_000_000) as f64 * (1.0 + drift)) as i64;
                held = if rng.random_bool(0.1) {
                    rng.random_range(0..40_000)
                } else {
                    (held - 33_333).max(rng.random_range(0..3_000))
                };
                (exposure, stamp, exposure + 20_000 + held)
            })
            .collect()
    }

    #[test]
    fn capture_times_keep_the_streams_spacing_without_the_arrivals_jitter() {
        let mut clock = StreamClock::default();
        let (mut from_stamps, mut from_arrivals) = (Vec::new(), Vec::new());
        for (k, (exposure, stamp, arrival)) in stream(-77_000, 20e-6, 1).into_iter().enumerate() {
            let capture = clock.capture_us(stamp, arrival, 20_000);
            // after the first second the window has seen a frame through without delay
            if k >= 30 {
                from_stamps.push((capture - exposure).abs());
                from_arrivals.push((arrival - 20_000 - exposure).abs());
            }
        }
        let worst = |v: &[i64]| *v.iter().max().unwrap();
        // the least delay among 30 frames is under 3 ms; the drift adds 20 us a second
        assert!(worst(&from_stamps) < 3_500, "{}", worst(&from_stamps));
        assert!(worst(&from_arrivals) > 30_000, "{}", worst(&from_arrivals));
    }

    #[test]
    fn a_new_epoch_of_the_stamps_starts_the_map_again() {
        let mut clock = StreamClock::default();
        let frames = stream(0, 0.0, 2);
        for &(_, stamp, arrival) in &frames[..300] {
            clock.capture_us(stamp, arrival, 20_000);
        }
        // the stream reconnects: its stamps count from zero again
        let restart = frames[300].1;
        let mut errors = Vec::new();
        for &(exposure, stamp, arrival) in &frames[300..] {
            let capture = clock.capture_us(stamp - restart, arrival, 20_000);
            errors.push((capture - exposure).abs());
        }
        assert!(
            errors[60..].iter().all(|&e| e < 3_500),
            "{:?}",
            &errors[..80]
        );
    }
}
