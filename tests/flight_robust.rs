//! Robustness (the attitude loop's f_2 comes from the nominal model; the simulator's true model
//! may differ): the cascade
//! flies the true Cessna 182 believing in a perturbed one. Release only (300 s runs).

use std::path::Path;

use ndsc_sim::airframe::Propulsion;
use ndsc_sim::{Airframe, Scenario};
use ndscd::batch::aircraft::{simulate, AircraftRun, AircraftSummary};
use ndscd::control::LawKind;
use ndscd::flight::CascadeConfig;

/// The nominal model's errors: mass +10 %, inertia +20 %, pitch stiffness and elevator power
/// -20 %, lift slope -10 %, parasite drag +30 %, propeller efficiency -10 %.
fn perturbed(af: &Airframe) -> Airframe {
    let mut n = af.clone();
    n.mass.mass_kg *= 1.1;
    n.mass.jx_kgm2 *= 1.2;
    n.mass.jy_kgm2 *= 1.2;
    n.mass.jz_kgm2 *= 1.2;
    n.aero.c_m_alpha *= 0.8;
    n.aero.c_m_delta_e *= 0.8;
    n.aero.c_l_alpha *= 0.9;
    n.aero.c_d_p *= 1.3;
    if let Propulsion::PistonProp {
        prop_efficiency, ..
    } = &mut n.propulsion
    {
        *prop_efficiency *= 0.9;
    }
    n
}

fn run(law: LawKind, mismatch: bool) -> AircraftSummary {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
    let airframe = Airframe::load(&scenario.airframe_path(root)).unwrap();
    let run = AircraftRun {
        config: CascadeConfig::default(),
        law: Some(law),
        tau_s: None,
        rate_hz: 250.0,
        duration_s: 300.0,
        nominal_airframe: mismatch.then(|| perturbed(&airframe)),
        mission: None,
    };
    simulate::<std::io::Sink>(&scenario, airframe, &run, None).unwrap()
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "300 s of flight: run with cargo test --release"
)]
fn ndsc_flies_the_helix_on_a_wrong_nominal_model() {
    for law in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
        let s = run(law, true);
        println!("{law} with model mismatch: {s:?}");
    }
    let s = run(LawKind::Ndsc, true);
    assert!(!s.crashed);
    let t = s.capture_time_s.expect("never within 5 m to stay");
    assert!(t <= 30.0, "{s:?}");
    assert!(s.rms_steady_m <= 1.0 && s.max_steady_m <= 3.0, "{s:?}");
}
