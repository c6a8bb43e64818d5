//! Document 000's runway pipeline, stage by stage as its slides give it:
//! 1. image dilation (3x3), which widens the bright runway markings;
//! 2. a two-level image by Otsu's threshold (the slides' choice) or a local-mean threshold;
//! 3. Sobel edges of the two-level image (or Canny);
//! 4. removal of small edge regions;
//! 5. the 3x3 line masks (vertical, 45 and 135 degrees), the strongest response per pixel;
//! 6. the Standard Hough transform on the surviving pixels and its peaks;
//! 7. the pair of peak lines that bound the runway: the strongest pair leaning toward each other
//!    that meets above the lines' pixels; the threshold corners are the lowest line pixels on
//!    each.
//!
//! The slides leave the masks' threshold, the region size and the pairing rule open; the
//! choices here are stated in [`PaperParams`].

use alight_geometry::Line2;
use alight_image::components::{remove_regions_outside_area, Connectivity};
use alight_image::hough::{HoughAccumulator, HoughParams, PeakParams, Suppression};
use alight_image::line_masks::{line_response, LineMask};
use alight_image::morphology::{Element, Morphology};
use alight_image::sobel::sobel;
use alight_image::threshold::{otsu_level, threshold_binary, AdaptiveMean};
use alight_image::{border::Border, canny::Canny, canny::CannyParams, Gray16, GrayImage};
use nalgebra::Point2;

use crate::DetectError;

/// Which threshold stage 2 uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Binarise {
    /// Otsu's global level.
    Otsu,
    /// Local mean over `block` x `block` minus `c`.
    Local {
        /// Block size, pixels (odd).
        block: u32,
        /// Offset, gray levels.
        c: f64,
    },
}

/// Which edge operator stage 3 uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EdgeOperator {
    /// Sobel magnitude above zero on the two-level image.
    Sobel,
    /// Canny with the given thresholds.
    Canny(CannyParams),
}

/// Parameters of the document's pipeline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperParams {
    /// Stage 2.
    pub binarise: Binarise,
    /// Stage 3.
    pub edges: EdgeOperator,
    /// Stage 4: edge regions smaller than this are removed, pixels.
    pub min_region_px: u32,
    /// Stage 5: least line-mask response kept (a one-pixel line of 255 answers 1530).
    pub min_mask_response: i16,
    /// Stage 6: peaks considered.
    pub peaks: usize,
    /// Stage 7: lines within this angle of horizontal are not runway edges, degrees.
    pub min_tilt_deg: f64,
}

impl Default for PaperParams {
    fn default() -> Self {
        PaperParams {
            binarise: Binarise::Otsu,
            edges: EdgeOperator::Sobel,
            min_region_px: 20,
            min_mask_response: 510,
            peaks: 20,
            min_tilt_deg: 10.0,
        }
    }
}

/// The document's result: two bounding lines, their intersection, the threshold corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRunway {
    /// Left boundary.
    pub left_edge: Line2,
    /// Right boundary.
    pub right_edge: Line2,
    /// Their intersection, pixels.
    pub vanishing_point: Point2<f64>,
    /// Lowest line pixel on the left boundary, projected onto it.
    pub threshold_left: Point2<f64>,
    /// Lowest line pixel on the right boundary, projected onto it.
    pub threshold_right: Point2<f64>,
    /// Hough votes of the two lines.
    pub votes: (f32, f32),
}

/// The document's pipeline, owning its buffers for one frame size.
pub struct PaperDetector {
    p: PaperParams,
    morph: Morphology,
    adaptive: AdaptiveMean,
    canny: Canny,
    dilated: GrayImage,
    binary: GrayImage,
    edges: GrayImage,
    kept: GrayImage,
    gx: Gray16,
    gy: Gray16,
    resp: [Gray16; 3],
    lines: GrayImage,
    hough: HoughAccumulator,
}

impl PaperDetector {
    /// A detector for `width` x `height` frames.
    pub fn new(p: PaperParams, width: u32, height: u32) -> Self {
        let g = || GrayImage::new(width, height);
        let g16 = || Gray16::new(width, height);
        PaperDetector {
            p,
            morph: Morphology::new(width, height),
            adaptive: AdaptiveMean::new(width, height),
            canny: Canny::new(width, height),
            dilated: g(),
            binary: g(),
            edges: g(),
            kept: g(),
            gx: g16(),
            gy: g16(),
            resp: [g16(), g16(), g16()],
            lines: g(),
            hough: HoughAccumulator::new(HoughParams::default(), width, height)
                .expect("default Hough parameters are valid"),
        }
    }

