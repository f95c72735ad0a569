//! `ndscd sweep`: a grid of batch runs (controllers x tau x control rates x seeds x scenarios x
//! switching x mapping x turbulence x Monte Carlo draws), in process, in parallel over the
//! cores, with one CSV per run and `summary.csv` with one row per run. The figures and their
//! definitions are in [`crate::metrics`] ([`SweepMetrics`]); the file format in [`config`];
//! docs/REPRODUCTION.md uses it.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`SweepArgs`], [`run_case`], [`run_cases`] (in parallel), `summary.csv` ([`SUMMARY_COLUMNS`], [`write_summary`]) |
//! | `config.rs` | the sweep file (`configs/sweeps/*.toml`) and its expansion into [`Case`]s |
//! | `perturb.rs` | [`Perturbation`]: the Monte Carlo draws of the simulated airframe and a steady wind |
//! | `progress.rs` | the progress line on stderr |

pub mod config;
pub mod perturb;
pub mod progress;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use ndsc_sim::{Airframe, Scenario};

use crate::batch::csv::CsvWriter;
use crate::batch::{aircraft, nominal, Plant};
use crate::control::{LawKind, LawParams};

pub use crate::metrics::{RunFigures, SweepMetrics, TouchdownOutcome};
pub use config::{Case, SweepConfig};
pub use perturb::Perturbation;

/// Arguments of `ndscd sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct SweepArgs {
    /// Sweep file (configs/sweeps/*.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Output directory (default target/sweeps/<name>): summary.csv, runs/<case>.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only these case ids (comma separated, e.g. c0007), e.g. to log a worst case.
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<String>>,
    /// Per-run CSV logging rate [Hz], overriding the file's (0: no per-run CSV).
    #[arg(long)]
    pub log_rate: Option<f64>,
    /// Run only the cases of these laws (comma separated, e.g. dsc); the case ids stay those of
    /// the whole grid.
    #[arg(long, value_delimiter = ',')]
    pub controllers: Option<Vec<crate::control::LawKind>>,
    /// Gains file for every case (relative to the current directory), replacing the file's
    /// `gains` (as `ndscd batch --gains`; tools/tune.py passes each trial's gains this way).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Print the cases (after --only and --controllers), one a line (`c0007 dsc scenario ...`),
    /// and run none: the per-case contract's list (tools/ray_sweep.py, tools/slurm_sweep.sh).
    #[arg(long)]
    pub list: bool,
}

/// The columns of summary.csv.
/// Six of the last eight are the touchdown figures of a landing (`nan`, and `-` for
/// `stopped_on_runway`, without a touchdown; see [`crate::metrics::TouchdownFigures`]); then
/// `landed`, the verdict of a runway scenario (where the helix's `success` means nothing): 1
/// when the run did not crash, touched down and stopped on the runway, else 0; `-` on a
/// scenario without a runway; the last, `td_nose_first`, 1 when the first contact was the nose
/// wheel's (`-` without a touchdown).
pub const SUMMARY_COLUMNS: [&str; 68] = [
    "case",
    "plant",
    "scenario",
    "controller",
    "tau_s",
    "rate_hz",
    "switching",
    "derivative",
    "mapping",
    "turbulence",
    "seed",
    "mc_sample",
    "mass_f",
    "jx_f",
    "jy_f",
    "jz_f",
    "aero_f_min",
    "aero_f_max",
    "wind_n",
    "wind_e",
    "duration_s",
    "settle_s",
    "rms3_m",
    "max3_m",
    "rms_pn",
    "rms_pe",
    "rms_pd",
    "peak_pn",
    "peak_pe",
    "peak_pd",
    "rms_vn",
    "rms_ve",
    "rms_vd",
    "peak_vn",
    "peak_ve",
    "peak_vd",
    "peak_un_n",
    "peak_un_e",
    "peak_un_d",
    "tv_un_n",
    "tv_un_e",
    "tv_un_d",
    "max_jerk",
    "max_jerk_steady",
    "spikes",
    "spikes_steady",
    "sat_un_share",
    "sat_ail",
    "sat_ele",
    "sat_rud",
    "sat_thr",
    "eps_rate_peak",
    "eta_broken_share",
    "crashed",
    "success",
    "steady_from_s",
    "spike_jerk_mps3",
    "wall_s",
    "sim_duration_s",
    "csv",
    "td_t_s",
    "td_sink_mps",
    "td_along_m",
    "td_cross_m",
    "rollout_m",
    "stopped_on_runway",
    "landed",
    "td_nose_first",
];

