//! `configs/ndscd.toml`: links, rates, time mode, logs and the controller section.
//!
//! Every table and field has a default, so a file only says what differs. The `[controller]`
//! table belongs to the flight cascade (`crate::flight::CascadeConfig::from_toml` reads it from
//! the same text); here it is kept as an opaque TOML value so the cascade can grow without this
//! file changing.
// Untrusted bytes (network, files) must never panic here: a bad file is an error, not a crash.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Errors reading the daemon configuration.
#[derive(Debug, thiserror::Error)]
pub enum DaemonConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {cause}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        cause: std::io::Error,
    },
    /// Not valid TOML for this configuration.
    #[error("{path}: {cause}")]
    Parse {
        /// File.
        path: PathBuf,
        /// Cause.
        cause: toml::de::Error,
    },
    /// A value outside its range.
    #[error("config field `{field}` is invalid: {rule}")]
    Invalid {
        /// Field.
        field: &'static str,
        /// Rule broken.
        rule: String,
    },
}

/// How the daemon keeps time: lockstep with the simulator, or the monotonic clock.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TimeMode {
    /// Own monotonic clock; the loop samples the latest state.
    Realtime,
    /// One tick per state from the simulator; time from its stamps.
    #[default]
    Lockstep,
}

/// What starts a real-time tick (`[loop] realtime_trigger`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RealtimeTrigger {
    /// A new state from the simulator (at most one tick per period of state time; a tick on
    /// the latest state after 1.5 periods without one), as PX4's controllers run on the arrival
    /// of their sensor data: the state's age at the tick is the loop's own latency.
    #[default]
    State,
    /// A free-running timer at the loop rate sampling the latest state: the state waits up to a
    /// period for its tick.
    Timer,
}

/// Which controller the loop runs.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The flight cascade of `[controller]` tracking the scenario's trajectory.
    #[default]
    Cascade,
    /// Holds the simulator's trim command (neutral test controller).
    HoldTrim,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonConfig {
    /// Scenario whose trajectory is flown (in a file: relative to that file).
    pub scenario: PathBuf,
    /// Time.
    pub time: TimeConfig,
    /// The control loop.
    #[serde(rename = "loop")]
    pub control_loop: LoopConfig,
    /// The simulator link.
    pub sim_link: SimLinkConfig,
    /// Ground-station links.
    pub gcs_link: GcsLinkConfig,
    /// Persistent state (the parameter file).
    pub state: StateConfig,
    /// Logs.
    pub logs: LogsConfig,
    /// MAVLink 2 signing on the ground links.
    pub signing: SigningConfig,
    /// The cascade's section, opaque here.
    pub controller: Option<toml::Value>,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        Self {
            scenario: PathBuf::from("configs/scenarios/helix.toml"),
            time: TimeConfig::default(),
            control_loop: LoopConfig::default(),
            sim_link: SimLinkConfig::default(),
            gcs_link: GcsLinkConfig::default(),
            state: StateConfig::default(),
            logs: LogsConfig::default(),
            signing: SigningConfig::default(),
            controller: None,
        }
    }
}

/// `[signing]`: MAVLink 2 message signing of the ground links (off unless a key is given).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SigningConfig {
    /// File of the 32-byte secret key (64 hex digits), not world-readable. When set, commands,
    /// mode changes, setpoints, parameter sets and mission writes must be signed with it.
    pub key_file: Option<PathBuf>,
}

/// `[time]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TimeConfig {
    /// `lockstep` or `realtime`.
    pub mode: TimeMode,
    /// Lockstep pacing, multiple of real time (0 = as fast as possible); passed to the simulator
    /// that `ndscd up` starts.
    pub speed: f64,
}

impl Default for TimeConfig {
    fn default() -> Self {
        Self {
            mode: TimeMode::Lockstep,
            speed: 1.0,
        }
    }
}

/// `[loop]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct LoopConfig {
    /// Control rate [Hz], 50..=1000.
    pub rate_hz: f64,
    /// Controller.
    pub controller: ControllerKind,
    /// Lockstep: resend the last command when no new state came for this long [ms, wall].
    pub retransmit_ms: u64,
    /// Give up when the simulator is silent this long [s, wall].
    pub sim_timeout_s: f64,
    /// Real-time mode: what starts a tick.
    pub realtime_trigger: RealtimeTrigger,
    /// SCHED_FIFO priority of the loop thread and of the simulator `up` starts (1..=99; 0 =
    /// ordinary scheduling). Needs CAP_SYS_NICE or an RLIMIT_RTPRIO allowance; refused, both
    /// warn and run on.
    pub rt_priority: u8,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            controller: ControllerKind::Cascade,
            retransmit_ms: 200,
            sim_timeout_s: 5.0,
            realtime_trigger: RealtimeTrigger::State,
            rt_priority: 0,
        }
    }
}

