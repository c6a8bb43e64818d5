//! Frame types, frame I/O and pixel kernels for alight.
//!
//! Pixels are 8-bit gray ([`GrayImage`]); colour is converted once, at the edge, with the ITU-R BT.601
//! weights in the same fixed-point form as OpenCV's `cvtColor(.., COLOR_RGB2GRAY)`. Gradients are
//! `i16` ([`Gray16`]) and smooth responses `f32` ([`GrayF32`]).
//!
//! Every kernel writes into a buffer the caller owns and checks sizes first, so a video loop
//! allocates nothing per frame; kernels that need scratch memory are structs that own it
//! ([`median::MedianFilter`], [`canny::Canny`], [`morphology::Morphology`] ...), with a free
//! function beside them that allocates, for one-off use.
//! Each module's doc says its border handling and what reference it matches.
#![deny(missing_docs)]

pub mod border;
pub mod canny;
pub mod components;
pub mod error;
pub mod gaussian;
pub mod hough;
pub mod io;
pub mod line_masks;
pub mod median;
#[cfg(test)]
mod median_inputs;
pub mod moments;
pub mod morphology;
pub mod sobel;
pub mod suite;
pub mod threshold;
pub mod y4m;

pub use error::ImageError;

/// 8-bit single-channel image, row-major, `u` to the right and `v` down.
pub type GrayImage = image::GrayImage;
/// Signed 16-bit single-channel image (gradients, filter responses).
pub type Gray16 = image::ImageBuffer<image::Luma<i16>, Vec<i16>>;
/// 32-bit float single-channel image (smoothed values, derivative-of-Gaussian responses).
pub type GrayF32 = image::ImageBuffer<image::Luma<f32>, Vec<f32>>;

/// Checks that `dst` has the size of `src`.
///
/// # Errors
/// [`ImageError::SizeMismatch`] naming `what` when the sizes differ.
pub fn check_same_size<P: image::Pixel, Q: image::Pixel>(
    src: &image::ImageBuffer<P, Vec<P::Subpixel>>,
    dst: &image::ImageBuffer<Q, Vec<Q::Subpixel>>,
    what: &'static str,
) -> Result<(), ImageError> {
    if src.dimensions() != dst.dimensions() {
        return Err(ImageError::SizeMismatch {
            what,
            expected_width: src.width(),
            expected_height: src.height(),
            width: dst.width(),
            height: dst.height(),
        });
    }
    Ok(())
}

/// Checks that an image has at least one pixel.
///
/// # Errors
/// [`ImageError::Empty`] for a 0xN or Nx0 image.
pub fn check_not_empty<P: image::Pixel>(
    img: &image::ImageBuffer<P, Vec<P::Subpixel>>,
) -> Result<(), ImageError> {
    if img.width() == 0 || img.height() == 0 {
        return Err(ImageError::Empty {
            width: img.width(),
            height: img.height(),
        });
    }
    Ok(())
}
