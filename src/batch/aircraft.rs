//! `ndscd batch --plant aircraft`: the 6-DOF simulator and the daemon's pilot (the autopilot
//! core flying the scenario's trajectory in OFFBOARD, armed, or with `--mission` the mission in
//! AUTO.MISSION, and the flight cascade) in one process, no sockets. Physics at the scenario's step (default 4 ms, `--physics-step`; the simulator is stepped by the
//! control period), control at `--rate`, CSV at 50 Hz, and a one-line summary.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use nalgebra::Vector3;
use ndsc_sim::{Airframe, Scenario, SimState, Simulator};

use crate::airframe_model::NominalAirframe;
use crate::control::LawKind;
use crate::flight::{
    ActuatorSetpoint, Cascade, CascadeConfig, CascadeInternals, StateSample, VehicleState,
};
use crate::guidance::mission::MissionEvent;
use crate::vehicle::mission::plan_geo::PlanGeo;
use crate::vehicle::mission::MissionItem;
use crate::vehicle::params::{ParamStore, ParamValue};
use crate::vehicle::{Event, Observation, Pilot};

use super::csv::{BackgroundCsv, BaseRow, Cell, CsvWriter, RowSink};
use crate::metrics::{AircraftMetrics, RunwayBox, TouchdownMetrics, TouchdownOutcome};
pub use crate::metrics::{AircraftSummary, CAPTURE_BAND_M, STEADY_FROM_S};
use crate::record::{NoSink, TickRecord, TickSink};

/// Columns after the base columns. `ail, ele, rud` are the normalised
/// commands sent (PX4 roll, pitch, yaw in [-1, 1]), `thr` the throttle command [0, 1]; angles in
/// rad, rates in rad/s; `s_*` the position loop's `s` per NED axis; `crashed` 0/1. Then ours:
/// the commanded bank and alpha [rad], the 3-D position error [m] and the attitude error `|e|`
/// [rad].
pub const EXTRA_COLUMNS: [&str; 21] = [
    "phi",
    "theta",
    "psi",
    "p",
    "q",
    "r",
    "airspeed",
    "alpha",
    "beta",
    "ail",
    "ele",
    "rud",
    "thr",
    "s_n",
    "s_e",
    "s_d",
    "crashed",
    "bank_cmd",
    "alpha_cmd",
    "err3d",
    "att_err",
];

/// The text columns after [`EXTRA_COLUMNS`]: the mode flown (PX4's name, as the status line
/// shows it), the mission's current item (-1: no mission) and the last item reached (-1: none
/// yet); then the simulator's ground contact `on_ground` (0/1, the truth, which the vehicle never
/// reads), the vehicle's `landed_state` (ON_GROUND, TAKEOFF, IN_AIR, LANDING) and the `brake`
/// command [0, 1].
pub const MISSION_COLUMNS: [&str; 6] = [
    "mode",
    "mission_seq",
    "reached",
    "on_ground",
    "landed_state",
    "brake",
];

/// A CSV writer with the aircraft batch's header ([`EXTRA_COLUMNS`], [`MISSION_COLUMNS`]).
pub fn csv_writer<W: Write>(out: W) -> std::io::Result<CsvWriter<W>> {
    CsvWriter::with_text(out, &EXTRA_COLUMNS, &MISSION_COLUMNS)
}

/// Logging rate of the CSV [Hz].
pub const LOG_RATE_HZ: f64 = 50.0;

/// What to run.
#[derive(Clone, Debug)]
pub struct AircraftRun {
    /// Cascade configuration.
    pub config: CascadeConfig,
    /// Law of both loops (overrides the configuration's).
    pub law: Option<LawKind>,
    /// Position-loop filter time constant override [s].
    pub tau_s: Option<f64>,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Run length [s].
    pub duration_s: f64,
    /// The airframe the cascade believes it flies (None: the simulated one). A different file is
    /// the robustness test: nominal `f_2`, thrust and lift models off the truth.
    pub nominal_airframe: Option<Airframe>,
    /// A mission to fly from t = 0 in AUTO.MISSION (None: the scenario's trajectory in
    /// OFFBOARD).
    pub mission: Option<Vec<MissionItem>>,
    /// The geofence and rally points stored with the mission (a `.plan`'s), validated as an
    /// upload is (a fence that puts home in breach flies nothing).
    pub plan_geo: PlanGeo,
    /// Vehicle parameters set before t = 0 (`--param`), validated as a PARAM_SET is.
    pub params: Vec<(String, ParamValue)>,
}

