//! Failsafe on stale simulator state, end to end over loopback: the simulator in
//! realtime mode, `ndscd run` flying it through a relay that stops forwarding the simulator's
//! state for 1.5 s, a test ground station on the GCS link. Within 100 ms of the last state the
//! daemon's output is the failsafe command (wings level at trim), a STATUSTEXT says so and
//! SYS_STATUS shows the AHRS unhealthy; when the state flows again the cascade flies again, a
//! STATUSTEXT says so and the AHRS is healthy.

mod common;

use std::net::{SocketAddr, UdpSocket};
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::sim::{sim_args, spawn_sim};
use common::{ndscd, root, scratch, stdout_lines, Guard};
use ndsc_link::{decode_datagram, mav, LinkStats};
use ndsc_sim::{Airframe, Scenario};
use ndscd::daemon::vehicle_controller::failsafe_command;

/// Commands the daemon sent through the relay: (when, roll, pitch, yaw, throttle).
type Log = Arc<Mutex<Vec<(Instant, [f32; 4])>>>;

/// Forwards datagrams between the daemon and the simulator; drops the simulator's while
/// `blackout` is set; logs the daemon's HIL_ACTUATOR_CONTROLS.
fn relay(
    sim: SocketAddr,
    blackout: Arc<AtomicBool>,
    log: Log,
    stop: Arc<AtomicBool>,
) -> SocketAddr {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let addr = sock.local_addr().unwrap();
    std::thread::spawn(move || {
        let mut daemon: Option<SocketAddr> = None;
        let mut buf = vec![0u8; 65536];
        while !stop.load(Ordering::Relaxed) {
            let Ok((n, from)) = sock.recv_from(&mut buf) else {
                continue;
            };
            if from == sim {
                if let (Some(d), false) = (daemon, blackout.load(Ordering::Relaxed)) {
                    let _ = sock.send_to(&buf[..n], d);
                }
            } else {
                daemon = Some(from);
                let mut frames = Vec::new();
                decode_datagram(&buf[..n], &mut frames, &mut LinkStats::default());
                for f in frames {
                    if let mav::MavMessage::HIL_ACTUATOR_CONTROLS(d) = f.msg {
                        let c = [d.controls[0], d.controls[1], d.controls[2], d.controls[3]];
                        log.lock().unwrap().push((Instant::now(), c));
                    }
                }
                let _ = sock.send_to(&buf[..n], sim);
            }
        }
    });
    addr
}

/// What the ground station saw: STATUSTEXTs and SYS_STATUS AHRS health, with times.
#[derive(Default)]
struct Seen {
    texts: Vec<(Instant, String)>,
    ahrs: Vec<(Instant, bool)>,
}

fn listen(gs: UdpSocket, seen: Arc<Mutex<Seen>>, stop: Arc<AtomicBool>) {
    gs.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 65536];
        while !stop.load(Ordering::Relaxed) {
            let Ok((n, _)) = gs.recv_from(&mut buf) else {
                continue;
            };
            let mut frames = Vec::new();
            decode_datagram(&buf[..n], &mut frames, &mut LinkStats::default());
            let now = Instant::now();
            let mut s = seen.lock().unwrap();
            for f in frames {
                match f.msg {
                    mav::MavMessage::STATUSTEXT(t) => {
                        let text = String::from_utf8_lossy(&t.text[..])
                            .trim_end_matches('\0')
                            .to_string();
                        s.texts.push((now, text));
                    }
                    mav::MavMessage::SYS_STATUS(st) => {
                        let ahrs = st
                            .onboard_control_sensors_health
                            .contains(mav::MavSysStatusSensor::MAV_SYS_STATUS_AHRS);
                        s.ahrs.push((now, ahrs));
                    }
                    _ => {}
                }
            }
        }
    });
}

