//! `alight simulate --through-mavlink`: the loop closed over a MAVLink link. The simulated
//! vehicle plays the autopilot on one side of a loopback UDP socket and `alight fly` runs on the
//! other, as it would beside PX4 or ArduPilot: the simulation sends HEARTBEAT, ATTITUDE (its
//! attitude estimate, not the truth), LOCAL_POSITION_NED and TIMESYNC in its own clock, and pipes
//! the camera's frames to `alight fly` as Y4M stamped with their capture time.
//!
//! - VTOL ([`LinkVision`]): it reads back LANDING_TARGET as the autopilot's receiver does; those
//!   are the estimator's only fixes.
//! - Fixed wing ([`LinkPilot`]): it also sends VFR_HUD and GPS_GLOBAL_ORIGIN, and flies the
//!   SET_ATTITUDE_TARGET that `alight fly --control` sends with its own inner loops, as ArduPlane
//!   in GUIDED or PX4 in OFFBOARD would; the estimator and the outer loops are `alight fly`'s.
//!
//! The simulation runs in real time, paced by the machine's monotonic clock, since the runtime on
//! the other side lives by it. The autopilot's clock is the simulated time (zero when `alight fly`
//! first says HEARTBEAT); a frame exposed at simulated time `t` is stamped with the monotonic time
//! the run started plus `t`.

use crate::clock::now_us;
use crate::station::StationArgs;
use alight_control::cascade::{AttitudeTarget, Autopilot as Cascade, Gains, Guidance};
use alight_control::Controls;
use alight_estimate::vtol::TargetFix;
use alight_geometry::frames::Euler;
use alight_geometry::Camera;
use alight_image::y4m::Y4mWriter;
use alight_image::GrayImage;
use alight_link::dialect::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, ATTITUDE_DATA,
    GPS_GLOBAL_ORIGIN_DATA, HEARTBEAT_DATA, LANDING_TARGET_DATA, LOCAL_POSITION_NED_DATA,
    VFR_HUD_DATA,
};
use alight_link::fixed_wing::RunwayThreshold;
use alight_link::landing_target::{vehicle_from_target, Autopilot, VehicleAtCapture};
use alight_link::mavlink::{MavConnection, MavHeader};
use alight_link::timesync::ClockOffset;
use alight_sim::fixed_wing::State;
use alight_sim::landing::{true_estimate, Approach, ControlTick, Pilot, PilotResult};
use alight_sim::render::Rays;
use alight_sim::scenario::{shoot_rays, Scene};
use alight_sim::sensor::gaussian;
use alight_sim::vision_nav::camera_pose_misaligned;
use alight_sim::vtol::{fix_sigma_m, vtol_camera, AutopilotView, TargetVision, VtolScenario};
use alight_sim::{micros, SimError};
use anyhow::{bail, Context, Result};
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

/// Whether `alight fly`'s own logs (`--log`: every frame and message) are kept beside its
/// stderr: for one flight, not for each of a campaign's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlyLogs {
    /// Kept, in `DIR/fly/`.
    Keep,
    /// Not written.
    Skip,
}

/// What the link carried in one flight.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct LinkStats {
    /// Messages the simulated autopilot sent.
    pub sent: usize,
    /// Messages it received from `alight fly`.
    pub received: usize,
    /// LANDING_TARGET messages among them (VTOL).
    pub landing_targets: usize,
    /// LANDING_TARGETs it could not read (another frame, no clock yet, a time outside its
    /// history).
    pub unread: usize,
    /// SET_ATTITUDE_TARGET messages among them (fixed wing).
    pub attitude_targets: usize,
    /// Control ticks flown on the last target after it was older than [`TARGET_TIMEOUT_S`]:
    /// wings level at the trim's pitch and throttle, as an autopilot's failsafe.
    pub stale_ticks: usize,
    /// Frames not piped because `alight fly` had not taken the two before.
    pub frames_dropped: usize,
    /// Median time from a frame's exposure to its LANDING_TARGET's arrival, milliseconds.
    pub median_latency_ms: f64,
    /// Longest the simulation fell behind real time, milliseconds.
    pub max_lag_ms: f64,
}

