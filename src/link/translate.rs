//! MAVLink <-> the ground router's project types (`crate::protocol::router`): the only place
//! the ground links' messages meet rust-mavlink (STYLE.md 4).
//!
//! The workspace builds rust-mavlink without `mav2-message-extensions`, so its structs lack the
//! MAVLink 2 extension fields. The messages whose extensions the clients need are framed here
//! by hand ([`Wire::Raw`], wire order of common.xml: base fields by size, then extensions):
//! MISSION_CURRENT (`total`, `mission_state`: MAVSDK ends a mission on COMPLETE), COMMAND_ACK
//! (`target_system/component`), the mission transfer messages (`mission_type`). Incoming
//! extension bytes are read from the frame's raw payload ([`ext_u8`]).
// Untrusted bytes (network, files) must never panic here (DESIGN.md, Bad input and faults).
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
use mavlink::Message;
use nalgebra::Vector3;
use ndsc_sim::mavudp::{mav, Frame};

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
    /// A message rust-mavlink frames.
    Msg(MavMessage),
    /// A payload we framed (message id, payload in wire order, extensions included).
    Raw { msg_id: u32, payload: Vec<u8> },
}

/// Mission items, commands and STATUSTEXT read the position/altitude context from here: the
/// vehicle's local frame, which does every global <-> local conversion.
pub use crate::vehicle::frame::Frame as Geo;

/// The payload of a frame (MAVLink 1 or 2), with zero-truncated bytes restored as zeros by
/// [`ext_u8`].
fn payload(f: &Frame) -> &[u8] {
    let (hdr, len) = match f.version {
        mavlink::MavlinkVersion::V2 => (10, f.raw.get(1).copied().unwrap_or(0) as usize),
        mavlink::MavlinkVersion::V1 => (6, f.raw.get(1).copied().unwrap_or(0) as usize),
    };
    f.raw.get(hdr..hdr + len).unwrap_or(&[])
}

/// The byte at `offset` of the payload (an extension field), 0 when truncated away.
pub fn ext_u8(f: &Frame, offset: usize) -> u8 {
    payload(f).get(offset).copied().unwrap_or(0)
}

fn name16(c: &mavlink::types::CharArray<16>) -> String {
    let b: &[u8] = c.as_ref();
    let text = b.split(|&x| x == 0).next().unwrap_or_default();
    String::from_utf8_lossy(text).into_owned()
}

