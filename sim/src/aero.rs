//! Aerodynamic forces and moments in Beard & McLain's structure ("Small Unmanned Aircraft",
//! 2nd ed. ch. 4, as coded in their `mavsim_python` `_forces_moments`): lift with the stall
//! blending sigma(alpha) (eqs. 4.9-4.10), the drag polar with C_D_p, side force, and roll, pitch
//! and yaw moments with stability and control derivatives.
use nalgebra::Vector3;

use crate::airframe::{AeroCoefficients, Airframe};
use crate::SurfaceDeflections;

/// Below this airspeed [m/s] the aerodynamic model is not evaluated (zero force): its rate
/// terms divide by Va and alpha/beta are undefined at rest.
pub const MIN_AIRSPEED_MPS: f64 = 0.1;

/// Air data of an air-relative body velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirData {
    /// Airspeed Va [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack alpha = atan2(w_r, u_r) [rad] (Beard eq. 2.8).
    pub alpha_rad: f64,
    /// Sideslip beta = asin(v_r / Va) [rad] (Beard eq. 2.8).
    pub beta_rad: f64,
}

impl AirData {
    /// Air data from the air-relative velocity in body axes [m/s].
    pub fn from_body(v_air_body_mps: &Vector3<f64>) -> Self {
        let va = v_air_body_mps.norm();
        if va < 1e-9 {
            return Self {
                airspeed_mps: 0.0,
                alpha_rad: 0.0,
                beta_rad: 0.0,
            };
        }
        Self {
            airspeed_mps: va,
            alpha_rad: v_air_body_mps.z.atan2(v_air_body_mps.x),
            beta_rad: (v_air_body_mps.y / va).clamp(-1.0, 1.0).asin(),
        }
    }
}

/// Stall blending function sigma(alpha) (Beard eq. 4.10), written with exponentials of
/// non-positive arguments only so it never overflows.
pub fn sigma(a: &AeroCoefficients, alpha: f64) -> f64 {
    // sigma = (1 + e1 + e2) / ((1 + e1)(1 + e2)), e1 = exp(-M(alpha - alpha0)),
    // e2 = exp(M(alpha + alpha0)).
    let m = a.m_stall;
    let x1 = -m * (alpha - a.alpha0_rad);
    let x2 = m * (alpha + a.alpha0_rad);
    // Divide numerator and denominator by exp(max(x1, 0)) exp(max(x2, 0)).
    let (s1, t1) = if x1 > 0.0 {
        ((-x1).exp(), 1.0)
    } else {
        (1.0, x1.exp())
    };
    let (s2, t2) = if x2 > 0.0 {
        ((-x2).exp(), 1.0)
    } else {
        (1.0, x2.exp())
    };
    // 1 + e1 = (s1 + t1) / s1 scaled; numerator 1 + e1 + e2 scaled by s1 s2.
    let num = s1 * s2 + t1 * s2 + t2 * s1;
    let den = (s1 + t1) * (s2 + t2);
    num / den
}

/// Static lift coefficient C_L(alpha) with stall blending (Beard eq. 4.9):
/// `(1 - sigma)(C_L_0 + C_L_alpha alpha) + sigma 2 sign(alpha) sin^2(alpha) cos(alpha)`.
pub fn c_l_alpha(a: &AeroCoefficients, alpha: f64) -> f64 {
    let (sa, ca) = alpha.sin_cos();
    c_l_alpha_trig(a, alpha, sa, ca)
}

/// [`c_l_alpha`] given `(sin alpha, cos alpha)` = `alpha.sin_cos()` by a caller that needs them
/// too: the same number.
pub fn c_l_alpha_trig(a: &AeroCoefficients, alpha: f64, sin_alpha: f64, cos_alpha: f64) -> f64 {
    c_l_blended(a, alpha, sigma(a, alpha), sin_alpha, cos_alpha)
}

/// [`c_l_alpha`] from sigma(alpha), sin(alpha) and cos(alpha) computed once for the step's
/// lift, drag and axes.
#[inline]
fn c_l_blended(a: &AeroCoefficients, alpha: f64, s: f64, sa: f64, ca: f64) -> f64 {
    (1.0 - s) * (a.c_l_0 + a.c_l_alpha * alpha) + s * 2.0 * alpha.signum() * sa * sa * ca
}

/// Static drag coefficient of the polar (Beard eq. 4.11 as coded by the authors):
/// `C_D_p + (C_L_0 + C_L_alpha alpha)^2 / (pi e AR)`.
pub fn c_d_alpha(af: &Airframe, alpha: f64) -> f64 {
    let a = &af.aero;
    let cl = a.c_l_0 + a.c_l_alpha * alpha;
    a.c_d_p + cl * cl / (std::f64::consts::PI * af.geometry.e_oswald * af.geometry.aspect_ratio())
}

