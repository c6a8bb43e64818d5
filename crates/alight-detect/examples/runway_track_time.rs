//! Times the runway tracker frame by frame over a rendered set (a sequence):
//! `cargo run --release -p alight-detect --example runway_track_time -- DIR`.
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_geometry::Camera;

fn main() {
    let dir = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .expect("usage: runway_track_time DIR"),
    );
    let cam = Camera::from_toml_str(
        &std::fs::read_to_string(dir.join("camera.toml")).expect("camera.toml"),
    )
    .expect("camera");
    let mut det = RunwayDetector::new(RunwayParams::default(), cam);
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .expect("folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    names.sort();
    for p in names {
        let img = alight_image::io::read_gray(&p).expect("frame");
        let t = std::time::Instant::now();
        let r = det.track(&img).expect("size");
        println!(
            "{} {:.2} ms found={} conf={:.2}",
            p.file_name().unwrap().to_string_lossy(),
            t.elapsed().as_secs_f64() * 1e3,
            r.is_some(),
            r.map_or(0.0, |r| r.confidence)
        );
    }
}
