//! The wiring of a fleet's flight (`up --vehicles N`, N > 1): per vehicle an autopilot, a
//! router for its system id, its parameters under `state/vehicle-i/`, its logs with the suffix
//! `-i`; one set of ground links (the shared GCS link, one API link each) and one loop over the
//! one simulator link ([`crate::daemon::run_fleet`]).
//!
//! Vehicle i (1-based, its MAVLink system id) flies the scenario as `ndsc_sim::fleet::placed`
//! places it (the simulator places its aircraft with the same function). Its API link sends to
//! the API remote's port + i - 1 (14540, 14541, ... as PX4 SITL numbers its instances) and
//! binds the API bind's port + i - 1, or an ephemeral port each when that port is 0.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use anyhow::Context;
use ndsc_sim::{Airframe, Scenario};

use crate::config::{ControllerKind, DaemonConfig};
use crate::daemon::{
    build_controller, run_fleet, Controller, FleetMember, LoopStats, StopReason, VehicleController,
};
use crate::flight::CascadeConfig;
use crate::link::gcs::{self, FleetAddrs};
use crate::link::SimLink;

use crate::protocol::router::Router;
use crate::record::Sinks;
use crate::vehicle::params::{load_startup, Persister};

use super::flight::scenario_autopilot;
use super::signals::shutdown_signal;
use super::status::FleetStatus;

/// The address `base` with its port moved on by `k` (port 0, ephemeral, stays 0).
pub fn offset_port(base: SocketAddr, k: usize) -> anyhow::Result<SocketAddr> {
    let mut a = base;
    if base.port() != 0 {
        let p = usize::from(base.port()) + k;
        anyhow::ensure!(p <= 65535, "port {} + {k} is past 65535", base.port());
        a.set_port(p as u16);
    }
    Ok(a)
}

/// The parameter directory of vehicle `i` (1-based) of a fleet under `dir`.
pub fn vehicle_state_dir(dir: &Path, i: usize) -> PathBuf {
    dir.join(format!("vehicle-{i}"))
}

/// Everything a fleet's flight needs.
pub(super) struct FleetFlight<'a> {
    pub config: &'a DaemonConfig,
    pub scenario: &'a Scenario,
    pub airframe: Airframe,
    pub sim_addr: SocketAddr,
    pub vehicles: usize,
    pub duration_s: Option<f64>,
    pub log_dir: PathBuf,
    pub label: String,
    pub quiet: bool,
    pub banner: String,
}

