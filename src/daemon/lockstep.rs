//! The lockstep loop: one tick per new state from the simulator, on the state's own time
//! stamp ([`SimulatedClock`]), the command echoing it so the simulator advances exactly one
//! period per tick. A lost datagram is recovered by resending the last command after
//! `retransmit` of wall time (the simulator's time check makes that idempotent); a repeated or
//! older state is counted as a duplicate and ignored. A fleet ticks once every vehicle has a
//! new state (the simulator sends them in one datagram) and answers with one datagram of all
//! the commands; the simulator steps every aircraft once it has them all.

use std::future::Future;
use std::time::Instant;

use ndsc_sim::ActuatorCommand;

use super::tick_body::{Dispatch, TickAt};
use super::{FleetMember, Loop, LoopParams, StopReason};
use crate::clock::{Clock, SimulatedClock};
use crate::link::{SimEvent, SimLink, SimSample};

impl Loop {
    /// Runs lockstep until the duration, `shutdown`, a crash of every vehicle or a silent
    /// simulator.
    pub(super) async fn lockstep<F: Future<Output = ()>>(
        &mut self,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        p: &LoopParams,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let n = fleet.len();
        let nominal_dt = 1.0 / p.rate_hz;
        let mut clock = SimulatedClock::default();
        // Per vehicle: the time stamp of the state its last tick used, and the new state
        // waiting for the others' (a fleet ticks on a full set).
        let mut last_time_us: Vec<Option<u64>> = vec![None; n];
        let mut waiting: Vec<Option<SimSample>> = vec![None; n];
        let mut samples: Vec<SimSample> = Vec::with_capacity(n);
        let mut last_cmds: Vec<(ActuatorCommand, u64)> = Vec::with_capacity(n);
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
                    if last_cmds.is_empty() {
                        let _ = link.send_heartbeat().await;
                    } else {
                        self.stats.retransmits += 1;
                        let _ = match last_cmds.as_slice() {
                            [(c, t)] => link.send_actuators(c, *t, true).await,
                            cmds => link.send_fleet_actuators(cmds, true).await,
                        };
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
            for (k, ev) in events {
                let s = match ev {
                    SimEvent::Text(sev, text) => {
                        if let Some(m) = fleet.get_mut(k) {
                            m.sink.on_sim_text(sev, &text);
                        }
                        continue;
                    }
                    SimEvent::State(s) => s,
                };
                let (Some(last), Some(w)) = (last_time_us.get(k), waiting.get_mut(k)) else {
                    continue;
                };
                if last.is_some_and(|t| s.time_us <= t) {
                    self.stats.duplicates += 1;
                    continue;
                }
                *w = Some(s);
                if waiting.iter().any(Option::is_none) {
                    continue;
                }
                samples.clear();
                samples.extend(waiting.iter_mut().filter_map(Option::take));
                let Some(first) = samples.first().copied() else {
                    continue;
                };
                last_heard = Instant::now();
                resend_at = tokio::time::Instant::now() + p.retransmit;
                let prev = last_time_us.first().copied().flatten();
                let dt = prev.map_or(nominal_dt, |t| (first.time_us - t) as f64 * 1e-6);
                if !warned_period && prev.is_some() && (dt - nominal_dt).abs() > 1e-6 {
                    warned_period = true;
                    tracing::warn!(
                        "the simulator steps {:.6} s per command, the loop is set to {:.6} s \
                         (start ndsc-sim with --control-rate-hz {}); using the simulator's",
                        dt,
                        nominal_dt,
                        p.rate_hz
                    );
                }
                clock.advance_to(first.state.time_s);
                let t = clock.now_s();
                let done = p.duration_s.is_some_and(|d| t >= d - 1e-9);
                let at = TickAt {
                    t_s: t,
                    dt_s: dt,
                    samples: &samples,
                    started: first.received,
                };
                let dispatch = if done {
                    Dispatch::Withheld
                } else {
                    Dispatch::Echo
                };
                self.tick(link, fleet, at, dispatch).await?;
                for (l, s) in last_time_us.iter_mut().zip(&samples) {
                    *l = Some(s.time_us);
                }
                last_cmds.clear();
                last_cmds.extend_from_slice(&self.cmds);
                if done {
                    return Ok(StopReason::Duration);
                }
                if samples.iter().all(|s| s.state.crashed) {
                    return Ok(StopReason::Crashed);
                }
            }
        }
    }
}
