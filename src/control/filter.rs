//! The first-order filter (FOF) of DSC and NDSC: `tau Phihat' = Phi - Phihat`,
//! `Phihat(0) = Phi(0)` (paper, between eqs. 5 and 6), and the three ways of sampling it that
//! [`DerivativeEstimate`] chooses between (the law's `derivative` parameter):
//!
//! | name | update of `Phihat` | `Phihat'` the law uses |
//! |---|---|---|
//! | `continuous` (default) | exact for a held input, `Phihat += alpha (Phi - Phihat)`, `alpha = 1 - exp(-dt/tau)` | the continuous formula `(Phi - Phihat)/tau` |
//! | `sample` | the same exact update | the sample's own increment `(Phihat_k+1 - Phihat_k)/dt = alpha (Phi - Phihat)/dt` |
//! | `euler` | forward Euler, `Phihat += (dt/tau) (Phi - Phihat)` | `(Phi - Phihat)/tau`, which is again `(Phihat_k+1 - Phihat_k)/dt` |
//!
//! Against the analytic filter on a ramp `Phi = a t` (steady state: `Phihat = a (t - tau)`,
//! `Phihat' = a`), with `x = dt/tau`; derived in the unit tests below:
//! - `continuous`: the steady error `e = Phi - Phihat` satisfies `alpha e = a dt` (the state
//!   grows `a dt` a tick), so `e = a tau x/alpha` and the derivative is `e/tau = a x/alpha`:
//!   **slope bias `x/(1 - e^-x) - 1`** (about `x/2`; 21 % at 250 Hz with tau = 0.01 s, 131 %
//!   at 50 Hz), and a lag `a tau (x/alpha - 1)` longer than the analytic filter's;
//! - `sample`: the same lag, **no slope bias** (`alpha e/dt = a`);
//! - `euler`: `(dt/tau) e = a dt`, so `e = a tau`: **no slope bias and no lag bias**, but the
//!   update's gain `1 - x` makes it oscillate for `dt > tau` and diverge for `dt > 2 tau`, where
//!   the exact update is stable for every `dt > 0`.
//!
//! The bias of `continuous` is not the paper's formula (exact in continuous time) but the
//! pairing of an exact sampled update with the continuous-time derivative.

use nalgebra::SVector;

/// The discretisation of the filter: how `Phihat` is advanced and how `Phihat'` is estimated
/// (module table).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DerivativeEstimate {
    /// Exact update + the continuous derivative `(Phi - Phihat)/tau` (the default): with a
    /// sampled input it over-estimates a ramp's slope by `(dt/tau)/(1 - exp(-dt/tau))`.
    #[default]
    Continuous,
    /// Exact update + the sample derivative `(Phihat_k+1 - Phihat_k)/dt`, exact for ramps at
    /// any `dt/tau`; it tends to the continuous formula as `dt/tau -> 0`.
    SampleConsistent,
    /// Forward-Euler update `Phihat += (dt/tau)(Phi - Phihat)` + `(Phi - Phihat)/tau` (its own
    /// sample derivative): exact for ramps in slope and lag; unstable for `dt > 2 tau`.
    ForwardEuler,
}

impl DerivativeEstimate {
    /// Relative slope bias of this discretisation on a ramp at sample period `dt_s` and time
    /// constant `tau_s` (module doc): [`continuous_slope_bias`] for `Continuous`, 0 otherwise.
    pub fn slope_bias(self, dt_s: f64, tau_s: f64) -> f64 {
        match self {
            DerivativeEstimate::Continuous => continuous_slope_bias(dt_s, tau_s),
            DerivativeEstimate::SampleConsistent | DerivativeEstimate::ForwardEuler => 0.0,
        }
    }
}

/// Unknown derivative-estimate name.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown derivative estimate `{0}`: expected continuous, sample or euler")]
pub struct UnknownEstimate(pub String);

impl std::str::FromStr for DerivativeEstimate {
    type Err = UnknownEstimate;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "continuous" | "paper" => Ok(DerivativeEstimate::Continuous),
            "sample" | "sample-consistent" => Ok(DerivativeEstimate::SampleConsistent),
            "euler" | "forward-euler" => Ok(DerivativeEstimate::ForwardEuler),
            _ => Err(UnknownEstimate(s.to_string())),
        }
    }
}

impl std::fmt::Display for DerivativeEstimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DerivativeEstimate::Continuous => "continuous",
            DerivativeEstimate::SampleConsistent => "sample",
            DerivativeEstimate::ForwardEuler => "euler",
        })
    }
}

/// Relative over-estimate of a ramp's slope by [`DerivativeEstimate::Continuous`] at sample
/// period `dt_s` and time constant `tau_s`: `x/(1 - exp(-x)) - 1`, `x = dt/tau` (about
/// `dt/(2 tau)` for small x; 0.21 at 250 Hz with tau = 0.01 s, 1.31 at 50 Hz). A feed-forward
/// error of this fraction of `|Phi'|` enters eq. (10) as a filter error rate, so choose tau
/// (or the sample-consistent estimate) to keep `bias |Phi'|` well below `eta`.
pub fn continuous_slope_bias(dt_s: f64, tau_s: f64) -> f64 {
    let x = dt_s / tau_s;
    x / -(-x).exp_m1() - 1.0
}

