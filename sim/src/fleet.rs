//! Where each aircraft of a fleet starts (pure): one scenario file, N vehicles, vehicle `i`
//! (1-based, its MAVLink system id) placed by [`placed`] so that no two start in the same
//! place or fly the same built-in trajectory. The simulator's shell and the daemon both call it,
//! so both sides of a fleet agree on every vehicle's start and trajectory.
//!
//! The rule, vehicle `i` of a fleet:
//! - in the air: its start and its built-in trajectory (helix `h0_m`, loiter `alt_m`)
//!   [`ALT_SPACING_M`] x (i - 1) higher, the rest unchanged: the helices are stacked, each
//!   aircraft flying the same path in plan [`ALT_SPACING_M`] above the one below;
//! - on the ground: parked side by side, [`PARK_SPACING_M`] x (i - 1) to the right of the
//!   first, square to its heading, and its built-in loiter stacked as in the air. When the
//!   first stands on the scenario's runway, the others stand in a row on the grass to the
//!   runway's right instead, square to the runway, the nearest [`PARK_SPACING_M`] / 2 beyond
//!   the runway's edge (so its wing clears the edge), then [`PARK_SPACING_M`] apart: on the
//!   airfield, 22.5 m, 37.5 m, ... right of the centre line. Off the runway, each takes off on
//!   a line of its own, parallel to the runway (the ground is flat everywhere);
//! - its seed is the scenario's plus i - 1, so turbulence and sensor noise differ per vehicle.
//!
//! Vehicle 1 is the scenario unchanged: a fleet of one is the single vehicle.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use crate::scenario::{Scenario, Trajectory};

/// Height between two consecutive vehicles of a fleet in the air [m]: the separation of the
/// stacked helices, at least twice the 20 m band within which the held-out Monte Carlo counts
/// a run a success (README, "What it measures"), so two aircraft each inside their band stay
/// apart.
pub const ALT_SPACING_M: f64 = 50.0;

/// Lateral distance between two parked vehicles [m]: the Cessna 182's span (36 ft = 10.97 m,
/// configs/airframes/cessna182.toml, Roskam) and 4 m of clearance between wing tips.
pub const PARK_SPACING_M: f64 = 15.0;

/// Most vehicles in one fleet: one simulator datagram carries every vehicle's state (six
/// frames, about 350 bytes each vehicle), so 100 keep it near 35 kB, well under UDP's
/// 65 507 bytes.
pub const MAX_VEHICLES: u8 = 100;

/// The scenario of vehicle `vehicle` (1-based) of a fleet, by the rule above. Vehicle 1 (and 0,
/// taken as 1) gets the scenario unchanged.
pub fn placed(scenario: &Scenario, vehicle: u8) -> Scenario {
    let mut s = scenario.clone();
    let k = f64::from(vehicle.max(1) - 1);
    if k == 0.0 {
        return s;
    }
    s.seed = scenario.seed.wrapping_add(k as u64);
    let up = ALT_SPACING_M * k;
    if s.initial.on_ground {
        let [n, e, d] = s.initial.pos_ned_m;
        let (right, offset_m) = match beside_the_runway(scenario) {
            // The row on the grass: (i - 2) spacings beyond the nearest place.
            Some((right, first_m)) => (right, first_m + PARK_SPACING_M * (k - 1.0)),
            // Right of the heading: heading + 90 deg, clockwise from north.
            None => (
                s.initial.heading_rad + std::f64::consts::FRAC_PI_2,
                PARK_SPACING_M * k,
            ),
        };
        s.initial.pos_ned_m = [n + offset_m * right.cos(), e + offset_m * right.sin(), d];
    } else {
        let [n, e, d] = s.initial.pos_ned_m;
        s.initial.pos_ned_m = [n, e, d - up];
    }
    match &mut s.trajectory {
        Trajectory::Helix { h0_m, .. } => *h0_m += up,
        Trajectory::Loiter { alt_m, .. } => *alt_m += up,
    }
    s
}

