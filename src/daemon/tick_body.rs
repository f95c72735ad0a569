//! The one tick body that the lockstep loop and both real-time triggers run: each vehicle's
//! state sample -> its controller's step -> the commands to the simulator (one datagram for a
//! fleet) -> each vehicle's tick record -> the link's captured frames (each vehicle's `.tlog`).
//! The loops only decide when a tick runs, on which samples, at which loop-clock time and how
//! its commands are stamped ([`Dispatch`]).
//!
//! Nothing here allocates once warm: the record borrows the sample, the command and the
//! report, the commands go in a vector kept from tick to tick, and the captured frames are
//! handed to the sink as the link's own buffer (a fleet's split into buffers kept likewise).

use std::time::{Duration, Instant};

use ndsc_sim::{ActuatorCommand, SimState};

use super::{ControllerReport, FleetMember, Loop};
use crate::clock::{Clock, MonotonicClock};
use crate::flight::StateSample;
use crate::link::sim_link::frame_system_id;
use crate::link::{SimLink, SimSample};
use crate::record::{LoopTiming, TickRecord, TickSink, VehicleTick};

/// How a tick's commands go out to the simulator.
pub(super) enum Dispatch<'c> {
    /// Lockstep: each command echoes its state's time stamp [us], so the simulator advances
    /// exactly one period per command.
    Echo,
    /// Real time: the commands are stamped with this loop clock when they are sent.
    Stamped(&'c MonotonicClock),
    /// Not sent (lockstep's last tick, at the duration): computed and recorded only.
    Withheld,
}

/// When and on what a tick runs.
pub(super) struct TickAt<'s> {
    /// Loop-clock time of the tick [s].
    pub t_s: f64,
    /// Time since the previous tick [s], the controllers' step.
    pub dt_s: f64,
    /// The state sample each vehicle's tick uses, vehicle by vehicle.
    pub samples: &'s [SimSample],
    /// What started the tick (lockstep: the states' arrival; real time: the state's arrival
    /// or the timer's wake-up), for the tick latency.
    pub started: Instant,
}

impl Loop {
    /// One tick: steps each vehicle's controller on its sample at `at.t_s`, sends the commands
    /// as `dispatch` says, records each vehicle's tick to its sink and hands the sinks the
    /// frames the link captured. The commands, with the stamps they were (or would have been)
    /// sent with, are left in `self.cmds` (lockstep keeps them for retransmits).
    pub(super) async fn tick(
        &mut self,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        at: TickAt<'_>,
        dispatch: Dispatch<'_>,
    ) -> anyhow::Result<()> {
        let TickAt {
            t_s,
            dt_s,
            samples,
            started,
        } = at;
        self.cmds.clear();
        for (m, s) in fleet.iter_mut().zip(samples) {
            let cmd = ActuatorCommand::from(m.ctl.step(t_s, &StateSample::from(&s.state), dt_s));
            self.cmds.push((cmd, s.time_us));
        }
        let sent = match dispatch {
            Dispatch::Echo => Some(true),
            Dispatch::Stamped(clock) => {
                let now_us = clock.now_us();
                self.cmds.iter_mut().for_each(|c| c.1 = now_us);
                Some(false)
            }
            Dispatch::Withheld => None,
        };
        if let Some(lockstep) = sent {
            let r = match self.cmds.as_slice() {
                [(cmd, time_us)] => link.send_actuators(cmd, *time_us, lockstep).await,
                cmds => link.send_fleet_actuators(cmds, lockstep).await,
            };
            if let Err(e) = r {
                tracing::warn!("actuators to the simulator: {e}");
            }
            let latency_s = started.elapsed().as_secs_f64();
            self.stats.tick_latency_s.push(latency_s);
            self.stats.tick_latency_hist.push(latency_s);
            self.stats.commands += self.cmds.len() as u64;
        }
        let now = Instant::now();
        let wall_period_s = self.last_tick_wall.map(|t| (now - t).as_secs_f64());
        if let Some(w) = wall_period_s {
            self.stats.wall_period_s.push(w);
            self.stats.wall_period_hist.push(w);
        }
        self.last_tick_wall = Some(now);
        for (k, (m, s)) in fleet.iter_mut().zip(samples).enumerate() {
            let cmd = self
                .cmds
                .get(k)
                .map_or_else(ActuatorCommand::default, |c| c.0);
            let report = m.ctl.report();
            let rec = Record {
                t_s,
                dt_s,
                state: &s.state,
                cmd: &cmd,
                report: &report,
                received: s.received,
                applied: sent.is_some(),
                now,
                wall_period_s,
            };
            self.record(k, m.sink, rec)?;
        }
        self.stats.ticks += 1;
        self.stats.last_t_s = t_s;
        self.hand_out_frames(fleet, t_s, link.take_captured())
    }

