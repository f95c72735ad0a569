//! The MAVLink mission protocol as a pure state machine (STYLE.md 8): upload, download, clear,
//! set current, MISSION_CURRENT and MISSION_ITEM_REACHED, in the project's own message types.
//!
//! One transfer at a time, the partner's ids recorded (PX4's `MavlinkMissionManager`). The link
//! decodes each MISSION_* message into an [`Incoming`] after checking its target with
//! [`super::targets_us`], calls [`MissionProtocol::handle`] with the sender, and calls
//! [`MissionProtocol::poll`] every tick for the timeouts. Times are seconds of the daemon's one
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
//! - Fence (1) and rally (2) missions: this vehicle stores none. An upload of a non-empty one is
//!   refused with MAV_MISSION_UNSUPPORTED (what PX4's mission manager answers for a mission type
//!   it does not handle); a download gets MISSION_COUNT 0 of that type (what PX4 answers when no
//!   fence or rally points are stored), so neither QGC nor MAVSDK waits for a timeout; clearing
//!   them is ACCEPTED (there is nothing to clear).
//! - MISSION_CLEAR_ALL -> MISSION_ACK ACCEPTED; MISSION_SET_CURRENT (and the DO_SET_MISSION_CURRENT
//!   command through [`MissionProtocol::set_current`]) -> MISSION_CURRENT.
// Untrusted bytes (network, files) must never panic here (DESIGN.md, Bad input and faults).
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ndsc_link::mav;
use ndsc_link::mav::MavMissionResult as R;
use ndsc_link::mav::MissionState as S;

use super::{Endpoint, Severity, StatusText};
use crate::guidance::mission::MissionEvent;
use crate::vehicle::mission::{ItemError, ItemFields, MissionItem, MissionStore, MAX_ITEMS};

/// Re-request an item after this long without it [s] (PX4 MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT).
pub const ITEM_RETRY_S: f64 = 0.25;
/// Re-requests of one item before the upload is abandoned (QGC's mission retry count).
pub const MAX_ITEM_RETRIES: u32 = 5;
/// A transfer is abandoned after this long without a message from its partner [s]
/// (PX4 MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT).
pub const PROTOCOL_TIMEOUT_S: f64 = 5.0;

/// The protocol's timers, [`Default`] = the constants above. The daemon runs them on its one
/// clock (simulated time); it may lengthen them when the simulation runs much faster than the
/// ground station can answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionTimeouts {
    /// Re-request a missing item after this long [s].
    pub item_retry_s: f64,
    /// Re-requests of one item before giving up.
    pub max_item_retries: u32,
    /// Give up a transfer after this long without a message from the partner [s].
    pub protocol_timeout_s: f64,
}

impl Default for MissionTimeouts {
    fn default() -> Self {
        Self {
            item_retry_s: ITEM_RETRY_S,
            max_item_retries: MAX_ITEM_RETRIES,
            protocol_timeout_s: PROTOCOL_TIMEOUT_S,
        }
    }
}

/// MAV_MISSION_TYPE_MISSION.
pub const MISSION_TYPE_MISSION: u8 = mav::MavMissionType::MAV_MISSION_TYPE_MISSION as u8;
/// MAV_MISSION_TYPE_FENCE.
pub const MISSION_TYPE_FENCE: u8 = mav::MavMissionType::MAV_MISSION_TYPE_FENCE as u8;
/// MAV_MISSION_TYPE_RALLY.
pub const MISSION_TYPE_RALLY: u8 = mav::MavMissionType::MAV_MISSION_TYPE_RALLY as u8;
/// MAV_MISSION_TYPE_ALL (MISSION_CLEAR_ALL only).
pub const MISSION_TYPE_ALL: u8 = mav::MavMissionType::MAV_MISSION_TYPE_ALL as u8;

/// MAV_MISSION_RESULT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum MissionResult {
    Accepted = R::MAV_MISSION_ACCEPTED as u8,
    Error = R::MAV_MISSION_ERROR as u8,
    UnsupportedFrame = R::MAV_MISSION_UNSUPPORTED_FRAME as u8,
    Unsupported = R::MAV_MISSION_UNSUPPORTED as u8,
    NoSpace = R::MAV_MISSION_NO_SPACE as u8,
    Invalid = R::MAV_MISSION_INVALID as u8,
    InvalidParam1 = R::MAV_MISSION_INVALID_PARAM1 as u8,
    InvalidParam2 = R::MAV_MISSION_INVALID_PARAM2 as u8,
    InvalidParam3 = R::MAV_MISSION_INVALID_PARAM3 as u8,
    InvalidParam4 = R::MAV_MISSION_INVALID_PARAM4 as u8,
    InvalidParam5X = R::MAV_MISSION_INVALID_PARAM5_X as u8,
    InvalidParam6Y = R::MAV_MISSION_INVALID_PARAM6_Y as u8,
    InvalidParam7 = R::MAV_MISSION_INVALID_PARAM7 as u8,
    InvalidSequence = R::MAV_MISSION_INVALID_SEQUENCE as u8,
    Denied = R::MAV_MISSION_DENIED as u8,
    OperationCancelled = R::MAV_MISSION_OPERATION_CANCELLED as u8,
}

impl From<&ItemError> for MissionResult {
    fn from(e: &ItemError) -> Self {
        match *e {
            ItemError::UnsupportedCommand(_) => MissionResult::Unsupported,
            ItemError::UnsupportedFrame { .. } => MissionResult::UnsupportedFrame,
            ItemError::InvalidParam { index, .. } => match index {
                1 => MissionResult::InvalidParam1,
                2 => MissionResult::InvalidParam2,
                3 => MissionResult::InvalidParam3,
                4 => MissionResult::InvalidParam4,
                5 => MissionResult::InvalidParam5X,
                6 => MissionResult::InvalidParam6Y,
                7 => MissionResult::InvalidParam7,
                _ => MissionResult::Invalid,
            },
            ItemError::JumpOutOfMission { .. } => MissionResult::InvalidSequence,
            ItemError::TooMany(_) => MissionResult::NoSpace,
        }
    }
}

