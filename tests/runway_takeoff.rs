//! The runway takeoff flown headless: `ndscd batch --scenario configs/scenarios/airfield.toml
//! --mission configs/missions/runway_takeoff.plan` (a NAV_TAKEOFF on the runway's extended
//! centre line to 80 m, then two waypoints). The aircraft starts at rest on the runway; the
//! batch arms it on the mission, which starts the runway takeoff. Judged on the simulator's
//! truth in the CSV: the ground roll stays within 3 m of the centre line, the rotation starts
//! at the rotation airspeed (RWTO_ROT_AIRSPD unset: 0.9 x FW_TKO_AIRSPD = 36 m/s), the aircraft
//! climbs to the takeoff altitude and the mission goes on; the landed state goes ON_GROUND ->
//! TAKEOFF -> IN_AIR.

mod common;

use std::path::Path;

use common::table::Csv;
use common::{ndscd, root, run_ok, scratch};

/// The runway's centre line is north = 0 (configs/scenarios/airfield.toml: threshold at the
/// origin, heading 090).
const CENTRE_LINE_N_M: f64 = 0.0;
/// 0.9 x FW_TKO_AIRSPD (40 m/s), PX4's rule for an unset RWTO_ROT_AIRSPD.
const ROTATION_MPS: f64 = 36.0;
/// The plan's takeoff altitude above home [m].
const TAKEOFF_ALT_M: f64 = 80.0;

/// `ndscd batch` of `scenario` with the takeoff plan for `duration` [s], its CSV.
fn batch(dir: &Path, scenario: &Path, duration: &str) -> Csv {
    let out = dir.join("batch.csv");
    run_ok(
        ndscd()
            .arg("batch")
            .arg("--scenario")
            .arg(scenario)
            .arg("--mission")
            .arg(root().join("configs/missions/runway_takeoff.plan"))
            .args(["--duration", duration, "--out"])
            .arg(&out),
    );
    Csv::read(&out)
}

/// The steering in the closed loop: the aircraft starts 4 m right of the centre line (south of
/// it, still on the 30 m runway) with a 5 m/s crosswind from the right (from the south on this
/// eastward runway). It never moves further from the line, and past 150 m of roll (about 9 s,
/// three of the Stanley law's 3 s time constants) it stays within 3 m until lift-off, the
/// weathercocking while the wheels unload at rotation included.
#[test]
fn the_ground_roll_joins_the_centre_line_from_an_offset_in_a_crosswind() {
    let dir = scratch("runway_takeoff_crosswind");
    let text = std::fs::read_to_string(root().join("configs/scenarios/airfield.toml")).unwrap();
    let airframe = root().join("configs/airframes/cessna182.toml");
    let text = text
        .replace(
            "airframe = \"../airframes/cessna182.toml\"",
            &format!("airframe = {:?}", airframe.display().to_string()),
        )
        .replace(
            "pos_ned_m = [0.0, 10.0, 0.0]",
            "pos_ned_m = [-4.0, 10.0, 0.0]",
        )
        .replace(
            "steady_ned_mps = [0.0, 0.0, 0.0]",
            "steady_ned_mps = [5.0, 0.0, 0.0]",
        );
    assert!(text.contains("[-4.0, 10.0, 0.0]") && text.contains("[5.0, 0.0, 0.0]"));
    let scenario = dir.join("crosswind.toml");
    std::fs::write(&scenario, text).unwrap();
    let c = batch(&dir, &scenario, "40");
    let mut worst_after_150 = 0.0f64;
    let mut worst = 0.0f64;
    let mut lifted = false;
    for k in 0..c.rows.len() {
        let (pn, pe) = (c.f(k, "pn"), c.f(k, "pe"));
        assert_eq!(c.s(k, "crashed"), "0");
        if c.s(k, "on_ground") != "1" && pe > 20.0 {
            lifted = true;
        }
        if lifted {
            continue;
        }
        worst = worst.max((pn - CENTRE_LINE_N_M).abs());
        if pe > 150.0 {
            worst_after_150 = worst_after_150.max((pn - CENTRE_LINE_N_M).abs());
        }
    }
    println!("crosswind: within {worst_after_150:.2} m of the centre line past 150 m, {worst:.2} m overall");
    assert!(lifted, "never lifted off");
    assert!(worst <= 4.0 + 1e-6, "{worst} m: moved away from the line");
    assert!(worst_after_150 < 3.0, "{worst_after_150} m off past 150 m");
}

