//! Every run figure in one place: the bands and windows they are measured against, and the
//! accumulators that compute them from [`TickRecord`]s.
//!
//! - [`NominalMetrics`]: the nominal plant's one-line summary (`ndscd batch --plant nominal`),
//!   converged = within [`NOMINAL_CONVERGED_BAND_M`] for good;
//! - [`AircraftMetrics`]: the aircraft's one-line summary, the README's acceptance table
//!   ("within 5 m for good from" = [`CAPTURE_BAND_M`], "RMS / max error, t >= 60 s" =
//!   [`STEADY_FROM_S`], "throttle at limit");
//! - [`SweepMetrics`]: the figures of one row of the sweep's summary.csv (settling in
//!   [`CAPTURE_BAND_M`], success within [`SUCCESS_BAND_M`] over the steady window);
//! - [`TouchdownMetrics`]: the landing's touchdown figures from the simulator's truth (the
//!   batch's end line and summary.csv's `td_*` columns);
//! - [`ErrorStats`]: the status line's position error over a daemon run;
//! - [`Running`] and [`LogHistogram`]: the daemon loop's timing statistics.
//!
//! One set of definitions for every law and both plants:
//!
//! - **capture / settling / convergence time**, "within a band for good from t": the state time
//!   stamp (`TickRecord::base.t_s`) of the first tick inside the band (error `<` the band) after
//!   the last one outside, [`ForGood::since`]; none if the last tick is outside, and none after
//!   a crash (aircraft and sweep). The steady windows are on the same time stamps.
//! - **shares** (saturation, Assumption 1, envelope): ticks whose command was flown
//!   (`TickRecord::applied`) and had the property, over the ticks flown, not over the ticks
//!   planned: a run that crashed at 30 s reports its shares over those 30 s.
//! - **the engage step**: the command rate (jerk, spikes, total variation) starts from the
//!   command the vehicle flew on the tick before the law engaged, [`PRE_ENGAGE_U_N_MPS2`], so
//!   a law whose first command is a full-scale step is charged for it like any other.
//! - **units**: the position loop's `eps' = Phi_1' - Phihat_1'` is in m/s^2 (`Phi_1` is a
//!   velocity), the attitude loop's in rad/s^2.

use nalgebra::Vector3;

use crate::record::{TickRecord, TickSink};

/// The nominal plant's convergence band: "converged(|e|<1 m for good)" [m].
pub const NOMINAL_CONVERGED_BAND_M: f64 = 1.0;
/// The capture band of the aircraft acceptance criterion, "within 5 m for good from", also the
/// sweep's settling band (`settle_s`) [m].
pub const CAPTURE_BAND_M: f64 = 5.0;
/// Start of the aircraft's steady-state window, "RMS / max error, t >= 60 s" [s] (a sweep file
/// sets its own, `steady_from_s`).
pub const STEADY_FROM_S: f64 = 60.0;
/// The sweep's success band: no crash and the 3-D error within it over the whole steady
/// window [m].
pub const SUCCESS_BAND_M: f64 = 20.0;
/// The position-loop command `u_n` [m/s^2, NED] the vehicle flew on the tick before the law
/// engaged, from which the first command's step is measured. Both plants start from it: the
/// nominal plant of eq. (19) is a double integrator given no input before `t = 0`, and the
/// aircraft starts trimmed in straight flight along the reference's initial velocity
/// (`ndsc-sim`'s scenario start), whose inertial acceleration is zero. (A law engaged in
/// flight, e.g. after a failsafe, would start from the command flown before; the batch and
/// sweep runs all engage at `t = 0`.)
pub const PRE_ENGAGE_U_N_MPS2: [f64; 3] = [0.0; 3];
/// Slack on the start of a steady window [s]: a tick at `k / rate` counts from the window's
/// nominal start despite rounding.
pub const WINDOW_SLACK_S: f64 = 1e-9;

/// Whether time `t_s` is in the steady window starting at `from_s` [s].
pub fn in_window(t_s: f64, from_s: f64) -> bool {
    t_s >= from_s - WINDOW_SLACK_S
}

/// Tracks from when a series stays within a band for good: the first sample after the last one
/// at or above the band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForGood {
    band: f64,
    n: u64,
    first_s: Option<f64>,
    last_outside_s: Option<f64>,
    /// Time and index of the first sample inside since the last one outside.
    entry: Option<(f64, u64)>,
}

impl ForGood {
    /// Against `band` (same unit as the samples).
    pub fn new(band: f64) -> Self {
        Self {
            band,
            n: 0,
            first_s: None,
            last_outside_s: None,
            entry: None,
        }
    }

    /// One sample `x` at time `t_s`.
    pub fn push(&mut self, t_s: f64, x: f64) {
        self.first_s.get_or_insert(t_s);
        if x >= self.band {
            self.last_outside_s = Some(t_s);
            self.entry = None;
        } else if self.entry.is_none() {
            self.entry = Some((t_s, self.n));
        }
        self.n += 1;
    }

    /// Time and sample index from which the series stays inside to the end; None if the last
    /// sample is outside (or there is none).
    pub fn since(&self) -> Option<(f64, u64)> {
        self.entry
    }

    /// The time of the first sample.
    pub fn first_s(&self) -> Option<f64> {
        self.first_s
    }

    /// The time of the last sample outside the band.
    pub fn last_outside_s(&self) -> Option<f64> {
        self.last_outside_s
    }
}

fn rms(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        f64::NAN
    } else {
        (xs.iter().map(|e| e * e).sum::<f64>() / xs.len() as f64).sqrt()
    }
}

// --- the nominal plant --------------------------------------------------------------------

/// Accumulates the nominal run's figures; [`finish`](Self::finish) gives the
/// [`NominalSummary`].
#[derive(Clone, Debug)]
pub struct NominalMetrics {
    converged: ForGood,
    err_m: Vec<f64>,
    peak_u_norm: f64,
    peak_u_comp: f64,
    saturated_ticks: u64,
    ticks: u64,
}

impl Default for NominalMetrics {
    fn default() -> Self {
        Self {
            converged: ForGood::new(NOMINAL_CONVERGED_BAND_M),
            err_m: Vec::new(),
            peak_u_norm: 0.0,
            peak_u_comp: 0.0,
            saturated_ticks: 0,
            ticks: 0,
        }
    }
}

