//! Landing-target recognition and pose on rendered downward views (737x575, 95 x 59 deg, the
//! issue's ranges: 2-5 m, roll and pitch up to 12 deg, any yaw, 1-3 distractors, glare, 15%
//! without the T) against the renderer's exact truth; the near-nadir view where document 001's
//! vanishing points go to infinity; the helipad H's two-fold yaw; a T cut by the frame's edge.

mod common;

use alight_detect::target::paper::{PaperParams, PaperTargetDetector};
use alight_detect::target::{Expected, TargetDetector, TargetParams};
use alight_geometry::pose::rotation_error;
use alight_geometry::target::Marker;
use alight_geometry::Camera;
use alight_image::GrayImage;
use alight_sim::render::RenderParams;
use alight_sim::scenario::{frame_rng, shoot, target_scene, TargetOptions};
use alight_sim::truth::TargetTruth;
use common::median;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// 2 x 2 rays a pixel: a quarter of the default's time, edges still well within 0.05 px.
const QUALITY: RenderParams = RenderParams { supersample: 2 };

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn truth_rotation(t: &TargetTruth) -> Rotation3<f64> {
    let r = t.r_cam_from_target.unwrap();
    Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| r[i][j]))
}

fn render(o: &TargetOptions, seed: u64, i: u64) -> (GrayImage, TargetTruth) {
    let cam = Camera::target_reference();
    let mut rng = frame_rng(seed, i);
    let (scene, truth) = target_scene(&cam, o, &mut rng, "f");
    (shoot(&scene, &cam, &QUALITY, &mut rng).unwrap(), truth)
}

/// The detection is the marker when its centroid is within a third of the marker's image size
/// of the truth's.
fn on_target(c: [f64; 2], t: &TargetTruth) -> bool {
    let pts: Vec<nalgebra::Point2<f64>> = t
        .outline_px
        .iter()
        .map(|p| nalgebra::Point2::new(p[0], p[1]))
        .collect();
    let size = alight_geometry::polygon::signed_area(&pts).abs().sqrt();
    let tc = t.centroid_px.unwrap();
    (c[0] - tc[0]).hypot(c[1] - tc[1]) < size / 3.0
}

#[test]
fn default_method_meets_the_target_figures_and_the_paper_method_stands_beside_it() {
    let cam = Camera::target_reference();
    let o = TargetOptions::default();
    let mut det = TargetDetector::new(&cam, TargetParams::default()).unwrap();
    let mut paper = PaperTargetDetector::new(&cam, PaperParams::default()).unwrap();
    let (mut present, mut found, mut wrong, mut absent, mut false_pos) = (0, 0, 0, 0, 0);
    let (mut total, mut ex, mut ey, mut ez, mut pos) = (vec![], vec![], vec![], vec![], vec![]);
    let mut paper_err = vec![];
    for i in 0..60 {
        let (img, t) = render(&o, 2031, i);
        let f = det.detect(&img).unwrap();
        if !t.present {
            absent += 1;
            false_pos += f.target.is_some() as usize;
            continue;
        }
        present += 1;
        let Some(tg) = f.target else { continue };
        if !on_target([tg.centroid_px.x, tg.centroid_px.y], &t) {
            wrong += 1;
            continue;
        }
        found += 1;
        let truth = truth_rotation(&t);
        if let Some(p) = tg.pose() {
            let e = rotation_error(&p.rotation, &truth);
            total.push(e.norm().to_degrees());
            ex.push(e.x.to_degrees());
            ey.push(e.y.to_degrees());
            ez.push(e.z.to_degrees());
            let tt = Vector3::from(t.t_cam_m.unwrap());
            pos.push((p.translation - tt).norm() / tt.norm() * 100.0);
        }
        let pf = paper.detect(&img).unwrap();
        if let Some(a) = pf.target.and_then(|p| p.attitude) {
            paper_err.push(rotation_error(&a.rotation, &truth).norm().to_degrees());
        }
    }
    let rate = found as f64 / present as f64;
    let (med, med_pos, med_paper) = (
        median(&mut total.clone()),
        median(&mut pos),
        median(&mut paper_err),
    );
    eprintln!(
        "target: identified {found}/{present}, wrong {wrong}, false {false_pos}/{absent}; rotation \
         median {med:.3} deg, RMS z {:.3} x {:.3} y {:.3} deg; position median {med_pos:.3}%; \
         paper rotation median {med_paper:.2} deg over {}",
        rms(&ez),
        rms(&ex),
        rms(&ey),
        paper_err.len()
    );
    assert!(absent >= 5, "the set holds frames without the T");
    // measured on this set: 51/51 identified, 0 wrong, 0/9 false; rotation median 0.066 deg,
    // RMS z 0.029, x 0.125, y 0.088 deg; position 0.02%; the paper's median 5.1 deg (on 700
    // other frames: 99.7% identified, no false or wrong target)
    assert_eq!(false_pos, 0, "no T where there is none");
    assert_eq!(wrong, 0, "no other shape taken for the T");
    assert!(rate >= 0.97, "identified {rate}");
    assert!(
        total.len() as f64 >= 0.95 * found as f64,
        "poses withheld too often"
    );
    assert!(med <= 0.15, "rotation median {med}");
    assert!(rms(&ez) <= 0.1, "RMS about the optical axis {}", rms(&ez));
    assert!(
        rms(&ex) <= 0.4 && rms(&ey) <= 0.4,
        "RMS in the image plane {} {}",
        rms(&ex),
        rms(&ey)
    );
    assert!(med_pos <= 0.1, "position median {med_pos}%");
    // document 001's vanishing points, from Hough lines on the same frames, are far coarser
    assert!(paper_err.len() as f64 >= 0.8 * found as f64);
    assert!(med_paper > 10.0 * med, "paper {med_paper} vs {med}");
}

