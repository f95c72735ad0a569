//! Mission items in the project's types, decoded and validated from the numbers a mission item
//! carries (MAVLink's MISSION_ITEM_INT fields, without its types: `src/protocol/mission.rs` hands
//! them over as an [`ItemFields`]).
//!
//! Supported commands (MAV_CMD values): NAV_WAYPOINT 16, NAV_LOITER_UNLIM 17, NAV_LOITER_TURNS 18,
//! NAV_LOITER_TIME 19, NAV_RETURN_TO_LAUNCH 20, NAV_LAND 21, NAV_TAKEOFF 22, NAV_LOITER_TO_ALT 31,
//! DO_JUMP 177, DO_CHANGE_SPEED 178, DO_LAND_START 189.
//! Anything else is refused with [`ItemError::UnsupportedCommand`], never accepted and skipped.
//!
//! The fixed-wing landing pattern as QGroundControl writes it for PX4: DO_LAND_START (with or
//! without the touchdown point as its coordinate), optionally DO_CHANGE_SPEED, the final
//! approach's start (NAV_LOITER_TO_ALT with param1 = 1 "heading required", or a NAV_WAYPOINT),
//! then NAV_LAND at the touchdown point. [`validate_mission`] checks the pattern's order: every
//! DO_LAND_START has a NAV_LAND after it, a NAV_LAND ends the flight (only a further landing
//! pattern, for RTL, may follow it).
//! Unset parameters arrive as NaN (MAVSDK) or 0 (QGC, pymavlink): both mean "default" where the
//! MAVLink command definition gives the parameter a default.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ndsc_link::mav;
use thiserror::Error;

/// MAV_CMD_NAV_WAYPOINT.
pub const CMD_WAYPOINT: u16 = mav::MavCmd::MAV_CMD_NAV_WAYPOINT as u16;
/// MAV_CMD_NAV_LOITER_UNLIM.
pub const CMD_LOITER_UNLIM: u16 = mav::MavCmd::MAV_CMD_NAV_LOITER_UNLIM as u16;
/// MAV_CMD_NAV_LOITER_TURNS.
pub const CMD_LOITER_TURNS: u16 = mav::MavCmd::MAV_CMD_NAV_LOITER_TURNS as u16;
/// MAV_CMD_NAV_LOITER_TIME.
pub const CMD_LOITER_TIME: u16 = mav::MavCmd::MAV_CMD_NAV_LOITER_TIME as u16;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const CMD_RETURN_TO_LAUNCH: u16 = mav::MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH as u16;
/// MAV_CMD_NAV_TAKEOFF.
pub const CMD_TAKEOFF: u16 = mav::MavCmd::MAV_CMD_NAV_TAKEOFF as u16;
/// MAV_CMD_DO_JUMP.
pub const CMD_DO_JUMP: u16 = mav::MavCmd::MAV_CMD_DO_JUMP as u16;
/// MAV_CMD_DO_CHANGE_SPEED.
pub const CMD_DO_CHANGE_SPEED: u16 = mav::MavCmd::MAV_CMD_DO_CHANGE_SPEED as u16;
/// MAV_CMD_NAV_LAND.
pub const CMD_LAND: u16 = mav::MavCmd::MAV_CMD_NAV_LAND as u16;
/// MAV_CMD_NAV_LOITER_TO_ALT.
pub const CMD_LOITER_TO_ALT: u16 = mav::MavCmd::MAV_CMD_NAV_LOITER_TO_ALT as u16;
/// MAV_CMD_DO_LAND_START.
pub const CMD_DO_LAND_START: u16 = mav::MavCmd::MAV_CMD_DO_LAND_START as u16;

