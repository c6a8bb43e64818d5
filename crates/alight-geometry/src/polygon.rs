//! Plane polygons: signed area, exact moments up to order 3 (Green's theorem), simplicity and
//! rotational symmetry. Coordinates are any consistent unit; `y` may point down (image) or up.

use nalgebra::Point2;

/// Shoelace sum over two: positive when the vertices run clockwise on a `y`-down screen
/// (counter-clockwise with `y` up).
pub fn signed_area(v: &[Point2<f64>]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| {
            let (p, q) = (v[i], v[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        / 2.0
}

/// Exact raw moments `m_pq = integral of x^p y^q` over the polygon's interior, in the order
/// `[m00, m10, m01, m20, m11, m02, m30, m21, m12, m03]`; signs normalised so that `m00 >= 0`
/// whatever the vertex order.
pub fn raw_moments(v: &[Point2<f64>]) -> [f64; 10] {
    let n = v.len();
    let mut m = [0.0; 10];
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let (x0, y0, x1, y1) = (a.x, a.y, b.x, b.y);
        let c = x0 * y1 - x1 * y0;
        m[0] += c / 2.0;
        m[1] += c * (x0 + x1) / 6.0;
        m[2] += c * (y0 + y1) / 6.0;
        m[3] += c * (x0 * x0 + x0 * x1 + x1 * x1) / 12.0;
        m[4] += c * (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) / 24.0;
        m[5] += c * (y0 * y0 + y0 * y1 + y1 * y1) / 12.0;
        m[6] += c * (x0 * x0 * x0 + x0 * x0 * x1 + x0 * x1 * x1 + x1 * x1 * x1) / 20.0;
        m[7] += c
            * (x0 * x0 * (3.0 * y0 + y1) + 2.0 * x0 * x1 * (y0 + y1) + x1 * x1 * (y0 + 3.0 * y1))
            / 60.0;
        m[8] += c
            * (y0 * y0 * (3.0 * x0 + x1) + 2.0 * y0 * y1 * (x0 + x1) + y1 * y1 * (x0 + 3.0 * x1))
            / 60.0;
        m[9] += c * (y0 * y0 * y0 + y0 * y0 * y1 + y0 * y1 * y1 + y1 * y1 * y1) / 20.0;
    }
    if m[0] < 0.0 {
        m.iter_mut().for_each(|x| *x = -*x);
    }
    m
}

/// Area centroid; `None` for a polygon of zero area.
pub fn centroid(v: &[Point2<f64>]) -> Option<Point2<f64>> {
    let m = raw_moments(v);
    (m[0] > 0.0).then(|| Point2::new(m[1] / m[0], m[2] / m[0]))
}

/// Perimeter length.
pub fn perimeter(v: &[Point2<f64>]) -> f64 {
    let n = v.len();
    (0..n).map(|i| (v[(i + 1) % n] - v[i]).norm()).sum()
}

/// True when no two non-adjacent sides touch and no vertex repeats.
pub fn is_simple(v: &[Point2<f64>]) -> bool {
    let n = v.len();
    if n < 3 {
        return false;
    }
    let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let on = |p: Point2<f64>, q: Point2<f64>, r: Point2<f64>| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    let touch = |p1, p2, q1, q2| {
        let (d1, d2) = (cross(q1, q2, p1), cross(q1, q2, p2));
        let (d3, d4) = (cross(p1, p2, q1), cross(p1, p2, q2));
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
            && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
        {
            return true;
        }
        (d1 == 0.0 && on(q1, q2, p1))
            || (d2 == 0.0 && on(q1, q2, p2))
            || (d3 == 0.0 && on(p1, p2, q1))
            || (d4 == 0.0 && on(p1, p2, q2))
    };
    for i in 0..n {
        for j in i + 1..n {
            if v[i] == v[j] {
                return false;
            }
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if !adjacent && touch(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]) {
                return false;
            }
        }
    }
    true
}

/// Order of rotational symmetry about the centroid: the number of cyclic vertex shifts `s` for
/// which one rotation maps every vertex `i` onto vertex `i + s` within `tol` (same unit as the
/// vertices). 1 for the T, 2 for an H, 4 for a square.
pub fn rotational_symmetry(v: &[Point2<f64>], tol: f64) -> usize {
    let n = v.len();
    let Some(c) = centroid(v) else {
        return 1;
    };
    let mut order = 1;
    for s in 1..n {
        let (a, b) = (v[0] - c, v[s % n] - c);
        if (a.norm() - b.norm()).abs() > tol {
            continue;
        }
        let ang = b.y.atan2(b.x) - a.y.atan2(a.x);
        let (sn, cs) = ang.sin_cos();
        let maps = (0..n).all(|i| {
            let p = v[i] - c;
            let q = v[(i + s) % n] - c;
            let r = nalgebra::Vector2::new(cs * p.x - sn * p.y, sn * p.x + cs * p.y);
            (r - q).norm() <= tol
        });
        if maps {
            order += 1;
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[[f64; 2]]) -> Vec<Point2<f64>> {
        v.iter().map(|p| Point2::new(p[0], p[1])).collect()
    }

    #[test]
    fn rectangle_moments_match_closed_form() {
        // [x0, x1] x [y0, y1]: m_pq = (x1^(p+1) - x0^(p+1)) (y1^(q+1) - y0^(q+1)) / ((p+1)(q+1))
        let (x0, x1, y0, y1) = (1.5f64, 4.0f64, -2.0f64, 0.5f64);
        let v = pts(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
        let f = |p: i32, q: i32| {
            (x1.powi(p + 1) - x0.powi(p + 1)) * (y1.powi(q + 1) - y0.powi(q + 1))
                / ((p + 1) * (q + 1)) as f64
        };
        let want = [
            f(0, 0),
            f(1, 0),
            f(0, 1),
            f(2, 0),
            f(1, 1),
            f(0, 2),
            f(3, 0),
            f(2, 1),
            f(1, 2),
            f(0, 3),
        ];
        let mut rev = v.clone();
        rev.reverse();
        for got in [raw_moments(&v), raw_moments(&rev)] {
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-12 * w.abs().max(1.0), "{g} vs {w}");
            }
        }
    }

    #[test]
    fn triangle_moments_match_vertex_formula() {
        // for a triangle, m11 = A/12 (sum xi yi + 9 xc yc)... use the exact second moment of
        // a triangle: integral of x y = A/12 (sum_i xi yi + 9 xc yc)
        let v = pts(&[[0.0, 0.0], [3.0, 0.5], [1.0, 2.0]]);
        let a = signed_area(&v).abs();
        let (xc, yc) = ((0.0 + 3.0 + 1.0) / 3.0, (0.0 + 0.5 + 2.0) / 3.0);
        let sxy: f64 = v.iter().map(|p| p.x * p.y).sum();
        let want = a / 12.0 * (sxy + 9.0 * xc * yc);
        assert!((raw_moments(&v)[4] - want).abs() < 1e-12);
    }

    #[test]
    fn symmetry_orders() {
        let t = pts(&[
            [-0.5, -0.125],
            [0.5, -0.125],
            [0.5, 0.125],
            [0.125, 0.125],
            [0.125, 0.875],
            [-0.125, 0.875],
            [-0.125, 0.125],
            [-0.5, 0.125],
        ]);
        assert_eq!(rotational_symmetry(&t, 1e-6), 1);
        let sq = pts(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert_eq!(rotational_symmetry(&sq, 1e-6), 4);
        let rect = pts(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]);
        assert_eq!(rotational_symmetry(&rect, 1e-6), 2);
        assert!(is_simple(&t));
        let bow = pts(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]);
        assert!(!is_simple(&bow));
    }
}