/// Seconds of the autopilot's own states kept to read a message about a past frame.
const HISTORY_S: f64 = 3.0;

/// Behind real time by more than this, seconds, a flight over the link is given up: its messages'
/// times no longer mean what the runtime takes them to (a machine too busy for the flights at
/// once).
pub const MAX_LAG_S: f64 = 1.0;

/// An attitude target older than this is not flown, seconds.
pub const TARGET_TIMEOUT_S: f64 = 0.5;

fn link_error(reason: String) -> SimError {
    SimError::Link { reason }
}

/// The name `--autopilot` gives an autopilot.
fn autopilot_arg(a: Autopilot) -> &'static str {
    match a {
        Autopilot::Px4 => "px4",
        Autopilot::Ardupilot => "ardupilot",
    }
}

/// The ground station's options passed on to `alight fly` (its station is its own, as beside a
/// real autopilot).
fn station_args(cmd: &mut Command, station: Option<&StationArgs>) {
    if let Some((s, addr)) = station.and_then(|s| s.gcs.map(|a| (s, a))) {
        cmd.args(["--gcs", &addr.to_string()]);
        if let Some(t) = &s.token {
            cmd.args(["--token", t]);
        }
        if s.engaged {
            cmd.arg("--engaged");
        }
    }
}

/// The thread that writes the frames sent to it as a Y4M stream of `cam`'s size at `fps` to
/// `alight fly`'s standard input, each with its capture time (microseconds).
fn spawn_frame_writer(
    stdin: std::process::ChildStdin,
    cam: &Camera,
    fps: u32,
) -> (
    mpsc::SyncSender<(GrayImage, i64)>,
    std::thread::JoinHandle<Result<()>>,
) {
    let (frames_tx, frames_rx) = mpsc::sync_channel::<(GrayImage, i64)>(2);
    let (w, h) = (cam.width, cam.height);
    let writer = std::thread::spawn(move || -> Result<()> {
        let mut out = Y4mWriter::new(stdin, w, h, (fps, 1))?;
        for (img, capture_us) in frames_rx {
            out.write_frame_captured(&img, Some(capture_us))?;
        }
        Ok(())
    });
    (frames_tx, writer)
}

/// The thread that reads the link's messages into the channel it returns (until the receiver
/// is dropped); unreadable ones are skipped.
fn spawn_reader(
    conn: Arc<dyn MavConnection<MavMessage> + Send + Sync>,
) -> mpsc::Receiver<(MavHeader, MavMessage)> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || loop {
        match conn.recv() {
            Ok(hm) => {
                if tx.send(hm).is_err() {
                    return;
                }
            }
            Err(alight_link::mavlink::error::MessageReadError::Io(_)) => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(_) => {}
        }
    });
    rx
}

/// The link both loops share: `alight fly` as a child process, its video, the socket, the clock.
struct Link {
    autopilot: Autopilot,
    vehicle: MavType,
    child: Child,
    frames: Option<mpsc::SyncSender<(GrayImage, i64)>>,
    writer: Option<std::thread::JoinHandle<Result<()>>>,
    conn: Arc<dyn MavConnection<MavMessage> + Send + Sync>,
    rx: mpsc::Receiver<(MavHeader, MavMessage)>,
    /// The monotonic time of simulated time 0, microseconds.
    start_us: i64,
    /// `alight fly`'s clock against ours (PX4 maps a message's time through it).
    clock: ClockOffset,
    sequence: u8,
    next_heartbeat_s: f64,
    next_timesync_s: f64,
    next_check_s: f64,
    timesyncs: usize,
    stats: LinkStats,
    /// `alight fly` has stopped in good order mid-flight (the operator's abort at its ground
    /// station): nothing more goes to it, and the flight ends.
    stopped: bool,
}