/// One filter output: the value used this step and the derivative estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterOutput<const D: usize> {
    /// `Phihat` at the start of the step (same units as `Phi`).
    pub phihat: SVector<f64, D>,
    /// Derivative estimate `Phihat'` [units of Phi per second].
    pub phihat_dot: SVector<f64, D>,
}

/// Vector first-order filter, elementwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstOrderFilter<const D: usize> {
    tau_s: f64,
    /// `(dt, 1 - exp(-dt/tau))` of the last step (the control rate rarely changes).
    alpha_cache: (f64, f64),
    state: SVector<f64, D>,
    initialised: bool,
}

impl<const D: usize> FirstOrderFilter<D> {
    /// A filter with time constant `tau_s > 0` [s] (validated by the caller's parameters).
    pub fn new(tau_s: f64) -> Self {
        Self {
            tau_s,
            alpha_cache: (f64::NAN, f64::NAN),
            state: SVector::zeros(),
            initialised: false,
        }
    }

    /// Changes `tau` without touching the state.
    pub fn set_tau(&mut self, tau_s: f64) {
        self.tau_s = tau_s;
        self.alpha_cache = (f64::NAN, f64::NAN);
    }

    /// Forgets the state: the next [`step`](Self::step) sets `Phihat = Phi`.
    pub fn reset(&mut self) {
        self.initialised = false;
    }

    /// Current filter state `Phihat`.
    pub fn state(&self) -> &SVector<f64, D> {
        &self.state
    }

