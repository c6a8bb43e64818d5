//! `alight render`: scenes with exact truth, the ground truth of every detector test.

pub mod flightgear;

use crate::world_arg::{FlightGearArgs, WorldArg};
use crate::{camera_file, overlay};
use alight_geometry::Camera;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, horizon_scene, horizon_sequence_scene, runway_scene, runway_sequence_scene, shoot,
    target_scene, HorizonOptions, Look, Occlusion, RunwayOptions, Scene, SensorChoice,
    SequenceStep, Surface, TargetOptions,
};
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use rand_chacha::ChaCha8Rng;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Kind {
    /// Sea or land horizon, visible or infrared, with occluders.
    Horizon,
    /// Fixed-wing approach to a marked runway.
    Runway,
    /// Downward view of a landing T among distractors.
    Target,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// What to render.
    #[arg(value_enum)]
    kind: Kind,
    /// Number of frames (1 or more).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..))]
    count: u64,
    /// Seed: the same seed gives the same frames and truth.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder (created): NNNN.png, camera.toml, truth.jsonl.
    #[arg(long, default_value = "alight-render-out")]
    out: PathBuf,
    /// Camera file (TOML); default 640x480 60 deg (horizon), 720x480 50 deg (runway),
    /// 737x575 95x59 deg (target).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Flat colours and an ideal sensor (for exact edge tests).
    #[arg(long)]
    clean: bool,
    /// Rays per pixel side (S x S per pixel).
    #[arg(long, default_value_t = 4)]
    supersample: u32,
    /// Fixed sensor noise, gray levels (default: drawn per frame, 1-4).
    #[arg(long)]
    noise_sigma: Option<f64>,
    /// Fixed optical blur, pixels (default: drawn per frame, 0.3-1.0).
    #[arg(long)]
    blur_sigma_px: Option<f64>,
    /// Fixed JPEG quality, 0 for none (default: half the frames, quality 60-95).
    #[arg(long)]
    jpeg_quality: Option<u8>,
    /// Also write overlay/NNNN.png with the truth drawn on each frame.
    #[arg(long)]
    overlay: bool,
    /// Horizon: occluders.
    #[arg(long, value_enum, default_value = "mixed")]
    occlusion: Occlusion,
    /// Horizon: camera look.
    #[arg(long, value_enum, default_value = "mixed")]
    look: Look,
    /// Horizon: surface below the horizon.
    #[arg(long, value_enum, default_value = "mixed")]
    surface: Surface,
    /// Horizon: fraction of frames with no discernible horizon (ground or fog).
    #[arg(long, default_value_t = 0.0)]
    no_horizon_fraction: f64,
    /// Horizon: no attitude-sensor noise (the prior equals the truth).
    #[arg(long)]
    no_vibration: bool,
    /// Horizon: sequences of this many frames of one scene, the camera vibrating about the
    /// attitude the sensor reports (Kim et al.'s tracking experiment; score with `alight eval
    /// horizon --track`); default 1, independent frames.
    #[arg(long, default_value_t = 1)]
    sequence_length: u64,
    /// Runway: width, metres.
    #[arg(long, default_value_t = 30.0)]
    runway_width_m: f64,
    /// Runway: length, metres.
    #[arg(long, default_value_t = 1000.0)]
    runway_length_m: f64,
    /// Runway: fraction of frames with no runway on the ground.
    #[arg(long, default_value_t = 0.0)]
    no_runway_fraction: f64,
    /// Runway: a sequence, the aircraft this many metres closer each frame along a straight
    /// approach (for tracking); default independent frames.
    #[arg(long)]
    sequence_step_m: Option<f64>,
    /// Target: fraction of frames without the T.
    #[arg(long, default_value_t = 0.15)]
    no_target_fraction: f64,
    /// Target: camera altitude range, metres, as MIN,MAX.
    #[arg(long, default_value = "2,5")]
    altitude_range_m: String,
    /// Whose world draws the frames: alight's own renderer, or FlightGear's view of its scenery
    /// (runway approaches only; FlightGear, Xvfb and dbus installed).
    #[arg(long, value_enum, default_value = "builtin")]
    world: WorldArg,
    #[command(flatten)]
    flightgear: FlightGearArgs,
    /// Target: the marker painted, `t` (default), `h` or a marker file (`./t` for a file named
    /// like a built-in), written to `marker.toml` beside the frames.
    #[arg(long, default_value = "t")]
    marker: String,
}

/// Mixed into the seed for a horizon sequence's per-frame draws (vibration, noise), so that they
/// differ from the scenes' own.
const SEQUENCE_FRAMES: u64 = 0x5EC0_F4A3;

fn default_camera(kind: Kind) -> Camera {
    match kind {
        Kind::Horizon => Camera::horizon_reference(),
        Kind::Runway => Camera::runway_reference(),
        Kind::Target => Camera::target_reference(),
    }
}

