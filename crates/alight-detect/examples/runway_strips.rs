//! Prints the runway search's horizon candidates and the strips below each for one frame:
//! `cargo run --release -p alight-detect --example runway_strips -- IMAGE CAMERA.toml`.
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::runway::horizon_frame;
use alight_detect::runway::search::{SearchParams, StripSearch};
use alight_geometry::Camera;

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(path), Some(cam)) = (args.next(), args.next()) else {
        eprintln!("usage: runway_strips IMAGE CAMERA.toml");
        std::process::exit(2);
    };
    let img = alight_image::io::read_gray(std::path::Path::new(&path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let text = std::fs::read_to_string(&cam).unwrap_or_else(|e| {
        eprintln!("{cam}: {e}");
        std::process::exit(2)
    });
    let cam = Camera::from_toml_str(&text).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut hd = RegionDetector::new(RegionParams::default(), cam.width, cam.height);
    let mut search = StripSearch::new(
        SearchParams {
            strips: 8,
            ..SearchParams::default()
        },
        cam.width,
        cam.height,
    );
    for hz in hd.candidates(&img, 5).unwrap_or_default() {
        println!("horizon {:?} confidence {:.2}", hz.line, hz.confidence);
        let Some(hf) = horizon_frame(&hz, &cam) else {
            continue;
        };
        for s in search.strips(&img, &hf) {
            println!(
                "  strip vp ({:.1}, {:.1}) threshold ({:.1}, {:.1})-({:.1}, {:.1}) score {:.1}",
                s.vp.x,
                s.vp.y,
                s.threshold_left.x,
                s.threshold_left.y,
                s.threshold_right.x,
                s.threshold_right.y,
                s.score
            );
        }
    }
}
