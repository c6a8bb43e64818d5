//! `alight simulate [SCENARIO.toml]`: a vision-guided fixed-wing landing in closed loop. Every
//! camera frame is rendered from the true state, the runway and horizon detectors run on it,
//! the autopilot acts on their estimates; the flight model, wind and turbulence do the rest.
//! Writes the log (CSV and JSON Lines), `summary.json`, annotated frames and `report.html`.

mod campaign;
mod through_mavlink;
mod vtol;

use crate::output::{create_out, log_writers, write_json};
use crate::report;
use crate::station::{CameraLog, Live, LiveArgs, Watch, Watched};
use alight_control::cascade::{Gains, Guidance};
use alight_detect::runway::RunwayParams;
use alight_estimate::runway_nav::RunwayNavParams;
use alight_geometry::Camera;
use alight_link::landing_target::Autopilot;
use alight_sim::fixed_wing::{trim, Airframe, Trim};
use alight_sim::flightgear::eye::FlightGearEye;
use alight_sim::jsbsim::Jsbsim;
use alight_sim::landing::{
    fly_in, Aerosonde, Approach, Cascade, ControlTick, Dynamics, Flight, Phase, Pilot, PilotResult,
    Start, Tick,
};
use alight_sim::scenario::{frame_rng, runway_scene, RunwayOptions, Scene};
use alight_sim::vision_nav::{VisionNav, VisionParams, VisionStats};
use alight_sim::wind::Dryden;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use serde::Deserialize;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use through_mavlink::{FlyLogs, LinkCamera, LinkPilot, LinkStats};

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Scenario file (TOML); default: the built-in approach (1.5 km, 3 deg, 25 m/s, a 2 m/s
    /// crosswind, light turbulence).
    #[arg(value_name = "SCENARIO.toml")]
    file: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "alight-sim-out")]
    out: PathBuf,
    /// Seed (overrides the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Monte Carlo: this many runs, each drawing its start offsets (+-100 m lateral, +-30 m
    /// vertical), crosswind (up to 5 m/s either way), turbulence and scene from the seed;
    /// writes `runs.csv` and `campaign.json` instead of one flight's log.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    runs: Option<usize>,
    /// Fly run K of the campaign `--runs` would fly with this seed (its draws exactly), alone and
    /// with the full log and report: to look into one run of `runs.csv`.
    #[arg(long, value_name = "K", conflicts_with = "runs")]
    run: Option<usize>,
    /// Monte Carlo: parallel jobs (default: all cores).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    jobs: Option<usize>,
    /// What lands: the fixed-wing approach to the runway, or the VTOL (quadrotor) landing on
    /// the T from 10 m (the scenario file's `[vtol]` table).
    #[arg(long, value_enum, default_value_t = Kind::FixedWing)]
    scenario: Kind,
    /// VTOL: close the loop over MAVLink: the simulated vehicle plays the autopilot on a
    /// loopback UDP socket, `alight fly` runs on the other side with the frames piped to it as
    /// video, and its LANDING_TARGET messages are the estimator's only fixes (in real time).
    #[arg(long)]
    through_mavlink: bool,
    /// With `--runs`: a bar on a field of `campaign.json` (`landed_within_limits_rate>=0.95`,
    /// `crashes==0`, `landed_within_0_3_m_rate>=0.95`); the command exits 1 when one is missed.
    #[arg(long, value_parser = crate::need::parse, requires = "runs")]
    need: Vec<crate::need::Need>,
    /// With `--through-mavlink`: the autopilot the simulated vehicle plays.
    #[arg(long, value_enum, default_value_t = crate::autopilot_arg::AutopilotArg::Px4)]
    autopilot: crate::autopilot_arg::AutopilotArg,
    /// The fixed wing's flight model: the built-in Aerosonde, or JSBSim's aircraft
    /// (`--aircraft`) stepped in lock-step by alight through JSBSim's Python package.
    #[arg(long, value_enum, default_value_t = DynamicsArg::Builtin)]
    dynamics: DynamicsArg,
    /// With `--dynamics jsbsim`: JSBSim's aircraft as shipped (its gains belong in the
    /// scenario's `[autopilot]`; `scenarios/c172p.toml` has the c172p's).
    #[arg(long, default_value = "c172p", value_parser = ["c172p"])]
    aircraft: String,
    /// With `--dynamics jsbsim`: the Python interpreter that has JSBSim's package
    /// (`pip install jsbsim==1.3.3`).
    #[arg(long, env = "ALIGHT_JSBSIM_PYTHON", default_value = "python3")]
    jsbsim_python: PathBuf,
    /// Whose world the camera sees: alight's own renderer, or FlightGear's view of a real
    /// airport's scenery (`--runway`, default PHNL:26R; FlightGear, Xvfb and dbus installed),
    /// stepped only for the frames the loop takes.
    #[arg(long, value_enum, default_value = "builtin")]
    world: crate::world_arg::WorldArg,
    #[command(flatten)]
    flightgear: crate::world_arg::FlightGearArgs,
    #[command(flatten)]
    live: crate::station::LiveArgs,
}

