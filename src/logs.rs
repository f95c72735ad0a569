//! Run logs of the daemon loop: a MAVLink `.tlog` of the simulator link, one of the ground
//! (GCS) link ([`GroundTlog`]) and the controller CSV (the batch CSV's columns,
//! `crate::batch::csv`, plus the loop's own figures).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::batch::csv::CsvWriter;
use crate::daemon::LoopStats;
use crate::record::{TickRecord, TickSink};

/// Columns after the CSV writer's base columns: the issue-4 set under the same names as the
/// batch CSV (angles rad, rates rad/s, airspeed m/s, `ail, ele, rud` the normalised commands,
/// `thr` 0..1, `s_*` the position loop's `s`, `crashed` 0/1, commanded bank and alpha rad, 3-D
/// position error m), then the loop's own figures: wall time since the previous tick and the
/// state's age [ms] (`period_ms` NaN on the first tick). Listed here rather than taken from
/// the batch so that either can grow without breaking the other.
pub const LOOP_CSV_COLUMNS: [&str; 22] = [
    "phi",
    "theta",
    "psi",
    "p",
    "q",
    "r",
    "airspeed",
    "alpha",
    "beta",
    "ail",
    "ele",
    "rud",
    "thr",
    "s_n",
    "s_e",
    "s_d",
    "crashed",
    "bank_cmd",
    "alpha_cmd",
    "err3d",
    "period_ms",
    "state_age_ms",
];

/// pymavlink's `.tlog` format: each frame preceded by its time as a big-endian u64 of
/// microseconds since the Unix epoch (pymavlink `mavutil.mavlogfile`, which reads the 8-byte
/// `>Q` stamp and then one raw frame).
pub struct TlogWriter<W: Write> {
    out: W,
}

impl<W: Write> TlogWriter<W> {
    /// Wraps `out`.
    pub fn new(out: W) -> Self {
        Self { out }
    }

    /// One frame at `t_unix_us` [us since 1970].
    pub fn frame(&mut self, t_unix_us: u64, frame: &[u8]) -> io::Result<()> {
        self.out.write_all(&t_unix_us.to_be_bytes())?;
        self.out.write_all(frame)
    }

    /// Pushes buffered records to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Microseconds since the Unix epoch, now.
pub fn unix_now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Writes every frame of the simulator link to a `.tlog`, stamped with the wall-clock time at
/// the start of the run plus the loop's clock (simulated time in lockstep), so a replay shows
/// the run at its simulated pace.
pub struct TlogSink {
    w: Option<TlogWriter<BufWriter<File>>>,
    origin_us: u64,
    /// Wall time of the last flush: the buffer goes to the file at least every
    /// [`TLOG_FLUSH_PERIOD`], so a killed run loses at most that much of its log.
    last_flush: Instant,
}

/// Longest wall time buffered `.tlog` records wait before they are written to the file.
pub const TLOG_FLUSH_PERIOD: Duration = Duration::from_secs(1);

impl TlogSink {
    /// Creates `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self {
            w: Some(TlogWriter::new(BufWriter::new(File::create(path)?))),
            origin_us: unix_now_us(),
            last_flush: Instant::now(),
        })
    }

    fn flush_if_due(&mut self) -> io::Result<()> {
        if self.last_flush.elapsed() >= TLOG_FLUSH_PERIOD {
            self.last_flush = Instant::now();
            if let Some(w) = self.w.as_mut() {
                w.flush()?;
            }
        }
        Ok(())
    }
}

impl TickSink for TlogSink {
    fn on_tick(&mut self, _rec: &TickRecord) -> anyhow::Result<()> {
        Ok(self.flush_if_due()?)
    }

    fn on_frames(&mut self, t_s: f64, frames: &[Vec<u8>]) -> anyhow::Result<()> {
        if let Some(w) = self.w.as_mut() {
            let t = self.origin_us + (t_s.max(0.0) * 1e6).round() as u64;
            for f in frames {
                w.frame(t, f)?;
            }
        }
        Ok(self.flush_if_due()?)
    }

    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        if let Some(w) = self.w.take() {
            w.finish()?;
        }
        Ok(())
    }
}

