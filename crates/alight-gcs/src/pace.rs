//! The pace of one browser's stream: ticks and frames at most [`TICK_GAP`] and [`FRAME_GAP`]
//! apart on the wall clock, the newest kept when they come faster (a flight run faster than real
//! time publishes hundreds a second, which no one can read and which would take the browser's
//! share of the flight's CPU), events never held back. A relay asks for every message
//! (`/ws?stream=all`) and paces its own browsers.

use tokio::time::{Duration, Instant};

/// Least wall time between two ticks sent to a browser: the page draws its instruments no
/// faster (a paced flight's tick rate, 25 a second).
pub const TICK_GAP: Duration = Duration::from_millis(40);

/// Least wall time between two camera frames sent to a browser: the page draws frames no faster.
pub const FRAME_GAP: Duration = Duration::from_millis(40);

/// What a socket is sent of the ticks and frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// A browser's pace: at most one tick a [`TICK_GAP`] and one frame a [`FRAME_GAP`].
    Browser,
    /// Every message as published (`/ws?stream=all`).
    Every,
}

/// Which stream of a live flight a message belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// Telemetry, superseded by the next tick.
    Tick,
    /// A camera frame, superseded by the next frame.
    Frame,
    /// An event, a reply or the station's Close: each one is sent, in order.
    Event,
}

/// What to do with a message offered to a [`Gate`].
#[derive(Debug, PartialEq, Eq)]
pub enum Offer<T> {
    /// Send it now.
    Send(T),
    /// It is held until the gate opens; `replaced` says whether it superseded one held before.
    Held {
        /// A held message was superseded (it is never sent).
        replaced: bool,
    },
}

/// One stream's gate: a message passes when `gap` has passed since the last one sent, else it
/// is held (the newest only) until then.
#[derive(Debug)]
pub struct Gate<T> {
    gap: Duration,
    open_at: Option<Instant>,
    held: Option<T>,
}

impl<T> Gate<T> {
    /// A gate letting a message through at most every `gap`.
    pub fn new(gap: Duration) -> Self {
        Gate {
            gap,
            open_at: None,
            held: None,
        }
    }

    /// `m` offered at `now`: sent at once when the gate is open and nothing is held, else held.
    pub fn offer(&mut self, now: Instant, m: T) -> Offer<T> {
        if self.held.is_none() && self.open_at.is_none_or(|t| now >= t) {
            self.open_at = Some(now + self.gap);
            return Offer::Send(m);
        }
        Offer::Held {
            replaced: self.held.replace(m).is_some(),
        }
    }

    /// When the held message is due, if one is held.
    pub fn due_at(&self) -> Option<Instant> {
        self.held.as_ref().and(self.open_at)
    }

    /// The held message when it is due at `now`.
    pub fn take_due(&mut self, now: Instant) -> Option<T> {
        if self.due_at().is_some_and(|t| now >= t) {
            self.open_at = Some(now + self.gap);
            return self.held.take();
        }
        None
    }

    /// The held message at once, whatever the time (before an event, so that the browser sees
    /// the messages in the order they were published).
    pub fn flush(&mut self, now: Instant) -> Option<T> {
        let m = self.held.take()?;
        self.open_at = Some(now + self.gap);
        Some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fast_stream_is_thinned_to_its_newest_message_a_gap() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        let mut g = Gate::new(Duration::from_millis(40));
        // an unpaced flight's ticks, 4 ms apart: one sent a gap, the newest, none twice
        let mut sent = Vec::new();
        let mut superseded = 0;
        for k in 0..100u64 {
            let now = ms(4 * k);
            if let Some(m) = g.take_due(now) {
                sent.push((now, m));
            }
            match g.offer(now, k) {
                Offer::Send(m) => sent.push((now, m)),
                Offer::Held { replaced } => superseded += usize::from(replaced),
            }
        }
        let last = g.flush(ms(400));
        assert_eq!(last, Some(99), "the newest is never lost");
        let values: Vec<u64> = sent.iter().map(|(_, m)| *m).collect();
        // at each gap's end the newest held so far goes (the one offered just before)
        assert_eq!(values, vec![0, 9, 19, 29, 39, 49, 59, 69, 79, 89]);
        for w in sent.windows(2) {
            assert!(w[1].0 - w[0].0 >= Duration::from_millis(40));
        }
        // each of the 100 is sent, superseded, or the last flushed
        assert_eq!(values.len() + superseded + 1, 100);
    }

    #[test]
    fn a_stream_slower_than_the_gap_passes_whole_and_at_once() {
        let t0 = Instant::now();
        let mut g = Gate::new(Duration::from_millis(40));
        for k in 0..10u64 {
            let now = t0 + Duration::from_millis(100 * k);
            assert_eq!(g.take_due(now), None);
            assert_eq!(g.offer(now, k), Offer::Send(k));
            assert_eq!(g.due_at(), None);
        }
    }

    #[test]
    fn a_held_message_is_due_when_the_gap_has_passed() {
        let t0 = Instant::now();
        let mut g = Gate::new(Duration::from_millis(40));
        assert_eq!(g.offer(t0, 1), Offer::Send(1));
        let t = t0 + Duration::from_millis(10);
        assert_eq!(g.offer(t, 2), Offer::Held { replaced: false });
        assert_eq!(g.due_at(), Some(t0 + Duration::from_millis(40)));
        assert_eq!(g.take_due(t0 + Duration::from_millis(39)), None);
        assert_eq!(g.take_due(t0 + Duration::from_millis(40)), Some(2));
        // the gap runs again from that send
        assert_eq!(
            g.offer(t0 + Duration::from_millis(60), 3),
            Offer::Held { replaced: false }
        );
        assert_eq!(g.due_at(), Some(t0 + Duration::from_millis(80)));
    }
}
