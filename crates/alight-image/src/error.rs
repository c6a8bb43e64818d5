//! The error type of the image crate.

/// What went wrong in a kernel or in frame I/O.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// An output or auxiliary buffer does not have the size the kernel needs.
    #[error(
        "size mismatch: {what} is {width}x{height}, expected {expected_width}x{expected_height}"
    )]
    SizeMismatch {
        /// Which buffer.
        what: &'static str,
        /// Width it should have, pixels.
        expected_width: u32,
        /// Height it should have, pixels.
        expected_height: u32,
        /// Width it has, pixels.
        width: u32,
        /// Height it has, pixels.
        height: u32,
    },
    /// A 0xN or Nx0 image where the operation needs pixels.
    #[error("empty image ({width}x{height})")]
    Empty {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// A parameter outside its valid range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A file that could not be read or decoded.
    #[error("{path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// What failed.
        reason: String,
    },
    /// A frame of a stream that could not be read.
    #[error("{source_name}: frame {frame}: {reason}")]
    Stream {
        /// The stream (`-` for standard input).
        source_name: String,
        /// Zero-based index of the frame that failed.
        frame: usize,
        /// What failed.
        reason: String,
    },
    /// A file or stream that could not be written.
    #[error("{path}: {reason}")]
    Write {
        /// The file or stream.
        path: String,
        /// What failed.
        reason: String,
    },
}

pub(crate) fn invalid(name: &'static str, reason: impl Into<String>) -> ImageError {
    ImageError::InvalidParameter {
        name,
        reason: reason.into(),
    }
}
