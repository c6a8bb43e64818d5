//! Line fits: total least squares by SVD, and RANSAC (seeded, deterministic) with a TLS refit.
//!
//! TLS: the line through the (weighted) centroid whose normal is the right singular vector of
//! the centred points with the smallest singular value (Kim et al.'s "SVD-based optimization").
//! Its covariance follows from first-order perturbation: with residual variance `s^2`, the
//! normal angle has variance `s^2 / S_tt` (`S_tt` the spread along the line) and the offset at
//! the centroid `s^2 / N`. RANSAC draws point pairs from a ChaCha8 generator seeded by the caller,
//! stops adaptively at the requested confidence, breaks ties by the smaller residual sum.

use crate::{GeometryError, Line2};
use nalgebra::{DMatrix, Matrix2, Point2, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fitted line with its uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct LineFit {
    /// The line.
    pub line: Line2,
    /// Root-mean-square orthogonal residual, pixels.
    pub rms_px: f64,
    /// Covariance of `(rho, theta)`, pixels^2, pixel*radian, radians^2.
    pub covariance: Matrix2<f64>,
    /// Points used.
    pub count: usize,
}

/// Total-least-squares line through `points` (at least 2 distinct).
///
/// # Errors
/// [`GeometryError::Degenerate`] for fewer than two points or all points equal.
pub fn fit_line_tls(points: &[Point2<f64>]) -> Result<LineFit, GeometryError> {
    if points.len() < 2 {
        return Err(GeometryError::Degenerate {
            reason: "a line needs two points",
        });
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let m = DMatrix::from_fn(points.len(), 2, |i, j| points[i].coords[j] - c[j]);
    let svd = m.svd(false, true);
    let v_t = svd.v_t.ok_or(GeometryError::Degenerate {
        reason: "SVD failed",
    })?;
    let s = &svd.singular_values;
    let (imin, imax) = if s[0] <= s[1] { (0, 1) } else { (1, 0) };
    if s[imax] < 1e-12 {
        return Err(GeometryError::Degenerate {
            reason: "all points coincide",
        });
    }
    let normal = Vector2::new(v_t[(imin, 0)], v_t[(imin, 1)]);
    let line = Line2::from_normal_point(normal, Point2::from(c));
    let ss = s[imin] * s[imin];
    let rms = (ss / n).sqrt();
    let dof = (n - 2.0).max(1.0);
    let var_res = ss / dof;
    let s_tt = s[imax] * s[imax];
    let var_theta = var_res / s_tt;
    // rho = n(theta) . c, so drho = dn/dtheta . c dtheta + n . dc
    let g = line.direction().dot(&c); // d(cos, sin)/dtheta = (-sin, cos) = the direction
    let var_rho = var_res / n + g * g * var_theta;
    let cov_rt = g * var_theta;
    Ok(LineFit {
        line,
        rms_px: rms,
        covariance: Matrix2::new(var_rho, cov_rt, cov_rt, var_theta),
        count: points.len(),
    })
}

/// RANSAC parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RansacParams {
    /// A point is an inlier within this orthogonal distance, pixels.
    pub inlier_threshold_px: f64,
    /// Upper bound on the number of samples.
    pub max_iterations: usize,
    /// Stop when a better model would have been found with this probability (0..1).
    pub confidence: f64,
    /// Fewest inliers a result may have.
    pub min_inliers: usize,
    /// Seed of the sampler: the same seed and points give the same result.
    pub seed: u64,
}

impl Default for RansacParams {
    fn default() -> Self {
        RansacParams {
            inlier_threshold_px: 1.5,
            max_iterations: 500,
            confidence: 0.999,
            min_inliers: 2,
            seed: 0,
        }
    }
}

/// Result of a RANSAC line fit: the TLS refit on the inliers, and their indices.
#[derive(Clone, Debug, PartialEq)]
pub struct RansacLine {
    /// TLS fit on the inliers.
    pub fit: LineFit,
    /// Indices into the input of the inliers, ascending.
    pub inliers: Vec<usize>,
    /// Samples drawn.
    pub iterations: usize,
}

/// Robust line through `points`; `Ok(None)` when no line has `min_inliers` inliers.
///
/// # Errors
/// [`GeometryError::Degenerate`] for fewer than two points.
pub fn ransac_line(
    points: &[Point2<f64>],
    p: &RansacParams,
) -> Result<Option<RansacLine>, GeometryError> {
    let n = points.len();
    if n < 2 {
        return Err(GeometryError::Degenerate {
            reason: "RANSAC needs two points",
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut best: Option<(usize, f64, Line2)> = None;
    let mut needed = p.max_iterations;
    let mut it = 0;
    while it < needed.min(p.max_iterations) {
        it += 1;
        let i = rng.random_range(0..n);
        let mut j = rng.random_range(0..n - 1);
        if j >= i {
            j += 1;
        }
        let Some(line) = Line2::through(points[i], points[j]) else {
            continue;
        };
        let (mut count, mut cost) = (0usize, 0.0f64);
        for q in points {
            let d = line.signed_distance(q).abs();
            if d <= p.inlier_threshold_px {
                count += 1;
                cost += d;
            }
        }
        let better = match best {
            None => true,
            Some((bc, bcost, _)) => count > bc || (count == bc && cost < bcost),
        };
        if better {
            best = Some((count, cost, line));
            let w = count as f64 / n as f64;
            let fail = 1.0 - w * w;
            needed = if fail <= 1e-12 {
                it
            } else {
                ((1.0 - p.confidence).ln() / fail.ln()).ceil().max(1.0) as usize
            };
        }
    }
    let Some((count, _, line)) = best else {
        return Ok(None);
    };
    if count < p.min_inliers.max(2) {
        return Ok(None);
    }
    let mut inliers: Vec<usize> = (0..n)
        .filter(|&k| line.signed_distance(&points[k]).abs() <= p.inlier_threshold_px)
        .collect();
    let mut fit = fit_line_tls(&inliers.iter().map(|&k| points[k]).collect::<Vec<_>>())?;
    // One re-selection with the refined line keeps the inlier set consistent with the fit.
    let refined: Vec<usize> = (0..n)
        .filter(|&k| fit.line.signed_distance(&points[k]).abs() <= p.inlier_threshold_px)
        .collect();
    if refined.len() >= inliers.len() {
        inliers = refined;
        fit = fit_line_tls(&inliers.iter().map(|&k| points[k]).collect::<Vec<_>>())?;
    }
    Ok(Some(RansacLine {
        fit,
        inliers,
        iterations: it,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::{prop_assert, proptest};

    fn noisy_line(n: usize, rho: f64, theta: f64, sigma: f64, seed: u64) -> Vec<Point2<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let l = Line2::new(rho, theta);
        (0..n)
            .map(|_| {
                let t: f64 = rng.random_range(-200.0..200.0);
                let e: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0; // ~N(0,1)
                Point2::from(l.normal() * (l.rho + sigma * e) + l.direction() * t)
            })
            .collect()
    }

    #[test]
    fn tls_recovers_an_exact_line_and_handles_vertical() {
        let pts: Vec<_> = (0..20).map(|i| Point2::new(5.0, i as f64)).collect();
        let f = fit_line_tls(&pts).unwrap();
        assert!(f.line.theta.abs() < 1e-12 && (f.line.rho - 5.0).abs() < 1e-12 && f.rms_px < 1e-12);
        assert!(fit_line_tls(&pts[..1]).is_err());
        assert!(fit_line_tls(&[Point2::new(1.0, 1.0); 5]).is_err());
    }

    #[test]
    fn tls_covariance_matches_monte_carlo() {
        // Empirical spread of theta over 300 noisy fits matches the reported standard deviation.
        let (rho, theta, sigma) = (120.0, 1.3, 0.8);
        let mut thetas = Vec::new();
        let mut reported = Vec::new();
        for s in 0..300 {
            let f = fit_line_tls(&noisy_line(60, rho, theta, sigma, s)).unwrap();
            thetas.push(f.line.theta);
            reported.push(f.covariance[(1, 1)].sqrt());
        }
        let mean = thetas.iter().sum::<f64>() / 300.0;
        let sd = (thetas.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / 299.0).sqrt();
        let rep = reported.iter().sum::<f64>() / 300.0;
        assert!(
            (sd / rep - 1.0).abs() < 0.2,
            "empirical {sd} reported {rep}"
        );
        assert!((mean - theta).abs() < 3.0 * sd / (300f64).sqrt() + 1e-6);
    }

    #[test]
    fn ransac_ignores_outliers_and_is_reproducible() {
        let mut pts = noisy_line(80, 50.0, 1.5, 0.3, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..60 {
            pts.push(Point2::new(
                rng.random_range(-200.0..200.0),
                rng.random_range(-200.0..200.0),
            ));
        }
        let p = RansacParams {
            seed: 42,
            ..Default::default()
        };
        let r = ransac_line(&pts, &p).unwrap().unwrap();
        assert!(
            (r.fit.line.theta - 1.5).abs() < 0.01 && (r.fit.line.rho - 50.0).abs() < 0.5,
            "{:?}",
            r.fit.line
        );
        assert!(r.inliers.iter().filter(|&&i| i < 80).count() >= 75);
        assert_eq!(ransac_line(&pts, &p).unwrap().unwrap(), r);
        let few = RansacParams {
            min_inliers: 500,
            ..p
        };
        assert!(ransac_line(&pts, &few).unwrap().is_none());
    }

    proptest! {
        #[test]
        fn prop_tls_is_orthogonal_regression(rho in -300.0f64..300.0, theta in 0.0f64..3.1, seed in 0u64..1000) {
            // Versus the closed-form orthogonal regression from the 2x2 scatter matrix.
            let pts = noisy_line(30, rho, theta, 1.0, seed);
            let f = fit_line_tls(&pts).unwrap();
            let n = pts.len() as f64;
            let c = pts.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
            let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
            for p in &pts {
                let d = p.coords - c;
                sxx += d.x * d.x; sxy += d.x * d.y; syy += d.y * d.y;
            }
            // normal angle minimising the residual: tan(2 phi) = 2 sxy / (sxx - syy), shifted by pi/2
            let dir = 0.5 * (2.0 * sxy).atan2(sxx - syy);
            let reference = Line2::from_normal_point(Vector2::new(-dir.sin(), dir.cos()), Point2::from(c));
            prop_assert!(f.line.angle_to(&reference) < 1e-9);
            prop_assert!((f.line.signed_distance(&Point2::from(c))).abs() < 1e-9);
        }
    }
}
