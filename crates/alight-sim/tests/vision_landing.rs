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

/// The default approach of the Aerosonde by a 40 deg camera over the runway scene of seed 5:
/// the camera, the scene, the airframe, the approach and the vision trimmed for it.
fn default_approach() -> (
    Camera,
    alight_sim::scenario::Scene,
    Airframe,
    Approach,
    VisionParams,
) {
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
    (cam, scene, a, ap, p)
}

#[test]
fn a_vision_guided_landing() {
    let (cam, scene, a, ap, p) = default_approach();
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

/// Another renderer's frames: the built-in scene shot with a generator of its own, counting
/// what it is asked for, and failing from frame `fail_at` on.
struct Other {
    scene: alight_sim::scenario::Scene,
    rays: alight_sim::render::Rays,
    rng: rand_chacha::ChaCha8Rng,
    asked: std::rc::Rc<std::cell::Cell<usize>>,
    fail_at: usize,
}

impl alight_sim::vision_nav::FrameSource for Other {
    fn frame(
        &mut self,
        pose: &alight_sim::render::CameraPose,
    ) -> Result<alight_image::GrayImage, alight_sim::SimError> {
        let n = self.asked.get();
        self.asked.set(n + 1);
        if n >= self.fail_at {
            return Err(alight_sim::SimError::FlightModel {
                reason: format!("the other renderer stopped at frame {n}"),
            });
        }
        self.scene.pose = *pose;
        alight_sim::scenario::shoot_rays(&self.scene, &self.rays, &mut self.rng)
    }
}

fn on_other_frames(fail_at: usize) -> (Result<Flight, alight_sim::SimError>, usize, usize) {
    use alight_sim::landing::{fly_with, Cascade};
    let (cam, scene, a, ap, p) = default_approach();
    let asked = std::rc::Rc::new(std::cell::Cell::new(0));
    let other = Other {
        scene: scene.clone(),
        rays: alight_sim::render::Rays::one_per_pixel(&cam),
        rng: frame_rng(77, 1),
        asked: asked.clone(),
        fail_at,
    };
    let width = alight_detect::runway::RunwayParams::default().model.width_m;
    let nav = VisionNav::with_source(p, cam, scene, frame_rng(5, 1), Box::new(other), width);
    let mut pilot = Cascade::new(&a, &ap, Guidance::Scheduled, Gains::default(), nav).unwrap();
    let flight = fly_with(&a, &ap, &mut pilot);
    let frames = pilot.estimator.stats.frames;
    (flight, asked.get(), frames)
}

#[test]
fn a_landing_on_another_renderers_frames_looks_at_each_of_them_whole() {
    let (flight, asked, frames) = on_other_frames(usize::MAX);
    let f = flight.expect("flies");
    assert_eq!(f.outcome, Outcome::Landed, "{:?}", f.touchdown);
    let td = f.touchdown.unwrap();
    assert!((100.0..=400.0).contains(&td.along_m) && td.lateral_m.abs() <= 3.0);
    // every frame is the source's, and whole (no band frames of the built-in renderer)
    assert_eq!(asked, frames);
    let sim_s = f.log.last().unwrap().time_s;
    let rate = VisionParams::default()
        .horizon_hz
        .max(VisionParams::default().runway_hz);
    assert!(
        (asked as f64 - sim_s * rate).abs() <= 2.0,
        "{asked} frames in {sim_s} s"
    );
}

#[test]
fn frames_that_stop_coming_stop_the_flight_with_the_reason() {
    let (flight, asked, _) = on_other_frames(20);
    let e = flight.expect_err("the frames stopped");
    assert!(e.to_string().contains("stopped at frame 20"), "{e}");
    assert_eq!(asked, 21);
}
