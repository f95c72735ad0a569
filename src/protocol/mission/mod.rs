//! The MAVLink mission protocol as a pure state machine: upload, download, clear, set current,
//! MISSION_CURRENT and MISSION_ITEM_REACHED, in the project's own message types. The mission
//! store it fills and serves is the autopilot's, borrowed for each call.
//!
//! Files: [`messages`] (the message mirrors), [`transfer`] (upload, download, clear and their
//! timeouts), [`progress`] (the run state behind MISSION_CURRENT, set current).
//!
//! One transfer at a time, the partner's ids recorded (PX4's `MavlinkMissionManager`). The link
//! decodes each MISSION_* message into an [`Incoming`] after checking its target with
//! [`super::targets_us`]; the router calls [`MissionProtocol::handle`] with the store and the
//! sender, and [`MissionProtocol::poll`] every tick for the timeouts. Times are seconds of the daemon's one
//! clock (simulated time in lockstep and batch).
//!
//! Behaviours and where they come from:
//! - Upload: MISSION_COUNT -> we request every item with MISSION_REQUEST_INT (never the plain
//!   MISSION_REQUEST: MAVSDK answers that with MAV_MISSION_UNSUPPORTED), re-requesting after
//!   [`ITEM_RETRY_S`] (PX4's `MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT`, 250 ms, the per-item timeout
//!   QGC uses too), at most [`MAX_ITEM_RETRIES`] times per item (QGC's retry count), and giving up
//!   after [`PROTOCOL_TIMEOUT_S`] of partner silence (PX4's `MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT`,
//!   5 s). Each item is decoded and validated as it arrives; the first refusal ends the transfer
//!   with its MAV_MISSION_RESULT and the old mission stays. The mission replaces the stored one
//!   only when the last item passed and the whole mission validated (DO_JUMP targets).
//! - Duplicate items (our re-request crossed the partner's answer) are ignored: answering each
//!   duplicate with a request would double the traffic on every retry. An item ahead of the one
//!   expected is answered by re-requesting the expected one.
//! - A MISSION_COUNT from the same partner mid-upload restarts the upload (PX4 answers ERROR
//!   unless nothing arrived yet; restarting is what the partner wants when it starts over).
//! - Another partner mid-transfer gets MISSION_ACK DENIED and a STATUSTEXT; the transfer goes on.
//! - The final ACCEPTED is repeated if the partner sends the last item again (its copy of our ACK
//!   was lost) within [`PROTOCOL_TIMEOUT_S`].
//! - Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT (or MISSION_REQUEST)
//!   for any seq in range is served with MISSION_ITEM_INT (the link sends MISSION_ITEM for a
//!   plain request: [`Outgoing::Item::int_form`]) until the partner's MISSION_ACK, or until
//!   [`PROTOCOL_TIMEOUT_S`] of silence (PX4). A seq out of range ends the download with
//!   MAV_MISSION_INVALID_SEQUENCE.
//! - Fence (1) and rally (2) missions go through the same upload, download and clear, into the
//!   vehicle's fence and rally stores ([`PlanStore::geo`]; validation in
//!   `crate::vehicle::geofence`): an item is checked as it arrives, the whole fence when the last
//!   one passed (polygon vertex counts, home not excluded: MAV_MISSION_INVALID_PARAM1 /
//!   MAV_MISSION_INVALID with a STATUSTEXT saying why), and any refusal keeps the old store.
//!   Over a mission store alone (no fence or rally stores) a non-empty upload is refused with
//!   MAV_MISSION_UNSUPPORTED (what PX4's mission manager answers for a mission type it does not
//!   handle) and a download gets MISSION_COUNT 0 of that type, so no client waits for a timeout.
//! - MISSION_CLEAR_ALL -> MISSION_ACK ACCEPTED, clearing the store of its type (ALL: every one); MISSION_SET_CURRENT (and the DO_SET_MISSION_CURRENT
//!   command through [`MissionProtocol::set_current`]) -> MISSION_CURRENT.
// Untrusted bytes (network, files) must never panic here: a bad message is refused, never fatal.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod messages;
mod progress;
mod transfer;

#[cfg(test)]
pub(crate) mod tests;

pub use messages::*;
pub use transfer::{
    GeoStores, MissionProtocol, MissionTimeouts, PlanStore, PlanStores, ITEM_RETRY_S,
    MAX_ITEM_RETRIES, PROTOCOL_TIMEOUT_S,
};
