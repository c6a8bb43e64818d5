//! A region's outline as a polygon, and its correspondence with a marker's vertices.
//!
//! The outer border of one labelled component is followed (imageproc's Suzuki-Abe border
//! following on a crop of the component) and simplified by Douglas-Peucker (imageproc) with a
//! tolerance raised until the polygon has no more vertices than the marker. The correspondence is
//! the cyclic shift whose homography maps the marker's vertices closest onto the polygon's: a
//! view from above keeps the outline's orientation, so shifts are all there is to try.

use alight_geometry::target::{apply_homography, homography_dlt, Marker};
use alight_image::GrayImage;
use imageproc::contours::{find_contours, BorderType};
use imageproc::geometry::approximate_polygon_dp;
use imageproc::point::Point;
use nalgebra::{Matrix3, Point2};

/// Outer border of the pixels of `labels` equal to `label` inside the box
/// `(left, top, width, height)`, pixel centres in the labels' coordinates, in border order.
pub fn outer_border(
    labels: &[u32],
    stride: usize,
    label: u32,
    bbox: (u32, u32, u32, u32),
) -> Vec<Point2<f64>> {
    let (l, t, w, h) = bbox;
    // a zero frame of one pixel so that the border never touches the crop's edge
    let mut crop = GrayImage::new(w + 2, h + 2);
    for y in 0..h {
        let row = &labels[(t + y) as usize * stride..];
        for x in 0..w {
            if row[(l + x) as usize] == label {
                crop.put_pixel(x + 1, y + 1, image::Luma([255]));
            }
        }
    }
    let contours = find_contours::<i32>(&crop);
    contours
        .into_iter()
        .filter(|c| c.border_type == BorderType::Outer && c.parent.is_none())
        .max_by_key(|c| c.points.len())
        .map(|c| {
            c.points
                .iter()
                .map(|p| Point2::new((p.x - 1 + l as i32) as f64, (p.y - 1 + t as i32) as f64))
                .collect()
        })
        .unwrap_or_default()
}

/// A closed border and the corners Douglas-Peucker (imageproc) finds on it, as indices.
pub struct Corners {
    /// The border, started at its point farthest from its centroid (a corner of any polygon,
    /// so that the start is not an extra vertex).
    pub curve: Vec<Point2<f64>>,
    /// Corner indices into `curve`, in order.
    pub idx: Vec<usize>,
}

/// The corners of a closed border at tolerance `eps_px`; `None` for a border too short.
pub fn corners_of(border: &[Point2<f64>], eps_px: f64) -> Option<Corners> {
    if border.len() < 8 {
        return None;
    }
    let c = border
        .iter()
        .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords)
        / border.len() as f64;
    let (start, _) = border
        .iter()
        .enumerate()
        .map(|(i, p)| (i, (p.coords - c).norm_squared()))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let curve: Vec<Point2<f64>> = border[start..]
        .iter()
        .chain(&border[..start])
        .copied()
        .collect();
    let dp_in: Vec<Point<f64>> = curve.iter().map(|p| Point::new(p.x, p.y)).collect();
    let poly = approximate_polygon_dp(&dp_in, eps_px, true);
    let mut idx = Vec::with_capacity(poly.len());
    let mut from = 0;
    for q in &poly {
        let k = (from..curve.len()).find(|&i| curve[i].x == q.x && curve[i].y == q.y)?;
        idx.push(k);
        from = k + 1;
    }
    Some(Corners { curve, idx })
}

