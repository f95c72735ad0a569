//! Ground-link load: a flooding or stalled ground client never blocks or delays the control
//! loop. `ndscd up --speed 2 --duration 40` (lockstep,
//! helix) flies twice, one run after the other: once unloaded, with a ground station that reads
//! everything; once while a second socket floods the GCS link with 10,000 datagrams/s of valid
//! and invalid MAVLink for 10 s of wall time (tools/bench/flood.py's mix, reimplemented here)
//! and the configured ground station (`--gcs-remote`) never reads, so its receive buffer fills.
//! The flooded run must fly the same 40 s, the same flight (lockstep is deterministic and nothing
//! in the flood changes the vehicle), with the loop's wall-clock period p99 near the unloaded
//! one, and the flood must have reached the link (its malformed, kernel-dropped and bad-CRC
//! counters).

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use common::{ndscd, scratch, stdout_lines, Guard, XorShift};
use mavlink::Message;
use ndsc_link::{decode_datagram, mav, DecodeError, Encoder, LinkStats};

/// Flood rate [datagrams/s]: bursts of `BURST` every `BURST_PERIOD` (the load to bear: 10,000
/// messages per second for 10 s).
const BURST: usize = 10;
const BURST_PERIOD: Duration = Duration::from_millis(1);
const FLOOD_FOR: Duration = Duration::from_secs(10);

/// COMMAND_LONG's message id, and a command number the common dialect lacks
/// (tools/bench/flood.py's 31000 is MAV_CMD_WAYPOINT_USER_1 in the crate's common.xml; nothing
/// is assigned between 32000 and 42006; `flood_pool` checks the decoder does not know it).
const COMMAND_LONG: u32 = 76;
const UNKNOWN_COMMAND: u16 = 39000;

fn encode(enc: &mut Encoder, m: mav::MavMessage) -> Vec<u8> {
    let mut out = Vec::new();
    enc.encode(&m, &mut out);
    out
}

fn heartbeat(enc: &mut Encoder) -> Vec<u8> {
    encode(
        enc,
        mav::MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: mav::MavType::MAV_TYPE_GCS,
            autopilot: mav::MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: mav::MavModeFlag::empty(),
            system_status: mav::MavState::MAV_STATE_UNINIT,
            mavlink_version: 3,
        }),
    )
}

