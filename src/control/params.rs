//! Parameters of the laws, validated as the paper's laws require: p, q positive odd integers with
//! `1 < p/q < 2`; `gamma, K, eta, tau, k_i, phi > 0`. A bad value is refused with an error that
//! names the parameter and the rule; nothing is clamped silently.

use std::fmt;
use std::str::FromStr;

use super::filter::DerivativeEstimate;
use super::frac::OddRatio;
use super::switching::Switching;

/// Which law of the family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LawKind {
    /// Nonsingular dynamic surface control, eqs. (7)-(8).
    #[default]
    Ndsc,
    /// Dynamic surface control, eq. (6).
    Dsc,
    /// Backstepping with analytic derivatives, eq. (5).
    Bsc,
}

/// Unknown law name.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown controller `{0}`: expected ndsc, dsc or bsc")]
pub struct UnknownLaw(pub String);

impl FromStr for LawKind {
    type Err = UnknownLaw;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "ndsc" => Ok(LawKind::Ndsc),
            "dsc" => Ok(LawKind::Dsc),
            "bsc" => Ok(LawKind::Bsc),
            _ => Err(UnknownLaw(s.to_string())),
        }
    }
}

impl fmt::Display for LawKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LawKind::Ndsc => "ndsc",
            LawKind::Dsc => "dsc",
            LawKind::Bsc => "bsc",
        })
    }
}

/// A refused parameter. Every variant names the parameter and the rule it broke.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A real parameter outside its range.
    #[error("parameter `{param}` = {value} is invalid: {rule}")]
    Range {
        /// Parameter name as in [`LawParams`] (`k_sw` is the paper's K).
        param: &'static str,
        /// The refused value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// One entry of a per-layer or per-component list outside its range.
    #[error("parameter `{param}[{index}]` = {value} is invalid: {rule}")]
    Entry {
        /// List name (`k` or `u_max`).
        param: &'static str,
        /// Zero-based index in the list.
        index: usize,
        /// The refused value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// p or q not a positive odd integer.
    #[error("parameter `{param}` = {value} is invalid: must be a positive odd integer")]
    NotOdd {
        /// `p` or `q`.
        param: &'static str,
        /// The refused value.
        value: u32,
    },
    /// `p/q` outside (1, 2).
    #[error("parameter `p/q` = {p}/{q} is invalid: must satisfy 1 < p/q < 2")]
    Ratio {
        /// p.
        p: u32,
        /// q.
        q: u32,
    },
    /// An empty list.
    #[error(
        "parameter `{param}` is empty: must have 1 entry (broadcast) or one per layer/component"
    )]
    Empty {
        /// `k` or `u_max`.
        param: &'static str,
    },
    /// A list of the wrong length for the chain.
    #[error("parameter `{param}` has {got} entries: must have 1 (broadcast) or {expected}")]
    Length {
        /// `k` or `u_max`.
        param: &'static str,
        /// Layers N (for `k`) or dimension D (for `u_max`).
        expected: usize,
        /// Entries given.
        got: usize,
    },
}

/// Parameters of [`crate::control::StrictFeedbackLaw`] for every kind (each kind reads the ones
/// it needs, all are validated).
#[derive(Clone, Debug, PartialEq)]
pub struct LawParams {
    /// `k_i`, i = 1..N, eqs. (5)-(6) (BSC, DSC) [1/s]; 1 entry broadcasts to every layer.
    pub k: Vec<f64>,
    /// Filter time constant `tau` [s] (DSC, NDSC).
    pub tau_s: f64,
    /// `gamma` of eqs. (7)-(8) (NDSC) [units of x_i^(1 - p/q) s^(-p/q)].
    pub gamma: f64,
    /// Numerator p of the exponent p/q (positive odd).
    pub p: u32,
    /// Denominator q of the exponent p/q (positive odd).
    pub q: u32,
    /// Switching gain K of eq. (8) [units of u].
    pub k_sw: f64,
    /// `eta`, the bound on the filter error rate `|eps_i'|` (Assumption 1), also added to K in
    /// eq. (8) [units of u].
    pub eta: f64,
    /// `sw(s)` in eq. (8).
    pub switching: Switching,
    /// Boundary-layer width `phi` of `sat(s/phi)`, `tanh(s/phi)` [units of x_N].
    pub phi: f64,
    /// Anti-windup bound on every `|I_i|` [units of x_i times s]; may be `f64::INFINITY`.
    pub integral_limit: f64,
    /// Output limit `|u_c| <= u_max[c]` per component [units of u]; 1 entry broadcasts; may be
    /// `f64::INFINITY`.
    pub u_max: Vec<f64>,
    /// How the FOF's derivative is estimated (the paper's `(Phi - Phihat) / tau` by default).
    pub derivative: DerivativeEstimate,
}

