//! A complementary position filter (ours, not the paper's): the position the position loop sees
//! is the integral of the measured velocity, pulled toward the measured position at rate `k`.
//! The NDSC/DSC position loop differentiates position through its filter (`Phihat_1'`), so white
//! position noise (a GNSS fix at the control rate) reaches `u_n` amplified by `1/tau`; velocity is
//! far less noisy. With exact state it is transparent (the velocity integral is exact to
//! O(jerk dt^3) per step and the correction removes what is left).

use nalgebra::Vector3;

/// Complementary filter `p_hat' = v + k (p - p_hat)`, trapezoidal velocity integral, exact
/// discretisation of the correction.
#[derive(Clone, Copy, Debug)]
pub struct PositionFilter {
    gain_per_s: f64,
    state: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl PositionFilter {
    /// `gain_per_s = k` [1/s]; 0 passes the measured position through.
    pub fn new(gain_per_s: f64) -> Self {
        Self {
            gain_per_s,
            state: None,
        }
    }

    /// Forgets the state (the next step starts at the measured position).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One tick: measured position and velocity NED [m], [m/s], held over `dt_s` [s];
    /// returns the filtered position [m].
    pub fn step(
        &mut self,
        pos_m: &Vector3<f64>,
        vel_mps: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        if self.gain_per_s <= 0.0 {
            return *pos_m;
        }
        let p = match self.state {
            Some((p_hat, v_prev)) if dt_s > 0.0 => {
                let pred = p_hat + (v_prev + vel_mps) * (0.5 * dt_s);
                let a = -(-self.gain_per_s * dt_s).exp_m1();
                pred + (pos_m - pred) * a
            }
            _ => *pos_m,
        };
        self.state = Some((p, *vel_mps));
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_on_a_constant_acceleration_path() {
        // p = a t^2 / 2: the trapezoid integrates the linear velocity exactly.
        let a = Vector3::new(2.5, -1.0, 0.3);
        let mut f = PositionFilter::new(1.0);
        let dt = 0.004;
        for k in 0..2500 {
            let t = k as f64 * dt;
            let p = f.step(&(a * (0.5 * t * t)), &(a * t), dt);
            assert!((p - a * (0.5 * t * t)).norm() < 1e-9, "t {t}");
        }
    }

    #[test]
    fn attenuates_white_position_noise() {
        // Deterministic +-0.5 m alternating "noise" on a resting point: the filter keeps about
        // k dt / 2 of it.
        let mut f = PositionFilter::new(1.0);
        let mut worst: f64 = 0.0;
        for k in 0..5000 {
            let n = if k % 2 == 0 { 0.5 } else { -0.5 };
            let p = f.step(&Vector3::new(n, 0.0, 0.0), &Vector3::zeros(), 0.004);
            if k > 2500 {
                worst = worst.max(p.x.abs());
            }
        }
        assert!(worst < 0.01, "{worst}");
    }

    #[test]
    fn zero_gain_passes_through() {
        let mut f = PositionFilter::new(0.0);
        let p = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(f.step(&p, &Vector3::new(9.0, 9.0, 9.0), 0.004), p);
    }
}
