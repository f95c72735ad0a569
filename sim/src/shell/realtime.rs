//! The simulator shell's real-time mode: physics on the wall clock, each state sent the moment
//! physics reaches its time, actuator commands applied from the physics step in which they
//! arrive.
//!
//! The loop waits on the socket with a precise deadline (`ppoll`, `ndsc_link::rt`) for whichever
//! comes first: a command, or the time the next state is due. On a command it first steps the
//! physics up to the arrival (with the old command), then applies it, so a command acts from
//! the step whose interval contains its arrival, as before. It used to wake at every physics
//! step inside the socket's receive timeout, which the kernel keeps in jiffies: the state stream
//! then left on a millisecond grid, a step (1 ms) after its time plus up to a jiffy late, and a
//! daemon ticking on the states' arrival inherited that jitter (docs/PERFORMANCE.md). Now it
//! wakes three times per state period (the daemon's answer; `LEAD` before the state's
//! deadline, then a short sleep and `SPIN` of busy wait to it) instead of at every physics
//! step: 1.8 to 3.8 % of a core at 250 Hz, against 4.3 % before.

use std::collections::VecDeque;
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::mav::MavMessage;
use super::Shell;
use ndsc_link::rt;

/// Most datagrams read per wake-up (a flood cannot hold the physics back).
const MAX_DRAIN: usize = 256;
/// Longest wait without a state due, so housekeeping (heartbeats, stop flag) keeps running.
const MAX_WAIT: Duration = Duration::from_millis(50);
/// How long before a state's deadline the socket wait ends and a plain sleep takes over (as the
/// daemon's timer does, src/daemon/ticker.rs).
const LEAD: Duration = Duration::from_micros(300);
/// The last stretch before a state's deadline is a busy wait: 100 us per 4 ms period, 1.5 % of
/// a core; it took the daemon's jitter p99 from 354-950 to 219-318 us in three paired 20 s
/// runs (docs/PERFORMANCE.md).
const SPIN: Duration = Duration::from_micros(100);

impl Shell {
    pub(super) fn realtime(&mut self, stop: &AtomicBool) -> anyhow::Result<()> {
        let h = wall_step_s(
            self.crafts
                .first()
                .map_or(crate::simulator::DEFAULT_STEP_S, |c| c.sim.physics_step_s()),
            self.state_period_s,
        );
        // Timer slack of 1 us instead of 50 us: the state's deadline is the stream's jitter.
        if let Err(e) = rt::set_timer_slack_ns(1_000) {
            tracing::debug!("timer slack: {e}");
        }
        let wall0 = Instant::now();
        let mut k: u64 = 0;
        // States sampled (at their physics time) and waiting for their send time [s].
        let mut pending: VecDeque<(f64, Vec<MavMessage>)> = VecDeque::new();
        let first = self.sample(self.time_us(0.0));
        pending.push_back((self.latency_s, first));
        let mut next_state_s = self.state_period_s;
        loop {
            if stop.load(Ordering::SeqCst)
                || self.duration_s.is_some_and(|d| k as f64 * h >= d - 1e-9)
            {
                break;
            }
            self.housekeeping();
            // Send what is due, then wait for a command or the next state's time.
            let now_s = k as f64 * h;
            while pending.front().is_some_and(|p| p.0 <= now_s + 1e-9) {
                if let Some((_, msgs)) = pending.pop_front() {
                    self.send_state(&msgs, None);
                }
            }
            let due_s = pending
                .front()
                .map_or(next_state_s, |p| p.0.min(next_state_s));
            let deadline = (wall0 + Duration::from_secs_f64(due_s)).min(Instant::now() + MAX_WAIT);
            // Wait on the socket until LEAD before the deadline, then sleep to SPIN before it
            // and spin the rest: a wake-up from an idle (halted) virtual CPU is where the tail
            // comes from; the short sleep that follows lands while the CPU is still awake, and
            // the spin takes the sleep's own wake-up out of the state's send time.
            let early = deadline.checked_sub(LEAD).unwrap_or(deadline);
            let mut readable = rt::wait_readable_until(self.sock.as_raw_fd(), early)
                .unwrap_or_else(|e| {
                    tracing::debug!("wait: {e}");
                    false
                });
            if !readable {
                let spin_from = deadline.checked_sub(SPIN).unwrap_or(deadline);
                if let Some(d) = spin_from.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
                while Instant::now() < deadline {
                    std::hint::spin_loop();
                }
                readable = true; // a command may have come during the sleep: poll
            }
            // Physics catches up with the wall clock (bounded, then resynchronised), sampling
            // each state when physics reaches its time; commands read now act from here on.
            let target = (wall0.elapsed().as_secs_f64() / h + 1e-9).floor() as u64;
            let mut budget = 200;
            while k < target && budget > 0 {
                self.step_all(h);
                k += 1;
                budget -= 1;
                let t = k as f64 * h;
                if t >= next_state_s - 1e-9 {
                    let msgs = self.sample(self.time_us(t));
                    pending.push_back((t + self.latency_s, msgs));
                    next_state_s += self.state_period_s;
                }
            }
            if k < target {
                k = target; // overloaded: skip ahead rather than run ever later
                next_state_s = next_state_s.max(k as f64 * h);
            }
            if readable {
                self.drain_commands();
            }
        }
        self.steps = k;
        Ok(())
    }

    /// Applies every actuator command waiting on the socket (the newest wins, per aircraft),
    /// without blocking.
    fn drain_commands(&mut self) {
        for _ in 0..MAX_DRAIN {
            match self.sock.recv(Some(Duration::ZERO)) {
                Ok(Some(r)) => {
                    for f in &r.frames {
                        if let MavMessage::HIL_ACTUATOR_CONTROLS(d) = &f.msg {
                            if let Some(k) = self.craft_of(f.header.system_id) {
                                self.take_actuators(k, d);
                            }
                        }
                    }
                }
                Ok(None) => return,
                Err(e) => {
                    // Counted by the socket (e.g. ICMP port unreachable from a peer gone).
                    tracing::debug!("recv: {e}");
                    return;
                }
            }
        }
    }
}

/// The real-time loop's step [s]: the state period split into equal steps of at most the
/// physics step `h_s`, so each state is sampled at its own time. At the defaults (4 ms physics,
/// 250 Hz states) one physics step per state period, the step `ndscd batch` takes per control
/// period; a 1 kHz stream at 4 ms physics steps at 1 ms (every state its own time).
fn wall_step_s(h_s: f64, state_period_s: f64) -> f64 {
    let n = ((state_period_s / h_s) - 1e-9).ceil().max(1.0);
    state_period_s / n
}

#[cfg(test)]
mod tests {
    use super::wall_step_s;

    #[test]
    fn the_wall_step_divides_the_state_period_within_the_physics_step() {
        // (physics step, state period) -> step: the scenario's step where it divides the
        // period, the period itself when shorter, else the period's equal split.
        for (h, p, want) in [
            (4e-3, 4e-3, 4e-3),
            (1e-3, 4e-3, 1e-3),
            (4e-3, 1e-3, 1e-3),
            (4e-3, 10e-3, 10e-3 / 3.0),
            (4e-3, 20e-3, 4e-3),
            (3e-3, 4e-3, 2e-3),
        ] {
            let got = wall_step_s(h, p);
            assert!((got - want).abs() < 1e-15, "h {h} p {p}: {got}");
            assert!(got <= h + 1e-15);
        }
    }
}
