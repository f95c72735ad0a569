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

use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use ndsc_sim::{Airframe, Scenario};

use crate::config::{ControllerKind, DaemonConfig, TimeMode};
use crate::daemon::{
    build_controller, run_loop, Controller, LoopParams, LoopStats, StopReason, VehicleController,
};
use crate::flight::CascadeConfig;
use crate::guidance::geo::GeoOrigin;
use crate::guidance::TrajectoryReference;
use crate::link::gcs::{self, GcsAddrs};
use crate::link::SimLink;
use crate::logs::{CsvSink, TlogSink};
use crate::metrics::ErrorStats;
use crate::protocol::router::Router;
use crate::record::{Sinks, TickRecord, TickSink};
use crate::vehicle::params::{load_startup, Persister};
use crate::vehicle::{Autopilot, Frame};

/// The configuration file read when `--config` is not given (if it exists).
pub const DEFAULT_CONFIG: &str = "configs/ndscd.toml";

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

/// Arguments of `ndscd run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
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

/// The simulator child process; killed and reaped on drop.
pub struct SimChild {
    child: Child,
    _stdin: Option<ChildStdin>,
    /// The address the simulator bound.
    pub addr: SocketAddr,
}

impl SimChild {
    /// Starts `program` with `args` (which must include `--bind 127.0.0.1:0` or another
    /// address) and waits up to `timeout` for its `ndsc-sim listening <addr>` line.
    pub fn spawn(program: &Path, args: &[String], timeout: Duration) -> anyhow::Result<Self> {
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("starting the simulator {}", program.display()))?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().context("simulator stdout")?;
        let mut guard = SimChild {
            child,
            _stdin: stdin,
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
        };
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            let mut line = String::new();
            let first = r.read_line(&mut line).map(|_| line.clone());
            let _ = tx.send(first);
            // Keep draining so the child never blocks on a full pipe.
            let mut sink = String::new();
            while matches!(r.read_line(&mut sink), Ok(n) if n > 0) {
                sink.clear();
            }
        });
        let line = match rx.recv_timeout(timeout) {
            Ok(Ok(l)) => l,
            Ok(Err(e)) => bail!("reading the simulator's first line: {e}"),
            Err(_) => {
                if let Ok(Some(st)) = guard.child.try_wait() {
                    bail!("the simulator exited ({st}) before listening");
                }
                bail!("the simulator did not report its address within {timeout:?}");
            }
        };
        let addr = line
            .trim()
            .strip_prefix("ndsc-sim listening ")
            .with_context(|| format!("unexpected first line from the simulator: {line:?}"))?;
        guard.addr = addr
            .parse()
            .with_context(|| format!("address in {line:?}"))?;
        Ok(guard)
    }

    /// The child's process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for SimChild {
    /// Closes the child's stdin (it exits on EOF, printing its counters), gives it a bounded
    /// moment to do so, then kills it; always reaps it.
    fn drop(&mut self) {
        drop(self._stdin.take());
        let deadline = Instant::now() + Duration::from_secs(2);
        while Instant::now() < deadline {
            match self.child.try_wait() {
                Ok(Some(_)) => return,
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                Err(_) => break,
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Resolves when Ctrl-C or SIGTERM arrives (never, if the handlers cannot be installed).
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    r = tokio::signal::ctrl_c() => { if r.is_err() { std::future::pending::<()>().await } }
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                if tokio::signal::ctrl_c().await.is_err() {
                    std::future::pending::<()>().await;
                }
            }
        }
    }
    #[cfg(not(unix))]
    {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}

/// The live status line: about once per wall second; one updating line on a TTY, plain
/// lines otherwise. Also the run's error figures for the closing summary.
pub struct StatusLine {
    tty: bool,
    quiet: bool,
    last: Option<Instant>,
    label: String,
    controller: &'static str,
    open_line: bool,
    err: ErrorStats,
}

impl StatusLine {
    /// `label` says the time mode and speed, e.g. `lockstep x1`.
    pub fn new(label: String, controller: &'static str, quiet: bool) -> Self {
        Self {
            tty: std::io::stdout().is_terminal(),
            quiet,
            last: None,
            label,
            controller,
            open_line: false,
            err: ErrorStats::default(),
        }
    }

    fn end_line(&mut self) {
        if self.open_line {
            println!();
            self.open_line = false;
        }
    }
}

