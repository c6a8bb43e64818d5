//! Vanishing points: the least-squares intersection of many image lines, with its covariance.
//!
//! With each line's offset uncertainty `sigma_i` (pixels), the point minimises
//! `sum ((n_i . x - rho_i) / sigma_i)^2`; `A = sum n_i n_i^T / sigma_i^2` is its information
//! matrix, so the covariance is `A^-1` when the sigmas are right. The reduced chi-square of the
//! fit is reported beside it: well above one, the lines disagree more than their sigmas say and a
//! caller may inflate the covariance by it (not done here, since that biases it upward on average).
//! Near-parallel lines have a point near infinity: the finite solution is refused
//! (`Ok(None)`) and [`vanishing_direction`] gives the homogeneous point instead.

use crate::{GeometryError, Line2};
use nalgebra::{Matrix2, Matrix3, Point2, Vector2, Vector3};

/// A finite vanishing point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanishingPoint {
    /// Position, pixels.
    pub point_px: Point2<f64>,
    /// Covariance of the position from the lines' sigmas, pixels^2.
    pub covariance: Matrix2<f64>,
    /// `chi^2 / (N - 2)` of the lines' offsets; `None` for two lines.
    pub reduced_chi2: Option<f64>,
    /// RMS of the lines' offsets from the point, pixels.
    pub rms_residual_px: f64,
}

/// Least-squares intersection of `lines`, each with its offset standard deviation in pixels.
/// `Ok(None)` when the lines are too close to parallel for a finite point (condition number of
/// the normal matrix above `max_condition`; 1e8 is a sensible bound).
///
/// # Errors
/// [`GeometryError::Degenerate`] for fewer than two lines or a non-positive sigma.
pub fn intersect_lines(
    lines: &[(Line2, f64)],
    max_condition: f64,
) -> Result<Option<VanishingPoint>, GeometryError> {
    if lines.len() < 2 {
        return Err(GeometryError::Degenerate {
            reason: "a vanishing point needs two lines",
        });
    }
    let mut a = Matrix2::zeros();
    let mut b = Vector2::zeros();
    for (l, s) in lines {
        if !(*s > 0.0 && s.is_finite()) {
            return Err(GeometryError::Degenerate {
                reason: "line sigma must be positive",
            });
        }
        let w = 1.0 / (s * s);
        let n = l.normal();
        a += n * n.transpose() * w;
        b += n * (l.rho * w);
    }
    let eig = a.symmetric_eigen();
    let (lo, hi) = (eig.eigenvalues.min(), eig.eigenvalues.max());
    if lo <= 0.0 || hi / lo > max_condition {
        return Ok(None);
    }
    let Some(ainv) = a.try_inverse() else {
        return Ok(None);
    };
    let x = ainv * b;
    let mut chi2 = 0.0;
    let mut sq = 0.0;
    for (l, s) in lines {
        let r = l.normal().dot(&x) - l.rho;
        chi2 += (r / s).powi(2);
        sq += r * r;
    }
    let dof = lines.len() as f64 - 2.0;
    Ok(Some(VanishingPoint {
        point_px: Point2::from(x),
        covariance: ainv,
        reduced_chi2: (dof > 0.0).then(|| chi2 / dof),
        rms_residual_px: (sq / lines.len() as f64).sqrt(),
    }))
}

/// Homogeneous vanishing point `(x, y, w)` (unit norm) of `lines`: the least-squares null vector
/// of the stacked line coordinates, valid at infinity too (`w = 0`). Coordinates are scaled by
/// `scale_px` (e.g. the image diagonal) before the fit for conditioning, and back after.
///
/// # Errors
/// [`GeometryError::Degenerate`] for fewer than two lines.
pub fn vanishing_direction(lines: &[Line2], scale_px: f64) -> Result<Vector3<f64>, GeometryError> {
    if lines.len() < 2 {
        return Err(GeometryError::Degenerate {
            reason: "a vanishing point needs two lines",
        });
    }
    let mut m = Matrix3::zeros();
    for l in lines {
        let h = Vector3::new(l.theta.cos(), l.theta.sin(), -l.rho / scale_px);
        m += h * h.transpose();
    }
    let eig = m.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(k).into_owned();
    let out = Vector3::new(v.x, v.y, v.z / scale_px);
    Ok(out.normalize())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn exact_lines_meet_at_the_point() {
        let vp = Point2::new(320.0, -150.0);
        let lines: Vec<(Line2, f64)> =
            [(0.0, 480.0), (200.0, 480.0), (640.0, 480.0), (500.0, 300.0)]
                .iter()
                .map(|&(u, v)| (Line2::through(vp, Point2::new(u, v)).unwrap(), 1.0))
                .collect();
        let r = intersect_lines(&lines, 1e8).unwrap().unwrap();
        assert!((r.point_px - vp).norm() < 1e-8 && r.rms_residual_px < 1e-8);
        let dir =
            vanishing_direction(&lines.iter().map(|l| l.0).collect::<Vec<_>>(), 800.0).unwrap();
        assert!((dir.x / dir.z - vp.x).abs() < 1e-6 && (dir.y / dir.z - vp.y).abs() < 1e-6);
    }

    #[test]
    fn parallel_lines_have_a_point_at_infinity() {
        let lines = [Line2::new(10.0, 0.7), Line2::new(90.0, 0.7)];
        let with_sigma: Vec<_> = lines.iter().map(|&l| (l, 1.0)).collect();
        assert!(intersect_lines(&with_sigma, 1e8).unwrap().is_none());
        let dir = vanishing_direction(&lines, 500.0).unwrap();
        assert!(dir.z.abs() < 1e-12);
        // the direction is along the lines
        let d = lines[0].direction();
        assert!((dir.x * d.y - dir.y * d.x).abs() < 1e-9);
        assert!(intersect_lines(&with_sigma[..1], 1e8).is_err());
    }

    #[test]
    fn covariance_matches_monte_carlo() {
        let vp = Point2::new(300.0, 100.0);
        let sigma = 0.5;
        let anchors = [
            (0.0, 480.0),
            (150.0, 480.0),
            (450.0, 480.0),
            (640.0, 480.0),
            (640.0, 300.0),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut pts = Vec::new();
        let mut cov_sum = Matrix2::zeros();
        for _ in 0..400 {
            let lines: Vec<(Line2, f64)> = anchors
                .iter()
                .map(|&(u, v)| {
                    let l = Line2::through(vp, Point2::new(u, v)).unwrap();
                    let e: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                    (Line2::new(l.rho + sigma * e, l.theta), sigma)
                })
                .collect();
            let r = intersect_lines(&lines, 1e8).unwrap().unwrap();
            pts.push(r.point_px.coords);
            cov_sum += r.covariance;
        }
        let mean = pts.iter().sum::<Vector2<f64>>() / pts.len() as f64;
        let emp = pts
            .iter()
            .map(|p| (p - mean) * (p - mean).transpose())
            .sum::<Matrix2<f64>>()
            / (pts.len() as f64 - 1.0);
        let rep = cov_sum / pts.len() as f64;
        for i in 0..2 {
            let ratio = emp[(i, i)] / rep[(i, i)];
            assert!(
                (0.8..1.25).contains(&ratio),
                "axis {i}: empirical {} reported {}",
                emp[(i, i)],
                rep[(i, i)]
            );
        }
        assert!((mean - vp.coords).norm() < 0.3);
    }
}
