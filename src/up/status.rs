//! The live status line of `up` and `run`, and the closing error summary.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use crate::daemon::LoopStats;
use crate::metrics::ErrorStats;
use crate::record::{TickRecord, TickSink};

/// The live status line: about once per wall second; one updating line on a TTY, plain
/// lines otherwise. Also the run's error figures for the closing summary.
pub struct StatusLine {
    term: Terminal,
    label: String,
    controller: &'static str,
    err: ErrorStats,
}

/// Where a status line is shown: stdout, about once per wall second (never when quiet), one
/// updating line on a TTY and plain lines otherwise.
struct Terminal {
    tty: bool,
    quiet: bool,
    last: Option<Instant>,
    /// A TTY line is shown without its newline.
    open_line: bool,
}

impl Terminal {
    fn new(quiet: bool) -> Self {
        Self {
            tty: std::io::stdout().is_terminal(),
            quiet,
            last: None,
            open_line: false,
        }
    }

    /// A second has passed since the last line shown (and not quiet): the next one is due,
    /// counted from now.
    fn due(&mut self) -> bool {
        if self.quiet
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return false;
        }
        self.last = Some(Instant::now());
        true
    }

    fn show(&mut self, line: &str) -> std::io::Result<()> {
        let mut out = std::io::stdout().lock();
        if self.tty {
            write!(out, "\r{line}\x1b[K")?;
            self.open_line = true;
        } else {
            writeln!(out, "{line}")?;
        }
        out.flush()
    }

    /// Ends an open TTY line, so that other output starts on a line of its own.
    fn end_line(&mut self) {
        if self.open_line {
            println!();
            self.open_line = false;
        }
    }
}

impl StatusLine {
    /// `label` says the time mode and speed, e.g. `lockstep x1`.
    pub fn new(label: String, controller: &'static str, quiet: bool) -> Self {
        Self {
            term: Terminal::new(quiet),
            label,
            controller,
            err: ErrorStats::default(),
        }
    }

    fn end_line(&mut self) {
        self.term.end_line();
    }
}

impl TickSink for StatusLine {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let err = rec.pos_err_m();
        self.err.push(err);
        let Some(v) = rec.vehicle else {
            return Ok(());
        };
        if !self.term.due() {
            return Ok(());
        }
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
        self.term.show(&line)?;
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

/// What the fleet's status line knows of one vehicle: its last tick.
#[derive(Clone, Debug, Default)]
struct VehicleLine {
    t_s: f64,
    mode: &'static str,
    alt_m: f64,
    err_m: f64,
    airspeed_mps: f64,
    crashed: bool,
    err: ErrorStats,
}

/// The status line of a fleet, compact however many vehicles fly: how many in each mode, the
/// altitude and airspeed spans, the largest position error and which vehicle has it, the
/// crashed count. Each vehicle's sinks hold a [`FleetStatus::member`]; the line is printed
/// about once per wall second, on the last vehicle's tick.
pub struct FleetStatus {
    label: String,
    term: Terminal,
    vehicles: Vec<VehicleLine>,
}

/// One vehicle's end of a [`FleetStatus`].
pub struct FleetStatusMember {
    k: usize,
    shared: std::rc::Rc<std::cell::RefCell<FleetStatus>>,
}

impl FleetStatus {
    /// A status line for `n` vehicles; `label` says the time mode and speed.
    pub fn new(label: String, n: usize, quiet: bool) -> std::rc::Rc<std::cell::RefCell<Self>> {
        std::rc::Rc::new(std::cell::RefCell::new(Self {
            label,
            term: Terminal::new(quiet),
            vehicles: vec![VehicleLine::default(); n],
        }))
    }

    /// Vehicle `k`'s sink.
    pub fn member(shared: &std::rc::Rc<std::cell::RefCell<Self>>, k: usize) -> FleetStatusMember {
        FleetStatusMember {
            k,
            shared: shared.clone(),
        }
    }

