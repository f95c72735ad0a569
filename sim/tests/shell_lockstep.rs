//! The `ndsc-sim` binary over loopback UDP: lockstep stepping, decoded state against an
//! in-process simulator, retransmits, malformed datagrams and out-of-range commands.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mav::MavMessage;
use ndsc_link::{mav, MavSocket};

mod common;
use common::{heartbeat, root, spawn_sim};
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, Simulator};

fn actuators(t_us: u64, c: &ActuatorCommand) -> MavMessage {
    let mut controls = [0f32; 16];
    controls[0] = c.roll as f32;
    controls[1] = c.pitch as f32;
    controls[2] = c.yaw as f32;
    controls[3] = c.throttle as f32;
    controls[4] = c.brake as f32;
    MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
        time_usec: t_us,
        controls,
        flags: mav::HilActuatorControlsFlags::from_bits_truncate(1),
        ..Default::default()
    })
}

#[derive(Debug, Default, Clone, Copy)]
struct Sample {
    t_us: u64,
    pos: [f32; 3],
    vel: [f32; 3],
    q: [f32; 4],
}

/// Waits (bounded) for the next complete state sample (HIL_STATE_QUATERNION closes it).
fn next_sample(sock: &mut MavSocket) -> Sample {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut s = Sample::default();
    while Instant::now() < deadline {
        let Some(r) = sock.recv(Some(Duration::from_secs(1))).unwrap() else {
            continue;
        };
        for f in r.frames {
            match f.msg {
                MavMessage::LOCAL_POSITION_NED(d) => {
                    s.pos = [d.x, d.y, d.z];
                    s.vel = [d.vx, d.vy, d.vz];
                }
                MavMessage::ATTITUDE_QUATERNION(d) => s.q = [d.q1, d.q2, d.q3, d.q4],
                MavMessage::HIL_STATE_QUATERNION(d) => {
                    s.t_us = d.time_usec;
                    return s;
                }
                _ => {}
            }
        }
    }
    panic!("no state sample within 10 s");
}

fn helix() -> (Scenario, Airframe) {
    let s = Scenario::load(&root().join("configs/scenarios/helix.toml")).unwrap();
    let a = Airframe::load(&s.airframe_path(&root())).unwrap();
    (s, a)
}

#[test]
fn lockstep_steps_once_per_command_and_matches_in_process_physics() {
    let (_child, addr) = spawn_sim(&["--mode", "lockstep", "--speed", "0"]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let s0 = next_sample(&mut sock);
    assert_eq!(s0.t_us, 0);

    let (scenario, airframe) = helix();
    // The scenario's own physics steps (`[physics]`), as `ndscd batch` flies them.
    let mut reference = Simulator::new(airframe, &scenario).unwrap();
    let trim = reference.trim_command();
    let mut last = s0;
    let n = 500;
    for k in 0..n {
        // A varying command, rounded to f32 as MAVLink carries it.
        let c = ActuatorCommand {
            roll: (0.1 * (k as f64 * 0.02).sin()) as f32 as f64,
            pitch: trim.pitch as f32 as f64,
            yaw: trim.yaw as f32 as f64,
            throttle: trim.throttle as f32 as f64,
            brake: 0.0,
        };
        sock.send_to(&[actuators(last.t_us, &c)], addr).unwrap();
        let s = next_sample(&mut sock);
        assert_eq!(s.t_us, last.t_us + 4000, "step {k}");
        reference.step(&c, 0.004);
        last = s;
    }
    assert_eq!(last.t_us, n * 4000);
    let truth = reference.state();
    for i in 0..3 {
        let p = truth.body.pos_ned_m[i];
        assert_eq!(last.pos[i], p as f32, "pos[{i}] {} vs {p}", last.pos[i]);
        assert_eq!(last.vel[i], truth.vel_ned_mps[i] as f32);
    }
    let q = truth.body.q_nb.quaternion();
    assert_eq!(last.q, [q.w as f32, q.i as f32, q.j as f32, q.k as f32]);

    // A retransmit of the previous command gets the same state again, without a step.
    sock.send_to(&[actuators(last.t_us - 4000, &trim)], addr)
        .unwrap();
    let again = next_sample(&mut sock);
    assert_eq!(again.t_us, last.t_us);
    assert_eq!(again.pos, last.pos);
}

/// Waits (bounded, wall clock) for a STATUSTEXT containing `needle`.
fn wait_statustext(sock: &mut MavSocket, needle: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        let Some(r) = sock.recv(Some(Duration::from_millis(500))).unwrap() else {
            continue;
        };
        for f in r.frames {
            if let MavMessage::STATUSTEXT(d) = f.msg {
                let text = d
                    .text
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
                if text.contains(needle) {
                    return text;
                }
            }
        }
    }
    panic!("no STATUSTEXT with {needle:?} within 10 s");
}

