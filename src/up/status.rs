//! The live status line of `up` and `run`, and the closing error summary.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use crate::daemon::LoopStats;
use crate::metrics::ErrorStats;
use crate::record::{TickRecord, TickSink};

/// The live status line: about once per wall second; one updating line on a TTY, plain
/// lines otherwise. Also the run's error figures for the closing summary.
pub struct StatusLine {
    tty: bool,
    quiet: bool,
    last: Option<Instant>,
    label: String,
    controller: &'static str,
    open_line: bool,
    err: ErrorStats,
}

impl StatusLine {
    /// `label` says the time mode and speed, e.g. `lockstep x1`.
    pub fn new(label: String, controller: &'static str, quiet: bool) -> Self {
        Self {
            tty: std::io::stdout().is_terminal(),
            quiet,
            last: None,
            label,
            controller,
            open_line: false,
            err: ErrorStats::default(),
        }
    }

    fn end_line(&mut self) {
        if self.open_line {
            println!();
            self.open_line = false;
        }
    }
}

impl TickSink for StatusLine {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let err = rec.pos_err_m();
        self.err.push(err);
        let Some(v) = rec.vehicle else {
            return Ok(());
        };
        if self.quiet
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return Ok(());
        }
        self.last = Some(Instant::now());
        let line = format!(
            "[{}] t={:7.1}s {}{}{} ({}) alt={:6.1} m pos err={:7.2} m airspeed={:5.1} m/s{}",
            self.label,
            rec.t_s,
            if v.report.mode.is_empty() {
                "OFFBOARD"
            } else {
                v.report.mode
            },
            if v.report.landed.is_empty() { "" } else { " " },
            v.report.landed,
            self.controller,
            -v.state.body.pos_ned_m.z,
            err,
            v.state.airspeed_mps,
            if rec.crashed { " CRASHED" } else { "" }
        );
        let mut out = std::io::stdout().lock();
        if self.tty {
            write!(out, "\r{line}\x1b[K")?;
            self.open_line = true;
        } else {
            writeln!(out, "{line}")?;
        }
        out.flush()?;
        Ok(())
    }

    fn on_sim_text(&mut self, _severity: u8, text: &str) {
        self.end_line();
        println!("simulator: {text}");
    }

    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        self.end_line();
        if self.err.n > 0 {
            println!(
                "position error: last {:.2} m, RMS over the run {:.2} m, max {:.2} m",
                self.err.last_m,
                self.err.rms_m(),
                self.err.max_m
            );
        }
        Ok(())
    }
}
