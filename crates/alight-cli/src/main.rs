//! `alight`: vision-based landing for unmanned aircraft. One subcommand per job.

// subcommands: none uses another; what two share is in the modules below them
mod bench;
mod calibrate;
mod eval;
mod fly;
mod gcs;
mod horizon;
mod render;
mod runway;
mod simulate;
mod target;

// shared by the subcommands
mod autopilot_arg;
mod camera_file;
mod clock;
mod detectors;
mod frames;
mod jsonl;
mod marker_file;
mod need;
mod output;
mod overlay;
mod progress;
mod report;
mod station;
mod stats;
mod world_arg;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "alight",
    version,
    about = "Vision-based landing for unmanned aircraft: horizon, runway and landing-target vision, pose, guidance"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the horizon and roll and pitch from it, in images or a Y4M stream.
    Horizon(horizon::HorizonArgs),
    /// Find the runway and the runway-relative state (angles and 6-DOF pose) in images or a Y4M stream.
    Runway(runway::RunwayArgs),
    /// Recognise the landing marker (the T) and the vehicle's 6-DOF pose relative to it, in images or a Y4M stream.
    Target(target::TargetArgs),
    /// Fly a vision-guided landing in closed loop (flight model, wind, rendered frames, detectors, autopilot).
    Simulate(simulate::SimulateArgs),
    /// Run beside an autopilot: live video in, detections out over MAVLink (PX4, ArduPilot).
    Fly(fly::FlyArgs),
    /// Score a detector on a labelled set (real frames or `alight render` output).
    Eval(eval::EvalArgs),
    /// Render scenes with exact truth: horizon, runway approach or landing target.
    Render(render::RenderArgs),
    /// Estimate an unknown lens's radial distortion from the horizon's bow across frames.
    Calibrate(calibrate::CalibrateArgs),
    /// Time every kernel and detector a frame, one thread (and a batch on N threads), on rendered or your own frames.
    Bench(bench::BenchArgs),
    /// The ground station: replay a recorded flight in the browser (live runs serve it with `--gcs`).
    Gcs(gcs::GcsArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Horizon(args) => horizon::run(&args),
        Command::Runway(args) => runway::run(&args),
        Command::Target(args) => target::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Fly(args) => fly::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Gcs(args) => gcs::run(&args),
        Command::Bench(args) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<need::Unmet>().is_some() => {
            eprintln!("alight: {e}");
            ExitCode::from(1)
        }
        Err(e) => {
            // one line, naming the input (each error carries its context)
            eprintln!("alight: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::from(2)
        }
    }
}
