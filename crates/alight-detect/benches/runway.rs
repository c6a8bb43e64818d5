//! Runway detectors per frame at 720x480 on one core, on a rendered approach sequence (as
//! `alight render runway --seed 41 --sequence-step-m 15` makes it): the default detector in
//! tracking mode over eight frames from a fix (the speed figure), from scratch, and
//! document 000's pipeline.

use alight_detect::runway::paper::{PaperDetector, PaperParams};
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_geometry::Camera;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{frame_rng, runway_sequence_scene, shoot, RunwayOptions, SequenceStep};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn runway(c: &mut Criterion) {
    let cam = Camera::runway_reference();
    let o = RunwayOptions::default();
    let base = frame_rng(41, u64::MAX);
    let frames: Vec<_> = (10..19)
        .map(|i| {
            let mut rng = frame_rng(41, i);
            let step = SequenceStep {
                index: i,
                step_m: 15.0,
            };
            let (scene, _) = runway_sequence_scene(&cam, &o, &base, &mut rng, step, "f");
            shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap()
        })
        .collect();
    let img = &frames[0];
    let mut g = c.benchmark_group("runway");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    let mut det = RunwayDetector::new(RunwayParams::default(), cam);
    let fix = det.detect(img).unwrap().expect("the detector acquires");
    g.throughput(Throughput::Elements(8));
    g.bench_function("default_tracking_720x480_8_frames", |b| {
        b.iter(|| {
            det.resume(fix.clone());
            frames[1..]
                .iter()
                .filter(|f| det.track(f).unwrap().is_some())
                .count()
        })
    });
    g.throughput(Throughput::Elements(1));
    let mut fresh = RunwayDetector::new(RunwayParams::default(), cam);
    g.bench_function("default_acquisition_720x480", |b| {
        b.iter(|| fresh.detect(img).unwrap().is_some())
    });
    let mut paper = PaperDetector::new(PaperParams::default(), 720, 480);
    g.bench_function("paper_720x480", |b| {
        b.iter(|| paper.detect(img).unwrap().is_some())
    });
    g.finish();
}

criterion_group!(benches, runway);
criterion_main!(benches);
