//! Runway detection and runway-relative pose for a fixed-wing approach.
//!
//! * the default method ([`RunwayDetector`]): the horizon first (the region detector), runway
//!   strips whose edges meet on it ([`search`]), then for each strip a pose refined by
//!   Gauss-Newton against sub-pixel edge points of the side edges and the threshold and the
//!   horizon's own points ([`measure`](mod@measure), `alight_geometry::runway`); the strip whose pose fits best
//!   and whose inside is darker than the ground beside it is the runway. In tracking mode the last
//!   pose predicts where to measure, and the search runs again only when the fit fails.
//! * the paved strip ([`strip`], [`RunwayDetector::detect_strip`]): a runway without its
//!   threshold in view (seen from over it, or its paint faded), by the pavement's chroma or gray
//!   level, with what its sides tell (heading, roll, pitch, height and lateral offset).
//! * document 000's pipeline ([`paper`]): dilation, Otsu (or local) threshold, Sobel edges,
//!   small-region removal, the 3x3 line masks, the Hough transform and its two bounding peaks.

pub mod measure;
pub mod paper;
pub mod search;
pub mod strip;

use crate::horizon::prior::{PriorDetector, PriorParams};
use crate::horizon::region::{RegionDetector, RegionParams};
use crate::horizon::Horizon;
use crate::DetectError;
use alight_geometry::frames::Mount;
use alight_geometry::runway::{
    approach_sigmas, approach_state, initial_pose, refine_pose, strip_state, vanishing_state,
    ApproachState, Boundary, Corner, Feature, PoseFit, RefineParams, RunwayModel, RunwayPose,
    StripState,
};
use alight_geometry::vanishing::{intersect_lines, VanishingPoint};
use alight_geometry::{fit::fit_line_tls, Camera, Line2};
use alight_image::GrayImage;
use measure::{
    measure, measure_template, stations, template_stations, MeasureParams, Pattern, Spacing,
    TemplateStation,
};
use nalgebra::{Point2, Rotation3, Unit, Vector2, Vector3};
use search::{HorizonFrame, SearchParams, Strip, StripSearch};
use strip::{PavedStrip, StripDetector, StripParams};

/// The measured side edges' lines (total least squares on at least three points each) and
/// their intersection: the data's own vanishing point.
fn measured_vanishing_point(measured: &[Measured]) -> Option<VanishingPoint> {
    let mut edge_lines = Vec::new();
    for (b, pts, _) in measured {
        if matches!(b, Boundary::Left | Boundary::Right) && pts.len() >= 3 {
            if let Ok(f) = fit_line_tls(pts) {
                let sigma = (f.rms_px / (f.count as f64).sqrt()).max(1e-3);
                edge_lines.push((f.line, sigma));
            }
        }
    }
    (edge_lines.len() == 2)
        .then(|| intersect_lines(&edge_lines, 1e8).ok().flatten())
        .flatten()
}

/// A boundary's measured points (ideal pixels) and how many stations were tried along it.
type Measured = (Boundary, Vec<Point2<f64>>, usize);

/// The boundaries a pose is refined on.
const BOUNDARIES: [Boundary; 3] = [Boundary::Left, Boundary::Right, Boundary::Threshold];
/// A detected runway, in image pixels (the frame's own, distorted, coordinates for points;
/// lines in ideal pinhole pixels, equal to the frame's for a camera without distortion).
#[derive(Clone, Debug, PartialEq)]
pub struct Runway {
    /// Left edge line (threshold_left toward far_left).
    pub left_edge: Line2,
    /// Right edge line.
    pub right_edge: Line2,
    /// The threshold line.
    pub threshold: Line2,
    /// The centreline.
    pub centreline: Line2,
    /// Vanishing point of the two measured edge lines, with its covariance.
    pub vanishing_point: Option<VanishingPoint>,
    /// Corners in view: the threshold pair always, the far pair when on the image.
    pub corners_px: Vec<(Corner, Point2<f64>)>,
    /// The full pose fit.
    pub fit: PoseFit,
    /// Approach state of the full pose.
    pub state: ApproachState,
    /// Its standard deviations: angles (heading, elevation, lateral, roll, pitch) in radians and
    /// (distance, lateral, height) in metres.
    pub sigmas: ([f64; 5], [f64; 3]),
    /// Document 000's state from the same vanishing point, threshold centre and horizon.
    pub document_state: Option<ApproachState>,
    /// The horizon used, when one was found.
    pub horizon: Option<Horizon>,
    /// Confidence in [0, 1].
    pub confidence: f64,
    /// Share of the side-edge stations whose step from the ground to the asphalt has the
    /// usual sign and lies within a factor of two of the median step: a runway's edges are
    /// alike along their length, the edge of a patch of trees is not.
    pub edge_consistency: f64,
    /// Blur of the edges, estimated from the template fits (optics and pixel), pixels.
    pub edge_sigma_px: f64,
    /// Edge points the fit used, per boundary, ideal pixels.
    pub edge_points: Vec<(Boundary, Vec<Point2<f64>>)>,
}

/// A runway found as a paved strip, without its threshold.
#[derive(Clone, Debug, PartialEq)]
pub struct RunwayStrip {
    /// The strip, frame pixels.
    pub strip: PavedStrip,
    /// What its sides tell (`None` when they do not make a runway of the model's width in front
    /// of the camera).
    pub state: Option<StripState>,
    /// The horizon it was found below.
    pub horizon: Horizon,
}

/// The runway's paint, as ICAO Annex 14 lays it out for a runway 30 m wide or more; the edge
/// measurement fits this pattern so that the outer boundary is found, not the strongest step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Markings {
    /// Width of the side stripe along each edge, metres (0 for none).
    pub side_stripe_m: f64,
    /// Threshold bars: where they start and end past the threshold, metres.
    pub threshold_bars_m: Option<(f64, f64)>,
    /// No other paint within this distance inward of an edge (bars and aiming points keep
    /// 3 m clear), metres.
    pub edge_clear_m: f64,
    /// No other paint within this distance past the threshold (the centreline starts at 60 m
    /// or later), metres.
    pub threshold_clear_m: f64,
}