/// Figures of one nominal run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalSummary {
    /// First time after which the 3-D position error stays below [`NOMINAL_CONVERGED_BAND_M`]
    /// until the end of the run [s]; `None` if the last sample is outside the band.
    pub convergence_time_s: Option<f64>,
    /// RMS of the 3-D position error from the convergence time on (whole run if never) [m].
    pub rms_after_m: f64,
    /// RMS of the 3-D position error over the last third of the run (the steady state) [m].
    pub rms_last_third_m: f64,
    /// Largest 3-D position error after convergence (whole run if never) [m].
    pub max_after_m: f64,
    /// 3-D position error on the last sample [m].
    pub final_err_m: f64,
    /// Peak `|u_n|` (Euclidean norm) [m/s^2].
    pub peak_u_norm_mps2: f64,
    /// Peak `max_c |u_n,c|` [m/s^2].
    pub peak_u_comp_mps2: f64,
    /// Fraction of ticks with any component of `u_n` at its limit.
    pub saturated_fraction: f64,
}

impl NominalMetrics {
    /// Records one tick: time [s], position error NED [m], `u_n` [m/s^2], `u_n` at its limit.
    pub fn push(&mut self, t_s: f64, pos_err_ned_m: &Vector3<f64>, u_n: &Vector3<f64>, sat: bool) {
        let e = pos_err_ned_m.norm();
        self.converged.push(t_s, e);
        self.err_m.push(e);
        self.peak_u_norm = self.peak_u_norm.max(u_n.norm());
        self.peak_u_comp = self.peak_u_comp.max(u_n.amax());
        self.ticks += 1;
        if sat {
            self.saturated_ticks += 1;
        }
    }

    /// The summary of everything pushed.
    pub fn finish(&self) -> NominalSummary {
        let n = self.err_m.len();
        let (start, conv) = match self.converged.since() {
            Some((t, i)) => (i as usize, Some(t)),
            None => (0, None),
        };
        let tail = self.err_m.get(start.min(n)..).unwrap_or_default();
        let last = self.err_m.get((2 * n) / 3..).unwrap_or_default();
        NominalSummary {
            convergence_time_s: conv,
            rms_after_m: rms(tail),
            rms_last_third_m: rms(last),
            max_after_m: tail.iter().copied().fold(0.0, f64::max),
            final_err_m: self.err_m.last().copied().unwrap_or(f64::NAN),
            peak_u_norm_mps2: self.peak_u_norm,
            peak_u_comp_mps2: self.peak_u_comp,
            saturated_fraction: if self.ticks == 0 {
                0.0
            } else {
                self.saturated_ticks as f64 / self.ticks as f64
            },
        }
    }
}

impl TickSink for NominalMetrics {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let b = &rec.base;
        self.push(
            rec.t_s,
            &(b.pos_ned_m - b.pos_ref_ned_m),
            &b.u_n_ned_mps2,
            rec.u_saturated,
        );
        Ok(())
    }
}

// --- the aircraft -------------------------------------------------------------------------

/// Accumulates the aircraft run's figures (the README's acceptance table) on the state's time
/// stamps (`TickRecord::base.t_s`). Actuator, filter and envelope shares count the ticks whose
/// command was applied, over the ticks applied (module doc).
#[derive(Clone, Debug)]
pub struct AircraftMetrics {
    flown_ticks: u64,
    capture: ForGood,
    sum_sq: f64,
    n_steady: u64,
    max_steady: f64,
    sat_ticks: [u64; 4],
    held: u64,
    eps_peak: [f64; 2],
    eta_ticks: [u64; 2],
    env_ticks: u64,
    end_state_t_s: f64,
    crashed: bool,
}

/// Figures of one aircraft run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AircraftSummary {
    /// Simulated time [s].
    pub duration_s: f64,
    /// First time after which the 3-D error stays below [`CAPTURE_BAND_M`] to the end [s]
    /// (None after a crash).
    pub capture_time_s: Option<f64>,
    /// RMS 3-D error from [`STEADY_FROM_S`] to the end [m] (NaN if the run is shorter).
    pub rms_steady_m: f64,
    /// Largest 3-D error in that window [m].
    pub max_steady_m: f64,
    /// Share of the flown control ticks with aileron, elevator, rudder, throttle at a limit.
    pub saturated_share: [f64; 4],
    /// The aircraft hit the ground.
    pub crashed: bool,
    /// Control ticks on which the cascade held its command (non-finite state).
    pub held_ticks: u64,
    /// Peak filter error rate `max |eps'|` of the position [m/s^2] / attitude [rad/s^2] loop
    /// (Assumption 1).
    pub eps_rate_peak: [f64; 2],
    /// Share of the flown control ticks on which `max |eps'| > eta` (position / attitude loop).
    pub eta_exceeded_share: [f64; 2],
    /// Share of the flown control ticks on which the mapping cut the command (bank, load
    /// factor, alpha) or the climb guard acted.
    pub envelope_limited_share: f64,
    /// The touchdown figures (the batch fills them from the simulator's truth when the
    /// scenario has a runway).
    pub touchdown: TouchdownOutcome,
}

/// An aircraft must have had no wheel on the ground for this long before a main-wheel contact
/// counts as a touchdown [s] (so the take-off roll's last contact and a wheel skipping at
/// lift-off are not one).
pub const TOUCHDOWN_AIRBORNE_MIN_S: f64 = 2.0;
/// The touchdown sink rate is the CG's mean descent rate over its last this much of height
/// before touchdown [m].
pub const TOUCHDOWN_SINK_HEIGHT_M: f64 = 1.0;
/// Stopped: on the ground with a horizontal speed below this [m/s].
pub const STOPPED_SPEED_MPS: f64 = 0.5;
/// How much airborne history the sink rate may look back [s].
const SINK_HISTORY_S: f64 = 60.0;

/// The runway as the touchdown figures see it (local NED, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayBox {
    /// The threshold, north/east [m].
    pub threshold_ne_m: [f64; 2],
    /// Course along the runway, clockwise from north [rad].
    pub course_rad: f64,
    /// Length from the threshold [m].
    pub length_m: f64,
    /// Width [m].
    pub width_m: f64,
}

impl RunwayBox {
    /// Along (from the threshold, along the course) and across (right positive) of `ne` [m].
    pub fn along_across(&self, ne: [f64; 2]) -> (f64, f64) {
        along_across(self.threshold_ne_m, self.course_rad, ne)
    }

    /// `ne` lies on the runway's rectangle.
    pub fn contains(&self, ne: [f64; 2]) -> bool {
        let (a, c) = self.along_across(ne);
        (0.0..=self.length_m).contains(&a) && c.abs() <= 0.5 * self.width_m
    }
}

