//! The coordinated-flight mapping's geometry and force balance (docs/CASCADE.md): the wind
//! frame banked about the air velocity, angle of attack from the lift, thrust from the along-track
//! specific force.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::{gravity_ned, MIN_SPEED_MPS, NORMAL_FORCE_TOL_N};
use crate::flight::model::AircraftModel;
use ndsc_geo::G0_MPS2;

/// The wind frame with bank `bank_rad` about the unit air-velocity direction `x_w`, as a rotation
/// wind-to-NED, from the level frame's axes `y_l`, `z_l` of [`level_frame`]: bank is measured
/// from that frame.
fn banked(
    x_w: &Vector3<f64>,
    y_l: &Vector3<f64>,
    z_l: &Vector3<f64>,
    bank_rad: f64,
) -> Matrix3<f64> {
    let (sp, cp) = bank_rad.sin_cos();
    let y_w = cp * y_l + sp * z_l;
    let z_w = -sp * y_l + cp * z_l;
    Matrix3::from_columns(&[*x_w, y_w, z_w])
}

/// The "level" frame about the unit air-velocity direction `x_w`, whose y axis is horizontal
/// (`y_l = d x x_w / |d x x_w|`, `d` = NED down); when `x_w` is vertical, `y_ref` (a horizontal
/// or body y axis) replaces `d x x_w`. Returns `y_l`, `z_l = x_w x y_l` and whether `x_w` was
/// vertical.
fn level_frame(x_w: &Vector3<f64>, y_ref: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, bool) {
    let d = Vector3::z();
    let mut y_l = d.cross(x_w);
    let mut degenerate = false;
    if y_l.norm() < 1e-6 {
        y_l = y_ref - x_w * x_w.dot(y_ref);
        degenerate = true;
        if y_l.norm() < 1e-6 {
            y_l = Vector3::y() - x_w * x_w.y;
        }
    }
    let y_l = y_l.normalize();
    let z_l = x_w.cross(&y_l);
    (y_l, z_l, degenerate)
}

/// Rotation of the body from the wind frame by angle of attack alpha about the wind y axis
/// (`R_wb = R_y(alpha)`, so that `v_air^b = V [cos a, 0, sin a]`).
pub(crate) fn alpha_rotation(alpha_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), alpha_rad)
}

/// The normal-force balance at one angle of attack (see [`coordinated_solve`]).
#[derive(Clone, Copy)]
struct Balance {
    /// Angle of attack [rad].
    alpha: f64,
    /// `g(alpha)`: lift plus the thrust's normal share minus the normal force needed [N].
    g: f64,
    /// `qbar S C_L(alpha)` [N].
    lift: f64,
    /// Thrust that balances the along-track force at alpha [N].
    thrust: f64,
    /// `sin(alpha)`.
    sin_alpha: f64,
}

/// One evaluation of the coordinated mapping's force balance, without filter state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoordinatedSolution {
    /// Wind-to-NED rotation of the commanded wind frame.
    pub r_nw: Matrix3<f64>,
    /// Commanded bank [rad].
    pub bank_rad: f64,
    /// Commanded angle of attack [rad].
    pub alpha_rad: f64,
    /// Commanded lift [N].
    pub lift_n: f64,
    /// Feed-forward thrust [N].
    pub thrust_n: f64,
    /// Specific force along the air velocity [m/s^2].
    pub f_along_mps2: f64,
    /// Acceleration normal to the velocity that the commanded lift and thrust give, NED [m/s^2].
    pub a_normal_ned_mps2: Vector3<f64>,
    /// A limit cut the command.
    pub limited: bool,
    /// The level frame was undefined (vertical velocity).
    pub degenerate: bool,
}

