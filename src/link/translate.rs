//! MAVLink <-> the ground router's project types (`crate::protocol::router`): the only place
//! the ground links' messages meet rust-mavlink.
//!
//! rust-mavlink is built with the MAVLink 2 extension fields, which the clients need:
//! MISSION_CURRENT (`total`, `mission_state`: MAVSDK ends a mission on COMPLETE), COMMAND_ACK
//! (`target_system/component`), the mission transfer messages (`mission_type`). Incoming
//! messages without them (MAVLink 1, or a sender built without extensions) read them as zero.
//!
//! Struct defaults to beware: the crate's `Default` of a bitmask field is its first flag, not
//! the empty set, so every bitmask field is set here by name.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
// The clients still send SET_MODE, MISSION_ITEM, MISSION_REQUEST, MISSION_SET_CURRENT and PING,
// all deprecated in common.xml: accepted on purpose.
#![allow(deprecated)]

use mav::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, MessageData};
use nalgebra::Vector3;
use ndsc_link::{mav, mav_enum, Encoder};

use crate::protocol::commands::CommandIn;
use crate::protocol::identity::{HeartbeatInfo, FLIGHT_SW_VERSION};
use crate::protocol::mission as mp;
use crate::protocol::params::{ParamEvent, ParamRequestList, ParamRequestRead, ParamSet};
use crate::protocol::router::{GroundIn, Out};
use crate::protocol::streams::Telemetry;
use crate::protocol::{Endpoint, Severity};
use crate::vehicle::modes::FlightMode;

/// One frame to send (most are `Msg`: boxing it would cost an allocation per frame).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Wire {
    /// A message of the dialect.
    Msg(MavMessage),
    /// A COMMAND_ACK for a command outside the dialect, which the crate's `MavCmd` cannot
    /// hold: the crate's payload with the command's number written over its first field.
    AckOutsideDialect {
        /// The crate's payload (its command field a placeholder).
        ack: mav::COMMAND_ACK_DATA,
        /// MAV_CMD number.
        command: u16,
    },
}

impl Wire {
    /// Appends this frame to `out` (MAVLink 2, `enc`'s ids and next sequence number).
    pub fn encode(&self, enc: &mut Encoder, out: &mut Vec<u8>) -> usize {
        match self {
            Wire::Msg(m) => enc.encode(m, out),
            Wire::AckOutsideDialect { ack, command } => {
                let mut p = [0u8; mav::COMMAND_ACK_DATA::ENCODED_LEN];
                ack.ser(MavlinkVersion::V2, &mut p);
                // wire order: command (uint16_t) is the first field
                copy_prefix(&mut p, &command.to_le_bytes());
                enc.encode_raw(mav::COMMAND_ACK_DATA::ID, &p, out)
            }
        }
    }
}

/// Mission items, commands and STATUSTEXT read the position/altitude context from here: the
/// vehicle's local frame, which does every global <-> local conversion.
pub use crate::vehicle::frame::Frame as Geo;

fn name16(c: &mavlink::types::CharArray<16>) -> String {
    let b: &[u8] = c.as_ref();
    let text = b.split(|&x| x == 0).next().unwrap_or_default();
    String::from_utf8_lossy(text).into_owned()
}

/// Decodes a frame from a ground link. `None`: not for the session (our own echo, telemetry
/// of other systems, or a message we do not handle).
pub fn decode(header: &MavHeader, msg: &MavMessage, geo: &Geo) -> Option<(Endpoint, GroundIn)> {
    decode_for(crate::protocol::OURS.system_id, header, msg, geo)
}