/// The outcome of one case: the parameters actually flown and the figures.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Effective filter tau [s] (the default when not overridden).
    pub tau_s: f64,
    /// Effective switching (`-` for DSC/BSC).
    pub switching: String,
    /// Effective filter derivative estimate (`-` for BSC).
    pub derivative: String,
    /// Effective mapping (`-` on the nominal plant).
    pub mapping: String,
    /// Effective turbulence (`-` on the nominal plant).
    pub turbulence: String,
    /// Effective scenario seed.
    pub seed: u64,
    /// The Monte Carlo draw, if any.
    pub perturbation: Option<Perturbation>,
    /// Requested duration [s].
    pub duration_s: f64,
    /// The figures.
    pub figures: RunFigures,
    /// The figures over each further window of `also_steady_from_s`, in its order.
    pub also_figures: Vec<RunFigures>,
    /// Wall time of the run [s].
    pub wall_s: f64,
    /// The per-run CSV, relative to the output directory.
    pub csv: Option<String>,
    /// The touchdown figures (aircraft runs on a scenario with a runway).
    pub touchdown: TouchdownOutcome,
}

/// One row of summary.csv: the fields are the columns, in [`SUMMARY_COLUMNS`] order (a test
/// checks), written by the `csv` crate (RFC 4180 quoting). Numbers print as Rust's `Display`
/// (shortest round-trip), `settle_s` as `nan` when the run never settled, booleans as 0/1, and
/// `-` where a parameter does not apply.
#[derive(Clone, Debug, serde::Serialize)]
#[allow(missing_docs)]
pub struct SummaryRow {
    pub case: String,
    pub plant: String,
    pub scenario: String,
    pub controller: String,
    pub tau_s: Num,
    pub rate_hz: Num,
    pub switching: String,
    pub derivative: String,
    pub mapping: String,
    pub turbulence: String,
    pub seed: u64,
    pub mc_sample: String,
    pub mass_f: Num,
    pub jx_f: Num,
    pub jy_f: Num,
    pub jz_f: Num,
    pub aero_f_min: Num,
    pub aero_f_max: Num,
    pub wind_n: Num,
    pub wind_e: Num,
    pub duration_s: Num,
    pub settle_s: OptNum,
    pub rms3_m: Num,
    pub max3_m: Num,
    pub rms_pn: Num,
    pub rms_pe: Num,
    pub rms_pd: Num,
    pub peak_pn: Num,
    pub peak_pe: Num,
    pub peak_pd: Num,
    pub rms_vn: Num,
    pub rms_ve: Num,
    pub rms_vd: Num,
    pub peak_vn: Num,
    pub peak_ve: Num,
    pub peak_vd: Num,
    pub peak_un_n: Num,
    pub peak_un_e: Num,
    pub peak_un_d: Num,
    pub tv_un_n: Num,
    pub tv_un_e: Num,
    pub tv_un_d: Num,
    pub max_jerk: Num,
    pub max_jerk_steady: Num,
    pub spikes: u64,
    pub spikes_steady: u64,
    pub sat_un_share: Num,
    pub sat_ail: Num,
    pub sat_ele: Num,
    pub sat_rud: Num,
    pub sat_thr: Num,
    pub eps_rate_peak: Num,
    pub eta_broken_share: Num,
    pub crashed: u8,
    pub success: u8,
    pub steady_from_s: Num,
    pub spike_jerk_mps3: Num,
    pub wall_s: Fixed3,
    pub sim_duration_s: Num,
    pub csv: String,
    pub td_t_s: OptNum,
    pub td_sink_mps: OptNum,
    pub td_along_m: OptNum,
    pub td_cross_m: OptNum,
    pub rollout_m: OptNum,
    pub stopped_on_runway: String,
    pub landed: String,
    pub td_nose_first: String,
}

