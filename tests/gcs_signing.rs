//! MAVLink 2 signing on the ground link, end to end over loopback: with
//! `[signing] key_file` set, unsigned and wrongly signed commands, parameter sets and mission
//! writes are refused (no answer, nothing changed) and counted; signed ones are served; reads
//! stay open. A world-readable key file stops the daemon at start.

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{ndscd, scratch, stdout_lines, Guard};
use mav::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, SigningConfig, SigningData};
use ndsc_link::{decode_datagram, mav, Encoder, Frame, LinkStats};

const KEY: [u8; 32] = [0x5a; 32];

fn write_key(dir: &Path, mode: u32) -> std::path::PathBuf {
    let p = dir.join("signing.key");
    let hex: String = KEY.iter().map(|b| format!("{b:02x}")).collect();
    std::fs::write(&p, hex + "\n").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
    let cfg = dir.join("ndscd.toml");
    std::fs::write(
        &cfg,
        format!("[signing]\nkey_file = {:?}\n", p.to_str().unwrap()),
    )
    .unwrap();
    cfg
}

fn up(
    cfg: &Path,
    dir: &Path,
    gs: &UdpSocket,
    api: &UdpSocket,
    duration: &str,
) -> std::process::Command {
    let mut c = ndscd();
    c.args(["up", "--speed", "1", "--duration", duration, "--quiet"])
        .arg("--config")
        .arg(cfg)
        .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
        .arg("--gcs-remote")
        .arg(gs.local_addr().unwrap().to_string())
        .arg("--api-remote")
        .arg(api.local_addr().unwrap().to_string())
        .arg("--state-dir")
        .arg(dir.join("state"))
        .arg("--log-dir")
        .arg(dir.join("logs"));
    c
}

struct Ground {
    sock: UdpSocket,
    to: SocketAddr,
    enc: Encoder,
    good: SigningData,
    wrong: SigningData,
    buf: Vec<u8>,
}

enum Sig {
    None,
    Good,
    Wrong,
}

impl Ground {
    fn send(&mut self, m: &MavMessage, sig: Sig) {
        let bytes = match sig {
            Sig::None => {
                let mut out = Vec::new();
                self.enc.encode(m, &mut out);
                out
            }
            Sig::Good | Sig::Wrong => {
                let mut raw = MAVLinkV2MessageRaw::new();
                let header = MavHeader {
                    system_id: 255,
                    component_id: 190,
                    sequence: 0,
                };
                raw.serialize_message_for_signing(header, m);
                let s = if matches!(sig, Sig::Good) {
                    &self.good
                } else {
                    &self.wrong
                };
                s.sign_message(&mut raw);
                raw.raw_bytes().to_vec()
            }
        };
        self.sock.send_to(&bytes, self.to).unwrap();
    }

    /// The first frame matching `pred` within `limit`.
    fn wait(&mut self, limit: Duration, mut pred: impl FnMut(&Frame) -> bool) -> Option<Frame> {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Ok((n, _)) = self.sock.recv_from(&mut self.buf) {
                let mut frames = Vec::new();
                decode_datagram(&self.buf[..n], &mut frames, &mut LinkStats::default());
                if let Some(f) = frames.into_iter().find(|f| pred(f)) {
                    return Some(f);
                }
            }
        }
        None
    }
}

