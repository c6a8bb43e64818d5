//! A lens's radial distortion from lines that are straight in the world (plumb lines: the
//! horizon across many frames), and its conversion to the camera file's Brown-Conrady terms.
//!
//! Model: the one-parameter division model about the image centre `c`,
//! `p_u = c + (p_d - c) / (1 + lambda r_d^2)`, `r_d = |p_d - c|` in pixels: a single term that
//! straightens barrel (`lambda < 0`) and pincushion lenses well over wide fields, and needs no
//! focal length (a line's straightness does not depend on it; the focal length is not observed
//! by one family of lines and comes from elsewhere). `lambda` minimises, over the point sets, the
//! median of each set's RMS distance from its total-least-squares line once undistorted; its
//! uncertainty is the spread of that estimate over resamplings of the sets (bootstrap).

use crate::fit::fit_line_tls;
use crate::{Distortion, GeometryError};
use nalgebra::{DMatrix, DVector, Point2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A division-model distortion estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivisionFit {
    /// `lambda`, per pixel squared.
    pub lambda: f64,
    /// Its standard deviation over resamplings of the point sets, per pixel squared.
    pub lambda_sigma: f64,
    /// Median over the sets of the RMS distance from their lines once undistorted, pixels.
    pub rms_px: f64,
    /// The same with no distortion, pixels.
    pub rms_px_undistorted_as_is: f64,
    /// Point sets used.
    pub sets: usize,
    /// The largest radius of any point used, pixels: the model is measured inside it.
    pub reach_px: f64,
}

/// `p` undistorted by the division model about `c`.
pub fn undivide(p: &Point2<f64>, c: &Point2<f64>, lambda: f64) -> Point2<f64> {
    let d = p - c;
    c + d / (1.0 + lambda * d.norm_squared())
}

/// The median over `sets` of each set's RMS residual from its TLS line after undistortion.
fn cost(sets: &[&Vec<Point2<f64>>], c: &Point2<f64>, lambda: f64) -> f64 {
    let mut rms: Vec<f64> = sets
        .iter()
        .filter_map(|s| {
            let u: Vec<Point2<f64>> = s.iter().map(|p| undivide(p, c, lambda)).collect();
            fit_line_tls(&u).ok().map(|f| f.rms_px)
        })
        .collect();
    crate::stats::median(&mut rms).unwrap_or(f64::INFINITY)
}

/// The `lambda` in `[-kappa, kappa] / r_max^2` that makes `sets` straightest: a grid of 81
/// values, then golden-section search around the best.
fn best_lambda(sets: &[&Vec<Point2<f64>>], c: &Point2<f64>, r_max: f64, kappa: f64) -> f64 {
    let scale = kappa / (r_max * r_max);
    let grid: Vec<f64> = (-40..=40).map(|k| k as f64 / 40.0 * scale).collect();
    let (mut k_best, mut j_best) = (40usize, f64::INFINITY);
    for (k, &l) in grid.iter().enumerate() {
        let j = cost(sets, c, l);
        if j < j_best {
            (k_best, j_best) = (k, j);
        }
    }
    let (mut a, mut b) = (
        grid[k_best.saturating_sub(1)],
        grid[(k_best + 1).min(grid.len() - 1)],
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if cost(sets, c, x1) < cost(sets, c, x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    (a + b) / 2.0
}

/// The division model that straightens `sets` (each the image of one straight line, frame
/// pixels, at least 8 points) in a `width` x `height` image, searching `|lambda| r_max^2 <= kappa`
/// (`r_max` the half-diagonal); `resamples` bootstrap draws (seeded) give its uncertainty.
///
/// # Errors
/// [`GeometryError::Degenerate`] for fewer than three usable sets.
pub fn division_from_lines(
    sets: &[Vec<Point2<f64>>],
    width: u32,
    height: u32,
    kappa: f64,
    resamples: usize,
    seed: u64,
) -> Result<DivisionFit, GeometryError> {
    let usable: Vec<&Vec<Point2<f64>>> = sets.iter().filter(|s| s.len() >= 8).collect();
    if usable.len() < 3 {
        return Err(GeometryError::Degenerate {
            reason: "the lens needs three lines or more",
        });
    }
    let c = Point2::new((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    let r_max = (c.x * c.x + c.y * c.y).sqrt();
    let lambda = best_lambda(&usable, &c, r_max, kappa);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draws: Vec<f64> = (0..resamples)
        .map(|_| {
            let pick: Vec<&Vec<Point2<f64>>> = (0..usable.len())
                .map(|_| usable[rng.random_range(0..usable.len())])
                .collect();
            best_lambda(&pick, &c, r_max, kappa)
        })
        .collect();
    let mean = draws.iter().sum::<f64>() / draws.len().max(1) as f64;
    let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>()
        / (draws.len().saturating_sub(1)).max(1) as f64;
    Ok(DivisionFit {
        lambda,
        lambda_sigma: var.sqrt(),
        rms_px: cost(&usable, &c, lambda),
        rms_px_undistorted_as_is: cost(&usable, &c, 0.0),
        sets: usable.len(),
        reach_px: usable
            .iter()
            .flat_map(|s| s.iter())
            .map(|p| (p - c).norm())
            .fold(0.0, f64::max),
    })
}

/// Brown-Conrady radial terms `k1`, `k2` (normalised by the focal length `f_px`, centred at the
/// image centre as the division model is) that distort as the division model `lambda` does
/// over radii up to `r_max_px`: least squares on 64 radii of `r_d / r_u - 1 = k1 r_u^2 +
/// k2 r_u^4`, `r_u = r_d / (1 + lambda r_d^2)`.
///
/// # Errors
/// [`GeometryError::Degenerate`] when the model folds over (`1 + lambda r^2 <= 0`) within the
/// radius, or for a non-positive focal length or radius.
pub fn brown_of_division(
    lambda: f64,
    f_px: f64,
    r_max_px: f64,
) -> Result<Distortion, GeometryError> {
    if !(f_px > 0.0 && r_max_px > 0.0) || 1.0 + lambda * r_max_px * r_max_px <= 0.05 {
        return Err(GeometryError::Degenerate {
            reason: "the division model folds over within the image",
        });
    }
    let n = 64;
    let mut a = DMatrix::zeros(n, 2);
    let mut b = DVector::zeros(n);
    for i in 0..n {
        let rd = r_max_px * (i + 1) as f64 / n as f64;
        let ru = rd / (1.0 + lambda * rd * rd);
        let x = ru / f_px;
        a[(i, 0)] = x * x;
        a[(i, 1)] = x.powi(4);
        b[i] = rd / ru - 1.0;
    }
    let k = a
        .svd(true, true)
        .solve(&b, 1e-15)
        .map_err(|_| GeometryError::Degenerate {
            reason: "no fit of the radial terms",
        })?;
    Ok(Distortion {
        k1: k[0],
        k2: k[1],
        ..Distortion::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Camera;

    /// Images of straight world lines through a camera with distortion `dist`.
    fn lines_through(cam: &Camera, n: usize) -> Vec<Vec<Point2<f64>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        (0..n)
            .map(|_| {
                // a line in normalised coordinates, off the centre by up to 0.6
                let (off, ang): (f64, f64) =
                    (rng.random_range(-0.6..0.6), rng.random_range(-0.5..0.5));
                let (s, c) = ang.sin_cos();
                (0..60)
                    .filter_map(|k| {
                        let t = -0.9 + 1.8 * k as f64 / 59.0;
                        let (x, y) = (t * c - off * s, t * s + off * c);
                        let (xd, yd) = cam.dist.apply(x, y);
                        let p = Point2::new(cam.fx * xd + cam.cx, cam.fy * yd + cam.cy);
                        let noise: f64 = rng.random_range(-0.3..0.3);
                        cam.contains(&p)
                            .then_some(p + nalgebra::Vector2::new(0.0, noise))
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_barrel_lens_is_straightened_and_its_brown_terms_undistort_as_it_does() {
        let mut cam = Camera::from_hfov(640, 480, 90.0).unwrap();
        cam.dist = Distortion {
            k1: -0.15,
            k2: 0.01,
            ..Distortion::default()
        };
        let fit = division_from_lines(&lines_through(&cam, 30), 640, 480, 0.6, 20, 1).unwrap();
        assert!(fit.lambda < 0.0, "{fit:?}");
        assert!(fit.rms_px < 0.3 * fit.rms_px_undistorted_as_is, "{fit:?}");
        // the fitted terms move each pixel as the lens does, to a tenth of the lens's own
        // displacement, out to the lines' reach (one term follows a lens of two only so far:
        // measured 3.4 px at 289 px from the centre, where the lens moves a pixel by 60)
        let r_max = (319.5f64.powi(2) + 239.5f64.powi(2)).sqrt();
        let mut est = cam;
        est.dist = brown_of_division(fit.lambda, cam.fx, r_max).unwrap();
        let mut worst = 0f64;
        let mut worst_share = 0f64;
        for v in (0..480).step_by(20) {
            for u in (0..640).step_by(20) {
                let p = Point2::new(u as f64, v as f64);
                if (p - Point2::new(319.5, 239.5)).norm() > fit.reach_px {
                    continue;
                }
                let (a, b) = (cam.undistort_pixel(&p), est.undistort_pixel(&p));
                if let (Some(a), Some(b)) = (a, b) {
                    worst = worst.max((a - b).norm());
                    worst_share = worst_share.max((a - b).norm() / (a - p).norm().max(1.0));
                }
            }
        }
        assert!(
            worst < 4.0 && worst_share < 0.1,
            "worst {worst} px, {worst_share} ({fit:?})"
        );
    }

    #[test]
    fn a_lens_without_distortion_is_found_straight() {
        let cam = Camera::from_hfov(640, 480, 90.0).unwrap();
        let fit = division_from_lines(&lines_through(&cam, 30), 640, 480, 0.6, 20, 1).unwrap();
        let r2 = 319.5f64.powi(2) + 239.5f64.powi(2);
        assert!((fit.lambda * r2).abs() < 0.01, "{fit:?}");
        assert!(fit.lambda.abs() <= 3.0 * fit.lambda_sigma + 1e-9, "{fit:?}");
    }

    #[test]
    fn too_few_lines_are_refused() {
        assert!(division_from_lines(&[vec![Point2::origin(); 10]], 640, 480, 0.6, 5, 1).is_err());
    }
}
