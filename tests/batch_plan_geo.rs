//! `ndscd batch --mission FILE.plan` stores the plan's geofence and rally points as `up` does,
//! and `--param` sets vehicle parameters before t = 0: the airfield circuit
//! (configs/missions/airfield_circuit.plan: take-off east, a waypoint 1000 m north and 3000 m
//! east at 150 m, the landing pattern) with an inclusion circle of 2500 m around home breaches
//! it on the way to that waypoint. GF_ACTION 1 (PX4's default) only warns: the circuit is flown
//! to the landing; GF_ACTION 2 holds (AUTO.LOITER); GF_ACTION 3 returns to the rally point
//! nearer than home. GF_MAX_HOR_DIST does the same without a fence. Judged on the batch CSV.

mod common;

use common::table::Csv;
use common::{ndscd, root, run_ok, scratch};
use serde_json::json;

/// The scenario's origin (configs/scenarios/airfield.toml) [deg].
const LAT0: f64 = 47.397742;
const LON0: f64 = 8.545594;
/// Metres per degree of latitude and of longitude there (spherical Earth, R = 6371 km; the
/// 0.3 % to WGS-84 is far inside the tolerances below).
const M_PER_DEG_LAT: f64 = 6_371_000.0 * std::f64::consts::PI / 180.0;

fn m_per_deg_lon() -> f64 {
    M_PER_DEG_LAT * LAT0.to_radians().cos()
}

/// (lat, lon) [deg] of a point `n`, `e` [m] from the origin.
fn ll(n: f64, e: f64) -> [f64; 2] {
    [LAT0 + n / M_PER_DEG_LAT, LON0 + e / m_per_deg_lon()]
}

/// The rally point: 1500 m north, 1500 m east, 150 m above home.
const RALLY_NE_M: [f64; 2] = [1500.0, 1500.0];

/// Writes the circuit with `fence` and `rally` sections into a scratch directory.
fn plan(name: &str, fence: serde_json::Value, rally: serde_json::Value) -> std::path::PathBuf {
    let text =
        std::fs::read_to_string(root().join("configs/missions/airfield_circuit.plan")).unwrap();
    let mut plan: serde_json::Value = serde_json::from_str(&text).unwrap();
    plan["geoFence"] = fence;
    plan["rallyPoints"] = rally;
    let path = scratch(name).join("circuit.plan");
    std::fs::write(&path, plan.to_string()).unwrap();
    path
}

fn circle_2500_m() -> serde_json::Value {
    json!({ "version": 2, "polygons": [],
        "circles": [{ "inclusion": true, "version": 1,
            "circle": { "center": [LAT0, LON0], "radius": 2500.0 } }] })
}

fn no_fence() -> serde_json::Value {
    json!({ "version": 2, "polygons": [], "circles": [] })
}

fn rally() -> serde_json::Value {
    let [lat, lon] = ll(RALLY_NE_M[0], RALLY_NE_M[1]);
    json!({ "version": 2, "points": [[lat, lon, 150.0]] })
}

/// Flies `plan` for `duration` s with `params`; the CSV.
fn fly(name: &str, plan: &std::path::Path, duration: &str, params: &[&str]) -> Csv {
    let out = scratch(name).join("batch.csv");
    let mut cmd = ndscd();
    cmd.arg("batch")
        .arg("--scenario")
        .arg(root().join("configs/scenarios/airfield.toml"))
        .arg("--mission")
        .arg(plan)
        .args(["--duration", duration, "--out"])
        .arg(&out);
    for p in params {
        cmd.args(["--param", p]);
    }
    run_ok(&mut cmd);
    Csv::read(&out)
}

fn home_distance(c: &Csv, i: usize) -> f64 {
    c.f(i, "pn").hypot(c.f(i, "pe"))
}

/// The first row flown in `mode` (PX4's name), if any.
fn first_in(c: &Csv, mode: &str) -> Option<usize> {
    (0..c.rows.len()).find(|&i| c.s(i, "mode") == mode)
}

#[test]
fn the_plans_fence_warns_by_default_and_holds_with_gf_action_2() {
    let p = plan("plan_geo_fence", circle_2500_m(), rally());
    // GF_ACTION 1: a warning only, the mission is flown on (here to beyond the fence).
    let warned = fly("plan_geo_fence_warn", &p, "200", &[]);
    assert_eq!(first_in(&warned, "AUTO.LOITER"), None);
    let far = (0..warned.rows.len())
        .map(|i| home_distance(&warned, i))
        .fold(0.0, f64::max);
    assert!(
        far > 2600.0,
        "the circuit never left the fence ({far:.0} m)"
    );
    // GF_ACTION 2: AUTO.LOITER at the breach, within a few seconds of flight of the circle.
    let held = fly("plan_geo_fence_hold", &p, "200", &["GF_ACTION=2"]);
    let i = first_in(&held, "AUTO.LOITER").expect("never held");
    let d = home_distance(&held, i);
    assert!((2500.0..2700.0).contains(&d), "held {d:.0} m from home");
    assert_eq!(held.s(i - 1, "mode"), "AUTO.MISSION");
}

#[test]
fn gf_max_hor_dist_holds_without_a_fence() {
    let p = plan(
        "plan_geo_maxdist",
        no_fence(),
        json!({ "version": 2, "points": [] }),
    );
    let held = fly(
        "plan_geo_maxdist_hold",
        &p,
        "200",
        &["GF_ACTION=2", "GF_MAX_HOR_DIST=2000"],
    );
    let i = first_in(&held, "AUTO.LOITER").expect("never held");
    let d = home_distance(&held, i);
    assert!((2000.0..2200.0).contains(&d), "held {d:.0} m from home");
}

#[test]
fn a_breach_with_gf_action_3_returns_to_the_plans_rally_point() {
    let p = plan("plan_geo_rally", circle_2500_m(), rally());
    let c = fly("plan_geo_rally_rtl", &p, "400", &["GF_ACTION=3"]);
    let i = first_in(&c, "AUTO.RTL").expect("never returned");
    assert!(home_distance(&c, i) > 2400.0);
    // The last minute: circling the rally point (NAV_LOITER_RAD 900 m), not home.
    let n = c.rows.len();
    let from = (0..n)
        .find(|&k| c.f(k, "t") >= c.f(n - 1, "t") - 60.0)
        .unwrap();
    for k in from..n {
        let d = (c.f(k, "pn") - RALLY_NE_M[0]).hypot(c.f(k, "pe") - RALLY_NE_M[1]);
        assert!(
            (700.0..1100.0).contains(&d),
            "{d:.0} m from the rally point at row {k}"
        );
    }
    assert_eq!(c.s(n - 1, "mode"), "AUTO.RTL");
}

#[test]
fn a_bad_param_flies_nothing() {
    let p = root().join("configs/missions/airfield_circuit.plan");
    for (arg, want) in [
        ("GF_ACTION", "want NAME=VALUE"),
        ("NO_SUCH_PARAM=1", "no parameter NO_SUCH_PARAM"),
        ("GF_ACTION=1.5", "not a whole number"),
        ("GF_ACTION=4", "GF_ACTION"),
    ] {
        let dir = scratch("plan_geo_bad_param");
        let out = dir.join("batch.csv");
        let o = ndscd()
            .arg("batch")
            .arg("--scenario")
            .arg(root().join("configs/scenarios/airfield.toml"))
            .arg("--mission")
            .arg(&p)
            .args(["--duration", "10", "--param", arg, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{arg} accepted");
        assert!(err.contains(want), "{arg}: {err}");
        assert!(!out.exists(), "{arg}: a CSV was written");
    }
}
