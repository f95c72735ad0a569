//! Property tests of every place where outside bytes enter the daemon (untrusted input must never
//! panic): the ground link's translation of decoded frames (well-framed, CRC-valid frames with
//! arbitrary payloads, so the parsers behind the checksum are reached), the hand decoder of
//! commands outside the dialect, the daemon config, the parameter file and mission items. Errors,
//! never panics; refused input changes nothing. Bounded for CI; the unbounded search is the
//! cargo-fuzz crate in `fuzz/`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::path::PathBuf;

use mavlink::Message;
use nalgebra::Vector3;
use ndsc_link::{decode_datagram, mav, Encoder, LinkStats};
use ndscd::config::DaemonConfig;
use ndscd::guidance::geo::GeoOrigin;
use ndscd::link::sim_link::{Assembler, SimEvent};
use ndscd::link::translate::{decode, decode_unknown_command, Geo};
use ndscd::vehicle::mission::{validate_mission, ItemFields, MissionItem, MissionStore};
use ndscd::vehicle::params::persist::{load_str, parse, to_toml};
use ndscd::vehicle::params::{ParamStore, PARAMS};
use proptest::prelude::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn geo() -> Geo {
    Geo {
        origin: GeoOrigin::default(),
        home_ned_m: Vector3::new(10.0, -5.0, 0.0),
    }
}

/// Message ids the ground session listens to (heartbeat, params, missions, commands, modes,
/// setpoints, ping, FTP, timesync, manual control, data streams).
const GROUND_IDS: &[u32] = &[
    0, 2, 4, 11, 20, 21, 23, 37, 38, 39, 40, 41, 43, 44, 45, 47, 51, 66, 69, 73, 75, 76, 84, 86,
    110, 111, 300,
];

/// Every message id of the common dialect.
fn dialect_ids() -> Vec<u32> {
    (0..13_000u32)
        .filter(|&id| mav::MavMessage::default_message_from_id(id).is_some())
        .collect()
}

/// A CRC-valid MAVLink 2 frame of `msg_id` with an arbitrary payload.
fn raw_frame(msg_id: u32, payload: Vec<u8>, sys: u8, comp: u8) -> Vec<u8> {
    let mut out = Vec::new();
    Encoder::new(sys, comp).encode_raw(msg_id, &payload, &mut out);
    out
}

fn values(store: &ParamStore) -> Vec<u32> {
    (0..PARAMS.len())
        .map(|i| store.get_index(i).unwrap().1.to_bits())
        .collect()
}

/// Replaces the `k`-th number in `text` (mod the count) by `value`.
fn replace_number(text: &str, k: usize, value: &str) -> String {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let s = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            spans.push((s, i));
        } else {
            i += 1;
        }
    }
    if spans.is_empty() {
        return text.to_string();
    }
    let (s, e) = spans[k % spans.len()];
    format!("{}{}{}", &text[..s], value, &text[e..])
}

fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("\"x\"".to_string()),
        Just("[]".to_string()),
        Just("9223372036854775807".to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        any::<i64>().prop_map(|v| v.to_string()),
        "[ -~]{0,12}",
    ]
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<f32>(),
        Just(f32::NAN),
        Just(f32::INFINITY),
        -1000.0f32..1000.0,
        (0i32..100).prop_map(|i| i as f32),
    ]
}

