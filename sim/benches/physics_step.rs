//! One RK4 step of the full model (aero, propulsion, gravity, rigid body, actuators, ISA
//! density, Dryden turbulence on) of 1 ms (a step costs the same at any length; the default is
//! 4 ms), Cessna 182 in the helix's
//! turning climb. Target: under 1 us.
use std::path::PathBuf;

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use ndsc_sim::{Airframe, Scenario, Simulator};

fn setup(turbulence: &str) -> Simulator {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let af = Airframe::load(&root.join("configs/airframes/cessna182.toml")).unwrap();
    let text = std::fs::read_to_string(root.join("configs/scenarios/helix.toml"))
        .unwrap()
        .replace(
            "turbulence = \"none\"",
            &format!("turbulence = \"{turbulence}\""),
        );
    let sc = Scenario::parse(&text).unwrap();
    Simulator::new_turning(af, &sc, Some(1000.0)).unwrap()
}

fn bench(c: &mut Criterion) {
    for turb in ["none", "moderate"] {
        // Each measured step starts from a fresh copy of the trimmed state, so a long benchmark
        // never flies the aircraft out of its envelope (or into the ground, where a step is
        // free).
        let sim = setup(turb);
        let cmd = sim.trim_command();
        c.bench_function(&format!("physics_step_rk4_1ms_turbulence_{turb}"), |b| {
            b.iter_batched_ref(
                || sim.clone(),
                |s| s.physics_step(black_box(&cmd), black_box(1e-3)),
                BatchSize::SmallInput,
            )
        });
    }
    // The facade as a shell calls it: one 4 ms control period (the scenario's physics steps,
    // one at its 4 ms step, and the outputs), in moderate turbulence.
    let sim = setup("moderate");
    let cmd = sim.trim_command();
    c.bench_function("step_4ms_control_period", |b| {
        b.iter_batched_ref(
            || sim.clone(),
            |s| s.step(black_box(&cmd), black_box(4e-3)),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
