//! The whole loop: frames rendered from the true state, the runway and horizon detectors on
//! them, the cascaded autopilot on their estimates, the Aerosonde flying.

use alight_control::cascade::{Gains, Guidance};
use alight_estimate::runway_nav::RunwayNavParams;
use alight_geometry::Camera;
use alight_sim::fixed_wing::Airframe;
use alight_sim::landing::{fly, Approach, Flight, Outcome};
use alight_sim::scenario::{frame_rng, runway_scene, RunwayOptions};
use alight_sim::vision_nav::{VisionNav, VisionParams};

/// The approach flown by the scheduled autopilot on `nav`'s estimates.
fn fly_on_vision(a: &Airframe, ap: &Approach, nav: &mut VisionNav) -> Flight {
    fly(a, ap, Guidance::Scheduled, Gains::default(), |t, s, va| {
        nav.step(t, s, va)
    })
    .unwrap()
}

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
        nav: RunwayNavParams {
            alpha_trim,
            ..RunwayNavParams::default()
        },
        ..VisionParams::default()
    };
    let mut nav = VisionNav::new(p, cam, scene, frame_rng(5, 1));
    let t0 = std::time::Instant::now();
    let f = fly_on_vision(&a, &ap, &mut nav);
    let wall = t0.elapsed().as_secs_f64();
    let sim = f.log.last().map_or(0.0, |k| k.time_s);
    eprintln!(
        "vision: {:?} {:?}; max bank last 100 m {:.2}; {:?}; {sim:.1} s simulated in {wall:.2} s",
        f.outcome, f.touchdown, f.max_abs_bank_last_100m_deg, nav.stats
    );
    // measured (seed 5, a 40 deg camera): landed 187 m past the threshold, 0.16 m off the
    // centreline, sink 0.44 m/s, bank within 1.5 deg over the last 100 m; 121 runway and 578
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

#[test]
fn frames_shot_in_the_tracker_s_band_fly_the_same_flight() {
    // The band is an optimisation only: every tick of the log (truth, estimates, commands) must
    // be what whole frames give, bit for bit, over a stretch of the approach with hundreds of
    // band frames and the whole-frame reshoots of the tracker's misses among them.
    let cam = Camera::from_hfov(360, 240, 40.0).unwrap();
    let (scene, _) = runway_scene(&cam, &RunwayOptions::default(), &mut frame_rng(6, 0), "");
    let a = Airframe::aerosonde();
    let ap = Approach {
        max_time_s: 30.0,
        start_lateral_m: 40.0,
        ..Approach::default()
    };
    let alpha_trim = alight_sim::fixed_wing::trim(&a, ap.airspeed, -ap.glide)
        .unwrap()
        .alpha;
    let flight = |band_frames: bool| {
        let p = VisionParams {
            nav: RunwayNavParams {
                alpha_trim,
                ..RunwayNavParams::default()
            },
            band_frames,
            ..VisionParams::default()
        };
        let mut nav = VisionNav::new(p, cam, scene.clone(), frame_rng(6, 1));
        (fly_on_vision(&a, &ap, &mut nav), nav.stats)
    };
    let (whole, whole_stats) = flight(false);
    let (band, band_stats) = flight(true);
    eprintln!("whole frames {whole_stats:?}\nband frames {band_stats:?}");
    assert!(band_stats.band_frames > 150, "{band_stats:?}");
    assert_eq!(whole_stats.band_frames, 0);
    assert_eq!(whole.log.len(), band.log.len());
    for (k, (w, b)) in whole.log.iter().zip(&band.log).enumerate() {
        assert_eq!(w, b, "tick {k}");
    }
    assert_eq!(whole_stats.frames, band_stats.frames);
    assert_eq!(whole_stats.horizon_fixes, band_stats.horizon_fixes);
}
