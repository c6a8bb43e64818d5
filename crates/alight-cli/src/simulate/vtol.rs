//! `alight simulate --scenario vtol`: the quadrotor's landing on the T in closed loop, one flight
//! (log, summary, report) or a Monte Carlo campaign (`--runs N`).

use super::through_mavlink::{FlyLogs, LinkStats, LinkVision};
use crate::station::{CameraLog, Live, LiveArgs, VtolWatched, Watch};
use alight_control::hover::{HoverGains, LandingParams};
use alight_geometry::target::Marker;
use alight_link::landing_target::Autopilot;
use alight_sim::landing::Outcome;
use alight_sim::scenario::frame_rng;
use alight_sim::vtol::{
    fly_vtol, fly_vtol_with, vtol_camera, DetectorVision, VtolFlight, VtolScenario,
};
use anyhow::{bail, Result};
use rand::Rng;
use serde::Deserialize;
use serde_json::{json, Value};
use std::io::Write;
use std::path::Path;

/// The `[vtol]` table of a scenario file: every key optional.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VtolFile {
    start_height_m: f64,
    wind_ned_mps: [f64; 3],
    turbulence: String,
    camera_hz: f64,
    latency_s: f64,
    control_hz: f64,
    attitude_error_deg: f64,
    max_time_s: f64,
    landing: LandingParams,
    gains: HoverGains,
}

impl Default for VtolFile {
    fn default() -> Self {
        let v = VtolScenario::default();
        VtolFile {
            start_height_m: v.start_height_m,
            wind_ned_mps: [v.wind_ned.x, v.wind_ned.y, v.wind_ned.z],
            turbulence: "light".to_string(),
            camera_hz: v.camera_hz,
            latency_s: v.latency_s,
            control_hz: v.control_hz,
            attitude_error_deg: v.attitude_error_deg,
            max_time_s: v.max_time_s,
            landing: v.landing,
            gains: v.gains,
        }
    }
}

/// Where a flight's fixes of the T come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vision {
    /// The target detector in this process.
    InProcess,
    /// `alight fly` over a loopback MAVLink link, the simulated vehicle playing this autopilot.
    Link(Autopilot),
}

/// One flight, its fixes from `vision`; a link flight's files (camera, `alight fly`'s stderr and,
/// with [`FlyLogs::Keep`] its logs) go to `dir`.
fn fly_one(
    sc: &VtolScenario,
    seed: u64,
    vision: Vision,
    dir: &Path,
    logs: FlyLogs,
    station: Option<&crate::station::StationArgs>,
    on_time: impl FnMut(f64),
) -> Result<(VtolFlight, Option<LinkStats>)> {
    match vision {
        Vision::InProcess => Ok((fly_vtol(sc, seed, on_time)?, None)),
        Vision::Link(autopilot) => {
            let mut link = LinkVision::start(autopilot, sc, dir, logs, station)?;
            let flight = fly_vtol_with(sc, seed, &mut link, None, on_time);
            // the runtime is finished whatever the flight did, so that none is left behind
            let stats = link.finish();
            Ok((flight?, Some(stats?)))
        }
    }
}

/// What the page is told about a VTOL flight: its camera.
fn hello_vtol() -> Value {
    let cam = vtol_camera();
    json!({
        "what": "VTOL landing on the T (simulation)",
        "vehicle": "vtol",
        "camera": [cam.width, cam.height],
    })
}

/// One flight in process, watched: its camera recorded under `out/camera/`, and with
/// `live.gcs` served to the ground station. The station is returned to be dropped once the
/// flight's files are written, with the wall seconds spent waiting for Engage.
fn fly_watched(
    sc: &VtolScenario,
    seed: u64,
    live: &LiveArgs,
    out: &Path,
    on_time: impl FnMut(f64),
) -> Result<(VtolFlight, Option<Live>, f64)> {
    let cam = vtol_camera();
    let hello = hello_vtol();
    crate::output::write_json(out, "station.json", &hello)?;
    let station = live.station.start(hello)?;
    let pace = live.pace(station.as_ref());
    let watch = Watch::new(
        station.as_ref().map(|l| &l.station),
        Some(CameraLog::create(out)?),
        pace,
    );
    let axis_m = 0.5 * Marker::default_t().extent_m();
    let mut watched = VtolWatched::new(watch, cam, axis_m, live.every());
    let waiting = std::time::Instant::now();
    watched.wait_engage();
    let waited_s = waiting.elapsed().as_secs_f64();
    let mut vision = DetectorVision::new(sc)?;
    let flight = fly_vtol_with(sc, seed, &mut vision, Some(&mut watched), on_time)?;
    let end_s = flight.log.last().map_or(0.0, |k| k.time_s);
    watched.watch.finish(flight.outcome, end_s, out);
    Ok((flight, station, waited_s))
}