fn along_across(origin: [f64; 2], course_rad: f64, ne: [f64; 2]) -> (f64, f64) {
    let (s, c) = course_rad.sin_cos();
    let (dn, de) = (ne[0] - origin[0], ne[1] - origin[1]);
    (dn * c + de * s, -dn * s + de * c)
}

/// One landing's touchdown figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownFigures {
    /// Time of the first wheel contact after being airborne [s] (the nose wheel's, if it
    /// touched before the mains: see `nose_first`).
    pub t_s: f64,
    /// The CG's mean sink rate over its last [`TOUCHDOWN_SINK_HEIGHT_M`] before touchdown
    /// [m/s] (NaN if the history does not reach that high).
    pub sink_mps: f64,
    /// The CG's touchdown point along the runway course from the land point [m] (positive =
    /// beyond it).
    pub along_m: f64,
    /// ... and across it, right of the course positive [m].
    pub cross_m: f64,
    /// Horizontal distance from the touchdown point to where it stopped [m] (None: not
    /// stopped by the end of the run, or crashed).
    pub rollout_m: Option<f64>,
    /// Stopped, and on the runway's rectangle.
    pub stopped_on_runway: bool,
    /// The first contact was the nose wheel's, no main wheel touching: a poor landing (the
    /// flare's pitch too low) that is counted and reported, not hidden. Before this flag
    /// such a landing left no touchdown at all, because the nose wheel's contact ended the
    /// airborne period that the mains' contact needed.
    pub nose_first: bool,
}

/// What the touchdown figures of a run are.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum TouchdownOutcome {
    /// The scenario has no runway: no touchdown figures (the end line says nothing).
    #[default]
    NoRunway,
    /// A runway, but no touchdown after being airborne.
    None,
    /// The first touchdown.
    Touchdown(TouchdownFigures),
}

/// Touchdown detection and figures from the simulator's truth, one sample per tick.
#[derive(Clone, Debug)]
pub struct TouchdownMetrics {
    land_ne_m: [f64; 2],
    runway: RunwayBox,
    /// Since when no wheel has touched [s].
    airborne_since: Option<f64>,
    /// (time, CG down) while airborne, the last [`SINK_HISTORY_S`].
    history: std::collections::VecDeque<(f64, f64)>,
    touchdown: Option<(TouchdownFigures, [f64; 2])>,
    crashed: bool,
}

impl TouchdownMetrics {
    /// For a landing on `runway` aiming at `land_ne_m` (north/east [m]).
    pub fn new(runway: RunwayBox, land_ne_m: [f64; 2]) -> Self {
        Self {
            land_ne_m,
            runway,
            airborne_since: None,
            history: std::collections::VecDeque::new(),
            touchdown: None,
            crashed: false,
        }
    }

    /// One sample: time [s], CG position and velocity NED [m], [m/s], any wheel / a main wheel
    /// on the ground, crashed.
    pub fn on_sample(
        &mut self,
        t_s: f64,
        pos_ned_m: &Vector3<f64>,
        vel_ned_mps: &Vector3<f64>,
        on_ground: bool,
        mains_on_ground: bool,
        crashed: bool,
    ) {
        self.crashed |= crashed;
        let ne = [pos_ned_m.x, pos_ned_m.y];
        if let Some((f, td_ne)) = self.touchdown.as_mut() {
            let stopped = on_ground && vel_ned_mps.xy().norm() < STOPPED_SPEED_MPS;
            if f.rollout_m.is_none() && stopped && !self.crashed {
                f.rollout_m =
                    Some(((ne[0] - td_ne[0]).powi(2) + (ne[1] - td_ne[1]).powi(2)).sqrt());
                f.stopped_on_runway = self.runway.contains(ne);
            }
            return;
        }
        let airborne_long = self
            .airborne_since
            .is_some_and(|t0| t_s - t0 >= TOUCHDOWN_AIRBORNE_MIN_S - 1e-9);
        if on_ground && airborne_long {
            let (along_m, cross_m) = along_across(self.land_ne_m, self.runway.course_rad, ne);
            let f = TouchdownFigures {
                t_s,
                sink_mps: self.sink_rate(t_s, pos_ned_m.z),
                along_m,
                cross_m,
                rollout_m: None,
                stopped_on_runway: false,
                nose_first: !mains_on_ground,
            };
            self.touchdown = Some((f, ne));
            return;
        }
        if on_ground {
            self.airborne_since = None;
            self.history.clear();
        } else {
            self.airborne_since.get_or_insert(t_s);
            self.history.push_back((t_s, pos_ned_m.z));
            while self
                .history
                .front()
                .is_some_and(|&(t0, _)| t0 < t_s - SINK_HISTORY_S)
            {
                self.history.pop_front();
            }
        }
    }

    /// 1 m over the time since the CG was last [`TOUCHDOWN_SINK_HEIGHT_M`] higher than at
    /// `down_m` (linear between the samples either side).
    fn sink_rate(&self, t_s: f64, down_m: f64) -> f64 {
        let level = down_m - TOUCHDOWN_SINK_HEIGHT_M;
        let mut later = (t_s, down_m);
        for &(t, z) in self.history.iter().rev() {
            if z <= level {
                let (t1, z1) = later;
                let tc = if z1 > z {
                    t + (level - z) / (z1 - z) * (t1 - t)
                } else {
                    t
                };
                return if t_s > tc {
                    TOUCHDOWN_SINK_HEIGHT_M / (t_s - tc)
                } else {
                    f64::NAN
                };
            }
            later = (t, z);
        }
        f64::NAN
    }

    /// The outcome so far.
    pub fn finish(&self) -> TouchdownOutcome {
        match self.touchdown {
            Some((f, _)) => TouchdownOutcome::Touchdown(f),
            None => TouchdownOutcome::None,
        }
    }
}

impl AircraftMetrics {
    /// An empty accumulator. (`_planned_ticks`, the run's planned length, is no longer the
    /// shares' denominator: they are over the ticks flown.)
    pub fn new(_planned_ticks: u64) -> Self {
        Self {
            flown_ticks: 0,
            capture: ForGood::new(CAPTURE_BAND_M),
            sum_sq: 0.0,
            n_steady: 0,
            max_steady: 0.0,
            sat_ticks: [0; 4],
            held: 0,
            eps_peak: [0.0; 2],
            eta_ticks: [0; 2],
            env_ticks: 0,
            end_state_t_s: 0.0,
            crashed: false,
        }
    }

