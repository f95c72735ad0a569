//! The ground link end to end: `ndscd up` on loopback with ephemeral ports, a test "ground
//! station" socket as its GCS remote. Identity (HEARTBEAT), AUTOPILOT_VERSION on request, mode
//! changes visible in the next heartbeat, UNSUPPORTED for unknown commands, refusals with a
//! reason, the parameter protocol's echo/refusal/persistence, PING, the MAVFTP NAK, message
//! intervals (counted on the vehicle's own time stamps, not the wall clock), and garbage input.

#![allow(deprecated)] // PING is deprecated in common.xml but still what tools send

mod common;

use std::time::{Duration, Instant};

use common::gcs::{scratch, Gs, WAIT};
use mav::MavMessage;
use ndsc_link::mav;

const NAN: f32 = f32::NAN;
const OFFBOARD: u32 = 6 << 16;
const AUTO_LOITER: u32 = (4 << 16) | (3 << 24);

#[test]
fn heartbeat_says_px4_fixed_wing_armed_in_offboard() {
    let mut gs = Gs::start("hb", None);
    // The first heartbeats may come before the first state (MAV_STATE_BOOT): look at one after.
    gs.until(|f| matches!(f.msg, MavMessage::GLOBAL_POSITION_INT(_)));
    let f = gs.until(|f| matches!(f.msg, MavMessage::HEARTBEAT(_)));
    assert_eq!(f.version, mavlink::MavlinkVersion::V2);
    assert_eq!((f.header.system_id, f.header.component_id), (1, 1));
    let MavMessage::HEARTBEAT(h) = f.msg else {
        unreachable!()
    };
    assert_eq!(h.mavtype, mav::MavType::MAV_TYPE_FIXED_WING);
    assert_eq!(h.autopilot, mav::MavAutopilot::MAV_AUTOPILOT_PX4);
    assert!(h.base_mode.contains(
        mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
    ));
    assert_eq!(h.custom_mode, OFFBOARD);
    assert_eq!(h.system_status, mav::MavState::MAV_STATE_ACTIVE);
}

#[test]
fn autopilot_version_on_request_message_and_on_520() {
    let mut gs = Gs::start("ver", None);
    gs.heartbeat();
    for (cmd, p1) in [
        (mav::MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0),
        (mav::MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1.0),
    ] {
        gs.command(cmd, [p1, NAN, NAN, NAN, NAN, NAN, NAN]);
        let mut acked = false;
        let f = gs.until(|f| {
            if matches!(&f.msg, MavMessage::COMMAND_ACK(a) if a.command == cmd
                && a.result == mav::MavResult::MAV_RESULT_ACCEPTED)
            {
                acked = true;
            }
            matches!(f.msg, MavMessage::AUTOPILOT_VERSION(_))
        });
        assert!(acked, "{cmd:?}: the ACK comes before the message");
        let MavMessage::AUTOPILOT_VERSION(v) = f.msg else {
            unreachable!()
        };
        use mav::MavProtocolCapability as C;
        assert!(v.capabilities.contains(
            C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        ));
        assert!(!v.capabilities.contains(C::MAV_PROTOCOL_CAPABILITY_FTP));
        // PX4's encoding major<<24 | minor<<16 | patch<<8 | type: at least 1.4.1.
        assert!(
            v.flight_sw_version >= (1 << 24 | 4 << 16 | 1 << 8),
            "{:x}",
            v.flight_sw_version
        );
        assert_eq!(v.flight_sw_version >> 24, 1);
    }
}

