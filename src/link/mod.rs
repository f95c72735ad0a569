//! The daemon's links, translating MAVLink to and from the project's own types (the only place
//! MAVLink types live in the daemon; the codec and sockets are the `ndsc-link` crate, shared
//! with the simulator's shell).
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `sim_link.rs` | [`SimLink`]: HIL_ACTUATOR_CONTROLS out, the state in as [`SimSample`]s ([`Assembler`], [`AssemblyStats`]) |
//! | `gcs.rs` | the ground links' task: the GCS and API sockets, bounded queues to and from the loop |
//! | `signing.rs` | MAVLink 2 message signing on the ground links: the key file and the check of incoming frames |
//! | `translate.rs` | MAVLink <-> the ground router's types (`crate::protocol::router`) |
//! | `translate_streams.rs` | the telemetry streams as MAVLink frames |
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
