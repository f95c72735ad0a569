//! The sweep file (`configs/sweeps/*.toml`) and its expansion into cases.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::batch::Plant;
use crate::control::{DerivativeEstimate, LawKind, Switching};
use crate::flight::MappingKind;
use ndsc_sim::scenario::Turbulence;

/// A sweep file. Every list is one axis of the grid; an omitted list is the batch's default.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Name (the default output directory is `target/sweeps/<name>`).
    pub name: String,
    /// `nominal` (eq. 19) or `aircraft`.
    pub plant: String,
    /// Scenario files; [`SweepConfig::load`] resolves them against the sweep file's directory
    /// ([`SweepConfig::parse`] keeps them as written).
    pub scenarios: Vec<PathBuf>,
    /// Mission file flown by every aircraft case (QGroundControl `.plan` or `QGC WPL 110`),
    /// resolved like `scenarios`.
    #[serde(default)]
    pub mission: Option<PathBuf>,
    /// Position-loop (and, on the aircraft, attitude-loop) laws.
    pub controllers: Vec<String>,
    /// Position-loop filter time constants [s]; empty: the default (nominal 0.05 s, aircraft the
    /// cascade's 0.2 s). BSC has no filter in the position loop: it runs once, at the default.
    #[serde(default)]
    pub tau_s: Vec<f64>,
    /// Control rates [Hz].
    #[serde(default = "default_rates")]
    pub rate_hz: Vec<f64>,
    /// NDSC switching functions (`sign`, `sat`, `tanh`); empty: the default. DSC and BSC have
    /// none: they run once.
    #[serde(default)]
    pub switching: Vec<String>,
    /// Position-loop filter derivative estimates (`continuous`, the paper's, or `sample`,
    /// ours); empty: the default (continuous). BSC has no filter: it runs once.
    #[serde(default)]
    pub derivative: Vec<String>,
    /// Aircraft mappings (`coordinated`, `paper`); empty: the cascade's default.
    #[serde(default)]
    pub mapping: Vec<String>,
    /// Dryden turbulence levels (`none`, `light`, `moderate`); empty: the scenario's.
    #[serde(default)]
    pub turbulence: Vec<String>,
    /// Scenario seeds (Dryden); empty: the scenario's. With `[monte_carlo]` the seed of sample
    /// `i` is `monte_carlo.seed + i` instead.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Run length [s]; default: the scenario's.
    pub duration_s: Option<f64>,
    /// Per-run CSV logging rate [Hz]; 0: no per-run CSV (summary only).
    #[serde(default = "default_log_rate")]
    pub log_rate_hz: f64,
    /// Start of the steady-state window of the summary [s].
    #[serde(default = "default_steady_from")]
    pub steady_from_s: f64,
    /// Further steady windows [s] measured on the same runs: for each `S`, `summary_from_S.csv`
    /// beside `summary.csv` holds the rows of the same sweep with `steady_from_s = S` (the same
    /// bytes as a second sweep with that window, but each run flown once).
    #[serde(default)]
    pub also_steady_from_s: Vec<f64>,
    /// A tick is a command spike when some axis of `u_n` changes faster than this [m/s^3].
    #[serde(default = "default_spike_jerk")]
    pub spike_jerk_mps3: f64,
    /// Random perturbations, one draw per sample shared by every controller (common random
    /// numbers).
    pub monte_carlo: Option<MonteCarlo>,
    /// Gains files (aircraft only; the `[controller]` overrides of `ndscd batch --gains`):
    /// one file for every case (`gains = "FILE"`) or one per law
    /// (`gains = { ndsc = "A", dsc = "B", bsc = "C" }`, an entry for each of `controllers`).
    /// Resolved like `scenarios`; left out: the compiled-in defaults.
    #[serde(default)]
    pub gains: Option<GainsSpec>,
}

/// The sweep file's `gains`: one file, or one per law.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum GainsSpec {
    /// The same file for every case.
    One(PathBuf),
    /// A file per law (`ndsc`, `dsc`, `bsc`).
    PerLaw(std::collections::BTreeMap<String, PathBuf>),
}

impl GainsSpec {
    fn paths_mut(&mut self) -> Vec<&mut PathBuf> {
        match self {
            Self::One(p) => vec![p],
            Self::PerLaw(m) => m.values_mut().collect(),
        }
    }
}