/// The flight model `--dynamics` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DynamicsArg {
    /// The built-in Aerosonde (a 6-DOF rigid body with its published data).
    Builtin,
    /// JSBSim's aircraft.
    Jsbsim,
}

impl SimulateArgs {
    /// The flight model the arguments name; JSBSim's runway is the built-in world's, placed on
    /// the earth where the link's flights have it.
    fn model(&self, world: &World) -> Result<Model> {
        Ok(match self.dynamics {
            DynamicsArg::Builtin => Model::Builtin,
            DynamicsArg::Jsbsim => {
                let frame = match world {
                    World::FlightGear(fg) => fg.runway.frame,
                    World::Builtin => {
                        let t = through_mavlink::threshold()?;
                        let origin = alight_geometry::geodesy::Geodetic::from_degrees(
                            t.at.lat_deg,
                            t.at.lon_deg,
                            t.at.alt_m,
                        );
                        alight_geometry::geodesy::TangentFrame::new(
                            origin,
                            t.heading_deg.to_radians(),
                        )
                    }
                };
                Model::Jsbsim(alight_sim::jsbsim::Config::c172p(
                    self.jsbsim_python.clone(),
                    frame,
                ))
            }
        })
    }

    /// The world the arguments name, for a camera `cam`.
    fn world(&self, cam: &Camera) -> Result<World> {
        use crate::world_arg::WorldArg;
        if self.world == WorldArg::Builtin {
            if self.flightgear.any_given() {
                bail!("--runway, --fg-root, --visibility-m, --date-gmt, --fg-supersample: for --world flightgear");
            }
            return Ok(World::Builtin);
        }
        let view = self.flightgear.view(cam, "scenario vision")?;
        let mut runways = self.flightgear.runways()?;
        if runways.len() != 1 {
            bail!("--world flightgear: one --runway to land on");
        }
        Ok(World::FlightGear(Box::new(FlightGearWorld {
            runway: runways.remove(0),
            view,
            work: self.out.join("flightgear"),
        })))
    }
}

/// The kind of landing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// The fixed-wing approach and landing on the runway.
    FixedWing,
    /// The quadrotor's landing on the T.
    Vtol,
}

/// The scenario file: every table and key optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Scenario {
    seed: Option<u64>,
    approach: ApproachFile,
    vision: VisionFile,
    autopilot: AutopilotFile,
    vtol: vtol::VtolFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ApproachFile {
    start_distance_m: f64,
    start_lateral_m: f64,
    start_height_offset_m: f64,
    glide_deg: f64,
    airspeed_mps: f64,
    aim_m: f64,
    wind_ned_mps: [f64; 3],
    turbulence: String,
    control_hz: f64,
    max_time_s: f64,
}