impl Default for LawParams {
    /// The position-loop defaults (N = 2, NED axes; docs/CONTROL_LAWS.md says why).
    fn default() -> Self {
        Self::position_loop()
    }
}

impl LawParams {
    /// Defaults for the nominal position loop of eq. (19) on a fixed-wing (N = 2, D = 3):
    /// see docs/CONTROL_LAWS.md for how they were chosen and measured.
    pub fn position_loop() -> Self {
        Self {
            k: vec![0.2, 2.0],
            tau_s: 0.05,
            gamma: 0.05,
            p: 9,
            q: 7,
            k_sw: 1.0,
            eta: 0.5,
            switching: Switching::Sat,
            phi: 0.5,
            integral_limit: 5000.0,
            u_max: vec![4.5, 4.5, 3.0],
            derivative: DerivativeEstimate::Continuous,
        }
    }

    /// The exponent `p/q`.
    pub fn ratio(&self) -> OddRatio {
        OddRatio {
            p: self.p,
            q: self.q,
        }
    }

    /// Checks every rule of the module doc (independent of the chain's shape).
    pub fn validate(&self) -> Result<(), ParamError> {
        fn positive(param: &'static str, value: f64) -> Result<(), ParamError> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ParamError::Range {
                    param,
                    value,
                    rule: "must be finite and > 0",
                })
            }
        }
        fn positive_or_inf(param: &'static str, value: f64) -> Result<(), ParamError> {
            if value.is_nan() || value <= 0.0 {
                Err(ParamError::Range {
                    param,
                    value,
                    rule: "must be > 0 (infinity allowed)",
                })
            } else {
                Ok(())
            }
        }
        if self.k.is_empty() {
            return Err(ParamError::Empty { param: "k" });
        }
        for (index, &value) in self.k.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError::Entry {
                    param: "k",
                    index,
                    value,
                    rule: "must be finite and > 0",
                });
            }
        }
        positive("tau_s", self.tau_s)?;
        positive("gamma", self.gamma)?;
        for (param, value) in [("p", self.p), ("q", self.q)] {
            if value % 2 == 0 {
                return Err(ParamError::NotOdd { param, value });
            }
        }
        if !(self.p > self.q && self.p < 2 * self.q) {
            return Err(ParamError::Ratio {
                p: self.p,
                q: self.q,
            });
        }
        positive("k_sw", self.k_sw)?;
        positive("eta", self.eta)?;
        positive("phi", self.phi)?;
        positive_or_inf("integral_limit", self.integral_limit)?;
        if self.u_max.is_empty() {
            return Err(ParamError::Empty { param: "u_max" });
        }
        for (index, &value) in self.u_max.iter().enumerate() {
            if value.is_nan() || value <= 0.0 {
                return Err(ParamError::Entry {
                    param: "u_max",
                    index,
                    value,
                    rule: "must be > 0 (infinity allowed)",
                });
            }
        }
        Ok(())
    }

    /// [`validate`](Self::validate) plus the list lengths for a chain of order `n`, dimension `d`.
    pub fn validate_for(&self, n: usize, d: usize) -> Result<(), ParamError> {
        self.validate()?;
        if self.k.len() != 1 && self.k.len() != n {
            return Err(ParamError::Length {
                param: "k",
                expected: n,
                got: self.k.len(),
            });
        }
        if self.u_max.len() != 1 && self.u_max.len() != d {
            return Err(ParamError::Length {
                param: "u_max",
                expected: d,
                got: self.u_max.len(),
            });
        }
        Ok(())
    }
}
