//! A mission file flown from t = 0 in AUTO.MISSION by `ndscd batch --mission` and by `ndscd up
//! --mission --speed 0` (lockstep over loopback UDP, ephemeral ports): the same flight, the
//! items reached in order, the ground station seeing the mission as if uploaded, and a bad
//! file refused with nothing flown.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::gcs::{payload, Gs};
use common::{ndscd, root, run_ok, scratch};
use mav::MavMessage;
use ndsc_link::mav;

const PLAN: &str = "configs/missions/square.plan";

/// The rows of a CSV by column name.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// Position NED [m] by time [ms].
fn positions(path: &Path) -> BTreeMap<i64, [f64; 3]> {
    let (h, rows) = read_csv(path);
    let c = [col(&h, "t"), col(&h, "pn"), col(&h, "pe"), col(&h, "pd")];
    rows.iter()
        .map(|r| {
            let v: Vec<f64> = c.iter().map(|&i| r[i].parse().unwrap()).collect();
            ((v[0] * 1000.0).round() as i64, [v[1], v[2], v[3]])
        })
        .collect()
}

fn batch(dir: &Path, mission: &str, duration: &str) -> PathBuf {
    let out = dir.join("batch.csv");
    run_ok(
        ndscd()
            .args([
                "batch",
                "--mission",
                mission,
                "--duration",
                duration,
                "--out",
            ])
            .arg(&out),
    );
    out
}

/// `up`'s flags for a test: no status line, ground links on ephemeral loopback ports, state and
/// logs in the scratch directory.
fn quiet_up_args(dir: &Path, logs: &Path) -> Vec<std::ffi::OsString> {
    let mut v: Vec<std::ffi::OsString> = [
        "--quiet",
        "--gcs-bind",
        "127.0.0.1:0",
        "--api-bind",
        "127.0.0.1:0",
    ]
    .map(Into::into)
    .to_vec();
    v.extend(["--state-dir".into(), dir.join("state").into_os_string()]);
    v.extend(["--log-dir".into(), logs.as_os_str().to_owned()]);
    v
}

