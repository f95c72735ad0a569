//! `ndsc-sim`: the simulator on its own (MAVLink/UDP shell) and its trim solver.

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "ndsc-sim",
    version,
    about = "6-DOF fixed-wing simulator speaking MAVLink over UDP"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    /// With no subcommand, `ndsc-sim --airframe ... --scenario ...` runs the simulator.
    #[command(flatten)]
    run: ndsc_sim::shell::RunArgs,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run the simulator and serve its state over MAVLink/UDP.
    Run(ndsc_sim::shell::RunArgs),
    /// Solve straight or turning trim and print one JSON object.
    Trim(ndsc_sim::trim::TrimArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    ndsc_sim::diag::install_subscriber();
    match cli.cmd {
        Some(Cmd::Run(args)) => ndsc_sim::shell::run(args),
        Some(Cmd::Trim(args)) => ndsc_sim::trim::run_cli(args),
        None => ndsc_sim::shell::run(cli.run),
    }
}
