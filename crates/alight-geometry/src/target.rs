//! Planar landing markers (the T of CONVENTIONS.md, a helipad H, any simple polygon) and the
//! marker's pose in the camera.
//!
//! Two estimates live here, side by side:
//! - [`vanishing_attitude`]: document 001's method. The two sets of parallel edges (A: the
//!   crossbar, along the target x axis; B: the stem, along y) meet at vanishing points whose rays
//!   are the axes' directions in the camera (its equations 8-9); z is their cross product, and the
//!   angles between these axes and the camera's (equation 10) are the paper's roll, pitch and yaw.
//! - [`pose_from_homography`] then [`refine_marker_pose`]: the full 6-DOF pose `R_cam_from_target`,
//!   `t_cam_m` from the outline's corners by a homography, refined on sub-pixel edge points by
//!   Gauss-Newton, with a covariance; [`mirrored_pose`] seeds the second planar solution so that a
//!   caller can refuse a pose that its data cannot tell from its mirror image.
//!
//! Marker coordinates are metres in the marker frame: x to the marker's right, y toward its foot
//! (for the T, along the stem), z = x cross y, down into the ground when seen from above. Image
//! points are ideal pinhole pixels.

use crate::frames::{attitude_from_world_from_cam, Euler, Mount};
use crate::polygon;
use crate::pose::{self, ideal_ray, intrinsics, LmParams, Pose, PoseFit};
use crate::{Camera, GeometryError};
use nalgebra::{Matrix3, Point2, Rotation3, Unit, Vector2, Vector3};
use serde::Deserialize;

/// A planar marker: a simple polygon in the marker frame, metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Name, for messages and output.
    pub name: String,
    /// Outline vertices in order, metres; stored clockwise as seen from above with the marker's
    /// y axis pointing down the screen (positive shoelace area).
    pub outline: Vec<Point2<f64>>,
    /// Order of rotational symmetry (1 for the T, 2 for the H); yaw is known modulo
    /// `360 / symmetry` degrees.
    pub symmetry: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MarkerFile {
    name: Option<String>,
    outline: Vec<[f64; 2]>,
}

impl Marker {
    /// A marker from its outline (metres, either orientation).
    ///
    /// # Errors
    /// [`GeometryError::Marker`] for fewer than four vertices, a non-finite coordinate, a polygon
    /// that crosses itself, or one of zero area.
    pub fn new(name: &str, outline: &[[f64; 2]]) -> Result<Marker, GeometryError> {
        let bad = |reason: String| GeometryError::Marker { reason };
        if outline.len() < 4 {
            return Err(bad(format!(
                "outline has {} vertices; a pose needs at least 4",
                outline.len()
            )));
        }
        if let Some(p) = outline
            .iter()
            .find(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(bad(format!("vertex {p:?} is not finite")));
        }
        let mut v: Vec<Point2<f64>> = outline.iter().map(|p| Point2::new(p[0], p[1])).collect();
        if !polygon::is_simple(&v) {
            return Err(bad("outline crosses itself or repeats a vertex".to_string()));
        }
        let area = polygon::signed_area(&v);
        let size = v.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        if area.abs() <= 1e-9 * size * size || size == 0.0 {
            return Err(bad("outline has no area".to_string()));
        }
        if area < 0.0 {
            v.reverse();
        }
        let symmetry = polygon::rotational_symmetry(&v, 1e-6 * size);
        Ok(Marker {
            name: name.to_string(),
            outline: v,
            symmetry,
        })
    }

    /// The block-letter T: crossbar `crossbar_m` long, bars `thickness_m` thick, stem `stem_m`
    /// below the crossbar; origin where the centre lines meet (CONVENTIONS.md).
    pub fn t(crossbar_m: f64, thickness_m: f64, stem_m: f64) -> Result<Marker, GeometryError> {
        let (a, t) = (crossbar_m / 2.0, thickness_m / 2.0);
        Marker::new(
            "T",
            &[
                [-a, -t],
                [a, -t],
                [a, t],
                [t, t],
                [t, t + stem_m],
                [-t, t + stem_m],
                [-t, t],
                [-a, t],
            ],
        )
    }

    /// The default T of CONVENTIONS.md: crossbar 1.00 m, bars 0.25 m, stem 0.75 m.
    pub fn default_t() -> Marker {
        Marker::t(1.0, 0.25, 0.75).expect("the default T is a valid polygon")
    }