/// Coordinated force balance: specific force `f = u_n - g`; along the air
/// velocity `m f_par = T cos(alpha) - D`; normal to it `m |f_perp| = L + T sin(alpha)`, with the
/// lift along `f_perp`, `L = qbar S C_L(alpha)`. Bank is clamped to the airframe's limit and lift
/// to its load factor; the normal acceleration actually commanded is returned for eq. (24).
pub fn coordinated_solve<M: AircraftModel + ?Sized>(
    model: &M,
    x_w: &Vector3<f64>,
    qbar_pa: f64,
    u_n_mps2: &Vector3<f64>,
    y_ref: &Vector3<f64>,
) -> CoordinatedSolution {
    let lim = model.flight_limits();
    let m = model.mass_kg();
    let s = model.wing_area_m2();
    let f = u_n_mps2 - gravity_ned();
    let f_along = f.dot(x_w);
    let f_perp = f - x_w * f_along;
    let (y_l, z_l, degenerate) = level_frame(x_w, y_ref);
    // Lift direction -z_w = sin(phi) y_l - cos(phi) z_l.
    let mut bank = if f_perp.norm() > 1e-9 {
        f_perp.dot(&y_l).atan2(-f_perp.dot(&z_l))
    } else {
        0.0
    };
    let mut limited = false;
    if bank.abs() > lim.max_bank_rad {
        bank = bank.clamp(-lim.max_bank_rad, lim.max_bank_rad);
        limited = true;
    }
    let r_nw = banked(x_w, &y_l, &z_l, bank);
    let lift_dir = -r_nw.column(2).into_owned();
    // Normal force needed along the (possibly clamped) lift direction.
    let mut normal_n = m * f_perp.dot(&lift_dir);
    if normal_n < 0.0 {
        normal_n = 0.0;
        limited = true;
    }
    let max_normal = lim.max_load_factor * m * G0_MPS2;
    if normal_n > max_normal {
        normal_n = max_normal;
        limited = true;
    }
    let qs = (qbar_pa * s).max(1e-6);
    // Normal-force balance g(alpha) = qbar S C_L(alpha) + T(alpha) sin(alpha) - N = 0 with
    // T(alpha) = (m f_par + qbar S C_D(alpha)) / cos(alpha): start from the lift-only alpha,
    // then secant steps (the thrust's share is ~1 % of N, so two or three steps reach 1e-6 N).
    let lim_alpha = |x: f64| x.clamp(lim.min_alpha_rad, lim.max_alpha_rad);
    // One evaluation at alpha: g(alpha), the lift, the thrust T(alpha) and sin(alpha), with
    // sin and cos taken once for the lift curve, the thrust and the balance.
    let eval = |alpha: f64| {
        let (sa, ca) = alpha.sin_cos();
        let lift = qs * model.lift_coefficient_trig(alpha, sa, ca);
        let thrust = (m * f_along + qs * model.drag_coefficient(alpha)) / ca;
        let g = lift + thrust.max(0.0) * sa - normal_n;
        Balance {
            alpha,
            g,
            lift,
            thrust,
            sin_alpha: sa,
        }
    };
    let slope0 = qs * model.lift_curve_slope_per_rad();
    let mut a_prev = model.alpha_for_lift_coefficient(normal_n / qs);
    let mut last = eval(a_prev); // always the evaluation at a_prev
    let mut g_prev = last.g;
    let mut alpha = lim_alpha(a_prev - g_prev / slope0);
    for _ in 0..8 {
        if g_prev.abs() < NORMAL_FORCE_TOL_N || alpha == a_prev {
            break;
        }
        last = eval(alpha);
        let g_new = last.g;
        let secant = (g_new - g_prev) / (alpha - a_prev);
        let slope = if secant.is_finite() && secant > 0.0 {
            secant
        } else {
            slope0
        };
        a_prev = alpha;
        g_prev = g_new;
        alpha = lim_alpha(alpha - g_new / slope);
    }
    if g_prev.abs() < NORMAL_FORCE_TOL_N {
        // Converged at a_prev (alpha only moved by a negligible last step).
        alpha = a_prev;
    }
    let at = if last.alpha.to_bits() == alpha.to_bits() {
        last
    } else {
        eval(alpha)
    };
    let (thrust, lift) = (at.thrust, at.lift);
    let normal_made = lift + thrust.max(0.0) * at.sin_alpha;
    if (normal_made - normal_n).abs() > 1e-3 * (1.0 + normal_n) {
        // The alpha limit (or zero dynamic pressure) cut the lift.
        limited = true;
    }
    let a_normal = lift_dir * (normal_made / m) + (gravity_ned() - x_w * G0_MPS2 * x_w.z);
    CoordinatedSolution {
        r_nw,
        bank_rad: bank,
        alpha_rad: alpha,
        lift_n: lift,
        thrust_n: thrust,
        f_along_mps2: f_along,
        a_normal_ned_mps2: a_normal,
        limited,
        degenerate,
    }
}

/// Roll rate of the level frame about `x_w` when `x_w` turns at `x_w' = a_normal / V`:
/// `w_x = (d x x_w') . z_l / |d x x_w|` (the level frame's y axis stays horizontal).
pub(crate) fn level_frame_roll_rate(
    x_w: &Vector3<f64>,
    a_normal: &Vector3<f64>,
    speed_mps: f64,
) -> f64 {
    let d = Vector3::z();
    let dxw = d.cross(x_w);
    let n = dxw.norm();
    if n < 1e-6 || speed_mps < MIN_SPEED_MPS {
        return 0.0;
    }
    let y_l = dxw / n;
    let z_l = x_w.cross(&y_l);
    d.cross(&(a_normal / speed_mps)).dot(&z_l) / n
}