/// A number written with `Display` (`1`, not `1.0`; `NaN` as `NaN`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl serde::Serialize for Num {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// An optional number: `Display`, or `nan` when absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptNum(pub Option<f64>);

impl serde::Serialize for OptNum {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0 {
            Some(x) => s.collect_str(&x),
            None => s.serialize_str("nan"),
        }
    }
}

/// A number with three decimals (wall times [s]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed3(pub f64);

impl serde::Serialize for Fixed3 {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{:.3}", self.0))
    }
}

impl CaseResult {
    /// The summary.csv row.
    pub fn row(&self, cfg: &SweepConfig) -> SummaryRow {
        self.row_for(&self.figures, cfg.steady_from_s, cfg)
    }

    /// The row of `summary_from_S.csv` for the `i`-th window of `also_steady_from_s`.
    pub fn also_row(&self, i: usize, cfg: &SweepConfig) -> Option<SummaryRow> {
        let f = self.also_figures.get(i)?;
        let from = *cfg.also_steady_from_s.get(i)?;
        Some(self.row_for(f, from, cfg))
    }

    fn row_for(&self, f: &RunFigures, steady_from_s: f64, cfg: &SweepConfig) -> SummaryRow {
        let c = &self.case;
        let p = self.perturbation.as_ref();
        let (amin, amax) = p.map_or((1.0, 1.0), |p| p.aero_range());
        let [rms_pn, rms_pe, rms_pd] = f.rms_pos_m.map(Num);
        let [peak_pn, peak_pe, peak_pd] = f.peak_pos_m.map(Num);
        let [rms_vn, rms_ve, rms_vd] = f.rms_vel_mps.map(Num);
        let [peak_vn, peak_ve, peak_vd] = f.peak_vel_mps.map(Num);
        let [peak_un_n, peak_un_e, peak_un_d] = f.peak_un_mps2.map(Num);
        let [tv_un_n, tv_un_e, tv_un_d] = f.tv_un_mps2.map(Num);
        let [sat_ail, sat_ele, sat_rud, sat_thr] = f.sat_surf_share.map(Num);
        let td = match self.touchdown {
            TouchdownOutcome::Touchdown(f) => Some(f),
            _ => None,
        };
        SummaryRow {
            case: c.id(),
            plant: match c.plant {
                Plant::Nominal => "nominal".into(),
                Plant::Aircraft => "aircraft".into(),
            },
            scenario: c.scenario.display().to_string(),
            controller: c.controller.to_string(),
            tau_s: Num(self.tau_s),
            rate_hz: Num(c.rate_hz),
            switching: self.switching.clone(),
            derivative: self.derivative.clone(),
            mapping: self.mapping.clone(),
            turbulence: self.turbulence.clone(),
            seed: self.seed,
            mc_sample: c.mc_sample.map_or_else(|| "-".into(), |i| i.to_string()),
            mass_f: Num(p.map_or(1.0, |p| p.mass)),
            jx_f: Num(p.map_or(1.0, |p| p.inertia[0])),
            jy_f: Num(p.map_or(1.0, |p| p.inertia[1])),
            jz_f: Num(p.map_or(1.0, |p| p.inertia[2])),
            aero_f_min: Num(amin),
            aero_f_max: Num(amax),
            wind_n: Num(p.map_or(0.0, |p| p.wind_ned_mps[0])),
            wind_e: Num(p.map_or(0.0, |p| p.wind_ned_mps[1])),
            duration_s: Num(self.duration_s),
            settle_s: OptNum(f.settle_s),
            rms3_m: Num(f.rms3_m),
            max3_m: Num(f.max3_m),
            rms_pn,
            rms_pe,
            rms_pd,
            peak_pn,
            peak_pe,
            peak_pd,
            rms_vn,
            rms_ve,
            rms_vd,
            peak_vn,
            peak_ve,
            peak_vd,
            peak_un_n,
            peak_un_e,
            peak_un_d,
            tv_un_n,
            tv_un_e,
            tv_un_d,
            max_jerk: Num(f.max_jerk_mps3),
            max_jerk_steady: Num(f.max_jerk_steady_mps3),
            spikes: f.spikes,
            spikes_steady: f.spikes_steady,
            sat_un_share: Num(f.sat_un_share),
            sat_ail,
            sat_ele,
            sat_rud,
            sat_thr,
            eps_rate_peak: Num(f.eps_rate_peak),
            eta_broken_share: Num(f.eta_broken_share),
            crashed: f.crashed as u8,
            success: f.success as u8,
            steady_from_s: Num(steady_from_s),
            spike_jerk_mps3: Num(cfg.spike_jerk_mps3),
            wall_s: Fixed3(self.wall_s),
            sim_duration_s: Num(f.duration_s),
            csv: self.csv.clone().unwrap_or_else(|| "-".into()),
            td_t_s: OptNum(td.map(|f| f.t_s)),
            td_sink_mps: OptNum(td.map(|f| f.sink_mps)),
            td_along_m: OptNum(td.map(|f| f.along_m)),
            td_cross_m: OptNum(td.map(|f| f.cross_m)),
            rollout_m: OptNum(td.and_then(|f| f.rollout_m)),
            stopped_on_runway: td
                .map_or_else(|| "-".into(), |f| u8::from(f.stopped_on_runway).to_string()),
            landed: match self.touchdown {
                TouchdownOutcome::NoRunway => "-".into(),
                TouchdownOutcome::None => "0".into(),
                TouchdownOutcome::Touchdown(t) => {
                    u8::from(!f.crashed && t.stopped_on_runway).to_string()
                }
            },
            td_nose_first: td.map_or_else(|| "-".into(), |f| u8::from(f.nose_first).to_string()),
        }
    }
}