#[test]
fn do_set_mode_shows_in_the_next_heartbeat_and_a_refusal_says_why() {
    let mut gs = Gs::start("mode", None);
    assert_eq!(gs.heartbeat().custom_mode, OFFBOARD);
    // MAVSDK's form: base mode CUSTOM_MODE_ENABLED | SAFETY_ARMED, main AUTO, sub LOITER.
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_DO_SET_MODE,
            [129.0, 4.0, 3.0, NAN, NAN, NAN, NAN]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(gs.heartbeat().custom_mode, AUTO_LOITER);
    // AUTO.MISSION without a mission: denied, the reason in a STATUSTEXT, the mode unchanged.
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]
        ),
        mav::MavResult::MAV_RESULT_DENIED
    );
    assert!(gs.text("no mission").contains("Mission"));
    assert_eq!(gs.heartbeat().custom_mode, AUTO_LOITER);
    // The SET_MODE message (QGC's way) back to OFFBOARD.
    gs.send(MavMessage::SET_MODE(mav::SET_MODE_DATA {
        custom_mode: OFFBOARD,
        target_system: 1,
        base_mode: mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    }));
    assert_eq!(gs.heartbeat().custom_mode, OFFBOARD);
}

#[test]
fn unknown_commands_get_unsupported_and_ping_and_ftp_are_answered() {
    let mut gs = Gs::start("unsup", None);
    gs.heartbeat();
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_DO_SET_SERVO,
            [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        mav::MavResult::MAV_RESULT_UNSUPPORTED
    );
    // REQUEST_MESSAGE of something we never send (COMPONENT_METADATA, 397): UNSUPPORTED.
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [397.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        mav::MavResult::MAV_RESULT_UNSUPPORTED
    );
    gs.send(MavMessage::PING(mav::PING_DATA {
        time_usec: 123_456,
        seq: 42,
        target_system: 0,
        target_component: 0,
    }));
    gs.until(|f| {
        matches!(&f.msg, MavMessage::PING(p) if p.seq == 42 && p.time_usec == 123_456
            && p.target_system == 255 && p.target_component == 190)
    });
    // MAVFTP OpenFileRO "@PARAM/param.pck" (what MAVProxy tries first): NAK at once.
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&7u16.to_le_bytes());
    payload[3] = 4; // OpenFileRO
    let path = b"@PARAM/param.pck";
    payload[4] = path.len() as u8;
    payload[12..12 + path.len()].copy_from_slice(path);
    gs.send(MavMessage::FILE_TRANSFER_PROTOCOL(
        mav::FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        },
    ));
    let f = gs.until(|f| matches!(f.msg, MavMessage::FILE_TRANSFER_PROTOCOL(_)));
    let MavMessage::FILE_TRANSFER_PROTOCOL(t) = f.msg else {
        unreachable!()
    };
    assert_eq!(
        u16::from_le_bytes([t.payload[0], t.payload[1]]),
        8,
        "seq + 1"
    );
    assert_eq!(t.payload[3], 129, "NAK");
    assert_eq!(t.payload[5], 4, "req_opcode");
    assert_eq!(t.payload[12], 10, "FileNotFound");
}

#[track_caller]
fn param_value(gs: &mut Gs, name: &str) -> mav::PARAM_VALUE_DATA {
    let f = gs.until(|f| {
        matches!(&f.msg, MavMessage::PARAM_VALUE(p)
            if String::from_utf8_lossy(&p.param_id[..]).trim_end_matches('\0') == name)
    });
    match f.msg {
        MavMessage::PARAM_VALUE(p) => p,
        _ => unreachable!(),
    }
}

