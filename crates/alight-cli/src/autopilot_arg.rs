//! The autopilot on the other end of a MAVLink link, as `--autopilot` names it.

use alight_link::landing_target::Autopilot;
use clap::ValueEnum;

/// The autopilot on the other end of the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AutopilotArg {
    /// PX4: LANDING_TARGET in MAV_FRAME_LOCAL_NED.
    Px4,
    /// ArduPilot: LANDING_TARGET in MAV_FRAME_BODY_FRD.
    Ardupilot,
}

impl From<AutopilotArg> for Autopilot {
    fn from(a: AutopilotArg) -> Autopilot {
        match a {
            AutopilotArg::Px4 => Autopilot::Px4,
            AutopilotArg::Ardupilot => Autopilot::Ardupilot,
        }
    }
}
