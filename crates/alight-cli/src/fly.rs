//! `alight fly`: the runtime beside an autopilot. Frames come from a video source, the detector
//! runs on each, and the result goes to the autopilot over MAVLink; the autopilot's attitude,
//! position and clock come back. This module owns the threads, the clock and the files; the work
//! on a frame is `alight_link::frame_path`, with no I/O.
//!
//! Threads: one reads the video, one reads the link; the main loop takes frames as they come,
//! answers and sends TIMESYNC, sends the HEARTBEAT at 1 Hz, logs, and prints a status line.
//! Nothing is sent on stale data: a frame's message needs the autopilot's state at its capture
//! time (PX4), and a stalled video sends nothing.

use crate::autopilot_arg::AutopilotArg;
use crate::clock::now_us;
use crate::marker_file::{altitude_of, marker_of};
use alight_control::cascade::{Autopilot as Cascade, Command, Gains, Guidance};
use alight_control::Controls;
use alight_detect::runway::RunwayParams;
use alight_detect::target::{Expected, TargetParams};
use alight_estimate::runway_nav::RunwayNavParams;
use alight_gcs::overlay::{Overlay, TargetOverlay};
use alight_gcs::Control;
use alight_link::dialect::MavMessage;
use alight_link::fixed_wing::{
    odometry, set_attitude_target, FixedWingPath, GeoPoint, RunwayThreshold,
};
use alight_link::frame_path::VtolFramePath;
use alight_link::heartbeat::{header, heartbeat};
use alight_link::landing_target::Autopilot;
use alight_link::mavlink::{self, MavConnection, MavHeader, Message as _};
use alight_link::stream_clock::StreamClock;
use alight_link::timesync::ClockOffset;
use alight_link::vehicle::VehicleState;
use alight_link::video::{SourceKind, VideoSource};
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
    /// A fixed wing on a runway: the runway-relative estimate, and with `--control` the attitude
    /// to fly (SET_ATTITUDE_TARGET), with `--runway-threshold` the position (ODOMETRY).
    FixedWing,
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
    /// Fixed wing: send the cascade's bank, pitch and throttle as SET_ATTITUDE_TARGET (ArduPlane
    /// in GUIDED, PX4 in OFFBOARD), at the autopilot's attitude rate up to 20 Hz.
    #[arg(long)]
    control: bool,
    /// Fixed wing: the runway's threshold centre and landing direction, LAT,LON,ALT_M,HEADING_DEG
    /// (degrees, metres above mean sea level, degrees true): the vision position is then sent as
    /// ODOMETRY in the autopilot's local frame (once it has said its GPS_GLOBAL_ORIGIN), and its
    /// local velocity is used.
    #[arg(long, value_parser = RunwayThreshold::parse)]
    runway_threshold: Option<RunwayThreshold>,
    /// Fixed wing: the runway's width, metres.
    #[arg(long, default_value_t = 30.0)]
    runway_width_m: f64,
    /// Fixed wing: runway detections a second (the other frames go to the horizon).
    #[arg(long, default_value_t = 2.0)]
    runway_hz: f64,
    /// Fixed wing, `--control`: the glide path, degrees.
    #[arg(long, default_value_t = 3.0)]
    glide_deg: f64,
    /// Fixed wing, `--control`: the approach airspeed, m/s.
    #[arg(long, default_value_t = 25.0)]
    airspeed_mps: f64,
    /// Fixed wing, `--control`: the glide path's aiming point past the threshold, metres.
    #[arg(long, default_value_t = 150.0)]
    aim_m: f64,
    /// Fixed wing, `--control`: the aircraft's pitch on the approach, degrees (the outer loops
    /// work about it).
    #[arg(long, default_value_t = 2.0)]
    trim_pitch_deg: f64,
    /// Fixed wing, `--control`: its throttle on the approach, 0-1.
    #[arg(long, default_value_t = 0.5)]
    trim_throttle: f64,
    /// Fixed wing: its angle of attack on the approach, degrees (its trim): between velocity
    /// readings the estimator's flight path is the pitch less it.
    #[arg(long, default_value_t = 0.0)]
    alpha_trim_deg: f64,
    /// Write `frames.jsonl` (every frame's detection) and `mavlink.jsonl` (every message sent and
    /// received) here.
    #[arg(long)]
    log: Option<PathBuf>,
    /// The marker: `t`, `h` or a marker file (`./t` for a file named like a built-in).
    #[arg(long, default_value = "t")]
    marker: String,
    /// Likely camera heights above the marker, metres, MIN,MAX (a range wider than a factor of
    /// three is covered by bands of detectors, chosen by the last sighting's height or the
    /// autopilot's downward DISTANCE_SENSOR).
    #[arg(long, default_value = "2,5")]
    altitude_range_m: String,
    /// Likely largest roll and pitch of the vehicle, degrees.
    #[arg(long, default_value_t = 10.0)]
    max_tilt_deg: f64,
    /// From exposure to a frame's arrival (the least-delayed frame's), milliseconds: a frame
    /// from ffmpeg is captured at its presentation time on our clock less this, one with no
    /// time at its arrival less this; a Y4M frame's `XCAPTURE_US` needs none.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// No frame for this long, seconds: the video is stalled (nothing is sent until frames
    /// come again).
    #[arg(long, default_value_t = 1.0)]
    stall_s: f64,
    /// The vehicle's MAVLink system id, until its HEARTBEAT says.
    #[arg(long, default_value_t = 1)]
    system_id: u8,
    #[command(flatten)]
    station: crate::station::StationArgs,
}

