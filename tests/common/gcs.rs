//! A test ground station: `ndscd up` on loopback with ephemeral ports, one UDP socket as its
//! GCS remote, MAVLink frames sent and waited for with bounded waits.

use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::Stdio;
use std::time::{Duration, Instant};

use mav::MavMessage;
use ndsc_link::{decode_datagram, mav, Encoder, Frame, LinkStats};

use super::{ndscd, stdout_lines, Guard};

/// How long `Gs::until` waits for its condition.
pub const WAIT: Duration = Duration::from_secs(10);

/// An empty directory `ndscd-gcs-NAME-PID` under the system's temporary directory.
pub fn scratch(name: &str) -> PathBuf {
    super::scratch(&format!("gcs-{name}"))
}

/// The payload of a frame as sent, zero-padded to 64 bytes (MAVLink 2 truncates trailing
/// zeros): for fields the crate's dialect does not decode.
pub fn payload(f: &Frame) -> Vec<u8> {
    let len = f.raw[1] as usize;
    let mut p = f.raw[10..10 + len].to_vec();
    p.resize(64, 0);
    p
}

/// A test ground station: one socket, the daemon's GCS remote.
pub struct Gs {
    pub sock: UdpSocket,
    /// The daemon's GCS address.
    pub to: SocketAddr,
    pub enc: Encoder,
    _child: Guard,
    pub buf: Vec<u8>,
    /// Frames received but not yet looked at (a datagram carries several).
    queue: VecDeque<Frame>,
}

impl Gs {
    /// `ndscd up` at real time for 300 s, in scratch directory `name`; its state directory
    /// `state_dir`, or a fresh one.
    pub fn start(name: &str, state_dir: Option<PathBuf>) -> Self {
        Self::launch(name, state_dir, "1", "300")
    }

    /// `ndscd up --speed SPEED --duration DURATION_S`, otherwise as `start`.
    pub fn launch(name: &str, state_dir: Option<PathBuf>, speed: &str, duration_s: &str) -> Self {
        Self::launch_with(name, state_dir, speed, duration_s, &[])
    }

    /// As `launch`, with `extra` arguments for `up` (e.g. `--mission FILE`).
    pub fn launch_with(
        name: &str,
        state_dir: Option<PathBuf>,
        speed: &str,
        duration_s: &str,
        extra: &[&str],
    ) -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let api = UdpSocket::bind("127.0.0.1:0").unwrap(); // an API remote nobody reads
        let dir = scratch(name);
        let state = state_dir.unwrap_or_else(|| dir.join("state"));
        let mut child = ndscd()
            .args(["up", "--speed", speed, "--duration", duration_s, "--quiet"])
            .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
            .arg("--gcs-remote")
            .arg(sock.local_addr().unwrap().to_string())
            .arg("--api-remote")
            .arg(api.local_addr().unwrap().to_string())
            .arg("--state-dir")
            .arg(&state)
            .arg("--log-dir")
            .arg(dir.join("logs"))
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let lines = stdout_lines(&mut child);
        let guard = Guard(child);
        // "... | ndscd gcs ADDR api ADDR" (appended to the first line of `up`).
        let line = super::address_line(&lines);
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!((w[0], w[1], w[3]), ("ndscd", "gcs", "api"), "{line}");
        let to: SocketAddr = w[2].parse().unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        Gs {
            sock,
            to,
            enc: Encoder::new(255, 190),
            _child: guard,
            buf: vec![0; 65536],
            queue: Default::default(),
        }
    }

    pub fn send(&mut self, m: MavMessage) {
        let mut out = Vec::new();
        self.enc.encode(&m, &mut out);
        self.sock.send_to(&out, self.to).unwrap();
    }

    /// The next frame received, or `None` once `deadline` has passed.
    pub fn next(&mut self, deadline: Instant) -> Option<Frame> {
        while Instant::now() < deadline {
            if let Some(f) = self.queue.pop_front() {
                return Some(f);
            }
            if let Ok((n, _)) = self.sock.recv_from(&mut self.buf) {
                let mut frames = Vec::new();
                decode_datagram(&self.buf[..n], &mut frames, &mut LinkStats::default());
                self.queue.extend(frames);
            }
        }
        None
    }

    /// Frames until `pred` holds (bounded by `WAIT`); every frame seen is passed to `pred`.
    #[track_caller]
    pub fn until(&mut self, mut pred: impl FnMut(&Frame) -> bool) -> Frame {
        let deadline = Instant::now() + WAIT;
        while let Some(f) = self.next(deadline) {
            if pred(&f) {
                return f;
            }
        }
        panic!("condition not met within {WAIT:?}");
    }

    pub fn command(&mut self, cmd: mav::MavCmd, p: [f32; 7]) {
        self.send(MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system: 1,
            target_component: 0, // pymavlink's default
            confirmation: 0,
        }));
    }

    #[track_caller]
    pub fn ack(&mut self, cmd: mav::MavCmd) -> mav::MavResult {
        let f = self.until(|f| matches!(&f.msg, MavMessage::COMMAND_ACK(a) if a.command == cmd));
        assert_eq!((f.header.system_id, f.header.component_id), (1, 1));
        match f.msg {
            MavMessage::COMMAND_ACK(a) => a.result,
            _ => unreachable!(),
        }
    }

    /// `command`, then its `ack`.
    #[track_caller]
    pub fn ask(&mut self, cmd: mav::MavCmd, p: [f32; 7]) -> mav::MavResult {
        self.command(cmd, p);
        self.ack(cmd)
    }

    #[track_caller]
    pub fn heartbeat(&mut self) -> mav::HEARTBEAT_DATA {
        match self
            .until(|f| matches!(f.msg, MavMessage::HEARTBEAT(_)) && f.header.system_id == 1)
            .msg
        {
            MavMessage::HEARTBEAT(h) => h,
            _ => unreachable!(),
        }
    }

    /// PARAM_SET of a REAL32, waiting for its PARAM_VALUE echo.
    #[track_caller]
    pub fn set_real(&mut self, name: &str, v: f32) {
        self.send(MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
        self.until(|f| {
            matches!(&f.msg, MavMessage::PARAM_VALUE(p)
                if String::from_utf8_lossy(&p.param_id[..]).trim_end_matches('\0') == name
                    && p.param_value == v)
        });
    }

    /// PARAM_SET of an INT32 (its bytes in the float field, MAVLink's parameter protocol),
    /// waiting for its PARAM_VALUE echo.
    #[track_caller]
    pub fn set_int(&mut self, name: &str, v: i32) {
        self.send(MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
            param_value: f32::from_bits(v as u32),
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: mav::MavParamType::MAV_PARAM_TYPE_INT32,
        }));
        self.until(|f| {
            matches!(&f.msg, MavMessage::PARAM_VALUE(p)
                if String::from_utf8_lossy(&p.param_id[..]).trim_end_matches('\0') == name
                    && p.param_value.to_bits() == v as u32)
        });
    }

    #[track_caller]
    pub fn text(&mut self, needle: &str) -> String {
        let f = self.until(|f| {
            matches!(&f.msg, MavMessage::STATUSTEXT(t)
                if String::from_utf8_lossy(&t.text[..]).contains(needle))
        });
        match f.msg {
            MavMessage::STATUSTEXT(t) => String::from_utf8_lossy(&t.text[..])
                .trim_end_matches('\0')
                .to_string(),
            _ => unreachable!(),
        }
    }
}
