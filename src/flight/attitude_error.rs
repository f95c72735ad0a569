//! Attitude error from `q_dn (x) q_nb` (the attitude loop's `x_1`), shortest rotation.

use nalgebra::{UnitQuaternion, Vector3};

/// The attitude error as the rotation from the desired frame to the body, `q_db = q_dn (x) q_nb`,
/// taken on the shortest path (scalar part >= 0), returned as `e = 2 vec(q_db)` [rad, small-angle
/// rotation vector, body axes]. For small errors `e' = w^b - R_bd w^d`, so
/// `x_1 = e`, `f_1 = -R_bd w^d`, `x_2 = w^b` puts the kinematics in the strict-feedback form of
/// eq. (3) with `x_d = 0`.
///
/// A body rolled right of the desired attitude gives a positive `e_x`; `|e| <= 2` always, and
/// `q` and `-q` (the same attitude) give the same error.
pub fn attitude_error(q_nd: &UnitQuaternion<f64>, q_nb: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q_db = q_nd.inverse() * q_nb;
    let q = q_db.quaternion();
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    2.0 * sign * q.imag()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn roll_right_gives_positive_x_error() {
        let q_nd = UnitQuaternion::from_euler_angles(0.0, 0.1, 1.0);
        let q_nb = q_nd * UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0);
        let e = attitude_error(&q_nd, &q_nb);
        // 2 sin(0.1) about body x.
        assert!((e.x - 2.0 * (0.1f64).sin()).abs() < 1e-12, "{e}");
        assert!(e.y.abs() < 1e-12 && e.z.abs() < 1e-12, "{e}");
    }

    #[test]
    fn pitch_and_yaw_signs() {
        let q_nd = UnitQuaternion::identity();
        let up = UnitQuaternion::from_euler_angles(0.0, 0.3, 0.0);
        assert!(attitude_error(&q_nd, &up).y > 0.0);
        let right = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        assert!(attitude_error(&q_nd, &right).z > 0.0);
    }

    #[test]
    fn shortest_path_and_double_cover() {
        let q_nd = UnitQuaternion::identity();
        // 200 deg about z is -160 deg the short way: the error must point to -z.
        let q_nb = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 200f64.to_radians());
        let e = attitude_error(&q_nd, &q_nb);
        assert!(e.z < 0.0, "{e}");
        assert!(
            (e.z + 2.0 * (80f64.to_radians()).sin()).abs() < 1e-12,
            "{e}"
        );
        // -q is the same attitude.
        let neg = UnitQuaternion::new_unchecked(-q_nb.into_inner());
        assert!((attitude_error(&q_nd, &neg) - e).norm() < 1e-12);
        // Exactly 180 deg: bounded, magnitude 2.
        let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        assert!((attitude_error(&q_nd, &flip).norm() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn zero_when_aligned() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 2.0);
        assert!(attitude_error(&q, &q).norm() < 1e-15);
    }
}
