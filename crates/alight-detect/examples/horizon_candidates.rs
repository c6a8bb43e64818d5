//! Prints the region method's coarse and refined horizon candidates of one frame:
//! `cargo run --release -p alight-detect --example horizon_candidates -- IMAGE [COUNT]`.
use alight_detect::horizon::region::{RegionDetector, RegionParams};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: horizon_candidates IMAGE [COUNT]");
    let count: usize = args
        .next()
        .map_or(5, |c| c.parse().expect("COUNT is a number"));
    let img = match alight_image::io::read_gray(std::path::Path::new(&path)) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut d = RegionDetector::new(RegionParams::default(), img.width(), img.height());
    for c in d.coarse_candidates(&img, count) {
        println!("coarse {:?} separation {:.2}", c.line, c.separation);
    }
    match d.candidates(&img, count) {
        Ok(hs) => {
            for h in hs {
                println!("refined {:?} confidence {:.2}", h.line, h.confidence);
            }
        }
        Err(e) => eprintln!("{e}"),
    }
}
