//! `alight bench`: the time a frame of every kernel and whole detector, one thread, on rendered
//! frames or the user's own; with `--jobs N`, the throughput of a batch beside it.
//!
//! A row's samples are the times of single frames, over `--repeat` passes after one pass
//! unrecorded (caches, first allocations); the median and the 95th percentile are of those
//! samples. Tracking rows run the frames in order, as a sequence, and time every frame after the
//! first (which gives them their first fix). The clock is read here, at the program's edge.

use crate::camera_file;
use crate::detectors::runway::{RunwayDetectors, RunwayMethod};
use alight_detect::horizon::edge::{EdgeDetector, EdgeParams};
use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::runway::paper::{PaperDetector, PaperParams};
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_detect::target::paper::{PaperParams as TargetPaperParams, PaperTargetDetector};
use alight_detect::target::{TargetDetector, TargetParams};
use alight_detect::Frames;
use alight_geometry::attitude::predicted_horizon;
use alight_geometry::frames::Mount;
use alight_geometry::{Camera, Line2};
use alight_image::suite::{self, Inputs};
use alight_image::GrayImage;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, horizon_sequence_scene, runway_sequence_scene, shoot, target_frames, HorizonOptions,
    RunwayOptions, SequenceStep,
};
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use nalgebra::Point2;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Time on the image files of DIR (PNG, JPEG, PGM; in name order, a sequence for the
    /// tracking rows) instead of rendered frames.
    #[arg(long, value_name = "DIR", conflicts_with = "render")]
    frames: Option<PathBuf>,
    /// Render frames of one kind only, and time the kernels and that kind's detectors on them
    /// (without it and without --frames: each detector on its own kind, the kernels on the
    /// runway frames).
    #[arg(long, value_enum, value_name = "KIND")]
    render: Option<Kind>,
    /// Size of the rendered frames, WxH pixels (default: runway 720x480, horizon 480x480,
    /// target 737x575; synthetic 720x480).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Frames rendered of each kind.
    #[arg(long, default_value_t = 8)]
    count: u32,
    /// Render seed (each kind's set is one scene: the horizon's and the runway's are sequences).
    #[arg(long, default_value_t = 3)]
    seed: u64,
    /// Recorded passes over the frames (each frame of a pass is one sample).
    #[arg(long, default_value_t = 5)]
    repeat: u32,
    /// Also time each from-scratch row as a batch over the frames on N threads (rows of their
    /// own, `threads: N`; tracking rows are sequences and have none).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Only the rows whose name starts with one of these (e.g. `kernel.`, `runway.acquire`).
    #[arg(long, value_name = "PREFIX")]
    only: Vec<String>,
    /// Camera file for --frames (TOML, or OpenCV/ROS YAML); without one, a 60 deg horizontal
    /// field of view.
    #[arg(long, requires = "frames", conflicts_with = "render")]
    camera: Option<PathBuf>,
    /// Write the rendered frames as PNG under `DIR/<kind>/` (so that `tools/opencv_bench.py
    /// --frames` times OpenCV on the same frames), each kind with its `camera.toml`, and the
    /// target frames with a `settings.json` of the area range and the marker's Hu invariants.
    #[arg(long, value_name = "DIR")]
    save_frames: Option<PathBuf>,
    /// One JSON object a row on standard output: name, size, median_ms, p95_ms, frames,
    /// threads, found.
    #[arg(long)]
    json: bool,
}

/// What a rendered set shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Kind {
    /// Visible and infrared horizons over sea and land, a vibrating camera (a sequence).
    Horizon,
    /// A runway approach, 15 m between frames, from 950 m out (a sequence).
    Runway,
    /// Downward views of the landing T with distractors and glare.
    Target,
    /// `docs/benchmarks.md`'s synthetic frame (kernels only).
    Synthetic,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s}: expected WxH in pixels, e.g. 720x480");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("{s}: each side must be 16 to 8192 pixels"));
    }
    Ok((w, h))
}

/// The attitude sensor's horizon for each frame and the largest error of its roll and pitch,
/// radians (the prior method's input and its search band).
struct Priors {
    lines: Vec<Option<(Line2, Point2<f64>)>>,
    error_rad: Option<f64>,
}

/// Frames to time on: what they show (`None` for the user's), the camera that took them, and
/// the attitude prior where it is known.
struct FrameSet {
    kind: Option<Kind>,
    camera: Camera,
    frames: Vec<GrayImage>,
    /// The frames' colour pixels, when every one has them (image files in colour).
    colour: Option<Vec<image::RgbImage>>,
    priors: Option<Priors>,
}