/// Each vehicle's controller: the autopilot behind its router, with its own parameters and
/// API link, or (ground links off, or another controller) the configured controller alone.
async fn controllers(
    f: &FleetFlight<'_>,
    gcs_tlog: Option<&Path>,
) -> anyhow::Result<(Vec<Box<dyn Controller>>, Option<Links>)> {
    let cfg = f.config;
    let n = f.vehicles;
    let placed: Vec<Scenario> = (1..=n)
        .map(|i| ndsc_sim::fleet::placed(f.scenario, i as u8))
        .collect();
    let none = SocketAddr::from(([127, 0, 0, 1], 0));
    if cfg.control_loop.controller != ControllerKind::Cascade || !cfg.gcs_link.enabled {
        let toml = cfg.controller_toml();
        let ctls = placed
            .iter()
            .map(|s| {
                build_controller(
                    cfg.control_loop.controller,
                    toml.as_deref(),
                    f.airframe.clone(),
                    s,
                )
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        return Ok((ctls, None));
    }
    let controller = match cfg.controller_toml() {
        Some(t) => CascadeConfig::from_toml(&t).context("[controller]")?,
        None => CascadeConfig::default(),
    };
    let mut autopilots = Vec::with_capacity(n);
    let mut first = Vec::with_capacity(n);
    let mut persisters = Vec::with_capacity(n);
    for (k, s) in placed.iter().enumerate() {
        let params_path = vehicle_state_dir(&cfg.state.dir, k + 1).join("params.toml");
        let (store, issues) = load_startup(&controller, Some(&params_path));
        for i in issues {
            tracing::warn!("vehicle {}: parameters: {i}", k + 1);
        }
        let mut ap = scenario_autopilot(s, store.clone())?;
        ap.set_gear_height_m(crate::airframe_model::main_gear_height_m(&f.airframe));
        let router = Router::for_system((k + 1) as u8);
        first.push((router.heartbeat(&ap, 0.0), *ap.frame()));
        persisters.push(Persister::new(params_path, &store));
        autopilots.push((ap, router));
    }
    let g = &cfg.gcs_link;
    let api_binds = (0..n)
        .map(|k| offset_port(g.api_bind, k))
        .collect::<anyhow::Result<_>>()?;
    let api_remotes = (0..n)
        .map(|k| offset_port(g.api_address, k).map(Some))
        .collect::<anyhow::Result<_>>()?;
    let (signing_key, tlog) = super::flight::ground_link_files(cfg, gcs_tlog)?;
    let addrs = FleetAddrs {
        gcs_bind: g.gcs_bind,
        gcs_remote: Some(g.gcs_address),
        api_binds,
        api_remotes,
        signing_key,
    };
    let handles = gcs::start_fleet(addrs, first, tlog)
        .await
        .context("binding the ground links")?;
    let links = Links {
        gcs: handles.first().map_or(none, |h| h.gcs_addr),
        api: handles.iter().map(|h| h.api_addr).collect(),
        stats: handles.iter().map(|h| h.stats.clone()).collect(),
    };
    let mut ctls: Vec<Box<dyn Controller>> = Vec::with_capacity(n);
    for (((ap, router), h), p) in autopilots.into_iter().zip(handles).zip(persisters) {
        ctls.push(Box::new(VehicleController::new(
            ap,
            router,
            f.airframe.clone(),
            Some(h),
            Some(p),
        )?));
    }
    Ok((ctls, Some(links)))
}

/// The fleet's ground links as bound, and their counters (vehicle by vehicle).
struct Links {
    gcs: SocketAddr,
    api: Vec<SocketAddr>,
    stats: Vec<std::sync::Arc<std::sync::Mutex<gcs::GcsStats>>>,
}

/// Runs the loop for a fleet; returns why it stopped and its figures.
pub(super) fn fly_fleet(f: FleetFlight) -> anyhow::Result<(StopReason, LoopStats)> {
    let cfg = f.config;
    let n = f.vehicles;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("tokio runtime")?;
    let stem = super::flight::log_stem(cfg, &f.log_dir, &f.scenario.name, n)?;
    let gcs_tlog = super::flight::gcs_tlog_path(cfg, &f.log_dir, &stem);
    let (mut ctls, links) = rt.block_on(controllers(&f, gcs_tlog.as_deref()))?;
    let api = links.as_ref().map(|l| l.api.clone());
    let gcs_addr = links
        .as_ref()
        .map(|l| l.gcs)
        .unwrap_or(SocketAddr::from(([127, 0, 0, 1], 0)));
    match &api {
        Some(api) => {
            let api: Vec<String> = api.iter().map(|a| a.to_string()).collect();
            println!("{} | ndscd gcs {gcs_addr} api {}", f.banner, api.join(","));
        }
        None => println!("{}", f.banner),
    }
    let status = FleetStatus::new(f.label.clone(), n, f.quiet);
    let mut paths = Vec::new();
    let mut sinks: Vec<Sinks> = Vec::with_capacity(n);
    for k in 0..n {
        let mut s =
            super::flight::log_sinks(cfg, &f.log_dir, &format!("{stem}-{}", k + 1), &mut paths)?;
        s.0.push(Box::new(FleetStatus::member(&status, k)));
        sinks.push(s);
    }
    let params = super::flight::loop_params(cfg, f.duration_s);
    super::flight::realtime_setup(cfg);
    let result = rt.block_on(async {
        let mut link = SimLink::connect(
            cfg.sim_link.bind,
            f.sim_addr,
            cfg.sim_link.system_id,
            cfg.sim_link.component_id,
        )
        .await
        .context("binding the simulator link")?;
        link.set_vehicles(n);
        link.capture_frames(cfg.logs.tlog);
        let mut fleet: Vec<FleetMember> = ctls
            .iter_mut()
            .zip(sinks.iter_mut())
            .map(|(c, s)| FleetMember {
                ctl: c.as_mut(),
                sink: s,
            })
            .collect();
        run_fleet(&mut link, &mut fleet, &params, shutdown_signal()).await
    });
    // Flushes the parameter files and closes the ground links. The links' tasks end once their
    // queues close and publish their last counters then: let them run (bounded) before the
    // counters are printed.
    drop(ctls);
    rt.block_on(async { tokio::time::sleep(std::time::Duration::from_millis(50)).await });
    if let Some(p) = gcs_tlog.filter(|_| api.is_some()) {
        paths.push(p);
    }
    for p in &paths {
        println!("log: {}", p.display());
    }
    if let Ok((reason, stats)) = &result {
        println!("stopped ({reason:?}): {}", stats.summary());
    }
    for (k, s) in links.iter().flat_map(|l| l.stats.iter()).enumerate() {
        if let Ok(s) = s.lock() {
            println!("vehicle {}: {}", k + 1, s.summary());
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn api_ports_follow_px4_sitl_and_port_zero_stays_ephemeral() {
        let a: SocketAddr = "127.0.0.1:14540".parse().unwrap();
        let ports: Vec<u16> = (0..3).map(|k| offset_port(a, k).unwrap().port()).collect();
        assert_eq!(ports, vec![14540, 14541, 14542]);
        let e: SocketAddr = "127.0.0.1:0".parse().unwrap();
        assert_eq!(offset_port(e, 2).unwrap().port(), 0);
        let top: SocketAddr = "127.0.0.1:65535".parse().unwrap();
        assert!(offset_port(top, 1).is_err());
        assert_eq!(
            vehicle_state_dir(Path::new("state"), 3),
            Path::new("state/vehicle-3")
        );
    }
}
