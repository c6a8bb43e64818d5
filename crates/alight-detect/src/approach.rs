//! A runway approach's looking: which detector reads which frame, and the fixes they give the
//! estimator. The same in the simulator and beside an autopilot.
//!
//! - A horizon frame goes to the horizon tracker (the region method's search, then its
//!   refinement around the last line).
//! - A runway frame goes to the runway tracker while the last runway was found and the estimate
//!   has not refused too many fixes in a row; otherwise to a fresh search, below the tracked
//!   horizon alone once there is an estimate (that horizon has passed the estimator's attitude
//!   gate, and a search below each candidate skyline costs most of a hard frame).
//! - Once the estimate puts the threshold under the nose, the runway detector has nothing left
//!   to fit: runway frames go to the horizon, which keeps the attitude.
//!
//! A runway fix's sigmas are the fit's doubled (its covariance ignores correlated edge errors)
//! and at least a metre.

use crate::horizon::region::RegionParams;
use crate::horizon::tracker::HorizonTracker;
use crate::horizon::Horizon;
use crate::runway::{Runway, RunwayDetector, RunwayParams};
use alight_geometry::attitude::attitude_from_horizon;
use alight_geometry::frames::{attitude_from_world_from_cam, Mount};
use alight_geometry::measurement::{HorizonFix, RunwayFix};
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::Vector3;

/// How the looking is steered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachParams {
    /// Runway fixes refused in a row before the runway is searched for afresh.
    pub refusals_before_search: usize,
    /// Tracked horizon frames between whole-frame searches (a tracked line the estimator
    /// refuses starts a search at once, [`ApproachVision::horizon_refused`]).
    pub horizon_search_every: u32,
}

impl Default for ApproachParams {
    fn default() -> Self {
        ApproachParams {
            refusals_before_search: 3,
            horizon_search_every: 100,
        }
    }
}

/// What the estimator says that steers the looking.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavHint {
    /// There is an estimate.
    pub has_estimate: bool,
    /// Runway fixes it refused in a row.
    pub refusals: usize,
    /// The threshold is still ahead in the view (false once it has passed under the nose).
    pub threshold_in_view: bool,
    /// Its height above the runway, metres (the horizon's dip).
    pub height_m: Option<f64>,
}

/// What one runway frame gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayFrame {
    /// The runway's fix, when found.
    pub runway: Option<RunwayFix>,
    /// The horizon's, when the frame went to the horizon (threshold under the nose).
    pub horizon: Option<HorizonFix>,
    /// The frame went to a fresh search, not the tracker.
    pub searched: bool,
    /// The frame went to the horizon.
    pub to_horizon: bool,
}

/// The detectors of an approach and which of them is reading.
pub struct ApproachVision {
    p: ApproachParams,
    camera: Camera,
    runway: RunwayDetector,
    horizon: HorizonTracker,
    tracking: bool,
    last_runway: Option<Runway>,
    last_went_to_runway: bool,
}

impl ApproachVision {
    /// Detectors for a forward `camera` looking for the runway of `runway`.
    pub fn new(p: ApproachParams, runway: RunwayParams, camera: Camera) -> Self {
        let mut horizon =
            HorizonTracker::new(RegionParams::first_step_only(), camera.width, camera.height);
        horizon.reinit_every = p.horizon_search_every;
        // the estimator gates each horizon against the gyro-held attitude instead
        horizon.max_move_px = f64::INFINITY;
        // and carries the attitude through a frame without a line on its own: a coasted line
        // would only stand in for its prediction, as the runway search's horizon among others
        horizon.max_coast = 0;
        ApproachVision {
            p,
            camera,
            runway: RunwayDetector::new(runway, camera),
            horizon,
            tracking: false,
            last_runway: None,
            last_went_to_runway: false,
        }
    }

    /// The horizon tracker (a caller that renders only the rows it reads needs it).
    pub fn horizon_mut(&mut self) -> &mut HorizonTracker {
        &mut self.horizon
    }

    /// What the detectors found on the last frame: the horizon (the runway detector's own on a
    /// runway frame) and the runway.
    pub fn seen(&self) -> (Option<&Horizon>, Option<&Runway>) {
        if self.last_went_to_runway {
            let runway = self.last_runway.as_ref();
            (runway.and_then(|r| r.horizon.as_ref()), runway)
        } else {
            (self.horizon.last(), None)
        }
    }

    /// The estimator refused the last horizon: the tracker follows something else, and
    /// searches afresh.
    pub fn horizon_refused(&mut self) {
        self.horizon.reset();
    }

    /// The fix of a horizon found on a frame exposed at `capture_us`.
    pub fn horizon_fix(
        &self,
        found: &Horizon,
        capture_us: i64,
        height_m: Option<f64>,
    ) -> Option<HorizonFix> {
        let a = attitude_from_horizon(
            &self.camera,
            &Mount::Forward,
            &found.line,
            &found.covariance,
            &found.sky_point,
            height_m,
        )?;
        Some(HorizonFix {
            capture_us,
            roll: a.roll,
            pitch: a.pitch,
        })
    }

    /// A horizon frame exposed at `capture_us`.
    pub fn horizon_frame(
        &mut self,
        frame: &GrayImage,
        capture_us: i64,
        hint: &NavHint,
    ) -> Option<HorizonFix> {
        self.last_went_to_runway = false;
        let found = self
            .horizon
            .step(frame, crate::Frames::Sequence)
            .ok()
            .flatten()?;
        // a coasted line is the track's prediction, not a measurement: no fix
        if self.horizon.coasted() > 0 {
            return None;
        }
        self.horizon_fix(&found, capture_us, hint.height_m)
    }

    /// A runway frame exposed at `capture_us`.
    pub fn runway_frame(
        &mut self,
        frame: &GrayImage,
        capture_us: i64,
        hint: &NavHint,
    ) -> RunwayFrame {
        if !hint.threshold_in_view {
            self.tracking = false;
            self.last_runway = None;
            return RunwayFrame {
                runway: None,
                horizon: self.horizon_frame(frame, capture_us, hint),
                searched: false,
                to_horizon: true,
            };
        }
        self.last_went_to_runway = true;
        let fresh = !(self.tracking && hint.refusals < self.p.refusals_before_search);
        let found = if !fresh {
            self.runway.track(frame)
        } else {
            match (hint.has_estimate, self.horizon.last()) {
                (true, Some(hz)) => self.runway.detect_under(frame, hz),
                _ => self.runway.detect(frame),
            }
        };
        self.last_runway = found.ok().flatten();
        let runway = match &self.last_runway {
            Some(r) => {
                self.tracking = true;
                let (_, lin) = r.sigmas;
                Some(RunwayFix {
                    capture_us,
                    position_m: r.fit.pose.camera_position(),
                    sigma_m: Vector3::new(lin[0], lin[1], lin[2]).map(|v| (2.0 * v).max(1.0)),
                    attitude: attitude_from_world_from_cam(
                        &r.fit.pose.rotation.inverse(),
                        &Mount::Forward,
                    ),
                    fresh,
                })
            }
            None => {
                self.tracking = false;
                None
            }
        };
        RunwayFrame {
            runway,
            horizon: None,
            searched: fresh,
            to_horizon: false,
        }
    }
}
