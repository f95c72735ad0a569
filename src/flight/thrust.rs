//! Thrust loop (step 3 of the cascade): the mapping's feed-forward thrust plus a correction on the
//! along-track (inertial) acceleration error, then throttle through the nominal propulsion model.

use super::dirty_derivative::DirtyDerivative;
use super::model::AircraftModel;
use super::state::VehicleState;

/// Output of one thrust-loop step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustOutput {
    /// Thrust asked of the propeller [N].
    pub thrust_n: f64,
    /// Throttle [0, 1].
    pub throttle: f64,
    /// Measured along-track acceleration (dirty derivative of the inertial velocity, along it)
    /// [m/s^2].
    pub accel_meas_mps2: f64,
    /// The throttle is at 0 or 1.
    pub saturated: bool,
}

/// The thrust loop.
#[derive(Clone, Debug)]
pub struct ThrustLoop {
    k_accel: f64,
    accel: DirtyDerivative<nalgebra::Vector3<f64>>,
}

impl ThrustLoop {
    /// `k_accel` [-] scales the acceleration-error correction `m k (a_d - a)`; `tau_s` is the
    /// dirty-derivative time constant of the measured acceleration.
    pub fn new(k_accel: f64, tau_s: f64) -> Self {
        Self {
            k_accel,
            accel: DirtyDerivative::new(tau_s),
        }
    }

    /// Keeps `old`'s derivative-filter state under this loop's gains.
    pub fn carry_state_from(&mut self, old: &Self) {
        self.accel.carry_state_from(&old.accel);
    }

    /// Forgets the derivative filter.
    pub fn reset(&mut self) {
        self.accel.reset();
    }

    /// One tick: `thrust_ff_n` from the mapping, `accel_des_mps2` the desired along-track
    /// acceleration (`u_n . v_hat`).
    pub fn step<M: AircraftModel + ?Sized>(
        &mut self,
        model: &M,
        state: &VehicleState,
        thrust_ff_n: f64,
        accel_des_mps2: f64,
        dt_s: f64,
    ) -> ThrustOutput {
        // Inertial, not air-relative: a gust changes the airspeed without accelerating the
        // aircraft, and chasing it with the throttle only adds drag changes (and saturation).
        let v = state.vel_ned_mps;
        let accel_vec = self.accel.step(v, dt_s, nalgebra::Vector3::zeros());
        let speed = v.norm();
        let accel = if speed > 1e-6 {
            accel_vec.dot(&v) / speed
        } else {
            0.0
        };
        let thrust = thrust_ff_n + model.mass_kg() * self.k_accel * (accel_des_mps2 - accel);
        let throttle = model
            .throttle_for_thrust(thrust, state.airspeed_mps, state.air_density_kgpm3)
            .clamp(0.0, 1.0);
        let throttle = if throttle.is_finite() { throttle } else { 0.0 };
        ThrustOutput {
            thrust_n: thrust,
            throttle,
            accel_meas_mps2: accel,
            saturated: throttle <= 0.0 || throttle >= 1.0,
        }
    }
}