/// Decodes a frame from a ground link. `None`: not for the session (our own echo, telemetry
/// of other systems, or a message we do not handle).
pub fn decode(f: &Frame, geo: &Geo) -> Option<(Endpoint, GroundIn)> {
    let from = Endpoint {
        system_id: f.header.system_id as u8,
        component_id: f.header.component_id,
    };
    if from == crate::protocol::OURS {
        return None; // our own frames looped back
    }
    let targets = |ts: u8, tc: u8| crate::protocol::targets_us(ts, tc);
    let m = |i: mp::Incoming| Some((from, GroundIn::Mission(i)));
    Some((
        from,
        match &f.msg {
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
                    mission_type: ext_u8(f, 4),
                }))
            }
            MavMessage::MISSION_REQUEST_INT(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::RequestInt(mp::MissionRequestInt {
                    seq: r.seq,
                    mission_type: ext_u8(f, 4),
                }))
            }
            MavMessage::MISSION_REQUEST(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::Request(mp::MissionRequestInt {
                    seq: r.seq,
                    mission_type: ext_u8(f, 4),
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
                    mission_type: ext_u8(f, 37),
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
                    ext_u8(f, 37),
                )))
            }
            MavMessage::MISSION_ACK(a) if targets(a.target_system, a.target_component) => {
                return m(mp::Incoming::Ack(mp::MissionAck {
                    r#type: a.mavtype as u8,
                    mission_type: ext_u8(f, 3),
                }))
            }
            MavMessage::MISSION_REQUEST_LIST(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::RequestList(mp::MissionRequestList {
                    mission_type: ext_u8(f, 2),
                }))
            }
            MavMessage::MISSION_CLEAR_ALL(r) if targets(r.target_system, r.target_component) => {
                return m(mp::Incoming::ClearAll(mp::MissionClearAll {
                    mission_type: ext_u8(f, 2),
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
/// parameters, position-target setpoints. No FTP, fence or rally (QGC asks for those only when
/// the bits say so).
pub fn capabilities() -> mav::MavProtocolCapability {
    use mav::MavProtocolCapability as C;
    C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
}

fn put16(v: &mut Vec<u8>, x: u16) {
    v.extend_from_slice(&x.to_le_bytes());
}
fn put32(v: &mut Vec<u8>, x: u32) {
    v.extend_from_slice(&x.to_le_bytes());
}
fn putf(v: &mut Vec<u8>, x: f32) {
    v.extend_from_slice(&x.to_le_bytes());
}

fn mission_item_int(to: Endpoint, i: &mp::MissionItemInt) -> Wire {
    let mut p = Vec::with_capacity(38);
    for x in [i.param1, i.param2, i.param3, i.param4] {
        putf(&mut p, x);
    }
    put32(&mut p, i.x as u32);
    put32(&mut p, i.y as u32);
    putf(&mut p, i.z);
    put16(&mut p, i.seq);
    put16(&mut p, i.command);
    p.extend_from_slice(&[
        to.system_id,
        to.component_id,
        i.frame,
        i.current,
        i.autocontinue,
    ]);
    p.push(i.mission_type);
    Wire::Raw {
        msg_id: 73,
        payload: p,
    }
}

fn mission_item_float(to: Endpoint, i: &mp::MissionItemInt) -> Wire {
    let (lat, lon) = i.float_lat_lon_deg();
    let mut p = Vec::with_capacity(38);
    for x in [i.param1, i.param2, i.param3, i.param4, lat, lon, i.z] {
        putf(&mut p, x);
    }
    put16(&mut p, i.seq);
    put16(&mut p, i.command);
    p.extend_from_slice(&[
        to.system_id,
        to.component_id,
        i.frame,
        i.current,
        i.autocontinue,
    ]);
    p.push(i.mission_type);
    Wire::Raw {
        msg_id: 39,
        payload: p,
    }
}

/// MISSION_CURRENT with its extensions (seq, total, mission_state, mission_mode).
pub fn mission_current(c: &mp::MissionCurrent) -> Wire {
    let mut p = Vec::with_capacity(6);
    put16(&mut p, c.seq);
    put16(&mut p, c.total);
    p.push(c.mission_state);
    p.push(c.mission_mode);
    Wire::Raw {
        msg_id: 42,
        payload: p,
    }
}

fn mission(o: &mp::Outgoing) -> Option<Wire> {
    use mp::Outgoing as O;
    Some(match o {
        O::Count { to, msg } => {
            let mut p = Vec::new();
            put16(&mut p, msg.count);
            p.extend_from_slice(&[to.system_id, to.component_id, msg.mission_type]);
            Wire::Raw {
                msg_id: 44,
                payload: p,
            }
        }
        O::RequestInt { to, msg } => {
            let mut p = Vec::new();
            put16(&mut p, msg.seq);
            p.extend_from_slice(&[to.system_id, to.component_id, msg.mission_type]);
            Wire::Raw {
                msg_id: 51,
                payload: p,
            }
        }
        O::Item { to, msg, int_form } => {
            if *int_form {
                mission_item_int(*to, msg)
            } else {
                mission_item_float(*to, msg)
            }
        }
        O::Ack { to, msg } => Wire::Raw {
            msg_id: 47,
            payload: vec![to.system_id, to.component_id, msg.r#type, msg.mission_type],
        },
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
            let mut p = Vec::new();
            put16(&mut p, *command);
            p.push(*result as u8);
            p.push(0); // progress
            put32(&mut p, 0); // result_param2
            p.extend_from_slice(&[to.system_id, to.component_id]);
            vec![Wire::Raw {
                msg_id: 77,
                payload: p,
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

/// Frames `w` as MAVLink 2 from `sys`/`comp` with sequence `seq` into `out`.
pub fn frame_into(w: &Wire, sys: u8, comp: u8, seq: u8, out: &mut Vec<u8>) {
    match w {
        Wire::Msg(m) => {
            let mut raw = mavlink::MAVLinkV2MessageRaw::new();
            raw.serialize_message(
                mavlink::MavHeader {
                    system_id: sys as u32,
                    component_id: comp,
                    sequence: seq,
                },
                m,
            );
            out.extend_from_slice(raw.raw_bytes());
        }
        Wire::Raw { msg_id, payload } => {
            // MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays).
            let len = payload
                .iter()
                .rposition(|&b| b != 0)
                .map_or(1, |last| last + 1)
                .min(payload.len())
                .min(255); // MAVLink 2's largest payload: the length byte cannot say more
            let kept = payload.get(..len).unwrap_or_default();
            let start = out.len();
            let [id0, id1, id2, _] = msg_id.to_le_bytes();
            out.extend_from_slice(&[0xFD, len as u8, 0, 0, seq, sys, comp, id0, id1, id2]);
            out.extend_from_slice(kept);
            let crc_input = out.get(start + 1..).unwrap_or_default();
            let crc = mavlink::calculate_crc(crc_input, MavMessage::extra_crc(*msg_id));
            out.extend_from_slice(&crc.to_le_bytes());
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
    use ndsc_sim::mavudp::{decode_datagram, LinkStats};

    fn roundtrip(w: &Wire) -> Frame {
        let mut buf = Vec::new();
        frame_into(w, 1, 1, 7, &mut buf);
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        assert_eq!(decode_datagram(&buf, &mut frames, &mut st), None, "{buf:?}");
        frames.remove(0)
    }

    #[test]
    fn hand_framed_mission_current_carries_its_extensions() {
        let w = mission_current(&mp::MissionCurrent {
            seq: 3,
            total: 7,
            mission_state: mp::MissionState::Complete as u8,
            mission_mode: 1,
        });
        let f = roundtrip(&w);
        match &f.msg {
            MavMessage::MISSION_CURRENT(d) => assert_eq!(d.seq, 3),
            m => panic!("{m:?}"),
        }
        assert_eq!(u16::from_le_bytes([ext_u8(&f, 2), ext_u8(&f, 3)]), 7);
        assert_eq!(ext_u8(&f, 4), 5);
        assert_eq!(ext_u8(&f, 5), 1);
        assert_eq!(ext_u8(&f, 40), 0);
    }

    #[test]
    fn hand_framed_ack_and_item_decode_with_the_crate() {
        let to = Endpoint {
            system_id: 255,
            component_id: 190,
        };
        let f = roundtrip(
            &encode(
                &Out::Ack {
                    to,
                    command: 512,
                    result: crate::protocol::commands::CmdResult::Unsupported,
                },
                None,
                &Geo {
                    origin: GeoOrigin::default(),
                    home_ned_m: Vector3::zeros(),
                },
                &mp::MissionCurrent {
                    seq: 0,
                    total: 0,
                    mission_state: 1,
                    mission_mode: 0,
                },
            )[0],
        );
        match &f.msg {
            MavMessage::COMMAND_ACK(a) => {
                assert_eq!(a.command, mav::MavCmd::MAV_CMD_REQUEST_MESSAGE);
                assert_eq!(a.result, mav::MavResult::MAV_RESULT_UNSUPPORTED);
            }
            m => panic!("{m:?}"),
        }
        assert_eq!((ext_u8(&f, 8), ext_u8(&f, 9)), (255, 190));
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
                #[allow(deprecated)]
                let fr = mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
                assert_eq!(d.frame, fr);
                assert_eq!((d.target_system, d.target_component), (255, 190));
            }
            m => panic!("{m:?}"),
        }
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
