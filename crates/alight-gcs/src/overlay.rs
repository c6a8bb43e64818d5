//! What the detectors found on a frame, as the page draws it over the camera view: segments
//! clipped to the frame, polygons and points, in pixels (origin at the centre of the top-left pixel, u
//! right, v down, as CONVENTIONS.md has the image frame).

use alight_detect::horizon::Horizon;
use alight_detect::runway::Runway;
use alight_detect::target::Target;
use alight_geometry::line::Line2;
use alight_geometry::runway::Corner;
use alight_geometry::Camera;
use nalgebra::Vector3;
use serde::Serialize;

/// A segment, pixels: `[[u0, v0], [u1, v1]]`.
pub type Segment = [[f64; 2]; 2];

/// The horizon as drawn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HorizonOverlay {
    /// The line across the frame.
    pub line: Segment,
    /// The points its fit used, pixels (at most [`MAX_INLIERS`], evenly taken).
    pub inliers: Vec<[f32; 2]>,
    /// Its detector's confidence in [0, 1].
    pub confidence: f64,
}

/// The runway as drawn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunwayOverlay {
    /// Its left and right edges across the frame.
    pub edges: [Segment; 2],
    /// The threshold line between its corners, when both are in the frame.
    pub threshold: Option<Segment>,
    /// The corners in view, pixels, each with its name (`threshold_left`, `threshold_right`,
    /// `far_right`, `far_left`).
    pub corners: Vec<(&'static str, [f64; 2])>,
    /// The edges' vanishing point, pixels (it may lie outside the frame).
    pub vanishing_point: Option<[f64; 2]>,
    /// Its detector's confidence in [0, 1].
    pub confidence: f64,
}

/// The landing marker as drawn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetOverlay {
    /// Its outline's vertices at the fitted pose, pixels.
    pub outline: Vec<[f64; 2]>,
    /// Its origin's pixel.
    pub origin: [f64; 2],
    /// The ends of its x and y axes (a given length along each from the origin), pixels, when
    /// both are in front of the camera.
    pub axes: Option<[[f64; 2]; 2]>,
    /// The pose was withheld from the estimator (its mirror ambiguity, a poor fit).
    pub withheld: bool,
}

impl TargetOverlay {
    /// The marker `t` found through `camera`, its axes drawn `axis_m` long.
    pub fn new(camera: &Camera, t: &Target, axis_m: f64) -> TargetOverlay {
        let px = |p: &nalgebra::Point2<f64>| [p.x, p.y];
        let end = |v: Vector3<f64>| camera.project(&t.fit.pose.to_cam(&v)).map(|p| px(&p));
        let axes = match (
            end(Vector3::new(axis_m, 0.0, 0.0)),
            end(Vector3::new(0.0, axis_m, 0.0)),
        ) {
            (Some(x), Some(y)) => Some([x, y]),
            _ => None,
        };
        TargetOverlay {
            outline: t.corners_px.iter().map(px).collect(),
            origin: px(&t.origin_px),
            axes,
            withheld: t.withheld.is_some(),
        }
    }
}

/// Everything drawn over one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Overlay {
    /// The horizon, when one was found.
    pub horizon: Option<HorizonOverlay>,
    /// The runway, when one was found.
    pub runway: Option<RunwayOverlay>,
    /// The landing marker, when one was found.
    pub target: Option<TargetOverlay>,
}

/// Inlier points sent with a horizon at most: enough to show where the fit stood.
pub const MAX_INLIERS: usize = 200;

fn segment(line: &Line2, width: u32, height: u32) -> Option<Segment> {
    let (a, b) = line.clip(width, height)?;
    Some([[a.x, a.y], [b.x, b.y]])
}

fn corner_name(c: Corner) -> &'static str {
    match c {
        Corner::ThresholdLeft => "threshold_left",
        Corner::ThresholdRight => "threshold_right",
        Corner::FarRight => "far_right",
        Corner::FarLeft => "far_left",
    }
}

impl Overlay {
    /// The overlay of a `width` x `height` frame on which `horizon` and `runway` were found.
    pub fn new(
        width: u32,
        height: u32,
        horizon: Option<&Horizon>,
        runway: Option<&Runway>,
    ) -> Overlay {
        let horizon = horizon.and_then(|h| {
            let step = h.inliers.len().div_ceil(MAX_INLIERS).max(1);
            Some(HorizonOverlay {
                line: segment(&h.line, width, height)?,
                inliers: h
                    .inliers
                    .iter()
                    .step_by(step)
                    .map(|p| [p.x as f32, p.y as f32])
                    .collect(),
                confidence: h.confidence,
            })
        });
        let runway = runway.and_then(|r| {
            let corner = |c: Corner| r.corners_px.iter().find(|(k, _)| *k == c).map(|(_, p)| *p);
            let threshold = match (
                corner(Corner::ThresholdLeft),
                corner(Corner::ThresholdRight),
            ) {
                (Some(a), Some(b)) => Some([[a.x, a.y], [b.x, b.y]]),
                _ => None,
            };
            Some(RunwayOverlay {
                edges: [
                    segment(&r.left_edge, width, height)?,
                    segment(&r.right_edge, width, height)?,
                ],
                threshold,
                corners: r
                    .corners_px
                    .iter()
                    .map(|(c, p)| (corner_name(*c), [p.x, p.y]))
                    .collect(),
                vanishing_point: r.vanishing_point.map(|v| [v.point_px.x, v.point_px.y]),
                confidence: r.confidence,
            })
        });
        Overlay {
            horizon,
            runway,
            target: None,
        }
    }
}
