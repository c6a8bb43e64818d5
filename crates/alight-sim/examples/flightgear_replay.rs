//! Replays a flight's poses in FlightGear's view and times each frame: what FlightGear's draw
//! costs along an approach, pose by pose, with nothing else in the loop.
//!
//! `cargo run --release -p alight-sim --example flightgear_replay -- LOG.csv AIRPORT:RUNWAY
//! [EVERY] [OUT] [FLIGHTGEAR OPTIONS...]`: LOG.csv is `alight simulate`'s log of a flight in
//! that runway's frame; every EVERY-th row (default 10) is drawn through `scenarios/c172p.toml`'s
//! camera (640 x 480, 40 deg) from `/usr/share/games/flightgear`; each frame's wall time is
//! printed with the pose (x, y, height, roll, pitch, yaw), and the frames are written to OUT
//! when it is given.

use alight_sim::fixed_wing::State;
use alight_sim::flightgear::session::{FlightGear, ViewParams};
use alight_sim::flightgear::{airport, elevation, placement, Runway};
use alight_sim::vision_nav::camera_pose;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [log, spec, rest @ ..] = &args[..] else {
        return Err(
            "usage: flightgear_replay LOG.csv AIRPORT:RUNWAY [EVERY] [OUT] [FLIGHTGEAR OPTIONS...]"
                .into(),
        );
    };
    let every: usize = rest.first().map_or(Ok(10), |s| s.parse())?;
    let out = rest.get(1).map(PathBuf::from);
    let root = PathBuf::from("/usr/share/games/flightgear");
    let (icao, ident) = spec.split_once(':').ok_or("AIRPORT:RUNWAY")?;
    let end = airport::runway(&root.join("Airports/apt.dat.gz"), icao, ident)?;
    let h = elevation::scenery_heights(&root, &[end.threshold, end.far_end])?;
    let runway = Runway::new(end, h[0], h[1]);
    let text = std::fs::read_to_string(log)?;
    let poses = text
        .lines()
        .enumerate()
        .skip(1)
        .step_by(every)
        .map(|(n, l)| {
            let row: Vec<&str> = l.split(',').take(7).collect();
            let v = row
                .iter()
                .map(|x| x.parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .ok()
                .filter(|v| v.len() == 7 && v.iter().all(|x| x.is_finite()))
                .ok_or_else(|| format!("{log}: line {}: not a log row: {l:?}", n + 1))?;
            let deg = |i: usize| v[i].to_radians();
            let s = State {
                position: Vector3::new(v[1], v[2], -v[3]),
                velocity: Vector3::zeros(),
                attitude: UnitQuaternion::from_euler_angles(deg(4), deg(5), deg(6)),
                rates: Vector3::zeros(),
            };
            Ok((row.join(","), s))
        })
        .collect::<Result<Vec<(String, State)>, String>>()?;
    let mut view = ViewParams::new(root, 640, 480, 40.0);
    view.options = rest.iter().skip(2).cloned().collect();
    let work = std::env::temp_dir().join(format!("alight-fg-replay-{}", std::process::id()));
    let mut fg: Option<FlightGear> = None;
    println!("row,wall_s,time_s,x_m,y_m,height_m,roll_deg,pitch_deg,yaw_deg");
    for (i, (row, s)) in poses.iter().enumerate() {
        let at = placement(&runway.frame, &camera_pose(s));
        let clock = std::time::Instant::now();
        let session = match fg.as_mut() {
            Some(f) => f,
            None => fg.insert(FlightGear::start(&view, &work, &at)?),
        };
        let img = session.shoot(&at)?;
        println!("{},{:.2},{row}", i * every, clock.elapsed().as_secs_f64());
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir)?;
            img.save(dir.join(format!("{:05}.png", i * every)))?;
        }
    }
    Ok(())
}
