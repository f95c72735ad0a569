//! Allocation (cascade step 5): the torque beyond the model's own zero-deflection moment goes
//! to aileron, elevator and rudder by solving the 3x3 control-effectiveness system at the current
//! dynamic pressure, saturated at the surface limits.

use super::actuators::SurfaceDeflections;
use nalgebra::{Matrix3, Vector3};

/// Damping of the least-squares solve [N m / rad]. Three to four orders of magnitude below the
/// effectiveness of a light aircraft in flight (~1e4 N m/rad), it changes nothing there and keeps
/// the solve finite when the dynamic pressure (and with it the effectiveness) goes to zero.
pub const DAMPING_NM_PER_RAD: f64 = 1.0;

/// Result of one allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation {
    /// Deflections after saturation [rad].
    pub surfaces: SurfaceDeflections,
    /// Which of aileron, elevator, rudder hit its limit.
    pub saturated: [bool; 3],
}

/// Solves `B delta = tau` for `delta = [aileron, elevator, rudder]` [rad] by damped least squares,
/// `(B^T B + lambda^2 I) delta = B^T tau`, then clamps each surface to `+-limits_rad`.
/// At zero dynamic pressure `B = 0` and the result is zero deflection (not NaN); at small
/// dynamic pressure the request saturates. Non-finite input gives neutral surfaces, all flagged.
pub fn allocate(b: &Matrix3<f64>, tau_nm: &Vector3<f64>, limits_rad: &[f64; 3]) -> Allocation {
    let neutral = Allocation {
        surfaces: SurfaceDeflections::default(),
        saturated: [true; 3],
    };
    if !(b.iter().all(|x| x.is_finite()) && tau_nm.iter().all(|x| x.is_finite())) {
        return neutral;
    }
    let bt = b.transpose();
    let lhs = bt * b + Matrix3::identity() * (DAMPING_NM_PER_RAD * DAMPING_NM_PER_RAD);
    let rhs = bt * tau_nm;
    let delta = match lhs.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => return neutral,
    };
    let mut sat = [false; 3];
    let mut d = [0.0; 3];
    for i in 0..3 {
        let lim = limits_rad[i].abs();
        let x = if delta[i].is_finite() { delta[i] } else { 0.0 };
        sat[i] = x.abs() >= lim;
        d[i] = x.clamp(-lim, lim);
    }
    Allocation {
        surfaces: SurfaceDeflections {
            aileron_rad: d[0],
            elevator_rad: d[1],
            rudder_rad: d[2],
        },
        saturated: sat,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Effectiveness of the shape of Beard & McLain eq. 4.19 (roll from aileron and rudder, pitch
    /// from elevator, yaw from rudder and aileron) scaled by dynamic pressure.
    fn b_at(qbar: f64) -> Matrix3<f64> {
        Matrix3::new(10.0, 0.0, 1.0, 0.0, -20.0, 0.0, -0.5, 0.0, -5.0) * qbar
    }

    #[test]
    fn exact_inside_limits() {
        let b = b_at(1000.0);
        let want = Vector3::new(0.05, -0.1, 0.02);
        let tau = b * want;
        let a = allocate(&b, &tau, &[0.5; 3]);
        let got = Vector3::new(
            a.surfaces.aileron_rad,
            a.surfaces.elevator_rad,
            a.surfaces.rudder_rad,
        );
        assert!((got - want).norm() < 1e-6, "{got}");
        assert_eq!(a.saturated, [false; 3]);
    }

    #[test]
    fn saturates_at_limits() {
        let b = b_at(1000.0);
        let tau = b * Vector3::new(1.0, 0.0, 0.0);
        let a = allocate(&b, &tau, &[0.3; 3]);
        assert_eq!(a.surfaces.aileron_rad, 0.3);
        assert!(a.saturated[0]);
    }

    #[test]
    fn zero_dynamic_pressure_is_neutral_not_nan() {
        let a = allocate(
            &Matrix3::zeros(),
            &Vector3::new(100.0, -50.0, 10.0),
            &[0.3; 3],
        );
        assert_eq!(a.surfaces, SurfaceDeflections::default());
    }

    #[test]
    fn low_dynamic_pressure_is_bounded() {
        for qbar in [1e-9, 1e-6, 1e-3, 0.1] {
            let a = allocate(
                &b_at(qbar),
                &Vector3::new(500.0, -500.0, 200.0),
                &[0.3, 0.4, 0.5],
            );
            let s = a.surfaces;
            for (x, lim) in [
                (s.aileron_rad, 0.3),
                (s.elevator_rad, 0.4),
                (s.rudder_rad, 0.5),
            ] {
                assert!(x.is_finite() && x.abs() <= lim, "qbar {qbar}: {s:?}");
            }
        }
    }

    #[test]
    fn non_finite_gives_neutral() {
        let a = allocate(&b_at(1.0), &Vector3::new(f64::NAN, 0.0, 0.0), &[0.3; 3]);
        assert_eq!(a.surfaces, SurfaceDeflections::default());
        assert_eq!(a.saturated, [true; 3]);
    }
}