impl Corners {
    /// Drops the least significant corner (nearest to the chord of its neighbours) until `n`
    /// remain; false when there are fewer than `n`.
    pub fn reduce_to(&mut self, n: usize) -> bool {
        if self.idx.len() < n || n < 3 {
            return false;
        }
        while self.idx.len() > n {
            let m = self.idx.len();
            let c = &self.curve;
            let idx = &self.idx;
            let drop = (0..m)
                .map(|i| {
                    let (a, b, q) = (c[idx[(i + m - 1) % m]], c[idx[(i + 1) % m]], c[idx[i]]);
                    let d = b - a;
                    (i, ((q - a).perp(&d)).abs() / d.norm().max(1e-9))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |x| x.0);
            self.idx.remove(drop);
        }
        true
    }

    /// The corners moved to the intersections of total-least-squares lines through the middle
    /// 70% of the border points of their two sides; a corner whose sides are too short, or whose
    /// intersection falls far from it (near-parallel sides), stays where it is.
    pub fn refined(&self) -> Vec<Point2<f64>> {
        let (c, idx) = (&self.curve, &self.idx);
        let n = idx.len();
        let lines: Vec<Option<alight_geometry::Line2>> = (0..n)
            .map(|i| {
                let (a, b) = (idx[i], idx[(i + 1) % n]);
                let run: Vec<Point2<f64>> = if b > a {
                    c[a..=b].to_vec()
                } else {
                    c[a..].iter().chain(&c[..=b]).copied().collect()
                };
                let cut = (run.len() as f64 * 0.15).round() as usize;
                let mid = &run[cut..run.len() - cut];
                (mid.len() >= 3)
                    .then(|| alight_geometry::fit::fit_line_tls(mid).ok().map(|f| f.line))
                    .flatten()
            })
            .collect();
        (0..n)
            .map(|i| {
                let q = c[idx[i]];
                match (&lines[(i + n - 1) % n], &lines[i]) {
                    (Some(a), Some(b)) => a
                        .intersect(b)
                        .filter(|p| (p - q).norm() <= 3.0)
                        .unwrap_or(q),
                    _ => q,
                }
            })
            .collect()
    }
}

/// Polygon of a closed border with exactly `n` vertices ([`corners_of`], then
/// [`Corners::reduce_to`], then [`Corners::refined`]); `None` when Douglas-Peucker at `eps_px`
/// already finds fewer than `n` corners.
pub fn polygon_of(border: &[Point2<f64>], n: usize, eps_px: f64) -> Option<Vec<Point2<f64>>> {
    let mut c = corners_of(border, eps_px)?;
    c.reduce_to(n).then(|| c.refined())
}

/// The correspondence of a polygon with a marker's outline.
#[derive(Clone, Debug, PartialEq)]
pub struct Correspondence {
    /// Polygon vertex matched with marker vertex 0; vertex `i` goes with `(shift + i) % n`.
    pub shift: usize,
    /// Homography from marker metres to the polygon's pixels.
    pub homography: Matrix3<f64>,
    /// RMS distance of the mapped marker vertices from the polygon's, pixels.
    pub rms_px: f64,
    /// The same for the second-best shift that is not a symmetry of the marker, pixels
    /// (infinite when there is none): how clearly the outline is this marker's.
    pub runner_up_rms_px: f64,
}

/// Best cyclic correspondence of `poly` (ideal pixels, the marker's vertex count) with `marker`,
/// after putting `poly` in the marker's orientation.
pub fn correspond(marker: &Marker, poly: &[Point2<f64>]) -> Option<Correspondence> {
    let n = marker.outline.len();
    if poly.len() != n {
        return None;
    }
    let mut p = poly.to_vec();
    if alight_geometry::polygon::signed_area(&p) < 0.0 {
        p.reverse();
    }
    let mut fits: Vec<(usize, Matrix3<f64>, f64)> = (0..n)
        .filter_map(|s| {
            let dst: Vec<Point2<f64>> = (0..n).map(|i| p[(s + i) % n]).collect();
            let h = homography_dlt(&marker.outline, &dst)?;
            Some((s, h, rms_of(&h, &marker.outline, &dst)))
        })
        .collect();
    fits.sort_by(|a, b| a.2.total_cmp(&b.2));
    let (shift, homography, rms_px) = fits.first().cloned()?;
    // shifts that differ by a multiple of n / symmetry map the marker onto itself
    let period = n / marker.symmetry.max(1);
    let runner_up_rms_px = fits
        .iter()
        .find(|f| !(f.0 + n - shift).is_multiple_of(period))
        .map_or(f64::INFINITY, |f| f.2);
    Some(Correspondence {
        shift,
        homography,
        rms_px,
        runner_up_rms_px,
    })
}

/// `poly` in the marker's orientation and vertex order of a correspondence.
pub fn ordered(poly: &[Point2<f64>], c: &Correspondence) -> Vec<Point2<f64>> {
    let mut p = poly.to_vec();
    if alight_geometry::polygon::signed_area(&p) < 0.0 {
        p.reverse();
    }
    let n = p.len();
    (0..n).map(|i| p[(c.shift + i) % n]).collect()
}

/// A correspondence of some of a polygon's vertices with a marker's, for an outline partly
/// hidden (glare, occlusion, the frame's edge).
#[derive(Clone, Debug, PartialEq)]
pub struct PartialMatch {
    /// Homography from marker metres to pixels, fitted on the matched vertices.
    pub homography: Matrix3<f64>,
    /// Matched pairs: marker vertex index and its polygon vertex.
    pub pairs: Vec<(usize, Point2<f64>)>,
    /// RMS distance of the matched marker vertices mapped by `homography`, pixels.
    pub rms_px: f64,
}

/// Turn direction at each vertex: true where the outline turns the way of its orientation
/// (a convex corner).
fn convexity(p: &[Point2<f64>]) -> Vec<bool> {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b, c) = (p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
            (b - a).perp(&(c - b)) > 0.0
        })
        .collect()
}