#[test]
fn near_nadir_the_pose_holds_where_the_vanishing_points_go_to_infinity() {
    let cam = Camera::target_reference();
    let o = TargetOptions {
        max_tilt_deg: 0.0,
        no_target_fraction: 0.0,
        distractors: (0, 0),
        glare_fraction: 0.0,
        ..TargetOptions::default()
    };
    let mut det = TargetDetector::new(&cam, TargetParams::default()).unwrap();
    let mut paper = PaperTargetDetector::new(&cam, PaperParams::default()).unwrap();
    let (mut ours, mut theirs, mut far) = (vec![], vec![], vec![]);
    for i in 0..10 {
        let (img, t) = render(&o, 2032, i);
        let truth = truth_rotation(&t);
        // the marker plane is parallel to the image: its parallel edges stay parallel
        assert!((truth * Vector3::z()).z > 0.999_999);
        let f = det.detect(&img).unwrap();
        let tg = f.target.expect("the T is found at nadir");
        ours.push(
            rotation_error(&tg.pose().expect("a pose at nadir").rotation, &truth)
                .norm()
                .to_degrees(),
        );
        let p = paper.detect(&img).unwrap().target.unwrap();
        if let (Some(a), Some((va, vb))) = (p.attitude, p.vanishing_points) {
            theirs.push(rotation_error(&a.rotation, &truth).norm().to_degrees());
            // distance of each vanishing point from the image, in image widths
            for v in [va, vb] {
                far.push((v.xy().norm() / v.z.abs().max(1e-300)) / cam.width as f64);
            }
        }
    }
    let (mo, mt, mf) = (median(&mut ours), median(&mut theirs), median(&mut far));
    eprintln!("nadir: ours {mo:.3} deg, paper {mt:.2} deg, vanishing points {mf:.0} widths away");
    assert!(mf > 10.0, "vanishing points {mf} image widths away");
    assert!(mo <= 0.2, "ours {mo} deg");
    assert!(mt > 5.0 * mo, "paper {mt} deg vs ours {mo} deg");
}