    /// The line pixels of stage 5 for the last frame (for overlays).
    pub fn line_pixels(&self) -> &GrayImage {
        &self.lines
    }

    /// Runs stages 1-7 on `frame`.
    ///
    /// # Errors
    /// [`DetectError::Kernel`] when a kernel refuses the frame (wrong size, empty).
    pub fn detect(&mut self, frame: &GrayImage) -> Result<Option<PaperRunway>, DetectError> {
        let k = |stage: &'static str| move |source| DetectError::Kernel { stage, source };
        let square = Element::Rect {
            width: 3,
            height: 3,
        };
        self.morph
            .dilate(frame, &mut self.dilated, square)
            .map_err(k("dilation"))?;
        match self.p.binarise {
            Binarise::Otsu => {
                let level = otsu_level(&self.dilated).map_err(k("otsu"))?;
                threshold_binary(&self.dilated, &mut self.binary, level, 255).map_err(k("otsu"))?;
            }
            Binarise::Local { block, c } => self
                .adaptive
                .apply(&self.dilated, &mut self.binary, block, c, 255)
                .map_err(k("local threshold"))?,
        }
        match self.p.edges {
            EdgeOperator::Sobel => {
                sobel(&self.binary, &mut self.gx, &mut self.gy, Border::Replicate)
                    .map_err(k("sobel"))?;
                for ((e, gx), gy) in self
                    .edges
                    .as_mut()
                    .iter_mut()
                    .zip(self.gx.as_raw())
                    .zip(self.gy.as_raw())
                {
                    *e = if *gx != 0 || *gy != 0 { 255 } else { 0 };
                }
            }
            EdgeOperator::Canny(cp) => self
                .canny
                .detect(&self.binary, &mut self.edges, &cp)
                .map_err(k("canny"))?,
        }
        remove_regions_outside_area(
            &self.edges,
            &mut self.kept,
            Connectivity::Eight,
            self.p.min_region_px,
            u32::MAX,
        )
        .map_err(k("small-region removal"))?;
        for (r, m) in self.resp.iter_mut().zip([
            LineMask::Vertical,
            LineMask::Diagonal45,
            LineMask::Diagonal135,
        ]) {
            line_response(&self.kept, r, m).map_err(k("line masks"))?;
        }
        let t = self.p.min_mask_response;
        for (i, l) in self.lines.as_mut().iter_mut().enumerate() {
            let best = self.resp.iter().map(|r| r.as_raw()[i]).max().unwrap_or(0);
            *l = if best >= t && self.kept.as_raw()[i] != 0 {
                255
            } else {
                0
            };
        }
        self.hough.clear();
        self.hough.accumulate(&self.lines).map_err(k("hough"))?;
        let peaks = self.hough.peaks(&PeakParams {
            min_votes: 10.0,
            max_lines: self.p.peaks,
            suppression: Suppression::Window {
                theta_bins: 3,
                rho_bins: 4,
            },
        });
        Ok(self.pair(&peaks))
    }

    fn pair(&self, peaks: &[alight_image::hough::HoughLine]) -> Option<PaperRunway> {
        let tilt = self.p.min_tilt_deg.to_radians();
        // a runway edge is steeper than min_tilt from the horizontal
        let lines: Vec<(Line2, f32)> = peaks
            .iter()
            .map(|h| (Line2::new(h.rho_px, h.theta_rad), h.votes))
            .filter(|(l, _)| {
                let d = l.direction();
                d.y.abs() > tilt.sin()
            })
            .collect();
        let (w, h) = self.lines.dimensions();
        let mut best: Option<(f32, PaperRunway)> = None;
        for (i, (a, va)) in lines.iter().enumerate() {
            for (b, vb) in lines.iter().skip(i + 1) {
                // slopes du/dv of opposite sign: the lines lean toward each other
                let (da, db) = (a.direction(), b.direction());
                let (sa, sb) = (da.x / da.y, db.x / db.y);
                if sa * sb >= 0.0 {
                    continue;
                }
                let Some(vp) = a.intersect(b) else {
                    continue;
                };
                if !(vp.x > -(w as f64) && vp.x < 2.0 * w as f64 && vp.y < h as f64) {
                    continue;
                }
                let (Some(pa), Some(pb)) = (self.lowest_on(a, vp.y), self.lowest_on(b, vp.y))
                else {
                    continue;
                };
                let (left, right, tl, tr) = if pa.x < pb.x {
                    (*a, *b, pa, pb)
                } else {
                    (*b, *a, pb, pa)
                };
                let score = va + vb;
                if best.as_ref().is_none_or(|(s, _)| score > *s) {
                    best = Some((
                        score,
                        PaperRunway {
                            left_edge: left,
                            right_edge: right,
                            vanishing_point: vp,
                            threshold_left: tl,
                            threshold_right: tr,
                            votes: if pa.x < pb.x { (*va, *vb) } else { (*vb, *va) },
                        },
                    ));
                }
            }
        }
        best.map(|(_, r)| r)
    }