/// [`decode`] for the vehicle `system_id` (a fleet's vehicle): the mission messages' target is
/// checked against it, and its own frames looped back are dropped.
pub fn decode_for(
    system_id: u8,
    header: &MavHeader,
    msg: &MavMessage,
    geo: &Geo,
) -> Option<(Endpoint, GroundIn)> {
    let from = Endpoint {
        system_id: header.system_id as u8,
        component_id: header.component_id,
    };
    if from.system_id == system_id && from.component_id == crate::protocol::OURS.component_id {
        return None; // our own frames looped back
    }
    let targets = |ts: u8, tc: u8| crate::protocol::targets_us(system_id, ts, tc);
    let m = |i: mp::Incoming| Some((from, GroundIn::Mission(i)));
    Some((
        from,
        match msg {
            MavMessage::HEARTBEAT(h) => {
                if h.mavtype != mav::MavType::MAV_TYPE_GCS {
                    return None;
                }
                GroundIn::Heartbeat
            }
            MavMessage::COMMAND_LONG(c) => GroundIn::Command(CommandIn {
                sender: from,
                target_system: c.target_system,
                target_component: c.target_component,
                command: c.command as u32 as u16,
                params: [c.param1, c.param2, c.param3, c.param4],
                p5: c.param5 as f64,
                p6: c.param6 as f64,
                p7: c.param7,
                int_frame: None,
            }),
            MavMessage::COMMAND_INT(c) => GroundIn::Command(CommandIn {
                sender: from,
                target_system: c.target_system,
                target_component: c.target_component,
                command: c.command as u32 as u16,
                params: [c.param1, c.param2, c.param3, c.param4],
                p5: c.x as f64,
                p6: c.y as f64,
                p7: c.z,
                int_frame: Some(c.frame as u8),
            }),
            MavMessage::SET_MODE(s) => GroundIn::SetMode {
                target_system: s.target_system,
                base_mode: s.base_mode.bits(),
                custom_mode: s.custom_mode,
            },
            MavMessage::PARAM_REQUEST_LIST(p) => {
                GroundIn::Param(ParamEvent::RequestList(ParamRequestList {
                    sender: from,
                    target_system: p.target_system,
                    target_component: p.target_component,
                }))
            }
            MavMessage::PARAM_REQUEST_READ(p) => {
                GroundIn::Param(ParamEvent::RequestRead(ParamRequestRead {
                    sender: from,
                    target_system: p.target_system,
                    target_component: p.target_component,
                    param_id: name16(&p.param_id),
                    param_index: p.param_index,
                }))
            }
            MavMessage::PARAM_SET(p) => GroundIn::Param(ParamEvent::Set(ParamSet {
                sender: from,
                target_system: p.target_system,
                target_component: p.target_component,
                param_id: name16(&p.param_id),
                value_bits: p.param_value.to_bits(),
                param_type: p.param_type as u8,
            })),
            // Mission messages: target checked here (the protocol expects it done).
            MavMessage::MISSION_COUNT(c) if targets(c.target_system, c.target_component) => {
                return m(mp::Incoming::Count(mp::MissionCount {
                    count: c.count,
                    mission_type: c.mission_type as u8,
                }))
            }
            MavMessage::MISSION_REQUEST_INT(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::RequestInt(mp::MissionRequestInt {
                    seq: r.seq,
                    mission_type: r.mission_type as u8,
                }))
            }
            MavMessage::MISSION_REQUEST(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::Request(mp::MissionRequestInt {
                    seq: r.seq,
                    mission_type: r.mission_type as u8,
                }))
            }
            MavMessage::MISSION_ITEM_INT(i) if targets(i.target_system, i.target_component) => {
                return m(mp::Incoming::Item(mp::MissionItemInt {
                    seq: i.seq,
                    frame: i.frame as u8,
                    command: i.command as u32 as u16,
                    current: i.current,
                    autocontinue: i.autocontinue,
                    param1: i.param1,
                    param2: i.param2,
                    param3: i.param3,
                    param4: i.param4,
                    x: i.x,
                    y: i.y,
                    z: i.z,
                    mission_type: i.mission_type as u8,
                }))
            }
            MavMessage::MISSION_ITEM(i) if targets(i.target_system, i.target_component) => {
                return m(mp::Incoming::Item(mp::MissionItemInt::from_float_item(
                    i.seq,
                    i.frame as u8,
                    i.command as u32 as u16,
                    i.current,
                    i.autocontinue,
                    [i.param1, i.param2, i.param3, i.param4],
                    i.x,
                    i.y,
                    i.z,
                    i.mission_type as u8,
                )))
            }
            MavMessage::MISSION_ACK(a) if targets(a.target_system, a.target_component) => {
                return m(mp::Incoming::Ack(mp::MissionAck {
                    r#type: a.mavtype as u8,
                    mission_type: a.mission_type as u8,
                }))
            }
            MavMessage::MISSION_REQUEST_LIST(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::RequestList(mp::MissionRequestList {
                    mission_type: r.mission_type as u8,
                }))
            }
            MavMessage::MISSION_CLEAR_ALL(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::ClearAll(mp::MissionClearAll {
                    mission_type: r.mission_type as u8,
                }))
            }
            MavMessage::MISSION_SET_CURRENT(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::SetCurrent(mp::MissionSetCurrent {
                    seq: r.seq,
                }))
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) => {
                use mav::PositionTargetTypemask as T;
                let pos_ignored = s.type_mask.intersects(
                    T::POSITION_TARGET_TYPEMASK_X_IGNORE
                        | T::POSITION_TARGET_TYPEMASK_Y_IGNORE
                        | T::POSITION_TARGET_TYPEMASK_Z_IGNORE,
                );
                let local = s.coordinate_frame == mav::MavFrame::MAV_FRAME_LOCAL_NED;
                GroundIn::PositionTarget {
                    target_system: s.target_system,
                    target_component: s.target_component,
                    pos_ned_m: (!pos_ignored && local)
                        .then(|| Vector3::new(s.x as f64, s.y as f64, s.z as f64)),
                }
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(s) => {
                use mav::PositionTargetTypemask as T;
                let pos_ignored = s.type_mask.intersects(
                    T::POSITION_TARGET_TYPEMASK_X_IGNORE
                        | T::POSITION_TARGET_TYPEMASK_Y_IGNORE
                        | T::POSITION_TARGET_TYPEMASK_Z_IGNORE,
                );
                #[allow(deprecated)]
                let up = match s.coordinate_frame {
                    mav::MavFrame::MAV_FRAME_GLOBAL | mav::MavFrame::MAV_FRAME_GLOBAL_INT => {
                        Some(geo.up_of_msl(s.alt as f64))
                    }
                    mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                    | mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
                        Some(geo.up_of_rel(s.alt as f64))
                    }
                    _ => None,
                };
                let pos = match up {
                    Some(up) if !pos_ignored => {
                        let n = geo.ned_of_e7(s.lat_int, s.lon_int, geo.origin.alt_m);
                        Some(Vector3::new(n.x, n.y, -up))
                    }
                    _ => None,
                };
                GroundIn::PositionTarget {
                    target_system: s.target_system,
                    target_component: s.target_component,
                    pos_ned_m: pos,
                }
            }
            MavMessage::PING(p) => GroundIn::Ping {
                target_system: p.target_system,
                target_component: p.target_component,
                seq: p.seq,
                time_usec: p.time_usec,
            },
            MavMessage::FILE_TRANSFER_PROTOCOL(t) => GroundIn::Ftp {
                target_system: t.target_system,
                target_component: t.target_component,
                seq: u16::from_le_bytes([
                    t.payload.first().copied().unwrap_or(0),
                    t.payload.get(1).copied().unwrap_or(0),
                ]),
                session: t.payload.get(2).copied().unwrap_or(0),
                opcode: t.payload.get(3).copied().unwrap_or(0),
            },
            _ => return None,
        },
    ))
}

