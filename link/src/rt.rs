//! Real-time helpers for the processes' loop threads (Linux): a precise wait on a socket, a
//! small timer slack, and the SCHED_FIFO policy where the user may set it.
//!
//! Why: a socket's receive timeout (`SO_RCVTIMEO`) is kept in jiffies, so a loop waiting in it
//! wakes on the kernel's tick grid (about a millisecond late); `ppoll` takes a `timespec` and
//! sleeps on a high-resolution timer. Ordinary threads' timers may also fire up to their
//! "timer slack" late (50 us by default, prctl(2)), which is half the 100 us jitter budget of
//! docs/PERFORMANCE.md. SCHED_FIFO threads get no slack and preempt ordinary ones; PX4 runs its
//! Linux work queues under SCHED_FIFO the same way (platforms/posix, `px4_task_spawn_cmd`).
//!
//! Everything here fails soft: an error is returned for the caller to report, and nothing
//! else changes.

use std::io;
use std::os::fd::RawFd;
use std::time::Instant;

/// Waits until `fd` is readable or `deadline` has passed; `Ok(true)` when readable. A signal
/// interrupting the wait returns `Ok(false)` (the caller loops).
pub fn wait_readable_until(fd: RawFd, deadline: Instant) -> io::Result<bool> {
    let d = deadline.saturating_duration_since(Instant::now());
    let ts = libc::timespec {
        tv_sec: d.as_secs() as libc::time_t,
        tv_nsec: d.subsec_nanos() as libc::c_long,
    };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: `pfd` and `ts` are valid for the call; one descriptor; no signal mask.
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if r < 0 {
        let e = io::Error::last_os_error();
        return if e.kind() == io::ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(e)
        };
    }
    Ok(r > 0)
}

/// Sets the calling thread's timer slack [ns] (prctl PR_SET_TIMERSLACK; 0 restores the
/// default). Threads created afterwards inherit it.
pub fn set_timer_slack_ns(ns: u64) -> io::Result<()> {
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument and touches no memory.
    let r = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    if r < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1..=99). Needs CAP_SYS_NICE or an
/// RLIMIT_RTPRIO allowance, else fails with "Operation not permitted" and changes nothing.
/// Threads created afterwards inherit the policy.
pub fn set_fifo_priority(priority: u8) -> io::Result<()> {
    if !(1..=99).contains(&priority) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("SCHED_FIFO priority must be in 1..=99, got {priority}"),
        ));
    }
    let param = libc::sched_param {
        sched_priority: priority as libc::c_int,
    };
    // SAFETY: `param` is valid for the call; pid 0 = the calling thread.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if r < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::UdpSocket;
    use std::os::fd::AsRawFd;
    use std::time::Duration;

    #[test]
    fn wait_times_out_on_a_silent_socket_and_sees_a_datagram() {
        let a = UdpSocket::bind("127.0.0.1:0").unwrap();
        let t0 = Instant::now();
        let deadline = t0 + Duration::from_millis(3);
        assert!(!wait_readable_until(a.as_raw_fd(), deadline).unwrap());
        assert!(Instant::now() >= deadline);
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        b.send_to(b"x", a.local_addr().unwrap()).unwrap();
        // Bounded: a datagram on loopback is readable well within 5 s.
        let far = Instant::now() + Duration::from_secs(5);
        assert!(wait_readable_until(a.as_raw_fd(), far).unwrap());
        // A deadline already past polls once.
        assert!(wait_readable_until(a.as_raw_fd(), t0).unwrap());
    }

    #[test]
    fn fifo_priority_out_of_range_is_refused_before_any_syscall() {
        for p in [0, 100, 255] {
            let e = set_fifo_priority(p).unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{p}");
        }
    }

    #[test]
    fn timer_slack_can_be_set_and_restored() {
        set_timer_slack_ns(1_000).unwrap();
        // SAFETY: PR_GET_TIMERSLACK takes no arguments and returns the slack.
        let got = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
        assert_eq!(got, 1_000);
        set_timer_slack_ns(0).unwrap();
    }
}
