//! The fly runtime's work on one frame, with no I/O: detect the marker, put the landing point in
//! the frame the autopilot wants at the vehicle's state at capture time, and build the message.
//! The command line times it, sends the message and logs the outcome.

use crate::dialect::LANDING_TARGET_DATA;
use crate::landing_target::{landing_target, Autopilot, NotSent, Sighting, VehicleAtCapture};
use crate::timesync::ClockOffset;
use crate::vehicle::{MaxAge, VehicleState};
use alight_detect::target::{TargetDetector, TargetParams};
use alight_detect::DetectError;
use alight_geometry::polygon::centroid;
use alight_geometry::target::Marker;
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::Vector3;

/// One frame's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameOutcome {
    /// The landing point in camera coordinates, metres, when the marker was found.
    pub point_cam_m: Option<Vector3<f64>>,
    /// Regions the detector looked at.
    pub candidates: usize,
    /// The message to send, when there is one.
    pub message: Option<LANDING_TARGET_DATA>,
    /// Why a found marker gives no message.
    pub not_sent: Option<NotSent>,
}

/// The VTOL frame path: the landing-target detector and the message for one autopilot.
pub struct VtolFramePath {
    detector: TargetDetector,
    autopilot: Autopilot,
    landing_point: Vector3<f64>,
    extent_m: f64,
    max_age: MaxAge,
}

impl VtolFramePath {
    /// A path for frames of `camera` looking for the marker of `params`, for `autopilot`.
    ///
    /// # Errors
    /// The detector's, when it cannot be set up for this camera and marker.
    pub fn new(
        camera: &Camera,
        params: TargetParams,
        autopilot: Autopilot,
    ) -> Result<Self, DetectError> {
        let marker: &Marker = &params.expected.marker;
        let c = centroid(&marker.outline).unwrap_or(nalgebra::Point2::origin());
        let extent_m = marker.extent_m();
        Ok(VtolFramePath {
            detector: TargetDetector::new(camera, params)?,
            autopilot,
            landing_point: Vector3::new(c.x, c.y, 0.0),
            extent_m,
            max_age: MaxAge::default(),
        })
    }

    /// Runs one frame captured at `capture_us` (our clock, microseconds).
    ///
    /// # Errors
    /// The detector's, for a frame of the wrong size.
    pub fn process(
        &mut self,
        frame: &GrayImage,
        capture_us: i64,
        vehicle: &VehicleState,
        clock: &ClockOffset,
    ) -> Result<FrameOutcome, DetectError> {
        let found = self.detector.detect(frame)?;
        let candidates = found.candidates;
        // the pose also when withheld for its mirror ambiguity: the two planar solutions differ
        // in tilt, hardly in where the landing point is
        let Some(target) = found.target else {
            return Ok(FrameOutcome {
                point_cam_m: None,
                candidates,
                message: None,
                not_sent: None,
            });
        };
        let pose = target.fit.pose;
        let sighting = Sighting {
            point_cam_m: pose.to_cam(&self.landing_point),
            cam_from_target: pose.rotation,
            extent_m: self.extent_m,
        };
        let at_capture = vehicle
            .attitude_at(capture_us, clock, &self.max_age)
            .zip(vehicle.local_at(capture_us, &self.max_age))
            .map(|(attitude, local)| VehicleAtCapture {
                attitude,
                position_ned_m: local.position_ned_m,
            });
        let message = self
            .autopilot
            .stamp(capture_us, clock)
            .ok_or(NotSent::NoClock)
            .and_then(|t| {
                landing_target(
                    self.autopilot,
                    &sighting,
                    at_capture.as_ref(),
                    t.max(0) as u64,
                )
            });
        let (message, not_sent) = match message {
            Ok(m) => (Some(m), None),
            Err(e) => (None, Some(e)),
        };
        Ok(FrameOutcome {
            point_cam_m: Some(sighting.point_cam_m),
            candidates,
            message,
            not_sent,
        })
    }
}
