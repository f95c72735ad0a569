//! Property tests of every place where outside bytes enter the simulator (untrusted input must
//! never panic): the datagram codec, the actuator input path, and the scenario and airframe
//! loaders. Bounded (a few hundred cases each) so they run in CI; the unbounded search is the
//! cargo-fuzz crate in `fuzz/`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::path::PathBuf;

use ndsc_link::{decode_datagram, mav, Encoder, LinkStats};
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, Simulator};
use proptest::prelude::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn text(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap()
}

/// The bookkeeping every datagram must satisfy: one datagram counted, in exactly one of ok or
/// dropped; an error or a skipped frame means dropped; decoded frames == frames appended.
fn check_counts(buf: &[u8]) {
    let mut out = Vec::new();
    let mut st = LinkStats::default();
    let err = decode_datagram(buf, &mut out, &mut st);
    assert_eq!(st.datagrams, 1);
    assert_eq!(st.datagrams_ok + st.datagrams_dropped, 1);
    assert_eq!(st.frames as usize, out.len());
    if err.is_some() {
        assert_eq!(st.datagrams_dropped, 1);
        // exactly one framing error ends the datagram
        assert_eq!(st.malformed + st.bad_crc + st.bad_payload, 1);
    } else {
        assert_eq!(st.malformed + st.bad_crc + st.bad_payload, 0);
        assert_eq!(st.datagrams_dropped, u64::from(st.unknown > 0));
    }
    // every decoded frame's raw bytes are a piece of the datagram, in order
    let mut at = 0;
    for f in &out {
        let pos = buf[at..]
            .windows(f.raw.len())
            .position(|w| w == f.raw.as_slice())
            .expect("frame bytes come from the datagram");
        at += pos + f.raw.len();
    }
}

/// A datagram of valid frames: HIL_ACTUATOR_CONTROLS, HEARTBEAT, PARAM_SET, COMMAND_LONG.
fn valid_datagram(controls: [f32; 4], n: usize) -> Vec<u8> {
    let mut enc = Encoder::new(255, 190);
    let mut out = Vec::new();
    for k in 0..n {
        let msg = match k % 4 {
            0 => mav::MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
                time_usec: k as u64 * 4000,
                controls: {
                    let mut c = [0.0f32; 16];
                    c[..4].copy_from_slice(&controls);
                    c
                },
                mode: mav::MavModeFlag::empty(),
                flags: mav::HilActuatorControlsFlags::from_bits_truncate(1),
            }),
            1 => mav::MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA::default()),
            2 => mav::MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
                param_value: controls[0],
                target_system: 1,
                target_component: 1,
                param_id: "FW_AIRSPD_TRIM".into(),
                param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
            _ => mav::MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
                param1: controls[1],
                command: mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        };
        enc.encode(&msg, &mut out);
    }
    out
}

/// Replaces the `k`-th number in `text` (mod the count) by `value`.
fn replace_number(text: &str, k: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let s = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            spans.push((s, i));
        } else {
            i += 1;
        }
    }
    let (s, e) = spans[k % spans.len()];
    format!("{}{}{}", &text[..s], value, &text[e..])
}

/// Values a hostile or careless file might hold where a number belongs.
fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("0".to_string()),
        Just("\"x\"".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        Just("9223372036854775807".to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        any::<i64>().prop_map(|v| v.to_string()),
        "[ -~]{0,12}",
    ]
}