/// MISSION_STATE (MISSION_CURRENT.mission_state).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum MissionState {
    Unknown = S::MISSION_STATE_UNKNOWN as u8,
    NoMission = S::MISSION_STATE_NO_MISSION as u8,
    NotStarted = S::MISSION_STATE_NOT_STARTED as u8,
    Active = S::MISSION_STATE_ACTIVE as u8,
    Paused = S::MISSION_STATE_PAUSED as u8,
    /// MAVSDK counts a mission as finished only when it sees this.
    Complete = S::MISSION_STATE_COMPLETE as u8,
}

/// MISSION_CURRENT.mission_mode: 0 unknown, 1 in mission mode, 2 suspended (not in mission mode).
pub const MISSION_MODE_UNKNOWN: u8 = 0;
/// In AUTO.MISSION.
pub const MISSION_MODE_IN_MISSION: u8 = 1;
/// Not in AUTO.MISSION.
pub const MISSION_MODE_SUSPENDED: u8 = 2;

/// MISSION_COUNT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionCount {
    pub count: u16,
    pub mission_type: u8,
}

/// MISSION_REQUEST_INT (and, as [`Incoming::Request`], the plain MISSION_REQUEST).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionRequestInt {
    pub seq: u16,
    pub mission_type: u8,
}

/// MISSION_ITEM_INT, the fields as MAVLink carries them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItemInt {
    pub seq: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// 1 = the current item.
    pub current: u8,
    /// 1 = continue after this item.
    pub autocontinue: u8,
    pub param1: f32,
    pub param2: f32,
    pub param3: f32,
    pub param4: f32,
    /// Latitude [deg * 1e7] (or local x, unsupported).
    pub x: i32,
    /// Longitude [deg * 1e7].
    pub y: i32,
    /// Altitude [m].
    pub z: f32,
    pub mission_type: u8,
}

impl MissionItemInt {
    /// THE LINK'S CONVERSION OF MISSION_ITEM (float latitude/longitude in degrees) into this
    /// form: x, y rounded to 1e-7 deg (MISSION_ITEM's f32 degrees carry about 1 m at most; the
    /// rounding adds at most 0.6 cm).
    #[allow(clippy::too_many_arguments)]
    pub fn from_float_item(
        seq: u16,
        frame: u8,
        command: u16,
        current: u8,
        autocontinue: u8,
        params: [f32; 4],
        x_deg: f32,
        y_deg: f32,
        z: f32,
        mission_type: u8,
    ) -> Self {
        let e7 = |d: f32| {
            let v = (d as f64 * 1e7).round();
            if v.is_finite() {
                v.clamp(i32::MIN as f64, i32::MAX as f64) as i32
            } else {
                i32::MAX // refused as out of range by the validation
            }
        };
        Self {
            seq,
            frame,
            command,
            current,
            autocontinue,
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            x: e7(x_deg),
            y: e7(y_deg),
            z,
            mission_type,
        }
    }

    /// Latitude, longitude [deg] for a reply in MISSION_ITEM (float) form.
    pub fn float_lat_lon_deg(&self) -> (f32, f32) {
        ((self.x as f64 * 1e-7) as f32, (self.y as f64 * 1e-7) as f32)
    }

    fn fields(&self) -> ItemFields {
        ItemFields {
            command: self.command,
            frame: self.frame,
            autocontinue: self.autocontinue != 0,
            params: [self.param1, self.param2, self.param3, self.param4],
            x: self.x,
            y: self.y,
            z: self.z,
        }
    }

    fn from_fields(seq: u16, f: &ItemFields, current: bool) -> Self {
        Self {
            seq,
            frame: f.frame,
            command: f.command,
            current: current as u8,
            autocontinue: f.autocontinue as u8,
            param1: f.params[0],
            param2: f.params[1],
            param3: f.params[2],
            param4: f.params[3],
            x: f.x,
            y: f.y,
            z: f.z,
            mission_type: MISSION_TYPE_MISSION,
        }
    }
}

/// MISSION_ACK (`type` is a MAV_MISSION_RESULT; a partner may send any value).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionAck {
    pub r#type: u8,
    pub mission_type: u8,
}

impl MissionAck {
    fn new(result: MissionResult, mission_type: u8) -> Self {
        Self {
            r#type: result as u8,
            mission_type,
        }
    }
}

/// MISSION_REQUEST_LIST.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionRequestList {
    pub mission_type: u8,
}

/// MISSION_CLEAR_ALL.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionClearAll {
    pub mission_type: u8,
}

/// MISSION_SET_CURRENT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionSetCurrent {
    pub seq: u16,
}

/// MISSION_CURRENT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionCurrent {
    pub seq: u16,
    /// Number of items (PX4 sends its count, 0 without a mission).
    pub total: u16,
    /// [`MissionState`] value.
    pub mission_state: u8,
    /// `MISSION_MODE_*`.
    pub mission_mode: u8,
}

/// MISSION_ITEM_REACHED.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissionItemReached {
    pub seq: u16,
}

