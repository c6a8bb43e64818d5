//! The ground station beside a run: `alight simulate --gcs ADDR` and `alight fly --gcs ADDR`
//! serve the flight they are flying
//! ([`Watched`]: the simulation paced on the wall clock, its ticks and frames published, the
//! operator's controls taken at the next control tick). A flight's ticks are its `log.jsonl`
//! records; its frames are recorded under `camera/` for the replay.

use crate::clock::unix_ms;
use alight_control::cascade::Estimate;
use alight_gcs::overlay::Overlay;
use alight_gcs::{Control, FrameHeader, Recording, Server, Station};
use alight_sim::landing::{phase_of, Approach, Cascade, ControlTick, Pilot, PilotResult, Tick};
use alight_sim::vision_nav::{VisionNav, VisionStats};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::json;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The station's address when none is given.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8080";

/// Where the ground station is served.
#[derive(Args, Debug, Clone)]
pub struct StationArgs {
    /// Serve the ground station on this address (vision steers nothing until the operator's
    /// Engage, unless `--engaged`).
    #[arg(long, value_name = "ADDR:PORT")]
    pub gcs: Option<SocketAddr>,
    /// A token every request to the station must carry; needed for an address other than loopback.
    #[arg(long, requires = "gcs")]
    pub token: Option<String>,
    /// With `--gcs`: engaged from the start, without waiting for the operator.
    #[arg(long, requires = "gcs")]
    pub engaged: bool,
}

impl StationArgs {
    /// The station started, when asked for, described by `hello`.
    pub fn start(&self, hello: serde_json::Value) -> Result<Option<Live>> {
        self.gcs
            .map(|addr| Live::start(addr, self.token.clone(), hello))
            .transpose()
    }
}

/// The station's options on a simulated flight.
#[derive(Args, Debug, Clone)]
pub struct LiveArgs {
    #[command(flatten)]
    pub station: StationArgs,
    /// With `--gcs`: simulated seconds per wall second (0: as fast as the machine can).
    #[arg(long, requires = "gcs", default_value_t = 1.0)]
    pub speed: f64,
    /// Record every camera frame and its detections under `camera/` (always with `--gcs`; one
    /// flight records every fifth without it, for its report and its replay).
    #[arg(long)]
    pub record_camera: bool,
}

/// Frames a flight records when nobody watches it live: one in this many (the fixed wing's
/// runway frames, every half second at 10 frames a second).
pub const RECORD_EVERY: usize = 5;

impl LiveArgs {
    /// One frame in this many is shown and recorded.
    pub fn every(&self) -> usize {
        if self.station.gcs.is_some() || self.record_camera {
            1
        } else {
            RECORD_EVERY
        }
    }

    /// The pace of a flight with `station` started or not: at `--speed` and waiting for
    /// Engage (unless `--engaged`) when watched, as fast as it goes when not.
    pub fn pace(&self, station: Option<&Live>) -> Pace {
        Pace {
            speed: if station.is_some() { self.speed } else { 0.0 },
            wait_engage: station.is_some() && !self.station.engaged,
        }
    }
}

/// A started station: the handle the flight publishes to, and its server.
pub struct Live {
    /// What the flight publishes to.
    pub station: Station,
    /// Serves until dropped.
    _server: Server,
}

impl Live {
    /// Serves a station described by `hello` on `addr`, printing where.
    pub fn start(
        addr: SocketAddr,
        token: Option<String>,
        hello: serde_json::Value,
    ) -> Result<Live> {
        if let Some(t) = &token {
            alight_gcs::check_token(t)?;
        }
        let url = url(addr, &token);
        let station = Station::live(hello, token);
        let server = Server::start(station.clone(), addr)?;
        eprintln!(
            "alight: ground station at {}",
            url.replace(&addr.to_string(), &server.addr().to_string())
        );
        Ok(Live {
            station,
            _server: server,
        })
    }
}

/// The station's address as a link, with its token.
pub fn url(addr: SocketAddr, token: &Option<String>) -> String {
    match token {
        Some(t) => format!("http://{addr}/?token={t}"),
        None => format!("http://{addr}/"),
    }
}

/// What the page is told about a fixed-wing flight: its camera and glide path.
pub fn hello_fixed_wing(width: u32, height: u32, ap: &Approach) -> serde_json::Value {
    json!({
        "what": "fixed-wing approach (simulation)",
        "camera": [width, height],
        "glide_deg": ap.glide.to_degrees(),
        "aim_m": ap.aim_m,
        "control_hz": ap.control_hz,
    })
}

