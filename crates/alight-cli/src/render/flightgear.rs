//! `alight render runway --world flightgear`: approach frames rendered by FlightGear from
//! poses alight draws, with the same `truth.jsonl` fields as the built-in renderer (the runway's
//! corners from FlightGear's airport data on its scenery's heights), so that `alight eval
//! runway` scores the detectors on imagery this project did not draw.

use alight_geometry::Camera;
use alight_sim::flightgear::native_fdm::Placement;
use alight_sim::flightgear::placement;
use alight_sim::flightgear::session::{FlightGear, ViewParams};
use alight_sim::scenario::{approach_pose, frame_rng, runway_truth, RunwayOptions, SensorChoice};
use anyhow::{Context, Result};

use crate::world_arg::FlightGearArgs;

use std::io::Write;
use std::path::Path;

/// FlightGear's frame at `at`: FlightGear started there for the first frame (its files in
/// `work`), settled after a move to another runway (`moved`).
fn shoot(
    session: &mut Option<FlightGear>,
    view: &ViewParams,
    work: &Path,
    at: &Placement,
    moved: bool,
) -> Result<image::RgbImage> {
    Ok(match session.as_mut() {
        Some(s) if !moved => s.shoot(at)?,
        Some(s) => {
            s.settle(at)?;
            s.shoot(at)?
        }
        None => {
            eprintln!("alight: starting FlightGear");
            let s = session.insert(FlightGear::start(view, work, at)?);
            s.shoot(at)?
        }
    })
}

/// Renders `count` frames of approaches to `fg`'s runways into `out`, as `alight render runway`
/// does for its own world.
pub fn render_runways(
    fg: &FlightGearArgs,
    camera: &Camera,
    camera_name: &str,
    count: u64,
    seed: u64,
    out: &Path,
    overlay: bool,
) -> Result<()> {
    let view = fg.view(camera, camera_name)?;
    let runways = fg.runways()?;
    let mut truth_file = super::open_set(out, camera, overlay)?;
    let work = out.join("flightgear");
    // every frame's pose first: a runway's frames are rendered together, FlightGear moved there
    // once
    let mut plan: Vec<(usize, u64)> = (0..count)
        .map(|i| ((i as usize) % runways.len(), i))
        .collect();
    plan.sort_by_key(|&(r, i)| (r, i));
    let bar = crate::progress::frames_bar(count as usize);
    let mut session: Option<FlightGear> = None;
    let mut current = usize::MAX;
    for (r, i) in plan {
        let rw = &runways[r];
        let o = RunwayOptions {
            width_m: rw.end.width_m,
            length_m: rw.length_m(),
            sensor: SensorChoice {
                clean: true,
                ..SensorChoice::default()
            },
            ..RunwayOptions::default()
        };
        let name = format!("{i:04}.png");
        let mut rng = frame_rng(seed, i);
        let (pose, attitude) = approach_pose(&o, &mut rng);
        let at = placement(&rw.frame, &pose);
        let moved = current != r;
        current = r;
        let frame = shoot(&mut session, &view, &work, &at, moved)?;
        let truth = runway_truth(
            camera,
            &pose,
            &attitude,
            &rw.corners_m(),
            (o.width_m, o.length_m),
            true,
            &name,
            // FlightGear's sea is at the ellipsoid, as its scenery's heights are
            rw.frame.origin.height_m,
        );
        let mut v = serde_json::to_value(truth)?;
        v["world"] = "flightgear".into();
        v["airport"] = rw.end.airport.clone().into();
        v["runway"] = rw.end.ident.clone().into();
        if overlay {
            let mut drawn = frame.clone();
            super::draw_truth(&mut drawn, &v);
            crate::overlay::save(&drawn, &out.join("overlay"), &name)?;
        }
        alight_image::io::write_png(frame, &out.join(&name))?;
        // written as each frame comes (grouped by runway): a long set stopped part-way keeps
        // what it has
        writeln!(truth_file, "{}", serde_json::to_string(&v)?).context("truth.jsonl")?;
        truth_file.flush().context("truth.jsonl")?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    drop(session);
    eprintln!(
        "alight: wrote {count} FlightGear frames, camera.toml and truth.jsonl to {}",
        out.display()
    );
    Ok(())
}
