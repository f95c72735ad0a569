//! The simulator's actuator input: four arbitrary f32 channels (16 bytes, as
//! HIL_ACTUATOR_CONTROLS carries them) are sanitised and stepped through the physics, which
//! must stay finite (or report a crash) and never panic.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, Simulator};

const SCENARIO: &str = include_str!("../../configs/scenarios/helix.toml");
const AIRFRAME: &str = include_str!("../../configs/airframes/cessna182.toml");

fn start() -> &'static Simulator {
    static SIM: OnceLock<Simulator> = OnceLock::new();
    SIM.get_or_init(|| {
        let sc = Scenario::parse(SCENARIO).expect("shipped scenario");
        let af = Airframe::parse(AIRFRAME).expect("shipped airframe");
        Simulator::new(af, &sc).expect("trimmed start")
    })
}

fuzz_target!(|data: &[u8]| {
    let mut sim = start().clone();
    for chunk in data.chunks_exact(20).take(64) {
        let f = |i: usize| {
            let b = [chunk[i], chunk[i + 1], chunk[i + 2], chunk[i + 3]];
            f32::from_le_bytes(b) as f64
        };
        let c = ActuatorCommand {
            roll: f(0),
            pitch: f(4),
            yaw: f(8),
            throttle: f(12),
            brake: f(16),
        }
        .sanitized();
        assert!(c.in_range());
        for _ in 0..4 {
            sim.step(&c, 0.001);
        }
        let s = sim.state();
        assert!(
            s.crashed || s.body.pos_ned_m.iter().all(|x| x.is_finite()),
            "non-finite state from a sanitised command: {c:?}"
        );
    }
});