fn parse_range(s: &str, what: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("--{what} {s:?}: expected MIN,MAX");
    if parts.len() != 2 {
        bail!(bad());
    }
    let a: f64 = parts[0].trim().parse().with_context(bad)?;
    let b: f64 = parts[1].trim().parse().with_context(bad)?;
    if !(a.is_finite() && b.is_finite() && a > 0.0 && b >= a) {
        bail!(bad());
    }
    Ok((a, b))
}

fn check_fraction(v: f64, what: &str) -> Result<()> {
    if !(0.0..=1.0).contains(&v) {
        bail!("--{what} {v}: must be between 0 and 1");
    }
    Ok(())
}

pub fn run(a: &RenderArgs) -> Result<()> {
    if matches!(a.world, WorldArg::Flightgear) {
        if !matches!(a.kind, Kind::Runway) {
            bail!("--world flightgear renders runway approaches only");
        }
        let camera = match &a.camera {
            Some(p) => camera_file::read(p)?,
            None => Camera::from_hfov(640, 480, 50.0)?,
        };
        let camera_name = a
            .camera
            .as_ref()
            .map_or("the default camera".into(), |p| p.display().to_string());
        return flightgear::render_runways(
            &a.flightgear,
            &camera,
            &camera_name,
            a.count,
            a.seed,
            &a.out,
            a.overlay,
        );
    }
    if a.flightgear.any_given() {
        bail!("--runway, --fg-root, --visibility-m, --date-gmt and --fg-supersample are FlightGear's: add --world flightgear");
    }
    let camera = match &a.camera {
        Some(p) => camera_file::read(p)?,
        None => default_camera(a.kind),
    };
    check(a)?;
    let options = options_of(a)?;
    let mut truth_file = open_set(&a.out, &camera, a.overlay)?;
    if matches!(a.kind, Kind::Target) {
        std::fs::write(a.out.join("marker.toml"), options.marker_toml.as_bytes())
            .with_context(|| format!("{}: cannot write marker.toml", a.out.display()))?;
    }
    let quality = RenderParams {
        supersample: a.supersample,
    };
    let bar = crate::progress::frames_bar(a.count as usize);
    for i in 0..a.count {
        let name = format!("{i:04}.png");
        let (scene, truth_json, mut rng) = scene_of(a, &options, &camera, i, &name)?;
        let frame =
            shoot(&scene, &camera, &quality, &mut rng).with_context(|| format!("frame {name}"))?;
        let path = a.out.join(&name);
        alight_image::io::write_png(frame.clone(), &path)?;
        if a.overlay {
            let mut rgb = overlay::to_rgb(&frame);
            draw_truth(&mut rgb, &truth_json);
            overlay::save(&rgb, &a.out.join("overlay"), &name)?;
        }
        writeln!(truth_file, "{}", serde_json::to_string(&truth_json)?).context("truth.jsonl")?;
        truth_file.flush().context("truth.jsonl")?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    eprintln!(
        "alight: wrote {} frames, camera.toml and truth.jsonl to {}",
        a.count,
        a.out.display()
    );
    Ok(())
}

/// A set's folder `out`, created with its `camera.toml` (and an `overlay/` folder when asked):
/// its `truth.jsonl`, open for the frames' records.
fn open_set(
    out: &Path,
    camera: &Camera,
    overlay: bool,
) -> Result<std::io::BufWriter<std::fs::File>> {
    crate::output::create_out(out)?;
    if overlay {
        std::fs::create_dir_all(out.join("overlay"))
            .with_context(|| format!("{}: cannot create overlay folder", out.display()))?;
    }
    camera_file::write(camera, &out.join("camera.toml"))?;
    let truth_path = out.join("truth.jsonl");
    let f = std::fs::File::create(&truth_path)
        .with_context(|| format!("{}: cannot create", truth_path.display()))?;
    Ok(std::io::BufWriter::new(f))
}

/// Refuses options out of their ranges, naming the option.
fn check(a: &RenderArgs) -> Result<()> {
    check_fraction(a.no_horizon_fraction, "no-horizon-fraction")?;
    check_fraction(a.no_target_fraction, "no-target-fraction")?;
    check_fraction(a.no_runway_fraction, "no-runway-fraction")?;
    if a.sequence_length == 0 {
        bail!("--sequence-length 0: must be 1 frame or more");
    }
    if !(1..=8).contains(&a.supersample) {
        bail!("--supersample {}: must be 1..8", a.supersample);
    }
    for (name, v) in [
        ("noise-sigma", a.noise_sigma),
        ("blur-sigma-px", a.blur_sigma_px),
    ] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && (0.0..=50.0).contains(v))) {
            bail!("--{name} {v}: must be 0 to 50");
        }
    }
    if a.jpeg_quality.is_some_and(|q| q > 100) {
        bail!("--jpeg-quality: must be 0 (none) to 100");
    }
    if !(a.runway_width_m > 0.0 && a.runway_length_m > 0.0) {
        bail!("--runway-width-m and --runway-length-m must be positive");
    }
    if let Some(s) = a.sequence_step_m {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--sequence-step-m {s}: must be a distance in metres, 0 or more");
        }
    }
    Ok(())
}