/// A mission message received (target already checked by the link).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Incoming {
    Count(MissionCount),
    RequestInt(MissionRequestInt),
    /// Plain MISSION_REQUEST: served like REQUEST_INT, answered in MISSION_ITEM form.
    Request(MissionRequestInt),
    /// MISSION_ITEM_INT, or MISSION_ITEM converted by the link with
    /// [`MissionItemInt::from_float_item`].
    Item(MissionItemInt),
    Ack(MissionAck),
    RequestList(MissionRequestList),
    ClearAll(MissionClearAll),
    SetCurrent(MissionSetCurrent),
}

/// What changed in the store (for the vehicle: rebuild or retarget the mission guidance).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionChange {
    /// A new mission was accepted.
    Replaced,
    /// The mission was cleared.
    Cleared,
    /// The current item was set by the ground.
    CurrentSet(u16),
}

/// What to send, or what changed.
#[derive(Clone, Debug, PartialEq)]
pub enum Outgoing {
    Count {
        to: Endpoint,
        msg: MissionCount,
    },
    RequestInt {
        to: Endpoint,
        msg: MissionRequestInt,
    },
    Item {
        to: Endpoint,
        msg: MissionItemInt,
        /// false: the partner asked with a plain MISSION_REQUEST; send MISSION_ITEM.
        int_form: bool,
    },
    Ack {
        to: Endpoint,
        msg: MissionAck,
    },
    /// Broadcast.
    Current(MissionCurrent),
    /// Broadcast.
    ItemReached(MissionItemReached),
    StatusText(StatusText),
    /// Not a message: the store changed.
    Changed(MissionChange),
}

/// Why DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetCurrentError {
    #[error("item {seq} is not in the mission ({count} items)")]
    NotInMission { seq: u16, count: usize },
}

#[derive(Clone, Debug, PartialEq)]
enum Transfer {
    Idle,
    Receiving {
        partner: Endpoint,
        count: u16,
        items: Vec<MissionItem>,
        flagged_current: Option<u16>,
        last_sent_s: f64,
        last_recv_s: f64,
        retries: u32,
    },
    Sending {
        partner: Endpoint,
        mission_type: u8,
        count: u16,
        last_recv_s: f64,
    },
}

/// The mission protocol and the mission store it fills.
#[derive(Clone, Debug)]
pub struct MissionProtocol {
    store: MissionStore,
    transfer: Transfer,
    run_state: MissionState,
    mission_mode: u8,
    /// The last completed upload: partner, count, time [s], to repeat a lost final ACK.
    last_upload: Option<(Endpoint, u16, f64)>,
    timeouts: MissionTimeouts,
}

impl Default for MissionProtocol {
    fn default() -> Self {
        Self::new()
    }
}

fn text(severity: Severity, s: impl Into<String>) -> Outgoing {
    Outgoing::StatusText(StatusText {
        severity,
        text: s.into(),
    })
}

impl MissionProtocol {
    /// Empty store, idle.
    pub fn new() -> Self {
        Self {
            store: MissionStore::default(),
            transfer: Transfer::Idle,
            run_state: MissionState::NotStarted,
            mission_mode: MISSION_MODE_UNKNOWN,
            last_upload: None,
            timeouts: MissionTimeouts::default(),
        }
    }

    /// Empty store, idle, with other timers.
    pub fn with_timeouts(timeouts: MissionTimeouts) -> Self {
        Self {
            timeouts,
            ..Self::new()
        }
    }

    /// The stored mission.
    pub fn store(&self) -> &MissionStore {
        &self.store
    }

    /// Whether a transfer is in progress.
    pub fn busy(&self) -> bool {
        self.transfer != Transfer::Idle
    }

    /// The daemon reports how the mission is being flown (ACTIVE in AUTO.MISSION, PAUSED when
    /// left, COMPLETE at the end) and the mode (`MISSION_MODE_*`), for MISSION_CURRENT.
    pub fn set_run_state(&mut self, state: MissionState, mission_mode: u8) {
        self.run_state = state;
        self.mission_mode = mission_mode;
    }

    /// MISSION_CURRENT as it stands (streamed by the daemon at its rate, PX4: 1 Hz).
    pub fn mission_current(&self) -> MissionCurrent {
        let state = if self.store.is_empty() {
            MissionState::NoMission
        } else {
            self.run_state
        };
        MissionCurrent {
            seq: self.store.current(),
            total: self.store.len() as u16,
            mission_state: state as u8,
            mission_mode: self.mission_mode,
        }
    }

    /// The guidance reached item `seq`: MISSION_ITEM_REACHED.
    pub fn item_reached(&mut self, seq: u16) -> Vec<Outgoing> {
        vec![Outgoing::ItemReached(MissionItemReached { seq })]
    }

    /// The guidance moved on to item `seq`: MISSION_CURRENT at once.
    pub fn current_progressed(&mut self, seq: u16) -> Vec<Outgoing> {
        self.store.note_progress(seq);
        vec![Outgoing::Current(self.mission_current())]
    }

    /// What the mission guidance reported on one tick, as messages: MISSION_ITEM_REACHED for
    /// each reached item, MISSION_CURRENT on each change of the current item, and on
    /// `Complete` the run state COMPLETE with a MISSION_CURRENT saying so (what MAVSDK waits
    /// for).
    pub fn on_guidance_events(&mut self, events: &[MissionEvent]) -> Vec<Outgoing> {
        let mut out = Vec::new();
        for e in events {
            match *e {
                MissionEvent::ItemReached(seq) => out.extend(self.item_reached(seq)),
                MissionEvent::CurrentChanged(seq) => {
                    if self.run_state != MissionState::Complete {
                        self.run_state = MissionState::Active;
                    }
                    out.extend(self.current_progressed(seq));
                }
                MissionEvent::Complete => {
                    self.run_state = MissionState::Complete;
                    out.push(Outgoing::Current(self.mission_current()));
                }
            }
        }
        out
    }

