//! One clock for the daemon, passed in, never read from the system: every timer reads a [`Clock`].
//!
//! - [`SimulatedClock`]: lockstep and batch; time is what the simulator's state stamps say, so a
//!   run at 10x real time behaves exactly like one at 1x and tests never depend on the
//!   machine's load.
//! - [`MonotonicClock`]: realtime; the monotonic wall clock since the daemon started.
//!
//! The one exception to "one clock" is the heartbeat to ground tools, which also goes out at
//! least once per wall-clock second; that lives in the links, not here.

use std::time::Instant;

/// A time source [s since the start of the run].
pub trait Clock {
    /// Current time [s].
    fn now_s(&self) -> f64;

    /// Current time [us], rounded.
    fn now_us(&self) -> u64 {
        (self.now_s().max(0.0) * 1e6).round() as u64
    }
}

/// Simulated time, advanced by the loop from the simulator's state time stamps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimulatedClock {
    t_s: f64,
}

impl SimulatedClock {
    /// A clock at `t_s` [s].
    pub fn at(t_s: f64) -> Self {
        Self { t_s }
    }

    /// Moves the clock to `t_s` [s]; time never runs backwards (an older `t_s` is ignored and
    /// `false` returned).
    pub fn advance_to(&mut self, t_s: f64) -> bool {
        if t_s.is_finite() && t_s >= self.t_s {
            self.t_s = t_s;
            true
        } else {
            false
        }
    }
}

impl Clock for SimulatedClock {
    fn now_s(&self) -> f64 {
        self.t_s
    }
}

/// The monotonic wall clock since construction.
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock {
    start: Instant,
}

impl MonotonicClock {
    /// A clock starting now at 0 s.
    pub fn start() -> Self {
        Self {
            start: Instant::now(),
        }
    }

    /// The instant the clock reads 0 s.
    pub fn origin(&self) -> Instant {
        self.start
    }
}

impl Clock for MonotonicClock {
    fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_clock_never_runs_backwards() {
        let mut c = SimulatedClock::default();
        assert!(c.advance_to(0.004));
        assert!(!c.advance_to(0.002));
        assert!(!c.advance_to(f64::NAN));
        assert_eq!(c.now_s(), 0.004);
        assert_eq!(c.now_us(), 4000);
    }

    #[test]
    fn monotonic_clock_is_monotonic() {
        let c = MonotonicClock::start();
        let a = c.now_s();
        let b = c.now_s();
        assert!(a >= 0.0 && b >= a);
    }
}