#[test]
fn batch_runway_takeoff_rolls_on_the_centre_line_rotates_and_climbs() {
    let dir = scratch("runway_takeoff");
    let c = batch(&dir, &root().join("configs/scenarios/airfield.toml"), "120");
    let n = c.rows.len();
    assert!(n > 1000, "{n} rows");
    // The trailing columns, in order.
    let tail: Vec<&str> = c.header[c.header.len() - 3..]
        .iter()
        .map(String::as_str)
        .collect();
    assert_eq!(tail, ["on_ground", "landed_state", "brake"]);

    let mut max_off_m = 0.0f64;
    let mut rotation: Option<(f64, f64)> = None; // (t, airspeed)
    let mut liftoff: Option<(f64, f64)> = None;
    let mut rolled_m = 0.0f64;
    let mut states: Vec<String> = Vec::new();
    let mut max_alt = f64::NEG_INFINITY;
    for k in 0..n {
        let on_ground = c.s(k, "on_ground") == "1";
        let (t, pn, pe) = (c.f(k, "t"), c.f(k, "pn"), c.f(k, "pe"));
        let alt = -c.f(k, "pd");
        assert_eq!(c.s(k, "crashed"), "0", "crashed at t = {t}");
        let ls = c.s(k, "landed_state").to_string();
        if states.last() != Some(&ls) {
            states.push(ls);
        }
        if on_ground && liftoff.is_none() {
            max_off_m = max_off_m.max((pn - CENTRE_LINE_N_M).abs());
            rolled_m = pe;
            // The rotation: the nose starts to rise (pitch rate above 0.5 deg/s; on the roll it
            // stays within +-0.1 deg/s).
            if rotation.is_none() && c.f(k, "q") > 0.5f64.to_radians() {
                rotation = Some((t, c.f(k, "airspeed")));
            }
            assert_eq!(c.f(k, "brake"), 0.0, "brake on the takeoff roll at {t}");
        }
        if !on_ground && liftoff.is_none() && pe > 20.0 {
            liftoff = Some((t, c.f(k, "airspeed")));
        }
        max_alt = max_alt.max(alt);
    }
    let (t_rot, v_rot) = rotation.expect("no rotation on the ground roll");
    let (t_off, v_off) = liftoff.expect("never left the ground");
    println!(
        "ground roll {rolled_m:.0} m, max {max_off_m:.2} m off the centre line; rotation at \
         t = {t_rot:.1} s, {v_rot:.1} m/s; lift-off t = {t_off:.1} s, {v_off:.1} m/s; max \
         altitude {max_alt:.1} m"
    );
    assert!(max_off_m < 3.0, "{max_off_m} m off the centre line");
    // The rotation starts at the rotation airspeed: the phase changes there and the nose needs
    // a fraction of RWTO_ROT_TIME (1 s, about 2.5 m/s of speed at takeoff thrust) to move.
    assert!(
        (ROTATION_MPS..ROTATION_MPS + 3.0).contains(&v_rot),
        "rotation at {v_rot} m/s"
    );
    assert!(rolled_m < 1200.0, "{rolled_m} m: off the runway's end");
    // Climbed to the takeoff altitude (the mission's next legs climb on to 100 m).
    assert!(max_alt >= TAKEOFF_ALT_M - 10.0, "max altitude {max_alt} m");
    let last = n - 1;
    assert!(
        c.f(last, "reached") >= 0.0,
        "the takeoff item was never reached"
    );
    assert_eq!(c.s(last, "mode"), "AUTO.MISSION");
    assert_eq!(states, ["ON_GROUND", "TAKEOFF", "IN_AIR"], "{states:?}");
}

/// Half the airfield's runway width less the takeoff's abort margin (30 m wide: 10 m), the
/// abort bound `guidance::runway_takeoff::abort_cross_track_m` gives: a roll within it is on the
/// paved surface with 5 m to spare for the main wheels (1.09 m either side of the centre
/// line, configs/airframes/cessna182.toml) and does not abort.
const ABORT_BOUND_M: f64 = 10.0;
/// The landing mission's takeoff altitude (configs/missions/runway_landing.waypoints: 60 m)
/// less FW_CLMBOUT_DIFF (10 m): the climb-out's clearance altitude.
const CLEARANCE_M: f64 = 50.0;

