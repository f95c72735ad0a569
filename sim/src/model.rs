//! Model services for a controller: pure functions of the airframe that use the very equations
//! the physics integrates (`aero`, `propulsion`), so a model-based law (the cascade's thrust loop,
//! attitude loop f_2, allocation) sees the nominal model the simulator flies.
//!
//! Surface signs are Beard & McLain's: positive elevator is trailing edge down (nose down),
//! positive aileron gives a positive (right wing down) rolling moment for the bundled airframes
//! (C_ell_delta_a > 0), positive rudder gives a negative (nose left) yawing moment
//! (C_n_delta_r < 0). The normalised command is PX4's (HIL_ACTUATOR_CONTROLS): roll + = right
//! wing down, pitch + = nose up, yaw + = nose right. Hence
//! `aileron = +roll a_max`, `elevator = -pitch e_max`, `rudder = -yaw r_max`.
use nalgebra::{Matrix3, Vector3};

use crate::aero::{self, AirData};
use crate::airframe::Airframe;
use crate::propulsion;
use crate::{ActuatorCommand, SurfaceDeflections};

/// Aerodynamic plus propulsive force [N] and moment [N m] in body FRD axes (no gravity), for
/// density `rho` [kg/m^3], the air-relative body velocity `v_air_body` [m/s] (inertial
/// velocity minus wind, both in body axes), body rates `omega_body` [rad/s], surface
/// deflections (Beard's signs) [rad] and throttle [0, 1] (used as given: clamp it first).
pub fn forces_moments(
    af: &Airframe,
    rho: f64,
    v_air_body: &Vector3<f64>,
    omega_body: &Vector3<f64>,
    surfaces: &SurfaceDeflections,
    throttle: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    forces_moments_air(
        af,
        rho,
        &AirData::from_body(v_air_body),
        omega_body,
        surfaces,
        throttle,
    )
}

/// [`forces_moments`] from the air data `ad` of the air-relative body velocity (what
/// `AirData::from_body` gives for it), for a caller that already has them: the same numbers
/// without a second atan2/asin.
pub fn forces_moments_air(
    af: &Airframe,
    rho: f64,
    ad: &AirData,
    omega_body: &Vector3<f64>,
    surfaces: &SurfaceDeflections,
    throttle: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let (mut f, mut m) = aero::forces_moments(af, rho, ad, omega_body, surfaces);
    let (t, q) = propulsion::thrust_torque(&af.propulsion, rho, ad.airspeed_mps, throttle);
    f.x += t;
    // The airframe feels the reaction of the propeller's torque (Beard, mavsim: Mx -= Q_p).
    m.x -= q;
    (f, m)
}

/// The moment as an affine function of the surfaces: `M = m0 + B [aileron, elevator, rudder]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlEffectiveness {
    /// d moment / d [aileron, elevator, rudder] [N m / rad]; columns in that order.
    pub b: Matrix3<f64>,
    /// Moment at zero deflection, including the propeller torque reaction [N m].
    pub m0_nm: Vector3<f64>,
}

impl ControlEffectiveness {
    /// Surfaces [rad] that produce moment `m_nm` (unsaturated solution of the 3x3 system);
    /// `None` when B is singular (zero dynamic pressure).
    pub fn surfaces_for_moment(&self, m_nm: &Vector3<f64>) -> Option<SurfaceDeflections> {
        let d = self.b.lu().solve(&(m_nm - self.m0_nm))?;
        Some(SurfaceDeflections {
            aileron_rad: d.x,
            elevator_rad: d.y,
            rudder_rad: d.z,
        })
    }
}

