//! The runway methods behind one front (`--method`), the JSON record of a frame and its
//! overlay: what `alight runway`, `alight eval runway` and `alight bench` run.

use crate::overlay;
use alight_detect::horizon::edge::{EdgeDetector, EdgeParams};
use alight_detect::runway::paper::{PaperDetector, PaperParams, PaperRunway};
use alight_detect::runway::{Runway, RunwayDetector, RunwayParams, RunwayStrip};
use alight_detect::Frames;
use alight_geometry::attitude::attitude_from_horizon;
use alight_geometry::frames::Mount;
use alight_geometry::runway::{vanishing_state, ApproachState, RunwayModel};
use alight_geometry::{Camera, Line2};
use alight_image::GrayImage;
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use serde_json::{json, Value};

/// Runway method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RunwayMethod {
    /// Horizon, strips meeting on it, pose refined on template edges (default).
    Default,
    /// Document 000: dilation, Otsu, Sobel, small regions, line masks, Hough peaks.
    Paper,
}

/// A runway found by either method, with what each reports.
pub enum Found {
    /// The default method's result.
    Model(Box<Runway>),
    /// Document 000's result with its angles (none when no horizon was found).
    Paper(PaperRunway, Option<ApproachState>),
    /// The default method's paved strip: no threshold in view, what its sides tell.
    Strip(Box<RunwayStrip>),
}

/// The detectors, made lazily for the first frame's size.
pub struct RunwayDetectors {
    method: RunwayMethod,
    params: RunwayParams,
    size: (u32, u32),
    default: Option<RunwayDetector>,
    paper: Option<(PaperDetector, EdgeDetector)>,
    /// The colour frame's chroma, reused frame after frame.
    chroma: GrayImage,
}

impl RunwayDetectors {
    /// Detectors for `method` with a runway of `model`'s size.
    pub fn new(method: RunwayMethod, model: RunwayModel) -> Self {
        RunwayDetectors {
            method,
            params: RunwayParams {
                model,
                ..RunwayParams::default()
            },
            size: (0, 0),
            default: None,
            paper: None,
            chroma: GrayImage::new(0, 0),
        }
    }

    /// Runs the chosen method on a frame seen by `cam`; `colour`, the frame's RGB pixels when
    /// it has them, lets the default method find a runway without its threshold by the
    /// pavement's chroma (else by its gray level).
    pub fn run(
        &mut self,
        img: &GrayImage,
        colour: Option<&image::RgbImage>,
        cam: &Camera,
        frames: Frames,
    ) -> Result<Option<Found>> {
        if img.dimensions() != self.size {
            self.size = img.dimensions();
            let (w, h) = self.size;
            self.default = Some(RunwayDetector::new(self.params, *cam));
            self.paper = Some((
                PaperDetector::new(PaperParams::default(), w, h),
                EdgeDetector::new(EdgeParams::default(), w, h)?,
            ));
        }
        Ok(match self.method {
            RunwayMethod::Default => {
                let d = self.default.as_mut().context("runway detector")?;
                // the paved strip first: when it runs off the frame's border the threshold is
                // not in view and the full pose (which needs it) is not tried; on a colour frame
                // the full pose is tried only below a strip found with its near end in view (the
                // chroma is the stronger cue, and the full pose's acquisition the slower stage)
                let strip = match colour {
                    Some(rgb) => {
                        if self.chroma.dimensions() != rgb.dimensions() {
                            self.chroma = GrayImage::new(rgb.width(), rgb.height());
                        }
                        alight_image::io::rgb_to_chroma(rgb, &mut self.chroma)?;
                        d.detect_strip(img, &self.chroma)?
                    }
                    None => d.detect_strip(img, img)?,
                };
                let cut = strip.as_ref().is_some_and(|s| s.strip.near_end_cut);
                if cut || (colour.is_some() && strip.is_none()) {
                    d.reset();
                    return Ok(strip.map(|s| Found::Strip(Box::new(s))));
                }
                let r = match frames {
                    Frames::Sequence => d.track(img)?,
                    Frames::Independent => d.detect(img)?,
                };
                match r {
                    Some(r) => Some(Found::Model(Box::new(r))),
                    None => strip.map(|s| Found::Strip(Box::new(s))),
                }
            }
            RunwayMethod::Paper => {
                let (p, e) = self.paper.as_mut().context("paper detector")?;
                match p.detect(img)? {
                    None => None,
                    Some(r) => {
                        // document 000: pitch and bank from its own edge-Hough horizon
                        let state = e.detect(img)?.and_then(|hz| {
                            let att = attitude_from_horizon(
                                cam,
                                &Mount::Forward,
                                &hz.line,
                                &hz.covariance,
                                &hz.sky_point,
                                None,
                            )?;
                            let thr = nalgebra::Point2::from(
                                (r.threshold_left.coords + r.threshold_right.coords) / 2.0,
                            );
                            Some(vanishing_state(
                                cam,
                                &r.vanishing_point,
                                &thr,
                                att.roll,
                                att.pitch,
                            ))
                        });
                        Some(Found::Paper(r, state))
                    }
                }
            }
        })
    }
}