/// The best partial correspondence: every run of `chain` consecutive polygon vertices whose
/// corner types match a run of the marker's seeds a homography (kept when its RMS is within
/// `tol_px`); the seed that brings the most other marker vertices within `tol_px` of a polygon
/// vertex wins, and its homography is refitted on all of them. `None` when no seed holds.
pub fn correspond_partial(
    marker: &Marker,
    poly: &[Point2<f64>],
    chain: usize,
    tol_px: f64,
) -> Option<PartialMatch> {
    let (n, m) = (marker.outline.len(), poly.len());
    if m < chain || n < chain || chain < 4 {
        return None;
    }
    let mut p = poly.to_vec();
    if alight_geometry::polygon::signed_area(&p) < 0.0 {
        p.reverse();
    }
    let (cm, cp) = (convexity(&marker.outline), convexity(&p));
    // (matched count, seed RMS, pairs)
    type Seed = (usize, f64, Vec<(usize, Point2<f64>)>);
    let mut best: Option<Seed> = None;
    for i in 0..m {
        for j in 0..n {
            if !(0..chain).all(|k| cp[(i + k) % m] == cm[(j + k) % n]) {
                continue;
            }
            let src: Vec<Point2<f64>> = (0..chain).map(|k| marker.outline[(j + k) % n]).collect();
            let dst: Vec<Point2<f64>> = (0..chain).map(|k| p[(i + k) % m]).collect();
            let Some(h) = homography_dlt(&src, &dst) else {
                continue;
            };
            let rms = rms_of(&h, &src, &dst);
            if rms > tol_px {
                continue;
            }
            // consensus: marker vertices landing on a polygon vertex
            let pairs: Vec<(usize, Point2<f64>)> = (0..n)
                .filter_map(|v| {
                    let q = apply_homography(&h, &marker.outline[v])?;
                    p.iter()
                        .map(|c| (*c, (c - q).norm()))
                        .filter(|(_, d)| *d <= tol_px)
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .map(|(c, _)| (v, c))
                })
                .collect();
            let better = best
                .as_ref()
                .is_none_or(|b| pairs.len() > b.0 || (pairs.len() == b.0 && rms < b.1));
            if better {
                best = Some((pairs.len(), rms, pairs));
            }
        }
    }
    let (_, _, pairs) = best?;
    let src: Vec<Point2<f64>> = pairs.iter().map(|(v, _)| marker.outline[*v]).collect();
    let dst: Vec<Point2<f64>> = pairs.iter().map(|(_, q)| *q).collect();
    let homography = homography_dlt(&src, &dst)?;
    let rms_px = rms_of(&homography, &src, &dst);
    Some(PartialMatch {
        homography,
        pairs,
        rms_px,
    })
}