/// One tick as the log records it and the station sends it: the truth (a simulation's), the
/// estimate with its sigmas, the command (radians, throttle 0-1) and the phase.
pub fn tick_json(k: &Tick) -> serde_json::Value {
    let (r, p, y) = k.state.attitude.euler_angles();
    let pos = k.state.position;
    let v_ned = k.state.attitude * k.state.velocity;
    json!({
        "time_s": k.time_s,
        "phase": k.phase,
        "truth": {
            "position_m": [pos.x, pos.y, pos.z],
            "distance_m": -pos.x, "lateral_m": pos.y, "height_m": -pos.z, "sink_mps": v_ned.z,
            "roll_deg": r.to_degrees(), "pitch_deg": p.to_degrees(), "yaw_deg": y.to_degrees(),
            "airspeed_mps": k.airspeed_mps,
        },
        "estimate": k.estimate.map(|e| estimate_json(&e)),
        "command": k.command,
    })
}

/// An estimate as a tick records it (angles in degrees, sigmas in metres).
pub fn estimate_json(e: &Estimate) -> serde_json::Value {
    json!({
        "distance_m": e.distance_m, "lateral_m": e.lateral_m, "height_m": e.height_m,
        "roll_deg": e.bank.to_degrees(), "pitch_deg": e.pitch.to_degrees(),
        "heading_deg": e.heading.to_degrees(), "airspeed_mps": e.airspeed,
        "climb_mps": e.climb_mps, "fix_age_s": finite(e.fix_age_s), "sigma_m": e.sigma_m,
    })
}

/// `None` (JSON null) for a number that is not finite: JSON has no infinity.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The camera log of a flight: `camera/NNNNNN.jpg` and one header a line in
/// `camera/frames.jsonl`, written as the frames come.
pub struct CameraLog {
    dir: PathBuf,
    index: std::io::BufWriter<std::fs::File>,
}

impl CameraLog {
    /// Creates `out/camera/`.
    pub fn create(out: &Path) -> Result<CameraLog> {
        let dir = out.join("camera");
        std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
        let path = dir.join("frames.jsonl");
        let f = std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?;
        Ok(CameraLog {
            dir,
            index: std::io::BufWriter::new(f),
        })
    }

    fn write(&mut self, h: &FrameHeader, jpeg: &[u8]) -> Result<()> {
        let name = format!("{:06}.jpg", h.seq);
        let path = self.dir.join(&name);
        std::fs::write(&path, jpeg).with_context(|| format!("{}", path.display()))?;
        let mut rec = serde_json::to_value(h)?;
        rec["file"] = json!(name);
        writeln!(self.index, "{rec}")?;
        self.index.flush()?;
        Ok(())
    }
}

/// How a watched flight starts and is paced.
#[derive(Clone, Copy, Debug)]
pub struct Pace {
    /// Simulated seconds per wall second; 0 for as fast as it goes.
    pub speed: f64,
    /// Wait for the operator's Engage before the first tick.
    pub wait_engage: bool,
}

/// Seconds between ticks sent to the station.
const TICK_PERIOD_S: f64 = 0.04;

/// A flight watched: paced on the wall clock, its ticks (every [`TICK_PERIOD_S`]), phases and
/// frames published to the station and its frames recorded, the operator's controls taken.
pub struct Watch<'a> {
    station: Option<&'a Station>,
    camera: Option<CameraLog>,
    pace: Pace,
    started: Option<Instant>,
    next_tick_s: f64,
    seq: u64,
    last_phase: Option<serde_json::Value>,
    /// The first error writing the camera log (the flight goes on; it is reported at the end).
    pub camera_error: Option<anyhow::Error>,
}

impl<'a> Watch<'a> {
    /// A flight watched through `station` and recorded to `camera`.
    pub fn new(station: Option<&'a Station>, camera: Option<CameraLog>, pace: Pace) -> Self {
        Watch {
            station,
            camera,
            pace,
            started: None,
            next_tick_s: 0.0,
            seq: 0,
            last_phase: None,
            camera_error: None,
        }
    }