/// Control effectiveness at the given flight condition. The model's moments are linear in the
/// deflections, so `b` and `m0_nm` are exact, not a linearisation.
pub fn control_effectiveness(
    af: &Airframe,
    rho: f64,
    v_air_body: &Vector3<f64>,
    omega_body: &Vector3<f64>,
    throttle: f64,
) -> ControlEffectiveness {
    let zero = SurfaceDeflections::default();
    let ad = AirData::from_body(v_air_body);
    // The moment of forces_moments_air at zero deflection (its force is not needed).
    let mut m0 = aero::moments(af, rho, &ad, omega_body, &zero);
    let (_, q) = propulsion::thrust_torque(&af.propulsion, rho, ad.airspeed_mps, throttle);
    m0.x -= q;
    let va = ad.airspeed_mps;
    if va < aero::MIN_AIRSPEED_MPS {
        return ControlEffectiveness {
            b: Matrix3::zeros(),
            m0_nm: m0,
        };
    }
    let a = &af.aero;
    let g = &af.geometry;
    let qs = 0.5 * rho * va * va * g.s_m2;
    let (qsb, qsc) = (qs * g.b_m, qs * g.c_m);
    let b = Matrix3::new(
        qsb * a.c_ell_delta_a,
        0.0,
        qsb * a.c_ell_delta_r,
        0.0,
        qsc * a.c_m_delta_e,
        0.0,
        qsb * a.c_n_delta_a,
        0.0,
        qsb * a.c_n_delta_r,
    );
    ControlEffectiveness { b, m0_nm: m0 }
}

/// Thrust [N] at density `rho`, airspeed [m/s], throttle [0, 1] (clamped).
pub fn thrust_n(af: &Airframe, rho: f64, airspeed_mps: f64, throttle: f64) -> f64 {
    propulsion::thrust_torque(&af.propulsion, rho, airspeed_mps, throttle.clamp(0.0, 1.0)).0
}