fn line_json(l: &Line2, cam: &Camera) -> Value {
    let (p0, p1) = l
        .clip(cam.width, cam.height)
        .map_or(([f64::NAN; 2], [f64::NAN; 2]), |(a, b)| {
            ([a.x, a.y], [b.x, b.y])
        });
    json!({"rho": l.rho, "theta": l.theta, "p0": p0, "p1": p1})
}

fn angles_json(s: &ApproachState) -> Value {
    json!({
        "heading_deg": s.heading.to_degrees(),
        "elevation_deg": s.elevation.to_degrees(),
        "lateral_deg": s.lateral.to_degrees(),
        "roll_deg": s.roll.to_degrees(),
        "pitch_deg": s.pitch.to_degrees(),
    })
}

/// The JSON record of one frame (CONVENTIONS.md's fields, then the detector's own).
pub fn record(name: &str, cam: &Camera, found: Option<&Found>) -> Value {
    match found {
        None => json!({"frame": name, "found": false}),
        Some(Found::Model(r)) => model_json(name, cam, r),
        Some(Found::Strip(r)) => strip_json(name, cam, r),
        Some(Found::Paper(r, state)) => paper_json(name, cam, r, state.as_ref()),
    }
}

/// The record of a runway found with its threshold: edges, corners, the full pose with its
/// sigmas, the document's angles.
fn model_json(name: &str, cam: &Camera, r: &Runway) -> Value {
    let s = &r.state;
    let rows = |m: &nalgebra::Matrix3<f64>| {
        (0..3)
            .map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    };
    let (ang, lin) = r.sigmas;
    let t = r.fit.pose.translation;
    let mut v = json!({
        "frame": name,
        "found": true,
        "method": "default",
        "left_edge": line_json(&r.left_edge, cam),
        "right_edge": line_json(&r.right_edge, cam),
        "threshold": line_json(&r.threshold, cam),
        "centreline": line_json(&r.centreline, cam),
        "corners_px": r.corners_px.iter().map(|(_, p)| [p.x, p.y]).collect::<Vec<_>>(),
        "corner_names": r.corners_px.iter().map(|(c, _)| c.name()).collect::<Vec<_>>(),
        "heading_deg": s.heading.to_degrees(),
        "elevation_deg": s.elevation.to_degrees(),
        "lateral_deg": s.lateral.to_degrees(),
        "roll_deg": s.roll.to_degrees(),
        "pitch_deg": s.pitch.to_degrees(),
        "distance_m": s.distance_m,
        "lateral_m": s.lateral_m,
        "height_m": s.height_m,
        "heading_sigma_deg": ang[0].to_degrees(),
        "elevation_sigma_deg": ang[1].to_degrees(),
        "lateral_sigma_deg": ang[2].to_degrees(),
        "distance_sigma_m": lin[0],
        "lateral_sigma_m": lin[1],
        "height_sigma_m": lin[2],
        "R_cam_from_runway": rows(r.fit.pose.rotation.matrix()),
        "t_cam_m": [t.x, t.y, t.z],
        "reprojection_rms_px": r.fit.rms_px,
        "edge_sigma_px": r.edge_sigma_px,
        "edge_consistency": r.edge_consistency,
        "confidence": r.confidence,
    });
    if let Some(vp) = &r.vanishing_point {
        v["vanishing_point_px"] = json!([vp.point_px.x, vp.point_px.y]);
        let c = vp.covariance;
        v["vanishing_point_cov_px2"] = json!([[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]]);
    }
    if let Some(d) = &r.document_state {
        v["document"] = angles_json(d);
    }
    v
}

