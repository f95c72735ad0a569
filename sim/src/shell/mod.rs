//! The simulator's MAVLink/UDP shell: the thin I/O layer around [`Simulator`].
//!
//! - One UDP socket (default 127.0.0.1:14560). The first line on stdout is machine-readable:
//!   `ndsc-sim listening <ip>:<port>` (the port actually bound, so `--bind 127.0.0.1:0` works).
//! - Every address that sends a valid MAVLink frame becomes a peer and receives the state
//!   (see [`telemetry`] for the messages and their precision) and a HEARTBEAT once per wall-clock
//!   second, so a MAVLink tool can watch the simulator alone.
//! - In: HIL_ACTUATOR_CONTROLS, PX4 convention: `controls[0..4]` = roll, pitch, yaw, throttle;
//!   `controls[4]` = wheel brake [0, 1]; `flags` bit 0 = lockstep. Out-of-range channels are clamped (and non-finite ones made
//!   neutral), counted and reported (STATUSTEXT + stderr).
//! - Physics at the scenario's `[physics]` steps (`step_s`, with `ground_step_s` near the ground
//!   and `turbulence_step_s`), exactly as `ndscd batch` flies them, unless `--physics-rate-hz`
//!   overrides the step.
//! - `realtime`: physics on the wall clock in steps of at most the physics step that divide the
//!   state period (one 4 ms step per state at the defaults), state out at the scenario's
//!   `state_rate_hz`, delayed by `latency_s`, sampling the latest actuator command.
//! - `lockstep`: a HIL_ACTUATOR_CONTROLS with the lockstep flag whose `time_usec` equals the
//!   `time_usec` of the last state sent advances exactly one control period and the next state
//!   goes out; one with an older time (a retransmit after a lost datagram) only gets the last
//!   state again, so a retry can never step twice. Paced at `--speed` x real time (0 = as fast
//!   as possible). Latency in lockstep: `round(latency_s / period)` samples of delay. The
//!   physics runs that many periods ahead on the trim command before the first state goes out
//!   (as in real time, where the first state leaves `latency_s` after the start), so every
//!   step is answered by a new sample and a repeated one only ever answers a retransmit.
//! - Malformed datagrams are counted and dropped ([`ndsc_link::codec`]); the counts go out as a
//!   STATUSTEXT (`ndsc-sim: dropped ...`) at most once per wall second when they change, and to
//!   stderr at exit. A crash is reported once (STATUSTEXT CRITICAL + stderr) and the last state
//!   keeps being served; nothing from the network can panic the shell.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod realtime;
pub mod sensors;
pub mod telemetry;

use std::collections::VecDeque;
use std::io::{BufRead, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;

use crate::{ActuatorCommand, Airframe, Scenario, Simulator};
use mav::MavMessage;
use ndsc_link::{mav, Encoder, LinkStats, MavSocket};
use sensors::SensorModel;
use telemetry::{Home, Measured};

/// Longest wait for a datagram in lockstep before the heartbeat and counters are looked at.
const LOCKSTEP_POLL: Duration = Duration::from_millis(100);

/// How the simulator keeps time.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Own wall clock; state at the scenario's rate; latest actuator command held.
    Realtime,
    /// One control period per HIL_ACTUATOR_CONTROLS (lockstep flag), then the state.
    Lockstep,
}

