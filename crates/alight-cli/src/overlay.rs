//! Drawing truth and detections over frames, in place, for people to look at.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_cross_mut, draw_hollow_circle_mut, draw_line_segment_mut};

/// Colours used across overlays.
pub const GREEN: Rgb<u8> = Rgb([40, 220, 60]);
/// Second colour.
pub const RED: Rgb<u8> = Rgb([235, 50, 40]);
/// Third colour.
pub const YELLOW: Rgb<u8> = Rgb([250, 210, 30]);
/// Fourth colour.
pub const CYAN: Rgb<u8> = Rgb([30, 200, 230]);

/// A gray frame as RGB, to draw on.
pub fn to_rgb(gray: &image::GrayImage) -> RgbImage {
    RgbImage::from_fn(gray.width(), gray.height(), |x, y| {
        let v = gray.get_pixel(x, y)[0];
        Rgb([v, v, v])
    })
}

/// A segment, two pixels wide.
pub fn segment(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: Rgb<u8>) {
    if !(a.iter().chain(&b).all(|v| v.is_finite())) {
        return;
    }
    for (dx, dy) in [(0.0, 0.0), (0.5, 0.5)] {
        draw_line_segment_mut(
            img,
            ((a[0] + dx) as f32, (a[1] + dy) as f32),
            ((b[0] + dx) as f32, (b[1] + dy) as f32),
            c,
        );
    }
}

/// A closed polygon.
pub fn polygon(img: &mut RgbImage, pts: &[[f64; 2]], c: Rgb<u8>) {
    for i in 0..pts.len() {
        segment(img, pts[i], pts[(i + 1) % pts.len()], c);
    }
}

/// A small marker at a point.
pub fn point(img: &mut RgbImage, p: [f64; 2], c: Rgb<u8>) {
    if p[0].is_finite() && p[1].is_finite() && p[0].abs() < 1e6 && p[1].abs() < 1e6 {
        draw_cross_mut(img, c, p[0].round() as i32, p[1].round() as i32);
        draw_hollow_circle_mut(img, (p[0].round() as i32, p[1].round() as i32), 4, c);
    }
}

/// A 3x3 dot.
pub fn dot(img: &mut RgbImage, p: [f64; 2], c: Rgb<u8>) {
    let (x, y) = (p[0].round() as i64, p[1].round() as i64);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (u, v) = (x + dx, y + dy);
            if u >= 0 && v >= 0 && (u as u32) < img.width() && (v as u32) < img.height() {
                img.put_pixel(u as u32, v as u32, c);
            }
        }
    }
}

/// Writes an overlay of the frame named `frame` into `dir` as PNG (the frame's name with a
/// `.png` extension).
///
/// # Errors
/// A one-line error naming the file when it cannot be written.
pub fn save(img: &RgbImage, dir: &std::path::Path, frame: &str) -> anyhow::Result<()> {
    use anyhow::Context;
    let name = std::path::Path::new(frame).with_extension("png");
    img.save(dir.join(&name))
        .with_context(|| format!("{}: cannot write overlay", name.display()))
}

/// Creates the `--overlay` folder when one is given.
///
/// # Errors
/// A one-line error naming the folder when it cannot be created.
pub fn create_dir(dir: &Option<std::path::PathBuf>) -> anyhow::Result<()> {
    use anyhow::Context;
    if let Some(d) = dir {
        std::fs::create_dir_all(d)
            .with_context(|| format!("{}: cannot create overlay folder", d.display()))?;
    }
    Ok(())
}