#[test]
fn a_helipad_h_is_found_with_its_yaw_known_modulo_180_degrees() {
    let cam = Camera::target_reference();
    let h = Marker::helipad_h(1.0).unwrap();
    assert_eq!(h.yaw_ambiguity_deg(), Some(180.0));
    let o = TargetOptions {
        outline: h.outline_xy(),
        no_target_fraction: 0.0,
        ..TargetOptions::default()
    };
    let p = TargetParams {
        expected: Expected {
            marker: h,
            ..Expected::default()
        },
        ..TargetParams::default()
    };
    let mut det = TargetDetector::new(&cam, p).unwrap();
    let (mut found, mut errs) = (0, vec![]);
    let n = 12;
    for i in 0..n {
        let (img, t) = render(&o, 2033, i);
        let Some(tg) = det.detect(&img).unwrap().target else {
            continue;
        };
        assert!(on_target([tg.centroid_px.x, tg.centroid_px.y], &t));
        found += 1;
        if let Some(pose) = tg.pose() {
            // the H turned by 180 deg about its z axis is the same H
            let truth = truth_rotation(&t);
            let flip = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
            let e = rotation_error(&pose.rotation, &truth)
                .norm()
                .min(rotation_error(&pose.rotation, &(truth * flip)).norm());
            errs.push(e.to_degrees());
        }
    }
    let m = median(&mut errs);
    eprintln!("helipad: {found}/{n} found, rotation median {m:.3} deg modulo 180");
    assert!(found >= n - 1, "found {found}/{n}");
    assert!(m <= 0.2, "rotation median {m}");
}

#[test]
fn a_t_cut_by_the_frame_edge_gives_a_sound_partial_pose_or_none() {
    let full = Camera::target_reference();
    let o = TargetOptions {
        no_target_fraction: 0.0,
        glare_fraction: 0.0,
        ..TargetOptions::default()
    };
    let (mut tried, mut partial) = (0, 0);
    for i in 0..24 {
        let (img, t) = render(&o, 2034, i);
        // cut off the two leftmost corners when they are neighbours on the outline
        let mut order: Vec<usize> = (0..8).collect();
        order.sort_by(|&a, &b| t.outline_px[a][0].total_cmp(&t.outline_px[b][0]));
        let (a, b, c) = (order[0], order[1], order[2]);
        let neighbours = (a + 1) % 8 == b || (b + 1) % 8 == a;
        let (ub, uc) = (t.outline_px[b][0], t.outline_px[c][0]);
        if !neighbours || uc - ub < 12.0 {
            continue;
        }
        let x0 = ((ub + uc) / 2.0).round() as u32;
        let w = full.width - x0;
        let crop = image::imageops::crop_imm(&img, x0, 0, w, full.height).to_image();
        let cam = Camera {
            width: w,
            cx: full.cx - x0 as f64,
            ..full
        };
        let Ok(mut det) = TargetDetector::new(&cam, TargetParams::default()) else {
            continue;
        };
        tried += 1;
        if let Some(tg) = det.detect(&crop).unwrap().target {
            assert!(tg.partial, "frame {i}: two corners are out of view");
            let c = [tg.centroid_px.x + x0 as f64, tg.centroid_px.y];
            assert!(on_target(c, &t), "frame {i}: wrong place");
            if let Some(p) = tg.pose() {
                // within its own uncertainty: four sigmas of the rotation's covariance
                let e = rotation_error(&p.rotation, &truth_rotation(&t))
                    .norm()
                    .to_degrees();
                let c = tg.fit.covariance;
                let sigma = (c[(0, 0)] + c[(1, 1)] + c[(2, 2)]).sqrt().to_degrees();
                eprintln!("frame {i}: partial pose off by {e:.3} deg, sigma {sigma:.3} deg");
                assert!(
                    e < 1.0_f64.max(4.0 * sigma),
                    "frame {i}: off by {e} deg, sigma {sigma}"
                );
                partial += 1;
            }
        }
    }
    eprintln!("cut by the edge: {partial}/{tried} with a sound partial pose");
    assert!(tried >= 5, "only {tried} frames cut cleanly");
    assert!(partial * 2 >= tried, "{partial}/{tried} partial poses");
}
