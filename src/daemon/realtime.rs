//! The real-time loop: the monotonic clock, each tick on the latest state. By default
//! (`realtime_trigger = "state"`) a tick starts on a new state's arrival, at most once per
//! period of state time, with a tick on the latest state after 1.5 periods without one (PX4's
//! controllers run on their sensor data the same way); with `"timer"` the ticks come from a
//! timer thread sleeping to absolute deadlines ([`PreciseTicker`]) and a state waits up to a
//! period for its tick. A fleet ticks every vehicle on its latest state (the simulator sends
//! them in one datagram) once each has one, and sends all the commands in one datagram.

use std::future::Future;
use std::time::{Duration, Instant};

use anyhow::Context;

use super::tick_body::{Dispatch, TickAt};
use super::ticker::PreciseTicker;
use super::{FleetMember, Loop, LoopParams, StopReason};
use crate::clock::{Clock, MonotonicClock};
use crate::config::RealtimeTrigger;
use crate::link::{SimEvent, SimLink, SimSample};

impl Loop {
    /// Runs in real time on the configured trigger until the duration, `shutdown`, a crash or
    /// a silent simulator.
    pub(super) async fn realtime<F: Future<Output = ()>>(
        &mut self,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        p: &LoopParams,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let n = fleet.len();
        let mut rt = Realtime {
            clock: MonotonicClock::start(),
            latest: vec![None; n],
            used_time_us: vec![None; n],
            last_t: None,
            samples: Vec::with_capacity(n),
        };
        match p.trigger {
            RealtimeTrigger::State => {
                self.realtime_on_state(&mut rt, link, fleet, p, shutdown)
                    .await
            }
            RealtimeTrigger::Timer => {
                self.realtime_on_timer(&mut rt, link, fleet, p, shutdown)
                    .await
            }
        }
    }

    /// Real time, ticking on each new state: a state at least [`min_state_step_us`] of state
    /// time after the one last used starts a tick at once (a faster stream is decimated to the
    /// loop rate, a slower one sets the pace); after 1.5 periods of wall time without one, a
    /// tick runs on the latest state (counted in `fallback_ticks`, and in `stale_ticks` when it
    /// reuses the state of the tick before) so commands and the silence check go on.
    async fn realtime_on_state<F: Future<Output = ()>>(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        p: &LoopParams,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let period = Duration::from_secs_f64(1.0 / p.rate_hz);
        let min_step_us = min_state_step_us(p.rate_hz);
        let mut last_tick = tokio::time::Instant::now();
        loop {
            // tokio's timer is millisecond-grained (ticker.rs): good enough for a fallback.
            let fallback_at = last_tick + period.mul_f64(1.5);
            let due = tokio::select! {
                biased;
                _ = shutdown.as_mut() => return Ok(StopReason::Shutdown),
                r = link.recv() => self.absorb(rt, r, fleet, min_step_us).await,
                _ = tokio::time::sleep_until(fallback_at) => {
                    self.stats.fallback_ticks += 1;
                    Some(Instant::now())
                }
            };
            if let Some(start) = due {
                last_tick = tokio::time::Instant::now();
                if let Some(reason) = self.realtime_tick(rt, link, fleet, p, start).await? {
                    return Ok(reason);
                }
            }
            self.heartbeat(link).await;
        }
    }

    /// Real time, ticking on the daemon's own clock and sampling the latest state.
    async fn realtime_on_timer<F: Future<Output = ()>>(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        p: &LoopParams,
        shutdown: &mut std::pin::Pin<&mut F>,
    ) -> anyhow::Result<StopReason> {
        let period = Duration::from_secs_f64(1.0 / p.rate_hz);
        // Absolute deadlines from a timer thread, not tokio's millisecond `interval` (ticker.rs).
        let ticker = PreciseTicker::start(period).context("starting the tick thread")?;
        loop {
            tokio::select! {
                biased;
                _ = shutdown.as_mut() => return Ok(StopReason::Shutdown),
                _ = ticker.tick() => {
                    if let Some(reason) = self.realtime_tick(rt, link, fleet, p, Instant::now()).await? {
                        return Ok(reason);
                    }
                }
                r = link.recv() => {
                    self.absorb(rt, r, fleet, 0).await;
                }
            }
            self.heartbeat(link).await;
        }
    }