/// Arguments of `ndsc-sim run` (and of bare `ndsc-sim`).
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Scenario file (initial state, wind, sensors, seed).
    #[arg(long, default_value = "configs/scenarios/helix.toml")]
    pub scenario: PathBuf,
    /// Airframe file; default: the scenario's (relative to the scenario file).
    #[arg(long)]
    pub airframe: Option<PathBuf>,
    /// UDP address to bind (use 127.0.0.1:0 for an ephemeral port).
    #[arg(long, default_value = "127.0.0.1:14560")]
    pub bind: SocketAddr,
    /// Time mode.
    #[arg(long, value_enum, default_value_t = Mode::Realtime)]
    pub mode: Mode,
    /// Control rate the daemon declares [Hz]: the lockstep period is 1 / rate.
    #[arg(long, default_value_t = 250.0)]
    pub control_rate_hz: f64,
    /// Physics (RK4) rate [Hz]: overrides the scenario's `[physics] step_s` (default: the
    /// scenario's step, 4 ms unless it says otherwise, the step `ndscd batch` flies).
    #[arg(long)]
    pub physics_rate_hz: Option<f64>,
    /// Lockstep pacing, multiple of real time (0 = as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Stop after this much simulated time [s] (default: run until stopped).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Home latitude [deg] (local NED origin); default: the scenario's `[origin]`.
    #[arg(long)]
    pub home_lat: Option<f64>,
    /// Home longitude [deg]; default: the scenario's `[origin]`.
    #[arg(long)]
    pub home_lon: Option<f64>,
    /// Home altitude MSL [m]; default: the scenario's `[origin]`.
    #[arg(long)]
    pub home_alt: Option<f64>,
    /// MAVLink system id of the simulator.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// MAVLink component id of the simulator.
    #[arg(long, default_value_t = 1)]
    pub compid: u8,
    /// Exit when stdin reaches end of file (a parent that dies closes the pipe, so a child
    /// simulator never outlives it).
    #[arg(long)]
    pub exit_on_stdin_eof: bool,
    /// Run the loop thread under SCHED_FIFO at this priority (1..=99; 0 = ordinary scheduling).
    /// Needs CAP_SYS_NICE or an RLIMIT_RTPRIO allowance; refused, it warns and runs on.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    pub rt_priority: u8,
    /// Aircraft to simulate, each placed by `ndsc_sim::fleet::placed` and speaking as system id
    /// 1..N (with more than one, `--sysid` is not used).
    #[arg(long, default_value_t = 1,
          value_parser = clap::value_parser!(u8).range(1..=crate::fleet::MAX_VEHICLES as i64))]
    pub vehicles: u8,
}

/// Runs the shell until stopped (SIGINT, SIGTERM, `--duration`, stdin EOF when asked).
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.control_rate_hz.is_finite() && (1.0..=10_000.0).contains(&args.control_rate_hz),
        "--control-rate-hz must be in [1, 10000], got {}",
        args.control_rate_hz
    );
    if let Some(r) = args.physics_rate_hz {
        anyhow::ensure!(
            r.is_finite() && r >= 10.0,
            "--physics-rate-hz must be >= 10, got {r}"
        );
    }
    anyhow::ensure!(
        args.speed.is_finite() && args.speed >= 0.0,
        "--speed must be >= 0"
    );
    let scenario = Scenario::load(&args.scenario)
        .with_context(|| format!("loading {}", args.scenario.display()))?;
    let af_path = args
        .airframe
        .clone()
        .unwrap_or_else(|| scenario.airframe_path(Path::new(".")));
    let airframe =
        Airframe::load(&af_path).with_context(|| format!("loading {}", af_path.display()))?;
    let mut crafts = Vec::with_capacity(usize::from(args.vehicles));
    for i in 1..=args.vehicles {
        let placed = crate::fleet::placed(&scenario, i);
        let mut sim = Simulator::new(airframe.clone(), &placed)
            .with_context(|| format!("building the simulator (vehicle {i})"))?;
        if let Some(r) = args.physics_rate_hz {
            sim.set_physics_step(1.0 / r).context("physics step")?;
        }
        crafts.push(Craft::new(sim, &placed, i, args.compid));
    }
    let sock = MavSocket::bind(args.bind, args.sysid, args.compid)
        .with_context(|| format!("binding {}", args.bind))?;
    let local = sock.local_addr()?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "ndsc-sim listening {local}")?;
        out.flush()?;
    }
    let stop = stop_flag(args.exit_on_stdin_eof);
    let mut shell = Shell::new(crafts, sock, &scenario, &args);
    if args.rt_priority > 0 {
        if let Err(e) = ndsc_link::rt::set_fifo_priority(args.rt_priority) {
            tracing::warn!(
                "SCHED_FIFO priority {} refused ({e}); running with ordinary scheduling",
                args.rt_priority
            );
        }
    }
    let result = match args.mode {
        Mode::Lockstep => shell.lockstep(&stop),
        Mode::Realtime => shell.realtime(&stop),
    };
    eprintln!("{}", shell.summary());
    result
}

