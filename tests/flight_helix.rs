//! The cascade flying the bundled 6-DOF Cessna 182 on the paper's helix, in one process
//! (`ndscd batch --plant aircraft` without the CSV), against the aircraft
//! helix's acceptance bounds (README).

use std::path::Path;

use ndsc_sim::{Airframe, Scenario};
use ndscd::batch::aircraft::{simulate, AircraftRun, AircraftSummary};
use ndscd::control::LawKind;
use ndscd::flight::CascadeConfig;

fn run(law: LawKind, duration_s: f64) -> AircraftSummary {
    run_from(law, duration_s, [0.0; 3])
}

/// The helix with the start moved by `shift_ned_m`.
fn run_from(law: LawKind, duration_s: f64, shift_ned_m: [f64; 3]) -> AircraftSummary {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scenario = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
    for (p, d) in scenario.initial.pos_ned_m.iter_mut().zip(shift_ned_m) {
        *p += d;
    }
    let airframe = Airframe::load(&scenario.airframe_path(root)).unwrap();
    let run = AircraftRun {
        config: CascadeConfig::default(),
        law: Some(law),
        tau_s: None,
        rate_hz: 250.0,
        duration_s,
        nominal_airframe: None,
        mission: None,
        plan_geo: Default::default(),
        params: Vec::new(),
    };
    simulate::<ndscd::batch::csv::CsvWriter<std::io::Sink>>(&scenario, airframe, &run, None)
        .unwrap()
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
fn ndsc_meets_the_acceptance_bounds() {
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

/// The start moved by 2 m along each NED axis, both ways: six runs around the default one.
const SHIFTS: [[f64; 3]; 6] = [
    [2.0, 0.0, 0.0],
    [-2.0, 0.0, 0.0],
    [0.0, 2.0, 0.0],
    [0.0, -2.0, 0.0],
    [0.0, 0.0, 2.0],
    [0.0, 0.0, -2.0],
];

/// NDSC (`sat`) on the default start against its figures, with tolerances from the measured
/// spread of the six shifted starts (`SHIFTS`: a 2 m change of a 68 m start should not matter).
/// Measured (this test's runs, printed with --nocapture): capture 11.36-11.50 s (default
/// 11.44), steady RMS 0.0439-0.0455 m (0.0447), max 0.094-0.109 m (0.101), throttle at its
/// limit 2.3-3.3 % (2.7 %). Tolerance: three half-ranges around the default run's value. The
/// acceptance bounds above (30 s, 1 m, 3 m, 5 %) are the specification; these are the
/// regression: a change that moves a figure by more than the start's own spread fails here.
/// (Tuning the defaults moves them: re-measure with this test's output.)
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "7 x 300 s of flight: run with cargo test --release"
)]
fn ndsc_figures_within_the_measured_spread_of_nearby_starts() {
    let d = run(LawKind::Ndsc, 300.0);
    let shifted: Vec<AircraftSummary> = SHIFTS
        .iter()
        .map(|&sh| run_from(LawKind::Ndsc, 300.0, sh))
        .collect();
    for (sh, s) in SHIFTS.iter().zip(&shifted) {
        println!(
            "start + {sh:?}: capture {:?} s, rms {:.4} m, max {:.4} m, throttle {:.2} %",
            s.capture_time_s,
            s.rms_steady_m,
            s.max_steady_m,
            100.0 * s.saturated_share[3]
        );
    }
    let figures = |s: &AircraftSummary| {
        [
            s.capture_time_s.unwrap_or(f64::NAN),
            s.rms_steady_m,
            s.max_steady_m,
            s.saturated_share[3],
        ]
    };
    // The measured half-ranges of the shifted starts (doc above).
    let half_range = [0.07, 0.0008, 0.0075, 0.005];
    let want = [11.44, 0.0447, 0.101, 0.027];
    let names = [
        "capture [s]",
        "steady RMS [m]",
        "steady max [m]",
        "throttle share",
    ];
    for i in 0..4 {
        let got = figures(&d)[i];
        assert!(
            (got - want[i]).abs() <= 3.0 * half_range[i],
            "{}: {got} against {} +- {}",
            names[i],
            want[i],
            3.0 * half_range[i]
        );
        // And the steady state forgets the start: every shifted run within the same band
        // of the default one.
        for (sh, s) in SHIFTS.iter().zip(&shifted) {
            let x = figures(s)[i];
            assert!(
                (x - got).abs() <= 3.0 * half_range[i],
                "{} from start + {sh:?}: {x} against {got}",
                names[i]
            );
        }
    }
}