impl FrameSet {
    fn size(&self) -> (u32, u32) {
        (self.camera.width, self.camera.height)
    }
}

/// One frame's work: true when the detector found what it looks for (kernels: always).
type Worker<'a> = Box<dyn FnMut(usize) -> Result<bool> + 'a>;

/// A row of the table: its name, its frames, how to make its worker (a fresh detector), and
/// whether it is a sequence (tracking).
struct Row<'a> {
    name: String,
    set: &'a FrameSet,
    sequence: bool,
    make: Box<dyn Fn() -> Result<Worker<'a>> + Sync + 'a>,
}

/// A row's figures, milliseconds a frame.
#[derive(serde::Serialize)]
struct Figures {
    name: String,
    size: [u32; 2],
    median_ms: f64,
    p95_ms: f64,
    frames: usize,
    threads: usize,
    found: usize,
}

impl Figures {
    /// A row's figures from its samples (each the time of one frame).
    fn of(
        row: &Row<'_>,
        samples: &mut [Duration],
        frames: usize,
        threads: usize,
        found: usize,
    ) -> Self {
        let (median_ms, p95_ms) = median_p95(samples);
        Figures {
            name: row.name.clone(),
            size: row.set.size().into(),
            median_ms,
            p95_ms,
            frames,
            threads,
            found,
        }
    }
}

pub fn run(a: &BenchArgs) -> Result<()> {
    if a.repeat == 0 || a.count == 0 {
        bail!("--repeat and --count must be at least 1");
    }
    if a.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    let sets = frame_sets(a)?;
    if let Some(dir) = &a.save_frames {
        save_frames(&sets, dir)?;
    }
    let wanted = |name: &str| a.only.is_empty() || a.only.iter().any(|p| name.starts_with(p));
    // the kernels on the user's frames, or on the one set rendered for them; their inputs
    // (the Otsu mask, the Canny edges) made only when a kernel row is wanted
    let kernels_on = |set: &FrameSet| match set.kind {
        None | Some(Kind::Synthetic) => true,
        Some(k) => a.render == Some(k) || (a.render.is_none() && k == Kind::Runway),
    };
    let any_kernel = suite::kernels()
        .iter()
        .any(|k| wanted(&format!("kernel.{}", k.name)));
    let inputs: Vec<Vec<Inputs>> = sets
        .iter()
        .map(|s| match any_kernel && kernels_on(s) {
            true => s.frames.iter().map(|f| Inputs::of(f.clone())).collect(),
            false => Ok(Vec::new()),
        })
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for (set, inputs) in sets.iter().zip(&inputs) {
        if !inputs.is_empty() {
            rows.extend(kernel_rows(set, inputs));
        }
        rows.extend(detector_rows(set));
    }
    rows.retain(|r| wanted(&r.name));
    if a.frames.is_some() && wanted("horizon.prior") {
        eprintln!("alight: horizon.prior needs the attitude sensor's horizon, which image files do not carry: not timed");
    }
    if rows.is_empty() {
        bail!("--only {}: no row's name starts so", a.only.join(" "));
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let many = a
        .jobs
        .map(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build())
        .transpose()?;
    if !a.json {
        println!(
            "{:<28} {:>9} {:>7} {:>7} {:>10} {:>10} {:>6}",
            "row", "size", "frames", "threads", "median ms", "p95 ms", "found"
        );
    }
    for row in &rows {
        if row.sequence && row.set.frames.len() < 2 {
            eprintln!(
                "alight: {} tracks a sequence: it needs two frames or more",
                row.name
            );
            continue;
        }
        let f = one.install(|| single(row, a.repeat))?;
        print_row(&f, a.json)?;
        if let (Some(pool), false) = (&many, row.sequence) {
            let f = batch(row, pool, a.repeat)?;
            print_row(&f, a.json)?;
        }
    }
    Ok(())
}

fn print_row(f: &Figures, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(f)?);
    } else {
        println!(
            "{:<28} {:>9} {:>7} {:>7} {:>10.3} {:>10.3} {:>6}",
            f.name,
            format!("{}x{}", f.size[0], f.size[1]),
            f.frames,
            f.threads,
            f.median_ms,
            f.p95_ms,
            f.found
        );
    }
    Ok(())
}

