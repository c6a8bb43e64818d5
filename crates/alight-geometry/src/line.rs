//! Image lines in Hesse normal form, `u cos(theta) + v sin(theta) = rho`, theta in `[0, pi)`.

use nalgebra::{Point2, Vector2};
use std::f64::consts::PI;

/// A line in the image, Hesse normal form (CONVENTIONS.md); `rho` in pixels, `theta` in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line2 {
    /// Signed distance from the origin (centre of the top-left pixel), pixels.
    pub rho: f64,
    /// Angle of the normal from the u axis, radians in `[0, pi)`.
    pub theta: f64,
}

impl Line2 {
    /// A line from any `(rho, theta)`, normalised to `theta` in `[0, pi)` (flipping `rho`'s sign).
    pub fn new(rho: f64, theta: f64) -> Line2 {
        let mut t = theta.rem_euclid(2.0 * PI);
        let mut r = rho;
        if t >= PI {
            t -= PI;
            r = -r;
        }
        if t >= PI {
            t = 0.0;
        }
        Line2 { rho: r, theta: t }
    }

    /// The line with unit normal `n` (any orientation) through point `p`.
    pub fn from_normal_point(n: Vector2<f64>, p: Point2<f64>) -> Line2 {
        let n = n.normalize();
        Line2::new(n.dot(&p.coords), n.y.atan2(n.x))
    }

    /// The line through two distinct points; `None` if they coincide.
    pub fn through(a: Point2<f64>, b: Point2<f64>) -> Option<Line2> {
        let d = b - a;
        if d.norm() < 1e-12 {
            return None;
        }
        Some(Line2::from_normal_point(Vector2::new(-d.y, d.x), a))
    }

    /// Unit normal `(cos theta, sin theta)`.
    pub fn normal(&self) -> Vector2<f64> {
        Vector2::new(self.theta.cos(), self.theta.sin())
    }

    /// Unit direction along the line, `(-sin theta, cos theta)`.
    pub fn direction(&self) -> Vector2<f64> {
        Vector2::new(-self.theta.sin(), self.theta.cos())
    }

    /// Signed distance of `p` from the line, pixels (positive on the normal's side).
    pub fn signed_distance(&self, p: &Point2<f64>) -> f64 {
        self.normal().dot(&p.coords) - self.rho
    }

    /// Homogeneous coordinates `(cos, sin, -rho)`.
    pub fn homogeneous(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(self.theta.cos(), self.theta.sin(), -self.rho)
    }

    /// Intersection with another line; `None` when (nearly) parallel.
    pub fn intersect(&self, other: &Line2) -> Option<Point2<f64>> {
        let h = self.homogeneous().cross(&other.homogeneous());
        (h.z.abs() > 1e-12).then(|| Point2::new(h.x / h.z, h.y / h.z))
    }

    /// `v` at column `u`, for lines that are not vertical.
    pub fn v_at(&self, u: f64) -> Option<f64> {
        let s = self.theta.sin();
        (s.abs() > 1e-12).then(|| (self.rho - u * self.theta.cos()) / s)
    }

    /// Smallest angle between the two lines' directions, radians in `[0, pi/2]`.
    pub fn angle_to(&self, other: &Line2) -> f64 {
        let d = (self.theta - other.theta).rem_euclid(PI);
        d.min(PI - d)
    }

    /// The two ends of the line clipped to the image rectangle of pixel centres
    /// `[0, width-1] x [0, height-1]`; `None` when it misses the image.
    pub fn clip(&self, width: u32, height: u32) -> Option<(Point2<f64>, Point2<f64>)> {
        let (w, h) = (width as f64 - 1.0, height as f64 - 1.0);
        // parametrise p(t) = foot + t dir, clip t against the four sides (Liang-Barsky)
        let foot = Point2::from(self.normal() * self.rho);
        let d = self.direction();
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for (p, q) in [
            (-d.x, foot.x),
            (d.x, w - foot.x),
            (-d.y, foot.y),
            (d.y, h - foot.y),
        ] {
            if p.abs() < 1e-15 {
                if q < -1e-9 {
                    return None;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        (t0 <= t1 + 1e-9).then(|| (foot + d * t0, foot + d * t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalisation_keeps_the_same_points() {
        let l = Line2::new(-30.0, 1.25 * PI);
        assert!(l.theta >= 0.0 && l.theta < PI);
        let p = Point2::new(10.0, 20.0);
        let orig = (1.25 * PI).cos() * p.x + (1.25 * PI).sin() * p.y + 30.0;
        assert!((l.signed_distance(&p).abs() - orig.abs()).abs() < 1e-9);
    }

    #[test]
    fn through_intersect_and_clip() {
        let a = Line2::through(Point2::new(0.0, 10.0), Point2::new(100.0, 60.0)).unwrap();
        let b = Line2::through(Point2::new(0.0, 100.0), Point2::new(100.0, 0.0)).unwrap();
        let x = a.intersect(&b).unwrap();
        assert!(a.signed_distance(&x).abs() < 1e-9 && b.signed_distance(&x).abs() < 1e-9);
        assert!((a.v_at(50.0).unwrap() - 35.0).abs() < 1e-9);
        let (p0, p1) = a.clip(101, 101).unwrap();
        assert!(
            (p0 - Point2::new(0.0, 10.0)).norm() < 1e-9
                || (p1 - Point2::new(0.0, 10.0)).norm() < 1e-9
        );
        // horizontal line v = 20 spans the width
        let hz = Line2::new(20.0, PI / 2.0);
        let (q0, q1) = hz.clip(64, 48).unwrap();
        assert!(((q0.x - q1.x).abs() - 63.0).abs() < 1e-9 && (q0.y - 20.0).abs() < 1e-9);
        assert!(Line2::new(500.0, PI / 2.0).clip(64, 48).is_none());
        assert!(a.intersect(&a).is_none());
        assert!((Line2::new(0.0, 0.01).angle_to(&Line2::new(0.0, PI - 0.01)) - 0.02).abs() < 1e-12);
        assert!(Line2::through(Point2::new(1.0, 1.0), Point2::new(1.0, 1.0)).is_none());
    }
}
