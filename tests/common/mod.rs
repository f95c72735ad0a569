//! The harness the integration tests share: the package root, scratch directories, a guard that
//! kills and reaps a child process, `ndscd` commands, and a reader of a child's stdout lines.
//! `gcs` is the test ground station; `sim` spawns the simulator child and runs the loop
//! against it.

// Each test binary compiles this module on its own (`mod common;`) and uses only part of it.
#![allow(dead_code)]

pub mod gcs;
pub mod mission_machine;
pub mod sim;
pub mod table;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command};
use std::sync::mpsc;

/// The package root (where `configs/` is).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// An empty directory `ndscd-NAME-PID` under the system's temporary directory.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ndscd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A child process, killed and reaped on drop.
pub struct Guard(pub Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// This package's binary, run from the package root.
pub fn ndscd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ndscd"));
    c.current_dir(root());
    c
}

/// Runs `cmd` to its end, asserts it succeeded and returns its stdout.
#[track_caller]
pub fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "stdout:\n{stdout}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Waits (60 s at most) among `lines` for the daemon's address line and returns it from
/// `ndscd gcs` on: `ndscd gcs ADDR api ADDR` (appended to the first line of `up`, alone for
/// `run`).
pub fn address_line(lines: &mpsc::Receiver<String>) -> String {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        let l = lines
            .recv_timeout(deadline.saturating_duration_since(std::time::Instant::now()))
            .expect("address line");
        if let Some(i) = l.find("ndscd gcs ") {
            return l[i..].to_string();
        }
    }
}

/// The lines of the child's (piped) stdout, read on a thread that keeps draining the pipe after
/// the receiver is gone, so the child never blocks on a full pipe.
pub fn stdout_lines(child: &mut Child) -> mpsc::Receiver<String> {
    let out = child.stdout.take().expect("stdout piped");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines() {
            let Ok(line) = line else { break };
            let _ = tx.send(line);
        }
    });
    rx
}

/// A small seeded xorshift generator (Marsaglia's 13/7/17 triple) for tests that need
/// reproducible random bytes or timings; no `rand` in this package's dev-dependencies.
pub struct XorShift(pub u64);

impl XorShift {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}
