//! Attitude loop (step 4 of the cascade): rigid-body rotation `J w' = M - w x J w + A u_2` (eq. 1)
//! in the strict-feedback form of eq. (3) with N = 2 per body axis:
//!
//! - `x_1 = e` (attitude error of [`attitude_error`], `x_d = 0`), `f_1 = -R_bd w^d`;
//! - `x_2 = w^b`, `f_2 = J^-1 (M_0 - w x J w)` from the NOMINAL model (`M_0`: moment at zero
//!   deflection), and the law's output `u = J^-1 A u_2` is an angular acceleration;
//! - the torque handed to allocation is `J u`.

use nalgebra::{Matrix3, Vector3};

use crate::control::{ChainInput, Internals, LawKind, LawParams, ParamError, StrictFeedbackLaw};

use super::attitude_error::attitude_error;
use super::dirty_derivative::DirtyDerivative;
use super::mapping::AttitudeSetpoint;
use super::state::VehicleState;

/// Time constant of the dirty derivative of `R_bd w^d` used only by BSC's `Phi_1'` [s].
const BSC_RATE_TAU_S: f64 = 0.02;

/// Output of one attitude-loop step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeOutput {
    /// Torque the surfaces must produce beyond the zero-deflection moment, body [N m].
    pub torque_nm: Vector3<f64>,
    /// Attitude error `e` [rad].
    pub error_rad: Vector3<f64>,
    /// Desired body rate `R_bd w^d` [rad/s].
    pub omega_des_body_radps: Vector3<f64>,
    /// The law's `s` per axis.
    pub s: Vector3<f64>,
}

/// The attitude loop.
#[derive(Clone, Debug)]
pub struct AttitudeLoop {
    law: StrictFeedbackLaw<2, 3>,
    k1: f64,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    wd_rate: DirtyDerivative<Vector3<f64>>,
}

impl AttitudeLoop {
    /// A loop of `kind` with `params`, for a body of inertia `inertia_kgm2`.
    pub fn new(
        kind: LawKind,
        params: LawParams,
        inertia_kgm2: Matrix3<f64>,
    ) -> Result<Self, ParamError> {
        let k1 = params.k[0];
        let inertia_inv = inertia_kgm2.try_inverse().unwrap_or_else(Matrix3::zeros);
        Ok(Self {
            law: StrictFeedbackLaw::new(kind, params)?,
            k1,
            inertia: inertia_kgm2,
            inertia_inv,
            wd_rate: DirtyDerivative::new(BSC_RATE_TAU_S),
        })
    }

    /// As [`PositionLoop::carry_state_from`](super::position::PositionLoop::carry_state_from):
    /// the same law keeps its integrals and filters under new gains.
    pub fn carry_state_from(&mut self, old: &Self) {
        if old.law.kind() == self.law.kind() {
            let mut law = old.law.clone();
            if law.set_params(self.law.params().clone()).is_ok() {
                self.law = law;
            }
        }
        self.wd_rate.carry_state_from(&old.wd_rate);
    }

    /// The law this loop flies.
    pub fn law_kind(&self) -> LawKind {
        self.law.kind()
    }

    /// Engage.
    pub fn reset(&mut self) {
        self.law.reset();
        self.wd_rate.reset();
    }

    /// The law's internals.
    pub fn internals(&self) -> &Internals<2, 3> {
        self.law.internals()
    }

    /// One tick; `m0_nm` is the nominal model's moment at zero deflection, with the throttle
    /// being commanded for the propeller's share [N m].
    pub fn step(
        &mut self,
        m0_nm: &Vector3<f64>,
        state: &VehicleState,
        sp: &AttitudeSetpoint,
        dt_s: f64,
    ) -> AttitudeOutput {
        let w = state.omega_body_radps;
        let e = attitude_error(&sp.q_nd, &state.q_nb);
        // R_bd w^d: the desired rate in body axes.
        let q_bd = state.q_nb.inverse() * sp.q_nd;
        let wd_b = q_bd * sp.omega_d_radps;
        let j = &self.inertia;
        let jw = j * w;
        let f2 = self.inertia_inv * (m0_nm - w.cross(&jw));
        // BSC: Phi_1 = -k_1 e + R_bd w^d, Phi_1' = -k_1 e' + d/dt(R_bd w^d) with e' ~ w - R_bd w^d.
        let wd_dot = self.wd_rate.step(wd_b, dt_s, Vector3::zeros());
        let phi1_dot = -self.k1 * (w - wd_b) + wd_dot;
        let input = ChainInput {
            x: [e, w],
            f: [-wd_b, f2],
            xd: Vector3::zeros(),
            xd_dot: Vector3::zeros(),
            xd_ddot: Vector3::zeros(),
            bsc_phi_dot: Some([phi1_dot, Vector3::zeros()]),
        };
        let u = self.law.step(&input, dt_s);
        AttitudeOutput {
            torque_nm: j * u,
            error_rad: e,
            omega_des_body_radps: wd_b,
            s: self.law.internals().s,
        }
    }
}