/// Waits (bounded) until `pred` holds.
fn wait_for(what: &str, limit: Duration, mut pred: impl FnMut() -> bool) {
    let deadline = Instant::now() + limit;
    while !pred() {
        assert!(Instant::now() < deadline, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn same(a: [f32; 4], fs: [f32; 4]) -> bool {
    a.iter().zip(fs).all(|(x, y)| (x - y).abs() < 1e-6)
}

#[test]
fn stale_state_gives_the_failsafe_within_100ms_and_recovers() {
    let scenario_path = root().join("configs/scenarios/helix.toml");
    let scenario = Scenario::load(&scenario_path).unwrap();
    let airframe_path = scenario.airframe_path(&root());
    let airframe = Airframe::load(&airframe_path).unwrap();
    // the daemon's FW_AIRSPD_TRIM default (50 m/s) and the same airframe file
    let f = failsafe_command(&airframe, 50.0);
    let fs = [
        f.roll as f32,
        f.pitch as f32,
        f.yaw as f32,
        f.throttle as f32,
    ];

    let sim = spawn_sim(&sim_args(
        "realtime",
        &[
            "--scenario",
            scenario_path.to_str().unwrap(),
            "--airframe",
            airframe_path.to_str().unwrap(),
        ],
    ));
    let blackout = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let log: Log = Arc::default();
    let relay_addr = relay(sim.addr, blackout.clone(), log.clone(), stop.clone());

    let gs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let dir = scratch("failsafe-stale");
    let mut child = ndscd()
        .args(["run", "--mode", "realtime", "--duration", "60", "--quiet"])
        .arg("--sim")
        .arg(relay_addr.to_string())
        .arg("--scenario")
        .arg(&scenario_path)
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
    let _lines = stdout_lines(&mut child);
    let daemon = Guard(child);
    let seen: Arc<Mutex<Seen>> = Arc::default();
    listen(gs, seen.clone(), stop.clone());

    // flying: a second of commands from the cascade, the AHRS healthy
    wait_for("250 commands", Duration::from_secs(30), || {
        log.lock().unwrap().len() >= 250
    });
    wait_for("AHRS healthy", Duration::from_secs(10), || {
        seen.lock().unwrap().ahrs.last().is_some_and(|a| a.1)
    });
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .rev()
        .take(50)
        .all(|c| !same(c.1, fs)));

    // the state stops
    blackout.store(true, Ordering::Relaxed);
    let t0 = Instant::now();
    wait_for("failsafe text", Duration::from_secs(2), || {
        seen.lock()
            .unwrap()
            .texts
            .iter()
            .any(|t| t.1.contains("stale: failsafe"))
    });
    wait_for("AHRS unhealthy", Duration::from_secs(3), || {
        seen.lock().unwrap().ahrs.iter().any(|a| a.0 > t0 && !a.1)
    });
    while t0.elapsed() < Duration::from_millis(1500) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let t1 = Instant::now();
    blackout.store(false, Ordering::Relaxed);
    {
        let cmds = log.lock().unwrap();
        let during: Vec<_> = cmds.iter().filter(|c| c.0 > t0 && c.0 <= t1).collect();
        let first = during
            .iter()
            .position(|c| same(c.1, fs))
            .expect("a failsafe command during the blackout");
        let latency = during[first].0 - t0;
        eprintln!("failsafe output {latency:?} after the state stopped");
        assert!(latency <= Duration::from_millis(100), "{latency:?}");
        // from then on, only the failsafe output until the state returns
        assert!(during[first..].iter().all(|c| same(c.1, fs)));
        assert!(during.len() - first > 100, "the loop kept commanding");
    }

    // the state returns: the cascade flies again, said and shown
    wait_for("recovery text", Duration::from_secs(3), || {
        seen.lock()
            .unwrap()
            .texts
            .iter()
            .any(|t| t.0 > t1 && t.1.contains("fresh again"))
    });
    wait_for("AHRS healthy again", Duration::from_secs(5), || {
        seen.lock().unwrap().ahrs.iter().any(|a| a.0 > t1 && a.1)
    });
    wait_for("cascade output again", Duration::from_secs(2), || {
        let cmds = log.lock().unwrap();
        cmds.iter().filter(|c| c.0 > t1).count() > 50
            && cmds.iter().rev().take(25).all(|c| !same(c.1, fs))
    });
    stop.store(true, Ordering::Relaxed);
    drop(daemon);
    drop(sim);
    let _ = std::fs::remove_dir_all(&dir);
}