/// A COMMAND_LONG (76) or COMMAND_INT (75) whose MAV_CMD is outside the common dialect: the
/// crate cannot parse it, but it still deserves an UNSUPPORTED (never silence). `frame` is the
/// CRC-checked frame bytes (MAVLink 1 or 2).
pub fn decode_unknown_command(frame: &[u8]) -> Option<(Endpoint, GroundIn)> {
    let at = |i: usize| frame.get(i).copied();
    let (hdr, msgid, sys, comp) = match *frame.first()? {
        0xFD => (
            10,
            u32::from_le_bytes([at(7)?, at(8)?, at(9)?, 0]),
            at(5)?,
            at(6)?,
        ),
        0xFE => (6, at(5)? as u32, at(3)?, at(4)?),
        _ => return None,
    };
    let len = at(1)? as usize;
    // the payload, zero-padded to the longest of the two layouts (MAVLink 2 trims trailing zeros)
    let mut p = [0u8; 40];
    for (d, s) in p.iter_mut().zip(frame.get(hdr..hdr + len)?) {
        *d = *s;
    }
    let word = |i: usize| -> [u8; 4] {
        p.get(i..i + 4)
            .and_then(|w| w.try_into().ok())
            .unwrap_or([0; 4])
    };
    let f = |i: usize| f32::from_le_bytes(word(i));
    let c = match msgid {
        // param1..7 (28 bytes), command u16, target_system, target_component, confirmation.
        76 => CommandIn {
            sender: Endpoint {
                system_id: sys,
                component_id: comp,
            },
            target_system: p[30],
            target_component: p[31],
            command: u16::from_le_bytes([p[28], p[29]]),
            params: [f(0), f(4), f(8), f(12)],
            p5: f(16) as f64,
            p6: f(20) as f64,
            p7: f(24),
            int_frame: None,
        },
        // param1..4, x i32, y i32, z f32 (28 bytes), command u16, target_system,
        // target_component, frame, current, autocontinue.
        75 => CommandIn {
            sender: Endpoint {
                system_id: sys,
                component_id: comp,
            },
            target_system: p[30],
            target_component: p[31],
            command: u16::from_le_bytes([p[28], p[29]]),
            params: [f(0), f(4), f(8), f(12)],
            p5: i32::from_le_bytes(word(16)) as f64,
            p6: i32::from_le_bytes(word(20)) as f64,
            p7: f(24),
            int_frame: Some(p[32]),
        },
        _ => return None,
    };
    Some((c.sender, GroundIn::Command(c)))
}

