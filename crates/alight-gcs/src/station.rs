//! The station's state between the flight and the browsers: what the flight publishes (ticks of
//! telemetry, camera frames with their overlays, events), the last minute of ticks for a browser
//! that joins late, and the operator's controls on their way to the flight.
//!
//! Publishing never waits: each browser reads the messages through a bounded broadcast queue,
//! and one that falls behind skips the oldest (counted in [`StationStats::skipped`]); the
//! flight loses nothing and a browser that goes away costs nothing. Each browser is sent ticks
//! and frames at its own pace ([`pace`](crate::pace)).

use crate::overlay::Overlay;
use crate::pace::Stream;
use axum::extract::ws::{Message, Utf8Bytes};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::broadcast;

/// Seconds of ticks a browser that joins late is sent first (the page's plots span a minute).
pub const HISTORY_S: f64 = 60.0;

/// Messages queued for each browser before it starts to skip: a few seconds at 10 frames and
/// 25 ticks a second.
const QUEUE: usize = 256;

/// An operator's command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// Hand the approach to the vision autopilot.
    Engage,
    /// Abandon the approach and climb out.
    GoAround,
    /// Stop now: the simulation ends, a live run hands the aircraft back to its autopilot.
    Abort,
}

/// A control from a browser, as it reaches the flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControlRequest {
    /// What was asked.
    pub control: Control,
    /// The browser's number for it, echoed in the flight's event.
    pub id: u64,
}

/// One camera frame's header: what the page needs beside the JPEG.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameHeader {
    /// Frame number from the start, counting every frame published.
    pub seq: u64,
    /// Capture time, seconds of flight (simulated time in a simulation).
    pub time_s: f64,
    /// Capture time on the wall clock, milliseconds since the Unix epoch (the page's latency is
    /// measured from it).
    pub capture_unix_ms: f64,
    /// Frame size, pixels.
    pub width: u32,
    /// Frame size, pixels.
    pub height: u32,
    /// It was a runway frame (the others are horizon frames).
    pub runway_frame: bool,
    /// Wall time of its stages, milliseconds: `render` (a simulation's), `detect`, `encode`.
    pub stages_ms: serde_json::Map<String, serde_json::Value>,
    /// What the detectors found on it.
    pub overlay: Overlay,
}

/// A recorded flight to replay: its ticks, and its frames with their JPEGs.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// The ticks, one JSON object each (the fields of a live tick).
    pub ticks: Vec<serde_json::Value>,
    /// The frames: each header's JSON object and its JPEG.
    pub frames: Vec<(serde_json::Value, Vec<u8>)>,
}

/// What the station has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct StationStats {
    /// Browsers attached now.
    pub clients: usize,
    /// Messages published.
    pub published: u64,
    /// Messages browsers skipped because they fell behind.
    pub skipped: u64,
    /// Ticks and frames superseded by a newer one before a browser's pace let them through
    /// ([`pace`](crate::pace)).
    pub superseded: u64,
    /// Messages from browsers dropped (malformed, oversized, or a control not allowed).
    pub dropped: u64,
}

/// A message for the browsers and the stream it belongs to (which says whether a browser's
/// pace may supersede it).
#[derive(Clone, Debug)]
pub(crate) struct Outgoing {
    pub(crate) stream: Stream,
    pub(crate) message: Message,
}

pub(crate) struct Shared {
    pub(crate) hello: serde_json::Value,
    pub(crate) tx: broadcast::Sender<Outgoing>,
    recent: Mutex<VecDeque<(f64, String)>>,
    controls: Mutex<VecDeque<ControlRequest>>,
    control_queued: tokio::sync::Notify,
    pub(crate) accepts_controls: bool,
    pub(crate) token: Option<String>,
    pub(crate) recording: Option<Recording>,
    pub(crate) clients: AtomicUsize,
    published: AtomicU64,
    pub(crate) skipped: AtomicU64,
    pub(crate) superseded: AtomicU64,
    pub(crate) dropped: AtomicU64,
}

/// The station: a handle shared by the flight that publishes and the server that serves.
#[derive(Clone)]
pub struct Station {
    pub(crate) shared: Arc<Shared>,
}

impl Station {
    /// A live station (no `recording`) takes the operator's controls; a replay does not.
    fn new(
        hello: serde_json::Value,
        token: Option<String>,
        recording: Option<Recording>,
    ) -> Station {
        let accepts_controls = recording.is_none();
        let (tx, _) = broadcast::channel(QUEUE);
        Station {
            shared: Arc::new(Shared {
                hello,
                tx,
                recent: Mutex::new(VecDeque::new()),
                controls: Mutex::new(VecDeque::new()),
                control_queued: tokio::sync::Notify::new(),
                accepts_controls,
                token,
                recording,
                clients: AtomicUsize::new(0),
                published: AtomicU64::new(0),
                skipped: AtomicU64::new(0),
                superseded: AtomicU64::new(0),
                dropped: AtomicU64::new(0),
            }),
        }
    }

    /// A station for a flight in progress, described to each browser by `hello` (a JSON object:
    /// what flies, the camera's size), taking the operator's controls; with `token`, every
    /// request must carry it.
    pub fn live(hello: serde_json::Value, token: Option<String>) -> Self {
        Station::new(hello, token, None)
    }

    /// A station replaying `recording`, described by `hello`; no controls.
    pub fn replay(hello: serde_json::Value, recording: Recording, token: Option<String>) -> Self {
        Station::new(hello, token, Some(recording))
    }

