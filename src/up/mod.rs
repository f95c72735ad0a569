//! `ndscd up` (the bundled simulator as a child process plus the daemon, over real UDP on
//! loopback) and `ndscd run` (the daemon alone against a simulator at an address).
//!
//! Which simulator binary `up` starts: by default this very executable with its hidden `sim`
//! subcommand, which runs the same `ndsc_sim::shell::run` as the `ndsc-sim` binary. So
//! `cargo run --release -- up` works on a clean checkout (cargo builds only the `ndscd` binary
//! for `cargo run`), the simulator can never be a stale build of another version, and it is
//! still a separate process talking real UDP. `--sim-bin PATH` starts another binary instead
//! (e.g. `target/release/ndsc-sim`, built with `cargo build --release --workspace`); it gets
//! `run` and the same arguments.
//!
//! The child binds 127.0.0.1:0 and prints `ndsc-sim listening <addr>` as its first stdout line;
//! `up` reads it (bounded wait) and connects there. The child gets `--exit-on-stdin-eof` with a
//! pipe on stdin, so it also exits if `up` dies without cleaning up; normally a guard kills and
//! reaps it on every exit path.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `args.rs` | the command-line arguments ([`UpArgs`], [`RunDaemonArgs`], [`GroundArgs`]) |
//! | `commands.rs` | the two subcommands' entry points ([`run`], [`run_daemon`]) |
//! | `sim_child.rs` | the simulator child process ([`SimChild`]) |
//! | `flight.rs` | the wiring of one flight: autopilot, mission, ground links, sinks, loop |
//! | `fleet.rs` | the wiring of a fleet's flight (`--vehicles N`): per vehicle its autopilot, router, parameters and logs; shared links, one loop |
//! | `status.rs` | the live status lines ([`StatusLine`], a fleet's [`FleetStatus`]) |
//! | `signals.rs` | Ctrl-C and SIGTERM ([`shutdown_signal`]) |

mod args;
mod commands;
mod fleet;
mod flight;
mod signals;
mod sim_child;
mod status;

pub use args::{GroundArgs, RunDaemonArgs, UpArgs};
pub use commands::{run, run_daemon};
pub use fleet::{offset_port, vehicle_state_dir};
pub use flight::{scenario_autopilot, scenario_origin, scenario_runway};
pub use signals::shutdown_signal;
pub use sim_child::SimChild;
pub use status::{FleetStatus, StatusLine};

/// The configuration file read when `--config` is not given (if it exists).
pub const DEFAULT_CONFIG: &str = "configs/ndscd.toml";
