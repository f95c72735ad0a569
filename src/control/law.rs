//! The strict-feedback tracking law of eq. (3) for an N-th order chain of D-vectors: one struct
//! running BSC (eq. 5), DSC (eq. 6) or NDSC (eqs. 7-8), with anti-windup, output limits, a
//! guard against non-finite input and output, and its internals exposed for logging. No
//! allocation in `step`.

use nalgebra::SVector;

use super::filter::FirstOrderFilter;
use super::params::{LawKind, LawParams, ParamError};
use super::{bsc, dsc, ndsc};

/// One tick's input. States and `f_i` as in eq. (3): `x_i' = f_i + x_{i+1}`, `x_N' = f_N + u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainInput<const N: usize, const D: usize> {
    /// States `x_1..x_N`.
    pub x: [SVector<f64, D>; N],
    /// `f_i(xi_i)` evaluated by the caller (model knowledge), i = 1..N.
    pub f: [SVector<f64, D>; N],
    /// Reference output `x_d`.
    pub xd: SVector<f64, D>,
    /// `x_d'`.
    pub xd_dot: SVector<f64, D>,
    /// `x_d''`: BSC's analytic `Phi_1'` when the caller gives no `bsc_phi_dot`.
    pub xd_ddot: SVector<f64, D>,
    /// Analytic `Phi_i'`, i = 1..N (entry N unused), for BSC when N > 2 or `f_1` is not constant.
    pub bsc_phi_dot: Option<[SVector<f64, D>; N]>,
}

/// Why a step held its last output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LawFault {
    /// A state, `f_i`, reference or `dt` was not finite (or `dt <= 0`).
    NonFiniteInput,
    /// BSC with N > 2 and no `bsc_phi_dot`: the analytic derivative it needs is missing.
    MissingBscDerivative,
    /// The law's own arithmetic produced a non-finite value.
    NonFiniteOutput,
}

/// Everything the law computed on its last good step (indices are layers i - 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Internals<const N: usize, const D: usize> {
    /// Errors `z_i` of eq. (4) (`z_i = x_i - Phi_{i-1}`, unfiltered `Phi`).
    pub z: [SVector<f64, D>; N],
    /// Hypersurface `s` of eq. (7) (NDSC); `z_N` for BSC and DSC.
    pub s: SVector<f64, D>,
    /// Virtual controls `Phi_i`; entry N is the unlimited `u`.
    pub phi: [SVector<f64, D>; N],
    /// Filter outputs `Phihat_i` at the start of the step (BSC: equal to `Phi_i`); entry N unused.
    pub phihat: [SVector<f64, D>; N],
    /// Derivative used for `Phi_i'` (filter estimate, or the analytic one for BSC).
    pub phihat_dot: [SVector<f64, D>; N],
    /// Filter errors `eps_i = Phi_i - Phihat_i` (Assumption 1).
    pub eps: [SVector<f64, D>; N],
    /// `eps_i' = Phi_i' - Phihat_i'` as it enters eq. (10): `Phi_i'` by backward difference
    /// between steps, `Phihat_i'` the estimate the law used (zero on the first step).
    pub eps_rate: [SVector<f64, D>; N],
    /// Integrals `I_i` (NDSC; zero otherwise), after this step's update.
    pub integral: [SVector<f64, D>; N],
    /// The output before limiting.
    pub u_unlimited: SVector<f64, D>,
    /// The output after limiting.
    pub u: SVector<f64, D>,
    /// Component c of `u` is at its limit (integration frozen for that component).
    pub saturated: [bool; D],
    /// `max_i,c |eps_i'|` on this step.
    pub eps_rate_max: f64,
    /// The largest `eps_rate_max` since the last reset.
    pub eps_rate_peak: f64,
    /// `eps_rate_max > eta`: Assumption 1 broken on this step (tau too large, or the
    /// `|I|^((p-2q)/q)` spike of `i_i'` at `I = 0`).
    pub eta_exceeded: bool,
    /// Steps on which Assumption 1 was broken since the last reset.
    pub eta_exceeded_steps: u64,
    /// The fault of the last step, if it held its output.
    pub fault: Option<LawFault>,
    /// Faulty steps since construction.
    pub fault_count: u64,
    /// Good steps since the last reset.
    pub steps: u64,
}

impl<const N: usize, const D: usize> Default for Internals<N, D> {
    fn default() -> Self {
        let zn = [SVector::zeros(); N];
        Self {
            z: zn,
            s: SVector::zeros(),
            phi: zn,
            phihat: zn,
            phihat_dot: zn,
            eps: zn,
            eps_rate: zn,
            integral: zn,
            u_unlimited: SVector::zeros(),
            u: SVector::zeros(),
            saturated: [false; D],
            eps_rate_max: 0.0,
            eps_rate_peak: 0.0,
            eta_exceeded: false,
            eta_exceeded_steps: 0,
            fault: None,
            fault_count: 0,
            steps: 0,
        }
    }
}

