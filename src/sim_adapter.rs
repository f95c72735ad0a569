//! The edge between the pure layers (`flight`, `guidance`, `control`) and the simulator crate:
//! every conversion between the project's types and `ndsc-sim`'s, in one place, used by the
//! daemon loop, `batch`, `sweep` and the tests that fly the simulator.
//!
//! - [`VehicleState`] and [`StateSample`] from the simulator's truth [`SimState`];
//! - [`ActuatorSetpoint`] <-> [`ActuatorCommand`] (the same PX4 channels, field by field);
//! - the flight code's [`SurfaceDeflections`] <-> the simulator's (the same sign convention);
//! - [`TrajectoryReference`] from a scenario's [`Trajectory`] (the scenario file format stays
//!   the simulator's, which loads it; guidance knows only its own generators).
//!
//! The conversions copy fields and compute nothing, so a run through them gives bit-identical
//! numbers to one without.

use ndsc_sim::scenario::Trajectory;
use ndsc_sim::{ActuatorCommand, SimState};

use crate::flight::{ActuatorSetpoint, StateSample, SurfaceDeflections, VehicleState};
use crate::guidance::{Helix, Loiter, TrajectoryReference};

impl From<&SimState> for VehicleState {
    /// The controller's view of the simulator's truth (exact state).
    fn from(s: &SimState) -> Self {
        Self {
            pos_ned_m: s.body.pos_ned_m,
            vel_ned_mps: s.vel_ned_mps,
            q_nb: s.body.q_nb,
            omega_body_radps: s.body.omega_body_radps,
            airspeed_mps: s.airspeed_mps,
            alpha_rad: s.alpha_rad,
            beta_rad: s.beta_rad,
            air_density_kgpm3: s.air_density_kgpm3,
        }
    }
}

impl From<&SimState> for StateSample {
    /// The sample the controller seam delivers, from the simulator's truth.
    fn from(s: &SimState) -> Self {
        Self {
            time_s: s.time_s,
            vehicle: VehicleState::from(s),
            wind_ned_mps: s.wind_ned_mps,
            crashed: s.crashed,
        }
    }
}

impl From<ActuatorSetpoint> for ActuatorCommand {
    /// The simulator's command for a setpoint (the same PX4 channels and the brake).
    fn from(c: ActuatorSetpoint) -> Self {
        Self {
            roll: c.roll,
            pitch: c.pitch,
            yaw: c.yaw,
            throttle: c.throttle,
            brake: c.brake,
        }
    }
}

impl From<ActuatorCommand> for ActuatorSetpoint {
    /// A simulator command (its trim, say) as the flight code's setpoint.
    fn from(c: ActuatorCommand) -> Self {
        Self {
            roll: c.roll,
            pitch: c.pitch,
            yaw: c.yaw,
            throttle: c.throttle,
            brake: c.brake,
        }
    }
}

/// The simulator's deflections for the flight code's (the same sign convention).
pub fn sim_surfaces(s: &SurfaceDeflections) -> ndsc_sim::SurfaceDeflections {
    ndsc_sim::SurfaceDeflections {
        aileron_rad: s.aileron_rad,
        elevator_rad: s.elevator_rad,
        rudder_rad: s.rudder_rad,
    }
}

/// The flight code's deflections for the simulator's.
pub fn flight_surfaces(s: &ndsc_sim::SurfaceDeflections) -> SurfaceDeflections {
    SurfaceDeflections {
        aileron_rad: s.aileron_rad,
        elevator_rad: s.elevator_rad,
        rudder_rad: s.rudder_rad,
    }
}

impl From<&Trajectory> for TrajectoryReference {
    /// The generator for a scenario's trajectory.
    fn from(t: &Trajectory) -> Self {
        match *t {
            Trajectory::Helix {
                radius_m,
                omega_radps,
                climb_mps,
                h0_m,
                center_ne_m,
                phase_rad,
            } => TrajectoryReference::Helix(Helix {
                radius_m,
                omega_radps,
                climb_mps,
                h0_m,
                center_ne_m,
                phase_rad,
            }),
            Trajectory::Loiter {
                center_ne_m,
                radius_m,
                alt_m,
                speed_mps,
            } => TrajectoryReference::Loiter(Loiter {
                center_ne_m,
                radius_m,
                alt_m,
                speed_mps,
                phase_rad: 0.0,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::ReferenceGenerator;
    use nalgebra::Vector3;

    #[test]
    fn builds_the_helix_of_the_bundled_scenario() {
        let s =
            ndsc_sim::scenario::Scenario::parse(include_str!("../configs/scenarios/helix.toml"))
                .unwrap();
        let TrajectoryReference::Helix(h) = TrajectoryReference::from(&s.trajectory) else {
            panic!("the bundled scenario flies a helix");
        };
        assert_eq!(h.radius_m, 1000.0);
        assert_eq!(h.sample(0.0).pos_ned_m, Vector3::new(1000.0, 0.0, -100.0));
    }

    #[test]
    fn setpoint_and_command_carry_the_same_channels() {
        let sp = ActuatorSetpoint {
            roll: 0.1,
            pitch: -0.2,
            yaw: 0.3,
            throttle: 0.4,
            brake: 0.5,
        };
        let c = ActuatorCommand::from(sp);
        assert_eq!(
            (c.roll, c.pitch, c.yaw, c.throttle, c.brake),
            (0.1, -0.2, 0.3, 0.4, 0.5)
        );
        assert_eq!(ActuatorSetpoint::from(c), sp);
        let s = SurfaceDeflections {
            aileron_rad: 0.01,
            elevator_rad: -0.02,
            rudder_rad: 0.03,
        };
        assert_eq!(flight_surfaces(&sim_surfaces(&s)), s);
    }
}