fn severity(s: Severity) -> mav::MavSeverity {
    use mav::MavSeverity as M;
    match s {
        Severity::Emergency => M::MAV_SEVERITY_EMERGENCY,
        Severity::Alert => M::MAV_SEVERITY_ALERT,
        Severity::Critical => M::MAV_SEVERITY_CRITICAL,
        Severity::Error => M::MAV_SEVERITY_ERROR,
        Severity::Warning => M::MAV_SEVERITY_WARNING,
        Severity::Notice => M::MAV_SEVERITY_NOTICE,
        Severity::Info => M::MAV_SEVERITY_INFO,
        Severity::Debug => M::MAV_SEVERITY_DEBUG,
    }
}

fn param_type(t: u8) -> mav::MavParamType {
    use mav::MavParamType as P;
    match t {
        1 => P::MAV_PARAM_TYPE_UINT8,
        2 => P::MAV_PARAM_TYPE_INT8,
        3 => P::MAV_PARAM_TYPE_UINT16,
        4 => P::MAV_PARAM_TYPE_INT16,
        5 => P::MAV_PARAM_TYPE_UINT32,
        6 => P::MAV_PARAM_TYPE_INT32,
        _ => P::MAV_PARAM_TYPE_REAL32,
    }
}

/// The HEARTBEAT of `h` (MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_PX4, MAVLink 2).
pub fn heartbeat(h: &HeartbeatInfo) -> MavMessage {
    use mav::MavModeFlag as F;
    let mut base = F::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    // PX4 also sets the auto/guided/stabilize flags by mode (commander's set_nav_state flags).
    base |= F::MAV_MODE_FLAG_STABILIZE_ENABLED | F::MAV_MODE_FLAG_GUIDED_ENABLED;
    if h.mode != FlightMode::Offboard {
        base |= F::MAV_MODE_FLAG_AUTO_ENABLED;
    }
    if h.armed {
        base |= F::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = match h.status as u8 {
        1 => mav::MavState::MAV_STATE_BOOT,
        3 => mav::MavState::MAV_STATE_STANDBY,
        4 => mav::MavState::MAV_STATE_ACTIVE,
        5 => mav::MavState::MAV_STATE_CRITICAL,
        _ => mav::MavState::MAV_STATE_EMERGENCY,
    };
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: h.custom_mode(),
        mavtype: mav::MavType::MAV_TYPE_FIXED_WING,
        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

/// Our capabilities (AUTOPILOT_VERSION): MAVLink 2, MISSION_INT, COMMAND_INT, bytewise
/// parameters, position-target setpoints, fence and rally transfers (QGC sends and asks for a
/// plan's geofence and rally points only when those two bits are set). No FTP.
pub fn capabilities() -> mav::MavProtocolCapability {
    use mav::MavProtocolCapability as C;
    C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
}

/// The crate's enum of a number the protocol layer keeps as an integer. Every number reaching
/// here comes from a store or state machine that only holds values of the dialect; one that
/// does not fit falls back to the enum's zero-valued default rather than dropping the message.
fn or_default<T: Default>(v: Option<T>) -> T {
    v.unwrap_or_default()
}

fn mission_type(t: u8) -> mav::MavMissionType {
    or_default(mav_enum(t))
}

fn mission_item_int(to: Endpoint, i: &mp::MissionItemInt) -> Wire {
    Wire::Msg(MavMessage::MISSION_ITEM_INT(mav::MISSION_ITEM_INT_DATA {
        param1: i.param1,
        param2: i.param2,
        param3: i.param3,
        param4: i.param4,
        x: i.x,
        y: i.y,
        z: i.z,
        seq: i.seq,
        command: or_default(mav_enum(i.command)),
        target_system: to.system_id,
        target_component: to.component_id,
        frame: or_default(mav_enum(i.frame)),
        current: i.current,
        autocontinue: i.autocontinue,
        mission_type: mission_type(i.mission_type),
    }))
}

fn mission_item_float(to: Endpoint, i: &mp::MissionItemInt) -> Wire {
    let (lat, lon) = i.float_lat_lon_deg();
    Wire::Msg(MavMessage::MISSION_ITEM(mav::MISSION_ITEM_DATA {
        param1: i.param1,
        param2: i.param2,
        param3: i.param3,
        param4: i.param4,
        x: lat,
        y: lon,
        z: i.z,
        seq: i.seq,
        command: or_default(mav_enum(i.command)),
        target_system: to.system_id,
        target_component: to.component_id,
        frame: or_default(mav_enum(i.frame)),
        current: i.current,
        autocontinue: i.autocontinue,
        mission_type: mission_type(i.mission_type),
    }))
}

/// MISSION_CURRENT with its extensions (seq, total, mission_state, mission_mode; no mission,
/// fence or rally ids).
pub fn mission_current(c: &mp::MissionCurrent) -> Wire {
    Wire::Msg(MavMessage::MISSION_CURRENT(mav::MISSION_CURRENT_DATA {
        seq: c.seq,
        total: c.total,
        mission_state: or_default(mav_enum(c.mission_state)),
        mission_mode: c.mission_mode,
        mission_id: 0,
        fence_id: 0,
        rally_points_id: 0,
    }))
}

fn mission(o: &mp::Outgoing) -> Option<Wire> {
    use mp::Outgoing as O;
    Some(match o {
        O::Count { to, msg } => Wire::Msg(MavMessage::MISSION_COUNT(mav::MISSION_COUNT_DATA {
            count: msg.count,
            target_system: to.system_id,
            target_component: to.component_id,
            mission_type: mission_type(msg.mission_type),
            opaque_id: 0,
        })),
        O::RequestInt { to, msg } => Wire::Msg(MavMessage::MISSION_REQUEST_INT(
            mav::MISSION_REQUEST_INT_DATA {
                seq: msg.seq,
                target_system: to.system_id,
                target_component: to.component_id,
                mission_type: mission_type(msg.mission_type),
            },
        )),
        O::Item { to, msg, int_form } => {
            if *int_form {
                mission_item_int(*to, msg)
            } else {
                mission_item_float(*to, msg)
            }
        }
        O::Ack { to, msg } => Wire::Msg(MavMessage::MISSION_ACK(mav::MISSION_ACK_DATA {
            target_system: to.system_id,
            target_component: to.component_id,
            mavtype: or_default(mav_enum(msg.r#type)),
            mission_type: mission_type(msg.mission_type),
            opaque_id: 0,
        })),
        O::Current(c) => mission_current(c),
        O::ItemReached(r) => Wire::Msg(MavMessage::MISSION_ITEM_REACHED(
            mav::MISSION_ITEM_REACHED_DATA { seq: r.seq },
        )),
        O::StatusText(t) => Wire::Msg(statustext(t.severity, &t.text)),
        O::Changed(_) => return None,
    })
}

/// Copies as much of `src` as fits into the start of `dst`.
pub(crate) fn copy_prefix(dst: &mut [u8], src: &[u8]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// A STATUSTEXT (truncated to the 50 characters one message carries).
pub fn statustext(sev: Severity, text: &str) -> MavMessage {
    let mut b = [0u8; 50];
    copy_prefix(&mut b, text.as_bytes());
    MavMessage::STATUSTEXT(mav::STATUSTEXT_DATA {
        severity: severity(sev),
        text: b.into(),
        id: 0, // one chunk
        chunk_seq: 0,
    })
}

fn standard_mode(m: FlightMode) -> mav::MavStandardMode {
    use mav::MavStandardMode as S;
    match m {
        FlightMode::Offboard => S::MAV_STANDARD_MODE_NON_STANDARD,
        FlightMode::Mission => S::MAV_STANDARD_MODE_MISSION,
        FlightMode::Loiter => S::MAV_STANDARD_MODE_POSITION_HOLD,
        FlightMode::Rtl => S::MAV_STANDARD_MODE_SAFE_RECOVERY,
        FlightMode::Takeoff => S::MAV_STANDARD_MODE_TAKEOFF,
        FlightMode::Land => S::MAV_STANDARD_MODE_LAND,
    }
}

/// The frames of one outgoing message.
pub fn encode(o: &Out, t: Option<&Telemetry>, geo: &Geo, mc: &mp::MissionCurrent) -> Vec<Wire> {
    match o {
        Out::Heartbeat(h) => vec![Wire::Msg(heartbeat(h))],
        Out::Ack {
            to,
            command,
            result,
        } => {
            let ack = mav::COMMAND_ACK_DATA {
                command: mav::MavCmd::DEFAULT,
                result: or_default(mav_enum(*result as u8)),
                progress: 0,
                result_param2: 0,
                target_system: to.system_id,
                target_component: to.component_id,
            };
            vec![match mav_enum(*command) {
                Some(command) => Wire::Msg(MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                    command,
                    ..ack
                })),
                None => Wire::AckOutsideDialect {
                    ack,
                    command: *command,
                },
            }]
        }
        Out::Text(s) => vec![Wire::Msg(statustext(s.severity, &s.text))],
        Out::AutopilotVersion => {
            let mut custom = [0u8; 8];
            custom[..5].copy_from_slice(b"ndscd");
            vec![Wire::Msg(MavMessage::AUTOPILOT_VERSION(
                mav::AUTOPILOT_VERSION_DATA {
                    capabilities: capabilities(),
                    uid: 0x6e64_7363_6400_0001, // "ndscd" + 1: stable, distinct from real boards
                    flight_sw_version: FLIGHT_SW_VERSION,
                    middleware_sw_version: FLIGHT_SW_VERSION,
                    os_sw_version: 0,
                    board_version: 0,
                    vendor_id: 0,
                    product_id: 0,
                    flight_custom_version: custom,
                    middleware_custom_version: [0; 8],
                    os_custom_version: [0; 8],
                    uid2: [0; 18],
                },
            ))]
        }
        Out::Stream(s) => match t {
            Some(t) => super::translate_streams::stream(*s, t, geo, mc),
            None => Vec::new(),
        },
        Out::MessageInterval {
            msg_id,
            interval_us,
        } => vec![Wire::Msg(MavMessage::MESSAGE_INTERVAL(
            mav::MESSAGE_INTERVAL_DATA {
                interval_us: *interval_us,
                message_id: (*msg_id).min(u16::MAX as u32) as u16,
            },
        ))],
        Out::AvailableModes { index, count, mode } => {
            let mut name = [0u8; 35];
            // at most 34 bytes: the last one stays NUL
            copy_prefix(
                &mut name,
                mode.name()
                    .as_bytes()
                    .get(..34)
                    .unwrap_or(mode.name().as_bytes()),
            );
            let props = if *mode == FlightMode::Offboard {
                mav::MavModeProperty::empty()
            } else {
                mav::MavModeProperty::MAV_MODE_PROPERTY_AUTO_MODE
            };
            vec![Wire::Msg(MavMessage::AVAILABLE_MODES(
                mav::AVAILABLE_MODES_DATA {
                    custom_mode: crate::protocol::identity::custom_mode(*mode),
                    properties: props,
                    number_modes: *count,
                    mode_index: *index,
                    standard_mode: standard_mode(*mode),
                    mode_name: name.into(),
                },
            ))]
        }
        Out::Param(v) => {
            let mut id = [0u8; 16];
            copy_prefix(&mut id, v.name.as_bytes());
            vec![Wire::Msg(MavMessage::PARAM_VALUE(mav::PARAM_VALUE_DATA {
                param_value: f32::from_bits(v.value_bits()),
                param_count: v.count,
                param_index: v.index,
                param_id: id.into(),
                param_type: param_type(v.param_type()),
            }))]
        }
        Out::Mission(m) => mission(m).into_iter().collect(),
        Out::Pong { to, seq, time_usec } => vec![Wire::Msg(MavMessage::PING(mav::PING_DATA {
            time_usec: *time_usec,
            seq: *seq,
            target_system: to.system_id,
            target_component: to.component_id,
        }))],
        Out::FtpNak {
            to,
            seq,
            session,
            req_opcode,
            error,
        } => {
            let mut payload = [0u8; 251];
            payload[0..2].copy_from_slice(&seq.to_le_bytes());
            payload[2] = *session;
            payload[3] = crate::protocol::router::ftp::OP_NAK;
            payload[4] = 1; // size: one byte of data, the error code
            payload[5] = *req_opcode;
            payload[12] = *error;
            vec![Wire::Msg(MavMessage::FILE_TRANSFER_PROTOCOL(
                mav::FILE_TRANSFER_PROTOCOL_DATA {
                    target_network: 0,
                    target_system: to.system_id,
                    target_component: to.component_id,
                    payload,
                },
            ))]
        }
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
    use crate::guidance::geo::GeoOrigin;
    use ndsc_link::{decode_datagram, Frame, LinkStats};

    fn roundtrip(w: &Wire) -> Frame {
        let mut buf = Vec::new();
        w.encode(&mut Encoder::new(1, 1), &mut buf);
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        assert_eq!(decode_datagram(&buf, &mut frames, &mut st), None, "{buf:?}");
        frames.remove(0)
    }

    fn geo0() -> Geo {
        Geo {
            origin: GeoOrigin::default(),
            home_ned_m: Vector3::zeros(),
        }
    }

    fn mc0() -> mp::MissionCurrent {
        mp::MissionCurrent {
            seq: 0,
            total: 0,
            mission_state: 1,
            mission_mode: 0,
        }
    }

    /// The payload bytes of a MAVLink 2 frame, as sent (trailing zeros cut).
    fn payload(f: &Frame) -> &[u8] {
        &f.raw[10..10 + f.raw[1] as usize]
    }

    #[test]
    fn mission_current_carries_its_extensions() {
        let w = mission_current(&mp::MissionCurrent {
            seq: 3,
            total: 7,
            mission_state: mp::MissionState::Complete as u8,
            mission_mode: 1,
        });
        let f = roundtrip(&w);
        match &f.msg {
            MavMessage::MISSION_CURRENT(d) => {
                assert_eq!((d.seq, d.total, d.mission_mode), (3, 7, 1));
                assert_eq!(d.mission_state, mav::MissionState::MISSION_STATE_COMPLETE);
            }
            m => panic!("{m:?}"),
        }
        // the bytes the hand-packed frame had: seq, total, state, mode; the ids cut as zeros
        assert_eq!(payload(&f), &[3, 0, 7, 0, 5, 1]);
    }

    #[test]
    fn acks_carry_their_targets_in_and_outside_the_dialect() {
        let to = Endpoint {
            system_id: 255,
            component_id: 190,
        };
        let ack = |command| Out::Ack {
            to,
            command,
            result: crate::protocol::commands::CmdResult::Unsupported,
        };
        let f = roundtrip(&encode(&ack(512), None, &geo0(), &mc0())[0]);
        match &f.msg {
            MavMessage::COMMAND_ACK(a) => {
                assert_eq!(a.command, mav::MavCmd::MAV_CMD_REQUEST_MESSAGE);
                assert_eq!(a.result, mav::MavResult::MAV_RESULT_UNSUPPORTED);
                assert_eq!((a.target_system, a.target_component), (255, 190));
            }
            m => panic!("{m:?}"),
        }
        // command, result, progress, result_param2, targets
        assert_eq!(payload(&f), &[0, 2, 3, 0, 0, 0, 0, 0, 255, 190]);
        // MAV_CMD 42428 is not in the dialect: same layout, the crate cannot parse it back
        let mut buf = Vec::new();
        encode(&ack(42428), None, &geo0(), &mc0())[0].encode(&mut Encoder::new(1, 1), &mut buf);
        let mut st = LinkStats::default();
        let e = decode_datagram(&buf, &mut Vec::new(), &mut st);
        assert_eq!(e, Some(ndsc_link::DecodeError::BadPayload { msgid: 77 }));
        assert_eq!(
            &buf[10..buf.len() - 2],
            &[0xBC, 0xA5, 3, 0, 0, 0, 0, 0, 255, 190]
        );
    }

    #[test]
    fn mission_items_decode_with_the_crate() {
        let to = Endpoint {
            system_id: 255,
            component_id: 190,
        };
        let item = mp::MissionItemInt {
            seq: 2,
            frame: 6,
            command: 16,
            current: 0,
            autocontinue: 1,
            param1: 0.0,
            param2: 25.0,
            param3: 0.0,
            param4: f32::NAN,
            x: 473_977_420,
            y: 85_455_940,
            z: 120.0,
            mission_type: 0,
        };
        let f = roundtrip(&mission_item_int(to, &item));
        match &f.msg {
            MavMessage::MISSION_ITEM_INT(d) => {
                assert_eq!(
                    (d.seq, d.x, d.y, d.z, d.param2),
                    (2, 473_977_420, 85_455_940, 120.0, 25.0)
                );
                assert_eq!(d.command, mav::MavCmd::MAV_CMD_NAV_WAYPOINT);
                let fr = mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
                assert_eq!(d.frame, fr);
                assert_eq!((d.target_system, d.target_component), (255, 190));
                assert_eq!(
                    d.mission_type,
                    mav::MavMissionType::MAV_MISSION_TYPE_MISSION
                );
            }
            m => panic!("{m:?}"),
        }
        // a fence item keeps its mission_type, the payload's last byte
        let fence = mp::MissionItemInt {
            mission_type: 1,
            ..item
        };
        let f = roundtrip(&mission_item_float(to, &fence));
        assert_eq!(payload(&f).len(), 38);
        assert_eq!(payload(&f)[37], 1);
        match &f.msg {
            MavMessage::MISSION_ITEM(d) => {
                assert_eq!(d.mission_type, mav::MavMissionType::MAV_MISSION_TYPE_FENCE)
            }
            m => panic!("{m:?}"),
        }
    }

    #[test]
    fn incoming_extensions_are_read_and_missing_ones_are_zero() {
        let mut enc = Encoder::new(255, 190);
        // MISSION_COUNT for the fence, then the same without its extension bytes (a sender
        // without extensions): mission_type 0
        let full = [5, 0, 1, 1, 1];
        for (payload, want) in [(&full[..], 1u8), (&full[..4], 0)] {
            let mut buf = Vec::new();
            enc.encode_raw(44, payload, &mut buf);
            let mut frames = Vec::new();
            decode_datagram(&buf, &mut frames, &mut LinkStats::default());
            let (_, msg) = decode(&frames[0].header, &frames[0].msg, &geo0()).unwrap();
            let GroundIn::Mission(mp::Incoming::Count(c)) = msg else {
                panic!("{msg:?}")
            };
            assert_eq!((c.count, c.mission_type), (5, want));
        }
    }

    #[test]
    fn autopilot_version_sends_no_uid2() {
        // base fields only (60 bytes): the 18-byte uid2 extension is zero and cut
        let f = roundtrip(&encode(&Out::AutopilotVersion, None, &geo0(), &mc0())[0]);
        assert!(payload(&f).len() <= 60, "{}", payload(&f).len());
    }

    #[test]
    fn a_command_outside_the_dialect_is_still_decoded_for_an_unsupported() {
        // COMMAND_LONG with MAV_CMD 42428 (ArduPilot's DO_SEND_BANNER, not in common.xml).
        let mut p = vec![0u8; 33];
        p[28..30].copy_from_slice(&42428u16.to_le_bytes());
        p[30] = 1;
        p[31] = 1;
        let mut frame = vec![0xFD, 33, 0, 0, 5, 255, 190, 76, 0, 0];
        frame.extend_from_slice(&p);
        frame.extend_from_slice(&[0, 0]); // the CRC is the caller's business
        let (from, msg) = decode_unknown_command(&frame).unwrap();
        assert_eq!((from.system_id, from.component_id), (255, 190));
        let GroundIn::Command(c) = msg else { panic!() };
        assert_eq!(
            (c.command, c.target_system, c.target_component),
            (42428, 1, 1)
        );
        assert!(c.int_frame.is_none());
    }
}
