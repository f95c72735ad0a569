//! A CRC-valid MAVLink 2 frame with a fuzzed message id, sender and payload, so the parsers
//! behind the checksum are reached: the daemon's ground-link translation and simulator-link
//! assembly of whatever decodes. Input: id (2 bytes LE, taken modulo 512 then mapped to
//! COMMAND_INT/LONG and a few high ids), system id, component id, payload.
#![no_main]

use std::time::Instant;

use libfuzzer_sys::fuzz_target;
use ndsc_link::{decode_datagram, Encoder, LinkStats};
use ndscd::link::sim_link::Assembler;
use ndscd::link::translate::{decode, decode_unknown_command, Geo};

fuzz_target!(|data: &[u8]| {
    let [a, b, sys, comp, payload @ ..] = data else {
        return;
    };
    let raw_id = u16::from_le_bytes([*a, *b]);
    // ids above 511 in common.xml that a ground station sends
    let msg_id = match raw_id >> 9 {
        0 => u32::from(raw_id & 0x1ff),
        1 => 520 + u32::from(raw_id & 0x3f),
        _ => [75, 76, 73, 23, 84, 86][usize::from(raw_id) % 6],
    };
    let mut bytes = Vec::new();
    let payload = payload.get(..255).unwrap_or(payload).to_vec();
    Encoder::new(*sys, *comp).encode_raw(msg_id, &payload, &mut bytes);
    let mut frames = Vec::new();
    let mut st = LinkStats::default();
    let err = decode_datagram(&bytes, &mut frames, &mut st);
    assert_eq!(st.bad_crc, 0, "own framing has a valid CRC");
    let geo = Geo {
        origin: Default::default(),
        home_ned_m: Default::default(),
    };
    let mut asm = Assembler::default();
    for f in &frames {
        if let Some((from, _)) = decode(&f.header, &f.msg, &geo) {
            assert_eq!((from.system_id, from.component_id), (*sys, *comp));
        }
        let _ = asm.handle(&f.msg, Instant::now());
    }
    if err.is_some() {
        let _ = decode_unknown_command(&bytes);
    }
});