#[test]
fn malformed_datagrams_are_counted_and_the_link_keeps_working() {
    let (_child, addr) = spawn_sim(&["--mode", "lockstep", "--speed", "0"]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let s0 = next_sample(&mut sock);

    // Garbage, a truncated frame and a frame with a flipped byte, from another socket.
    let raw = UdpSocket::bind("127.0.0.1:0").unwrap();
    raw.send_to(b"\xfd\x10garbage", addr).unwrap();
    let mut enc = ndsc_link::Encoder::new(255, 190);
    let mut frame = Vec::new();
    enc.encode(&heartbeat(), &mut frame);
    raw.send_to(&frame[..frame.len() - 3], addr).unwrap();
    let mut bad = frame.clone();
    bad[11] ^= 0xFF;
    raw.send_to(&bad, addr).unwrap();
    raw.send_to(b"hello", addr).unwrap();

    let text = wait_statustext(&mut sock, "dropped");
    assert!(text.contains("mal=3") && text.contains("crc=1"), "{text}");

    // Still in lockstep: one command, one step.
    sock.send_to(
        &[actuators(
            s0.t_us,
            &ActuatorCommand {
                throttle: 0.5,
                ..Default::default()
            },
        )],
        addr,
    )
    .unwrap();
    assert_eq!(next_sample(&mut sock).t_us, 4000);
}

#[test]
fn out_of_range_command_is_clamped_and_reported() {
    let (_child, addr) = spawn_sim(&["--mode", "lockstep", "--speed", "0"]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let s0 = next_sample(&mut sock);
    let wild = ActuatorCommand {
        roll: 7.0,
        pitch: f64::NAN,
        yaw: 0.0,
        throttle: 2.0,
        brake: 0.0,
    };
    sock.send_to(&[actuators(s0.t_us, &wild)], addr).unwrap();
    let text = wait_statustext(&mut sock, "out of range");
    assert!(text.contains("n=1"), "{text}");
}

#[test]
fn realtime_serves_heartbeat_and_state_to_a_watcher() {
    let (_child, addr) = spawn_sim(&["--mode", "realtime"]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let a = next_sample(&mut sock);
    let mut saw_heartbeat = false;
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut b = a;
    while Instant::now() < deadline && !(saw_heartbeat && b.t_us > a.t_us + 100_000) {
        if let Some(r) = sock.recv(Some(Duration::from_millis(200))).unwrap() {
            for f in r.frames {
                match f.msg {
                    MavMessage::HEARTBEAT(h) => {
                        assert_eq!(h.mavtype, mav::MavType::MAV_TYPE_FIXED_WING);
                        saw_heartbeat = true;
                    }
                    MavMessage::HIL_STATE_QUATERNION(d) => b.t_us = d.time_usec,
                    _ => {}
                }
            }
        }
    }
    assert!(saw_heartbeat, "no heartbeat");
    assert!(
        b.t_us > a.t_us + 100_000,
        "simulated time did not advance: {} -> {}",
        a.t_us,
        b.t_us
    );
}

/// The bundled helix with its `[sensors]` table replaced.
fn scenario_with_sensors(name: &str, sensors: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("configs/scenarios/helix.toml")).unwrap();
    let start = text.find("[sensors]").unwrap();
    let end = start + text[start..].find("\n[").unwrap();
    let new = format!("{}[sensors]\n{sensors}\n{}", &text[..start], &text[end..]);
    // The copy lives elsewhere: its airframe path (relative to the file) is made absolute.
    let new = new.replace(
        "\"../airframes/",
        &format!("\"{}/configs/airframes/", root().display()),
    );
    let dir = std::env::temp_dir().join(format!("ndsc-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, new).unwrap();
    p
}

/// Runs `n` lockstep steps with the trim command and returns the samples (t, position).
fn fly_lockstep(scenario: &Path, n: usize) -> Vec<Sample> {
    let (scen, af) = helix();
    let trim = Simulator::new(af, &scen).unwrap().trim_command();
    fly_lockstep_with(scenario, n, &trim)
}

/// Runs `n` lockstep steps, each command `cmd` echoing the last sample's time.
fn fly_lockstep_with(scenario: &Path, n: usize, cmd: &ActuatorCommand) -> Vec<Sample> {
    let sc = scenario.to_str().unwrap().to_string();
    let (_child, addr) = spawn_sim(&["--mode", "lockstep", "--speed", "0", "--scenario", &sc]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let mut s = next_sample(&mut sock);
    let mut out = vec![s];
    for _ in 0..n {
        sock.send_to(&[actuators(s.t_us, cmd)], addr).unwrap();
        s = next_sample(&mut sock);
        out.push(s);
    }
    out
}

#[test]
fn lockstep_latency_delays_the_state_by_whole_periods() {
    // 8 ms at 250 Hz = 2 periods. Every command is answered by a new sample (a repeated one
    // would read as the answer to a retransmit and stall the daemon's lockstep), and a command
    // shows in the samples two periods later than without latency.
    let p = scenario_with_sensors("latency", "state_rate_hz = 250.0\nlatency_s = 0.008");
    let exact = root().join("configs/scenarios/helix.toml");
    let (scen, af) = helix();
    let trim = Simulator::new(af, &scen).unwrap().trim_command();
    let kick = ActuatorCommand { roll: 1.0, ..trim };
    let v = fly_lockstep_with(&p, 6, &kick);
    let t: Vec<u64> = v.iter().map(|s| s.t_us).collect();
    assert_eq!(t, [0, 4000, 8000, 12000, 16000, 20000, 24000]);
    // Without latency the first command (echoing t = 0) moves the sample at 4 ms; with two
    // periods of it the samples up to 8 ms were taken before it acted (the trim flight's) and
    // the one at 12 ms is the first to show it (the flight without latency, 8 ms later).
    let trimmed = fly_lockstep(&exact, 6);
    let kicked = fly_lockstep_with(&exact, 6, &kick);
    assert_ne!(
        kicked[1].q, trimmed[1].q,
        "the kick must show in one period"
    );
    for k in 0..3 {
        assert_eq!(v[k].q, trimmed[k].q, "sample {k}: before the command acted");
        assert_eq!(v[k].pos, trimmed[k].pos, "sample {k}");
    }
    assert_ne!(v[3].q, trimmed[3].q, "sample 3: the command acted");
}

#[test]
fn sensor_noise_is_seeded_and_reproducible() {
    let p = scenario_with_sensors(
        "noise",
        "state_rate_hz = 250.0\npos_noise_m = 0.5\natt_noise_rad = 0.01",
    );
    let a = fly_lockstep(&p, 50);
    let b = fly_lockstep(&p, 50);
    let exact = fly_lockstep(&root().join("configs/scenarios/helix.toml"), 50);
    for k in 0..a.len() {
        assert_eq!(a[k].pos, b[k].pos, "sample {k}");
        assert_eq!(a[k].q, b[k].q, "sample {k}");
    }
    // The noise is there, and of the declared size (0.5 m per axis; 153 samples).
    let mut sq = 0.0;
    for k in 0..a.len() {
        for i in 0..3 {
            sq += ((a[k].pos[i] - exact[k].pos[i]) as f64).powi(2);
        }
    }
    let sigma = (sq / (3 * a.len()) as f64).sqrt();
    assert!(
        (0.35..0.65).contains(&sigma),
        "position noise sigma {sigma}"
    );
}