impl Link {
    /// Starts `alight fly` with `args` (its video standard input, its MAVLink a loopback UDP
    /// port of ours, its stderr and, with [`FlyLogs::Keep`], its logs in `dir`) and waits for its first
    /// HEARTBEAT (at most 10 s).
    #[allow(clippy::too_many_arguments)]
    fn start(
        autopilot: Autopilot,
        vehicle: MavType,
        args: &[String],
        cam: &Camera,
        fps: u32,
        dir: &Path,
        logs: FlyLogs,
        station: Option<&StationArgs>,
    ) -> Result<Link> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        let camera_file = dir.join("camera.toml");
        crate::camera_file::write(cam, &camera_file)?;
        let (conn, port) =
            alight_link::connection::udpin_loopback().context("a loopback UDP port")?;
        let conn: Arc<dyn MavConnection<MavMessage> + Send + Sync> = Arc::new(conn);
        let exe = std::env::current_exe().context("the alight executable")?;
        let stderr_path = dir.join("fly-stderr.txt");
        let stderr = std::fs::File::create(&stderr_path)
            .with_context(|| format!("{}: cannot create", stderr_path.display()))?;
        let mut cmd = Command::new(exe);
        cmd.args(["fly", "--video", "-", "--stall-s", "5"])
            .args(args)
            .arg("--camera")
            .arg(&camera_file)
            .args(["--mavlink", &format!("udpout:127.0.0.1:{port}")])
            .args(["--autopilot", autopilot_arg(autopilot)]);
        if logs == FlyLogs::Keep {
            cmd.arg("--log").arg(dir.join("fly"));
        }
        station_args(&mut cmd, station);
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .context("cannot start alight fly")?;
        let stdin = child.stdin.take().context("alight fly's standard input")?;
        let (frames_tx, writer) = spawn_frame_writer(stdin, cam, fps);
        let rx = spawn_reader(Arc::clone(&conn));
        let mut link = Link {
            autopilot,
            vehicle,
            child,
            frames: Some(frames_tx),
            writer: Some(writer),
            conn,
            rx,
            start_us: 0,
            clock: ClockOffset::new(),
            sequence: 0,
            next_heartbeat_s: 0.0,
            next_timesync_s: 0.0,
            next_check_s: 0.0,
            timesyncs: 0,
            stats: LinkStats::default(),
            stopped: false,
        };
        link.wait_heartbeat(&stderr_path)?;
        link.start_us = now_us();
        Ok(link)
    }

    /// Waits for `alight fly`'s first HEARTBEAT, at most 10 s; its exit before, named with its
    /// standard error's file.
    fn wait_heartbeat(&mut self, stderr_path: &Path) -> Result<()> {
        let deadline = now_us() + 10_000_000;
        loop {
            match self.rx.recv_timeout(Duration::from_millis(100)) {
                Ok((_, MavMessage::HEARTBEAT(_))) => return Ok(()),
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => bail!("the link's reader ended"),
            }
            if let Some(status) = self.child.try_wait()? {
                bail!(
                    "alight fly exited ({status}) before its first HEARTBEAT; see {}",
                    stderr_path.display()
                );
            }
            if now_us() > deadline {
                bail!("alight fly sent no HEARTBEAT within 10 s");
            }
        }
    }

    /// Closes the video, waits for `alight fly` to finish (killing it after 10 s).
    fn finish(&mut self) -> Result<LinkStats> {
        self.frames = None;
        let written = self.writer.take().map(|w| w.join());
        let deadline = now_us() + 10_000_000;
        let status = loop {
            if let Some(s) = self.child.try_wait()? {
                break s;
            }
            if now_us() > deadline {
                let _ = self.child.kill();
                let _ = self.child.wait();
                bail!("alight fly did not end within 10 s of its video's end; killed");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if !status.success() {
            bail!("alight fly failed ({status})");
        }
        match written {
            // a runtime stopped by its operator closed its video: the pipe broke, as it would
            Some(Ok(Err(_))) if self.stopped => {}
            Some(Ok(Err(e))) => return Err(e.context("the video to alight fly")),
            Some(Err(_)) => bail!("the video writer panicked"),
            _ => {}
        }
        Ok(self.stats)
    }

    fn send(&mut self, m: &MavMessage) {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        // a UDP send fails only before the peer is known: the message is simply lost, as on air
        if self.conn.send(&h, m).is_ok() {
            self.stats.sent += 1;
        }
    }

    /// The autopilot's clock now, microseconds since simulated time 0.
    fn clock_us(&self) -> i64 {
        now_us() - self.start_us
    }

    /// Waits for simulated time `t_s` to come in real time (a tick that comes late is
    /// counted), sends the HEARTBEAT and TIMESYNC requests due, and checks on `alight fly`.
    fn tick(&mut self, t_s: f64) -> Result<(), SimError> {
        let due = self.start_us + micros(t_s);
        let now = now_us();
        if due > now {
            std::thread::sleep(Duration::from_micros((due - now) as u64));
        } else {
            let lag_s = (now - due) as f64 * 1e-6;
            self.stats.max_lag_ms = self.stats.max_lag_ms.max(lag_s * 1000.0);
            if lag_s > MAX_LAG_S {
                return Err(SimError::BehindRealTime { lag_s, at_s: t_s });
            }
        }
        if t_s >= self.next_heartbeat_s {
            self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: self.vehicle,
                autopilot: match self.autopilot {
                    Autopilot::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
                    Autopilot::Ardupilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                },
                base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }));
            self.next_heartbeat_s += 1.0;
        }
        // as PX4 does: its own TIMESYNC requests, ten in the first second, then one a second
        if t_s >= self.next_timesync_s {
            let req = ClockOffset::request(self.clock_us() * 1000);
            self.send(&MavMessage::TIMESYNC(req));
            self.timesyncs += 1;
            self.next_timesync_s += if self.timesyncs < 10 { 0.1 } else { 1.0 };
        }
        if t_s >= self.next_check_s {
            self.next_check_s += 0.5;
            self.check_fly()?;
        }
        Ok(())
    }

    /// Whether `alight fly` is still running: an exit in good order mid-flight (its operator's
    /// abort) stops the link, any other is an error.
    fn check_fly(&mut self) -> Result<(), SimError> {
        match self.child.try_wait() {
            Ok(Some(status)) if status.success() => {
                self.stopped = true;
                Ok(())
            }
            Ok(Some(status)) => Err(link_error(format!(
                "alight fly exited mid-flight ({status})"
            ))),
            _ => Ok(()),
        }
    }

    /// The messages that came since the last call; TIMESYNC is answered or taken here.
    fn poll(&mut self, out: &mut Vec<MavMessage>) {
        while let Ok((h, m)) = self.rx.try_recv() {
            self.stats.received += 1;
            let MavMessage::TIMESYNC(ts) = &m else {
                out.push(m);
                continue;
            };
            let now_ns = self.clock_us() * 1000;
            match ClockOffset::answer(ts, now_ns) {
                Some(mut answer) => {
                    answer.target_system = h.system_id.min(255) as u8;
                    answer.target_component = h.component_id;
                    self.send(&MavMessage::TIMESYNC(answer));
                }
                None => {
                    self.clock.take_answer(ts, now_ns);
                }
            }
        }
    }

    /// Pipes a frame exposed at simulated time `t_s`; dropped when `alight fly` has two waiting.
    fn frame(&mut self, img: &GrayImage, t_s: f64) -> Result<(), SimError> {
        let stamp = self.start_us + micros(t_s);
        let Some(tx) = self.frames.as_ref().filter(|_| !self.stopped) else {
            return Ok(());
        };
        match tx.try_send((img.clone(), stamp)) {
            Ok(()) => Ok(()),
            Err(mpsc::TrySendError::Full(_)) => {
                self.stats.frames_dropped += 1;
                Ok(())
            }
            Err(mpsc::TrySendError::Disconnected(_)) => {
                // it may have stopped in good order since the last look
                std::thread::sleep(Duration::from_millis(100));
                self.check_fly()?;
                if self.stopped {
                    return Ok(());
                }
                Err(link_error(
                    "the video to alight fly is closed (did it exit?)".to_string(),
                ))
            }
        }
    }

    /// ATTITUDE of the autopilot's attitude estimate and body rates at simulated time `t_s`.
    fn send_attitude(&mut self, t_s: f64, attitude: &UnitQuaternion<f64>, rates: &Vector3<f64>) {
        let e = Euler::from_world_from_body(&attitude.to_rotation_matrix());
        self.send(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: (t_s * 1000.0) as u32,
            roll: e.roll as f32,
            pitch: e.pitch as f32,
            yaw: e.yaw as f32,
            rollspeed: rates.x as f32,
            pitchspeed: rates.y as f32,
            yawspeed: rates.z as f32,
        }));
    }

    /// LOCAL_POSITION_NED at simulated time `t_s`.
    fn send_local(&mut self, t_s: f64, p: &Vector3<f64>, v: &Vector3<f64>) {
        self.send(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: (t_s * 1000.0) as u32,
            x: p.x as f32,
            y: p.y as f32,
            z: p.z as f32,
            vx: v.x as f32,
            vy: v.y as f32,
            vz: v.z as f32,
        }));
    }
}

