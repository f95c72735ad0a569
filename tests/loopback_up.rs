//! `ndscd up` end to end: the binary starts its simulator child, flies over loopback UDP in
//! lockstep, writes the `.tlog` and CSV, and stops cleanly at the duration or on SIGTERM with
//! its logs flushed and the child gone.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::sim::sim_args;
use common::{ndscd, run_ok, scratch, stdout_lines, Guard};

fn files_with(dir: &Path, ext: &str) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        // the ground link's log (`<stem>.gcs.tlog`) is not the simulator link's
        .filter(|p| !p.to_string_lossy().ends_with(".gcs.tlog"))
        .collect()
}

/// Message ids of the frames in a pymavlink-format `.tlog` (8-byte big-endian stamp + frame).
fn tlog_msgids(bytes: &[u8]) -> Vec<(u64, u32)> {
    let mut out = Vec::new();
    let mut b = bytes;
    while b.len() >= 8 {
        let t = u64::from_be_bytes(b[..8].try_into().unwrap());
        b = &b[8..];
        assert_eq!(b[0], 0xFD, "MAVLink 2 frame expected");
        let len = 10 + b[1] as usize + 2 + if b[2] & 1 != 0 { 13 } else { 0 };
        let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
        out.push((t, id));
        b = &b[len..];
    }
    assert!(b.is_empty(), "trailing bytes in the tlog");
    out
}

#[test]
fn up_flies_writes_logs_and_exits_at_the_duration() {
    let logs = scratch("up");
    let stdout = run_ok(
        ndscd()
            .args([
                "up",
                "--speed",
                "0",
                "--duration",
                "3",
                "--quiet",
                "--log-dir",
            ])
            .arg(&logs),
    );
    assert!(stdout.contains("stopped (Duration): ticks=751"), "{stdout}");

    let csv = std::fs::read_to_string(&files_with(&logs, "csv")[0]).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with(
        "t,pn,pe,pd,pn_ref,pe_ref,pd_ref,vn,ve,vd,vn_ref,ve_ref,vd_ref,un_n,un_e,un_d,"
    ));
    assert!(header.ends_with(",period_ms,state_age_ms"));
    // 3 s at 50 rows/s, both ends included.
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 151);
    assert!(
        rows.last().unwrap().starts_with("3,"),
        "{}",
        rows.last().unwrap()
    );

    let tlog = std::fs::read(&files_with(&logs, "tlog")[0]).unwrap();
    let ids = tlog_msgids(&tlog);
    let count = |id| ids.iter().filter(|(_, m)| *m == id).count();
    assert_eq!(count(93), 750, "HIL_ACTUATOR_CONTROLS");
    assert_eq!(count(115), 751, "HIL_STATE_QUATERNION");
    assert_eq!(count(32), 751, "LOCAL_POSITION_NED");
    // Stamps advance with simulated time: 3 s from the first frame to the last.
    let span_us = ids.last().unwrap().0 - ids[0].0;
    assert_eq!(span_us, 3_000_000);
    let _ = std::fs::remove_dir_all(&logs);
}

#[cfg(unix)]
#[test]
fn up_stops_cleanly_on_sigterm_with_logs_flushed_and_the_child_gone() {
    let logs = scratch("sigterm");
    let child = ndscd()
        .args(["up", "--speed", "1", "--duration", "300", "--log-dir"])
        .arg(&logs)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut guard = Guard(child);
    let rx = stdout_lines(&mut guard.0);
    // The first line names the simulator's pid; the first status line says it is flying.
    let first = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("first line");
    let sim_pid: u32 = first
        .split("simulator pid ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("{first}"));
    let status = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("a status line");
    assert!(
        status.contains("OFFBOARD") && status.contains("airspeed"),
        "{status}"
    );

    let ok = Command::new("kill")
        .args(["-TERM", &guard.0.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let mut rest = Vec::new();
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(30)) {
        rest.push(l);
    }
    let exit = guard.0.wait().unwrap();
    assert!(exit.success(), "{exit:?}\n{}", rest.join("\n"));
    assert!(
        rest.iter().any(|l| l.starts_with("stopped (Shutdown)")),
        "{}",
        rest.join("\n")
    );
    if cfg!(target_os = "linux") {
        assert!(
            !Path::new(&format!("/proc/{sim_pid}")).exists(),
            "simulator {sim_pid} survived"
        );
    }
    // The CSV ends with a complete row (flushed, not cut mid-line).
    let csv = std::fs::read_to_string(&files_with(&logs, "csv")[0]).unwrap();
    assert!(csv.ends_with('\n'));
    let cols = csv.lines().next().unwrap().split(',').count();
    assert_eq!(csv.lines().last().unwrap().split(',').count(), cols);
    let _ = std::fs::remove_dir_all(&logs);
}

#[test]
fn run_flies_against_a_simulator_started_separately() {
    let logs = scratch("run");
    let sim = ndscd()
        .args(sim_args("lockstep", &["--speed", "0"]))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut sim = Guard(sim);
    let mut first = String::new();
    BufReader::new(sim.0.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let addr = first
        .trim()
        .strip_prefix("ndsc-sim listening ")
        .unwrap()
        .to_string();
    let stdout = run_ok(
        ndscd()
            .args([
                "run",
                "--config",
                "configs/ndscd.toml",
                "--sim",
                &addr,
                "--duration",
                "1",
                "--quiet",
                "--log-dir",
            ])
            .arg(&logs),
    );
    assert!(stdout.contains("stopped (Duration): ticks=251"), "{stdout}");
    assert_eq!(files_with(&logs, "csv").len(), 1);
    drop(sim);
    let _ = std::fs::remove_dir_all(&logs);
}
