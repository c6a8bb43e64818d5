//! `alight simulate --runs N --jobs J`: a Monte Carlo campaign of vision-guided landings. Each
//! run draws its start offsets, crosswind, turbulence, camera misalignment and scene from the
//! campaign's seed and its index (reproducible, whatever the number of jobs); the runs go in
//! parallel (rayon).

use super::through_mavlink::FlyLogs;
use super::{fly_once, fly_once_through, summary_of, Beside, Setup, Vision};
use crate::output::write_csv;
use crate::progress::runs_bar;
use crate::stats::mean_std;
use alight_link::landing_target::Autopilot;
use alight_sim::landing::{Approach, Outcome};
use anyhow::{Context, Result};
use rand::Rng;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::io::Write;
use std::path::Path;

/// A landing good enough to count: within `lateral_m` of the centreline, `along_m` past the
/// threshold, a sink rate up to `sink_mps` and a bank within `bank_deg` over the last 100 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Off the centreline, metres.
    pub lateral_m: f64,
    /// Past the threshold, metres.
    pub along_m: (f64, f64),
    /// Sink rate at touchdown, m/s.
    pub sink_mps: f64,
    /// Bank over the last 100 m, degrees.
    pub bank_deg: f64,
}

impl Limits {
    /// A small UAV's: 3 m, 100-400 m, 1.5 m/s, 5 deg.
    pub const UAV: Limits = Limits {
        lateral_m: 3.0,
        along_m: (100.0, 400.0),
        sink_mps: 1.5,
        bank_deg: 5.0,
    };

    /// A Cessna 172's: 5 m of a 45 m runway's centreline, 100-600 m past the threshold (its
    /// landing distance over a 50 ft obstacle is about 400 m), a firm 2 m/s sink (its gear's
    /// limit is FAR 23's 3 m/s), 5 deg.
    pub const C172: Limits = Limits {
        lateral_m: 5.0,
        along_m: (100.0, 600.0),
        sink_mps: 2.0,
        bank_deg: 5.0,
    };

    fn admit(&self, s: &Value) -> bool {
        let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
        s["outcome"] == "landed"
            && f("touchdown_lateral_m").abs() <= self.lateral_m
            && (self.along_m.0..=self.along_m.1).contains(&f("touchdown_along_m"))
            && f("sink_rate_mps") <= self.sink_mps
            && f("max_abs_bank_last_100m_deg") <= self.bank_deg
    }
}

impl std::fmt::Display for Limits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} m, {}-{} m, {} m/s, {} deg",
            self.lateral_m, self.along_m.0, self.along_m.1, self.sink_mps, self.bank_deg
        )
    }
}

/// Runs of outcome `o`.
pub fn count(rows: &[Value], o: Outcome) -> usize {
    let name = serde_json::to_value(o).unwrap_or(Value::Null);
    rows.iter().filter(|r| r["outcome"] == name).count()
}

/// The outcome counts of `campaign.json`; `error`: runs over the link that could not be flown
/// (see [`link_error_row`]).
pub fn outcomes(rows: &[Value]) -> Value {
    json!({
        "landed": count(rows, Outcome::Landed),
        "go_around": count(rows, Outcome::GoAround),
        "crash": count(rows, Outcome::Crash),
        "error": link_errors(rows).0,
    })
}

/// The row of a run over the link that could not be flown (`alight fly` gone, the machine too
/// busy to keep real time): no landing to judge, so not one of the outcomes, and not within any
/// limit; the campaign goes on.
pub fn link_error_row(i: usize, seed: u64, e: &anyhow::Error) -> Value {
    json!({"run": i, "seed": seed, "outcome": "error", "error": format!("{e:#}")})
}

/// How many times a run over the link is flown again when the machine was too busy to keep
/// real time ([`alight_sim::SimError::BehindRealTime`]): the run's draw is the same, and its
/// flight is not to blame; a run that falls behind this many times more is a row of
/// [`link_error_row`].
pub const REFLIGHTS_FOR_LOAD: usize = 2;

/// The campaign's runs in real time share the machine: each flies holding a share of the gate,
/// and a run flown again for the load holds it alone, so that it waits for the runs in the air
/// to end and no new one starts beside it (the machine it failed on, less the load).
#[derive(Default)]
pub struct LoadGate(std::sync::RwLock<()>);

