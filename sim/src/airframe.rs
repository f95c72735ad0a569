//! Airframe parameter files (`configs/airframes/*.toml`): mass, inertia, geometry, the
//! aerodynamic coefficients of Beard & McLain's model structure ("Small Unmanned Aircraft:
//! Theory and Practice", ch. 4 and the supplement of their public repository
//! `randybeard/mavsim_public`), propulsion and actuator limits. Every number lives in the file
//! with its source; this module only reads, checks and exposes them.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
use std::path::Path;

use nalgebra::Matrix3;
use serde::Deserialize;

use crate::SimError;

/// Standard gravity (`ndsc_geo::G0_MPS2`), the default when a file gives none.
fn default_gravity() -> f64 {
    ndsc_geo::G0_MPS2
}

/// An airframe's parameters.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Airframe {
    /// Name.
    pub name: String,
    /// Gravity the model uses [m/s^2] (the Aerosonde's check values use Beard's 9.81).
    #[serde(default = "default_gravity")]
    pub gravity_mps2: f64,
    /// Mass and inertia.
    pub mass: MassProperties,
    /// Reference geometry.
    pub geometry: Geometry,
    /// Aerodynamic coefficients (Beard & McLain's structure, stability derivatives per rad).
    pub aero: AeroCoefficients,
    /// Propulsion model.
    pub propulsion: Propulsion,
    /// Control-surface travel and actuator dynamics.
    pub actuators: Actuators,
    /// Landing gear and strike points (`[ground]`); without it any ground contact is a crash
    /// and the airframe can only start in the air.
    #[serde(default)]
    pub ground: Option<crate::ground::GroundParams>,
}

/// Mass and inertia about body FRD axes through the centre of gravity.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MassProperties {
    /// Mass [kg].
    pub mass_kg: f64,
    /// Roll inertia J_x [kg m^2].
    pub jx_kgm2: f64,
    /// Pitch inertia J_y [kg m^2].
    pub jy_kgm2: f64,
    /// Yaw inertia J_z [kg m^2].
    pub jz_kgm2: f64,
    /// Product of inertia J_xz [kg m^2], Beard's sign: J = [[Jx, 0, -Jxz], [0, Jy, 0], [-Jxz, 0, Jz]].
    pub jxz_kgm2: f64,
}

/// Reference geometry.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Wing area S [m^2].
    pub s_m2: f64,
    /// Wing span b [m].
    pub b_m: f64,
    /// Mean aerodynamic chord c [m].
    pub c_m: f64,
    /// Oswald efficiency e of the drag polar [-].
    pub e_oswald: f64,
}

impl Geometry {
    /// Aspect ratio b^2 / S [-].
    pub fn aspect_ratio(&self) -> f64 {
        self.b_m * self.b_m / self.s_m2
    }
}

/// Aerodynamic coefficients; angles in rad, rates non-dimensionalised as in Beard & McLain
/// (p b / 2Va, q c / 2Va, r b / 2Va).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AeroCoefficients {
    pub c_l_0: f64,
    pub c_l_alpha: f64,
    pub c_l_q: f64,
    pub c_l_delta_e: f64,
    /// Parasitic drag of the polar C_D = C_D_p + (C_L_0 + C_L_alpha alpha)^2 / (pi e AR).
    pub c_d_p: f64,
    pub c_d_q: f64,
    pub c_d_delta_e: f64,
    pub c_m_0: f64,
    pub c_m_alpha: f64,
    pub c_m_q: f64,
    pub c_m_delta_e: f64,
    /// Stall blending rate M [1/rad] of sigma(alpha) (Beard eq. 4.10).
    pub m_stall: f64,
    /// Stall blending angle alpha_0 [rad].
    pub alpha0_rad: f64,
    pub c_y_0: f64,
    pub c_y_beta: f64,
    pub c_y_p: f64,
    pub c_y_r: f64,
    pub c_y_delta_a: f64,
    pub c_y_delta_r: f64,
    pub c_ell_0: f64,
    pub c_ell_beta: f64,
    pub c_ell_p: f64,
    pub c_ell_r: f64,
    pub c_ell_delta_a: f64,
    pub c_ell_delta_r: f64,
    pub c_n_0: f64,
    pub c_n_beta: f64,
    pub c_n_p: f64,
    pub c_n_r: f64,
    pub c_n_delta_a: f64,
    pub c_n_delta_r: f64,
}