/// `[sim_link]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SimLinkConfig {
    /// The simulator's address.
    pub address: SocketAddr,
    /// Our socket (port 0 = ephemeral).
    pub bind: SocketAddr,
    /// Our system id on this link.
    pub system_id: u8,
    /// Our component id on this link.
    pub component_id: u8,
}

impl Default for SimLinkConfig {
    fn default() -> Self {
        Self {
            address: SocketAddr::from(([127, 0, 0, 1], 14560)),
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            system_id: 1,
            component_id: 1,
        }
    }
}

/// `[gcs_link]`: the ground links (the GCS link and the API link). Each also answers any peer
/// that sends it a valid frame.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct GcsLinkConfig {
    /// Serve the ground links.
    pub enabled: bool,
    /// Where ground-station telemetry goes (QGroundControl, MAVProxy, pymavlink listen here).
    pub gcs_address: SocketAddr,
    /// The GCS link's own socket (a busy port falls back to an ephemeral one, said on stderr).
    pub gcs_bind: SocketAddr,
    /// Where the API link goes (MAVSDK's `udp://:14540` / `udpin://0.0.0.0:14540`).
    pub api_address: SocketAddr,
    /// The API link's own socket.
    pub api_bind: SocketAddr,
}

impl Default for GcsLinkConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            gcs_address: SocketAddr::from(([127, 0, 0, 1], 14550)),
            gcs_bind: SocketAddr::from(([127, 0, 0, 1], 18570)),
            api_address: SocketAddr::from(([127, 0, 0, 1], 14540)),
            api_bind: SocketAddr::from(([127, 0, 0, 1], 14580)),
        }
    }
}

/// `[state]`: where persistent state lives.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct StateConfig {
    /// Directory of `params.toml` (created when a parameter is first changed).
    pub dir: PathBuf,
}

impl Default for StateConfig {
    fn default() -> Self {
        Self {
            dir: PathBuf::from("state"),
        }
    }
}

/// `[logs]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct LogsConfig {
    /// Directory of `.tlog` and `.csv` files.
    pub dir: PathBuf,
    /// Write a MAVLink `.tlog` of the simulator link.
    pub tlog: bool,
    /// Write a MAVLink `.tlog` of the GCS link, both directions (`<stem>.gcs.tlog`).
    pub gcs_tlog: bool,
    /// Write the controller CSV.
    pub csv: bool,
    /// CSV rows per simulated second [Hz].
    pub csv_rate_hz: f64,
}

impl Default for LogsConfig {
    fn default() -> Self {
        Self {
            dir: PathBuf::from("logs"),
            tlog: true,
            gcs_tlog: true,
            csv: true,
            csv_rate_hz: 50.0,
        }
    }
}