    /// MISSION_SET_CURRENT, and the DO_SET_MISSION_CURRENT command (the command handler ACKs
    /// ACCEPTED on `Ok`, DENIED on `Err`).
    pub fn set_current(&mut self, seq: u16) -> Result<Vec<Outgoing>, SetCurrentError> {
        self.store
            .set_current(seq)
            .map_err(|()| SetCurrentError::NotInMission {
                seq,
                count: self.store.len(),
            })?;
        if self.run_state == MissionState::Complete {
            self.run_state = MissionState::NotStarted;
        }
        Ok(vec![
            Outgoing::Changed(MissionChange::CurrentSet(seq)),
            Outgoing::Current(self.mission_current()),
        ])
    }

    /// One received mission message from `from` at `now_s` [s].
    pub fn handle(&mut self, ev: Incoming, from: Endpoint, now_s: f64) -> Vec<Outgoing> {
        match ev {
            Incoming::Count(c) => self.on_count(c, from, now_s),
            Incoming::Item(it) => self.on_item(it, from, now_s),
            Incoming::RequestInt(r) => self.on_request(r, true, from, now_s),
            Incoming::Request(r) => self.on_request(r, false, from, now_s),
            Incoming::Ack(a) => self.on_ack(a, from),
            Incoming::RequestList(r) => self.on_request_list(r, from, now_s),
            Incoming::ClearAll(c) => self.on_clear(c, from),
            Incoming::SetCurrent(s) => match self.set_current(s.seq) {
                Ok(out) => out,
                Err(e) => vec![
                    text(Severity::Error, format!("Mission: {e}")),
                    Outgoing::Current(self.mission_current()),
                ],
            },
        }
    }

    /// Timeouts: re-request a lost item, abandon a silent transfer (the old mission stays).
    pub fn poll(&mut self, now_s: f64) -> Vec<Outgoing> {
        let to = self.timeouts;
        match &mut self.transfer {
            Transfer::Idle => Vec::new(),
            Transfer::Receiving {
                partner,
                items,
                last_sent_s,
                last_recv_s,
                retries,
                ..
            } => {
                let partner = *partner;
                if now_s - *last_recv_s >= to.protocol_timeout_s
                    || (now_s - *last_sent_s >= to.item_retry_s && *retries >= to.max_item_retries)
                {
                    let seq = items.len();
                    self.transfer = Transfer::Idle;
                    return vec![
                        Outgoing::Ack {
                            to: partner,
                            msg: MissionAck::new(
                                MissionResult::OperationCancelled,
                                MISSION_TYPE_MISSION,
                            ),
                        },
                        text(
                            Severity::Critical,
                            format!("Mission upload timed out at item {seq}: old mission kept"),
                        ),
                    ];
                }
                if now_s - *last_sent_s >= to.item_retry_s {
                    *retries += 1;
                    *last_sent_s = now_s;
                    return vec![Outgoing::RequestInt {
                        to: partner,
                        msg: MissionRequestInt {
                            seq: items.len() as u16,
                            mission_type: MISSION_TYPE_MISSION,
                        },
                    }];
                }
                Vec::new()
            }
            Transfer::Sending { last_recv_s, .. } => {
                if now_s - *last_recv_s >= to.protocol_timeout_s {
                    self.transfer = Transfer::Idle;
                    vec![text(
                        Severity::Warning,
                        "Mission download timed out: no ACK from the partner",
                    )]
                } else {
                    Vec::new()
                }
            }
        }
    }

    fn deny_busy(&self, to: Endpoint, mission_type: u8) -> Vec<Outgoing> {
        vec![
            Outgoing::Ack {
                to,
                msg: MissionAck::new(MissionResult::Denied, mission_type),
            },
            text(
                Severity::Warning,
                "Mission transfer busy with another partner",
            ),
        ]
    }

    fn partner(&self) -> Option<Endpoint> {
        match &self.transfer {
            Transfer::Idle => None,
            Transfer::Receiving { partner, .. } | Transfer::Sending { partner, .. } => {
                Some(*partner)
            }
        }
    }

