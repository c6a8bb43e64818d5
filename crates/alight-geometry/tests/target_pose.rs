//! Marker pose geometry against exact projections: homography, pose recovery, refinement on
//! edge points, the mirrored planar solution, and document 001's vanishing-point attitude.

use alight_geometry::frames::{world_from_cam, Euler, Mount};
use alight_geometry::pose::{rotation_error, LmParams, Pose};
use alight_geometry::target::{
    apply_homography, area_range_px, homography_dlt, mirrored_pose, pose_from_homography,
    refine_marker_pose, side_residuals, vanishing_attitude, vehicle_attitude, Marker, SidePoints,
};
use alight_geometry::{Camera, GeometryError, Line2};
use nalgebra::{Point2, Rotation3, Vector2, Vector3};

/// The T seen from `altitude` with a vehicle attitude, the T's origin under pixel `(u, v)`.
fn pose_at(cam: &Camera, roll: f64, pitch: f64, yaw: f64, altitude: f64, u: f64, v: f64) -> Pose {
    let att = Euler::from_degrees(roll, pitch, yaw);
    let cam_from_world = world_from_cam(&att, &Mount::Downward).inverse();
    let ray =
        cam_from_world.inverse() * Vector3::new((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    let ground = ray * (altitude / ray.z);
    Pose {
        rotation: cam_from_world,
        translation: cam_from_world * ground,
    }
}

fn corners(cam: &Camera, m: &Marker, p: &Pose) -> Vec<Point2<f64>> {
    (0..m.outline.len())
        .map(|i| p.project(cam, &m.vertex(i)).unwrap())
        .collect()
}

fn poses(cam: &Camera) -> Vec<Pose> {
    vec![
        pose_at(cam, 0.0, 0.0, 0.0, 3.0, 368.0, 287.0),
        pose_at(cam, 10.0, -8.0, 35.0, 2.0, 250.0, 200.0),
        pose_at(cam, -12.0, 12.0, -150.0, 5.0, 500.0, 400.0),
        pose_at(cam, 4.0, 9.0, 100.0, 4.0, 300.0, 350.0),
    ]
}

#[test]
fn homography_recovers_the_pose_exactly() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    for truth in poses(&cam) {
        let img = corners(&cam, &t, &truth);
        let h = homography_dlt(&t.outline, &img).unwrap();
        for (m, p) in t.outline.iter().zip(&img) {
            assert!((apply_homography(&h, m).unwrap() - p).norm() < 1e-8);
        }
        let est = pose_from_homography(&cam, &h).unwrap();
        let e = rotation_error(&est.rotation, &truth.rotation).norm();
        assert!(e < 1e-9, "{e} {}", est.rotation.matrix());
        assert!((est.translation - truth.translation).norm() < 1e-9);
    }
}

fn side_points(cam: &Camera, m: &Marker, p: &Pose, per_side: usize) -> Vec<SidePoints> {
    (0..m.outline.len())
        .map(|s| {
            let (a, d) = m.side(s);
            let points = (1..=per_side)
                .map(|k| {
                    let f = k as f64 / (per_side + 1) as f64;
                    p.project(cam, &(a + d * f)).unwrap()
                })
                .collect();
            SidePoints { side: s, points }
        })
        .collect()
}

#[test]
fn refinement_on_edge_points_converges_to_the_truth() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    for truth in poses(&cam) {
        let sides = side_points(&cam, &t, &truth, 12);
        let init = truth.perturbed(&nalgebra::Vector6::new(0.02, -0.03, 0.05, 0.05, -0.04, 0.1));
        let fit = refine_marker_pose(
            &cam,
            &t,
            &init,
            &sides,
            &LmParams {
                iterations: 30,
                huber_px: 1.0,
                step_tol: 0.1,
            },
        )
        .unwrap();
        assert!(rotation_error(&fit.pose.rotation, &truth.rotation).norm() < 1e-7);
        assert!((fit.pose.translation - truth.translation).norm() < 1e-7);
        assert!(fit.rms_px < 1e-6);
    }
}

