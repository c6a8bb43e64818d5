//! Horizon detectors on rendered sea horizons with islands, visible and infrared, with the
//! attitude-sensor noise of Kim et al. (roll +-0.5 deg, horizon +-3 px): the line against the exact
//! truth (mean vertical error over the columns), and roll and pitch from it.

mod common;

use alight_detect::horizon::prior::{PriorDetector, PriorParams};
use alight_detect::horizon::region::{RegionDetector, RegionParams};
use alight_detect::horizon::Horizon;
use alight_detect::Frames;
use alight_geometry::attitude::{attitude_from_horizon, predicted_horizon};
use alight_geometry::frames::Mount;
use alight_geometry::{Camera, Line2};
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, horizon_scene, horizon_sequence_scene, shoot, HorizonOptions, Look, Occlusion,
    Surface,
};
use alight_sim::truth::HorizonTruth;
use common::median;

fn mean_vertical_error(a: &Line2, b: &Line2, w: u32) -> f64 {
    let e: Vec<f64> = (0..w)
        .step_by(4)
        .map(|u| (a.v_at(u as f64).unwrap() - b.v_at(u as f64).unwrap()).abs())
        .collect();
    e.iter().sum::<f64>() / e.len() as f64
}

/// The attitude sensor's prior of a rendered frame: the predicted line and its sky side.
fn prior_of(cam: &Camera, truth: &HorizonTruth) -> Option<(Line2, nalgebra::Point2<f64>)> {
    predicted_horizon(
        cam,
        &Mount::Forward,
        truth.prior_roll_deg.to_radians(),
        truth.prior_pitch_deg.to_radians(),
        truth.height_m,
    )
}

/// Roll and pitch errors (degrees, absolute) of the attitude from a detected horizon.
fn attitude_errors(cam: &Camera, h: &Horizon, truth: &HorizonTruth) -> (f64, f64) {
    let a = attitude_from_horizon(
        cam,
        &Mount::Forward,
        &h.line,
        &h.covariance,
        &h.sky_point,
        Some(truth.height_m),
    )
    .unwrap();
    (
        (a.roll.to_degrees() - truth.roll_deg).abs(),
        (a.pitch.to_degrees() - truth.pitch_deg).abs(),
    )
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
            let prior = prior_of(&cam, &truth);
            n += 1;
            let Some(h) = det.detect(&img, prior, Frames::Independent).unwrap() else {
                continue;
            };
            found += 1;
            let t = truth.line.unwrap();
            let tl = Line2::new(t.rho, t.theta);
            if mean_vertical_error(&h.line, &tl, cam.width) <= 1.0 {
                good += 1;
            }
            roll_err.push(attitude_errors(&cam, &h, &truth).0);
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
    for i in 0..20 {
        let mut rng = frame_rng(8, i);
        let (scene, truth) = horizon_scene(&cam, &o, &mut rng, "f");
        assert!(!truth.present);
        let img = shoot(&scene, &cam, &RenderParams { supersample: 2 }, &mut rng).unwrap();
        false_alarms += det.detect(&img).unwrap().is_some() as u32;
    }
    // measured: 1 of 20 (the whole search abstains below a confidence of 0.1)
    assert!(
        false_alarms <= 2,
        "{false_alarms} of 20 frames without a horizon got one"
    );
}

/// One of Kim et al.'s scene kinds, rendered with their sensor noise, for each parameter set: how
/// many frames the prior method got right (a line within 1 px on average over the columns where a
/// horizon counts; an abstention or such a line where it is too faint to count; an abstention
/// where none is in view), and the roll and pitch errors of the found lines, degrees.
fn paper_kind(
    occlusion: Occlusion,
    look: Look,
    params: &[PriorParams],
    count: u64,
) -> Vec<(usize, Vec<f64>, Vec<f64>)> {
    let cam = Camera::from_hfov(320, 240, 60.0).unwrap();
    let o = HorizonOptions {
        occlusion,
        look,
        ..HorizonOptions::default()
    };
    let mut dets: Vec<PriorDetector> = params.iter().map(|p| PriorDetector::new(*p)).collect();
    let mut out = vec![(0, vec![], vec![]); params.len()];
    for i in 0..count {
        let mut rng = frame_rng(41, i);
        let (scene, truth) = horizon_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams { supersample: 3 }, &mut rng).unwrap();
        let band = PriorParams::band_for_error(&cam, truth.prior_error_deg.to_radians(), 3.0);
        let prior = prior_of(&cam, &truth);
        for (det, (right, roll_err, pitch_err)) in dets.iter_mut().zip(out.iter_mut()) {
            det.set_band_px(band);
            let found = det.detect(&img, prior, Frames::Independent).unwrap();
            *right += is_right(&found, &truth, &cam) as usize;
            if let (Some(h), true) = (&found, truth.present) {
                let (r, p) = attitude_errors(&cam, h, &truth);
                roll_err.push(r);
                pitch_err.push(p);
            }
        }
    }
    out
}

/// Whether a detection is right: a line within 1 px on average over the columns of the truth's
/// (the horizon's, or a faint one's), or an abstention where no horizon counts.
fn is_right(found: &Option<Horizon>, truth: &HorizonTruth, cam: &Camera) -> bool {
    let exact = truth.line.as_ref().map(|t| Line2::new(t.rho, t.theta));
    match found {
        Some(h) => exact.is_some_and(|t| mean_vertical_error(&h.line, &t, cam.width) <= 1.0),
        None => !truth.present,
    }
}

