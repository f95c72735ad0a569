//! ndscd's loop against the simulator as two processes over loopback UDP (ephemeral ports,
//! lockstep, speed 0).
//!
//! The simulator process is this package's own binary with its hidden `sim` subcommand
//! (`CARGO_BIN_EXE_ndscd sim ...`), which runs the same `ndsc_sim::shell::run` as the
//! `ndsc-sim` binary: cargo builds it for these tests, so nothing has to be located or built by
//! hand. (The `ndsc-sim` binary itself is exercised by `sim/tests/shell_lockstep.rs`.) The
//! daemon's loop runs in the test process, so its figures can be inspected.

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::root;
use common::sim::{fly, sim_args};
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, SimState, Simulator};
use ndscd::config::{RealtimeTrigger, TimeMode};
use ndscd::daemon::{
    CascadeController, Controller, LoopParams, LoopStats, StopReason, TickRecord, TickSink,
};
use ndscd::flight::{ActuatorSetpoint, StateSample};
use ndscd::guidance::{ReferenceGenerator, TrajectoryReference};
use ndscd::up::SimChild;

fn helix() -> (Scenario, Airframe) {
    let s = Scenario::load(&root().join("configs/scenarios/helix.toml")).unwrap();
    let a = Airframe::load(&s.airframe_path(&root())).unwrap();
    (s, a)
}

fn spawn_sim() -> SimChild {
    let scenario = root().join("configs/scenarios/helix.toml");
    let airframe = helix().0.airframe_path(&root());
    common::sim::spawn_sim(&sim_args(
        "lockstep",
        &[
            "--speed",
            "0",
            "--control-rate-hz",
            "250",
            "--scenario",
            scenario.to_str().unwrap(),
            "--airframe",
            airframe.to_str().unwrap(),
        ],
    ))
}

fn params(duration_s: Option<f64>) -> LoopParams {
    LoopParams {
        mode: TimeMode::Lockstep,
        rate_hz: 250.0,
        duration_s,
        retransmit: Duration::from_millis(200),
        sim_timeout: Duration::from_secs(10),
        trigger: RealtimeTrigger::State,
    }
}

/// A test controller: trim plus a slow roll doublet.
struct Recorder {
    trim: ActuatorSetpoint,
    /// At this tick, send garbage to `garbage_to` (the daemon's own socket).
    garbage: Option<(u64, SocketAddr, UdpSocket)>,
    tick: u64,
}

impl Controller for Recorder {
    fn step(&mut self, t_s: f64, _state: &StateSample, _dt_s: f64) -> ActuatorSetpoint {
        let c = ActuatorSetpoint {
            roll: if (1.0..1.5).contains(&t_s) { 0.2 } else { 0.0 },
            ..self.trim
        };
        if let Some((at, to, sock)) = &self.garbage {
            if *at == self.tick {
                sock.send_to(b"not mavlink", to).unwrap();
                sock.send_to(b"\xfe\x09\x00\x01\x01\x00truncated", to)
                    .unwrap();
                sock.send_to(b"", to).unwrap();
            }
        }
        self.tick += 1;
        c
    }

    fn name(&self) -> &'static str {
        "recorder"
    }
}

/// Remembers every tick's state (the simulator's, as the link decoded it) and command.
struct Seen(Arc<Mutex<Vec<(f64, SimState, ActuatorCommand)>>>);

impl TickSink for Seen {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let v = rec
            .vehicle
            .expect("the daemon loop gives its state and command");
        self.0.lock().unwrap().push((rec.t_s, *v.state, *v.cmd));
        Ok(())
    }
}

fn f32v(x: f64) -> f64 {
    x as f32 as f64
}

/// The command as MAVLink carried it (float32 fields).
fn f32_command(c: &ActuatorCommand) -> ActuatorCommand {
    ActuatorCommand {
        roll: f32v(c.roll),
        pitch: f32v(c.pitch),
        yaw: f32v(c.yaw),
        throttle: f32v(c.throttle),
        brake: f32v(c.brake),
    }
}

