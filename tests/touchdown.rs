//! The touchdown figures on the simulator's truth: the aircraft placed 1.2 m above its rest
//! height at 40 m/s along the runway, wings level, idle; it sinks onto the mains, brakes to a
//! stop, and `TouchdownMetrics` reports what the samples say.
use std::path::PathBuf;

use nalgebra::Vector3;
use ndsc_sim::{ActuatorCommand, Airframe, RigidBodyState, Scenario, Simulator};
use ndscd::batch::aircraft::{touchdown_metrics, touchdown_sample};
use ndscd::metrics::TouchdownOutcome;

#[test]
fn a_sink_onto_the_mains_gives_consistent_touchdown_figures() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let sc = Scenario::load(&root.join("configs/scenarios/airfield.toml")).unwrap();
    let af = Airframe::load(&sc.airframe).unwrap();
    let mut sim = Simulator::new(af, &sc).unwrap();
    let rest = sim.state().body;
    let theta = sim.trim().theta;
    let v0 = 40.0;
    sim.place(&RigidBodyState {
        pos_ned_m: rest.pos_ned_m - Vector3::new(0.0, 0.0, 1.2),
        vel_body_mps: Vector3::new(v0 * theta.cos(), 0.0, v0 * theta.sin()),
        ..rest
    });
    let mut td = touchdown_metrics(&sc, None).unwrap();
    // Airborne long enough before the drop for the detector (2 s): fake the history by
    // feeding the same airborne state for 2 s of samples before the run.
    let s0 = *sim.state();
    for k in 0..500 {
        let t = -2.0 + k as f64 * 0.004;
        td.on_sample(t, &s0.body.pos_ned_m, &s0.vel_ned_mps, false, false, false);
    }
    let dt = 0.004;
    let (mut hist, mut td_state) = (Vec::new(), None);
    for _ in 0..(60.0 / dt) as usize {
        let s = *sim.state();
        touchdown_sample(&mut td, &sim);
        if td_state.is_none() {
            if sim.mains_on_ground() {
                td_state = Some(s);
            } else {
                hist.push((s.body.pos_ned_m.z, s.vel_ned_mps.z));
            }
        }
        let brake = if s.on_ground { 1.0 } else { 0.0 };
        sim.step(
            &ActuatorCommand {
                brake,
                ..Default::default()
            },
            dt,
        );
        assert!(!sim.state().crashed, "{:?}", sim.crash_reason());
    }
    let TouchdownOutcome::Touchdown(f) = td.finish() else {
        panic!("no touchdown");
    };
    let s_td = td_state.unwrap();
    println!("touchdown: {f:?}");
    // The mean sink over the last metre lies between the sink rates at its ends (the descent
    // accelerates monotonically: lift < weight at 40 m/s and this pitch).
    let z_level = s_td.body.pos_ned_m.z - 1.0;
    let v_top = hist
        .iter()
        .rev()
        .find(|(z, _)| *z <= z_level)
        .map(|(_, v)| *v)
        .unwrap();
    let v_td = s_td.vel_ned_mps.z;
    assert!(v_top < v_td, "{v_top} {v_td}");
    assert!(
        f.sink_mps > v_top && f.sink_mps < v_td,
        "{} not in ({v_top}, {v_td})",
        f.sink_mps
    );
    // Along from the land point (the threshold): the CG's east at touchdown; on the centre line.
    assert!((f.along_m - s_td.body.pos_ned_m.y).abs() < 1e-9);
    assert!(f.cross_m.abs() < 0.05, "{}", f.cross_m);
    assert!((f.t_s - s_td.time_s).abs() < 1e-12);
    // Stopped on the runway, the roll-out the distance from the touchdown point to the stop.
    let stop = sim.state().body.pos_ned_m;
    let rollout = f.rollout_m.unwrap();
    assert!(f.stopped_on_runway);
    assert!(
        ((stop - s_td.body.pos_ned_m).xy().norm() - rollout).abs() < 0.5,
        "{rollout}"
    );
}
