//! FlightGear's view as the closed loop's camera ([`crate::vision_nav::FrameSource`]): each
//! frame the loop asks for is FlightGear's own rendering from the camera's pose, placed in
//! FlightGear's world by the runway's frame on the earth ([`super::placement`]). FlightGear is
//! started at the first frame (its scenery loaded and settled there) and stepped only for the
//! frames the loop takes, so a flight's frames do not depend on how fast FlightGear draws.

use super::native_fdm::Placement;
use super::session::{FlightGear, ViewParams};
use super::{placement, Runway};
use crate::render::CameraPose;
use crate::vision_nav::FrameSource;
use crate::SimError;
use alight_image::GrayImage;
use std::path::PathBuf;

/// A FlightGear view of one runway's world.
pub struct FlightGearEye {
    view: ViewParams,
    work: PathBuf,
    runway: Runway,
    session: Option<FlightGear>,
    /// Frames FlightGear has rendered for the loop.
    pub frames: usize,
    /// Wall seconds FlightGear took to start and settle.
    pub start_s: f64,
}

impl FlightGearEye {
    /// A view of `runway` as `view` sets it, FlightGear's files under `work`; nothing runs
    /// until the first frame.
    pub fn new(view: ViewParams, work: PathBuf, runway: Runway) -> FlightGearEye {
        FlightGearEye {
            view,
            work,
            runway,
            session: None,
            frames: 0,
            start_s: 0.0,
        }
    }

    fn session(&mut self, at: &Placement) -> Result<&mut FlightGear, SimError> {
        if self.session.is_none() {
            let clock = std::time::Instant::now();
            let fg = FlightGear::start(&self.view, &self.work, at).map_err(fault)?;
            self.start_s = clock.elapsed().as_secs_f64();
            self.session = Some(fg);
        }
        Ok(self.session.as_mut().expect("started above"))
    }
}

fn fault(e: super::session::FlightGearError) -> SimError {
    SimError::FlightModel {
        reason: format!("FlightGear's view: {e}"),
    }
}

impl FrameSource for FlightGearEye {
    fn frame(&mut self, pose: &CameraPose) -> Result<GrayImage, SimError> {
        let at = placement(&self.runway.frame, pose);
        let rgb = self.session(&at)?.shoot(&at).map_err(fault)?;
        self.frames += 1;
        // the luma as the detectors read colour files (ITU-R BT.601)
        let mut gray = GrayImage::new(rgb.width(), rgb.height());
        alight_image::io::rgb_to_gray(&rgb, &mut gray).map_err(|e| SimError::FlightModel {
            reason: format!("FlightGear's frame: {e}"),
        })?;
        Ok(gray)
    }
}
