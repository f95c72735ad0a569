//! The landing flown headless: `ndscd batch --scenario configs/scenarios/airfield.toml
//! --mission configs/missions/runway_landing.waypoints`, a plan shaped as QGroundControl shapes
//! a PX4 fixed-wing plan: NAV_TAKEOFF 1500 m down the runway to 60 m, two circuit waypoints at
//! 150 m, DO_LAND_START, NAV_LOITER_TO_ALT (300 m radius, down to 60 m, heading required, exit
//! at the tangent) beside the extended centre line, NAV_LAND 300 m past the threshold (a
//! 1200 m final). Judged on the simulator's truth in the CSV (`on_ground`, position, velocity):
//! the touchdown's sink rate, place and offset, the roll-out on the centre line, the stop on the
//! runway, the landed state and the mission's last item.

mod common;

use common::table::Csv;
use common::{ndscd, root, run_ok, scratch};

/// The runway (configs/scenarios/airfield.toml): threshold at the origin, heading 090, so the
/// centre line is north = 0 and along-track is east.
const RUNWAY_LENGTH_M: f64 = 1200.0;
const RUNWAY_HALF_WIDTH_M: f64 = 15.0;
/// The plan's NAV_LAND: 300 m past the threshold.
const LAND_E_M: f64 = 300.0;
/// The plan's NAV_LAND item.
const LAND_SEQ: &str = "5";

#[test]
fn a_qgc_shaped_plan_takes_off_flies_the_pattern_and_lands_on_the_runway() {
    fly_and_judge(
        "runway_landing",
        "configs/missions/runway_landing.waypoints",
    );
}

/// The same circuit as a `.plan` whose landing is QGroundControl's fixed-wing landing pattern
/// (a "fwLandingPattern" complex item), expanded on loading.
#[test]
fn a_plan_with_a_qgc_landing_pattern_lands_on_the_runway() {
    fly_and_judge("airfield_circuit", "configs/missions/airfield_circuit.plan");
}

/// Flies `mission` from the airfield's runway and judges the landing.
fn fly_and_judge(name: &str, mission: &str) {
    let dir = scratch(name);
    let out = dir.join("batch.csv");
    run_ok(
        ndscd()
            .arg("batch")
            .arg("--scenario")
            .arg(root().join("configs/scenarios/airfield.toml"))
            .arg("--mission")
            .arg(root().join(mission))
            .args(["--duration", "520", "--out"])
            .arg(&out),
    );
    let c = Csv::read(&out);
    let n = c.rows.len();
    let on = |i: usize| c.s(i, "on_ground") == "1";
    // The CG's height at rest on the gear, the first row's.
    let rest_h = -c.f(0, "pd");
    let lift_off = (0..n).find(|&i| !on(i)).expect("took off");
    let touchdown = (lift_off..n).find(|&i| on(i)).expect("touched down");
    // Airborne from the lift-off to the touchdown (no bounce on the takeoff).
    assert!((lift_off..touchdown).all(|i| !on(i)));
    assert_eq!(c.s(touchdown, "mission_seq"), LAND_SEQ);
    // Sink rate in the last metre above the resting height before the touchdown.
    let sink = (lift_off..=touchdown)
        .filter(|&i| -c.f(i, "pd") <= rest_h + 1.0)
        .map(|i| c.f(i, "vd"))
        .fold(0.0f64, f64::max);
    assert!(sink <= 1.0, "sink rate {sink:.2} m/s in the last metre");
    let (n_td, e_td) = (c.f(touchdown, "pn"), c.f(touchdown, "pe"));
    assert!(
        (-50.0..=250.0).contains(&(e_td - LAND_E_M)),
        "touchdown {:.0} m from the land point",
        e_td - LAND_E_M
    );
    assert!(
        n_td.abs() <= 5.0,
        "touchdown {n_td:.2} m off the centre line"
    );
    // The roll-out: on the wheels from the touchdown on, within 3 m of the centre line.
    let worst = (touchdown..n)
        .map(|i| c.f(i, "pn").abs())
        .fold(0.0f64, f64::max);
    assert!((touchdown..n).all(on), "bounced");
    assert!(worst <= 3.0, "roll-out {worst:.2} m off the centre line");
    // Stopped on the runway, landed.
    let last = n - 1;
    let speed = c.f(last, "vn").hypot(c.f(last, "ve"));
    assert!(speed < 0.1, "still rolling at {speed} m/s");
    let (n_end, e_end) = (c.f(last, "pn"), c.f(last, "pe"));
    assert!(
        (0.0..=RUNWAY_LENGTH_M).contains(&e_end) && n_end.abs() <= RUNWAY_HALF_WIDTH_M,
        "stopped at ({n_end:.1}, {e_end:.1}), off the runway"
    );
    assert_eq!(c.s(last, "landed_state"), "ON_GROUND");
    assert_eq!(c.s(last, "crashed"), "0");
    assert_eq!(c.s(last, "reached"), LAND_SEQ, "the NAV_LAND reached");
    eprintln!(
        "touchdown {:.1} m past the land point, {n_td:.2} m off the line, sink {sink:.2} m/s \
         in the last metre; roll-out within {worst:.2} m; stopped {e_end:.0} m past the threshold",
        e_td - LAND_E_M
    );
}