impl Drop for Link {
    /// A flight that ended in an error leaves no `alight fly` behind.
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// `alight fly --mode vtol` as the VTOL loop's vision, over MAVLink.
pub struct LinkVision {
    link: Link,
    history: VecDeque<AutopilotView>,
    fixes: Vec<TargetFix>,
    latencies_ms: Vec<f64>,
    inbox: Vec<MavMessage>,
    next_attitude_s: f64,
    next_position_s: f64,
}

impl LinkVision {
    /// Starts `alight fly --mode vtol` for `autopilot` beside the scenario's vehicle; its files go
    /// to `dir` (its logs too with [`FlyLogs::Keep`]); with `station`, it serves the ground
    /// station.
    ///
    /// # Errors
    /// When the socket, the camera file or the process cannot be made, or `alight fly` does not
    /// speak within 10 s.
    pub fn start(
        autopilot: Autopilot,
        sc: &VtolScenario,
        dir: &Path,
        logs: FlyLogs,
        station: Option<&StationArgs>,
    ) -> Result<LinkVision> {
        let args: Vec<String> = [
            "--mode",
            "vtol",
            "--altitude-range-m",
            &format!("0.4,{}", sc.start_height_m.max(0.4)),
            "--max-tilt-deg",
            "25",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let fps = sc.camera_hz.round().max(1.0) as u32;
        let link = Link::start(
            autopilot,
            MavType::MAV_TYPE_QUADROTOR,
            &args,
            &vtol_camera(),
            fps,
            dir,
            logs,
            station,
        )?;
        Ok(LinkVision {
            link,
            history: VecDeque::new(),
            fixes: Vec::new(),
            latencies_ms: Vec::new(),
            inbox: Vec::new(),
            next_attitude_s: 0.0,
            next_position_s: 0.0,
        })
    }

    /// Ends the link (see [`Link::finish`]) and says what it carried.
    ///
    /// # Errors
    /// When `alight fly` failed or had to be killed, or the video could not be written.
    pub fn finish(mut self) -> Result<LinkStats> {
        let mut stats = self.link.finish()?;
        stats.median_latency_ms = crate::stats::median(&mut self.latencies_ms);
        Ok(stats)
    }

    /// A LANDING_TARGET as the autopilot reads it: its time in the autopilot's clock (PX4's from
    /// the sender's through TIMESYNC, ArduPilot's as sent), the vehicle's attitude and position
    /// then, the vehicle's place relative to the landing point.
    fn fix_of(&self, m: &LANDING_TARGET_DATA) -> Option<TargetFix> {
        let capture_us = match self.link.autopilot {
            Autopilot::Px4 => self.link.clock.to_local_us(m.time_usec as i64)?,
            Autopilot::Ardupilot => m.time_usec as i64,
        };
        let t = capture_us as f64 * 1e-6;
        let then = self
            .history
            .iter()
            .min_by(|a, b| (a.time_s - t).abs().total_cmp(&(b.time_s - t).abs()))
            .filter(|v| (v.time_s - t).abs() <= 0.02)?;
        let vehicle = VehicleAtCapture {
            attitude: Euler::from_world_from_body(&then.attitude.to_rotation_matrix()),
            position_ned_m: then.position_ned_m,
        };
        let rel = vehicle_from_target(m, &vehicle)?;
        let range = m.distance as f64;
        Some(TargetFix {
            capture_us,
            relative_ned_m: rel,
            sigma_m: fix_sigma_m(if range.is_finite() { range } else { -rel.z }),
        })
    }
}

impl TargetVision for LinkVision {
    fn stopped(&self) -> bool {
        self.link.stopped
    }

