//! Robustness (the attitude loop's f_2 comes from the nominal model; the simulator's true model
//! may differ): the cascade flies the true Cessna 182 believing in a perturbed one, with each
//! law docs/CASCADE.md quotes (NDSC, DSC, BSC). Release only (300 s runs).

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
        plan_geo: Default::default(),
        params: Vec::new(),
    };
    simulate::<ndscd::batch::csv::CsvWriter<std::io::Sink>>(&scenario, airframe, &run, None)
        .unwrap()
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "300 s of flight: run with cargo test --release"
)]
fn every_law_flies_the_helix_on_a_wrong_nominal_model() {
    // docs/CASCADE.md ("model mismatch") quotes all three laws: each is checked here.
    let ndsc = run(LawKind::Ndsc, true);
    // The acceptance bounds of docs/CASCADE.md, unchanged by the model error.
    assert!(!ndsc.crashed, "{ndsc:?}");
    let t_ndsc = ndsc.capture_time_s.expect("NDSC never within 5 m to stay");
    assert!(t_ndsc <= 30.0, "{ndsc:?}");
    assert!(
        ndsc.rms_steady_m <= 1.0 && ndsc.max_steady_m <= 3.0,
        "{ndsc:?}"
    );
    for law in [LawKind::Dsc, LawKind::Bsc] {
        let wrong = run(law, true);
        let right = run(law, false);
        println!("{law}: mismatch {wrong:?}\n{law}: exact model {right:?}");
        // Flies and captures despite the model error, later than NDSC (the saturated
        // capture of the -z_1 coupling, docs/CASCADE.md).
        assert!(!wrong.crashed, "{law}: {wrong:?}");
        let t = wrong.capture_time_s.expect("never within 5 m to stay");
        assert!(t > t_ndsc, "{law}: {t} s against NDSC's {t_ndsc} s");
        // Within the sweep's success band (20 m) over the steady window.
        assert!(wrong.max_steady_m < 20.0, "{law}: {wrong:?}");
        if law == LawKind::Bsc {
            // BSC has neither integral action nor a robust term, and its attitude loop's f_2
            // is the wrong model's: the model error leaves an offset the exact model does not
            // have (docs/CASCADE.md: 1.38 m against 0.48 m). DSC's steady figures are set by
            // its slow capture's tail, not by the model, so no such comparison is made for it.
            assert!(
                wrong.rms_steady_m > 2.0 * right.rms_steady_m,
                "{law}: {} m with the wrong model, {} m with the exact one",
                wrong.rms_steady_m,
                right.rms_steady_m
            );
        }
    }
}
