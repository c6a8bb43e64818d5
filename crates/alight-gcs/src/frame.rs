//! A camera frame as the page receives it: gray JPEG, which a browser decodes natively.

use crate::GcsError;
use alight_image::GrayImage;

/// JPEG quality of the frames sent: the overlay carries the detections, the image only needs
/// to be read by eye.
pub const QUALITY: u8 = 80;

/// `frame` as a gray JPEG at [`QUALITY`].
///
/// # Errors
/// [`GcsError::Encode`] when the encoder refuses it (an empty frame).
pub fn jpeg(frame: &GrayImage) -> Result<Vec<u8>, GcsError> {
    let mut out = Vec::with_capacity(frame.as_raw().len() / 4);
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, QUALITY)
        .encode_image(frame)
        .map_err(|e| GcsError::Encode {
            width: frame.width(),
            height: frame.height(),
            reason: e.to_string(),
        })?;
    Ok(out)
}
