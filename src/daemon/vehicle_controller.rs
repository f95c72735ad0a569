//! The loop's controller when ground stations are served: the vehicle (modes, arming, the
//! reference each mode flies), the parameter registry and the mission store in a
//! [`Session`], the flight cascade tracking the vehicle's reference, and the ground links'
//! queues. Everything runs inside the control tick on the loop's clock; the links are a
//! separate task ([`crate::link::gcs`]), reached only through bounded queues polled without
//! waiting, so the network can never hold a tick up.
//!
//! Per tick: health from the state -> the ground's messages (decoded by the link task) ->
//! a changed parameter set rebuilds the cascade from the registry's snapshot (so it applies on
//! this very tick; rebuilding restarts the laws' integrators) and is handed to the saver thread
//! (atomic file write, off the loop) -> the vehicle's reference -> the cascade -> disarmed
//! replaces the output with neutral surfaces and zero throttle -> the outgoing batch.
//!
//! Failsafe on bad simulator state: a state that is not finite, or one whose simulator time
//! has not moved for [`STATE_STALE_S`] of loop time (realtime mode reuses the last sample),
//! replaces the armed output with [`VehicleController::failsafe_command`]: neutral aileron and
//! rudder, the elevator and throttle of straight and level trim at FW_AIRSPD_TRIM. Without a
//! valid attitude there is nothing to close a loop on, so the output is open loop: the
//! airframe's own stability holds it near trim, the way PX4's fixed-wing descend failsafe
//! (`FixedwingPositionControl::control_auto_descend`) flies wings level at a fixed setpoint
//! when position is lost. It is said once (STATUSTEXT CRITICAL), SYS_STATUS reports the
//! AHRS/GPS sensors unhealthy while it lasts, and the first good state ends it (STATUSTEXT
//! INFO) with the cascade reset, so no integrator carries what it wound up on the stale state.

use std::sync::mpsc as std_mpsc;
use std::thread::JoinHandle;

use anyhow::Context;
use ndsc_sim::Airframe;

use super::{Controller, ControllerReport};
use crate::airframe_model::NominalAirframe;
use crate::flight::{ActuatorSetpoint, Cascade, CascadeConfig, StateSample};
use crate::guidance::geo::GeoOrigin;
use crate::guidance::path::PosVel;
use crate::link::gcs::{GcsHandle, OutBatch};
use crate::link::translate::Geo;
use crate::protocol::ground::{Out, Route, Session};
use crate::protocol::streams::Telemetry;
use crate::protocol::{Severity, StatusText};
use crate::vehicle::params::{ParamStore, Persister};

/// Loop time a state may go unrenewed before the failsafe output replaces the cascade's [s]:
/// 20 control periods at 250 Hz, so scheduling hiccups of a loaded machine do not trip it, and
/// with one period of detection the failsafe output is out within 100 ms of the last new state.
pub const STATE_STALE_S: f64 = 0.08;

/// Most ground messages handled per tick (the rest wait for the next tick).
pub const MAX_INBOUND_PER_TICK: usize = 256;

/// The controller.
pub struct VehicleController {
    cascade: Cascade<NominalAirframe>,
    airframe: Airframe,
    session: Session,
    gcs: Option<GcsHandle>,
    params_generation: u64,
    saver: Option<(std_mpsc::Sender<ParamStore>, JoinHandle<()>)>,
    origin: GeoOrigin,
    last: ControllerReport,
    /// `eta` of the position and attitude laws (NAMED_VALUE_FLOAT), cached per parameter set.
    eta: (f64, f64),
    /// The simulator's time of the last state seen [s] (a new state moves it).
    last_sim_time_s: Option<f64>,
    /// The output while the state is bad (see the module doc).
    failsafe_cmd: ActuatorSetpoint,
    /// Why the failsafe output is on (None: it is off).
    failsafe: Option<&'static str>,
}