/// How long the runtime waits for a frame before it looks at the link again: a TIMESYNC
/// request waits at most this long for its answer while no frame is in work, and the
/// autopilot's estimate of our clock is off by half the wait of its best round trip.
const LINK_POLL: Duration = Duration::from_millis(1);

enum LinkEvent {
    Message(MavHeader, Box<MavMessage>, i64),
    /// A frame that did not parse (garbage, a CRC error, an unknown message).
    Garbage(String),
    /// The transport failed.
    Lost(String),
}

enum VideoEvent {
    /// Index, arrival time and capture time (our clock, microseconds), pixels.
    Frame(usize, i64, Capture, image::GrayImage),
    Failed(String),
}

/// A frame's capture time, our clock, microseconds, and where it came from.
#[derive(Clone, Copy)]
struct Capture {
    us: i64,
    from: CaptureFrom,
}

/// Where a frame's capture time came from, best first.
#[derive(Clone, Copy, serde::Serialize)]
#[serde(rename_all = "snake_case")]
enum CaptureFrom {
    /// The stream's own capture time on our clock (a Y4M frame's `XCAPTURE_US`).
    Stream,
    /// The stream's presentation times, put on our clock by [`StreamClock`], less
    /// `--latency-ms`.
    Timestamps,
    /// The frame's arrival less `--latency-ms`.
    Arrival,
}

/// The capture time of the frame `video` read last, which arrived at `arrival_us`.
fn capture_of(
    video: &mut VideoSource,
    clock: &mut StreamClock,
    arrival_us: i64,
    latency_us: i64,
) -> Capture {
    if let Some(us) = video.capture_us() {
        return Capture {
            us,
            from: CaptureFrom::Stream,
        };
    }
    match video.stamp_us() {
        Some(stamp) => Capture {
            us: clock.capture_us(stamp, arrival_us, latency_us),
            from: CaptureFrom::Timestamps,
        },
        None => Capture {
            us: arrival_us - latency_us,
            from: CaptureFrom::Arrival,
        },
    }
}

/// JSON Lines files of a run (nothing when no `--log` was given), and the messages sent and
/// received, counted by direction and name with the time of the last (for the ground station).
struct Logs {
    frames: Option<BufWriter<File>>,
    mavlink: Option<BufWriter<File>>,
    tally: std::collections::BTreeMap<String, (u64, i64)>,
}

