//! MAVLink-facing state machines, pure (STYLE.md 8): parameters, missions, commands, streams.
//!
//! They speak the project's own types, not rust-mavlink's: `src/link` translates at the edge
//! (STYLE.md 4). Each is written as `handle(event, now_s) -> Vec<Outgoing>` with named timeouts
//! in seconds of the daemon's one clock (simulated time in lockstep and batch).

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

/// ndscd's own identity on the ground links (sysid 1, compid 1, like PX4).
pub const OURS: Endpoint = Endpoint {
    system_id: 1,
    component_id: 1,
};

/// PX4's `evaluate_target_ok`: a message is for us when it targets our system (or all, 0) and
/// our component (or all, 0). pymavlink's default target component is 0.
pub fn targets_us(target_system: u8, target_component: u8) -> bool {
    (target_system == 0 || target_system == OURS.system_id)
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
        assert!(targets_us(1, 1));
        assert!(targets_us(0, 0));
        assert!(targets_us(1, 0));
        assert!(!targets_us(2, 1));
        assert!(!targets_us(1, 190));
    }
}