/// Every frame of the GCS link, both directions, in the order the link task sent or received
/// them, stamped with the wall clock [us since 1970] when it did (what a ground station's own
/// `.tlog` holds: QGroundControl and MAVProxy stamp their logs on receipt). Stamps never go
/// backwards (a clock step back repeats the last one). Buffered, flushed at least every
/// [`TLOG_FLUSH_PERIOD`] and when dropped; a write error is reported once and ends the log,
/// never the link.
pub struct GroundTlog {
    w: Option<TlogWriter<BufWriter<File>>>,
    last_us: u64,
    last_flush: Instant,
    path: std::path::PathBuf,
}

impl GroundTlog {
    /// Creates `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self {
            w: Some(TlogWriter::new(BufWriter::new(File::create(path)?))),
            last_us: 0,
            last_flush: Instant::now(),
            path: path.to_path_buf(),
        })
    }

    fn failed(&mut self, e: &io::Error) {
        tracing::warn!("ground .tlog {}: {e}; no more records", self.path.display());
        self.w = None;
    }

    /// One raw frame, stamped now.
    pub fn frame(&mut self, frame: &[u8]) {
        let t = unix_now_us().max(self.last_us);
        self.last_us = t;
        if let Some(w) = self.w.as_mut() {
            if let Err(e) = w.frame(t, frame) {
                self.failed(&e);
            }
        }
    }

    /// Writes the buffer to the file when [`TLOG_FLUSH_PERIOD`] has passed since the last time.
    pub fn flush_if_due(&mut self) {
        if self.last_flush.elapsed() >= TLOG_FLUSH_PERIOD {
            self.last_flush = Instant::now();
            if let Some(Err(e)) = self.w.as_mut().map(|w| w.flush()) {
                self.failed(&e);
            }
        }
    }
}

impl Drop for GroundTlog {
    fn drop(&mut self) {
        if let Some(Err(e)) = self.w.as_mut().map(|w| w.flush()) {
            self.failed(&e);
        }
    }
}

/// The controller CSV at a fixed rate of loop ticks (rows need the daemon loop's vehicle and
/// timing figures: a record without them writes no row).
pub struct CsvSink {
    w: Option<CsvWriter<BufWriter<File>>>,
    every: u64,
}

impl CsvSink {
    /// Creates `path`; one row every `round(rate_hz / csv_rate_hz)` ticks (at least every tick).
    pub fn create(path: &Path, rate_hz: f64, csv_rate_hz: f64) -> io::Result<Self> {
        Ok(Self {
            w: Some(CsvWriter::new(
                BufWriter::new(File::create(path)?),
                &LOOP_CSV_COLUMNS,
            )?),
            every: ((rate_hz / csv_rate_hz).round() as u64).max(1),
        })
    }
}

impl TickSink for CsvSink {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        if rec.tick % self.every != 0 {
            return Ok(());
        }
        let (Some(w), Some(v), Some(timing)) = (self.w.as_mut(), rec.vehicle, rec.timing) else {
            return Ok(());
        };
        let s = v.state;
        let (phi, theta, psi) = s.body.q_nb.euler_angles();
        let om = s.body.omega_body_radps;
        let err = rec.pos_err_m();
        let base = rec.base;
        let c = v.cmd;
        let rp = v.report;
        w.row(
            &base,
            &[
                phi,
                theta,
                psi,
                om.x,
                om.y,
                om.z,
                s.airspeed_mps,
                s.alpha_rad,
                s.beta_rad,
                c.roll,
                c.pitch,
                c.yaw,
                c.throttle,
                rp.s_pos.x,
                rp.s_pos.y,
                rp.s_pos.z,
                s.crashed as u8 as f64,
                rp.bank_cmd_rad,
                rp.alpha_cmd_rad,
                err,
                timing.wall_period_s.map_or(f64::NAN, |p| p * 1e3),
                timing.state_age_s * 1e3,
            ],
        )?;
        Ok(())
    }

    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        if let Some(w) = self.w.take() {
            w.finish()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tlog_record_is_big_endian_stamp_then_frame() {
        let mut w = TlogWriter::new(Vec::new());
        w.frame(0x0102_0304_0506_0708, &[0xFD, 1, 2]).unwrap();
        let v = w.finish().unwrap();
        assert_eq!(v, [1, 2, 3, 4, 5, 6, 7, 8, 0xFD, 1, 2]);
    }
}
