//! The paper's helix (section 4): `p_d(t) = 1000 [cos(0.05 t), sin(0.05 t), 0.001 t]` m, read in
//! NED as a circle of radius R about a centre, angular rate w (positive clockwise seen from
//! above), climbing at a constant rate: `p_d = [c_n + R cos(w t + phase), c_e + R sin(w t +
//! phase), -(h0 + climb t)]`.

use nalgebra::Vector3;

use super::{Reference, ReferenceGenerator};

/// Helix reference with analytic derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Helix {
    /// Radius R [m].
    pub radius_m: f64,
    /// Angular rate w [rad/s]; positive = clockwise seen from above (north towards east).
    pub omega_radps: f64,
    /// Climb rate [m/s] (altitude gained per second; NED down decreases).
    pub climb_mps: f64,
    /// Altitude at t = 0 [m].
    pub h0_m: f64,
    /// Centre north, east [m].
    pub center_ne_m: [f64; 2],
    /// Phase at t = 0 [rad], measured from north towards east.
    pub phase_rad: f64,
}

impl Helix {
    /// The paper's helix: R = 1000 m, w = 0.05 rad/s, climb 1 m/s, centred at the origin.
    pub fn paper(h0_m: f64) -> Self {
        Self {
            radius_m: 1000.0,
            omega_radps: 0.05,
            climb_mps: 1.0,
            h0_m,
            center_ne_m: [0.0, 0.0],
            phase_rad: 0.0,
        }
    }
}

impl ReferenceGenerator for Helix {
    fn sample(&self, t_s: f64) -> Reference {
        let (r, w) = (self.radius_m, self.omega_radps);
        let (s, c) = (w * t_s + self.phase_rad).sin_cos();
        Reference {
            pos_ned_m: Vector3::new(
                self.center_ne_m[0] + r * c,
                self.center_ne_m[1] + r * s,
                -(self.h0_m + self.climb_mps * t_s),
            ),
            vel_ned_mps: Vector3::new(-r * w * s, r * w * c, -self.climb_mps),
            acc_ned_mps2: Vector3::new(-r * w * w * c, -r * w * w * s, 0.0),
            jerk_ned_mps3: Vector3::new(r * w * w * w * s, -r * w * w * w * c, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_paper_formula() {
        let h = Helix::paper(0.0);
        for t in [0.0, 10.0, 123.4] {
            let r = h.sample(t);
            let want = Vector3::new(
                1000.0 * (0.05 * t).cos(),
                1000.0 * (0.05 * t).sin(),
                -(0.001 * t) * 1000.0,
            );
            assert!((r.pos_ned_m - want).norm() < 1e-9);
        }
        let r0 = h.sample(0.0);
        assert!((r0.vel_ned_mps - Vector3::new(0.0, 50.0, -1.0)).norm() < 1e-12);
        assert!(
            (r0.acc_ned_mps2.norm() - 2.5).abs() < 1e-12,
            "50^2/1000 centripetal"
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = Helix {
            radius_m: 300.0,
            omega_radps: -0.1,
            climb_mps: 2.0,
            h0_m: 50.0,
            center_ne_m: [10.0, -20.0],
            phase_rad: 0.7,
        };
        let e = 1e-4;
        for t in [0.0, 3.0, 40.0] {
            let (a, b, m) = (h.sample(t - e), h.sample(t + e), h.sample(t));
            assert!(((b.pos_ned_m - a.pos_ned_m) / (2.0 * e) - m.vel_ned_mps).norm() < 1e-6);
            assert!(((b.vel_ned_mps - a.vel_ned_mps) / (2.0 * e) - m.acc_ned_mps2).norm() < 1e-6);
            assert!(
                ((b.acc_ned_mps2 - a.acc_ned_mps2) / (2.0 * e) - m.jerk_ned_mps3).norm() < 1e-6
            );
        }
    }
}