/// The autopilot's observation of the simulator's state `s`.
pub fn observation(s: &SimState) -> Observation {
    Observation::from(&StateSample::from(s))
}

/// Runs one aircraft batch; logs to `csv` when given. Returns the summary.
pub fn simulate<S: RowSink + ?Sized>(
    scenario: &Scenario,
    airframe: Airframe,
    run: &AircraftRun,
    csv: Option<&mut S>,
) -> anyhow::Result<AircraftSummary> {
    simulate_observed(scenario, airframe, run, csv, LOG_RATE_HZ, &mut NoSink)
}

/// As [`simulate`], logging to `csv` at `log_rate_hz` (at most the control rate) and showing
/// every control tick to `observer` (`ndscd sweep`). `airframe` is the simulated (true) one.
pub fn simulate_observed<S: RowSink + ?Sized>(
    scenario: &Scenario,
    airframe: Airframe,
    run: &AircraftRun,
    mut csv: Option<&mut S>,
    log_rate_hz: f64,
    observer: &mut dyn TickSink,
) -> anyhow::Result<AircraftSummary> {
    anyhow::ensure!(
        run.rate_hz.is_finite() && (1.0..=10_000.0).contains(&run.rate_hz),
        "--rate must be in [1, 10000] Hz, got {}",
        run.rate_hz
    );
    anyhow::ensure!(
        run.duration_s.is_finite() && run.duration_s > 0.0,
        "--duration must be > 0"
    );
    let mut sim = Simulator::new(airframe.clone(), scenario).context("building the simulator")?;
    let nominal = run.nominal_airframe.clone().unwrap_or(airframe);
    let model = NominalAirframe::new(nominal.clone(), &run.config.limits);
    let cascade = Cascade::with_overrides(&run.config, model, run.law, run.tau_s)
        .context("building the cascade")?;
    // The daemon's pilot: the scenario's trajectory in OFFBOARD, armed, nobody commanding; or
    // the mission, stored as if uploaded and flown in AUTO.MISSION from t = 0.
    let mut store = ParamStore::from_cascade_config(&run.config).0;
    for (name, value) in &run.params {
        store
            .set(name, *value)
            .map_err(|e| anyhow::anyhow!("--param {name}: {e}"))?;
    }
    let mut autopilot = crate::up::scenario_autopilot(scenario, store)?;
    autopilot.set_gear_height_m(crate::airframe_model::main_gear_height_m(&nominal));
    if let Some(items) = &run.mission {
        autopilot
            .start_on_mission(items.clone(), &observation(sim.state()), 0.0)
            .context("starting on the mission")?;
    }
    // As `up` stores them (up::flight): validated as uploads are, the fence against home.
    if !run.plan_geo.fence.is_empty() {
        autopilot
            .load_fence(run.plan_geo.fence.clone())
            .context("the mission file's geofence")?;
    }
    if !run.plan_geo.rally.is_empty() {
        autopilot
            .load_rally(run.plan_geo.rally.clone())
            .context("the mission file's rally points")?;
    }
    let mut pilot = Pilot::with_cascade(autopilot, cascade, nominal);
    let mut reached: i64 = -1;
    let dt = 1.0 / run.rate_hz;
    let n_ticks = (run.duration_s * run.rate_hz).round() as u64;
    anyhow::ensure!(
        log_rate_hz.is_finite() && log_rate_hz > 0.0,
        "the CSV logging rate must be > 0 Hz, got {log_rate_hz}"
    );
    let log_every = ((run.rate_hz / log_rate_hz).round() as u64).max(1);
    let u_max = &run.config.position.u_max;
    let u_lim = |c: usize| {
        u_max
            .get(c)
            .or(u_max.last())
            .copied()
            .unwrap_or(f64::INFINITY)
    };

    let mut metrics = AircraftMetrics::new(n_ticks);
    let land_ne_m = mission_land_point_ne_m(pilot.autopilot());
    let mut touchdown = touchdown_metrics(scenario, land_ne_m);
    for k in 0..=n_ticks {
        let t = k as f64 * dt;
        let s = *sim.state();
        if let Some(td) = touchdown.as_mut() {
            touchdown_sample(td, &sim);
        }
        let vs = VehicleState::from(&s);
        pilot.autopilot_mut().observe(t, &observation(&s));
        let tick = pilot.step(t, &vs, dt);
        for ev in &tick.events {
            if let Event::Mission(MissionEvent::ItemReached(seq)) = ev {
                reached = i64::from(*seq);
            }
        }
        let ap = pilot.autopilot();
        let mission_seq = if ap.mission().is_empty() {
            -1
        } else {
            i64::from(ap.mission().current())
        };
        let progress = Progress {
            mode: ap.mode().name(),
            mission_seq,
            reached,
            landed_state: ap.landed_state().name(),
        };
        let (r, cmd, inn) = (tick.reference, tick.cmd, tick.internals);
        let err = (s.body.pos_ned_m - r.pos_ned_m).norm();
        let last = k == n_ticks || s.crashed;
        let mut observe = |obs: &mut dyn TickSink, inn: &CascadeInternals| {
            let u = inn.u_n_mps2;
            let base = BaseRow {
                t_s: s.time_s,
                pos_ned_m: s.body.pos_ned_m,
                pos_ref_ned_m: r.pos_ned_m,
                vel_ned_mps: s.vel_ned_mps,
                vel_ref_ned_mps: r.vel_ned_mps,
                u_n_ned_mps2: u,
            };
            let rec = TickRecord {
                applied: !last,
                u_saturated: (0..3).any(|c| u[c].abs() >= u_lim(c) * (1.0 - 1e-9)),
                surfaces_saturated: inn.saturated,
                held: inn.held,
                pos_eps_rate_max: inn.pos_eps_rate_max,
                att_eps_rate_max: inn.att_eps_rate_max,
                eta_exceeded: inn.eta_exceeded,
                envelope_limited: inn.setpoint.limited || inn.climb_limited,
                crashed: s.crashed,
                ..TickRecord::tracking(k, t, dt, base)
            };
            metrics.on_tick(&rec)?;
            obs.on_tick(&rec)
        };
        if last {
            observe(observer, &inn)?;
            if let Some(w) = csv.as_deref_mut() {
                if k % log_every == 0 || s.crashed {
                    log_row(w, &s, &r, &cmd, &inn, err, &progress)?;
                }
            }
            break;
        }
        observe(observer, &inn)?;
        if let Some(w) = csv.as_deref_mut() {
            if k % log_every == 0 {
                log_row(w, &s, &r, &cmd, &inn, err, &progress)?;
            }
        }
        sim.step(&cmd.into(), dt);
    }
    let mut summary = metrics.finish();
    if let Some(td) = touchdown {
        summary.touchdown = td.finish();
    }
    Ok(summary)
}