    fn tick(&mut self, view: &AutopilotView) -> Result<(), SimError> {
        let t = view.time_s;
        self.link.tick(t)?;
        self.history.push_back(*view);
        while self
            .history
            .front()
            .is_some_and(|v| v.time_s < t - HISTORY_S)
        {
            self.history.pop_front();
        }
        let mut inbox = std::mem::take(&mut self.inbox);
        self.link.poll(&mut inbox);
        for m in inbox.drain(..) {
            let MavMessage::LANDING_TARGET(lt) = m else {
                continue;
            };
            self.link.stats.landing_targets += 1;
            match self.fix_of(&lt) {
                Some(fix) => {
                    let arrival_us = self.link.clock_us();
                    self.latencies_ms
                        .push((arrival_us - fix.capture_us) as f64 / 1000.0);
                    self.fixes.push(fix);
                }
                None => self.link.stats.unread += 1,
            }
        }
        self.inbox = inbox;
        // ATTITUDE at 50 Hz, LOCAL_POSITION_NED at 30 Hz, as autopilots stream them
        if t >= self.next_attitude_s {
            self.link.send_attitude(t, &view.attitude, &view.rates);
            self.next_attitude_s += 0.02;
        }
        if t >= self.next_position_s {
            self.link
                .send_local(t, &view.position_ned_m, &view.velocity_ned_mps);
            self.next_position_s += 1.0 / 30.0;
        }
        Ok(())
    }