    /// The figures of everything observed.
    pub fn finish(&self) -> AircraftSummary {
        let ticks = self.flown_ticks.max(1) as f64;
        let end = self.end_state_t_s;
        let capture = if self.crashed {
            None
        } else {
            self.capture.since().map(|(t, _)| t)
        };
        AircraftSummary {
            duration_s: end,
            capture_time_s: capture,
            rms_steady_m: if self.n_steady > 0 {
                (self.sum_sq / self.n_steady as f64).sqrt()
            } else {
                f64::NAN
            },
            max_steady_m: if self.n_steady > 0 {
                self.max_steady
            } else {
                f64::NAN
            },
            saturated_share: self.sat_ticks.map(|n| n as f64 / ticks),
            crashed: self.crashed,
            held_ticks: self.held,
            eps_rate_peak: self.eps_peak,
            eta_exceeded_share: self.eta_ticks.map(|n| n as f64 / ticks),
            envelope_limited_share: self.env_ticks as f64 / ticks,
            touchdown: TouchdownOutcome::NoRunway,
        }
    }
}

impl TickSink for AircraftMetrics {
    fn on_tick(&mut self, rec: &TickRecord) -> anyhow::Result<()> {
        let t = rec.base.t_s;
        let err = rec.pos_err_m();
        self.end_state_t_s = t;
        self.crashed = rec.crashed;
        self.capture.push(t, err);
        if in_window(t, STEADY_FROM_S) {
            self.sum_sq += err * err;
            self.n_steady += 1;
            self.max_steady = self.max_steady.max(err);
        }
        if rec.applied {
            self.flown_ticks += 1;
            for (c, &sat) in rec.surfaces_saturated.iter().enumerate() {
                self.sat_ticks[c] += sat as u64;
            }
            self.held += rec.held as u64;
            self.eps_peak[0] = self.eps_peak[0].max(rec.pos_eps_rate_max);
            self.eps_peak[1] = self.eps_peak[1].max(rec.att_eps_rate_max);
            self.env_ticks += rec.envelope_limited as u64;
            for (c, &x) in rec.eta_exceeded.iter().enumerate() {
                self.eta_ticks[c] += x as u64;
            }
        }
        Ok(())
    }
}

// --- the sweep ----------------------------------------------------------------------------

/// Accumulates the figures of one sweep run, from every control tick (not the logged CSV),
/// on the state's time stamps (`TickRecord::base.t_s`).
///
/// Definitions (docs/REPRODUCTION.md repeats them):
/// - settling time: the first time after which the 3-D position error stays below
///   [`CAPTURE_BAND_M`] to the end of the run (None if the last tick is outside, or a crash);
/// - the steady window is `t >= steady_from_s`; RMS and peak position and velocity errors per
///   NED axis, and the 3-D RMS and max, are over that window;
/// - `u_n`: peak `|u_n,c|` and total variation `sum |u_n,c(k) - u_n,c(k-1)|` per axis over the
///   whole run, the engage step included: `u_n(-1)` = [`PRE_ENGAGE_U_N_MPS2`], one period
///   before the first tick;
/// - a spike is a tick on which some axis of `u_n` moves faster than `spike_jerk_mps3`
///   (`|du_n,c| / dt`, the engage step included); counted over the whole run and over the
///   steady window;
/// - shares over the ticks flown (`applied`): `u_n` at the position law's `u_max` (any axis),
///   each surface at a limit (aircraft), Assumption 1 broken;
/// - success: no crash and the 3-D error within [`SUCCESS_BAND_M`] over the whole steady
///   window.
#[derive(Clone, Debug)]
pub struct SweepMetrics {
    steady_from_s: f64,
    spike_jerk: f64,
    flown: u64,
    last_t: f64,
    settle: ForGood,
    n_steady: u64,
    sq_pos: Vector3<f64>,
    peak_pos: Vector3<f64>,
    sq_vel: Vector3<f64>,
    peak_vel: Vector3<f64>,
    sq_3d: f64,
    max_3d: f64,
    peak_u: Vector3<f64>,
    tv_u: Vector3<f64>,
    last_u: Option<(f64, Vector3<f64>)>,
    max_jerk: f64,
    max_jerk_steady: f64,
    spikes: u64,
    spikes_steady: u64,
    sat_u: u64,
    sat_surf: [u64; 4],
    eps_peak: f64,
    eta_ticks: u64,
    crashed: bool,
}

/// The figures of one sweep run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunFigures {
    /// Simulated time reached [s].
    pub duration_s: f64,
    /// Settling time [s].
    pub settle_s: Option<f64>,
    /// 3-D RMS and max over the steady window [m].
    pub rms3_m: f64,
    /// Max 3-D error over the steady window [m].
    pub max3_m: f64,
    /// RMS position error per NED axis over the steady window [m].
    pub rms_pos_m: [f64; 3],
    /// Peak |position error| per axis over the steady window [m].
    pub peak_pos_m: [f64; 3],
    /// RMS velocity error per axis over the steady window [m/s].
    pub rms_vel_mps: [f64; 3],
    /// Peak |velocity error| per axis over the steady window [m/s].
    pub peak_vel_mps: [f64; 3],
    /// Peak |u_n,c| over the run [m/s^2].
    pub peak_un_mps2: [f64; 3],
    /// Total variation of u_n,c over the run [m/s^2].
    pub tv_un_mps2: [f64; 3],
    /// Max |du_n,c/dt| over the run, the engage step included [m/s^3].
    pub max_jerk_mps3: f64,
    /// Max |du_n,c/dt| over the steady window [m/s^3].
    pub max_jerk_steady_mps3: f64,
    /// Spike ticks over the run.
    pub spikes: u64,
    /// Spike ticks over the steady window.
    pub spikes_steady: u64,
    /// Share of the flown ticks with u_n at its limit.
    pub sat_un_share: f64,
    /// Share of the flown ticks with aileron, elevator, rudder, throttle at a limit.
    pub sat_surf_share: [f64; 4],
    /// Peak position-loop `|eps'|` [m/s^2].
    pub eps_rate_peak: f64,
    /// Share of the flown ticks with Assumption 1 broken (`|eps'| > eta`).
    pub eta_broken_share: f64,
    /// The aircraft crashed.
    pub crashed: bool,
    /// No crash, and within [`SUCCESS_BAND_M`] over the steady window (which must be non-empty).
    pub success: bool,
}

