//! alight's ground station: document 000's "Autopilot GUI" as a page served by alight itself.
//! A flight (a simulation or a live run) publishes telemetry ticks, camera frames with what the
//! detectors found and events to a [`Station`]; a [`Server`] serves the embedded page and
//! streams them to every browser over a WebSocket, and brings the operator's controls (engage,
//! go around, abort) back to the flight, which takes them at its next control tick. A recorded
//! flight is replayed through the same page with a time slider.
//!
//! - [`station`]: what is published and what comes back;
//! - [`server`]: HTTP and WebSocket, tokens, loopback by default;
//! - [`overlay`]: detections as drawn over the camera view;
//! - [`frame`]: a camera frame as the page receives it (JPEG);
//! - [`report`]: a flight's `report.html`, the same page replaying the flight from inline data;
//! - [`relay`]: another process's station served again, its controls sent back.
#![deny(missing_docs)]

pub mod frame;
pub mod overlay;
pub mod pace;
mod page;
pub mod relay;
pub mod report;
pub mod server;
pub mod station;

pub use server::Server;
pub use station::{Control, ControlRequest, FrameHeader, Recording, Station, StationStats};

use std::net::SocketAddr;

/// What can go wrong serving the station.
#[derive(Debug, thiserror::Error)]
pub enum GcsError {
    /// An address other than loopback without a token.
    #[error("{addr}: serving beyond this machine needs --token")]
    TokenNeeded {
        /// The address asked for.
        addr: SocketAddr,
    },
    /// The address cannot be bound.
    #[error("{addr}: cannot listen: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// A token with characters a URL would have to escape.
    #[error("token: use letters, digits and -._~ only")]
    BadToken,
    /// A frame that cannot be encoded.
    #[error("cannot encode a {width}x{height} frame: {reason}")]
    Encode {
        /// Its width, pixels.
        width: u32,
        /// Its height, pixels.
        height: u32,
        /// Why.
        reason: String,
    },
    /// A flight's station that cannot be attached to, or was lost.
    #[error("{url}: {reason}")]
    Attach {
        /// The station's address as given.
        url: String,
        /// Why.
        reason: String,
    },
    /// The server's runtime.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Checks a token: letters, digits and `-._~` (it travels in URLs as it is).
///
/// # Errors
/// [`GcsError::BadToken`] otherwise, or when empty.
pub fn check_token(token: &str) -> Result<(), GcsError> {
    let ok = !token.is_empty()
        && token
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-._~".contains(&b));
    if ok {
        Ok(())
    } else {
        Err(GcsError::BadToken)
    }
}