impl LoadGate {
    /// Flies `flight` (with the others), and again alone, up to [`REFLIGHTS_FOR_LOAD`] times,
    /// while it fails by falling behind real time; the result and how many times it was flown
    /// again.
    pub fn fly<T>(&self, mut flight: impl FnMut() -> Result<T>) -> (Result<T>, usize) {
        let mut again = 0;
        loop {
            let r = if again == 0 {
                let _shared = self.0.read().unwrap_or_else(|p| p.into_inner());
                flight()
            } else {
                let _alone = self.0.write().unwrap_or_else(|p| p.into_inner());
                flight()
            };
            let behind = r.as_ref().err().is_some_and(|e| {
                e.chain().any(|c| {
                    matches!(
                        c.downcast_ref::<alight_sim::SimError>(),
                        Some(alight_sim::SimError::BehindRealTime { .. })
                    )
                })
            });
            if !behind || again == REFLIGHTS_FOR_LOAD {
                return (r, again);
            }
            again += 1;
        }
    }
}

/// How many times the runs of a campaign were flown again for the machine's load.
pub fn reflown(rows: &[Value]) -> u64 {
    rows.iter()
        .filter_map(|r| r["reflown_for_load"].as_u64())
        .sum()
}

/// How many runs could not be flown, and the first one's error.
pub fn link_errors(rows: &[Value]) -> (usize, Option<String>) {
    let errors: Vec<&Value> = rows.iter().filter(|r| r["outcome"] == "error").collect();
    let first = errors
        .first()
        .map(|r| format!("run {}: {}", r["run"], r["error"].as_str().unwrap_or("")));
    (errors.len(), first)
}

/// The line a campaign prints for runs that could not be flown, when there were some.
pub fn say_link_errors(o: &mut impl Write, rows: &[Value]) -> Result<()> {
    if let (n @ 1.., Some(first)) = link_errors(rows) {
        writeln!(o, "  not flown    {n:>4}  ({first})")?;
    }
    if let n @ 1.. = reflown(rows) {
        writeln!(
            o,
            "  flown again  {n:>4}  (the machine fell behind real time; the same draw)"
        )?;
    }
    Ok(())
}

/// Runs `one(i)` for `i` in `0..runs` on `jobs` workers (default: one a core, two a core for
/// runs in real time), the results in run order. Runs in simulated time go to a rayon pool. Runs
/// in real time (over a MAVLink link) each get a thread of their own: in a rayon pool a worker
/// waiting on the renderer's parallel loop may take up a whole other run meanwhile and fall
/// behind real time by as long; and such a run keeps a core a third to a half busy (the
/// simulation's renders and `alight fly` together), which leaves room for the rest of the
/// machine at two a core.
pub fn map_runs(
    runs: usize,
    jobs: Option<usize>,
    real_time: bool,
    one: impl Fn(usize) -> Result<Value> + Sync,
) -> Result<Vec<Result<Value>>> {
    if !real_time {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.unwrap_or(0))
            .build()
            .context("--jobs")?;
        return Ok(pool.install(|| (0..runs).into_par_iter().map(&one).collect()));
    }
    let jobs = jobs.unwrap_or(2 * rayon::current_num_threads()).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, Result<Value>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if i >= runs {
                            return done;
                        }
                        done.push((i, one(i)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| {
                w.join().unwrap_or_else(|_| {
                    vec![(runs, Err(anyhow::anyhow!("a campaign worker panicked")))]
                })
            })
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    Ok(results.into_iter().map(|(_, r)| r).collect())
}

/// Run `i` of a campaign of `seed`: its approach (start offsets, crosswind, turbulence seed),
/// its setup (the camera misalignment, up to 0.5 deg about each body axis) and its seed.
pub fn draw(setup: &Setup, base: &Approach, seed: u64, i: usize) -> (Approach, Setup, u64) {
    let (ap, mut rng) = alight_sim::landing::campaign_draw(base, seed, i);
    let mis: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.5f64..=0.5).to_radians());
    let mut setup = setup.clone();
    setup.vision.camera_misalignment = mis;
    (ap, setup, ap.seed)
}

/// A campaign's plan: how many runs from which seed, on how many jobs, the bars on its summary
/// and where its files go.
pub struct Plan<'a> {
    /// The campaign's seed.
    pub seed: u64,
    /// Runs.
    pub runs: usize,
    /// Parallel jobs (default: see [`map_runs`]).
    pub jobs: Option<usize>,
    /// `--need` bars on `campaign.json`.
    pub needs: &'a [crate::need::Need],
    /// The output folder.
    pub out: &'a Path,
}