impl SweepMetrics {
    /// Figures with the steady window from `steady_from_s` and the spike threshold
    /// `spike_jerk_mps3`.
    pub fn new(steady_from_s: f64, spike_jerk_mps3: f64) -> Self {
        Self {
            steady_from_s,
            spike_jerk: spike_jerk_mps3,
            flown: 0,
            last_t: 0.0,
            settle: ForGood::new(CAPTURE_BAND_M),
            n_steady: 0,
            sq_pos: Vector3::zeros(),
            peak_pos: Vector3::zeros(),
            sq_vel: Vector3::zeros(),
            peak_vel: Vector3::zeros(),
            sq_3d: 0.0,
            max_3d: 0.0,
            peak_u: Vector3::zeros(),
            tv_u: Vector3::zeros(),
            last_u: None,
            max_jerk: 0.0,
            max_jerk_steady: 0.0,
            spikes: 0,
            spikes_steady: 0,
            sat_u: 0,
            sat_surf: [0; 4],
            eps_peak: 0.0,
            eta_ticks: 0,
            crashed: false,
        }
    }

    /// The figures of everything observed.
    pub fn finish(&self) -> RunFigures {
        let n = self.n_steady as f64;
        let ticks = self.flown.max(1) as f64;
        let rms = |v: Vector3<f64>| {
            if self.n_steady == 0 {
                [f64::NAN; 3]
            } else {
                [(v.x / n).sqrt(), (v.y / n).sqrt(), (v.z / n).sqrt()]
            }
        };
        let peak = |v: Vector3<f64>| {
            if self.n_steady == 0 {
                [f64::NAN; 3]
            } else {
                [v.x, v.y, v.z]
            }
        };
        let settle = if self.crashed {
            None
        } else {
            self.settle.since().map(|(t, _)| t)
        };
        let (rms3, max3) = if self.n_steady == 0 {
            (f64::NAN, f64::NAN)
        } else {
            ((self.sq_3d / n).sqrt(), self.max_3d)
        };
        RunFigures {
            duration_s: self.last_t,
            settle_s: settle,
            rms3_m: rms3,
            max3_m: max3,
            rms_pos_m: rms(self.sq_pos),
            peak_pos_m: peak(self.peak_pos),
            rms_vel_mps: rms(self.sq_vel),
            peak_vel_mps: peak(self.peak_vel),
            peak_un_mps2: [self.peak_u.x, self.peak_u.y, self.peak_u.z],
            tv_un_mps2: [self.tv_u.x, self.tv_u.y, self.tv_u.z],
            max_jerk_mps3: self.max_jerk,
            max_jerk_steady_mps3: self.max_jerk_steady,
            spikes: self.spikes,
            spikes_steady: self.spikes_steady,
            sat_un_share: self.sat_u as f64 / ticks,
            sat_surf_share: self.sat_surf.map(|k| k as f64 / ticks),
            eps_rate_peak: self.eps_peak,
            eta_broken_share: self.eta_ticks as f64 / ticks,
            crashed: self.crashed,
            success: !self.crashed && self.n_steady > 0 && self.max_3d <= SUCCESS_BAND_M,
        }
    }
}

impl TickSink for SweepMetrics {
    fn on_tick(&mut self, tk: &TickRecord) -> anyhow::Result<()> {
        let b = &tk.base;
        let t = b.t_s;
        let e = b.pos_ned_m - b.pos_ref_ned_m;
        let ev = b.vel_ned_mps - b.vel_ref_ned_mps;
        let err = e.norm();
        self.last_t = t;
        self.crashed |= tk.crashed;
        self.settle.push(t, err);
        let steady = in_window(t, self.steady_from_s);
        if steady {
            self.n_steady += 1;
            self.sq_pos += e.component_mul(&e);
            self.sq_vel += ev.component_mul(&ev);
            self.peak_pos = self.peak_pos.sup(&e.abs());
            self.peak_vel = self.peak_vel.sup(&ev.abs());
            self.sq_3d += err * err;
            self.max_3d = self.max_3d.max(err);
        }
        let u = b.u_n_ned_mps2;
        self.peak_u = self.peak_u.sup(&u.abs());
        let before = self
            .last_u
            .unwrap_or((t - tk.dt_s, Vector3::from(PRE_ENGAGE_U_N_MPS2)));
        {
            let (t0, u0) = before;
            let du = (u - u0).abs();
            self.tv_u += du;
            let dt = t - t0;
            if dt > 0.0 {
                let jerk = du.max() / dt;
                self.max_jerk = self.max_jerk.max(jerk);
                if jerk > self.spike_jerk {
                    self.spikes += 1;
                    if steady {
                        self.spikes_steady += 1;
                    }
                }
                if steady {
                    self.max_jerk_steady = self.max_jerk_steady.max(jerk);
                }
            }
        }
        self.last_u = Some((t, u));
        if tk.applied {
            self.flown += 1;
            self.sat_u += tk.u_saturated as u64;
            for (c, &s) in tk.surfaces_saturated.iter().enumerate() {
                self.sat_surf[c] += s as u64;
            }
            self.eta_ticks += tk.eta_exceeded[0] as u64;
        }
        if tk.pos_eps_rate_max.is_finite() {
            self.eps_peak = self.eps_peak.max(tk.pos_eps_rate_max);
        }
        Ok(())
    }
}

// --- the daemon ---------------------------------------------------------------------------

/// The 3-D position error over a daemon run: last, RMS and max (the status line's closing
/// figures).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    sq_sum: f64,
    /// Samples.
    pub n: u64,
    /// Largest sample [m].
    pub max_m: f64,
    /// Last sample [m] (NaN when empty).
    pub last_m: f64,
}

impl Default for ErrorStats {
    fn default() -> Self {
        Self {
            sq_sum: 0.0,
            n: 0,
            max_m: 0.0,
            last_m: f64::NAN,
        }
    }
}

impl ErrorStats {
    /// Adds an error sample [m].
    pub fn push(&mut self, err_m: f64) {
        self.sq_sum += err_m * err_m;
        self.n += 1;
        self.max_m = self.max_m.max(err_m);
        self.last_m = err_m;
    }

    /// RMS of the samples [m] (NaN when empty).
    pub fn rms_m(&self) -> f64 {
        (self.sq_sum / self.n as f64).sqrt()
    }
}

/// Running mean, standard deviation, min and max (Welford).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Running {
    /// Samples.
    pub n: u64,
    mean: f64,
    m2: f64,
    /// Smallest sample.
    pub min: f64,
    /// Largest sample.
    pub max: f64,
}

