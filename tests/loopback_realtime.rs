//! The realtime path over loopback: simulator process on its own clock, the daemon's loop on
//! the monotonic clock using the latest state, with either trigger (a new state's arrival, or
//! the daemon's timer). No timing is asserted (speed is measured, not tested:
//! docs/PERFORMANCE.md); the tests check the path works and the loop's figures are consistent.

mod common;

use std::time::Duration;

use common::sim::{fly, sim_args, spawn_sim};
use common::{root, scratch};
use ndsc_sim::{Airframe, Scenario, SimState};
use ndscd::config::{RealtimeTrigger, TimeMode};
use ndscd::daemon::{HoldTrim, LoopParams, StopReason, TickRecord, TickSink};
use ndscd::guidance::TrajectoryReference;

/// Keeps the state time stamps the loop used.
struct Times(Vec<f64>);

impl TickSink for Times {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let s: &SimState = rec.vehicle.expect("the daemon loop gives its state").state;
        self.0.push(s.time_s);
        Ok(())
    }
}

/// Flies 1 s of real time at 250 Hz with `trigger`, the simulator streaming its state at
/// `state_rate_hz`; the loop's stats and the state times each tick used.
fn fly_realtime(
    trigger: RealtimeTrigger,
    state_rate_hz: f64,
) -> (ndscd::daemon::LoopStats, Vec<f64>) {
    let helix = std::fs::read_to_string(root().join("configs/scenarios/helix.toml")).unwrap();
    // The copy lives elsewhere: its airframe path (relative to the file) is made absolute.
    let text = helix
        .replace(
            "state_rate_hz = 250.0",
            &format!("state_rate_hz = {state_rate_hz:.1}"),
        )
        .replace(
            "\"../airframes/",
            &format!("\"{}/configs/airframes/", root().display()),
        );
    assert!(text.contains(&format!("state_rate_hz = {state_rate_hz:.1}")));
    let dir = scratch(&format!("realtime-{state_rate_hz}-{trigger:?}"));
    let scenario_path = dir.join("helix.toml");
    std::fs::write(&scenario_path, text).unwrap();
    let scenario = Scenario::load(&scenario_path).unwrap();
    let airframe_path = scenario.airframe_path(&root());
    let airframe = Airframe::load(&airframe_path).unwrap();
    let sim = spawn_sim(&sim_args(
        "realtime",
        &[
            "--scenario",
            scenario_path.to_str().unwrap(),
            "--airframe",
            airframe_path.to_str().unwrap(),
        ],
    ));
    let trim = ndsc_sim::Simulator::new(airframe, &scenario)
        .unwrap()
        .trim_command();
    let ctl = HoldTrim::new(trim.into(), TrajectoryReference::from(&scenario.trajectory));
    let mut times = Times(Vec::new());
    let params = LoopParams {
        mode: TimeMode::Realtime,
        rate_hz: 250.0,
        duration_s: Some(1.0),
        retransmit: Duration::from_millis(200),
        sim_timeout: Duration::from_secs(10),
        trigger,
    };
    let (reason, stats) = fly(sim.addr, |_| ctl, &params, &mut times, None);
    drop(sim);
    assert_eq!(reason, StopReason::Duration);
    assert!(stats.ticks > 0);
    assert_eq!(stats.commands, stats.ticks);
    assert_eq!(times.0.len() as u64, stats.ticks);
    assert!(stats.assembly.samples >= 1);
    assert_eq!(stats.link.rejected(), 0);
    // The states used never go back in time.
    assert!(times.0.windows(2).all(|w| w[1] >= w[0]), "{:?}", times.0);
    (stats, times.0)
}

/// Ticks that used the same state as the tick before.
fn repeats(times: &[f64]) -> u64 {
    times.windows(2).filter(|w| w[1] == w[0]).count() as u64
}

#[test]
fn timer_trigger_samples_the_latest_state_and_commands_every_tick() {
    let (stats, times) = fly_realtime(RealtimeTrigger::Timer, 250.0);
    assert_eq!(repeats(&times), stats.stale_ticks);
    assert_eq!(stats.fallback_ticks, 0);
}

#[test]
fn state_trigger_ticks_on_every_fourth_state_of_a_stream_four_times_the_rate() {
    // The simulator streams at 1 kHz; the loop runs at 250 Hz on the state trigger, so the
    // states that start ticks are 4 ms of state time apart: the first fresh one at least
    // 3.5 ms after the last used. Only a tick the fallback started (the machine stalled the
    // stream for 6 ms) may land off that grid, re-phasing it once.
    let (stats, times) = fly_realtime(RealtimeTrigger::State, 1000.0);
    assert_eq!(repeats(&times), stats.stale_ticks);
    let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let off_grid = steps
        .iter()
        .filter(|&&d| d != 0.0 && (d - 0.004).abs() > 1e-9)
        .count() as u64;
    assert!(
        off_grid <= 2 * stats.fallback_ticks,
        "{off_grid} ticks off the 4 ms grid with {} fallback ticks: {steps:?}",
        stats.fallback_ticks
    );
    // About a second of 250 Hz ticks.
    assert!((100..=260).contains(&stats.ticks), "{} ticks", stats.ticks);
}
