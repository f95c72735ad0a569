//! A loiter circle at constant altitude, flown at constant ground speed.

use nalgebra::Vector3;

use super::{Reference, ReferenceGenerator};

/// Loiter reference: `p = [c_n + R cos(th), c_e + R sin(th), -alt]`, `th = phase + (V/R) t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Loiter {
    /// Centre north, east [m].
    pub center_ne_m: [f64; 2],
    /// Radius R [m] (> 0).
    pub radius_m: f64,
    /// Altitude [m].
    pub alt_m: f64,
    /// Ground speed along the circle V [m/s]; positive = clockwise seen from above.
    pub speed_mps: f64,
    /// Angle at t = 0 [rad], from north towards east (pick it from the aircraft's bearing from
    /// the centre to enter without a jump).
    pub phase_rad: f64,
}

impl Loiter {
    /// The same circle entered at the bearing of `pos_ned_m` from the centre.
    pub fn entered_from(mut self, pos_ned_m: &Vector3<f64>) -> Self {
        let dn = pos_ned_m[0] - self.center_ne_m[0];
        let de = pos_ned_m[1] - self.center_ne_m[1];
        if dn != 0.0 || de != 0.0 {
            self.phase_rad = de.atan2(dn);
        }
        self
    }
}

impl ReferenceGenerator for Loiter {
    fn sample(&self, t_s: f64) -> Reference {
        let r = self.radius_m;
        let w = self.speed_mps / r;
        let (s, c) = (self.phase_rad + w * t_s).sin_cos();
        Reference {
            pos_ned_m: Vector3::new(
                self.center_ne_m[0] + r * c,
                self.center_ne_m[1] + r * s,
                -self.alt_m,
            ),
            vel_ned_mps: Vector3::new(-r * w * s, r * w * c, 0.0),
            acc_ned_mps2: Vector3::new(-r * w * w * c, -r * w * w * s, 0.0),
            jerk_ned_mps3: Vector3::new(r * w * w * w * s, -r * w * w * w * c, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_geometry_and_direction() {
        let l = Loiter {
            center_ne_m: [100.0, 200.0],
            radius_m: 250.0,
            alt_m: 120.0,
            speed_mps: 25.0,
            phase_rad: 0.0,
        };
        let r = l.sample(0.0);
        assert_eq!(r.pos_ned_m, Vector3::new(350.0, 200.0, -120.0));
        // Clockwise from above: at the north point, moving east.
        assert!((r.vel_ned_mps - Vector3::new(0.0, 25.0, 0.0)).norm() < 1e-12);
        assert!((r.acc_ned_mps2.norm() - 25.0 * 25.0 / 250.0).abs() < 1e-12);
        for t in [1.0, 50.0] {
            let p = l.sample(t).pos_ned_m;
            assert!(((p[0] - 100.0).hypot(p[1] - 200.0) - 250.0).abs() < 1e-9);
        }
        let ccw = Loiter {
            speed_mps: -25.0,
            ..l
        };
        assert!(ccw.sample(0.0).vel_ned_mps[1] < 0.0);
    }

    #[test]
    fn entered_from_bearing() {
        let l = Loiter {
            center_ne_m: [0.0, 0.0],
            radius_m: 100.0,
            alt_m: 50.0,
            speed_mps: 20.0,
            phase_rad: 0.0,
        }
        .entered_from(&Vector3::new(0.0, -500.0, -40.0));
        let p = l.sample(0.0).pos_ned_m;
        assert!((p - Vector3::new(0.0, -100.0, -50.0)).norm() < 1e-9);
    }
}
