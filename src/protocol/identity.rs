//! Who ndscd says it is: PX4's identity and mode encoding, so ground stations treat it as PX4.
//!
//! PX4 packs its modes into HEARTBEAT.custom_mode as the union `px4_custom_mode` of
//! PX4-Autopilot src/modules/commander/px4_custom_mode.h: `{ uint16 reserved; uint8 main_mode;
//! uint8 sub_mode; }`, i.e. `custom_mode = main << 16 | sub << 24` (little-endian). The values
//! below are that header's enums (PX4_CUSTOM_MAIN_MODE_*, PX4_CUSTOM_SUB_MODE_AUTO_*).

use crate::vehicle::modes::FlightMode;

/// PX4_CUSTOM_MAIN_MODE_AUTO.
pub const MAIN_AUTO: u8 = 4;
/// PX4_CUSTOM_MAIN_MODE_OFFBOARD.
pub const MAIN_OFFBOARD: u8 = 6;
/// PX4_CUSTOM_SUB_MODE_AUTO_READY (never flown here: pymavlink shows it as "UNKNOWN").
pub const SUB_AUTO_READY: u8 = 1;
/// PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF.
pub const SUB_AUTO_TAKEOFF: u8 = 2;
/// PX4_CUSTOM_SUB_MODE_AUTO_LOITER.
pub const SUB_AUTO_LOITER: u8 = 3;
/// PX4_CUSTOM_SUB_MODE_AUTO_MISSION.
pub const SUB_AUTO_MISSION: u8 = 4;
/// PX4_CUSTOM_SUB_MODE_AUTO_RTL.
pub const SUB_AUTO_RTL: u8 = 5;
/// PX4_CUSTOM_SUB_MODE_AUTO_LAND.
pub const SUB_AUTO_LAND: u8 = 6;

/// The version we report in AUTOPILOT_VERSION.flight_sw_version, in PX4's encoding
/// (`major << 24 | minor << 16 | patch << 8 | type`, type 255 = FIRMWARE_VERSION_TYPE_OFFICIAL):
/// the PX4 release whose dialect ndscd follows, 1.14.0. QGC warns below 1.4.1.
pub const FLIGHT_SW_VERSION: u32 = px4_version(1, 14, 0, 255);

/// PX4's version word.
pub const fn px4_version(major: u8, minor: u8, patch: u8, kind: u8) -> u32 {
    (major as u32) << 24 | (minor as u32) << 16 | (patch as u32) << 8 | kind as u32
}

/// `(main, sub)` of a mode.
pub fn main_sub(mode: FlightMode) -> (u8, u8) {
    match mode {
        FlightMode::Offboard => (MAIN_OFFBOARD, 0),
        FlightMode::Mission => (MAIN_AUTO, SUB_AUTO_MISSION),
        FlightMode::Loiter => (MAIN_AUTO, SUB_AUTO_LOITER),
        FlightMode::Rtl => (MAIN_AUTO, SUB_AUTO_RTL),
        FlightMode::Takeoff => (MAIN_AUTO, SUB_AUTO_TAKEOFF),
        FlightMode::Land => (MAIN_AUTO, SUB_AUTO_LAND),
    }
}

/// HEARTBEAT.custom_mode of a mode.
pub fn custom_mode(mode: FlightMode) -> u32 {
    let (main, sub) = main_sub(mode);
    (main as u32) << 16 | (sub as u32) << 24
}

/// Why a requested PX4 mode is not one ndscd flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModeError {
    /// A PX4 mode without a meaning here (MANUAL, POSCTL, ...).
    #[error(
        "mode {main}/{sub} not supported (OFFBOARD, AUTO.MISSION/LOITER/RTL/TAKEOFF/LAND only)"
    )]
    Unsupported {
        /// Main mode.
        main: u8,
        /// Sub mode.
        sub: u8,
    },
}

/// The mode of a PX4 `(main, sub)` pair (OFFBOARD ignores the sub mode, as PX4 does).
pub fn mode_of(main: u8, sub: u8) -> Result<FlightMode, ModeError> {
    Ok(match (main, sub) {
        (MAIN_OFFBOARD, _) => FlightMode::Offboard,
        (MAIN_AUTO, SUB_AUTO_MISSION) => FlightMode::Mission,
        (MAIN_AUTO, SUB_AUTO_LOITER) => FlightMode::Loiter,
        (MAIN_AUTO, SUB_AUTO_RTL) => FlightMode::Rtl,
        (MAIN_AUTO, SUB_AUTO_TAKEOFF) => FlightMode::Takeoff,
        (MAIN_AUTO, SUB_AUTO_LAND) => FlightMode::Land,
        _ => return Err(ModeError::Unsupported { main, sub }),
    })
}

/// The mode of a HEARTBEAT/SET_MODE custom_mode word.
pub fn mode_of_custom(custom_mode: u32) -> Result<FlightMode, ModeError> {
    mode_of((custom_mode >> 16) as u8, (custom_mode >> 24) as u8)
}

/// MAV_STATE values we use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum SystemStatus {
    /// MAV_STATE_BOOT: no state from the simulator yet.
    Boot = 1,
    /// MAV_STATE_STANDBY: disarmed, healthy.
    Standby = 3,
    /// MAV_STATE_ACTIVE: armed and flying.
    Active = 4,
    /// MAV_STATE_CRITICAL: a failsafe (stale or bad state).
    Critical = 5,
    /// MAV_STATE_EMERGENCY: crashed.
    Emergency = 6,
}

/// What a HEARTBEAT says (the link adds MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_PX4, MAVLink 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeartbeatInfo {
    /// Mode flown.
    pub mode: FlightMode,
    /// Armed (base_mode SAFETY_ARMED).
    pub armed: bool,
    /// system_status.
    pub status: SystemStatus,
}

impl HeartbeatInfo {
    /// custom_mode.
    pub fn custom_mode(&self) -> u32 {
        custom_mode(self.mode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_modes_are_px4s() {
        // AUTO.MISSION = main 4, sub 4: 0x04040000 (what PX4 SITL sends in a mission).
        assert_eq!(custom_mode(FlightMode::Mission), 0x0404_0000);
        assert_eq!(custom_mode(FlightMode::Loiter), 0x0304_0000);
        assert_eq!(custom_mode(FlightMode::Rtl), 0x0504_0000);
        assert_eq!(custom_mode(FlightMode::Takeoff), 0x0204_0000);
        assert_eq!(custom_mode(FlightMode::Land), 0x0604_0000);
        assert_eq!(custom_mode(FlightMode::Offboard), 0x0006_0000);
        for m in FlightMode::ALL {
            assert_eq!(mode_of_custom(custom_mode(m)), Ok(m));
        }
        assert!(mode_of(MAIN_AUTO, SUB_AUTO_READY).is_err());
        assert!(mode_of(1, 0).is_err()); // MANUAL
    }

    #[test]
    fn version_word_is_px4s() {
        assert_eq!(FLIGHT_SW_VERSION, 0x010E_00FF);
        assert!(FLIGHT_SW_VERSION >= px4_version(1, 4, 1, 0));
    }
}
