//! The loop's controller when ground stations are served: plumbing around the
//! [`Pilot`] (the autopilot core and the flight cascade) and the ground [`Router`]. Everything
//! runs inside the control tick on the loop's clock; the links are a separate task
//! ([`crate::link::gcs`]), reached only through bounded queues polled without waiting, so the
//! network can never hold a tick up.
//!
//! Per tick: the autopilot observes the state (health, the bad-state failsafe) -> the ground's
//! messages (decoded by the link task) go through the router to the protocol machines or the
//! autopilot -> the pilot steps (a changed parameter set reconfigures the cascade on this very
//! tick and is handed to the saver thread: atomic file write, off the loop; the reference; the
//! cascade; the override when disarmed or in the failsafe) -> the outgoing batch.

use std::sync::mpsc as std_mpsc;
use std::thread::JoinHandle;

use ndsc_sim::Airframe;

use super::{Controller, ControllerReport};
use crate::flight::{ActuatorSetpoint, StateSample};
use crate::link::gcs::{GcsHandle, OutBatch};
use crate::protocol::router::{Out, Route, Router};
use crate::protocol::streams::Telemetry;
use crate::vehicle::params::{ParamStore, Persister};
use crate::vehicle::{Autopilot, Observation, Pilot};

pub use crate::vehicle::failsafe::STATE_STALE_S;
pub use crate::vehicle::pilot::failsafe_command;

/// Most ground messages handled per tick (the rest wait for the next tick).
pub const MAX_INBOUND_PER_TICK: usize = 256;

/// The controller.
pub struct VehicleController {
    pilot: Pilot,
    router: Router,
    gcs: Option<GcsHandle>,
    saver: Option<(std_mpsc::Sender<ParamStore>, JoinHandle<()>)>,
    last: ControllerReport,
}

impl VehicleController {
    /// Flies `autopilot` with the cascade of its registry's values on `airframe`, serving the
    /// ground through `router`. `gcs`: the ground links (None: no ground station, e.g. tests of
    /// the loop). `persist`: where accepted parameter changes are saved.
    pub fn new(
        autopilot: Autopilot,
        router: Router,
        airframe: Airframe,
        gcs: Option<GcsHandle>,
        persist: Option<Persister>,
    ) -> anyhow::Result<Self> {
        let pilot = Pilot::new(autopilot, airframe)?;
        let saver = persist.map(|mut p| {
            let (tx, rx) = std_mpsc::channel::<ParamStore>();
            let h = std::thread::spawn(move || {
                while let Ok(mut store) = rx.recv() {
                    // Only the newest snapshot matters.
                    while let Ok(newer) = rx.try_recv() {
                        store = newer;
                    }
                    if let Some(dir) = p.path().parent().filter(|d| !d.as_os_str().is_empty()) {
                        let _ = std::fs::create_dir_all(dir);
                    }
                    if let Err(e) = p.save_if_changed(&store) {
                        tracing::error!("saving parameters to {}: {e}", p.path().display());
                    }
                }
            });
            (tx, h)
        });
        Ok(Self {
            pilot,
            router,
            gcs,
            saver,
            last: ControllerReport::default(),
        })
    }

    /// The output while the simulator's state is stale or not finite (armed).
    pub fn failsafe_command(&self) -> ActuatorSetpoint {
        self.pilot.failsafe_command()
    }

    /// The ground links' bound addresses (GCS, API).
    pub fn addrs(&self) -> Option<(std::net::SocketAddr, std::net::SocketAddr)> {
        self.gcs.as_ref().map(|g| (g.gcs_addr, g.api_addr))
    }

    /// The ground links' counters (None without links).
    pub fn stats(&self) -> Option<std::sync::Arc<std::sync::Mutex<crate::link::gcs::GcsStats>>> {
        self.gcs.as_ref().map(|g| g.stats.clone())
    }

    /// The autopilot (tests, the status line).
    pub fn autopilot(&self) -> &Autopilot {
        self.pilot.autopilot()
    }

    /// The ground router (tests).
    pub fn router(&self) -> &Router {
        &self.router
    }
}

impl Drop for VehicleController {
    fn drop(&mut self) {
        if let Some((tx, h)) = self.saver.take() {
            drop(tx);
            let _ = h.join();
        }
    }
}

