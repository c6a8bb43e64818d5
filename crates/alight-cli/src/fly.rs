//! `alight fly`: the runtime beside an autopilot. Frames come from a video source, the detector
//! runs on each, and the result goes to the autopilot over MAVLink; the autopilot's attitude,
//! position and clock come back. This module owns the threads, the clock and the files; the work
//! on a frame is `alight_link::frame_path`, with no I/O.
//!
//! Threads: one reads the video, one reads the link; the main loop takes frames as they come,
//! answers and sends TIMESYNC, sends the HEARTBEAT at 1 Hz, logs, and prints a status line.
//! Nothing is sent on stale data: a frame's message needs the autopilot's state at its capture
//! time (PX4), and a stalled video sends nothing.

use crate::target::{altitude_of, marker_of};
use alight_detect::target::{Expected, TargetParams};
use alight_link::dialect::MavMessage;
use alight_link::frame_path::VtolFramePath;
use alight_link::heartbeat::{header, heartbeat};
use alight_link::landing_target::Autopilot;
use alight_link::mavlink::{self, MavConnection, MavHeader};
use alight_link::timesync::ClockOffset;
use alight_link::vehicle::VehicleState;
use alight_link::video::VideoSource;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde_json::json;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

/// What the aircraft lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FlyMode {
    /// A VTOL over a landing marker: LANDING_TARGET for the autopilot's precision landing.
    Vtol,
    /// A fixed wing on a runway (not built yet: the runway estimator still lives in the
    /// simulator).
    FixedWing,
}

/// The autopilot on the other end of the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AutopilotArg {
    /// PX4: LANDING_TARGET in MAV_FRAME_LOCAL_NED.
    Px4,
    /// ArduPilot: LANDING_TARGET in MAV_FRAME_BODY_FRD.
    Ardupilot,
}

#[derive(Args, Debug)]
pub struct FlyArgs {
    /// What lands.
    #[arg(long, value_enum)]
    mode: FlyMode,
    /// Camera file (TOML, CONVENTIONS.md); its size must be the video's.
    #[arg(long)]
    camera: PathBuf,
    /// Video: `-` (Y4M on standard input), a file, `/dev/videoN` or a URL (through ffmpeg).
    #[arg(long)]
    video: String,
    /// MAVLink connection, as the mavlink crate and pymavlink spell it: `udpout:HOST:PORT`,
    /// `udpin:HOST:PORT`, `tcpout:HOST:PORT`, `tcpin:HOST:PORT`, `serial:PORT:BAUD`.
    #[arg(long, default_value = "udpout:127.0.0.1:14540")]
    mavlink: String,
    /// The autopilot's firmware: the frame and clock of LANDING_TARGET follow it.
    #[arg(long, value_enum)]
    autopilot: AutopilotArg,
    /// Fixed wing: send the autopilot's attitude and thrust commands (not built yet).
    #[arg(long)]
    control: bool,
    /// Write `frames.jsonl` (every frame's detection) and `mavlink.jsonl` (every message sent and
    /// received) here.
    #[arg(long)]
    log: Option<PathBuf>,
    /// The marker: `t`, `h` or a marker file.
    #[arg(long, default_value = "t")]
    marker: String,
    /// Likely camera heights above the marker, metres, MIN,MAX.
    #[arg(long, default_value = "2,5")]
    altitude_range_m: String,
    /// From exposure to a frame's arrival, milliseconds: the capture time is the arrival time
    /// minus this.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// No frame for this long, seconds: the video is stalled (nothing is sent until frames
    /// come again).
    #[arg(long, default_value_t = 1.0)]
    stall_s: f64,
    /// The vehicle's MAVLink system id, until its HEARTBEAT says.
    #[arg(long, default_value_t = 1)]
    system_id: u8,
}

/// Our monotonic clock, microseconds: CLOCK_MONOTONIC, the clock other processes on this
/// machine (pymavlink's `time.monotonic`) read too.
fn now_us() -> i64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec * 1_000_000 + t.tv_nsec / 1_000
}