impl Running {
    /// Adds a sample.
    pub fn push(&mut self, x: f64) {
        if self.n == 0 {
            self.min = x;
            self.max = x;
        }
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// Mean (NaN when empty).
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.mean
        }
    }

    /// Population standard deviation (NaN when empty).
    pub fn std(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            (self.m2 / self.n as f64).sqrt()
        }
    }
}

/// A histogram on a log scale from 1 us to 10 s, 100 bins per decade (bin width 2.3 %), for
/// percentiles of periods and ages [s].
#[derive(Clone, Debug, PartialEq)]
pub struct LogHistogram {
    counts: Vec<u64>,
    n: u64,
}

impl Default for LogHistogram {
    fn default() -> Self {
        Self {
            counts: vec![0; (Self::DECADES * Self::PER_DECADE) as usize],
            n: 0,
        }
    }
}

impl LogHistogram {
    const LO_S: f64 = 1e-6;
    const PER_DECADE: u32 = 100;
    const DECADES: u32 = 7;

    /// Adds a sample [s] (below 1 us counts in the first bin, above 10 s in the last).
    pub fn push(&mut self, x_s: f64) {
        let last = self.counts.len() - 1;
        let i = if x_s.is_nan() {
            return;
        } else if x_s <= Self::LO_S {
            0
        } else {
            (((x_s / Self::LO_S).log10() * Self::PER_DECADE as f64).floor() as usize).min(last)
        };
        self.counts[i] += 1;
        self.n += 1;
    }

