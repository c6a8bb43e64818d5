//! Detectors for alight: the horizon (edge-Hough, prior + RANSAC + TLS, region statistics) and
//! its tracker; the runway (document 000's pipeline, and the default strip search with pose
//! refinement) and its tracker; the landing target (document 001's moments and vanishing points,
//! and the default outline, edge and pose fit). Each detector owns its scratch buffers, runs numbered stages, and returns
//! `Ok(None)` when there is nothing to find.
#![deny(missing_docs)]

#[cfg(test)]
mod antialiased;
pub mod approach;
pub mod horizon;
pub mod runway;
pub mod target;

/// The README's Rust example, compiled and run as a doctest so that it stays true.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeExample;

/// How a frame stands to the one before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frames {
    /// The next frame of a sequence: a detector may track from its last result.
    Sequence,
    /// A frame on its own: found from scratch.
    Independent,
}

impl Frames {
    /// A sequence when `track` (a command line's `--track`), else independent frames.
    pub fn tracked(track: bool) -> Self {
        if track {
            Frames::Sequence
        } else {
            Frames::Independent
        }
    }
}

/// What went wrong in a detector (bad parameters or buffers; "nothing found" is not an error).
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// A kernel refused its input.
    #[error("{stage}: {source}")]
    Kernel {
        /// The stage that failed.
        stage: &'static str,
        /// The kernel's error.
        source: alight_image::ImageError,
    },
    /// A detector that cannot be set up as asked.
    #[error("{reason}")]
    Target {
        /// Why.
        reason: &'static str,
    },
    /// A frame of another size than the detector was made for.
    #[error("frame is {width}x{height}, detector made for {expected_width}x{expected_height}")]
    FrameSize {
        /// Frame width, pixels.
        width: u32,
        /// Frame height, pixels.
        height: u32,
        /// Expected width, pixels.
        expected_width: u32,
        /// Expected height, pixels.
        expected_height: u32,
    },
}

impl DetectError {
    /// [`DetectError::FrameSize`] unless `frame` is `width` x `height`.
    pub fn check_size(
        frame: &alight_image::GrayImage,
        width: u32,
        height: u32,
    ) -> Result<(), DetectError> {
        if frame.dimensions() != (width, height) {
            return Err(DetectError::FrameSize {
                width: frame.width(),
                height: frame.height(),
                expected_width: width,
                expected_height: height,
            });
        }
        Ok(())
    }
}
