//! Rendering: one ray per sub-sample through the camera model, box-filtered over the pixel.
//!
//! Each pixel is the mean of `S x S` rays inside it (pixel `(u, v)` spans
//! `[u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]`, OpenCV's centre convention), through the lens
//! distortion when the camera has one. The rays sit on an "N-rooks" grid: cell `(i, j)` of the
//! `S x S` grid is sampled at `((i + (j + 0.5) / S) / S, (j + (i + 0.5) / S) / S)`, so all `S^2`
//! rays have distinct `u` and distinct `v` offsets. An edge between two flat regions is therefore
//! rendered as its area coverage to `1/S^2` even when it is axis-aligned (a regular grid would
//! quantise a horizontal horizon to `1/S`), which is what lets tests locate edges sub-pixel.

use crate::world::World;
use crate::SimError;
use alight_geometry::Camera;
use alight_image::GrayF32;
use nalgebra::{Point2, Rotation3, Vector3};
use rayon::prelude::*;

/// Where the camera is and where it looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    /// Camera centre in the world (NED), metres.
    pub position_m: Vector3<f64>,
    /// Orientation, `p_world = world_from_cam * p_cam`.
    pub world_from_cam: Rotation3<f64>,
}

impl CameraPose {
    /// A world point in camera coordinates, metres.
    pub fn to_cam(&self, p_world: &Vector3<f64>) -> Vector3<f64> {
        self.world_from_cam.inverse() * (p_world - self.position_m)
    }

    /// Pixel of a world point, if in front of the camera.
    pub fn project(&self, camera: &Camera, p_world: &Vector3<f64>) -> Option<Point2<f64>> {
        camera.project(&self.to_cam(p_world))
    }
}

/// Rendering quality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderParams {
    /// Sub-samples per pixel side (the pixel gets `S x S` rays), 1..=8.
    pub supersample: u32,
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams { supersample: 4 }
    }
}

/// Renders the radiance (0..1, not clamped) of `world` seen by `camera` at `pose` into `out`.
///
/// # Errors
/// [`SimError::Invalid`] when `out` is not the camera's size or the supersampling is out of range.
pub fn render_radiance(
    world: &World,
    camera: &Camera,
    pose: &CameraPose,
    p: &RenderParams,
    out: &mut GrayF32,
) -> Result<(), SimError> {
    if out.dimensions() != (camera.width, camera.height) {
        return Err(SimError::Invalid {
            reason: format!(
                "render buffer {}x{} does not match the camera {}x{}",
                out.width(),
                out.height(),
                camera.width,
                camera.height
            ),
        });
    }
    if !(1..=8).contains(&p.supersample) {
        return Err(SimError::Invalid {
            reason: format!("supersample {} must be 1..8", p.supersample),
        });
    }
    let s = p.supersample as usize;
    let w = camera.width as usize;
    let pixel_angle = 1.0 / (camera.fx.min(camera.fy) * s as f64);
    let sf = s as f64;
    let offsets: Vec<(f64, f64)> = (0..s * s)
        .map(|k| {
            let (i, j) = ((k % s) as f64, (k / s) as f64);
            (
                (i + (j + 0.5) / sf) / sf - 0.5,
                (j + (i + 0.5) / sf) / sf - 0.5,
            )
        })
        .collect();
    let norm = 1.0 / (s * s) as f32;
    let origin = pose.position_m;
    let rot = pose.world_from_cam;
    out.as_mut()
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, row)| {
            for (u, px) in row.iter_mut().enumerate() {
                let mut acc = 0.0f32;
                for (du, dv) in &offsets {
                    let pix = Point2::new(u as f64 + du, v as f64 + dv);
                    if let Some(n) = camera.normalised(&pix) {
                        let dir = (rot * Vector3::new(n.x, n.y, 1.0)).normalize();
                        acc += world.radiance(&origin, &dir, pixel_angle);
                    }
                }
                *px = acc * norm;
            }
        });
    Ok(())
}