/// The horizontal point [m, local NE] of the mission's last NAV_LAND (None without one).
pub fn mission_land_point_ne_m(autopilot: &crate::vehicle::Autopilot) -> Option<[f64; 2]> {
    autopilot
        .mission()
        .items()
        .iter()
        .rev()
        .find_map(|it| match &it.kind {
            crate::vehicle::mission::ItemKind::Land { point, .. } => {
                let (ne, _) = autopilot.frame().point(point);
                Some([ne.x, ne.y])
            }
            _ => None,
        })
}

/// The touchdown figures' accumulator for a scenario with a runway (None without one). The
/// land point: `mission_land_ne_m` (the mission's NAV_LAND) when given, else the runway's
/// `land_point_ned_m`, else its threshold.
pub fn touchdown_metrics(
    scenario: &Scenario,
    mission_land_ne_m: Option<[f64; 2]>,
) -> Option<TouchdownMetrics> {
    let r = scenario.runway.as_ref()?;
    let fallback = r.land_point_ned_m.unwrap_or(r.threshold_ned_m);
    let land = mission_land_ne_m.unwrap_or([fallback[0], fallback[1]]);
    Some(TouchdownMetrics::new(
        RunwayBox {
            threshold_ne_m: [r.threshold_ned_m[0], r.threshold_ned_m[1]],
            course_rad: r.heading_deg.to_radians(),
            length_m: r.length_m,
            width_m: r.width_m,
        },
        [land[0], land[1]],
    ))
}