/// MAV_FRAME_GLOBAL: altitude above mean sea level.
pub const FRAME_GLOBAL: u8 = mav::MavFrame::MAV_FRAME_GLOBAL as u8;
/// MAV_FRAME_MISSION: no position (DO_ items).
pub const FRAME_MISSION: u8 = mav::MavFrame::MAV_FRAME_MISSION as u8;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home.
pub const FRAME_GLOBAL_RELATIVE_ALT: u8 = mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT as u8;
/// MAV_FRAME_GLOBAL_INT (deprecated alias of GLOBAL for the integer messages).
#[allow(deprecated)]
pub const FRAME_GLOBAL_INT: u8 = mav::MavFrame::MAV_FRAME_GLOBAL_INT as u8;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (deprecated alias of GLOBAL_RELATIVE_ALT).
#[allow(deprecated)]
pub const FRAME_GLOBAL_RELATIVE_ALT_INT: u8 =
    mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as u8;

/// The numbers of one mission item as MISSION_ITEM_INT carries them (without seq and
/// mission_type, which belong to the transfer). Kept verbatim in [`MissionItem::fields`] so a
/// download returns exactly what was uploaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemFields {
    /// MAV_CMD.
    pub command: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// Continue to the next item when this one completes.
    pub autocontinue: bool,
    /// param1..param4 (NaN = unset).
    pub params: [f32; 4],
    /// Latitude [deg * 1e7] (param5).
    pub x: i32,
    /// Longitude [deg * 1e7] (param6).
    pub y: i32,
    /// Altitude [m] in the frame's reference (param7).
    pub z: f32,
}

/// What an altitude is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AltRef {
    /// Above mean sea level (MAV_FRAME_GLOBAL).
    Msl,
    /// Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT).
    Home,
}

/// A geodetic point of a mission item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlobalPoint {
    /// Latitude [deg * 1e7].
    pub lat_e7: i32,
    /// Longitude [deg * 1e7].
    pub lon_e7: i32,
    /// Altitude [m] above `alt_ref`.
    pub alt_m: f32,
    /// Reference of `alt_m`.
    pub alt_ref: AltRef,
}

/// A loiter circle's radius as the item gives it (param3): `None` = NAV_LOITER_RAD.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoiterRadius {
    /// Radius [m] (> 0) or `None` for the NAV_LOITER_RAD default.
    pub radius_m: Option<f32>,
    /// Clockwise seen from above (MAVLink: positive radius = clockwise; default clockwise).
    pub clockwise: bool,
}

/// DO_CHANGE_SPEED's speed type (param1). Climb and descent speeds (2, 3) are refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeedKind {
    /// 0: airspeed.
    Airspeed,
    /// 1: ground speed.
    Groundspeed,
}

/// A decoded mission item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemKind {
    /// Fly to a point. `acceptance_radius_m` is param2 when set (> 0, finite), else NAV_ACC_RAD.
    Waypoint {
        point: GlobalPoint,
        /// param1 hold time [s] (stored; a fixed-wing cannot hold, so it is not flown).
        hold_s: f32,
        acceptance_radius_m: Option<f32>,
    },
    /// Circle the point forever.
    LoiterUnlim {
        point: GlobalPoint,
        radius: LoiterRadius,
    },
    /// Circle the point `turns` times (param1), then continue.
    LoiterTurns {
        point: GlobalPoint,
        turns: f32,
        radius: LoiterRadius,
    },
    /// Circle the point `time_s` seconds (param1), then continue.
    LoiterTime {
        point: GlobalPoint,
        time_s: f32,
        radius: LoiterRadius,
    },
    /// Return to launch (ends the mission with the RTL behaviour).
    ReturnToLaunch,
    /// Climb to `alt_m` (air start: on the current heading, or towards the point when given).
    Takeoff {
        /// Latitude, longitude [deg * 1e7]; `None` when both are 0 (unset).
        horizontal_e7: Option<(i32, i32)>,
        alt_m: f32,
        alt_ref: AltRef,
    },
    /// Jump to item `target_seq`, `repeat` times (-1 = for ever).
    DoJump { target_seq: u16, repeat: i32 },
    /// Circle the point while climbing or descending to its altitude, then leave on the tangent
    /// towards the next item (MAV_CMD_NAV_LOITER_TO_ALT: param1 heading required, param2 radius
    /// with the sign as direction, param4 where the next leg starts).
    LoiterToAlt {
        point: GlobalPoint,
        radius: LoiterRadius,
        /// param1 = 1: leave only once the course points at the next item (QGC's landing
        /// pattern always sets it); 0: leave as soon as the altitude is reached.
        heading_required: bool,
        /// param4 = 1 (PX4's `loiter_exit_xtrack`): the next leg starts at the tangent exit
        /// point; 0: from the circle's centre. The landing's final always starts at the exit.
        xtrack_exit: bool,
    },
    /// Land at the point (MAV_CMD_NAV_LAND): the coordinate is the touchdown point, the
    /// altitude the ground's there (QGC writes 0 relative to home).
    Land {
        point: GlobalPoint,
        /// param1 abort altitude above the ground [m] (`None`: unset or 0, FW_LND_ABORT_ALT is used).
        abort_alt_m: Option<f32>,
    },
    /// Marks the start of a landing sequence (MAV_CMD_DO_LAND_START); a RTL or a
    /// DO_LAND_START command continues the mission from here. The coordinate, when set, is the
    /// landing's (QGC writes the touchdown point).
    LandStart { horizontal_e7: Option<(i32, i32)> },
    /// Change the commanded speed; `speed_mps` `None` = no change (param2 -1 or unset).
    DoChangeSpeed {
        kind: SpeedKind,
        speed_mps: Option<f32>,
        /// param2 == -2 (PX4): back to the default cruise speed.
        to_default: bool,
    },
}

