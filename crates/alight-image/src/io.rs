//! Image files: PNG, JPEG and PGM/PPM in, PNG out.
//!
//! Colour is converted to gray once, here, with the ITU-R BT.601 weights (0.299, 0.587, 0.114) in
//! OpenCV 5's 15-bit fixed point (`Y = (9798 R + 19235 G + 3735 B + 16384) >> 15`), so a gray frame
//! is bit-identical to `cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)` on the same decoded pixels (checked
//! over all 2^24 colours against OpenCV 5.1; OpenCV 4 used 14 bits and differs in 0.3% of colours
//! by one level). Alpha is dropped.
//! 16-bit files are refused rather than silently rescaled.

use crate::{GrayImage, ImageError};
use image::{DynamicImage, ImageReader, RgbImage};
use std::path::Path;

/// BT.601 luma of one RGB pixel, exactly as OpenCV's `cvtColor` computes it for 8-bit input.
#[inline]
pub fn luma_bt601(r: u8, g: u8, b: u8) -> u8 {
    ((9798 * r as u32 + 19235 * g as u32 + 3735 * b as u32 + (1 << 14)) >> 15) as u8
}

/// Converts an RGB image to gray into a caller-owned buffer (BT.601, see the module doc).
///
/// # Errors
/// [`ImageError::SizeMismatch`] when `dst` is not the size of `src`.
pub fn rgb_to_gray(src: &RgbImage, dst: &mut GrayImage) -> Result<(), ImageError> {
    crate::check_same_size(src, dst, "gray output")?;
    for (d, s) in dst.as_mut().iter_mut().zip(src.as_raw().chunks_exact(3)) {
        *d = luma_bt601(s[0], s[1], s[2]);
    }
    Ok(())
}

/// Chroma of an RGB image into a caller-owned buffer: `max(R, G, B) - min(R, G, B)`, the
/// colour's distance from the grey axis (HSV's chroma), 0-255. Pavement (asphalt, concrete) is
/// near grey whatever its brightness; vegetation and soil are not.
///
/// # Errors
/// [`ImageError::SizeMismatch`] when `dst` is not the size of `src`.
pub fn rgb_to_chroma(src: &RgbImage, dst: &mut GrayImage) -> Result<(), ImageError> {
    crate::check_same_size(src, dst, "chroma output")?;
    for (d, s) in dst.as_mut().iter_mut().zip(src.as_raw().chunks_exact(3)) {
        *d = s[0].max(s[1]).max(s[2]) - s[0].min(s[1]).min(s[2]);
    }
    Ok(())
}

/// Converts a decoded image of any 8-bit layout to gray.
///
/// # Errors
/// [`ImageError::Read`] naming `name` for 16-bit or float images, and for 0xN images.
pub fn to_gray(img: DynamicImage, name: &str) -> Result<GrayImage, ImageError> {
    let read_err = |reason: String| ImageError::Read {
        path: name.to_string(),
        reason,
    };
    if img.width() == 0 || img.height() == 0 {
        return Err(read_err(format!(
            "empty image ({}x{})",
            img.width(),
            img.height()
        )));
    }
    match img {
        DynamicImage::ImageLuma8(g) => Ok(g),
        DynamicImage::ImageLumaA8(g) => Ok(GrayImage::from_fn(g.width(), g.height(), |x, y| {
            image::Luma([g.get_pixel(x, y)[0]])
        })),
        DynamicImage::ImageRgb8(rgb) => {
            let mut out = GrayImage::new(rgb.width(), rgb.height());
            rgb_to_gray(&rgb, &mut out)?;
            Ok(out)
        }
        DynamicImage::ImageRgba8(rgba) => {
            let mut out = GrayImage::new(rgba.width(), rgba.height());
            for (d, s) in out.as_mut().iter_mut().zip(rgba.as_raw().chunks_exact(4)) {
                *d = luma_bt601(s[0], s[1], s[2]);
            }
            Ok(out)
        }
        other => Err(read_err(format!(
            "unsupported pixel layout {:?}: alight reads 8-bit gray or RGB",
            other.color()
        ))),
    }
}

fn decode(path: &Path) -> Result<DynamicImage, ImageError> {
    let name = path.display().to_string();
    let read_err = |reason: String| ImageError::Read {
        path: name.clone(),
        reason,
    };
    let reader = ImageReader::open(path)
        .map_err(|e| read_err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| read_err(e.to_string()))?;
    if reader.format().is_none() {
        return Err(read_err("not a PNG, JPEG or PGM/PPM image".to_string()));
    }
    reader.decode().map_err(|e| read_err(e.to_string()))
}

/// The file name endings this module reads (case aside): PNG, JPEG and the portable any-maps.
pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "pgm", "ppm", "pnm"];

/// The image files directly in folder `dir` (by [`IMAGE_EXTENSIONS`]; subfolders and other files
/// are passed over), sorted by name: a folder of frames in its sequence's order.
///
/// # Errors
/// [`ImageError::Read`] naming the folder when it cannot be listed or holds no image file.
pub fn images_in(dir: &Path) -> Result<Vec<std::path::PathBuf>, ImageError> {
    let fail = |reason: String| ImageError::Read {
        path: dir.display().to_string(),
        reason,
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| fail(e.to_string()))? {
        let path = entry.map_err(|e| fail(e.to_string()))?.path();
        let image = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
        if image && path.is_file() {
            paths.push(path);
        }
    }
    if paths.is_empty() {
        return Err(fail(format!(
            "no image files ({}) in the folder",
            IMAGE_EXTENSIONS.join(", ")
        )));
    }
    paths.sort();
    Ok(paths)
}

