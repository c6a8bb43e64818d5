//! Rotations and frames of CONVENTIONS.md.
//!
//! Body B: x nose, y right wing, z down. World: NED. Attitude: Z-Y-X Euler angles,
//! `world_from_body = Rz(yaw) * Ry(pitch) * Rx(roll)`; roll positive right wing down, pitch positive
//! nose up, yaw positive nose right. Transforms are named by the spaces they map:
//! `p_world = world_from_body * p_body`.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Mean earth radius used for the dip of the horizon, metres.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// Vehicle attitude, Z-Y-X Euler angles in radians.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Euler {
    /// Roll about body x, radians (right wing down positive).
    pub roll: f64,
    /// Pitch about body y, radians (nose up positive).
    pub pitch: f64,
    /// Yaw about world z (down), radians (nose right positive).
    pub yaw: f64,
}

/// Rotation about x by `a` radians.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a` radians.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a` radians.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl Euler {
    /// Angles from degrees.
    pub fn from_degrees(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Euler {
        Euler {
            roll: roll_deg.to_radians(),
            pitch: pitch_deg.to_radians(),
            yaw: yaw_deg.to_radians(),
        }
    }

    /// `world_from_body = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn world_from_body(&self) -> Rotation3<f64> {
        Rotation3::from_matrix_unchecked(rot_z(self.yaw) * rot_y(self.pitch) * rot_x(self.roll))
    }

    /// Angles of a `world_from_body` rotation; pitch in [-pi/2, pi/2], roll and yaw in (-pi, pi].
    /// At pitch = +-pi/2 (gimbal lock) roll is set to 0 and yaw takes the whole rotation.
    pub fn from_world_from_body(r: &Rotation3<f64>) -> Euler {
        let m = r.matrix();
        let pitch = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
        if m[(2, 0)].abs() > 1.0 - 1e-12 {
            let yaw = (-m[(0, 1)]).atan2(m[(1, 1)]);
            return Euler {
                roll: 0.0,
                pitch,
                yaw,
            };
        }
        Euler {
            roll: m[(2, 1)].atan2(m[(2, 2)]),
            pitch,
            yaw: m[(1, 0)].atan2(m[(0, 0)]),
        }
    }
}

/// How the camera is mounted on the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mount {
    /// Forward-looking: camera z = body x, camera x = body y, camera y = body z.
    Forward,
    /// Downward-looking: camera z = body z, camera x = body y, camera y = -body x
    /// (top of the image toward the nose).
    Downward,
    /// Any other mount, as `body_from_cam`.
    Custom(Rotation3<f64>),
}

impl Mount {
    /// `body_from_cam`: columns are the camera axes in body coordinates.
    pub fn body_from_cam(&self) -> Rotation3<f64> {
        match self {
            Mount::Forward => Rotation3::from_matrix_unchecked(Matrix3::new(
                0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            )),
            Mount::Downward => Rotation3::from_matrix_unchecked(Matrix3::new(
                0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            )),
            Mount::Custom(r) => *r,
        }
    }
}

/// `world_from_cam` for a vehicle attitude and camera mount.
pub fn world_from_cam(attitude: &Euler, mount: &Mount) -> Rotation3<f64> {
    attitude.world_from_body() * mount.body_from_cam()
}

/// Vehicle attitude from a `world_from_cam` rotation through the mount.
pub fn attitude_from_world_from_cam(world_from_cam: &Rotation3<f64>, mount: &Mount) -> Euler {
    Euler::from_world_from_body(&(world_from_cam * mount.body_from_cam().inverse()))
}

/// Dip of the sea horizon below the level at height `height_m` above the surface, radians:
/// `acos(R / (R + h))`, computed as `atan(sqrt(h (2R + h)) / R)` to keep precision at small `h`.
/// Zero for `h <= 0`.
pub fn dip_angle(height_m: f64) -> f64 {
    if height_m <= 0.0 {
        return 0.0;
    }
    ((height_m * (2.0 * EARTH_RADIUS_M + height_m)).sqrt() / EARTH_RADIUS_M).atan()
}