/// Parses a scenario + airframe pair and, when both are accepted, builds and steps the
/// simulator: an accepted file must never make the physics panic.
fn build_and_step(sc: &Scenario, af: &Airframe) {
    if let Ok(mut sim) = Simulator::new(af.clone(), sc) {
        let cmd = sim.trim_command();
        for _ in 0..5 {
            sim.step(&cmd, 0.004);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    /// Arbitrary bytes: never a panic, counts add up.
    #[test]
    fn decode_arbitrary_bytes(buf in proptest::collection::vec(any::<u8>(), 0..600)) {
        check_counts(&buf);
    }

    /// Arbitrary bytes behind each magic byte (so the header paths are reached).
    #[test]
    fn decode_arbitrary_after_magic(
        magic in prop_oneof![Just(0xFDu8), Just(0xFEu8)],
        rest in proptest::collection::vec(any::<u8>(), 0..300),
    ) {
        let mut buf = vec![magic];
        buf.extend(rest);
        check_counts(&buf);
    }

    /// Valid frames, then one byte changed, one truncation, or garbage appended.
    #[test]
    fn decode_mutated_valid_frames(
        controls in proptest::array::uniform4(any::<f32>()),
        n in 1usize..6,
        at in any::<prop::sample::Index>(),
        byte in any::<u8>(),
        cut in any::<prop::sample::Index>(),
        tail in proptest::collection::vec(any::<u8>(), 0..20),
        how in 0u8..4,
    ) {
        let good = valid_datagram(controls, n);
        // the unmutated datagram decodes completely
        let mut out = Vec::new();
        let mut st = LinkStats::default();
        prop_assert_eq!(decode_datagram(&good, &mut out, &mut st), None);
        prop_assert_eq!(out.len(), n);
        let mut buf = good.clone();
        match how {
            0 => { let i = at.index(buf.len()); buf[i] ^= byte | 1; }
            1 => buf.truncate(cut.index(buf.len())),
            2 => buf.extend(&tail),
            _ => { let i = at.index(buf.len()); buf[i] = byte; buf.truncate(cut.index(buf.len()) + 1); }
        }
        check_counts(&buf);
    }

    /// The actuator input path: whatever four floats arrive in HIL_ACTUATOR_CONTROLS, the
    /// decoded command is sanitised into range, and the physics stepped with it stays finite.
    #[test]
    fn actuator_input_never_breaks_physics(controls in proptest::array::uniform4(any::<f32>())) {
        let dgram = valid_datagram(controls, 1);
        let mut out = Vec::new();
        let mut st = LinkStats::default();
        prop_assert_eq!(decode_datagram(&dgram, &mut out, &mut st), None);
        let mav::MavMessage::HIL_ACTUATOR_CONTROLS(d) = &out[0].msg else {
            panic!("decoded a different message")
        };
        let c = ActuatorCommand {
            roll: d.controls[0] as f64,
            pitch: d.controls[1] as f64,
            yaw: d.controls[2] as f64,
            throttle: d.controls[3] as f64,
            brake: d.controls[4] as f64,
        }
        .sanitized();
        prop_assert!(c.in_range());
        let sc = Scenario::parse(&text("configs/scenarios/helix.toml")).unwrap();
        let af = Airframe::parse(&text("configs/airframes/cessna182.toml")).unwrap();
        let mut sim = Simulator::new(af, &sc).unwrap();
        for _ in 0..25 {
            sim.step(&c, 0.004);
        }
        let s = sim.state();
        prop_assert!(s.body.pos_ned_m.iter().all(|x| x.is_finite()));
        prop_assert!(s.body.vel_body_mps.iter().all(|x| x.is_finite()));
        prop_assert!(s.body.omega_body_radps.iter().all(|x| x.is_finite()));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Arbitrary text: the loaders return errors, never panic.
    #[test]
    fn loaders_arbitrary_text(t in "\\PC{0,400}") {
        let _ = Scenario::parse(&t);
        let _ = Airframe::parse(&t);
    }

    /// The shipped files with one number replaced by an odd value: an error or a scenario and
    /// airframe the simulator can be built from and stepped, never a panic.
    #[test]
    fn loaders_mutated_files(k in any::<usize>(), v in odd_value(), which in 0u8..3) {
        let sc_text = text("configs/scenarios/helix.toml");
        let af_text = text("configs/airframes/cessna182.toml");
        let sc0 = Scenario::parse(&sc_text).unwrap();
        let af0 = Airframe::parse(&af_text).unwrap();
        match which {
            0 => if let Ok(sc) = Scenario::parse(&replace_number(&sc_text, k, &v)) {
                build_and_step(&sc, &af0);
            },
            1 => if let Ok(af) = Airframe::parse(&replace_number(&af_text, k, &v)) {
                build_and_step(&sc0, &af);
            },
            _ => {
                let af_text2 = text("configs/airframes/aerosonde.toml");
                if let Ok(af) = Airframe::parse(&replace_number(&af_text2, k, &v)) {
                    build_and_step(&sc0, &af);
                }
            }
        }
    }
}
