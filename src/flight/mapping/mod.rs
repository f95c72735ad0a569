//! From the nominal command `u_n` (desired inertial acceleration, NED) to a desired attitude,
//! angular velocity and thrust: the paper's eqs. (20)-(24) (`mapping = "paper"`) and the
//! coordinated-flight mapping (`mapping = "coordinated"`, the default; docs/CASCADE.md).

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

mod coordinated;
mod paper;
#[cfg(test)]
mod tests;

pub use coordinated::{coordinated_solve, CoordinatedSolution};
pub use paper::{paper_frame, paper_rate};

use coordinated::{alpha_rotation, level_frame_roll_rate};

use ndsc_geo::G0_MPS2;

use super::dirty_derivative::DirtyDerivative;
use super::model::AircraftModel;
use super::state::VehicleState;

/// Below this speed the velocity direction is undefined and the mapping falls back [m/s].
pub const MIN_SPEED_MPS: f64 = 0.5;
/// The force balance is solved to this residual [N] (1e-10 of a light aircraft's weight).
pub(crate) const NORMAL_FORCE_TOL_N: f64 = 1e-6;
/// `|x x v_hat|` below this counts as "v parallel to the x axis" (eq. 21's axis undefined).
pub(crate) const PARALLEL_EPS: f64 = 1e-9;

/// Which mapping the cascade uses.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum MappingKind {
    /// Eqs. (20)-(24) exactly: desired frame aligned with the velocity, no bank, no alpha.
    Paper,
    /// Specific force split into thrust (along the air velocity), bank and angle of attack.
    #[default]
    Coordinated,
}

/// What the mapping hands to the thrust and attitude loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeSetpoint {
    /// Desired attitude, desired frame to NED (`q_nd`).
    pub q_nd: UnitQuaternion<f64>,
    /// Desired angular velocity in desired-frame axes (`w^d`) [rad/s].
    pub omega_d_radps: Vector3<f64>,
    /// Feed-forward thrust along body x [N].
    pub thrust_n: f64,
    /// Required specific force along the velocity (`(u_n - g) . v_hat`) [m/s^2].
    pub specific_force_along_mps2: f64,
    /// Commanded angle of attack [rad] (0 for the paper mapping).
    pub alpha_rad: f64,
    /// Commanded bank angle about the velocity [rad] (0 for the paper mapping).
    pub bank_rad: f64,
    /// Commanded lift [N] (0 for the paper mapping).
    pub lift_n: f64,
    /// A limit (bank, load factor, alpha) cut the command.
    pub limited: bool,
    /// A singular case (speed ~ 0, vertical velocity) used its documented fallback.
    pub degenerate: bool,
}

/// Gravity in NED [m/s^2].
pub(crate) fn gravity_ned() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, G0_MPS2)
}

/// Yaw-only attitude with heading `psi_rad` (the fallback frame when the velocity says nothing).
pub(crate) fn heading_only(psi_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi_rad)
}

/// Heading of the body x axis projected on the horizontal [rad].
pub fn heading_of(q_nb: &UnitQuaternion<f64>) -> f64 {
    let x = q_nb * Vector3::x();
    x.y.atan2(x.x)
}

/// The mapping with its small amount of state (the dirty derivatives of bank and alpha).
#[derive(Clone, Debug)]
pub struct Mapping {
    kind: MappingKind,
    /// Bank and alpha rates.
    rates: DirtyDerivative<nalgebra::Vector2<f64>>,
}

impl Mapping {
    /// A mapping of `kind`; `rate_tau_s` is the time constant of the dirty derivative that gives
    /// the bank and alpha rates (coordinated mapping only).
    pub fn new(kind: MappingKind, rate_tau_s: f64) -> Self {
        Self {
            kind,
            rates: DirtyDerivative::new(rate_tau_s),
        }
    }

    /// Keeps `old`'s rate-filter state under this mapping's time constant (same kind only).
    pub fn carry_state_from(&mut self, old: &Self) {
        if old.kind == self.kind {
            self.rates.carry_state_from(&old.rates);
        }
    }

    /// Forgets the rate filters.
    pub fn reset(&mut self) {
        self.rates.reset();
    }

    /// Maps `u_n_mps2` (desired inertial acceleration NED) at `state`.
    pub fn map<M: AircraftModel + ?Sized>(
        &mut self,
        model: &M,
        state: &VehicleState,
        u_n_mps2: &Vector3<f64>,
        dt_s: f64,
    ) -> AttitudeSetpoint {
        self.map_air(model, state, &state.air_velocity_body_mps(), u_n_mps2, dt_s)
    }