impl Default for ApproachFile {
    fn default() -> Self {
        let a = Approach::default();
        ApproachFile {
            start_distance_m: a.start_distance_m,
            start_lateral_m: a.start_lateral_m,
            start_height_offset_m: a.start_height_offset_m,
            glide_deg: a.glide.to_degrees(),
            airspeed_mps: a.airspeed,
            aim_m: a.aim_m,
            wind_ned_mps: [a.wind_ned.x, a.wind_ned.y, a.wind_ned.z],
            turbulence: "light".to_string(),
            control_hz: a.control_hz,
            max_time_s: a.max_time_s,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct VisionFile {
    width: u32,
    height: u32,
    hfov_deg: f64,
    runway_hz: f64,
    horizon_hz: f64,
    latency_s: f64,
    velocity_sigma_mps: f64,
    band_frames: bool,
}

impl Default for VisionFile {
    fn default() -> Self {
        let v = VisionParams::default();
        VisionFile {
            width: 360,
            height: 240,
            hfov_deg: 40.0,
            runway_hz: v.runway_hz,
            horizon_hz: v.horizon_hz,
            latency_s: v.latency_s,
            velocity_sigma_mps: v.nav.velocity_sigma_mps,
            band_frames: v.band_frames,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct AutopilotFile {
    guidance: Guidance,
    gains: Gains,
}

impl Default for AutopilotFile {
    fn default() -> Self {
        AutopilotFile {
            guidance: Guidance::Scheduled,
            gains: Gains::default(),
        }
    }
}

fn read_scenario(path: &Option<PathBuf>) -> Result<Scenario> {
    let Some(p) = path else {
        return Ok(Scenario::default());
    };
    let text = std::fs::read_to_string(p)
        .with_context(|| format!("{}: cannot read scenario", p.display()))?;
    toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {}", p.display(), e.message()))
}

/// Refuses a scenario table with a number that is not finite (a `nan` or `inf` in the file),
/// naming its key: the loops would fly on it without a word.
pub fn check_finite(table: &str, v: &impl serde::Serialize) -> Result<()> {
    // serde_json writes a non-finite number as null
    fn walk(path: String, v: &serde_json::Value) -> Option<String> {
        match v {
            serde_json::Value::Null => Some(path),
            serde_json::Value::Object(m) => {
                m.iter().find_map(|(k, x)| walk(format!("{path}.{k}"), x))
            }
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, x)| walk(format!("{path}[{i}]"), x)),
            _ => None,
        }
    }
    match walk(format!("scenario {table}"), &serde_json::to_value(v)?) {
        Some(key) => bail!("{key}: must be a finite number"),
        None => Ok(()),
    }
}

/// The turbulence a scenario names in its `table`.
pub fn turbulence_of(name: &str, table: &str) -> Result<Dryden> {
    Ok(match name {
        "calm" | "none" => Dryden::calm(),
        "light" => Dryden::light(),
        "moderate" => Dryden::moderate(),
        t => bail!("scenario {table}.turbulence = {t:?}: expected calm, light or moderate"),
    })
}

fn approach_of(f: &ApproachFile, seed: u64) -> Result<Approach> {
    let pos = |v: f64, name: &str| -> Result<f64> {
        if !(v.is_finite() && v > 0.0) {
            bail!("scenario approach.{name} = {v}: must be above 0");
        }
        Ok(v)
    };
    let turbulence = turbulence_of(&f.turbulence, "approach")?;
    if !f.wind_ned_mps.iter().all(|v| v.is_finite()) || !f.start_lateral_m.is_finite() {
        bail!("scenario approach: wind and offsets must be finite");
    }
    Ok(Approach {
        start_distance_m: pos(f.start_distance_m, "start_distance_m")?,
        start_lateral_m: f.start_lateral_m,
        start_height_offset_m: f.start_height_offset_m,
        glide: pos(f.glide_deg, "glide_deg")?.to_radians(),
        airspeed: pos(f.airspeed_mps, "airspeed_mps")?,
        aim_m: f.aim_m,
        wind_ned: nalgebra::Vector3::from(f.wind_ned_mps),
        turbulence,
        seed,
        control_hz: pos(f.control_hz, "control_hz")?,
        gear_height_m: Approach::default().gear_height_m,
        max_time_s: pos(f.max_time_s, "max_time_s")?,
    })
}

/// The flight model a fixed-wing flight is flown in.
#[derive(Clone, Debug)]
pub enum Model {
    /// The built-in Aerosonde ([`Setup::airframe`]).
    Builtin,
    /// JSBSim's aircraft, stepped by alight.
    Jsbsim(alight_sim::jsbsim::Config),
}

/// FlightGear's world: the runway landed on, its view, and where its files go (a folder a
/// flight).
#[derive(Clone, Debug)]
pub struct FlightGearWorld {
    /// The runway, its frame on the earth.
    pub runway: alight_sim::flightgear::Runway,
    /// FlightGear's view.
    pub view: alight_sim::flightgear::session::ViewParams,
    /// FlightGear's files, a folder a flight under it.
    pub work: PathBuf,
}

/// Whose world the loop's camera sees.
#[derive(Clone, Debug)]
pub enum World {
    /// The built-in renderer's scene of the run's seed.
    Builtin,
    /// FlightGear's view.
    FlightGear(Box<FlightGearWorld>),
}

/// What every flight of a scenario shares.
#[derive(Clone)]
pub struct Setup {
    /// The camera of the vision loop.
    pub cam: Camera,
    /// The airframe of the built-in flight model.
    pub airframe: Airframe,
    /// The flight model.
    pub model: Model,
    /// The world the camera sees.
    pub world: World,
    /// Outer loops.
    pub guidance: Guidance,
    /// Autopilot gains.
    pub gains: Gains,
    /// Vision rates and latency (the trim angle of attack filled in per approach).
    pub vision: VisionParams,
}

impl Setup {
    /// The landings a campaign counts as within its limits: the aircraft's.
    pub fn limits(&self) -> campaign::Limits {
        match self.model {
            Model::Builtin => campaign::Limits::UAV,
            Model::Jsbsim(_) => campaign::Limits::C172,
        }
    }

    /// The setup's flight model, started for `ap`.
    fn started(&self, ap: &Approach) -> Result<(Box<dyn Dynamics>, Start)> {
        let mut model: Box<dyn Dynamics> = match &self.model {
            Model::Builtin => Box::new(Aerosonde::new(&self.airframe)),
            Model::Jsbsim(c) => Box::new(Jsbsim::open(c.clone())?),
        };
        let start = model.start(ap)?;
        Ok((model, start))
    }
}

/// The airframe's trim for the approach, and the scene of the run's seed.
fn trim_and_scene(s: &Setup, ap: &Approach, seed: u64) -> Result<(Trim, Scene)> {
    let trimmed = trim(&s.airframe, ap.airspeed, -ap.glide).with_context(|| {
        format!(
            "the Aerosonde cannot trim at {} m/s on a {} deg path",
            ap.airspeed,
            ap.glide.to_degrees()
        )
    })?;
    Ok((trimmed, scene_of(s, seed)))
}

/// The runway scene of a run's seed.
fn scene_of(s: &Setup, seed: u64) -> Scene {
    runway_scene(
        &s.cam,
        &RunwayOptions::default(),
        &mut frame_rng(seed, 0),
        "",
    )
    .0
}

/// The loop's vision for a flight of `seed` from a start trimmed at `alpha_trim` (radians),
/// and the scene it looks at (the built-in world's; its record only, in FlightGear's).
fn vision_of(s: &Setup, alpha_trim: f64, seed: u64) -> (VisionNav, Scene) {
    let scene = scene_of(s, seed);
    let params = VisionParams {
        nav: RunwayNavParams {
            alpha_trim,
            ..s.vision.nav
        },
        ..s.vision
    };
    let rng = frame_rng(seed, 1);
    let nav = match &s.world {
        World::Builtin => VisionNav::new(params, s.cam, scene.clone(), rng),
        World::FlightGear(fg) => {
            let work = fg.work.join(format!("seed-{seed}"));
            let eye = FlightGearEye::new(fg.view.clone(), work, fg.runway.clone());
            let width = fg.runway.end.width_m;
            VisionNav::with_source(params, s.cam, scene.clone(), rng, Box::new(eye), width)
        }
    };
    (nav, scene)
}

/// One vision-guided flight: the flight, what vision did, the scene it looked at, wall seconds.
pub fn fly_once(
    s: &Setup,
    ap: &Approach,
    seed: u64,
    mut on_time: impl FnMut(f64),
) -> Result<(Flight, VisionStats, Scene, f64)> {
    let (mut model, start) = s.started(ap)?;
    let (mut nav, scene) = vision_of(s, start.alpha, seed);
    let wall = std::time::Instant::now();
    let estimator = |t: f64, st: &alight_sim::fixed_wing::State, va: f64| {
        on_time(t);
        nav.step(t, st, va)
    };
    let mut pilot = Cascade::from_start(&start, ap, s.guidance, s.gains, estimator);
    let flight = fly_in(model.as_mut(), ap, &mut pilot)?;
    Ok((flight, nav.stats, scene, wall.elapsed().as_secs_f64()))
}

/// [`fly_once`] watched: its camera recorded under `out/camera/` (every
/// [`crate::station::RECORD_EVERY`]-th frame, or all with `--record-camera` or `--gcs`), and with
/// `live.gcs` served to the ground station (paced, waiting for Engage, taking the operator's
/// controls). The station is returned to be dropped once the flight's files are written.
pub fn fly_watched(
    s: &Setup,
    ap: &Approach,
    seed: u64,
    live: &LiveArgs,
    out: &Path,
    on_time: impl FnMut(f64),
) -> Result<(Flight, VisionStats, Scene, f64, Option<Live>)> {
    let (mut model, start) = s.started(ap)?;
    let (nav, scene) = vision_of(s, start.alpha, seed);
    let hello = crate::station::hello_fixed_wing(s.cam.width, s.cam.height, ap);
    write_json(out, "station.json", &hello)?;
    let station = live.station.start(hello)?;
    let cascade = Cascade::from_start(&start, ap, s.guidance, s.gains, nav);
    let pace = live.pace(station.as_ref());
    let camera = CameraLog::create(out)?;
    let watch = Watch::new(station.as_ref().map(|l| &l.station), Some(camera), pace);
    let mut pilot = Watched::new(cascade, watch, live.every());
    pilot.wait_engage(&Tick {
        time_s: 0.0,
        state: start.state,
        airspeed_mps: ap.airspeed,
        estimate: None,
        command: start.controls,
        phase: Phase::Standby,
    });
    let wall = std::time::Instant::now();
    let flight = match fly_telling(model.as_mut(), ap, &mut pilot, on_time) {
        Ok(f) => f,
        Err(stopped) => {
            pilot
                .watch
                .finish(alight_sim::landing::Outcome::Aborted, stopped.at_s, out);
            return Err(kept(out, stopped, seed));
        }
    };
    let end_s = flight.log.last().map_or(0.0, |k| k.time_s);
    pilot.watch.finish(flight.outcome, end_s, out);
    let stats = *pilot.stats();
    Ok((flight, stats, scene, wall.elapsed().as_secs_f64(), station))
}

/// What made a fixed-wing flight's estimates: the vision loop in process, or `alight fly` over
/// MAVLink.
pub enum Vision {
    /// In process: what vision did.
    InProcess(VisionStats),
    /// Over the link: what it carried.
    Link(LinkStats),
}

impl Vision {
    /// The flight's summary: [`summary_of`], with the link's figures in `link` (and no vision
    /// counters, which are `alight fly`'s, in its log) for a flight over the link.
    pub fn summary(&self, f: &Flight, seed: u64, wall_s: f64) -> serde_json::Value {
        match self {
            Vision::InProcess(stats) => summary_of(f, stats, seed, wall_s),
            Vision::Link(link) => {
                let mut s = summary_of(f, &VisionStats::default(), seed, wall_s);
                s["vision"] = serde_json::Value::Null;
                s["link_max_lag_ms"] = json!(link.max_lag_ms);
                s["link_stale_ticks"] = json!(link.stale_ticks);
                s["link"] = json!(link);
                s
            }
        }
    }
}

/// Tells `on_time` the simulated time at each tick of the pilot it wraps (the progress bar).
struct Progress<'a, P: ?Sized, F> {
    pilot: &'a mut P,
    on_time: F,
}

/// Flies `ap` in `model` with `pilot`, telling `on_time` the simulated time at each tick.
/// A flight that stopped before its end, its log and a summary saying why written to `out`
/// (what was flown is never lost): the error to report, naming the log.
fn kept(out: &Path, stopped: alight_sim::landing::Stopped, seed: u64) -> anyhow::Error {
    let log = write_logs(out, &stopped.log);
    let why = format!("{:#}", anyhow::Error::new(stopped));
    let summary = json!({"outcome": "aborted", "error": why, "seed": seed});
    match log.and_then(|_| write_json(out, "summary.json", &summary)) {
        Ok(()) => anyhow!("{why} (its log so far: {})", out.join("log.csv").display()),
        Err(e) => e.context(why),
    }
}

fn fly_telling(
    model: &mut dyn Dynamics,
    ap: &Approach,
    pilot: &mut dyn Pilot,
    on_time: impl FnMut(f64),
) -> Result<Flight, alight_sim::landing::Stopped> {
    fly_in(model, ap, &mut Progress { pilot, on_time })
}

impl<P: Pilot + ?Sized, F: FnMut(f64)> Pilot for Progress<'_, P, F> {
    fn control(&mut self, tick: &ControlTick) -> PilotResult {
        (self.on_time)(tick.t);
        self.pilot.control(tick)
    }

    fn going_around(&self) -> bool {
        self.pilot.going_around()
    }

    fn flaring(&self) -> bool {
        self.pilot.flaring()
    }

    fn stopped(&self) -> bool {
        self.pilot.stopped()
    }
}

/// The `alight fly` beside a simulated autopilot: which autopilot, where its files go (with
/// [`FlyLogs::Keep`] its logs too), and the ground station it serves, if any.
pub struct Beside<'a> {
    /// The autopilot the simulated aircraft plays.
    pub autopilot: Autopilot,
    /// `alight fly`'s folder.
    pub dir: &'a Path,
    /// Its logs kept or not.
    pub logs: FlyLogs,
    /// Its ground station.
    pub station: Option<&'a crate::station::StationArgs>,
    /// Where a flight that stopped before its end keeps its log and summary (none for a
    /// campaign's runs, whose rows say why).
    pub stopped_out: Option<&'a Path>,
}

/// One flight closed over MAVLink: `alight fly --mode fixed-wing --control` beside the simulated
/// aircraft (see [`through_mavlink`]); the same scene, camera misalignment and sensor
/// noise as [`fly_once`].
pub fn fly_once_through(
    s: &Setup,
    ap: &Approach,
    seed: u64,
    beside: &Beside,
    on_time: impl FnMut(f64),
) -> Result<(Flight, LinkStats, Scene, f64)> {
    let (trimmed, scene) = trim_and_scene(s, ap, seed)?;
    let (start, trim_controls) =
        alight_sim::landing::start(&s.airframe, ap).context("the approach does not trim")?;
    let cam = LinkCamera {
        camera: s.cam,
        scene: scene.clone(),
        misalignment: s.vision.camera_misalignment,
        hz: s.vision.horizon_hz.max(s.vision.runway_hz),
        runway_width_m: RunwayParams::default().model.width_m,
        noise: (
            s.vision.gyro_noise,
            s.vision.airspeed_noise,
            s.vision.nav.velocity_sigma_mps,
        ),
    };
    let mut pilot = LinkPilot::start(
        beside.autopilot,
        ap,
        trim_controls,
        start.attitude.euler_angles().1,
        trimmed.alpha,
        s.gains,
        cam,
        frame_rng(seed, 1),
        beside.dir,
        beside.logs,
        beside.station,
    )?;
    let wall = std::time::Instant::now();
    let mut model = Aerosonde::new(&s.airframe);
    let flight = model.start(ap).map_err(anyhow::Error::new).and_then(|_| {
        fly_telling(&mut model, ap, &mut pilot, on_time).map_err(|stopped| {
            match beside.stopped_out {
                Some(out) => kept(out, stopped, seed),
                None => stopped.into(),
            }
        })
    });
    // the runtime is finished whatever the flight did, so that none is left behind
    let link = pilot.finish();
    let flight = flight?;
    Ok((flight, link?, scene, wall.elapsed().as_secs_f64()))
}

/// The summary of one flight (`summary.json`, a row of `runs.csv`).
pub fn summary_of(f: &Flight, stats: &VisionStats, seed: u64, wall_s: f64) -> serde_json::Value {
    let duration_s = f.log.last().map_or(0.0, |k| k.time_s);
    let td = f.touchdown;
    json!({
        "outcome": f.outcome,
        "touchdown_along_m": td.map(|t| t.along_m),
        "touchdown_lateral_m": td.map(|t| t.lateral_m),
        "sink_rate_mps": td.map(|t| t.sink_rate_mps),
        "bank_at_touchdown_deg": td.map(|t| t.bank_deg),
        "pitch_at_touchdown_deg": td.map(|t| t.pitch_deg),
        "heading_at_touchdown_deg": td.map(|t| t.heading_deg),
        "max_abs_bank_last_100m_deg": f.max_abs_bank_last_100m_deg,
        "duration_s": duration_s,
        "wall_s": wall_s,
        "real_time_factor": duration_s / wall_s.max(1e-9),
        "seed": seed,
        "vision": {
            "frames": stats.frames,
            "runway_fixes": stats.runway_fixes,
            "horizon_fixes": stats.horizon_fixes,
            "wind_estimate_ned_mps": stats.wind_ned,
            "runway_searches": stats.runway_searches,
            "band_frames": stats.band_frames,
            "band_misses": stats.band_misses,
            "horizon_restarts": stats.horizon_restarts,
            "wall_s": {
                "render": stats.render_s,
                "runway": stats.runway_s,
                "horizon": stats.horizon_s,
            },
        },
    })
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    let sc = read_scenario(&a.file)?;
    let seed = a.seed.or(sc.seed).unwrap_or(1);
    let named = |e: anyhow::Error| match &a.file {
        Some(p) => e.context(p.display().to_string()),
        None => e,
    };
    check_live(a)?;
    if let (true, Some(addr)) = (a.through_mavlink, a.live.station.gcs) {
        eprintln!("alight: alight fly serves the ground station at http://{addr}/");
    }
    if a.scenario == Kind::Vtol {
        if a.dynamics != DynamicsArg::Builtin {
            bail!("--dynamics jsbsim: for the fixed-wing scenario");
        }
        if a.run.is_some() {
            bail!("--run: re-flying one campaign run is for the fixed-wing scenario");
        }
        let vision = match a.through_mavlink {
            true => vtol::Vision::Link(a.autopilot.into()),
            false => vtol::Vision::InProcess,
        };
        let plan = vtol::Plan {
            seed,
            runs: a.runs,
            jobs: a.jobs,
            vision,
            needs: &a.need,
            live: &a.live,
            out: &a.out,
        };
        return vtol::run(&sc.vtol, &plan).map_err(named);
    }
    let through = a.through_mavlink.then_some(Autopilot::from(a.autopilot));
    // over the link the outer loops are alight fly's, with its own (default) gains
    if through.is_some()
        && (sc.autopilot.guidance != Guidance::Scheduled || sc.autopilot.gains != Gains::default())
    {
        return Err(named(anyhow::anyhow!(
            "--through-mavlink: the outer loops are alight fly's, with its default gains and scheduled guidance; the scenario's [autopilot] would apply to the inner loops only"
        )));
    }
    if a.dynamics != DynamicsArg::Builtin && through.is_some() {
        bail!(
            "--dynamics jsbsim: over the link the simulated autopilot flies the built-in Aerosonde"
        );
    }
    if a.world != crate::world_arg::WorldArg::Builtin && through.is_some() {
        bail!("--world flightgear: over the link the camera is the built-in renderer's");
    }
    let (setup, ap) = setup_of(&sc, seed, |cam| {
        let world = a.world(cam)?;
        Ok((a.model(&world)?, world))
    })
    .map_err(named)?;
    create_out(&a.out)?;
    if let Some(n) = a.runs {
        return campaign::run(
            &setup,
            &ap,
            &campaign::Plan {
                seed,
                runs: n,
                jobs: a.jobs,
                needs: &a.need,
                out: &a.out,
            },
            through,
        );
    }
    let (ap, setup, seed) = match a.run {
        Some(k) => campaign::draw(&setup, &ap, seed, k),
        None => (ap, setup, seed),
    };
    fly_one(a, &setup, &ap, seed, through)
}

/// Refuses live options that do not go together.
fn check_live(a: &SimulateArgs) -> Result<()> {
    let watched = a.live.station.gcs.is_some() || a.live.record_camera;
    if watched && a.runs.is_some() {
        bail!("--gcs and --record-camera: for one flight (not a campaign, --runs)");
    }
    if a.live.record_camera && a.through_mavlink {
        bail!("--record-camera: over the link the camera is alight fly's, which records its detections in its --log");
    }
    if !(a.live.speed.is_finite() && a.live.speed >= 0.0) {
        bail!(
            "--speed {}: must be 0 (as fast as it goes) or more",
            a.live.speed
        );
    }
    Ok(())
}

/// The fixed wing's setup and approach from the scenario file, drawn from `seed`.
fn setup_of(
    sc: &Scenario,
    seed: u64,
    world_of: impl FnOnce(&Camera) -> Result<(Model, World)>,
) -> Result<(Setup, Approach)> {
    check_finite("autopilot.gains", &sc.autopilot.gains)?;
    let ap = approach_of(&sc.approach, seed)?;
    let v = &sc.vision;
    if !(v.velocity_sigma_mps.is_finite() && v.velocity_sigma_mps >= 0.0) {
        bail!(
            "scenario vision.velocity_sigma_mps = {}: must be 0 (none) or more",
            v.velocity_sigma_mps
        );
    }
    let cam = Camera::from_hfov(v.width, v.height, v.hfov_deg).context("scenario vision")?;
    let (model, world) = world_of(&cam)?;
    let setup = Setup {
        cam,
        airframe: Airframe::aerosonde(),
        model,
        world,
        guidance: sc.autopilot.guidance,
        gains: sc.autopilot.gains,
        vision: VisionParams {
            runway_hz: v.runway_hz,
            horizon_hz: v.horizon_hz,
            latency_s: v.latency_s,
            band_frames: v.band_frames,
            nav: RunwayNavParams {
                velocity_sigma_mps: v.velocity_sigma_mps,
                ..RunwayNavParams::default()
            },
            ..VisionParams::default()
        },
    };
    Ok((setup, ap))
}

/// Flies one fixed-wing landing from `seed` (in this process, or with `through` an autopilot
/// over MAVLink) and writes its folder: logs, summary, report.
fn fly_one(
    a: &SimulateArgs,
    setup: &Setup,
    ap: &Approach,
    seed: u64,
    through: Option<Autopilot>,
) -> Result<()> {
    let bar = crate::progress::flight_bar("simulate", ap.max_time_s);
    let on_time = |t: f64| bar.set_position(t as u64);
    let mut station = None;
    let (flight, vision, _, wall_s) = match through {
        None => {
            let (flight, stats, scene, wall_s, live) =
                fly_watched(setup, ap, seed, &a.live, &a.out, on_time)?;
            station = live;
            (flight, Vision::InProcess(stats), scene, wall_s)
        }
        Some(autopilot) => {
            let dir = a.out.join("link");
            let beside = Beside {
                autopilot,
                dir: &dir,
                logs: FlyLogs::Keep,
                station: Some(&a.live.station),
                stopped_out: Some(&a.out),
            };
            let (flight, link, scene, wall_s) =
                fly_once_through(setup, ap, seed, &beside, on_time)?;
            (flight, Vision::Link(link), scene, wall_s)
        }
    };
    bar.finish_and_clear();
    write_logs(&a.out, &flight.log)?;
    let duration_s = flight.log.last().map_or(0.0, |k| k.time_s);
    let mut summary = vision.summary(&flight, seed, wall_s);
    summary["guidance"] = json!(setup.guidance);
    write_json(&a.out, "summary.json", &summary)?;
    let hello = crate::station::hello_fixed_wing(setup.cam.width, setup.cam.height, ap);
    let ticks = flight.log.iter().map(crate::station::tick_json);
    let title = "alight simulate: vision-guided landing";
    let fields = &report::summary_fields(report::FIXED_WING_TOUCHDOWN, report::FIXED_WING_VISION);
    report::write_html(&a.out, title, &hello, &summary, fields, ticks)?;
    drop(station);
    print_summary(&flight, duration_s, wall_s, &a.out)
}

fn print_summary(f: &Flight, duration_s: f64, wall_s: f64, out: &Path) -> Result<()> {
    let mut o = std::io::stdout().lock();
    match f.touchdown {
        Some(td) => writeln!(
            o,
            "{:?}: touchdown {:.0} m past the threshold, {:.1} m {} of the centreline, sink {:.2} m/s, bank {:.1} deg; max bank over the last 100 m {:.1} deg",
            f.outcome,
            td.along_m,
            td.lateral_m.abs(),
            if td.lateral_m >= 0.0 { "right" } else { "left" },
            td.sink_rate_mps,
            td.bank_deg,
            f.max_abs_bank_last_100m_deg
        )?,
        None => writeln!(o, "{:?}: no touchdown", f.outcome)?,
    }
    drop(o);
    crate::progress::print_times(duration_s, wall_s, out)?;
    Ok(())
}

fn write_logs(out: &Path, log: &[Tick]) -> Result<()> {
    let (mut csv, mut jl) = log_writers(out)?;
    writeln!(
        csv,
        "time_s,x_m,y_m,height_m,roll_deg,pitch_deg,yaw_deg,airspeed_mps,est_distance_m,est_lateral_m,est_height_m,est_roll_deg,est_pitch_deg,est_heading_deg,elevator_deg,aileron_deg,rudder_deg,throttle"
    )?;
    for k in log {
        let (r, p, y) = k.state.attitude.euler_angles();
        let pos = k.state.position;
        let c = k.command;
        let e = k.estimate;
        let f = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
        writeln!(
            csv,
            "{:.3},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4},{:.3},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4}",
            k.time_s,
            pos.x,
            pos.y,
            -pos.z,
            r.to_degrees(),
            p.to_degrees(),
            y.to_degrees(),
            k.airspeed_mps,
            f(e.map(|e| e.distance_m)),
            f(e.map(|e| e.lateral_m)),
            f(e.map(|e| e.height_m)),
            f(e.map(|e| e.bank.to_degrees())),
            f(e.map(|e| e.pitch.to_degrees())),
            f(e.map(|e| e.heading.to_degrees())),
            c.elevator.to_degrees(),
            c.aileron.to_degrees(),
            c.rudder.to_degrees(),
            c.throttle
        )?;
        let rec = crate::station::tick_json(k);
        writeln!(jl, "{}", serde_json::to_string(&rec)?)?;
    }
    csv.flush()?;
    jl.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_sim::landing::{Phase, Stopped};

    #[test]
    fn a_flight_that_stopped_keeps_its_log_and_says_why_in_one_line() {
        let ap = Approach::default();
        let (state, command) =
            alight_sim::landing::start(&alight_sim::fixed_wing::Airframe::aerosonde(), &ap)
                .expect("trims");
        let log: Vec<Tick> = (1..=3)
            .map(|i| Tick {
                time_s: i as f64 * 0.02,
                state,
                airspeed_mps: ap.airspeed,
                estimate: None,
                command,
                phase: Phase::Search,
            })
            .collect();
        let out = std::env::temp_dir().join(format!("alight-kept-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let stopped = Stopped {
            error: alight_sim::SimError::Link {
                reason: "the camera's frames stopped at frame 20".into(),
            },
            at_s: 0.06,
            log,
        };
        let e = kept(&out, stopped, 4).to_string();
        assert!(!e.contains('\n'), "{e}");
        assert!(
            e.starts_with("the flight stopped at 0.06 s: the link: the camera's frames stopped"),
            "{e}"
        );
        assert!(
            e.contains(&out.join("log.csv").display().to_string()),
            "{e}"
        );
        let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 3, "a header and the three ticks");
        assert!(csv.lines().nth(3).unwrap().starts_with("0.060,"));
        let jsonl = std::fs::read_to_string(out.join("log.jsonl")).unwrap();
        assert_eq!(jsonl.lines().count(), 3);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["outcome"], "aborted");
        assert_eq!(summary["seed"], 4);
        assert!(summary["error"]
            .as_str()
            .unwrap()
            .contains("frames stopped"));
        std::fs::remove_dir_all(&out).unwrap();
    }
}
