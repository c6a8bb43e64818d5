//! The kernels of the benchmark table, each with the settings it is timed at, in one place for
//! the criterion benches and `alight bench` (and named as `tools/opencv_bench.py` names OpenCV's
//! same work): median 3x3 and 5x5; Gaussian sigma 1.5 (11 taps) to `u8`; derivative of Gaussian
//! along `v`, sigma 1.5, to `f32`; Sobel gx and gy to `i16`; Canny L1 50/150; Otsu's level and
//! its binary image; adaptive mean 11x11, C = 5; dilation by a 3x3 rectangle, erosion by a 5x5
//! cross; 8-connected components of the Otsu mask; its binary moments and Hu invariants; the
//! vertical line mask to `i16`; the standard Hough transform (1 px, 1 deg) with its peaks and the
//! probabilistic one (50 votes, 30 px, gap 5) on the Canny edges.

use crate::border::Border;
use crate::canny::{Canny, CannyParams};
use crate::components::{Components, Connectivity};
use crate::gaussian::{Axis, GaussianParams, Separable};
use crate::hough::{
    probabilistic_segments, HoughAccumulator, HoughParams, PeakParams, ProbabilisticParams,
};
use crate::line_masks::{line_response, LineMask};
use crate::median::median_filter;
use crate::moments::{Moments, Weights};
use crate::morphology::{Element, Morphology};
use crate::sobel::sobel;
use crate::threshold::{otsu_level, threshold_binary, AdaptiveMean};
use crate::{Gray16, GrayF32, GrayImage, ImageError};

/// A frame and what the kernels that do not read gray levels read instead, made once before
/// timing: the Otsu mask (components, moments) and the Canny edges (the Hough transforms).
pub struct Inputs {
    /// The gray frame.
    pub gray: GrayImage,
    /// The frame thresholded at its Otsu level (0 or 255).
    pub binary: GrayImage,
    /// The frame's Canny edges at the table's thresholds (0 or 255).
    pub edges: GrayImage,
}

impl Inputs {
    /// The inputs of every kernel for one frame.
    ///
    /// # Errors
    /// [`ImageError`] for an empty frame.
    pub fn of(gray: GrayImage) -> Result<Self, ImageError> {
        let (w, h) = gray.dimensions();
        let mut binary = GrayImage::new(w, h);
        threshold_binary(&gray, &mut binary, otsu_level(&gray)?, 255)?;
        let mut edges = GrayImage::new(w, h);
        Canny::new(w, h).detect(&gray, &mut edges, &CannyParams::default())?;
        Ok(Self {
            gray,
            binary,
            edges,
        })
    }
}

/// One kernel's work on a frame, with its buffers made for one frame size; returns a count from
/// its output (so that the work cannot be optimised away).
pub type Run = Box<dyn FnMut(&Inputs) -> Result<usize, ImageError> + Send>;

/// A kernel of the table: its name there and how to make its run for a `width` x `height` frame.
pub struct Kernel {
    /// The name in `docs/benchmarks.md` and `tools/opencv_bench.py` (`median5`, `canny`, ...).
    pub name: &'static str,
    /// Makes the run, its buffers allocated for frames of the given size (pixels).
    pub make: fn(u32, u32) -> Result<Run, ImageError>,
}

fn gaussian_params(radius_px: Option<usize>) -> GaussianParams {
    GaussianParams {
        sigma_px: 1.5,
        radius_px,
    }
}

fn median(k: u32, w: u32, h: u32) -> Run {
    let mut dst = GrayImage::new(w, h);
    Box::new(move |i| {
        median_filter(&i.gray, &mut dst, k)?;
        Ok(dst.as_raw()[0] as usize)
    })
}

fn morphology(dilate: bool, e: Element, w: u32, h: u32) -> Run {
    let (mut m, mut dst) = (Morphology::new(w, h), GrayImage::new(w, h));
    Box::new(move |i| {
        if dilate {
            m.dilate(&i.gray, &mut dst, e)?;
        } else {
            m.erode(&i.gray, &mut dst, e)?;
        }
        Ok(dst.as_raw()[0] as usize)
    })
}

/// The table's synthetic frame, as `tools/opencv_bench.py` makes it too: shading (a product of
/// sines and a ramp), a bright rectangle and a dark disc, and hashed noise of +-12 levels.
pub fn synthetic_frame(w: u32, h: u32) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let (fx, fy) = (x as f64, y as f64);
        let mut v = 90.0 + 40.0 * (fx / 23.0).sin() * (fy / 17.0).cos() + 0.1 * fx;
        if (w / 10..w * 35 / 100).contains(&x) && (h / 5..h * 7 / 10).contains(&y) {
            v = 220.0;
        }
        let (dx, dy) = (fx - w as f64 * 0.65, fy - h as f64 * 0.45);
        if dx * dx + dy * dy < (h as f64 * 0.2).powi(2) {
            v = 30.0;
        }
        let mut s = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        s ^= s >> 29;
        s = s.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v += ((s >> 40) % 25) as f64 - 12.0;
        image::Luma([v.clamp(0.0, 255.0) as u8])
    })
}