impl Logs {
    fn open(dir: &Option<PathBuf>) -> Result<Logs> {
        let Some(dir) = dir else {
            return Ok(Logs {
                frames: None,
                mavlink: None,
                tally: Default::default(),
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
            tally: Default::default(),
        })
    }

    fn message(&mut self, dir: &str, time_us: i64, h: &MavHeader, m: &MavMessage) -> Result<()> {
        let n = self
            .tally
            .entry(format!("{dir} {}", m.message_name()))
            .or_insert((0, time_us));
        *n = (n.0 + 1, time_us);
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
    /// Sends failed since the last that went through.
    failing: usize,
}

impl Link {
    fn send(&mut self, m: &MavMessage, logs: &mut Logs) -> Result<()> {
        let h = header(self.system_id as u32, self.sequence);
        self.sequence = self.sequence.wrapping_add(1);
        let t = now_us();
        match self.conn.send(&h, m) {
            // the link may come back (a UDP peer not up yet, a cable): keep running, and say so
            // once, not at every message
            Err(e) => {
                if self.failing == 0 {
                    eprintln!("alight fly: send failed: {e}; still trying");
                }
                self.failing += 1;
            }
            Ok(_) => {
                if self.failing > 0 {
                    eprintln!("alight fly: sending again after {} failed", self.failing);
                }
                self.failing = 0;
            }
        }
        logs.message("tx", t, &h, m)
    }
}

/// The work on frames, by what lands.
enum Path {
    Vtol(Box<VtolFramePath>),
    FixedWing(Box<FixedWingPath>),
}

fn finite(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        bail!("{name} {v}: expected a number from {lo} to {hi}");
    }
    Ok(())
}

fn path_of(a: &FlyArgs, camera: &alight_geometry::Camera, fps: f64) -> Result<Path> {
    let autopilot = Autopilot::from(a.autopilot);
    if a.mode == FlyMode::Vtol {
        let params = TargetParams {
            expected: Expected {
                marker: marker_of(&a.marker)?,
                altitude_m: altitude_of(&a.altitude_range_m)?,
                max_tilt_deg: a.max_tilt_deg,
            },
            ..TargetParams::default()
        };
        let path = VtolFramePath::new(camera, params, autopilot)
            .with_context(|| format!("{}: the target detector", a.camera.display()))?;
        return Ok(Path::Vtol(Box::new(path)));
    }
    let mut runway = RunwayParams::default();
    runway.model.width_m = a.runway_width_m;
    let control = a.control.then(|| {
        let trim = Controls {
            elevator: 0.0,
            aileron: 0.0,
            rudder: 0.0,
            throttle: a.trim_throttle,
        };
        let cascade = Cascade::new(
            Guidance::Scheduled,
            Gains::default(),
            trim,
            a.trim_pitch_deg.to_radians(),
        );
        let command = Command {
            elevation: a.glide_deg.to_radians(),
            airspeed: a.airspeed_mps,
            aim_m: a.aim_m,
            touchdown_sink_mps: 0.15,
        };
        (cascade, command)
    });
    let every = (fps / a.runway_hz).round().max(1.0) as u64;
    Ok(Path::FixedWing(Box::new(FixedWingPath::new(
        *camera,
        runway,
        RunwayNavParams {
            alpha_trim: a.alpha_trim_deg.to_radians(),
            ..RunwayNavParams::default()
        },
        every,
        control,
        a.runway_threshold,
    ))))
}

/// The flags' values, before anything is opened.
fn check(a: &FlyArgs) -> Result<()> {
    if a.mode == FlyMode::Vtol && (a.control || a.runway_threshold.is_some()) {
        bail!("--control and --runway-threshold are for --mode fixed-wing");
    }
    finite("--runway-width-m", a.runway_width_m, 1.0, 200.0)?;
    finite("--runway-hz", a.runway_hz, 0.01, 100.0)?;
    finite("--glide-deg", a.glide_deg, 0.5, 15.0)?;
    finite("--airspeed-mps", a.airspeed_mps, 1.0, 200.0)?;
    finite("--aim-m", a.aim_m, -1000.0, 3000.0)?;
    finite("--trim-pitch-deg", a.trim_pitch_deg, -30.0, 30.0)?;
    finite("--trim-throttle", a.trim_throttle, 0.0, 1.0)?;
    finite("--alpha-trim-deg", a.alpha_trim_deg, -20.0, 20.0)?;
    finite("--latency-ms", a.latency_ms, 0.0, 10_000.0)?;
    finite("--stall-s", a.stall_s, 0.001, 3600.0)?;
    finite("--max-tilt-deg", a.max_tilt_deg, 0.0, 60.0)?;
    Ok(())
}

pub fn run(a: &FlyArgs) -> Result<()> {
    check(a)?;
    let camera = crate::camera_file::read(&a.camera)?;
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
    let path = path_of(a, &camera, video.fps())?;
    let conn: Arc<dyn MavConnection<MavMessage> + Send + Sync> = Arc::new(
        alight_link::connection::open(&a.mavlink)
            .with_context(|| format!("--mavlink {}: cannot open", a.mavlink))?,
    );
    let logs = Logs::open(&a.log)?;
    let live = a.station.start(hello_of(a, &camera))?;
    let watch = live.as_ref().map(|l| {
        let pace = crate::station::Pace {
            speed: 0.0,
            wait_engage: false,
        };
        crate::station::Watch::new(Some(&l.station), None, pace)
    });
    let link_rx = spawn_link_reader(Arc::clone(&conn));
    let drop_late = SourceKind::parse(&a.video) != SourceKind::Stdin;
    let latency_us = (a.latency_ms * 1000.0).round() as i64;
    let (video_rx, recycle, dropped) = spawn_video_reader(video, drop_late, latency_us);
    let link = Link {
        conn,
        system_id: a.system_id,
        sequence: 0,
        failing: 0,
    };
    let mut rt = Runtime::new(a, camera, link, logs, path, watch)?;
    let video_error = rt.serve(&link_rx, &video_rx, &recycle)?;
    rt.logs.flush()?;
    let c = &rt.counts;
    eprintln!(
        "\ralight fly: {} frames ({} dropped while the detector was busy), {} with the marker or runway, {} messages sent; {} messages in, {} unreadable",
        c.frames,
        dropped.load(std::sync::atomic::Ordering::Relaxed),
        c.found,
        c.sent,
        c.received,
        c.garbage
    );
    if let Some(e) = video_error {
        bail!("{e}");
    }
    Ok(())
}

impl<'a> Runtime<'a> {
    /// The runtime at its start, on `link` with `camera`'s frames.
    fn new(
        a: &'a FlyArgs,
        camera: alight_geometry::Camera,
        link: Link,
        logs: Logs,
        path: Path,
        watch: Option<crate::station::Watch<'a>>,
    ) -> Result<Self> {
        Ok(Runtime {
            a,
            autopilot: Autopilot::from(a.autopilot),
            link,
            logs,
            path,
            vehicle: VehicleState::new(),
            clock: ClockOffset::new(),
            counts: Counts::default(),
            timesyncs_sent: 0,
            last_frame_us: now_us(),
            stalled: false,
            lost_said: false,
            origin: None,
            last_target_us: i64::MIN / 2,
            watch,
            engaged: a.station.gcs.is_none() || a.station.engaged,
            camera,
            start_us: now_us(),
            axis_m: match a.mode {
                FlyMode::Vtol => 0.5 * marker_of(&a.marker)?.extent_m(),
                FlyMode::FixedWing => 0.0,
            },
            last_point_cam_m: None,
        })
    }

