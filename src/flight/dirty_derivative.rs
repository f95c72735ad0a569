//! The "dirty derivative" used for the rates the cascade estimates (bank and alpha rates,
//! along-track acceleration, BSC's `d/dt (R_bd w^d)`): a first-order low-pass `x_f` of time
//! constant tau, discretised exactly like the laws' filter, whose rate `(x - x_f) / tau` is
//! taken as the filter's own increment per step (exact for sampled ramps). The filter coefficient is cached for the
//! last `dt` (an `exp` per tick and filter was a visible share of the cascade step).

use std::ops::{Add, Mul, Sub};

/// Dirty derivative with time constant `tau_s`.
#[derive(Clone, Copy, Debug)]
pub struct DirtyDerivative<T> {
    tau_s: f64,
    dt_s: f64,
    a: f64,
    state: Option<T>,
}

impl<T> DirtyDerivative<T>
where
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>,
{
    /// A derivative with time constant `tau_s > 0` [s].
    pub fn new(tau_s: f64) -> Self {
        Self {
            tau_s,
            dt_s: f64::NAN,
            a: 0.0,
            state: None,
        }
    }

    /// Takes over `other`'s last input, keeping this filter's time constant: a retuned filter
    /// continues where the old one was instead of restarting (no derivative kick).
    pub fn carry_state_from(&mut self, other: &Self) {
        self.state = other.state;
    }

    /// Forgets the state: the next step returns zero.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Feeds `x` held over `dt_s`; returns the derivative estimate (`zero` on the first step or
    /// for a non-positive `dt_s`).
    pub fn step(&mut self, x: T, dt_s: f64, zero: T) -> T {
        let Some(f) = self.state else {
            self.state = Some(x);
            return zero;
        };
        if dt_s.is_nan() || dt_s <= 0.0 {
            return zero;
        }
        if dt_s != self.dt_s {
            self.dt_s = dt_s;
            self.a = -(-dt_s / self.tau_s).exp_m1();
        }
        let err = x - f;
        self.state = Some(f + err * self.a);
        // The filter's own increment over the step, per second: exact for a sampled ramp at any
        // dt/tau (the continuous (x - x_f)/tau is biased by ~dt/(2 tau) when sampled).
        err * (self.a / dt_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_slope_is_recovered() {
        let mut d = DirtyDerivative::<f64>::new(0.05);
        let mut out = 0.0;
        for k in 0..1000 {
            out = d.step(3.0 * k as f64 * 0.004, 0.004, 0.0);
        }
        assert!((out - 3.0).abs() < 1e-9, "{out}");
    }

    #[test]
    fn first_step_and_bad_dt_give_zero() {
        let mut d = DirtyDerivative::<f64>::new(0.1);
        assert_eq!(d.step(5.0, 0.01, 0.0), 0.0);
        assert_eq!(d.step(6.0, 0.0, 0.0), 0.0);
        assert_eq!(d.step(6.0, f64::NAN, 0.0), 0.0);
    }
}
