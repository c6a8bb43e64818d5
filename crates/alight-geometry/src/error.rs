//! The error type of the geometry crate.

/// What went wrong in geometry: mostly a camera description that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    /// A camera file's text is not valid TOML or has unknown or missing keys.
    #[error("camera file: {reason}")]
    CameraSyntax {
        /// The parser's message.
        reason: String,
    },
    /// A camera parameter outside its valid range.
    #[error("camera parameter {name} = {value}: {reason}")]
    CameraValue {
        /// Parameter name as in the file.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why it cannot be used.
        reason: &'static str,
    },
    /// A marker file that cannot be used (syntax, missing keys, or a polygon that is not simple).
    #[error("marker file: {reason}")]
    Marker {
        /// What is wrong.
        reason: String,
    },
    /// Too few or degenerate inputs for a fit.
    #[error("degenerate input: {reason}")]
    Degenerate {
        /// What was missing.
        reason: &'static str,
    },
}
