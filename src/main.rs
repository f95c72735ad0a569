//! `ndscd`: the command line.

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "ndscd",
    version,
    about = "Fixed-wing NDSC flight-controller daemon speaking MAVLink (PX4 dialect)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Start the bundled simulator and the daemon; fly the scenario; ground tools can connect.
    Up(ndscd::up::UpArgs),
    /// The daemon alone, against a simulator at an address.
    Run(ndscd::up::RunDaemonArgs),
    /// Headless run writing CSV and a one-line summary.
    Batch(ndscd::batch::BatchArgs),
    /// A grid of batch runs in parallel: one CSV per run and summary.csv (docs/REPRODUCTION.md).
    Sweep(ndscd::sweep::SweepArgs),
    /// The bundled simulator's shell (the same code as the `ndsc-sim` binary), started by `up`.
    #[command(hide = true)]
    Sim(ndsc_sim::shell::RunArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    // Diagnostics (tracing) to stderr, warnings by default, `RUST_LOG` to change.
    ndsc_sim::diag::install_subscriber();
    match cli.cmd {
        Cmd::Up(args) => ndscd::up::run(args),
        Cmd::Run(args) => ndscd::up::run_daemon(args),
        Cmd::Batch(args) => ndscd::batch::run(args),
        Cmd::Sweep(args) => ndscd::sweep::run(args),
        Cmd::Sim(args) => ndsc_sim::shell::run(args),
    }
}