/// Drag coefficient at any angle of attack [-]: the polar [`c_d_alpha`] up to the stall angle
/// alpha_0, blended beyond it into the flat plate whose normal force coefficient
/// `C_N = 2 sin^2(alpha)` gives eq. 4.9's post-stall lift (`C_N cos(alpha) sign(alpha)`); its
/// drag component is `C_N |sin(alpha)| = 2 |sin(alpha)|^3`, plus the parasite C_D_p:
/// `(1 - w) polar + w (C_D_p + 2 |sin(alpha)|^3)` with `w = max(0, 2 sigma - 1)` (sigma of
/// Beard eq. 4.10 is 1/2 at |alpha| = alpha_0 and tends to 1 beyond: w is 0 for attached flow,
/// so flight below the stall is the polar exactly, and rises continuously to 1 past the stall).
/// The polar alone is a fit for attached flow: extended to alpha = 180 deg (air from behind, a
/// parked aircraft in a gust) its `(C_L_0 + C_L_alpha alpha)^2` term gives C_D of order 10 to
/// 15, several times a flat plate across the flow (C_D 2.0 at 90 deg here; Hoerner,
/// "Fluid-Dynamic Drag", 1965, ch. 3: 1.98 for a two-dimensional plate).
pub fn c_d_alpha_all(af: &Airframe, alpha: f64) -> f64 {
    c_d_blended(af, alpha, sigma(&af.aero, alpha), alpha.sin())
}

/// [`c_d_alpha_all`] from sigma(alpha) and sin(alpha).
#[inline]
fn c_d_blended(af: &Airframe, alpha: f64, s: f64, sin_alpha: f64) -> f64 {
    let w = (2.0 * s - 1.0).max(0.0);
    let sa = sin_alpha.abs();
    (1.0 - w) * c_d_alpha(af, alpha) + w * (af.aero.c_d_p + 2.0 * sa * sa * sa)
}

/// Aerodynamic force and moment in body axes [N], [N m] (no propulsion, no gravity) for
/// air data `ad`, body rates `omega` [rad/s], surfaces in Beard's signs, density `rho`.
pub fn forces_moments(
    af: &Airframe,
    rho: f64,
    ad: &AirData,
    omega: &Vector3<f64>,
    s: &SurfaceDeflections,
) -> (Vector3<f64>, Vector3<f64>) {
    let va = ad.airspeed_mps;
    if va < MIN_AIRSPEED_MPS {
        return (Vector3::zeros(), Vector3::zeros());
    }
    let a = &af.aero;
    let g = &af.geometry;
    let (alpha, beta) = (ad.alpha_rad, ad.beta_rad);
    let (p, q, r) = (omega.x, omega.y, omega.z);
    let qbar_s = 0.5 * rho * va * va * g.s_m2;
    let cq = g.c_m / (2.0 * va) * q;
    let bp = g.b_m / (2.0 * va) * p;
    let br = g.b_m / (2.0 * va) * r;
    let (de, da, dr) = (s.elevator_rad, s.aileron_rad, s.rudder_rad);

    let (sa, ca) = alpha.sin_cos();
    let s_blend = sigma(a, alpha);
    let f_lift =
        qbar_s * (c_l_blended(a, alpha, s_blend, sa, ca) + a.c_l_q * cq + a.c_l_delta_e * de);
    let f_drag = qbar_s * (c_d_blended(af, alpha, s_blend, sa) + a.c_d_q * cq + a.c_d_delta_e * de);
    // Stability to body axes (Beard eq. 4.19).
    let fx = -ca * f_drag + sa * f_lift;
    let fz = -sa * f_drag - ca * f_lift;
    let fy = qbar_s
        * (a.c_y_0
            + a.c_y_beta * beta
            + a.c_y_p * bp
            + a.c_y_r * br
            + a.c_y_delta_a * da
            + a.c_y_delta_r * dr);
    (
        Vector3::new(fx, fy, fz),
        moment_terms(af, qbar_s, alpha, beta, cq, bp, br, s),
    )
}