    fn frame(&mut self, img: &GrayImage, view: &AutopilotView) -> Result<(), SimError> {
        self.link.frame(img, view.time_s)
    }

    fn fixes(&mut self, _t_s: f64, out: &mut Vec<TargetFix>) {
        out.append(&mut self.fixes);
    }
}

/// The fixed wing's camera and world for the link: frames rendered from the truth at a rate.
pub struct LinkCamera {
    /// The camera (forward mount).
    pub camera: Camera,
    /// The world it looks at.
    pub scene: Scene,
    /// Its true mount against the nominal one, a rotation vector in the body frame, radians.
    pub misalignment: [f64; 3],
    /// Frames a second.
    pub hz: f64,
    /// The runway's width, metres (what `alight fly` is told).
    pub runway_width_m: f64,
    /// The sensors' noise: the rate gyros', rad/s, the airspeed's and the satellite velocity's,
    /// m/s (one sigma a reading).
    pub noise: (f64, f64, f64),
}

/// The threshold the simulated world's runway frame is given on the earth, for
/// `--runway-threshold` and GPS_GLOBAL_ORIGIN: landing due north, the local frame's origin at it.
const THRESHOLD: &str = "21.3187,-157.9224,4,0";

/// [`THRESHOLD`], parsed.
pub fn threshold() -> Result<RunwayThreshold> {
    RunwayThreshold::parse(THRESHOLD).map_err(|e| anyhow::anyhow!(e))
}

/// ArduPlane (or PX4) beside `alight fly --mode fixed-wing --control`: its inner loops fly the
/// attitude targets that come over the link.
pub struct LinkPilot {
    link: Link,
    inner: Cascade,
    trim: Controls,
    trim_pitch: f64,
    go_around_pitch: f64,
    target: Option<(f64, AttitudeTarget)>,
    cam: LinkCamera,
    rays: Rays,
    rng: ChaCha8Rng,
    inbox: Vec<MavMessage>,
    next_frame_s: f64,
    next_attitude_s: f64,
    next_hud_s: f64,
    next_position_s: f64,
    next_origin_s: f64,
    /// Where the runway frame's origin is on the earth (the local frame's origin).
    threshold: RunwayThreshold,
}

impl LinkPilot {
    /// Starts `alight fly --mode fixed-wing --control` for `ap` (its glide, airspeed and aiming
    /// point, the airframe's trim `trim` and `trim_pitch` (radians) and angle of attack `alpha`
    /// (radians)), the autopilot's inner loops of `gains`; its files go to `dir`; with
    /// `station`, it serves the ground station.
    ///
    /// # Errors
    /// As [`LinkVision::start`].
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        autopilot: Autopilot,
        ap: &Approach,
        trim: Controls,
        trim_pitch: f64,
        alpha: f64,
        gains: Gains,
        cam: LinkCamera,
        rng: ChaCha8Rng,
        dir: &Path,
        logs: FlyLogs,
        station: Option<&StationArgs>,
    ) -> Result<LinkPilot> {
        let threshold = threshold()?;
        let args: Vec<String> = [
            "--mode".to_string(),
            "fixed-wing".to_string(),
            "--control".to_string(),
            "--runway-threshold".to_string(),
            THRESHOLD.to_string(),
            "--runway-width-m".to_string(),
            cam.runway_width_m.to_string(),
            "--glide-deg".to_string(),
            ap.glide.to_degrees().to_string(),
            "--airspeed-mps".to_string(),
            ap.airspeed.to_string(),
            "--aim-m".to_string(),
            ap.aim_m.to_string(),
            "--trim-pitch-deg".to_string(),
            trim_pitch.to_degrees().to_string(),
            "--trim-throttle".to_string(),
            trim.throttle.to_string(),
            "--alpha-trim-deg".to_string(),
            alpha.to_degrees().to_string(),
        ]
        .to_vec();
        let fps = cam.hz.round().max(1.0) as u32;
        let link = Link::start(
            autopilot,
            MavType::MAV_TYPE_FIXED_WING,
            &args,
            &cam.camera,
            fps,
            dir,
            logs,
            station,
        )?;
        Ok(LinkPilot {
            link,
            inner: Cascade::new(Guidance::Scheduled, gains, trim, trim_pitch),
            trim,
            trim_pitch,
            go_around_pitch: gains.go_around_pitch,
            target: None,
            rays: Rays::one_per_pixel(&cam.camera),
            cam,
            rng,
            inbox: Vec::new(),
            next_frame_s: 0.0,
            next_attitude_s: 0.0,
            next_hud_s: 0.0,
            next_position_s: 0.0,
            next_origin_s: 0.0,
            threshold,
        })
    }