/// A stored mission item: the decoded meaning and the fields as uploaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    pub kind: ItemKind,
    pub fields: ItemFields,
}

/// Why an item or a mission is refused. The protocol maps each to its MAV_MISSION_RESULT.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum ItemError {
    /// MAV_MISSION_UNSUPPORTED.
    #[error("command {0} is not supported")]
    UnsupportedCommand(u16),
    /// MAV_MISSION_UNSUPPORTED_FRAME.
    #[error("frame {frame} is not supported for command {command}")]
    UnsupportedFrame { command: u16, frame: u8 },
    /// MAV_MISSION_INVALID_PARAM1..7 (`index` 1..=7: 5 = x/latitude, 6 = y/longitude, 7 = z).
    #[error("param{index} of command {command} is invalid: {why}")]
    InvalidParam {
        command: u16,
        index: u8,
        why: &'static str,
    },
    /// MAV_MISSION_INVALID_SEQUENCE: a DO_JUMP to an item that does not exist (or to itself).
    #[error("item {seq}: DO_JUMP to {target} is out of the mission")]
    JumpOutOfMission { seq: u16, target: u16 },
    /// MAV_MISSION_NO_SPACE.
    #[error("{0} items are more than this vehicle stores")]
    TooMany(usize),
    /// MAV_MISSION_INVALID_SEQUENCE: a landing pattern (DO_LAND_START at `seq`) with no NAV_LAND
    /// after it.
    #[error("item {seq}: DO_LAND_START without a NAV_LAND after it")]
    LandStartWithoutLand { seq: u16 },
    /// MAV_MISSION_INVALID_SEQUENCE: item `seq` after the NAV_LAND at `land_seq`, which ends the
    /// flight (only a further landing pattern, DO_LAND_START ... NAV_LAND, may follow it).
    #[error(
        "item {seq}: nothing can follow the NAV_LAND at {land_seq} but another landing pattern"
    )]
    AfterLand { seq: u16, land_seq: u16 },
    /// MAV_MISSION_INVALID_SEQUENCE: a NAV_LAND with no item before it to start the final
    /// approach from.
    #[error(
        "item {seq}: NAV_LAND needs a waypoint or loiter before it (the final approach's start)"
    )]
    LandWithoutApproach { seq: u16 },
}

fn is_global(frame: u8) -> bool {
    matches!(
        frame,
        FRAME_GLOBAL | FRAME_GLOBAL_RELATIVE_ALT | FRAME_GLOBAL_INT | FRAME_GLOBAL_RELATIVE_ALT_INT
    )
}

fn alt_ref(frame: u8) -> AltRef {
    if matches!(frame, FRAME_GLOBAL | FRAME_GLOBAL_INT) {
        AltRef::Msl
    } else {
        AltRef::Home
    }
}