/// Throttle in [0, 1] that gives `thrust_n` [N], clamped.
///
/// Thrust rises with throttle except, in Beard's electric model, at low voltage and high
/// airspeed, where a windmilling propeller first gets draggier as the voltage rises from zero
/// (e.g. Aerosonde at 25 m/s: -21.9 N at 0, -23.2 N near 0.1). The answer is taken on the
/// rising branch above the thrust minimum (found on a 1/64 grid and refined), by bisection;
/// a request below the minimum gets the throttle of the minimum, above the maximum 1.
/// Non-finite requests get 0.
pub fn throttle_for_thrust(af: &Airframe, rho: f64, airspeed_mps: f64, thrust_n: f64) -> f64 {
    let t = |d: f64| self::thrust_n(af, rho, airspeed_mps, d);
    if !thrust_n.is_finite() {
        return 0.0;
    }
    // Start of the rising branch.
    let (mut lo, mut t_lo) = (0.0, t(0.0));
    for i in 1..=64 {
        let d = i as f64 / 64.0;
        let td = t(d);
        if td < t_lo {
            lo = d;
            t_lo = td;
        }
    }
    if lo > 0.0 {
        // Refine the minimum by golden-section search on [lo - 1/64, lo + 1/64].
        let (mut a, mut b) = ((lo - 1.0 / 64.0).max(0.0), (lo + 1.0 / 64.0).min(1.0));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..40 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if t(c) < t(d) {
                b = d;
            } else {
                a = c;
            }
        }
        lo = 0.5 * (a + b);
        t_lo = t(lo);
    }
    if thrust_n <= t_lo {
        return lo;
    }
    if thrust_n >= t(1.0) {
        return 1.0;
    }
    let mut hi = 1.0;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if t(mid) < thrust_n {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Static lift coefficient C_L(alpha) with stall blending, as the physics uses it.
pub fn cl(af: &Airframe, alpha_rad: f64) -> f64 {
    aero::c_l_alpha(&af.aero, alpha_rad)
}

/// [`cl`] given `(sin alpha, cos alpha)` = `alpha_rad.sin_cos()`: the same number.
pub fn cl_trig(af: &Airframe, alpha_rad: f64, sin_alpha: f64, cos_alpha: f64) -> f64 {
    aero::c_l_alpha_trig(&af.aero, alpha_rad, sin_alpha, cos_alpha)
}

/// Angle of attack [rad] for a lift coefficient on the linear part of the curve,
/// `(C_L - C_L_0) / C_L_alpha` (valid for |alpha| well below `alpha_stall_rad`).
pub fn alpha_for_cl(af: &Airframe, cl: f64) -> f64 {
    (cl - af.aero.c_l_0) / af.aero.c_l_alpha
}

/// The stall blending angle alpha_0 [rad]: where the linear lift curve hands over to the
/// flat-plate model.
pub fn alpha_stall_rad(af: &Airframe) -> f64 {
    af.aero.alpha0_rad
}

/// Surfaces [rad] (Beard's signs) for a normalised PX4 command (sanitised first).
pub fn surfaces_from_command(af: &Airframe, cmd: &ActuatorCommand) -> SurfaceDeflections {
    let c = cmd.sanitized();
    let act = &af.actuators;
    SurfaceDeflections {
        aileron_rad: c.roll * act.aileron_max_rad,
        elevator_rad: -c.pitch * act.elevator_max_rad,
        rudder_rad: -c.yaw * act.rudder_max_rad,
    }
}

/// The normalised PX4 command for surfaces [rad] and throttle; clamped to the command ranges
/// (surfaces beyond their travel saturate at +-1).
pub fn command_from_surfaces(
    af: &Airframe,
    s: &SurfaceDeflections,
    throttle: f64,
) -> ActuatorCommand {
    let act = &af.actuators;
    ActuatorCommand {
        roll: s.aileron_rad / act.aileron_max_rad,
        pitch: -s.elevator_rad / act.elevator_max_rad,
        yaw: -s.rudder_rad / act.rudder_max_rad,
        throttle,
        brake: 0.0,
    }
    .sanitized()
}

/// Full state derivative of the simulated aircraft (the function RK4 integrates): aero and
/// propulsion at the air-relative velocity, gravity `m g` along NED down, rigid-body equations.
/// `wind_body_mps` is the total wind (steady + gust) in body axes [m/s].
pub fn state_derivative(
    af: &Airframe,
    inertia: &crate::rigid_body::Inertia,
    rho: f64,
    x: &crate::rigid_body::StateVec,
    surfaces: &SurfaceDeflections,
    throttle: f64,
    wind_body_mps: &Vector3<f64>,
) -> crate::rigid_body::StateVec {
    let r_nb = crate::rigid_body::rotation_nb(x);
    state_derivative_rotated(
        af,
        inertia,
        rho,
        x,
        &r_nb,
        surfaces,
        throttle,
        wind_body_mps,
    )
}

/// [`state_derivative`] with `r_nb = rigid_body::rotation_nb(x)` given by a caller that has it
/// (the integrator's stage, which needs it for the wind): the same numbers, one rotation
/// matrix built per stage instead of two.
#[allow(clippy::too_many_arguments)]
pub fn state_derivative_rotated(
    af: &Airframe,
    inertia: &crate::rigid_body::Inertia,
    rho: f64,
    x: &crate::rigid_body::StateVec,
    r_nb: &Matrix3<f64>,
    surfaces: &SurfaceDeflections,
    throttle: f64,
    wind_body_mps: &Vector3<f64>,
) -> crate::rigid_body::StateVec {
    let v = Vector3::new(x[3], x[4], x[5]);
    let w = Vector3::new(x[10], x[11], x[12]);
    let (f, m) = forces_moments(af, rho, &(v - wind_body_mps), &w, surfaces, throttle);
    state_derivative_from_forces(af, inertia, x, r_nb, &f, &m)
}

/// The state derivative for the aerodynamic plus propulsive force [N] and moment [N m] in
/// body axes that [`forces_moments`] gives at `x` (gravity added here): the rest of
/// [`state_derivative_rotated`], for a caller that has them.
pub fn state_derivative_from_forces(
    af: &Airframe,
    inertia: &crate::rigid_body::Inertia,
    x: &crate::rigid_body::StateVec,
    r_nb: &Matrix3<f64>,
    f_aero_n: &Vector3<f64>,
    m_aero_nm: &Vector3<f64>,
) -> crate::rigid_body::StateVec {
    let f = f_aero_n + crate::rigid_body::gravity_body(r_nb, inertia.mass_kg, af.gravity_mps2);
    crate::rigid_body::derivative(x, r_nb, &f, m_aero_nm, inertia)
}

/// The rigid-body mass properties of an airframe.
pub fn inertia(af: &Airframe) -> crate::rigid_body::Inertia {
    crate::rigid_body::Inertia {
        mass_kg: af.mass.mass_kg,
        j: af.inertia_matrix(),
        j_inv: af.inertia_inverse(),
    }
}