fn request_version() -> MavMessage {
    MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
        param1: 148.0, // AUTOPILOT_VERSION
        command: mav::MavCmd::MAV_CMD_REQUEST_MESSAGE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn is_ack(f: &Frame) -> bool {
    matches!(&f.msg, MavMessage::COMMAND_ACK(a) if a.command == mav::MavCmd::MAV_CMD_REQUEST_MESSAGE)
}

fn param_set(v: f32) -> MavMessage {
    MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        param_value: v,
        target_system: 1,
        target_component: 1,
        param_id: "FW_AIRSPD_TRIM".into(),
        param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

fn trim_value(f: &Frame) -> Option<f32> {
    match &f.msg {
        MavMessage::PARAM_VALUE(p)
            if String::from_utf8_lossy(&p.param_id[..]).trim_end_matches('\0')
                == "FW_AIRSPD_TRIM" =>
        {
            Some(p.param_value)
        }
        _ => None,
    }
}

#[test]
fn a_world_readable_key_file_stops_the_daemon() {
    let dir = scratch("signing-world");
    let cfg = write_key(&dir, 0o644);
    let gs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let child = up(&cfg, &dir, &gs, &api, "5")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut g = Guard(child);
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = g.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "the daemon did not stop");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(!status.success());
    let mut err = String::new();
    std::io::Read::read_to_string(g.0.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(err.contains("world-readable"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unsigned_and_wrongly_signed_writes_are_refused_and_counted_signed_ones_served() {
    let dir = scratch("signing-on");
    let cfg = write_key(&dir, 0o600);
    let gs = UdpSocket::bind("127.0.0.1:0").unwrap();
    gs.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut child = up(&cfg, &dir, &gs, &api, "12")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let lines = stdout_lines(&mut child);
    let mut guard = Guard(child);
    let line = common::address_line(&lines);
    let to: SocketAddr = line.split_whitespace().nth(2).unwrap().parse().unwrap();
    let mut g = Ground {
        sock: gs,
        to,
        enc: Encoder::new(255, 190),
        good: SigningData::from_config(SigningConfig::new(KEY, 1, true, false)),
        wrong: SigningData::from_config(SigningConfig::new([0x5b; 32], 1, true, false)),
        buf: vec![0; 65536],
    };
    let quiet = Duration::from_millis(800);
    let answer = Duration::from_secs(5);
    // reads are open: an unsigned heartbeat and parameter read are served
    g.send(
        &MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA::default()),
        Sig::None,
    );
    let read = MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: "FW_AIRSPD_TRIM".into(),
    });
    g.send(&read, Sig::None);
    assert!(g.wait(answer, |f| trim_value(f) == Some(50.0)).is_some());

    // a command: unsigned and wrongly signed get no answer, signed gets its ACK
    g.send(&request_version(), Sig::None);
    assert!(g.wait(quiet, is_ack).is_none(), "unsigned command answered");
    g.send(&request_version(), Sig::Wrong);
    assert!(
        g.wait(quiet, is_ack).is_none(),
        "wrongly signed command answered"
    );
    g.send(&request_version(), Sig::Good);
    assert!(
        g.wait(answer, is_ack).is_some(),
        "signed command not answered"
    );

    // a parameter set: refused unsigned (the value stays), applied signed
    g.send(&param_set(45.0), Sig::None);
    assert!(g.wait(quiet, |f| trim_value(f) == Some(45.0)).is_none());
    g.send(&read, Sig::None);
    assert!(
        g.wait(answer, |f| trim_value(f) == Some(50.0)).is_some(),
        "unsigned set applied"
    );
    g.send(&param_set(45.0), Sig::Good);
    assert!(
        g.wait(answer, |f| trim_value(f) == Some(45.0)).is_some(),
        "signed set refused"
    );

    // a mission write: a wrongly signed MISSION_COUNT starts no upload
    let count = MavMessage::MISSION_COUNT(mav::MISSION_COUNT_DATA {
        count: 1,
        target_system: 1,
        target_component: 1,
        mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    g.send(&count, Sig::Wrong);
    let is_request = |f: &Frame| matches!(f.msg, MavMessage::MISSION_REQUEST_INT(_));
    assert!(
        g.wait(quiet, is_request).is_none(),
        "wrongly signed mission write started"
    );
    g.send(&count, Sig::Good);
    assert!(
        g.wait(answer, is_request).is_some(),
        "signed mission write refused"
    );

    // the run's end: 4 refusals counted (command x2, parameter set, mission count)
    let deadline = Instant::now() + Duration::from_secs(60);
    let summary = loop {
        let l = lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("the gcs summary line");
        if l.contains("unsigned refused=") {
            break l;
        }
    };
    assert!(summary.contains("unsigned refused=4"), "{summary}");
    let _ = guard.0.wait();
    let _ = std::fs::remove_dir_all(&dir);
}