fn rms_of(h: &Matrix3<f64>, src: &[Point2<f64>], dst: &[Point2<f64>]) -> f64 {
    let ss: f64 = src
        .iter()
        .zip(dst)
        .map(|(m, q)| apply_homography(h, m).map_or(f64::INFINITY, |r| (r - q).norm_squared()))
        .sum();
    (ss / src.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// The default T seen from above at 80 px a metre, turned by `deg` and moved to `(200, 150)`,
    /// with a little perspective: marker metres to pixels.
    fn view(deg: f64) -> Matrix3<f64> {
        let (s, c) = deg.to_radians().sin_cos();
        Matrix3::new(
            80.0 * c,
            -80.0 * s,
            200.0,
            80.0 * s,
            80.0 * c,
            150.0,
            0.02,
            -0.01,
            1.0,
        )
    }

    fn mapped(h: &Matrix3<f64>, marker: &Marker) -> Vec<Point2<f64>> {
        marker
            .outline
            .iter()
            .map(|p| apply_homography(h, p).unwrap())
            .collect()
    }

    #[test]
    fn the_shift_and_homography_of_a_viewed_t_are_recovered_whatever_its_first_vertex_and_order() {
        let marker = Marker::default_t();
        let h = view(35.0);
        let seen = mapped(&h, &marker);
        for start in 0..seen.len() {
            let mut poly: Vec<Point2<f64>> = (0..seen.len())
                .map(|i| seen[(start + i) % seen.len()])
                .collect();
            for reversed in [false, true] {
                if reversed {
                    poly.reverse();
                }
                let c = correspond(&marker, &poly).unwrap();
                assert!(c.rms_px < 1e-6, "start {start}: rms {}", c.rms_px);
                // the T has no symmetry: any other shift misplaces vertices by many pixels
                assert!(c.runner_up_rms_px > 5.0, "runner-up {}", c.runner_up_rms_px);
                for (p, q) in ordered(&poly, &c).iter().zip(&seen) {
                    assert!((p - q).norm() < 1e-9);
                }
                let h_n = c.homography / c.homography[(2, 2)];
                assert!((h_n - h).norm() < 1e-6 * h.norm(), "{h_n} vs {h}");
            }
        }
    }

    #[test]
    fn a_polygon_with_another_vertex_count_has_no_correspondence() {
        let marker = Marker::default_t();
        let seen = mapped(&view(0.0), &marker);
        assert!(correspond(&marker, &seen[..7]).is_none());
    }

    #[test]
    fn a_labelled_t_is_followed_and_simplified_to_its_eight_corners() {
        // pixel-aligned T: crossbar columns 20-79, rows 10-24; stem columns 42-57, rows 25-69
        let (w, h) = (100usize, 90usize);
        let label = 7;
        let mut labels = vec![0u32; w * h];
        for y in 0..h {
            for x in 0..w {
                let bar = (20..=79).contains(&x) && (10..=24).contains(&y);
                let stem = (42..=57).contains(&x) && (25..=69).contains(&y);
                if bar || stem {
                    labels[y * w + x] = label;
                }
            }
        }
        // a second region inside the box that is not this label's
        labels[5 * w + 5] = 3;
        let border = outer_border(&labels, w, label, (0, 0, w as u32, h as u32));
        assert!(border
            .iter()
            .all(|p| labels[p.y as usize * w + p.x as usize] == label));
        let poly = polygon_of(&border, 8, 1.0).unwrap();
        // the border runs through the outermost pixels' centres
        let truth = [
            (20.0, 10.0),
            (79.0, 10.0),
            (79.0, 24.0),
            (57.0, 24.0),
            (57.0, 69.0),
            (42.0, 69.0),
            (42.0, 24.0),
            (20.0, 24.0),
        ];
        for (u, v) in truth {
            let d = poly
                .iter()
                .map(|p| (p.coords - Vector2::new(u, v)).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d <= 1.0,
                "corner ({u}, {v}) is {d} px from the nearest vertex"
            );
        }
        // fewer corners than asked for: none
        assert!(polygon_of(&border, 12, 1.0).is_none());
    }
}
