//! Runway detection and runway-relative pose on rendered approaches (720x480, 50 deg, the
//! issue's ranges, noise, blur and JPEG) against the renderer's exact truth; and the edge
//! template and document 000's pipeline against analytic images.

mod common;

use alight_detect::horizon::region::RegionParams;
use alight_detect::horizon::tracker::HorizonTracker;
use alight_detect::runway::measure::{measure_template, Station, TemplateStation};
use alight_detect::runway::paper::{PaperDetector, PaperParams};
use alight_detect::runway::{RunwayDetector, RunwayParams};
use alight_detect::Frames;
use alight_geometry::{Camera, Line2};
use alight_image::GrayImage;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{
    frame_rng, runway_scene, runway_sequence_scene, shoot, RunwayOptions, SequenceStep,
};
use alight_sim::truth::RunwayTruth;
use common::median;
use nalgebra::{Point2, Vector2};

/// Errors of one detection against its truth: worse threshold corner (px), heading, elevation,
/// lateral angle (deg), distance (%), and the document method's heading, elevation, lateral.
fn errors(r: &alight_detect::runway::Runway, t: &RunwayTruth) -> ([f64; 5], Option<[f64; 3]>) {
    let corner = (0..2)
        .map(|k| {
            let p = r.corners_px[k].1;
            ((p.x - t.corners_px[k][0]).powi(2) + (p.y - t.corners_px[k][1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max);
    let s = r.state;
    let full = [
        corner,
        (s.heading.to_degrees() - t.heading_deg).abs(),
        (s.elevation.to_degrees() - t.elevation_deg).abs(),
        (s.lateral.to_degrees() - t.lateral_deg).abs(),
        (s.distance_m.unwrap() / t.distance_m - 1.0).abs() * 100.0,
    ];
    let doc = r.document_state.map(|d| {
        [
            (d.heading.to_degrees() - t.heading_deg).abs(),
            (d.elevation.to_degrees() - t.elevation_deg).abs(),
            (d.lateral.to_degrees() - t.lateral_deg).abs(),
        ]
    });
    (full, doc)
}

#[test]
fn default_method_meets_the_approach_figures_and_abstains_without_a_runway() {
    let cam = Camera::runway_reference();
    let o = RunwayOptions {
        no_runway_fraction: 0.2,
        ..RunwayOptions::default()
    };
    let mut det = RunwayDetector::new(RunwayParams::default(), cam);
    let (mut present, mut found, mut absent, mut false_runways) = (0, 0, 0, 0);
    let mut full: [Vec<f64>; 5] = Default::default();
    let mut doc: [Vec<f64>; 3] = Default::default();
    for i in 0..70 {
        let mut rng = frame_rng(2027, i);
        let (scene, truth) = runway_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        let r = det.detect(&img).unwrap();
        if !truth.present {
            absent += 1;
            false_runways += r.is_some() as usize;
            continue;
        }
        present += 1;
        let Some(r) = r else { continue };
        found += 1;
        let (f, d) = errors(&r, &truth);
        for (v, x) in full.iter_mut().zip(f) {
            v.push(x);
        }
        if let Some(d) = d {
            for (v, x) in doc.iter_mut().zip(d) {
                v.push(x);
            }
        }
    }
    let rate = found as f64 / present as f64;
    // another strip (a dark field, the paint past the aiming point) taken for the runway
    let misplaced = full[0].iter().filter(|&&e| e > 5.0).count();
    let m: Vec<f64> = full.iter_mut().map(|v| median(v)).collect();
    let md: Vec<f64> = doc.iter_mut().map(|v| median(v)).collect();
    eprintln!(
        "runway: found {found}/{present} ({misplaced} misplaced), false {false_runways}/{absent}; medians: corner {:.2} px, \
         heading {:.3}, elevation {:.3}, lateral {:.3} deg, distance {:.2}%; document: heading \
         {:.3}, elevation {:.3}, lateral {:.3} deg",
        m[0], m[1], m[2], m[3], m[4], md[0], md[1], md[2]
    );
    assert!(absent >= 8, "the set holds frames without a runway");
    assert_eq!(
        false_runways, 0,
        "no runway is reported where there is none"
    );
    // measured on this set: 60/60 found (1 more than 5 px off), 0/10 false; corner 0.49 px, heading 0.021, elevation
    // 0.063, lateral 0.035 deg, distance 1.93% (on 200 other frames: 98.0% found, corner 0.32 px)
    assert!(rate >= 0.95, "found {rate}");
    assert!(
        misplaced <= 1,
        "{misplaced} found runways more than 5 px off"
    );
    assert!(m[0] <= 0.7, "corner median {}", m[0]);
    assert!(m[1] <= 0.05, "heading median {}", m[1]);
    assert!(m[2] <= 0.09, "elevation median {}", m[2]);
    assert!(m[3] <= 0.06, "lateral median {}", m[3]);
    assert!(m[4] <= 2.6, "distance median {}%", m[4]);
    // the document's small-angle vanishing-point angles, from the same detections, are coarser
    assert!(md[0] > m[1] && md[1] > m[2] && md[2] > m[3]);
}

#[test]
fn the_loop_s_camera_has_no_range_bias_at_mid_range() {
    // The closed loop's 360x240, 40 deg camera from 250 to 800 m: the distance's median signed
    // error. The edge templates once reached past the clear asphalt beside an edge into the
    // threshold bars, and every such fit put the edge 1.5-2 px inward there: +4.5% here (+11%
    // at 200-450 m over a light field, where the loop's landings fell short).
    let cam = Camera::from_hfov(360, 240, 40.0).unwrap();
    let o = RunwayOptions {
        distance_m: (250.0, 800.0),
        no_runway_fraction: 0.0,
        ..RunwayOptions::default()
    };
    let mut det = RunwayDetector::new(RunwayParams::default(), cam);
    let mut signed = Vec::new();
    for i in 0..40 {
        let mut rng = frame_rng(4049, i);
        let (scene, truth) = runway_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        if let Some(r) = det.detect(&img).unwrap() {
            signed.push((r.state.distance_m.unwrap() / truth.distance_m - 1.0) * 100.0);
        }
    }
    let found = signed.len();
    let mut abs: Vec<f64> = signed.iter().map(|e| e.abs()).collect();
    let (bias, spread) = (median(&mut signed), median(&mut abs));
    eprintln!("loop camera, 250-800 m: found {found}/40, distance error median {bias:+.2}%, median |error| {spread:.2}%");
    // measured: 40/40 found, median +2.45%, median |error| 3.07% (before: +4.51%, 4.51%); the
    // rest of the bias is the far runways' sub-pixel stripes, still open
    assert!(found >= 36, "found {found}");
    assert!(bias.abs() <= 3.3, "median distance error {bias:+.2}%");
    assert!(spread <= 3.6, "median |distance error| {spread:.2}%");
}

#[test]
fn a_search_below_a_tracked_horizon_finds_what_the_whole_search_finds() {
    // the loop's camera from 300 m to 1.5 km: the horizon tracker's line handed to the runway
    // search (as the loop does once it has an estimate) must find the runways the whole-frame
    // search finds, at the same corners; a line above the frame is not found again on it, and
    // the whole search takes over. (A wrong line inside the frame may be refined onto another
    // edge, a cloud's or a field's, and nothing found below it: the loop hands over only a line
    // its attitude gate has passed)
    let cam = Camera::from_hfov(360, 240, 40.0).unwrap();
    let o = RunwayOptions {
        distance_m: (300.0, 1500.0),
        no_runway_fraction: 0.0,
        ..RunwayOptions::default()
    };
    let mut whole = RunwayDetector::new(RunwayParams::default(), cam);
    let mut below = RunwayDetector::new(RunwayParams::default(), cam);
    let (mut both, mut whole_only, mut below_only, mut moved) = (0, 0, 0, 0.0f64);
    for i in 0..30 {
        let mut rng = frame_rng(4051, i);
        let (scene, _) = runway_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        // the closed loop's tracker
        let mut tracker =
            HorizonTracker::new(RegionParams::first_step_only(), cam.width, cam.height);
        let Some(hz) = tracker.step(&img, Frames::Sequence).unwrap() else {
            continue;
        };
        let a = whole.detect(&img).unwrap();
        let b = below.detect_under(&img, &hz).unwrap();
        match (&a, &b) {
            (Some(a), Some(b)) => {
                both += 1;
                for k in 0..2 {
                    moved = moved.max((a.corners_px[k].1 - b.corners_px[k].1).norm());
                }
            }
            (Some(_), None) => whole_only += 1,
            (None, Some(_)) => below_only += 1,
            (None, None) => {}
        }
        if i % 5 == 0 {
            let mut off = hz.clone();
            // the normal points down the frame (theta near 90 deg): less rho is higher up
            off.line = Line2::new(-100.0, hz.line.theta);
            off.sky_point.y = -150.0;
            let c = below.detect_under(&img, &off).unwrap();
            assert_eq!(
                c.is_some(),
                a.is_some(),
                "frame {i}: a line above the frame"
            );
            if let (Some(a), Some(c)) = (&a, &c) {
                assert!(
                    (a.corners_px[0].1 - c.corners_px[0].1).norm() < 1e-9,
                    "frame {i}"
                );
            }
        }
    }
    eprintln!(
        "below the tracked horizon: {both} found by both, {whole_only} by the whole search \
         only, {below_only} below the line only; corners moved up to {moved:.3} px"
    );
    // measured: 28 by both, none by the whole search only, 1 below the line only, corners
    // within 0.14 px
    assert!(both >= 26, "{both}");
    assert!(whole_only <= 1, "{whole_only}");
    assert!(moved <= 0.3, "{moved}");
}

#[test]
fn tracking_holds_through_an_approach() {
    let cam = Camera::runway_reference();
    // from 900-1500 m in 25 m steps: the approach stays in the range (to 300 m or so)
    let o = RunwayOptions {
        distance_m: (900.0, 1500.0),
        ..RunwayOptions::default()
    };
    let base = frame_rng(2028, u64::MAX);
    let mut det = RunwayDetector::new(RunwayParams::default(), cam);
    let (mut corner, mut dist) = (Vec::new(), Vec::new());
    let mut found = 0;
    let n = 24;
    for i in 0..n {
        let mut rng = frame_rng(2028, i);
        let step = SequenceStep {
            index: i,
            step_m: 25.0,
        };
        let (scene, truth) = runway_sequence_scene(&cam, &o, &base, &mut rng, step, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        let Some(r) = det.track(&img).unwrap() else {
            continue;
        };
        found += 1;
        let (f, _) = errors(&r, &truth);
        corner.push(f[0]);
        dist.push(f[4]);
    }
    let (c, d) = (median(&mut corner), median(&mut dist));
    eprintln!("tracking: found {found}/{n}, median corner {c:.2} px, distance {d:.2}%");
    // measured: 24/24, corner 0.51 px, distance 1.34%
    assert_eq!(found, n);
    assert!(c <= 0.7, "corner median {c}");
    assert!(d <= 2.0, "distance median {d}%");
}

/// A vertical boundary at `u0` (outside to the right): land 120 | stripe 200 (`w` px) |
/// asphalt 40, blurred by a Gaussian of `sigma` px, sampled at pixel centres.
fn stripe_edge(u0: f64, w: f64, sigma: f64) -> GrayImage {
    let phi = |x: f64| 0.5 * (1.0 + erf_oracle(x / (sigma * std::f64::consts::SQRT_2)));
    GrayImage::from_fn(64, 16, |u, _| {
        let x = u as f64;
        // asphalt left of u0 - w, stripe between, land right of u0
        let v = 40.0 + (200.0 - 40.0) * phi(x - (u0 - w)) + (120.0 - 200.0) * phi(x - u0);
        image::Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

/// erf by Simpson's rule on its integral (the test's oracle, independent of the detector's
/// rational approximation).
fn erf_oracle(x: f64) -> f64 {
    let n = 2000;
    let h = x / n as f64;
    let f = |t: f64| (-t * t).exp();
    let mut s = f(0.0) + f(x);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0 * 2.0 / std::f64::consts::PI.sqrt()
}

#[test]
fn a_threshold_after_paved_ground_is_placed_by_its_bars() {
    // a blast pad before the threshold: the same asphalt outside and in (no step at the
    // threshold itself), the bars 2 px inside it and 5 px deep, then asphalt. The pattern's
    // bars alone place the threshold when paint may mark it; without that the station has no
    // contrast of its own and measures nothing
    let sigma = 0.7;
    let phi = |x: f64| 0.5 * (1.0 + erf_oracle(x / (sigma * std::f64::consts::SQRT_2)));
    for u0 in [30.0, 30.4, 30.7] {
        // outward is +u: the threshold at u0, the bars from u0 - 2 to u0 - 7
        let img = GrayImage::from_fn(64, 16, |u, _| {
            let x = u as f64;
            let v = 60.0 + 150.0 * (phi(x - (u0 - 7.0)) - phi(x - (u0 - 2.0)));
            image::Luma([v.round() as u8])
        });
        let ts = |marked_by_paint| TemplateStation {
            station: Station {
                at: Point2::new(31.0, 8.0),
                outward: Vector2::new(1.0, 0.0),
            },
            inward_px: vec![0.0, 2.0, 7.0],
            levels: vec![0, 1, 2, 1],
            reach_px: 9.0,
            marked_by_paint,
        };
        let f = measure_template(&img, &ts(true), sigma, 3.0, 4.0).unwrap();
        assert!((f.point.x - u0).abs() < 0.1, "u0 {u0}: at {}", f.point.x);
        assert!(measure_template(&img, &ts(false), sigma, 3.0, 4.0).is_none());
    }
}

#[test]
fn template_finds_the_outer_side_of_an_edge_stripe() {
    // stripes from resolved (3 px) to far below a pixel, blurs from sharp to soft: the outer
    // boundary, not the strongest step, to a tenth of a pixel
    for (w, sigma) in [(3.0, 0.6), (1.5, 0.8), (0.6, 0.7), (0.4, 1.0)] {
        for u0 in [30.0, 30.3, 30.5, 30.8] {
            let img = stripe_edge(u0, w, sigma);
            let ts = TemplateStation {
                station: Station {
                    at: Point2::new(31.0, 8.0),
                    outward: Vector2::new(1.0, 0.0),
                },
                inward_px: vec![0.0, w],
                levels: vec![0, 2, 1],
                reach_px: 6.0,
                marked_by_paint: false,
            };
            let f = measure_template(&img, &ts, sigma, 3.0, 4.0).unwrap();
            // a stripe narrower than the blur is a bump whose two sides trade off: looser there
            let tol = if w < sigma { 0.15 } else { 0.06 };
            assert!(
                (f.point.x - u0).abs() < tol,
                "stripe {w} px, blur {sigma}: found {} for {u0}",
                f.point.x
            );
        }
    }
}

#[test]
fn document_pipeline_finds_the_two_bounding_lines_of_a_plain_runway() {
    // a dark trapezoid on bright ground: its two long sides meet at (200, 40)
    let (w, h) = (400u32, 300u32);
    let vp = Point2::new(200.0, 40.0);
    let (bl, br) = (Point2::new(120.0, 280.0), Point2::new(260.0, 280.0));
    let side =
        |a: Point2<f64>, p: Point2<f64>| (a.x - vp.x) * (p.y - vp.y) - (a.y - vp.y) * (p.x - vp.x);
    let img = GrayImage::from_fn(w, h, |u, v| {
        let p = Point2::new(u as f64, v as f64);
        let inside =
            v as f64 >= 120.0 && v as f64 <= 280.0 && side(bl, p) <= 0.0 && side(br, p) >= 0.0;
        image::Luma([if inside { 50 } else { 170 }])
    });
    let mut det = PaperDetector::new(PaperParams::default(), w, h);
    let r = det.detect(&img).unwrap().expect("the runway");
    assert!(
        (r.vanishing_point - vp).norm() < 6.0,
        "vp {:?}",
        r.vanishing_point
    );
    for (p, q) in [(r.threshold_left, bl), (r.threshold_right, br)] {
        assert!((p - q).norm() < 4.0, "corner {p:?} for {q:?}");
    }
}

#[test]
fn a_runway_whose_threshold_is_below_the_frame_gives_heading_height_and_lateral_offset() {
    // 30-40 m short of the threshold at 30-45 m: the threshold and its bars are below the
    // frame, the runway runs from the frame's bottom to the horizon
    let cam = Camera::horizon_reference();
    let o = RunwayOptions {
        distance_m: (30.0, 40.0),
        glide_deg: (45.0, 50.0),
        pitch_deg: (-2.0, 0.0),
        max_roll_deg: 10.0,
        max_heading_deg: 8.0,
        ..RunwayOptions::default()
    };
    // the sides found are the dark pavement's, inside the white side stripes (0.9 m each):
    // the width between them is the runway's less two stripes
    let markings = alight_detect::runway::Markings::default();
    let p = RunwayParams {
        model: alight_geometry::runway::RunwayModel {
            width_m: o.width_m - 2.0 * markings.side_stripe_m,
            length_m: o.length_m,
        },
        ..RunwayParams::default()
    };
    let mut det = RunwayDetector::new(p, cam);
    let (mut n, mut found) = (0, 0);
    let mut err: [Vec<f64>; 3] = Default::default();
    for i in 0..12 {
        let mut rng = frame_rng(4100, i);
        let (scene, truth) = runway_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        n += 1;
        let Some(r) = det.detect_strip(&img, &img).unwrap() else {
            continue;
        };
        found += 1;
        assert!(r.strip.near_end_cut, "{:?}", r.strip);
        let s = r.state.expect("the sides make a runway");
        err[0].push((s.heading.to_degrees() - truth.heading_deg).abs());
        err[1].push((s.height_m / truth.height_m - 1.0).abs() * 100.0);
        err[2].push((s.lateral_m - truth.lateral_m).abs());
    }
    let m: Vec<f64> = err.iter_mut().map(|v| median(v)).collect();
    eprintln!(
        "strip: found {found}/{n}; medians: heading {:.3} deg, height {:.2}%, lateral {:.2} m",
        m[0], m[1], m[2]
    );
    // measured: 12 of 12 found; heading 0.004 deg, height 0.99%, lateral 0.02 m
    assert!(found >= 11, "found {found} of {n}");
    assert!(m[0] <= 0.5, "heading median {} deg", m[0]);
    assert!(m[1] <= 2.0, "height median {}%", m[1]);
    assert!(m[2] <= 1.0, "lateral median {} m", m[2]);
}

/// Scoring a vanishing point's line pairs roughly first and only the best six in full changes
/// no detection: over approaches (and frames without a runway) the runway and its corners are
/// those of scoring every pair in full.
#[test]
fn the_rough_pair_score_keeps_the_detections_of_the_full_one() {
    let cam = Camera::runway_reference();
    let o = RunwayOptions {
        no_runway_fraction: 0.2,
        ..RunwayOptions::default()
    };
    let mut every = RunwayParams::default();
    every.search.full_per_vp = usize::MAX;
    let mut rough = RunwayDetector::new(RunwayParams::default(), cam);
    let mut full = RunwayDetector::new(every, cam);
    let mut found = 0;
    for i in 0..16 {
        let mut rng = frame_rng(4242, i);
        let (scene, _) = runway_scene(&cam, &o, &mut rng, "f");
        let img = shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap();
        let (a, b) = (rough.detect(&img).unwrap(), full.detect(&img).unwrap());
        assert_eq!(a.is_some(), b.is_some(), "frame {i}");
        if let (Some(a), Some(b)) = (a, b) {
            found += 1;
            for (p, q) in a.corners_px.iter().zip(&b.corners_px) {
                assert!((p.1 - q.1).norm() < 1e-6, "frame {i}: {:?} {:?}", p.1, q.1);
            }
        }
    }
    assert!(found >= 10, "{found} of 16 found");
}
