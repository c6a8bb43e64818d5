//! Runway pose and approach state against analytic geometry: exact projections of a known pose.

use alight_geometry::frames::{world_from_cam, Euler, Mount};
use alight_geometry::runway::{
    approach_sigmas, approach_state, initial_pose, refine_pose, vanishing_state, Boundary, Corner,
    Feature, RefineParams, RunwayModel, RunwayPose,
};
use alight_geometry::Camera;
use nalgebra::{Point2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const MODEL: RunwayModel = RunwayModel {
    width_m: 30.0,
    length_m: 1000.0,
};

/// The pose of a camera at distance `d`, lateral `lat`, height `h` with the vehicle attitude `att`.
fn pose(d: f64, lat: f64, h: f64, att: &Euler) -> RunwayPose {
    let wfc = world_from_cam(att, &Mount::Forward);
    let rotation = wfc.inverse();
    let position = Vector3::new(-d, lat, -h);
    RunwayPose {
        rotation,
        translation: -(rotation * position),
    }
}

fn points_on(
    pose: &RunwayPose,
    cam: &Camera,
    b: Boundary,
    s: &[f64],
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Point2<f64>> {
    let (p, d) = MODEL.boundary(b);
    let line = pose.project_line(cam, &p, &d).unwrap();
    s.iter()
        .filter_map(|&si| {
            let q = pose.project(cam, &(p + d * si))?;
            let e: f64 = rng.random_range(-1.0..1.0) * noise;
            let q = q + line.normal() * e;
            cam.contains(&q).then_some(q)
        })
        .collect()
}

/// Points of the visible horizon: rays at the dip below the runway plane, with noise.
fn horizon_points(
    pose: &RunwayPose,
    cam: &Camera,
    h: f64,
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Point2<f64>> {
    let dip = alight_geometry::frames::dip_angle(h);
    (-40..=40)
        .filter_map(|k| {
            let a = (k as f64).to_radians();
            let ray = Vector3::new(a.cos() * dip.cos(), a.sin() * dip.cos(), dip.sin());
            let q = alight_geometry::runway::ideal_project(cam, &(pose.rotation * ray))?;
            let q = q + nalgebra::Vector2::new(0.0, rng.random_range(-1.0..1.0) * noise);
            cam.contains(&q).then_some(q)
        })
        .collect()
}

#[test]
fn approach_state_reads_back_the_definitions() {
    let att = Euler::from_degrees(5.0, -2.0, 7.0);
    let p = pose(800.0, -30.0, 42.0, &att);
    let s = approach_state(&p, &Mount::Forward);
    assert!((s.heading.to_degrees() - 7.0).abs() < 1e-9);
    assert!((s.roll.to_degrees() - 5.0).abs() < 1e-9);
    assert!((s.pitch.to_degrees() + 2.0).abs() < 1e-9);
    assert!((s.distance_m.unwrap() - 800.0).abs() < 1e-9);
    assert!((s.lateral_m.unwrap() + 30.0).abs() < 1e-9);
    assert!((s.height_m.unwrap() - 42.0).abs() < 1e-9);
    assert!((s.elevation - (42.0f64).atan2(800.0)).abs() < 1e-12);
    assert!((s.lateral - (-30.0f64).atan2(800.0)).abs() < 1e-12);
}

#[test]
fn initial_pose_is_exact_on_exact_inputs() {
    let cam = Camera::runway_reference();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..50 {
        let d = rng.random_range(150.0..1500.0);
        let glide: f64 = rng.random_range(2.0f64..6.0).to_radians();
        let lat = rng.random_range(-0.06..0.06) * d;
        let att = Euler::from_degrees(
            rng.random_range(-15.0..15.0),
            rng.random_range(-6.0..2.0),
            rng.random_range(-10.0..10.0),
        );
        let truth = pose(d, lat, d * glide.tan(), &att);
        let vp = truth.rotation * Vector3::x();
        let tl = truth
            .project(&cam, &MODEL.corner(Corner::ThresholdLeft))
            .unwrap();
        let tr = truth
            .project(&cam, &MODEL.corner(Corner::ThresholdRight))
            .unwrap();
        for down in [None, Some(truth.rotation * Vector3::z())] {
            let p = initial_pose(&cam, &MODEL, &vp, &tl, &tr, down.as_ref()).unwrap();
            let e = (p.rotation.matrix() - truth.rotation.matrix()).norm();
            assert!(e < 1e-6, "rotation error {e} down {}", down.is_some());
            assert!((p.translation - truth.translation).norm() < 1e-6 * d);
        }
    }
}

#[test]
fn refinement_recovers_the_pose_from_noisy_edge_points() {
    let cam = Camera::runway_reference();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let params = RefineParams::default();
    let mut dist_err = Vec::new();
    for _ in 0..40 {
        let d = rng.random_range(150.0..1500.0);
        let glide: f64 = rng.random_range(2.0f64..6.0).to_radians();
        let lat = rng.random_range(-0.06..0.06) * d;
        let att = Euler::from_degrees(
            rng.random_range(-15.0..15.0),
            rng.random_range(-6.0..2.0),
            rng.random_range(-10.0..10.0),
        );
        let truth = pose(d, lat, d * glide.tan(), &att);
        let along: Vec<f64> = (0..40).map(|k| k as f64 * 25.0).collect();
        let across: Vec<f64> = (0..16).map(|k| -14.0 + k as f64 * 28.0 / 15.0).collect();
        let features = vec![
            Feature::Edge {
                boundary: Boundary::Left,
                points: points_on(&truth, &cam, Boundary::Left, &along, 0.3, &mut rng),
            },
            Feature::Edge {
                boundary: Boundary::Right,
                points: points_on(&truth, &cam, Boundary::Right, &along, 0.3, &mut rng),
            },
            Feature::Edge {
                boundary: Boundary::Threshold,
                points: points_on(&truth, &cam, Boundary::Threshold, &across, 0.3, &mut rng),
            },
            Feature::Horizon {
                points: horizon_points(&truth, &cam, d * glide.tan(), 0.5, &mut rng),
            },
        ];
        // a start a few degrees and ten percent off
        let mut init = truth;
        init.rotation = nalgebra::Rotation3::new(Vector3::new(0.02, -0.03, 0.01)) * init.rotation;
        init.translation *= 1.1;
        let fit = refine_pose(&cam, &MODEL, &init, &features, &params).unwrap();
        let s = approach_state(&fit.pose, &Mount::Forward);
        let t = approach_state(&truth, &Mount::Forward);
        dist_err.push((s.distance_m.unwrap() / d - 1.0).abs());
        assert!((s.heading - t.heading).abs().to_degrees() < 0.5, "heading");
        assert!(
            (s.elevation - t.elevation).abs().to_degrees() < 0.1,
            "elevation {} vs {} d {d} rms {} n {}",
            s.elevation.to_degrees(),
            t.elevation.to_degrees(),
            fit.rms_px,
            fit.points
        );
        assert!(fit.rms_px < 0.5, "rms {}", fit.rms_px);
        // the reported sigma is of the right size: the error within 5 sigma
        let (_, m) = approach_sigmas(&fit, &Mount::Forward);
        assert!(
            (s.distance_m.unwrap() - d).abs() < 5.0 * m[0] + 1e-3 * d,
            "distance sigma"
        );
    }
    dist_err.sort_by(f64::total_cmp);
    assert!(
        dist_err[dist_err.len() / 2] < 0.02,
        "median distance error {}",
        dist_err[20]
    );
}

#[test]
fn document_state_matches_the_exact_one_for_a_level_aircraft() {
    let cam = Camera::runway_reference();
    // wings level, small angles: the paper's approximation holds to a few hundredths of a degree
    let att = Euler::from_degrees(0.0, -1.0, 3.0);
    let truth = pose(1000.0, 20.0, 52.0, &att);
    let vp = cam.project(&(truth.rotation * Vector3::x())).unwrap();
    let thr = truth.project(&cam, &Vector3::zeros()).unwrap();
    let s = vanishing_state(&cam, &vp, &thr, 0.0, att.pitch);
    let t = approach_state(&truth, &Mount::Forward);
    assert!((s.heading - t.heading).abs().to_degrees() < 0.05);
    assert!((s.elevation - t.elevation).abs().to_degrees() < 0.05);
    assert!((s.lateral - t.lateral).abs().to_degrees() < 0.05);
    // and a banked aircraft is handled by the de-rotation
    let att = Euler::from_degrees(10.0, -1.0, 3.0);
    let truth = pose(1000.0, 20.0, 52.0, &att);
    let vp = cam.project(&(truth.rotation * Vector3::x())).unwrap();
    let thr = truth.project(&cam, &Vector3::zeros()).unwrap();
    let s = vanishing_state(&cam, &vp, &thr, att.roll, att.pitch);
    assert!((s.heading - t.heading).abs().to_degrees() < 0.3);
    assert!((s.elevation - t.elevation).abs().to_degrees() < 0.3);
}

#[test]
fn strip_state_reads_height_lateral_and_attitude_from_the_sides_alone() {
    // a camera over the runway, short of the far end, its threshold behind it
    let cam = Camera::runway_reference();
    for (att, lat, h) in [
        (Euler::from_degrees(5.0, -8.0, 7.0), 6.0, 40.0),
        (Euler::from_degrees(-12.0, -15.0, -4.0), -11.0, 25.0),
        (Euler::from_degrees(0.0, -3.0, 0.0), 0.0, 120.0),
    ] {
        let p = pose(-200.0, lat, h, &att);
        let line = |b| {
            let (q, d) = MODEL.boundary(b);
            p.project_line(&cam, &q, &d).unwrap()
        };
        let down = p.rotation * Vector3::new(0.0, 0.0, 1.0);
        let s = alight_geometry::runway::strip_state(
            &cam,
            &line(Boundary::Left),
            &line(Boundary::Right),
            &down,
            MODEL.width_m,
            &Mount::Forward,
        )
        .unwrap();
        assert!((s.heading - att.yaw).abs() < 1e-9, "{s:?}");
        assert!((s.roll - att.roll).abs() < 1e-9, "{s:?}");
        assert!((s.pitch - att.pitch).abs() < 1e-9, "{s:?}");
        assert!((s.lateral_m - lat).abs() < 1e-6, "{s:?}");
        assert!((s.height_m - h).abs() < 1e-6, "{s:?}");
        // the sides swapped are no runway
        assert!(alight_geometry::runway::strip_state(
            &cam,
            &line(Boundary::Right),
            &line(Boundary::Left),
            &down,
            MODEL.width_m,
            &Mount::Forward,
        )
        .is_none());
    }
}
