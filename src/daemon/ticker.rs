//! The real-time loop's tick source: a dedicated thread sleeping to absolute deadlines on the
//! monotonic clock (`std::thread::sleep`, a high-resolution nanosleep) wakes the async loop
//! through a [`tokio::sync::Notify`] [`LEAD`] before each deadline; the loop then sleeps the
//! rest of the way itself, so the tick does not carry the cross-thread wake-up's latency.
//!
//! Why not tokio's `interval`: its timer has millisecond granularity (tokio::time::sleep's
//! documentation), which alone gives a period jitter p99 near 1 ms at 250 Hz
//! (docs/PERFORMANCE.md, `examples/timer_jitter.rs`). Why not "tokio sleep to 2 ms before the
//! deadline, then a blocking sleep": the daemon's runtime is current-thread (src/up.rs), so that
//! blocking wait would stall the ground links' task and the simulator link for up to 2 ms of
//! every period (and `block_in_place` panics on that flavour). Here the runtime is blocked for
//! at most [`LEAD`] per tick, and the loop keeps polling its other `select!` branches until then.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::Notify;

/// How long before each deadline the timer thread wakes the loop, which then sleeps (blocking,
/// on its own thread) the rest of the way to the deadline. The cross-thread wake-up is where
/// the tail of the jitter comes from on this machine; the loop's own short nanosleep is precise.
/// The runtime is blocked for at most this long per tick (7.5 % of a 4 ms period).
pub const LEAD: Duration = Duration::from_micros(300);

/// Ticks at a fixed period on absolute deadlines `start + k * period`. Missed ticks are
/// skipped (like `MissedTickBehavior::Skip`): a late loop finds at most one pending tick.
pub struct PreciseTicker {
    notify: Arc<Notify>,
    /// The deadline of the latest notification [ns since `start`].
    deadline_ns: Arc<AtomicU64>,
    start: Instant,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl PreciseTicker {
    /// Starts the timer thread. The first tick is immediate (as tokio's `interval`), the next
    /// at `start + period`.
    pub fn start(period: Duration) -> std::io::Result<Self> {
        assert!(!period.is_zero(), "tick period must be positive");
        let notify = Arc::new(Notify::new());
        let stop = Arc::new(AtomicBool::new(false));
        let deadline_ns = Arc::new(AtomicU64::new(0));
        let start = Instant::now();
        let thread = {
            let (notify, stop, dl) = (notify.clone(), stop.clone(), deadline_ns.clone());
            std::thread::Builder::new()
                .name("ndscd-tick".into())
                .spawn(move || run(start, period, &notify, &dl, &stop))?
        };
        Ok(Self {
            notify,
            deadline_ns,
            start,
            stop,
            thread: Some(thread),
        })
    }

    /// Waits for the next tick (cancel-safe: a tick that fires while the caller is elsewhere
    /// is kept as one pending permit). Once woken, blocks for at most [`LEAD`] to the exact
    /// deadline; a late wake-up (a stale permit) returns at once.
    pub async fn tick(&self) {
        self.notify.notified().await;
        let deadline = self.start + Duration::from_nanos(self.deadline_ns.load(Ordering::Acquire));
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            if d <= LEAD {
                std::thread::sleep(d);
            }
        }
    }
}

/// The timer thread: sleep to [`LEAD`] before each absolute deadline, publish the deadline,
/// notify; skip deadlines already past.
fn run(
    start: Instant,
    period: Duration,
    notify: &Notify,
    deadline_ns: &AtomicU64,
    stop: &AtomicBool,
) {
    let period_ns = period.as_nanos();
    let mut k: u128 = 0;
    while !stop.load(Ordering::Relaxed) {
        let offset = Duration::from_nanos((k * period_ns) as u64);
        let wake = start + offset.saturating_sub(LEAD);
        if let Some(d) = wake.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        if stop.load(Ordering::Relaxed) {
            break;
        }
        deadline_ns.store(offset.as_nanos() as u64, Ordering::Release);
        notify.notify_one();
        // Next deadline whose wake-up is still ahead (skips the ones an oversleep passed).
        let elapsed = (Instant::now().duration_since(start) + LEAD).as_nanos();
        k = (k + 1).max(elapsed / period_ns + 1);
    }
}

impl Drop for PreciseTicker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            // The thread sees the flag when its current sleep ends: within one period.
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_arrive_at_the_period_and_missed_ones_are_skipped() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let period = Duration::from_millis(5);
            let ticker = PreciseTicker::start(period).unwrap();
            ticker.tick().await; // immediate
                                 // Ten more ticks: at most one was already pending, the other nine fire at distinct
                                 // absolute deadlines after now, a period apart, so they take at least 8 periods.
            let t0 = Instant::now();
            for _ in 0..10 {
                ticker.tick().await;
            }
            assert!(t0.elapsed() >= period * 8, "{:?}", t0.elapsed());
            // Stay away for ~5 periods: one tick is pending afterwards, not five, so three
            // ticks need two fresh deadlines, i.e. more than one period.
            std::thread::sleep(Duration::from_millis(26));
            let t1 = Instant::now();
            for _ in 0..3 {
                ticker.tick().await;
            }
            assert!(t1.elapsed() >= period, "{:?}", t1.elapsed());
        });
    }
}