impl TickSink for StatusLine {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let err = rec.pos_err_m();
        self.err.push(err);
        let Some(v) = rec.vehicle else {
            return Ok(());
        };
        if self.quiet
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return Ok(());
        }
        self.last = Some(Instant::now());
        let line = format!(
            "[{}] t={:7.1}s {} ({}) pos err={:7.2} m airspeed={:5.1} m/s{}",
            self.label,
            rec.t_s,
            if v.report.mode.is_empty() {
                "OFFBOARD"
            } else {
                v.report.mode
            },
            self.controller,
            err,
            v.state.airspeed_mps,
            if rec.crashed { " CRASHED" } else { "" }
        );
        let mut out = std::io::stdout().lock();
        if self.tty {
            write!(out, "\r{line}\x1b[K")?;
            self.open_line = true;
        } else {
            writeln!(out, "{line}")?;
        }
        out.flush()?;
        Ok(())
    }

    fn on_sim_text(&mut self, _severity: u8, text: &str) {
        self.end_line();
        println!("simulator: {text}");
    }

    fn finish(&mut self, _stats: &LoopStats) -> anyhow::Result<()> {
        self.end_line();
        if self.err.n > 0 {
            println!(
                "position error: last {:.2} m, RMS over the run {:.2} m, max {:.2} m",
                self.err.last_m,
                self.err.rms_m(),
                self.err.max_m
            );
        }
        Ok(())
    }
}

/// Everything the daemon needs for one flight.
struct Flight<'a> {
    config: &'a DaemonConfig,
    scenario: &'a Scenario,
    airframe: Airframe,
    sim_addr: SocketAddr,
    duration_s: Option<f64>,
    log_dir: PathBuf,
    label: String,
    quiet: bool,
    /// The first stdout line; the ground links' addresses are appended to it as
    /// `| ndscd gcs ADDR api ADDR` (machine-readable: tests and scripts wait for it).
    banner: Option<String>,
}

/// The autopilot, the ground router, the links and the vehicle controller, or None when the
/// ground links are off or the controller is not the cascade.
async fn ground_controller(
    cfg: &DaemonConfig,
    scenario: &Scenario,
    airframe: &Airframe,
) -> anyhow::Result<Option<VehicleController>> {
    if !cfg.gcs_link.enabled || cfg.control_loop.controller != ControllerKind::Cascade {
        return Ok(None);
    }
    let controller = match cfg.controller_toml() {
        Some(t) => CascadeConfig::from_toml(&t).context("[controller]")?,
        None => CascadeConfig::default(),
    };
    let params_path = cfg.state.dir.join("params.toml");
    let (store, issues) = load_startup(&controller, Some(&params_path));
    for i in issues {
        tracing::warn!("parameters: {i}");
    }
    let autopilot = Autopilot::new(
        TrajectoryReference::from(&scenario.trajectory),
        Frame::at(scenario_origin(scenario)),
        store.clone(),
    );
    let router = Router::new();
    let g = &cfg.gcs_link;
    let signing_key = match &cfg.signing.key_file {
        Some(p) => Some(crate::link::signing::load_key(p)?),
        None => None,
    };
    let handle = gcs::start(
        GcsAddrs {
            gcs_bind: g.gcs_bind,
            gcs_remote: Some(g.gcs_address),
            api_bind: g.api_bind,
            api_remote: Some(g.api_address),
            signing_key,
        },
        router.heartbeat(&autopilot, 0.0),
        *autopilot.frame(),
    )
    .await
    .context("binding the ground links")?;
    let persister = Persister::new(params_path, &store);
    Ok(Some(VehicleController::new(
        autopilot,
        router,
        airframe.clone(),
        Some(handle),
        Some(persister),
    )?))
}

/// The scenario's `[origin]` as the daemon's geodetic origin of local NED (the simulator's
/// GLOBAL_POSITION_INT uses the same table).
pub fn scenario_origin(scenario: &Scenario) -> GeoOrigin {
    GeoOrigin {
        lat_deg: scenario.origin.lat_deg,
        lon_deg: scenario.origin.lon_deg,
        alt_m: scenario.origin.alt_m,
    }
}