fn param_set(gs: &mut Gs, name: &str, v: f32) {
    let mut id = [0u8; 16];
    id[..name.len()].copy_from_slice(name.as_bytes());
    gs.send(MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        param_value: v,
        target_system: 1,
        target_component: 0,
        param_id: id.into(),
        param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
}

#[test]
fn param_set_is_echoed_a_bad_value_refused_with_a_reason_and_the_good_one_persists() {
    let state = scratch("params-state");
    {
        let mut gs = Gs::start("params", Some(state.clone()));
        gs.heartbeat();
        param_set(&mut gs, "NAV_LOITER_RAD", 1.0e6);
        let old = param_value(&mut gs, "NAV_LOITER_RAD");
        assert!(
            old.param_value < 5000.0,
            "old value echoed, not {}",
            old.param_value
        );
        assert_eq!(old.param_type, mav::MavParamType::MAV_PARAM_TYPE_REAL32);
        assert!(gs.text("NAV_LOITER_RAD").contains("refused"));
        param_set(&mut gs, "NAV_LOITER_RAD", 640.0);
        assert_eq!(param_value(&mut gs, "NAV_LOITER_RAD").param_value, 640.0);
        // The file is written off the loop; wait (bounded) until it holds the value.
        let file = state.join("params.toml");
        let deadline = Instant::now() + WAIT;
        while !std::fs::read_to_string(&file).is_ok_and(|t| t.contains("NAV_LOITER_RAD")) {
            assert!(Instant::now() < deadline, "{} not written", file.display());
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    // A restart with the same state directory reads it back.
    let mut gs = Gs::start("params2", Some(state));
    gs.heartbeat();
    let mut id = [0u8; 16];
    id[..14].copy_from_slice(b"NAV_LOITER_RAD");
    gs.send(MavMessage::PARAM_REQUEST_READ(
        mav::PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: id.into(),
        },
    ));
    assert_eq!(param_value(&mut gs, "NAV_LOITER_RAD").param_value, 640.0);
}

/// Times (the vehicle's time_boot_ms) of `n` consecutive GLOBAL_POSITION_INT.
#[track_caller]
fn gpi_times(gs: &mut Gs, n: usize) -> Vec<u32> {
    let mut v = Vec::new();
    while v.len() < n {
        let f = gs.until(|f| matches!(f.msg, MavMessage::GLOBAL_POSITION_INT(_)));
        if let MavMessage::GLOBAL_POSITION_INT(g) = f.msg {
            v.push(g.time_boot_ms);
        }
    }
    v
}

#[test]
fn set_message_interval_changes_the_rate_on_the_vehicle_clock_and_garbage_is_dropped() {
    let mut gs = Gs::start("rate", None);
    gs.heartbeat();
    // Default GLOBAL_POSITION_INT: 5 Hz (PX4's normal mode): 200 ms apart on the vehicle clock.
    let t = gpi_times(&mut gs, 4);
    for w in t.windows(2).skip(1) {
        assert_eq!(w[1] - w[0], 200, "{t:?}");
    }
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [33.0, 40_000.0, NAN, NAN, NAN, NAN, 0.0]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    let t = gpi_times(&mut gs, 6);
    // 25 Hz: 40 ms apart (the first pair may straddle the change).
    for w in t.windows(2).skip(2) {
        assert_eq!(w[1] - w[0], 40, "{t:?}");
    }
    // Garbage and a bad CRC: dropped, the link goes on answering.
    gs.sock.send_to(b"\xfd\x09garbage datagram", gs.to).unwrap();
    let mut out = Vec::new();
    gs.enc.encode(
        &MavMessage::PING(mav::PING_DATA {
            time_usec: 1,
            seq: 1,
            target_system: 0,
            target_component: 0,
        }),
        &mut out,
    );
    let last = out.len() - 1;
    out[last] ^= 0xFF;
    gs.sock.send_to(&out, gs.to).unwrap();
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
            [33.0, NAN, NAN, NAN, NAN, NAN, NAN]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    let f = gs.until(|f| matches!(f.msg, MavMessage::MESSAGE_INTERVAL(_)));
    let MavMessage::MESSAGE_INTERVAL(m) = f.msg else {
        unreachable!()
    };
    assert_eq!((m.message_id, m.interval_us), (33, 40_000));
}

#[test]
fn heartbeats_follow_the_wall_clock_when_the_simulation_is_slow() {
    // At a tenth of real time the loop's 1 Hz heartbeat would come every 10 s of wall time;
    // the link's wall-clock heartbeat keeps them coming (ground tools time out after 3-3.5 s).
    let mut gs = Gs::launch("wallhb", None, "0.1", "300");
    let mut boot_ms = Vec::new();
    let mut beats = 0;
    gs.until(|f| {
        match &f.msg {
            MavMessage::GLOBAL_POSITION_INT(g) => boot_ms.push(g.time_boot_ms),
            MavMessage::HEARTBEAT(_) if f.header.system_id == 1 => beats += 1,
            _ => {}
        }
        beats >= 4
    });
    // Four heartbeats while the vehicle's clock moved by less than one second: at least two of
    // them were not paced by the loop's clock.
    let span = boot_ms.last().unwrap_or(&0) - boot_ms.first().unwrap_or(&0);
    assert!(
        span < 1000,
        "vehicle time advanced {span} ms over 4 heartbeats"
    );
}

#[test]
fn disarm_gives_neutral_outputs_and_arming_again_is_accepted() {
    let mut gs = Gs::start("arm", None);
    gs.heartbeat();
    // In the air a plain disarm is refused, as PX4 refuses it, and the vehicle stays armed.
    assert_ne!(
        gs.ask(
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, NAN, NAN, NAN, NAN, NAN, NAN]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(gs
        .heartbeat()
        .base_mode
        .contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    // Forced (PX4's param2 = 21196) it disarms.
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, 21196.0, NAN, NAN, NAN, NAN, NAN]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    let h = gs.heartbeat();
    assert!(!h
        .base_mode
        .contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    assert_eq!(h.system_status, mav::MavState::MAV_STATE_STANDBY);
    // SERVO_OUTPUT_RAW: surfaces centred (1500 us), throttle off (1000 us).
    let f = gs.until(|f| matches!(&f.msg, MavMessage::SERVO_OUTPUT_RAW(s) if s.servo4_raw == 1000));
    let MavMessage::SERVO_OUTPUT_RAW(s) = f.msg else {
        unreachable!()
    };
    assert_eq!(
        (s.servo1_raw, s.servo2_raw, s.servo3_raw),
        (1500, 1500, 1500)
    );
    assert_eq!(
        gs.ask(
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, NAN, NAN, NAN, NAN, NAN, NAN]
        ),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    let h = gs.heartbeat();
    assert!(h
        .base_mode
        .contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
}

/// COMMAND_ACK fields (command, result) found in a raw datagram by walking its MAVLink 2
/// frames: the crate cannot parse an ACK of a MAV_CMD outside its dialect.
fn raw_acks(d: &[u8]) -> Vec<(u16, u8)> {
    let mut v = Vec::new();
    let mut b = d;
    while b.len() >= 12 && b[0] == 0xFD {
        let len = b[1] as usize;
        let total = 10 + len + 2 + if b[2] & 1 != 0 { 13 } else { 0 };
        if b.len() < total {
            break;
        }
        let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
        if id == 77 {
            let mut p = b[10..10 + len].to_vec();
            p.resize(10, 0);
            v.push((u16::from_le_bytes([p[0], p[1]]), p[2]));
        }
        b = &b[total..];
    }
    v
}

#[test]
fn a_command_outside_the_dialect_still_gets_unsupported() {
    use mavlink::Message;
    let mut gs = Gs::start("alien", None);
    gs.heartbeat();
    // COMMAND_LONG for MAV_CMD 42428 (ArduPilot's DO_SEND_BANNER, which MAVProxy sends),
    // framed by hand with the correct CRC.
    let mut p = vec![0u8; 33];
    p[28..30].copy_from_slice(&42428u16.to_le_bytes());
    p[30] = 1;
    p[31] = 0;
    while p.len() > 1 && *p.last().unwrap() == 0 {
        p.pop();
    }
    let mut frame = vec![0xFD, p.len() as u8, 0, 0, 9, 255, 190, 76, 0, 0];
    frame.extend_from_slice(&p);
    let crc = mavlink::calculate_crc(&frame[1..], MavMessage::extra_crc(76));
    frame.extend_from_slice(&crc.to_le_bytes());
    gs.sock.send_to(&frame, gs.to).unwrap();
    let deadline = Instant::now() + WAIT;
    loop {
        assert!(
            Instant::now() < deadline,
            "no COMMAND_ACK for MAV_CMD 42428"
        );
        let Ok((n, _)) = gs.sock.recv_from(&mut gs.buf) else {
            continue;
        };
        if let Some(&(_, result)) = raw_acks(&gs.buf[..n]).iter().find(|a| a.0 == 42428) {
            assert_eq!(result, 3, "MAV_RESULT_UNSUPPORTED");
            break;
        }
    }
}