fn invalid(command: u16, index: u8, why: &'static str) -> ItemError {
    ItemError::InvalidParam {
        command,
        index,
        why,
    }
}

fn point(f: &ItemFields) -> Result<GlobalPoint, ItemError> {
    if !(-900_000_000..=900_000_000).contains(&f.x) {
        return Err(invalid(f.command, 5, "latitude outside [-90, 90] deg"));
    }
    if !(-1_800_000_000..=1_800_000_000).contains(&f.y) {
        return Err(invalid(f.command, 6, "longitude outside [-180, 180] deg"));
    }
    if !f.z.is_finite() {
        return Err(invalid(f.command, 7, "altitude is not finite"));
    }
    Ok(GlobalPoint {
        lat_e7: f.x,
        lon_e7: f.y,
        alt_m: f.z,
        alt_ref: alt_ref(f.frame),
    })
}

/// param3 of the loiter items: radius [m], sign = direction; NaN or 0 = NAV_LOITER_RAD, clockwise.
fn loiter_radius(f: &ItemFields) -> Result<LoiterRadius, ItemError> {
    let r = f.params[2];
    if r.is_nan() || r == 0.0 {
        return Ok(LoiterRadius {
            radius_m: None,
            clockwise: true,
        });
    }
    if !r.is_finite() {
        return Err(invalid(f.command, 3, "loiter radius is not finite"));
    }
    Ok(LoiterRadius {
        radius_m: Some(r.abs()),
        clockwise: r > 0.0,
    })
}

/// A parameter that must be a whole number in `[lo, hi]`.
fn whole(f: &ItemFields, index: u8, lo: f32, hi: f32, why: &'static str) -> Result<f32, ItemError> {
    let Some(&v) = f.params.get((index as usize).wrapping_sub(1)) else {
        return Err(invalid(f.command, index, why));
    };
    if !v.is_finite() || v.fract() != 0.0 || v < lo || v > hi {
        return Err(invalid(f.command, index, why));
    }
    Ok(v)
}

