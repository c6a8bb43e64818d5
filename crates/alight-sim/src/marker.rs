//! Planar markers painted on the ground: the landing T, distractor shapes, any polygon.
//!
//! A marker is a set of polygons (even-odd fill) or discs in its own frame (x, y in metres on the
//! ground, z down), placed by a yaw angle and an origin on the ground plane.

use serde::Serialize;

/// One filled shape in the marker frame, metres.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Shape {
    /// Simple polygon, vertices in order.
    Polygon(Vec<[f64; 2]>),
    /// Disc of a radius about the marker origin offset by `center`.
    Disc {
        /// Centre, metres.
        center: [f64; 2],
        /// Radius, metres.
        radius: f64,
    },
}

impl Shape {
    /// True when `(x, y)` (marker frame, metres) is inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Shape::Polygon(v) => {
                let mut inside = false;
                let mut j = v.len() - 1;
                for i in 0..v.len() {
                    let (xi, yi) = (v[i][0], v[i][1]);
                    let (xj, yj) = (v[j][0], v[j][1]);
                    if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
                        inside = !inside;
                    }
                    j = i;
                }
                inside
            }
            Shape::Disc { center, radius } => {
                (x - center[0]).powi(2) + (y - center[1]).powi(2) <= radius * radius
            }
        }
    }

    /// Radius of a circle about the origin that holds the shape, metres.
    pub fn extent(&self) -> f64 {
        match self {
            Shape::Polygon(v) => v.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max),
            Shape::Disc { center, radius } => center[0].hypot(center[1]) + radius,
        }
    }
}

/// Kinds of distractor the renderer scatters near the target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Distractor {
    /// Block letter H.
    H,
    /// Block letter L.
    L,
    /// A plus sign.
    Plus,
    /// A long thin bar.
    Bar,
    /// A filled rectangle.
    Rectangle,
    /// A filled disc.
    Disc,
}

impl Distractor {
    /// All kinds.
    pub const ALL: [Distractor; 6] = [
        Distractor::H,
        Distractor::L,
        Distractor::Plus,
        Distractor::Bar,
        Distractor::Rectangle,
        Distractor::Disc,
    ];

    /// The shape with overall size `s` metres, centred on its origin.
    pub fn shape(self, s: f64) -> Shape {
        let t = 0.25 * s / 2.0;
        let h = s / 2.0;
        match self {
            Distractor::H => Shape::Polygon(vec![
                [-h, -h],
                [-h + 2.0 * t, -h],
                [-h + 2.0 * t, -t],
                [h - 2.0 * t, -t],
                [h - 2.0 * t, -h],
                [h, -h],
                [h, h],
                [h - 2.0 * t, h],
                [h - 2.0 * t, t],
                [-h + 2.0 * t, t],
                [-h + 2.0 * t, h],
                [-h, h],
            ]),
            Distractor::L => Shape::Polygon(vec![
                [-h, -h],
                [-h + 2.0 * t, -h],
                [-h + 2.0 * t, h - 2.0 * t],
                [h * 0.6, h - 2.0 * t],
                [h * 0.6, h],
                [-h, h],
            ]),
            Distractor::Plus => Shape::Polygon(vec![
                [-t, -h],
                [t, -h],
                [t, -t],
                [h, -t],
                [h, t],
                [t, t],
                [t, h],
                [-t, h],
                [-t, t],
                [-h, t],
                [-h, -t],
                [-t, -t],
            ]),
            Distractor::Bar => Shape::Polygon(vec![[-h, -t], [h, -t], [h, t], [-h, t]]),
            Distractor::Rectangle => Shape::Polygon(vec![
                [-h, -0.6 * h],
                [h, -0.6 * h],
                [h, 0.6 * h],
                [-h, 0.6 * h],
            ]),
            Distractor::Disc => Shape::Disc {
                center: [0.0, 0.0],
                radius: 0.5 * h,
            },
        }
    }
}

/// A marker placed on the ground.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Marker {
    /// Shapes (union).
    pub shapes: Vec<Shape>,
    /// Origin on the ground, world north and east, metres.
    pub origin_ne_m: [f64; 2],
    /// Angle of the marker's x axis from north toward east, radians.
    pub yaw_rad: f64,
    /// Radiance of the paint (0..1).
    pub radiance: f32,
}

impl Marker {
    /// World (north, east) of a marker-frame point, metres.
    pub fn to_world(&self, x: f64, y: f64) -> [f64; 2] {
        let (s, c) = self.yaw_rad.sin_cos();
        // marker x = (cos, sin), marker y = (-sin, cos) in (north, east)
        [
            self.origin_ne_m[0] + c * x - s * y,
            self.origin_ne_m[1] + s * x + c * y,
        ]
    }

    /// Marker-frame point of a world (north, east), metres.
    pub fn to_marker(&self, n: f64, e: f64) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        let (dn, de) = (n - self.origin_ne_m[0], e - self.origin_ne_m[1]);
        (c * dn + s * de, -s * dn + c * de)
    }

    /// True when world `(n, e)` lies on the marker.
    pub fn contains(&self, n: f64, e: f64) -> bool {
        let (x, y) = self.to_marker(n, e);
        self.shapes.iter().any(|s| s.contains(x, y))
    }

    /// Radius about the origin that holds the marker, metres.
    pub fn extent(&self) -> f64 {
        self.shapes.iter().map(Shape::extent).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_has_the_convention_dimensions() {
        let t = Shape::Polygon(alight_geometry::target::Marker::default_t().outline_xy());
        assert!(t.contains(0.0, 0.0) && t.contains(0.45, 0.0) && t.contains(0.0, 0.8));
        assert!(!t.contains(0.45, 0.3) && !t.contains(0.0, 0.9) && !t.contains(0.0, -0.2));
        // area: crossbar 0.25 + stem 0.1875
        let n = 400;
        let mut inside = 0;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (
                    -0.6 + 1.2 * (i as f64 + 0.5) / n as f64,
                    -0.2 + 1.2 * (j as f64 + 0.5) / n as f64,
                );
                inside += t.contains(x, y) as u32;
            }
        }
        let area = inside as f64 * (1.2 * 1.2) / (n * n) as f64;
        assert!((area - 0.4375).abs() < 0.003, "{area}");
    }

    #[test]
    fn marker_frame_round_trip() {
        let m = Marker {
            shapes: vec![],
            origin_ne_m: [3.0, -2.0],
            yaw_rad: 0.7,
            radiance: 1.0,
        };
        let w = m.to_world(0.4, -0.9);
        let (x, y) = m.to_marker(w[0], w[1]);
        assert!((x - 0.4).abs() < 1e-12 && (y + 0.9).abs() < 1e-12);
        // yaw 90 deg: marker x points east
        let e = Marker {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..m.clone()
        }
        .to_world(1.0, 0.0);
        assert!((e[0] - 3.0).abs() < 1e-12 && (e[1] + 1.0).abs() < 1e-12);
    }
}