/// A landing within this of the T's centre counts as on target, metres: the default T is a metre
/// across, so the vehicle's centre is over the marker.
const ON_TARGET_M: f64 = 0.3;

fn scenario_of(f: &VtolFile) -> Result<VtolScenario> {
    let turbulence = super::turbulence_of(&f.turbulence, "vtol")?;
    super::check_finite("vtol.landing", &f.landing)?;
    super::check_finite("vtol.gains", &f.gains)?;
    for (name, v) in [
        ("start_height_m", f.start_height_m),
        ("camera_hz", f.camera_hz),
        ("control_hz", f.control_hz),
        ("max_time_s", f.max_time_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("scenario vtol.{name} = {v}: must be above 0");
        }
    }
    let not_negative = |v: f64| v.is_finite() && v >= 0.0;
    if !(not_negative(f.latency_s)
        && not_negative(f.attitude_error_deg)
        && f.wind_ned_mps.iter().all(|v| v.is_finite()))
    {
        bail!("scenario vtol: latency, attitude error and wind must be finite (and not negative)");
    }
    Ok(VtolScenario {
        start_height_m: f.start_height_m,
        wind_ned: nalgebra::Vector3::from(f.wind_ned_mps),
        turbulence,
        camera_hz: f.camera_hz,
        latency_s: f.latency_s,
        control_hz: f.control_hz,
        attitude_error_deg: f.attitude_error_deg,
        max_time_s: f.max_time_s,
        landing: f.landing,
        gains: f.gains,
    })
}

/// The summary of one VTOL flight (`summary.json`, a row of `runs.csv`).
fn summary_of(f: &VtolFlight, seed: u64, wall_s: f64) -> Value {
    let duration_s = f.log.last().map_or(0.0, |k| k.time_s);
    let td = f.touchdown;
    json!({
        "scenario": "vtol",
        "outcome": f.outcome,
        "touchdown_error_m": td.map(|t| t.error_m),
        "touchdown_north_m": td.map(|t| t.north_m),
        "touchdown_east_m": td.map(|t| t.east_m),
        "descent_rate_mps": td.map(|t| t.descent_mps),
        "horizontal_speed_mps": td.map(|t| t.horizontal_mps),
        "tilt_at_touchdown_deg": td.map(|t| t.tilt_deg),
        "duration_s": duration_s,
        "wall_s": wall_s,
        "real_time_factor": duration_s / wall_s.max(1e-9),
        "seed": seed,
        "vision": f.vision,
    })
}

/// What to fly: one flight or a campaign, and where its files go.
pub struct Plan<'a> {
    /// The seed.
    pub seed: u64,
    /// A campaign of this many runs, or one flight.
    pub runs: Option<usize>,
    /// A campaign's parallel jobs.
    pub jobs: Option<usize>,
    /// Where the fixes come from.
    pub vision: Vision,
    /// A campaign's bars.
    pub needs: &'a [crate::need::Need],
    /// One flight's ground station and camera log.
    pub live: &'a LiveArgs,
    /// The output folder.
    pub out: &'a Path,
}