/// BSC, DSC or NDSC for an N-th order chain of D-vectors (elementwise: D scalar laws).
#[derive(Clone, Debug)]
pub struct StrictFeedbackLaw<const N: usize, const D: usize> {
    kind: LawKind,
    params: LawParams,
    k: [f64; N],
    u_max: SVector<f64, D>,
    filters: [FirstOrderFilter<D>; N],
    integral: [SVector<f64, D>; N],
    prev_phi: [SVector<f64, D>; N],
    saturated: [bool; D],
    last_u: SVector<f64, D>,
    internals: Internals<N, D>,
}

impl<const N: usize, const D: usize> StrictFeedbackLaw<N, D> {
    const SHAPE_OK: () = assert!(N >= 1 && D >= 1, "a chain needs N >= 1 and D >= 1");

    /// A law of `kind` with validated `params` (lists of length 1, N or D as documented).
    pub fn new(kind: LawKind, params: LawParams) -> Result<Self, ParamError> {
        #[allow(clippy::let_unit_value)]
        let () = Self::SHAPE_OK;
        params.validate_for(N, D)?;
        let mut law = Self {
            kind,
            k: [0.0; N],
            u_max: SVector::zeros(),
            filters: [FirstOrderFilter::new(params.tau_s); N],
            integral: [SVector::zeros(); N],
            prev_phi: [SVector::zeros(); N],
            saturated: [false; D],
            last_u: SVector::zeros(),
            internals: Internals::default(),
            params,
        };
        law.apply_params();
        Ok(law)
    }

    /// Replaces the parameters; a refused set leaves the law exactly as it was. States
    /// (integrals, filters) are kept, so a gain change in flight does not re-engage.
    pub fn set_params(&mut self, params: LawParams) -> Result<(), ParamError> {
        params.validate_for(N, D)?;
        self.params = params;
        self.apply_params();
        Ok(())
    }

    fn apply_params(&mut self) {
        let p = &self.params;
        for i in 0..N {
            self.k[i] = if p.k.len() == 1 { p.k[0] } else { p.k[i] };
        }
        for c in 0..D {
            self.u_max[c] = if p.u_max.len() == 1 {
                p.u_max[0]
            } else {
                p.u_max[c]
            };
        }
        for f in &mut self.filters {
            f.set_tau(p.tau_s);
        }
        for i in 0..N {
            self.integral[i] =
                self.integral[i].map(|v| v.clamp(-p.integral_limit, p.integral_limit));
        }
    }

    /// The law's kind.
    pub fn kind(&self) -> LawKind {
        self.kind
    }

    /// The current parameters.
    pub fn params(&self) -> &LawParams {
        &self.params
    }

    /// Engage: integrals to zero, filters re-initialised (`Phihat = Phi`) on the next step.
    pub fn reset(&mut self) {
        for f in &mut self.filters {
            f.reset();
        }
        self.integral = [SVector::zeros(); N];
        self.prev_phi = [SVector::zeros(); N];
        self.saturated = [false; D];
        self.last_u = SVector::zeros();
        let faults = self.internals.fault_count;
        self.internals = Internals::default();
        self.internals.fault_count = faults;
    }

    /// What the last step computed.
    pub fn internals(&self) -> &Internals<N, D> {
        &self.internals
    }

    fn hold(&mut self, fault: LawFault) -> SVector<f64, D> {
        self.internals.fault = Some(fault);
        self.internals.fault_count += 1;
        self.last_u
    }

    /// One control tick of `dt_s` seconds: returns the limited `u`. Non-finite input (or
    /// `dt_s <= 0`) holds the last good output and records a fault in [`Internals`].
    pub fn step(&mut self, input: &ChainInput<N, D>, dt_s: f64) -> SVector<f64, D> {
        let inf = SVector::<f64, D>::repeat(f64::INFINITY);
        self.step_within(input, dt_s, &-inf, &inf)
    }