/// Every kernel of the table, in its order.
pub fn kernels() -> Vec<Kernel> {
    vec![
        Kernel {
            name: "adaptive_mean11",
            make: |w, h| {
                let (mut am, mut dst) = (AdaptiveMean::new(w, h), GrayImage::new(w, h));
                Ok(Box::new(move |i| {
                    am.apply(&i.gray, &mut dst, 11, 5.0, 255)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "canny",
            make: |w, h| {
                let (mut c, mut dst) = (Canny::new(w, h), GrayImage::new(w, h));
                let p = CannyParams::default();
                Ok(Box::new(move |i| {
                    c.detect(&i.gray, &mut dst, &p)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "components8",
            make: |_, _| {
                let mut c = Components::new();
                Ok(Box::new(move |i| {
                    Ok(c.label(&i.binary, Connectivity::Eight).len())
                }))
            },
        },
        Kernel {
            name: "dilate_rect3",
            make: |w, h| {
                let e = Element::Rect {
                    width: 3,
                    height: 3,
                };
                Ok(morphology(true, e, w, h))
            },
        },
        Kernel {
            name: "dog_v_s1.5",
            make: |w, h| {
                let mut dog = Separable::gaussian_derivative(&gaussian_params(None), Axis::V)?;
                let mut dst = GrayF32::new(w, h);
                Ok(Box::new(move |i| {
                    dog.apply_f32(&i.gray, &mut dst)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "erode_cross5",
            make: |w, h| {
                let e = Element::Cross {
                    width: 5,
                    height: 5,
                };
                Ok(morphology(false, e, w, h))
            },
        },
        Kernel {
            name: "gaussian_s1.5",
            make: |w, h| {
                let mut g = Separable::gaussian(&gaussian_params(Some(5)))?;
                let mut dst = GrayImage::new(w, h);
                Ok(Box::new(move |i| {
                    g.apply_u8(&i.gray, &mut dst)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "hough_probabilistic",
            make: |_, _| {
                let p = ProbabilisticParams {
                    hough: HoughParams::default(),
                    min_votes: 50,
                    min_length_px: 30.0,
                    max_gap_px: 5.0,
                    seed: 1,
                };
                Ok(Box::new(move |i| {
                    Ok(probabilistic_segments(&i.edges, &p)?.len())
                }))
            },
        },
        Kernel {
            name: "hough_standard",
            make: |w, h| {
                let mut acc = HoughAccumulator::new(HoughParams::default(), w, h)?;
                let p = PeakParams::default();
                Ok(Box::new(move |i| {
                    acc.clear();
                    acc.accumulate(&i.edges)?;
                    Ok(acc.peaks(&p).len())
                }))
            },
        },
        Kernel {
            name: "line_mask_vertical",
            make: |w, h| {
                let mut dst = Gray16::new(w, h);
                Ok(Box::new(move |i| {
                    line_response(&i.gray, &mut dst, LineMask::Vertical)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "median3",
            make: |w, h| Ok(median(3, w, h)),
        },
        Kernel {
            name: "median5",
            make: |w, h| Ok(median(5, w, h)),
        },
        Kernel {
            name: "moments_binary",
            make: |_, _| {
                Ok(Box::new(|i| {
                    Ok(Moments::of_image(&i.binary, Weights::Binary).hu()[0].is_finite() as usize)
                }))
            },
        },
        Kernel {
            name: "otsu",
            make: |w, h| {
                let mut dst = GrayImage::new(w, h);
                Ok(Box::new(move |i| {
                    threshold_binary(&i.gray, &mut dst, otsu_level(&i.gray)?, 255)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
        Kernel {
            name: "sobel",
            make: |w, h| {
                let (mut gx, mut gy) = (Gray16::new(w, h), Gray16::new(w, h));
                Ok(Box::new(move |i| {
                    sobel(&i.gray, &mut gx, &mut gy, Border::Reflect101)?;
                    Ok((gx.as_raw()[0] ^ gy.as_raw()[0]) as usize)
                }))
            },
        },
        Kernel {
            name: "threshold",
            make: |w, h| {
                let mut dst = GrayImage::new(w, h);
                Ok(Box::new(move |i| {
                    threshold_binary(&i.gray, &mut dst, 128, 255)?;
                    Ok(dst.as_raw()[0] as usize)
                }))
            },
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel of the table is listed once, by its table name, and runs on a frame of the
    /// size it was made for.
    #[test]
    fn every_kernel_runs_on_its_frame_size() {
        let gray = GrayImage::from_fn(64, 48, |x, y| image::Luma([((x * 7 + y * 13) % 251) as u8]));
        let inputs = Inputs::of(gray).unwrap();
        let names: Vec<_> = kernels().iter().map(|k| k.name).collect();
        assert_eq!(names.len(), 16);
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(
            sorted, names,
            "names sorted and unique, as the table lists them"
        );
        for k in kernels() {
            let mut run = (k.make)(64, 48).unwrap();
            run(&inputs).unwrap_or_else(|e| panic!("{}: {e}", k.name));
        }
    }
}
