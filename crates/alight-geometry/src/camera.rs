//! Pinhole camera with Brown-Conrady distortion (OpenCV's model and parameter order).
//!
//! Camera frame C: x right, y down, z forward (CONVENTIONS.md). A point `X_cam` projects to
//! normalised `(x, y) = (X/Z, Y/Z)`, distorted by
//! `x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)`,
//! `y' = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y`, then
//! `u = fx x' + cx`, `v = fy y' + cy` (pixel centres at integers, as OpenCV).
//! Undistortion inverts the distortion by Gauss-Newton on the full Jacobian (not OpenCV's fixed
//! five fixed-point steps), to 1e-12 in normalised units where the model is invertible.

use crate::GeometryError;
use nalgebra::{Matrix2, Point2, Unit, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Distortion coefficients `[k1, k2, p1, p2, k3]` (OpenCV order).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial, r^2.
    pub k1: f64,
    /// Radial, r^4.
    pub k2: f64,
    /// Tangential.
    pub p1: f64,
    /// Tangential.
    pub p2: f64,
    /// Radial, r^6.
    pub k3: f64,
}

impl Distortion {
    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
            .iter()
            .all(|&v| v == 0.0)
    }

    /// Distorts normalised coordinates.
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        (
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    fn jacobian(&self, x: f64, y: f64) -> Matrix2<f64> {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3); // d radial / d r2
        let (dr_dx, dr_dy) = (2.0 * x, 2.0 * y);
        Matrix2::new(
            radial + x * dradial * dr_dx + 2.0 * self.p1 * y + self.p2 * (dr_dx + 4.0 * x),
            x * dradial * dr_dy + 2.0 * self.p1 * x + self.p2 * dr_dy,
            y * dradial * dr_dx + self.p1 * dr_dx + 2.0 * self.p2 * y,
            radial + y * dradial * dr_dy + self.p1 * (dr_dy + 4.0 * y) + 2.0 * self.p2 * x,
        )
    }

    /// Inverts [`Distortion::apply`]; `None` if Gauss-Newton does not converge.
    pub fn invert(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        if self.is_zero() {
            return Some((xd, yd));
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..50 {
            let (fx, fy) = self.apply(x, y);
            let r = Vector2::new(fx - xd, fy - yd);
            if r.norm() < 1e-13 {
                return Some((x, y));
            }
            let step = self.jacobian(x, y).try_inverse()? * r;
            x -= step.x;
            y -= step.y;
            if !(x.is_finite() && y.is_finite()) {
                return None;
            }
        }
        let (fx, fy) = self.apply(x, y);
        ((fx - xd).hypot(fy - yd) < 1e-9).then_some((x, y))
    }
}

/// The camera file of CONVENTIONS.md.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    width: u32,
    height: u32,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    hfov_deg: Option<f64>,
    dist: Option<Vec<f64>>,
}

/// A calibrated pinhole camera; intrinsics in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Camera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Lens distortion.
    pub dist: Distortion,
}

impl Camera {
    /// The camera of alight's rendered horizon sets: 640x480, 60 deg horizontal field of view.
    pub fn horizon_reference() -> Camera {
        Camera::from_hfov(640, 480, 60.0).expect("a field of view within (0, 180) deg")
    }

    /// The camera of alight's rendered runway approaches: 720x480, 50 deg horizontal field of
    /// view.
    pub fn runway_reference() -> Camera {
        Camera::from_hfov(720, 480, 50.0).expect("a field of view within (0, 180) deg")
    }

    /// The camera of alight's rendered landing targets (document 001's): 737x575, 95 x 59 deg.
    pub fn target_reference() -> Camera {
        Camera::from_fov(737, 575, 95.0, 59.0).expect("fields of view within (0, 180) deg")
    }

    /// A distortion-free camera with square pixels, centred principal point
    /// (`cx = (width - 1) / 2`) and horizontal field of view `hfov_deg`.
    ///
    /// # Errors
    /// [`GeometryError::CameraValue`] for a zero size or a field of view outside (0, 180).
    pub fn from_hfov(width: u32, height: u32, hfov_deg: f64) -> Result<Camera, GeometryError> {
        if !(hfov_deg.is_finite() && hfov_deg > 0.0 && hfov_deg < 180.0) {
            return Err(GeometryError::CameraValue {
                name: "hfov_deg",
                value: hfov_deg,
                reason: "must be in (0, 180)",
            });
        }
        let f = width as f64 / 2.0 / (hfov_deg.to_radians() / 2.0).tan();
        let cam = Camera {
            width,
            height,
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            dist: Distortion::default(),
        };
        cam.validate()?;
        Ok(cam)
    }