/// Propulsion models.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum Propulsion {
    /// Beard & McLain's current motor/propeller model (McLain's addendum to ch. 4): battery
    /// voltage `V_in = V_max delta_t`, DC motor, propeller C_T(J), C_Q(J) quadratic fits.
    ElectricProp {
        /// Propeller diameter [m].
        d_prop_m: f64,
        /// Motor speed constant [RPM/V]; K_V = K_Q = 60 / (2 pi KV) [V s/rad].
        kv_rpm_per_volt: f64,
        /// Motor winding resistance [ohm].
        r_motor_ohm: f64,
        /// No-load current [A].
        i0_a: f64,
        /// Battery voltage at full throttle [V].
        v_max_v: f64,
        c_q0: f64,
        c_q1: f64,
        c_q2: f64,
        c_t0: f64,
        c_t1: f64,
        c_t2: f64,
    },
    /// Piston engine with a constant-efficiency propeller: shaft power
    /// `P = throttle P_max (sigma - (1 - sigma) / 7.55)` (Gagg & Ferrar lapse, sigma = rho /
    /// 1.225), thrust `T = eta P / V` capped at the momentum-theory static thrust
    /// `T_s = (FM P)^(2/3) (2 rho A)^(1/3)`; propeller torque `Q = P / Omega_rated`.
    PistonProp {
        /// Sea-level rated shaft power [W].
        power_max_w: f64,
        /// Propeller efficiency in cruise [-].
        prop_efficiency: f64,
        /// Propeller diameter [m].
        d_prop_m: f64,
        /// Static figure of merit [-].
        figure_of_merit: f64,
        /// Rated propeller speed [RPM].
        rpm_rated: f64,
    },
}

/// Surface travel and actuator dynamics (first-order lag, rate limit, travel limit).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Actuators {
    /// Aileron travel, each way [rad]; command roll = +1 maps to +aileron_max_rad.
    pub aileron_max_rad: f64,
    /// Elevator travel, each way [rad]; command pitch = +1 (nose up) maps to -elevator_max_rad.
    pub elevator_max_rad: f64,
    /// Rudder travel, each way [rad]; command yaw = +1 (nose right) maps to -rudder_max_rad.
    pub rudder_max_rad: f64,
    /// Surface servo time constant [s].
    pub surface_tau_s: f64,
    /// Surface rate limit [rad/s].
    pub surface_rate_max_radps: f64,
    /// Throttle (engine/motor) time constant [s].
    pub throttle_tau_s: f64,
    /// Throttle rate limit [1/s].
    pub throttle_rate_max_per_s: f64,
}

