//! alight's link to the aircraft: MAVLink 2 (the `mavlink` crate, dialect ardupilotmega, which
//! holds common) to PX4 and ArduPilot, video sources, and the fly runtime's frame path.
//!
//! - [`timesync`]: the autopilot's clock from TIMESYNC round trips;
//! - [`vehicle`]: the autopilot's attitude, position and range, kept with their times;
//! - [`landing_target`]: LANDING_TARGET as PX4 and ArduPilot each take it;
//! - [`frame_path`]: one frame from pixels to the message, without I/O;
//! - [`fixed_wing`]: SET_ATTITUDE_TARGET and ODOMETRY from the runway-relative estimate;
//! - [`video`]: Y4M on standard input, or ffmpeg for files, devices and network streams;
//! - [`stream_clock`]: a stream's frame timestamps on our clock;
//! - [`heartbeat`]: our HEARTBEAT as an onboard computer.
//!
//! Times are microseconds of the caller's monotonic clock unless a name says otherwise; nothing
//! here reads a clock.
#![deny(missing_docs)]

pub mod connection;
pub mod fixed_wing;
pub mod frame_path;
pub mod landing_target;
pub mod stream_clock;
pub mod timesync;
pub mod vehicle;
pub mod video;

pub use mavlink;
/// The MAVLink dialect in use (ardupilotmega, a superset of common).
pub use mavlink::dialects::ardupilotmega as dialect;

/// Our HEARTBEAT and header, as an onboard computer.
pub mod heartbeat {
    use crate::dialect::{
        MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    };

    /// MAV_COMP_ID_ONBOARD_COMPUTER.
    pub const COMPONENT_ID: u8 = 191;

    /// The HEARTBEAT an onboard computer sends at 1 Hz.
    pub fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    /// The header of our messages: the vehicle's system id (so that the autopilot takes them as
    /// its own companion's), our component id, and the running sequence number.
    pub fn header(system_id: u32, sequence: u8) -> mavlink::MavHeader {
        mavlink::MavHeader {
            system_id,
            component_id: COMPONENT_ID,
            sequence,
        }
    }
}