    /// Ends the link (see [`Link::finish`]) and says what it carried.
    ///
    /// # Errors
    /// As [`LinkVision::finish`].
    pub fn finish(mut self) -> Result<LinkStats> {
        let mut stats = self.link.finish()?;
        stats.median_latency_ms = f64::NAN;
        Ok(stats)
    }

    fn noise3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(
            gaussian(&mut self.rng),
            gaussian(&mut self.rng),
            gaussian(&mut self.rng),
        ) * sigma
    }

    /// The autopilot's streams due at `t`: ATTITUDE at 50 Hz, VFR_HUD and LOCAL_POSITION_NED
    /// at 5 Hz, GPS_GLOBAL_ORIGIN once a second.
    fn send_due(&mut self, t: f64, state: &State, va: f64, rates: &Vector3<f64>) {
        let (_, sigma_va, sigma_v) = self.cam.noise;
        if t >= self.next_attitude_s {
            self.link.send_attitude(t, &state.attitude, rates);
            self.next_attitude_s += 0.02;
        }
        let v_ned = state.attitude * state.velocity;
        if t >= self.next_hud_s {
            let heading = Euler::from_world_from_body(&state.attitude.to_rotation_matrix()).yaw;
            let va_meas = va + gaussian(&mut self.rng) * sigma_va;
            self.link.send(&MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: va_meas as f32,
                groundspeed: v_ned.xy().norm() as f32,
                alt: (-state.position.z) as f32,
                climb: (-v_ned.z) as f32,
                heading: heading.to_degrees().rem_euclid(360.0) as i16,
                throttle: (self.target.map_or(self.trim.throttle, |t| t.1.throttle) * 100.0) as u16,
            }));
            self.next_hud_s += 0.2;
        }
        if t >= self.next_position_s {
            let v = v_ned + self.noise3(sigma_v);
            self.link.send_local(t, &state.position, &v);
            self.next_position_s += 0.2;
        }
        if t >= self.next_origin_s {
            let at = self.threshold.at;
            self.link
                .send(&MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
                    latitude: (at.lat_deg * 1e7).round() as i32,
                    longitude: (at.lon_deg * 1e7).round() as i32,
                    altitude: (at.alt_m * 1e3).round() as i32,
                    time_usec: micros(t) as u64,
                }));
            self.next_origin_s += 1.0;
        }
    }
}