    /// Feeds `phi` (held for `dt_s` seconds): returns `Phihat` before the update and the
    /// derivative estimate, then advances `Phihat` over `dt_s` (exactly, or by forward Euler
    /// for [`DerivativeEstimate::ForwardEuler`]).
    pub fn step(
        &mut self,
        phi: &SVector<f64, D>,
        dt_s: f64,
        estimate: DerivativeEstimate,
    ) -> FilterOutput<D> {
        if !self.initialised {
            self.state = *phi; // Phihat(0) = Phi(0)
            self.initialised = true;
        }
        let phihat = self.state;
        let err = phi - phihat;
        if self.alpha_cache.0 != dt_s {
            // 1 - exp(-dt/tau), accurate for small dt/tau.
            self.alpha_cache = (dt_s, -(-dt_s / self.tau_s).exp_m1());
        }
        let alpha = match estimate {
            DerivativeEstimate::ForwardEuler => dt_s / self.tau_s,
            _ => self.alpha_cache.1,
        };
        let phihat_dot = match estimate {
            DerivativeEstimate::Continuous | DerivativeEstimate::ForwardEuler => err / self.tau_s,
            DerivativeEstimate::SampleConsistent => err * (alpha / dt_s),
        };
        self.state += err * alpha;
        FilterOutput { phihat, phihat_dot }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn step_response_is_exact_at_samples_even_when_dt_exceeds_two_tau() {
        let tau = 0.01;
        let dt = 0.03; // dt = 3 tau: forward Euler would have gain |1 - dt/tau| = 2 and diverge
        let mut f = FirstOrderFilter::<1>::new(tau);
        f.step(&Vector1::new(0.0), dt, DerivativeEstimate::Continuous);
        let mut prev_err = 1.0f64;
        for n in 1..=20 {
            f.step(&Vector1::new(1.0), dt, DerivativeEstimate::Continuous);
            let expect = 1.0 - (-(n as f64) * dt / tau).exp();
            assert!((f.state()[0] - expect).abs() < 1e-12, "n={n}");
            let err = (1.0 - f.state()[0]).abs();
            assert!(
                err <= prev_err && f.state()[0] <= 1.0,
                "monotone, no overshoot"
            );
            prev_err = err;
        }
    }

    #[test]
    fn initialises_on_first_sample_with_zero_derivative() {
        let mut f = FirstOrderFilter::<1>::new(0.1);
        let out = f.step(&Vector1::new(5.0), 0.004, DerivativeEstimate::Continuous);
        assert_eq!(out.phihat[0], 5.0);
        assert_eq!(out.phihat_dot[0], 0.0);
    }

    fn ramp_slope_estimate(tau: f64, dt: f64, est: DerivativeEstimate) -> f64 {
        ramp_steady(tau, dt, est).0
    }

    /// Steady state on the ramp `Phi = a t` (a = 2), after 2000 ticks: the derivative estimate
    /// over the slope, and the lag `Phi - Phihat` over the analytic filter's `a tau`.
    fn ramp_steady(tau: f64, dt: f64, est: DerivativeEstimate) -> (f64, f64) {
        let a = 2.0;
        let mut f = FirstOrderFilter::<1>::new(tau);
        let mut last = (0.0, 0.0);
        for k in 0..2000 {
            let phi = a * k as f64 * dt;
            let out = f.step(&Vector1::new(phi), dt, est);
            last = (out.phihat_dot[0] / a, (phi - out.phihat[0]) / (a * tau));
        }
        last
    }

    #[test]
    fn each_discretisation_has_its_derived_ramp_bias() {
        // Module doc: continuous slope x/alpha, lag x/alpha (both in units of the analytic
        // filter's); sample slope 1, lag x/alpha; euler slope 1, lag 1 (x = dt/tau < 2).
        for (tau, dt) in [(0.1, 0.004), (0.01, 0.004), (0.01, 0.01), (0.05, 0.02)] {
            let x: f64 = dt / tau;
            let x_alpha = x / -(-x).exp_m1();
            let want = [
                (DerivativeEstimate::Continuous, x_alpha, x_alpha),
                (DerivativeEstimate::SampleConsistent, 1.0, x_alpha),
                (DerivativeEstimate::ForwardEuler, 1.0, 1.0),
            ];
            for (est, slope, lag) in want {
                let (s, l) = ramp_steady(tau, dt, est);
                assert!(
                    (s - slope).abs() < 1e-9,
                    "{est} tau={tau} dt={dt}: slope {s} vs {slope}"
                );
                assert!(
                    (l - lag).abs() < 1e-9,
                    "{est} tau={tau} dt={dt}: lag {l} vs {lag}"
                );
                assert!((est.slope_bias(dt, tau) - (slope - 1.0)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn euler_is_the_first_order_recursion_and_diverges_beyond_two_tau() {
        // Step input from 0 to 1: the error shrinks by (1 - dt/tau) a tick.
        for (tau, dt) in [(0.01, 0.004), (0.01, 0.015), (0.01, 0.025)] {
            let mut f = FirstOrderFilter::<1>::new(tau);
            f.step(&Vector1::new(0.0), dt, DerivativeEstimate::ForwardEuler);
            for n in 1..=10 {
                f.step(&Vector1::new(1.0), dt, DerivativeEstimate::ForwardEuler);
                let want = 1.0 - (1.0 - dt / tau).powi(n);
                assert!(
                    (f.state()[0] - want).abs() < 1e-12,
                    "tau={tau} dt={dt} n={n}"
                );
            }
            let err = (1.0 - f.state()[0]).abs();
            assert_eq!(err > 1.0, dt > 2.0 * tau, "tau={tau} dt={dt}: {err}");
        }
    }

    #[test]
    fn discretisation_names_round_trip() {
        for est in [
            DerivativeEstimate::Continuous,
            DerivativeEstimate::SampleConsistent,
            DerivativeEstimate::ForwardEuler,
        ] {
            assert_eq!(est.to_string().parse::<DerivativeEstimate>(), Ok(est));
        }
        assert!("trapezoid".parse::<DerivativeEstimate>().is_err());
    }

    #[test]
    fn slope_bias_values() {
        assert!((continuous_slope_bias(0.004, 0.01) - 0.2133).abs() < 1e-4);
        assert!((continuous_slope_bias(1e-6, 1.0) - 5e-7).abs() < 1e-9);
    }

    #[test]
    fn continuous_estimate_overestimates_ramps_by_the_known_factor() {
        for (tau, dt) in [(0.1, 0.004), (0.01, 0.004), (0.01, 0.03)] {
            let x: f64 = dt / tau;
            let factor = x / -(-x).exp_m1();
            let got = ramp_slope_estimate(tau, dt, DerivativeEstimate::Continuous);
            assert!(
                (got - factor).abs() < 1e-9,
                "tau={tau} dt={dt}: {got} vs {factor}"
            );
        }
    }

    #[test]
    fn sample_consistent_estimate_is_exact_for_ramps() {
        for (tau, dt) in [(0.1, 0.004), (0.01, 0.004), (0.01, 0.03)] {
            let got = ramp_slope_estimate(tau, dt, DerivativeEstimate::SampleConsistent);
            assert!((got - 1.0).abs() < 1e-9, "tau={tau} dt={dt}: {got}");
        }
    }

    #[test]
    fn tracks_a_sine_with_first_order_lag() {
        // Continuous-time FOF on sin(w t): phase lag atan(w tau), gain 1/sqrt(1 + (w tau)^2).
        let (w, tau, dt) = (1.0f64, 0.2, 1e-4);
        let mut f = FirstOrderFilter::<1>::new(tau);
        let mut max_dev = 0.0f64;
        for k in 0..200_000 {
            let t = k as f64 * dt;
            f.step(
                &Vector1::new((w * t).sin()),
                dt,
                DerivativeEstimate::Continuous,
            );
            if t > 10.0 {
                let g = 1.0 / (1.0 + (w * tau).powi(2)).sqrt();
                let expect = g * (w * (t + dt) - (w * tau).atan()).sin();
                max_dev = max_dev.max((f.state()[0] - expect).abs());
            }
        }
        assert!(max_dev < 1e-3, "{max_dev}");
    }
}