/// The Monte Carlo's hardest crosswinds: draws 33, 146, 178 and 199 of the landings sweep
/// (configs/sweeps/landings.toml, seed 2000: crosswinds of 7.6 m/s from the left, 7.1 from the
/// right, 7.9 from the left, 8.0 from the right; masses x 1.15, 1.19, 0.96, 0.85; every
/// aerodynamic coefficient x U(0.8, 1.2); light turbulence), flown by `ndscd sweep --only`:
/// each rolls within the abort bound of the centre line on its wheels, lifts off and climbs
/// to the clearance altitude without a crash.
#[test]
fn crosswinds_to_8_mps_on_perturbed_airframes_hold_the_runway_and_climb_out() {
    let dir = scratch("runway_takeoff_mc_crosswind");
    let cfg = dir.join("sweep.toml");
    let abs = |p: &str| format!("{:?}", root().join(p).display().to_string());
    std::fs::write(
        &cfg,
        format!(
            "name = \"crosswind_takeoffs\"\nplant = \"aircraft\"\nscenarios = [{}]\n\
             mission = {}\ngains = {{ ndsc = {} }}\ncontrollers = [\"ndsc\"]\n\
             turbulence = [\"light\"]\nduration_s = 45.0\nlog_rate_hz = 0.0\n\
             steady_from_s = 45.0\n\n[monte_carlo]\nsamples = 200\nseed = 2000\nmass = 0.2\n\
             inertia = 0.2\naero = 0.2\nwind_max_mps = 0.0\ncrosswind_max_mps = 8.0\n\
             crosswind_course_deg = 90.0\n",
            abs("configs/scenarios/airfield.toml"),
            abs("configs/missions/runway_landing.waypoints"),
            abs("configs/gains/ndsc_a.toml"),
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let ids = ["c0033", "c0146", "c0178", "c0199"];
    run_ok(
        ndscd()
            .arg("sweep")
            .arg("--config")
            .arg(&cfg)
            .args(["--only", &ids.join(","), "--log-rate", "10", "--out"])
            .arg(&out),
    );
    let summary = Csv::read(&out.join("summary.csv"));
    for k in 0..summary.rows.len() {
        let cross = summary.f(k, "wind_n").abs();
        assert!(
            cross > 7.0,
            "draw {}: crosswind {cross} m/s",
            summary.s(k, "case")
        );
    }
    for id in ids {
        let c = Csv::read(&out.join(format!("runs/{id}.csv")));
        let mut lifted = false;
        let mut worst = 0.0f64;
        let mut max_alt = f64::NEG_INFINITY;
        for k in 0..c.rows.len() {
            assert_eq!(
                c.s(k, "crashed"),
                "0",
                "{id} crashed at t = {}",
                c.f(k, "t")
            );
            if c.s(k, "on_ground") != "1" && c.f(k, "pe") > 20.0 {
                lifted = true;
            }
            if !lifted {
                worst = worst.max((c.f(k, "pn") - CENTRE_LINE_N_M).abs());
            }
            max_alt = max_alt.max(-c.f(k, "pd"));
        }
        println!(
            "{id}: within {worst:.2} m of the centre line on the wheels, up to {max_alt:.0} m"
        );
        assert!(lifted, "{id}: never lifted off");
        assert!(worst < ABORT_BOUND_M, "{id}: {worst} m off the centre line");
        assert!(max_alt >= CLEARANCE_M, "{id}: climbed to {max_alt} m only");
    }
}

/// A takeoff that cannot hold the runway is aborted, not flown: starting 12 m right of the
/// centre line (beyond the abort bound) the aircraft never accelerates (idle, full brake),
/// stays on the runway and ends disarmed in AUTO.LOITER (HOLD), on the ground.
#[test]
fn a_takeoff_beyond_the_abort_bound_stops_on_the_runway_disarmed() {
    let dir = scratch("runway_takeoff_abort");
    let text = std::fs::read_to_string(root().join("configs/scenarios/airfield.toml")).unwrap();
    let airframe = root().join("configs/airframes/cessna182.toml");
    let text = text
        .replace(
            "airframe = \"../airframes/cessna182.toml\"",
            &format!("airframe = {:?}", airframe.display().to_string()),
        )
        .replace(
            "pos_ned_m = [0.0, 10.0, 0.0]",
            "pos_ned_m = [-12.0, 10.0, 0.0]",
        );
    assert!(text.contains("[-12.0, 10.0, 0.0]"));
    let scenario = dir.join("offset.toml");
    std::fs::write(&scenario, text).unwrap();
    let c = batch(&dir, &scenario, "20");
    let start_up = -c.f(0, "pd");
    for k in 0..c.rows.len() {
        let t = c.f(k, "t");
        assert_eq!(c.s(k, "crashed"), "0", "crashed at t = {t}");
        assert_eq!(c.s(k, "on_ground"), "1", "left the ground at t = {t}");
        assert!(-c.f(k, "pd") < start_up + 0.5, "climbed at t = {t}");
        let moved = ((c.f(k, "pn") + 12.0).powi(2) + (c.f(k, "pe") - 10.0).powi(2)).sqrt();
        assert!(moved < 1.0, "rolled {moved} m by t = {t}");
        assert!(
            c.f(k, "thr") < 0.05,
            "throttle {} at t = {t}",
            c.f(k, "thr")
        );
    }
    let last = c.rows.len() - 1;
    assert_eq!(c.s(last, "mode"), "AUTO.LOITER");
    assert_eq!(c.s(last, "landed_state"), "ON_GROUND");
    // Still on the paved 30 m: 12 m right of the centre line.
    assert!(c.f(last, "pn").abs() < 15.0);
}
