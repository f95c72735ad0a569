//! MAVLink-facing state machines, pure (no sockets, clock or files): parameters, missions,
//! commands, streams.
//!
//! They speak the project's own types, not rust-mavlink's: `src/link` translates at the edge.
//! Each is written as `handle(event, now_s) -> Vec<Outgoing>` with named timeouts in seconds of
//! the daemon's one clock (simulated time in lockstep and batch).
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`Endpoint`], our own ([`OURS`]), [`targets_us`], [`StatusText`] and its [`Severity`] |
//! | `identity.rs` | who ndscd says it is: PX4's identity and its mode encoding in HEARTBEAT.custom_mode |
//! | `commands.rs` | COMMAND_LONG / COMMAND_INT / SET_MODE decoded into what the vehicle or the link must do, one ack each |
//! | `params.rs` | the parameter protocol: list, read and set over the vehicle's registry |
//! | `mission/` | the mission protocol: upload, download, clear, set current, progress to the ground |
//! | `streams.rs` | the telemetry streams: which message is due when |
//! | `router.rs` | the ground router: every ground message to its machine or the autopilot, every reply to its link |

pub mod commands;
pub mod identity;
pub mod mission;
pub mod params;
pub mod router;
pub mod streams;

/// A MAVLink endpoint: who sent a message, or who it is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Endpoint {
    /// MAVLink system id.
    pub system_id: u8,
    /// MAVLink component id.
    pub component_id: u8,
}

/// ndscd's own identity on the ground links: sysid 1, compid 1, like PX4.
pub const OURS: Endpoint = Endpoint {
    system_id: 1,
    component_id: 1,
};

/// PX4's addressing of commands, parameters and missions (`evaluate_target_ok` in
/// src/modules/mavlink/mavlink_receiver.cpp, the parameter manager's and the mission manager's
/// `CHECK_SYSID_COMPID_MISSION`): a message is for the vehicle `system_id` when it targets that
/// system exactly and our component or all (0); a broadcast system (0) is not taken. In a
/// fleet each vehicle checks with its own id. pymavlink's default target component is 0.
pub fn targets_us(system_id: u8, target_system: u8, target_component: u8) -> bool {
    target_system == system_id && (target_component == 0 || target_component == OURS.component_id)
}

/// PX4's addressing of setpoints and MAVFTP (`handle_message_set_position_target_*`,
/// `MavlinkFTP::handle_message`): our system or every system (0), our component or all (0).
pub fn targets_us_or_all(system_id: u8, target_system: u8, target_component: u8) -> bool {
    (target_system == 0 || target_system == system_id)
        && (target_component == 0 || target_component == OURS.component_id)
}

/// STATUSTEXT severity (MAV_SEVERITY values).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Severity {
    Emergency = 0,
    Alert = 1,
    Critical = 2,
    Error = 3,
    Warning = 4,
    Notice = 5,
    Info = 6,
    Debug = 7,
}

/// A STATUSTEXT to send (at most 50 characters are carried in one message; the link splits or
/// truncates).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StatusText {
    pub severity: Severity,
    pub text: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addressing_follows_px4() {
        assert!(targets_us(1, 1, 1));
        assert!(targets_us(1, 1, 0));
        // A broadcast system is not taken by commands, parameters and missions.
        assert!(!targets_us(1, 0, 0));
        assert!(!targets_us(1, 2, 1));
        assert!(!targets_us(1, 1, 190));
        // Vehicle 3 of a fleet.
        assert!(targets_us(3, 3, 0));
        assert!(!targets_us(3, 1, 0));
        // Setpoints and MAVFTP take the broadcast too.
        assert!(targets_us_or_all(3, 0, 0));
        assert!(targets_us_or_all(3, 3, 1));
        assert!(!targets_us_or_all(3, 2, 0));
        assert!(!targets_us_or_all(1, 0, 190));
    }
}