/// The four valid MAVLink 2 frames of one cycle: a GCS HEARTBEAT, a PARAM_REQUEST_READ of an
/// unknown name, a COMMAND_LONG of a command outside the dialect (the crate cannot express it:
/// encoded with a known one, then the command field patched and the checksum recomputed), a
/// MISSION_REQUEST_LIST. The daemon answers or ignores them; none changes the vehicle.
fn valid_frames(enc: &mut Encoder) -> [Vec<u8>; 4] {
    let hb = heartbeat(enc);
    let prr = encode(
        enc,
        mav::MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: "NO_SUCH_PARAM".into(),
        }),
    );
    let mut cl = encode(
        enc,
        mav::MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
            command: mav::MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }),
    );
    // MAVLink 2: 10-byte header, then the payload; COMMAND_LONG's command is the u16 after its
    // seven floats (wire order sorts fields by size), at payload offset 28.
    cl[10 + 28..10 + 30].copy_from_slice(&UNKNOWN_COMMAND.to_le_bytes());
    let crc_at = 10 + cl[1] as usize;
    let crc = mavlink::calculate_crc(&cl[1..crc_at], mav::MavMessage::extra_crc(COMMAND_LONG));
    cl[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
    let mrl = encode(
        enc,
        mav::MavMessage::MISSION_REQUEST_LIST(mav::MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
    );
    [hb, prr, cl, mrl]
}

/// The six invalid datagrams of one cycle: random bytes, a bad checksum, a truncated frame, a
/// MAVLink 1 frame of an id outside the dialect, an empty datagram, a frame claiming a longer
/// payload than the datagram holds.
fn invalid_frames(enc: &mut Encoder, rng: &mut XorShift) -> [Vec<u8>; 6] {
    let random: Vec<u8> = (0..1 + rng.next() % 280)
        .map(|_| rng.next() as u8)
        .collect();
    let good = heartbeat(enc);
    let mut bad_crc = good.clone();
    let n = bad_crc.len();
    bad_crc[n - 2] ^= 0xFF;
    let truncated = good[..good.len() / 2].to_vec();
    // (tools/bench/flood.py uses id 250, which is DEBUG_VECT: here the highest id the dialect
    // lacks)
    let unknown = (0..=255u8)
        .rev()
        .find(|&id| mav::MavMessage::default_message_from_id(id as u32).is_none())
        .unwrap();
    let v1_unknown = vec![0xFE, 3, 0, 255, 190, unknown, b'a', b'b', b'c', 0, 0];
    let mut too_long = vec![0xFD, 200];
    too_long.extend_from_slice(&good[2..]);
    [random, bad_crc, truncated, v1_unknown, Vec::new(), too_long]
}

/// 64 cycles of ten datagrams, 4 valid then 6 invalid (tools/bench/flood.py's mix), checked
/// against the link's own decoder so the mix is what it claims to be.
fn flood_pool() -> Vec<Vec<u8>> {
    let mut enc = Encoder::new(254, 190);
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let mut pool = Vec::new();
    for _ in 0..64 {
        pool.extend(valid_frames(&mut enc));
        pool.extend(invalid_frames(&mut enc, &mut rng));
    }
    for (i, d) in pool.iter().enumerate() {
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        let err = decode_datagram(d, &mut frames, &mut st);
        match i % 10 {
            2 => assert_eq!(
                (frames.len(), err),
                (
                    0,
                    Some(DecodeError::BadPayload {
                        msgid: COMMAND_LONG
                    })
                ),
                "the unknown command passes the checksum and fails only to parse"
            ),
            0..=3 => assert_eq!((frames.len(), err), (1, None), "valid datagram {i}"),
            4 => {} // random bytes: whatever they are
            5 => assert!(matches!(err, Some(DecodeError::BadCrc { msgid: 0 })), "{i}"),
            7 => assert_eq!((frames.len(), err, st.unknown), (0, None, 1), "{i}"),
            8 => assert_eq!(err, Some(DecodeError::BadMagic), "{i}"), // empty
            _ => assert_eq!(
                (frames.len(), err),
                (0, Some(DecodeError::Malformed)),
                "{i}"
            ),
        }
    }
    pool
}

/// What the flooder did.
#[derive(Debug, Default)]
struct FloodReport {
    sent: u64,
    send_errors: u64,
    replies: u64,
    wall: Duration,
}

/// Sends the pool round-robin to `to`: `BURST` datagrams per `BURST_PERIOD` on an absolute
/// schedule (a late burst is caught up), for exactly `FLOOD_FOR` of wall time; drains replies
/// without waiting.
fn flood(to: SocketAddr, pool: Vec<Vec<u8>>) -> FloodReport {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_nonblocking(true).unwrap();
    let mut r = FloodReport::default();
    let mut buf = vec![0u8; 65536];
    let start = Instant::now();
    let end = start + FLOOD_FOR;
    let mut next = start;
    let mut k = 0usize;
    loop {
        let now = Instant::now();
        if now >= end {
            break;
        }
        if now < next {
            thread::sleep(next - now);
        }
        next += BURST_PERIOD;
        for _ in 0..BURST {
            match sock.send_to(&pool[k % pool.len()], to) {
                Ok(_) => r.sent += 1,
                Err(_) => r.send_errors += 1,
            }
            k += 1;
        }
        while sock.recv_from(&mut buf).is_ok() {
            r.replies += 1;
        }
    }
    r.wall = start.elapsed();
    r
}

/// The figures of one `ndscd up` run, from its closing lines.
#[derive(Debug)]
struct Run {
    /// `position error: last X m, RMS over the run Y m, max Z m`: X, Y, Z as printed.
    pos_err: (String, String, String),
    ticks: u64,
    t_s: String,
    /// Wall-clock period between ticks [ms]: mean, p50, p99, max.
    period_mean_ms: f64,
    period_p50_ms: f64,
    period_p99_ms: f64,
    period_max_ms: f64,
    /// The GCS link's counters (the `gcs link: ...` segment).
    gcs_rx_dgrams: u64,
    gcs_malformed: u64,
    /// Unframed datagrams the socket filter had the kernel drop (Linux).
    gcs_kernel_drop: u64,
    gcs_bad_crc: u64,
    gcs_inbound_dropped: u64,
    lines: String,
}

/// The value after `key=` in `s` (up to a space), without a trailing `ms` or `s`.
fn field<'a>(s: &'a str, key: &str) -> &'a str {
    let pat = format!("{key}=");
    let i = s.find(&pat).unwrap_or_else(|| panic!("no {key}= in {s}"));
    let v = s[i + pat.len()..].split_whitespace().next().unwrap();
    v.trim_end_matches("ms").trim_end_matches('s')
}

fn num<T: std::str::FromStr>(s: &str, key: &str) -> T
where
    T::Err: std::fmt::Debug,
{
    field(s, key)
        .parse()
        .unwrap_or_else(|e| panic!("{key}: {e:?} in {s}"))
}

