//! The simulator child process of `ndscd up`: started, its address read from its first stdout
//! line (bounded wait), killed and reaped on drop.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

/// The simulator child process; killed and reaped on drop.
pub struct SimChild {
    child: Child,
    _stdin: Option<ChildStdin>,
    /// The address the simulator bound.
    pub addr: SocketAddr,
}

impl SimChild {
    /// Starts `program` with `args` (which must include `--bind 127.0.0.1:0` or another
    /// address) and waits up to `timeout` for its `ndsc-sim listening <addr>` line.
    pub fn spawn(program: &Path, args: &[String], timeout: Duration) -> anyhow::Result<Self> {
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("starting the simulator {}", program.display()))?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().context("simulator stdout")?;
        let mut guard = SimChild {
            child,
            _stdin: stdin,
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
        };
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            let mut line = String::new();
            let first = r.read_line(&mut line).map(|_| line.clone());
            let _ = tx.send(first);
            // Keep draining so the child never blocks on a full pipe.
            let mut sink = String::new();
            while matches!(r.read_line(&mut sink), Ok(n) if n > 0) {
                sink.clear();
            }
        });
        let line = match rx.recv_timeout(timeout) {
            Ok(Ok(l)) => l,
            Ok(Err(e)) => bail!("reading the simulator's first line: {e}"),
            Err(_) => {
                if let Ok(Some(st)) = guard.child.try_wait() {
                    bail!("the simulator exited ({st}) before listening");
                }
                bail!("the simulator did not report its address within {timeout:?}");
            }
        };
        let addr = line
            .trim()
            .strip_prefix("ndsc-sim listening ")
            .with_context(|| format!("unexpected first line from the simulator: {line:?}"))?;
        guard.addr = addr
            .parse()
            .with_context(|| format!("address in {line:?}"))?;
        Ok(guard)
    }

    /// The child's process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for SimChild {
    /// Closes the child's stdin (it exits on EOF, printing its counters), gives it a bounded
    /// moment to do so, then kills it; always reaps it.
    fn drop(&mut self) {
        drop(self._stdin.take());
        let deadline = Instant::now() + Duration::from_secs(2);
        while Instant::now() < deadline {
            match self.child.try_wait() {
                Ok(Some(_)) => return,
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                Err(_) => break,
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