/// Set on SIGINT, SIGTERM or (when asked) end of stdin.
fn stop_flag(watch_stdin: bool) -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    std::thread::spawn(move || {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        else {
            return;
        };
        rt.block_on(async {
            #[cfg(unix)]
            {
                use tokio::signal::unix::{signal, SignalKind};
                match signal(SignalKind::terminate()) {
                    Ok(mut term) => {
                        tokio::select! {
                            _ = tokio::signal::ctrl_c() => {}
                            _ = term.recv() => {}
                        }
                    }
                    Err(_) => {
                        let _ = tokio::signal::ctrl_c().await;
                    }
                }
            }
            #[cfg(not(unix))]
            {
                let _ = tokio::signal::ctrl_c().await;
            }
        });
        f.store(true, Ordering::SeqCst);
    });
    if watch_stdin {
        let f = flag.clone();
        std::thread::spawn(move || {
            let mut line = String::new();
            let stdin = std::io::stdin();
            let mut lock = stdin.lock();
            while matches!(lock.read_line(&mut line), Ok(n) if n > 0) {
                line.clear();
            }
            f.store(true, Ordering::SeqCst);
        });
    }
    flag
}

/// One simulated aircraft of the shell: its model, sensors, the command it holds and what was
/// reported about it.
struct Craft {
    sim: Simulator,
    sensors: SensorModel,
    cmd: ActuatorCommand,
    /// Frames of this aircraft in a fleet: its own system id and sequence numbers.
    encoder: Encoder,
    out_of_range: u64,
    crash_reported: bool,
}

impl Craft {
    fn new(sim: Simulator, scenario: &Scenario, system_id: u8, component_id: u8) -> Self {
        Self {
            cmd: sim.trim_command(),
            sensors: SensorModel::new(&scenario.sensors, scenario.seed),
            sim,
            encoder: Encoder::new(system_id, component_id),
            out_of_range: 0,
            crash_reported: false,
        }
    }
}

/// The shell's state around the simulated aircraft (one, or a fleet stepped together: one
/// datagram carries every aircraft's state, each frame from the aircraft's system id, and one
/// datagram back carries each one's HIL_ACTUATOR_CONTROLS, told apart by their system id).
struct Shell {
    crafts: Vec<Craft>,
    sock: MavSocket,
    home: Home,
    period_s: f64,
    speed: f64,
    duration_s: Option<f64>,
    state_period_s: f64,
    latency_s: f64,
    /// Lockstep steps taken.
    steps: u64,
    stale_commands: u64,
    /// Commands from a system id that is no aircraft of the fleet (ignored).
    foreign_commands: u64,
    reported_rejected: u64,
    last_heartbeat: Option<Instant>,
    /// The fleet's datagram being encoded (reused).
    out: Vec<u8>,
}

impl Shell {
    fn new(crafts: Vec<Craft>, sock: MavSocket, scenario: &Scenario, args: &RunArgs) -> Self {
        Self {
            crafts,
            sock,
            home: Home {
                lat_deg: args.home_lat.unwrap_or(scenario.origin.lat_deg),
                lon_deg: args.home_lon.unwrap_or(scenario.origin.lon_deg),
                alt_m: args.home_alt.unwrap_or(scenario.origin.alt_m),
            },
            period_s: 1.0 / args.control_rate_hz,
            speed: args.speed,
            duration_s: args.duration,
            state_period_s: 1.0 / scenario.sensors.state_rate_hz,
            latency_s: scenario.sensors.latency_s,
            steps: 0,
            stale_commands: 0,
            foreign_commands: 0,
            reported_rejected: 0,
            last_heartbeat: None,
            out: Vec::new(),
        }
    }

    fn stats(&self) -> LinkStats {
        self.sock.stats()
    }