#[test]
fn batch_and_up_fly_the_same_mission() {
    let dir = scratch("mission-batch-vs-up");
    let duration = "150";
    let b = positions(&batch(&dir, PLAN, duration));
    let logs = dir.join("logs");
    let stdout = run_ok(
        ndscd()
            .args([
                "up",
                "--mission",
                PLAN,
                "--speed",
                "0",
                "--duration",
                duration,
            ])
            .args(quiet_up_args(&dir, &logs)),
    );
    assert!(stdout.contains("stopped (Duration)"), "{stdout}");
    let csv = std::fs::read_dir(&logs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap();
    let u = positions(&csv);
    let (mut sum_sq, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for (t, p) in &b {
        let q = u
            .get(t)
            .unwrap_or_else(|| panic!("no `up` row at t = {t} ms"));
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        sum_sq += d * d;
        max = max.max(d);
        n += 1;
    }
    assert!(n >= 7000, "{n} rows compared");
    let rms = (sum_sq / n as f64).sqrt();
    eprintln!("mission, batch vs up --speed 0, {duration} s: RMS {rms:.2e} m, max {max:.2e} m over {n} rows");
    assert!(rms < 0.01, "RMS {rms} m");
    assert!(max < 0.05, "max {max} m");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn batch_flies_the_items_in_order_in_auto_mission() {
    let dir = scratch("mission-batch-order");
    // The WPL form of the same square: its home line (item 0) is dropped (PX4).
    let mission = root().join("configs/missions/square.waypoints");
    let (h, rows) = read_csv(&batch(&dir, mission.to_str().unwrap(), "200"));
    let (mode, seq, reached) = (col(&h, "mode"), col(&h, "mission_seq"), col(&h, "reached"));
    assert_eq!(h.len(), 43, "{h:?}");
    assert_eq!(
        &h[h.len() - 6..],
        [
            "mode",
            "mission_seq",
            "reached",
            "on_ground",
            "landed_state",
            "brake"
        ]
    );
    assert!(rows.iter().all(|r| r[mode] == "AUTO.MISSION"));
    let changes = |c: usize| {
        let mut v: Vec<i64> = Vec::new();
        for r in &rows {
            let x: i64 = r[c].parse().unwrap();
            if v.last() != Some(&x) {
                v.push(x);
            }
        }
        v
    };
    // Square corners 0..3, then DO_JUMP (4) back to 0 (reached with item 3 in one log row).
    assert_eq!(
        changes(reached)[..5],
        [-1, 0, 1, 2, 4],
        "{:?}",
        changes(reached)
    );
    assert_eq!(changes(seq)[..6], [0, 1, 2, 3, 0, 1], "{:?}", changes(seq));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_mission_file_is_refused_and_nothing_is_flown() {
    let dir = scratch("mission-bad");
    let bad = dir.join("bad.waypoints");
    // MAV_CMD 31000 is not a mission command the vehicle supports.
    std::fs::write(
        &bad,
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n\
         1\t0\t3\t31000\t0\t0\t0\t0\t47.40\t8.55\t100\t1\n",
    )
    .unwrap();
    let out = dir.join("batch.csv");
    let r = ndscd()
        .args(["batch", "--mission", bad.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.waypoints") && err.contains("31000"),
        "{err}"
    );
    assert!(!out.exists(), "a CSV was written");

    let logs = dir.join("logs");
    let r = ndscd()
        .args(["up", "--mission", bad.to_str().unwrap(), "--speed", "0"])
        .args(quiet_up_args(&dir, &logs))
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.waypoints") && err.contains("31000"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(!stdout.contains("simulator pid"), "{stdout}");
    assert!(!logs.exists(), "logs were written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn up_shows_the_mission_file_to_the_ground_as_if_uploaded() {
    let plan = root().join(PLAN);
    let mut gs = Gs::launch_with(
        "mission-file",
        None,
        "10",
        "300",
        &["--mission", plan.to_str().unwrap()],
    );
    // AUTO.MISSION from the start.
    gs.until(|f| {
        matches!(&f.msg, MavMessage::HEARTBEAT(h)
            if f.header.system_id == 1 && h.custom_mode == (4 << 16 | 4 << 24))
    });
    // Mission download: the file's 6 items (4 waypoints, DO_JUMP, loiter), first one the
    // file's first corner.
    gs.send(MavMessage::MISSION_REQUEST_LIST(
        mav::MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        },
    ));
    let f = gs.until(|f| matches!(f.msg, MavMessage::MISSION_COUNT(_)));
    let MavMessage::MISSION_COUNT(c) = f.msg else {
        unreachable!()
    };
    assert_eq!(c.count, 6);
    gs.send(MavMessage::MISSION_REQUEST_INT(
        mav::MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 1,
            target_component: 1,
            mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        },
    ));
    let f = gs.until(|f| matches!(f.msg, MavMessage::MISSION_ITEM_INT(_)));
    let MavMessage::MISSION_ITEM_INT(it) = f.msg else {
        unreachable!()
    };
    assert_eq!((it.seq, it.x, it.y), (0, 474049376, 85561915));
    assert_eq!(it.command, mav::MavCmd::MAV_CMD_NAV_WAYPOINT);
    gs.send(MavMessage::MISSION_ACK(mav::MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: mav::MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    // MISSION_CURRENT progresses: item 0 reached, then 1 current.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut reached = Vec::new();
    let mut current = Vec::new();
    while !(reached.contains(&0) && current.contains(&1)) {
        let f = gs
            .next(deadline)
            .unwrap_or_else(|| panic!("no progress: reached {reached:?}, current {current:?}"));
        match &f.msg {
            MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
            MavMessage::MISSION_CURRENT(_) => {
                let p = payload(&f);
                assert_eq!(u16::from_le_bytes([p[2], p[3]]), 6, "total");
                let seq = u16::from_le_bytes([p[0], p[1]]);
                if current.last() != Some(&seq) {
                    current.push(seq);
                }
            }
            _ => {}
        }
    }
    assert_eq!(current[..2], [0, 1], "{current:?}");
    assert_eq!(reached[0], 0);
}