impl Airframe {
    /// Loads and checks an airframe file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SimError::Airframe(format!("{}: {e}", path.display())))?;
        Self::parse(&text).map_err(|e| match e {
            SimError::Airframe(m) => SimError::Airframe(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses and checks airframe TOML text.
    pub fn parse(text: &str) -> Result<Self, SimError> {
        let af: Airframe = toml::from_str(text).map_err(|e| SimError::Airframe(e.to_string()))?;
        af.validate()?;
        Ok(af)
    }

    fn validate(&self) -> Result<(), SimError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::Airframe(format!(
                    "`{name}` must be finite and > 0, got {v}"
                )))
            }
        };
        pos("gravity_mps2", self.gravity_mps2)?;
        let m = &self.mass;
        pos("mass.mass_kg", m.mass_kg)?;
        pos("mass.jx_kgm2", m.jx_kgm2)?;
        pos("mass.jy_kgm2", m.jy_kgm2)?;
        pos("mass.jz_kgm2", m.jz_kgm2)?;
        if !(m.jxz_kgm2.is_finite() && m.jx_kgm2 * m.jz_kgm2 > m.jxz_kgm2 * m.jxz_kgm2) {
            return Err(SimError::Airframe(
                "inertia must be positive definite (Jx Jz > Jxz^2)".into(),
            ));
        }
        let g = &self.geometry;
        pos("geometry.s_m2", g.s_m2)?;
        pos("geometry.b_m", g.b_m)?;
        pos("geometry.c_m", g.c_m)?;
        pos("geometry.e_oswald", g.e_oswald)?;
        let a = &self.aero;
        pos("aero.m_stall", a.m_stall)?;
        pos("aero.alpha0_rad", a.alpha0_rad)?;
        pos("aero.c_l_alpha", a.c_l_alpha)?;
        let coeffs = [
            a.c_l_0,
            a.c_l_q,
            a.c_l_delta_e,
            a.c_d_p,
            a.c_d_q,
            a.c_d_delta_e,
            a.c_m_0,
            a.c_m_alpha,
            a.c_m_q,
            a.c_m_delta_e,
            a.c_y_0,
            a.c_y_beta,
            a.c_y_p,
            a.c_y_r,
            a.c_y_delta_a,
            a.c_y_delta_r,
            a.c_ell_0,
            a.c_ell_beta,
            a.c_ell_p,
            a.c_ell_r,
            a.c_ell_delta_a,
            a.c_ell_delta_r,
            a.c_n_0,
            a.c_n_beta,
            a.c_n_p,
            a.c_n_r,
            a.c_n_delta_a,
            a.c_n_delta_r,
        ];
        if coeffs.iter().any(|c| !c.is_finite()) {
            return Err(SimError::Airframe(
                "every aero coefficient must be finite".into(),
            ));
        }
        match self.propulsion {
            Propulsion::ElectricProp {
                d_prop_m,
                kv_rpm_per_volt,
                r_motor_ohm,
                i0_a,
                v_max_v,
                c_q0,
                c_q1,
                c_q2,
                c_t0,
                c_t1,
                c_t2,
            } => {
                pos("propulsion.d_prop_m", d_prop_m)?;
                pos("propulsion.kv_rpm_per_volt", kv_rpm_per_volt)?;
                pos("propulsion.r_motor_ohm", r_motor_ohm)?;
                pos("propulsion.v_max_v", v_max_v)?;
                pos("propulsion.c_q0", c_q0)?;
                if [i0_a, c_q1, c_q2, c_t0, c_t1, c_t2]
                    .iter()
                    .any(|c| !c.is_finite())
                {
                    return Err(SimError::Airframe(
                        "propulsion coefficients must be finite".into(),
                    ));
                }
            }
            Propulsion::PistonProp {
                power_max_w,
                prop_efficiency,
                d_prop_m,
                figure_of_merit,
                rpm_rated,
            } => {
                pos("propulsion.power_max_w", power_max_w)?;
                pos("propulsion.prop_efficiency", prop_efficiency)?;
                pos("propulsion.d_prop_m", d_prop_m)?;
                pos("propulsion.figure_of_merit", figure_of_merit)?;
                pos("propulsion.rpm_rated", rpm_rated)?;
                if prop_efficiency > 1.0 || figure_of_merit > 1.0 {
                    return Err(SimError::Airframe(
                        "prop_efficiency and figure_of_merit must be <= 1".into(),
                    ));
                }
            }
        }
        let act = &self.actuators;
        pos("actuators.aileron_max_rad", act.aileron_max_rad)?;
        pos("actuators.elevator_max_rad", act.elevator_max_rad)?;
        pos("actuators.rudder_max_rad", act.rudder_max_rad)?;
        pos("actuators.surface_tau_s", act.surface_tau_s)?;
        pos(
            "actuators.surface_rate_max_radps",
            act.surface_rate_max_radps,
        )?;
        if let Some(g) = &self.ground {
            g.validate().map_err(SimError::Airframe)?;
        }
        pos("actuators.throttle_tau_s", act.throttle_tau_s)?;
        pos(
            "actuators.throttle_rate_max_per_s",
            act.throttle_rate_max_per_s,
        )?;
        Ok(())
    }

    /// Mass [kg].
    pub fn mass_kg(&self) -> f64 {
        self.mass.mass_kg
    }

    /// Inertia matrix J about body FRD axes [kg m^2] (Beard eq. 3.x: off-diagonal -Jxz).
    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        let m = &self.mass;
        Matrix3::new(
            m.jx_kgm2,
            0.0,
            -m.jxz_kgm2,
            0.0,
            m.jy_kgm2,
            0.0,
            -m.jxz_kgm2,
            0.0,
            m.jz_kgm2,
        )
    }

    /// Inverse of the inertia matrix [1/(kg m^2)].
    pub fn inertia_inverse(&self) -> Matrix3<f64> {
        let m = &self.mass;
        let gamma = m.jx_kgm2 * m.jz_kgm2 - m.jxz_kgm2 * m.jxz_kgm2;
        Matrix3::new(
            m.jz_kgm2 / gamma,
            0.0,
            m.jxz_kgm2 / gamma,
            0.0,
            1.0 / m.jy_kgm2,
            0.0,
            m.jxz_kgm2 / gamma,
            0.0,
            m.jx_kgm2 / gamma,
        )
    }

    /// Wing area S [m^2].
    pub fn wing_area_m2(&self) -> f64 {
        self.geometry.s_m2
    }

    /// Span b [m].
    pub fn span_m(&self) -> f64 {
        self.geometry.b_m
    }

    /// Mean chord c [m].
    pub fn chord_m(&self) -> f64 {
        self.geometry.c_m
    }
}
