//! A fleet's loop against the simulator as two processes over loopback UDP (ephemeral ports,
//! lockstep, speed 0): three aircraft in one simulator (`sim --vehicles 3`), three controllers
//! in one loop (`run_fleet`), one datagram each way per period. Each aircraft starts where
//! `ndsc_sim::fleet::placed` puts it, and each command reaches its own aircraft only: vehicle 2
//! alone rolls on its doublet.

mod common;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::root;
use common::sim::{runtime, sim_args, spawn_sim};
use ndsc_sim::{Airframe, Scenario, Simulator};
use ndscd::config::{RealtimeTrigger, TimeMode};
use ndscd::daemon::{
    run_fleet, Controller, FleetMember, LoopParams, StopReason, TickRecord, TickSink,
};
use ndscd::flight::{ActuatorSetpoint, StateSample};
use ndscd::link::SimLink;

const N: usize = 3;

/// Trim, plus a roll doublet from 1 s to 1.5 s when `doublet`.
struct Trim {
    trim: ActuatorSetpoint,
    doublet: bool,
}

impl Controller for Trim {
    fn step(&mut self, t_s: f64, _state: &StateSample, _dt_s: f64) -> ActuatorSetpoint {
        let roll = if self.doublet && (1.0..1.5).contains(&t_s) {
            0.3
        } else {
            self.trim.roll
        };
        ActuatorSetpoint { roll, ..self.trim }
    }

    fn name(&self) -> &'static str {
        "trim"
    }
}

/// Each tick's (t [s], altitude [m], bank [rad]).
#[derive(Clone, Default)]
struct Track(Arc<Mutex<Vec<(f64, f64, f64)>>>);

impl TickSink for Track {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        if let Some(v) = rec.vehicle {
            let (roll, _, _) = v.state.body.q_nb.euler_angles();
            self.0
                .lock()
                .unwrap()
                .push((rec.t_s, -v.state.body.pos_ned_m.z, roll));
        }
        Ok(())
    }
}

#[test]
fn three_aircraft_in_one_simulator_each_flies_its_own_commands() {
    let path = root().join("configs/scenarios/helix.toml");
    let scenario = Scenario::load(&path).unwrap();
    let airframe = Airframe::load(&scenario.airframe_path(&root())).unwrap();
    let sim = spawn_sim(&sim_args(
        "lockstep",
        &[
            "--speed",
            "0",
            "--control-rate-hz",
            "250",
            "--vehicles",
            "3",
            "--scenario",
            path.to_str().unwrap(),
        ],
    ));
    let mut ctls: Vec<Trim> = (1..=N)
        .map(|i| {
            let placed = ndsc_sim::fleet::placed(&scenario, i as u8);
            let trim = Simulator::new(airframe.clone(), &placed)
                .unwrap()
                .trim_command();
            Trim {
                trim: trim.into(),
                doublet: i == 2,
            }
        })
        .collect();
    let mut tracks: Vec<Track> = (0..N).map(|_| Track::default()).collect();
    let params = LoopParams {
        mode: TimeMode::Lockstep,
        rate_hz: 250.0,
        duration_s: Some(3.0),
        retransmit: Duration::from_millis(200),
        sim_timeout: Duration::from_secs(10),
        trigger: RealtimeTrigger::State,
    };
    let (reason, stats) = runtime().block_on(async {
        let mut link = SimLink::connect("127.0.0.1:0".parse().unwrap(), sim.addr, 1, 1)
            .await
            .unwrap();
        link.set_vehicles(N);
        let mut sinks = tracks.clone();
        let mut fleet: Vec<FleetMember> = ctls
            .iter_mut()
            .zip(sinks.iter_mut())
            .map(|(c, s)| FleetMember { ctl: c, sink: s })
            .collect();
        let stop = tokio::time::sleep(Duration::from_secs(60));
        run_fleet(&mut link, &mut fleet, &params, stop)
            .await
            .unwrap()
    });
    assert_eq!(reason, StopReason::Duration);
    // 3 s at 250 Hz: 750 periods, each one datagram of three commands.
    assert_eq!(stats.ticks, 751);
    assert_eq!(stats.commands, 3 * 750);
    assert!(
        stats.assembly.samples >= 3 * 751,
        "{}",
        stats.assembly.samples
    );
    assert_eq!(stats.assembly.incomplete, 0);
    let tracks: Vec<Vec<(f64, f64, f64)>> = tracks
        .iter_mut()
        .map(|t| t.0.lock().unwrap().clone())
        .collect();
    for (k, t) in tracks.iter().enumerate() {
        assert_eq!(t.len(), 751, "vehicle {}", k + 1);
        // Stacked 50 m apart (the helix starts 75 m up).
        let alt0 = t[0].1;
        assert!(
            (alt0 - (75.0 + 50.0 * k as f64)).abs() < 0.01,
            "{k}: {alt0}"
        );
    }
    // Every vehicle's ticks carry the same simulated times: one step of the fleet per period.
    for t in &tracks[1..] {
        assert!(t.iter().zip(&tracks[0]).all(|(a, b)| a.0 == b.0));
    }
    let max_bank = |t: &[(f64, f64, f64)]| t.iter().map(|x| x.2.abs()).fold(0.0, f64::max);
    let (b1, b2, b3) = (
        max_bank(&tracks[0]),
        max_bank(&tracks[1]),
        max_bank(&tracks[2]),
    );
    assert!(b2 > 0.1, "vehicle 2 did not roll on its doublet: {b2}");
    assert!(b1 < 0.02 && b3 < 0.02, "vehicles 1, 3 rolled: {b1} {b3}");
    drop(sim);
}