impl MissionItem {
    /// Decodes and validates one item (`seq` is not needed here; the mission-level checks are in
    /// [`validate_mission`]).
    pub fn decode(f: ItemFields) -> Result<Self, ItemError> {
        let c = f.command;
        let nav = matches!(
            c,
            CMD_WAYPOINT
                | CMD_LOITER_UNLIM
                | CMD_LOITER_TURNS
                | CMD_LOITER_TIME
                | CMD_TAKEOFF
                | CMD_LOITER_TO_ALT
                | CMD_LAND
        );
        let known = nav
            || matches!(
                c,
                CMD_RETURN_TO_LAUNCH | CMD_DO_JUMP | CMD_DO_CHANGE_SPEED | CMD_DO_LAND_START
            );
        if !known {
            return Err(ItemError::UnsupportedCommand(c));
        }
        // Positioned items need a global frame; RTL and the DO_ items carry no position and take
        // MISSION or a global frame (QGC and MAVProxy send DO_ items with GLOBAL_RELATIVE_ALT).
        let frame_ok = if nav {
            is_global(f.frame)
        } else {
            is_global(f.frame) || f.frame == FRAME_MISSION
        };
        if !frame_ok {
            return Err(ItemError::UnsupportedFrame {
                command: c,
                frame: f.frame,
            });
        }
        let p = &f.params;
        let kind = match c {
            CMD_WAYPOINT => {
                let hold_s = if p[0].is_nan() { 0.0 } else { p[0] };
                if !(hold_s.is_finite() && hold_s >= 0.0) {
                    return Err(invalid(c, 1, "hold time must be >= 0 s"));
                }
                let acc = p[1];
                let acceptance_radius_m = if acc.is_nan() || acc == 0.0 {
                    None
                } else if acc.is_finite() && acc > 0.0 {
                    Some(acc)
                } else {
                    return Err(invalid(c, 2, "acceptance radius must be > 0 m"));
                };
                ItemKind::Waypoint {
                    point: point(&f)?,
                    hold_s,
                    acceptance_radius_m,
                }
            }
            CMD_LOITER_UNLIM => ItemKind::LoiterUnlim {
                point: point(&f)?,
                radius: loiter_radius(&f)?,
            },
            CMD_LOITER_TURNS => {
                if !(p[0].is_finite() && p[0] > 0.0) {
                    return Err(invalid(c, 1, "turns must be > 0"));
                }
                ItemKind::LoiterTurns {
                    point: point(&f)?,
                    turns: p[0],
                    radius: loiter_radius(&f)?,
                }
            }
            CMD_LOITER_TIME => {
                if !(p[0].is_finite() && p[0] >= 0.0) {
                    return Err(invalid(c, 1, "loiter time must be >= 0 s"));
                }
                ItemKind::LoiterTime {
                    point: point(&f)?,
                    time_s: p[0],
                    radius: loiter_radius(&f)?,
                }
            }
            CMD_RETURN_TO_LAUNCH => ItemKind::ReturnToLaunch,
            CMD_TAKEOFF => {
                let horizontal_e7 = if f.x == 0 && f.y == 0 {
                    None
                } else {
                    let g = point(&f)?;
                    Some((g.lat_e7, g.lon_e7))
                };
                if !f.z.is_finite() {
                    return Err(invalid(c, 7, "takeoff altitude is not finite"));
                }
                ItemKind::Takeoff {
                    horizontal_e7,
                    alt_m: f.z,
                    alt_ref: alt_ref(f.frame),
                }
            }
            CMD_DO_JUMP => {
                let target = whole(
                    &f,
                    1,
                    0.0,
                    u16::MAX as f32,
                    "jump target must be an item number",
                )?;
                let repeat = whole(
                    &f,
                    2,
                    -1.0,
                    1.0e6,
                    "repeat count must be a whole number >= -1",
                )?;
                ItemKind::DoJump {
                    target_seq: target as u16,
                    repeat: repeat as i32,
                }
            }
            CMD_DO_CHANGE_SPEED => {
                let kind = match p[0] {
                    v if v.is_nan() || v == 0.0 => SpeedKind::Airspeed,
                    1.0 => SpeedKind::Groundspeed,
                    _ => return Err(invalid(c, 1, "only airspeed (0) and ground speed (1)")),
                };
                let (speed_mps, to_default) = match p[1] {
                    v if v.is_nan() || v == -1.0 => (None, false),
                    -2.0 => (None, true),
                    v if v.is_finite() && v > 0.0 => (Some(v), false),
                    _ => return Err(invalid(c, 2, "speed must be > 0 m/s, -1 or -2")),
                };
                ItemKind::DoChangeSpeed {
                    kind,
                    speed_mps,
                    to_default,
                }
            }
            CMD_LOITER_TO_ALT => {
                let flag = |index: u8, why: &'static str| match f.params.get(index as usize - 1) {
                    Some(v) if v.is_nan() || *v == 0.0 => Ok(false),
                    Some(v) if *v == 1.0 => Ok(true),
                    _ => Err(invalid(c, index, why)),
                };
                let heading_required = flag(1, "heading required must be 0 or 1")?;
                let xtrack_exit = flag(4, "exit location must be 0 (centre) or 1 (exit)")?;
                // param2 is the radius here (param3 in the other loiters).
                let radius = loiter_radius(&ItemFields {
                    params: [0.0, 0.0, p[1], 0.0],
                    ..f
                })
                .map_err(|_| invalid(c, 2, "loiter radius is not finite"))?;
                ItemKind::LoiterToAlt {
                    point: point(&f)?,
                    radius,
                    heading_required,
                    xtrack_exit,
                }
            }
            CMD_LAND => {
                if f.x == 0 && f.y == 0 {
                    return Err(invalid(c, 5, "NAV_LAND needs the touchdown point"));
                }
                let abort_alt_m = match p[0] {
                    v if v.is_nan() || v == 0.0 => None,
                    v if v.is_finite() && v > 0.0 => Some(v),
                    _ => return Err(invalid(c, 1, "abort altitude must be > 0 m")),
                };
                ItemKind::Land {
                    point: point(&f)?,
                    abort_alt_m,
                }
            }
            CMD_DO_LAND_START => {
                let horizontal_e7 = if f.x == 0 && f.y == 0 {
                    None
                } else {
                    let g = point(&GlobalPoint::unchecked_alt(&f))?;
                    Some((g.lat_e7, g.lon_e7))
                };
                ItemKind::LandStart { horizontal_e7 }
            }
            _ => unreachable!("checked above"),
        };
        Ok(Self { kind, fields: f })
    }

    /// Whether the item moves the aircraft (a NAV_ command).
    pub fn is_nav(&self) -> bool {
        !matches!(
            self.kind,
            ItemKind::DoJump { .. } | ItemKind::DoChangeSpeed { .. } | ItemKind::LandStart { .. }
        )
    }
}

