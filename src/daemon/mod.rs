//! The fixed-rate control loop: state from the simulator link in, a [`Controller`] step,
//! HIL_ACTUATOR_CONTROLS out (DESIGN.md, Processes and links, Time).
//!
//! - `lockstep`: one tick per new state from the simulator; the clock is the state's time stamp
//!   ([`SimulatedClock`]) and the command echoes it, so the simulator advances exactly one
//!   period per tick. A lost datagram is recovered by resending the last command after
//!   `retransmit` of wall time (the simulator's time check makes that idempotent).
//! - `realtime`: the monotonic clock, each tick using the latest state. By default
//!   (`realtime_trigger = "state"`) a tick starts on a new state's arrival, at most once per
//!   period of state time, with a tick on the latest state after 1.5 periods without one (PX4's
//!   controllers run on their sensor data the same way); with `"timer"` the ticks come from a
//!   timer thread sleeping to absolute deadlines ([`tick::PreciseTicker`]) and a state waits up
//!   to a period for its tick.
//!
//! The loop measures itself: wall time between ticks (period and jitter), the age of the state
//! each tick used (datagram arrival to command sent), retransmits and duplicates, and the link's
//! drop counters. Everything a tick produced goes to a [`TickSink`] as a [`TickRecord`]
//! (`crate::record`, the same record batch runs produce): the CSV, the `.tlog` and the status
//! line.

pub mod tick;
pub mod vehicle_controller;

pub use vehicle_controller::VehicleController;

use std::future::Future;
use std::time::{Duration, Instant};

use anyhow::Context;
use nalgebra::Vector3;
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, SimState};

use crate::airframe_model::NominalAirframe;
use crate::clock::{Clock, MonotonicClock, SimulatedClock};
use crate::config::{ControllerKind, RealtimeTrigger, TimeMode};
use crate::flight::{ActuatorSetpoint, Cascade, CascadeConfig, StateSample};
use crate::guidance::{Reference, ReferenceGenerator, TrajectoryReference};
use crate::link::{SimEvent, SimLink};
pub use crate::metrics::{LogHistogram, Running};
use crate::record::{LoopTiming, VehicleTick};
pub use crate::record::{Sinks, TickRecord, TickSink};

/// The seam between the loop and the flight code: a pure step from state to setpoint, in the
/// project's own types (the loop converts the simulator link's state and command at the edge,
/// src/sim_adapter.rs).
pub trait Controller {
    /// One control step at time `t_s` [s] on `state`, `dt_s` [s] after the previous one.
    fn step(&mut self, t_s: f64, state: &StateSample, dt_s: f64) -> ActuatorSetpoint;

    /// What the last step computed, for logs and the status line.
    fn report(&self) -> ControllerReport {
        ControllerReport::default()
    }

    /// Short name for logs.
    fn name(&self) -> &'static str;
}

/// A controller's figures after one step (zeros where a controller has nothing to say).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerReport {
    /// The reference tracked at this step.
    pub reference: Reference,
    /// Position-loop command `u_n`, NED [m/s^2].
    pub u_n_mps2: Vector3<f64>,
    /// Position-loop `s` per NED axis.
    pub s_pos: Vector3<f64>,
    /// Commanded bank [rad].
    pub bank_cmd_rad: f64,
    /// Commanded angle of attack [rad].
    pub alpha_cmd_rad: f64,
    /// Aileron, elevator, rudder, throttle at a limit.
    pub saturated: [bool; 4],
    /// The command was held (bad input).
    pub held: bool,
    /// The flight mode's name when a vehicle flies it ("" = the scenario's trajectory, OFFBOARD).
    pub mode: &'static str,
}

/// Holds one command (the simulator's trim), reporting the scenario's reference so errors can
/// still be logged. The loop's stand-in controller and a test fixture.
pub struct HoldTrim {
    cmd: ActuatorSetpoint,
    reference: TrajectoryReference,
    last: ControllerReport,
}

impl HoldTrim {
    /// Holds `cmd`; reports `reference`.
    pub fn new(cmd: ActuatorSetpoint, reference: TrajectoryReference) -> Self {
        Self {
            cmd,
            reference,
            last: ControllerReport::default(),
        }
    }
}

impl Controller for HoldTrim {
    fn step(&mut self, t_s: f64, _state: &StateSample, _dt_s: f64) -> ActuatorSetpoint {
        self.last.reference = self.reference.sample(t_s);
        self.cmd
    }

    fn report(&self) -> ControllerReport {
        self.last
    }