/// The moment of [`forces_moments`] alone (the same number, without the lift and drag's
/// stall blending and trigonometry): what a controller's moment model needs.
pub fn moments(
    af: &Airframe,
    rho: f64,
    ad: &AirData,
    omega: &Vector3<f64>,
    s: &SurfaceDeflections,
) -> Vector3<f64> {
    let va = ad.airspeed_mps;
    if va < MIN_AIRSPEED_MPS {
        return Vector3::zeros();
    }
    let g = &af.geometry;
    let (p, q, r) = (omega.x, omega.y, omega.z);
    let qbar_s = 0.5 * rho * va * va * g.s_m2;
    let cq = g.c_m / (2.0 * va) * q;
    let bp = g.b_m / (2.0 * va) * p;
    let br = g.b_m / (2.0 * va) * r;
    moment_terms(af, qbar_s, ad.alpha_rad, ad.beta_rad, cq, bp, br, s)
}

/// Roll, pitch and yaw moments [N m] from `qbar S` [N], alpha and beta [rad] and the
/// normalised rates `c q / 2V`, `b p / 2V`, `b r / 2V`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn moment_terms(
    af: &Airframe,
    qbar_s: f64,
    alpha: f64,
    beta: f64,
    cq: f64,
    bp: f64,
    br: f64,
    s: &SurfaceDeflections,
) -> Vector3<f64> {
    let a = &af.aero;
    let g = &af.geometry;
    let (de, da, dr) = (s.elevator_rad, s.aileron_rad, s.rudder_rad);
    let mx = qbar_s
        * g.b_m
        * (a.c_ell_0
            + a.c_ell_beta * beta
            + a.c_ell_p * bp
            + a.c_ell_r * br
            + a.c_ell_delta_a * da
            + a.c_ell_delta_r * dr);
    let my = qbar_s * g.c_m * (a.c_m_0 + a.c_m_alpha * alpha + a.c_m_q * cq + a.c_m_delta_e * de);
    let mz = qbar_s
        * g.b_m
        * (a.c_n_0
            + a.c_n_beta * beta
            + a.c_n_p * bp
            + a.c_n_r * br
            + a.c_n_delta_a * da
            + a.c_n_delta_r * dr);
    Vector3::new(mx, my, mz)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn moments_alone_are_the_moments_of_forces_moments() {
        // The controller's moment model uses `moments`; the physics `forces_moments`: the
        // two must give the same bits, in and beyond the stall and below the airspeed floor.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/airframes/cessna182.toml");
        let af = Airframe::load(&path).unwrap();
        let s = SurfaceDeflections {
            aileron_rad: 0.1,
            elevator_rad: -0.05,
            rudder_rad: 0.02,
        };
        for va in [0.05, 20.0, 60.0] {
            for alpha in [-0.4, -0.05, 0.0, 0.04, 0.3, 1.2] {
                for beta in [-0.1, 0.0, 0.2] {
                    let ad = AirData {
                        airspeed_mps: va,
                        alpha_rad: alpha,
                        beta_rad: beta,
                    };
                    let w = Vector3::new(0.3, -0.2, 0.1);
                    let m = moments(&af, 1.1, &ad, &w, &s);
                    assert_eq!(
                        m,
                        forces_moments(&af, 1.1, &ad, &w, &s).1,
                        "{va} {alpha} {beta}"
                    );
                    assert_eq!(m == Vector3::zeros(), va < MIN_AIRSPEED_MPS);
                }
            }
        }
    }

    #[test]
    fn drag_is_the_polar_below_the_stall_and_a_flat_plate_beyond() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/airframes/cessna182.toml");
        let af = Airframe::load(&path).unwrap();
        // Attached flow, up to the stall angle alpha_0 = 0.29 rad: the polar exactly.
        for deg in [-16.0f64, -5.0, 0.0, 5.0, 16.0] {
            let a = deg.to_radians();
            assert_eq!(c_d_alpha_all(&af, a), c_d_alpha(&af, a), "{deg}");
        }
        // Across the flow: the plate's 2 plus the parasite drag; from behind: the parasite
        // drag alone (the polar says 10 to 15 there).
        for a in [FRAC_PI_2, -FRAC_PI_2] {
            assert!((c_d_alpha_all(&af, a) - (2.0 + af.aero.c_d_p)).abs() < 1e-6);
        }
        assert!((c_d_alpha_all(&af, PI) - af.aero.c_d_p).abs() < 1e-6);
        assert!(c_d_alpha(&af, PI) > 5.0);
        // Positive and continuous all round.
        let mut prev = c_d_alpha_all(&af, -PI);
        for k in 1..=3600 {
            let c = c_d_alpha_all(&af, -PI + k as f64 * PI / 1800.0);
            assert!(c > 0.0 && (c - prev).abs() < 0.05, "{k}: {prev} -> {c}");
            prev = c;
        }
    }
}