/// Reads a PNG, JPEG or PGM/PPM file as an 8-bit gray frame.
///
/// # Errors
/// [`ImageError::Read`] naming the file when it cannot be opened, is not an image, is truncated or
/// corrupt, is empty, or is not 8-bit.
pub fn read_gray(path: &Path) -> Result<GrayImage, ImageError> {
    to_gray(decode(path)?, &path.display().to_string())
}

/// Reads an image file as an 8-bit gray frame and, when the file has colour, its RGB pixels
/// (detectors that read colour: the runway's pavement by its chroma).
///
/// # Errors
/// As [`read_gray`].
pub fn read_frame(path: &Path) -> Result<(GrayImage, Option<RgbImage>), ImageError> {
    let img = decode(path)?;
    let colour = match &img {
        DynamicImage::ImageRgb8(rgb) => Some(rgb.clone()),
        DynamicImage::ImageRgba8(_) => Some(img.to_rgb8()),
        _ => None,
    };
    Ok((to_gray(img, &path.display().to_string())?, colour))
}

/// Reads an image file as 8-bit RGB (gray files are expanded), for overlays drawn in colour.
///
/// # Errors
/// As [`read_gray`].
pub fn read_rgb(path: &Path) -> Result<RgbImage, ImageError> {
    let name = path.display().to_string();
    let img = ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| ImageError::Read {
            path: name.clone(),
            reason: e.to_string(),
        })?
        .decode()
        .map_err(|e| ImageError::Read {
            path: name.clone(),
            reason: e.to_string(),
        })?;
    Ok(img.to_rgb8())
}

/// Writes a gray or RGB image as PNG.
///
/// # Errors
/// [`ImageError::Write`] naming the file when it cannot be written.
pub fn write_png<I: Into<DynamicImage>>(img: I, path: &Path) -> Result<(), ImageError> {
    let img: DynamicImage = img.into();
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| ImageError::Write {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chroma_is_the_distance_from_the_grey_axis() {
        // greys of any brightness are 0; a colour's chroma is its largest channel less its
        // smallest, whichever they are
        let px = [
            ([0u8, 0, 0], 0u8),
            ([128, 128, 128], 0),
            ([255, 255, 255], 0),
            ([200, 100, 50], 150),
            ([50, 100, 200], 150),
            ([90, 110, 40], 70),
            ([255, 0, 255], 255),
        ];
        let src = RgbImage::from_fn(px.len() as u32, 1, |x, _| image::Rgb(px[x as usize].0));
        let mut dst = GrayImage::new(px.len() as u32, 1);
        rgb_to_chroma(&src, &mut dst).unwrap();
        for (i, (_, c)) in px.iter().enumerate() {
            assert_eq!(dst.get_pixel(i as u32, 0)[0], *c, "{:?}", px[i].0);
        }
        assert!(rgb_to_chroma(&src, &mut GrayImage::new(1, 1)).is_err());
    }

    #[test]
    fn bt601_fixed_point_matches_float_weights() {
        // OpenCV's fixed point rounds 0.299 R + 0.587 G + 0.114 B; check it stays within half a level.
        for &(r, g, b) in &[
            (255u8, 0u8, 0u8),
            (0, 255, 0),
            (0, 0, 255),
            (255, 255, 255),
            (12, 200, 77),
        ] {
            let f = 0.299 * r as f64 + 0.587 * g as f64 + 0.114 * b as f64;
            let y = luma_bt601(r, g, b) as f64;
            assert!((y - f).abs() <= 0.51, "{r},{g},{b}: {y} vs {f}");
        }
        assert_eq!(luma_bt601(255, 255, 255), 255);
        assert_eq!(luma_bt601(0, 0, 0), 0);
    }

    #[test]
    fn corrupt_and_missing_files_name_the_input() {
        let dir = std::env::temp_dir().join(format!("alight-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("corrupt.png");
        std::fs::write(&bad, b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
        let err = read_gray(&bad).unwrap_err().to_string();
        assert!(err.contains("corrupt.png"), "{err}");
        let missing = dir.join("missing.png");
        let err = read_gray(&missing).unwrap_err().to_string();
        assert!(err.contains("missing.png"), "{err}");
        let text = dir.join("notes.png");
        std::fs::write(&text, b"hello").unwrap();
        assert!(read_gray(&text).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn truncated_png_is_an_error() {
        let dir = std::env::temp_dir().join(format!("alight-io-trunc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = GrayImage::from_fn(64, 48, |x, y| image::Luma([(x * 3 + y) as u8]));
        let full = dir.join("full.png");
        write_png(img.clone(), &full).unwrap();
        assert_eq!(read_gray(&full).unwrap(), img);
        let bytes = std::fs::read(&full).unwrap();
        let cut = dir.join("cut.png");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let err = read_gray(&cut).unwrap_err().to_string();
        assert!(err.contains("cut.png"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_folders_images_come_in_name_order_and_nothing_else_does() {
        let dir = std::env::temp_dir().join(format!("alight-io-dir-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("more.png")).unwrap();
        for name in ["b.png", "a.JPG", "c.pgm", "notes.txt", "d"] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let names: Vec<String> = images_in(&dir)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.JPG", "b.png", "c.pgm"]);
        let empty = dir.join("more.png");
        let err = images_in(&empty).unwrap_err().to_string();
        assert!(
            err.contains("more.png") && err.contains("no image"),
            "{err}"
        );
        let err = images_in(&dir.join("missing")).unwrap_err().to_string();
        assert!(err.contains("missing"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