impl GlobalPoint {
    /// `f` with a finite altitude, for items whose altitude means nothing (DO_LAND_START).
    fn unchecked_alt(f: &ItemFields) -> ItemFields {
        ItemFields {
            z: if f.z.is_finite() { f.z } else { 0.0 },
            ..*f
        }
    }
}

/// The most items a mission holds (our choice; PX4 stores up to its dataman's
/// DM_KEY_WAYPOINTS_OFFBOARD_0_MAX).
pub const MAX_ITEMS: usize = 1000;

/// Mission-level checks once every item decoded: size, every DO_JUMP lands on an existing item
/// other than itself, and the landing patterns' order (see the module doc).
pub fn validate_mission(items: &[MissionItem]) -> Result<(), ItemError> {
    if items.len() > MAX_ITEMS {
        return Err(ItemError::TooMany(items.len()));
    }
    validate_landings(items)?;
    for (seq, it) in items.iter().enumerate() {
        if let ItemKind::DoJump { target_seq, .. } = it.kind {
            if target_seq as usize >= items.len() || target_seq as usize == seq {
                return Err(ItemError::JumpOutOfMission {
                    seq: seq as u16,
                    target: target_seq,
                });
            }
        }
    }
    Ok(())
}

/// The landing patterns' order: every DO_LAND_START is followed by a NAV_LAND (before the next
/// DO_LAND_START); a NAV_LAND has a positioned item before it (the final approach's start) and
/// ends the flight: after it only another landing pattern may come (an alternative RTL uses).
fn validate_landings(items: &[MissionItem]) -> Result<(), ItemError> {
    let mut open_start: Option<u16> = None;
    let mut landed_at: Option<u16> = None;
    let mut approach_from = false;
    for (seq, it) in items.iter().enumerate() {
        let seq = seq as u16;
        match it.kind {
            ItemKind::LandStart { .. } => {
                if let Some(s) = open_start {
                    return Err(ItemError::LandStartWithoutLand { seq: s });
                }
                open_start = Some(seq);
            }
            ItemKind::Land { .. } => {
                if !approach_from {
                    return Err(ItemError::LandWithoutApproach { seq });
                }
                if let (Some(land_seq), None) = (landed_at, open_start) {
                    return Err(ItemError::AfterLand { seq, land_seq });
                }
                open_start = None;
                landed_at = Some(seq);
                approach_from = false;
            }
            _ => {
                if let (Some(land_seq), None) = (landed_at, open_start) {
                    return Err(ItemError::AfterLand { seq, land_seq });
                }
                approach_from |= it.is_nav();
            }
        }
    }
    match open_start {
        Some(seq) => Err(ItemError::LandStartWithoutLand { seq }),
        None => Ok(()),
    }
}

