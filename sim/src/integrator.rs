//! Classical fourth-order Runge-Kutta step (global error O(h^4)).
use crate::rigid_body::StateVec;

/// One RK4 step of size `h` [s] of `x' = f(x)`.
#[inline]
pub fn rk4<F: FnMut(&StateVec) -> StateVec>(x: &StateVec, h: f64, mut f: F) -> StateVec {
    let add = |a: &StateVec, k: &StateVec, s: f64| -> StateVec {
        let mut out = *a;
        for i in 0..13 {
            out[i] += s * k[i];
        }
        out
    };
    let k1 = f(x);
    let k2 = f(&add(x, &k1, 0.5 * h));
    let k3 = f(&add(x, &k2, 0.5 * h));
    let k4 = f(&add(x, &k3, h));
    let mut out = *x;
    for i in 0..13 {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

/// Where in the step an RK4 stage evaluates the derivative: `k1` at the start, `k2` and `k3`
/// at the middle, `k4` at the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// t (k1).
    Start,
    /// t + h/2 (k2, k3).
    Middle,
    /// t + h (k4).
    End,
}

/// As [`rk4`], for `x' = f(t, x)` whose explicit time dependence is known at the three stage
/// times ([`Stage`]): an input that moves during the step (the actuators) enters each stage
/// at its own time, so the step keeps RK4's order in it instead of holding it (first order).
#[inline]
pub fn rk4_staged<F: FnMut(Stage, &StateVec) -> StateVec>(
    x: &StateVec,
    h: f64,
    mut f: F,
) -> StateVec {
    let add = |a: &StateVec, k: &StateVec, s: f64| -> StateVec {
        let mut out = *a;
        for i in 0..13 {
            out[i] += s * k[i];
        }
        out
    };
    let k1 = f(Stage::Start, x);
    let k2 = f(Stage::Middle, &add(x, &k1, 0.5 * h));
    let k3 = f(Stage::Middle, &add(x, &k2, 0.5 * h));
    let k4 = f(Stage::End, &add(x, &k3, h));
    let mut out = *x;
    for i in 0..13 {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}