/// Runs the loop for one flight; returns why it stopped and its figures.
fn fly(f: Flight) -> anyhow::Result<(StopReason, LoopStats)> {
    let cfg = f.config;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("tokio runtime")?;
    let ground = rt.block_on(ground_controller(cfg, f.scenario, &f.airframe))?;
    let addrs = ground.as_ref().and_then(|g| g.addrs());
    match (&f.banner, addrs) {
        (Some(b), Some((g, a))) => println!("{b} | ndscd gcs {g} api {a}"),
        (Some(b), None) => println!("{b}"),
        (None, Some((g, a))) => println!("ndscd gcs {g} api {a}"),
        (None, None) => {}
    }
    let gcs_stats = ground.as_ref().and_then(|g| g.stats());
    let mut ctl: Box<dyn Controller> = match ground {
        Some(g) => Box::new(g),
        None => {
            let controller_toml = cfg.controller_toml();
            build_controller(
                cfg.control_loop.controller,
                controller_toml.as_deref(),
                f.airframe,
                f.scenario,
            )?
        }
    };
    let mut sinks = Sinks::default();
    let base = format!(
        "{}-{}",
        f.scenario.name,
        crate::logs::unix_now_us() / 1_000_000
    );
    let mut paths = Vec::new();
    if cfg.logs.tlog || cfg.logs.csv {
        std::fs::create_dir_all(&f.log_dir)
            .with_context(|| format!("creating {}", f.log_dir.display()))?;
    }
    // A run started in the same second as the last one (a restart) must not truncate its logs.
    let taken = |stem: &str| {
        f.log_dir.join(format!("{stem}.tlog")).exists()
            || f.log_dir.join(format!("{stem}.csv")).exists()
    };
    let mut stem = base.clone();
    let mut k = 0;
    while taken(&stem) {
        k += 1;
        stem = format!("{base}-{k}");
    }
    if cfg.logs.tlog {
        let p = f.log_dir.join(format!("{stem}.tlog"));
        sinks.0.push(Box::new(
            TlogSink::create(&p).with_context(|| format!("creating {}", p.display()))?,
        ));
        paths.push(p);
    }
    if cfg.logs.csv {
        let p = f.log_dir.join(format!("{stem}.csv"));
        let s = CsvSink::create(&p, cfg.control_loop.rate_hz, cfg.logs.csv_rate_hz)
            .with_context(|| format!("creating {}", p.display()))?;
        sinks.0.push(Box::new(s));
        paths.push(p);
    }
    sinks
        .0
        .push(Box::new(StatusLine::new(f.label, ctl.name(), f.quiet)));
    let params = LoopParams {
        mode: cfg.time.mode,
        rate_hz: cfg.control_loop.rate_hz,
        duration_s: f.duration_s,
        retransmit: Duration::from_millis(cfg.control_loop.retransmit_ms),
        sim_timeout: Duration::from_secs_f64(cfg.control_loop.sim_timeout_s),
        trigger: cfg.control_loop.realtime_trigger,
    };
    if cfg.control_loop.rt_priority > 0 {
        if let Err(e) = ndsc_link::rt::set_fifo_priority(cfg.control_loop.rt_priority) {
            tracing::warn!(
                "SCHED_FIFO priority {} refused ({e}); running with ordinary scheduling",
                cfg.control_loop.rt_priority
            );
        }
    }
    if cfg.time.mode == TimeMode::Realtime {
        // 1 us of timer slack instead of 50 us: the timer trigger's deadlines are its jitter.
        if let Err(e) = ndsc_link::rt::set_timer_slack_ns(1_000) {
            tracing::debug!("timer slack: {e}");
        }
    }
    let result = rt.block_on(async {
        let mut link = SimLink::connect(
            cfg.sim_link.bind,
            f.sim_addr,
            cfg.sim_link.system_id,
            cfg.sim_link.component_id,
        )
        .await
        .context("binding the simulator link")?;
        link.capture_frames(cfg.logs.tlog);
        run_loop(
            &mut link,
            ctl.as_mut(),
            &params,
            &mut sinks,
            shutdown_signal(),
        )
        .await
    });
    drop(ctl); // flushes the parameter file, closes the ground links
    for p in &paths {
        println!("log: {}", p.display());
    }
    if let Ok((reason, stats)) = &result {
        println!("stopped ({reason:?}): {}", stats.summary());
    }
    if let Some(s) = gcs_stats {
        if let Ok(s) = s.lock() {
            println!("{}", s.summary());
        }
    }
    result
}

fn load_config(path: Option<&Path>) -> anyhow::Result<DaemonConfig> {
    match path {
        Some(p) => Ok(DaemonConfig::load(p)?),
        None if Path::new(DEFAULT_CONFIG).exists() => {
            Ok(DaemonConfig::load(Path::new(DEFAULT_CONFIG))?)
        }
        None => Ok(DaemonConfig::default()),
    }
}

