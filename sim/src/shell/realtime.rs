//! The simulator shell's real-time mode: physics on the wall clock, states sent when due,
//! actuator commands applied at the next physics step.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::mav::MavMessage;
use super::Shell;

impl Shell {
    pub(super) fn realtime(&mut self, stop: &AtomicBool) -> anyhow::Result<()> {
        let h = self.sim.physics_step_s();
        let wall0 = Instant::now();
        let mut k: u64 = 0;
        let mut next_state_s = 0.0;
        let mut pending: VecDeque<(f64, Vec<MavMessage>)> = VecDeque::new();
        loop {
            if stop.load(Ordering::SeqCst)
                || self.duration_s.is_some_and(|d| k as f64 * h >= d - 1e-9)
            {
                break;
            }
            self.housekeeping();
            // Physics catches up with the wall clock (bounded, then resynchronised).
            let target = (wall0.elapsed().as_secs_f64() / h).floor() as u64;
            let mut budget = 200;
            while k < target && budget > 0 {
                let t = k as f64 * h;
                if t >= next_state_s - 1e-9 {
                    let msgs = self.sample(self.time_us(t));
                    pending.push_back((t + self.latency_s, msgs));
                    next_state_s += self.state_period_s;
                }
                let cmd = self.cmd;
                self.sim.step(&cmd, h);
                self.check_crash();
                k += 1;
                budget -= 1;
            }
            if k < target {
                k = target; // overloaded: skip ahead rather than run ever later
            }
            let now_s = k as f64 * h;
            while pending.front().is_some_and(|p| p.0 <= now_s + 1e-9) {
                if let Some((_, msgs)) = pending.pop_front() {
                    self.send_peers(&msgs);
                }
            }
            // Wait for actuators until the next physics tick.
            let next = Duration::from_secs_f64((k + 1) as f64 * h);
            let mut wait = next.saturating_sub(wall0.elapsed());
            loop {
                match self.sock.recv(Some(wait.max(Duration::from_micros(50)))) {
                    Ok(Some(r)) => {
                        for f in &r.frames {
                            if let MavMessage::HIL_ACTUATOR_CONTROLS(d) = &f.msg {
                                self.take_actuators(d);
                            }
                        }
                    }
                    Ok(None) => break,
                    Err(e) => tracing::debug!("recv: {e}"),
                }
                wait = next.saturating_sub(wall0.elapsed());
                if wait.is_zero() {
                    break;
                }
            }
        }
        self.steps = k;
        Ok(())
    }
}
