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

/// Polygon of a closed border with exactly `n` vertices: Douglas-Peucker at `eps_px` (imageproc)
/// for the candidate corners, then the least significant corner (nearest to the chord of its
/// neighbours) dropped until `n` remain, then each vertex moved to the intersection of total
/// least-squares lines through the border points of its two sides (their middle 70%). `None`
/// when Douglas-Peucker already finds fewer than `n` corners or a side is too short to fit.
/// The border is started at its point farthest from its centroid, a corner of any polygon, so
/// that the start is not an extra vertex.
pub fn polygon_of(border: &[Point2<f64>], n: usize, eps_px: f64) -> Option<Vec<Point2<f64>>> {
    if border.len() < n * 2 {
        return None;
    }
    let c = border.iter().fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords) / border.len() as f64;
    let (start, _) = border
        .iter()
        .enumerate()
        .map(|(i, p)| (i, (p.coords - c).norm_squared()))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let curve: Vec<Point2<f64>> = border[start..].iter().chain(&border[..start]).copied().collect();
    let dp_in: Vec<Point<f64>> = curve.iter().map(|p| Point::new(p.x, p.y)).collect();
    let poly = approximate_polygon_dp(&dp_in, eps_px, true);
    // the corners as indices into the curve, in order
    let mut idx = Vec::with_capacity(poly.len());
    let mut from = 0;
    for q in &poly {
        let k = (from..curve.len()).find(|&i| curve[i].x == q.x && curve[i].y == q.y)?;
        idx.push(k);
        from = k + 1;
    }
    if idx.len() < n {
        return None;
    }
    while idx.len() > n {
        let m = idx.len();
        let (drop, _) = (0..m)
            .map(|i| {
                let (a, b, q) = (curve[idx[(i + m - 1) % m]], curve[idx[(i + 1) % m]], curve[idx[i]]);
                let d = b - a;
                let dist = ((q - a).perp(&d)).abs() / d.norm().max(1e-9);
                (i, dist)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        idx.remove(drop);
    }
    // side lines through the middle of each run of border points
    let mut lines = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (idx[i], idx[(i + 1) % n]);
        let run: Vec<Point2<f64>> = if b > a {
            curve[a..=b].to_vec()
        } else {
            curve[a..].iter().chain(&curve[..=b]).copied().collect()
        };
        let cut = (run.len() as f64 * 0.15).round() as usize;
        let mid = &run[cut..run.len() - cut];
        if mid.len() < 2 {
            return None;
        }
        lines.push(alight_geometry::fit::fit_line_tls(mid).ok()?.line);
    }
    (0..n)
        .map(|i| {
            let p = lines[(i + n - 1) % n].intersect(&lines[i])?;
            // a vertex far from its border corner means near-parallel sides: keep the corner
            let q = curve[idx[i]];
            Some(if (p - q).norm() > 3.0 * eps_px.max(1.0) { q } else { p })
        })
        .collect()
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
            let ss: f64 = marker
                .outline
                .iter()
                .zip(&dst)
                .map(|(m, q)| apply_homography(&h, m).map_or(f64::INFINITY, |r| (r - q).norm_squared()))
                .sum();
            Some((s, h, (ss / n as f64).sqrt()))
        })
        .collect();
    fits.sort_by(|a, b| a.2.total_cmp(&b.2));
    let (shift, homography, rms_px) = fits.first().cloned()?;
    // shifts that differ by a multiple of n / symmetry map the marker onto itself
    let period = n / marker.symmetry.max(1);
    let runner_up_rms_px = fits
        .iter()
        .find(|f| (f.0 + n - shift) % period != 0)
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
