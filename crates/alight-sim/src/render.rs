//! Rendering: one ray per sub-sample through the camera model, box-filtered over the pixel.
//!
//! Each pixel is the mean of `S x S` rays inside it (pixel `(u, v)` spans
//! `[u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]`, OpenCV's centre convention), through the lens
//! distortion when the camera has one. The rays sit on an "N-rooks" grid: cell `(i, j)` of the
//! `S x S` grid is sampled at `((i + (j + 0.5) / S) / S, (j + (i + 0.5) / S) / S)`, so all `S^2`
//! rays have distinct `u` and distinct `v` offsets. An edge between two flat regions is therefore
//! rendered as its area coverage to `1/S^2` even when it is axis-aligned (a regular grid would
//! quantise a horizontal horizon to `1/S`), which is what lets tests locate edges sub-pixel.

use crate::noise::Lattice;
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

/// The unit rays (camera frame) of every sub-sample of every pixel of a camera, row by row:
/// what a renderer of many frames through one camera computes once (the closed loop renders
/// hundreds; inverting the lens distortion per ray was a twentieth of a frame).
#[derive(Clone, Debug)]
pub struct Rays {
    width: u32,
    height: u32,
    /// Sub-samples per pixel.
    samples: usize,
    /// Angular size of one sub-sample, radians.
    pixel_angle: f64,
    /// `samples` rays per pixel; `None` where the lens model has no ray.
    dirs: Vec<Option<Vector3<f64>>>,
}

impl Rays {
    /// Width and height of the image, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The rays of `camera` at quality `p`.
    ///
    /// # Errors
    /// [`SimError::Invalid`] when the supersampling is out of range.
    pub fn new(camera: &Camera, p: &RenderParams) -> Result<Rays, SimError> {
        if !(1..=8).contains(&p.supersample) {
            return Err(SimError::Invalid {
                reason: format!("supersample {} must be 1..8", p.supersample),
            });
        }
        Ok(Rays::sampled(camera, p.supersample as usize))
    }

    /// The rays of `camera`, one through each pixel's centre (the closed loop's quality).
    pub fn one_per_pixel(camera: &Camera) -> Rays {
        Rays::sampled(camera, 1)
    }

    /// `s x s` rays a pixel on the N-rooks grid of the module's doc.
    fn sampled(camera: &Camera, s: usize) -> Rays {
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
        let mut dirs = Vec::with_capacity(camera.width as usize * camera.height as usize * s * s);
        for v in 0..camera.height {
            for u in 0..camera.width {
                for (du, dv) in &offsets {
                    let pix = Point2::new(u as f64 + du, v as f64 + dv);
                    dirs.push(
                        camera
                            .normalised(&pix)
                            .map(|n| Vector3::new(n.x, n.y, 1.0).normalize()),
                    );
                }
            }
        }
        Rays {
            width: camera.width,
            height: camera.height,
            samples: s * s,
            pixel_angle: 1.0 / (camera.fx.min(camera.fy) * sf),
            dirs,
        }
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
    render_rays(world, &Rays::new(camera, p)?, pose, out)
}

/// [`render_radiance`] through a camera's precomputed `rays`.
///
/// # Errors
/// [`SimError::Invalid`] when `out` is not the rays' image size.
pub fn render_rays(
    world: &World,
    rays: &Rays,
    pose: &CameraPose,
    out: &mut GrayF32,
) -> Result<(), SimError> {
    render_rays_rows(world, rays, pose, 0..rays.height, out)
}

/// [`render_rays`] for the rows `rows` of `out` only (cut at the image's height); the other rows
/// are left as they are. Each pixel's radiance depends on its rays alone, so these rows are those
/// of a whole render bit for bit.
///
/// # Errors
/// [`SimError::Invalid`] when `out` is not the rays' image size.
pub fn render_rays_rows(
    world: &World,
    rays: &Rays,
    pose: &CameraPose,
    rows: std::ops::Range<u32>,
    out: &mut GrayF32,
) -> Result<(), SimError> {
    if out.dimensions() != (rays.width, rays.height) {
        return Err(SimError::Invalid {
            reason: format!(
                "render buffer {}x{} does not match the camera {}x{}",
                out.width(),
                out.height(),
                rays.width,
                rays.height
            ),
        });
    }
    let w = rays.width as usize;
    let n = rays.samples;
    let norm = 1.0 / n as f32;
    let rot = pose.world_from_cam;
    let eye = world.eye(&pose.position_m);
    let (a, b) = (
        rows.start.min(rays.height) as usize,
        rows.end.min(rays.height) as usize,
    );
    if a >= b {
        return Ok(());
    }
    out.as_mut()[a * w..b * w]
        .par_chunks_mut(w)
        .zip(rays.dirs[a * w * n..b * w * n].par_chunks(w * n))
        .for_each(|(row, dirs)| {
            let mut lattice = Lattice::default();
            for (px, pixel) in row.iter_mut().zip(dirs.chunks(n)) {
                let mut acc = 0.0f32;
                for d in pixel.iter().flatten() {
                    acc += world.radiance_from(&eye, &(rot * d), rays.pixel_angle, &mut lattice);
                }
                *px = acc * norm;
            }
        });
    Ok(())
}
