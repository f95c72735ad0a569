//! The airborne phases of a landing on the hardest airframes of the landing Monte Carlo:
//! `configs/sweeps/landings_airborne.toml` (the draws of `configs/sweeps/landings.toml`, flown
//! from the circuit's downwind leg: loiter-down to 60 m, final, flare, touchdown, roll-out) in
//! light turbulence. Two of its 200 draws are among the heaviest and least lifting, both draggy,
//! both in a crosswind; the cascade flies its nominal model of the airframe, so the
//! mismatch is the draw's. Judged on the simulator's truth (the sweep's touchdown figures) by
//! the landing's requirements, not by what this code happens to do: no crash, the sink rate
//! over the last metre within the gear's limit (3.18 m/s, the airframe's `sink_rate_max_mps`),
//! the touchdown 50 m short to 250 m long of the NAV_LAND and within 5 m of the centre line,
//! and stopped on the runway.

mod common;

use common::{root, scratch};
use ndsc_sim::scenario::Turbulence;
use ndscd::sweep::perturb::N_AERO;
use ndscd::sweep::{run_cases, Perturbation, SweepConfig, TouchdownOutcome};

/// The gear's limit sink rate [m/s] (configs/airframes/cessna182.toml, `sink_rate_max_mps`).
const SINK_LIMIT_MPS: f64 = 3.18;

#[test]
fn the_heaviest_least_lifting_draggy_draws_land_in_a_crosswind() {
    let (cfg, _) = SweepConfig::load(&root().join("configs/sweeps/landings_airborne.toml"))
        .expect("the airborne landing sweep loads");
    let mc = cfg.monte_carlo.clone().expect("a Monte Carlo sweep");
    // Draw 92: mass x1.13, C_L_0 x0.92, C_L_alpha x0.83, C_D_p x1.08, 3.9 m/s of crosswind.
    // Draw 160: mass x1.16, C_L_0 x0.94, C_L_alpha x0.88, C_D_p x1.03, Oswald factor x0.90
    // (more induced drag), 7.3 m/s of crosswind (the draws' largest is 8).
    let samples = [92u32, 160];
    for k in samples {
        let p = Perturbation::draw(&mc, k);
        // The premise (the aero order is Perturbation::apply's: C_L_0, C_L_alpha, .., C_D_p
        // 5th, .., the Oswald factor last).
        assert!(p.mass >= 1.13, "draw {k}: mass x{}", p.mass);
        assert!(
            p.aero[0] < 1.0 && p.aero[1] <= 0.89,
            "draw {k}: lift {:?}",
            &p.aero[..2]
        );
        assert!(
            p.aero[4] >= 1.03 && p.aero[N_AERO - 1] < 1.0,
            "draw {k}: drag C_D_p x{}, e x{}",
            p.aero[4],
            p.aero[N_AERO - 1]
        );
        assert!(
            p.wind_ned_mps[0].abs() >= 3.5,
            "draw {k}: crosswind {:?}",
            p.wind_ned_mps
        );
    }
    let cases: Vec<_> = cfg
        .cases()
        .unwrap()
        .into_iter()
        .filter(|c| {
            c.turbulence == Some(Turbulence::Light)
                && c.mc_sample.is_some_and(|k| samples.contains(&k))
        })
        .collect();
    assert_eq!(cases.len(), samples.len());
    let out = scratch("landing_robust");
    std::fs::create_dir_all(out.join("runs")).unwrap();
    let results = run_cases(&cfg, &cases, &out, 0.0, 2, false).unwrap();
    for r in &results {
        let td = landed(r);
        let k = r.case.mc_sample.unwrap();
        assert!(
            td.cross_m.abs() <= 5.0,
            "draw {k}: touchdown {} m off the centre line",
            td.cross_m
        );
    }
}

/// The touchdown of `r`, asserting what every landing here must meet: no crash, a touchdown
/// within the gear's sink limit 50 m short to 250 m long of the NAV_LAND, stopped on the runway.
fn landed(r: &ndscd::sweep::CaseResult) -> ndscd::metrics::TouchdownFigures {
    let k = r.case.mc_sample.unwrap();
    assert!(!r.figures.crashed, "draw {k} crashed");
    let TouchdownOutcome::Touchdown(td) = r.touchdown else {
        panic!("draw {k}: no touchdown ({:?})", r.touchdown);
    };
    assert!(
        td.sink_mps <= SINK_LIMIT_MPS,
        "draw {k}: touchdown sink {} m/s",
        td.sink_mps
    );
    assert!(
        (-50.0..=250.0).contains(&td.along_m),
        "draw {k}: touchdown {} m from the NAV_LAND",
        td.along_m
    );
    assert!(td.stopped_on_runway, "draw {k}: not stopped on the runway");
    td
}

/// The whole flight, runway to runway (`configs/sweeps/landings.toml`, light turbulence, NDSC),
/// of the four draws that crashed before the flare was started from the aircraft's own height
/// and the roll-out's brake, pitch and heading were eased in (docs/RUNWAY.md): draws 78 and 129
/// flew the glide slope 2 m below the profile and touched down at 3.3-3.6 m/s; draws 0 and 176
/// touched down crabbed into the crosswind and struck a wing tip on the roll-out. Judged as
/// above, and the first contact on the main wheels.
#[test]
fn the_draws_that_crashed_at_the_flare_or_on_the_roll_out_land_and_stop() {
    let (cfg, _) = SweepConfig::load(&root().join("configs/sweeps/landings.toml"))
        .expect("the landing sweep loads");
    let mc = cfg.monte_carlo.clone().expect("a Monte Carlo sweep");
    let samples = [0u32, 78, 129, 176];
    for k in [0u32, 176] {
        // The premise: a strong crosswind (the draws' largest is 8 m/s).
        let p = Perturbation::draw(&mc, k);
        let w = p.wind_ned_mps;
        assert!(
            (w[0] * w[0] + w[1] * w[1]).sqrt() >= 5.0,
            "draw {k}: wind {w:?}"
        );
    }
    let cases: Vec<_> = cfg
        .cases()
        .unwrap()
        .into_iter()
        .filter(|c| {
            c.controller == ndscd::control::LawKind::Ndsc
                && c.turbulence == Some(Turbulence::Light)
                && c.mc_sample.is_some_and(|k| samples.contains(&k))
        })
        .collect();
    assert_eq!(cases.len(), samples.len());
    let out = scratch("landing_robust_full");
    std::fs::create_dir_all(out.join("runs")).unwrap();
    let results = run_cases(&cfg, &cases, &out, 0.0, 2, false).unwrap();
    for r in &results {
        let td = landed(r);
        let k = r.case.mc_sample.unwrap();
        assert!(!td.nose_first, "draw {k}: nose wheel first");
    }
}
