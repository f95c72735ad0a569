//! Period jitter of a bare 250 Hz loop on this machine, with nothing in it: the limit the
//! real-time control loop's jitter is compared with (docs/PERFORMANCE.md, `tools/bench.sh`).
//!
//! Three timers, `--seconds` each: tokio's `interval` (what the daemon's real-time loop used before src/daemon/ticker.rs; its
//! timer works at millisecond granularity, tokio::time::sleep's documentation),
//! `std::thread::sleep` to an absolute deadline on the monotonic clock (a high-resolution
//! nanosleep), and two ways a tokio loop could get the latter: tokio's `sleep_until` to 2 ms
//! before the deadline, then `std::thread::sleep` for the rest (blocking the runtime for up to
//! 2 ms), and a timer thread sleeping to absolute deadlines that wakes the async loop through a
//! `tokio::sync::Notify`. Last, the state trigger's path: datagrams sent on absolute deadlines
//! by one thread, received by a tokio socket (the period between arrivals).
//! Prints one JSON object per timer: |period - nominal| p50, p99, max [us].
//!
//! `cargo run --release --example timer_jitter -- --seconds 5 --rate 250`

use std::time::{Duration, Instant};

fn summary(name: &str, nominal: Duration, ticks: &[Instant]) -> String {
    let mut dev: Vec<f64> = ticks
        .windows(2)
        .map(|w| ((w[1] - w[0]).as_secs_f64() - nominal.as_secs_f64()).abs() * 1e6)
        .collect();
    dev.sort_by(f64::total_cmp);
    let q = |p: f64| dev[((p * dev.len() as f64) as usize).min(dev.len() - 1)];
    format!(
        "{{\"timer\": \"{name}\", \"periods\": {}, \"jitter_p50_us\": {:.1}, \
         \"jitter_p99_us\": {:.1}, \"jitter_max_us\": {:.1}}}",
        dev.len(),
        q(0.5),
        q(0.99),
        dev[dev.len() - 1]
    )
}

fn main() {
    let mut seconds = 5.0_f64;
    let mut rate_hz = 250.0_f64;
    let argv: Vec<String> = std::env::args().skip(1).collect();
    for pair in argv.chunks(2) {
        let val = pair.get(1).map(String::as_str).unwrap_or("");
        match pair[0].as_str() {
            "--seconds" => seconds = val.parse().expect("--seconds <s>"),
            "--rate" => rate_hz = val.parse().expect("--rate <Hz>"),
            other => panic!("unknown argument {other}"),
        }
    }
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let n = (seconds * rate_hz).round().max(2.0) as usize;

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("tokio runtime");
    let ticks = rt.block_on(async {
        let mut interval = tokio::time::interval(period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut ticks = Vec::with_capacity(n);
        for _ in 0..n {
            interval.tick().await;
            ticks.push(Instant::now());
        }
        ticks
    });
    println!("{}", summary("tokio_interval", period, &ticks));

    let ticks = rt.block_on(async {
        let mut ticks = Vec::with_capacity(n);
        let start = Instant::now();
        let coarse = Duration::from_millis(2);
        for k in 1..=n {
            let deadline = start + period * k as u32;
            if let Some(early) = deadline.checked_sub(coarse) {
                tokio::time::sleep_until(early.into()).await;
            }
            if let Some(d) = deadline.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            ticks.push(Instant::now());
        }
        ticks
    });
    println!("{}", summary("tokio_then_thread_sleep", period, &ticks));

    let notify = std::sync::Arc::new(tokio::sync::Notify::new());
    let timer = {
        let notify = notify.clone();
        std::thread::spawn(move || {
            let start = Instant::now();
            for k in 1..=n {
                let deadline = start + period * k as u32;
                if let Some(d) = deadline.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
                notify.notify_one();
            }
        })
    };
    let ticks = rt.block_on(async {
        let mut ticks = Vec::with_capacity(n);
        for _ in 0..n {
            notify.notified().await;
            ticks.push(Instant::now());
        }
        ticks
    });
    timer.join().expect("timer thread");
    println!("{}", summary("timer_thread_notify", period, &ticks));

    let mut ticks = Vec::with_capacity(n);
    let start = Instant::now();
    for k in 1..=n {
        let deadline = start + period * k as u32;
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        ticks.push(Instant::now());
    }
    println!("{}", summary("thread_sleep_absolute", period, &ticks));

    // The path the daemon's state trigger takes (src/daemon/realtime.rs): a sender thread sleeping to
    // absolute deadlines sends a 320 B datagram (the simulator's state), a tokio UDP socket
    // receives it; the period is measured between arrivals. Two wake-ups in series, no work.
    let rx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
    rx.set_nonblocking(true).expect("nonblocking");
    let to = rx.local_addr().expect("addr");
    let sender = std::thread::spawn(move || {
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
        let start = Instant::now();
        for k in 1..=n + 1 {
            let deadline = start + period * k as u32;
            if let Some(d) = deadline.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            let _ = tx.send_to(&[0u8; 320], to);
        }
    });
    let ticks = rt.block_on(async {
        let rx = tokio::net::UdpSocket::from_std(rx).expect("tokio socket");
        let mut buf = [0u8; 2048];
        let mut ticks = Vec::with_capacity(n);
        for _ in 0..n {
            let got = tokio::time::timeout(Duration::from_secs(5), rx.recv(&mut buf)).await;
            if !matches!(got, Ok(Ok(_))) {
                break;
            }
            ticks.push(Instant::now());
        }
        ticks
    });
    sender.join().expect("sender thread");
    println!("{}", summary("udp_paced_stream", period, &ticks));
}