/// Straight and level trim of `airframe` at `airspeed_mps` (sea-level ISA density), as a
/// normalised command with ailerons and rudder neutral; if trim fails, neutral surfaces and
/// zero throttle (a glide).
pub fn failsafe_command(airframe: &Airframe, airspeed_mps: f64) -> ActuatorSetpoint {
    let req = ndsc_sim::trim::TrimRequest {
        airspeed_mps,
        gamma_rad: 0.0,
        radius_m: None,
        // ISA sea level [kg/m^3] (ICAO Doc 7488)
        rho_kgpm3: 1.225,
        wings_level: true,
    };
    match ndsc_sim::trim::trim(airframe, &req) {
        Ok(t) => {
            let c = ndsc_sim::model::command_from_surfaces(airframe, &t.surfaces(), t.throttle);
            ActuatorSetpoint {
                roll: 0.0,
                yaw: 0.0,
                ..ActuatorSetpoint::from(c)
            }
            .sanitized()
        }
        Err(_) => ActuatorSetpoint::default(),
    }
}

fn build(config: &CascadeConfig, airframe: &Airframe) -> anyhow::Result<Cascade<NominalAirframe>> {
    let model = NominalAirframe::new(airframe.clone(), &config.limits);
    Cascade::new(config, model).context("building the cascade")
}