impl Controller for VehicleController {
    fn step(&mut self, t_s: f64, state: &StateSample, dt_s: f64) -> ActuatorSetpoint {
        let vs = state.vehicle;
        let obs = Observation::from(state);
        let ap = self.pilot.autopilot_mut();
        let seen = ap.observe(t_s, &obs);
        let mut out: Vec<(Route, Out)> = self.router.observed(ap, seen, t_s);
        if let Some(g) = self.gcs.as_mut() {
            for _ in 0..MAX_INBOUND_PER_TICK {
                let Ok(m) = g.inbound.try_recv() else { break };
                out.extend(self.router.handle(ap, m.link, m.from, m.msg, t_s));
            }
        }
        let step = self.pilot.step(t_s, &vs, dt_s);
        if step.params_changed {
            if let Some((tx, _)) = &self.saver {
                let _ = tx.send(self.pilot.autopilot().params().clone());
            }
        }
        let (cmd, reference, inn) = (step.cmd, step.reference, step.internals);
        let ap = self.pilot.autopilot_mut();
        out.extend(self.router.tick(ap, t_s, step.events));
        self.last = ControllerReport {
            reference,
            u_n_mps2: inn.u_n_mps2,
            s_pos: inn.s_pos,
            bank_cmd_rad: inn.setpoint.bank_rad,
            alpha_cmd_rad: inn.setpoint.alpha_rad,
            saturated: inn.saturated,
            held: inn.held,
            mode: if ap.armed() {
                ap.mode().name()
            } else {
                "DISARMED"
            },
            landed: ap.landed_state().name(),
        };
        if let Some(g) = &self.gcs {
            if !out.is_empty() {
                let (eta_pos, eta_att) = self.pilot.eta();
                let ap = self.pilot.autopilot_mut();
                let telemetry = Telemetry {
                    t_s,
                    state: *state,
                    cmd,
                    reference,
                    bank_cmd_rad: inn.setpoint.bank_rad,
                    alpha_cmd_rad: inn.setpoint.alpha_rad,
                    s_pos: inn.s_pos,
                    z1_pos_m: inn.z_pos[0].norm(),
                    z1_att_rad: inn.z_att[0].norm(),
                    eps_rate_pos: inn.pos_eps_rate_max,
                    eps_rate_att: inn.att_eps_rate_max,
                    eta_pos,
                    eta_att,
                    mode: ap.mode(),
                    armed: ap.armed(),
                    home_ned_m: ap.frame().home_ned_m,
                    armable: ap.health().armable(t_s),
                    state_bad: ap.failsafe_active() || state.crashed,
                    fence_breached: ap.fence_breached(),
                    airspeed_target_mps: ap.airspeed_target_mps(),
                    landed_state: ap.landed_state(),
                };
                g.send(OutBatch {
                    telemetry: Some(telemetry),
                    geo: *ap.frame(),
                    mission_current: self.router.mission_current(ap),
                    msgs: out,
                    system_id: self.router.system_id(),
                });
            }
        }
        cmd
    }

    fn report(&self) -> ControllerReport {
        self.last
    }

    fn name(&self) -> &'static str {
        "cascade"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::CascadeConfig;
    use crate::guidance::TrajectoryReference;
    use crate::link::gcs::{GcsStats, Inbound};
    use crate::protocol::commands::{id, CommandIn};
    use crate::protocol::router::GroundIn;
    use crate::protocol::Endpoint;
    use crate::vehicle::Frame;
    use ndsc_sim::{Scenario, SimState, Simulator};
    use std::path::Path;
    use std::sync::{Arc, Mutex};
    use tokio::sync::mpsc;

    type Queues = (mpsc::Sender<Inbound>, mpsc::Receiver<OutBatch>);

