//! `ndsc-sim`: a 6-DOF fixed-wing simulator in the model structure of Beard & McLain, "Small
//! Unmanned Aircraft: Theory and Practice" (the paper's eq. 1), with a MAVLink/UDP shell.
//!
//! Pure physics (no I/O, no clock) lives in the modules below `types`; `shell` is the thin I/O
//! layer that serves it over UDP.

pub mod actuators;
pub mod aero;
pub mod airframe;
pub mod atmosphere;
pub mod diag;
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
