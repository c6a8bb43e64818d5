//! Landing-target detectors per frame at 737x575 on one core, over eight rendered downward
//! views (as `alight render target --seed 43` makes them: distractors, glare on some, one in
//! eight without the T): the default pipeline (the speed figure) and document 001's.

use alight_detect::target::paper::{PaperParams, PaperTargetDetector};
use alight_detect::target::{TargetDetector, TargetParams};
use alight_geometry::Camera;
use alight_sim::scenario::target_frames;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn target(c: &mut Criterion) {
    let cam = Camera::target_reference();
    let frames = target_frames(&cam, 43, 8).unwrap();
    let mut g = c.benchmark_group("target");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20)
        .throughput(Throughput::Elements(frames.len() as u64));
    let mut det = TargetDetector::new(&cam, TargetParams::default()).unwrap();
    g.bench_function("default_737x575_8_frames", |b| {
        b.iter(|| {
            frames
                .iter()
                .filter(|f| det.detect(f).unwrap().target.is_some())
                .count()
        })
    });
    let mut paper = PaperTargetDetector::new(&cam, PaperParams::default()).unwrap();
    g.bench_function("paper_737x575_8_frames", |b| {
        b.iter(|| {
            frames
                .iter()
                .filter(|f| paper.detect(f).unwrap().target.is_some())
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, target);
criterion_main!(benches);
