//! The `ndsc-sim` binary in real time over loopback UDP: the state stream carries every state
//! period, each exactly one period of simulated time after the last, and a command acts on the
//! physics as soon as it arrives. Nothing about wall-clock timing is asserted (that is measured:
//! docs/PERFORMANCE.md, tools/bench.sh).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use mav::MavMessage;
use ndsc_link::{mav, MavSocket};

mod common;
use common::{heartbeat, spawn_sim};

fn spawn_realtime_sim() -> (common::ChildGuard, SocketAddr) {
    spawn_sim(&["--mode", "realtime", "--control-rate-hz", "250"])
}

/// A plain (not lockstep) command: full right aileron, the rest neutral, throttle at 0.5.
fn roll_right() -> MavMessage {
    let mut controls = [0f32; 16];
    controls[0] = 1.0;
    controls[3] = 0.5;
    MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
        controls,
        ..Default::default()
    })
}

/// Receives states until `n` have arrived or 10 s have passed: (time [us], roll rate [rad/s]).
fn states(sock: &mut MavSocket, n: usize) -> Vec<(u64, f32)> {
    let mut out = Vec::new();
    let end = Instant::now() + Duration::from_secs(10);
    while out.len() < n && Instant::now() < end {
        if let Ok(Some(r)) = sock.recv(Some(Duration::from_millis(100))) {
            for f in r.frames {
                if let MavMessage::HIL_STATE_QUATERNION(s) = f.msg {
                    out.push((s.time_usec, s.rollspeed));
                }
            }
        }
    }
    out
}

#[test]
fn realtime_stream_has_every_period_once_and_a_command_acts_at_once() {
    let (_sim, addr) = spawn_realtime_sim();
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let before = states(&mut sock, 100);
    assert_eq!(before.len(), 100, "states received in 10 s");
    // Consecutive states are exactly one period (4 ms) of simulated time apart: none skipped,
    // none repeated, whatever the wake-ups' timing.
    for w in before.windows(2) {
        assert_eq!(w[1].0 - w[0].0, 4000, "{:?}", w);
    }
    // Trimmed straight flight: no roll rate to speak of.
    let mut before = before;
    // Whatever queued while the checks above ran, so the command goes out right after the
    // newest state.
    while let Ok(Some(r)) = sock.recv(Some(Duration::ZERO)) {
        for f in r.frames {
            if let MavMessage::HIL_STATE_QUATERNION(s) = f.msg {
                before.push((s.time_usec, s.rollspeed));
            }
        }
    }
    let p0 = before.last().unwrap().1;
    assert!(p0.abs() < 1e-3, "roll rate in trim {p0} rad/s");
    // Full right aileron: the Cessna 182's roll rate builds through the actuator's lag; 25
    // periods (0.1 s) later it is 0.09 rad/s when the command acts within the period it was
    // sent in (measured), 0.06 rad/s had it waited 25 ms.
    sock.send_to(&[roll_right()], addr).unwrap();
    let after = states(&mut sock, 25);
    assert_eq!(after.len(), 25);
    assert_eq!(after[0].0 - before.last().unwrap().0, 4000);
    let p1 = after.last().unwrap().1;
    assert!(
        p1 > 0.06,
        "roll rate 0.1 s after full right aileron {p1} rad/s"
    );
    assert!(after.windows(2).all(|w| w[1].1 > w[0].1), "{after:?}");
}
