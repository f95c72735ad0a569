//! The two subcommands: `ndscd up` (starts the simulator child, then flies) and `ndscd run`
//! (flies against a simulator at an address); their configuration and scenario loading.

use std::path::Path;
use std::time::Duration;

use anyhow::Context;
use ndsc_sim::{Airframe, Scenario};

use crate::config::{DaemonConfig, TimeMode};

use super::args::{RunDaemonArgs, UpArgs};
use super::fleet::{fly_fleet, FleetFlight};
use super::flight::{fly, Flight};
use super::sim_child::SimChild;
use super::DEFAULT_CONFIG;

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
    // Read once and checked before the simulator starts: a bad file flies nothing. A `.plan`'s
    // geofence and rally points come with its mission.
    let vehicles = usize::from(args.vehicles);
    anyhow::ensure!(
        vehicles == 1 || args.mission.is_none(),
        "--mission flies one vehicle; with --vehicles {vehicles} upload each vehicle's mission \
         from the ground (its system id)"
    );
    let (mission, plan_geo) = match &args.mission {
        Some(p) => {
            use crate::vehicle::mission::{plan_file, plan_geo};
            let (items, geo) =
                plan_file::load_with(p, |t| Ok((plan_file::parse(t)?, plan_geo::parse(t)?)))?;
            (Some(items), geo)
        }
        None => (None, Default::default()),
    };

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
    if vehicles > 1 {
        sim_args.extend(["--vehicles".to_string(), vehicles.to_string()]);
    }
    let child = SimChild::spawn(&program, &sim_args, Duration::from_secs(30))?;
    // What is flown: the mission file's name when there is one, else the scenario's trajectory.
    let flown = match (&args.mission, &mission) {
        (Some(p), Some(items)) => format!("the mission {} ({} items)", p.display(), items.len()),
        _ => scenario.name.clone(),
    };
    let banner = format!(
        "ndscd up: simulator pid {} at {} ({mode}, speed x{}), flying {flown} for {duration} s at {} Hz",
        child.id(),
        child.addr,
        cfg.time.speed,
        cfg.control_loop.rate_hz
    );
    let label = format!("{mode} x{}", cfg.time.speed);
    if vehicles > 1 {
        let banner = format!(
            "ndscd up: simulator pid {} at {} ({mode}, speed x{}), flying {vehicles} vehicles of {} for {duration} s at {} Hz",
            child.id(),
            child.addr,
            cfg.time.speed,
            scenario.name,
            cfg.control_loop.rate_hz
        );
        let result = fly_fleet(FleetFlight {
            config: &cfg,
            scenario: &scenario,
            airframe,
            sim_addr: child.addr,
            vehicles,
            duration_s: Some(duration),
            log_dir: args.log_dir.clone().unwrap_or_else(|| cfg.logs.dir.clone()),
            label,
            quiet: args.quiet,
            banner,
        });
        drop(child); // killed and reaped before we report
        return result.map(|_| ());
    }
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
        mission,
        plan_geo,
    });
    drop(child); // killed and reaped before we report
    result.map(|_| ())
}

/// Runs `ndscd run`.
pub fn run_daemon(args: RunDaemonArgs) -> anyhow::Result<()> {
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
        mission: None,
        plan_geo: Default::default(),
    })
    .map(|_| ())
}
