//! Document 000's horizon: Canny, an edge-strength histogram keeping the strongest `p`% of the edge
//! points, the standard Hough transform on them, and the line of largest edge strength.
//!
//! Stages: (1) Canny (no blur of its own, as the document's MATLAB `edge`; a 5x5 Gaussian first
//! tames texture); (2) the histogram of Sobel magnitudes at Canny edges, keeping the top `p`%;
//! (3) Hough with votes weighted by edge strength; (4) the strongest peak is the horizon, and the
//! brighter side (the sky of a daylight frame) is taken as the sky. Abstains when too few strong
//! edges remain.

use super::{Horizon, Method};
use crate::DetectError;
use alight_image::canny::{Canny, CannyParams, Norm};
use alight_image::gaussian::{GaussianParams, Separable};
use alight_image::hough::{HoughAccumulator, HoughParams, PeakParams, Suppression};
use alight_image::GrayImage;
use nalgebra::{Matrix2, Point2};

/// Parameters of the edge-Hough method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeParams {
    /// Blur before Canny, sigma in pixels (0 for none).
    pub blur_sigma_px: f64,
    /// Canny thresholds.
    pub canny: CannyParams,
    /// Share of edge points kept by edge strength, percent.
    pub top_percent: f64,
    /// Fewest strong edge points for a horizon.
    pub min_points: usize,
}

impl Default for EdgeParams {
    fn default() -> Self {
        EdgeParams {
            blur_sigma_px: 1.5,
            canny: CannyParams {
                low: 20.0,
                high: 60.0,
                norm: Norm::L1,
            },
            top_percent: 20.0,
            min_points: 40,
        }
    }
}

/// Edge-Hough detector owning its buffers.
pub struct EdgeDetector {
    p: EdgeParams,
    blur: Separable,
    blurred: GrayImage,
    edges: GrayImage,
    canny: Canny,
    hough: HoughAccumulator,
    points: Vec<(f32, f32, f32)>,
    strengths: Vec<i32>,
}

impl EdgeDetector {
    /// A detector for `width` x `height` frames.
    ///
    /// # Errors
    /// [`DetectError::Kernel`] for bad blur or Hough parameters.
    pub fn new(p: EdgeParams, width: u32, height: u32) -> Result<Self, DetectError> {
        let blur = Separable::gaussian(&GaussianParams {
            sigma_px: p.blur_sigma_px.max(0.3),
            radius_px: None,
        })
        .map_err(|source| DetectError::Kernel {
            stage: "blur",
            source,
        })?;
        let hough = HoughAccumulator::new(
            HoughParams {
                rho_res_px: 1.0,
                theta_res_rad: 0.25f64.to_radians(),
                ..HoughParams::default()
            },
            width,
            height,
        )
        .map_err(|source| DetectError::Kernel {
            stage: "hough",
            source,
        })?;
        Ok(EdgeDetector {
            p,
            blur,
            blurred: GrayImage::new(width, height),
            edges: GrayImage::new(width, height),
            canny: Canny::new(width, height),
            hough,
            points: Vec::new(),
            strengths: Vec::new(),
        })
    }

    /// Stages 1-4.
    ///
    /// # Errors
    /// [`DetectError::Kernel`] when the frame is not the detector's size.
    pub fn detect(&mut self, frame: &GrayImage) -> Result<Option<Horizon>, DetectError> {
        let k = |stage| move |source| DetectError::Kernel { stage, source };
        let src = if self.p.blur_sigma_px > 0.0 {
            self.blur
                .apply_u8(frame, &mut self.blurred)
                .map_err(k("blur"))?;
            &self.blurred
        } else {
            frame
        };
        self.canny
            .detect(src, &mut self.edges, &self.p.canny)
            .map_err(k("canny"))?;
        // 2. strength histogram of the edge points, keep the top p%
        let w = frame.width();
        self.strengths.clear();
        for (i, &e) in self.edges.as_raw().iter().enumerate() {
            if e != 0 {
                self.strengths
                    .push(self.canny.magnitude_at(i as u32 % w, i as u32 / w));
            }
        }
        if self.strengths.len() < self.p.min_points {
            return Ok(None);
        }
        // the strength at the top-p% quantile: the histogram's cut, found by selection
        let rank =
            ((1.0 - self.p.top_percent / 100.0) * (self.strengths.len() - 1) as f64) as usize;
        let cut = *self.strengths.select_nth_unstable(rank).1;
        self.points.clear();
        for (i, &e) in self.edges.as_raw().iter().enumerate() {
            if e != 0 {
                let m = self.canny.magnitude_at(i as u32 % w, i as u32 / w);
                if m >= cut {
                    self.points
                        .push(((i as u32 % w) as f32, (i as u32 / w) as f32, m as f32));
                }
            }
        }
        if self.points.len() < self.p.min_points {
            return Ok(None);
        }
        // 3. weighted Hough, 4. strongest line
        self.hough.clear();
        self.hough.accumulate_points(&self.points);
        let peaks = self.hough.peaks(&PeakParams {
            min_votes: 0.0,
            max_lines: 1,
            suppression: Suppression::Window {
                theta_bins: 4,
                rho_bins: 4,
            },
        });
        let Some(best) = peaks.first() else {
            return Ok(None);
        };
        let line = alight_geometry::Line2::new(best.rho_px, best.theta_rad);
        let inliers: Vec<Point2<f64>> = self
            .points
            .iter()
            .map(|&(u, v, _)| Point2::new(u as f64, v as f64))
            .filter(|p| line.signed_distance(p).abs() <= 1.5)
            .collect();
        // the brighter side is the sky
        let n = line.normal();
        let c = Point2::new(frame.width() as f64 / 2.0, frame.height() as f64 / 2.0);
        let foot = c - n * line.signed_distance(&c);
        let probe = |s: f64| super::profile::bilinear(frame, foot.x + n.x * s, foot.y + n.y * s);
        let plus = probe(15.0).unwrap_or(0.0);
        let minus = probe(-15.0).unwrap_or(0.0);
        let sky_point = foot + n * if plus > minus { 20.0 } else { -20.0 };
        let total: f32 = self.points.iter().map(|p| p.2).sum();
        let confidence = (best.votes / total.max(1.0)).clamp(0.0, 1.0) as f64;
        let sigma = 1.0 / (inliers.len().max(2) as f64).sqrt();
        Ok(Some(Horizon {
            line,
            covariance: Matrix2::new(sigma * sigma, 0.0, 0.0, (0.25f64.to_radians()).powi(2)),
            sky_point,
            confidence,
            inliers,
            method: Method::Edge,
        }))
    }
}