#[test]
fn loop_ticks_once_per_period_and_decodes_the_simulators_state() {
    let sim = spawn_sim();
    let (scenario, airframe) = helix();
    let trim = Simulator::new(airframe.clone(), &scenario)
        .unwrap()
        .trim_command();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let garbage_sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let recorder = |me| Recorder {
        trim: trim.into(),
        garbage: Some((100, me, garbage_sock)),
        tick: 0,
    };
    let (reason, stats): (StopReason, LoopStats) = fly(
        sim.addr,
        recorder,
        &params(Some(2.0)),
        &mut Seen(seen.clone()),
        None,
    );
    drop(sim);
    assert_eq!(reason, StopReason::Duration);
    // t = 0, 0.004, ..., 2.000: 501 ticks, 500 commands (none after the last tick).
    assert_eq!(stats.ticks, 501);
    assert_eq!(stats.commands, 500);
    assert_eq!(stats.retransmits, 0);
    assert_eq!(stats.assembly.incomplete, 0);
    // The three garbage datagrams were counted and dropped, the loop unaffected.
    assert_eq!(stats.link.malformed, 3, "{}", stats.link.summary());
    assert_eq!(stats.link.datagrams_dropped, 3);

    // The same commands (as float32, what MAVLink carried) into an in-process simulator give
    // the same states, to float32 rounding of what MAVLink carries.
    let seen = seen.lock().unwrap();
    // At the scenario's own physics steps (`[physics]`), as `ndscd batch` flies them.
    let mut reference = Simulator::new(airframe, &scenario).unwrap();
    for (k, (t, got, cmd)) in seen.iter().enumerate() {
        let truth = reference.state();
        assert!((t - k as f64 * 0.004).abs() < 1e-12, "tick {k} at t = {t}");
        assert_eq!(got.time_s, *t);
        for i in 0..3 {
            assert_eq!(
                got.body.pos_ned_m[i],
                f32v(truth.body.pos_ned_m[i]),
                "tick {k} pos[{i}]"
            );
            assert_eq!(
                got.vel_ned_mps[i],
                f32v(truth.vel_ned_mps[i]),
                "tick {k} vel[{i}]"
            );
            assert_eq!(
                got.body.omega_body_radps[i],
                f32v(truth.body.omega_body_radps[i])
            );
            assert_eq!(
                got.specific_force_body_mps2[i],
                f32v(truth.specific_force_body_mps2[i])
            );
        }
        assert!(got.body.q_nb.angle_to(&truth.body.q_nb) < 1e-6, "tick {k}");
        // Airspeed, alpha, beta rebuilt from float32 velocity and wind.
        assert!(
            (got.airspeed_mps - truth.airspeed_mps).abs() < 1e-4,
            "tick {k}"
        );
        assert!((got.alpha_rad - truth.alpha_rad).abs() < 1e-5, "tick {k}");
        assert!((got.beta_rad - truth.beta_rad).abs() < 1e-5, "tick {k}");
        assert!((got.air_density_kgpm3 - truth.air_density_kgpm3).abs() < 1e-6);
        reference.step(&f32_command(cmd), 0.004);
    }
    assert_eq!(seen.len(), 501);
    // The doublet did something (the comparison is not trivially of a straight line).
    let phi_end = seen.last().unwrap().1.body.q_nb.euler_angles().0;
    assert!(phi_end.abs() > 0.01, "bank at the end {phi_end}");
}

/// Collects the position at every tick.
struct Track(Vec<(f64, nalgebra::Vector3<f64>)>);

impl TickSink for Track {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        self.0.push((rec.t_s, rec.base.pos_ned_m));
        Ok(())
    }
}

#[test]
fn lockstep_over_udp_agrees_with_batch_within_5_cm_rms_and_captures_the_helix() {
    let duration = 30.0;
    let (scenario, airframe) = helix();
    let config = ndscd::flight::CascadeConfig::default();

    // Batch: the same scenario, simulator and cascade in one process.
    let mut csv = ndscd::batch::aircraft::csv_writer(Vec::new()).unwrap();
    let run = ndscd::batch::aircraft::AircraftRun {
        config: config.clone(),
        law: None,
        tau_s: None,
        rate_hz: 250.0,
        duration_s: duration,
        nominal_airframe: None,
        mission: None,
        plan_geo: Default::default(),
        params: Vec::new(),
    };
    ndscd::batch::aircraft::simulate(&scenario, airframe.clone(), &run, Some(&mut csv)).unwrap();
    let text = String::from_utf8(csv.finish().unwrap()).unwrap();
    let batch: Vec<(f64, [f64; 3])> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
            (v[0], [v[1], v[2], v[3]])
        })
        .collect();
    assert!(batch.len() >= 1000, "{} batch rows", batch.len());

    // Lockstep over UDP with the same cascade.
    let sim = spawn_sim();
    let reference = TrajectoryReference::from(&scenario.trajectory);
    let ctl = CascadeController::new(&config, airframe, reference).unwrap();
    let mut track = Track(Vec::new());
    fly(sim.addr, |_| ctl, &params(Some(duration)), &mut track, None);
    drop(sim);
    assert_eq!(track.0.len(), 7501);
    // The aircraft helix's capture requirement (README), flown over UDP: within 5 m of the helix
    // by t = 30 s (checked over the last second of the stretch).
    let helix = TrajectoryReference::from(&scenario.trajectory);
    for (t, p) in track.0.iter().filter(|(t, _)| *t >= duration - 1.0) {
        let e = (p - helix.sample(*t).pos_ned_m).norm();
        assert!(e < 5.0, "error {e:.2} m at t = {t:.3} s");
    }

    let (mut sum_sq, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for (t, p) in &batch {
        let k = (t / 0.004).round() as usize;
        let (tl, pl) = track.0[k];
        assert!((tl - t).abs() < 1e-9);
        let d = ((pl.x - p[0]).powi(2) + (pl.y - p[1]).powi(2) + (pl.z - p[2]).powi(2)).sqrt();
        sum_sq += d * d;
        max = max.max(d);
        n += 1;
    }
    let rms = (sum_sq / n as f64).sqrt();
    eprintln!(
        "batch vs lockstep over UDP, {duration} s: RMS {rms:.2e} m, max {max:.2e} m over {n} rows"
    );
    assert!(rms <= 0.05, "RMS {rms} m");
}

