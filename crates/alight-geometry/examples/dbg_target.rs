use alight_geometry::frames::{world_from_cam, Euler, Mount};
use alight_geometry::target::*;
use alight_geometry::Camera;
use nalgebra::*;
fn main() {
    let att = Euler::from_degrees(0.0, 0.0, 30.0);
    let r = world_from_cam(&att, &Mount::Downward).inverse();
    println!("{}", r.matrix());
    let cam = Camera::target_reference();
    let t = Marker::default_t();
    let p = alight_geometry::pose::Pose {
        rotation: r,
        translation: Vector3::new(0.1, 0.2, 3.0),
    };
    let img: Vec<Point2<f64>> = (0..8)
        .map(|i| p.project(&cam, &t.vertex(i)).unwrap())
        .collect();
    let h = homography_dlt(&t.outline, &img).unwrap();
    for (m, q) in t.outline.iter().zip(&img) {
        println!("{} {}", apply_homography(&h, m).unwrap(), q);
    }
    let est = pose_from_homography(&cam, &h).unwrap();
    println!("{} {}", est.rotation.matrix(), est.translation);
}