/// Unit vector pointing down in NED.
pub fn down() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Camera;
    use nalgebra::Point2;

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>) -> bool {
        (a - b).abs().max() < 1e-12
    }

    #[test]
    fn euler_conventions_by_their_physical_meaning() {
        // pitch up: the nose (body x) points up, i.e. negative world z (NED)
        let up = Euler::from_degrees(0.0, 10.0, 0.0).world_from_body() * Vector3::x();
        assert!(up.z < 0.0 && up.x > 0.0);
        // roll right: the right wing (body y) points down, positive world z
        let wing = Euler::from_degrees(10.0, 0.0, 0.0).world_from_body() * Vector3::y();
        assert!(wing.z > 0.0);
        // yaw right (90 deg): nose points east
        let nose = Euler::from_degrees(0.0, 0.0, 90.0).world_from_body() * Vector3::x();
        assert!((nose - Vector3::y()).norm() < 1e-12);
        // and the matrix equals nalgebra's Z-Y-X composition
        let e = Euler::from_degrees(12.0, -7.0, 130.0);
        let na = Rotation3::from_euler_angles(e.roll, e.pitch, e.yaw);
        assert!(close(e.world_from_body().matrix(), na.matrix()));
    }

    #[test]
    fn euler_round_trip() {
        for &(r, p, y) in &[
            (0.0, 0.0, 0.0),
            (30.0, -20.0, 170.0),
            (-179.0, 89.0, -45.0),
            (5.0, 0.1, -179.9),
        ] {
            let e = Euler::from_degrees(r, p, y);
            let back = Euler::from_world_from_body(&e.world_from_body());
            assert!(
                close(
                    back.world_from_body().matrix(),
                    e.world_from_body().matrix()
                ),
                "{r} {p} {y}"
            );
        }
        let lock = Euler::from_degrees(20.0, 90.0, 10.0);
        let back = Euler::from_world_from_body(&lock.world_from_body());
        assert!(close(
            back.world_from_body().matrix(),
            lock.world_from_body().matrix()
        ));
    }

    #[test]
    fn mounts_are_rotations_with_documented_axes() {
        for m in [Mount::Forward, Mount::Downward] {
            let r = m.body_from_cam();
            assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
            assert!(close(
                &(r.matrix() * r.matrix().transpose()),
                &Matrix3::identity()
            ));
        }
        let f = Mount::Forward.body_from_cam();
        assert_eq!(f * Vector3::z(), Vector3::x()); // optical axis = nose
        assert_eq!(f * Vector3::x(), Vector3::y()); // image right = right wing
        assert_eq!(f * Vector3::y(), Vector3::z()); // image down = body down
        let d = Mount::Downward.body_from_cam();
        assert_eq!(d * Vector3::z(), Vector3::z());
        assert_eq!(d * -Vector3::y(), Vector3::x()); // image up = nose
    }

    /// Image row of a far level point straight ahead for a forward camera at an attitude.
    fn horizon_row(pitch_deg: f64) -> f64 {
        let cam = Camera::horizon_reference();
        let cam_from_world =
            world_from_cam(&Euler::from_degrees(0.0, pitch_deg, 0.0), &Mount::Forward).inverse();
        cam.project(&(cam_from_world * Vector3::new(1e6, 0.0, 0.0)))
            .unwrap()
            .y
    }

    #[test]
    fn nose_up_moves_the_horizon_down_in_a_forward_camera() {
        assert!((horizon_row(0.0) - 239.5).abs() < 1e-6);
        assert!(horizon_row(5.0) > horizon_row(0.0) + 10.0);
        assert!(horizon_row(-5.0) < horizon_row(0.0) - 10.0);
    }

    #[test]
    fn right_roll_tilts_the_horizon_counter_clockwise_in_the_image() {
        // Rolling right, the left part of the horizon goes down in the image: the point to the left
        // of the centre has a larger v than the one to the right.
        let cam = Camera::horizon_reference();
        let cam_from_world =
            world_from_cam(&Euler::from_degrees(10.0, 0.0, 0.0), &Mount::Forward).inverse();
        let left = cam
            .project(&(cam_from_world * Vector3::new(1e6, -3e5, 0.0)))
            .unwrap();
        let right = cam
            .project(&(cam_from_world * Vector3::new(1e6, 3e5, 0.0)))
            .unwrap();
        assert!(left.x < right.x && right.y < left.y);
    }

    #[test]
    fn downward_camera_over_upright_t_is_identity() {
        // T frame: x east (crossbar to the T's right), y south (toward the foot), z down.
        let world_from_target = Rotation3::from_matrix_unchecked(Matrix3::new(
            0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ));
        // Level vehicle, nose north (toward the crossbar, seen at the top of the image).
        let wfc = world_from_cam(&Euler::default(), &Mount::Downward);
        let cam_from_target = wfc.inverse() * world_from_target;
        assert!(close(cam_from_target.matrix(), &Matrix3::identity()));
        // and the crossbar (target -y from the origin) appears toward the top of the image
        let cam = Camera::from_hfov(737, 575, 95.0).unwrap();
        let p = cam
            .project(
                &(cam_from_target * Vector3::new(0.0, -0.3, 0.0) + Vector3::new(0.0, 0.0, 3.0)),
            )
            .unwrap();
        assert!(p.y < cam.cy && (p.x - cam.cx).abs() < 1e-9);
        let _ = Point2::new(0.0, 0.0);
    }

    #[test]
    fn dip_angle_matches_the_closed_form() {
        for h in [0.5, 20.0, 100.0, 3000.0] {
            let exact = (EARTH_RADIUS_M / (EARTH_RADIUS_M + h)).acos();
            assert!((dip_angle(h) - exact).abs() < 1e-9, "{h}");
        }
        // 20 m: about 0.1435 deg
        assert!((dip_angle(20.0).to_degrees() - 0.1435).abs() < 0.001);
        assert_eq!(dip_angle(-1.0), 0.0);
    }
}