    /// Serves the link and the video until the video ends or the operator aborts: heartbeats
    /// at 1 Hz, TIMESYNC as due, every message in, every frame detected and sent, a status line
    /// a second. The video's error, when it failed.
    fn serve(
        &mut self,
        link_rx: &mpsc::Receiver<LinkEvent>,
        video_rx: &mpsc::Receiver<VideoEvent>,
        recycle: &mpsc::Sender<image::GrayImage>,
    ) -> Result<Option<String>> {
        let rt = self;
        let start_us = rt.start_us;
        let (mut next_heartbeat, mut next_timesync, mut next_status) =
            (start_us, start_us, start_us);
        let video_error = loop {
            let now = now_us();
            if rt.operator(now) {
                eprintln!("\ralight fly: aborted from the ground station: nothing more is sent");
                break None;
            }
            if now >= next_heartbeat {
                rt.link.send(&heartbeat(), &mut rt.logs)?;
                next_heartbeat += 1_000_000;
            }
            if now >= next_timesync {
                next_timesync = now + rt.send_timesync(now)?;
            }
            while let Ok(event) = link_rx.try_recv() {
                rt.on_link(event)?;
            }
            match video_rx.recv_timeout(LINK_POLL) {
                Ok(VideoEvent::Frame(index, arrival_us, capture, img)) => {
                    rt.on_frame(index, arrival_us, capture, &img)?;
                    // the reader may have ended; then the buffer is simply dropped
                    let _ = recycle.send(img);
                }
                Ok(VideoEvent::Failed(e)) => break Some(e),
                Err(RecvTimeoutError::Timeout) => rt.check_stall(),
                Err(RecvTimeoutError::Disconnected) => break None,
            }
            let now = now_us();
            if now >= next_status {
                rt.status();
                next_status = now + 1_000_000;
            }
        };
        Ok(video_error)
    }
}

/// Reads the link on a thread of its own: messages with their arrival times, unreadable bytes,
/// transport failures (retried every 100 ms).
fn spawn_link_reader(
    conn: Arc<dyn MavConnection<MavMessage> + Send + Sync>,
) -> mpsc::Receiver<LinkEvent> {
    let (tx, rx) = mpsc::channel::<LinkEvent>();
    std::thread::spawn(move || loop {
        let event = match conn.recv() {
            Ok((h, m)) => LinkEvent::Message(h, Box::new(m), now_us()),
            Err(mavlink::error::MessageReadError::Io(e)) => {
                std::thread::sleep(Duration::from_millis(100));
                LinkEvent::Lost(e.to_string())
            }
            Err(e) => LinkEvent::Garbage(e.to_string()),
        };
        if tx.send(event).is_err() {
            return;
        }
    });
    rx
}

/// Reads the video on a thread of its own, each frame with its arrival and capture times (every
/// frame read, dropped or not, keeps the stream's clock in step). With `drop_late`
/// (a camera, a stream or a file played at its rate) one frame waits at most, and a frame that
/// comes while one waits is dropped and counted, so that each arrival time is when the frame
/// came, not when the detector was free (a backlog would age every capture time); without it
/// (standard input) the video is read at the detector's pace and loses no frame.
fn spawn_video_reader(
    mut video: VideoSource,
    drop_late: bool,
    latency_us: i64,
) -> (
    mpsc::Receiver<VideoEvent>,
    mpsc::Sender<image::GrayImage>,
    Arc<std::sync::atomic::AtomicUsize>,
) {
    let (tx, rx) = mpsc::sync_channel::<VideoEvent>(1);
    // frames the main loop is done with come back to be read into again: no allocation a frame
    let (recycle_tx, recycle_rx) = mpsc::channel::<image::GrayImage>();
    let dropped = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counter = Arc::clone(&dropped);
    std::thread::spawn(move || {
        let (w, h) = video.size();
        let mut clock = StreamClock::default();
        let mut spare = None;
        for index in 0.. {
            let mut img = spare
                .take()
                .or_else(|| recycle_rx.try_recv().ok())
                .unwrap_or_else(|| image::GrayImage::new(w, h));
            match video.next_frame(&mut img) {
                Ok(true) => {
                    let arrival = now_us();
                    let capture = capture_of(&mut video, &mut clock, arrival, latency_us);
                    let frame = VideoEvent::Frame(index, arrival, capture, img);
                    let gone = if drop_late {
                        match tx.try_send(frame) {
                            Ok(()) => false,
                            Err(mpsc::TrySendError::Full(VideoEvent::Frame(_, _, _, img))) => {
                                counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                                spare = Some(img);
                                false
                            }
                            Err(mpsc::TrySendError::Full(_)) => false,
                            Err(mpsc::TrySendError::Disconnected(_)) => true,
                        }
                    } else {
                        tx.send(frame).is_err()
                    };
                    if gone {
                        return;
                    }
                }
                Ok(false) => return,
                Err(e) => {
                    let _ = tx.send(VideoEvent::Failed(e.to_string()));
                    return;
                }
            }
        }
    });
    (rx, recycle_tx, dropped)
}

/// The runtime's state between events: the link, the logs, the work on frames and what the
/// autopilot has said.
struct Runtime<'a> {
    a: &'a FlyArgs,
    autopilot: Autopilot,
    link: Link,
    logs: Logs,
    path: Path,
    vehicle: VehicleState,
    clock: ClockOffset,
    counts: Counts,
    timesyncs_sent: usize,
    last_frame_us: i64,
    stalled: bool,
    lost_said: bool,
    /// The autopilot's local origin (GPS_GLOBAL_ORIGIN), for ODOMETRY.
    origin: Option<GeoPoint>,
    /// When the last SET_ATTITUDE_TARGET went, microseconds.
    last_target_us: i64,
    /// The ground station, when served.
    watch: Option<crate::station::Watch<'a>>,
    /// Vision may steer: nothing is sent to the autopilot but HEARTBEAT and TIMESYNC before
    /// the operator's Engage (with `--gcs`).
    engaged: bool,
    camera: alight_geometry::Camera,
    /// When the runtime started, microseconds: the station's times count from it.
    start_us: i64,
    /// The marker's axes as the station draws them, metres.
    axis_m: f64,
    /// The landing point in the camera on the last VTOL frame, metres, when found.
    last_point_cam_m: Option<nalgebra::Vector3<f64>>,
}

