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
    let mut hd = RegionDetector::new(RegionParams::first_step_only(), cam.width, cam.height);
    let mut search = StripSearch::new(
        SearchParams {
            strips: 8,
            ..SearchParams::default()
        },
        cam.width,
        cam.height,
    );
    let mut columns = alight_detect::horizon::prior::PriorDetector::new(
        alight_detect::horizon::prior::PriorParams {
            band_px: 0.45 * cam.height as f64,
            ..alight_detect::horizon::prior::PriorParams::paper()
        },
    );
    let level = alight_geometry::Line2::new(cam.cy, std::f64::consts::FRAC_PI_2);
    let sky = nalgebra::Point2::new(cam.cx, 0.0);
    let col = columns
        .detect(&img, Some((level, sky)), alight_detect::Frames::Independent)
        .ok()
        .flatten();
    let mut horizons = hd.candidates(&img, 5).unwrap_or_default();
    if let Some(c) = col {
        println!("(column-step horizon last)");
        horizons.push(c);
    }
    for hz in horizons {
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
