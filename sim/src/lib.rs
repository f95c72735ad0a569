//! `ndsc-sim`: a 6-DOF fixed-wing simulator in the model structure of Beard & McLain, "Small
//! Unmanned Aircraft: Theory and Practice" (the paper's eq. 1), with a MAVLink/UDP shell.
//!
//! Pure physics (no I/O, no clock) everywhere but in `shell/`, the thin I/O layer that serves it
//! over UDP, in the file loaders of `airframe.rs` and `scenario.rs`, and in `diag.rs`.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `types.rs` | the data in and out of the simulator: [`ActuatorCommand`], [`SimState`], [`RigidBodyState`], [`SurfaceDeflections`] |
//! | `airframe.rs` | [`Airframe`]: the airframe files (`configs/airframes/*.toml`), mass to actuator limits |
//! | `scenario.rs` | [`Scenario`]: the scenario files (initial state, wind, sensors, trajectory, duration, seed) |
//! | `atmosphere.rs` | the International Standard Atmosphere |
//! | `aero.rs` | aerodynamic forces and moments in Beard & McLain's structure |
//! | `propulsion.rs` | thrust along body x and the propeller's reaction torque |
//! | `actuators.rs` | actuator dynamics: first-order lag, rate and travel limits |
//! | `wind.rs` | steady wind plus Dryden turbulence |
//! | `ground.rs` | ground contact: landing gear, friction, steering, strike points, crash criteria |
//! | `rigid_body.rs` | the rigid-body equations of motion (the paper's eq. 1) |
//! | `integrator.rs` | the classical fourth-order Runge-Kutta step |
//! | `simulator.rs` | [`Simulator`]: one aircraft advanced at a fixed physics step; [`SimError`] |
//! | `trim.rs` | the trim solver: steady straight or turning flight by Levenberg-Marquardt |
//! | `model.rs` | model services for a controller: the nominal model from the physics' own equations |
//! | `paths.rs` | how a path written inside a file is resolved (relative to that file) |
//! | `diag.rs` | the `tracing` subscriber both binaries install |
//! | `shell/` | the MAVLink/UDP shell: lockstep and real-time serving, sensor noise, the state as MAVLink |
//! | `main.rs` | the `ndsc-sim` binary: the shell and the trim solver on the command line |

pub mod actuators;
pub mod aero;
pub mod airframe;
pub mod atmosphere;
pub mod diag;
pub mod fleet;
pub mod ground;
pub mod integrator;
pub mod model;
pub mod paths;
pub mod propulsion;
pub mod rigid_body;
pub mod scenario;
pub mod shell;
pub mod simulator;
pub mod trim;
pub mod types;
pub mod wind;

pub use airframe::Airframe;
pub use scenario::Scenario;
pub use simulator::{SimError, Simulator};
pub use types::{ActuatorCommand, RigidBodyState, SimState, SurfaceDeflections};