#[test]
fn mirrored_solution_is_distinct_and_worse_with_perspective() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    let truth = pose_at(&cam, 10.0, -8.0, 35.0, 2.0, 250.0, 200.0);
    let sides = side_points(&cam, &t, &truth, 12);
    let centre = Vector3::new(0.0, 0.25, 0.0);
    let alt = mirrored_pose(&truth, &centre);
    // mirrored: the centre stays, the normal turns by twice its angle to the line of sight
    assert!((alt.to_cam(&centre) - truth.to_cam(&centre)).norm() < 1e-12);
    let n = truth.rotation * Vector3::z();
    let sight = truth.to_cam(&centre).normalize();
    let turned = rotation_error(&alt.rotation, &truth.rotation).norm();
    assert!((turned - 2.0 * n.angle(&sight)).abs() < 1e-9);
    let lm = LmParams {
        iterations: 40,
        huber_px: 10.0,
        step_tol: 0.1,
    };
    let fit = refine_marker_pose(&cam, &t, &alt, &sides, &lm).unwrap();
    let mut r = Vec::new();
    assert!(side_residuals(&cam, &t, &fit.pose, &sides, &mut r));
    // the second minimum keeps a real residual at 2 m with this wide lens
    assert!(fit.rms_px > 0.05, "mirror rms {}", fit.rms_px);
    // seen along its normal the mirror is the pose itself
    let head_on = Pose {
        rotation: Rotation3::identity(),
        translation: Vector3::new(0.0, -0.25, 3.0),
    };
    let m = mirrored_pose(&head_on, &centre);
    assert!(rotation_error(&m.rotation, &head_on.rotation).norm() < 1e-12);
}

/// The image line of marker side `s` at pose `p`.
fn side_line(cam: &Camera, m: &Marker, p: &Pose, s: usize) -> Line2 {
    let (a, d) = m.side(s);
    p.project_line(cam, &a, &d).unwrap()
}

#[test]
fn vanishing_attitude_is_exact_on_exact_lines() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    for truth in poses(&cam).into_iter().skip(1) {
        // set A: the crossbar's top (side 0) and its underside (side 6); set B: the stem's sides 3, 5
        let (a0, a1) = (
            side_line(&cam, &t, &truth, 0),
            side_line(&cam, &t, &truth, 6),
        );
        let (b0, b1) = (
            side_line(&cam, &t, &truth, 3),
            side_line(&cam, &t, &truth, 5),
        );
        let vp_a = a0.homogeneous().cross(&a1.homogeneous());
        let vp_b = b0.homogeneous().cross(&b1.homogeneous());
        let o = truth.project(&cam, &Vector3::zeros()).unwrap();
        let px = truth.project(&cam, &Vector3::new(0.5, 0.0, 0.0)).unwrap() - o;
        let py = truth.project(&cam, &Vector3::new(0.0, 0.5, 0.0)).unwrap() - o;
        let va = vanishing_attitude(&cam, &vp_a, &vp_b, &o, &px, &py).unwrap();
        assert!(rotation_error(&va.rotation, &truth.rotation).norm() < 1e-9);
        let r = truth.rotation.matrix();
        for k in 0..3 {
            assert!((va.angles[k] - r[(k, k)].clamp(-1.0, 1.0).acos()).abs() < 1e-9);
        }
    }
}

