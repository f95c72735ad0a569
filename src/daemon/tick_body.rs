//! The one tick body that the lockstep loop and both real-time triggers run: the state sample
//! -> the controller's step -> the command to the simulator -> the tick's record -> the link's
//! captured frames (the `.tlog`). The loops only decide when a tick runs, on which sample, at
//! which loop-clock time and how its command is stamped ([`Dispatch`]).
//!
//! Nothing here allocates: the record borrows the sample, the command and the report, and the
//! captured frames are handed to the sink as the link's own buffer.

use std::time::{Duration, Instant};

use ndsc_sim::{ActuatorCommand, SimState};

use super::{Controller, ControllerReport, Loop};
use crate::clock::{Clock, MonotonicClock};
use crate::flight::StateSample;
use crate::link::{SimLink, SimSample};
use crate::record::{LoopTiming, TickRecord, TickSink, VehicleTick};

/// How a tick's command goes out to the simulator.
pub(super) enum Dispatch<'c> {
    /// Lockstep: the command echoes the state's time stamp [us], so the simulator advances
    /// exactly one period per command.
    Echo(u64),
    /// Real time: the command is stamped with this loop clock when it is sent.
    Stamped(&'c MonotonicClock),
    /// Not sent (lockstep's last tick, at the duration): computed and recorded only.
    Withheld,
}

/// When and on what a tick runs.
pub(super) struct TickAt<'s> {
    /// Loop-clock time of the tick [s].
    pub t_s: f64,
    /// Time since the previous tick [s], the controller's step.
    pub dt_s: f64,
    /// The state sample the tick uses.
    pub sample: &'s SimSample,
    /// What started the tick (lockstep: the state's arrival; real time: the state's arrival or
    /// the timer's wake-up), for the tick latency.
    pub started: Instant,
}

impl Loop {
    /// One tick: steps `ctl` on `at.sample` at `at.t_s`, sends the command as `dispatch` says,
    /// records the tick to `sink` and hands it the frames the link captured. Returns the
    /// command (lockstep keeps it for retransmits).
    pub(super) async fn tick(
        &mut self,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        sink: &mut dyn TickSink,
        at: TickAt<'_>,
        dispatch: Dispatch<'_>,
    ) -> anyhow::Result<ActuatorCommand> {
        let TickAt {
            t_s,
            dt_s,
            sample,
            started,
        } = at;
        let cmd = ActuatorCommand::from(ctl.step(t_s, &StateSample::from(&sample.state), dt_s));
        let sent = match dispatch {
            Dispatch::Echo(time_us) => Some((time_us, true)),
            Dispatch::Stamped(clock) => Some((clock.now_us(), false)),
            Dispatch::Withheld => None,
        };
        if let Some((time_us, lockstep)) = sent {
            if let Err(e) = link.send_actuators(&cmd, time_us, lockstep).await {
                tracing::warn!("actuators to the simulator: {e}");
            }
            let latency_s = started.elapsed().as_secs_f64();
            self.stats.tick_latency_s.push(latency_s);
            self.stats.tick_latency_hist.push(latency_s);
            self.stats.commands += 1;
        }
        let report = ctl.report();
        self.record(
            sink,
            t_s,
            dt_s,
            &sample.state,
            &cmd,
            &report,
            sample.received,
            sent.is_some(),
        )?;
        sink.on_frames(t_s, link.take_captured())?;
        Ok(cmd)
    }

    /// Sends the simulator a heartbeat when the last one is a second old.
    pub(super) async fn heartbeat(&mut self, link: &mut SimLink) {
        if self.last_hb.elapsed() >= Duration::from_secs(1) {
            self.last_hb = Instant::now();
            if let Err(e) = link.send_heartbeat().await {
                tracing::warn!("heartbeat to the simulator: {e}");
            }
        }
    }

    /// Measures the tick (wall period, state age) and hands its record to `sink`.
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
}
