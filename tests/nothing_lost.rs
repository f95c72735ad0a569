//! Nothing lost: `ndscd up` killed with SIGKILL at random moments while a ground
//! station drives PARAM_SETs at a high rate over the loopback GCS link, so parameter saves are
//! in flight. After every kill `params.toml` parses completely and holds only values that were
//! sent (the old or the new file, never a torn one), the next run starts from it, and the
//! `.tlog` reads record by record to its end (a partial record only as the last one).

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{ndscd, scratch, stdout_lines, Guard, XorShift};
use ndsc_link::{mav, Encoder};
use ndscd::vehicle::params::persist::parse;

/// Kill rounds.
const ROUNDS: u64 = 6;

/// `ndscd up` at real time with its GCS link on an ephemeral loopback port; returns the guard
/// and the daemon's GCS address.
fn launch(gs: &UdpSocket, api: &UdpSocket, dir: &Path, state: &Path) -> (Guard, SocketAddr) {
    let mut child = ndscd()
        .args(["up", "--speed", "1", "--duration", "120", "--quiet"])
        .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
        .arg("--gcs-remote")
        .arg(gs.local_addr().unwrap().to_string())
        .arg("--api-remote")
        .arg(api.local_addr().unwrap().to_string())
        .arg("--state-dir")
        .arg(state)
        .arg("--log-dir")
        .arg(dir.join("logs"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lines = stdout_lines(&mut child);
    let guard = Guard(child);
    let line = common::address_line(&lines);
    let w: Vec<&str> = line.split_whitespace().collect();
    (guard, w[2].parse().unwrap())
}

fn param_set(enc: &mut Encoder, name: &str, v: f32) -> Vec<u8> {
    let mut out = Vec::new();
    enc.encode(
        &mav::MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
        &mut out,
    );
    out
}

/// The trim airspeed the k-th set sends [m/s] (inside FW_AIRSPD_TRIM's range, all distinct).
fn trim(k: u64) -> f32 {
    40.0 + (k % 2000) as f32 * 0.005
}

/// The maximum airspeed the k-th set sends [m/s] (above every trim, never the default 67).
fn max_speed(k: u64) -> f32 {
    68.0 + (k % 2000) as f32 * 0.005
}

/// Reads a `.tlog` record by record: 8-byte big-endian stamp, then one MAVLink frame. Returns
/// the number of whole records; panics on a malformed record that is not the last.
fn check_tlog(path: &Path) -> usize {
    let b = std::fs::read(path).unwrap();
    let mut i = 0;
    let mut n = 0;
    while i < b.len() {
        let rest = b.len() - i;
        if rest < 8 + 2 {
            break; // a partial record at the end (the kill)
        }
        let f = &b[i + 8..];
        let total = match f[0] {
            0xFD if f.len() >= 3 => 12 + f[1] as usize + if f[2] & 1 != 0 { 13 } else { 0 },
            0xFE => 8 + f[1] as usize,
            _ => panic!("{}: record {n} at byte {i} is no frame", path.display()),
        };
        if f.len() < total {
            break; // the last record was cut by the kill
        }
        i += 8 + total;
        n += 1;
    }
    // only the last record may be partial: anything left is shorter than one record
    assert!(b.len() - i < 8 + 12 + 255 + 13, "{}", path.display());
    n
}

fn tlogs(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "tlog"))
                // the simulator link's logs (the ground link's `.gcs.tlog` is another file)
                .filter(|p| !p.to_string_lossy().ends_with(".gcs.tlog"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn sigkill_during_parameter_saves_leaves_whole_files() {
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        | 1;
    eprintln!("nothing_lost seed {seed}");
    let mut rng = XorShift(seed);
    let dir = scratch("nothing-lost");
    let state = dir.join("state");
    let params = state.join("params.toml");
    let gs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut enc = Encoder::new(255, 190);
    let mut k = 0u64; // sets sent so far
    let mut saved_rounds = 0;
    for round in 0..ROUNDS {
        let (mut guard, to) = launch(&gs, &api, &dir, &state);
        // every set is a new value; a second parameter in the same datagram makes a torn file
        // (one line written, the next not) visible as a missing key
        let run_for = Duration::from_millis(300 + rng.next() % 1200);
        let start = Instant::now();
        while start.elapsed() < run_for {
            let mut d = param_set(&mut enc, "FW_AIRSPD_TRIM", trim(k));
            d.extend(param_set(&mut enc, "FW_AIRSPD_MAX", max_speed(k)));
            let _ = gs.send_to(&d, to);
            k += 1;
            std::thread::sleep(Duration::from_micros(500 + rng.next() % 1500));
        }
        guard.0.kill().unwrap(); // SIGKILL
        let status = guard.0.wait().unwrap();
        assert!(!status.success(), "round {round}: the daemon was killed");
        drop(guard);

        if let Ok(text) = std::fs::read_to_string(&params) {
            let (items, issues) = parse(&text);
            assert!(issues.is_empty(), "round {round}: {issues:?} in\n{text}");
            let get = |n: &str| items.iter().find(|(m, _)| m == n).map(|(_, v)| v.to_bits());
            let t = get("FW_AIRSPD_TRIM").expect("trim saved");
            let max = get("FW_AIRSPD_MAX").expect("max saved with it");
            assert!(
                (0..k).any(|j| trim(j).to_bits() == t),
                "round {round}: FW_AIRSPD_TRIM {} was never sent",
                f32::from_bits(t)
            );
            assert!(
                (0..k).any(|j| max_speed(j).to_bits() == max),
                "round {round}: FW_AIRSPD_MAX {} was never sent",
                f32::from_bits(max)
            );
            saved_rounds += 1;
        }
        for p in tlogs(&dir.join("logs")) {
            check_tlog(&p);
        }
    }
    // the rate and the run times leave every round time to save at least once
    assert!(
        saved_rounds >= ROUNDS - 1,
        "saves in {saved_rounds} of {ROUNDS} rounds"
    );
    let logs = tlogs(&dir.join("logs"));
    // one .tlog per run: a restart within the same second must not truncate the last run's
    assert_eq!(logs.len() as u64, ROUNDS, "a .tlog per run: {logs:?}");
    // the flush period is 1 s: a run of more than a second has records on disk when killed
    let records: usize = logs.iter().map(|p| check_tlog(p)).sum();
    eprintln!(
        "nothing_lost: {ROUNDS} SIGKILL rounds, {} sets sent, params.toml whole after {saved_rounds}, {} .tlog files with {records} whole records",
        2 * k,
        logs.len()
    );
    assert!(records > 0);
    let _ = std::fs::remove_dir_all(&dir);
}
