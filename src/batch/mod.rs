//! Headless runs writing CSV and a one-line summary (`ndscd batch`). The nominal plant of
//! eq. (19) lives in [`nominal`]; the aircraft plant comes with the flight cascade.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`BatchArgs`], [`Plant`], [`LawOverrides`] and [`run`]: the command line, the mission file, the run and its summary line |
//! | `nominal.rs` | the paper's nominal system, eq. (19), under NDSC, DSC or BSC |
//! | `aircraft.rs` | the 6-DOF simulator and the daemon's pilot in one process, no sockets |
//! | `csv.rs` | the batch CSV: the leading columns every batch shares ([`csv::BaseRow`]), then per-run extras |

pub mod aircraft;
pub mod csv;
pub mod nominal;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use ndsc_sim::scenario::Scenario;

use crate::control::{DerivativeEstimate, LawKind, LawParams, Switching};
use crate::vehicle::mission::plan_geo::PlanGeo;
use crate::vehicle::mission::MissionItem;
use crate::vehicle::params::{ParamType, ParamValue};

/// Which plant a batch runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plant {
    /// The paper's nominal double integrator, eq. (19).
    Nominal,
    /// The 6-DOF aircraft of `ndsc-sim` behind the full cascade.
    Aircraft,
}

/// Arguments of `ndscd batch`.
#[derive(clap::Args, Debug, Clone)]
pub struct BatchArgs {
    /// Plant to fly: the 6-DOF aircraft (default) or the paper's eq. (19) double integrator.
    #[arg(long, value_enum, default_value_t = Plant::Aircraft)]
    pub plant: Plant,
    /// Scenario file (initial state, trajectory, duration).
    #[arg(long, default_value = "configs/scenarios/helix.toml")]
    pub scenario: PathBuf,
    /// Position-loop law: ndsc, dsc or bsc.
    #[arg(long, default_value = "ndsc")]
    pub controller: LawKind,
    /// Filter time constant tau [s] (default from the law's defaults).
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Run length [s] (default: the scenario's).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Control rate [Hz].
    #[arg(long, default_value_t = 250.0)]
    pub rate: f64,
    /// CSV output file (default batch_<plant>_<controller>.csv).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write no CSV (the aircraft plant; the summary line is printed as usual).
    #[arg(long, conflicts_with = "out")]
    pub no_csv: bool,
    /// Physics (RK4) step [s] of the aircraft plant (default: the scenario's `[physics]
    /// step_s`).
    #[arg(long, value_name = "SECONDS")]
    pub physics_step: Option<f64>,
    /// Mission file to fly from t = 0 in AUTO.MISSION (QGroundControl `.plan` or `QGC WPL 110`),
    /// stored as if uploaded; `plannedHomePosition` sets nothing (PX4). A `.plan`'s geofence
    /// and rally points are stored with it, as `ndscd up` does.
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// A vehicle parameter set before t = 0, NAME=VALUE (repeatable; checked as a PARAM_SET
    /// is, a refused one flies nothing), e.g. `--param GF_ACTION=2`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Overrides of the loop parameters and the cascade's config file (boxed: keeps the CLI
    /// enum small).
    #[command(flatten)]
    pub law: Box<LawOverrides>,
}

/// Command-line overrides of [`LawParams::position_loop`] (and, for `--plant aircraft`, the
/// cascade's config file).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LawOverrides {
    /// NDSC switching function: sign, sat or tanh.
    #[arg(long)]
    pub switching: Option<Switching>,
    /// Boundary layer phi of sat/tanh [m/s].
    #[arg(long, allow_negative_numbers = true)]
    pub phi: Option<f64>,
    /// Filter derivative estimate: continuous (the paper's) or sample (ours).
    #[arg(long)]
    pub derivative: Option<DerivativeEstimate>,
    /// BSC/DSC gains k_1,k_2 (comma separated; one value broadcasts).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub k: Option<Vec<f64>>,
    /// NDSC gamma.
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// NDSC exponent numerator p (odd).
    #[arg(long)]
    pub p: Option<u32>,
    /// NDSC exponent denominator q (odd).
    #[arg(long)]
    pub q: Option<u32>,
    /// NDSC switching gain K [m/s^2].
    #[arg(long, allow_negative_numbers = true)]
    pub k_sw: Option<f64>,
    /// Filter error-rate bound eta [m/s^2].
    #[arg(long, allow_negative_numbers = true)]
    pub eta: Option<f64>,
    /// Output limits |u_n| per NED axis [m/s^2] (comma separated; one value broadcasts).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub u_max: Option<Vec<f64>>,
    /// Anti-windup bound on |I_i| [m s] and [m].
    #[arg(long, allow_negative_numbers = true)]
    pub integral_limit: Option<f64>,
    /// `--plant aircraft`: TOML file with the cascade's `[controller]` section (default: the
    /// compiled-in defaults, the same as configs/ndscd.toml).
    #[arg(long)]
    pub controller_config: Option<PathBuf>,
    /// `--plant aircraft`: gains file, a TOML of `[controller]` overrides (`law`,
    /// `attitude_law`, `[controller.position]`, `[controller.attitude]`, `[controller.thrust]`,
    /// any field), applied over the cascade's config file and under the flags above; e.g.
    /// configs/gains/*.toml or tools/tune.py's best.toml. A file naming another `law` than
    /// `--controller` is refused.
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
}

