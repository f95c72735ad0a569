//! The wiring of one flight: the autopilot (with the mission, if given), the ground router and
//! links, the vehicle controller, the log sinks and the status line, and the loop against the
//! simulator's address.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use ndsc_sim::{Airframe, Scenario, Simulator};

use crate::batch::aircraft::observation;
use crate::config::{ControllerKind, DaemonConfig, TimeMode};
use crate::daemon::{
    build_controller, run_loop, Controller, LoopParams, LoopStats, StopReason, VehicleController,
};
use crate::flight::CascadeConfig;
use crate::guidance::geo::GeoOrigin;
use crate::guidance::runway::Runway;
use crate::guidance::TrajectoryReference;
use crate::link::gcs::{self, GcsAddrs};
use crate::link::SimLink;
use crate::logs::{CsvSink, TlogSink};
use crate::protocol::router::Router;
use crate::record::Sinks;
use crate::vehicle::mission::plan_geo::PlanGeo;
use crate::vehicle::mission::MissionItem;
use crate::vehicle::params::{load_startup, ParamStore, Persister};
use crate::vehicle::{Autopilot, Frame};

use super::signals::shutdown_signal;
use super::status::StatusLine;

/// Everything the daemon needs for one flight.
pub(super) struct Flight<'a> {
    pub config: &'a DaemonConfig,
    pub scenario: &'a Scenario,
    pub airframe: Airframe,
    pub sim_addr: SocketAddr,
    pub duration_s: Option<f64>,
    pub log_dir: PathBuf,
    pub label: String,
    pub quiet: bool,
    /// The first stdout line; the ground links' addresses are appended to it as
    /// `| ndscd gcs ADDR api ADDR` (machine-readable: tests and scripts wait for it).
    pub banner: Option<String>,
    /// A mission to fly from t = 0 in AUTO.MISSION, stored as if uploaded (None: the
    /// scenario's trajectory in OFFBOARD).
    pub mission: Option<Vec<MissionItem>>,
    /// The mission file's geofence and rally points, stored as if uploaded before t = 0.
    pub plan_geo: PlanGeo,
}