/// One flight or a campaign, as `plan.runs` says.
pub fn run(file: &VtolFile, plan: &Plan) -> Result<()> {
    let Plan {
        seed,
        runs,
        jobs,
        vision,
        needs,
        live,
        out,
    } = *plan;
    let sc = scenario_of(file)?;
    crate::output::create_out(out)?;
    if let Some(n) = runs {
        return campaign(&sc, seed, n, jobs, vision, needs, out);
    }
    let bar = crate::progress::flight_bar("simulate vtol", sc.max_time_s);
    let wall = std::time::Instant::now();
    let on_time = |t: f64| bar.set_position(t as u64);
    let mut station = None;
    // the wait for the operator's Engage is not flight time
    let mut waited_s = 0.0;
    let (flight, link) = if vision == Vision::InProcess {
        let (flight, s, w) = fly_watched(&sc, seed, live, out, on_time)?;
        (station, waited_s) = (s, w);
        (flight, None)
    } else {
        let dir = out.join("link");
        let station = Some(&live.station);
        fly_one(&sc, seed, vision, &dir, FlyLogs::Keep, station, on_time)?
    };
    let wall_s = wall.elapsed().as_secs_f64() - waited_s;
    bar.finish_and_clear();
    write_logs(out, &flight)?;
    let mut summary = summary_of(&flight, seed, wall_s);
    if let Some(link) = link {
        summary["link"] = json!(link);
    }
    crate::output::write_json(out, "summary.json", &summary)?;
    let ticks = flight.log.iter().map(crate::station::vtol_tick_json);
    let title = "alight simulate: the VTOL's landing on the T";
    let fields =
        &crate::report::summary_fields(crate::report::VTOL_TOUCHDOWN, crate::report::VTOL_VISION);
    crate::report::write_html(out, title, &hello_vtol(), &summary, fields, ticks)?;
    drop(station);
    let mut o = std::io::stdout().lock();
    match flight.touchdown {
        Some(td) => writeln!(
            o,
            "{:?}: touchdown {:.3} m from the T's centre ({:.3} m north, {:.3} m east), descending {:.2} m/s, tilt {:.1} deg",
            flight.outcome, td.error_m, td.north_m, td.east_m, td.descent_mps, td.tilt_deg
        )?,
        None => writeln!(o, "{:?}: no touchdown", flight.outcome)?,
    }
    let duration_s = flight.log.last().map_or(0.0, |k| k.time_s);
    drop(o);
    crate::progress::print_times(duration_s, wall_s, out)?;
    Ok(())
}

fn write_logs(out: &Path, f: &VtolFlight) -> Result<()> {
    let (mut csv, mut jl) = crate::output::log_writers(out)?;
    writeln!(
        csv,
        "time_s,phase,north_m,east_m,height_m,roll_deg,pitch_deg,yaw_deg,est_north_m,est_east_m,est_height_m,est_vn_mps,est_ve_mps,est_vd_mps,fix_age_s,rotor1,rotor2,rotor3,rotor4"
    )?;
    for k in &f.log {
        let (r, p, y) = k.state.attitude.euler_angles();
        let (t, e, v, c) = (k.truth_rel, k.estimate_rel, k.estimate_vel, k.command);
        let phase = serde_json::to_value(k.phase)?;
        let phase = phase.as_str().unwrap_or("");
        let age = k.fix_age_s.map_or(String::new(), |a| format!("{a:.3}"));
        writeln!(
            csv,
            "{:.3},{phase},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{age},{:.1},{:.1},{:.1},{:.1}",
            k.time_s,
            t.x,
            t.y,
            -t.z,
            r.to_degrees(),
            p.to_degrees(),
            y.to_degrees(),
            e.x,
            e.y,
            -e.z,
            v.x,
            v.y,
            v.z,
            c[0],
            c[1],
            c[2],
            c[3]
        )?;
        let rec = crate::station::vtol_tick_json(k);
        writeln!(jl, "{}", serde_json::to_string(&rec)?)?;
    }
    csv.flush()?;
    jl.flush()?;
    Ok(())
}

/// Run `i` of a campaign from `seed`: a wind of up to 5 m/s from anywhere; the pad, the T's
/// place and heading, the turbulence and the attitude errors from the run's own seed. Its row of
/// `runs.csv`, or over a link that failed, the failure's row.
fn campaign_run(
    base: &VtolScenario,
    seed: u64,
    i: usize,
    vision: Vision,
    out: &Path,
    gate: &super::campaign::LoadGate,
) -> Result<Value> {
    let run_seed = seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
    let mut rng = frame_rng(run_seed, u64::MAX);
    let speed = rng.random_range(0.0..=5.0);
    let from = rng.random_range(0.0..std::f64::consts::TAU);
    let sc = VtolScenario {
        wind_ned: nalgebra::Vector3::new(speed * from.cos(), speed * from.sin(), 0.0),
        ..base.clone()
    };
    let t0 = std::time::Instant::now();
    let dir = out.join("link").join(format!("run-{i}"));
    let (flown, again) =
        gate.fly(|| fly_one(&sc, run_seed, vision, &dir, FlyLogs::Skip, None, |_| {}));
    let (f, link) = match flown {
        Ok(flown) => flown,
        Err(e) if vision != Vision::InProcess => {
            let mut row = super::campaign::link_error_row(i, run_seed, &e);
            row["reflown_for_load"] = json!(again);
            return Ok(row);
        }
        Err(e) => return Err(e),
    };
    let mut s = summary_of(&f, run_seed, t0.elapsed().as_secs_f64());
    if let Some(link) = link {
        s["link_latency_ms"] = json!(link.median_latency_ms);
        s["link_max_lag_ms"] = json!(link.max_lag_ms);
        s["link"] = json!(link);
    }
    s["run"] = json!(i);
    s["reflown_for_load"] = json!(again);
    s["wind_mps"] = json!(speed);
    Ok(s)
}