impl BatchArgs {
    /// The position-loop parameters: the defaults with the command line's overrides applied.
    pub fn law_params(&self) -> LawParams {
        let mut p = LawParams::position_loop();
        if let Some(v) = self.tau {
            p.tau_s = v;
        }
        self.law.apply(&mut p);
        p
    }
}

impl LawOverrides {
    /// Applies the overrides given on the command line to `p`.
    pub fn apply(&self, p: &mut LawParams) {
        if let Some(v) = self.switching {
            p.switching = v;
        }
        if let Some(v) = self.phi {
            p.phi = v;
        }
        if let Some(v) = self.derivative {
            p.derivative = v;
        }
        if let Some(v) = &self.k {
            p.k = v.clone();
        }
        if let Some(v) = self.gamma {
            p.gamma = v;
        }
        if let Some(v) = self.p {
            p.p = v;
        }
        if let Some(v) = self.q {
            p.q = v;
        }
        if let Some(v) = self.k_sw {
            p.k_sw = v;
        }
        if let Some(v) = self.eta {
            p.eta = v;
        }
        if let Some(v) = &self.u_max {
            p.u_max = v.clone();
        }
        if let Some(v) = self.integral_limit {
            p.integral_limit = v;
        }
    }
}

/// Loads and validates a `--mission` file (or a sweep's `mission`) with a `.plan`'s geofence
/// and rally points (read once, as `up` reads it; a `QGC WPL 110` file has neither).
pub fn load_plan(path: &Path) -> anyhow::Result<(Vec<MissionItem>, PlanGeo)> {
    use crate::vehicle::mission::{plan_file, plan_geo};
    Ok(plan_file::load_with(path, |t| {
        Ok((plan_file::parse(t)?, plan_geo::parse(t)?))
    })?)
}

/// Parses `--param NAME=VALUE` arguments: the value takes the parameter's declared type (an
/// INT32 must be a whole number) and is checked against its declaration (range, allowed
/// values, read-only) here, before anything is written; rules across parameters are checked
/// when the run sets them.
pub fn parse_params(args: &[String]) -> anyhow::Result<Vec<(String, ParamValue)>> {
    args.iter()
        .map(|a| {
            let (name, value) = a
                .split_once('=')
                .with_context(|| format!("--param {a}: want NAME=VALUE"))?;
            let (name, value) = (name.trim(), value.trim());
            let (_, decl) = crate::vehicle::params::find(name)
                .with_context(|| format!("--param {a}: no parameter {name}"))?;
            let v: f64 = value
                .parse()
                .with_context(|| format!("--param {a}: {value} is not a number"))?;
            let pv = match decl.ty {
                ParamType::Int32 => {
                    anyhow::ensure!(
                        v.fract() == 0.0 && v >= i32::MIN as f64 && v <= i32::MAX as f64,
                        "--param {a}: {name} is an INT32, {value} is not a whole number"
                    );
                    ParamValue::Int32(v as i32)
                }
                ParamType::Real32 => ParamValue::Real32(v as f32),
            };
            let pv = crate::vehicle::params::store::check_single(decl, pv)
                .map_err(|e| anyhow::anyhow!("--param {a}: {e}"))?;
            Ok((name.to_string(), pv))
        })
        .collect()
}