    /// Waits for Engage when the pace says so, showing `start` meanwhile; false when the
    /// operator aborted instead.
    pub fn wait_engage(&mut self, start: &serde_json::Value) -> bool {
        let Some(station) = self.station.filter(|_| self.pace.wait_engage) else {
            return true;
        };
        station.publish_event(&json!({"time_s": 0.0, "text": "waiting for Engage"}));
        eprintln!("alight: waiting for Engage on the ground station");
        loop {
            for r in station.take_controls() {
                match r.control {
                    Control::Engage => {
                        self.taken(0.0, r.control, r.id, "engaged: the landing begins");
                        return true;
                    }
                    Control::Abort => {
                        self.taken(0.0, r.control, r.id, "aborted before the landing");
                        return false;
                    }
                    Control::GoAround => {
                        self.taken(
                            0.0,
                            r.control,
                            r.id,
                            "not engaged: nothing to go around from",
                        );
                    }
                }
            }
            // sent again for browsers that join while it waits
            station.publish_tick(0.0, start);
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn taken(&self, t: f64, c: Control, id: u64, text: &str) {
        if let Some(s) = self.station {
            s.publish_event(&json!({"time_s": t, "control": c, "id": id, "text": text}));
        }
    }

    /// At the start of the control tick at `t` (seconds): waits until it is due on the wall
    /// clock, then takes the operator's controls, each answered with an event; what was asked,
    /// if anything (an abort before a go-around before an engage, which counts only when not
    /// `engaged`).
    pub fn start_tick(&mut self, t: f64, engaged: bool) -> Option<Control> {
        if self.pace.speed > 0.0 {
            let started = *self.started.get_or_insert_with(Instant::now);
            let due = started + Duration::from_secs_f64(t / self.pace.speed);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        let station = self.station?;
        let mut asked = None;
        for r in station.take_controls() {
            let text = match r.control {
                Control::GoAround => "go-around commanded by the operator",
                Control::Abort => "aborted by the operator",
                Control::Engage if engaged => "already engaged",
                Control::Engage => "engaged by the operator",
            };
            self.taken(t, r.control, r.id, text);
            let rank = |c: Option<Control>| match c {
                Some(Control::Abort) => 3,
                Some(Control::GoAround) => 2,
                Some(Control::Engage) if !engaged => 1,
                _ => 0,
            };
            if rank(Some(r.control)) > rank(asked) {
                asked = Some(r.control);
            }
        }
        asked
    }

    /// A tick at `time_s` in `phase` (a phase change is an event); `record` makes its JSON
    /// when one is due.
    pub fn tick(
        &mut self,
        time_s: f64,
        phase: impl serde::Serialize,
        record: impl FnOnce() -> serde_json::Value,
    ) {
        let Some(s) = self.station else {
            return;
        };
        let phase = serde_json::to_value(phase).unwrap_or_default();
        if self.last_phase.as_ref() != Some(&phase) {
            let text = format!("phase: {}", phase.as_str().unwrap_or(""));
            s.publish_event(&json!({"time_s": time_s, "phase": phase, "text": text}));
            self.last_phase = Some(phase);
        }
        if time_s + 1e-9 >= self.next_tick_s {
            self.next_tick_s = time_s + TICK_PERIOD_S;
            s.publish_tick(time_s, &record());
        }
    }

    /// A camera frame captured at `time_s` (and `capture_unix_ms` on the wall clock), with what
    /// was found on it and its stages' times (ms): published and recorded.
    pub fn frame(
        &mut self,
        time_s: f64,
        capture_unix_ms: f64,
        frame: &alight_image::GrayImage,
        runway_frame: bool,
        mut stages_ms: serde_json::Map<String, serde_json::Value>,
        overlay: Overlay,
    ) {
        let clock = Instant::now();
        let jpeg = match alight_gcs::frame::jpeg(frame) {
            Ok(j) => j,
            Err(e) => {
                self.camera_error.get_or_insert(e.into());
                return;
            }
        };
        stages_ms.insert("encode".into(), json!(clock.elapsed().as_secs_f64() * 1e3));
        let (width, height) = frame.dimensions();
        let header = FrameHeader {
            seq: self.seq,
            time_s,
            capture_unix_ms,
            width,
            height,
            runway_frame,
            stages_ms,
            overlay,
        };
        self.seq += 1;
        if let Some(s) = self.station {
            s.publish_frame(&header, &jpeg);
        }
        if let Some(c) = &mut self.camera {
            if let Err(e) = c.write(&header, &jpeg) {
                self.camera_error.get_or_insert(e);
                self.camera = None;
            }
        }
    }

    /// Tells the station how the flight ended, and says on standard error if the camera log
    /// stopped.
    pub fn finish(&mut self, outcome: alight_sim::landing::Outcome, time_s: f64, out: &Path) {
        if let Some(s) = self.station {
            let o = serde_json::to_value(outcome).unwrap_or_default();
            let text = format!("flight over: {}", o.as_str().unwrap_or(""));
            s.publish_event(&json!({"time_s": time_s, "outcome": o, "text": text}));
        }
        if let Some(e) = self.camera_error.take() {
            eprintln!("alight: {}: the camera log stopped: {e:#}", out.display());
        }
    }
}

/// Stage times in seconds as the frame header's milliseconds.
pub fn stages(pairs: &[(&str, f64)]) -> serde_json::Map<String, serde_json::Value> {
    pairs
        .iter()
        .map(|(k, s)| (k.to_string(), json!(s * 1e3)))
        .collect()
}

/// The fixed wing's cascade on vision, watched.
pub struct Watched<'a> {
    /// The pilot.
    pub cascade: Cascade<VisionNav>,
    /// The watch.
    pub watch: Watch<'a>,
    stopped: bool,
}

impl<'a> Watched<'a> {
    /// `cascade` watched by `watch`, which is shown every `every`-th frame (1: all).
    pub fn new(mut cascade: Cascade<VisionNav>, watch: Watch<'a>, every: usize) -> Self {
        cascade.estimator.keep_looks(every);
        Watched {
            cascade,
            watch,
            stopped: false,
        }
    }

    /// What vision did.
    pub fn stats(&self) -> &VisionStats {
        &self.cascade.estimator.stats
    }

    /// Waits for Engage (or Abort) when the pace says so, showing the `start` tick.
    pub fn wait_engage(&mut self, start: &Tick) {
        self.stopped = !self.watch.wait_engage(&tick_json(start));
    }
}

impl Pilot for Watched<'_> {
    fn control(&mut self, tick: &ControlTick) -> PilotResult {
        let ControlTick { t, state, va, .. } = *tick;
        match self.watch.start_tick(t, true) {
            Some(Control::GoAround) => self.cascade.go_around(),
            Some(Control::Abort) => self.stopped = true,
            _ => {}
        }
        let capture_unix_ms = unix_ms();
        let (cmd, est) = self.cascade.control(tick)?;
        let k = Tick {
            time_s: t,
            state: *state,
            airspeed_mps: va,
            estimate: est,
            command: cmd,
            phase: phase_of(&self.cascade, &est),
        };
        let st = *self.stats();
        self.watch.tick(t, k.phase, || {
            let mut rec = tick_json(&k);
            rec["vision"] = json!({"frames": st.frames, "runway_fixes": st.runway_fixes,
                "horizon_fixes": st.horizon_fixes});
            rec
        });
        if let Some(look) = self.cascade.estimator.take_look() {
            let (w, h) = look.frame.dimensions();
            let overlay = Overlay::new(w, h, look.horizon.as_ref(), look.runway.as_ref());
            let st = stages(&[("render", look.render_s), ("detect", look.detect_s)]);
            self.watch.frame(
                look.time_s,
                capture_unix_ms,
                &look.frame,
                look.runway_frame,
                st,
                overlay,
            );
        }
        Ok((cmd, est))
    }

    fn going_around(&self) -> bool {
        self.cascade.going_around()
    }

    fn flaring(&self) -> bool {
        self.cascade.flaring()
    }

    fn stopped(&self) -> bool {
        self.stopped
    }
}

/// A VTOL flight watched: the directive at each tick from the operator's controls, each frame
/// with the marker found on it.
pub struct VtolWatched<'a> {
    /// The watch.
    pub watch: Watch<'a>,
    camera: alight_geometry::Camera,
    axis_m: f64,
    capture_unix_ms: f64,
    stopped: bool,
    fixes: usize,
    frames: usize,
    every: usize,
}