/// The record of a paved strip found without its threshold: what can be known of it.
fn strip_json(name: &str, cam: &Camera, r: &RunwayStrip) -> Value {
    let st = &r.strip;
    let pt = |p: &nalgebra::Point2<f64>| [p.x, p.y];
    let mut v = json!({
        "frame": name,
        "found": true,
        "method": "default",
        "partial": true,
        "near_end_cut": st.near_end_cut,
        "far_end_visible": st.far_end_visible,
        "left_edge": line_json(&st.left_edge, cam),
        "right_edge": line_json(&st.right_edge, cam),
        "vanishing_point_px": pt(&st.vanishing_point),
        "near_px": [pt(&st.near[0]), pt(&st.near[1])],
        "far_px": [pt(&st.far[0]), pt(&st.far[1])],
        "contrast": st.contrast,
        "support": st.support,
        "edge_rms_px": st.edge_rms_px,
        "elevation_deg": null,
        "lateral_deg": null,
        "distance_m": null,
    });
    if st.far_end_visible {
        v["corners_px"] = json!([pt(&st.far[1]), pt(&st.far[0])]);
        v["corner_names"] = json!(["far_right", "far_left"]);
    }
    if let Some(s) = &r.state {
        v["heading_deg"] = json!(s.heading.to_degrees());
        v["roll_deg"] = json!(s.roll.to_degrees());
        v["pitch_deg"] = json!(s.pitch.to_degrees());
        v["lateral_m"] = json!(s.lateral_m);
        v["height_m"] = json!(s.height_m);
    }
    v
}

/// The record of document 000's method: its edges, threshold corners and Hough votes, and the
/// angles from them.
fn paper_json(name: &str, cam: &Camera, r: &PaperRunway, state: Option<&ApproachState>) -> Value {
    let mut v = json!({
        "frame": name,
        "found": true,
        "method": "paper",
        "left_edge": line_json(&r.left_edge, cam),
        "right_edge": line_json(&r.right_edge, cam),
        "vanishing_point_px": [r.vanishing_point.x, r.vanishing_point.y],
        "corners_px": [[r.threshold_left.x, r.threshold_left.y], [r.threshold_right.x, r.threshold_right.y]],
        "corner_names": ["threshold_left", "threshold_right"],
        "votes": [r.votes.0, r.votes.1],
    });
    if let Some(s) = state {
        for (k, x) in angles_json(s).as_object().into_iter().flatten() {
            v[k] = x.clone();
        }
    }
    v
}

/// Draws a result over a frame (over its colour pixels when it has them).
pub fn draw(
    img: &GrayImage,
    colour: Option<&image::RgbImage>,
    found: Option<&Found>,
) -> image::RgbImage {
    let mut rgb = colour.cloned().unwrap_or_else(|| overlay::to_rgb(img));
    let (w, h) = (rgb.width(), rgb.height());
    let line = |rgb: &mut image::RgbImage, l: &Line2, c| {
        if let Some((a, b)) = l.clip(w, h) {
            overlay::segment(rgb, [a.x, a.y], [b.x, b.y], c);
        }
    };
    match found {
        Some(Found::Model(r)) => {
            if let Some(hz) = &r.horizon {
                line(&mut rgb, &hz.line, overlay::CYAN);
            }
            for (_, pts) in &r.edge_points {
                for p in pts {
                    overlay::dot(&mut rgb, [p.x, p.y], overlay::YELLOW);
                }
            }
            let mut poly: Vec<[f64; 2]> = r.corners_px.iter().map(|(_, p)| [p.x, p.y]).collect();
            if poly.len() == 2 {
                // far end not in view: draw the edges up to the vanishing point
                if let Some(vp) = &r.vanishing_point {
                    poly.push([vp.point_px.x, vp.point_px.y]);
                }
            }
            overlay::polygon(&mut rgb, &poly, overlay::GREEN);
            for (_, p) in r.corners_px.iter().take(2) {
                overlay::point(&mut rgb, [p.x, p.y], overlay::RED);
            }
        }
        Some(Found::Strip(r)) => {
            line(&mut rgb, &r.horizon.line, overlay::CYAN);
            for pts in &r.strip.edge_points {
                for p in pts {
                    overlay::dot(&mut rgb, [p.x, p.y], overlay::YELLOW);
                }
            }
            let st = &r.strip;
            let poly = [
                [st.near[0].x, st.near[0].y],
                [st.far[0].x, st.far[0].y],
                [st.far[1].x, st.far[1].y],
                [st.near[1].x, st.near[1].y],
            ];
            overlay::polygon(&mut rgb, &poly, overlay::GREEN);
        }
        Some(Found::Paper(r, _)) => {
            line(&mut rgb, &r.left_edge, overlay::GREEN);
            line(&mut rgb, &r.right_edge, overlay::GREEN);
            for p in [r.threshold_left, r.threshold_right] {
                overlay::point(&mut rgb, [p.x, p.y], overlay::RED);
            }
        }
        None => {}
    }
    rgb
}

/// Checks the runway dimensions given on the command line.
pub fn model_of(width_m: f64, length_m: f64) -> Result<RunwayModel> {
    if !(width_m.is_finite() && width_m > 0.0) {
        bail!("--runway-width-m {width_m}: must be a width in metres above 0");
    }
    if !(length_m.is_finite() && length_m > 0.0) {
        bail!("--runway-length-m {length_m}: must be a length in metres above 0");
    }
    Ok(RunwayModel { width_m, length_m })
}