enum LinkEvent {
    Message(MavHeader, Box<MavMessage>, i64),
    /// A frame that did not parse (garbage, a CRC error, an unknown message).
    Garbage(String),
    /// The transport failed.
    Lost(String),
}

enum VideoEvent {
    Frame(usize, i64, image::GrayImage),
    Failed(String),
}

/// JSON Lines files of a run; nothing when no `--log` was given.
struct Logs {
    frames: Option<BufWriter<File>>,
    mavlink: Option<BufWriter<File>>,
}

impl Logs {
    fn open(dir: &Option<PathBuf>) -> Result<Logs> {
        let Some(dir) = dir else {
            return Ok(Logs {
                frames: None,
                mavlink: None,
            });
        };
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        let open = |name: &str| -> Result<BufWriter<File>> {
            let p = dir.join(name);
            Ok(BufWriter::new(File::create(&p).with_context(|| {
                format!("{}: cannot create", p.display())
            })?))
        };
        Ok(Logs {
            frames: Some(open("frames.jsonl")?),
            mavlink: Some(open("mavlink.jsonl")?),
        })
    }

    fn message(&mut self, dir: &str, time_us: i64, h: &MavHeader, m: &MavMessage) -> Result<()> {
        if let Some(f) = self.mavlink.as_mut() {
            let v = json!({"dir": dir, "time_us": time_us, "system_id": h.system_id,
                "component_id": h.component_id, "message": m});
            writeln!(f, "{v}")?;
        }
        Ok(())
    }

