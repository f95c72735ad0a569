//! One UDP datagram as either end receives it: the shared codec, then the daemon's ground-link
//! translation, the daemon's simulator-link assembly, the simulator's actuator input, and the
//! hand decoder of commands outside the dialect. Checks the codec's bookkeeping.
#![no_main]

use std::time::Instant;

use libfuzzer_sys::fuzz_target;
use ndsc_link::{decode_datagram, mav::MavMessage, LinkStats};
use ndsc_sim::ActuatorCommand;
use ndscd::link::sim_link::Assembler;
use ndscd::link::translate::{decode, decode_unknown_command, Geo};

fuzz_target!(|data: &[u8]| {
    let mut frames = Vec::new();
    let mut st = LinkStats::default();
    let err = decode_datagram(data, &mut frames, &mut st);
    assert_eq!(st.datagrams_ok + st.datagrams_dropped, 1);
    assert_eq!(st.frames as usize, frames.len());
    assert_eq!(
        err.is_some(),
        st.malformed + st.bad_crc + st.bad_payload == 1
    );
    let geo = Geo {
        origin: Default::default(),
        home_ned_m: Default::default(),
    };
    let mut asm = Assembler::default();
    let now = Instant::now();
    for f in &frames {
        let _ = decode(&f.header, &f.msg, &geo);
        let _ = asm.handle(&f.msg, now);
        if let MavMessage::HIL_ACTUATOR_CONTROLS(d) = &f.msg {
            let c = ActuatorCommand {
                roll: d.controls[0] as f64,
                pitch: d.controls[1] as f64,
                yaw: d.controls[2] as f64,
                throttle: d.controls[3] as f64,
                brake: d.controls[4] as f64,
            };
            assert!(c.sanitized().in_range());
        }
    }
    let _ = decode_unknown_command(data);
});