    /// A helipad H `size_m` square: legs and bar a quarter of the size thick, origin at the
    /// centre, x across the bar, y along the legs.
    pub fn helipad_h(size_m: f64) -> Result<Marker, GeometryError> {
        let (h, l, b) = (size_m / 2.0, size_m / 4.0, size_m / 8.0);
        Marker::new(
            "H",
            &[
                [-h, -h],
                [-h + l, -h],
                [-h + l, -b],
                [h - l, -b],
                [h - l, -h],
                [h, -h],
                [h, h],
                [h - l, h],
                [h - l, b],
                [-h + l, b],
                [-h + l, h],
                [-h, h],
            ],
        )
    }

    /// A marker file: `name = "..."` and `outline = [[x, y], ...]` in metres.
    ///
    /// # Errors
    /// [`GeometryError::Marker`] for bad TOML, unknown keys, or an outline [`Marker::new`] refuses.
    pub fn from_toml_str(text: &str) -> Result<Marker, GeometryError> {
        let f: MarkerFile = toml::from_str(text).map_err(|e| GeometryError::Marker {
            reason: e.message().to_string(),
        })?;
        Marker::new(f.name.as_deref().unwrap_or("marker"), &f.outline)
    }

    /// The marker file text that [`Marker::from_toml_str`] reads back.
    pub fn to_toml_string(&self) -> String {
        let pts: Vec<String> = self
            .outline_xy()
            .iter()
            .map(|p| format!("[{}, {}]", p[0], p[1]))
            .collect();
        format!(
            "# alight marker: outline in metres, x to the marker's right, y toward its foot\nname = \"{}\"\noutline = [{}]\n",
            self.name,
            pts.join(", ")
        )
    }

    /// The outline as `[x, y]` pairs, metres.
    pub fn outline_xy(&self) -> Vec<[f64; 2]> {
        self.outline.iter().map(|p| [p.x, p.y]).collect()
    }

    /// Vertex `i` (modulo the count) in the marker frame, metres, `z = 0`.
    pub fn vertex(&self, i: usize) -> Vector3<f64> {
        let p = self.outline[i % self.outline.len()];
        Vector3::new(p.x, p.y, 0.0)
    }

    /// Side `i` as a point and a direction (from vertex `i` to vertex `i + 1`), metres.
    pub fn side(&self, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.vertex(i);
        (a, self.vertex(i + 1) - a)
    }

    /// Area, square metres.
    pub fn area_m2(&self) -> f64 {
        polygon::signed_area(&self.outline)
    }

    /// Largest distance of a vertex from the origin, metres.
    pub fn extent_m(&self) -> f64 {
        self.outline
            .iter()
            .map(|p| p.coords.norm())
            .fold(0.0, f64::max)
    }

    /// Yaw ambiguity in degrees (`360 / symmetry`), `None` for a marker with one orientation.
    pub fn yaw_ambiguity_deg(&self) -> Option<f64> {
        (self.symmetry > 1).then(|| 360.0 / self.symmetry as f64)
    }
}