    /// The line as it stands, e.g. `[lockstep x1] t=  12.0s 3 vehicles: OFFBOARD 2, AUTO.MISSION
    /// 1 | alt 75-175 m | pos err max 1.20 m (v2) | airspeed 49.8-50.1 m/s`.
    pub fn line(&self) -> String {
        let mut modes: Vec<(&str, usize)> = Vec::new();
        for v in &self.vehicles {
            match modes.iter_mut().find(|(m, _)| *m == v.mode) {
                Some((_, c)) => *c += 1,
                None => modes.push((v.mode, 1)),
            }
        }
        let modes: Vec<String> = modes.iter().map(|(m, c)| format!("{m} {c}")).collect();
        let span = |f: fn(&VehicleLine) -> f64| {
            self.vehicles
                .iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        };
        let (alt_lo, alt_hi) = span(|v| v.alt_m);
        let (v_lo, v_hi) = span(|v| v.airspeed_mps);
        let (worst, err) = self
            .vehicles
            .iter()
            .enumerate()
            .map(|(k, v)| (k + 1, v.err_m))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        let crashed = self.vehicles.iter().filter(|v| v.crashed).count();
        format!(
            "[{}] t={:7.1}s {} vehicles: {} | alt {:.0}-{:.0} m | pos err max {:.2} m (v{}) | airspeed {:.1}-{:.1} m/s{}",
            self.label,
            self.vehicles.last().map_or(0.0, |v| v.t_s),
            self.vehicles.len(),
            modes.join(", "),
            alt_lo,
            alt_hi,
            err,
            worst,
            v_lo,
            v_hi,
            if crashed > 0 {
                format!(" | CRASHED {crashed}")
            } else {
                String::new()
            }
        )
    }

    fn print(&mut self) -> anyhow::Result<()> {
        if !self.term.due() {
            return Ok(());
        }
        let line = self.line();
        self.term.show(&line)?;
        Ok(())
    }

    fn end_line(&mut self) {
        self.term.end_line();
    }
}

impl TickSink for FleetStatusMember {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let mut s = self.shared.borrow_mut();
        let n = s.vehicles.len();
        let err = rec.pos_err_m();
        if let Some(v) = s.vehicles.get_mut(self.k) {
            v.err.push(err);
            v.t_s = rec.t_s;
            v.err_m = err;
            v.crashed = rec.crashed;
            if let Some(t) = rec.vehicle {
                v.mode = if t.report.mode.is_empty() {
                    "OFFBOARD"
                } else {
                    t.report.mode
                };
                v.alt_m = -t.state.body.pos_ned_m.z;
                v.airspeed_mps = t.state.airspeed_mps;
            }
        }
        if self.k + 1 == n {
            s.print()?;
        }
        Ok(())
    }

    fn on_sim_text(&mut self, _severity: u8, text: &str) {
        let mut s = self.shared.borrow_mut();
        s.end_line();
        println!("simulator (vehicle {}): {text}", self.k + 1);
    }

    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        let mut s = self.shared.borrow_mut();
        s.end_line();
        if let Some(v) = s.vehicles.get(self.k).filter(|v| v.err.n > 0) {
            println!(
                "vehicle {}: position error last {:.2} m, RMS over the run {:.2} m, max {:.2} m",
                self.k + 1,
                v.err.last_m,
                v.err.rms_m(),
                v.err.max_m
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fleet_line_counts_modes_and_names_the_worst_vehicle() {
        let s = FleetStatus::new("lockstep x1".into(), 3, true);
        {
            let mut st = s.borrow_mut();
            for (k, (mode, alt, err)) in [
                ("OFFBOARD", 75.0, 0.5),
                ("AUTO.MISSION", 125.0, 2.25),
                ("OFFBOARD", 175.0, 1.0),
            ]
            .into_iter()
            .enumerate()
            {
                st.vehicles[k].mode = mode;
                st.vehicles[k].alt_m = alt;
                st.vehicles[k].err_m = err;
                st.vehicles[k].airspeed_mps = 50.0;
                st.vehicles[k].t_s = 12.0;
            }
        }
        let line = s.borrow().line();
        assert!(
            line.contains("3 vehicles: OFFBOARD 2, AUTO.MISSION 1"),
            "{line}"
        );
        assert!(line.contains("alt 75-175 m"), "{line}");
        assert!(line.contains("pos err max 2.25 m (v2)"), "{line}");
        assert!(!line.contains("CRASHED"), "{line}");
    }
}