    /// The `q` quantile (0..=1) [s], the geometric middle of its bin; NaN when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut cum = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            cum += c;
            if cum >= rank {
                return Self::LO_S * 10f64.powf((i as f64 + 0.5) / Self::PER_DECADE as f64);
            }
        }
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::csv::BaseRow;

    /// A record at `t` with error `err_n` along north and `u_n` along north.
    fn rec(k: u64, t: f64, err_n: f64, u_n: f64) -> TickRecord<'static> {
        let z = Vector3::zeros();
        let mut r = TickRecord::tracking(
            k,
            t,
            1.0,
            BaseRow {
                t_s: t,
                pos_ned_m: Vector3::new(err_n, 0.0, 0.0),
                pos_ref_ned_m: z,
                vel_ned_mps: Vector3::new(0.0, 1.0, 0.0),
                vel_ref_ned_mps: z,
                u_n_ned_mps2: Vector3::new(u_n, 0.0, 0.0),
            },
        );
        r.u_saturated = u_n >= 4.0;
        r.surfaces_saturated = [false, false, false, u_n >= 4.0];
        r.pos_eps_rate_max = 0.1;
        r
    }

    /// A synthetic error series decaying 1 m per second from 30 m (t = 0..=40 s, 1 s ticks).
    fn decaying() -> Vec<TickRecord<'static>> {
        (0..=40u64)
            .map(|k| rec(k, k as f64, (30.0 - k as f64).max(0.25), 0.0))
            .collect()
    }

    #[test]
    fn each_band_is_crossed_where_the_series_says() {
        // Error 30 - t: leaves 20 m at t = 10 (20 itself is outside: `>=`), 5 m at t = 25,
        // 1 m at t = 29; inside at the next tick.
        let series = decaying();
        let mut nominal = NominalMetrics::default();
        let mut aircraft = AircraftMetrics::new(40);
        let mut sweep = SweepMetrics::new(0.0, f64::INFINITY);
        let mut success = ForGood::new(SUCCESS_BAND_M);
        for r in &series {
            nominal.on_tick(r).unwrap();
            aircraft.on_tick(r).unwrap();
            sweep.on_tick(r).unwrap();
            success.push(r.t_s, r.pos_err_m());
        }
        assert_eq!(nominal.finish().convergence_time_s, Some(30.0));
        assert_eq!(aircraft.finish().capture_time_s, Some(26.0));
        assert_eq!(sweep.finish().settle_s, Some(26.0));
        assert_eq!(success.since(), Some((11.0, 11)));
        // The steady window of the sweep from 0 s holds 30 m: not a success.
        assert!(!sweep.finish().success);
        let mut late = SweepMetrics::new(11.0, f64::INFINITY);
        series.iter().for_each(|r| late.on_tick(r).unwrap());
        assert!(late.finish().success);
        // The aircraft's steady window starts at 60 s: none of this 40 s run.
        assert!(aircraft.finish().rms_steady_m.is_nan());
    }

    #[test]
    fn a_series_ending_outside_never_converges() {
        let mut g = ForGood::new(CAPTURE_BAND_M);
        for (t, e) in [(0.0, 1.0), (1.0, 2.0), (2.0, 5.0)] {
            g.push(t, e);
        }
        assert_eq!(g.since(), None);
        assert_eq!(g.first_s(), Some(0.0));
        assert_eq!(g.last_outside_s(), Some(2.0));
        let mut a = AircraftMetrics::new(2);
        for (k, e) in [1.0, 2.0, 5.0].into_iter().enumerate() {
            a.on_tick(&rec(k as u64, k as f64, e, 0.0)).unwrap();
        }
        assert_eq!(a.finish().capture_time_s, None);
        // Inside from the first tick: converged at the first tick.
        let mut a = AircraftMetrics::new(1);
        a.on_tick(&rec(0, 0.0, 1.0, 0.0)).unwrap();
        a.on_tick(&rec(1, 1.0, 1.0, 0.0)).unwrap();
        assert_eq!(a.finish().capture_time_s, Some(0.0));
    }

    #[test]
    fn nominal_convergence_is_the_last_exit_from_the_band() {
        let mut b = NominalMetrics::default();
        let u = Vector3::new(3.0, 4.0, 0.0);
        for (t, e) in [(0.0, 5.0), (1.0, 0.5), (2.0, 1.5), (3.0, 0.3), (4.0, 0.4)] {
            b.push(t, &Vector3::new(e, 0.0, 0.0), &u, false);
        }
        let s = b.finish();
        assert_eq!(s.convergence_time_s, Some(3.0));
        assert!((s.rms_after_m - ((0.09 + 0.16) / 2.0f64).sqrt()).abs() < 1e-12);
        assert_eq!(s.peak_u_norm_mps2, 5.0);
        assert_eq!(s.peak_u_comp_mps2, 4.0);
        let mut never = NominalMetrics::default();
        never.push(0.0, &Vector3::new(2.0, 0.0, 0.0), &u, true);
        assert_eq!(never.finish().convergence_time_s, None);
    }

    #[test]
    fn aircraft_shares_count_applied_ticks_over_the_flown_ones() {
        // Planned for 100 ticks, crashed after 4 flown, throttle at its stop on 2 of them and
        // on the unflown last one: 2 / 4, not 2 / 100 (nor 3 / 5).
        let mut a = AircraftMetrics::new(100);
        for k in 0..=4u64 {
            let mut r = rec(k, 60.0 + k as f64, 1.0, 0.0);
            r.surfaces_saturated = [false, false, false, k % 2 == 0];
            r.applied = k < 4;
            r.held = k == 4;
            r.crashed = k == 4;
            a.on_tick(&r).unwrap();
        }
        let s = a.finish();
        assert_eq!(s.saturated_share[3], 0.5);
        assert_eq!(s.held_ticks, 0);
        assert_eq!(s.rms_steady_m, 1.0);
        assert_eq!(s.duration_s, 64.0);
        assert!(s.crashed && s.capture_time_s.is_none());
        // The sweep's shares, the same way.
        let mut m = SweepMetrics::new(0.0, 10.0);
        for k in 0..=4u64 {
            let mut r = rec(k, k as f64, 1.0, if k % 2 == 0 { 4.0 } else { 0.0 });
            r.applied = k < 4;
            m.on_tick(&r).unwrap();
        }
        assert_eq!(m.finish().sat_un_share, 0.5);
    }

    #[test]
    fn the_engage_step_is_charged_to_every_law_alike() {
        // Law A's first command is already at the box corner (4 m/s^2): a step from the
        // pre-engage 0 in one tick. Law B starts at 0 and reaches 4 on its second tick. Both
        // move 4 m/s^2 in one period: the same peak jerk, one spike each, the same total
        // variation.
        let dt = 0.1;
        let run = |us: &[f64]| {
            let mut m = SweepMetrics::new(0.0, 10.0);
            for (k, &u) in us.iter().enumerate() {
                let mut r = rec(k as u64, k as f64 * dt, 1.0, u);
                r.dt_s = dt;
                m.on_tick(&r).unwrap();
            }
            m.finish()
        };
        let a = run(&[4.0, 4.0, 4.0]);
        let b = run(&[0.0, 4.0, 4.0]);
        for f in [a, b] {
            assert!((f.max_jerk_mps3 - 40.0).abs() < 1e-9, "{}", f.max_jerk_mps3);
            assert_eq!(f.spikes, 1);
            assert!((f.tv_un_mps2[0] - 4.0).abs() < 1e-12);
        }
    }

    #[test]
    fn sweep_figures_by_hand() {
        let mut m = SweepMetrics::new(2.0, 10.0);
        // t:   0    1    2    3    4
        // err: 10   3    6    2    1    -> settles at 3 (last exit from 5 m at t = 2)
        // u:   4    0    1    1    0.5  -> TV (4 from the pre-engage 0) + 4 + 1 + 0 + 0.5 = 9.5,
        //                                 spikes: |du|/dt > 10: none
        for (k, (t, e, u)) in [
            (0.0, 10.0, 4.0),
            (1.0, 3.0, 0.0),
            (2.0, 6.0, 1.0),
            (3.0, 2.0, 1.0),
            (4.0, 1.0, 0.5),
        ]
        .into_iter()
        .enumerate()
        {
            m.on_tick(&rec(k as u64, t, e, u)).unwrap();
        }
        let f = m.finish();
        assert_eq!(f.settle_s, Some(3.0));
        let rms = ((36.0 + 4.0 + 1.0) / 3.0f64).sqrt();
        assert!((f.rms3_m - rms).abs() < 1e-12);
        assert!((f.rms_pos_m[0] - rms).abs() < 1e-12);
        assert_eq!(f.rms_pos_m[1], 0.0);
        assert_eq!(f.max3_m, 6.0);
        assert_eq!(f.peak_pos_m[0], 6.0);
        assert_eq!(f.rms_vel_mps[1], 1.0);
        assert_eq!(f.peak_un_mps2[0], 4.0);
        assert!((f.tv_un_mps2[0] - 9.5).abs() < 1e-12);
        assert_eq!(f.spikes, 0);
        assert_eq!(f.max_jerk_steady_mps3, 1.0);
        assert_eq!(f.max_jerk_mps3, 4.0);
        assert!((f.sat_un_share - 0.2).abs() < 1e-12);
        assert!((f.sat_surf_share[3] - 0.2).abs() < 1e-12);
        assert!(f.success);
    }

    #[test]
    fn sweep_spikes_never_settled_and_failure() {
        let mut m = SweepMetrics::new(0.0, 10.0);
        m.on_tick(&rec(0, 0.0, 1.0, 0.0)).unwrap();
        m.on_tick(&rec(1, 0.1, 1.0, 2.0)).unwrap(); // 20 m/s^3: a spike
        m.on_tick(&rec(2, 0.2, 30.0, 2.0)).unwrap();
        let f = m.finish();
        assert_eq!(f.spikes, 1);
        assert_eq!(f.spikes_steady, 1);
        assert_eq!(f.settle_s, None);
        assert!(!f.success);
        // Inside the band from the start: settled at the first tick.
        let mut m = SweepMetrics::new(0.0, 10.0);
        m.on_tick(&rec(0, 0.0, 1.0, 0.0)).unwrap();
        m.on_tick(&rec(1, 0.5, 1.0, 0.0)).unwrap();
        assert_eq!(m.finish().settle_s, Some(0.0));
    }

    #[test]
    fn a_crash_is_never_settled_nor_a_success() {
        let mut m = SweepMetrics::new(0.0, 10.0);
        m.on_tick(&rec(0, 0.0, 1.0, 0.0)).unwrap();
        let mut t = rec(1, 0.1, 1.0, 0.0);
        t.crashed = true;
        m.on_tick(&t).unwrap();
        let f = m.finish();
        assert!(f.crashed && !f.success && f.settle_s.is_none());
    }

    #[test]
    fn error_stats() {
        let mut e = ErrorStats::default();
        assert!(e.last_m.is_nan());
        e.push(3.0);
        e.push(4.0);
        assert!((e.rms_m() - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((e.max_m, e.last_m, e.n), (4.0, 4.0, 2));
    }

    #[test]
    fn histogram_quantiles_within_a_bin() {
        let mut h = LogHistogram::default();
        for i in 1..=1000 {
            h.push(i as f64 * 1e-5); // 10 us .. 10 ms, uniform
        }
        for (q, want) in [(0.5, 5e-3), (0.99, 9.9e-3), (0.01, 1e-4)] {
            let got = h.quantile(q);
            assert!((got / want - 1.0).abs() < 0.025, "q{q}: {got} vs {want}");
        }
        assert!(LogHistogram::default().quantile(0.5).is_nan());
    }

    #[test]
    fn running_stats_match_direct_formulas() {
        let xs = [4.0, 4.1, 3.9, 4.0, 4.5];
        let mut r = Running::default();
        xs.iter().for_each(|&x| r.push(x));
        let mean = xs.iter().sum::<f64>() / 5.0;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 5.0;
        assert!((r.mean() - mean).abs() < 1e-12);
        assert!((r.std() - var.sqrt()).abs() < 1e-12);
        assert_eq!((r.min, r.max, r.n), (3.9, 4.5, 5));
    }

    fn runway() -> RunwayBox {
        RunwayBox {
            threshold_ne_m: [0.0, 0.0],
            course_rad: std::f64::consts::FRAC_PI_2,
            length_m: 1200.0,
            width_m: 30.0,
        }
    }

    /// A landing east at 30 m/s, 3 m north of the centre line, sinking 2 m/s from 20 m up to
    /// touchdown at CG down -1.4 m, then braking at 3 m/s^2 to a stop; sampled at 100 Hz.
    fn land(td: &mut TouchdownMetrics, start_on_ground: bool) {
        let dt = 0.01;
        let mut t = 0.0;
        if start_on_ground {
            for _ in 0..100 {
                let p = Vector3::new(3.0, 10.0, -1.4);
                td.on_sample(t, &p, &Vector3::zeros(), true, true, false);
                t += dt;
            }
        }
        let (mut e, mut z, mut v) = (100.0, -20.0, 30.0);
        while z < -1.4 {
            td.on_sample(
                t,
                &Vector3::new(3.0, e, z),
                &Vector3::new(0.0, v, 2.0),
                false,
                false,
                false,
            );
            e += v * dt;
            z += 2.0 * dt;
            t += dt;
        }
        while v > 0.0 {
            td.on_sample(
                t,
                &Vector3::new(3.0, e, -1.4),
                &Vector3::new(0.0, v, 0.0),
                true,
                true,
                false,
            );
            e += v * dt;
            v -= 3.0 * dt;
            t += dt;
        }
        td.on_sample(
            t,
            &Vector3::new(3.0, e, -1.4),
            &Vector3::zeros(),
            true,
            true,
            false,
        );
    }

    #[test]
    fn touchdown_figures_of_a_synthetic_landing() {
        let mut td = TouchdownMetrics::new(runway(), [0.0, 100.0]);
        land(&mut td, true);
        let TouchdownOutcome::Touchdown(f) = td.finish() else {
            panic!("no touchdown");
        };
        // 18.6 m of descent at 2 m/s: 9.3 s at 30 m/s = 279 m past the land point (one sample
        // of 0.3 m either way); 3 m north of an eastbound course is 3 m left.
        assert!((f.t_s - 1.0 - 9.3).abs() < 0.011, "{}", f.t_s);
        // 1 m in 0.5 s, give or take one 0.01 s sample at the touchdown end.
        assert!(
            (f.sink_mps - 2.0).abs() < 2.0 * 0.011 / 0.5,
            "{}",
            f.sink_mps
        );
        assert!((f.along_m - 279.0).abs() < 0.31, "{}", f.along_m);
        assert!((f.cross_m + 3.0).abs() < 1e-9, "{}", f.cross_m);
        // v^2 / (2 a) = 150 m, within one sample's 0.3 m.
        assert!(
            (f.rollout_m.unwrap() - 150.0).abs() < 0.31,
            "{:?}",
            f.rollout_m
        );
        assert!(f.stopped_on_runway);
    }

    #[test]
    fn a_nose_wheel_first_landing_is_a_touchdown_flagged_nose_first() {
        // Airborne 5 s, then the nose wheel alone for 0.5 s, then all wheels, braking to a
        // stop: one touchdown at the nose wheel's contact, flagged, with its roll-out.
        let mut td = TouchdownMetrics::new(runway(), [0.0, 100.0]);
        let (mut t, mut e, mut v) = (0.0, 100.0, 30.0);
        let dt = 0.01;
        while v > 0.0 {
            let (on, mains) = match t {
                t if t < 5.0 => (false, false),
                t if t < 5.5 => (true, false),
                _ => (true, true),
            };
            let z = if on { -1.4 } else { -1.4 - (5.0 - t) };
            td.on_sample(
                t,
                &Vector3::new(0.0, e, z),
                &Vector3::new(0.0, v, 0.0),
                on,
                mains,
                false,
            );
            e += v * dt;
            if mains {
                v -= 3.0 * dt;
            }
            t += dt;
        }
        td.on_sample(
            t,
            &Vector3::new(0.0, e, -1.4),
            &Vector3::zeros(),
            true,
            true,
            false,
        );
        let TouchdownOutcome::Touchdown(f) = td.finish() else {
            panic!("a nose-wheel-first landing left no touchdown");
        };
        assert!(f.nose_first);
        assert!((f.t_s - 5.0).abs() < 0.011, "{}", f.t_s);
        assert!(f.rollout_m.is_some() && f.stopped_on_runway);
        // The synthetic main-wheel landing is not flagged.
        let mut td = TouchdownMetrics::new(runway(), [0.0, 100.0]);
        land(&mut td, true);
        let TouchdownOutcome::Touchdown(f) = td.finish() else {
            panic!("no touchdown");
        };
        assert!(!f.nose_first);
    }

    #[test]
    fn a_short_hop_is_no_touchdown_and_no_runway_means_off_it() {
        // Wheels off for 1 s (under the 2 s) and back: not a touchdown.
        let mut td = TouchdownMetrics::new(runway(), [0.0, 0.0]);
        let p = Vector3::new(0.0, 50.0, -1.5);
        for k in 0..300 {
            let t = k as f64 * 0.01;
            let air = (100..200).contains(&k);
            td.on_sample(t, &p, &Vector3::new(0.0, 20.0, 0.0), !air, !air, false);
        }
        assert_eq!(td.finish(), TouchdownOutcome::None);
        // A stop beyond the runway's end is not on the runway.
        let short = RunwayBox {
            length_m: 400.0,
            ..runway()
        };
        let mut td = TouchdownMetrics::new(short, [0.0, 100.0]);
        land(&mut td, false);
        let TouchdownOutcome::Touchdown(f) = td.finish() else {
            panic!("no touchdown");
        };
        assert!(f.rollout_m.is_some() && !f.stopped_on_runway);
        assert!(!short.contains([0.0, -1.0]) && short.contains([14.0, 399.0]));
    }
}
