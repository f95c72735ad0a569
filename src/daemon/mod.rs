//! The fixed-rate control loop: state from the simulator link in, a [`Controller`] step,
//! HIL_ACTUATOR_CONTROLS out. [`run_loop`] runs it in one of two time modes, lockstep (one tick
//! per simulator state, on the state's time) or real time (the monotonic clock, ticking on the
//! state's arrival or on a timer); both run the same tick body. The loop measures itself (wall
//! time between ticks, the age of the state each tick used, retransmits, duplicates, the link's
//! drop counters) and hands everything a tick produced to a [`TickSink`] as a [`TickRecord`]
//! (`crate::record`, the record batch runs produce too): the CSV, the `.tlog` and the status
//! line.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`LoopParams`], [`StopReason`], [`run_loop`], [`run_fleet`] and its [`FleetMember`]s, the loop's state over one run |
//! | `controller.rs` | the [`Controller`] seam and its [`ControllerReport`]; [`HoldTrim`], [`CascadeController`], [`build_controller`] |
//! | `vehicle_controller.rs` | [`VehicleController`]: the autopilot's pilot and the ground router behind the seam |
//! | `stats.rs` | [`LoopStats`]: the loop's own measurements and their summary line |
//! | `tick_body.rs` | the one tick body: state sample -> controller step -> command -> record -> tlog frames |
//! | `lockstep.rs` | the lockstep loop: a tick per new state, retransmits after a silence |
//! | `realtime.rs` | the real-time loop: the state trigger with its fallback, the timer trigger |
//! | `ticker.rs` | [`ticker::PreciseTicker`]: a timer thread ticking on absolute deadlines |

mod controller;
mod lockstep;
mod realtime;
mod stats;
mod tick_body;
pub mod ticker;
pub mod vehicle_controller;

pub use controller::{build_controller, CascadeController, Controller, ControllerReport, HoldTrim};
pub use stats::LoopStats;
pub use vehicle_controller::VehicleController;

use std::future::Future;
use std::time::{Duration, Instant};

use anyhow::Context;

use crate::config::{RealtimeTrigger, TimeMode};
use crate::link::SimLink;
pub use crate::metrics::{LogHistogram, Running};
pub use crate::record::{Sinks, TickRecord, TickSink};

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

/// One vehicle of the loop: its controller and where its ticks are recorded.
pub struct FleetMember<'a> {
    /// The vehicle's controller.
    pub ctl: &'a mut dyn Controller,
    /// Its records (CSV, `.tlog` of its simulator frames, status).
    pub sink: &'a mut dyn TickSink,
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
    run_fleet(link, &mut [FleetMember { ctl, sink }], p, shutdown).await
}

/// [`run_loop`] for a fleet: one tick steps every vehicle on its own state (vehicle k is the
/// link's system id k + 1) and sends all their commands in one datagram. One member is the
/// single vehicle of [`run_loop`]. The loop stops at the duration, on `shutdown`, or when every
/// vehicle crashed; its stats count fleet ticks (a period) and every vehicle's commands.
pub async fn run_fleet<F: Future<Output = ()>>(
    link: &mut SimLink,
    fleet: &mut [FleetMember<'_>],
    p: &LoopParams,
    shutdown: F,
) -> anyhow::Result<(StopReason, LoopStats)> {
    anyhow::ensure!(
        p.rate_hz.is_finite() && (50.0..=1000.0).contains(&p.rate_hz),
        "control rate must be in [50, 1000] Hz, got {}",
        p.rate_hz
    );
    anyhow::ensure!(
        fleet.len() == link.vehicles(),
        "{} controllers for a simulator link of {} vehicles",
        fleet.len(),
        link.vehicles()
    );
    tokio::pin!(shutdown);
    let n = fleet.len();
    let mut lp = Loop {
        stats: LoopStats::default(),
        start: Instant::now(),
        last_tick_wall: None,
        last_hb: Instant::now(),
        mode: p.mode,
        vehicle_ticks: vec![0; n],
        cmds: Vec::with_capacity(n),
        split: vec![Vec::new(); n],
    };
    link.send_heartbeat()
        .await
        .context("first heartbeat to the simulator")?;
    let reason = match p.mode {
        TimeMode::Lockstep => lp.lockstep(link, fleet, p, &mut shutdown).await,
        TimeMode::Realtime => lp.realtime(link, fleet, p, &mut shutdown).await,
    };
    lp.stats.wall_s = lp.start.elapsed().as_secs_f64();
    lp.stats.link = link.link_stats();
    lp.stats.assembly = link.assembly_stats();
    let t = lp.stats.last_t_s;
    lp.hand_out_frames(fleet, t, link.take_captured())?;
    for m in fleet.iter_mut() {
        m.sink.finish(&lp.stats)?;
    }
    Ok((reason?, lp.stats))
}

/// The loop's state over one run, whichever time mode runs it.
struct Loop {
    /// What the run measured so far.
    stats: LoopStats,
    /// When the run started (wall).
    start: Instant,
    /// When the previous tick was recorded (wall), for the period.
    last_tick_wall: Option<Instant>,
    /// When the last heartbeat went to the simulator (wall).
    last_hb: Instant,
    /// The time mode, for the records.
    mode: TimeMode,
    /// Each vehicle's records so far (the index of its next record).
    vehicle_ticks: Vec<u64>,
    /// The tick's commands, vehicle by vehicle, with the time stamp each is sent with (reused).
    cmds: Vec<(ndsc_sim::ActuatorCommand, u64)>,
    /// A fleet's captured frames, vehicle by vehicle (buffers reused from tick to tick).
    split: Vec<Vec<Vec<u8>>>,
}