/// The airframes of an aircraft case: the one the simulator flies and, when it differs, the
/// one the controller believes in (its nominal model). A Monte Carlo draw perturbs the
/// simulated airframe only: the controller keeps the file's.
pub fn airframes(
    perturbation: Option<&Perturbation>,
    file_airframe: Airframe,
) -> (Airframe, Option<Airframe>) {
    match perturbation {
        Some(p) => (p.apply(&file_airframe), Some(file_airframe)),
        None => (file_airframe, None),
    }
}

/// Runs one case; writes `out/runs/<id>.csv` when `log_rate_hz > 0`.
pub fn run_case(
    cfg: &SweepConfig,
    case: &Case,
    out: &Path,
    log_rate_hz: f64,
) -> anyhow::Result<CaseResult> {
    let wall = Instant::now();
    let mut scenario = Scenario::load(&case.scenario)
        .with_context(|| format!("loading {}", case.scenario.display()))?;
    if let Some(t) = case.turbulence {
        scenario.wind.turbulence = t;
    }
    if let Some(s) = case.seed {
        scenario.seed = s;
    }
    let perturbation = match (&cfg.monte_carlo, case.mc_sample) {
        (Some(mc), Some(i)) => Some(Perturbation::draw(mc, i)),
        _ => None,
    };
    if let Some(p) = &perturbation {
        for (w, d) in scenario.wind.steady_ned_mps.iter_mut().zip(p.wind_ned_mps) {
            *w += d;
        }
    }
    let duration_s = cfg.duration_s.unwrap_or(scenario.duration_s);
    let mut metrics = Windows(
        std::iter::once(cfg.steady_from_s)
            .chain(cfg.also_steady_from_s.iter().copied())
            .map(|from| SweepMetrics::new(from, cfg.spike_jerk_mps3))
            .collect(),
    );
    let csv_rel = (log_rate_hz > 0.0).then(|| format!("runs/{}.csv", case.id()));
    let log_every = if log_rate_hz > 0.0 {
        ((case.rate_hz / log_rate_hz).round() as u64).max(1)
    } else {
        1
    };
    let open =
        |extra: &[&str], text: &[&str]| -> anyhow::Result<Option<CsvWriter<BufWriter<File>>>> {
            match &csv_rel {
                None => Ok(None),
                Some(rel) => {
                    let path = out.join(rel);
                    let f = File::create(&path)
                        .with_context(|| format!("creating {}", path.display()))?;
                    Ok(Some(CsvWriter::with_text(BufWriter::new(f), extra, text)?))
                }
            }
        };
    let nondefault = |law: LawKind, s: String| if law == LawKind::Ndsc { s } else { "-".into() };
    let filtered = |s: String| {
        if case.controller == LawKind::Bsc {
            "-".to_string()
        } else {
            s
        }
    };
    let mut touchdown = TouchdownOutcome::NoRunway;
    let (tau_s, switching, derivative, mapping, turbulence) = match case.plant {
        Plant::Nominal => {
            let mut params = LawParams::position_loop();
            if let Some(t) = case.tau_s {
                params.tau_s = t;
            }
            if let Some(s) = case.switching {
                params.switching = s;
            }
            if let Some(d) = case.derivative {
                params.derivative = d;
            }
            params.validate().context("position-loop parameters")?;
            let mut csv = open(&nominal::EXTRA_COLUMNS, &[])?;
            nominal::simulate_observed(
                &scenario,
                case.controller,
                params.clone(),
                case.rate_hz,
                duration_s,
                csv.as_mut(),
                log_every,
                &mut metrics,
            )?;
            if let Some(w) = csv {
                w.finish()?;
            }
            (
                params.tau_s,
                nondefault(case.controller, params.switching.to_string()),
                filtered(params.derivative.to_string()),
                "-".to_string(),
                "-".to_string(),
            )
        }
        Plant::Aircraft => {
            let mut config = cfg.cascade_config(case.controller)?;
            if let Some(m) = case.mapping {
                config.mapping = m;
            }
            if let Some(s) = case.switching {
                config.position.switching = s.to_string();
            }
            if let Some(t) = case.tau_s {
                config.position.tau_s = t;
            }
            if let Some(d) = case.derivative {
                config.position.derivative = d.to_string();
            }
            let base = std::env::current_dir().context("current directory")?;
            let af_path = scenario.airframe_path(&base);
            let file_airframe = Airframe::load(&af_path)
                .with_context(|| format!("loading {}", af_path.display()))?;
            let (truth, believed) = airframes(perturbation.as_ref(), file_airframe);
            let (mission, plan_geo) = match &cfg.mission {
                Some(p) => {
                    let (items, geo) = crate::batch::load_plan(p)?;
                    (Some(items), geo)
                }
                None => (None, Default::default()),
            };
            let run = aircraft::AircraftRun {
                config: config.clone(),
                law: Some(case.controller),
                tau_s: case.tau_s,
                rate_hz: case.rate_hz,
                duration_s,
                nominal_airframe: believed,
                mission,
                plan_geo,
                params: Vec::new(),
            };
            let mut csv = open(&aircraft::EXTRA_COLUMNS, &aircraft::MISSION_COLUMNS)?;
            let summary = aircraft::simulate_observed(
                &scenario,
                truth,
                &run,
                csv.as_mut(),
                if log_rate_hz > 0.0 {
                    log_rate_hz
                } else {
                    case.rate_hz
                },
                &mut metrics,
            )?;
            if let Some(w) = csv {
                w.finish()?;
            }
            touchdown = summary.touchdown;
            (
                config.position.tau_s,
                nondefault(case.controller, config.position.switching.clone()),
                filtered(config.position.derivative.clone()),
                config::mapping_name(config.mapping).to_string(),
                config::turbulence_name(scenario.wind.turbulence).to_string(),
            )
        }
    };
    Ok(CaseResult {
        case: case.clone(),
        tau_s,
        switching,
        derivative,
        mapping,
        turbulence,
        seed: scenario.seed,
        perturbation,
        duration_s,
        figures: metrics.0.remove(0).finish(),
        also_figures: metrics.0.iter().map(SweepMetrics::finish).collect(),
        wall_s: wall.elapsed().as_secs_f64(),
        csv: csv_rel,
        touchdown,
    })
}

