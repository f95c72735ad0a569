//! The autopilot and the flight cascade per tick, in one place the daemon's loop and the
//! headless runs can share: a changed parameter set reconfigures the cascade, the autopilot's
//! reference is tracked, the laws are reset on engage and at the end of a failsafe, and the
//! output is replaced when disarmed (neutral) or in the bad-state failsafe (trim).
//!
//! On the wheels (the autopilot's step carries a [`GroundRoll`](crate::guidance::runway::GroundRoll):
//! a takeoff's ground roll and rotation, a landing's roll-out) the ground-roll controller
//! (`flight::ground_roll`) flies instead of the cascade: steering on the line with the yaw
//! channel, wings level and the phase's pitch attitude by its own PD terms, throttle, brake.
//! The cascade still steps on a reference at the aircraft (its errors zero, its output unused)
//! and is reset when it takes over at the climb-out. Parked (armed and landed, nothing flown on
//! the wheels): neutral surfaces, zero throttle, full brake.

use anyhow::Context;
use ndsc_sim::Airframe;

use crate::airframe_model::NominalAirframe;
use crate::flight::ground_roll::{GroundRollController, GroundRollGains};
use crate::flight::{ActuatorSetpoint, Cascade, CascadeConfig, CascadeInternals, VehicleState};
use crate::guidance::Reference;
use crate::protocol::Severity;
use crate::vehicle::autopilot::{Autopilot, Event, Override};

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

/// What one pilot tick produced.
#[derive(Clone, Debug)]
pub struct PilotStep {
    /// The command to send (overrides applied).
    pub cmd: ActuatorSetpoint,
    /// The reference flown.
    pub reference: Reference,
    /// The cascade's internals of this tick.
    pub internals: CascadeInternals,
    /// What to report, in order.
    pub events: Vec<Event>,
    /// The parameter set changed since the last tick (the shell saves it).
    pub params_changed: bool,
}

/// Least time between two Assumption-1 warnings of one loop [s]: the condition holds on runs of
/// consecutive ticks (at engage, at integral zero crossings, or on every tick when tau is too
/// small for the rate), and one STATUSTEXT per run is what a pilot can read.
pub const ASSUMPTION1_WARNING_INTERVAL_S: f64 = 10.0;

/// The warning text for Assumption 1 broken in `loop_name` ("pos" or "att"): `max |eps'|`
/// (`unit`) against `eta`, at most 50 characters (one STATUSTEXT).
pub fn assumption1_text(loop_name: &str, eps_rate: f64, unit: &str, eta: f64) -> String {
    format!("Assumption 1: {loop_name} |eps'| {eps_rate:.3} {unit} > eta {eta}")
}

/// The autopilot and the cascade flying its reference.
pub struct Pilot {
    autopilot: Autopilot,
    cascade: Cascade<NominalAirframe>,
    airframe: Airframe,
    params_generation: u64,
    failsafe_cmd: ActuatorSetpoint,
    /// `eta` of the position and attitude laws, of the parameter set in force.
    eta: (f64, f64),
    /// When the last Assumption-1 warning of the position / attitude loop was raised [s].
    last_assumption1_warning_s: [Option<f64>; 2],
    /// The ground-roll law (its integral), reset whenever nothing is flown on the wheels.
    ground: GroundRollController,
}

impl Pilot {
    /// Flies `autopilot` with the cascade of its registry's values on `airframe`; the failsafe
    /// output is the trim at FW_AIRSPD_TRIM.
    pub fn new(autopilot: Autopilot, airframe: Airframe) -> anyhow::Result<Self> {
        let cascade = build(&autopilot.params().cascade_config(), &airframe)?;
        Ok(Self::with_cascade(autopilot, cascade, airframe))
    }

    /// Flies `autopilot` with a cascade built elsewhere (the batch's, with its command-line
    /// overrides); `airframe` is the one a parameter change rebuilds the nominal model of.
    pub fn with_cascade(
        autopilot: Autopilot,
        cascade: Cascade<NominalAirframe>,
        airframe: Airframe,
    ) -> Self {
        let config = autopilot.params().cascade_config();
        let trim_mps = autopilot
            .params()
            .get("FW_AIRSPD_TRIM")
            .map_or(50.0, |v| v.as_f64());
        Self {
            failsafe_cmd: failsafe_command(&airframe, trim_mps),
            params_generation: autopilot.params().generation(),
            autopilot,
            cascade,
            airframe,
            eta: (config.position.eta, config.attitude.eta),
            last_assumption1_warning_s: [None; 2],
            ground: GroundRollController::new(GroundRollGains::default()),
        }
    }