impl Default for Markings {
    fn default() -> Self {
        Markings {
            side_stripe_m: 0.9,
            threshold_bars_m: Some((6.0, 36.0)),
            edge_clear_m: 2.7,
            threshold_clear_m: 55.0,
        }
    }
}

impl Markings {
    fn pattern(&self, b: Boundary) -> Pattern {
        let mut inward_m = vec![0.0];
        let mut levels = vec![0, 1];
        let clear_m = match b {
            Boundary::Threshold | Boundary::FarEnd => self.threshold_clear_m,
            _ => self.edge_clear_m,
        };
        match b {
            // land | stripe | asphalt
            Boundary::Left | Boundary::Right if self.side_stripe_m > 0.0 => {
                inward_m.push(self.side_stripe_m);
                levels.push(2);
            }
            // grass | asphalt | bars (or the gap between them) | the same asphalt
            Boundary::Threshold => {
                if let Some((a, e)) = self.threshold_bars_m {
                    inward_m.extend([a, e]);
                    levels.extend([2, 1]);
                }
            }
            _ => {}
        }
        Pattern {
            inward_m,
            levels,
            clear_m,
            marked_by_paint: matches!(b, Boundary::Threshold) && self.threshold_bars_m.is_some(),
        }
    }
}

/// How a hypothesis is refined: a first round that pulls a rough start in, then template
/// rounds, each measuring the edges afresh around the last pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    /// The first round takes the outermost step within this distance (0: no such round).
    pub coarse_search_px: f64,
    /// Search across the predicted boundary of each template round, pixels.
    pub template_search_px: [f64; 3],
    /// Template rounds (at most three).
    pub template_rounds: usize,
    /// Spacing of the edge stations along the boundaries, pixels.
    pub station_px: f64,
}

/// The approach a runway is looked for in: a fit outside it is a strip of something else
/// (a road, a field's edge) that happens to fit, and is not reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Largest |heading| relative to the runway, degrees.
    pub max_heading_deg: f64,
    /// Largest |lateral angle| seen from the threshold, degrees.
    pub max_lateral_deg: f64,
    /// Elevation (glide-path angle) range, degrees.
    pub elevation_deg: (f64, f64),
}

impl Default for Envelope {
    fn default() -> Self {
        // about twice the envelope of a straight-in approach (heading 10, lateral 3.4 deg)
        Envelope {
            max_heading_deg: 20.0,
            max_lateral_deg: 10.0,
            elevation_deg: (0.5, 10.0),
        }
    }
}

/// Tuning of the default detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayParams {
    /// Runway dimensions.
    pub model: RunwayModel,
    /// Runway paint.
    pub markings: Markings,
    /// Blur of the edge template when it is not estimated (optics and pixel together), pixels.
    pub edge_sigma_px: f64,
    /// Acquisition search.
    pub search: SearchParams,
    /// Edge measurement: its thresholds (`relative`, `min_step`); the search and the station
    /// spacing come from the schedules below.
    pub measure: MeasureParams,
    /// Pose refinement.
    pub refine: RefineParams,
    /// Refinement of a fresh hypothesis (acquisition).
    pub acquire: Schedule,
    /// Refinement from the last fix (tracking).
    pub track: Schedule,
    /// A runway is reported when its confidence reaches this.
    pub min_confidence: f64,
    /// The same below a runner-up horizon (when the best horizon showed no runway).
    pub min_runner_up_confidence: f64,
    /// Horizon candidates searched below, best first.
    pub horizon_candidates: usize,
    /// A pose refitted without the horizon (when the fit with it failed) must imply a horizon
    /// tilted within this of the detected one, degrees.
    pub max_untied_tilt_deg: f64,
    /// The best this many strips under each horizon get the refit without the horizon (each
    /// refit costs as much as the first fit; the runway is nearly always among the best two).
    pub untied_strips: usize,
    /// Strips scoring below this share of the best strip under the same horizon are not refined.
    pub min_strip_share: f64,
    /// Tracking: half-width of the band the horizon is refined in around the last, pixels.
    pub track_horizon_px: i32,
    /// Camera mount.
    pub mount: Mount,
    /// The approach a runway is reported in.
    pub envelope: Envelope,
    /// The paved-strip detector, for a runway without its threshold in view.
    pub strip: StripParams,
}

impl Default for RunwayParams {
    fn default() -> Self {
        RunwayParams {
            model: RunwayModel {
                width_m: 30.0,
                length_m: 1000.0,
            },
            markings: Markings::default(),
            edge_sigma_px: 0.7,
            search: SearchParams::default(),
            measure: MeasureParams::default(),
            refine: RefineParams::default(),
            acquire: Schedule {
                coarse_search_px: 5.0,
                template_search_px: [3.0, 1.5, 1.5],
                template_rounds: 3,
                station_px: 1.5,
            },
            track: Schedule {
                coarse_search_px: 0.0,
                template_search_px: [2.5, 1.0, 1.0],
                template_rounds: 2,
                station_px: 3.0,
            },
            min_confidence: 0.5,
            min_runner_up_confidence: 0.9,
            horizon_candidates: 5,
            max_untied_tilt_deg: 6.0,
            untied_strips: 2,
            min_strip_share: 0.1,
            track_horizon_px: 12,
            mount: Mount::Forward,
            envelope: Envelope::default(),
            strip: StripParams::default(),
        }
    }
}

/// The default runway detector and tracker, owning its buffers for one camera.
pub struct RunwayDetector {
    p: RunwayParams,
    camera: Camera,
    horizon: RegionDetector,
    columns: PriorDetector,
    search: StripSearch,
    profile: Vec<f32>,
    last: Option<Runway>,
    /// The fix before the last, for the motion between them.
    previous: Option<RunwayPose>,
    strips: Option<StripDetector>,
}

