//! What the loop measures about itself over a run ([`LoopStats`]) and its one-line summary.

use crate::metrics::{LogHistogram, Running};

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