    /// A distortion-free camera, centred principal point, with separate horizontal and vertical
    /// fields of view (non-square pixels when they disagree with the aspect ratio).
    ///
    /// # Errors
    /// [`GeometryError::CameraValue`] for a zero size or a field of view outside (0, 180).
    pub fn from_fov(
        width: u32,
        height: u32,
        hfov_deg: f64,
        vfov_deg: f64,
    ) -> Result<Camera, GeometryError> {
        if !(vfov_deg.is_finite() && vfov_deg > 0.0 && vfov_deg < 180.0) {
            return Err(GeometryError::CameraValue {
                name: "vfov_deg",
                value: vfov_deg,
                reason: "must be in (0, 180)",
            });
        }
        let mut cam = Camera::from_hfov(width, height, hfov_deg)?;
        cam.fy = height as f64 / 2.0 / (vfov_deg.to_radians() / 2.0).tan();
        cam.validate()?;
        Ok(cam)
    }

    /// Parses and validates a camera file (TOML, CONVENTIONS.md).
    ///
    /// # Errors
    /// [`GeometryError::CameraSyntax`] for bad TOML, unknown keys, or mixing `hfov_deg` with
    /// `fx/fy/cx/cy`; [`GeometryError::CameraValue`] for values that cannot be used.
    pub fn from_toml_str(text: &str) -> Result<Camera, GeometryError> {
        let f: CameraFile = toml::from_str(text).map_err(|e| GeometryError::CameraSyntax {
            reason: e.message().to_string(),
        })?;
        let mut cam = match (f.hfov_deg, f.fx, f.fy, f.cx, f.cy) {
            (Some(h), None, None, None, None) => Camera::from_hfov(f.width, f.height, h)?,
            (None, Some(fx), Some(fy), Some(cx), Some(cy)) => Camera {
                width: f.width,
                height: f.height,
                fx,
                fy,
                cx,
                cy,
                dist: Distortion::default(),
            },
            (Some(_), ..) => {
                return Err(GeometryError::CameraSyntax {
                    reason: "give either hfov_deg or fx, fy, cx, cy, not both".to_string(),
                })
            }
            _ => {
                return Err(GeometryError::CameraSyntax {
                    reason: "need fx, fy, cx and cy (or hfov_deg)".to_string(),
                })
            }
        };
        if let Some(d) = f.dist {
            if d.len() != 5 {
                return Err(GeometryError::CameraSyntax {
                    reason: format!("dist has {} values; expected [k1, k2, p1, p2, k3]", d.len()),
                });
            }
            cam.dist = Distortion {
                k1: d[0],
                k2: d[1],
                p1: d[2],
                p2: d[3],
                k3: d[4],
            };
        }
        cam.validate()?;
        Ok(cam)
    }

    /// The camera as a camera file (explicit intrinsics).
    pub fn to_toml_string(&self) -> String {
        let mut s = format!(
            "width = {}\nheight = {}\nfx = {:?}\nfy = {:?}\ncx = {:?}\ncy = {:?}\n",
            self.width, self.height, self.fx, self.fy, self.cx, self.cy
        );
        if !self.dist.is_zero() {
            let d = self.dist;
            s += &format!(
                "dist = [{:?}, {:?}, {:?}, {:?}, {:?}]\n",
                d.k1, d.k2, d.p1, d.p2, d.k3
            );
        }
        s
    }