/// The columns of a fixed-wing campaign's `runs.csv`.
const RUN_COLUMNS: &[&str] = &[
    "run",
    "seed",
    "outcome",
    "touchdown_along_m",
    "touchdown_lateral_m",
    "sink_rate_mps",
    "bank_at_touchdown_deg",
    "max_abs_bank_last_100m_deg",
    "duration_s",
    "wall_s",
    "start_lateral_m",
    "start_height_offset_m",
    "crosswind_mps",
    "camera_misalignment_deg",
    "link_max_lag_ms",
    "link_stale_ticks",
];

/// Run `i` of a campaign from `seed`: its approach drawn ([`draw`]), flown in this process or
/// with `through` an autopilot over MAVLink; its row of `runs.csv`, or over a link that failed,
/// the failure's row.
fn campaign_run(
    setup: &Setup,
    base: &Approach,
    seed: u64,
    i: usize,
    through: Option<Autopilot>,
    out: &Path,
    gate: &LoadGate,
) -> Result<Value> {
    let (ap, setup, run_seed) = draw(setup, base, seed, i);
    let mis = setup.vision.camera_misalignment;
    let mut s = match through {
        None => {
            let (f, stats, _, wall_s) = fly_once(&setup, &ap, run_seed, |_| {})?;
            summary_of(&f, &stats, run_seed, wall_s)
        }
        Some(autopilot) => {
            let dir = out.join("link").join(format!("run-{i}"));
            let beside = Beside {
                autopilot,
                dir: &dir,
                logs: FlyLogs::Skip,
                station: None,
                stopped_out: None,
            };
            let (flown, again) =
                gate.fly(|| fly_once_through(&setup, &ap, run_seed, &beside, |_| {}));
            let mut s = match flown {
                Ok((f, link, _, wall_s)) => Vision::Link(link).summary(&f, run_seed, wall_s),
                Err(e) => link_error_row(i, run_seed, &e),
            };
            s["reflown_for_load"] = json!(again);
            s
        }
    };
    s["run"] = json!(i);
    s["start_lateral_m"] = json!(ap.start_lateral_m);
    s["start_height_offset_m"] = json!(ap.start_height_offset_m);
    s["crosswind_mps"] = json!(ap.wind_ned.y);
    s["camera_misalignment_deg"] =
        json!(mis.iter().map(|v| v.to_degrees().abs()).fold(0.0, f64::max));
    Ok(s)
}

/// A fixed-wing campaign, in process or with each run `through` the MAVLink link.
pub fn run(setup: &Setup, base: &Approach, plan: &Plan, through: Option<Autopilot>) -> Result<()> {
    let Plan {
        seed,
        runs,
        jobs,
        needs,
        out,
    } = *plan;
    let bar = runs_bar(runs);
    let wall = std::time::Instant::now();
    let gate = LoadGate::default();
    // FlightGear's view is one renderer a run, and two at once share the machine's cores:
    // one run at a time
    let jobs = match setup.world {
        super::World::FlightGear(_) => Some(1),
        super::World::Builtin => jobs,
    };
    let results = map_runs(runs, jobs, through.is_some(), |i| {
        let row = campaign_run(setup, base, seed, i, through, out, &gate);
        bar.inc(1);
        row
    })?;
    bar.finish_and_clear();
    let rows: Vec<Value> = results.into_iter().collect::<Result<_>>()?;
    let wall_s = wall.elapsed().as_secs_f64();
    write_csv(out, &rows, RUN_COLUMNS)?;
    let count = |o: Outcome| count(&rows, o);
    let landed: Vec<&Value> = rows.iter().filter(|r| r["outcome"] == "landed").collect();
    let col = |k: &str| -> Vec<f64> { landed.iter().filter_map(|r| r[k].as_f64()).collect() };
    let (along_m, along_s) = mean_std(&col("touchdown_along_m"));
    let (lat_m, lat_s) = mean_std(&col("touchdown_lateral_m"));
    let (sink_m, sink_s) = mean_std(&col("sink_rate_mps"));
    let limits = setup.limits();
    let within = rows.iter().filter(|r| limits.admit(r)).count();
    let campaign = json!({
        "runs": runs,
        "seed": seed,
        "outcomes": outcomes(&rows),
        "reflown_for_load": reflown(&rows),
        "landed_within_limits": within,
        "landed_within_limits_rate": within as f64 / runs.max(1) as f64,
        "crashes": count(Outcome::Crash),
        "dispersion": {
            "touchdown_along_m": {"mean": along_m, "std": along_s},
            "touchdown_lateral_m": {"mean": lat_m, "std": lat_s},
            "sink_rate_mps": {"mean": sink_m, "std": sink_s},
        },
        "wall_s": wall_s,
    });
    let outcomes = [
        (
            "landed",
            count(Outcome::Landed),
            format!("({within} within the limits: {limits})"),
        ),
        ("go-around", count(Outcome::GoAround), String::new()),
        ("crash", count(Outcome::Crash), String::new()),
    ];
    let spread = if landed.is_empty() {
        "none landed".to_string()
    } else {
        format!("along {along_m:.0} +- {along_s:.0} m, lateral {lat_m:.1} +- {lat_s:.1} m, sink {sink_m:.2} +- {sink_s:.2} m/s")
    };
    let title = format!("{runs} runs in {wall_s:.1} s");
    conclude(
        out,
        &campaign,
        &rows,
        &title,
        &outcomes,
        ("touchdown", spread),
        needs,
    )
}

