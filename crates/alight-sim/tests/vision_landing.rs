//! The whole loop: frames rendered from the true state, the runway and horizon detectors on
//! them, the cascaded autopilot on their estimates, the Aerosonde flying.

use alight_control::cascade::{Gains, Guidance};
use alight_geometry::Camera;
use alight_sim::fixed_wing::Airframe;
use alight_sim::landing::{fly, Approach, Outcome};
use alight_sim::scenario::{frame_rng, runway_scene, RunwayOptions};
use alight_sim::vision_nav::{VisionNav, VisionParams};

#[test]
fn a_vision_guided_landing() {
    let cam = Camera::from_hfov(360, 240, 40.0).unwrap();
    let (scene, _) = runway_scene(&cam, &RunwayOptions::default(), &mut frame_rng(5, 0), "");
    let a = Airframe::aerosonde();
    let ap = Approach::default();
    let alpha_trim = alight_sim::fixed_wing::trim(&a, ap.airspeed, -ap.glide)
        .unwrap()
        .alpha;
    let p = VisionParams {
        alpha_trim,
        ..VisionParams::default()
    };
    let mut nav = VisionNav::new(p, cam, scene, frame_rng(5, 1));
    let t0 = std::time::Instant::now();
    let f = fly(
        &a,
        &ap,
        Guidance::Scheduled,
        Gains::default(),
        |t, s, va| nav.step(t, s, va),
    )
    .unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let sim = f.log.last().map_or(0.0, |k| k.time_s);
    eprintln!(
        "vision: {:?} {:?}; max bank last 100 m {:.2}; {:?}; {sim:.1} s simulated in {wall:.2} s",
        f.outcome, f.touchdown, f.max_abs_bank_last_100m_deg, nav.stats
    );
    // measured (seed 5, a 40 deg camera): landed 175 m past the threshold, 0.03 m off the
    // centreline, sink 0.51 m/s, bank within 1.5 deg over the last 100 m; 122 runway and 574
    // horizon fixes (the last 8 s past the threshold are flown on the autopilot's velocity and
    // the horizon: the threshold is under the nose)
    let td = f.touchdown.expect("touches down");
    assert!(
        (100.0..=400.0).contains(&td.along_m),
        "along {}",
        td.along_m
    );
    assert!(td.lateral_m.abs() <= 3.0, "lateral {}", td.lateral_m);
    assert!(td.sink_rate_mps <= 1.2, "sink {}", td.sink_rate_mps);
    assert!(f.max_abs_bank_last_100m_deg <= 5.0);
    assert!(nav.stats.runway_fixes > 100 && nav.stats.horizon_fixes > 400);
    assert_eq!(f.outcome, Outcome::Landed);
}
