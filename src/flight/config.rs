//! The cascade's configuration: the `[controller]` section of `configs/ndscd.toml`.
//! Gains are justified in docs/CASCADE.md.

use serde::Deserialize;

use crate::control::{LawKind, LawParams, ParamError, Switching};

use super::mapping::MappingKind;

/// Errors in the cascade configuration; each names the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A law parameter refused by the control module.
    #[error("controller.{section}: {cause}")]
    Law {
        /// `position` or `attitude`.
        section: &'static str,
        /// The law's own error.
        cause: ParamError,
    },
    /// A name that is not a law, switching function, ...
    #[error("controller.{field}: {message}")]
    Name {
        /// Field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A number out of range.
    #[error("controller.{field} = {value} is invalid: {rule}")]
    Range {
        /// Field.
        field: &'static str,
        /// Refused value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
}

/// Gains of one strict-feedback loop (N = 2, three axes), mirroring [`LawParams`].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoopGains {
    /// `k_1, k_2` (BSC, DSC) [1/s].
    pub k: Vec<f64>,
    /// Filter time constant [s].
    pub tau_s: f64,
    /// NDSC `gamma`.
    pub gamma: f64,
    /// NDSC exponent numerator (odd).
    pub p: u32,
    /// NDSC exponent denominator (odd).
    pub q: u32,
    /// NDSC switching gain K.
    pub k_sw: f64,
    /// NDSC `eta` (bound on the filter error rate, added to K).
    pub eta: f64,
    /// `sign`, `sat` or `tanh`.
    pub switching: String,
    /// Boundary layer of `sat`/`tanh`.
    pub phi: f64,
    /// Anti-windup bound on the NDSC integrals.
    pub integral_limit: f64,
    /// Output limit per axis.
    pub u_max: Vec<f64>,
    /// Filter derivative estimate: `continuous` (the paper's `(Phi - Phihat) / tau`) or `sample` (ours).
    #[serde(default = "default_derivative")]
    pub derivative: String,
}

fn default_derivative() -> String {
    "continuous".into()
}

impl LoopGains {
    /// The law parameters, validated by the control module.
    pub fn to_law_params(
        &self,
        section: &'static str,
        tau_override_s: Option<f64>,
    ) -> Result<LawParams, ConfigError> {
        let switching: Switching =
            self.switching
                .parse()
                .map_err(
                    |e: crate::control::switching::UnknownSwitching| ConfigError::Name {
                        field: if section == "position" {
                            "position.switching"
                        } else {
                            "attitude.switching"
                        },
                        message: e.to_string(),
                    },
                )?;
        let p = LawParams {
            k: self.k.clone(),
            tau_s: tau_override_s.unwrap_or(self.tau_s),
            gamma: self.gamma,
            p: self.p,
            q: self.q,
            k_sw: self.k_sw,
            eta: self.eta,
            switching,
            phi: self.phi,
            integral_limit: self.integral_limit,
            u_max: self.u_max.clone(),
            derivative: self.derivative.parse().map_err(
                |e: crate::control::filter::UnknownEstimate| ConfigError::Name {
                    field: if section == "position" {
                        "position.derivative"
                    } else {
                        "attitude.derivative"
                    },
                    message: e.to_string(),
                },
            )?,
        };
        p.validate_for(2, 3)
            .map_err(|cause| ConfigError::Law { section, cause })?;
        Ok(p)
    }
}

/// Thrust loop gains.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThrustGains {
    /// Proportional gain on the along-track acceleration error [1] (thrust += m k (a_d - a)).
    pub k_accel: f64,
    /// Time constant of the measured along-track acceleration's dirty derivative [s].
    pub accel_tau_s: f64,
}

/// The whole `[controller]` section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CascadeConfig {
    /// Law of the position loop and, unless [`attitude_law`](Self::attitude_law) is set, of the
    /// attitude loop: `ndsc`, `dsc` or `bsc`.
    pub law: String,
    /// Law of the attitude loop when it should not follow `law` (`ndsc`, `dsc` or `bsc`); left
    /// out: the same law as the position loop. It has no parameter: a parameter set from the
    /// ground keeps the attitude law the configuration chose.
    #[serde(default)]
    pub attitude_law: Option<String>,
    /// `coordinated` (default) or `paper`.
    #[serde(default)]
    pub mapping: MappingKind,
    /// Time constant of the bank/alpha rate estimate in the coordinated mapping [s].
    pub mapping_rate_tau_s: f64,
    /// Position loop.
    pub position: LoopGains,
    /// Attitude loop.
    pub attitude: LoopGains,
    /// Thrust loop.
    pub thrust: ThrustGains,
    /// Flight envelope.
    pub limits: LimitsConfig,
}

/// Envelope limits for the cascade, in degrees where a person would write degrees. The airframe
/// files carry no such limits yet, so they live in the `[controller.limits]` section; the
/// nominal model turns them into [`FlightLimits`](super::FlightLimits) (the stall margin
/// against its own stall angle).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Largest load factor [-].
    pub max_load_factor: f64,
    /// Largest bank [deg].
    pub max_bank_deg: f64,
    /// Largest climb rate [m/s].
    pub max_climb_mps: f64,
    /// Largest descent rate [m/s].
    pub max_descent_mps: f64,
    /// Margin kept below the stall-blending angle alpha_0 of the airframe [deg].
    pub alpha_stall_margin_deg: f64,
    /// Most negative angle of attack commanded [deg].
    pub min_alpha_deg: f64,
}