/// Feeds the simulator's current state (its truth: wheels on the ground, mains, crash) to the
/// touchdown figures.
pub fn touchdown_sample(td: &mut TouchdownMetrics, sim: &Simulator) {
    let s = sim.state();
    td.on_sample(
        s.time_s,
        &s.body.pos_ned_m,
        &s.vel_ned_mps,
        s.on_ground,
        sim.mains_on_ground(),
        s.crashed,
    );
}

/// The touchdown part of the end line ("" without a runway, so air-start lines are unchanged).
pub fn touchdown_text(t: &TouchdownOutcome) -> String {
    match t {
        TouchdownOutcome::NoRunway => String::new(),
        TouchdownOutcome::None => "; touchdown none".into(),
        TouchdownOutcome::Touchdown(f) => format!(
            "; touchdown t={:.2} s sink={:.2} m/s along={:.1} m cross={:.1} m rollout={} \
             stopped_on_runway={}{}",
            f.t_s,
            f.sink_mps,
            f.along_m,
            f.cross_m,
            f.rollout_m
                .map_or_else(|| "none".to_string(), |d| format!("{d:.1} m")),
            f.stopped_on_runway,
            if f.nose_first { " nose_first" } else { "" }
        ),
    }
}

/// The [`MISSION_COLUMNS`] of one row.
struct Progress {
    mode: &'static str,
    mission_seq: i64,
    reached: i64,
    landed_state: &'static str,
}

fn log_row<S: RowSink + ?Sized>(
    w: &mut S,
    s: &SimState,
    r: &crate::guidance::Reference,
    cmd: &ActuatorSetpoint,
    inn: &CascadeInternals,
    err: f64,
    progress: &Progress,
) -> anyhow::Result<()> {
    let (phi, theta, psi) = s.body.q_nb.euler_angles();
    let w_b: Vector3<f64> = s.body.omega_body_radps;
    let base = BaseRow {
        t_s: s.time_s,
        pos_ned_m: s.body.pos_ned_m,
        pos_ref_ned_m: r.pos_ned_m,
        vel_ned_mps: s.vel_ned_mps,
        vel_ref_ned_mps: r.vel_ned_mps,
        u_n_ned_mps2: inn.u_n_mps2,
    };
    w.row_with_cells(
        &base,
        &[
            phi,
            theta,
            psi,
            w_b.x,
            w_b.y,
            w_b.z,
            s.airspeed_mps,
            s.alpha_rad,
            s.beta_rad,
            cmd.roll,
            cmd.pitch,
            cmd.yaw,
            cmd.throttle,
            inn.s_pos.x,
            inn.s_pos.y,
            inn.s_pos.z,
            s.crashed as u8 as f64,
            inn.setpoint.bank_rad,
            inn.setpoint.alpha_rad,
            err,
            inn.att_error_rad.norm(),
        ],
        &[
            Cell::Text(progress.mode),
            // Item numbers print as integers either way (-1, 3), as the numbers do.
            Cell::Num(progress.mission_seq as f64),
            Cell::Num(progress.reached as f64),
            Cell::Text(if s.on_ground { "1" } else { "0" }),
            Cell::Text(progress.landed_state),
            Cell::Num(cmd.brake),
        ],
    )
    .context("writing the run's CSV")?;
    Ok(())
}

/// Loads the `[controller]` section from `path`, or the compiled-in defaults.
pub fn load_config(path: Option<&Path>) -> anyhow::Result<CascadeConfig> {
    match path {
        None => Ok(CascadeConfig::default()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            let c =
                CascadeConfig::from_toml(&text).with_context(|| format!("in {}", p.display()))?;
            c.validate()
                .with_context(|| format!("in {}", p.display()))?;
            Ok(c)
        }
    }
}