    fn name(&self) -> &'static str {
        "hold-trim"
    }
}

/// The flight cascade (`crate::flight`) tracking the scenario's trajectory: the adapter from
/// the loop's seam to `Cascade::step(&VehicleState, &Reference, dt)`, the same calls as batch.
pub struct CascadeController {
    cascade: Cascade<NominalAirframe>,
    reference: TrajectoryReference,
    last: ControllerReport,
}

impl CascadeController {
    /// Builds the cascade from its configuration and the airframe it flies.
    pub fn new(
        config: &CascadeConfig,
        airframe: Airframe,
        reference: TrajectoryReference,
    ) -> anyhow::Result<Self> {
        let model = NominalAirframe::new(airframe, &config.limits);
        Ok(Self {
            cascade: Cascade::new(config, model).context("building the cascade")?,
            reference,
            last: ControllerReport::default(),
        })
    }
}

impl Controller for CascadeController {
    fn step(&mut self, t_s: f64, state: &StateSample, dt_s: f64) -> ActuatorSetpoint {
        let r = self.reference.sample(t_s);
        let (cmd, inn) = self.cascade.step(&state.vehicle, &r, dt_s);
        self.last = ControllerReport {
            reference: r,
            u_n_mps2: inn.u_n_mps2,
            s_pos: inn.s_pos,
            bank_cmd_rad: inn.setpoint.bank_rad,
            alpha_cmd_rad: inn.setpoint.alpha_rad,
            saturated: inn.saturated,
            held: inn.held,
            mode: "",
        };
        cmd
    }

    fn report(&self) -> ControllerReport {
        self.last
    }

    fn name(&self) -> &'static str {
        "cascade"
    }
}

/// Builds the configured controller. `controller_toml` is a TOML text with a `[controller]`
/// table (None = the compiled-in defaults).
pub fn build_controller(
    kind: ControllerKind,
    controller_toml: Option<&str>,
    airframe: Airframe,
    scenario: &Scenario,
) -> anyhow::Result<Box<dyn Controller>> {
    let reference = TrajectoryReference::from(&scenario.trajectory);
    Ok(match kind {
        ControllerKind::HoldTrim => {
            // The daemon's own copy of the model gives it the same trim the simulator starts in.
            let trim = ndsc_sim::Simulator::new(airframe, scenario)
                .context("trimming for the hold-trim controller")?
                .trim_command();
            Box::new(HoldTrim::new(trim.into(), reference))
        }
        ControllerKind::Cascade => {
            let config = match controller_toml {
                Some(t) => CascadeConfig::from_toml(t).context("[controller]")?,
                None => CascadeConfig::default(),
            };
            config.validate().context("[controller]")?;
            Box::new(CascadeController::new(&config, airframe, reference)?)
        }
    })
}

/// The loop's own measurements.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopStats {
    /// Ticks run.
    pub ticks: u64,
    /// Commands sent.
    pub commands: u64,
    /// Loop-clock time of the last tick [s].
    pub last_t_s: f64,
    /// Wall time of the run [s].
    pub wall_s: f64,
    /// Wall time between ticks [s] (its std is the jitter).
    pub wall_period_s: Running,
    /// The same, for percentiles.
    pub wall_period_hist: LogHistogram,
    /// Age of the state used [s].
    pub state_age_s: Running,
    /// The same, for percentiles.
    pub state_age_hist: LogHistogram,
    /// Tick latency [s]: from the tick's start (realtime: the timer's wake-up; lockstep: the
    /// state's arrival) to its command sent: the loop's own work, without the sampling wait.
    pub tick_latency_s: Running,
    /// The same, for percentiles.
    pub tick_latency_hist: LogHistogram,
    /// Lockstep commands resent after a silence.
    pub retransmits: u64,
    /// States received again (same or older time), ignored.
    pub duplicates: u64,
    /// Realtime ticks without a new state since the previous tick.
    pub stale_ticks: u64,
    /// Realtime ticks on the state trigger that the fallback started (no state due for 1.5
    /// periods of wall time).
    pub fallback_ticks: u64,
    /// The simulator link's socket counters.
    pub link: ndsc_link::LinkStats,
    /// The simulator link's translation counters.
    pub assembly: crate::link::AssemblyStats,
    /// The simulator reported a crash.
    pub crashed: bool,
}

impl LoopStats {
    /// Ticks per wall second.
    pub fn ticks_per_wall_s(&self) -> f64 {
        self.ticks as f64 / self.wall_s.max(1e-9)
    }

