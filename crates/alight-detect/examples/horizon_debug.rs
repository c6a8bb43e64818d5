//! Prints the region method's stages for one frame: `cargo run --release --example horizon_debug -- IMAGE`.
use alight_detect::horizon::region::{RegionDetector, RegionParams};

fn main() {
    let path = std::env::args().nth(1).expect("usage: horizon_debug IMAGE");
    let img = match alight_image::io::read_gray(std::path::Path::new(&path)) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut d = RegionDetector::new(RegionParams::default(), img.width(), img.height());
    let c = d.coarse(&img);
    println!("coarse: {c:?}");
    if let Some(c) = c {
        let r = d.refine(&img, &c.line, &c.sky_point, 16);
        println!(
            "refined: {:?}",
            r.map(|h| (h.line, h.confidence, h.inliers.len()))
        );
    }
}