#[test]
fn lockstep_with_sensor_latency_never_waits_for_a_retransmit() {
    // The helix with 20 ms of sensor latency: 5 periods at 250 Hz. Each command must be
    // answered by a new state; a repeated one (the simulator serving its t = 0 sample while
    // its latency pipeline filled) reads as the answer to a retransmit, and the loop then
    // waits a retransmit timeout for a state that only its next command would bring.
    let dir = common::scratch("latency");
    let text = std::fs::read_to_string(root().join("configs/scenarios/helix.toml")).unwrap();
    let text = text
        .replace(
            "state_rate_hz = 250.0",
            "state_rate_hz = 250.0\nlatency_s = 0.02",
        )
        .replace(
            "\"../airframes/",
            &format!("\"{}/configs/airframes/", root().display()),
        );
    assert!(text.contains("latency_s = 0.02"));
    let scenario = dir.join("helix_latency.toml");
    std::fs::write(&scenario, text).unwrap();
    let sim = common::sim::spawn_sim(&sim_args(
        "lockstep",
        &[
            "--speed",
            "0",
            "--control-rate-hz",
            "250",
            "--scenario",
            scenario.to_str().unwrap(),
        ],
    ));
    let (s, airframe) = helix();
    let trim = Simulator::new(airframe, &s).unwrap().trim_command();
    let recorder = |_| Recorder {
        trim: trim.into(),
        garbage: None,
        tick: 0,
    };
    let seen = Arc::new(Mutex::new(Vec::new()));
    let (reason, stats) = fly(
        sim.addr,
        recorder,
        &params(Some(2.0)),
        &mut Seen(seen.clone()),
        Some(Duration::from_secs(60)),
    );
    drop(sim);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(reason, StopReason::Duration);
    assert_eq!(stats.ticks, 501);
    assert_eq!(stats.retransmits, 0, "{}", stats.link.summary());
    assert_eq!(stats.duplicates, 0);
    // One tick per period on the states' own (delayed) time stamps.
    let seen = seen.lock().unwrap();
    for (k, (t, _, _)) in seen.iter().enumerate() {
        assert!((t - k as f64 * 0.004).abs() < 1e-12, "tick {k} at t = {t}");
    }
}

#[test]
fn simulator_child_is_gone_after_the_guard_drops() {
    let sim = spawn_sim();
    let pid = sim.id();
    let proc_dir = PathBuf::from(format!("/proc/{pid}"));
    if cfg!(target_os = "linux") {
        assert!(proc_dir.exists());
    }
    drop(sim);
    if cfg!(target_os = "linux") {
        // Reaped by the guard: no zombie either.
        assert!(!proc_dir.exists(), "simulator {pid} still there");
    }
}

/// Full nose-down: the aircraft meets the ground.
struct Dive;

impl Controller for Dive {
    fn step(&mut self, _t_s: f64, _state: &StateSample, _dt_s: f64) -> ActuatorSetpoint {
        ActuatorSetpoint {
            pitch: -1.0,
            throttle: 1.0,
            ..Default::default()
        }
    }
    fn name(&self) -> &'static str {
        "dive"
    }
}

/// Keeps the simulator's STATUSTEXTs.
#[derive(Default)]
struct Texts(Vec<String>);

impl TickSink for Texts {
    fn on_tick(&mut self, _rec: &TickRecord) -> anyhow::Result<()> {
        Ok(())
    }
    fn on_sim_text(&mut self, _severity: u8, text: &str) {
        self.0.push(text.to_string());
    }
}

