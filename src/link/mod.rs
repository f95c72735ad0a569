//! Sockets and the rust-mavlink codec, translating to and from the project's own types (the
//! only place MAVLink types live; the codec itself is `ndsc_sim::mavudp`, shared with the
//! simulator's shell).
//!
//! - [`sim_link`]: to the simulator (HIL_ACTUATOR_CONTROLS out, state in).
//! - [`gcs`]: the GCS and API links (one task, two sockets, bounded queues to the loop);
//! - [`translate`]: MAVLink <-> the ground router's types (`crate::protocol::router`).
// Untrusted bytes (network, files) must never panic here (DESIGN.md, Bad input and faults).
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
