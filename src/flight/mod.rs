//! The flight cascade of the paper's section 4, pure: position loop (eq. 19) -> mapping
//! (eqs. 20-24, or coordinated flight) -> thrust loop and attitude loop (eq. 1 in strict-feedback
//! form) -> allocation to the surfaces. docs/CASCADE.md explains the gains.
//!
//! Pure means: no simulator, MAVLink or async types, no sockets, files or clock. The state comes
//! in as [`VehicleState`], the airframe as an [`AircraftModel`], the command goes out as an
//! [`ActuatorSetpoint`]; the adapters to the simulator's types and the simulator-backed model
//! live at the edge (src/sim_adapter.rs, src/airframe_model.rs). tools/test.sh checks the
//! imports.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `state.rs` | [`VehicleState`], the controller's view of the aircraft; [`StateSample`], what a controller receives per tick |
//! | `actuators.rs` | [`ActuatorSetpoint`] (normalised roll, pitch, yaw, throttle, PX4 signs) and [`SurfaceDeflections`] (the model's signs) |
//! | `model.rs` | [`AircraftModel`]: the nominal model the cascade inverts; [`FlightLimits`], [`MomentModel`] |
//! | `position.rs` | position loop, eq. (19), NDSC/DSC/BSC, climb/descent guard |
//! | `position_filter.rs` | complementary position filter ahead of the position loop (ours) |
//! | `mapping/` | `u_n` -> attitude, rate and thrust setpoint: eqs. 20-24 (`paper.rs`) or coordinated flight (`coordinated.rs`) |
//! | `thrust.rs` | thrust loop: feed-forward thrust + along-track acceleration correction -> throttle |
//! | `attitude_error.rs` | `e = 2 vec(q_dn (x) q_nb)`, shortest path |
//! | `attitude.rs` | attitude loop, eq. (1) rotation in strict-feedback form |
//! | `allocation.rs` | torque -> aileron, elevator, rudder through the 3x3 effectiveness |
//! | `dirty_derivative.rs` | the filtered ("dirty") derivative behind the rate estimates |
//! | `config.rs`, `default_controller.toml` | the `[controller]` section, [`LimitsConfig`] |
//! | `cascade.rs` | [`Cascade`]: the whole chain, non-finite guard, [`CascadeInternals`] |
//! | `ground_roll.rs` | the ground-roll controller: a Stanley-type steering law on the runway line, wings level, pitch hold, throttle and brake |

pub mod actuators;
pub mod allocation;
pub mod attitude;
pub mod attitude_error;
pub mod cascade;
pub mod config;
pub mod dirty_derivative;
pub mod ground_roll;
pub mod mapping;
pub mod model;
pub mod position;
pub mod position_filter;
pub mod state;
pub mod thrust;

pub use actuators::{ActuatorSetpoint, SurfaceDeflections};
pub use cascade::{Cascade, CascadeInternals};
pub use config::{CascadeConfig, ConfigError, LimitsConfig};
pub use mapping::MappingKind;
pub use model::{AircraftModel, FlightLimits, MomentModel};
pub use state::{StateSample, VehicleState};