/// `[monte_carlo]`: `samples` draws of the simulated airframe and the steady wind.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarlo {
    /// Draws per grid cell.
    pub samples: u32,
    /// Base seed of the draws and of the scenario seed.
    #[serde(default = "default_mc_seed")]
    pub seed: u64,
    /// Relative half-width of the uniform mass factor (0.2: mass x U(0.8, 1.2)).
    #[serde(default)]
    pub mass: f64,
    /// Same for each principal inertia (independent per axis; J_xz scales with J_x and J_z).
    #[serde(default)]
    pub inertia: f64,
    /// Same for every aerodynamic coefficient (independently; not alpha_0 and the stall blend).
    #[serde(default)]
    pub aero: f64,
    /// Steady horizontal wind speed U(0, wind_max) [m/s], direction U(0, 2 pi).
    #[serde(default)]
    pub wind_max_mps: f64,
    /// A crosswind U(0, crosswind_max) [m/s] from a random side, at right angles to
    /// `crosswind_course_deg`, added to the wind above (0: none). For landings: the runway's
    /// course, so the draw is a pure crosswind, no head- or tailwind.
    #[serde(default)]
    pub crosswind_max_mps: f64,
    /// The course [deg, true] the crosswind blows across (a runway's heading).
    #[serde(default)]
    pub crosswind_course_deg: f64,
}

fn default_rates() -> Vec<f64> {
    vec![250.0]
}
fn default_log_rate() -> f64 {
    50.0
}
fn default_steady_from() -> f64 {
    60.0
}
fn default_spike_jerk() -> f64 {
    20.0
}
fn default_mc_seed() -> u64 {
    1000
}

/// One run of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Index in the grid (0-based), the id is `c0000`.
    pub index: usize,
    /// Plant.
    pub plant: Plant,
    /// Scenario file.
    pub scenario: PathBuf,
    /// Law.
    pub controller: LawKind,
    /// Position-loop tau override [s].
    pub tau_s: Option<f64>,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// NDSC switching override.
    pub switching: Option<Switching>,
    /// Filter derivative estimate override (position loop).
    pub derivative: Option<DerivativeEstimate>,
    /// Mapping override (aircraft).
    pub mapping: Option<MappingKind>,
    /// Turbulence override.
    pub turbulence: Option<Turbulence>,
    /// Scenario seed override.
    pub seed: Option<u64>,
    /// Monte Carlo sample index.
    pub mc_sample: Option<u32>,
}

impl Case {
    /// `c0007`.
    pub fn id(&self) -> String {
        format!("c{:04}", self.index)
    }
}

/// Parses a turbulence level.
pub fn parse_turbulence(s: &str) -> anyhow::Result<Turbulence> {
    match s {
        "none" => Ok(Turbulence::None),
        "light" => Ok(Turbulence::Light),
        "moderate" => Ok(Turbulence::Moderate),
        _ => anyhow::bail!("turbulence must be none, light or moderate, got {s:?}"),
    }
}

/// `none`, `light`, `moderate`.
pub fn turbulence_name(t: Turbulence) -> &'static str {
    match t {
        Turbulence::None => "none",
        Turbulence::Light => "light",
        Turbulence::Moderate => "moderate",
    }
}

/// Parses a mapping.
pub fn parse_mapping(s: &str) -> anyhow::Result<MappingKind> {
    match s {
        "paper" => Ok(MappingKind::Paper),
        "coordinated" => Ok(MappingKind::Coordinated),
        _ => anyhow::bail!("mapping must be paper or coordinated, got {s:?}"),
    }
}

/// `paper`, `coordinated`.
pub fn mapping_name(m: MappingKind) -> &'static str {
    match m {
        MappingKind::Paper => "paper",
        MappingKind::Coordinated => "coordinated",
    }
}

fn opt_list<T: Clone>(v: Vec<T>) -> Vec<Option<T>> {
    if v.is_empty() {
        vec![None]
    } else {
        v.into_iter().map(Some).collect()
    }
}