fn load_scenario(path: &Path) -> anyhow::Result<(Scenario, Airframe)> {
    let scenario = Scenario::load(path).with_context(|| format!("loading {}", path.display()))?;
    // `load` resolved a relative airframe against the scenario file's directory.
    let af = scenario.airframe_path(Path::new("."));
    let airframe = Airframe::load(&af).with_context(|| format!("loading {}", af.display()))?;
    Ok((scenario, airframe))
}

/// Runs `ndscd up`.
pub fn run(args: UpArgs) -> anyhow::Result<()> {
    let mut cfg = load_config(args.config.as_deref())?;
    if let Some(k) = args.controller {
        cfg.control_loop.controller = k;
    }
    if let Some(r) = args.rate {
        cfg.control_loop.rate_hz = r;
    }
    cfg.time.speed = args.speed.unwrap_or(cfg.time.speed);
    args.ground.apply(&mut cfg);
    cfg.validate()?;
    let (scenario, airframe) = load_scenario(&args.scenario)?;
    let duration = args.duration.unwrap_or(scenario.duration_s);
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--duration must be > 0"
    );
    if let Some(p) = &args.mission {
        let items = crate::batch::load_mission(p)?;
        return Err(crate::batch::mission_not_wired(p, &items));
    }

    let mode = match cfg.time.mode {
        TimeMode::Lockstep => "lockstep",
        TimeMode::Realtime => "realtime",
    };
    let mut sim_args: Vec<String> = Vec::new();
    let program = match &args.sim_bin {
        Some(p) => {
            sim_args.push("run".into());
            p.clone()
        }
        None => {
            sim_args.push("sim".into());
            std::env::current_exe().context("locating this executable")?
        }
    };
    sim_args.extend(
        [
            "--bind",
            "127.0.0.1:0",
            "--mode",
            mode,
            "--exit-on-stdin-eof",
            "--speed",
            &cfg.time.speed.to_string(),
            "--control-rate-hz",
            &cfg.control_loop.rate_hz.to_string(),
            "--rt-priority",
            &cfg.control_loop.rt_priority.to_string(),
            "--scenario",
            &args.scenario.to_string_lossy(),
        ]
        .map(String::from),
    );
    let child = SimChild::spawn(&program, &sim_args, Duration::from_secs(30))?;
    let banner = format!(
        "ndscd up: simulator pid {} at {} ({mode}, speed x{}), flying {} for {duration} s at {} Hz",
        child.id(),
        child.addr,
        cfg.time.speed,
        scenario.name,
        cfg.control_loop.rate_hz
    );
    let label = format!("{mode} x{}", cfg.time.speed);
    let result = fly(Flight {
        config: &cfg,
        scenario: &scenario,
        airframe,
        sim_addr: child.addr,
        duration_s: Some(duration),
        log_dir: args.log_dir.clone().unwrap_or_else(|| cfg.logs.dir.clone()),
        label,
        quiet: args.quiet,
        banner: Some(banner),
    });
    drop(child); // killed and reaped before we report
    result.map(|_| ())
}

/// Runs `ndscd run`.
pub fn run_daemon(args: RunArgs) -> anyhow::Result<()> {
    let mut cfg = DaemonConfig::load(&args.config)?;
    if let Some(k) = args.controller {
        cfg.control_loop.controller = k;
    }
    if let Some(m) = args.mode {
        cfg.time.mode = m;
    }
    if let Some(s) = args.sim {
        cfg.sim_link.address = s;
    }
    args.ground.apply(&mut cfg);
    let scenario_path = args
        .scenario
        .clone()
        .unwrap_or_else(|| cfg.scenario.clone());
    let (scenario, airframe) = load_scenario(&scenario_path)?;
    let label = match cfg.time.mode {
        TimeMode::Lockstep => "lockstep".to_string(),
        TimeMode::Realtime => "realtime".to_string(),
    };
    fly(Flight {
        config: &cfg,
        scenario: &scenario,
        airframe,
        sim_addr: cfg.sim_link.address,
        duration_s: args.duration,
        log_dir: args.log_dir.clone().unwrap_or_else(|| cfg.logs.dir.clone()),
        label,
        quiet: args.quiet,
        banner: None,
    })
    .map(|_| ())
}
