//! Which stage of the default runway detector loses a rendered runway: for each frame of a
//! rendered set (`truth.jsonl` beside `camera.toml`, as `alight render runway` writes), the
//! horizon candidates, each search strip's sides against the truth's edges (mean distance of
//! the true corners from the strip's lines, pixels) and its threshold's depth against the true
//! threshold's, and what the detector reported.
//! `cargo run --release -p alight-detect --example runway_truth_stages -- DIR [FRAME...]`.
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::runway::search::{SearchParams, StripSearch};
use alight_detect::runway::{horizon_frame, RunwayDetector, RunwayParams};
use alight_geometry::runway::RunwayModel;
use alight_geometry::{Camera, Line2};
use nalgebra::Point2;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = a.first() else {
        eprintln!("usage: runway_truth_stages DIR [FRAME...]");
        std::process::exit(2);
    };
    let dir = std::path::Path::new(dir);
    let only = &a[1..];
    let cam =
        Camera::from_toml_str(&std::fs::read_to_string(dir.join("camera.toml")).unwrap()).unwrap();
    let text = std::fs::read_to_string(dir.join("truth.jsonl")).expect("truth");
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("json");
        let name = v["frame"].as_str().unwrap();
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let c: Vec<Point2<f64>> = v["corners_px"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Point2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        let width_m = v["runway_width_m"].as_f64().unwrap_or(30.0);
        let img = alight_image::io::read_gray(&dir.join(name)).expect("image");
        // the detector's own horizon: a line, no ridge followed
        let hp = RegionParams {
            trace_step_px: 0.0,
            ..RegionParams::first_step_only()
        };
        let mut hd = RegionDetector::new(hp, cam.width, cam.height);
        let mut search = StripSearch::new(SearchParams::default(), cam.width, cam.height);
        println!("{name}: truth threshold {:.1?} {:.1?}", c[0], c[1]);
        for (h, hz) in hd
            .candidates(&img, 2)
            .unwrap_or_default()
            .iter()
            .enumerate()
        {
            let Some(hf) = horizon_frame(hz, &cam) else {
                continue;
            };
            let depth = |p: &Point2<f64>| hf.down.dot(&(p - hf.origin));
            println!(
                "  horizon {h}: rho {:.1} theta {:.3} (true threshold depth {:.1})",
                hz.line.rho,
                hz.line.theta,
                depth(&c[0])
            );
            for (k, s) in search.strips(&img, &hf).iter().enumerate() {
                let (Some(l), Some(r)) = (
                    Line2::through(s.vp, s.threshold_left),
                    Line2::through(s.vp, s.threshold_right),
                ) else {
                    continue;
                };
                let dl = (l.signed_distance(&c[0]).abs() + l.signed_distance(&c[3]).abs()) / 2.0;
                let dr = (r.signed_distance(&c[1]).abs() + r.signed_distance(&c[2]).abs()) / 2.0;
                let bars = s
                    .bars
                    .map_or_else(|| "none".to_string(), |b| format!("{:.1}", depth(&b.0)));
                println!(
                    "    strip {k}: score {:.1} vp {:.1?} sides off {dl:.1} {dr:.1} px, threshold depth {:.1}, bars {bars}",
                    s.score,
                    s.vp,
                    depth(&s.threshold_left)
                );
            }
        }
        let params = RunwayParams {
            model: RunwayModel {
                width_m,
                length_m: 1000.0,
            },
            ..RunwayParams::default()
        };
        let mut det = RunwayDetector::new(params, cam);
        match det.detect(&img).ok().flatten() {
            Some(r) => println!(
                "  reported: threshold {:.1?} {:.1?} confidence {:.2}",
                r.corners_px[0].1, r.corners_px[1].1, r.confidence
            ),
            None => println!("  reported: none"),
        }
    }
}
