//! Test scenes drawn as a lens and sensor would: each pixel the mean of 4x4 samples.

/// The mean of `level(x, y)` over 4x4 points spread evenly over each pixel of a `w` x `h`
/// frame (pixel centres at integer coordinates), gray levels; `add(u, v)` is added before
/// rounding (noise).
pub fn antialiased(
    w: u32,
    h: u32,
    level: impl Fn(f64, f64) -> f64,
    mut add: impl FnMut(u32, u32) -> f64,
) -> alight_image::GrayImage {
    alight_image::GrayImage::from_fn(w, h, |u, v| {
        let mut sum = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                sum += level(
                    u as f64 - 0.375 + 0.25 * i as f64,
                    v as f64 - 0.375 + 0.25 * j as f64,
                );
            }
        }
        image::Luma([(sum / 16.0 + add(u, v)).round().clamp(0.0, 255.0) as u8])
    })
}