impl Pilot for LinkPilot {
    fn control(&mut self, tick: &ControlTick) -> PilotResult {
        let ControlTick { t, state, va, dt } = *tick;
        self.link.tick(t)?;
        let mut inbox = std::mem::take(&mut self.inbox);
        self.link.poll(&mut inbox);
        for m in inbox.drain(..) {
            if let MavMessage::SET_ATTITUDE_TARGET(sat) = m {
                let q = nalgebra::Quaternion::new(
                    sat.q[0] as f64,
                    sat.q[1] as f64,
                    sat.q[2] as f64,
                    sat.q[3] as f64,
                );
                let r = UnitQuaternion::from_quaternion(q).to_rotation_matrix();
                let e = Euler::from_world_from_body(&r);
                let target = AttitudeTarget {
                    bank: e.roll,
                    pitch: e.pitch,
                    throttle: (sat.thrust as f64).clamp(0.0, 1.0),
                    decrab_rudder: 0.0,
                };
                if [target.bank, target.pitch, target.throttle]
                    .iter()
                    .all(|v| v.is_finite())
                {
                    self.link.stats.attitude_targets += 1;
                    self.target = Some((t, target));
                }
            }
        }
        self.inbox = inbox;
        // the autopilot's own attitude (its AHRS: the truth here) and gyros
        let rates = state.rates + self.noise3(self.cam.noise.0);
        self.send_due(t, state, va, &rates);
        if t + 1e-9 >= self.next_frame_s {
            self.next_frame_s += 1.0 / self.cam.hz;
            let m = nalgebra::Rotation3::from_scaled_axis(Vector3::from(self.cam.misalignment));
            self.cam.scene.pose = camera_pose_misaligned(state, &m);
            let img = shoot_rays(&self.cam.scene, &self.rays, &mut self.rng)?;
            self.link.frame(&img, t)?;
        }
        let mut ahrs = true_estimate(state, va);
        ahrs.rates = [rates.x, rates.y, rates.z];
        let cmd = match self.target {
            None => self.trim,
            Some((at, target)) if t - at <= TARGET_TIMEOUT_S => {
                self.inner.surfaces(&target, &ahrs, dt)
            }
            Some(_) => {
                self.link.stats.stale_ticks += 1;
                let level = AttitudeTarget {
                    bank: 0.0,
                    pitch: self.trim_pitch,
                    throttle: self.trim.throttle,
                    decrab_rudder: 0.0,
                };
                self.inner.surfaces(&level, &ahrs, dt)
            }
        };
        Ok((cmd, None))
    }

    /// The go-around `alight fly`'s cascade flies: full throttle at its climb-out pitch.
    fn going_around(&self) -> bool {
        self.target.is_some_and(|(_, t)| {
            t.throttle >= 0.999 && t.pitch >= self.trim_pitch + self.go_around_pitch - 1e-3
        })
    }

    /// `alight fly` was aborted from its ground station.
    fn stopped(&self) -> bool {
        self.link.stopped
    }
}
