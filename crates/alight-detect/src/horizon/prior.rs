//! Kim et al.'s horizon: a band around the line the attitude prior predicts, "horixels" (the
//! strongest column-direction derivative-of-Gaussian response in the band, at a sampling interval),
//! RANSAC for the inliers, total least squares on them, and tracking of the inlier columns.
//!
//! Stages: (1) the prior line from roll, pitch, height and the camera (exact projection of the dip
//! cone, `alight_geometry::attitude::predicted_horizon`), or in tracking mode the last line;
//! (2) every `column_step_px` columns, the derivative of Gaussian along the normal direction at
//! offsets within `band_px` of the line, the strongest response kept as that column's horixel
//! (sub-pixel by a parabola through the peak); (3) RANSAC; (4) TLS on the inliers. In tracking mode
//! only the last inlier columns are searched, in a narrower band, until the fit degrades or every
//! `reinit_every` frames, when all columns are searched again.

use super::profile::{bilinear, stations};
use super::{Horizon, Method};
use crate::DetectError;
use alight_geometry::fit::{fit_line_tls, ransac_line, RansacParams};
use alight_geometry::Line2;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2};

/// Parameters of the prior method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorParams {
    /// Half-width of the search band around the prior, pixels (the paper's 30).
    pub band_px: f64,
    /// Half-width of the band around the last line in tracking mode, pixels.
    pub track_band_px: f64,
    /// Sampling interval along the line, pixels.
    pub column_step_px: f64,
    /// Derivative-of-Gaussian sigma, pixels.
    pub sigma_px: f64,
    /// Smallest derivative response for a horixel, gray levels per pixel.
    pub min_response: f32,
    /// RANSAC threshold, pixels.
    pub inlier_px: f64,
    /// Share of horixels that must be inliers.
    pub min_inlier_fraction: f64,
    /// Re-run the full search every this many tracked frames.
    pub reinit_every: u32,
    /// Half-width of the second, narrow pass around the first fit, pixels.
    pub refine_band_px: f64,
}

impl Default for PriorParams {
    fn default() -> Self {
        PriorParams {
            band_px: 30.0,
            track_band_px: 8.0,
            column_step_px: 4.0,
            sigma_px: 1.5,
            min_response: 1.5,
            inlier_px: 1.5,
            min_inlier_fraction: 0.3,
            reinit_every: 10,
            refine_band_px: 3.0,
        }
    }
}

/// A band's fit: the line fit, its inliers, the unit normal toward the sky, the inlier share.
type BandFit = (
    alight_geometry::fit::LineFit,
    Vec<Point2<f64>>,
    Vector2<f64>,
    f64,
);

/// The prior method with its tracking state.
pub struct PriorDetector {
    p: PriorParams,
    kernel: Vec<(f64, f64)>,
    last: Option<(Line2, Point2<f64>, Vec<f64>)>,
    tracked: u32,
}

impl PriorDetector {
    /// A detector (frame-size independent).
    pub fn new(p: PriorParams) -> Self {
        let r = (3.0 * p.sigma_px).ceil() as i32;
        let s2 = p.sigma_px * p.sigma_px;
        // derivative of Gaussian taps (offset, weight), normalised to answer 1 on a unit ramp
        let raw: Vec<(f64, f64)> = (-r..=r)
            .map(|i| (i as f64, i as f64 * (-(i * i) as f64 / (2.0 * s2)).exp()))
            .collect();
        let norm: f64 = raw.iter().map(|(i, w)| i * w).sum();
        PriorDetector {
            kernel: raw.into_iter().map(|(i, w)| (i, w / norm)).collect(),
            p,
            last: None,
            tracked: 0,
        }
    }

    /// Forgets the track.
    pub fn reset(&mut self) {
        self.last = None;
        self.tracked = 0;
    }

    fn response(&self, img: &GrayImage, p: &Point2<f64>, down: &Vector2<f64>) -> Option<f32> {
        let mut acc = 0.0;
        for &(i, w) in &self.kernel {
            let q = p + down * i;
            acc += w * bilinear(img, q.x, q.y)? as f64;
        }
        Some(acc as f32)
    }

