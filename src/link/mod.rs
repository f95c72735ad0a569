//! The daemon's links, translating MAVLink to and from the project's own types (the only place
//! MAVLink types live in the daemon; the codec and sockets are the `ndsc-link` crate, shared
//! with the simulator's shell).
//!
//! - [`sim_link`]: to the simulator (HIL_ACTUATOR_CONTROLS out, state in).
//! - [`gcs`]: the GCS and API links (one task, two sockets, bounded queues to the loop);
//! - [`translate`]: MAVLink <-> the ground session's types (`crate::protocol::ground`).
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

pub mod gcs;
pub mod signing;
pub mod sim_link;
pub mod translate;
pub mod translate_streams;

pub use sim_link::{Assembler, AssemblyStats, SimEvent, SimEvents, SimLink, SimSample};
