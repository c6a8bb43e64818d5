//! Horizon detectors per frame at 480x480 on one core, on a rendered sea horizon with an island:
//! the tracker in tracking mode (the speed figure), and each method from scratch. Then the
//! tracker and the region method on a real infrared frame (384x288, `../shared/data`, skipped
//! when absent), where the region method's line is followed by the ramp's end
//! (`horizon::knee`).

use alight_detect::horizon::edge::{EdgeDetector, EdgeParams};
use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::Frames;
use alight_geometry::attitude::predicted_horizon;
use alight_geometry::frames::Mount;
use alight_geometry::Camera;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, horizon_scene, shoot, HorizonOptions, Look, Occlusion, Surface,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn horizon(c: &mut Criterion) {
    let cam = Camera::from_hfov(480, 480, 60.0).unwrap();
    let o = HorizonOptions {
        occlusion: Occlusion::Island,
        look: Look::Visible,
        surface: Surface::Sea,
        ..HorizonOptions::default()
    };
    let mut rng = frame_rng(2, 0);
    let (scene, truth) = horizon_scene(&cam, &o, &mut rng, "f");
    let img = shoot(&scene, &cam, &RenderParams { supersample: 2 }, &mut rng).unwrap();
    let prior = predicted_horizon(
        &cam,
        &Mount::Forward,
        truth.prior_roll_deg.to_radians(),
        truth.prior_pitch_deg.to_radians(),
        truth.height_m,
    );
    let mut g = c.benchmark_group("horizon");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    g.throughput(Throughput::Elements(1));
    let mut tracker = HorizonTracker::new(RegionParams::default(), 480, 480);
    assert!(
        tracker.step(&img, Frames::Sequence).unwrap().is_some(),
        "the tracker initialises"
    );
    g.bench_function("auto_tracking_480", |b| {
        b.iter(|| tracker.step(&img, Frames::Sequence).unwrap().is_some())
    });
    let mut region = RegionDetector::new(RegionParams::default(), 480, 480);
    g.bench_function("region_480", |b| {
        b.iter(|| region.detect(&img).unwrap().is_some())
    });
    // the ramp-end search alone, from the region method's line: on this visible frame the sky's
    // first end is a step, so it gives up after its coarse pass (region_480 includes it)
    let hz = region.detect(&img).unwrap().unwrap();
    let mut knee = alight_detect::horizon::knee::KneeSearch::new(Default::default());
    g.bench_function("knee_480", |b| {
        b.iter(|| {
            knee.find(&img, &hz.line, &hz.sky_point, None, Some(4.0), 6.0)
                .is_some()
        })
    });
    let mut edge = EdgeDetector::new(EdgeParams::default(), 480, 480).unwrap();
    g.bench_function("edge_480", |b| {
        b.iter(|| edge.detect(&img).unwrap().is_some())
    });
    let mut p = PriorDetector::new(PriorParams::default());
    g.bench_function("prior_480", |b| {
        b.iter(|| {
            p.detect(&img, prior, Frames::Independent)
                .unwrap()
                .is_some()
        })
    });
    let mut paper = PriorDetector::new(PriorParams::paper());
    g.bench_function("prior_paper_480", |b| {
        b.iter(|| {
            paper
                .detect(&img, prior, Frames::Independent)
                .unwrap()
                .is_some()
        })
    });
    let mut pt = PriorDetector::new(PriorParams::default());
    pt.detect(&img, prior, Frames::Sequence).unwrap();
    g.bench_function("prior_tracking_480", |b| {
        b.iter(|| pt.detect(&img, prior, Frames::Sequence).unwrap().is_some())
    });
    let ir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/real/infrared-horizon/images/2021-08-29-20-39-20.png");
    match image::open(&ir) {
        Ok(f) => {
            let f = f.to_luma8();
            let (w, h) = f.dimensions();
            let mut tracker = HorizonTracker::new(RegionParams::default(), w, h);
            assert!(tracker.step(&f, Frames::Sequence).unwrap().is_some());
            g.bench_function("auto_tracking_infrared_384x288", |b| {
                b.iter(|| tracker.step(&f, Frames::Sequence).unwrap().is_some())
            });
            let mut region = RegionDetector::new(RegionParams::default(), w, h);
            g.bench_function("region_infrared_384x288", |b| {
                b.iter(|| region.detect(&f).unwrap().is_some())
            });
        }
        Err(e) => eprintln!("{}: {e}; the infrared benchmarks are skipped", ir.display()),
    }
    g.finish();
}

criterion_group!(benches, horizon);
criterion_main!(benches);