/// The median and 95th percentile (nearest rank) of `samples`, milliseconds.
fn median_p95(samples: &mut [Duration]) -> (f64, f64) {
    samples.sort_unstable();
    let at = |q: f64| {
        let k = ((q * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
        samples[k - 1].as_secs_f64() * 1e3
    };
    (at(0.5), at(0.95))
}

/// The row on the current (one-thread) pool: each frame timed alone.
fn single(row: &Row<'_>, repeat: u32) -> Result<Figures> {
    let n = row.set.frames.len();
    let first = usize::from(row.sequence);
    let mut samples = Vec::with_capacity(repeat as usize * n);
    let mut found = 0;
    for pass in 0..=repeat {
        let mut work = (row.make)()?;
        for i in 0..n {
            let t = Instant::now();
            let hit = work(i).with_context(|| format!("{}: frame {i}", row.name))?;
            let dt = t.elapsed();
            if i >= first && pass > 0 {
                samples.push(dt);
                found += usize::from(hit && pass == 1);
            }
        }
    }
    Ok(Figures::of(row, &mut samples, n - first, 1, found))
}

/// The row as a batch over its frames on `pool`: each pass's wall time over its frames is one
/// sample of the time a frame.
fn batch(row: &Row<'_>, pool: &rayon::ThreadPool, repeat: u32) -> Result<Figures> {
    let n = row.set.frames.len();
    let pass = || -> Result<(Duration, usize)> {
        let t = Instant::now();
        let hits = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map_init(
                    || (row.make)(),
                    |work, i| match work {
                        Ok(w) => w(i).with_context(|| format!("{}: frame {i}", row.name)),
                        Err(e) => Err(anyhow!("{e:#}")),
                    },
                )
                .collect::<Result<Vec<bool>>>()
        })?;
        Ok((t.elapsed() / n as u32, hits.iter().filter(|&&h| h).count()))
    };
    pass()?;
    let mut samples = Vec::with_capacity(repeat as usize);
    let mut found = 0;
    for _ in 0..repeat {
        let (dt, hits) = pass()?;
        samples.push(dt);
        found = hits;
    }
    let threads = pool.current_num_threads();
    Ok(Figures::of(row, &mut samples, n, threads, found))
}

fn kernel_rows<'a>(set: &'a FrameSet, inputs: &'a [Inputs]) -> Vec<Row<'a>> {
    let (w, h) = set.size();
    suite::kernels()
        .into_iter()
        .map(|k| {
            let make = k.make;
            Row {
                name: format!("kernel.{}", k.name),
                set,
                sequence: false,
                make: Box::new(move || {
                    let mut run = make(w, h)?;
                    Ok(Box::new(move |i| {
                        run(&inputs[i])?;
                        Ok(true)
                    }) as Worker<'a>)
                }),
            }
        })
        .collect()
}

/// Whether a detector's answer found something.
fn some<T>(r: Result<Option<T>, alight_detect::DetectError>) -> Result<bool> {
    Ok(r?.is_some())
}

/// The detector rows of one frame set, as they are added.
struct DetectorRows<'a> {
    set: &'a FrameSet,
    rows: Vec<Row<'a>>,
}

impl<'a> DetectorRows<'a> {
    /// A row whose worker runs `detect` on each frame with a detector `make` builds; a
    /// `sequence` row runs the frames in order with one detector a pass.
    fn add<D: 'a>(
        &mut self,
        name: &str,
        sequence: bool,
        make: impl Fn(&Camera) -> Result<D> + Sync + 'a,
        detect: impl Fn(&mut D, usize, &GrayImage) -> Result<bool> + Copy + Sync + 'a,
    ) {
        let set = self.set;
        self.rows.push(Row {
            name: name.to_string(),
            set,
            sequence,
            make: Box::new(move || {
                let mut d = make(&set.camera)?;
                Ok(Box::new(move |i| detect(&mut d, i, &set.frames[i])) as Worker<'a>)
            }),
        });
    }
}