    /// The lowest stage-5 pixel within 1.5 px of `line` below row `v_min`, projected onto it.
    fn lowest_on(&self, line: &Line2, v_min: f64) -> Option<Point2<f64>> {
        let (w, h) = self.lines.dimensions();
        let d = line.direction();
        let n = line.normal();
        let foot = Point2::from(n * line.rho);
        let mut lowest: Option<Point2<f64>> = None;
        for v in (v_min.max(0.0).ceil() as u32..h).rev() {
            // the line's u at this row
            let t = (v as f64 - foot.y) / d.y;
            let u = foot.x + t * d.x;
            for du in -1i32..=1 {
                let uu = u.round() as i32 + du;
                if uu < 0 || uu >= w as i32 {
                    continue;
                }
                if self.lines.get_pixel(uu as u32, v)[0] != 0 {
                    let p = Point2::new(uu as f64, v as f64);
                    if line.signed_distance(&p).abs() <= 1.5 {
                        lowest = Some(p - n * line.signed_distance(&p));
                        break;
                    }
                }
            }
            if lowest.is_some() {
                break;
            }
        }
        lowest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bright trapezoid on dark ground, its sides from `(near_l, 200)` and `(near_r, 200)` to
    /// `(150, 80)` and `(170, 80)`, each pixel the mean of 4x4 samples.
    fn trapezoid(near_l: f64, near_r: f64) -> GrayImage {
        let side = |v: f64, near: f64, far: f64| near + (far - near) * (200.0 - v) / 120.0;
        let level = |x: f64, y: f64| {
            let on = (80.0..=200.0).contains(&y)
                && x >= side(y, near_l, 150.0)
                && x <= side(y, near_r, 170.0);
            if on {
                210.0
            } else {
                60.0
            }
        };
        crate::antialiased::antialiased(320, 240, level, |_, _| 0.0)
    }

    #[test]
    fn the_bounding_lines_of_a_bright_strip_meet_where_its_sides_do() {
        let mut d = PaperDetector::new(PaperParams::default(), 320, 240);
        let r = d.detect(&trapezoid(90.0, 240.0)).unwrap().unwrap();
        // the sides meet at (150 + 60 * 80 / (60 + 70), ...): lines through the true corners
        let truth_l = Line2::through(Point2::new(90.0, 200.0), Point2::new(150.0, 80.0)).unwrap();
        let truth_r = Line2::through(Point2::new(240.0, 200.0), Point2::new(170.0, 80.0)).unwrap();
        let vp = truth_l.intersect(&truth_r).unwrap();
        // within the stages' own resolution: the dilation widens the strip by a pixel, the
        // two-level image's Sobel edge is two pixels wide, the Hough's bins are 1 px and 1 deg
        assert!(
            (r.vanishing_point - vp).norm() < 6.0,
            "{} vs {vp}",
            r.vanishing_point
        );
        for (got, want) in [(&r.left_edge, &truth_l), (&r.right_edge, &truth_r)] {
            for v in [100.0, 150.0, 200.0] {
                let u_of = |l: &Line2| (l.rho - v * l.theta.sin()) / l.theta.cos();
                let (g, w) = (u_of(got), u_of(want));
                assert!((g - w).abs() < 3.5, "row {v}: u {g:.2} vs {w:.2}");
            }
        }
        // the threshold corners at the near end, on their lines
        for (p, u) in [(r.threshold_left, 90.0), (r.threshold_right, 240.0)] {
            assert!((p - Point2::new(u, 200.0)).norm() < 3.0, "corner {p}");
        }
    }

    #[test]
    fn a_frame_of_one_gray_has_no_runway() {
        let mut d = PaperDetector::new(PaperParams::default(), 320, 240);
        let flat = GrayImage::from_pixel(320, 240, image::Luma([90]));
        assert!(d.detect(&flat).unwrap().is_none());
    }
}