    fn frame(&mut self, v: &serde_json::Value) -> Result<()> {
        if let Some(f) = self.frames.as_mut() {
            writeln!(f, "{v}")?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        for f in [self.frames.as_mut(), self.mavlink.as_mut()]
            .into_iter()
            .flatten()
        {
            f.flush()?;
        }
        Ok(())
    }
}

/// Counts for the status line and the closing summary.
#[derive(Default)]
struct Counts {
    frames: usize,
    found: usize,
    sent: usize,
    received: usize,
    garbage: usize,
}

struct Link {
    conn: Arc<dyn MavConnection<MavMessage> + Send + Sync>,
    system_id: u8,
    sequence: u8,
}

impl Link {
    fn send(&mut self, m: &MavMessage, logs: &mut Logs) -> Result<()> {
        let h = header(self.system_id as u32, self.sequence);
        self.sequence = self.sequence.wrapping_add(1);
        let t = now_us();
        if let Err(e) = self.conn.send(&h, m) {
            // the link may come back (a UDP peer not up yet, a cable); keep running, say so
            eprintln!("alight fly: send failed: {e}");
        }
        logs.message("tx", t, &h, m)
    }
}

pub fn run(a: &FlyArgs) -> Result<()> {
    if a.mode == FlyMode::FixedWing || a.control {
        bail!(
            "alight fly --mode fixed-wing and --control are not built yet: the runway estimator \
             still lives in the simulator (alight simulate)"
        );
    }
    if !(a.latency_ms.is_finite() && a.latency_ms >= 0.0) {
        bail!(
            "--latency-ms {}: expected a finite number >= 0",
            a.latency_ms
        );
    }
    if !(a.stall_s.is_finite() && a.stall_s > 0.0) {
        bail!("--stall-s {}: expected a finite number > 0", a.stall_s);
    }
    let camera = crate::camera_file::read(&a.camera)?;
    let marker = marker_of(&a.marker)?;
    let altitude_m = altitude_of(&a.altitude_range_m)?;
    let autopilot = match a.autopilot {
        AutopilotArg::Px4 => Autopilot::Px4,
        AutopilotArg::Ardupilot => Autopilot::Ardupilot,
    };
    let params = TargetParams {
        expected: Expected {
            marker,
            altitude_m,
            ..Expected::default()
        },
        ..TargetParams::default()
    };
    let mut path = VtolFramePath::new(&camera, params, autopilot)
        .with_context(|| format!("{}: the target detector", a.camera.display()))?;
    let video = VideoSource::open(&a.video)?;
    if video.size() != (camera.width, camera.height) {
        bail!(
            "{}: the camera is {}x{} but the video's frames ({}) are {}x{}",
            a.camera.display(),
            camera.width,
            camera.height,
            a.video,
            video.size().0,
            video.size().1
        );
    }
    let conn: Arc<dyn MavConnection<MavMessage> + Send + Sync> = Arc::new(
        alight_link::connection::open(&a.mavlink)
            .with_context(|| format!("--mavlink {}: cannot open", a.mavlink))?,
    );
    let mut logs = Logs::open(&a.log)?;

    let (link_tx, link_rx) = mpsc::channel::<LinkEvent>();
    {
        let conn = Arc::clone(&conn);
        std::thread::spawn(move || loop {
            let event = match conn.recv() {
                Ok((h, m)) => LinkEvent::Message(h, Box::new(m), now_us()),
                Err(mavlink::error::MessageReadError::Io(e)) => {
                    let lost = LinkEvent::Lost(e.to_string());
                    std::thread::sleep(Duration::from_millis(100));
                    lost
                }
                Err(e) => LinkEvent::Garbage(e.to_string()),
            };
            if link_tx.send(event).is_err() {
                return;
            }
        });
    }
    let (video_tx, video_rx) = mpsc::sync_channel::<VideoEvent>(2);
    let latency_us = (a.latency_ms * 1000.0).round() as i64;
    {
        let mut video = video;
        std::thread::spawn(move || {
            let (w, h) = video.size();
            let mut index = 0;
            loop {
                let mut img = image::GrayImage::new(w, h);
                let event = match video.next_frame(&mut img) {
                    Ok(true) => VideoEvent::Frame(index, now_us(), img),
                    Ok(false) => return,
                    Err(e) => VideoEvent::Failed(e.to_string()),
                };
                let failed = matches!(event, VideoEvent::Failed(_));
                if video_tx.send(event).is_err() || failed {
                    return;
                }
                index += 1;
            }
        });
    }

    let mut link = Link {
        conn,
        system_id: a.system_id,
        sequence: 0,
    };
    let mut vehicle = VehicleState::new();
    let mut clock = ClockOffset::new();
    let mut counts = Counts::default();
    let start_us = now_us();
    let (mut next_heartbeat, mut next_timesync, mut next_status) = (start_us, start_us, start_us);
    let mut timesyncs_sent = 0;
    let mut last_frame_us = start_us;
    let mut stalled = false;
    let mut lost_said = false;
    let stall_us = (a.stall_s * 1e6) as i64;
    let mut video_error = None;
    loop {
        let now = now_us();
        if now >= next_heartbeat {
            link.send(&heartbeat(), &mut logs)?;
            next_heartbeat += 1_000_000;
        }
        if now >= next_timesync {
            let req = MavMessage::TIMESYNC(ClockOffset::request(now * 1000));
            link.send(&req, &mut logs)?;
            timesyncs_sent += 1;
            // ten round trips in the first second for a quick offset, then one a second
            next_timesync = now
                + if timesyncs_sent < 10 {
                    100_000
                } else {
                    1_000_000
                };
        }
        while let Ok(event) = link_rx.try_recv() {
            match event {
                LinkEvent::Message(h, m, rx_us) => {
                    let m = *m;
                    counts.received += 1;
                    logs.message("rx", rx_us, &h, &m)?;
                    lost_said = false;
                    if let MavMessage::TIMESYNC(ts) = &m {
                        if let Some(mut answer) = ClockOffset::answer(ts, now_us() * 1000) {
                            // a TIMESYNC answer is addressed to the node that asked
                            answer.target_system = h.system_id.min(255) as u8;
                            answer.target_component = h.component_id;
                            link.send(&MavMessage::TIMESYNC(answer), &mut logs)?;
                        } else {
                            clock.take_answer(ts, rx_us * 1000);
                        }
                    }
                    if let MavMessage::HEARTBEAT(hb) = &m {
                        // the autopilot's own heartbeat names the system we belong to
                        let is_autopilot = !matches!(
                            hb.autopilot,
                            alight_link::dialect::MavAutopilot::MAV_AUTOPILOT_INVALID
                        );
                        if is_autopilot && h.system_id <= 255 {
                            link.system_id = h.system_id as u8;
                        }
                    }
                    vehicle.update(h.system_id, &m, rx_us);
                }
                LinkEvent::Garbage(e) => {
                    if counts.garbage == 0 {
                        eprintln!(
                            "alight fly: unreadable bytes on {} ({e}); skipped",
                            a.mavlink
                        );
                    }
                    counts.garbage += 1;
                }
                LinkEvent::Lost(e) => {
                    if !lost_said {
                        eprintln!("alight fly: link {}: {e}; still trying", a.mavlink);
                        lost_said = true;
                    }
                }
            }
        }
        match video_rx.recv_timeout(Duration::from_millis(10)) {
            Ok(VideoEvent::Frame(index, arrival_us, img)) => {
                last_frame_us = arrival_us;
                if stalled {
                    eprintln!("alight fly: video {}: frames again", a.video);
                    stalled = false;
                }
                let capture_us = arrival_us - latency_us;
                let t0 = now_us();
                let out = path
                    .process(&img, capture_us, &vehicle, &clock)
                    .with_context(|| format!("{}: frame {index}", a.video))?;
                let work_us = now_us() - t0;
                counts.frames += 1;
                if out.point_cam_m.is_some() {
                    counts.found += 1;
                }
                if let Some(m) = &out.message {
                    link.send(&MavMessage::LANDING_TARGET(m.clone()), &mut logs)?;
                    counts.sent += 1;
                }
                logs.frame(&json!({
                    "frame": index,
                    "found": out.point_cam_m.is_some(),
                    "capture_us": capture_us,
                    "arrival_us": arrival_us,
                    "work_ms": work_us as f64 / 1000.0,
                    "candidates": out.candidates,
                    "landing_point_cam_m": out.point_cam_m.map(|p| [p.x, p.y, p.z]),
                    "sent": out.message.is_some(),
                    "time_usec": out.message.as_ref().map(|m| m.time_usec),
                    "not_sent": out.not_sent.map(|e| e.to_string()),
                    "clock_offset_us": clock.offset_ns().map(|o| o as f64 / 1000.0),
                }))?;
            }
            Ok(VideoEvent::Failed(e)) => {
                video_error = Some(e);
                break;
            }
            Err(RecvTimeoutError::Timeout) => {
                if !stalled && now_us() - last_frame_us > stall_us {
                    eprintln!(
                        "alight fly: video {}: no frame for {:.1} s; nothing is sent until frames come",
                        a.video, a.stall_s
                    );
                    stalled = true;
                }
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
        let now = now_us();
        if now >= next_status {
            eprint!(
                "\ralight fly: {} frames, {} found, {} sent; link {} in, {} unreadable; clock {}   ",
                counts.frames,
                counts.found,
                counts.sent,
                counts.received,
                counts.garbage,
                clock
                    .offset_ns()
                    .map_or("not synced".to_string(), |o| format!("{:+.3} s", o as f64 * 1e-9))
            );
            next_status = now + 1_000_000;
        }
    }
    logs.flush()?;
    eprintln!(
        "\ralight fly: {} frames, {} with the marker, {} LANDING_TARGET sent; {} messages in, {} unreadable",
        counts.frames, counts.found, counts.sent, counts.received, counts.garbage
    );
    if let Some(e) = video_error {
        bail!("{e}");
    }
    Ok(())
}