fn detector_rows(set: &FrameSet) -> Vec<Row<'_>> {
    let kinds = |k: Kind| set.kind.is_none() || set.kind == Some(k);
    let mut r = DetectorRows {
        set,
        rows: Vec::new(),
    };
    let (each, sequence) = (false, true);
    if kinds(Kind::Horizon) {
        let p = RegionParams::default;
        let region = move |c: &Camera| Ok(RegionDetector::new(p(), c.width, c.height));
        r.add("horizon.region", each, region, |d, _, f| some(d.detect(f)));
        let tracker = move |c: &Camera| Ok(HorizonTracker::new(p(), c.width, c.height));
        r.add("horizon.track", sequence, tracker, |d, _, f| {
            some(d.step(f, Frames::Sequence))
        });
        if let Some(priors) = &set.priors {
            let prior = |c: &Camera| {
                let mut d = PriorDetector::new(PriorParams::default());
                if let Some(e) = priors.error_rad {
                    let margin = crate::detectors::horizon::PRIOR_MARGIN_PX;
                    d.set_band_px(PriorParams::band_for_error(c, e, margin));
                }
                Ok(d)
            };
            let detect = move |d: &mut PriorDetector, i: usize, f: &GrayImage| {
                some(d.detect(f, priors.lines[i], Frames::Independent))
            };
            r.add("horizon.prior", each, prior, detect);
        }
        let edge = |c: &Camera| Ok(EdgeDetector::new(EdgeParams::default(), c.width, c.height)?);
        r.add("horizon.edge", each, edge, |d, _, f| some(d.detect(f)));
    }
    if kinds(Kind::Runway) {
        let default = |c: &Camera| Ok(RunwayDetector::new(RunwayParams::default(), *c));
        r.add("runway.acquire", each, default, |d, _, f| some(d.detect(f)));
        // the first frame's track, with no fix yet, is a fresh search whose fix it keeps
        r.add("runway.track", sequence, default, |d, _, f| {
            some(d.track(f))
        });
        let p = PaperParams::default;
        let paper = move |c: &Camera| Ok(PaperDetector::new(p(), c.width, c.height));
        r.add("runway.paper", each, paper, |d, _, f| some(d.detect(f)));
        if let Some(colour) = &set.colour {
            // what `alight runway` runs on colour frames: the paved strip by its chroma, the
            // full pose below it where its near end is in view
            let model = RunwayParams::default().model;
            let cli = move |_: &Camera| Ok(RunwayDetectors::new(RunwayMethod::Default, model));
            let detect = move |d: &mut RunwayDetectors, i: usize, f: &GrayImage| {
                Ok(
                    d.run(f, Some(&colour[i]), &set.camera, Frames::Independent)?
                        .is_some(),
                )
            };
            r.add("runway.colour", each, cli, detect);
        }
    }
    if kinds(Kind::Target) {
        let default = |c: &Camera| Ok(TargetDetector::new(c, TargetParams::default())?);
        r.add("target.default", each, default, |d, _, f| {
            Ok(d.detect(f)?.target.is_some())
        });
        let paper = |c: &Camera| Ok(PaperTargetDetector::new(c, TargetPaperParams::default())?);
        r.add("target.paper", each, paper, |d, _, f| {
            Ok(d.detect(f)?.target.is_some())
        });
    }
    r.rows
}

fn frame_sets(a: &BenchArgs) -> Result<Vec<FrameSet>> {
    if let Some(dir) = &a.frames {
        return Ok(vec![user_frames(dir, &a.camera)?]);
    }
    let kinds = match a.render {
        Some(k) => vec![k],
        None => vec![Kind::Runway, Kind::Horizon, Kind::Target],
    };
    kinds
        .into_iter()
        .map(|k| render(k, a.size, a.count, a.seed))
        .collect()
}