/// Homography `H` with `dst ~ H (src, 1)` by the normalised direct linear transform (Hartley);
/// `None` for fewer than four pairs or a degenerate configuration.
pub fn homography_dlt(src: &[Point2<f64>], dst: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    let n = src.len();
    if n < 4 || dst.len() != n {
        return None;
    }
    let (ts, td) = (normaliser(src)?, normaliser(dst)?);
    // A^T A accumulated row pair by row pair (fixed size: no allocation)
    let mut ata = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for i in 0..n {
        let p = ts * Vector3::new(src[i].x, src[i].y, 1.0);
        let q = td * Vector3::new(dst[i].x, dst[i].y, 1.0);
        let (x, y, u, v) = (p.x, p.y, q.x, q.y);
        let r0 = nalgebra::SVector::<f64, 9>::from([-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
        let r1 = nalgebra::SVector::<f64, 9>::from([0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
        ata += r0 * r0.transpose() + r1 * r1.transpose();
    }
    let eig = ata.symmetric_eigen();
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let h = eig.eigenvectors.column(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let full = td.try_inverse()? * hn * ts;
    full.iter().all(|x| x.is_finite()).then_some(full)
}

/// Similarity moving the points' centroid to the origin and their mean distance to sqrt(2).
fn normaliser(p: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    let n = p.len() as f64;
    let c = p.iter().fold(Vector2::zeros(), |a, q| a + q.coords) / n;
    let d = p.iter().map(|q| (q.coords - c).norm()).sum::<f64>() / n;
    (d > 1e-12).then(|| {
        let s = std::f64::consts::SQRT_2 / d;
        Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
    })
}

/// Maps a plane point through a homography; `None` at infinity.
pub fn apply_homography(h: &Matrix3<f64>, p: &Point2<f64>) -> Option<Point2<f64>> {
    let q = h * Vector3::new(p.x, p.y, 1.0);
    (q.z.abs() > 1e-12).then(|| Point2::new(q.x / q.z, q.y / q.z))
}

/// The pose of a plane whose points `(x, y, 0)` map to ideal pixels by `h`:
/// `K^-1 H = s [r1 r2 t]`, scaled so the rotation's columns have unit length on average, signed
/// so that the plane is in front of the camera, and the rotation made orthonormal (nearest in
/// Frobenius norm). `None` for a degenerate homography.
pub fn pose_from_homography(camera: &Camera, h: &Matrix3<f64>) -> Option<Pose> {
    let m = intrinsics(camera).try_inverse()? * h;
    let (c1, c2, c3) = (m.column(0), m.column(1), m.column(2));
    let norm = (c1.norm() + c2.norm()) / 2.0;
    if norm <= 1e-12 {
        return None;
    }
    let mut s = 1.0 / norm;
    if c3.z * s < 0.0 {
        s = -s;
    }
    let (r1, r2) = (c1 * s, c2 * s);
    let r3 = r1.cross(&r2);
    let approx = Matrix3::from_columns(&[r1, r2, r3]);
    let rotation = nearest_rotation(&approx)?;
    Some(Pose {
        rotation,
        translation: c3 * s,
    })
}

/// The rotation nearest to `m` in Frobenius norm (by SVD); `None` when `m` is degenerate.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * vt;
    r.iter()
        .all(|x| x.is_finite())
        .then(|| Rotation3::from_matrix_unchecked(r))
}

/// The other planar solution as a starting point: the plane's normal reflected about the line
/// of sight to `centre` (marker frame, metres), the marker kept where it is. Under weak
/// perspective the two are exact mirror images; [`refine_marker_pose`] then finds the true
/// second minimum.
pub fn mirrored_pose(pose: &Pose, centre: &Vector3<f64>) -> Pose {
    let n = pose.rotation * Vector3::z();
    let sight = pose.to_cam(centre).normalize();
    let n2 = sight * (2.0 * n.dot(&sight)) - n;
    let turn = Rotation3::rotation_between(&n, &n2).unwrap_or_else(Rotation3::identity);
    let rotation = turn * pose.rotation;
    // keep the centre in place
    let translation = pose.to_cam(centre) - rotation * centre;
    Pose {
        rotation,
        translation,
    }
}

/// Measured edge points of one marker side (ideal pixels).
#[derive(Clone, Debug, PartialEq)]
pub struct SidePoints {
    /// Side index: from vertex `side` to vertex `side + 1`.
    pub side: usize,
    /// Sub-pixel edge points.
    pub points: Vec<Point2<f64>>,
}

/// Residuals of [`refine_marker_pose`]: signed distances of the edge points to their projected
/// sides, pixels, in the order of `sides`; false when a side does not project.
pub fn side_residuals(
    camera: &Camera,
    marker: &Marker,
    pose: &Pose,
    sides: &[SidePoints],
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    let k = intrinsics(camera);
    for s in sides {
        let (p, d) = marker.side(s.side);
        let (a, b) = (pose.to_cam(&p), pose.to_cam(&(p + d)));
        if a.z <= 1e-6 || b.z <= 1e-6 {
            return false;
        }
        // the image line through both ends, normalised once: distances without trigonometry
        let l = (k * a).cross(&(k * b));
        let n = l.xy().norm();
        if n.is_nan() || n <= 1e-12 {
            return false;
        }
        let l = l / n;
        out.extend(s.points.iter().map(|q| l.x * q.x + l.y * q.y + l.z));
    }
    out.iter().all(|r| r.is_finite())
}

/// Robust Gauss-Newton of the marker pose on edge points of its sides, from `init`.
///
/// # Errors
/// [`GeometryError::Degenerate`] with fewer than eight points or points on fewer than three
/// sides, when the marker goes behind the camera, or when the normal equations are singular.
pub fn refine_marker_pose(
    camera: &Camera,
    marker: &Marker,
    init: &Pose,
    sides: &[SidePoints],
    lm: &LmParams,
) -> Result<PoseFit, GeometryError> {
    let n: usize = sides.iter().map(|s| s.points.len()).sum();
    let used = sides.iter().filter(|s| s.points.len() >= 2).count();
    if n < 8 || used < 3 {
        return Err(GeometryError::Degenerate {
            reason: "a marker pose needs edge points on at least three sides",
        });
    }
    pose::refine(
        init,
        &vec![1.0; n],
        |p, out| side_residuals(camera, marker, p, sides, out),
        lm,
        "marker pose does not project",
    )
}

/// Vehicle attitude relative to the marker frame (a NED-like frame with yaw along the marker's
/// x axis) through the camera mount.
pub fn vehicle_attitude(pose: &Pose, mount: &Mount) -> Euler {
    attitude_from_world_from_cam(&pose.rotation.inverse(), mount)
}

/// Document 001's attitude from the two vanishing points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanishingAttitude {
    /// Direction of the marker's x axis (set A) in the camera, unit.
    pub d_x: Vector3<f64>,
    /// Direction of the marker's y axis (set B) in the camera, unit.
    pub d_y: Vector3<f64>,
    /// `d_x cross d_y` (the paper's `d_z`), unit.
    pub d_z: Vector3<f64>,
    /// The paper's alpha, beta, gamma (its equation 10): angles between the marker's axes and the
    /// camera axes they align with at the nominal pose (x with x, y with y, z with z), radians.
    pub angles: [f64; 3],
    /// `R_cam_from_target` made of the three directions (nearest rotation).
    pub rotation: Rotation3<f64>,
}

/// Direction in the camera of a set of parallel lines from their vanishing point `vp`
/// (homogeneous pixels, `vp.z = 0` at infinity), signed so that moving along it from the image
/// point `at` runs along the image direction `toward` (pixels); the paper's equation 9.
pub fn direction_of_vanishing_point(
    camera: &Camera,
    vp: &Vector3<f64>,
    at: &Point2<f64>,
    toward: &Vector2<f64>,
) -> Option<Unit<Vector3<f64>>> {
    let k_inv = intrinsics(camera).try_inverse()?;
    let mut d = k_inv * vp;
    if d.norm() <= 1e-15 || !d.iter().all(|x| x.is_finite()) {
        return None;
    }
    d.normalize_mut();
    // image velocity of a point moving along d, up to its positive depth
    let r = ideal_ray(camera, at);
    let vel = Vector2::new(camera.fx * (d.x - r.x * d.z), camera.fy * (d.y - r.y * d.z));
    if vel.dot(toward) < 0.0 {
        d = -d;
    }
    Some(Unit::new_normalize(d))
}

/// Document 001's attitude: the axes' directions from the vanishing points of set A (crossbar,
/// marker x) and set B (stem, marker y), each signed by an image direction of that axis seen at
/// `at`. `None` when a vanishing point gives no direction or the two are parallel.
pub fn vanishing_attitude(
    camera: &Camera,
    vp_a: &Vector3<f64>,
    vp_b: &Vector3<f64>,
    at: &Point2<f64>,
    x_toward: &Vector2<f64>,
    y_toward: &Vector2<f64>,
) -> Option<VanishingAttitude> {
    let d_x = direction_of_vanishing_point(camera, vp_a, at, x_toward)?.into_inner();
    let d_y = direction_of_vanishing_point(camera, vp_b, at, y_toward)?.into_inner();
    let z = d_x.cross(&d_y);
    if z.norm() < 1e-9 {
        return None;
    }
    let d_z = z.normalize();
    let angle = |d: &Vector3<f64>, axis: usize| d[axis].clamp(-1.0, 1.0).acos();
    let rotation = nearest_rotation(&Matrix3::from_columns(&[d_x, d_y, d_z]))?;
    Some(VanishingAttitude {
        d_x,
        d_y,
        d_z,
        angles: [angle(&d_x, 0), angle(&d_y, 1), angle(&d_z, 2)],
        rotation,
    })
}

/// Image area, pixels, of the marker at `pose` (ideal pinhole); `None` when a vertex is behind
/// the camera.
pub fn projected_area_px(camera: &Camera, marker: &Marker, pose: &Pose) -> Option<f64> {
    let pts: Option<Vec<Point2<f64>>> = (0..marker.outline.len())
        .map(|i| pose.project(camera, &marker.vertex(i)))
        .collect();
    Some(polygon::signed_area(&pts?).abs())
}

/// The views the target detectors expect: camera heights `altitude_m` (min, max) above the
/// marker, vehicle tilts up to `max_tilt_rad` in roll and pitch, the marker turned by each of
/// `yaws_rad` and its origin under each of `positions` (pixels), the whole outline in view
/// (downward mount).
#[derive(Clone, Copy, Debug)]
pub struct Views<'a> {
    /// Camera heights above the marker, metres (min, max).
    pub altitude_m: (f64, f64),
    /// Largest roll and pitch, radians.
    pub max_tilt_rad: f64,
    /// The marker's turns about the vertical, radians.
    pub yaws_rad: &'a [f64],
    /// Where in the image the marker's origin is, pixels.
    pub positions: &'a [Point2<f64>],
}

/// Calls `view` with the pose of each of `views` of `marker` that shows its whole outline, and
/// the outline's vertices in the image (ideal pixels).
pub fn for_each_view(
    camera: &Camera,
    marker: &Marker,
    views: &Views,
    mut view: impl FnMut(&Pose, &[Point2<f64>]),
) {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let t = views.max_tilt_rad;
    let mut pts = Vec::with_capacity(marker.outline.len());
    for alt in [views.altitude_m.0, views.altitude_m.1] {
        for (roll, pitch) in [-t, 0.0, t]
            .into_iter()
            .flat_map(|r| [(r, -t), (r, 0.0), (r, t)])
        {
            let att = Euler {
                roll,
                pitch,
                yaw: 0.0,
            };
            let cam_from_world = crate::frames::world_from_cam(&att, &Mount::Downward).inverse();
            for &yaw in views.yaws_rad {
                let marker_turn = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
                for at in views.positions {
                    // the ground point under pixel `at`, the camera `alt` above it
                    let ray = cam_from_world.inverse() * ideal_ray(camera, at);
                    if ray.z <= 1e-6 {
                        continue;
                    }
                    let ground = ray * (alt / ray.z);
                    let pose = Pose {
                        rotation: cam_from_world * marker_turn,
                        translation: cam_from_world * ground,
                    };
                    pts.clear();
                    pts.extend(
                        (0..marker.outline.len())
                            .map_while(|i| pose.project(camera, &marker.vertex(i)))
                            .take_while(|p| p.x >= 0.0 && p.y >= 0.0 && p.x <= w && p.y <= h),
                    );
                    if pts.len() == marker.outline.len() {
                        view(&pose, &pts);
                    }
                }
            }
        }
    }
}

/// Range of the marker's image area, pixels, over camera heights `altitude_m` (min, max) above
/// it, vehicle tilts up to `max_tilt_rad` in roll and pitch, yaws a quarter turn apart over half
/// a turn and marker positions on a 5 x 5 grid over the image ([`for_each_view`]); `None` when
/// no such view shows the whole marker.
pub fn area_range_px(
    camera: &Camera,
    marker: &Marker,
    altitude_m: (f64, f64),
    max_tilt_rad: f64,
) -> Option<(f64, f64)> {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let positions: Vec<Point2<f64>> = (0..25)
        .map(|k| {
            Point2::new(
                w * (0.1 + 0.2 * (k / 5) as f64),
                h * (0.1 + 0.2 * (k % 5) as f64),
            )
        })
        .collect();
    let yaws_rad = [0.0, 1.0, 2.0, 3.0].map(|k| k * std::f64::consts::FRAC_PI_4);
    let views = Views {
        altitude_m,
        max_tilt_rad,
        yaws_rad: &yaws_rad,
        positions: &positions,
    };
    let mut lo = f64::INFINITY;
    let mut hi = 0.0f64;
    for_each_view(camera, marker, &views, |_, pts| {
        let a = polygon::signed_area(pts).abs();
        lo = lo.min(a);
        hi = hi.max(a);
    });
    (hi > 0.0).then_some((lo, hi))
}
