//! The closed loop's cost on one core at 360x240 (the speed figure is simulated seconds
//! per wall second ≥ 10): one camera frame rendered and exposed from an approach 600 m out, and
//! ten simulated seconds of the whole loop (render, runway and horizon vision, estimator,
//! autopilot, flight model) from 600 m, with horizon-only frames rendered in the tracker's band
//! (as the loop runs) and whole.

use alight_control::cascade::{Gains, Guidance};
use alight_estimate::runway_nav::RunwayNavParams;
use alight_geometry::Camera;
use alight_sim::fixed_wing::{trim, Airframe};
use alight_sim::landing::{fly, Approach};
use alight_sim::render::Rays;
use alight_sim::scenario::{frame_rng, runway_scene, shoot_rays, RunwayOptions};
use alight_sim::vision_nav::{camera_pose, VisionNav, VisionParams};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn closed_loop(c: &mut Criterion) {
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let cam = Camera::from_hfov(360, 240, 40.0).expect("camera");
    let airframe = Airframe::aerosonde();
    let ap = Approach {
        start_distance_m: 600.0,
        max_time_s: 10.0,
        ..Approach::default()
    };
    let trimmed = trim(&airframe, ap.airspeed, -ap.glide).expect("trim");
    let (scene, _) = runway_scene(&cam, &RunwayOptions::default(), &mut frame_rng(1, 0), "");
    let (start, _) = alight_sim::landing::start(&airframe, &ap).expect("start");
    let mut g = c.benchmark_group("closed_loop");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4))
        .sample_size(10);
    g.throughput(Throughput::Elements(1));
    let mut shot = scene.clone();
    shot.pose = camera_pose(&start);
    let mut rng = frame_rng(1, 2);
    // the loop's lens rays are computed once per flight, so they are outside the frame's cost
    let rays = Rays::one_per_pixel(&cam);
    g.bench_function("frame_render_360x240", |b| {
        b.iter(|| {
            one_core
                .install(|| shoot_rays(&shot, &rays, &mut rng))
                .expect("frame")
        })
    });
    // the loop as it runs, and with every frame rendered whole (`band_frames` off: the same
    // flight, bit for bit)
    for (name, band_frames) in [
        ("loop_10s_simulated", true),
        ("loop_10s_simulated_whole_frames", false),
    ] {
        let params = VisionParams {
            nav: RunwayNavParams {
                alpha_trim: trimmed.alpha,
                ..RunwayNavParams::default()
            },
            band_frames,
            ..VisionParams::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                one_core.install(|| {
                    let mut nav = VisionNav::new(params, cam, scene.clone(), frame_rng(1, 1));
                    fly(
                        &airframe,
                        &ap,
                        Guidance::Scheduled,
                        Gains::default(),
                        |t, s, va| nav.step(t, s, va),
                    )
                    .expect("flight")
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