    /// One line for the end of a run.
    pub fn summary(&self) -> String {
        format!(
            "ticks={} t={:.3}s wall={:.3}s ({:.0} ticks/s) period mean={:.3}ms jitter(std)={:.3}ms p50={:.3}ms p99={:.3}ms max={:.3}ms \
             state age mean={:.3}ms p50={:.3}ms p99={:.3}ms max={:.3}ms \
             tick latency p50={:.3}ms p99={:.3}ms max={:.3}ms retransmits={} duplicates={} stale={} fallback={} incomplete={} {}",
            self.ticks,
            self.last_t_s,
            self.wall_s,
            self.ticks_per_wall_s(),
            self.wall_period_s.mean() * 1e3,
            self.wall_period_s.std() * 1e3,
            self.wall_period_hist.quantile(0.5) * 1e3,
            self.wall_period_hist.quantile(0.99) * 1e3,
            self.wall_period_s.max * 1e3,
            self.state_age_s.mean() * 1e3,
            self.state_age_hist.quantile(0.5) * 1e3,
            self.state_age_hist.quantile(0.99) * 1e3,
            self.state_age_s.max * 1e3,
            self.tick_latency_hist.quantile(0.5) * 1e3,
            self.tick_latency_hist.quantile(0.99) * 1e3,
            self.tick_latency_s.max * 1e3,
            self.retransmits,
            self.duplicates,
            self.stale_ticks,
            self.fallback_ticks,
            self.assembly.incomplete,
            self.link.summary()
        )
    }
}

/// How the loop runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopParams {
    /// Time mode.
    pub mode: TimeMode,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Stop at this loop-clock time [s] (None = until shut down).
    pub duration_s: Option<f64>,
    /// Lockstep: resend the last command after this much silence [wall].
    pub retransmit: Duration,
    /// Give up after this much silence from the simulator [wall].
    pub sim_timeout: Duration,
    /// Real time: what starts a tick.
    pub trigger: RealtimeTrigger,
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The duration was reached.
    Duration,
    /// The shutdown future fired (Ctrl-C, SIGTERM).
    Shutdown,
    /// The simulator reported a crash (final for the run; the last state was logged).
    Crashed,
}

/// Runs the loop until `duration_s`, `shutdown` or an error (the simulator went silent).
/// Stats are returned in both cases where the loop ran.
pub async fn run_loop<F: Future<Output = ()>>(
    link: &mut SimLink,
    ctl: &mut dyn Controller,
    p: &LoopParams,
    sink: &mut dyn TickSink,
    shutdown: F,
) -> anyhow::Result<(StopReason, LoopStats)> {
    anyhow::ensure!(
        p.rate_hz.is_finite() && (50.0..=1000.0).contains(&p.rate_hz),
        "control rate must be in [50, 1000] Hz, got {}",
        p.rate_hz
    );
    tokio::pin!(shutdown);
    let mut lp = Loop {
        stats: LoopStats::default(),
        start: Instant::now(),
        last_tick_wall: None,
        last_hb: Instant::now(),
        mode: p.mode,
    };
    link.send_heartbeat()
        .await
        .context("first heartbeat to the simulator")?;
    let reason = match p.mode {
        TimeMode::Lockstep => lp.lockstep(link, ctl, p, sink, &mut shutdown).await,
        TimeMode::Realtime => lp.realtime(link, ctl, p, sink, &mut shutdown).await,
    };
    lp.stats.wall_s = lp.start.elapsed().as_secs_f64();
    lp.stats.link = link.link_stats();
    lp.stats.assembly = link.assembly_stats();
    sink.on_frames(lp.stats.last_t_s, link.take_captured())?;
    sink.finish(&lp.stats)?;
    Ok((reason?, lp.stats))
}

struct Loop {
    stats: LoopStats,
    start: Instant,
    last_tick_wall: Option<Instant>,
    last_hb: Instant,
    mode: TimeMode,
}

impl Loop {
    /// Records the tick latency of a command just sent for a tick that started at `start`.
    fn tick_sent(&mut self, start: Instant) {
        let l = start.elapsed().as_secs_f64();
        self.stats.tick_latency_s.push(l);
        self.stats.tick_latency_hist.push(l);
    }