#[test]
fn the_papers_four_kinds_visible_and_infrared_to_a_pixel() {
    // Kim et al.'s kinds (cloud; a near island; near and remote islands; a near coast with
    // boats), each visible and infrared, with their noise (+-0.5 deg roll, +-3 px) and the band
    // derived from that error, 25 frames a kind at 320x240. Measured: ours 25 of 25 on every
    // kind (24-25 before the onset's far search), the paper's method 21-25; median roll
    // 0.010-0.023 deg, pitch 0.012-0.035 deg.
    let count = 25;
    let mut table = String::new();
    let (mut rolls, mut pitches) = (vec![], vec![]);
    let (mut worst, mut ours_total, mut paper_total) = (usize::MAX, 0, 0);
    for occlusion in [
        Occlusion::Cloud,
        Occlusion::Island,
        Occlusion::Islands,
        Occlusion::Coast,
    ] {
        for look in [Look::Visible, Look::Infrared] {
            let mut r = paper_kind(
                occlusion,
                look,
                &[PriorParams::default(), PriorParams::paper()],
                count,
            );
            let (paper, _, _) = r.pop().unwrap();
            let (ours, mut roll, mut pitch) = r.pop().unwrap();
            table += &format!(
                "{occlusion:?} {look:?}: {ours}/{count} (the paper's method {paper}/{count}), \
                 median roll {:.3} deg, pitch {:.3} deg\n",
                median(&mut roll),
                median(&mut pitch)
            );
            worst = worst.min(ours);
            (ours_total, paper_total) = (ours_total + ours, paper_total + paper);
            rolls.extend(roll);
            pitches.extend(pitch);
        }
    }
    println!("{table}");
    assert!(worst + 1 >= count as usize, "{table}");
    assert!(ours_total >= paper_total, "{table}");
    assert!(
        median(&mut rolls) <= 0.1 && median(&mut pitches) <= 0.1,
        "{table}"
    );
}

#[test]
fn the_prior_tracker_holds_through_vibration_and_occlusion() {
    // Kim et al.'s tracking experiment: one scene of each kind, visible and infrared, the camera
    // vibrating about the attitude the sensor reports (+-0.5 deg of roll, +-3 px) frame to frame;
    // the prior method in tracking mode (the last inliers' stations in a narrow band, RANSAC again
    // every 10 frames and when the fit degrades) against the same frames one at a time. Measured
    // (320x240, 20 frames a scene): tracking 11, 20, 20, 19, 20, 20, 20, 20 of 20, one at a time
    // 11, 20, 20, 20, 20, 20, 20, 20 (the visible cloud scene's horizon is as faint as the 1 px
    // bar, either way; 10 and 10 before the onset's far search). Before the tracking band was twice
    // the prior's and a degraded tracked fit was searched again in the same frame: 8, 17, 17, 20,
    // 20, 20, 20, 16
    let cam = Camera::from_hfov(320, 240, 60.0).unwrap();
    let frames = 20;
    let mut table = String::new();
    let (mut tracked_total, mut single_total, mut largest_loss) = (0, 0, 0);
    for (k, occlusion) in [
        Occlusion::Cloud,
        Occlusion::Island,
        Occlusion::Islands,
        Occlusion::Coast,
    ]
    .into_iter()
    .enumerate()
    {
        for look in [Look::Visible, Look::Infrared] {
            let o = HorizonOptions {
                occlusion,
                look,
                ..HorizonOptions::default()
            };
            let base = frame_rng(43, k as u64);
            let mut tracker = PriorDetector::new(PriorParams::default());
            let mut single = PriorDetector::new(PriorParams::default());
            let (mut tracked_right, mut single_right) = (0, 0);
            for i in 0..frames {
                let mut rng = frame_rng(44, i);
                let (scene, truth) = horizon_sequence_scene(&cam, &o, &base, &mut rng, "f");
                let img = shoot(&scene, &cam, &RenderParams { supersample: 3 }, &mut rng).unwrap();
                let band =
                    PriorParams::band_for_error(&cam, truth.prior_error_deg.to_radians(), 3.0);
                tracker.set_band_px(band);
                single.set_band_px(band);
                let prior = prior_of(&cam, &truth);
                tracked_right += is_right(
                    &tracker.detect(&img, prior, Frames::Sequence).unwrap(),
                    &truth,
                    &cam,
                ) as usize;
                single_right += is_right(
                    &single.detect(&img, prior, Frames::Independent).unwrap(),
                    &truth,
                    &cam,
                ) as usize;
            }
            table += &format!(
                "{occlusion:?} {look:?}: tracking {tracked_right}/{frames}, one at a time \
                 {single_right}/{frames}\n"
            );
            largest_loss = largest_loss.max(single_right.saturating_sub(tracked_right));
            tracked_total += tracked_right;
            single_total += single_right;
        }
    }
    println!("{table}");
    // no kind loses more than a frame to tracking, nor all of them together more than two
    assert!(largest_loss <= 1, "{table}");
    assert!(tracked_total + 2 >= single_total, "{table}");
}