impl<'a> VtolWatched<'a> {
    /// A flight through `camera` watched by `watch`, which is shown every `every`-th frame (1:
    /// all); the marker's axes drawn `axis_m` long.
    pub fn new(
        watch: Watch<'a>,
        camera: alight_geometry::Camera,
        axis_m: f64,
        every: usize,
    ) -> Self {
        VtolWatched {
            watch,
            camera,
            axis_m,
            capture_unix_ms: 0.0,
            stopped: false,
            fixes: 0,
            frames: 0,
            every: every.max(1),
        }
    }

    /// Waits for Engage (or Abort) when the pace says so; false when aborted.
    pub fn wait_engage(&mut self) -> bool {
        let start = json!({"time_s": 0.0, "phase": "standby", "estimate": null});
        self.stopped = !self.watch.wait_engage(&start);
        !self.stopped
    }
}

impl alight_sim::vtol::VtolWatch for VtolWatched<'_> {
    fn directive(&mut self, t_s: f64) -> alight_sim::vtol::Directive {
        use alight_sim::vtol::Directive;
        if self.stopped {
            return Directive::Abort;
        }
        let asked = self.watch.start_tick(t_s, true);
        self.capture_unix_ms = unix_ms();
        match asked {
            Some(Control::Abort) => Directive::Abort,
            Some(Control::GoAround) => Directive::GoAround,
            _ => Directive::Continue,
        }
    }

    fn frame(
        &mut self,
        t_s: f64,
        img: &alight_image::GrayImage,
        found: Option<&alight_detect::target::Target>,
    ) {
        self.frames += 1;
        self.fixes += found.is_some() as usize;
        if !(self.frames - 1).is_multiple_of(self.every) {
            return;
        }
        let (w, h) = img.dimensions();
        let mut overlay = Overlay::new(w, h, None, None);
        overlay.target =
            found.map(|t| alight_gcs::overlay::TargetOverlay::new(&self.camera, t, self.axis_m));
        let capture = self.capture_unix_ms;
        self.watch
            .frame(t_s, capture, img, false, serde_json::Map::new(), overlay);
    }

    fn tick(&mut self, k: &alight_sim::vtol::VtolTick) {
        let (frames, fixes) = (self.frames, self.fixes);
        self.watch.tick(k.time_s, k.phase, || {
            let mut rec = vtol_tick_json(k);
            rec["vision"] = json!({"frames": frames, "target_fixes": fixes});
            rec
        });
    }
}

