//! What the cascade needs to know about the airframe: the NOMINAL model (the attitude loop's
//! `f_2` comes from the nominal model; the simulator's true one may differ).
//!
//! The cascade sees the airframe only through [`AircraftModel`], so the flight code stays pure and
//! independent of the simulator's file format. `batch` and the daemon implement it on top of the
//! simulator crate's `Airframe` (src/airframe_model.rs).

use nalgebra::{Matrix3, Vector3};

use super::actuators::SurfaceDeflections;
use super::state::VehicleState;

/// Flight-envelope limits the position loop must respect (from the airframe file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightLimits {
    /// Largest load factor the cascade may ask for [-] (lift / weight).
    pub max_load_factor: f64,
    /// Largest bank angle [rad].
    pub max_bank_rad: f64,
    /// Largest climb rate [m/s] (positive up).
    pub max_climb_mps: f64,
    /// Largest descent rate [m/s] (positive down).
    pub max_descent_mps: f64,
    /// Largest angle of attack the mapping may command [rad] (below stall).
    pub max_alpha_rad: f64,
    /// Smallest angle of attack the mapping may command [rad].
    pub min_alpha_rad: f64,
}

/// The moment model at one flight condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MomentModel {
    /// Aerodynamic plus propulsive moment with all surfaces at zero, body axes [N m]
    /// (`M^b` of eq. 1 evaluated at `u_2 = 0`).
    pub m0_nm: Vector3<f64>,
    /// `d M / d [aileron, elevator, rudder]` at the state's dynamic pressure [N m / rad]
    /// (the `A` of eq. 1 in surface units).
    pub b: Matrix3<f64>,
}

/// The nominal airframe model services used by the cascade.
///
/// Conventions: body FRD; surfaces in the aerodynamic model's own sign convention
/// ([`SurfaceDeflections`]); moments about the centre of gravity in body axes.
pub trait AircraftModel {
    /// Mass [kg].
    fn mass_kg(&self) -> f64;
    /// Inertia matrix about the centre of gravity, body axes [kg m^2].
    fn inertia_kgm2(&self) -> Matrix3<f64>;
    /// Reference wing area [m^2].
    fn wing_area_m2(&self) -> f64;
    /// Quasi-steady lift coefficient at `alpha_rad` (zero rates, zero deflections) [-].
    fn lift_coefficient(&self, alpha_rad: f64) -> f64;
    /// [`lift_coefficient`](Self::lift_coefficient) given `(sin_alpha, cos_alpha)` =
    /// `alpha_rad.sin_cos()` by a caller that needs them too; must return the same number (a
    /// model whose curve uses the trigonometry can skip computing it again).
    fn lift_coefficient_trig(&self, alpha_rad: f64, sin_alpha: f64, cos_alpha: f64) -> f64 {
        let _ = (sin_alpha, cos_alpha);
        self.lift_coefficient(alpha_rad)
    }
    /// Quasi-steady drag coefficient at `alpha_rad` [-].
    fn drag_coefficient(&self, alpha_rad: f64) -> f64;
    /// The moment as an affine function of the surfaces at `state` and `throttle`:
    /// `M = m0 + B [aileron, elevator, rudder]` (one evaluation serves the attitude loop's
    /// `f_2` and the allocation).
    fn moment_model(&self, state: &VehicleState, throttle: f64) -> MomentModel;
    /// [`moment_model`](Self::moment_model) given `v_air_body_mps` =
    /// `state.air_velocity_body_mps()` by a caller that has it; must return the same.
    fn moment_model_air(
        &self,
        state: &VehicleState,
        v_air_body_mps: &Vector3<f64>,
        throttle: f64,
    ) -> MomentModel {
        let _ = v_air_body_mps;
        self.moment_model(state, throttle)
    }
    /// Propeller thrust along body x [N].
    fn thrust_n(&self, throttle: f64, airspeed_mps: f64, air_density_kgpm3: f64) -> f64;
    /// Throttle in [0, 1] that gives `thrust_n` (clamped to the reachable range).
    fn throttle_for_thrust(&self, thrust_n: f64, airspeed_mps: f64, air_density_kgpm3: f64) -> f64;
    /// Largest deflection magnitude of aileron, elevator, rudder [rad].
    fn surface_limits_rad(&self) -> [f64; 3];
    /// Normalised roll, pitch, yaw commands in [-1, 1] for the given deflections (the inverse
    /// of the simulator's command-to-surface map, PX4 sign convention).
    fn command_from_surfaces(&self, surfaces: &SurfaceDeflections) -> [f64; 3];
    /// Flight-envelope limits.
    fn flight_limits(&self) -> FlightLimits;