    /// [`map`](Self::map) given `v_air_body_mps` = `state.air_velocity_body_mps()` by a
    /// caller that has it.
    pub fn map_air<M: AircraftModel + ?Sized>(
        &mut self,
        model: &M,
        state: &VehicleState,
        v_air_body_mps: &Vector3<f64>,
        u_n_mps2: &Vector3<f64>,
        dt_s: f64,
    ) -> AttitudeSetpoint {
        match self.kind {
            MappingKind::Paper => self.map_paper(model, state, u_n_mps2),
            MappingKind::Coordinated => {
                self.map_coordinated(model, state, v_air_body_mps, u_n_mps2, dt_s)
            }
        }
    }

    fn map_paper<M: AircraftModel + ?Sized>(
        &mut self,
        model: &M,
        state: &VehicleState,
        u_n: &Vector3<f64>,
    ) -> AttitudeSetpoint {
        let v = state.vel_ned_mps;
        let speed = v.norm();
        let (q_nd, degenerate) = paper_frame(&v, heading_of(&state.q_nb));
        let omega = paper_rate(&q_nd, speed, u_n);
        let x_d = q_nd * Vector3::x();
        let f_along = (u_n - gravity_ned()).dot(&x_d);
        // Thrust along the velocity: m f_par = T - D at alpha = 0 (body along the velocity).
        let drag = state.dynamic_pressure_pa() * model.wing_area_m2() * model.drag_coefficient(0.0);
        AttitudeSetpoint {
            q_nd,
            omega_d_radps: omega,
            thrust_n: model.mass_kg() * f_along + drag,
            specific_force_along_mps2: f_along,
            alpha_rad: 0.0,
            bank_rad: 0.0,
            lift_n: 0.0,
            limited: false,
            degenerate,
        }
    }

    fn map_coordinated<M: AircraftModel + ?Sized>(
        &mut self,
        model: &M,
        state: &VehicleState,
        v_air_body: &Vector3<f64>,
        u_n: &Vector3<f64>,
        dt_s: f64,
    ) -> AttitudeSetpoint {
        let mut v_air = state.q_nb * v_air_body;
        if state.airspeed_mps.is_nan() || state.airspeed_mps < MIN_SPEED_MPS {
            v_air = state.vel_ned_mps;
        }
        let speed = v_air.norm();
        if speed.is_nan() || speed < MIN_SPEED_MPS {
            let q_nd = heading_only(heading_of(&state.q_nb));
            return AttitudeSetpoint {
                q_nd,
                omega_d_radps: Vector3::zeros(),
                thrust_n: 0.0,
                specific_force_along_mps2: 0.0,
                alpha_rad: 0.0,
                bank_rad: 0.0,
                lift_n: 0.0,
                limited: false,
                degenerate: true,
            };
        }
        let x_w = v_air / speed;
        let y_ref = state.q_nb * Vector3::y();
        let qbar = state.dynamic_pressure_pa();
        let sol = coordinated_solve(model, &x_w, qbar, u_n, &y_ref);
        // Dirty derivatives of the commanded bank and alpha.
        let rates = self.rates.step(
            nalgebra::Vector2::new(sol.bank_rad, sol.alpha_rad),
            dt_s,
            nalgebra::Vector2::zeros(),
        );
        let (bank_rate, alpha_rate) = (rates.x, rates.y);
        // eq. (24) in the wind frame (pitch and yaw rate from the normal acceleration), plus the
        // roll rate of the bank change and of the level frame itself.
        let a_w = sol.r_nw.transpose() * sol.a_normal_ned_mps2;
        let omega_w = Vector3::new(
            bank_rate + level_frame_roll_rate(&x_w, &sol.a_normal_ned_mps2, speed),
            -a_w.z / speed,
            a_w.y / speed,
        );
        let q_y = alpha_rotation(sol.alpha_rad);
        let omega_b = q_y.inverse_transform_vector(&omega_w) + Vector3::new(0.0, alpha_rate, 0.0);
        let q_nw = UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(sol.r_nw),
        );
        AttitudeSetpoint {
            q_nd: q_nw * q_y,
            omega_d_radps: omega_b,
            thrust_n: sol.thrust_n,
            specific_force_along_mps2: sol.f_along_mps2,
            alpha_rad: sol.alpha_rad,
            bank_rad: sol.bank_rad,
            lift_n: sol.lift_n,
            limited: sol.limited,
            degenerate: sol.degenerate,
        }
    }
}
