//! The cascade flying the bundled 6-DOF Cessna 182 on the paper's helix, in one process
//! (`ndscd batch --plant aircraft` without the CSV), against the aircraft
//! helix's acceptance bounds (README).

use std::path::Path;

use ndsc_sim::{Airframe, Scenario};
use ndscd::batch::aircraft::{simulate, AircraftRun, AircraftSummary};
use ndscd::control::LawKind;
use ndscd::flight::CascadeConfig;

fn run(law: LawKind, duration_s: f64) -> AircraftSummary {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
    let airframe = Airframe::load(&scenario.airframe_path(root)).unwrap();
    let run = AircraftRun {
        config: CascadeConfig::default(),
        law: Some(law),
        tau_s: None,
        rate_hz: 250.0,
        duration_s,
        nominal_airframe: None,
        mission: None,
    };
    simulate::<std::io::Sink>(&scenario, airframe, &run, None).unwrap()
}

/// 40 s (about 2 s of a debug build): the capture part of the acceptance.
#[test]
fn ndsc_captures_the_helix_within_30_s() {
    let s = run(LawKind::Ndsc, 40.0);
    assert!(!s.crashed);
    assert_eq!(s.held_ticks, 0);
    let t = s.capture_time_s.expect("never within 5 m");
    assert!(t <= 30.0, "within 5 m only from {t} s");
    // Surfaces hardly touch their stops even during the capture (the throttle does: it
    // accelerates to catch the reference 20 m ahead).
    for (name, share) in ["aileron", "elevator", "rudder"]
        .iter()
        .zip(s.saturated_share)
    {
        assert!(
            share < 0.05,
            "{name} at its limit {:.1}% of the time",
            100.0 * share
        );
    }
}

/// The aircraft helix's acceptance (README) on the full 300 s run. About 0.3 s in release, a
/// minute in debug:
/// `cargo test --release --test flight_helix`.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "300 s of flight: run with cargo test --release"
)]
fn ndsc_meets_the_issue_4_acceptance_bounds() {
    let s = run(LawKind::Ndsc, 300.0);
    assert!(!s.crashed);
    assert!((s.duration_s - 300.0).abs() < 1e-6);
    let t = s.capture_time_s.expect("never within 5 m to stay");
    assert!(t <= 30.0, "within 5 m only from {t} s");
    assert!(s.rms_steady_m <= 1.0, "RMS from 60 s: {} m", s.rms_steady_m);
    assert!(s.max_steady_m <= 3.0, "max from 60 s: {} m", s.max_steady_m);
    for (name, share) in ["aileron", "elevator", "rudder", "throttle"]
        .iter()
        .zip(s.saturated_share)
    {
        assert!(
            share < 0.05,
            "{name} at its limit {:.1}% of the time",
            100.0 * share
        );
    }
}