    fn send(&self, stream: Stream, message: Message) {
        self.shared.published.fetch_add(1, Ordering::Relaxed);
        // no browser attached is not an error
        let _ = self.shared.tx.send(Outgoing { stream, message });
    }

    /// Tells every browser the station closes.
    pub(crate) fn close(&self) {
        let _ = self.shared.tx.send(Outgoing {
            stream: Stream::Event,
            message: Message::Close(None),
        });
    }

    /// Publishes one tick of telemetry at `time_s` (seconds of flight): `tick` is a JSON object,
    /// sent with `"kind": "tick"` added, and kept for [`HISTORY_S`] for browsers that join later.
    pub fn publish_tick(&self, time_s: f64, tick: &serde_json::Value) {
        let mut t = tick.clone();
        if let Some(o) = t.as_object_mut() {
            o.insert("kind".into(), "tick".into());
        }
        self.publish_tick_text(time_s, t.to_string());
    }

    /// Publishes a tick's message as another station sent it (`"kind": "tick"` in it), kept
    /// for [`HISTORY_S`] like [`publish_tick`](Self::publish_tick)'s.
    pub(crate) fn publish_tick_text(&self, time_s: f64, text: String) {
        if let Ok(mut recent) = self.shared.recent.lock() {
            recent.push_back((time_s, text.clone()));
            while recent
                .front()
                .is_some_and(|(t0, _)| *t0 < time_s - HISTORY_S)
            {
                recent.pop_front();
            }
        }
        self.send(Stream::Tick, Message::Text(Utf8Bytes::from(text)));
    }

    /// Publishes one camera frame: its header and its JPEG, sent as one binary message (the
    /// header's length as 4 bytes little-endian, the header's JSON, the JPEG).
    pub fn publish_frame(&self, header: &FrameHeader, jpeg: &[u8]) {
        self.send(
            Stream::Frame,
            Message::Binary(frame_message(header, jpeg).into()),
        );
    }

    /// Publishes an event (a JSON object: a phase change, a control taken, the flight's end),
    /// sent with `"kind": "event"` added.
    pub fn publish_event(&self, event: &serde_json::Value) {
        let mut e = event.clone();
        if let Some(o) = e.as_object_mut() {
            o.insert("kind".into(), "event".into());
        }
        self.send(Stream::Event, Message::Text(Utf8Bytes::from(e.to_string())));
    }

    /// The controls that came since the last call, oldest first.
    pub fn take_controls(&self) -> Vec<ControlRequest> {
        self.shared
            .controls
            .lock()
            .map(|mut q| q.drain(..).collect())
            .unwrap_or_default()
    }

    /// What the station has counted so far.
    pub fn stats(&self) -> StationStats {
        let s = &self.shared;
        StationStats {
            clients: s.clients.load(Ordering::Relaxed),
            published: s.published.load(Ordering::Relaxed),
            skipped: s.skipped.load(Ordering::Relaxed),
            superseded: s.superseded.load(Ordering::Relaxed),
            dropped: s.dropped.load(Ordering::Relaxed),
        }
    }

    /// The first message a browser gets: the station's [`hello`](Self::hello) and the ticks of
    /// the last [`HISTORY_S`] seconds, as one `"kind": "history"` message.
    pub(crate) fn history(&self) -> String {
        let recent = match self.shared.recent.lock() {
            Ok(r) => r
                .iter()
                .map(|(_, t)| t.as_str())
                .collect::<Vec<_>>()
                .join(","),
            Err(_) => String::new(),
        };
        let hello = self.hello();
        format!("{{\"kind\":\"history\",\"hello\":{hello},\"ticks\":[{recent}]}}")
    }

    pub(crate) fn queue_control(&self, r: ControlRequest) {
        if let Ok(mut q) = self.shared.controls.lock() {
            q.push_back(r);
        }
        self.shared.control_queued.notify_one();
    }

    /// Waits until a control is queued (at once when one came since the last wait): for a
    /// relay, which forwards controls as they come rather than at a control tick.
    pub(crate) async fn control_queued(&self) {
        self.shared.control_queued.notified().await;
    }

    /// Publishes a frame's binary message as another station sent it.
    pub(crate) fn publish_frame_message(&self, message: axum::body::Bytes) {
        self.send(Stream::Frame, Message::Binary(message));
    }

    /// Publishes an event's message as another station sent it (`"kind": "event"` in it).
    pub(crate) fn publish_event_text(&self, text: String) {
        self.send(Stream::Event, Message::Text(Utf8Bytes::from(text)));
    }

    /// What the page is told of this station (`/api/hello`): the flight's `hello` with the
    /// station's `mode` (`live` or `replay`) and whether it takes `controls`.
    pub(crate) fn hello(&self) -> serde_json::Value {
        let mut h = self.shared.hello.clone();
        if let Some(o) = h.as_object_mut() {
            let mode = if self.shared.recording.is_some() {
                "replay"
            } else {
                "live"
            };
            o.insert("mode".into(), mode.into());
            o.insert("controls".into(), self.shared.accepts_controls.into());
        }
        h
    }
}

/// The binary message of one frame: the header's length (4 bytes little-endian), its JSON, the
/// JPEG.
pub fn frame_message(header: &impl Serialize, jpeg: &[u8]) -> Vec<u8> {
    let head = serde_json::to_vec(header).unwrap_or_default();
    let mut m = Vec::with_capacity(4 + head.len() + jpeg.len());
    m.extend_from_slice(&(head.len() as u32).to_le_bytes());
    m.extend_from_slice(&head);
    m.extend_from_slice(jpeg);
    m
}