    fn on_count(&mut self, c: MissionCount, from: Endpoint, now_s: f64) -> Vec<Outgoing> {
        if let Some(p) = self.partner() {
            if p != from {
                return self.deny_busy(from, c.mission_type);
            }
        }
        if c.mission_type != MISSION_TYPE_MISSION {
            let result = if c.count == 0 {
                MissionResult::Accepted
            } else {
                MissionResult::Unsupported
            };
            return vec![Outgoing::Ack {
                to: from,
                msg: MissionAck::new(result, c.mission_type),
            }];
        }
        // A new count from the transfer partner starts over.
        self.transfer = Transfer::Idle;
        if c.count as usize > MAX_ITEMS {
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::NoSpace, c.mission_type),
                },
                text(
                    Severity::Error,
                    format!("Mission of {} items refused: at most {MAX_ITEMS}", c.count),
                ),
            ];
        }
        if c.count == 0 {
            self.store.clear();
            self.run_state = MissionState::NotStarted;
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
                },
                Outgoing::Changed(MissionChange::Cleared),
            ];
        }
        self.transfer = Transfer::Receiving {
            partner: from,
            count: c.count,
            items: Vec::with_capacity(c.count as usize),
            flagged_current: None,
            last_sent_s: now_s,
            last_recv_s: now_s,
            retries: 0,
        };
        vec![Outgoing::RequestInt {
            to: from,
            msg: MissionRequestInt {
                seq: 0,
                mission_type: MISSION_TYPE_MISSION,
            },
        }]
    }

    fn on_item(&mut self, it: MissionItemInt, from: Endpoint, now_s: f64) -> Vec<Outgoing> {
        let Transfer::Receiving {
            partner,
            count,
            items,
            flagged_current,
            last_sent_s,
            last_recv_s,
            retries,
        } = &mut self.transfer
        else {
            // Idle (or downloading): the last item again means our final ACK was lost.
            if let Some((p, n, t)) = self.last_upload {
                if p == from && it.seq + 1 == n && now_s - t < self.timeouts.protocol_timeout_s {
                    return vec![Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
                    }];
                }
            }
            if self.partner().is_some_and(|p| p != from) {
                return self.deny_busy(from, it.mission_type);
            }
            return Vec::new();
        };
        if *partner != from {
            return self.deny_busy(from, it.mission_type);
        }
        *last_recv_s = now_s;
        let expected = items.len() as u16;
        if it.mission_type != MISSION_TYPE_MISSION || it.seq < expected {
            return Vec::new(); // duplicate: the retry timer covers a real loss
        }
        if it.seq > expected {
            *last_sent_s = now_s;
            return vec![Outgoing::RequestInt {
                to: from,
                msg: MissionRequestInt {
                    seq: expected,
                    mission_type: MISSION_TYPE_MISSION,
                },
            }];
        }
        match MissionItem::decode(it.fields()) {
            Err(e) => {
                self.transfer = Transfer::Idle;
                vec![
                    Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::from(&e), MISSION_TYPE_MISSION),
                    },
                    text(
                        Severity::Error,
                        format!("Mission item {}: {e}; old mission kept", it.seq),
                    ),
                ]
            }
            Ok(item) => {
                items.push(item);
                if it.current != 0 && flagged_current.is_none() {
                    *flagged_current = Some(it.seq);
                }
                *retries = 0;
                *last_sent_s = now_s;
                if items.len() < *count as usize {
                    return vec![Outgoing::RequestInt {
                        to: from,
                        msg: MissionRequestInt {
                            seq: items.len() as u16,
                            mission_type: MISSION_TYPE_MISSION,
                        },
                    }];
                }
                let items = std::mem::take(items);
                let n = *count;
                let cur = flagged_current.unwrap_or(0);
                self.transfer = Transfer::Idle;
                match self.store.replace(items, cur) {
                    Err(e) => vec![
                        Outgoing::Ack {
                            to: from,
                            msg: MissionAck::new(MissionResult::from(&e), MISSION_TYPE_MISSION),
                        },
                        text(Severity::Error, format!("Mission: {e}; old mission kept")),
                    ],
                    Ok(()) => {
                        self.run_state = MissionState::NotStarted;
                        self.last_upload = Some((from, n, now_s));
                        vec![
                            Outgoing::Ack {
                                to: from,
                                msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
                            },
                            Outgoing::Changed(MissionChange::Replaced),
                            Outgoing::Current(self.mission_current()),
                        ]
                    }
                }
            }
        }
    }

    fn on_request_list(
        &mut self,
        r: MissionRequestList,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        match self.partner() {
            Some(p) if p != from => return self.deny_busy(from, r.mission_type),
            // The partner abandons its own upload by asking for the list.
            _ => self.transfer = Transfer::Idle,
        }
        let count = if r.mission_type == MISSION_TYPE_MISSION {
            self.store.len() as u16
        } else {
            0
        };
        if count > 0 {
            self.transfer = Transfer::Sending {
                partner: from,
                mission_type: r.mission_type,
                count,
                last_recv_s: now_s,
            };
        }
        vec![Outgoing::Count {
            to: from,
            msg: MissionCount {
                count,
                mission_type: r.mission_type,
            },
        }]
    }

    fn on_request(
        &mut self,
        r: MissionRequestInt,
        int_form: bool,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        let Transfer::Sending {
            partner,
            mission_type,
            count,
            last_recv_s,
        } = &mut self.transfer
        else {
            if self.partner().is_some_and(|p| p != from) {
                return self.deny_busy(from, r.mission_type);
            }
            return Vec::new(); // no download in progress: ignored like PX4 does
        };
        if *partner != from {
            return self.deny_busy(from, r.mission_type);
        }
        if r.mission_type != *mission_type {
            return Vec::new();
        }
        *last_recv_s = now_s;
        if r.seq >= *count {
            let n = *count;
            self.transfer = Transfer::Idle;
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::InvalidSequence, r.mission_type),
                },
                text(
                    Severity::Error,
                    format!("Mission download: item {} requested of {n}", r.seq),
                ),
            ];
        }
        let Some(item) = self.store.items().get(r.seq as usize) else {
            return Vec::new();
        };
        vec![Outgoing::Item {
            to: from,
            msg: MissionItemInt::from_fields(r.seq, &item.fields, r.seq == self.store.current()),
            int_form,
        }]
    }

    fn on_ack(&mut self, a: MissionAck, from: Endpoint) -> Vec<Outgoing> {
        match &self.transfer {
            Transfer::Sending {
                partner,
                mission_type,
                ..
            } if *partner == from && *mission_type == a.mission_type => {
                self.transfer = Transfer::Idle;
            }
            // The partner gives up its upload (CANCELLED, or it cannot answer REQUEST_INT).
            Transfer::Receiving { partner, .. } if *partner == from => {
                self.transfer = Transfer::Idle;
                return vec![text(
                    Severity::Warning,
                    format!(
                        "Mission upload ended by the partner (result {}): old mission kept",
                        a.r#type
                    ),
                )];
            }
            _ => {}
        }
        Vec::new()
    }

    fn on_clear(&mut self, c: MissionClearAll, from: Endpoint) -> Vec<Outgoing> {
        match self.partner() {
            Some(p) if p != from => return self.deny_busy(from, c.mission_type),
            _ => self.transfer = Transfer::Idle,
        }
        let mut out = vec![Outgoing::Ack {
            to: from,
            msg: MissionAck::new(MissionResult::Accepted, c.mission_type),
        }];
        if matches!(c.mission_type, MISSION_TYPE_MISSION | MISSION_TYPE_ALL) {
            self.store.clear();
            self.run_state = MissionState::NotStarted;
            out.push(Outgoing::Changed(MissionChange::Cleared));
            out.push(Outgoing::Current(self.mission_current()));
        }
        out
    }
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod tests {
    use super::*;
    use crate::vehicle::mission::item::{
        CMD_DO_JUMP, CMD_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION,
    };

    const GCS: Endpoint = Endpoint {
        system_id: 255,
        component_id: 190,
    };
    const OTHER: Endpoint = Endpoint {
        system_id: 245,
        component_id: 1,
    };

    fn wp(seq: u16, lat_e7: i32) -> MissionItemInt {
        MissionItemInt {
            seq,
            frame: FRAME_GLOBAL_RELATIVE_ALT_INT,
            command: CMD_WAYPOINT,
            current: 0,
            autocontinue: 1,
            param1: f32::NAN,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x: lat_e7,
            y: 85_455_940,
            z: 100.0,
            mission_type: MISSION_TYPE_MISSION,
        }
    }

    fn count(n: u16) -> Incoming {
        Incoming::Count(MissionCount {
            count: n,
            mission_type: MISSION_TYPE_MISSION,
        })
    }

    fn req(seq: u16) -> Outgoing {
        Outgoing::RequestInt {
            to: GCS,
            msg: MissionRequestInt {
                seq,
                mission_type: MISSION_TYPE_MISSION,
            },
        }
    }

    fn ack(to: Endpoint, r: MissionResult) -> Outgoing {
        Outgoing::Ack {
            to,
            msg: MissionAck::new(r, MISSION_TYPE_MISSION),
        }
    }

    fn has(out: &[Outgoing], o: &Outgoing) -> bool {
        out.iter().any(|x| x == o)
    }

    fn upload(m: &mut MissionProtocol, items: &[MissionItemInt], t0: f64) -> Vec<Outgoing> {
        let mut out = m.handle(count(items.len() as u16), GCS, t0);
        for (i, it) in items.iter().enumerate() {
            out = m.handle(Incoming::Item(*it), GCS, t0 + 0.01 * (i + 1) as f64);
        }
        out
    }

    fn lats(m: &MissionProtocol) -> Vec<i32> {
        m.store().items().iter().map(|i| i.fields.x).collect()
    }

    #[test]
    fn upload_requests_every_item_with_request_int_then_accepts() {
        let mut m = MissionProtocol::new();
        let out = m.handle(count(3), GCS, 0.0);
        assert_eq!(out, vec![req(0)]);
        let out = m.handle(Incoming::Item(wp(0, 473_900_000)), GCS, 0.1);
        assert_eq!(out, vec![req(1)]);
        let out = m.handle(Incoming::Item(wp(1, 473_910_000)), GCS, 0.2);
        assert_eq!(out, vec![req(2)]);
        let out = m.handle(Incoming::Item(wp(2, 473_920_000)), GCS, 0.3);
        assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
        assert!(has(&out, &Outgoing::Changed(MissionChange::Replaced)));
        assert_eq!(lats(&m), vec![473_900_000, 473_910_000, 473_920_000]);
        assert!(!m.busy());
        assert_eq!(
            m.mission_current().mission_state,
            MissionState::NotStarted as u8
        );
        // Lost final ACK: the last item again gets ACCEPTED again.
        let out = m.handle(Incoming::Item(wp(2, 473_920_000)), GCS, 0.5);
        assert_eq!(out, vec![ack(GCS, MissionResult::Accepted)]);
    }

    #[test]
    fn lost_item_is_re_requested_then_the_upload_completes() {
        let mut m = MissionProtocol::new();
        m.handle(count(2), GCS, 0.0);
        m.handle(Incoming::Item(wp(0, 1)), GCS, 0.05);
        // item 1 lost: nothing before the retry timeout, then a re-request.
        assert!(m.poll(0.05 + ITEM_RETRY_S * 0.9).is_empty());
        assert_eq!(m.poll(0.05 + ITEM_RETRY_S), vec![req(1)]);
        assert!(m.poll(0.05 + ITEM_RETRY_S * 1.5).is_empty());
        assert_eq!(m.poll(0.05 + ITEM_RETRY_S * 2.0), vec![req(1)]);
        let out = m.handle(Incoming::Item(wp(1, 2)), GCS, 0.6);
        assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
        assert_eq!(lats(&m), vec![1, 2]);
    }

    #[test]
    fn timers_can_be_lengthened() {
        let mut m = MissionProtocol::with_timeouts(MissionTimeouts {
            item_retry_s: 2.0,
            max_item_retries: 1,
            protocol_timeout_s: 50.0,
        });
        m.handle(count(2), GCS, 0.0);
        assert!(m.poll(1.99).is_empty());
        assert_eq!(m.poll(2.0), vec![req(0)]);
        assert!(m.poll(3.9).is_empty());
        assert!(matches!(m.poll(4.0)[0], Outgoing::Ack { .. }));
        assert!(!m.busy());
    }

    #[test]
    fn duplicate_item_is_ignored_and_out_of_order_re_requests() {
        let mut m = MissionProtocol::new();
        m.handle(count(3), GCS, 0.0);
        m.handle(Incoming::Item(wp(0, 1)), GCS, 0.01);
        assert!(m.handle(Incoming::Item(wp(0, 1)), GCS, 0.02).is_empty());
        assert_eq!(m.handle(Incoming::Item(wp(2, 3)), GCS, 0.03), vec![req(1)]);
        m.handle(Incoming::Item(wp(1, 2)), GCS, 0.04);
        let out = m.handle(Incoming::Item(wp(2, 3)), GCS, 0.05);
        assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
        assert_eq!(lats(&m), vec![1, 2, 3]);
    }

    #[test]
    fn a_second_partner_is_denied_mid_transfer() {
        let mut m = MissionProtocol::new();
        m.handle(count(2), GCS, 0.0);
        let out = m.handle(count(5), OTHER, 0.01);
        assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
        let out = m.handle(Incoming::Item(wp(0, 9)), OTHER, 0.02);
        assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
        let out = m.handle(
            Incoming::RequestList(MissionRequestList {
                mission_type: MISSION_TYPE_MISSION,
            }),
            OTHER,
            0.03,
        );
        assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
        // The first partner's transfer is untouched.
        assert_eq!(m.handle(Incoming::Item(wp(0, 1)), GCS, 0.04), vec![req(1)]);
        let out = m.handle(Incoming::Item(wp(1, 2)), GCS, 0.05);
        assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
        assert_eq!(lats(&m), vec![1, 2]);
    }

    #[test]
    fn timeout_mid_way_keeps_the_old_mission() {
        let mut m = MissionProtocol::new();
        upload(&mut m, &[wp(0, 7), wp(1, 8)], 0.0);
        m.handle(count(3), GCS, 1.0);
        m.handle(Incoming::Item(wp(0, 100)), GCS, 1.01);
        let mut t = 1.01;
        let mut requests = 0;
        let mut ended = None;
        while t < 1.01 + 2.0 * PROTOCOL_TIMEOUT_S {
            t += 0.01;
            for o in m.poll(t) {
                match o {
                    Outgoing::RequestInt { msg, .. } => {
                        assert_eq!(msg.seq, 1);
                        requests += 1;
                    }
                    Outgoing::Ack { msg, .. } => {
                        assert_eq!(msg.r#type, MissionResult::OperationCancelled as u8);
                        ended.get_or_insert(t);
                    }
                    _ => {}
                }
            }
            if ended.is_some() {
                break;
            }
        }
        assert_eq!(requests, MAX_ITEM_RETRIES);
        let t_end = ended.expect("upload abandoned");
        let want = 1.01 + (MAX_ITEM_RETRIES + 1) as f64 * ITEM_RETRY_S;
        // Each re-request goes out on the first 10 ms poll at or after its due time.
        let late_max = (MAX_ITEM_RETRIES + 1) as f64 * 0.0101;
        assert!(
            t_end >= want - 1e-9 && t_end <= want + late_max,
            "{t_end} vs {want}"
        );
        assert!(!m.busy());
        assert_eq!(lats(&m), vec![7, 8]);
    }

    #[test]
    fn unsupported_item_is_refused_and_the_old_mission_kept() {
        let mut m = MissionProtocol::new();
        upload(&mut m, &[wp(0, 7)], 0.0);
        let mut land = wp(1, 8);
        land.command = 21; // NAV_LAND
        let out = upload(&mut m, &[wp(0, 1), land, wp(2, 3)][..2], 1.0);
        assert_eq!(out[0], ack(GCS, MissionResult::Unsupported));
        assert!(!m.busy());
        assert_eq!(lats(&m), vec![7]);
        let mut local = wp(0, 1);
        local.frame = 1; // MAV_FRAME_LOCAL_NED
        let out = upload(&mut m, &[local], 2.0);
        assert_eq!(out[0], ack(GCS, MissionResult::UnsupportedFrame));
        let mut jump = wp(1, 0);
        jump.command = CMD_DO_JUMP;
        jump.frame = FRAME_MISSION;
        jump.param1 = 5.0;
        jump.param2 = 1.0;
        let out = upload(&mut m, &[wp(0, 1), jump], 3.0);
        assert_eq!(out[0], ack(GCS, MissionResult::InvalidSequence));
        let mut bad_acc = wp(0, 1);
        bad_acc.param2 = -3.0;
        let out = upload(&mut m, &[bad_acc], 4.0);
        assert_eq!(out[0], ack(GCS, MissionResult::InvalidParam2));
        assert_eq!(lats(&m), vec![7]);
    }

    #[test]
    fn download_serves_items_until_the_ack_and_times_out() {
        let mut m = MissionProtocol::new();
        let mut first = wp(0, 11);
        first.current = 1;
        upload(&mut m, &[first, wp(1, 12)], 0.0);
        let list = Incoming::RequestList(MissionRequestList {
            mission_type: MISSION_TYPE_MISSION,
        });
        let out = m.handle(list, GCS, 1.0);
        assert_eq!(
            out,
            vec![Outgoing::Count {
                to: GCS,
                msg: MissionCount {
                    count: 2,
                    mission_type: MISSION_TYPE_MISSION
                }
            }]
        );
        let r = |seq| MissionRequestInt {
            seq,
            mission_type: MISSION_TYPE_MISSION,
        };
        let out = m.handle(Incoming::RequestInt(r(0)), GCS, 1.1);
        match &out[0] {
            Outgoing::Item { msg, int_form, .. } => {
                assert!(*int_form);
                assert_eq!((msg.seq, msg.x, msg.current), (0, 11, 1));
                assert!(msg.param2.is_nan(), "fields echoed as uploaded");
            }
            o => panic!("{o:?}"),
        }
        // Duplicate request (our item was lost): served again. Plain REQUEST: float form.
        assert_eq!(m.handle(Incoming::RequestInt(r(0)), GCS, 1.2).len(), 1);
        match &m.handle(Incoming::Request(r(1)), GCS, 1.3)[0] {
            Outgoing::Item { msg, int_form, .. } => {
                assert!(!*int_form);
                assert_eq!((msg.seq, msg.x, msg.current), (1, 12, 0));
            }
            o => panic!("{o:?}"),
        }
        // Wrong sender.
        let out = m.handle(Incoming::RequestInt(r(1)), OTHER, 1.35);
        assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
        m.handle(
            Incoming::Ack(MissionAck::new(
                MissionResult::Accepted,
                MISSION_TYPE_MISSION,
            )),
            GCS,
            1.4,
        );
        assert!(!m.busy());
        // A partner that never ACKs: freed after the protocol timeout.
        m.handle(list, GCS, 2.0);
        m.handle(Incoming::RequestInt(r(0)), GCS, 2.1);
        assert!(m.poll(2.1 + PROTOCOL_TIMEOUT_S * 0.99).is_empty());
        assert!(m.busy());
        assert_eq!(m.poll(2.1 + PROTOCOL_TIMEOUT_S).len(), 1);
        assert!(!m.busy());
        // Out of range ends the download.
        m.handle(list, GCS, 10.0);
        let out = m.handle(Incoming::RequestInt(r(2)), GCS, 10.1);
        assert_eq!(out[0], ack(GCS, MissionResult::InvalidSequence));
        assert!(!m.busy());
    }

    #[test]
    fn fence_and_rally_never_hang_a_client() {
        let mut m = MissionProtocol::new();
        let out = m.handle(
            Incoming::Count(MissionCount {
                count: 4,
                mission_type: MISSION_TYPE_FENCE,
            }),
            GCS,
            0.0,
        );
        assert_eq!(
            out,
            vec![Outgoing::Ack {
                to: GCS,
                msg: MissionAck::new(MissionResult::Unsupported, MISSION_TYPE_FENCE)
            }]
        );
        let out = m.handle(
            Incoming::RequestList(MissionRequestList {
                mission_type: MISSION_TYPE_RALLY,
            }),
            GCS,
            0.0,
        );
        assert_eq!(
            out,
            vec![Outgoing::Count {
                to: GCS,
                msg: MissionCount {
                    count: 0,
                    mission_type: MISSION_TYPE_RALLY
                }
            }]
        );
        assert!(!m.busy());
    }

    #[test]
    fn clear_set_current_and_mission_current() {
        let mut m = MissionProtocol::new();
        assert_eq!(
            m.mission_current().mission_state,
            MissionState::NoMission as u8
        );
        upload(&mut m, &[wp(0, 1), wp(1, 2), wp(2, 3)], 0.0);
        let out = m.handle(Incoming::SetCurrent(MissionSetCurrent { seq: 2 }), GCS, 1.0);
        assert!(has(&out, &Outgoing::Changed(MissionChange::CurrentSet(2))));
        assert_eq!(m.mission_current().seq, 2);
        let out = m.handle(Incoming::SetCurrent(MissionSetCurrent { seq: 3 }), GCS, 1.1);
        assert!(matches!(out[0], Outgoing::StatusText(_)));
        assert_eq!(m.mission_current().seq, 2);
        assert_eq!(
            m.set_current(7),
            Err(SetCurrentError::NotInMission { seq: 7, count: 3 })
        );
        m.set_run_state(MissionState::Complete, MISSION_MODE_IN_MISSION);
        let c = m.mission_current();
        assert_eq!((c.total, c.mission_state, c.mission_mode), (3, 5, 1));
        let out = m.handle(
            Incoming::ClearAll(MissionClearAll {
                mission_type: MISSION_TYPE_MISSION,
            }),
            GCS,
            2.0,
        );
        assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
        assert!(m.store().is_empty());
        assert_eq!(
            m.mission_current().mission_state,
            MissionState::NoMission as u8
        );
    }

    #[test]
    fn guidance_events_become_reached_current_and_complete() {
        let mut m = MissionProtocol::new();
        upload(&mut m, &[wp(0, 1), wp(1, 2)], 0.0);
        let out = m.on_guidance_events(&[
            MissionEvent::CurrentChanged(0),
            MissionEvent::ItemReached(0),
            MissionEvent::CurrentChanged(1),
        ]);
        assert_eq!(out[1], Outgoing::ItemReached(MissionItemReached { seq: 0 }));
        match out[2] {
            Outgoing::Current(c) => {
                assert_eq!((c.seq, c.mission_state), (1, MissionState::Active as u8))
            }
            ref o => panic!("{o:?}"),
        }
        let out = m.on_guidance_events(&[MissionEvent::ItemReached(1), MissionEvent::Complete]);
        match out[1] {
            Outgoing::Current(c) => {
                assert_eq!((c.seq, c.total, c.mission_state), (1, 2, 5))
            }
            ref o => panic!("{o:?}"),
        }
    }

    #[test]
    fn float_items_convert_to_the_int_form() {
        let it = MissionItemInt::from_float_item(
            0,
            3,
            CMD_WAYPOINT,
            0,
            1,
            [0.0; 4],
            47.397_742,
            8.545_594,
            50.0,
            0,
        );
        // f32 holds 47.397742 to about 2e-6 deg.
        assert!((it.x - 473_977_420).abs() < 30, "{}", it.x);
        assert!((it.y - 85_455_940).abs() < 10, "{}", it.y);
        let bad = MissionItemInt::from_float_item(0, 3, 16, 0, 1, [0.0; 4], f32::NAN, 0.0, 0.0, 0);
        assert!(MissionItem::decode(bad.fields()).is_err());
    }
}