/// The link's figures over a campaign's `rows`: the autopilot, the median of the runs' median
/// latencies and the largest lag, milliseconds.
fn link_summary(rows: &[Value], autopilot: Autopilot) -> Value {
    let mut latency: Vec<f64> = rows
        .iter()
        .filter_map(|r| r["link_latency_ms"].as_f64())
        .collect();
    let lag = rows
        .iter()
        .filter_map(|r| r["link_max_lag_ms"].as_f64())
        .fold(0.0, f64::max);
    json!({
        "autopilot": format!("{autopilot:?}").to_lowercase(),
        "median_latency_ms": alight_geometry::stats::median(&mut latency),
        "max_lag_ms": lag,
    })
}

/// The columns of a VTOL campaign's `runs.csv`.
const RUN_COLUMNS: &[&str] = &[
    "run",
    "seed",
    "outcome",
    "touchdown_error_m",
    "touchdown_north_m",
    "touchdown_east_m",
    "descent_rate_mps",
    "horizontal_speed_mps",
    "tilt_at_touchdown_deg",
    "duration_s",
    "wall_s",
    "wind_mps",
    "link_latency_ms",
    "link_max_lag_ms",
];

fn campaign(
    base: &VtolScenario,
    seed: u64,
    runs: usize,
    jobs: Option<usize>,
    vision: Vision,
    needs: &[crate::need::Need],
    out: &Path,
) -> Result<()> {
    let bar = crate::progress::runs_bar(runs);
    let wall = std::time::Instant::now();
    let gate = super::campaign::LoadGate::default();
    let one = |i: usize| -> Result<Value> {
        let row = campaign_run(base, seed, i, vision, out, &gate);
        bar.inc(1);
        row
    };
    let results = super::campaign::map_runs(runs, jobs, vision != Vision::InProcess, one)?;
    bar.finish_and_clear();
    let rows: Vec<Value> = results.into_iter().collect::<Result<_>>()?;
    let wall_s = wall.elapsed().as_secs_f64();
    crate::output::write_csv(out, &rows, RUN_COLUMNS)?;
    let count = |o: Outcome| super::campaign::count(&rows, o);
    let mut errors: Vec<f64> = rows
        .iter()
        .filter(|r| r["outcome"] == "landed")
        .filter_map(|r| r["touchdown_error_m"].as_f64())
        .collect();
    errors.sort_by(f64::total_cmp);
    let on_target = errors.iter().filter(|&&e| e <= ON_TARGET_M).count();
    let pick = |q: f64| {
        errors
            .get(((errors.len() as f64 * q) as usize).min(errors.len().saturating_sub(1)))
            .copied()
    };
    let (mean, std) = crate::stats::mean_std(&errors);
    let campaign = json!({
        "scenario": "vtol",
        "runs": runs,
        "seed": seed,
        "outcomes": super::campaign::outcomes(&rows),
        "reflown_for_load": super::campaign::reflown(&rows),
        "landed_within_0_3_m": on_target,
        "landed_within_0_3_m_rate": on_target as f64 / runs.max(1) as f64,
        "crashes": count(Outcome::Crash),
        "dispersion": {
            "touchdown_error_m": {"mean": mean, "std": std, "median": pick(0.5), "p95": pick(0.95), "max": errors.last()},
        },
        "wall_s": wall_s,
    });
    let mut campaign = campaign;
    if let Vision::Link(autopilot) = vision {
        campaign["link"] = link_summary(&rows, autopilot);
    }
    let outcomes = [
        (
            "landed",
            count(Outcome::Landed),
            format!("({on_target} within {ON_TARGET_M} m of the T's centre)"),
        ),
        (
            "not landed",
            count(Outcome::GoAround),
            "(out of time, searching)".to_string(),
        ),
        ("crash", count(Outcome::Crash), String::new()),
    ];
    let spread = format!(
        "mean {mean:.3} +- {std:.3} m, median {:.3} m, 95% {:.3} m",
        pick(0.5).unwrap_or(f64::NAN),
        pick(0.95).unwrap_or(f64::NAN)
    );
    let title = format!("{runs} VTOL runs in {wall_s:.1} s");
    super::campaign::conclude(
        out,
        &campaign,
        &rows,
        &title,
        &outcomes,
        ("error", spread),
        needs,
    )
}