/// One VTOL tick as the log records it and the station sends it: truth and estimate relative
/// to the landing point (NED, and as north, east and height), the autopilot's attitude as the
/// estimate's, the rotor commands.
pub fn vtol_tick_json(k: &alight_sim::vtol::VtolTick) -> serde_json::Value {
    let (r, p, y) = k.state.attitude.euler_angles();
    let (t, e, v) = (k.truth_rel, k.estimate_rel, k.estimate_vel);
    let c = k.command;
    json!({
        "time_s": k.time_s,
        "phase": k.phase,
        "truth": {
            "relative_ned_m": [t.x, t.y, t.z],
            "velocity_ned_mps": [k.state.velocity.x, k.state.velocity.y, k.state.velocity.z],
            "north_m": t.x, "east_m": t.y, "height_m": -t.z, "sink_mps": k.state.velocity.z,
            "roll_deg": r.to_degrees(), "pitch_deg": p.to_degrees(), "yaw_deg": y.to_degrees(),
        },
        "estimate": {
            "relative_ned_m": [e.x, e.y, e.z],
            "velocity_ned_mps": [v.x, v.y, v.z],
            "north_m": e.x, "east_m": e.y, "height_m": -e.z, "climb_mps": -v.z,
            "fix_age_s": k.fix_age_s,
        },
        "rotor_speed_commands_radps": [c[0], c[1], c[2], c[3]],
    })
}

/// At most `most` frames of the camera log in `dir` (`camera/frames.jsonl` and its JPEGs),
/// evenly spaced from the first: each header's JSON object and its JPEG. None when the flight
/// recorded no camera. Only the frames kept are parsed and read: a flight's whole log is
/// megabytes of text and many times that as JSON values.
pub fn read_camera_frames(dir: &Path, most: usize) -> Result<Vec<(serde_json::Value, Vec<u8>)>> {
    let index = dir.join("camera").join("frames.jsonl");
    if !index.exists() {
        return Ok(Vec::new());
    }
    let lines = crate::jsonl::lines(&index)?;
    let step = lines.len().div_ceil(most.max(1)).max(1);
    let mut frames = Vec::new();
    for line in lines.iter().step_by(step) {
        let h = crate::jsonl::parse(line)?;
        let Some(name) = h["file"].as_str().filter(|n| !n.contains('/')) else {
            bail!("{}: no file", line.0);
        };
        let path = dir.join("camera").join(name);
        let jpeg = std::fs::read(&path).with_context(|| format!("{}", path.display()))?;
        frames.push((h, jpeg));
    }
    Ok(frames)
}

/// Reads a flight's recording from `dir`: `log.jsonl`, and `camera/frames.jsonl` with its JPEGs
/// when there.
pub fn read_recording(dir: &Path) -> Result<Recording> {
    let mut ticks = Vec::new();
    for (at, t) in crate::jsonl::read(&dir.join("log.jsonl"))? {
        if !t["time_s"].is_number() {
            bail!("{at}: not a tick of a flight (no time_s)");
        }
        ticks.push(t);
    }
    let frames = read_camera_frames(dir, usize::MAX)?;
    Ok(Recording { ticks, frames })
}
