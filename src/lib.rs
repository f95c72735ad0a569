//! ndscd: a fixed-wing flight-controller companion daemon flying nonsingular dynamic surface
//! control (NDSC) at a fixed rate, against the bundled `ndsc-sim` over MAVLink/UDP.
//!
//! Data flows one way down this list: `control` (the laws, pure) -> `guidance` (reference
//! generators, pure) -> `flight` (the cascade, pure) -> `vehicle` -> `protocol` -> `link`
//! (sockets, the only place MAVLink types live) -> `daemon` (the loop and the clock). The pure
//! layers know nothing of the simulator crate: `sim_adapter` converts between its types and
//! ours, `airframe_model` is the nominal model backed by its airframe files.

pub mod airframe_model;
pub mod batch;
pub mod clock;
pub mod config;
pub mod control;
pub mod daemon;
pub mod flight;
pub mod guidance;
pub mod link;
pub mod logs;
pub mod metrics;
pub mod protocol;
pub mod record;
pub mod sim_adapter;
pub mod sweep;
pub mod up;
pub mod vehicle;
