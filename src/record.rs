//! What one control tick produced, and the one trait that receives it.
//!
//! Both producers build the same [`TickRecord`]: the daemon loop (`crate::daemon`, ticks on
//! the simulator link) and the headless runs (`crate::batch`, the nominal plant and the
//! in-process aircraft). Everything downstream is a [`TickSink`]: the controller CSV and the
//! `.tlog` (`crate::logs`), the status line (`crate::up`), and the run figures of
//! `crate::metrics` (the batch summaries and the sweep's summary.csv).

use ndsc_sim::{ActuatorCommand, SimState};

use crate::batch::csv::BaseRow;
use crate::config::TimeMode;
use crate::daemon::{ControllerReport, LoopStats};

/// Everything one tick produced. Fields a producer cannot know are `false` / NaN / `None`
/// (documented per field).
#[derive(Clone, Copy, Debug)]
pub struct TickRecord<'a> {
    /// Tick index from 0.
    pub tick: u64,
    /// Time of the tick on the loop's clock [s] (batch: `tick / rate`).
    pub t_s: f64,
    /// Time since the previous tick on the loop's clock [s].
    pub dt_s: f64,
    /// Tracking at this tick: `t_s` is the time stamp of the state used [s], then position,
    /// velocity and their references (NED, m and m/s), and the position loop's `u_n` [m/s^2].
    pub base: BaseRow,
    /// The command was applied to the plant (sent to the simulator, or the plant stepped with
    /// it); false on the last tick of a run of fixed length.
    pub applied: bool,
    /// Position-loop law output at its limit on some NED axis (false when unknown: daemon).
    pub u_saturated: bool,
    /// Aileron, elevator, rudder, throttle at a limit (all false on the nominal plant).
    pub surfaces_saturated: [bool; 4],
    /// The cascade held its command (bad input).
    pub held: bool,
    /// Position-loop `max |eps'|` this tick (Assumption 1, against eta; NaN when unknown).
    pub pos_eps_rate_max: f64,
    /// Attitude-loop `max |eps'|` this tick (NaN when unknown or on the nominal plant).
    pub att_eps_rate_max: f64,
    /// Assumption 1 broken this tick in the position / attitude loop (`max |eps'| > eta`).
    pub eta_exceeded: [bool; 2],
    /// The mapping cut the command (bank, load factor, alpha) or the climb guard acted.
    pub envelope_limited: bool,
    /// The aircraft hit the ground (always false on the nominal plant).
    pub crashed: bool,
    /// The simulator's state, command and controller figures (daemon loop only).
    pub vehicle: Option<VehicleTick<'a>>,
    /// The loop's wall-clock figures (daemon loop only).
    pub timing: Option<LoopTiming>,
}

/// The daemon loop's view of the vehicle at one tick.
#[derive(Clone, Copy, Debug)]
pub struct VehicleTick<'a> {
    /// The state used.
    pub state: &'a SimState,
    /// The command produced.
    pub cmd: &'a ActuatorCommand,
    /// The controller's figures.
    pub report: &'a ControllerReport,
}

/// The daemon loop's wall-clock figures of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopTiming {
    /// Wall time since the previous tick [s] (None on the first).
    pub wall_period_s: Option<f64>,
    /// Wall time from the state's arrival to the command leaving [s].
    pub state_age_s: f64,
    /// The time mode.
    pub mode: TimeMode,
}

impl TickRecord<'_> {
    /// A record of the tracking figures alone, everything else unknown or false.
    pub fn tracking(tick: u64, t_s: f64, dt_s: f64, base: BaseRow) -> Self {
        Self {
            tick,
            t_s,
            dt_s,
            base,
            applied: true,
            u_saturated: false,
            surfaces_saturated: [false; 4],
            held: false,
            pos_eps_rate_max: f64::NAN,
            att_eps_rate_max: f64::NAN,
            eta_exceeded: [false; 2],
            envelope_limited: false,
            crashed: false,
            vehicle: None,
            timing: None,
        }
    }

    /// 3-D position error `|p - p_ref|` [m].
    pub fn pos_err_m(&self) -> f64 {
        (self.base.pos_ned_m - self.base.pos_ref_ned_m).norm()
    }
}

/// Receives what a run produced: every tick, and (daemon loop) the link's frames and texts.
pub trait TickSink {
    /// After each tick.
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()>;

    /// MAVLink frames that crossed the simulator link, at loop time `t_s` [s].
    fn on_frames(&mut self, _t_s: f64, _frames: &[Vec<u8>]) -> anyhow::Result<()> {
        Ok(())
    }

    /// A STATUSTEXT from the simulator (MAVLink severity 0..7).
    fn on_sim_text(&mut self, _severity: u8, _text: &str) {}

    /// Once at the end of a daemon run (flush files), with the loop's own measurements.
    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Several sinks as one.
#[derive(Default)]
pub struct Sinks<'a>(pub Vec<Box<dyn TickSink + 'a>>);

impl TickSink for Sinks<'_> {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        self.0.iter_mut().try_for_each(|s| s.on_tick(rec))
    }
    fn on_frames(&mut self, t_s: f64, frames: &[Vec<u8>]) -> anyhow::Result<()> {
        self.0.iter_mut().try_for_each(|s| s.on_frames(t_s, frames))
    }
    fn on_sim_text(&mut self, severity: u8, text: &str) {
        self.0
            .iter_mut()
            .for_each(|s| s.on_sim_text(severity, text))
    }
    fn finish(&mut self, stats: &LoopStats) -> anyhow::Result<()> {
        self.0.iter_mut().try_for_each(|s| s.finish(stats))
    }
}

impl<T: TickSink + ?Sized> TickSink for &mut T {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        (**self).on_tick(rec)
    }
    fn on_frames(&mut self, t_s: f64, frames: &[Vec<u8>]) -> anyhow::Result<()> {
        (**self).on_frames(t_s, frames)
    }
    fn on_sim_text(&mut self, severity: u8, text: &str) {
        (**self).on_sim_text(severity, text)
    }
    fn finish(&mut self, stats: &LoopStats) -> anyhow::Result<()> {
        (**self).finish(stats)
    }
}

/// Receives nothing.
pub struct NoSink;

impl TickSink for NoSink {
    fn on_tick(&mut self, _rec: &TickRecord) -> anyhow::Result<()> {
        Ok(())
    }
}
