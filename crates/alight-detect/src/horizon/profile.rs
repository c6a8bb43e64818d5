//! Sampling the image along lines and locating the sky's edge on a profile.

use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// Bilinear sample at `(u, v)` pixels (pixel centres at integers); `None` outside the image.
#[inline]
pub fn bilinear(img: &GrayImage, u: f64, v: f64) -> Option<f32> {
    let (w, h) = (img.width() as f64, img.height() as f64);
    if !(u >= 0.0 && v >= 0.0 && u <= w - 1.0 && v <= h - 1.0) {
        return None;
    }
    let (x0, y0) = (u.floor() as u32, v.floor() as u32);
    let (x1, y1) = (
        (x0 + 1).min(img.width() - 1),
        (y0 + 1).min(img.height() - 1),
    );
    let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
    let p = |x, y| img.get_pixel(x, y)[0] as f32;
    let top = p(x0, y0) + (p(x1, y0) - p(x0, y0)) * fx;
    let bottom = p(x0, y1) + (p(x1, y1) - p(x0, y1)) * fx;
    Some(top + (bottom - top) * fy)
}

/// Points along `line` inside the image every `step_px`, keeping `margin_px` from the border.
pub fn stations(
    line: &Line2,
    width: u32,
    height: u32,
    step_px: f64,
    margin_px: f64,
) -> Vec<Point2<f64>> {
    let Some((a, b)) = line.clip(width, height) else {
        return vec![];
    };
    let len = (b - a).norm();
    let dir = (b - a) / len.max(1e-9);
    let n = (len / step_px).floor() as usize;
    (0..=n)
        .map(|i| a + dir * (i as f64 * step_px))
        .filter(|p| {
            p.x >= margin_px
                && p.y >= margin_px
                && p.x <= width as f64 - 1.0 - margin_px
                && p.y <= height as f64 - 1.0 - margin_px
        })
        .collect()
}

/// Samples `img` from `start` along `dir` (unit) at offsets `s = -r..=r` (1 px) into `out`;
/// false when any sample is outside the image.
pub fn sample(
    img: &GrayImage,
    start: &Point2<f64>,
    dir: &Vector2<f64>,
    r: i32,
    out: &mut Vec<f32>,
) -> bool {
    out.clear();
    for s in -r..=r {
        let p = start + dir * s as f64;
        match bilinear(img, p.x, p.y) {
            Some(v) => out.push(v),
            None => return false,
        }
    }
    true
}

/// Where the sky ends on a profile running from sky (index 0) into the ground.
///
/// The sky is smooth; where it ends the profile steps toward the ground's level, sharply at a sea
/// horizon, or by a first step onto a haze band over far land, with more steps (treelines) below.
/// The sky's edge is the *first* step from the sky side whose strength is a good share
/// (`relative`) of the profile's strongest, located sub-pixel by a parabola through the peak of the
/// smoothed derivative. Returns the position as an offset from the first sample and the contrast
/// across the step, or `None` when the profile has no step worth the name.
pub fn sky_edge(p: &[f32], min_contrast: f32) -> Option<(f64, f32)> {
    sky_edge_with(p, min_contrast, 0.25)
}

/// [`sky_edge`] with the share of the strongest step a first step needs.
pub fn sky_edge_with(p: &[f32], min_contrast: f32, relative: f32) -> Option<(f64, f32)> {
    let n = p.len();
    if n < 8 {
        return None;
    }
    let top = (p[0] + p[1] + p[2]) / 3.0;
    let bottom = (p[n - 1] + p[n - 2] + p[n - 3]) / 3.0;
    let _sign = (bottom - top).signum();
    // derivative with [1 2 1] smoothing: d[i] ~ (p[i+2] + p[i+1] - p[i-1] - p[i-2]) / 6
    let mut d = [0f32; 256];
    let m = n.min(256);
    for i in 2..m - 2 {
        d[i] = ((p[i + 2] + p[i + 1] - p[i - 1] - p[i - 2]) / 6.0).abs();
    }
    let max = d[2..m - 2].iter().cloned().fold(0.0, f32::max);
    let threshold = (relative * max).max(min_contrast / 6.0);
    if max * 3.0 < min_contrast {
        return None;
    }
    for i in 3..m - 3 {
        if d[i] >= threshold && d[i] >= d[i - 1] && d[i] > d[i + 1] {
            let (a, b, c) = (d[i - 1] as f64, d[i] as f64, d[i + 1] as f64);
            let den = a - 2.0 * b + c;
            let off = if den < 0.0 {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            let lo = p[i.saturating_sub(3)];
            let hi = p[(i + 3).min(n - 1)];
            return Some((i as f64 + off, (hi - lo).abs()));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_first_step_below_the_sky() {
        // sky at 200, a step to a haze band at 170 between 10 and 11, the treeline at 90 from 20
        let p: Vec<f32> = (0..33)
            .map(|i| {
                if i <= 10 {
                    200.0
                } else if i < 20 {
                    170.0
                } else {
                    90.0
                }
            })
            .collect();
        let (k, c) = sky_edge(&p, 10.0).unwrap();
        assert!(
            (k - 10.5).abs() <= 0.3,
            "the first step, not the strongest: {k}"
        );
        assert!((c - 30.0).abs() < 1.0, "{c}");
        // a sharp step between 15 and 16 (value midway at 15.5 after a one-pixel blur)
        let s: Vec<f32> = (0..33)
            .map(|i| {
                if i < 15 {
                    50.0
                } else if i == 15 {
                    100.0
                } else {
                    150.0
                }
            })
            .collect();
        let (k, _) = sky_edge(&s, 10.0).unwrap();
        assert!((k - 15.0).abs() < 0.3, "{k}");
        // no turn: nothing
        let flat = vec![90.0f32; 33];
        assert!(sky_edge(&flat, 10.0).is_none());
    }
}
