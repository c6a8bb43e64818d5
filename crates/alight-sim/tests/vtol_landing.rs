//! The VTOL landing in closed loop: frames rendered from the true state, the T found in them,
//! the estimator and the cascade acting on what vision says; judged by the truth.

use alight_sim::landing::Outcome;
use alight_sim::vtol::{fly_vtol, VtolScenario};
use nalgebra::Vector3;

#[test]
fn lands_on_the_t_from_ten_metres_in_wind() {
    // measured on these seeds: 0.018 and 0.041 m from the T's centre, 0.43 and 0.41 m/s at
    // contact, vision fixes a median 0.036 and 0.089 m off the truth (the bar: 0.3 m in
    // 95% of runs)
    for (seed, wind) in [(11, [0.0, 2.0, 0.0]), (12, [3.5, -3.5, 0.0])] {
        let sc = VtolScenario {
            wind_ned: Vector3::from(wind),
            ..VtolScenario::default()
        };
        let f = fly_vtol(&sc, seed, |_| {}).unwrap();
        let td = f.touchdown.expect("a touchdown");
        eprintln!(
            "seed {seed}: {:?}, {:.3} m off, {:.2} m/s, tilt {:.1} deg, {} fixes of {} frames, median fix error {:.3} m",
            f.outcome, td.error_m, td.descent_mps, td.tilt_deg, f.vision.fixes, f.vision.frames,
            f.vision.median_fix_error_m
        );
        assert_eq!(f.outcome, Outcome::Landed);
        assert!(td.error_m <= 0.2, "seed {seed}: {} m off the T", td.error_m);
        assert!(td.descent_mps <= 0.6 && td.tilt_deg <= 8.0);
        assert!(
            f.vision.fixes * 2 >= f.vision.frames,
            "the T is seen in most frames"
        );
        assert!(f.vision.median_fix_error_m <= 0.15);
    }
}

#[test]
fn bad_numbers_are_refused() {
    let sc = VtolScenario {
        start_height_m: f64::NAN,
        ..VtolScenario::default()
    };
    assert!(fly_vtol(&sc, 1, |_| {}).is_err());
}
