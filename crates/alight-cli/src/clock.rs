//! The clocks the CLI reads (library code takes time in with its data).

use std::time::{SystemTime, UNIX_EPOCH};

/// Our monotonic clock, microseconds: CLOCK_MONOTONIC, the clock other processes on this
/// machine (pymavlink's `time.monotonic`) read too.
pub fn now_us() -> i64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec * 1_000_000 + t.tv_nsec / 1_000
}

/// The wall clock, milliseconds since the Unix epoch.
pub fn unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1e3)
}