    /// Takes in what one receive from the simulator produced: a newer state becomes its
    /// vehicle's latest (an older or repeated one is counted as a duplicate), a text goes to
    /// the vehicle's sink. Returns the arrival of a state due a tick on the state trigger: at
    /// least `min_step_us` of state time after the one its vehicle's last tick used.
    async fn absorb(
        &mut self,
        rt: &mut Realtime,
        received: std::io::Result<crate::link::SimEvents>,
        fleet: &mut [FleetMember<'_>],
        min_step_us: u64,
    ) -> Option<Instant> {
        let events = match received {
            Ok(events) => events,
            Err(e) => {
                // Counted by the socket (e.g. ICMP port unreachable before the sim is up).
                tracing::debug!("simulator link: {e}");
                tokio::task::yield_now().await;
                return None;
            }
        };
        let mut due = None;
        for (k, ev) in events {
            match ev {
                SimEvent::State(s) => {
                    let (Some(latest), Some(used)) = (rt.latest.get_mut(k), rt.used_time_us.get(k))
                    else {
                        continue;
                    };
                    if latest.is_some_and(|l| s.time_us <= l.time_us) {
                        self.stats.duplicates += 1;
                        continue;
                    }
                    if used.is_none_or(|u| s.time_us >= u + min_step_us) {
                        due = Some(s.received);
                    }
                    *latest = Some(s);
                }
                SimEvent::Text(sev, text) => {
                    if let Some(m) = fleet.get_mut(k) {
                        m.sink.on_sim_text(sev, &text);
                    }
                }
            }
        }
        due
    }

    /// One real-time tick on the latest states; `start` is what started it (the state's
    /// arrival or the timer's wake-up), for the tick latency. `Some` when the loop must stop.
    async fn realtime_tick(
        &mut self,
        rt: &mut Realtime,
        link: &mut SimLink,
        fleet: &mut [FleetMember<'_>],
        p: &LoopParams,
        start: Instant,
    ) -> anyhow::Result<Option<StopReason>> {
        let t = rt.clock.now_s();
        if p.duration_s.is_some_and(|d| t >= d) {
            return Ok(Some(StopReason::Duration));
        }
        if rt.latest.iter().any(Option::is_none) {
            anyhow::ensure!(
                t < p.sim_timeout.as_secs_f64(),
                "no state from the simulator within {:.1} s",
                t
            );
            let _ = link.send_heartbeat().await;
            return Ok(None);
        }
        rt.samples.clear();
        rt.samples.extend(rt.latest.iter().flatten().copied());
        let Some(oldest) = rt.samples.iter().map(|s| s.received).min() else {
            return Ok(None);
        };
        anyhow::ensure!(
            oldest.elapsed() < p.sim_timeout,
            "the simulator was silent for {:.1} s",
            oldest.elapsed().as_secs_f64()
        );
        if rt.samples.first().map(|s| s.time_us) == rt.used_time_us.first().copied().flatten() {
            self.stats.stale_ticks += 1;
        }
        for (u, s) in rt.used_time_us.iter_mut().zip(&rt.samples) {
            *u = Some(s.time_us);
        }
        let dt = rt.last_t.map_or(1.0 / p.rate_hz, |l| t - l);
        rt.last_t = Some(t);
        let at = TickAt {
            t_s: t,
            dt_s: dt,
            samples: &rt.samples,
            started: start,
        };
        self.tick(link, fleet, at, Dispatch::Stamped(&rt.clock))
            .await?;
        let all_crashed = rt.samples.iter().all(|s| s.state.crashed);
        Ok(all_crashed.then_some(StopReason::Crashed))
    }
}

/// The real-time loop's state between ticks.
struct Realtime {
    clock: MonotonicClock,
    /// The newest state received, vehicle by vehicle.
    latest: Vec<Option<SimSample>>,
    /// The time stamp of the state each vehicle's last tick used [us].
    used_time_us: Vec<Option<u64>>,
    /// The loop-clock time of the last tick [s].
    last_t: Option<f64>,
    /// The tick's samples (reused).
    samples: Vec<SimSample>,
}

/// The least state time [us] between two states that start ticks at `rate_hz`: seven eighths
/// of a period, so a stream at the loop rate ticks on every state (its stamps are whole
/// microseconds, rounded) and one at four times the rate on every fourth.
fn min_state_step_us(rate_hz: f64) -> u64 {
    let period_us = (1e6 / rate_hz).round() as u64;
    period_us - period_us / 8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_at_the_rate_ticks_on_every_state_and_a_faster_one_is_decimated() {
        // Which state times (us) start ticks when every state of a stream at `stream_hz`
        // arrives, as realtime_on_state decides.
        let ticks = |rate_hz: f64, stream_hz: f64, n: u64| {
            let step = min_state_step_us(rate_hz);
            let mut used: Option<u64> = None;
            let mut out = Vec::new();
            for k in 0..n {
                let t = (k as f64 * 1e6 / stream_hz).round() as u64;
                if used.is_none_or(|u| t >= u + step) {
                    used = Some(t);
                    out.push(t);
                }
            }
            out
        };
        assert_eq!(
            ticks(250.0, 250.0, 6),
            vec![0, 4000, 8000, 12000, 16000, 20000]
        );
        assert_eq!(ticks(250.0, 1000.0, 13), vec![0, 4000, 8000, 12000]);
        // 300 Hz: stamps 3333 or 3334 us apart after rounding, still every state; a stream at
        // four times that rate, every fourth.
        assert_eq!(ticks(300.0, 300.0, 7).len(), 7);
        assert_eq!(ticks(300.0, 1200.0, 13).len(), 4);
        // Slower than the rate: the stream sets the pace.
        assert_eq!(ticks(250.0, 200.0, 3), vec![0, 5000, 10000]);
        assert_eq!(min_state_step_us(250.0), 3500);
    }
}