/// A campaign's end: writes `campaign.json`, prints `title`, a line per outcome (label, runs,
/// note), the link's errors, the `spread` line (label, text) and where the files are, then
/// checks the `--need` bars on the campaign's figures.
pub fn conclude(
    out: &Path,
    campaign: &Value,
    rows: &[Value],
    title: &str,
    outcomes: &[(&str, usize, String)],
    spread: (&str, String),
    needs: &[crate::need::Need],
) -> Result<()> {
    crate::output::write_json(out, "campaign.json", campaign)?;
    let mut o = std::io::stdout().lock();
    writeln!(o, "{title}")?;
    for (label, runs, note) in outcomes {
        let line = format!("  {label:12} {runs:>4}  {note}");
        writeln!(o, "{}", line.trim_end())?;
    }
    say_link_errors(&mut o, rows)?;
    writeln!(o, "  {:12} {}", spread.0, spread.1)?;
    writeln!(o, "  {0}/runs.csv, {0}/campaign.json", out.display())?;
    o.flush()?;
    crate::need::check(&out.display().to_string(), campaign, needs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

    fn behind() -> anyhow::Error {
        anyhow::Error::new(alight_sim::SimError::BehindRealTime {
            lag_s: 1.2,
            at_s: 3.0,
        })
        .context("run 5")
    }

    #[test]
    fn a_run_that_fell_behind_is_flown_again_and_other_failures_are_not() {
        let gate = LoadGate::default();
        let tries = AtomicUsize::new(0);
        let (r, again) = gate.fly(|| match tries.fetch_add(1, Ordering::SeqCst) {
            0 | 1 => Err(behind()),
            _ => Ok(7),
        });
        assert_eq!((r.unwrap(), again), (7, 2));

        let tries = AtomicUsize::new(0);
        let (r, again) = gate.fly(|| -> Result<()> {
            tries.fetch_add(1, Ordering::SeqCst);
            Err(behind())
        });
        assert!(r.is_err());
        assert_eq!(
            (again, tries.into_inner()),
            (REFLIGHTS_FOR_LOAD, 1 + REFLIGHTS_FOR_LOAD)
        );

        let tries = AtomicUsize::new(0);
        let (r, again) = gate.fly(|| -> Result<()> {
            tries.fetch_add(1, Ordering::SeqCst);
            anyhow::bail!("alight fly exited")
        });
        assert!(r.is_err());
        assert_eq!((again, tries.into_inner()), (0, 1));
    }

    #[test]
    fn a_run_flown_again_flies_alone() {
        let gate = LoadGate::default();
        let in_air = AtomicUsize::new(0);
        let overlapped = AtomicBool::new(false);
        std::thread::scope(|s| {
            for k in 0..4 {
                let (gate, in_air, overlapped) = (&gate, &in_air, &overlapped);
                s.spawn(move || {
                    let mut attempt = 0;
                    gate.fly(|| {
                        attempt += 1;
                        let others = in_air.fetch_add(1, Ordering::SeqCst);
                        if k == 0 && attempt > 1 && others > 0 {
                            overlapped.store(true, Ordering::SeqCst);
                        }
                        // the others are still in the air when the first attempt fails
                        let ms = if k == 0 { 20 } else { 150 };
                        std::thread::sleep(std::time::Duration::from_millis(ms));
                        in_air.fetch_sub(1, Ordering::SeqCst);
                        match (k, attempt) {
                            (0, 1) => Err(behind()),
                            _ => Ok(()),
                        }
                    })
                });
            }
        });
        assert!(!overlapped.into_inner());
    }
}
