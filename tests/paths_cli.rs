//! Every command works from any directory: paths inside scenario, sweep and configuration files
//! are relative to the file that names them. The binary runs here from an empty scratch directory
//! with absolute file arguments. Also: `batch`'s default plant is the aircraft, and `--mission`
//! files are found and flown from there too.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{root, scratch};

/// `ndscd` run from `dir` (not the package root).
fn ndscd_in(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ndscd"));
    c.current_dir(dir);
    c
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[track_caller]
fn ok(c: &mut Command) -> String {
    let o = c.output().unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "stdout:\n{out}\nstderr:\n{err}");
    out
}

#[track_caller]
fn fails(c: &mut Command) -> String {
    let o = c.output().unwrap();
    let (out, err) = text(&o);
    assert!(!o.status.success(), "succeeded:\n{out}");
    err
}

fn helix() -> String {
    root()
        .join("configs/scenarios/helix.toml")
        .display()
        .to_string()
}

#[test]
fn batch_from_another_directory_defaults_to_the_aircraft() {
    let dir = scratch("paths-batch");
    let out = ok(ndscd_in(&dir).args([
        "batch",
        "--scenario",
        &helix(),
        "--duration",
        "2",
        "--out",
        "a.csv",
    ]));
    assert!(out.starts_with("aircraft ndsc"), "{out}");
    assert!(dir.join("a.csv").exists());
    let out = ok(ndscd_in(&dir).args([
        "batch",
        "--plant",
        "nominal",
        "--scenario",
        &helix(),
        "--duration",
        "2",
        "--out",
        "n.csv",
    ]));
    assert!(out.starts_with("nominal ndsc"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_from_another_directory_finds_its_scenarios() {
    let dir = scratch("paths-sweep");
    let sweep = root().join("configs/sweeps/smoke.toml");
    let out = ok(ndscd_in(&dir)
        .args(["sweep", "--jobs", "1", "--log-rate", "0", "--config"])
        .arg(&sweep)
        .args(["--out", "s"]));
    assert!(out.contains("5 runs"), "{out}");
    assert!(dir.join("s/summary.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn up_from_another_directory_with_the_bundled_config() {
    let dir = scratch("paths-up");
    let out = ok(ndscd_in(&dir)
        .args([
            "up",
            "--speed",
            "0",
            "--duration",
            "1",
            "--quiet",
            "--no-gcs",
        ])
        .args(["--scenario", &helix(), "--config"])
        .arg(root().join("configs/ndscd.toml"))
        .args(["--log-dir", "logs", "--state-dir", "state"]));
    assert!(out.contains("stopped (Duration): ticks=251"), "{out}");
    assert!(std::fs::read_dir(dir.join("logs")).unwrap().count() >= 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mission_flags_fly_the_file_and_refuse_a_bad_one() {
    let dir = scratch("paths-mission");
    let plan = root().join("configs/missions/square.plan");
    ok(ndscd_in(&dir)
        .args(["batch", "--scenario", &helix(), "--duration", "1"])
        .args(["--out", "m.csv", "--mission"])
        .arg(&plan));
    let csv = std::fs::read_to_string(dir.join("m.csv")).unwrap();
    // mode, mission_seq, reached, then on_ground, landed_state, brake (an air start).
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .ends_with(",AUTO.MISSION,0,-1,0,IN_AIR,0"));
    let out = ok(ndscd_in(&dir)
        .args([
            "up",
            "--scenario",
            &helix(),
            "--duration",
            "1",
            "--speed",
            "0",
        ])
        .args([
            "--quiet",
            "--no-gcs",
            "--log-dir",
            "logs",
            "--state-dir",
            "state",
        ])
        .arg("--mission")
        .arg(&plan));
    assert!(out.contains("stopped (Duration): ticks=251"), "{out}");
    // A bad file: the error names the file and the item; nothing runs.
    let bad = dir.join("bad.plan");
    let text = std::fs::read_to_string(&plan)
        .unwrap()
        .replace("\"command\": 17,", "\"command\": 85,"); // NAV_VTOL_LAND
    std::fs::write(&bad, text).unwrap();
    let err = fails(
        ndscd_in(&dir)
            .args([
                "batch",
                "--scenario",
                &helix(),
                "--out",
                "x.csv",
                "--mission",
            ])
            .arg(&bad),
    );
    assert!(
        err.contains("bad.plan") && err.contains("mission.items[5]") && err.contains("85"),
        "{err}"
    );
    assert!(!dir.join("x.csv").exists());
    // A sweep file's `mission` is relative to the sweep file.
    std::fs::copy(&plan, dir.join("m.plan")).unwrap();
    let sweep = dir.join("sw.toml");
    std::fs::write(
        &sweep,
        format!(
            "name = \"m\"\nplant = \"aircraft\"\nscenarios = [{:?}]\ncontrollers = [\"ndsc\"]\n\
             mission = \"m.plan\"\nduration_s = 2.0\n",
            helix()
        ),
    )
    .unwrap();
    ok(ndscd_in(&root())
        .args(["sweep", "--config"])
        .arg(&sweep)
        .arg("--out")
        .arg(dir.join("sweep")));
    let runs: Vec<_> = std::fs::read_dir(dir.join("sweep/runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    let csv = std::fs::read_to_string(&runs[0]).unwrap();
    assert!(csv.lines().nth(1).unwrap().contains(",AUTO.MISSION,0,"));
    // A missing sweep mission file: named, nothing run.
    std::fs::remove_file(dir.join("m.plan")).unwrap();
    let err = fails(ndscd_in(&root()).args(["sweep", "--config"]).arg(&sweep));
    assert!(err.contains("m.plan"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A refused file's report says each cause once: the error that quotes its cause does not also
/// chain it (an unreadable file, a scenario and a daemon configuration that are not valid TOML, a
/// mission the vehicle refuses at the start).
#[test]
fn a_refused_file_says_its_cause_once() {
    let dir = scratch("paths-cause-once");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\nduration_s = \"a\"\n").unwrap();
    let square = root().join("configs/missions/square.plan");
    let airfield = root().join("configs/scenarios/airfield.toml");
    let cases: [(&[&str], &std::path::Path, &str); 4] = [
        (
            &["batch", "--out", "x.csv", "--scenario"],
            &dir.join("missing.toml"),
            "No such file",
        ),
        (
            &["batch", "--out", "x.csv", "--scenario"],
            &bad,
            "expected f64",
        ),
        (&["up", "--config"], &bad, "unknown field `name`"),
        (
            &["batch", "--out", "x.csv", "--mission"],
            &square,
            "must start with a NAV_TAKEOFF",
        ),
    ];
    // The CSV of an earlier run, which a refused run must leave as it was.
    std::fs::write(dir.join("x.csv"), "an earlier run\n").unwrap();
    for (args, file, cause) in cases {
        let mut c = ndscd_in(&dir);
        c.env_remove("RUST_BACKTRACE")
            .env_remove("RUST_LIB_BACKTRACE");
        c.args(args).arg(file);
        if file == square.as_path() {
            c.arg("--scenario").arg(&airfield);
        }
        let err = fails(&mut c);
        assert_eq!(err.matches(cause).count(), 1, "{args:?} {file:?}:\n{err}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("x.csv")).unwrap(),
        "an earlier run\n"
    );
    assert!(!dir.join("x.csv.partial").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that succeeds replaces the CSV at the end, and `--out /dev/stdout` writes the rows to
/// the terminal or pipe (no file made beside it).
#[test]
fn a_batch_replaces_its_csv_at_the_end_and_writes_to_stdout() {
    let dir = scratch("paths-csv-replace");
    std::fs::write(dir.join("r.csv"), "an earlier run\n").unwrap();
    let one_second = |out: &str| {
        ok(ndscd_in(&dir).args([
            "batch",
            "--scenario",
            &helix(),
            "--duration",
            "1",
            "--out",
            out,
        ]))
    };
    one_second("r.csv");
    let csv = std::fs::read_to_string(dir.join("r.csv")).unwrap();
    assert!(csv.starts_with("t,") && csv.lines().count() == 52, "{csv}");
    assert!(!dir.join("r.csv.partial").exists());
    let out = one_second("/dev/stdout");
    assert_eq!(
        out.lines().filter(|l| l.starts_with("t,")).count(),
        1,
        "{out}"
    );
    assert!(out.contains("csv=/dev/stdout"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The daemon's frame uses the scenario's `[origin]`: the GLOBAL_POSITION_INT it sends the ground
/// station is around that point, as the simulator's is.
#[test]
fn up_reports_positions_around_the_scenario_origin() {
    use std::io::{BufRead, BufReader};
    use std::net::UdpSocket;
    use std::process::Stdio;
    use std::time::{Duration, Instant};

    use ndsc_link::mav::MavMessage;
    use ndsc_link::{decode_datagram, LinkStats};

    let dir = scratch("paths-origin");
    let origin = "[origin]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 488.0\n";
    let text = std::fs::read_to_string(helix()).unwrap();
    assert!(text.contains(origin));
    std::fs::create_dir_all(dir.join("airframes")).unwrap();
    std::fs::copy(
        root().join("configs/airframes/cessna182.toml"),
        dir.join("airframes/cessna182.toml"),
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    let scenario = dir.join("scenarios/canberra.toml");
    std::fs::write(
        &scenario,
        text.replace(
            origin,
            "[origin]\nlat_deg = -35.3632621\nlon_deg = 149.1652374\nalt_m = 584.0\n",
        ),
    )
    .unwrap();
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    gcs.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let child = ndscd_in(&root())
        .args(["up", "--speed", "1", "--duration", "20", "--quiet"])
        .arg("--scenario")
        .arg(&scenario)
        .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
        .arg("--gcs-remote")
        .arg(gcs.local_addr().unwrap().to_string())
        .args(["--api-remote", "127.0.0.1:9"])
        .arg("--state-dir")
        .arg(dir.join("state"))
        .arg("--log-dir")
        .arg(dir.join("logs"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut child = common::Guard(child);
    // Keep the child's stdout drained.
    let out = child.0.stdout.take().unwrap();
    std::thread::spawn(move || for _ in BufReader::new(out).lines() {});
    let deadline = Instant::now() + Duration::from_secs(15);
    let mut buf = vec![0u8; 65536];
    let mut got = None;
    while got.is_none() && Instant::now() < deadline {
        let Ok((n, _)) = gcs.recv_from(&mut buf) else {
            continue;
        };
        let mut frames = Vec::new();
        decode_datagram(&buf[..n], &mut frames, &mut LinkStats::default());
        for f in frames {
            if let MavMessage::GLOBAL_POSITION_INT(g) = f.msg {
                got = Some(g);
            }
        }
    }
    let g = got.expect("no GLOBAL_POSITION_INT from the daemon within 15 s");
    // Within a few km of the Canberra origin (the helix is 1 km around it), not Zurich.
    let (lat, lon) = (g.lat as f64 * 1e-7, g.lon as f64 * 1e-7);
    assert!((lat + 35.3632621).abs() < 0.02, "lat {lat}");
    assert!((lon - 149.1652374).abs() < 0.03, "lon {lon}");
    // 584 m origin + about 75 m up at the start.
    assert!((g.alt as f64 * 1e-3 - 659.0).abs() < 30.0, "alt {}", g.alt);
    drop(child);
    std::fs::remove_dir_all(&dir).unwrap();
}