/// What the ground station is told about a live run.
fn hello_of(a: &FlyArgs, camera: &alight_geometry::Camera) -> serde_json::Value {
    match a.mode {
        FlyMode::FixedWing => json!({
            "what": "alight fly: fixed wing (live)",
            "vehicle": "fixed_wing",
            "camera": [camera.width, camera.height],
            "glide_deg": a.glide_deg,
            "aim_m": a.aim_m,
        }),
        FlyMode::Vtol => json!({
            "what": "alight fly: VTOL (live)",
            "vehicle": "vtol",
            "camera": [camera.width, camera.height],
        }),
    }
}

impl Runtime<'_> {
    /// The operator's controls at `now` (microseconds): true when asked to abort.
    fn operator(&mut self, now: i64) -> bool {
        let t = (now - self.start_us) as f64 * 1e-6;
        let Some(asked) = self
            .watch
            .as_mut()
            .and_then(|w| w.start_tick(t, self.engaged))
        else {
            return false;
        };
        match asked {
            Control::Engage => self.engaged = true,
            Control::GoAround => {
                if let Path::FixedWing(p) = &mut self.path {
                    p.go_around();
                }
            }
            Control::Abort => return true,
        }
        false
    }

    /// A frame and what was found on it, and a tick, to the ground station.
    fn watched(
        &mut self,
        capture_us: i64,
        img: &image::GrayImage,
        seen: (Overlay, bool),
        work_s: f64,
    ) {
        let Some(w) = self.watch.as_mut() else {
            return;
        };
        let t = (capture_us - self.start_us) as f64 * 1e-6;
        let capture_unix_ms = crate::clock::unix_ms() - (now_us() - capture_us) as f64 * 1e-3;
        let (overlay, runway_frame) = seen;
        let found = overlay.runway.is_some() || overlay.target.is_some();
        let stages = crate::station::stages(&[("detect", work_s)]);
        w.frame(t, capture_unix_ms, img, runway_frame, stages, overlay);
        let (estimate, going_around) = match &self.path {
            Path::FixedWing(p) => (p.estimate().copied(), p.going_around()),
            Path::Vtol(_) => (None, false),
        };
        let phase = match (self.engaged, going_around, &self.path) {
            (false, _, _) => "standby",
            (_, true, _) => "go_around",
            (_, _, Path::FixedWing(_)) if estimate.is_some() => "track",
            (_, _, Path::Vtol(_)) if found => "track",
            _ => "search",
        };
        let max_age = alight_link::vehicle::MaxAge::default();
        let attitude = self.vehicle.attitude_at(capture_us, &self.clock, &max_age);
        let c = &self.counts;
        // by direction and name: how many, and how long since the last, seconds
        let messages: serde_json::Map<String, serde_json::Value> = self
            .logs
            .tally
            .iter()
            .map(|(k, (n, at))| (k.clone(), json!([n, (now_us() - at) as f64 * 1e-6])))
            .collect();
        let record = json!({
            "time_s": t,
            "phase": phase,
            "estimate": estimate.map(|e| crate::station::estimate_json(&e)),
            "autopilot": attitude.map(|e| json!({"roll_deg": e.roll.to_degrees(),
                "pitch_deg": e.pitch.to_degrees(), "yaw_deg": e.yaw.to_degrees()})),
            "link": {"sent": c.sent, "received": c.received, "unreadable": c.garbage,
                "messages": messages},
            "vision": {"frames": c.frames, "found": c.found},
            "landing_point_cam_m": self.last_point_cam_m.filter(|_| found).map(|p| [p.x, p.y, p.z]),
        });
        w.tick(t, phase, || record);
    }

    /// Sends a TIMESYNC request; returns the time to the next, microseconds (ten round trips in
    /// the first second for a quick offset, then one a second).
    fn send_timesync(&mut self, now: i64) -> Result<i64> {
        let req = MavMessage::TIMESYNC(ClockOffset::request(now * 1000));
        self.link.send(&req, &mut self.logs)?;
        self.timesyncs_sent += 1;
        Ok(if self.timesyncs_sent < 10 {
            100_000
        } else {
            1_000_000
        })
    }

    fn on_link(&mut self, event: LinkEvent) -> Result<()> {
        match event {
            LinkEvent::Message(h, m, rx_us) => self.on_message(&h, &m, rx_us)?,
            LinkEvent::Garbage(e) => {
                if self.counts.garbage == 0 {
                    eprintln!(
                        "alight fly: unreadable bytes on {} ({e}); skipped",
                        self.a.mavlink
                    );
                }
                self.counts.garbage += 1;
            }
            LinkEvent::Lost(e) => {
                if !self.lost_said {
                    eprintln!("alight fly: link {}: {e}; still trying", self.a.mavlink);
                    self.lost_said = true;
                }
            }
        }
        Ok(())
    }

    fn on_message(&mut self, h: &MavHeader, m: &MavMessage, rx_us: i64) -> Result<()> {
        self.counts.received += 1;
        self.logs.message("rx", rx_us, h, m)?;
        self.lost_said = false;
        match m {
            MavMessage::TIMESYNC(ts) => match ClockOffset::answer(ts, now_us() * 1000) {
                Some(mut answer) => {
                    // a TIMESYNC answer is addressed to the node that asked
                    answer.target_system = h.system_id.min(255) as u8;
                    answer.target_component = h.component_id;
                    self.link
                        .send(&MavMessage::TIMESYNC(answer), &mut self.logs)?;
                }
                None => {
                    self.clock.take_answer(ts, rx_us * 1000);
                }
            },
            // the autopilot's own heartbeat names the system we belong to
            MavMessage::HEARTBEAT(hb)
                if hb.autopilot != alight_link::dialect::MavAutopilot::MAV_AUTOPILOT_INVALID
                    && h.system_id <= 255 =>
            {
                self.link.system_id = h.system_id as u8;
            }
            _ => {}
        }
        self.vehicle.update(h.system_id, m, rx_us);
        if matches!(self.path, Path::FixedWing(_)) {
            self.on_fixed_wing_message(m, rx_us)?;
        }
        Ok(())
    }

    /// What the fixed wing's estimator and cascade take from the autopilot.
    fn on_fixed_wing_message(&mut self, m: &MavMessage, rx_us: i64) -> Result<()> {
        let Path::FixedWing(path) = &mut self.path else {
            return Ok(());
        };
        match m {
            MavMessage::ATTITUDE(att) => {
                let rates = nalgebra::Vector3::new(
                    att.rollspeed as f64,
                    att.pitchspeed as f64,
                    att.yawspeed as f64,
                );
                if rates.iter().all(|r| r.is_finite()) {
                    path.on_rates(&rates, rx_us);
                }
                // the attitude to fly, up to 20 Hz, only on live data: frames coming and the
                // autopilot's attitude just in
                let since = rx_us - self.last_target_us;
                if self.a.control && self.engaged && since >= 50_000 && !self.stalled {
                    if let Some(t) = path.control((since as f64 * 1e-6).min(0.5)) {
                        let target = set_attitude_target(
                            &t,
                            att.yaw as f64,
                            att.time_boot_ms,
                            self.link.system_id,
                            1,
                        );
                        self.link
                            .send(&MavMessage::SET_ATTITUDE_TARGET(target), &mut self.logs)?;
                        self.counts.sent += 1;
                        self.last_target_us = rx_us;
                    }
                }
            }
            MavMessage::VFR_HUD(hud) => path.on_airspeed(hud.airspeed as f64),
            MavMessage::LOCAL_POSITION_NED(p) => path.on_velocity_ned(&nalgebra::Vector3::new(
                p.vx as f64,
                p.vy as f64,
                p.vz as f64,
            )),
            MavMessage::GPS_GLOBAL_ORIGIN(g) => {
                self.origin = Some(GeoPoint {
                    lat_deg: g.latitude as f64 * 1e-7,
                    lon_deg: g.longitude as f64 * 1e-7,
                    alt_m: g.altitude as f64 * 1e-3,
                });
            }
            _ => {}
        }
        Ok(())
    }

    /// A frame that arrived at `arrival_us` and was captured at `capture` (see
    /// [`CaptureFrom`]).
    fn on_frame(
        &mut self,
        index: usize,
        arrival_us: i64,
        capture: Capture,
        img: &image::GrayImage,
    ) -> Result<()> {
        self.last_frame_us = arrival_us;
        if self.stalled {
            eprintln!("alight fly: video {}: frames again", self.a.video);
            self.stalled = false;
        }
        let capture_us = capture.us;
        let t0 = now_us();
        self.counts.frames += 1;
        let (mut record, seen) = match &mut self.path {
            Path::Vtol(_) => self.vtol_frame(index, capture_us, img)?,
            Path::FixedWing(_) => self.fixed_wing_frame(capture_us, img)?,
        };
        let work_s = (now_us() - t0) as f64 * 1e-6;
        self.watched(capture_us, img, seen, work_s);
        record["frame"] = json!(index);
        record["capture_us"] = json!(capture_us);
        record["arrival_us"] = json!(arrival_us);
        record["capture_from"] = json!(capture.from);
        record["work_ms"] = json!(work_s * 1e3);
        record["clock_offset_us"] = json!(self.clock.offset_ns().map(|o| o as f64 / 1000.0));
        self.logs.frame(&record)
    }

    /// A VTOL frame: its log record and what the station draws.
    fn vtol_frame(
        &mut self,
        index: usize,
        capture_us: i64,
        img: &image::GrayImage,
    ) -> Result<(serde_json::Value, (Overlay, bool))> {
        let Path::Vtol(path) = &mut self.path else {
            bail!("a VTOL frame on a fixed wing's path");
        };
        let out = path
            .process(img, capture_us, &self.vehicle, &self.clock)
            .with_context(|| format!("{}: frame {index}", self.a.video))?;
        if out.point_cam_m.is_some() {
            self.counts.found += 1;
        }
        self.last_point_cam_m = out.point_cam_m;
        let sent = out.message.as_ref().filter(|_| self.engaged);
        if let Some(m) = sent {
            self.link
                .send(&MavMessage::LANDING_TARGET(m.clone()), &mut self.logs)?;
            self.counts.sent += 1;
        }
        let mut overlay = Overlay::new(img.width(), img.height(), None, None);
        if self.watch.is_some() {
            let axis_m = self.axis_m;
            overlay.target = out
                .target
                .as_ref()
                .map(|t| TargetOverlay::new(&self.camera, t, axis_m));
        }
        let record = json!({
            "candidates": out.candidates,
            "found": out.point_cam_m.is_some(),
            "landing_point_cam_m": out.point_cam_m.map(|p| [p.x, p.y, p.z]),
            "sent": sent.is_some(),
            "time_usec": sent.map(|m| m.time_usec),
            "not_sent": match (&out.not_sent, &out.message) {
                (Some(e), _) => Some(e.to_string()),
                (None, Some(_)) if !self.engaged => Some("not engaged".to_string()),
                _ => None,
            },
        });
        Ok((record, (overlay, false)))
    }

    /// A fixed wing's frame: its log record and what the station draws.
    fn fixed_wing_frame(
        &mut self,
        capture_us: i64,
        img: &image::GrayImage,
    ) -> Result<(serde_json::Value, (Overlay, bool))> {
        let Path::FixedWing(path) = &mut self.path else {
            bail!("a fixed wing's frame on a VTOL's path");
        };
        let out = path.on_frame(img, capture_us);
        if out.runway.is_some() {
            self.counts.found += 1;
        }
        let stamp = self.autopilot.stamp(capture_us, &self.clock);
        let state = path.state();
        let odo = match (self.a.runway_threshold, self.origin, state, stamp) {
            (Some(th), Some(o), Some(st), Some(t)) if self.engaged => {
                Some(odometry(&st, &th, &o, t.max(0) as u64))
            }
            _ => None,
        };
        let overlay = match self.watch.is_some() {
            true => {
                let (horizon, runway) = path.seen();
                Overlay::new(img.width(), img.height(), horizon, runway)
            }
            false => Overlay::default(),
        };
        let e = path.estimate().copied();
        if let Some(m) = &odo {
            self.link
                .send(&MavMessage::ODOMETRY(m.clone()), &mut self.logs)?;
            self.counts.sent += 1;
        }
        let xyz = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
        let record = json!({
            "found": out.runway.is_some(),
            "runway_position_m": out.runway.map(|f| xyz(&f.position_m)),
            "horizon_roll_deg": out.horizon.map(|f| f.roll.to_degrees()),
            "horizon_pitch_deg": out.horizon.map(|f| f.pitch.to_degrees()),
            "horizon_refused": out.horizon_refused,
            "distance_m": e.map(|e| e.distance_m),
            "lateral_m": e.map(|e| e.lateral_m),
            "height_m": e.map(|e| e.height_m),
            "heading_deg": e.map(|e| e.heading.to_degrees()),
            "position_m": state.map(|s| xyz(&s.position_m)),
            "sent": odo.is_some(),
            "time_usec": odo.as_ref().map(|m| m.time_usec),
        });
        Ok((record, (overlay, out.runway_frame)))
    }

    /// No frame just now: a video silent for `--stall-s` is said once, and nothing is sent on
    /// its last frame's data until frames come again.
    fn check_stall(&mut self) {
        if !self.stalled && now_us() - self.last_frame_us > (self.a.stall_s * 1e6) as i64 {
            eprintln!(
                "alight fly: video {}: no frame for {:.1} s; nothing is sent until frames come",
                self.a.video, self.a.stall_s
            );
            self.stalled = true;
        }
    }

    fn status(&self) {
        let c = &self.counts;
        eprint!(
            "\ralight fly: {} frames, {} found, {} sent; link {} in, {} unreadable; clock {}   ",
            c.frames,
            c.found,
            c.sent,
            c.received,
            c.garbage,
            self.clock
                .offset_ns()
                .map_or("not synced".to_string(), |o| format!(
                    "{:+.3} s",
                    o as f64 * 1e-9
                ))
        );
    }
}