impl VehicleController {
    /// Flies `session`'s vehicle with the cascade of its registry's values. `gcs`: the ground
    /// links (None: no ground station, e.g. tests of the loop). `persist`: where accepted
    /// parameter changes are saved.
    pub fn new(
        session: Session,
        airframe: Airframe,
        origin: GeoOrigin,
        gcs: Option<GcsHandle>,
        persist: Option<Persister>,
    ) -> anyhow::Result<Self> {
        let config = session.params.cascade_config();
        let cascade = build(&config, &airframe)?;
        let trim_mps = session
            .params
            .get("FW_AIRSPD_TRIM")
            .map_or(50.0, |v| v.as_f64());
        let failsafe_cmd = failsafe_command(&airframe, trim_mps);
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
            cascade,
            airframe,
            params_generation: session.params.generation(),
            session,
            gcs,
            saver,
            origin,
            last: ControllerReport::default(),
            eta: (config.position.eta, config.attitude.eta),
            last_sim_time_s: None,
            failsafe_cmd,
            failsafe: None,
        })
    }

    /// The output while the simulator's state is stale or not finite (armed).
    pub fn failsafe_command(&self) -> ActuatorSetpoint {
        self.failsafe_cmd
    }

    /// The ground links' bound addresses (GCS, API).
    pub fn addrs(&self) -> Option<(std::net::SocketAddr, std::net::SocketAddr)> {
        self.gcs.as_ref().map(|g| (g.gcs_addr, g.api_addr))
    }

    /// The ground links' counters (None without links).
    pub fn stats(&self) -> Option<std::sync::Arc<std::sync::Mutex<crate::link::gcs::GcsStats>>> {
        self.gcs.as_ref().map(|g| g.stats.clone())
    }

    /// The session (tests, the status line).
    pub fn session(&self) -> &Session {
        &self.session
    }

    fn geo(&self) -> Geo {
        Geo {
            origin: self.origin,
            home_ned_m: self.session.vehicle.home_ned_m(),
        }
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
        let mut out: Vec<(Route, Out)> = Vec::new();
        // A state is new when the simulator's time moved (realtime mode may reuse the last one).
        if self.last_sim_time_s != Some(state.time_s) {
            self.last_sim_time_s = Some(state.time_s);
            self.session.vehicle.health.last_state_s = Some(t_s);
        }
        let h = &mut self.session.vehicle.health;
        let (was_finite, was_crashed) = (h.state_finite, h.crashed);
        h.state_finite = vs.is_finite();
        h.crashed |= state.crashed;
        let say = |out: &mut Vec<(Route, Out)>, severity, text: &str| {
            out.push((
                Route::All,
                Out::Text(StatusText {
                    severity,
                    text: text.to_string(),
                }),
            ))
        };
        let stale = h
            .last_state_s
            .is_some_and(|last| t_s - last > STATE_STALE_S);
        let bad = if !h.state_finite {
            Some("not finite")
        } else if stale {
            Some("stale")
        } else {
            None
        };
        match (self.failsafe, bad) {
            (None, Some(why)) => say(
                &mut out,
                Severity::Critical,
                &format!("State {why}: failsafe, wings level at trim"),
            ),
            (Some(_), None) => {
                let text = if was_finite {
                    "State fresh again: failsafe off"
                } else {
                    "State finite again: failsafe off"
                };
                say(&mut out, Severity::Info, text);
            }
            (Some(a), Some(b)) if a != b => say(
                &mut out,
                Severity::Critical,
                &format!("State {b}: failsafe, wings level at trim"),
            ),
            _ => {}
        }
        let recovered = self.failsafe.is_some() && bad.is_none();
        self.failsafe = bad;
        let h = &mut self.session.vehicle.health;
        if h.crashed && !was_crashed {
            say(
                &mut out,
                Severity::Emergency,
                "Vehicle crashed (ground contact)",
            );
        }
        let pv = PosVel {
            pos_ned_m: vs.pos_ned_m,
            vel_ned_mps: vs.vel_ned_mps,
        };
        self.session.observe(pv);
        if let Some(g) = self.gcs.as_mut() {
            for _ in 0..MAX_INBOUND_PER_TICK {
                let Ok(m) = g.inbound.try_recv() else { break };
                out.extend(self.session.handle(m.link, m.from, m.msg, t_s));
            }
        }
        if self.session.params.generation() != self.params_generation {
            self.params_generation = self.session.params.generation();
            let config = self.session.params.cascade_config();
            // Reconfigure, not rebuild: the laws keep their integrals and filters, so a new
            // gain takes effect on this tick without an engage transient.
            let model = NominalAirframe::new(self.airframe.clone(), &config.limits);
            match self.cascade.reconfigure(&config, model) {
                Ok(()) => {
                    self.eta = (config.position.eta, config.attitude.eta);
                }
                Err(e) => out.push((
                    Route::All,
                    Out::Text(StatusText {
                        severity: Severity::Error,
                        text: format!("Params: cascade kept: {e}"),
                    }),
                )),
            }
            if let Some((tx, _)) = &self.saver {
                let _ = tx.send(self.session.params.clone());
            }
        }
        let (reference, more) = self.session.tick(t_s, pv);
        out.extend(more);
        if self.session.vehicle.take_engage() {
            self.cascade.reset();
        }
        if recovered {
            self.cascade.reset();
        }
        let (mut cmd, inn) = self.cascade.step(&vs, &reference, dt_s);
        if self.failsafe.is_some() {
            cmd = self.failsafe_cmd;
        }
        if !self.session.vehicle.armed() {
            cmd = ActuatorSetpoint::default(); // neutral surfaces, zero throttle
        }
        self.last = ControllerReport {
            reference,
            u_n_mps2: inn.u_n_mps2,
            s_pos: inn.s_pos,
            bank_cmd_rad: inn.setpoint.bank_rad,
            alpha_cmd_rad: inn.setpoint.alpha_rad,
            saturated: inn.saturated,
            held: inn.held,
            mode: if self.session.vehicle.armed() {
                self.session.vehicle.mode().name()
            } else {
                "DISARMED"
            },
        };
        if let Some(g) = &self.gcs {
            if !out.is_empty() {
                let nav = self.session.nav();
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
                    eta_pos: self.eta.0,
                    eta_att: self.eta.1,
                    mode: self.session.vehicle.mode(),
                    armed: self.session.vehicle.armed(),
                    home_ned_m: self.session.vehicle.home_ned_m(),
                    armable: self.session.vehicle.health.armable(t_s),
                    state_bad: self.failsafe.is_some() || state.crashed,
                    airspeed_target_mps: self.session.vehicle.speed_cmd_mps(nav),
                };
                g.send(OutBatch {
                    telemetry: Some(telemetry),
                    geo: self.geo(),
                    mission_current: self.session.mission.mission_current(),
                    msgs: out,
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
    use crate::guidance::mission::MissionContext;
    use crate::guidance::TrajectoryReference;
    use crate::link::gcs::{GcsStats, Inbound};
    use crate::protocol::commands::{id, CommandIn};
    use crate::protocol::ground::GroundIn;
    use crate::protocol::Endpoint;
    use crate::vehicle::aggregate::Vehicle;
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
        let ctx = MissionContext {
            origin: GeoOrigin::default(),
            home_ned_m: nalgebra::Vector3::zeros(),
        };
        let session = Session::new(
            Vehicle::new(TrajectoryReference::from(&sc.trajectory), ctx),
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
        let c = VehicleController::new(session, af, ctx.origin, Some(handle), None).unwrap();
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
                    crate::vehicle::aggregate::FORCE_ARM_DISARM as f32,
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