    fn controller() -> (VehicleController, Queues, SimState) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let sc = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
        let af = Airframe::load(&sc.airframe_path(root)).unwrap();
        let state = *Simulator::new(af.clone(), &sc).unwrap().state();
        let autopilot = Autopilot::new(
            TrajectoryReference::from(&sc.trajectory),
            Frame::default(),
            ParamStore::from_cascade_config(&CascadeConfig::default()).0,
        );
        let (in_tx, in_rx) = mpsc::channel(64);
        let (out_tx, out_rx) = mpsc::channel(64);
        let any = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
        let handle = GcsHandle {
            inbound: in_rx,
            outbound: out_tx,
            gcs_addr: any,
            api_addr: any,
            stats: Arc::new(Mutex::new(GcsStats::default())),
        };
        let c = VehicleController::new(autopilot, Router::new(), af, Some(handle), None).unwrap();
        (c, (in_tx, out_rx), state)
    }

    fn texts(rx: &mut mpsc::Receiver<OutBatch>) -> Vec<String> {
        let mut v = Vec::new();
        while let Ok(b) = rx.try_recv() {
            for (_, o) in b.msgs {
                if let Out::Text(t) = o {
                    v.push(t.text);
                }
            }
        }
        v
    }

    #[test]
    fn disarm_from_the_ground_gives_neutral_output_on_the_next_tick() {
        let (mut c, (tx, mut rx), state) = controller();
        let cmd = c.step(0.004, &StateSample::from(&state), 0.004);
        assert!(cmd.throttle > 0.0 || cmd.roll != 0.0 || cmd.pitch != 0.0);
        tx.try_send(Inbound {
            link: 0,
            from: Endpoint {
                system_id: 255,
                component_id: 190,
            },
            msg: GroundIn::Command(CommandIn {
                sender: Endpoint {
                    system_id: 255,
                    component_id: 190,
                },
                target_system: 1,
                target_component: 1,
                command: id::COMPONENT_ARM_DISARM,
                // PX4's force value: a disarm in the air is refused without it.
                params: [
                    0.0,
                    crate::vehicle::commander::FORCE_ARM_DISARM as f32,
                    0.0,
                    0.0,
                ],
                p5: 0.0,
                p6: 0.0,
                p7: 0.0,
                int_frame: None,
            }),
        })
        .unwrap();
        let mut s2 = state;
        s2.time_s += 0.004;
        assert_eq!(
            c.step(0.008, &StateSample::from(&s2), 0.004),
            ActuatorSetpoint::default()
        );
        assert_eq!(c.report().mode, "DISARMED");
        while rx.try_recv().is_ok() {}
    }

    #[test]
    fn assumption_1_broken_at_engage_is_raised_as_one_statustext() {
        // NDSC (the default) breaks Assumption 1 on the first ticks after engage from the
        // helix's 60 m offset (|eps'| ~ 600 m/s^2 against eta 0.5: the I = 0 spike of i_1',
        // docs/CONTROL_LAWS.md). Over 2 s of ticks on that state the warning is raised, and
        // only once (the interval is 10 s).
        let (mut c, (_tx, mut rx), state) = controller();
        let mut s = state;
        for k in 1..=500 {
            s.time_s = state.time_s + k as f64 * 0.004;
            c.step(k as f64 * 0.004, &StateSample::from(&s), 0.004);
        }
        let t = texts(&mut rx);
        let warnings: Vec<_> = t
            .iter()
            .filter(|t| t.starts_with("Assumption 1: pos"))
            .collect();
        assert_eq!(warnings.len(), 1, "{t:?}");
        assert!(warnings[0].contains("> eta 0.5"), "{warnings:?}");
        assert!(warnings[0].len() <= 50, "{warnings:?}");
    }

    #[test]
    fn a_non_finite_state_and_a_crash_are_said_once() {
        let (mut c, (_tx, mut rx), state) = controller();
        c.step(0.004, &StateSample::from(&state), 0.004);
        let mut bad = state;
        bad.time_s += 0.004;
        bad.airspeed_mps = f64::NAN;
        c.step(0.008, &StateSample::from(&bad), 0.004);
        bad.time_s += 0.004;
        c.step(0.012, &StateSample::from(&bad), 0.004);
        let t = texts(&mut rx);
        assert_eq!(
            t.iter().filter(|t| t.contains("not finite")).count(),
            1,
            "{t:?}"
        );
        let mut crashed = state;
        crashed.time_s = bad.time_s + 0.004;
        crashed.crashed = true;
        c.step(0.016, &StateSample::from(&crashed), 0.004);
        let t = texts(&mut rx);
        assert!(t.iter().any(|t| t.contains("crashed")), "{t:?}");
        assert!(t.iter().any(|t| t.contains("finite again")), "{t:?}");
    }

    #[test]
    fn a_stale_state_gives_the_failsafe_output_and_a_new_one_ends_it() {
        let (mut c, (_tx, mut rx), state) = controller();
        let fs = c.failsafe_command();
        // trim: surfaces for level flight, ailerons and rudder neutral, some throttle
        assert_eq!((fs.roll, fs.yaw), (0.0, 0.0));
        assert!(fs.throttle > 0.05 && fs.throttle < 1.0, "{fs:?}");
        assert!(fs.in_range());
        let mut t = 0.004;
        assert_ne!(c.step(t, &StateSample::from(&state), 0.004), fs);
        // the same state (time not moving) for up to STATE_STALE_S: still the cascade
        while t + 0.004 <= 0.004 + STATE_STALE_S {
            t += 0.004;
            assert_ne!(c.step(t, &StateSample::from(&state), 0.004), fs, "t = {t}");
        }
        // one more period: the failsafe, said once, shown in the telemetry's health
        let mut failsafe_ticks = 0;
        for _ in 0..10 {
            t += 0.004;
            if c.step(t, &StateSample::from(&state), 0.004) == fs {
                failsafe_ticks += 1;
            }
        }
        assert_eq!(failsafe_ticks, 10);
        let texts1 = texts(&mut rx);
        assert_eq!(
            texts1
                .iter()
                .filter(|x| x.contains("stale: failsafe"))
                .count(),
            1,
            "{texts1:?}"
        );
        // a new state ends it on that very tick
        let mut fresh = state;
        fresh.time_s += 1.0;
        t += 0.004;
        assert_ne!(c.step(t, &StateSample::from(&fresh), 0.004), fs);
        let texts2 = texts(&mut rx);
        assert!(
            texts2.iter().any(|x| x.contains("fresh again")),
            "{texts2:?}"
        );
    }
}
