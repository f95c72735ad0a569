//! One full cascade step (position loop, coordinated mapping, thrust loop, attitude loop,
//! allocation) on the bundled Cessna 182 near the helix, for NDSC, DSC and BSC (target:
//! under 2 us).

use std::path::Path;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ndsc_sim::{Airframe, Scenario, Simulator};
use ndscd::airframe_model::NominalAirframe;
use ndscd::control::LawKind;
use ndscd::flight::{Cascade, CascadeConfig, VehicleState};
use ndscd::guidance::{ReferenceGenerator, TrajectoryReference};

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
    let af = Airframe::load(&scenario.airframe_path(root)).unwrap();
    let sim = Simulator::new(af.clone(), &scenario).unwrap();
    let state = VehicleState::from(sim.state());
    let reference = TrajectoryReference::from(&scenario.trajectory).sample(0.0);
    let config = CascadeConfig::default();
    for (name, law) in [
        ("cascade_ndsc", LawKind::Ndsc),
        ("cascade_dsc", LawKind::Dsc),
        ("cascade_bsc", LawKind::Bsc),
    ] {
        let model = NominalAirframe::new(af.clone(), &config.limits);
        let mut cascade = Cascade::with_overrides(&config, model, Some(law), None).unwrap();
        cascade.step(&state, &reference, 0.004);
        c.bench_function(name, |b| {
            b.iter(|| {
                black_box(cascade.step(black_box(&state), black_box(&reference), black_box(0.004)))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