    /// The autopilot.
    pub fn autopilot(&self) -> &Autopilot {
        &self.autopilot
    }

    /// The autopilot (observe, apply).
    pub fn autopilot_mut(&mut self) -> &mut Autopilot {
        &mut self.autopilot
    }

    /// The output while the state is stale or not finite (armed).
    pub fn failsafe_command(&self) -> ActuatorSetpoint {
        self.failsafe_cmd
    }

    /// `eta` of the position and attitude laws in force.
    pub fn eta(&self) -> (f64, f64) {
        self.eta
    }

    /// The tick at `now_s` [s] on `vs`, `dt_s` [s] after the last (after the autopilot observed
    /// this tick's state and the ground's commands were applied).
    pub fn step(&mut self, now_s: f64, vs: &VehicleState, dt_s: f64) -> PilotStep {
        let mut events = Vec::new();
        let generation = self.autopilot.params().generation();
        let params_changed = generation != self.params_generation;
        if params_changed {
            self.params_generation = generation;
            let config = self.autopilot.params().cascade_config();
            // Reconfigure, not rebuild: the laws keep their integrals and filters, so a new
            // gain takes effect on this tick without an engage transient.
            let model = NominalAirframe::new(self.airframe.clone(), &config.limits);
            match self.cascade.reconfigure(&config, model) {
                Ok(()) => self.eta = (config.position.eta, config.attitude.eta),
                Err(e) => events.push(Event::Text(
                    Severity::Error,
                    format!("Params: cascade kept: {e}"),
                )),
            }
        }
        let step = self.autopilot.step(now_s);
        if step.events.contains(&Event::ResetLaws) {
            self.cascade.reset();
        }
        events.extend(step.events);
        let (cmd, internals) = self.cascade.step(vs, &step.reference, dt_s);
        // Assumption 1 (`max |eps'| <= eta`) broken while the laws fly: a warning for the
        // ground, at most one per loop per ASSUMPTION1_WARNING_INTERVAL_S.
        if step.output == Override::None {
            let loops = [
                ("pos", internals.pos_eps_rate_max, "m/s2", self.eta.0),
                ("att", internals.att_eps_rate_max, "rad/s2", self.eta.1),
            ];
            for (i, (name, eps, unit, eta)) in loops.into_iter().enumerate() {
                let Some(last) = self.last_assumption1_warning_s.get_mut(i) else {
                    continue;
                };
                let due = last.is_none_or(|t| now_s - t >= ASSUMPTION1_WARNING_INTERVAL_S);
                if internals.eta_exceeded.get(i) == Some(&true) && due {
                    *last = Some(now_s);
                    events.push(Event::Text(
                        Severity::Warning,
                        assumption1_text(name, eps, unit, eta),
                    ));
                }
            }
        }
        let cmd = match step.output {
            Override::None => cmd,
            Override::FailsafeTrim => self.failsafe_cmd,
            Override::ThrottleCut => ActuatorSetpoint {
                throttle: 0.0,
                ..cmd
            },
            // PX4's climb-out: the takeoff throttle (RWTO_MAX_THR).
            Override::TakeoffThrottle => ActuatorSetpoint {
                throttle: self
                    .autopilot
                    .params()
                    .get("RWTO_MAX_THR")
                    .map_or(1.0, |v| v.as_f64()),
                ..cmd
            }
            .sanitized(),
            Override::Neutral => ActuatorSetpoint::default(), // neutral surfaces, zero throttle
            Override::Parked => ActuatorSetpoint {
                brake: 1.0,
                ..ActuatorSetpoint::default()
            },
        };
        let cmd = match (&step.ground_roll, step.output) {
            (Some(g), Override::None) => self.ground.step(vs, g, dt_s).0,
            _ => {
                self.ground.reset();
                cmd
            }
        };
        PilotStep {
            cmd,
            reference: step.reference,
            internals,
            events,
            params_changed,
        }
    }
}
