//! Horizon detectors on rendered sea horizons with islands, visible and infrared, with the
//! attitude-sensor noise of Kim et al. (roll +-0.5 deg, horizon +-3 px): the line against the exact
//! truth (mean vertical error over the columns), and roll and pitch from it.

use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_geometry::attitude::{attitude_from_horizon, predicted_horizon};
use alight_geometry::frames::Mount;
use alight_geometry::{Camera, Line2};
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, horizon_scene, shoot, HorizonOptions, Look, Occlusion, Surface,
};

fn mean_vertical_error(a: &Line2, b: &Line2, w: u32) -> f64 {
    let e: Vec<f64> = (0..w)
        .step_by(4)
        .map(|u| (a.v_at(u as f64).unwrap() - b.v_at(u as f64).unwrap()).abs())
        .collect();
    e.iter().sum::<f64>() / e.len() as f64
}

#[test]
fn prior_method_finds_occluded_horizons_to_a_pixel() {
    let cam = Camera::from_hfov(320, 240, 60.0).unwrap();
    let (mut found, mut good, mut n) = (0, 0, 0);
    let mut roll_err = Vec::new();
    for look in [Look::Visible, Look::Infrared] {
        let o = HorizonOptions {
            occlusion: Occlusion::Island,
            look,
            surface: Surface::Sea,
            ..HorizonOptions::default()
        };
        let mut det = PriorDetector::new(PriorParams::default());
        for i in 0..8 {
            let mut rng = frame_rng(5, i);
            let (scene, truth) = horizon_scene(&cam, &o, &mut rng, "f");
            let img = shoot(&scene, &cam, &RenderParams { supersample: 3 }, &mut rng).unwrap();
            let prior = predicted_horizon(
                &cam,
                &Mount::Forward,
                truth.prior_roll_deg.to_radians(),
                truth.prior_pitch_deg.to_radians(),
                truth.height_m,
            );
            n += 1;
            let Some(h) = det.detect(&img, prior, false).unwrap() else {
                continue;
            };
            found += 1;
            let t = truth.line.unwrap();
            let tl = Line2::new(t.rho, t.theta);
            if mean_vertical_error(&h.line, &tl, cam.width) <= 1.0 {
                good += 1;
            }
            let a = attitude_from_horizon(
                &cam,
                &Mount::Forward,
                &h.line,
                &h.covariance,
                &h.sky_point,
                Some(truth.height_m),
            )
            .unwrap();
            roll_err.push((a.roll.to_degrees() - truth.roll_deg).abs());
        }
    }
    assert!(
        found >= n - 1 && good >= n - 2,
        "found {found}, within 1 px {good}, of {n}"
    );
    roll_err.sort_by(f64::total_cmp);
    assert!(
        roll_err[roll_err.len() / 2] < 0.1,
        "median roll error {:?}",
        roll_err
    );
}

#[test]
fn region_method_abstains_without_a_horizon() {
    let cam = Camera::from_hfov(320, 240, 60.0).unwrap();
    let o = HorizonOptions {
        no_horizon_fraction: 1.0,
        ..HorizonOptions::default()
    };
    let mut det = RegionDetector::new(RegionParams::default(), 320, 240);
    let mut false_alarms = 0;
    for i in 0..10 {
        let mut rng = frame_rng(8, i);
        let (scene, truth) = horizon_scene(&cam, &o, &mut rng, "f");
        assert!(!truth.present);
        let img = shoot(&scene, &cam, &RenderParams { supersample: 2 }, &mut rng).unwrap();
        false_alarms += det.detect(&img).unwrap().is_some() as u32;
    }
    assert!(
        false_alarms <= 2,
        "{false_alarms} of 10 frames without a horizon got one"
    );
}