impl DaemonConfig {
    /// Parses and checks configuration text.
    pub fn parse(text: &str) -> Result<Self, DaemonConfigError> {
        let c: Self = toml::from_str(text).map_err(|cause| DaemonConfigError::Parse {
            path: PathBuf::new(),
            cause,
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Reads and checks a configuration file. Relative paths in it (`scenario`, `[state] dir`,
    /// `[logs] dir`, `[signing] key_file`) are resolved against the file's directory
    /// ([`ndsc_sim::paths`]); a field the file leaves out keeps its default, relative to the
    /// current directory.
    pub fn load(path: &Path) -> Result<Self, DaemonConfigError> {
        let text = std::fs::read_to_string(path).map_err(|cause| DaemonConfigError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        let mut c = Self::parse(&text).map_err(|e| match e {
            DaemonConfigError::Parse { cause, .. } => DaemonConfigError::Parse {
                path: path.to_path_buf(),
                cause,
            },
            other => other,
        })?;
        c.resolve_paths(path, &text);
        Ok(c)
    }

    /// Resolves the paths the file at `path` (text `text`) names against its directory.
    fn resolve_paths(&mut self, path: &Path, text: &str) {
        use ndsc_sim::paths::{resolve_input, resolve_output};
        // Which fields the file itself sets (a default stays relative to the current directory).
        let named = toml::from_str::<toml::Table>(text).unwrap_or_default();
        let has = |table: Option<&str>, key: &str| match table {
            None => named.contains_key(key),
            Some(t) => named
                .get(t)
                .and_then(|v| v.as_table())
                .is_some_and(|t| t.contains_key(key)),
        };
        if has(None, "scenario") {
            self.scenario = resolve_input(path, &self.scenario);
        }
        if has(Some("state"), "dir") {
            self.state.dir = resolve_output(path, &self.state.dir);
        }
        if has(Some("logs"), "dir") {
            self.logs.dir = resolve_output(path, &self.logs.dir);
        }
        if let Some(k) = &self.signing.key_file {
            self.signing.key_file = Some(resolve_input(path, k));
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<(), DaemonConfigError> {
        let bad = |field, rule: &str| {
            Err(DaemonConfigError::Invalid {
                field,
                rule: rule.to_string(),
            })
        };
        let r = self.control_loop.rate_hz;
        if !(r.is_finite() && (50.0..=1000.0).contains(&r)) {
            return bad("loop.rate_hz", "must be in [50, 1000] Hz");
        }
        if !(self.time.speed.is_finite() && self.time.speed >= 0.0) {
            return bad(
                "time.speed",
                "must be finite and >= 0 (0 = as fast as possible)",
            );
        }
        if self.control_loop.rt_priority > 99 {
            return bad(
                "loop.rt_priority",
                "must be 0 (off) or a SCHED_FIFO priority 1..=99",
            );
        }
        if !(self.control_loop.sim_timeout_s.is_finite() && self.control_loop.sim_timeout_s > 0.0) {
            return bad("loop.sim_timeout_s", "must be finite and > 0");
        }
        if self.control_loop.retransmit_ms == 0 {
            return bad("loop.retransmit_ms", "must be > 0");
        }
        if !(self.logs.csv_rate_hz.is_finite() && self.logs.csv_rate_hz > 0.0) {
            return bad("logs.csv_rate_hz", "must be finite and > 0");
        }
        Ok(())
    }

    /// The `[controller]` table as TOML text holding a `[controller]` table (empty if absent),
    /// the form `CascadeConfig::from_toml` reads.
    pub fn controller_toml(&self) -> Option<String> {
        let c = self.controller.as_ref()?;
        let mut t = toml::value::Table::new();
        t.insert("controller".into(), c.clone());
        toml::to_string(&toml::Value::Table(t)).ok()
    }
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod tests {
    use super::*;

    const BUNDLED: &str = include_str!("../configs/ndscd.toml");

    #[test]
    fn bundled_config_parses_with_its_controller_section() {
        let c = DaemonConfig::parse(BUNDLED).unwrap();
        assert_eq!(c.control_loop.rate_hz, 250.0);
        assert_eq!(c.time.mode, TimeMode::Lockstep);
        let text = c.controller_toml().expect("controller section");
        crate::flight::CascadeConfig::from_toml(&text)
            .unwrap()
            .validate()
            .unwrap();
    }

    #[test]
    fn bundled_controller_section_is_the_compiled_in_default() {
        let c = DaemonConfig::parse(BUNDLED).unwrap();
        let from_file =
            crate::flight::CascadeConfig::from_toml(&c.controller_toml().unwrap()).unwrap();
        assert_eq!(
            from_file,
            crate::flight::CascadeConfig::default(),
            "configs/ndscd.toml [controller] drifted from src/flight/default_controller.toml"
        );
    }

    #[test]
    fn paths_in_the_file_are_relative_to_it() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let c = DaemonConfig::load(&root.join("configs/ndscd.toml")).unwrap();
        assert_eq!(c.scenario, root.join("configs/scenarios/helix.toml"));
        assert!(c.scenario.exists());
        assert_eq!(c.logs.dir, root.join("logs"));
        assert_eq!(c.state.dir, root.join("state"));
        // A field the file leaves out keeps its default, relative to the current directory.
        let dir = std::env::temp_dir().join(format!("ndscd-config-paths-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("c.toml");
        std::fs::write(&f, "[logs]\ndir = \"out\"\n[signing]\nkey_file = \"/k\"\n").unwrap();
        let c = DaemonConfig::load(&f).unwrap();
        assert_eq!(c.logs.dir, dir.join("out"));
        assert_eq!(c.state.dir, PathBuf::from("state"));
        assert_eq!(c.scenario, DaemonConfig::default().scenario);
        assert_eq!(c.signing.key_file, Some(PathBuf::from("/k")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_file_is_all_defaults() {
        assert_eq!(DaemonConfig::parse("").unwrap(), DaemonConfig::default());
    }

    #[test]
    fn rate_outside_50_to_1000_is_refused_with_the_field() {
        let e = DaemonConfig::parse("[loop]\nrate_hz = 20.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("loop.rate_hz"), "{e}");
        assert!(DaemonConfig::parse("[loop]\nrate_hz = 1000.0\n").is_ok());
    }

    #[test]
    fn realtime_knobs_parse_and_a_priority_over_99_is_refused() {
        let c = DaemonConfig::parse("[loop]\nrealtime_trigger = \"timer\"\nrt_priority = 10\n")
            .unwrap();
        assert_eq!(c.control_loop.realtime_trigger, RealtimeTrigger::Timer);
        assert_eq!(c.control_loop.rt_priority, 10);
        let bundled = DaemonConfig::parse(BUNDLED).unwrap().control_loop;
        assert_eq!(bundled.realtime_trigger, RealtimeTrigger::State);
        assert_eq!(bundled.rt_priority, 0);
        let e = DaemonConfig::parse("[loop]\nrt_priority = 100\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("loop.rt_priority"), "{e}");
        assert!(DaemonConfig::parse("[loop]\nrealtime_trigger = \"gyro\"\n").is_err());
    }

    #[test]
    fn unknown_field_is_refused() {
        assert!(matches!(
            DaemonConfig::parse("[loop]\nrate = 250\n"),
            Err(DaemonConfigError::Parse { .. })
        ));
    }
}