    /// The simulated time [s] (every aircraft's: they step together).
    fn time_s(&self) -> f64 {
        self.crafts.first().map_or(0.0, |c| c.sim.state().time_s)
    }

    fn summary(&self) -> String {
        let out_of_range: u64 = self.crafts.iter().map(|c| c.out_of_range).sum();
        let crashed = self.crafts.iter().filter(|c| c.sim.state().crashed).count();
        let crashed = if self.crafts.len() == 1 {
            (crashed == 1).to_string()
        } else {
            format!(
                "{crashed}/{} foreign_cmds={}",
                self.crafts.len(),
                self.foreign_commands
            )
        };
        format!(
            "ndsc-sim: t={:.3}s steps={} out_of_range={} stale_cmds={} crashed={} {}",
            self.time_s(),
            self.steps,
            out_of_range,
            self.stale_commands,
            crashed,
            self.stats().summary()
        )
    }

    fn sample(&mut self, time_us: u64) -> Vec<MavMessage> {
        let mut out = Vec::with_capacity(telemetry::STATE_MESSAGES * self.crafts.len());
        self.sample_into(time_us, &mut out);
        out
    }

    /// [`Shell::sample`] into a reused vector: every aircraft's state messages, aircraft by
    /// aircraft ([`telemetry::STATE_MESSAGES`] each).
    fn sample_into(&mut self, time_us: u64, out: &mut Vec<MavMessage>) {
        out.clear();
        for c in &mut self.crafts {
            let m: Measured = c.sensors.measure(c.sim.state(), time_us);
            telemetry::append_state_messages(&m, &self.home, out);
        }
    }

    /// Sends `msgs` to `to` (None: every peer). One aircraft: framed by the socket, as always.
    /// A fleet: `per` messages per aircraft in order, each aircraft's framed with its own
    /// system id, all in one datagram.
    fn send_fleet(&mut self, msgs: &[MavMessage], per: usize, to: Option<SocketAddr>) {
        let r = if self.crafts.len() == 1 {
            match to {
                Some(a) => self.sock.send_to(msgs, a),
                None => self.sock.send_to_peers(msgs),
            }
        } else {
            self.out.clear();
            for (c, chunk) in self.crafts.iter_mut().zip(msgs.chunks(per.max(1))) {
                for m in chunk {
                    c.encoder.encode(m, &mut self.out);
                }
            }
            self.sock.send_encoded(&self.out, msgs.len(), to)
        };
        if let Err(e) = r {
            // Counted in the socket's stats; a peer that went away must not stop the sim.
            tracing::debug!("send: {e}");
        }
    }

    /// Sends a state sample (every aircraft's) to `to`, or to every peer.
    fn send_state(&mut self, msgs: &[MavMessage], to: Option<SocketAddr>) {
        self.send_fleet(msgs, telemetry::STATE_MESSAGES, to);
    }

    /// Sends one message from aircraft `k` to every peer.
    fn send_from(&mut self, k: usize, msg: MavMessage) {
        if self.crafts.len() == 1 {
            if let Err(e) = self.sock.send_to_peers(&[msg]) {
                tracing::debug!("send: {e}");
            }
            return;
        }
        self.out.clear();
        if let Some(c) = self.crafts.get_mut(k) {
            c.encoder.encode(&msg, &mut self.out);
        }
        if let Err(e) = self.sock.send_encoded(&self.out, 1, None) {
            tracing::debug!("send: {e}");
        }
    }

    fn send_status(&mut self, k: usize, severity: mav::MavSeverity, text: &str) {
        let m = telemetry::statustext(severity, text);
        self.send_from(k, m);
    }