impl RunwayDetector {
    /// A detector for frames of `camera`.
    pub fn new(p: RunwayParams, camera: Camera) -> Self {
        RunwayDetector {
            p,
            camera,
            // the horizon as a line to meet the runway's edges on: a ridge is not followed
            horizon: RegionDetector::new(
                RegionParams {
                    trace_step_px: 0.0,
                    ..RegionParams::first_step_only()
                },
                camera.width,
                camera.height,
            ),
            // the published horixels: the strips' search was measured with them
            columns: PriorDetector::new(PriorParams {
                band_px: 0.45 * camera.height as f64,
                ..PriorParams::paper()
            }),
            search: StripSearch::new(p.search, camera.width, camera.height),
            profile: Vec::new(),
            last: None,
            previous: None,
            strips: None,
        }
    }

    fn check(&self, frame: &GrayImage) -> Result<(), DetectError> {
        DetectError::check_size(frame, self.camera.width, self.camera.height)
    }

    /// Detects the runway in one frame from scratch.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame of another size than the camera's.
    pub fn detect(&mut self, frame: &GrayImage) -> Result<Option<Runway>, DetectError> {
        self.check(frame)?;
        // the best horizon first; the region criterion's best split is sometimes a field
        // boundary, so its runners-up follow, held to a higher confidence
        let horizons = self.horizon.candidates(frame, self.p.horizon_candidates)?;
        for (k, hz) in horizons.iter().enumerate() {
            let min = if k == 0 {
                self.p.min_confidence
            } else {
                self.p.min_runner_up_confidence
            };
            if let Some(r) = self.detect_below(frame, hz, min) {
                return Ok(Some(r));
            }
        }
        // last, the strongest vertical step of every column over the whole frame, fitted by
        // RANSAC (the prior method with no prior to speak of): a hazy land horizon under a
        // graded sky that the region criterion splits elsewhere
        let level = Line2::new(self.camera.cy, std::f64::consts::FRAC_PI_2);
        let sky = Point2::new(self.camera.cx, 0.0);
        let columns = self
            .columns
            .detect(frame, Some((level, sky)), crate::Frames::Independent)?;
        if let Some(hz) = columns.filter(|h| {
            !horizons.iter().any(|o| {
                (o.line.theta - h.line.theta).abs() < 0.02 && (o.line.rho - h.line.rho).abs() < 3.0
            })
        }) {
            let min = self.p.min_runner_up_confidence;
            if let Some(r) = self.detect_below(frame, &hz, min) {
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    /// Detects the runway afresh below a horizon already known (a tracker's line from a recent
    /// frame, checked against the attitude): the line is refined on this frame as
    /// [`RunwayDetector::track`] refines its own, and the runway is looked for below it alone,
    /// not below each of the frame's horizon candidates and the column fit (in the closed
    /// loop, where most searches far out find nothing, the runway's time fell 2.4 times). When the line is not found again on this frame, [`RunwayDetector::detect`]
    /// searches the frame whole. The fix is kept for tracking.
    ///
    /// # Errors
    /// As [`RunwayDetector::detect`].
    pub fn detect_under(
        &mut self,
        frame: &GrayImage,
        known: &Horizon,
    ) -> Result<Option<Runway>, DetectError> {
        self.check(frame)?;
        self.previous = None;
        let refined = self.horizon.refine(
            frame,
            &known.line,
            &known.sky_point,
            self.p.track_horizon_px,
        );
        let r = match refined {
            Some(hz) => self.detect_below(frame, &hz, self.p.min_confidence),
            None => self.detect(frame)?,
        };
        self.last = r.clone();
        Ok(r)
    }

    /// The best runway below horizon `hz`, if one passes.
    fn detect_below(&mut self, frame: &GrayImage, hz: &Horizon, min_conf: f64) -> Option<Runway> {
        let hf = horizon_frame(hz, &self.camera)?;
        let strips = self.search.strips(frame, &hf);
        // the strip's own evidence (darkness over its depth) times the fit's confidence
        let mut best: Option<(f64, Runway)> = None;
        // strips come best first; a faint one far below the best is a ditch or a hedge
        let floor = strips
            .first()
            .map_or(0.0, |s| s.score * self.p.min_strip_share);
        for (i, s) in strips.iter().take_while(|s| s.score >= floor).enumerate() {
            // a confidence is at most 1, so a strip scoring no more than the best rank so far
            // cannot outrank it, nor can any after it (they come best first)
            if best.as_ref().is_some_and(|(b, _)| s.score <= *b) {
                break;
            }
            let untied = i < self.p.untied_strips;
            // the threshold where the dark run ends, else at the bars short of it (paved ground
            // before the threshold): the bars' hypothesis only as a fallback, since the paint
            // past a threshold (the aiming point, the touchdown zone) looks like bars too
            let r = self
                .refine_strip(frame, s, hz, untied)
                .filter(|r| r.confidence >= min_conf)
                .or_else(|| {
                    let b = s.at_bars()?;
                    self.refine_strip(frame, &b, hz, untied)
                        .filter(|r| r.confidence >= min_conf)
                });
            if let Some(r) = r {
                let rank = r.confidence * s.score;
                if best.as_ref().is_none_or(|(b, _)| rank > *b) {
                    best = Some((rank, r));
                }
            }
        }
        best.map(|(_, r)| r)
    }

    /// Tracking: refines from the last fix when there is one, searching afresh when there is
    /// none or the refinement fails; the fix is kept for the next frame.
    ///
    /// # Errors
    /// As [`RunwayDetector::detect`].
    pub fn track(&mut self, frame: &GrayImage) -> Result<Option<Runway>, DetectError> {
        self.check(frame)?;
        if let Some(last) = self.last.take() {
            // the horizon tracked in a narrow band around the last one
            let horizon = last.horizon.as_ref().and_then(|h| {
                self.horizon
                    .refine(frame, &h.line, &h.sky_point, self.p.track_horizon_px)
            });
            let hz_points: Vec<Point2<f64>> = horizon
                .iter()
                .flat_map(|h| h.inliers.iter())
                .filter_map(|p| self.camera.undistort_pixel(p))
                .collect();
            let schedule = self.p.track;
            // from the predicted pose, else from the last one (a poor velocity), then afresh
            let starts = [
                predict(&last.fit.pose, self.previous.as_ref()),
                last.fit.pose,
            ];
            for (k, start) in starts.iter().enumerate() {
                if k == 1 && self.previous.is_none() {
                    break;
                }
                let mut start = *start;
                if let (Some(old), Some(new)) = (last.horizon.as_ref(), horizon.as_ref()) {
                    start = self.realign(frame, &start, old, new);
                }
                let r = self.refine_from(
                    frame,
                    &start,
                    hz_points.clone(),
                    horizon.clone(),
                    &schedule,
                    // the blur is the frame's own (focus, motion): estimated afresh near the last
                    Some(last.edge_sigma_px),
                );
                if let Some(r) = r.filter(|r| r.confidence >= self.p.min_confidence) {
                    self.previous = Some(last.fit.pose);
                    self.last = Some(r.clone());
                    return Ok(Some(r));
                }
            }
        }
        self.previous = None;
        let r = self.detect(frame)?;
        self.last = r.clone();
        Ok(r)
    }

    /// The predicted pose turned as the horizon turned since the last frame (roll and pitch),
    /// then about the vertical to where the runway is darkest against its sides and its edges
    /// strongest (heading): the attitude changes more between fixes than the template search
    /// reaches.
    fn realign(
        &self,
        frame: &GrayImage,
        predicted: &RunwayPose,
        old: &Horizon,
        new: &Horizon,
    ) -> RunwayPose {
        let cam = self.camera;
        let (Some(a), Some(b)) = (horizon_down(&cam, old), horizon_down(&cam, new)) else {
            return *predicted;
        };
        let tilt = Rotation3::rotation_between(&a, &b).unwrap_or_else(Rotation3::identity);
        let tilted = turned(predicted, &tilt);
        let about = |psi: f64| {
            turned(
                &tilted,
                &Rotation3::from_axis_angle(&Unit::new_normalize(b), psi),
            )
        };
        // coarse: darkness over +-4 degrees
        let coarse = (-40..=40)
            .map(|k| k as f64 * 0.1f64.to_radians())
            .map(|psi| (psi, self.darkness(frame, &about(psi))))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map_or(0.0, |(psi, _)| psi);
        // fine: the gradient across the predicted side edges
        let fine = (-10..=10)
            .map(|k| coarse + k as f64 * 0.01f64.to_radians())
            .map(|psi| (psi, self.edge_energy(frame, &about(psi))))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map_or(coarse, |(psi, _)| psi);
        about(fine)
    }

    /// Mean gradient magnitude across the predicted side edges, gray levels per pixel.
    fn edge_energy(&self, frame: &GrayImage, pose: &RunwayPose) -> f64 {
        let cam = self.camera;
        let mut sum = 0.0;
        let mut n = 0usize;
        for b in [Boundary::Left, Boundary::Right] {
            let sp = Spacing {
                step_px: 3.0,
                margin_px: 3.0,
                vp_gap_px: 3.0,
            };
            for st in stations(&cam, &self.p.model, pose, b, &sp) {
                let at = |o: f64| {
                    let q = st.at + st.outward * o;
                    crate::horizon::profile::bilinear(frame, q.x, q.y)
                };
                if let (Some(i), Some(o)) = (at(-0.75), at(0.75)) {
                    sum += ((o - i) / 1.5).abs() as f64;
                    n += 1;
                }
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }

    /// The last fix the tracker holds.
    pub fn fix(&self) -> Option<&Runway> {
        self.last.as_ref()
    }

    /// Resumes tracking from `fix` (a fix of this detector, or one carried over from elsewhere),
    /// with no motion known yet.
    pub fn resume(&mut self, fix: Runway) {
        self.last = Some(fix);
        self.previous = None;
    }

    /// Forgets the last fix.
    pub fn reset(&mut self) {
        self.last = None;
        self.previous = None;
    }

    /// A runway without its threshold in view (seen from over it or short of it with the near
    /// end below the frame, its paint faded or none): the paved strip of `surface` (pavement
    /// lower than the ground beside it, see [`strip`]) below the best horizon of `frame`, with
    /// what its sides tell of the approach.
    ///
    /// # Errors
    /// [`DetectError::FrameSize`] for a frame or surface of another size than the camera's.
    pub fn detect_strip(
        &mut self,
        frame: &GrayImage,
        surface: &GrayImage,
    ) -> Result<Option<RunwayStrip>, DetectError> {
        self.check(frame)?;
        self.check(surface)?;
        let Some(hz) = self.horizon.candidates(frame, 1)?.into_iter().next() else {
            return Ok(None);
        };
        let Some(hf) = horizon_frame(&hz, &self.camera) else {
            return Ok(None);
        };
        let det = match &mut self.strips {
            Some(d) => d,
            None => self.strips.insert(StripDetector::new(
                self.p.strip,
                self.camera.width,
                self.camera.height,
            )?),
        };
        let Some(strip) = det.detect(surface, &hf)? else {
            return Ok(None);
        };
        let cam = self.camera;
        // the sides as ideal lines: their points undistorted and refitted
        let ideal = |pts: &[Point2<f64>]| {
            let q: Vec<Point2<f64>> = pts.iter().filter_map(|p| cam.undistort_pixel(p)).collect();
            fit_line_tls(&q).ok().map(|f| f.line)
        };
        let state = match (
            ideal(&strip.edge_points[0]),
            ideal(&strip.edge_points[1]),
            horizon_down(&cam, &hz),
        ) {
            (Some(l), Some(r), Some(down)) => {
                strip_state(&cam, &l, &r, &down, self.p.model.width_m, &self.p.mount)
            }
            _ => None,
        };
        Ok(Some(RunwayStrip {
            strip,
            state,
            horizon: hz,
        }))
    }

    /// The pose fit from a strip, with the horizon's tilt, then (when `untied`) without it.
    fn refine_strip(
        &mut self,
        frame: &GrayImage,
        s: &Strip,
        hz: &Horizon,
        untied: bool,
    ) -> Option<Runway> {
        let cam = self.camera;
        let vp_ray = cam.back_project(&s.vp)?.into_inner();
        let tl = cam.undistort_pixel(&s.threshold_left)?;
        let tr = cam.undistort_pixel(&s.threshold_right)?;
        let down = horizon_down(&cam, hz)?;
        let init = initial_pose(&cam, &self.p.model, &vp_ray, &tl, &tr, Some(&down))?;
        let hz_points: Vec<Point2<f64>> = hz
            .inliers
            .iter()
            .filter_map(|p| cam.undistort_pixel(p))
            .collect();
        let schedule = self.p.acquire;
        // the horizon's tilt steadies the roll about the line of sight, but a curved or misplaced
        // skyline can pull the edges off by a pixel and fail the fit: then the edges alone, held
        // to the skyline's tilt within a few degrees (a horizon found on a runway edge, say,
        // leaves the roll free to fit a stray patch)
        self.refine_from(frame, &init, hz_points, Some(hz.clone()), &schedule, None)
            .or_else(|| {
                if !untied {
                    return None;
                }
                let r =
                    self.refine_from(frame, &init, vec![], Some(hz.clone()), &schedule, None)?;
                let tilt = tilt_between(&(r.fit.pose.rotation * Vector3::z()), &down)?;
                (tilt <= self.p.max_untied_tilt_deg.to_radians()).then_some(r)
            })
    }

    /// Measure-and-refit rounds from `init` by `schedule`.
    fn refine_from(
        &mut self,
        frame: &GrayImage,
        init: &RunwayPose,
        hz_points: Vec<Point2<f64>>,
        horizon: Option<Horizon>,
        schedule: &Schedule,
        blur_hint: Option<f64>,
    ) -> Option<Runway> {
        let cam = self.camera;
        let model = self.p.model;
        let mut pose = *init;
        let mut fit = None;
        let mut measured: Vec<Measured> = Vec::new();
        let mut sigma: Option<f64> = None;
        let mut steps: Vec<f64> = Vec::new();
        let coarse = usize::from(schedule.coarse_search_px > 0.0);
        for round in 0..coarse + schedule.template_rounds.min(3) {
            measured = if round < coarse {
                self.measure_coarse(frame, &pose, schedule)
            } else {
                let search = schedule.template_search_px[round - coarse];
                let (m, sg) = self.measure_on_templates(
                    frame, &pose, schedule, search, sigma, blur_hint, &mut steps,
                );
                sigma = Some(sg);
                m
            };
            let mut features: Vec<Feature> = measured
                .iter()
                .filter(|(_, pts, _)| pts.len() >= 2)
                .map(|(b, pts, _)| Feature::Edge {
                    boundary: *b,
                    points: pts.clone(),
                })
                .collect();
            if features.len() < 3 {
                return None;
            }
            if hz_points.len() >= 2 {
                features.push(Feature::HorizonTilt {
                    points: hz_points.clone(),
                });
            }
            let f = refine_pose(&cam, &model, &pose, &features, &self.p.refine).ok()?;
            pose = f.pose;
            fit = Some(f);
        }
        let fit = fit?;
        let mut r = self.assemble(frame, fit, &measured, horizon, edge_consistency(&mut steps))?;
        r.edge_sigma_px = sigma.unwrap_or(self.p.edge_sigma_px);
        Some(r)
    }

    /// The outermost step of each boundary at `pose`, searched wide (`schedule`'s coarse
    /// search) to pull a rough start in: its ideal points and how many stations were tried.
    fn measure_coarse(
        &mut self,
        frame: &GrayImage,
        pose: &RunwayPose,
        schedule: &Schedule,
    ) -> Vec<Measured> {
        let (cam, model) = (self.camera, self.p.model);
        let mut measured = Vec::new();
        let mp = MeasureParams {
            search_px: schedule.coarse_search_px,
            station_px: schedule.station_px,
            ..self.p.measure
        };
        let margin = mp.search_px + 8.0;
        for b in BOUNDARIES {
            let sp = Spacing {
                step_px: mp.station_px,
                margin_px: margin,
                vp_gap_px: 3.0,
            };
            let st = stations(&cam, &model, pose, b, &sp);
            let pts: Vec<Point2<f64>> = st
                .iter()
                .filter_map(|s| measure(frame, s, &mp, &mut self.profile))
                .filter_map(|p| cam.undistort_pixel(&p))
                .collect();
            measured.push((b, pts, st.len()));
        }
        measured
    }

    /// Each boundary's marking pattern fitted at `pose` within `search` pixels, the blur
    /// `sigma` (pixels) estimated on the first call (near `blur_hint` when given): the ideal
    /// points and how many stations were tried, and the blur. `steps` gets the ground-to-asphalt
    /// steps of the side edges (gray levels).
    #[allow(clippy::too_many_arguments)]
    fn measure_on_templates(
        &mut self,
        frame: &GrayImage,
        pose: &RunwayPose,
        schedule: &Schedule,
        search: f64,
        sigma: Option<f64>,
        blur_hint: Option<f64>,
        steps: &mut Vec<f64>,
    ) -> (Vec<Measured>, f64) {
        let (cam, model) = (self.camera, self.p.model);
        let mut measured = Vec::new();
        let margin = search + 10.0;
        let st: Vec<Vec<TemplateStation>> = BOUNDARIES
            .iter()
            .map(|&b| {
                let pattern = self.p.markings.pattern(b);
                let sp = Spacing {
                    step_px: schedule.station_px,
                    margin_px: margin,
                    vp_gap_px: 3.0,
                };
                template_stations(&cam, &model, pose, b, &pattern, &sp)
            })
            .collect();
        let min_step = self.p.measure.min_step;
        let sg = sigma.unwrap_or_else(|| match blur_hint {
            Some(b) => estimate_blur_near(frame, &st, search, min_step, b),
            None => estimate_blur(frame, &st, search, min_step),
        });
        steps.clear();
        for (b, st) in BOUNDARIES.iter().zip(&st) {
            let fits: Vec<_> = st
                .iter()
                .filter_map(|s| measure_template(frame, s, sg, search, min_step))
                .collect();
            if matches!(b, Boundary::Left | Boundary::Right) {
                // the step from the ground outside to the asphalt inside
                steps.extend(fits.iter().map(|f| f.levels[0] - f.levels[1]));
            }
            let pts: Vec<Point2<f64>> = fits
                .iter()
                .filter_map(|f| cam.undistort_pixel(&f.point))
                .collect();
            measured.push((*b, pts, st.len()));
        }
        (measured, sg)
    }

    /// The confidence of a fit on `measured` points: the share of stations that found an edge,
    /// the fit's residual, the runway's darkness against its surroundings and the fit's inlier
    /// share, each in [0, 1], so the confidence is too (detect_below's early end needs it).
    fn confidence(&self, frame: &GrayImage, fit: &PoseFit, measured: &[Measured]) -> f64 {
        let found: usize = measured.iter().map(|(_, p, _)| p.len()).sum();
        let tried: usize = measured.iter().map(|(_, _, n)| *n).sum();
        let coverage = found as f64 / tried.max(1) as f64;
        let rms_term = (1.0 - (fit.rms_px - 0.4).max(0.0) / 1.2).clamp(0.0, 1.0);
        let dark = self.darkness(frame, &fit.pose);
        let dark_term = ((dark - 3.0) / 10.0).clamp(0.0, 1.0) as f64;
        let inlier_term = fit.inliers as f64 / fit.points.max(1) as f64;
        (coverage.min(1.0) * rms_term * dark_term * inlier_term).sqrt()
    }

    /// Document 000's angles from the vanishing point `vp` and the threshold's middle `thr`
    /// (pixels), with roll and pitch from the horizon `hz`.
    fn document_state(
        &self,
        hz: &Horizon,
        vp: &Point2<f64>,
        thr: &Point2<f64>,
    ) -> Option<ApproachState> {
        let cam = self.camera;
        let att = alight_geometry::attitude::attitude_from_horizon(
            &cam,
            &self.p.mount,
            &hz.line,
            &hz.covariance,
            &hz.sky_point,
            None,
        )?;
        Some(vanishing_state(&cam, vp, thr, att.roll, att.pitch))
    }

    fn assemble(
        &self,
        frame: &GrayImage,
        fit: PoseFit,
        measured: &[(Boundary, Vec<Point2<f64>>, usize)],
        horizon: Option<Horizon>,
        consistency: f64,
    ) -> Option<Runway> {
        let cam = self.camera;
        let model = self.p.model;
        let pose = fit.pose;
        let line = |b: Boundary| {
            let (p, d) = model.boundary(b);
            pose.project_line(&cam, &p, &d)
        };
        let state = approach_state(&pose, &self.p.mount);
        if !(state.height_m? > 0.0 && state.distance_m? > 0.0) {
            return None;
        }
        let e = &self.p.envelope;
        let elevation = state.elevation.to_degrees();
        if state.heading.to_degrees().abs() > e.max_heading_deg
            || state.lateral.to_degrees().abs() > e.max_lateral_deg
            || !(e.elevation_deg.0..=e.elevation_deg.1).contains(&elevation)
        {
            return None;
        }
        let corners_px: Vec<(Corner, Point2<f64>)> = Corner::ALL
            .iter()
            .filter_map(|&c| cam.project(&pose.to_cam(&model.corner(c))).map(|p| (c, p)))
            .filter(|(c, p)| {
                matches!(c, Corner::ThresholdLeft | Corner::ThresholdRight) || cam.contains(p)
            })
            .collect();
        if corners_px.len() < 2 || !corners_px[..2].iter().all(|(_, p)| cam.contains(p)) {
            return None;
        }
        // edges that wander and differ along their length: a patch of trees or a track, not a
        // runway. The steps along a runway under some 18 px wide are too few and too noisy to
        // tell alike from not, so there only the wandering counts. The limits keep the runways
        // of the rendered approaches (their found rate is held by `tests/rendered_runway.rs`).
        let wide = (corners_px[1].1 - corners_px[0].1).norm() >= 18.0;
        if fit.rms_px > 0.8 || (wide && fit.rms_px > 0.55 && consistency < 0.4) {
            return None;
        }
        let vanishing_point = measured_vanishing_point(measured);
        let confidence = self.confidence(frame, &fit, measured);
        let edge_points = measured.iter().map(|(b, p, _)| (*b, p.clone())).collect();
        let document_state = match (&horizon, &vanishing_point) {
            (Some(hz), Some(vp)) => {
                let thr = midpoint(&corners_px[0].1, &corners_px[1].1);
                self.document_state(hz, &vp.point_px, &thr)
            }
            _ => None,
        };
        Some(Runway {
            left_edge: line(Boundary::Left)?,
            right_edge: line(Boundary::Right)?,
            threshold: line(Boundary::Threshold)?,
            centreline: line(Boundary::Centreline)?,
            vanishing_point,
            corners_px,
            sigmas: approach_sigmas(&fit, &self.p.mount),
            fit,
            state,
            document_state,
            horizon,
            confidence,
            edge_consistency: consistency,
            edge_sigma_px: self.p.edge_sigma_px,
            edge_points,
        })
    }

    /// Median darkness of the runway's inside against the ground on both sides, gray levels,
    /// sampled across the runway between the threshold and a third of the way to the far end.
    fn darkness(&self, frame: &GrayImage, pose: &RunwayPose) -> f32 {
        let cam = self.camera;
        let w2 = self.p.model.width_m / 2.0;
        let mut diffs = Vec::new();
        for k in 0..24 {
            let x = 40.0 + k as f64 * (self.p.model.length_m / 3.0) / 24.0;
            let sample = |y: f64| {
                cam.project(&pose.to_cam(&Vector3::new(x, y, 0.0)))
                    .and_then(|p| bilinear_or_none(frame, &p))
            };
            let inside: Vec<f32> = [-0.3, -0.15, 0.15, 0.3]
                .iter()
                .filter_map(|f| sample(f * 2.0 * w2))
                .collect();
            let (Some(l), Some(r)) = (sample(-1.6 * w2), sample(1.6 * w2)) else {
                continue;
            };
            if inside.is_empty() {
                continue;
            }
            let mi = inside.iter().sum::<f32>() / inside.len() as f32;
            diffs.push(l.min(r) - mi);
        }
        if diffs.is_empty() {
            return 0.0;
        }
        diffs.sort_by(f32::total_cmp);
        diffs[diffs.len() / 2]
    }
}

fn bilinear_or_none(frame: &GrayImage, p: &Point2<f64>) -> Option<f32> {
    crate::horizon::profile::bilinear(frame, p.x, p.y)
}

fn midpoint(a: &Point2<f64>, b: &Point2<f64>) -> Point2<f64> {
    Point2::from((a.coords + b.coords) / 2.0)
}

/// A pose with the camera turned by `turn` (camera frame) about its centre.
fn turned(pose: &RunwayPose, turn: &Rotation3<f64>) -> RunwayPose {
    RunwayPose {
        rotation: turn * pose.rotation,
        translation: turn * pose.translation,
    }
}

/// The share of `steps` with the sign of their median and within a factor of two of it.
fn edge_consistency(steps: &mut [f64]) -> f64 {
    if steps.is_empty() {
        return 0.0;
    }
    steps.sort_by(f64::total_cmp);
    let m = steps[steps.len() / 2];
    let alike = steps
        .iter()
        .filter(|s| {
            s.signum() == m.signum() && s.abs() >= m.abs() / 2.0 && s.abs() <= m.abs() * 2.0
        })
        .count();
    alike as f64 / steps.len() as f64
}

/// The pose expected at the next frame: the camera moved on as far as it moved between the last
/// two fixes (constant velocity in the runway frame), turned as at the last.
fn predict(last: &RunwayPose, previous: Option<&RunwayPose>) -> RunwayPose {
    let Some(prev) = previous else {
        return *last;
    };
    let here = last.camera_position();
    let mut step = here - prev.camera_position();
    // no more than a sixth of the range a frame: a jump between two fixes is not a velocity
    let limit = 0.16 * here.norm();
    if step.norm() > limit {
        step *= limit / step.norm();
    }
    let c = here + step;
    RunwayPose {
        rotation: last.rotation,
        translation: -(last.rotation * c),
    }
}

/// The horizon's frame for the search: a point, the direction along it (u increasing) and the
/// normal toward the ground.
pub fn horizon_frame(hz: &Horizon, camera: &Camera) -> Option<HorizonFrame> {
    let c = Point2::new(camera.cx, camera.cy);
    let line = hz.line;
    let origin = c - line.normal() * line.signed_distance(&c);
    let down = -hz.sky_normal();
    let mut along = line.direction();
    if along.x < 0.0 {
        along = -along;
    }
    Some(HorizonFrame {
        origin,
        along,
        down: Vector2::new(down.x, down.y),
    })
}

/// Angle between the image-plane directions of two down vectors in the camera frame, radians:
/// the difference in the horizon's tilt they imply; `None` when either looks along the axis.
fn tilt_between(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<f64> {
    let (pa, pb) = (Vector2::new(a.x, a.y), Vector2::new(b.x, b.y));
    if pa.norm() < 1e-6 || pb.norm() < 1e-6 {
        return None;
    }
    Some((pa.perp(&pb)).atan2(pa.dot(&pb)).abs())
}

/// The ground's down direction in the camera from a horizon taken as level (the refinement adds
/// the dip).
fn horizon_down(camera: &Camera, hz: &Horizon) -> Option<Vector3<f64>> {
    let (p0, p1) = hz.line.clip(camera.width, camera.height)?;
    let r0 = camera.back_project(&p0)?.into_inner();
    let r1 = camera.back_project(&p1)?.into_inner();
    let mut n = r0.cross(&r1).try_normalize(1e-12)?;
    let sky = camera.back_project(&hz.sky_point)?.into_inner();
    if n.dot(&sky) > 0.0 {
        n = -n;
    }
    Some(n)
}

/// The edge blur near `hint` that makes the template fit best: three blurs a sixth apart and
/// a parabola (tracking; the blur changes little from frame to frame), pixels.
fn estimate_blur_near(
    frame: &GrayImage,
    stations: &[Vec<TemplateStation>],
    search_px: f64,
    min_step: f32,
    hint: f64,
) -> f64 {
    let grid = [hint / 1.18, hint, hint * 1.18];
    let cost = grid.map(|sg| blur_cost(frame, stations, search_px, min_step, sg, 5));
    best_on_grid(&grid, &cost).clamp(0.3, 2.0)
}

/// Mean squared template residual at blur `sg` over every `stride`th station.
fn blur_cost(
    frame: &GrayImage,
    stations: &[Vec<TemplateStation>],
    search_px: f64,
    min_step: f32,
    sg: f64,
    stride: usize,
) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for st in stations.iter().flat_map(|v| v.iter().step_by(stride)) {
        if let Some(f) = measure_template(frame, st, sg, search_px, min_step) {
            sum += f.rms * f.rms;
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

/// The abscissa of the least cost on a grid, refined by a parabola through its neighbours.
fn best_on_grid(grid: &[f64], cost: &[f64]) -> f64 {
    let i = (0..grid.len())
        .min_by(|&a, &b| cost[a].total_cmp(&cost[b]))
        .unwrap_or(0);
    if i == 0 || i == grid.len() - 1 || !cost[i].is_finite() {
        return grid[i];
    }
    let (x0, x1, x2) = (grid[i - 1], grid[i], grid[i + 1]);
    let (y0, y1, y2) = (cost[i - 1], cost[i], cost[i + 1]);
    let den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den;
    if a > 0.0 {
        (-b / (2.0 * a)).clamp(x0, x2)
    } else {
        x1
    }
}

/// The edge blur that makes the template fit best over all stations: a grid over plausible
/// blurs (optics from sharp to a pixel and a half), refined by a parabola, pixels.
fn estimate_blur(
    frame: &GrayImage,
    stations: &[Vec<TemplateStation>],
    search_px: f64,
    min_step: f32,
) -> f64 {
    const GRID: [f64; 7] = [0.4, 0.55, 0.7, 0.85, 1.0, 1.2, 1.45];
    let cost = GRID.map(|sg| blur_cost(frame, stations, search_px, min_step, sg, 3));
    best_on_grid(&GRID, &cost)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::horizon::Method;
    use nalgebra::Matrix2;

    #[test]
    fn the_least_cost_on_a_grid_is_a_parabolas_vertex_between_its_points() {
        const GRID: [f64; 7] = [0.4, 0.55, 0.7, 0.85, 1.0, 1.2, 1.45];
        for vertex in [0.62, 0.83, 1.07] {
            let cost = GRID.map(|x| 3.0 * (x - vertex) * (x - vertex) + 1.0);
            assert!((best_on_grid(&GRID, &cost) - vertex).abs() < 1e-12);
        }
        // least at an end of the grid: that end, never beyond it
        let rising = GRID.map(|x| x);
        assert_eq!(best_on_grid(&GRID, &rising), 0.4);
        let falling = GRID.map(|x| -x);
        assert_eq!(best_on_grid(&GRID, &falling), 1.45);
        // a symmetric valley: its middle; a cost that is not finite there: the point itself
        assert_eq!(best_on_grid(&[1.0, 2.0, 3.0], &[1.0, 0.5, 1.0]), 2.0);
        let inf = f64::INFINITY;
        assert_eq!(best_on_grid(&[1.0, 2.0, 3.0], &[inf, inf, inf]), 1.0);
    }

    fn pose_at(c: Vector3<f64>) -> RunwayPose {
        let rotation = Rotation3::from_euler_angles(0.1, -0.2, 0.3);
        RunwayPose {
            rotation,
            translation: -(rotation * c),
        }
    }

    #[test]
    fn the_next_pose_moves_on_as_the_last_two_moved_by_at_most_a_sixth_of_the_range() {
        let (c0, c1) = (
            Vector3::new(-1000.0, 5.0, -50.0),
            Vector3::new(-950.0, 4.0, -48.0),
        );
        let p = predict(&pose_at(c1), Some(&pose_at(c0)));
        assert!((p.camera_position() - (2.0 * c1 - c0)).norm() < 1e-9);
        assert!((p.rotation.matrix() - pose_at(c1).rotation.matrix()).norm() < 1e-15);
        // no earlier fix: where it was
        let still = predict(&pose_at(c1), None);
        assert!((still.camera_position() - c1).norm() < 1e-9);
        // a jump of 800 m between fixes at 950 m: moved on by 0.16 of the range, its way
        let far = Vector3::new(-1750.0, 4.0, -48.0);
        let p = predict(&pose_at(c1), Some(&pose_at(far)));
        let step = p.camera_position() - c1;
        assert!((step.norm() - 0.16 * c1.norm()).abs() < 1e-9);
        assert!(step.normalize().dot(&(c1 - far).normalize()) > 1.0 - 1e-12);
    }

    #[test]
    fn steps_alike_in_sign_and_within_a_factor_of_two_of_their_median_are_consistent() {
        assert_eq!(edge_consistency(&mut []), 0.0);
        assert_eq!(edge_consistency(&mut [10.0, 12.0, 8.0, 19.0]), 1.0);
        // median 10: -10 has the wrong sign, 4 and 25 are beyond a factor of two
        assert_eq!(
            edge_consistency(&mut [10.0, -10.0, 4.0, 25.0, 11.0, 9.0]),
            0.5
        );
    }

    #[test]
    fn the_ground_down_from_a_level_horizon_is_normal_to_the_rays_along_it() {
        let cam = Camera::from_hfov(640, 480, 50.0).unwrap();
        // the camera pitched down and rolled: the world's down in the camera frame
        for down in [
            Vector3::new(0.0, 1.0, 0.2),
            Vector3::new(0.3, 0.95, 0.1),
            Vector3::new(-0.2, 0.9, -0.15),
        ] {
            let d = down.normalize();
            // two rays at right angles to down, ahead of the camera, and one above them
            let side = d.cross(&Vector3::z()).normalize();
            let ahead = side.cross(&d).normalize();
            let ahead = if ahead.z > 0.0 { ahead } else { -ahead };
            let p0 = cam.project(&(ahead + 0.3 * side)).unwrap();
            let p1 = cam.project(&(ahead - 0.3 * side)).unwrap();
            let sky_point = cam.project(&(ahead - 0.2 * d)).unwrap();
            let hz = Horizon {
                line: Line2::through(p0, p1).unwrap(),
                covariance: Matrix2::identity(),
                sky_point,
                confidence: 1.0,
                inliers: vec![p0, p1],
                method: Method::Region,
            };
            let got = horizon_down(&cam, &hz).unwrap();
            assert!((got - d).norm() < 1e-9, "{got} vs {d}");
            // the search's frame: its normal points to the ground's side of the line
            let f = horizon_frame(&hz, &cam).unwrap();
            let ground = cam.project(&(ahead + 0.2 * d)).unwrap();
            assert!((ground - f.origin).dot(&f.down) > 0.0);
            assert!((sky_point - f.origin).dot(&f.down) < 0.0);
            assert!(f.along.x >= 0.0);
        }
    }

    #[test]
    fn the_tilt_between_two_downs_is_the_angle_of_their_image_plane_parts() {
        let a = Vector3::new(0.0, 1.0, 0.5);
        let b = Vector3::new(1.0, 1.0, -0.3);
        assert!((tilt_between(&a, &b).unwrap() - 45f64.to_radians()).abs() < 1e-12);
        assert!(tilt_between(&Vector3::z(), &b).is_none());
    }
}