/// One [`SweepMetrics`] per steady window, all fed the same ticks (the first is summary.csv's).
struct Windows(Vec<SweepMetrics>);

impl crate::record::TickSink for Windows {
    fn on_tick(&mut self, rec: &crate::record::TickRecord) -> anyhow::Result<()> {
        for m in &mut self.0 {
            m.on_tick(rec)?;
        }
        Ok(())
    }
}

/// `summary_from_150.csv` for the window from 150 s (`Display` of the number).
pub fn also_summary_name(from_s: f64) -> String {
    format!("summary_from_{from_s}.csv")
}

/// Runs `cases` on `jobs` scoped worker threads pulling from a shared index; results in case
/// order. The first error stops the workers taking new cases and is returned. `progress`: draw
/// the progress line on stderr.
pub fn run_cases(
    cfg: &SweepConfig,
    cases: &[Case],
    out: &Path,
    log_rate_hz: f64,
    jobs: usize,
    progress: bool,
) -> anyhow::Result<Vec<CaseResult>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<CaseResult>>> = Mutex::new(vec![None; cases.len()]);
    let error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let bar = progress.then(|| Mutex::new(progress::Progress::new(&cfg.name, cases.len())));
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(cases.len().max(1)) {
            s.spawn(|| loop {
                if error.lock().unwrap().is_some() {
                    return;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else { return };
                match run_case(cfg, case, out, log_rate_hz) {
                    Ok(r) => results.lock().unwrap()[i] = Some(r),
                    Err(e) => {
                        error
                            .lock()
                            .unwrap()
                            .get_or_insert(e.context(format!("case {}", case.id())));
                        return;
                    }
                }
                if let Some(b) = &bar {
                    b.lock().unwrap().inc();
                }
            });
        }
    });
    if let Some(e) = error.into_inner().unwrap() {
        return Err(e);
    }
    Ok(results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.expect("every case ran"))
        .collect())
}

