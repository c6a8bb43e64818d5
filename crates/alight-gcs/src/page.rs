//! The page, embedded in the binary: nothing is fetched from elsewhere when it runs.

/// `index.html`.
pub const INDEX: &str = include_str!("../assets/index.html");
/// `gcs.js`: the drawing (camera view and overlay, instruments, plots) and the link to `/ws`.
pub const SCRIPT: &str = include_str!("../assets/gcs.js");
/// `gcs.css`.
pub const STYLE: &str = include_str!("../assets/gcs.css");