/// A gains file: overrides of the `[controller]` section (docs/REPRODUCTION.md, "Tuned
/// gains"), e.g. the `best.toml` that tools/tune.py writes.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GainsFile {
    controller: GainsController,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GainsController {
    law: Option<String>,
    attitude_law: Option<String>,
    position: Option<LoopOverride>,
    attitude: Option<LoopOverride>,
    thrust: Option<ThrustOverride>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ThrustOverride {
    k_accel: Option<f64>,
    accel_tau_s: Option<f64>,
}

/// [`LoopGains`] with every field optional.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LoopOverride {
    k: Option<Vec<f64>>,
    tau_s: Option<f64>,
    gamma: Option<f64>,
    p: Option<u32>,
    q: Option<u32>,
    k_sw: Option<f64>,
    eta: Option<f64>,
    switching: Option<String>,
    phi: Option<f64>,
    integral_limit: Option<f64>,
    u_max: Option<Vec<f64>>,
    derivative: Option<String>,
}

impl LoopOverride {
    fn apply(self, g: &mut LoopGains) {
        macro_rules! set {
            ($($f:ident),*) => {$(if let Some(v) = self.$f { g.$f = v; })*};
        }
        set!(
            k,
            tau_s,
            gamma,
            p,
            q,
            k_sw,
            eta,
            switching,
            phi,
            integral_limit,
            u_max,
            derivative
        );
    }
}

/// The defaults, the same text as the `[controller]` section of configs/ndscd.toml.
pub const DEFAULT_TOML: &str = include_str!("default_controller.toml");

#[derive(Deserialize)]
struct Wrapper {
    controller: CascadeConfig,
}

impl Default for CascadeConfig {
    fn default() -> Self {
        Self::from_toml(DEFAULT_TOML).expect("the bundled default controller section parses")
    }
}

impl CascadeConfig {
    /// Parses a TOML document holding a `[controller]` table (other tables are ignored).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let v: toml::Value = toml::from_str(text).map_err(|e| ConfigError::Name {
            field: "(file)",
            message: e.to_string(),
        })?;
        let Some(c) = v.get("controller") else {
            return Err(ConfigError::Name {
                field: "(section)",
                message: "no [controller] table".into(),
            });
        };
        let w: Wrapper = toml::Value::Table(
            [("controller".to_string(), c.clone())]
                .into_iter()
                .collect(),
        )
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError::Name {
            field: "(section)",
            message: e.to_string(),
        })?;
        Ok(w.controller)
    }

    /// The law kind.
    pub fn law_kind(&self) -> Result<LawKind, ConfigError> {
        self.law
            .parse()
            .map_err(|e: crate::control::params::UnknownLaw| ConfigError::Name {
                field: "law",
                message: e.to_string(),
            })
    }

    /// The attitude loop's law when it is fixed independently of the position loop's.
    pub fn attitude_law_kind(&self) -> Result<Option<LawKind>, ConfigError> {
        self.attitude_law
            .as_deref()
            .map(|l| {
                l.parse()
                    .map_err(|e: crate::control::params::UnknownLaw| ConfigError::Name {
                        field: "attitude_law",
                        message: e.to_string(),
                    })
            })
            .transpose()
    }

    /// This configuration with a gains file's overrides applied (`text`: a TOML document whose
    /// `[controller]` table holds any of `law`, `attitude_law`, `[controller.position]`,
    /// `[controller.attitude]` and `[controller.thrust]`, each field optional), validated. A
    /// file that names a `law` other than `for_law` (the law about to be flown) is refused: its
    /// gains were chosen for that law. A refused file changes nothing.
    pub fn with_gains_toml(
        &self,
        text: &str,
        for_law: Option<LawKind>,
    ) -> Result<Self, ConfigError> {
        let g: GainsFile = toml::from_str(text).map_err(|e| ConfigError::Name {
            field: "(gains file)",
            message: e.to_string(),
        })?;
        let g = g.controller;
        let mut c = self.clone();
        if let Some(law) = g.law {
            let kind: LawKind = law
                .parse()
                .map_err(|e: crate::control::params::UnknownLaw| ConfigError::Name {
                    field: "law",
                    message: format!("(gains file) {e}"),
                })?;
            if let Some(want) = for_law {
                if want != kind {
                    return Err(ConfigError::Name {
                        field: "law",
                        message: format!(
                            "the gains file is for {kind}, but the law flown is {want} \
                             (fly {kind} with it, or leave `law` out of the file)"
                        ),
                    });
                }
            }
            c.law = law;
        }
        if let Some(a) = g.attitude_law {
            c.attitude_law = Some(a);
        }
        if let Some(o) = g.position {
            o.apply(&mut c.position);
        }
        if let Some(o) = g.attitude {
            o.apply(&mut c.attitude);
        }
        if let Some(o) = g.thrust {
            if let Some(v) = o.k_accel {
                c.thrust.k_accel = v;
            }
            if let Some(v) = o.accel_tau_s {
                c.thrust.accel_tau_s = v;
            }
        }
        c.validate()?;
        Ok(c)
    }

    /// Checks everything (law parameters through the control module).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.law_kind()?;
        self.attitude_law_kind()?;
        self.position.to_law_params("position", None)?;
        self.attitude.to_law_params("attitude", None)?;
        for (field, value) in [
            ("mapping_rate_tau_s", self.mapping_rate_tau_s),
            ("thrust.accel_tau_s", self.thrust.accel_tau_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::Range {
                    field,
                    value,
                    rule: "must be finite and > 0",
                });
            }
        }
        if !(self.thrust.k_accel.is_finite() && self.thrust.k_accel >= 0.0) {
            return Err(ConfigError::Range {
                field: "thrust.k_accel",
                value: self.thrust.k_accel,
                rule: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}