    /// Checks every value: positive finite size and focal lengths, principal point on the image,
    /// finite distortion.
    ///
    /// # Errors
    /// [`GeometryError::CameraValue`] naming the first bad value.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let bad = |name, value, reason| {
            Err(GeometryError::CameraValue {
                name,
                value,
                reason,
            })
        };
        if self.width == 0 || self.width > 65535 {
            return bad("width", self.width as f64, "must be 1..65535 pixels");
        }
        if self.height == 0 || self.height > 65535 {
            return bad("height", self.height as f64, "must be 1..65535 pixels");
        }
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "focal length must be positive and finite");
            }
        }
        if !(self.cx.is_finite() && self.cx >= -0.5 && self.cx <= self.width as f64 - 0.5) {
            return bad("cx", self.cx, "principal point must lie on the image");
        }
        if !(self.cy.is_finite() && self.cy >= -0.5 && self.cy <= self.height as f64 - 0.5) {
            return bad("cy", self.cy, "principal point must lie on the image");
        }
        let d = self.dist;
        for (name, v) in [
            ("dist.k1", d.k1),
            ("dist.k2", d.k2),
            ("dist.p1", d.p1),
            ("dist.p2", d.p2),
            ("dist.k3", d.k3),
        ] {
            if !v.is_finite() {
                return bad(name, v, "distortion must be finite");
            }
        }
        Ok(())
    }

    /// Horizontal field of view, radians (of the pinhole part).
    pub fn hfov(&self) -> f64 {
        2.0 * (self.width as f64 / 2.0 / self.fx).atan()
    }

    /// Vertical field of view, radians (of the pinhole part).
    pub fn vfov(&self) -> f64 {
        2.0 * (self.height as f64 / 2.0 / self.fy).atan()
    }

    /// Projects a point in camera coordinates (metres) to pixels; `None` behind the camera.
    pub fn project(&self, p_cam: &Vector3<f64>) -> Option<Point2<f64>> {
        if p_cam.z.is_nan() || p_cam.z <= 1e-12 {
            return None;
        }
        let (x, y) = self.dist.apply(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        Some(Point2::new(self.fx * x + self.cx, self.fy * y + self.cy))
    }

    /// Pixel of an ideal (undistorted) normalised coordinate, no distortion applied.
    pub fn pinhole_pixel(&self, normalised: &Vector2<f64>) -> Point2<f64> {
        Point2::new(
            self.fx * normalised.x + self.cx,
            self.fy * normalised.y + self.cy,
        )
    }

    /// Undistorted normalised coordinates `(X/Z, Y/Z)` of a pixel; `None` if it cannot be inverted.
    pub fn normalised(&self, pixel: &Point2<f64>) -> Option<Vector2<f64>> {
        let xd = (pixel.x - self.cx) / self.fx;
        let yd = (pixel.y - self.cy) / self.fy;
        self.dist.invert(xd, yd).map(|(x, y)| Vector2::new(x, y))
    }

    /// Unit viewing ray of a pixel, camera frame.
    pub fn back_project(&self, pixel: &Point2<f64>) -> Option<Unit<Vector3<f64>>> {
        self.normalised(pixel)
            .map(|n| Unit::new_normalize(Vector3::new(n.x, n.y, 1.0)))
    }

    /// The pixel where `pixel` would be without lens distortion (same intrinsics).
    pub fn undistort_pixel(&self, pixel: &Point2<f64>) -> Option<Point2<f64>> {
        self.normalised(pixel).map(|n| self.pinhole_pixel(&n))
    }

    /// True when a pixel position lies on the image (pixel centres `0..width-1`, with the half-pixel
    /// rim).
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        p.x >= -0.5
            && p.y >= -0.5
            && p.x <= self.width as f64 - 0.5
            && p.y <= self.height as f64 - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_cameras_have_their_fields_of_view() {
        for (c, w, h, hfov, vfov) in [
            (Camera::horizon_reference(), 640, 480, 60.0, None),
            (Camera::runway_reference(), 720, 480, 50.0, None),
            (Camera::target_reference(), 737, 575, 95.0, Some(59.0)),
        ] {
            assert_eq!((c.width, c.height), (w, h));
            assert!((c.hfov().to_degrees() - hfov).abs() < 1e-9);
            if let Some(v) = vfov {
                assert!((c.vfov().to_degrees() - v).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn parses_both_forms_and_round_trips() {
        let c = Camera::from_toml_str(
            "width = 720\nheight = 480\nfx = 771.9\nfy = 771.9\ncx = 359.5\ncy = 239.5\n",
        )
        .unwrap();
        assert_eq!((c.width, c.fx, c.cy), (720, 771.9, 239.5));
        let h = Camera::from_toml_str("width = 720\nheight = 480\nhfov_deg = 50.0").unwrap();
        assert!((h.hfov().to_degrees() - 50.0).abs() < 1e-9);
        assert_eq!((h.cx, h.cy), (359.5, 239.5));
        let d = Camera::from_toml_str("width = 640\nheight = 480\nfx = 500\nfy = 501\ncx = 320\ncy = 240\ndist = [-0.2, 0.05, 0.001, -0.002, 0.0]").unwrap();
        assert_eq!(Camera::from_toml_str(&d.to_toml_string()).unwrap(), d);
    }

    #[test]
    fn rejects_nonsense() {
        let cases = [
            "width = 720\nheight = 480\nfx = -5\nfy = 700\ncx = 359.5\ncy = 239.5",
            "width = 720\nheight = 480\nfx = 0\nfy = 700\ncx = 359.5\ncy = 239.5",
            "width = 720\nheight = 480\nfx = 700\nfy = 700\ncx = 1000\ncy = 239.5",
            "width = 720\nheight = 480\nfx = nan\nfy = 700\ncx = 359.5\ncy = 239.5",
            "width = 720\nheight = 480\nfx = 700\nfy = 700\ncx = 359.5\ncy = -3",
            "width = 0\nheight = 480\nhfov_deg = 50",
            "width = 720\nheight = 480\nhfov_deg = 190",
            "width = 720\nheight = 480\nhfov_deg = 50\nfx = 700",
            "width = 720\nheight = 480",
            "width = 720\nheight = 480\nhfov_deg = 50\nzoom = 2",
            "width = 720\nheight = 480\nhfov_deg = 50\ndist = [0.1, 0.2]",
            "width = 720\nheight = 480\nhfov_deg = 50\ndist = [0.1, 0.2, 0, 0, inf]",
            "this is not toml",
        ];
        for c in cases {
            let e = Camera::from_toml_str(c);
            assert!(e.is_err(), "accepted: {c}");
            assert!(!e.unwrap_err().to_string().contains('\n'), "one-line error");
        }
    }

    #[test]
    fn project_back_project_round_trip_with_distortion() {
        let mut c = Camera::from_hfov(640, 480, 70.0).unwrap();
        c.dist = Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
            k3: -0.01,
        };
        for &(x, y, z) in &[
            (0.0, 0.0, 1.0),
            (0.3, -0.2, 1.0),
            (-2.0, 1.1, 4.0),
            (0.5, 0.35, 1.0),
        ] {
            let p = Vector3::new(x, y, z);
            let px = c.project(&p).unwrap();
            let ray = c.back_project(&px).unwrap();
            let expect = p.normalize();
            assert!((ray.into_inner() - expect).norm() < 1e-10, "{p:?}");
        }
        assert!(c.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        // Distortion-free: a point on the optical axis lands on the principal point.
        let c0 = Camera::from_hfov(640, 480, 70.0).unwrap();
        let px = c0.project(&Vector3::new(0.0, 0.0, 3.0)).unwrap();
        assert_eq!((px.x, px.y), (c0.cx, c0.cy));
        // hfov: a ray at half the field of view lands on the image edge (u = -0.5 + width)...
        let edge = c0
            .project(&Vector3::new((35f64).to_radians().tan(), 0.0, 1.0))
            .unwrap();
        assert!((edge.x - (c0.cx + 320.0)).abs() < 1e-9);
    }
}

#[cfg(test)]
mod opencv_parity {
    use super::*;

    /// `cv2.projectPoints` and `cv2.undistortPoints` on the same model (fixtures/opencv).
    #[test]
    fn projection_and_undistortion_match_opencv() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/opencv/manifest.json");
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("missing fixture {}: {e}", path.display()));
        let m: serde_json::Value = serde_json::from_str(&text).unwrap();
        let c = &m["camera"];
        let d: Vec<f64> = c["dist"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let cam = Camera {
            width: 640,
            height: 480,
            fx: c["fx"].as_f64().unwrap(),
            fy: c["fy"].as_f64().unwrap(),
            cx: c["cx"].as_f64().unwrap(),
            cy: c["cy"].as_f64().unwrap(),
            dist: Distortion {
                k1: d[0],
                k2: d[1],
                p1: d[2],
                p2: d[3],
                k3: d[4],
            },
        };
        let pts = c["points"].as_array().unwrap();
        let pix = c["pixels"].as_array().unwrap();
        let und = c["undistorted_normalised"].as_array().unwrap();
        for ((p, q), n) in pts.iter().zip(pix).zip(und) {
            let f = |v: &serde_json::Value, i: usize| v[i].as_f64().unwrap();
            let ours = cam
                .project(&Vector3::new(f(p, 0), f(p, 1), f(p, 2)))
                .unwrap();
            assert!(
                (ours.x - f(q, 0)).abs() < 1e-6 && (ours.y - f(q, 1)).abs() < 1e-6,
                "{ours:?} vs {q}"
            );
            let back = cam.normalised(&Point2::new(f(q, 0), f(q, 1))).unwrap();
            assert!(
                (back.x - f(n, 0)).abs() < 1e-6 && (back.y - f(n, 1)).abs() < 1e-6,
                "{back:?} vs {n}"
            );
        }
    }
}