impl SweepConfig {
    /// Parses and checks a sweep file.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        let c: Self = toml::from_str(text)?;
        c.plant()?;
        anyhow::ensure!(!c.scenarios.is_empty(), "scenarios must not be empty");
        anyhow::ensure!(!c.controllers.is_empty(), "controllers must not be empty");
        anyhow::ensure!(!c.rate_hz.is_empty(), "rate_hz must not be empty");
        anyhow::ensure!(
            c.log_rate_hz.is_finite() && c.log_rate_hz >= 0.0,
            "log_rate_hz must be >= 0"
        );
        anyhow::ensure!(
            c.spike_jerk_mps3.is_finite() && c.spike_jerk_mps3 > 0.0,
            "spike_jerk_mps3 must be > 0"
        );
        anyhow::ensure!(c.steady_from_s >= 0.0, "steady_from_s must be >= 0");
        for &w in &c.also_steady_from_s {
            anyhow::ensure!(
                w.is_finite() && w >= 0.0 && w != c.steady_from_s,
                "also_steady_from_s must be >= 0 and differ from steady_from_s, got {w}"
            );
        }
        if c.plant()? == Plant::Nominal {
            anyhow::ensure!(
                c.mapping.is_empty() && c.turbulence.is_empty() && c.monte_carlo.is_none(),
                "mapping, turbulence and monte_carlo apply to the aircraft only"
            );
            anyhow::ensure!(c.mission.is_none(), "mission applies to the aircraft only");
            anyhow::ensure!(c.gains.is_none(), "gains apply to the aircraft only");
        }
        if let Some(GainsSpec::PerLaw(m)) = &c.gains {
            for law in m.keys() {
                law.parse::<LawKind>()
                    .map_err(|e| anyhow::anyhow!("gains: {e}"))?;
            }
            for law in &c.controllers {
                anyhow::ensure!(
                    m.contains_key(law),
                    "gains has no file for controller {law:?} (give one per law in controllers)"
                );
            }
        }
        if let Some(mc) = &c.monte_carlo {
            anyhow::ensure!(mc.samples > 0, "monte_carlo.samples must be > 0");
            for (n, v) in [
                ("mass", mc.mass),
                ("inertia", mc.inertia),
                ("aero", mc.aero),
            ] {
                anyhow::ensure!(
                    (0.0..1.0).contains(&v),
                    "monte_carlo.{n} must be in [0, 1), got {v}"
                );
            }
            anyhow::ensure!(
                mc.wind_max_mps >= 0.0,
                "monte_carlo.wind_max_mps must be >= 0"
            );
            anyhow::ensure!(
                mc.crosswind_max_mps >= 0.0 && mc.crosswind_course_deg.is_finite(),
                "monte_carlo.crosswind_max_mps must be >= 0 and crosswind_course_deg finite"
            );
        }
        c.cases()?;
        Ok(c)
    }

    /// Reads and checks a sweep file; its relative paths (`scenarios`, `mission`) are resolved
    /// against the file's directory ([`ndsc_sim::paths`]).
    pub fn load(path: &Path) -> anyhow::Result<(Self, String)> {
        use anyhow::Context;
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut c = Self::parse(&text).with_context(|| format!("in {}", path.display()))?;
        for s in &mut c.scenarios {
            *s = ndsc_sim::paths::resolve_input(path, s);
        }
        if let Some(m) = &c.mission {
            c.mission = Some(ndsc_sim::paths::resolve_input(path, m));
        }
        if let Some(g) = &mut c.gains {
            for p in g.paths_mut() {
                *p = ndsc_sim::paths::resolve_input(path, p);
            }
        }
        c.check_gains()
            .with_context(|| format!("in {}", path.display()))?;
        Ok((c, text))
    }

    /// Reads every gains file and checks it against the laws of its cases, so that a bad file
    /// stops the sweep before any case runs.
    pub fn check_gains(&self) -> anyhow::Result<()> {
        if self.gains.is_some() {
            anyhow::ensure!(
                self.plant()? == Plant::Aircraft,
                "gains apply to the aircraft only"
            );
        }
        for law in self.cases()?.iter().map(|c| c.controller) {
            self.cascade_config(law)?;
        }
        Ok(())
    }

    /// The gains file flown by `law`'s cases, if any.
    pub fn gains_for(&self, law: LawKind) -> Option<&Path> {
        match &self.gains {
            None => None,
            Some(GainsSpec::One(p)) => Some(p),
            Some(GainsSpec::PerLaw(m)) => m.get(&law.to_string()).map(PathBuf::as_path),
        }
    }

    /// The cascade configuration `law`'s cases start from: the compiled-in defaults with the
    /// law's gains file, if any, applied (and checked for that law).
    pub fn cascade_config(&self, law: LawKind) -> anyhow::Result<crate::flight::CascadeConfig> {
        use anyhow::Context;
        let base = crate::flight::CascadeConfig::default();
        match self.gains_for(law) {
            None => Ok(base),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading gains file {}", p.display()))?;
                base.with_gains_toml(&text, Some(law))
                    .with_context(|| format!("in gains file {}", p.display()))
            }
        }
    }

    /// The plant.
    pub fn plant(&self) -> anyhow::Result<Plant> {
        match self.plant.as_str() {
            "nominal" => Ok(Plant::Nominal),
            "aircraft" => Ok(Plant::Aircraft),
            p => anyhow::bail!("plant must be nominal or aircraft, got {p:?}"),
        }
    }

    /// The grid, in a fixed order (scenario, turbulence, mapping, rate, controller, tau,
    /// derivative, switching, seed, sample), BSC/DSC cells that would repeat dropped.
    pub fn cases(&self) -> anyhow::Result<Vec<Case>> {
        let plant = self.plant()?;
        let controllers = self
            .controllers
            .iter()
            .map(|c| c.parse::<LawKind>().map_err(|e| anyhow::anyhow!("{e}")))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let switching = self
            .switching
            .iter()
            .map(|s| s.parse::<Switching>().map_err(|e| anyhow::anyhow!("{e}")))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let derivative = self
            .derivative
            .iter()
            .map(|s| {
                s.parse::<DerivativeEstimate>()
                    .map_err(|e| anyhow::anyhow!("{e}"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mapping = self
            .mapping
            .iter()
            .map(|s| parse_mapping(s))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let turbulence = self
            .turbulence
            .iter()
            .map(|s| parse_turbulence(s))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for &t in &self.tau_s {
            anyhow::ensure!(t.is_finite() && t > 0.0, "tau_s must be > 0, got {t}");
        }
        for &r in &self.rate_hz {
            anyhow::ensure!(
                r.is_finite() && (1.0..=10_000.0).contains(&r),
                "rate_hz must be in [1, 10000], got {r}"
            );
        }
        let samples: Vec<Option<u32>> = match &self.monte_carlo {
            Some(mc) => (0..mc.samples).map(Some).collect(),
            None => vec![None],
        };
        let seeds = if self.monte_carlo.is_some() {
            vec![None]
        } else {
            opt_list(self.seeds.clone())
        };
        let mut out = Vec::new();
        for scenario in &self.scenarios {
            for &turb in &opt_list(turbulence.clone()) {
                for &map in &opt_list(mapping.clone()) {
                    for &rate in &self.rate_hz {
                        for &law in &controllers {
                            let taus = opt_list(self.tau_s.clone());
                            let taus = if law == LawKind::Bsc {
                                vec![None]
                            } else {
                                taus
                            };
                            let sws = opt_list(switching.clone());
                            let sws = if law == LawKind::Ndsc {
                                sws
                            } else {
                                vec![None]
                            };
                            let ders = if law == LawKind::Bsc {
                                vec![None]
                            } else {
                                opt_list(derivative.clone())
                            };
                            for (&tau, &der) in
                                taus.iter().flat_map(|t| ders.iter().map(move |d| (t, d)))
                            {
                                for &sw in &sws {
                                    for &seed in &seeds {
                                        for &mc in &samples {
                                            out.push(Case {
                                                index: out.len(),
                                                plant,
                                                scenario: scenario.clone(),
                                                controller: law,
                                                tau_s: tau,
                                                rate_hz: rate,
                                                switching: sw,
                                                derivative: der,
                                                mapping: map,
                                                turbulence: turb,
                                                seed: match (mc, &self.monte_carlo) {
                                                    (Some(i), Some(m)) => Some(m.seed + i as u64),
                                                    _ => seed,
                                                },
                                                mc_sample: mc,
                                            });
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_drops_the_cells_bsc_and_dsc_ignore() {
        let c = SweepConfig::parse(
            r#"
name = "t"
plant = "nominal"
scenarios = ["a.toml"]
controllers = ["ndsc", "dsc", "bsc"]
tau_s = [0.01, 0.1]
switching = ["sign", "sat"]
derivative = ["continuous", "sample"]
rate_hz = [50, 250]
"#,
        )
        .unwrap();
        let cases = c.cases().unwrap();
        // per rate: NDSC 2 tau x 2 derivative x 2 sw, DSC 2 tau x 2 derivative, BSC 1.
        assert_eq!(cases.len(), 2 * (8 + 4 + 1));
        let bsc: Vec<_> = cases
            .iter()
            .filter(|c| c.controller == LawKind::Bsc)
            .collect();
        assert!(bsc
            .iter()
            .all(|c| c.tau_s.is_none() && c.derivative.is_none() && c.switching.is_none()));
        assert!(cases.iter().enumerate().all(|(i, c)| c.index == i));
        assert_eq!(cases[0].id(), "c0000");
    }

    #[test]
    fn load_resolves_paths_beside_the_sweep_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let (c, _) = SweepConfig::load(&root.join("configs/sweeps/smoke.toml")).unwrap();
        assert_eq!(c.scenarios, vec![root.join("configs/scenarios/helix.toml")]);
        assert!(c.cases().unwrap()[0].scenario.exists());
        let e = SweepConfig::parse(
            "name = \"t\"\nplant = \"nominal\"\nscenarios = [\"a.toml\"]\ncontrollers = [\"bsc\"]\nmission = \"m.plan\"\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("mission"), "{e}");
    }

    #[test]
    fn aircraft_only_axes_are_refused_on_the_nominal_plant() {
        let e = SweepConfig::parse(
            "name = \"t\"\nplant = \"nominal\"\nscenarios = [\"a\"]\ncontrollers = [\"bsc\"]\nturbulence = [\"light\"]\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("aircraft only"), "{e}");
        let e = SweepConfig::parse(
            "name = \"t\"\nplant = \"aircraft\"\nscenarios = [\"a\"]\ncontrollers = [\"pid\"]\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("pid"), "{e}");
    }

    #[test]
    fn monte_carlo_samples_share_seeds_across_controllers() {
        let c = SweepConfig::parse(
            r#"
name = "mc"
plant = "aircraft"
scenarios = ["a.toml"]
controllers = ["ndsc", "bsc"]
[monte_carlo]
samples = 3
seed = 10
mass = 0.2
"#,
        )
        .unwrap();
        let cases = c.cases().unwrap();
        assert_eq!(cases.len(), 6);
        let seeds: Vec<_> = cases.iter().map(|c| c.seed.unwrap()).collect();
        assert_eq!(seeds, vec![10, 11, 12, 10, 11, 12]);
    }

    fn gains_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ndscd_gains_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn aircraft_sweep(dir: &Path, gains: &str) -> PathBuf {
        let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenarios/helix.toml");
        let text = format!(
            "name = \"t\"\nplant = \"aircraft\"\nscenarios = [{:?}]\ncontrollers = [\"ndsc\", \"dsc\"]\n{gains}\n",
            scenario.display().to_string()
        );
        let p = dir.join("sweep.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn gains_per_law_resolve_beside_the_sweep_file_and_reach_the_cases_config() {
        let d = gains_dir("per_law");
        std::fs::write(
            d.join("d.toml"),
            "[controller]\nlaw = \"dsc\"\n[controller.position]\nk = [0.3, 2.0]\n",
        )
        .unwrap();
        std::fs::write(d.join("n.toml"), "[controller.position]\ngamma = 0.1\n").unwrap();
        let p = aircraft_sweep(&d, "gains = { ndsc = \"n.toml\", dsc = \"d.toml\" }");
        let (c, _) = SweepConfig::load(&p).unwrap();
        assert_eq!(c.gains_for(LawKind::Dsc), Some(d.join("d.toml").as_path()));
        let dsc = c.cascade_config(LawKind::Dsc).unwrap();
        assert_eq!(dsc.position.k, vec![0.3, 2.0]);
        let ndsc = c.cascade_config(LawKind::Ndsc).unwrap();
        assert_eq!(ndsc.position.gamma, 0.1);
        assert_eq!(
            ndsc.position.k,
            crate::flight::CascadeConfig::default().position.k
        );
        // No file for BSC: the defaults.
        assert_eq!(c.gains_for(LawKind::Bsc), None);
    }

    #[test]
    fn bad_gains_are_refused_before_any_case_runs() {
        let d = gains_dir("bad");
        std::fs::write(d.join("d.toml"), "[controller]\nlaw = \"dsc\"\n").unwrap();
        // One file for every case, but it is DSC's and NDSC flies too.
        let e = SweepConfig::load(&aircraft_sweep(&d, "gains = \"d.toml\"")).unwrap_err();
        assert!(format!("{e:#}").contains("for dsc"), "{e:#}");
        // A law of controllers without a file.
        let e = SweepConfig::load(&aircraft_sweep(&d, "gains = { dsc = \"d.toml\" }")).unwrap_err();
        assert!(format!("{e:#}").contains("\"ndsc\""), "{e:#}");
        // A missing file.
        let e = SweepConfig::load(&aircraft_sweep(
            &d,
            "gains = { ndsc = \"missing.toml\", dsc = \"d.toml\" }",
        ))
        .unwrap_err();
        assert!(format!("{e:#}").contains("missing.toml"), "{e:#}");
        // Gains on the nominal plant.
        let e = SweepConfig::parse(
            "name = \"t\"\nplant = \"nominal\"\nscenarios = [\"a\"]\ncontrollers = [\"bsc\"]\ngains = \"g.toml\"\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("gains apply to the aircraft"), "{e}");
    }
}
