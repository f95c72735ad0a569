//! The mission messages in project types (mirrors of the MAVLink MISSION_* messages and the
//! MAV_MISSION_* enums), and what the protocol machine reports back.

use ndsc_link::mav;
use ndsc_link::mav::MavMissionResult as R;
use ndsc_link::mav::MissionState as S;

use crate::protocol::{Endpoint, StatusText};
use crate::vehicle::mission::{ItemError, ItemFields};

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

    pub(super) fn fields(&self) -> ItemFields {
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

    pub(super) fn from_fields(seq: u16, f: &ItemFields, current: bool, mission_type: u8) -> Self {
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
            mission_type,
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
    pub(super) fn new(result: MissionResult, mission_type: u8) -> Self {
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
    /// The geofence was replaced or cleared.
    Fence,
    /// The rally points were replaced or cleared.
    Rally,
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