    /// Hands the frames the link captured to the sinks: all to the only vehicle's; in a fleet,
    /// each frame to the vehicle whose system id it carries (others to the first vehicle's).
    pub(super) fn hand_out_frames(
        &mut self,
        fleet: &mut [FleetMember<'_>],
        t_s: f64,
        frames: &[Vec<u8>],
    ) -> anyhow::Result<()> {
        if let [only] = fleet {
            return only.sink.on_frames(t_s, frames);
        }
        if frames.is_empty() {
            return Ok(());
        }
        let n = fleet.len();
        let mut used = vec![0usize; n];
        for f in frames {
            let k = frame_system_id(f)
                .map(|id| usize::from(id).wrapping_sub(1))
                .filter(|k| *k < n)
                .unwrap_or(0);
            let (Some(bufs), Some(u)) = (self.split.get_mut(k), used.get_mut(k)) else {
                continue;
            };
            match bufs.get_mut(*u) {
                Some(b) => {
                    b.clear();
                    b.extend_from_slice(f);
                }
                None => bufs.push(f.clone()),
            }
            *u += 1;
        }
        for ((m, bufs), u) in fleet.iter_mut().zip(&self.split).zip(used) {
            if u > 0 {
                m.sink.on_frames(t_s, bufs.get(..u).unwrap_or_default())?;
            }
        }
        Ok(())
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

    /// Measures vehicle `k`'s tick (state age) and hands its record to `sink`.
    fn record(&mut self, k: usize, sink: &mut dyn TickSink, r: Record<'_>) -> anyhow::Result<()> {
        let age = (r.now - r.received).as_secs_f64();
        self.stats.state_age_s.push(age);
        self.stats.state_age_hist.push(age);
        self.stats.crashed |= r.state.crashed;
        let (state, report) = (r.state, r.report);
        let base = crate::batch::csv::BaseRow {
            t_s: r.t_s,
            pos_ned_m: state.body.pos_ned_m,
            pos_ref_ned_m: report.reference.pos_ned_m,
            vel_ned_mps: state.vel_ned_mps,
            vel_ref_ned_mps: report.reference.vel_ned_mps,
            u_n_ned_mps2: report.u_n_mps2,
        };
        let index = self.vehicle_ticks.get(k).copied().unwrap_or(0);
        if let Some(i) = self.vehicle_ticks.get_mut(k) {
            *i += 1;
        }
        let rec = TickRecord {
            applied: r.applied,
            surfaces_saturated: report.saturated,
            held: report.held,
            crashed: state.crashed,
            vehicle: Some(VehicleTick {
                state,
                cmd: r.cmd,
                report,
            }),
            timing: Some(LoopTiming {
                wall_period_s: r.wall_period_s,
                state_age_s: age,
                mode: self.mode,
            }),
            ..TickRecord::tracking(index, r.t_s, r.dt_s, base)
        };
        sink.on_tick(&rec)
    }
}

/// What one vehicle's tick record is made of.
struct Record<'a> {
    t_s: f64,
    dt_s: f64,
    state: &'a SimState,
    cmd: &'a ActuatorCommand,
    report: &'a ControllerReport,
    received: Instant,
    applied: bool,
    now: Instant,
    wall_period_s: Option<f64>,
}