    /// Lift-curve slope on the linear part [1/rad] (an initial slope for the mapping's solver).
    fn lift_curve_slope_per_rad(&self) -> f64 {
        (self.lift_coefficient(0.05) - self.lift_coefficient(-0.05)) / 0.1
    }

    /// Angle of attack that gives lift coefficient `cl` [rad], searched by bisection between
    /// the limits of [`FlightLimits`] (assumes `C_L` increases with alpha there, true below stall).
    fn alpha_for_lift_coefficient(&self, cl: f64) -> f64 {
        let lim = self.flight_limits();
        let (mut lo, mut hi) = (lim.min_alpha_rad, lim.max_alpha_rad);
        if !cl.is_finite() {
            return 0.0_f64.clamp(lo, hi);
        }
        if cl <= self.lift_coefficient(lo) {
            return lo;
        }
        if cl >= self.lift_coefficient(hi) {
            return hi;
        }
        // 40 halvings of a < 1 rad interval: below 1e-12 rad.
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if self.lift_coefficient(mid) < cl {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// A small linear airframe of light-aircraft size for unit tests (numbers chosen, not sourced:
/// they exercise the algebra, not a real aeroplane).
#[cfg(test)]
pub(crate) mod test_model {
    use super::*;

    pub struct TestModel;

    pub const CL0: f64 = 0.3;
    pub const CL_ALPHA: f64 = 5.0;

    impl AircraftModel for TestModel {
        fn mass_kg(&self) -> f64 {
            1000.0
        }
        fn inertia_kgm2(&self) -> Matrix3<f64> {
            Matrix3::from_diagonal(&Vector3::new(1200.0, 1800.0, 2600.0))
        }
        fn wing_area_m2(&self) -> f64 {
            16.0
        }
        fn lift_coefficient(&self, alpha_rad: f64) -> f64 {
            CL0 + CL_ALPHA * alpha_rad
        }
        fn drag_coefficient(&self, alpha_rad: f64) -> f64 {
            0.03 + 0.3 * alpha_rad * alpha_rad
        }
        fn moment_model(&self, s: &VehicleState, _throttle: f64) -> MomentModel {
            let qs = s.dynamic_pressure_pa() * 16.0;
            MomentModel {
                m0_nm: Vector3::new(0.0, qs * 1.5 * (0.02 - 0.5 * s.alpha_rad), 0.0),
                b: Matrix3::new(2.0, 0.0, 0.1, 0.0, -1.8, 0.0, -0.1, 0.0, -0.7) * qs,
            }
        }
        fn thrust_n(&self, throttle: f64, airspeed_mps: f64, _rho: f64) -> f64 {
            throttle * 3000.0 - 20.0 * airspeed_mps
        }
        fn throttle_for_thrust(&self, thrust_n: f64, airspeed_mps: f64, _rho: f64) -> f64 {
            ((thrust_n + 20.0 * airspeed_mps) / 3000.0).clamp(0.0, 1.0)
        }
        fn surface_limits_rad(&self) -> [f64; 3] {
            [0.35, 0.4, 0.3]
        }
        fn command_from_surfaces(&self, s: &SurfaceDeflections) -> [f64; 3] {
            [
                s.aileron_rad / 0.35,
                -s.elevator_rad / 0.4,
                -s.rudder_rad / 0.3,
            ]
        }
        fn flight_limits(&self) -> FlightLimits {
            FlightLimits {
                max_load_factor: 2.5,
                max_bank_rad: 45f64.to_radians(),
                max_climb_mps: 4.0,
                max_descent_mps: 6.0,
                max_alpha_rad: 0.2,
                min_alpha_rad: -0.1,
            }
        }
    }
}