fn item_fields() -> impl Strategy<Value = ItemFields> {
    (
        prop_oneof![
            any::<u16>(),
            prop::sample::select(vec![16u16, 17, 18, 19, 20, 21, 22, 31, 177, 178, 189, 201])
        ],
        prop_oneof![any::<u8>(), 0u8..12],
        any::<bool>(),
        prop::array::uniform4(any_f32()),
        prop_oneof![any::<i32>(), (473_000_000i32..474_000_000)],
        prop_oneof![any::<i32>(), (85_000_000i32..86_000_000)],
        any_f32(),
    )
        .prop_map(
            |(command, frame, autocontinue, params, x, y, z)| ItemFields {
                command,
                frame,
                autocontinue,
                params,
                x,
                y,
                z,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    /// A CRC-valid frame of a message the ground session reads (or any dialect message), with
    /// arbitrary payload bytes and sender ids: it decodes or is refused; its translation never
    /// panics; every translated message names the frame's sender.
    #[test]
    fn ground_translation_of_arbitrary_payloads(
        pick in any::<prop::sample::Index>(),
        ground in any::<bool>(),
        payload in proptest::collection::vec(any::<u8>(), 0..260),
        sys in any::<u8>(),
        comp in any::<u8>(),
    ) {
        let ids = if ground { GROUND_IDS.to_vec() } else { dialect_ids() };
        let id = ids[pick.index(ids.len())];
        let bytes = raw_frame(id, payload, sys, comp);
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        let err = decode_datagram(&bytes, &mut frames, &mut st);
        prop_assert_eq!(st.bad_crc, 0, "our own framing has a valid CRC");
        prop_assert_eq!(st.datagrams_ok + st.datagrams_dropped, 1);
        for f in &frames {
            if let Some((from, _msg)) = decode(&f.header, &f.msg, &geo()) {
                prop_assert_eq!(from.system_id, sys);
                prop_assert_eq!(from.component_id, comp);
            }
        }
        if err.is_some() {
            // the hand decoder sees the same bytes the link would give it
            let _ = decode_unknown_command(&bytes);
        }
    }

    /// The simulator link's translation: CRC-valid frames of the simulator's state messages
    /// with arbitrary payloads, in any order, never panic the assembler; every sample it
    /// builds is counted.
    #[test]
    fn sim_link_assembly_of_arbitrary_payloads(
        msgs in proptest::collection::vec(
            (prop::sample::select(vec![32u32, 31, 61, 105, 115, 231, 253, 0]),
             proptest::collection::vec(any::<u8>(), 0..80)),
            1..30),
    ) {
        let mut asm = Assembler::default();
        let t0 = std::time::Instant::now();
        let mut states = 0u64;
        for (id, payload) in msgs {
            let bytes = raw_frame(id, payload, 1, 1);
            let mut frames = Vec::new();
            let mut st = LinkStats::default();
            let _ = decode_datagram(&bytes, &mut frames, &mut st);
            for f in &frames {
                if let Some(SimEvent::State(_)) = asm.handle(&f.msg, t0) {
                    states += 1;
                }
            }
        }
        prop_assert_eq!(asm.stats.samples, states);
    }

    /// Arbitrary bytes into the hand decoder of commands outside the dialect.
    #[test]
    fn unknown_command_arbitrary_bytes(mut bytes in proptest::collection::vec(any::<u8>(), 0..80),
                                       magic in prop_oneof![Just(0xFDu8), Just(0xFEu8)],
                                       id in prop_oneof![Just(75u8), Just(76u8), any::<u8>()]) {
        let _ = decode_unknown_command(&bytes);
        if bytes.len() > 9 {
            bytes[0] = magic;
            bytes[7] = id;
            bytes[5] = id;
            let _ = decode_unknown_command(&bytes);
        }
    }

    /// Any decoded frame of any dialect message built with arbitrary field values (through the
    /// crate's own serializer): translation never panics.
    #[test]
    fn ground_translation_of_serialized_messages(
        pick in any::<prop::sample::Index>(),
        payload in proptest::collection::vec(any::<u8>(), 0..260),
    ) {
        // parse arbitrary bytes as each message, re-serialize it: valid field values only
        let ids = GROUND_IDS;
        let id = ids[pick.index(ids.len())];
        if let Ok(msg) = mav::MavMessage::parse(mavlink::MavlinkVersion::V2, id, &payload) {
            let mut out = Vec::new();
            Encoder::new(255, 190).encode(&msg, &mut out);
            let mut frames = Vec::new();
            let mut st = LinkStats::default();
            prop_assert_eq!(decode_datagram(&out, &mut frames, &mut st), None);
            prop_assert_eq!(frames.len(), 1);
            let _ = decode(&frames[0].header, &frames[0].msg, &geo());
            prop_assert_eq!(frames[0].msg.message_id(), id);
        }
    }

    /// Mission items with arbitrary fields: accepted or refused with an error, never a panic; a
    /// mission the store refuses leaves the stored one as it was; an accepted one is held
    /// exactly.
    #[test]
    fn mission_items_arbitrary(fields in proptest::collection::vec(item_fields(), 1..8),
                               current in any::<u16>()) {
        let mut store = MissionStore::default();
        let wp = ItemFields {
            command: 16,
            frame: 6,
            autocontinue: true,
            params: [0.0, 0.0, 0.0, f32::NAN],
            x: 473_977_420,
            y: 85_455_940,
            z: 50.0,
        };
        store.replace(vec![MissionItem::decode(wp).unwrap()], 0).unwrap();
        let decoded: Vec<MissionItem> =
            fields.iter().filter_map(|f| MissionItem::decode(*f).ok()).collect();
        let before = format!("{store:?}");
        let valid = validate_mission(&decoded).is_ok();
        match store.replace(decoded.clone(), current) {
            // (compared as text: NaN marks unset parameters, and NaN != NaN)
            Err(_) => prop_assert_eq!(format!("{store:?}"), before),
            Ok(()) => {
                prop_assert!(valid, "replace accepted a mission validate_mission refuses");
                prop_assert_eq!(format!("{:?}", store.items()), format!("{decoded:?}"));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Arbitrary text as the daemon config: an error or a config, never a panic.
    #[test]
    fn daemon_config_arbitrary_text(t in "\\PC{0,300}") {
        let _ = DaemonConfig::parse(&t);
    }

    /// The shipped config with one number replaced: an error or a config that validates.
    #[test]
    fn daemon_config_mutated(k in any::<usize>(), v in odd_value()) {
        let text = std::fs::read_to_string(root().join("configs/ndscd.toml")).unwrap();
        prop_assert!(DaemonConfig::parse(&text).is_ok());
        if let Ok(c) = DaemonConfig::parse(&replace_number(&text, k, &v)) {
            prop_assert!(c.validate().is_ok());
        }
    }

    /// Arbitrary text as the parameter file: never a panic; every value held afterwards is its
    /// old value or one the file named; a file from which nothing parses changes nothing.
    #[test]
    fn params_file_arbitrary_text(t in "\\PC{0,300}") {
        let mut store = ParamStore::new();
        let before = values(&store);
        let (items, _issues) = parse(&t);
        let _ = load_str(&mut store, &t);
        let after = values(&store);
        for (i, (b, a)) in before.iter().zip(&after).enumerate() {
            if a != b {
                prop_assert!(items.iter().any(|(n, v)| n == PARAMS[i].name && v.to_bits() == *a));
            }
        }
        if items.is_empty() {
            prop_assert_eq!(before, after);
        }
    }

    /// A saved parameter file with one line changed to an odd value: never a panic, every
    /// parameter the file does not hold is unchanged; the unchanged file round-trips exactly.
    #[test]
    fn params_file_mutated(k in any::<usize>(), v in odd_value(), sets in proptest::collection::vec((0..PARAMS.len(), any::<u32>()), 0..6)) {
        let mut store = ParamStore::new();
        for (i, bits) in sets {
            let d = store.get_index(i).unwrap().1;
            let _ = store.set_index(i, ndscd::vehicle::params::value::ParamValue::from_bits(bits, d.ty()));
        }
        let saved = to_toml(&store);
        let mut fresh = ParamStore::new();
        prop_assert!(load_str(&mut fresh, &saved).is_empty());
        prop_assert_eq!(values(&fresh), values(&store));
        let mutated = replace_number(&saved, k, &v);
        let mut again = ParamStore::new();
        let _ = load_str(&mut again, &mutated);
        let (items, _) = parse(&mutated);
        for (i, (d, a)) in values(&ParamStore::new()).iter().zip(values(&again)).enumerate() {
            if *d != a {
                prop_assert!(items.iter().any(|(n, _)| n == PARAMS[i].name));
            }
        }
    }
}