    async fn heartbeat(&mut self, link: &mut SimLink) {
        if self.last_hb.elapsed() >= Duration::from_secs(1) {
            self.last_hb = Instant::now();
            if let Err(e) = link.send_heartbeat().await {
                tracing::warn!("heartbeat to the simulator: {e}");
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        sink: &mut dyn TickSink,
        t_s: f64,
        dt_s: f64,
        state: &SimState,
        cmd: &ActuatorCommand,
        report: &ControllerReport,
        received: Instant,
        applied: bool,
    ) -> anyhow::Result<()> {
        let now = Instant::now();
        let wall_period_s = self.last_tick_wall.map(|t| (now - t).as_secs_f64());
        if let Some(w) = wall_period_s {
            self.stats.wall_period_s.push(w);
            self.stats.wall_period_hist.push(w);
        }
        self.last_tick_wall = Some(now);
        let age = (now - received).as_secs_f64();
        self.stats.state_age_s.push(age);
        self.stats.state_age_hist.push(age);
        self.stats.crashed |= state.crashed;
        let base = crate::batch::csv::BaseRow {
            t_s,
            pos_ned_m: state.body.pos_ned_m,
            pos_ref_ned_m: report.reference.pos_ned_m,
            vel_ned_mps: state.vel_ned_mps,
            vel_ref_ned_mps: report.reference.vel_ned_mps,
            u_n_ned_mps2: report.u_n_mps2,
        };
        let rec = TickRecord {
            applied,
            surfaces_saturated: report.saturated,
            held: report.held,
            crashed: state.crashed,
            vehicle: Some(VehicleTick { state, cmd, report }),
            timing: Some(LoopTiming {
                wall_period_s,
                state_age_s: age,
                mode: self.mode,
            }),
            ..TickRecord::tracking(self.stats.ticks, t_s, dt_s, base)
        };
        self.stats.ticks += 1;
        self.stats.last_t_s = t_s;
        sink.on_tick(&rec)
    }

    async fn lockstep<F: Future<Output = ()>>(
        &mut self,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let nominal_dt = 1.0 / p.rate_hz;
        let mut clock = SimulatedClock::default();
        let mut last_time_us: Option<u64> = None;
        let mut last_cmd: Option<(ActuatorCommand, u64)> = None;
        let mut last_heard = Instant::now();
        let mut warned_period = false;
        // Deadlines rather than a fresh timeout per datagram, so a flood of garbage (or of
        // duplicates) can neither postpone a retransmit nor hide a silent simulator.
        let mut resend_at = tokio::time::Instant::now() + p.retransmit;
        loop {
            let events = tokio::select! {
                biased;
                _ = shutdown.as_mut() => return Ok(StopReason::Shutdown),
                r = tokio::time::timeout_at(resend_at, link.recv()) => r,
            };
            self.heartbeat(link).await;
            anyhow::ensure!(
                last_heard.elapsed() < p.sim_timeout,
                "the simulator was silent for {:.1} s (lockstep at t = {:.3} s)",
                last_heard.elapsed().as_secs_f64(),
                clock.now_s()
            );
            let events = match events {
                Err(_silence) => {
                    match last_cmd {
                        Some((c, t)) => {
                            self.stats.retransmits += 1;
                            let _ = link.send_actuators(&c, t, true).await;
                        }
                        None => {
                            let _ = link.send_heartbeat().await;
                        }
                    }
                    resend_at = tokio::time::Instant::now() + p.retransmit;
                    continue;
                }
                Ok(Err(e)) => {
                    // Counted by the socket (e.g. ICMP port unreachable before the sim is up).
                    tracing::debug!("simulator link: {e}");
                    tokio::task::yield_now().await;
                    continue;
                }
                Ok(Ok(ev)) => ev,
            };
            for ev in events {
                let s = match ev {
                    SimEvent::Text(sev, text) => {
                        sink.on_sim_text(sev, &text);
                        continue;
                    }
                    SimEvent::State(s) => s,
                };
                if last_time_us.is_some_and(|t| s.time_us <= t) {
                    self.stats.duplicates += 1;
                    continue;
                }
                last_heard = Instant::now();
                resend_at = tokio::time::Instant::now() + p.retransmit;
                let dt = last_time_us.map_or(nominal_dt, |t| (s.time_us - t) as f64 * 1e-6);
                if !warned_period && last_time_us.is_some() && (dt - nominal_dt).abs() > 1e-6 {
                    warned_period = true;
                    tracing::warn!(
                        "the simulator steps {:.6} s per command, the loop is set to {:.6} s \
                         (start ndsc-sim with --control-rate-hz {}); using the simulator's",
                        dt,
                        nominal_dt,
                        p.rate_hz
                    );
                }
                clock.advance_to(s.state.time_s);
                let t = clock.now_s();
                let cmd = ActuatorCommand::from(ctl.step(t, &StateSample::from(&s.state), dt));
                let done = p.duration_s.is_some_and(|d| t >= d - 1e-9);
                if !done {
                    if let Err(e) = link.send_actuators(&cmd, s.time_us, true).await {
                        tracing::warn!("actuators to the simulator: {e}");
                    }
                    self.tick_sent(s.received);
                    self.stats.commands += 1;
                }
                let report = ctl.report();
                self.record(sink, t, dt, &s.state, &cmd, &report, s.received, !done)?;
                sink.on_frames(t, link.take_captured())?;
                last_time_us = Some(s.time_us);
                last_cmd = Some((cmd, s.time_us));
                if done {
                    return Ok(StopReason::Duration);
                }
                if s.state.crashed {
                    return Ok(StopReason::Crashed);
                }
            }
        }
    }

    async fn realtime<F: Future<Output = ()>>(
        &mut self,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let mut rt = Realtime {
            clock: MonotonicClock::start(),
            latest: None,
            used_time_us: None,
            last_t: None,
        };
        match p.trigger {
            RealtimeTrigger::State => {
                self.realtime_on_state(&mut rt, link, ctl, p, sink, shutdown)
                    .await
            }
            RealtimeTrigger::Timer => {
                self.realtime_on_timer(&mut rt, link, ctl, p, sink, shutdown)
                    .await
            }
        }
    }

    /// Real time, ticking on each new state: a state at least [`min_state_step_us`] of state
    /// time after the one last used starts a tick at once (a faster stream is decimated to the
    /// loop rate, a slower one sets the pace); after 1.5 periods of wall time without one, a
    /// tick runs on the latest state (counted in `fallback_ticks`, and in `stale_ticks` when it
    /// reuses the state of the tick before) so commands and the silence check go on.
    async fn realtime_on_state<F: Future<Output = ()>>(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let period = Duration::from_secs_f64(1.0 / p.rate_hz);
        let min_step_us = min_state_step_us(p.rate_hz);
        let mut last_tick = tokio::time::Instant::now();
        loop {
            // tokio's timer is millisecond-grained (tick.rs): good enough for a fallback.
            let fallback_at = last_tick + period.mul_f64(1.5);
            let due = tokio::select! {
                biased;
                _ = shutdown.as_mut() => return Ok(StopReason::Shutdown),
                r = link.recv() => self.absorb(rt, r, sink, min_step_us).await,
                _ = tokio::time::sleep_until(fallback_at) => {
                    self.stats.fallback_ticks += 1;
                    Some(Instant::now())
                }
            };
            if let Some(start) = due {
                last_tick = tokio::time::Instant::now();
                if let Some(reason) = self.realtime_tick(rt, link, ctl, p, sink, start).await? {
                    return Ok(reason);
                }
            }
            self.heartbeat(link).await;
        }
    }

    /// Real time, ticking on the daemon's own clock and sampling the latest state.
    async fn realtime_on_timer<F: Future<Output = ()>>(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let period = Duration::from_secs_f64(1.0 / p.rate_hz);
        // Absolute deadlines from a timer thread, not tokio's millisecond `interval` (tick.rs).
        let ticker = tick::PreciseTicker::start(period).context("starting the tick thread")?;
        loop {
            tokio::select! {
                biased;
                _ = shutdown.as_mut() => return Ok(StopReason::Shutdown),
                _ = ticker.tick() => {
                    if let Some(reason) = self.realtime_tick(rt, link, ctl, p, sink, Instant::now()).await? {
                        return Ok(reason);
                    }
                }
                r = link.recv() => {
                    self.absorb(rt, r, sink, 0).await;
                }
            }
            self.heartbeat(link).await;
        }
    }

    /// Takes in what one receive from the simulator produced: a newer state becomes the latest
    /// (an older or repeated one is counted as a duplicate), a text goes to the sink. Returns the
    /// arrival of a state due a tick on the state trigger: at least `min_step_us` of state time
    /// after the one the last tick used.
    async fn absorb(
        &mut self,
        rt: &mut Realtime,
        received: std::io::Result<crate::link::SimEvents>,
        sink: &mut dyn TickSink,
        min_step_us: u64,
    ) -> Option<Instant> {
        let events = match received {
            Ok(events) => events,
            Err(e) => {
                // Counted by the socket (e.g. ICMP port unreachable before the sim is up).
                tracing::debug!("simulator link: {e}");
                tokio::task::yield_now().await;
                return None;
            }
        };
        let mut due = None;
        for ev in events {
            match ev {
                SimEvent::State(s) => {
                    if rt.latest.is_some_and(|l| s.time_us <= l.time_us) {
                        self.stats.duplicates += 1;
                        continue;
                    }
                    if rt.used_time_us.is_none_or(|u| s.time_us >= u + min_step_us) {
                        due = Some(s.received);
                    }
                    rt.latest = Some(s);
                }
                SimEvent::Text(sev, text) => sink.on_sim_text(sev, &text),
            }
        }
        due
    }

    /// One real-time tick on the latest state; `start` is what started it (the state's arrival
    /// or the timer's wake-up), for the tick latency. `Some` when the loop must stop.
    async fn realtime_tick(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        start: Instant,
    ) -> anyhow::Result<Option<StopReason>> {
        let t = rt.clock.now_s();
        if p.duration_s.is_some_and(|d| t >= d) {
            return Ok(Some(StopReason::Duration));
        }
        let Some(s) = rt.latest else {
            anyhow::ensure!(
                t < p.sim_timeout.as_secs_f64(),
                "no state from the simulator within {:.1} s",
                t
            );
            let _ = link.send_heartbeat().await;
            return Ok(None);
        };
        anyhow::ensure!(
            s.received.elapsed() < p.sim_timeout,
            "the simulator was silent for {:.1} s",
            s.received.elapsed().as_secs_f64()
        );
        if rt.used_time_us == Some(s.time_us) {
            self.stats.stale_ticks += 1;
        }
        rt.used_time_us = Some(s.time_us);
        let dt = rt.last_t.map_or(1.0 / p.rate_hz, |l| t - l);
        rt.last_t = Some(t);
        let cmd = ActuatorCommand::from(ctl.step(t, &StateSample::from(&s.state), dt));
        if let Err(e) = link.send_actuators(&cmd, rt.clock.now_us(), false).await {
            tracing::warn!("actuators to the simulator: {e}");
        }
        self.tick_sent(start);
        self.stats.commands += 1;
        let report = ctl.report();
        self.record(sink, t, dt, &s.state, &cmd, &report, s.received, true)?;
        sink.on_frames(t, link.take_captured())?;
        Ok(s.state.crashed.then_some(StopReason::Crashed))
    }
}

/// The real-time loop's state between ticks.
struct Realtime {
    clock: MonotonicClock,
    /// The newest state received.
    latest: Option<crate::link::SimSample>,
    /// The time stamp of the state the last tick used [us].
    used_time_us: Option<u64>,
    /// The loop-clock time of the last tick [s].
    last_t: Option<f64>,
}

/// The least state time [us] between two states that start ticks at `rate_hz`: seven eighths
/// of a period, so a stream at the loop rate ticks on every state (its stamps are whole
/// microseconds, rounded) and one at four times the rate on every fourth.
fn min_state_step_us(rate_hz: f64) -> u64 {
    let period_us = (1e6 / rate_hz).round() as u64;
    period_us - period_us / 8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_at_the_rate_ticks_on_every_state_and_a_faster_one_is_decimated() {
        // Which state times (us) start ticks when every state of a stream at `stream_hz`
        // arrives, as realtime_on_state decides.
        let ticks = |rate_hz: f64, stream_hz: f64, n: u64| {
            let step = min_state_step_us(rate_hz);
            let mut used: Option<u64> = None;
            let mut out = Vec::new();
            for k in 0..n {
                let t = (k as f64 * 1e6 / stream_hz).round() as u64;
                if used.is_none_or(|u| t >= u + step) {
                    used = Some(t);
                    out.push(t);
                }
            }
            out
        };
        assert_eq!(
            ticks(250.0, 250.0, 6),
            vec![0, 4000, 8000, 12000, 16000, 20000]
        );
        assert_eq!(ticks(250.0, 1000.0, 13), vec![0, 4000, 8000, 12000]);
        // 300 Hz: stamps 3333 or 3334 us apart after rounding, still every state; a stream at
        // four times that rate, every fourth.
        assert_eq!(ticks(300.0, 300.0, 7).len(), 7);
        assert_eq!(ticks(300.0, 1200.0, 13).len(), 4);
        // Slower than the rate: the stream sets the pace.
        assert_eq!(ticks(250.0, 200.0, 3), vec![0, 5000, 10000]);
        assert_eq!(min_state_step_us(250.0), 3500);
    }
}
