//! The command-line arguments of `ndscd up` and `ndscd run`.

use std::net::SocketAddr;
use std::path::PathBuf;

use crate::config::{ControllerKind, DaemonConfig, TimeMode};

use super::DEFAULT_CONFIG;

/// Arguments of `ndscd up`.
#[derive(clap::Args, Debug, Clone)]
pub struct UpArgs {
    /// Scenario to fly (the simulator and the daemon read the same file).
    #[arg(long, default_value = "configs/scenarios/helix.toml")]
    pub scenario: PathBuf,
    /// Lockstep pacing, multiple of real time (0 = as fast as possible); default 1, or the
    /// configuration's `[time] speed`.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Simulated seconds to fly (default: the scenario's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Directory for the `.tlog` and `.csv` (default: the configuration's `[logs] dir`).
    #[arg(long)]
    pub log_dir: Option<PathBuf>,
    /// Daemon configuration (default: configs/ndscd.toml if present, else built-in defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Controller (overrides `[loop] controller`).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerKind>,
    /// Control rate [Hz] (overrides `[loop] rate_hz`).
    #[arg(long)]
    pub rate: Option<f64>,
    /// A separate simulator binary (e.g. target/release/ndsc-sim) instead of `ndscd sim`.
    #[arg(long)]
    pub sim_bin: Option<PathBuf>,
    /// Mission file to fly from the start (QGroundControl `.plan` or `QGC WPL 110`), loaded
    /// and validated before anything starts.
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// Aircraft to fly, in one daemon and one simulator process: vehicle i has MAVLink system
    /// id i on the shared GCS link, its own API link (remote and bind ports + i - 1; a bind
    /// port 0 stays ephemeral for each), parameters under `<state dir>/vehicle-i/` and logs
    /// with the suffix `-i`; placed apart by the simulator's fleet rule (docs/GROUND_TOOLS.md).
    #[arg(long, default_value_t = 1,
          value_parser = clap::value_parser!(u8).range(1..=ndsc_sim::fleet::MAX_VEHICLES as i64))]
    pub vehicles: u8,
    #[command(flatten)]
    pub ground: GroundArgs,
    /// No live status line.
    #[arg(long)]
    pub quiet: bool,
}

/// The ground links' flags of `up` and `run`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct GroundArgs {
    /// Ground-station telemetry goes here (default `[gcs_link] gcs_address`, 127.0.0.1:14550).
    #[arg(long, value_name = "ADDR")]
    pub gcs_remote: Option<SocketAddr>,
    /// The API link goes here (default `[gcs_link] api_address`, 127.0.0.1:14540).
    #[arg(long, value_name = "ADDR")]
    pub api_remote: Option<SocketAddr>,
    /// The GCS link's socket (default 127.0.0.1:18570; tests pass 127.0.0.1:0).
    #[arg(long, value_name = "ADDR")]
    pub gcs_bind: Option<SocketAddr>,
    /// The API link's socket (default 127.0.0.1:14580; tests pass 127.0.0.1:0).
    #[arg(long, value_name = "ADDR")]
    pub api_bind: Option<SocketAddr>,
    /// Serve no ground links.
    #[arg(long)]
    pub no_gcs: bool,
    /// Directory of the persistent parameter file (default `[state] dir`, `state/`).
    #[arg(long, value_name = "DIR")]
    pub state_dir: Option<PathBuf>,
}

impl GroundArgs {
    /// Applies the flags to the configuration.
    pub fn apply(&self, cfg: &mut DaemonConfig) {
        let g = &mut cfg.gcs_link;
        if let Some(a) = self.gcs_remote {
            g.gcs_address = a;
        }
        if let Some(a) = self.api_remote {
            g.api_address = a;
        }
        if let Some(a) = self.gcs_bind {
            g.gcs_bind = a;
        }
        if let Some(a) = self.api_bind {
            g.api_bind = a;
        }
        if self.no_gcs {
            g.enabled = false;
        }
        if let Some(d) = &self.state_dir {
            cfg.state.dir = d.clone();
        }
    }
}

/// Arguments of `ndscd run`: the daemon alone against a simulator already running at an
/// address.
#[derive(clap::Args, Debug, Clone)]
pub struct RunDaemonArgs {
    /// Daemon configuration.
    #[arg(long, default_value = DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// The simulator's address (overrides `[sim_link] address`).
    #[arg(long)]
    pub sim: Option<SocketAddr>,
    /// Scenario whose trajectory is flown (overrides `scenario`).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Loop-clock seconds to run (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Directory for the logs (overrides `[logs] dir`).
    #[arg(long)]
    pub log_dir: Option<PathBuf>,
    /// Controller (overrides `[loop] controller`).
    #[arg(long, value_enum)]
    pub controller: Option<ControllerKind>,
    /// Time mode (overrides `[time] mode`); must match the simulator's.
    #[arg(long, value_enum)]
    pub mode: Option<TimeMode>,
    #[command(flatten)]
    pub ground: GroundArgs,
    /// No live status line.
    #[arg(long)]
    pub quiet: bool,
}
