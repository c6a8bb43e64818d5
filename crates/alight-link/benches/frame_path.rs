//! The fly runtime's frame path beside the detector alone, per frame at 737x575 on one core, over
//! eight rendered downward views (as `alight render target --seed 43` makes them): what the
//! runtime adds (the landing point, the vehicle's state at capture time, the message) is the
//! difference between the two.

use alight_detect::target::{TargetDetector, TargetParams};
use alight_geometry::Camera;
use alight_link::dialect::{MavMessage, ATTITUDE_DATA, LOCAL_POSITION_NED_DATA};
use alight_link::frame_path::VtolFramePath;
use alight_link::landing_target::Autopilot;
use alight_link::timesync::ClockOffset;
use alight_link::vehicle::VehicleState;
use alight_sim::scenario::target_frames;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn frame_path(c: &mut Criterion) {
    let cam = Camera::target_reference();
    let frames = target_frames(&cam, 43, 8).unwrap();
    // the autopilot's state, sampled at 50 Hz over the last second
    let mut vehicle = VehicleState::new();
    for k in 0..50u32 {
        let at = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 20 * k,
            roll: 0.02,
            pitch: -0.01,
            yaw: 0.5,
            rollspeed: 0.0,
            pitchspeed: 0.0,
            yawspeed: 0.0,
        });
        vehicle.update(1, &at, 20_000 * k as i64);
    }
    let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: 980,
        x: 1.0,
        y: 2.0,
        z: -4.0,
        vx: 0.0,
        vy: 0.0,
        vz: 0.0,
    });
    vehicle.update(1, &pos, 980_000);
    let clock = ClockOffset::new();
    let mut g = c.benchmark_group("fly");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20)
        .throughput(Throughput::Elements(frames.len() as u64));
    let mut det = TargetDetector::new(&cam, TargetParams::default()).unwrap();
    g.bench_function("detector_737x575_8_frames", |b| {
        b.iter(|| {
            frames
                .iter()
                .filter(|f| det.detect(f).unwrap().target.is_some())
                .count()
        })
    });
    let mut path = VtolFramePath::new(&cam, TargetParams::default(), Autopilot::Px4).unwrap();
    g.bench_function("frame_path_px4_737x575_8_frames", |b| {
        b.iter(|| {
            frames
                .iter()
                .filter(|f| {
                    path.process(f, 990_000, &vehicle, &clock)
                        .unwrap()
                        .message
                        .is_some()
                })
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, frame_path);
criterion_main!(benches);