#[test]
fn a_crash_is_reported_by_the_simulator_and_ends_the_run() {
    let sim = spawn_sim();
    let mut texts = Texts::default();
    let (reason, stats) = fly(sim.addr, |_| Dive, &params(Some(120.0)), &mut texts, None);
    drop(sim);
    assert_eq!(reason, StopReason::Crashed);
    assert!(stats.crashed);
    // From 75 m at 50 m/s, full down elevator: on the ground within seconds, not minutes.
    assert!(stats.last_t_s < 30.0, "crash at {}", stats.last_t_s);
    assert!(
        texts.0.iter().any(|t| t.contains("CRASHED")),
        "{:?}",
        texts.0
    );
}

/// A UDP relay between the daemon and the simulator that drops every `nth` datagram in each
/// direction. Stops when `stop` is set (its sockets poll with a short timeout).
fn lossy_relay(
    sim: SocketAddr,
    nth: u64,
    stop: Arc<std::sync::atomic::AtomicBool>,
) -> (SocketAddr, std::thread::JoinHandle<(u64, u64)>) {
    use std::sync::atomic::Ordering;
    let front = UdpSocket::bind("127.0.0.1:0").unwrap(); // faces the daemon
    let back = UdpSocket::bind("127.0.0.1:0").unwrap(); // faces the simulator
    let addr = front.local_addr().unwrap();
    front.set_nonblocking(true).unwrap();
    back.set_nonblocking(true).unwrap();
    let h = std::thread::spawn(move || {
        let mut buf = [0u8; 65536];
        let mut daemon: Option<SocketAddr> = None;
        let (mut up, mut down, mut dropped_up, mut dropped_down) = (0u64, 0u64, 0u64, 0u64);
        while !stop.load(Ordering::SeqCst) {
            let mut idle = true;
            if let Ok((n, from)) = front.recv_from(&mut buf) {
                idle = false;
                daemon = Some(from);
                up += 1;
                if up % nth == 0 {
                    dropped_up += 1;
                } else {
                    back.send_to(&buf[..n], sim).unwrap();
                }
            }
            if let Ok((n, _)) = back.recv_from(&mut buf) {
                idle = false;
                down += 1;
                if down % nth == 0 {
                    dropped_down += 1;
                } else if let Some(d) = daemon {
                    front.send_to(&buf[..n], d).unwrap();
                }
            }
            if idle {
                std::thread::yield_now();
            }
        }
        (dropped_up, dropped_down)
    });
    (addr, h)
}

#[test]
fn lost_datagrams_are_recovered_without_double_steps_even_under_a_garbage_flood() {
    let sim = spawn_sim();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (relay, relay_thread) = lossy_relay(sim.addr, 37, stop.clone());
    let (scenario, airframe) = helix();
    let trim = Simulator::new(airframe.clone(), &scenario)
        .unwrap()
        .trim_command();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let mut p = params(Some(2.0));
    p.retransmit = Duration::from_millis(20);
    let flood_stop = stop.clone();
    let recorder = |me| {
        // Meanwhile a flood of garbage at the daemon's socket (`me`): it must not postpone the
        // retransmits that recover the lost datagrams.
        std::thread::spawn(move || {
            let s = UdpSocket::bind("127.0.0.1:0").unwrap();
            while !flood_stop.load(std::sync::atomic::Ordering::SeqCst) {
                let _ = s.send_to(b"\xfd\x05junk", me);
                std::thread::sleep(Duration::from_micros(200));
            }
        });
        Recorder {
            trim: trim.into(),
            garbage: None,
            tick: 0,
        }
    };
    // A bound for a stalled loop: it then stops with `Shutdown` and the test fails.
    let bound = Some(Duration::from_secs(60));
    let (reason, stats) = fly(relay, recorder, &p, &mut Seen(seen.clone()), bound);
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let (dropped_up, dropped_down) = relay_thread.join().unwrap();
    drop(sim);
    assert_eq!(reason, StopReason::Duration);
    assert!(
        dropped_up > 0 && dropped_down > 0,
        "{dropped_up} {dropped_down}"
    );
    assert!(
        stats.link.malformed > 0,
        "the flood arrived: {}",
        stats.link.summary()
    );
    assert!(
        stats.retransmits >= dropped_up.min(dropped_down),
        "{}",
        stats.summary()
    );
    // Every period exactly once, and the physics saw each command exactly once.
    assert_eq!(stats.ticks, 501);
    let seen = seen.lock().unwrap();
    // At the scenario's own physics steps (`[physics]`), as `ndscd batch` flies them.
    let mut reference = Simulator::new(airframe, &scenario).unwrap();
    for (k, (t, got, cmd)) in seen.iter().enumerate() {
        assert!((t - k as f64 * 0.004).abs() < 1e-12);
        assert_eq!(
            got.body.pos_ned_m.x,
            f32v(reference.state().body.pos_ned_m.x),
            "tick {k}"
        );
        reference.step(&f32_command(cmd), 0.004);
    }
}