/// `ndscd batch --plant aircraft`, from the command line's arguments.
pub fn run_cli(args: &super::BatchArgs, scenario: &Scenario) -> anyhow::Result<()> {
    let o = &args.law;
    let mut config = load_config(o.controller_config.as_deref())?;
    if let Some(g) = &o.gains {
        let text =
            std::fs::read_to_string(g).with_context(|| format!("reading {}", g.display()))?;
        config = config
            .with_gains_toml(&text, Some(args.controller))
            .with_context(|| format!("in gains file {}", g.display()))?;
    }
    // The position-loop overrides of the command line apply to the cascade's position loop.
    let p = &mut config.position;
    if let Some(v) = &o.k {
        p.k = v.clone();
    }
    if let Some(v) = o.gamma {
        p.gamma = v;
    }
    if let Some(v) = o.p {
        p.p = v;
    }
    if let Some(v) = o.q {
        p.q = v;
    }
    if let Some(v) = o.k_sw {
        p.k_sw = v;
    }
    if let Some(v) = o.eta {
        p.eta = v;
    }
    if let Some(v) = o.phi {
        p.phi = v;
    }
    if let Some(v) = o.switching {
        p.switching = v.to_string();
    }
    if let Some(v) = o.derivative {
        p.derivative = v.to_string();
    }
    if let Some(v) = &o.u_max {
        p.u_max = v.clone();
    }
    if let Some(v) = o.integral_limit {
        p.integral_limit = v;
    }
    let base = std::env::current_dir().context("current directory")?;
    let af_path = scenario.airframe_path(&base);
    let airframe =
        Airframe::load(&af_path).with_context(|| format!("loading {}", af_path.display()))?;
    let (mission, plan_geo) = match &args.mission {
        Some(p) => {
            let (items, geo) = super::load_plan(p)?;
            (Some(items), geo)
        }
        None => (None, PlanGeo::default()),
    };
    let run = AircraftRun {
        config,
        law: Some(args.controller),
        tau_s: args.tau,
        rate_hz: args.rate,
        duration_s: args.duration.unwrap_or(scenario.duration_s),
        nominal_airframe: None,
        mission,
        plan_geo,
        params: super::parse_params(&args.params)?,
    };
    let mut scenario = scenario.clone();
    if let Some(h) = args.physics_step {
        scenario.physics.step_s = h;
        scenario
            .validate_physics()
            .context("--physics-step (seconds)")?;
    }
    if args.no_csv {
        let wall = std::time::Instant::now();
        let s = simulate::<CsvWriter<std::io::Sink>>(&scenario, airframe, &run, None)?;
        let wall_s = wall.elapsed().as_secs_f64();
        println!("{}", summary_line(&run, &s, wall_s, Path::new("none")));
        return Ok(());
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("batch_aircraft_{}.csv", args.controller)));
    let (s, wall_s) = super::csv_on_success(&out, |file| {
        // The rows are formatted and written on a thread of their own: the run's thread only
        // copies each row's values (the file is the same bytes).
        let mut csv = BackgroundCsv::spawn(csv_writer(BufWriter::with_capacity(1 << 16, file))?)?;
        let wall = std::time::Instant::now();
        let s = simulate(&scenario, airframe, &run, Some(&mut csv))?;
        csv.finish()
            .with_context(|| format!("writing {}", out.display()))?;
        Ok((s, wall.elapsed().as_secs_f64()))
    })?;
    println!("{}", summary_line(&run, &s, wall_s, &out));
    Ok(())
}

/// The one-line summary.
pub fn summary_line(run: &AircraftRun, s: &AircraftSummary, wall_s: f64, out: &Path) -> String {
    let cap = match s.capture_time_s {
        Some(t) => format!("{t:.2} s"),
        None => "never".into(),
    };
    let law = run
        .law
        .map(|l| l.to_string())
        .unwrap_or_else(|| run.config.law.clone());
    let [a, e, r, t] = s.saturated_share.map(|x| 100.0 * x);
    format!(
        "aircraft {law} rate={} Hz t={:.1} s: within {CAPTURE_BAND_M} m from {cap}; t>={STEADY_FROM_S} s rms={:.3} m \
         max={:.3} m; at limit ail={a:.1}% ele={e:.1}% rud={r:.1}% thr={t:.1}%; envelope cut {:.1}%; crashed={}; held={}; \
         max|eps'| pos={:.3} (>eta {:.1}%) att={:.3} (>eta {:.1}%){}; {:.0}x real time; csv={}",
        run.rate_hz,
        s.duration_s,
        s.rms_steady_m,
        s.max_steady_m,
        100.0 * s.envelope_limited_share,
        s.crashed,
        s.held_ticks,
        s.eps_rate_peak[0],
        100.0 * s.eta_exceeded_share[0],
        s.eps_rate_peak[1],
        100.0 * s.eta_exceeded_share[1],
        touchdown_text(&s.touchdown),
        if wall_s > 0.0 { s.duration_s / wall_s } else { f64::INFINITY },
        out.display()
    )
}