    /// Heartbeat once per wall second (each aircraft's), and the drop counters when they
    /// changed.
    fn housekeeping(&mut self) {
        let due = self
            .last_heartbeat
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(1));
        if !due {
            return;
        }
        self.last_heartbeat = Some(Instant::now());
        let hbs: Vec<MavMessage> = self
            .crafts
            .iter()
            .map(|c| telemetry::heartbeat(c.sim.state().crashed))
            .collect();
        self.send_fleet(&hbs, 1, None);
        let st = self.stats();
        if st.rejected() != self.reported_rejected {
            self.reported_rejected = st.rejected();
            let text = format!(
                "ndsc-sim: dropped mal={} crc={} unk={} pay={}",
                st.malformed, st.bad_crc, st.unknown, st.bad_payload
            );
            self.send_status(0, mav::MavSeverity::MAV_SEVERITY_WARNING, &text);
        }
    }

    /// Which aircraft a frame from `system_id` commands: the only one, whatever its id; in a
    /// fleet, aircraft `system_id` (None: no aircraft of the fleet, counted).
    fn craft_of(&mut self, system_id: u32) -> Option<usize> {
        let n = self.crafts.len();
        if n == 1 {
            return Some(0);
        }
        let k = (system_id as usize).checked_sub(1).filter(|k| *k < n);
        if k.is_none() {
            self.foreign_commands += 1;
        }
        k
    }

    /// Applies one HIL_ACTUATOR_CONTROLS to aircraft `k`; returns its time and lockstep flag.
    fn take_actuators(&mut self, k: usize, d: &mav::HIL_ACTUATOR_CONTROLS_DATA) -> (u64, bool) {
        let c = ActuatorCommand {
            roll: d.controls[0] as f64,
            pitch: d.controls[1] as f64,
            yaw: d.controls[2] as f64,
            throttle: d.controls[3] as f64,
            brake: d.controls[4] as f64,
        };
        let lockstep = d.flags.bits() & 1 != 0;
        let Some(craft) = self.crafts.get_mut(k) else {
            return (d.time_usec, lockstep);
        };
        craft.cmd = c.sanitized();
        if !c.in_range() {
            craft.out_of_range += 1;
            let n = craft.out_of_range;
            if n == 1 || n.is_power_of_two() {
                let text = format!("ndsc-sim: cmd out of range, clamped (n={n})");
                tracing::warn!("{text}: {c:?}");
                self.send_status(k, mav::MavSeverity::MAV_SEVERITY_WARNING, &text);
            }
        }
        (d.time_usec, lockstep)
    }

    /// Steps every aircraft `dt_s` on its command.
    fn step_all(&mut self, dt_s: f64) {
        for c in &mut self.crafts {
            let cmd = c.cmd;
            c.sim.step(&cmd, dt_s);
        }
        self.check_crash();
    }

    fn check_crash(&mut self) {
        for k in 0..self.crafts.len() {
            let Some(c) = self.crafts.get_mut(k) else {
                continue;
            };
            let s = *c.sim.state();
            if !s.crashed || c.crash_reported {
                continue;
            }
            c.crash_reported = true;
            let why = c
                .sim
                .crash_reason()
                .map_or_else(|| "ground contact".to_string(), |r| r.to_string());
            let text = format!("ndsc-sim: CRASHED t={:.2}s {why}", s.time_s);
            tracing::warn!(
                "{text} at NED [{:.1}, {:.1}, {:.1}] m (vehicle {})",
                s.body.pos_ned_m.x,
                s.body.pos_ned_m.y,
                s.body.pos_ned_m.z,
                k + 1
            );
            self.send_status(k, mav::MavSeverity::MAV_SEVERITY_CRITICAL, &text);
        }
    }

    fn time_us(&self, t_s: f64) -> u64 {
        (t_s * 1e6).round() as u64
    }

    fn done(&self, stop: &AtomicBool) -> bool {
        stop.load(Ordering::SeqCst)
            || self
                .duration_s
                .is_some_and(|d| self.steps as f64 * self.period_s >= d - 1e-9)
    }

    fn lockstep(&mut self, stop: &AtomicBool) -> anyhow::Result<()> {
        let delay = (self.latency_s / self.period_s).round() as usize;
        // Samples taken and not yet dropped, oldest first: the one served (sent after each
        // step, and again to a new peer or on a stale command) is the front, `delay` periods
        // behind the physics. The message vector of a sample dropped is reused for the next
        // one, and the frames' vector for every datagram: no allocation per step.
        let mut pending: VecDeque<(u64, Vec<MavMessage>)> = VecDeque::with_capacity(delay + 2);
        let per_sample = telemetry::STATE_MESSAGES * self.crafts.len();
        let mut first = Vec::with_capacity(per_sample);
        self.sample_into(0, &mut first);
        pending.push_back((0, first));
        // Fill the latency pipeline before serving anything: `delay` periods on the trim
        // command, each sampled, with the t = 0 sample still at the front. Served from an
        // empty pipeline instead, the first `delay` commands were each answered by the t = 0
        // sample again; the daemon takes a repeat for the answer to a retransmit, waits for a
        // new state that only its next command would bring, and its retransmit timeout broke
        // that deadlock once per period of delay (docs/PERFORMANCE.md).
        for _ in 0..delay {
            self.step_all(self.period_s);
            self.steps += 1;
            let t_us = self.time_us(self.steps as f64 * self.period_s);
            let mut msgs = Vec::with_capacity(per_sample);
            self.sample_into(t_us, &mut msgs);
            pending.push_back((t_us, msgs));
        }
        let mut spare: Vec<MavMessage> = Vec::with_capacity(per_sample);
        let mut frames = Vec::new();
        let n = self.crafts.len();
        // Per aircraft: the last command of this datagram (time, lockstep flag), and whether
        // its lockstep command for the state served has come (a fleet steps when all have).
        let mut acts: Vec<Option<(u64, bool)>> = vec![None; n];
        let mut commanded = vec![false; n];
        let wall0 = Instant::now();
        while !self.done(stop) {
            self.housekeeping();
            // A fixed timeout (set once on the socket): housekeeping runs at least this often.
            let (from, new_peer) = match self.sock.recv_into(Some(LOCKSTEP_POLL), &mut frames) {
                Ok(Some(r)) => (r.from, r.new_peer),
                Ok(None) => continue,
                Err(e) => {
                    tracing::debug!("recv: {e}");
                    continue;
                }
            };
            if new_peer {
                if let Some((_, msgs)) = pending.front() {
                    self.send_state(msgs, Some(from));
                }
            }
            acts.iter_mut().for_each(|a| *a = None);
            for f in &frames {
                if let MavMessage::HIL_ACTUATOR_CONTROLS(d) = &f.msg {
                    if let Some(k) = self.craft_of(f.header.system_id) {
                        let a = self.take_actuators(k, d);
                        if let Some(slot) = acts.get_mut(k) {
                            *slot = Some(a);
                        }
                    }
                }
            }
            let last_t = pending.front().map_or(0, |s| s.0);
            let mut stale = false;
            for (a, c) in acts.iter().zip(commanded.iter_mut()) {
                match a {
                    // a plain command: held until the next lockstep step
                    None | Some((_, false)) => {}
                    Some((t, true)) if *t == last_t => *c = true,
                    Some(_) => stale = true,
                }
            }
            if !commanded.iter().all(|c| *c) {
                if stale {
                    // A retransmit (older) or a confused peer: serve the last state again, no
                    // step.
                    self.stale_commands += 1;
                    if let Some((_, msgs)) = pending.front() {
                        self.send_state(msgs, Some(from));
                    }
                }
                continue;
            }
            commanded.iter_mut().for_each(|c| *c = false);
            self.step_all(self.period_s);
            self.steps += 1;
            let t_us = self.time_us(self.steps as f64 * self.period_s);
            let mut msgs = std::mem::take(&mut spare);
            self.sample_into(t_us, &mut msgs);
            pending.push_back((t_us, msgs));
            while pending.len() > delay + 1 {
                if let Some((_, old)) = pending.pop_front() {
                    spare = old;
                }
            }
            if self.speed > 0.0 {
                let target =
                    Duration::from_secs_f64(self.steps as f64 * self.period_s / self.speed);
                let el = wall0.elapsed();
                if target > el {
                    std::thread::sleep(target - el);
                }
            }
            if let Some((_, msgs)) = pending.front() {
                self.send_state(msgs, None);
            }
        }
        Ok(())
    }
}