    /// [`step`](Self::step) with a further output band `lo[c] <= u[c] <= hi[c]` for this tick
    /// (a caller's state-dependent limit, e.g. the climb guard), applied after `u_max`: the
    /// output is `clamp(clamp(u, -u_max, u_max), lo, hi)`, so the band wins where the two do
    /// not overlap. A component clipped by either counts as saturated, so anti-windup freezes
    /// its integrals. An empty band (`lo > hi`) or a NaN bound leaves `u_max` alone.
    pub fn step_within(
        &mut self,
        input: &ChainInput<N, D>,
        dt_s: f64,
        lo: &SVector<f64, D>,
        hi: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        let finite = |v: &SVector<f64, D>| v.iter().all(|x| x.is_finite());
        let mut ok = dt_s.is_finite()
            && dt_s > 0.0
            && finite(&input.xd)
            && finite(&input.xd_dot)
            && finite(&input.xd_ddot)
            && input.x.iter().all(finite)
            && input.f.iter().all(finite);
        if let Some(d) = &input.bsc_phi_dot {
            ok &= d.iter().take(N - 1).all(finite);
        }
        if !ok {
            return self.hold(LawFault::NonFiniteInput);
        }
        if self.kind == LawKind::Bsc && N > 2 && input.bsc_phi_dot.is_none() {
            return self.hold(LawFault::MissingBscDerivative);
        }

        let p = &self.params;
        let ratio = p.ratio();
        let first = self.internals.steps == 0;
        let mut out = Internals::<N, D> {
            fault_count: self.internals.fault_count,
            eps_rate_peak: self.internals.eps_rate_peak,
            eta_exceeded_steps: self.internals.eta_exceeded_steps,
            steps: self.internals.steps + 1,
            ..Internals::default()
        };
        // Filter states are advanced only if the whole step is good: work on copies.
        let mut filters = self.filters;

        let mut upstream_dot = input.xd_dot; // x_d' for layer 1, Phi_{i-1}' (or estimate) after
        let mut phi_prev = input.xd; // so that z_1 = x_1 - x_d
        let mut z_prev = SVector::<f64, D>::zeros();
        let mut u = SVector::<f64, D>::zeros();
        for i in 0..N {
            let z = input.x[i] - phi_prev; // eq. (4)
            let phi = match self.kind {
                LawKind::Bsc => bsc::layer(self.k[i], &z, &upstream_dot, &input.f[i], &z_prev),
                LawKind::Dsc => dsc::layer(self.k[i], &z, &upstream_dot, &input.f[i], &z_prev),
                LawKind::Ndsc => {
                    let (ii, l) = ndsc::i_and_l(p.gamma, ratio, &self.integral[i], &z);
                    if i + 1 < N {
                        ndsc::virtual_control(&ii, &input.f[i], &upstream_dot)
                    } else {
                        out.s = z - l; // eq. (7): s = z_N + gamma sig(I_N, p/q)
                        let rob = ndsc::robust_term(p.k_sw, p.eta, p.switching, p.phi, &out.s);
                        ndsc::control(&ii, &input.f[i], &upstream_dot, &rob)
                    }
                }
            };
            out.z[i] = z;
            out.phi[i] = phi;
            if i + 1 == N {
                u = phi;
                if self.kind != LawKind::Ndsc {
                    out.s = z;
                }
                break;
            }
            // Derivative of Phi_i for the next layer.
            let phi_dot = match self.kind {
                LawKind::Bsc => {
                    out.phihat[i] = phi;
                    match &input.bsc_phi_dot {
                        Some(d) => d[i],
                        None => bsc::phi1_dot(
                            self.k[0],
                            &input.f[0],
                            &input.x[1],
                            &input.xd_dot,
                            &input.xd_ddot,
                        ),
                    }
                }
                LawKind::Dsc | LawKind::Ndsc => {
                    let fo = filters[i].step(&phi, dt_s, p.derivative);
                    out.phihat[i] = fo.phihat;
                    out.eps[i] = phi - fo.phihat;
                    if !first {
                        // eps_i' = Phi_i' - Phihat_i' as it enters eq. (10): Phi_i' by backward
                        // difference, Phihat_i' as used by the law (not the state's increment).
                        out.eps_rate[i] = (phi - self.prev_phi[i]) / dt_s - fo.phihat_dot;
                    }
                    fo.phihat_dot
                }
            };
            out.phihat_dot[i] = phi_dot;
            upstream_dot = phi_dot;
            phi_prev = phi;
            z_prev = z;
        }

        if !finite(&u) || out.s.iter().any(|v| !v.is_finite()) {
            return self.hold(LawFault::NonFiniteOutput);
        }

        // Output limits, elementwise: u_max, then the caller's band when it is one.
        let mut saturated = [false; D];
        let mut u_lim = u;
        for c in 0..D {
            let m = self.u_max[c];
            let mut v = u[c].clamp(-m, m);
            if lo[c] <= hi[c] {
                v = v.clamp(lo[c], hi[c]);
            }
            if v != u[c] {
                u_lim[c] = v;
                saturated[c] = true;
            }
        }

        // Integrals I_i (NDSC), forward in time with anti-windup: clamp |I_i|, and freeze the
        // components whose output saturates.
        if self.kind == LawKind::Ndsc {
            let lim = p.integral_limit;
            for i in 0..N {
                for (c, &sat) in saturated.iter().enumerate() {
                    if !sat {
                        let v = self.integral[i][c] + out.z[i][c] * dt_s;
                        self.integral[i][c] = v.clamp(-lim, lim);
                    }
                }
            }
        }

        let mut emax = 0.0f64;
        for i in 0..N.saturating_sub(1) {
            emax = out.eps_rate[i].iter().fold(emax, |m, v| m.max(v.abs()));
        }
        out.eps_rate_max = emax;
        out.eps_rate_peak = out.eps_rate_peak.max(emax);
        out.eta_exceeded = emax > p.eta;
        if out.eta_exceeded {
            out.eta_exceeded_steps += 1;
        }
        out.integral = self.integral;
        out.u_unlimited = u;
        out.u = u_lim;
        out.saturated = saturated;

        self.filters = filters;
        self.prev_phi = out.phi;
        self.saturated = saturated;
        self.last_u = u_lim;
        self.internals = out;
        u_lim
    }
}