/// When vehicle 1 parks on the scenario's runway: the direction to the runway's right [rad,
/// clockwise from north] and how far along it vehicle 2 parks from vehicle 1 [m]
/// ([`PARK_SPACING_M`] / 2 beyond the runway's right edge).
fn beside_the_runway(scenario: &Scenario) -> Option<(f64, f64)> {
    let r = scenario.runway.as_ref()?;
    let course = r.heading_deg.to_radians();
    let right = course + std::f64::consts::FRAC_PI_2;
    let [n, e, _] = scenario.initial.pos_ned_m;
    let (rn, re) = (n - r.threshold_ned_m[0], e - r.threshold_ned_m[1]);
    let along = rn * course.cos() + re * course.sin();
    let cross = rn * right.cos() + re * right.sin();
    let on = (0.0..=r.length_m).contains(&along) && cross.abs() <= 0.5 * r.width_m;
    on.then_some((right, 0.5 * r.width_m + 0.5 * PARK_SPACING_M - cross))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(name: &str) -> Scenario {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios");
        Scenario::load(&root.join(name)).unwrap()
    }

    #[test]
    fn vehicle_one_is_the_scenario_itself() {
        for f in ["helix.toml", "airfield.toml"] {
            let s = scenario(f);
            assert_eq!(placed(&s, 1), s);
            assert_eq!(placed(&s, 0), s);
        }
    }

    #[test]
    fn air_starts_are_stacked_and_their_helices_with_them() {
        let s = scenario("helix.toml");
        let v3 = placed(&s, 3);
        // 2 x 50 m higher (down more negative), same north/east.
        assert_eq!(v3.initial.pos_ned_m, [940.0, -20.0, -75.0 - 100.0]);
        let Trajectory::Helix { h0_m, .. } = v3.trajectory else {
            panic!("helix")
        };
        assert_eq!(h0_m, 100.0 + 100.0);
        assert_eq!(v3.seed, s.seed + 2);
        assert_eq!(v3.initial.airspeed_mps, s.initial.airspeed_mps);
    }

    #[test]
    fn parked_aircraft_stand_side_by_side_right_of_the_first() {
        let s = scenario("airfield.toml");
        // Facing east (heading 90 deg) on the centre line of the 30 m runway heading east: right
        // is south (north decreasing); vehicle 2 on the grass 22.5 m south, the next 15 m on.
        let v2 = placed(&s, 2);
        let [n, e, _] = v2.initial.pos_ned_m;
        assert!((n - (0.0 - 22.5)).abs() < 1e-9, "{n}");
        assert!((e - 10.0).abs() < 1e-9, "{e}");
        let [n3, e3, _] = placed(&s, 3).initial.pos_ned_m;
        assert!(
            (n3 - (0.0 - 37.5)).abs() < 1e-9 && (e3 - 10.0).abs() < 1e-9,
            "{n3} {e3}"
        );
        // Vehicle 1 off the runway: the plain row, 15 m apart right of its heading.
        let mut off = s.clone();
        off.initial.pos_ned_m = [100.0, 10.0, 0.0];
        let [n, e, _] = placed(&off, 2).initial.pos_ned_m;
        assert!((n - (100.0 - PARK_SPACING_M)).abs() < 1e-9 && (e - 10.0).abs() < 1e-9);
        let Trajectory::Loiter { alt_m, .. } = v2.trajectory else {
            panic!("loiter")
        };
        assert_eq!(alt_m, 150.0 + ALT_SPACING_M);
        // Twenty parked aircraft: every pair at least a span plus clearance apart.
        let pos: Vec<[f64; 3]> = (1..=20).map(|i| placed(&s, i).initial.pos_ned_m).collect();
        for (i, a) in pos.iter().enumerate() {
            for b in pos.iter().skip(i + 1) {
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                assert!(d >= PARK_SPACING_M - 1e-9, "{d}");
            }
        }
    }
}