fn render(kind: Kind, size: Option<(u32, u32)>, count: u32, seed: u64) -> Result<FrameSet> {
    let quality = RenderParams::default();
    let n = u64::from(count);
    let (w, h) = size.unwrap_or(match kind {
        Kind::Horizon => (480, 480),
        Kind::Target => (737, 575),
        Kind::Runway | Kind::Synthetic => (720, 480),
    });
    let (camera, frames, priors) = match kind {
        Kind::Horizon => {
            let camera = Camera::from_hfov(w, h, 60.0)?;
            let o = HorizonOptions::default();
            let base = frame_rng(seed, 0);
            let mut frames = Vec::new();
            let mut lines = Vec::new();
            let mut error_rad = None;
            for i in 0..n {
                let mut rng = frame_rng(seed, i + 1);
                let (scene, t) = horizon_sequence_scene(&camera, &o, &base, &mut rng, "f");
                frames.push(shoot(&scene, &camera, &quality, &mut rng)?);
                error_rad = Some(t.prior_error_deg.to_radians()).filter(|&e| e > 0.0);
                lines.push(predicted_horizon(
                    &camera,
                    &Mount::Forward,
                    t.prior_roll_deg.to_radians(),
                    t.prior_pitch_deg.to_radians(),
                    t.height_m,
                ));
            }
            (camera, frames, Some(Priors { lines, error_rad }))
        }
        Kind::Runway => {
            let camera = Camera::from_hfov(w, h, 50.0)?;
            let o = RunwayOptions::default();
            let base = frame_rng(seed, u64::MAX);
            let frames = (10..10 + n)
                .map(|index| {
                    let mut rng = frame_rng(seed, index);
                    let step = SequenceStep {
                        index,
                        step_m: 15.0,
                    };
                    let (scene, _) = runway_sequence_scene(&camera, &o, &base, &mut rng, step, "f");
                    shoot(&scene, &camera, &quality, &mut rng)
                })
                .collect::<Result<_, _>>()?;
            (camera, frames, None)
        }
        Kind::Target => {
            let camera = Camera::from_fov(w, h, 95.0, 59.0)?;
            (camera, target_frames(&camera, seed, n)?, None)
        }
        Kind::Synthetic => {
            let camera = Camera::from_hfov(w, h, 60.0)?;
            let frame = suite::synthetic_frame(w, h);
            (camera, vec![frame; count as usize], None)
        }
    };
    Ok(FrameSet {
        kind: Some(kind),
        camera,
        frames,
        colour: None,
        priors,
    })
}

fn user_frames(dir: &Path, camera: &Option<PathBuf>) -> Result<FrameSet> {
    let paths = alight_image::io::images_in(dir)?;
    let read =
        |p: &Path| alight_image::io::read_frame(p).with_context(|| format!("{}", p.display()));
    let read_all = paths.iter().map(|p| Ok((p, read(p)?)));
    let read_all: Vec<_> = read_all.collect::<Result<_>>()?;
    let (w, h) = read_all[0].1 .0.dimensions();
    let (frames, colour): (Vec<GrayImage>, Vec<Option<image::RgbImage>>) = read_all
        .into_iter()
        .map(|(p, f)| {
            if f.0.dimensions() != (w, h) {
                bail!(
                    "{}: {}x{}, but the first frame is {w}x{h}",
                    p.display(),
                    f.0.width(),
                    f.0.height()
                );
            }
            Ok(f)
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    let file = camera_file::read_opt(camera)?;
    let camera = camera_file::camera_for(&file, w, h, &mut false)?;
    Ok(FrameSet {
        kind: None,
        camera,
        frames,
        colour: colour.into_iter().collect(),
        priors: None,
    })
}

fn save_frames(sets: &[FrameSet], dir: &Path) -> Result<()> {
    for set in sets {
        let kind = set
            .kind
            .map_or("frames".into(), |k| format!("{k:?}").to_lowercase());
        let out = dir.join(kind);
        std::fs::create_dir_all(&out)
            .with_context(|| format!("{}: cannot create the folder", out.display()))?;
        for (i, f) in set.frames.iter().enumerate() {
            let p = out.join(format!("{i:04}.png"));
            f.save(&p)
                .with_context(|| format!("{}: cannot write the frame", p.display()))?;
        }
        camera_file::write(&set.camera, &out.join("camera.toml"))?;
        if set.kind == Some(Kind::Target) {
            // what the OpenCV chain of document 001 needs that follows from the camera and marker
            let d = PaperTargetDetector::new(&set.camera, TargetPaperParams::default())?;
            let settings = serde_json::json!({
                "area_px": d.area_range_px(),
                "reference_hu": d.reference_hu(),
            });
            let p = out.join("settings.json");
            std::fs::write(&p, settings.to_string())
                .with_context(|| format!("{}: cannot write", p.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_and_p95_are_nearest_ranks() {
        let mut s: Vec<_> = (1..=20).rev().map(Duration::from_millis).collect();
        assert_eq!(median_p95(&mut s), (10.0, 19.0));
        let mut one = vec![Duration::from_micros(1500)];
        assert_eq!(median_p95(&mut one), (1.5, 1.5));
    }

    #[test]
    fn sizes_parse_and_nonsense_is_refused() {
        assert_eq!(parse_size("1280x720"), Ok((1280, 720)));
        assert_eq!(parse_size("640X480"), Ok((640, 480)));
        for bad in ["720", "0x480", "x", "720x-1", "99999x10", "7.5x480"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}