/// The scene options of each kind, from the command line.
struct Options {
    horizon: HorizonOptions,
    runway: RunwayOptions,
    target: TargetOptions,
    /// The marker's file, written beside the target frames.
    marker_toml: String,
}

fn options_of(a: &RenderArgs) -> Result<Options> {
    let sensor = SensorChoice {
        clean: a.clean,
        noise_sigma: a.noise_sigma,
        blur_sigma_px: a.blur_sigma_px,
        jpeg_quality: a.jpeg_quality,
    };
    let altitude = parse_range(&a.altitude_range_m, "altitude-range-m")?;
    let marker = crate::marker_file::marker_of(&a.marker)?;
    Ok(Options {
        horizon: HorizonOptions {
            occlusion: a.occlusion,
            look: a.look,
            surface: a.surface,
            no_horizon_fraction: a.no_horizon_fraction,
            vibration: !a.no_vibration,
            sensor,
            ..HorizonOptions::default()
        },
        runway: RunwayOptions {
            width_m: a.runway_width_m,
            length_m: a.runway_length_m,
            no_runway_fraction: a.no_runway_fraction,
            sensor,
            ..RunwayOptions::default()
        },
        target: TargetOptions {
            outline: marker.outline_xy(),
            altitude_m: altitude,
            no_target_fraction: a.no_target_fraction,
            sensor,
            ..TargetOptions::default()
        },
        marker_toml: marker.to_toml_string(),
    })
}

/// Frame `i` of the set (named `name`): its scene, its truth record, and the generator the
/// render then draws its noise from.
fn scene_of(
    a: &RenderArgs,
    o: &Options,
    camera: &Camera,
    i: u64,
    name: &str,
) -> Result<(Scene, serde_json::Value, ChaCha8Rng)> {
    let mut rng = frame_rng(a.seed, i);
    let (scene, truth) = match a.kind {
        Kind::Horizon => {
            let (s, t) = if a.sequence_length <= 1 {
                horizon_scene(camera, &o.horizon, &mut rng, name)
            } else {
                // the scene is the independent set's frame of the sequence's number; the
                // vibration and the noise are this frame's
                rng = frame_rng(a.seed ^ SEQUENCE_FRAMES, i);
                horizon_sequence_scene(
                    camera,
                    &o.horizon,
                    &frame_rng(a.seed, i / a.sequence_length),
                    &mut rng,
                    name,
                )
            };
            (s, serde_json::to_value(t)?)
        }
        Kind::Runway => {
            let (s, t) = match a.sequence_step_m {
                None => runway_scene(camera, &o.runway, &mut rng, name),
                Some(step_m) => runway_sequence_scene(
                    camera,
                    &o.runway,
                    &frame_rng(a.seed, u64::MAX),
                    &mut rng,
                    SequenceStep { index: i, step_m },
                    name,
                ),
            };
            (s, serde_json::to_value(t)?)
        }
        Kind::Target => {
            let (s, t) = target_scene(camera, &o.target, &mut rng, name);
            (s, serde_json::to_value(t)?)
        }
    };
    Ok((scene, truth, rng))
}

fn pair(v: &serde_json::Value) -> Option<[f64; 2]> {
    Some([v.get(0)?.as_f64()?, v.get(1)?.as_f64()?])
}

/// Draws whatever a truth record holds: horizon line, runway corners and edges, T outline.
pub(crate) fn draw_truth(img: &mut image::RgbImage, t: &serde_json::Value) {
    if let (Some(a), Some(b)) = (pair(&t["line"]["p0"]), pair(&t["line"]["p1"])) {
        overlay::segment(img, a, b, overlay::GREEN);
    }
    if let Some(c) = t["corners_px"].as_array() {
        // the runway outline: threshold, right edge, far end, left edge
        let pts: Vec<[f64; 2]> = c.iter().filter_map(pair).collect();
        if pts.len() == 4 {
            overlay::polygon(img, &pts, overlay::GREEN);
        }
        for (k, p) in c.iter().enumerate() {
            if let Some(p) = pair(p) {
                overlay::point(img, p, if k < 2 { overlay::RED } else { overlay::YELLOW });
            }
        }
    }
    if let Some(o) = t["outline_px"].as_array() {
        let pts: Vec<[f64; 2]> = o.iter().filter_map(pair).collect();
        overlay::polygon(img, &pts, overlay::GREEN);
    }
    if let Some(p) = pair(&t["origin_px"]) {
        overlay::point(img, p, overlay::RED);
    }
    if let Some(d) = t["distractors"].as_array() {
        for x in d {
            if let Some(p) = pair(&x["center_px"]) {
                overlay::point(img, p, overlay::CYAN);
            }
        }
    }
}
