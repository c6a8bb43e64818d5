//! The fly runtime's work on one frame, with no I/O: detect the marker, put the landing point in
//! the frame the autopilot wants at the vehicle's state at capture time, and build the message.
//! The command line times it, sends the message and logs the outcome.

use crate::dialect::LANDING_TARGET_DATA;
use crate::landing_target::{landing_target, Autopilot, NotSent, Sighting, VehicleAtCapture};
use crate::timesync::ClockOffset;
use crate::vehicle::{MaxAge, VehicleState};
use alight_detect::target::bands::HeightBands;
use alight_detect::target::{Target, TargetParams};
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
    /// The marker found.
    pub target: Option<Target>,
}

/// A sighting this recent chooses the next frame's detector band by its height, microseconds.
const RECENT_SIGHTING_US: i64 = 1_000_000;

/// The VTOL frame path: the landing-target detector and the message for one autopilot.
///
/// An altitude range wider than a factor of three is covered by bands of detectors
/// ([`HeightBands`]): a frame goes to the band of the last sighting's height when it is recent,
/// else of the autopilot's downward range when it sends one, else to each band in turn until the
/// marker is seen.
pub struct VtolFramePath {
    bands: HeightBands,
    /// The last sighting: its capture time (our clock, microseconds) and height, metres.
    last_sighting: Option<(i64, f64)>,
    /// The band the next frame without a height tries.
    next_band: usize,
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
            bands: HeightBands::new(camera, &params)?,
            last_sighting: None,
            next_band: 0,
            autopilot,
            landing_point: Vector3::new(c.x, c.y, 0.0),
            extent_m,
            max_age: MaxAge::default(),
        })
    }

    /// The detector band for a frame captured at `capture_us`.
    fn band_for(&mut self, capture_us: i64, vehicle: &VehicleState) -> usize {
        let recent = self
            .last_sighting
            .filter(|(t, _)| (capture_us - t).abs() <= RECENT_SIGHTING_US);
        let range = vehicle
            .range_m
            .filter(|r| (capture_us - r.received_us).abs() <= self.max_age.position_us);
        match (recent, range) {
            (Some((_, h)), _) => self.bands.index_for(h),
            (None, Some(r)) => self.bands.index_for(r.value),
            (None, None) => {
                let k = self.next_band % self.bands.len();
                self.next_band = (k + 1) % self.bands.len();
                k
            }
        }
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
        let band = self.band_for(capture_us, vehicle);
        let found = self.bands.band(band).detect(frame)?;
        let candidates = found.candidates;
        // the pose also when withheld for its mirror ambiguity: the two planar solutions differ
        // in tilt, hardly in where the landing point is
        let Some(target) = found.target else {
            return Ok(FrameOutcome {
                point_cam_m: None,
                candidates,
                message: None,
                not_sent: None,
                target: None,
            });
        };
        let pose = target.fit.pose;
        let point_cam_m = pose.to_cam(&self.landing_point);
        if point_cam_m.z.is_finite() && point_cam_m.z > 0.0 {
            self.last_sighting = Some((capture_us, point_cam_m.z));
        }
        let sighting = Sighting {
            point_cam_m,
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
            target: Some(target),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_detect::target::Expected;
    use alight_sim::render::RenderParams;
    use alight_sim::scenario::{frame_rng, shoot, target_scene, TargetOptions};
    use alight_sim::vtol::vtol_camera;

    /// A downward frame of the T from `height_m`, level, and where the landing point truly is.
    fn frame_at(height_m: f64, seed: u64) -> GrayImage {
        let cam = vtol_camera();
        let o = TargetOptions {
            altitude_m: (height_m, height_m),
            max_tilt_deg: 0.0,
            no_target_fraction: 0.0,
            glare_fraction: 0.0,
            ..TargetOptions::default()
        };
        let mut rng = frame_rng(seed, 0);
        let (scene, _) = target_scene(&cam, &o, &mut rng, "");
        shoot(&scene, &cam, &RenderParams::default(), &mut rng).unwrap()
    }

    #[test]
    fn a_wide_height_range_is_searched_band_by_band_then_followed() {
        let p = TargetParams {
            expected: Expected {
                altitude_m: (0.4, 10.0),
                max_tilt_deg: 25.0,
                ..Expected::default()
            },
            ..TargetParams::default()
        };
        let cam = vtol_camera();
        let vehicle = VehicleState::new();
        let clock = ClockOffset::new();
        for (h, seed) in [(8.0, 3), (1.5, 4)] {
            let mut path = VtolFramePath::new(&cam, p.clone(), Autopilot::Ardupilot).unwrap();
            let bands = path.bands.len();
            assert!(bands >= 4, "{bands} bands for 0.4-10 m");
            let img = frame_at(h, seed);
            // no height known: each band in turn, until one sees the T
            let first = (0..bands)
                .position(|k| {
                    let out = path.process(&img, k as i64 * 100_000, &vehicle, &clock);
                    out.unwrap().point_cam_m.is_some()
                })
                .unwrap_or_else(|| panic!("the T at {h} m was not found in any band"));
            let z = path.last_sighting.unwrap().1;
            assert!((z - h).abs() < 0.05 * h, "sighting height {z} for {h} m");
            // then the sighting's band, every frame
            for k in 0..3 {
                let t = (first + 1 + k) as i64 * 100_000;
                let out = path.process(&img, t, &vehicle, &clock).unwrap();
                assert!(out.point_cam_m.is_some(), "{h} m, frame {k} after");
            }
        }
    }
}