/// The socket's kernel drop counter (/proc/net/udp's last column) for a 127.0.0.1 port: the
/// datagrams thrown away because its receive buffer was full.
#[cfg(target_os = "linux")]
fn udp_drops(port: u16) -> Option<u64> {
    let table = std::fs::read_to_string("/proc/net/udp").ok()?;
    let local = format!("0100007F:{port:04X}");
    table
        .lines()
        .skip(1)
        .find(|l| l.split_whitespace().nth(1) == Some(local.as_str()))
        .and_then(|l| l.split_whitespace().last()?.parse().ok())
}

/// One `ndscd up --speed 2 --duration 40` flight. `loaded`: the flood starts when the address
/// line appears and the ground station never reads; otherwise it reads everything.
fn fly(name: &str, loaded: bool) -> (Run, Option<FloodReport>, Option<u64>) {
    let gs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap(); // an API remote nobody reads
    let dir = scratch(&format!("gcs-load-{name}"));
    let mut child = ndscd()
        .args(["up", "--speed", "2", "--duration", "40", "--quiet"])
        .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
        .arg("--gcs-remote")
        .arg(gs.local_addr().unwrap().to_string())
        .arg("--api-remote")
        .arg(api.local_addr().unwrap().to_string())
        .arg("--state-dir")
        .arg(dir.join("state"))
        .arg("--log-dir")
        .arg(dir.join("logs"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let lines = stdout_lines(&mut child);
    let mut guard = Guard(child);
    let start = Instant::now();
    let deadline = start + Duration::from_secs(60);
    let wait = || deadline.saturating_duration_since(Instant::now());
    let mut out = Vec::new();
    let to: SocketAddr = loop {
        let l = lines.recv_timeout(wait()).expect("address line");
        out.push(l.clone());
        if let Some(i) = l.find("ndscd gcs ") {
            break l[i..].split_whitespace().nth(2).unwrap().parse().unwrap();
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let worker = if loaded {
        let pool = flood_pool();
        Err(thread::spawn(move || flood(to, pool)))
    } else {
        let sock = gs.try_clone().unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let stop = stop.clone();
        Ok(thread::spawn(move || {
            let mut buf = vec![0u8; 65536];
            while !stop.load(Ordering::Relaxed) {
                let _ = sock.recv_from(&mut buf);
            }
        }))
    };
    // The rest of stdout, to its end (the daemon exits at the duration).
    while let Ok(l) = lines.recv_timeout(wait()) {
        out.push(l);
    }
    assert!(Instant::now() < deadline, "the run did not end within 60 s");
    let status = guard.0.wait().unwrap();
    let wall = start.elapsed();
    stop.store(true, Ordering::Relaxed);
    let flood = match worker {
        Err(f) => Some(f.join().unwrap()),
        Ok(d) => {
            d.join().unwrap();
            None
        }
    };
    #[cfg(target_os = "linux")]
    let drops = udp_drops(gs.local_addr().unwrap().port());
    #[cfg(not(target_os = "linux"))]
    let drops = None;
    let all = out.join("\n");
    assert!(status.success(), "{status:?}\n{all}");
    eprintln!("{name}: {wall:?} wall\n{all}");
    let find = |prefix: &str| {
        out.iter()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no '{prefix}' line in\n{all}"))
            .clone()
    };
    let pe = find("position error: ");
    let pos_err = {
        let w: Vec<&str> = pe.split_whitespace().collect();
        // position error: last X m, RMS over the run Y m, max Z m
        assert_eq!((w[2], w[5], w[11]), ("last", "RMS", "max"), "{pe}");
        (w[3].to_string(), w[9].to_string(), w[12].to_string())
    };
    let stopped = find("stopped (Duration): ");
    // the period's own figures sit between "period " and " state age"
    let period = &stopped[stopped.find(" period ").unwrap()..stopped.find(" state age").unwrap()];
    let gcs = find("gcs link: ");
    let gcs_link = &gcs[..gcs.find(" | api link").unwrap()];
    let run = Run {
        pos_err,
        ticks: num(&stopped, "ticks"),
        t_s: field(&stopped, "t").to_string(),
        period_mean_ms: num(period, "mean"),
        period_p50_ms: num(period, "p50"),
        period_p99_ms: num(period, "p99"),
        period_max_ms: num(period, "max"),
        gcs_rx_dgrams: num(gcs_link, "dgrams"),
        gcs_malformed: num(gcs_link, "malformed"),
        gcs_kernel_drop: num(gcs_link, "kernel_drop"),
        gcs_bad_crc: num(gcs_link, "bad_crc"),
        gcs_inbound_dropped: num(&gcs, "in"),
        lines: all,
    };
    let _ = std::fs::remove_dir_all(&dir);
    (run, flood, drops)
}

#[test]
fn a_flooding_and_a_stalled_ground_client_do_not_change_the_flight_or_delay_the_loop() {
    let (calm, _, _) = fly("calm", false);
    let (loaded, flood, drops) = fly("flood", true);
    let flood = flood.unwrap();
    eprintln!(
        "calm: {} ticks, pos err last/RMS/max {:?} m, period mean {:.3} p50 {:.3} p99 {:.3} max {:.3} ms\n\
         flood: {} ticks, pos err last/RMS/max {:?} m, period mean {:.3} p50 {:.3} p99 {:.3} max {:.3} ms; \
         gcs rx dgrams {} malformed {} kernel_drop {} bad_crc {} inbound dropped {}; flooder {flood:?}; stalled client's kernel drops {drops:?}",
        calm.ticks, calm.pos_err, calm.period_mean_ms, calm.period_p50_ms, calm.period_p99_ms, calm.period_max_ms,
        loaded.ticks, loaded.pos_err, loaded.period_mean_ms, loaded.period_p50_ms, loaded.period_p99_ms, loaded.period_max_ms,
        loaded.gcs_rx_dgrams, loaded.gcs_malformed, loaded.gcs_kernel_drop, loaded.gcs_bad_crc, loaded.gcs_inbound_dropped,
    );

    // The flood happened at its rate: 10 s at 10,000/s, less what a late thread could not catch
    // up at the very end (the schedule is absolute, so at most a few bursts).
    assert!(flood.wall >= FLOOD_FOR, "{flood:?}");
    assert!(flood.sent >= 99_000, "{flood:?}");
    // ... and reached the link: its invalid datagrams were counted there, its valid ones answered.
    // Unframed datagrams: dropped by the kernel's socket filter on Linux, by the decoder elsewhere.
    if cfg!(target_os = "linux") {
        assert!(loaded.gcs_kernel_drop > 0, "{}", loaded.lines);
    } else {
        assert!(loaded.gcs_malformed > 0, "{}", loaded.lines);
    }
    assert!(loaded.gcs_bad_crc > 0, "{}", loaded.lines);
    assert!(loaded.gcs_rx_dgrams > 0, "{}", loaded.lines);
    assert!(flood.replies > 0, "{flood:?}");
    assert_eq!(calm.gcs_malformed, 0, "{}", calm.lines);
    assert_eq!(calm.gcs_kernel_drop, 0, "{}", calm.lines);
    // The stalled client really was stalled: the kernel dropped datagrams for its full buffer.
    if cfg!(target_os = "linux") {
        assert!(drops.unwrap_or(0) > 0, "stalled client's drops: {drops:?}");
    }

    // The whole 40 s flown: 250 Hz from t = 0 to 40 s, both ends included.
    assert_eq!(calm.ticks, 10_001, "{}", calm.lines);
    assert_eq!((loaded.ticks, &loaded.t_s), (calm.ticks, &calm.t_s));
    // The same flight. Lockstep makes the flight a function of the simulated time only, and no
    // flood message changes the vehicle (a GCS heartbeat, reads, an unsupported command), so
    // the error figures must be identical: margin zero at the printed 2 decimals (0.01 m).
    assert_eq!(loaded.pos_err, calm.pos_err, "{}", loaded.lines);

    // Loop timing. The loop and the ground links share one thread, so parsing 10,000
    // datagrams/s costs the loop some microseconds per tick; "never delays" means no tick
    // waits behind the flood's backlog or a stalled peer. The bound is generous because the
    // 2 cores are shared with other builds and tests (an unloaded run here has shown a 72 ms
    // max period), and meaningful because the flood covers half of the run's 20 s of wall
    // time: the run's p99 passes max(3 x unloaded p99, unloaded p99 + 2 ms), about 6.8 ms for
    // the usual 2.2-2.3 ms, only if more than 2 % of the ticks during the flood come over
    // 4.5 ms late. (Measured: the flooded p99 equals the unloaded one to its histogram bucket.)
    let bound = (3.0 * calm.period_p99_ms).max(calm.period_p99_ms + 2.0);
    assert!(
        loaded.period_p99_ms <= bound,
        "period p99 {} ms under flood, unloaded {} ms, bound {bound} ms",
        loaded.period_p99_ms,
        calm.period_p99_ms
    );
    // Paced at x2 (2 ms per tick): the flooded run kept its wall schedule, losing at most
    // 0.5 s over its 10,000 periods compared with the unloaded run.
    assert!(
        loaded.period_mean_ms <= calm.period_mean_ms + 0.05,
        "mean period {} ms under flood, unloaded {} ms",
        loaded.period_mean_ms,
        calm.period_mean_ms
    );
}
