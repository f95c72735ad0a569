//! The paper's nominal system, eq. (19): per NED axis `p' = v`, `v' = u_n` (N = 2, f = 0),
//! integrated exactly for the zero-order-held command at the control rate, tracking the
//! scenario's reference with NDSC, DSC or BSC. The first reproduction of section 4.

use std::io::Write;

use nalgebra::{SVector, Vector3};
use ndsc_sim::scenario::Scenario;

use super::csv::{BaseRow, CsvWriter};
use crate::control::{ChainInput, LawKind, LawParams, ParamError, StrictFeedbackLaw};
use crate::guidance::{ReferenceGenerator, TrajectoryReference};
use crate::metrics::{NominalMetrics, NominalSummary};
use crate::record::{NoSink, TickRecord, TickSink};

/// Extra CSV columns written after the base columns.
pub const EXTRA_COLUMNS: [&str; 18] = [
    "s_n", "s_e", "s_d", "z1_n", "z1_e", "z1_d", "z2_n", "z2_e", "z2_d", "eps_n", "eps_e", "eps_d",
    "epsdot_n", "epsdot_e", "epsdot_d", "I1_n", "I1_e", "I1_d",
];

/// The double integrator of eq. (19), three axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalPlant {
    /// Position NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
}

impl NominalPlant {
    /// Advances by `dt_s` with `u` [m/s^2] held constant (exact).
    pub fn step(&mut self, u: &Vector3<f64>, dt_s: f64) {
        self.pos_ned_m += self.vel_ned_mps * dt_s + u * (0.5 * dt_s * dt_s);
        self.vel_ned_mps += u * dt_s;
    }

    /// The scenario's initial state: its position, and its airspeed along heading and flight
    /// path (no wind: ground velocity = air velocity).
    pub fn from_scenario(s: &Scenario) -> Self {
        let i = &s.initial;
        let (sg, cg) = i.flight_path_rad.sin_cos();
        let (sh, ch) = i.heading_rad.sin_cos();
        Self {
            pos_ned_m: Vector3::from(i.pos_ned_m),
            vel_ned_mps: Vector3::new(cg * ch, cg * sh, -sg) * i.airspeed_mps,
        }
    }
}

/// What a nominal run produced besides the CSV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalResult {
    /// Tracking figures.
    pub summary: NominalSummary,
    /// Largest `|eps_1'|` seen [m/s^2] (Assumption 1, compare with `eta`).
    pub eps_rate_peak: f64,
    /// Ticks on which `|eps_1'| > eta`.
    pub eta_exceeded_steps: u64,
    /// Ticks run.
    pub steps: u64,
    /// Peak `|s|` over the last half of the run (NDSC's surface; `z_2` for BSC/DSC) [m/s].
    pub s_peak_late: f64,
}

/// Runs the nominal plant on `scenario`'s trajectory for `duration_s` at `rate_hz`; writes every
/// tick to `csv` if given.
pub fn simulate<W: Write>(
    scenario: &Scenario,
    kind: LawKind,
    params: LawParams,
    rate_hz: f64,
    duration_s: f64,
    csv: Option<&mut CsvWriter<W>>,
) -> anyhow::Result<NominalResult> {
    simulate_observed(
        scenario,
        kind,
        params,
        rate_hz,
        duration_s,
        csv,
        1,
        &mut NoSink,
    )
}

