//! The lockstep loop: one tick per new state from the simulator, on the state's own time
//! stamp ([`SimulatedClock`]), the command echoing it so the simulator advances exactly one
//! period per tick. A lost datagram is recovered by resending the last command after
//! `retransmit` of wall time (the simulator's time check makes that idempotent); a repeated or
//! older state is counted as a duplicate and ignored.

use std::future::Future;
use std::time::Instant;

use ndsc_sim::ActuatorCommand;

use super::tick_body::{Dispatch, TickAt};
use super::{Controller, Loop, LoopParams, StopReason};
use crate::clock::{Clock, SimulatedClock};
use crate::link::{SimEvent, SimLink};
use crate::record::TickSink;

impl Loop {
    /// Runs lockstep until the duration, `shutdown`, a crash or a silent simulator.
    pub(super) async fn lockstep<F: Future<Output = ()>>(
        &mut self,
        link: &mut SimLink,
        ctl: &mut dyn Controller,
        p: &LoopParams,
        sink: &mut dyn TickSink,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let nominal_dt = 1.0 / p.rate_hz;
        let mut clock = SimulatedClock::default();
        let mut last_time_us: Option<u64> = None;
        let mut last_cmd: Option<(ActuatorCommand, u64)> = None;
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
                    match last_cmd {
                        Some((c, t)) => {
                            self.stats.retransmits += 1;
                            let _ = link.send_actuators(&c, t, true).await;
                        }
                        None => {
                            let _ = link.send_heartbeat().await;
                        }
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
            for ev in events {
                let s = match ev {
                    SimEvent::Text(sev, text) => {
                        sink.on_sim_text(sev, &text);
                        continue;
                    }
                    SimEvent::State(s) => s,
                };
                if last_time_us.is_some_and(|t| s.time_us <= t) {
                    self.stats.duplicates += 1;
                    continue;
                }
                last_heard = Instant::now();
                resend_at = tokio::time::Instant::now() + p.retransmit;
                let dt = last_time_us.map_or(nominal_dt, |t| (s.time_us - t) as f64 * 1e-6);
                if !warned_period && last_time_us.is_some() && (dt - nominal_dt).abs() > 1e-6 {
                    warned_period = true;
                    tracing::warn!(
                        "the simulator steps {:.6} s per command, the loop is set to {:.6} s \
                         (start ndsc-sim with --control-rate-hz {}); using the simulator's",
                        dt,
                        nominal_dt,
                        p.rate_hz
                    );
                }
                clock.advance_to(s.state.time_s);
                let t = clock.now_s();
                let done = p.duration_s.is_some_and(|d| t >= d - 1e-9);
                let at = TickAt {
                    t_s: t,
                    dt_s: dt,
                    sample: &s,
                    started: s.received,
                };
                let dispatch = if done {
                    Dispatch::Withheld
                } else {
                    Dispatch::Echo(s.time_us)
                };
                let cmd = self.tick(link, ctl, sink, at, dispatch).await?;
                last_time_us = Some(s.time_us);
                last_cmd = Some((cmd, s.time_us));
                if done {
                    return Ok(StopReason::Duration);
                }
                if s.state.crashed {
                    return Ok(StopReason::Crashed);
                }
            }
        }
    }
}