#[test]
fn at_nadir_the_vanishing_points_are_at_infinity_and_the_paper_tilt_is_ill_conditioned() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    let truth = pose_at(&cam, 0.0, 0.0, 30.0, 4.0, 368.0, 287.0);
    let lines: Vec<Line2> = [0, 6, 3, 5]
        .iter()
        .map(|&s| side_line(&cam, &t, &truth, s))
        .collect();
    let vp_a = lines[0].homogeneous().cross(&lines[1].homogeneous());
    // parallel image lines: the homogeneous point has w = 0 to rounding
    assert!(vp_a.z.abs() < 1e-9 * vp_a.xy().norm());
    // a 0.05 px shift of one stem edge (typical sub-pixel noise) tilts the paper's y axis by
    // degrees, while the same shift of one corner moves the homography pose by far less
    let foot = truth.project(&cam, &t.vertex(4)).unwrap();
    let shifted = Line2::through(
        truth.project(&cam, &t.vertex(3)).unwrap(),
        foot + lines[3].normal() * 0.05,
    )
    .unwrap();
    let vp_b = lines[2].homogeneous().cross(&shifted.homogeneous());
    let o = truth.project(&cam, &Vector3::zeros()).unwrap();
    let px = truth.project(&cam, &Vector3::new(0.5, 0.0, 0.0)).unwrap() - o;
    let py = truth.project(&cam, &Vector3::new(0.0, 0.5, 0.0)).unwrap() - o;
    let va = vanishing_attitude(&cam, &vp_a, &vp_b, &o, &px, &py).unwrap();
    let paper_err = rotation_error(&va.rotation, &truth.rotation)
        .norm()
        .to_degrees();
    let mut img = corners(&cam, &t, &truth);
    img[4] += Vector2::new(0.05, 0.0);
    let h = homography_dlt(&t.outline, &img).unwrap();
    let est = pose_from_homography(&cam, &h).unwrap();
    let ours = rotation_error(&est.rotation, &truth.rotation)
        .norm()
        .to_degrees();
    assert!(paper_err > 3.0, "paper {paper_err} deg");
    assert!(
        ours < paper_err / 3.0,
        "ours {ours} deg, paper {paper_err} deg"
    );
}

#[test]
fn vehicle_attitude_of_the_nominal_view() {
    let cam = Camera::target_reference();
    let p = pose_at(&cam, 5.0, -3.0, 40.0, 3.0, 368.0, 287.0);
    let e = vehicle_attitude(&p, &Mount::Downward);
    assert!((e.roll.to_degrees() - 5.0).abs() < 1e-9);
    assert!((e.pitch.to_degrees() + 3.0).abs() < 1e-9);
    assert!((e.yaw.to_degrees() - 40.0).abs() < 1e-9);
}

#[test]
fn area_range_brackets_the_nadir_areas() {
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    let (lo, hi) = area_range_px(&cam, &t, (2.0, 5.0), 10f64.to_radians()).unwrap();
    let nadir = |z: f64| t.area_m2() * cam.fx * cam.fy / (z * z);
    assert!(lo < nadir(5.0) && nadir(2.0) < hi, "{lo} {hi}");
    assert!(lo > 0.3 * nadir(5.0) && hi < 2.0 * nadir(2.0), "{lo} {hi}");
}

#[test]
fn marker_files_round_trip_and_bad_ones_are_named() {
    let t = Marker::default_t();
    assert_eq!(t.symmetry, 1);
    assert!((t.area_m2() - 0.4375).abs() < 1e-12);
    let back = Marker::from_toml_str(&t.to_toml_string()).unwrap();
    assert_eq!(back, t);
    let h = Marker::helipad_h(1.0).unwrap();
    assert_eq!(h.symmetry, 2);
    assert_eq!(h.yaw_ambiguity_deg(), Some(180.0));
    // reversed vertex order is accepted and stored clockwise
    let rev = Marker::from_toml_str("outline = [[0,0],[0,1],[1,1],[1,0]]").unwrap();
    assert!(rev.area_m2() > 0.0);
    for bad in [
        "outline = [[0,0],[1,0],[1,1]]",
        "outline = [[0,0],[1,1],[1,0],[0,1]]",
        "outline = [[0,0],[1,0],[2,0],[3,0]]",
        "outline = [[0,0],[1,0],[1,nan],[0,1]]",
        "outline = 3",
        "name = \"x\"\noutline = [[0,0],[1,0],[1,1],[0,1]]\nextra = 1",
    ] {
        assert!(
            matches!(
                Marker::from_toml_str(bad),
                Err(GeometryError::Marker { .. })
            ),
            "{bad}"
        );
    }
}
