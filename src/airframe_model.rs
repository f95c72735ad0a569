//! The cascade's nominal model ([`AircraftModel`]) backed by the simulator crate's airframe
//! files and aerodynamics: the model the cascade inverts is the very model `ndsc-sim` integrates
//! (`ndsc_sim::model`, `ndsc_sim::aero`), read from the same file. The robustness test flies a
//! nominal model that differs from the simulated one.
//!
//! This sits at the edge, outside the pure flight layer, because it is the one place that knows
//! both the flight code's model interface and the simulator's airframe types.

use nalgebra::{Matrix3, Vector3};
use ndsc_sim::{aero, model, Airframe};

use crate::flight::{
    AircraftModel, FlightLimits, LimitsConfig, MomentModel, SurfaceDeflections, VehicleState,
};
use crate::sim_adapter::sim_surfaces;

/// The nominal airframe.
#[derive(Clone, Debug)]
pub struct NominalAirframe {
    af: Airframe,
    limits: FlightLimits,
    inertia: Matrix3<f64>,
}

impl NominalAirframe {
    /// Wraps `af` with the cascade's envelope `limits`.
    pub fn new(af: Airframe, limits: &LimitsConfig) -> Self {
        let alpha_max = model::alpha_stall_rad(&af) - limits.alpha_stall_margin_deg.to_radians();
        let inertia = af.inertia_matrix();
        Self {
            limits: FlightLimits {
                max_load_factor: limits.max_load_factor,
                max_bank_rad: limits.max_bank_deg.to_radians(),
                max_climb_mps: limits.max_climb_mps,
                max_descent_mps: limits.max_descent_mps,
                max_alpha_rad: alpha_max,
                min_alpha_rad: limits.min_alpha_deg.to_radians(),
            },
            inertia,
            af,
        }
    }

    /// The airframe.
    pub fn airframe(&self) -> &Airframe {
        &self.af
    }
}

impl AircraftModel for NominalAirframe {
    fn mass_kg(&self) -> f64 {
        self.af.mass_kg()
    }
    fn inertia_kgm2(&self) -> Matrix3<f64> {
        self.inertia
    }
    fn wing_area_m2(&self) -> f64 {
        self.af.wing_area_m2()
    }
    fn lift_coefficient(&self, alpha_rad: f64) -> f64 {
        model::cl(&self.af, alpha_rad)
    }
    fn lift_coefficient_trig(&self, alpha_rad: f64, sin_alpha: f64, cos_alpha: f64) -> f64 {
        model::cl_trig(&self.af, alpha_rad, sin_alpha, cos_alpha)
    }
    fn lift_curve_slope_per_rad(&self) -> f64 {
        self.af.aero.c_l_alpha
    }
    fn alpha_for_lift_coefficient(&self, cl: f64) -> f64 {
        // The linear inverse, then secant steps on the stall-blended curve. The blending weight
        // is ~exp(-M (alpha_0 - alpha)): 4e-6 at the helix's 2.4 deg (one step), 0.07 at the
        // alpha limit (a few steps). Stops at |C_L error| < 1e-9 (2e-5 N of lift in the helix):
        // two evaluations of C_L in cruise where bisection needs 40.
        let lim = &self.limits;
        let clamp = |a: f64| a.clamp(lim.min_alpha_rad, lim.max_alpha_rad);
        if !cl.is_finite() {
            return clamp(0.0);
        }
        let slope_lin = self.af.aero.c_l_alpha;
        let mut a_prev = clamp(model::alpha_for_cl(&self.af, cl));
        let mut r_prev = model::cl(&self.af, a_prev) - cl;
        let mut a = clamp(a_prev - r_prev / slope_lin);
        for _ in 0..8 {
            if r_prev.abs() < 1e-9 || a == a_prev {
                break;
            }
            let r = model::cl(&self.af, a) - cl;
            let secant = (r - r_prev) / (a - a_prev);
            let slope = if secant.is_finite() && secant > 0.0 {
                secant
            } else {
                slope_lin
            };
            a_prev = a;
            r_prev = r;
            a = clamp(a - r / slope);
        }
        a
    }
    fn drag_coefficient(&self, alpha_rad: f64) -> f64 {
        aero::c_d_alpha(&self.af, alpha_rad)
    }
    fn moment_model(&self, state: &VehicleState, throttle: f64) -> MomentModel {
        self.moment_model_air(state, &state.air_velocity_body_mps(), throttle)
    }
    fn moment_model_air(
        &self,
        state: &VehicleState,
        v_air_body_mps: &Vector3<f64>,
        throttle: f64,
    ) -> MomentModel {
        let ce = model::control_effectiveness(
            &self.af,
            state.air_density_kgpm3,
            v_air_body_mps,
            &state.omega_body_radps,
            throttle.clamp(0.0, 1.0),
        );
        MomentModel {
            m0_nm: ce.m0_nm,
            b: ce.b,
        }
    }
    fn thrust_n(&self, throttle: f64, airspeed_mps: f64, air_density_kgpm3: f64) -> f64 {
        model::thrust_n(&self.af, air_density_kgpm3, airspeed_mps, throttle)
    }
    fn throttle_for_thrust(&self, thrust_n: f64, airspeed_mps: f64, air_density_kgpm3: f64) -> f64 {
        // Regula falsi (Illinois variant) on [0, 1]: thrust rises monotonically with throttle and
        // is nearly linear in cruise, so a few evaluations give 1e-9 where bisection needs 30.
        let t = |d: f64| model::thrust_n(&self.af, air_density_kgpm3, airspeed_mps, d) - thrust_n;
        if !thrust_n.is_finite() {
            return 0.0;
        }
        let (mut a, mut b) = (0.0, 1.0);
        let (mut fa, mut fb) = (t(a), t(b));
        if fa >= 0.0 {
            return 0.0;
        }
        if fb <= 0.0 {
            return 1.0;
        }
        let mut side = 0i8;
        let mut x = 0.5;
        for _ in 0..40 {
            x = (a * fb - b * fa) / (fb - fa);
            let fx = t(x);
            if fx.abs() < 1e-6 {
                break;
            }
            if fx > 0.0 {
                b = x;
                fb = fx;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = x;
                fa = fx;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
            if (b - a).abs() < 1e-9 {
                break;
            }
        }
        x.clamp(0.0, 1.0)
    }
    fn surface_limits_rad(&self) -> [f64; 3] {
        let a = &self.af.actuators;
        [a.aileron_max_rad, a.elevator_max_rad, a.rudder_max_rad]
    }
    fn command_from_surfaces(&self, s: &SurfaceDeflections) -> [f64; 3] {
        let c = model::command_from_surfaces(&self.af, &sim_surfaces(s), 0.0);
        [c.roll, c.pitch, c.yaw]
    }
    fn flight_limits(&self) -> FlightLimits {
        self.limits
    }
}

/// Height of the CG above the ground when the main wheels (struts extended) touch it, wings
/// and nose level [m]: the landing's "on the gear" height (0 without a gear model).
pub fn main_gear_height_m(airframe: &Airframe) -> f64 {
    airframe.ground.as_ref().map_or(0.0, |g| {
        g.gear
            .iter()
            .filter(|w| w.role == ndsc_sim::ground::GearRole::Main)
            .map(|w| w.pos_body_m[2])
            .fold(0.0, f64::max)
    })
}