/// The first DO_LAND_START of `items` (where RTL and the DO_LAND_START command continue the
/// mission), if the mission lands.
pub fn land_start_seq(items: &[MissionItem]) -> Option<u16> {
    items
        .iter()
        .position(|it| matches!(it.kind, ItemKind::LandStart { .. }))
        .map(|s| s as u16)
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

    fn wp(frame: u8, params: [f32; 4]) -> ItemFields {
        ItemFields {
            command: CMD_WAYPOINT,
            frame,
            autocontinue: true,
            params,
            x: 473_977_420,
            y: 85_455_940,
            z: 100.0,
        }
    }

    #[test]
    fn waypoint_acceptance_radius_nan_zero_or_set() {
        let nan = f32::NAN;
        for (p2, want) in [
            (nan, None),
            (0.0, None),
            (1.0, Some(1.0)),
            (25.0, Some(25.0)),
        ] {
            let it = MissionItem::decode(wp(FRAME_GLOBAL_RELATIVE_ALT_INT, [nan, p2, nan, nan]))
                .unwrap();
            match it.kind {
                ItemKind::Waypoint {
                    acceptance_radius_m,
                    point,
                    ..
                } => {
                    assert_eq!(acceptance_radius_m, want);
                    assert_eq!(point.alt_ref, AltRef::Home);
                }
                k => panic!("{k:?}"),
            }
        }
        for bad in [-1.0, f32::INFINITY] {
            assert!(matches!(
                MissionItem::decode(wp(FRAME_GLOBAL, [0.0, bad, 0.0, 0.0])),
                Err(ItemError::InvalidParam { index: 2, .. })
            ));
        }
    }

    #[test]
    fn refusals_name_the_cause() {
        let mut f = wp(FRAME_GLOBAL, [0.0; 4]);
        f.command = 85; // NAV_VTOL_LAND
        assert_eq!(
            MissionItem::decode(f),
            Err(ItemError::UnsupportedCommand(85))
        );
        let f = wp(1, [0.0; 4]); // MAV_FRAME_LOCAL_NED
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::UnsupportedFrame { frame: 1, .. })
        ));
        let f = wp(FRAME_MISSION, [0.0; 4]);
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::UnsupportedFrame { frame: 2, .. })
        ));
        let mut f = wp(FRAME_GLOBAL, [0.0; 4]);
        f.x = 910_000_000;
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::InvalidParam { index: 5, .. })
        ));
        let mut f = wp(FRAME_GLOBAL, [0.0; 4]);
        f.z = f32::NAN;
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::InvalidParam { index: 7, .. })
        ));
        let mut f = wp(FRAME_MISSION, [2.5, 1.0, 0.0, 0.0]);
        f.command = CMD_DO_JUMP;
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::InvalidParam { index: 1, .. })
        ));
        let mut f = wp(FRAME_MISSION, [3.0, 1.0, 0.0, 0.0]);
        f.command = CMD_DO_CHANGE_SPEED; // climb speed
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::InvalidParam { index: 1, .. })
        ));
        let mut f = wp(FRAME_GLOBAL, [0.0; 4]);
        f.command = CMD_LOITER_TURNS;
        assert!(matches!(
            MissionItem::decode(f),
            Err(ItemError::InvalidParam { index: 1, .. })
        ));
    }

    #[test]
    fn loiter_radius_sign_is_direction() {
        let mut f = wp(FRAME_GLOBAL, [30.0, 0.0, -80.0, 0.0]);
        f.command = CMD_LOITER_TIME;
        match MissionItem::decode(f).unwrap().kind {
            ItemKind::LoiterTime { radius, time_s, .. } => {
                assert_eq!(time_s, 30.0);
                assert_eq!(radius.radius_m, Some(80.0));
                assert!(!radius.clockwise);
            }
            k => panic!("{k:?}"),
        }
    }

    #[test]
    fn jumps_must_land_inside() {
        let w = MissionItem::decode(wp(FRAME_GLOBAL, [0.0; 4])).unwrap();
        let jump = |t: f32| {
            let mut f = wp(FRAME_MISSION, [t, 2.0, 0.0, 0.0]);
            f.command = CMD_DO_JUMP;
            MissionItem::decode(f).unwrap()
        };
        assert!(validate_mission(&[w, w, jump(0.0)]).is_ok());
        assert_eq!(
            validate_mission(&[w, w, jump(3.0)]),
            Err(ItemError::JumpOutOfMission { seq: 2, target: 3 })
        );
        assert_eq!(
            validate_mission(&[w, jump(1.0)]),
            Err(ItemError::JumpOutOfMission { seq: 1, target: 1 })
        );
    }
}