    /// Detects around `prior` (sky on the side of `sky`); in tracking mode (`track`), around the
    /// last detection when there is one.
    ///
    /// # Errors
    /// None at present; the signature matches the other detectors.
    pub fn detect(
        &mut self,
        frame: &GrayImage,
        prior: Option<(Line2, Point2<f64>)>,
        track: bool,
    ) -> Result<Option<Horizon>, DetectError> {
        let tracking = track && self.last.is_some() && self.tracked < self.p.reinit_every;
        let (line, sky, band, only) = match (&self.last, tracking, prior) {
            (Some((l, s, cols)), true, _) => (*l, *s, self.p.track_band_px, Some(cols.clone())),
            (_, _, Some((l, s))) => (l, s, self.p.band_px, None),
            (Some((l, s, _)), _, None) => (*l, *s, self.p.band_px, None),
            (None, _, None) => return Ok(None),
        };
        let Some((mut fit, mut inliers, to_sky, share)) =
            self.fit_band(frame, line, sky, band, only.as_deref())
        else {
            self.reset();
            return Ok(None);
        };
        // a second pass in a narrow band around the first fit, at its inlier stations (the
        // tracking step of Kim et al., within the frame): the horixels of the faint horizon are
        // taken where the first fit says it is, and stray maxima of the wide band drop out
        let cols: Vec<f64> = inliers
            .iter()
            .map(|p| fit.line.direction().dot(&p.coords))
            .collect();
        let near = Point2::from(inliers[0].coords + to_sky * 20.0);
        if let Some((f2, i2, _, _)) =
            self.fit_band(frame, fit.line, near, self.p.refine_band_px, Some(&cols))
        {
            if i2.len() * 10 >= inliers.len() * 8 {
                fit = f2;
                inliers = i2;
            }
        }
        let n = fit.line.normal();
        let centre =
            inliers.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / inliers.len() as f64;
        let sky_point = Point2::from(centre + n * if n.dot(&to_sky) > 0.0 { 20.0 } else { -20.0 });
        let cols = inliers
            .iter()
            .map(|p| fit.line.direction().dot(&p.coords))
            .collect();
        self.tracked = if tracking { self.tracked + 1 } else { 0 };
        self.last = Some((fit.line, sky_point, cols));
        Ok(Some(Horizon {
            line: fit.line,
            covariance: fit.covariance,
            sky_point,
            confidence: share.min(1.0),
            inliers,
            method: Method::Prior,
        }))
    }

    /// Stages 2-4 in a band of `band` pixels around `line` (at the stations `only` keeps, when
    /// given): the fit, its inliers, the unit normal toward the sky and the inlier share.
    fn fit_band(
        &self,
        frame: &GrayImage,
        line: Line2,
        sky: Point2<f64>,
        band: f64,
        only: Option<&[f64]>,
    ) -> Option<BandFit> {
        let to_sky = alight_geometry::attitude::toward_sky(&line, &sky);
        let down = -to_sky;
        let dir = line.direction();
        let mut st = stations(
            &line,
            frame.width(),
            frame.height(),
            self.p.column_step_px,
            1.0,
        );
        if let Some(cols) = only {
            // the inlier stations of the last frame, by their position along the line
            st.retain(|p| {
                let t = dir.dot(&p.coords);
                cols.iter()
                    .any(|&c| (c - t).abs() < self.p.column_step_px / 2.0)
            });
        }
        let mut pts = Vec::new();
        let sign = self.polarity(frame, &line, &down);
        for p in &st {
            let (mut best, mut best_s) = (f32::MIN, None);
            let mut s = -band;
            while s <= band {
                if let Some(r) = self
                    .response(frame, &(p + down * s), &down)
                    .map(|r| r * sign)
                {
                    if r > best {
                        best = r;
                        best_s = Some(s);
                    }
                }
                s += 1.0;
            }
            if let Some(s0) = best_s {
                if best >= self.p.min_response {
                    // parabola through the peak and its neighbours
                    let a = self
                        .response(frame, &(p + down * (s0 - 1.0)), &down)
                        .map(|r| r * sign);
                    let c = self
                        .response(frame, &(p + down * (s0 + 1.0)), &down)
                        .map(|r| r * sign);
                    let off = match (a, c) {
                        (Some(a), Some(c)) if a + c - 2.0 * best < 0.0 => {
                            (0.5 * (a - c) / (a + c - 2.0 * best)).clamp(-0.5, 0.5) as f64
                        }
                        _ => 0.0,
                    };
                    pts.push(p + down * (s0 + off));
                }
            }
        }
        if pts.len() < 5 || (pts.len() as f64) < self.p.min_inlier_fraction * st.len().max(1) as f64
        {
            return None;
        }
        let r = ransac_line(
            &pts,
            &RansacParams {
                inlier_threshold_px: self.p.inlier_px,
                max_iterations: 300,
                confidence: 0.999,
                min_inliers: 5,
                seed: 3,
            },
        )
        .ok()??;
        let inliers: Vec<Point2<f64>> = r.inliers.iter().map(|&i| pts[i]).collect();
        let share = inliers.len() as f64 / st.len().max(1) as f64;
        if share < self.p.min_inlier_fraction {
            return None;
        }
        let fit = fit_line_tls(&inliers).ok()?;
        Some((fit, inliers, to_sky, share))
    }

    /// +1 when intensity grows from sky to ground along `down` near the line, -1 otherwise.
    fn polarity(&self, frame: &GrayImage, line: &Line2, down: &Vector2<f64>) -> f32 {
        let mut acc = 0.0f32;
        for p in stations(line, frame.width(), frame.height(), 16.0, 1.0) {
            let a = bilinear(frame, p.x - down.x * 6.0, p.y - down.y * 6.0);
            let b = bilinear(frame, p.x + down.x * 6.0, p.y + down.y * 6.0);
            if let (Some(a), Some(b)) = (a, b) {
                acc += b - a;
            }
        }
        if acc >= 0.0 {
            1.0
        } else {
            -1.0
        }
    }
}
