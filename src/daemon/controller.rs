//! The seam between the loop and the flight code: the [`Controller`] trait and its
//! [`ControllerReport`], the two controllers that fly without ground stations ([`HoldTrim`],
//! [`CascadeController`]) and [`build_controller`], which picks one from the configuration.

use anyhow::Context;
use nalgebra::Vector3;
use ndsc_sim::{Airframe, Scenario};

use crate::airframe_model::NominalAirframe;
use crate::config::ControllerKind;
use crate::flight::{ActuatorSetpoint, Cascade, CascadeConfig, StateSample};
use crate::guidance::{Reference, ReferenceGenerator, TrajectoryReference};

/// The seam between the loop and the flight code: a pure step from state to setpoint, in the
/// project's own types (the loop converts the simulator link's state and command at the edge,
/// src/sim_adapter.rs).
pub trait Controller {
    /// One control step at time `t_s` [s] on `state`, `dt_s` [s] after the previous one.
    fn step(&mut self, t_s: f64, state: &StateSample, dt_s: f64) -> ActuatorSetpoint;

    /// What the last step computed, for logs and the status line.
    fn report(&self) -> ControllerReport {
        ControllerReport::default()
    }

    /// Short name for logs.
    fn name(&self) -> &'static str;
}

/// A controller's figures after one step (zeros where a controller has nothing to say).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerReport {
    /// The reference tracked at this step.
    pub reference: Reference,
    /// Position-loop command `u_n`, NED [m/s^2].
    pub u_n_mps2: Vector3<f64>,
    /// Position-loop `s` per NED axis.
    pub s_pos: Vector3<f64>,
    /// Commanded bank [rad].
    pub bank_cmd_rad: f64,
    /// Commanded angle of attack [rad].
    pub alpha_cmd_rad: f64,
    /// Aileron, elevator, rudder, throttle at a limit.
    pub saturated: [bool; 4],
    /// The command was held (bad input).
    pub held: bool,
    /// The flight mode's name when a vehicle flies it ("" = the scenario's trajectory, OFFBOARD).
    pub mode: &'static str,
    /// The land detector's state ("ON_GROUND", "IN_AIR", ...; "" without a vehicle).
    pub landed: &'static str,
}

/// Holds one command (the simulator's trim), reporting the scenario's reference so errors can
/// still be logged. The loop's stand-in controller and a test fixture.
pub struct HoldTrim {
    cmd: ActuatorSetpoint,
    reference: TrajectoryReference,
    last: ControllerReport,
}

impl HoldTrim {
    /// Holds `cmd`; reports `reference`.
    pub fn new(cmd: ActuatorSetpoint, reference: TrajectoryReference) -> Self {
        Self {
            cmd,
            reference,
            last: ControllerReport::default(),
        }
    }
}

impl Controller for HoldTrim {
    fn step(&mut self, t_s: f64, _state: &StateSample, _dt_s: f64) -> ActuatorSetpoint {
        self.last.reference = self.reference.sample(t_s);
        self.cmd
    }

    fn report(&self) -> ControllerReport {
        self.last
    }

    fn name(&self) -> &'static str {
        "hold-trim"
    }
}

/// The flight cascade (`crate::flight`) tracking the scenario's trajectory: the adapter from
/// the loop's seam to `Cascade::step(&VehicleState, &Reference, dt)`, the same calls as batch.
pub struct CascadeController {
    cascade: Cascade<NominalAirframe>,
    reference: TrajectoryReference,
    last: ControllerReport,
}

impl CascadeController {
    /// Builds the cascade from its configuration and the airframe it flies.
    pub fn new(
        config: &CascadeConfig,
        airframe: Airframe,
        reference: TrajectoryReference,
    ) -> anyhow::Result<Self> {
        let model = NominalAirframe::new(airframe, &config.limits);
        Ok(Self {
            cascade: Cascade::new(config, model).context("building the cascade")?,
            reference,
            last: ControllerReport::default(),
        })
    }
}

impl Controller for CascadeController {
    fn step(&mut self, t_s: f64, state: &StateSample, dt_s: f64) -> ActuatorSetpoint {
        let r = self.reference.sample(t_s);
        let (cmd, inn) = self.cascade.step(&state.vehicle, &r, dt_s);
        self.last = ControllerReport {
            reference: r,
            u_n_mps2: inn.u_n_mps2,
            s_pos: inn.s_pos,
            bank_cmd_rad: inn.setpoint.bank_rad,
            alpha_cmd_rad: inn.setpoint.alpha_rad,
            saturated: inn.saturated,
            held: inn.held,
            mode: "",
            landed: "",
        };
        cmd
    }

    fn report(&self) -> ControllerReport {
        self.last
    }

    fn name(&self) -> &'static str {
        "cascade"
    }
}

/// Builds the configured controller. `controller_toml` is a TOML text with a `[controller]`
/// table (None = the compiled-in defaults).
pub fn build_controller(
    kind: ControllerKind,
    controller_toml: Option<&str>,
    airframe: Airframe,
    scenario: &Scenario,
) -> anyhow::Result<Box<dyn Controller>> {
    let reference = TrajectoryReference::from(&scenario.trajectory);
    Ok(match kind {
        ControllerKind::HoldTrim => {
            // The daemon's own copy of the model gives it the same trim the simulator starts in.
            let trim = ndsc_sim::Simulator::new(airframe, scenario)
                .context("trimming for the hold-trim controller")?
                .trim_command();
            Box::new(HoldTrim::new(trim.into(), reference))
        }
        ControllerKind::Cascade => {
            let config = match controller_toml {
                Some(t) => CascadeConfig::from_toml(t).context("[controller]")?,
                None => CascadeConfig::default(),
            };
            config.validate().context("[controller]")?;
            Box::new(CascadeController::new(&config, airframe, reference)?)
        }
    })
}