/// The autopilot, the ground router, the links and the vehicle controller, or None when the
/// ground links are off (and no mission is given) or the controller is not the cascade. With
/// a mission the autopilot starts on it in AUTO.MISSION, as if it had been uploaded.
async fn ground_controller(
    cfg: &DaemonConfig,
    scenario: &Scenario,
    airframe: &Airframe,
    mission: Option<Vec<MissionItem>>,
    plan_geo: PlanGeo,
    gcs_tlog: Option<&std::path::Path>,
) -> anyhow::Result<Option<VehicleController>> {
    if cfg.control_loop.controller != ControllerKind::Cascade {
        anyhow::ensure!(
            mission.is_none(),
            "a mission is flown by the autopilot: it needs `[loop] controller = \"cascade\"`"
        );
        return Ok(None);
    }
    if !cfg.gcs_link.enabled && mission.is_none() {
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
    let mut autopilot = scenario_autopilot(scenario, store.clone())?;
    autopilot.set_gear_height_m(crate::airframe_model::main_gear_height_m(airframe));
    if let Some(items) = mission {
        // The simulator starts from the scenario's initial state: the mission is entered from
        // there at t = 0, as `ndscd batch --mission` does.
        let sim = Simulator::new(airframe.clone(), scenario).context("the initial state")?;
        autopilot
            .start_on_mission(items, &observation(sim.state()), 0.0)
            .context("starting on the mission")?;
    }
    // Validated as uploads are (the fence against home); a refused one flies nothing.
    if !plan_geo.fence.is_empty() {
        autopilot
            .load_fence(plan_geo.fence)
            .context("the mission file's geofence")?;
    }
    if !plan_geo.rally.is_empty() {
        autopilot
            .load_rally(plan_geo.rally)
            .context("the mission file's rally points")?;
    }
    let router = Router::new();
    let persister = Persister::new(params_path, &store);
    if !cfg.gcs_link.enabled {
        return Ok(Some(VehicleController::new(
            autopilot,
            router,
            airframe.clone(),
            None,
            Some(persister),
        )?));
    }
    let g = &cfg.gcs_link;
    let (signing_key, tlog) = ground_link_files(cfg, gcs_tlog)?;
    let handle = gcs::start_logged(
        GcsAddrs {
            gcs_bind: g.gcs_bind,
            gcs_remote: Some(g.gcs_address),
            api_bind: g.api_bind,
            api_remote: Some(g.api_address),
            signing_key,
        },
        router.heartbeat(&autopilot, 0.0),
        *autopilot.frame(),
        tlog,
    )
    .await
    .context("binding the ground links")?;
    Ok(Some(VehicleController::new(
        autopilot,
        router,
        airframe.clone(),
        Some(handle),
        Some(persister),
    )?))
}

/// The scenario's `[runway]` as the vehicle's runway (None: no runway).
pub fn scenario_runway(scenario: &Scenario) -> anyhow::Result<Option<Runway>> {
    scenario
        .runway
        .as_ref()
        .map(|r| Runway::new(r.threshold_ned_m, r.heading_deg, r.length_m, r.width_m))
        .transpose()
        .context("the scenario's [runway]")
}

/// The vehicle of `scenario` with the parameters `store`: in the air, armed in OFFBOARD on its
/// trajectory; or, with `[initial] on_ground`, at rest on the ground, disarmed in AUTO.LOITER
/// (PX4's HOLD), parked. Either way with the scenario's runway and frame.
pub fn scenario_autopilot(scenario: &Scenario, store: ParamStore) -> anyhow::Result<Autopilot> {
    let builtin = TrajectoryReference::from(&scenario.trajectory);
    let frame = Frame::at(scenario_origin(scenario));
    let runway = scenario_runway(scenario)?;
    Ok(if scenario.initial.on_ground {
        Autopilot::on_ground(builtin, frame, store, runway)
    } else {
        let mut a = Autopilot::new(builtin, frame, store);
        a.set_runway(runway);
        a
    })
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

/// Where the ground links' `.tlog` goes for logs named `stem` (`None`: not logged).
pub(super) fn gcs_tlog_path(cfg: &DaemonConfig, log_dir: &Path, stem: &str) -> Option<PathBuf> {
    (cfg.logs.gcs_tlog && cfg.gcs_link.enabled).then(|| log_dir.join(format!("{stem}.gcs.tlog")))
}

/// What the ground links read and write besides their sockets: the signing key and the
/// ground `.tlog` at `gcs_tlog`, both optional.
pub(super) fn ground_link_files(
    cfg: &DaemonConfig,
    gcs_tlog: Option<&Path>,
) -> anyhow::Result<(Option<[u8; 32]>, Option<crate::logs::GroundTlog>)> {
    let key = match &cfg.signing.key_file {
        Some(p) => Some(crate::link::signing::load_key(p)?),
        None => None,
    };
    let tlog = match gcs_tlog {
        Some(p) => Some(
            crate::logs::GroundTlog::create(p)
                .with_context(|| format!("creating {}", p.display()))?,
        ),
        None => None,
    };
    Ok((key, tlog))
}

/// Runs the loop for one flight; returns why it stopped and its figures.
pub(super) fn fly(f: Flight) -> anyhow::Result<(StopReason, LoopStats)> {
    let cfg = f.config;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("tokio runtime")?;
    let stem = log_stem(cfg, &f.log_dir, &f.scenario.name, 1)?;
    let mut paths = Vec::new();
    let gcs_tlog = gcs_tlog_path(cfg, &f.log_dir, &stem);
    let ground = rt.block_on(ground_controller(
        cfg,
        f.scenario,
        &f.airframe,
        f.mission,
        f.plan_geo,
        gcs_tlog.as_deref(),
    ))?;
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
    let mut sinks = log_sinks(cfg, &f.log_dir, &stem, &mut paths)?;
    sinks
        .0
        .push(Box::new(StatusLine::new(f.label, ctl.name(), f.quiet)));
    let params = loop_params(cfg, f.duration_s);
    realtime_setup(cfg);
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
    if let Some(p) = gcs_tlog.filter(|_| addrs.is_some()) {
        paths.push(p);
    }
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

/// The stem of a run's log files in `log_dir`: `<scenario>-<unix seconds>`, with `-k` added
/// when a run started in the same second left files of that name (a restart must not truncate
/// its logs). A fleet of `vehicles` > 1 writes `<stem>-<i>.tlog`/`.csv` per vehicle.
pub(super) fn log_stem(
    cfg: &DaemonConfig,
    log_dir: &Path,
    name: &str,
    vehicles: usize,
) -> anyhow::Result<String> {
    let base = format!("{}-{}", name, crate::logs::unix_now_us() / 1_000_000);
    if cfg.logs.tlog || cfg.logs.csv || cfg.logs.gcs_tlog {
        std::fs::create_dir_all(log_dir)
            .with_context(|| format!("creating {}", log_dir.display()))?;
    }
    let taken = |stem: &str| {
        let mut names = vec![format!("{stem}.gcs.tlog")];
        if vehicles > 1 {
            names.extend(["tlog", "csv"].iter().map(|e| format!("{stem}-1.{e}")));
        } else {
            names.extend(["tlog", "csv"].iter().map(|e| format!("{stem}.{e}")));
        }
        names.iter().any(|n| log_dir.join(n).exists())
    };
    let mut stem = base.clone();
    let mut k = 0;
    while taken(&stem) {
        k += 1;
        stem = format!("{base}-{k}");
    }
    Ok(stem)
}

/// The flight's log sinks, as the configuration asks: `<stem>.tlog` and `<stem>.csv` in
/// `log_dir`; each file created is added to `paths` (printed at the end of the run).
pub(super) fn log_sinks(
    cfg: &DaemonConfig,
    log_dir: &Path,
    stem: &str,
    paths: &mut Vec<PathBuf>,
) -> anyhow::Result<Sinks<'static>> {
    let mut sinks = Sinks::default();
    if cfg.logs.tlog {
        let p = log_dir.join(format!("{stem}.tlog"));
        sinks.0.push(Box::new(
            TlogSink::create(&p).with_context(|| format!("creating {}", p.display()))?,
        ));
        paths.push(p);
    }
    if cfg.logs.csv {
        let p = log_dir.join(format!("{stem}.csv"));
        let s = CsvSink::create(&p, cfg.control_loop.rate_hz, cfg.logs.csv_rate_hz)
            .with_context(|| format!("creating {}", p.display()))?;
        sinks.0.push(Box::new(s));
        paths.push(p);
    }
    Ok(sinks)
}

/// The loop's parameters from the configuration.
pub(super) fn loop_params(cfg: &DaemonConfig, duration_s: Option<f64>) -> LoopParams {
    LoopParams {
        mode: cfg.time.mode,
        rate_hz: cfg.control_loop.rate_hz,
        duration_s,
        retransmit: Duration::from_millis(cfg.control_loop.retransmit_ms),
        sim_timeout: Duration::from_secs_f64(cfg.control_loop.sim_timeout_s),
        trigger: cfg.control_loop.realtime_trigger,
    }
}

/// The thread's scheduling as configured: SCHED_FIFO when asked (a refusal is said and run
/// through), 1 us of timer slack in real time.
pub(super) fn realtime_setup(cfg: &DaemonConfig) {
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
}