/// As [`simulate`], writing every `log_every`-th tick to `csv` and showing every tick to
/// `observer` (`ndscd sweep`).
#[allow(clippy::too_many_arguments)]
pub fn simulate_observed<W: Write>(
    scenario: &Scenario,
    kind: LawKind,
    params: LawParams,
    rate_hz: f64,
    duration_s: f64,
    mut csv: Option<&mut CsvWriter<W>>,
    log_every: u64,
    observer: &mut dyn TickSink,
) -> anyhow::Result<NominalResult> {
    let log_every = log_every.max(1);
    anyhow::ensure!(
        rate_hz.is_finite() && rate_hz > 0.0,
        "--rate must be finite and > 0"
    );
    anyhow::ensure!(
        duration_s.is_finite() && duration_s > 0.0,
        "--duration must be finite and > 0"
    );
    let reference = TrajectoryReference::from(&scenario.trajectory);
    let mut law =
        StrictFeedbackLaw::<2, 3>::new(kind, params).map_err(|e: ParamError| anyhow::anyhow!(e))?;
    let mut plant = NominalPlant::from_scenario(scenario);
    let dt = 1.0 / rate_hz;
    let steps = (duration_s * rate_hz).round() as u64;
    let mut summary = NominalMetrics::default();
    let mut s_peak_late = 0.0f64;
    let zero = SVector::<f64, 3>::zeros();
    for k in 0..=steps {
        let t = k as f64 * dt;
        let r = reference.sample(t);
        let input = ChainInput::<2, 3> {
            x: [plant.pos_ned_m, plant.vel_ned_mps],
            f: [zero, zero],
            xd: r.pos_ned_m,
            xd_dot: r.vel_ned_mps,
            xd_ddot: r.acc_ned_mps2,
            bsc_phi_dot: None,
        };
        let u = law.step(&input, dt);
        let int = law.internals();
        anyhow::ensure!(
            int.fault.is_none(),
            "law fault at t = {t} s: {:?}",
            int.fault
        );
        if k >= steps / 2 {
            s_peak_late = s_peak_late.max(int.s.amax());
        }
        let base = BaseRow {
            t_s: t,
            pos_ned_m: plant.pos_ned_m,
            pos_ref_ned_m: r.pos_ned_m,
            vel_ned_mps: plant.vel_ned_mps,
            vel_ref_ned_mps: r.vel_ned_mps,
            u_n_ned_mps2: u,
        };
        let mut rec = TickRecord::tracking(k, t, dt, base);
        rec.u_saturated = int.saturated.iter().any(|&s| s);
        rec.pos_eps_rate_max = int.eps_rate_max;
        rec.eta_exceeded[0] = int.eta_exceeded;
        summary.on_tick(&rec)?;
        observer.on_tick(&rec)?;
        if let (Some(w), true) = (csv.as_deref_mut(), k % log_every == 0) {
            let mut extra = [0.0; EXTRA_COLUMNS.len()];
            for c in 0..3 {
                extra[c] = int.s[c];
                extra[3 + c] = int.z[0][c];
                extra[6 + c] = int.z[1][c];
                extra[9 + c] = int.eps[0][c];
                extra[12 + c] = int.eps_rate[0][c];
                extra[15 + c] = int.integral[0][c];
            }
            w.row(&base, &extra)?;
        }
        plant.step(&u, dt);
    }
    let int = law.internals();
    Ok(NominalResult {
        summary: summary.finish(),
        eps_rate_peak: int.eps_rate_peak,
        eta_exceeded_steps: int.eta_exceeded_steps,
        steps: steps + 1,
        s_peak_late,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bsc_on_the_bundled_helix_converges_like_the_documented_run() {
        let s = Scenario::parse(include_str!("../../configs/scenarios/helix.toml")).unwrap();
        let p = NominalPlant::from_scenario(&s);
        assert!((p.vel_ned_mps - Vector3::new(0.0, 50.0, 0.0)).norm() < 1e-12);
        let r = simulate::<Vec<u8>>(
            &s,
            LawKind::Bsc,
            LawParams::position_loop(),
            250.0,
            40.0,
            None,
        )
        .unwrap();
        // docs/CONTROL_LAWS.md: 20.27 s on the full 300 s run (same trajectory up to 40 s).
        let t = r.summary.convergence_time_s.unwrap();
        assert!((t - 20.27).abs() < 0.01, "{t}");
        assert_eq!(r.steps, 10_001);
        assert_eq!(r.eta_exceeded_steps, 0);
    }

    #[test]
    fn plant_is_exact_for_constant_acceleration() {
        let mut p = NominalPlant {
            pos_ned_m: Vector3::new(1.0, 2.0, 3.0),
            vel_ned_mps: Vector3::new(0.5, 0.0, -1.0),
        };
        let u = Vector3::new(2.0, -1.0, 0.0);
        for _ in 0..100 {
            p.step(&u, 0.01);
        }
        let want = Vector3::new(1.0 + 0.5 + 1.0, 2.0 - 0.5, 3.0 - 1.0);
        assert!((p.pos_ned_m - want).norm() < 1e-12);
    }
}