/// Runs `ndscd batch`.
pub fn run(args: BatchArgs) -> anyhow::Result<()> {
    let scenario = Scenario::load(&args.scenario)
        .with_context(|| format!("loading {}", args.scenario.display()))?;
    // A mission is read and checked by aircraft::run_cli before anything is flown or written.
    anyhow::ensure!(
        args.mission.is_none() || args.plant == Plant::Aircraft,
        "--mission flies the aircraft plant only"
    );
    anyhow::ensure!(
        args.law.gains.is_none() || args.plant == Plant::Aircraft,
        "--gains applies to the aircraft cascade only (--plant aircraft)"
    );
    anyhow::ensure!(
        !(args.no_csv || args.physics_step.is_some()) || args.plant == Plant::Aircraft,
        "--no-csv and --physics-step apply to the aircraft plant only (--plant aircraft)"
    );
    match args.plant {
        Plant::Nominal => run_nominal(&args, &scenario),
        Plant::Aircraft => aircraft::run_cli(&args, &scenario),
    }
}

/// Runs `run` on a new file for the CSV `out` and keeps it only if the run succeeds: the rows go
/// to `<out>.partial` beside it, renamed over `out` at the end, so a refused or failed run
/// (a bad parameter, a mission the vehicle refuses, a write error) leaves whatever `out` held
/// and no partial file. An `out` that exists and is not a regular file (`/dev/stdout`, a pipe)
/// is written directly.
pub(crate) fn csv_on_success<T>(
    out: &Path,
    run: impl FnOnce(File) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let special = std::fs::metadata(out).is_ok_and(|m| !m.is_file());
    if special {
        let file = File::create(out).with_context(|| format!("opening {}", out.display()))?;
        return run(file);
    }
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    let partial = out.with_file_name(name);
    let file = File::create(&partial).with_context(|| format!("creating {}", partial.display()))?;
    match run(file) {
        Ok(v) => {
            std::fs::rename(&partial, out)
                .with_context(|| format!("renaming {} to {}", partial.display(), out.display()))?;
            Ok(v)
        }
        Err(e) => {
            // The run's error is the one to report; a partial file that cannot be removed is
            // left beside it, named as such.
            let _ = std::fs::remove_file(&partial);
            Err(e)
        }
    }
}

fn run_nominal(args: &BatchArgs, scenario: &Scenario) -> anyhow::Result<()> {
    let params = args.law_params();
    params.validate().context("position-loop parameters")?;
    let duration = args.duration.unwrap_or(scenario.duration_s);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("batch_nominal_{}.csv", args.controller)));
    let r = csv_on_success(&out, |file| {
        let mut csv = csv::CsvWriter::new(BufWriter::new(file), &nominal::EXTRA_COLUMNS)?;
        let r = nominal::simulate(
            scenario,
            args.controller,
            params.clone(),
            args.rate,
            duration,
            Some(&mut csv),
        )?;
        csv.finish()?;
        Ok(r)
    })?;
    let s = r.summary;
    // The filter's derivative bias at this rate (0 for BSC, the sample derivative and Euler).
    let bias = if args.controller == LawKind::Bsc {
        0.0
    } else {
        params.derivative.slope_bias(1.0 / args.rate, params.tau_s)
    };
    let conv = match s.convergence_time_s {
        Some(t) => format!("{t:.2} s"),
        None => "never".to_string(),
    };
    let sw = if args.controller == LawKind::Ndsc {
        format!(" sw={}", params.switching)
    } else {
        String::new()
    };
    println!(
        "nominal {} tau={} rate={} Hz{sw}: converged(|e|<1 m for good)={conv} rms_after={:.4} m rms_last_third={:.4} m max_after={:.4} m \
         final={:.4} m peak|u_n|={:.3} m/s^2 (axis {:.3}) sat={:.1}% max|eps'|={:.3} vs eta={} ({} ticks over) slope_bias={:.1}% csv={}",
        args.controller,
        params.tau_s,
        args.rate,
        s.rms_after_m,
        s.rms_last_third_m,
        s.max_after_m,
        s.final_err_m,
        s.peak_u_norm_mps2,
        s.peak_u_comp_mps2,
        100.0 * s.saturated_fraction,
        r.eps_rate_peak,
        params.eta,
        r.eta_exceeded_steps,
        100.0 * bias,
        out.display()
    );
    Ok(())
}
