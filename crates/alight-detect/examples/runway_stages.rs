//! Which stage of the default runway detector loses a labelled runway: for each approach frame
//! of a runway label file (`tools/label_runways.py`), whether the horizon was found, whether a
//! search strip lies on the labelled edges (both within 4 px, mean over the labelled points) and
//! at what rank, and whether the detector reported a runway there.
//! `cargo run --release -p alight-detect --example runway_stages -- LABELS.jsonl IMAGES_DIR [shift]`.
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::runway::search::{SearchParams, StripSearch};
use alight_detect::runway::{horizon_frame, RunwayDetector, RunwayParams};
use alight_geometry::{Camera, Line2};
use nalgebra::Point2;

fn mean_distance(line: &Line2, pts: &[Point2<f64>]) -> f64 {
    pts.iter()
        .map(|p| line.signed_distance(p).abs())
        .sum::<f64>()
        / pts.len() as f64
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let (Some(labels), Some(dir)) = (a.first(), a.get(1)) else {
        eprintln!("usage: runway_stages LABELS.jsonl IMAGES_DIR [shift]");
        std::process::exit(2);
    };
    // `shift`: the horizon moved through the labelled vanishing point (is the search lost
    // because the edges do not meet on the detected horizon?)
    let shift = a.get(2).is_some_and(|s| s == "shift");
    let text = std::fs::read_to_string(labels).expect("labels");
    let (mut n, mut hz_ok, mut in_search, mut reported) = (0, 0, 0, 0);
    let mut ranks = Vec::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("json");
        if v["kind"] != "approach" || v["held_out"] == true {
            continue;
        }
        let pts = |k: &str| -> Vec<Point2<f64>> {
            v[k]["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| Point2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
                .collect()
        };
        let (left, right) = (pts("left"), pts("right"));
        let path = std::path::Path::new(dir).join(v["frame"].as_str().unwrap());
        let img = alight_image::io::read_gray(&path).expect("image");
        let cam = Camera::from_hfov(img.width(), img.height(), 60.0).unwrap();
        let mut hd = RegionDetector::new(RegionParams::first_step_only(), cam.width, cam.height);
        let mut search = StripSearch::new(SearchParams::default(), cam.width, cam.height);
        n += 1;
        let horizons = hd.candidates(&img, 5).unwrap_or_default();
        let mut best_rank = None;
        for hz in horizons.iter().take(1) {
            hz_ok += 1;
            let Some(mut hf) = horizon_frame(hz, &cam) else {
                continue;
            };
            if shift {
                let l = &v["left"]["line"];
                let r = &v["right"]["line"];
                let f = |x: &serde_json::Value, i: usize| x[i].as_f64().unwrap();
                let m = nalgebra::Matrix2::new(f(l, 0), f(l, 1), f(r, 0), f(r, 1));
                let vp = m.try_inverse().unwrap() * nalgebra::Vector2::new(-f(l, 2), -f(r, 2));
                hf.origin = Point2::from(vp);
            }
            for (k, s) in search.strips(&img, &hf).iter().enumerate() {
                let l = Line2::through(s.vp, s.threshold_left);
                let r = Line2::through(s.vp, s.threshold_right);
                let (Some(l), Some(r)) = (l, r) else { continue };
                if mean_distance(&l, &left) < 4.0 && mean_distance(&r, &right) < 4.0 {
                    best_rank = Some(k);
                    break;
                }
            }
        }
        if let Some(k) = best_rank {
            in_search += 1;
            ranks.push(k);
        }
        let mut det = RunwayDetector::new(RunwayParams::default(), cam);
        let found = det.detect(&img).ok().flatten();
        reported += found.is_some() as usize;
        println!(
            "{} strip rank {:?} reported {}",
            v["frame"].as_str().unwrap(),
            best_rank,
            found.is_some()
        );
    }
    println!("approach frames {n}: horizon {hz_ok}, true strip among the search's {in_search} (ranks {ranks:?}), reported {reported}");
}