/// Writes summary.csv.
pub fn write_summary(path: &Path, cfg: &SweepConfig, results: &[CaseResult]) -> anyhow::Result<()> {
    let f = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    write_summary_to(BufWriter::new(f), cfg, results)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes summary.csv's text to `out`: the header (always, even without rows), then one
/// [`SummaryRow`] per result.
pub fn write_summary_to<W: Write>(
    out: W,
    cfg: &SweepConfig,
    results: &[CaseResult],
) -> anyhow::Result<()> {
    let mut w = ::csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(out);
    w.write_record(SUMMARY_COLUMNS)?;
    for r in results {
        w.serialize(r.row(cfg))?;
    }
    w.flush()?;
    Ok(())
}

/// Writes `summary_from_S.csv` for the `i`-th window of `also_steady_from_s`: the same layout.
pub fn write_also_summary(
    path: &Path,
    i: usize,
    cfg: &SweepConfig,
    results: &[CaseResult],
) -> anyhow::Result<()> {
    let f = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = ::csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(BufWriter::new(f));
    w.write_record(SUMMARY_COLUMNS)?;
    for r in results {
        if let Some(row) = r.also_row(i, cfg) {
            w.serialize(row)?;
        }
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Runs `ndscd sweep`.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    let (mut cfg, text) = SweepConfig::load(&args.config)?;
    if let Some(p) = &cfg.mission {
        // Read and checked once before any case runs (each case reads it again).
        crate::batch::load_plan(p)?;
    }
    let mut cases = cfg.cases()?;
    if let Some(only) = &args.only {
        cases.retain(|c| only.contains(&c.id()));
        anyhow::ensure!(!cases.is_empty(), "--only matched no case");
    }
    if let Some(laws) = &args.controllers {
        cases.retain(|c| laws.contains(&c.controller));
        anyhow::ensure!(!cases.is_empty(), "--controllers matched no case");
    }
    if args.list {
        for c in &cases {
            println!(
                "{} {} {} turbulence={} sample={}",
                c.id(),
                c.controller,
                c.scenario.display(),
                c.turbulence.map_or("-", config::turbulence_name),
                c.mc_sample.map_or_else(|| "-".into(), |i| i.to_string())
            );
        }
        return Ok(());
    }
    if let Some(g) = &args.gains {
        anyhow::ensure!(
            cfg.plant()? == crate::batch::Plant::Aircraft,
            "--gains applies to the aircraft only"
        );
        cfg.gains = Some(config::GainsSpec::One(g.clone()));
        // Checked against the laws that will fly it, before any case runs.
        for case in &cases {
            cfg.cascade_config(case.controller)
                .with_context(|| format!("--gains {}", g.display()))?;
        }
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("target/sweeps").join(&cfg.name));
    let log_rate_hz = args.log_rate.unwrap_or(cfg.log_rate_hz);
    anyhow::ensure!(
        log_rate_hz.is_finite() && log_rate_hz >= 0.0,
        "--log-rate must be >= 0"
    );
    std::fs::create_dir_all(out.join("runs"))
        .with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("sweep.toml"), &text)?;
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let wall = Instant::now();
    let results = run_cases(&cfg, &cases, &out, log_rate_hz, jobs, true)?;
    let summary = out.join("summary.csv");
    write_summary(&summary, &cfg, &results)?;
    for (i, &from) in cfg.also_steady_from_s.iter().enumerate() {
        write_also_summary(&out.join(also_summary_name(from)), i, &cfg, &results)?;
    }
    let cpu: f64 = results.iter().map(|r| r.wall_s).sum();
    let ok = results.iter().filter(|r| r.figures.success).count();
    println!(
        "sweep {}: {} runs ({} successful) in {:.1} s wall, {:.1} s in runs, {} jobs; {}",
        cfg.name,
        results.len(),
        ok,
        wall.elapsed().as_secs_f64(),
        cpu,
        jobs,
        summary.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result_with_scenario(scenario: &str) -> (SweepConfig, CaseResult) {
        let cfg = SweepConfig::parse(
            "name = \"t\"\nplant = \"nominal\"\nscenarios = [\"configs/scenarios/helix.toml\"]\n\
             controllers = [\"ndsc\"]\nduration_s = 1.0\n",
        )
        .unwrap();
        let mut case = cfg.cases().unwrap().remove(0);
        case.scenario = PathBuf::from(scenario);
        let r = CaseResult {
            case,
            tau_s: 0.05,
            switching: "sat".into(),
            derivative: "continuous".into(),
            mapping: "-".into(),
            turbulence: "-".into(),
            seed: 7,
            perturbation: None,
            duration_s: 1.0,
            figures: SweepMetrics::new(0.0, 1.0).finish(),
            also_figures: Vec::new(),
            wall_s: 0.12345,
            csv: None,
            touchdown: TouchdownOutcome::NoRunway,
        };
        (cfg, r)
    }

    #[test]
    fn the_row_struct_has_the_summary_columns_in_order() {
        let (cfg, r) = result_with_scenario("configs/scenarios/helix.toml");
        let mut w = ::csv::Writer::from_writer(Vec::new());
        w.serialize(r.row(&cfg)).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), SUMMARY_COLUMNS.join(","));
    }

    #[test]
    fn a_field_with_a_comma_and_a_quote_round_trips() {
        let odd = "configs/scenarios/a,b \"quoted\".toml";
        let (cfg, r) = result_with_scenario(odd);
        let mut out = Vec::new();
        write_summary_to(&mut out, &cfg, std::slice::from_ref(&r)).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        // RFC 4180: the field quoted, its quotes doubled.
        assert!(
            text.contains(",\"configs/scenarios/a,b \"\"quoted\"\".toml\","),
            "{text}"
        );
        let mut rd = ::csv::Reader::from_reader(out.as_slice());
        let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(header, SUMMARY_COLUMNS);
        let rows: Vec<::csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 1);
        let row = &rows[0];
        assert_eq!(row.len(), SUMMARY_COLUMNS.len());
        let col = |name: &str| {
            let i = SUMMARY_COLUMNS.iter().position(|c| *c == name).unwrap();
            row.get(i).unwrap().to_string()
        };
        assert_eq!(col("scenario"), odd);
        // Numbers as before: Display, `nan` for a run that never settled, 3 decimals of wall.
        assert_eq!(col("tau_s"), "0.05");
        assert_eq!(col("mass_f"), "1");
        assert_eq!(col("settle_s"), "nan");
        assert_eq!(col("rms3_m"), "NaN");
        assert_eq!(col("wall_s"), "0.123");
        assert_eq!(col("csv"), "-");
        assert_eq!(col("success"), "0");
    }

    /// `landed`: not crashed, a touchdown and stopped on the runway; `-` without a runway;
    /// the columns before it unchanged.
    #[test]
    fn landed_is_the_runway_verdict() {
        use crate::metrics::TouchdownFigures;
        let (cfg, mut r) = result_with_scenario("configs/scenarios/airfield.toml");
        let landed = |r: &CaseResult| r.row(&cfg).landed;
        assert_eq!(landed(&r), "-");
        r.touchdown = TouchdownOutcome::None;
        assert_eq!(landed(&r), "0");
        let td = |stopped| {
            TouchdownOutcome::Touchdown(TouchdownFigures {
                t_s: 300.0,
                sink_mps: 0.5,
                along_m: 100.0,
                cross_m: 0.2,
                rollout_m: Some(250.0),
                stopped_on_runway: stopped,
                nose_first: false,
            })
        };
        r.touchdown = td(true);
        assert_eq!(landed(&r), "1");
        assert_eq!(r.row(&cfg).stopped_on_runway, "1");
        r.touchdown = td(false);
        assert_eq!(landed(&r), "0");
        r.touchdown = td(true);
        r.figures.crashed = true;
        assert_eq!(landed(&r), "0");
        assert_eq!(r.row(&cfg).crashed, 1);
        assert_eq!(SUMMARY_COLUMNS[SUMMARY_COLUMNS.len() - 2], "landed");
        assert_eq!(r.row(&cfg).td_nose_first, "0");
        r.touchdown = TouchdownOutcome::None;
        assert_eq!(r.row(&cfg).td_nose_first, "-");
    }

    #[test]
    fn the_header_is_written_without_rows() {
        let (cfg, _) = result_with_scenario("x.toml");
        let mut out = Vec::new();
        write_summary_to(&mut out, &cfg, &[]).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            format!("{}\n", SUMMARY_COLUMNS.join(","))
        );
    }

    fn rows_without_wall(
        cfg: &SweepConfig,
        results: &[CaseResult],
        also: Option<usize>,
    ) -> Vec<String> {
        let mut out = Vec::new();
        let mut w = ::csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(&mut out);
        for r in results {
            let mut row = match also {
                None => r.row(cfg),
                Some(i) => r.also_row(i, cfg).unwrap(),
            };
            row.wall_s = Fixed3(0.0);
            w.serialize(row).unwrap();
        }
        drop(w);
        String::from_utf8(out)
            .unwrap()
            .lines()
            .map(String::from)
            .collect()
    }

    #[test]
    fn a_further_window_gives_the_rows_of_a_sweep_with_that_window() {
        let text = |from: &str, also: &str| {
            format!(
                "name = \"t\"\nplant = \"nominal\"\nscenarios = [\"{}/configs/scenarios/helix.toml\"]\n\
                 controllers = [\"ndsc\", \"dsc\"]\nduration_s = 12.0\nlog_rate_hz = 0.0\n\
                 steady_from_s = {from}\n{also}",
                env!("CARGO_MANIFEST_DIR")
            )
        };
        let both = SweepConfig::parse(&text("2.0", "also_steady_from_s = [8.0]\n")).unwrap();
        let late = SweepConfig::parse(&text("8.0", "")).unwrap();
        let early = SweepConfig::parse(&text("2.0", "")).unwrap();
        let out = std::env::temp_dir().join(format!("ndscd_sweep_windows_{}", std::process::id()));
        let run = |c: &SweepConfig| run_cases(c, &c.cases().unwrap(), &out, 0.0, 2, false).unwrap();
        let (rb, rl, re) = (run(&both), run(&late), run(&early));
        assert_eq!(
            rows_without_wall(&both, &rb, Some(0)),
            rows_without_wall(&late, &rl, None)
        );
        assert_eq!(
            rows_without_wall(&both, &rb, None),
            rows_without_wall(&early, &re, None)
        );
        // The windows do differ (else the test would show nothing).
        assert_ne!(
            rows_without_wall(&both, &rb, Some(0)),
            rows_without_wall(&both, &rb, None)
        );
        let e = SweepConfig::parse(&text("2.0", "also_steady_from_s = [2.0]\n")).unwrap_err();
        assert!(e.to_string().contains("also_steady_from_s"), "{e}");
    }
}
