//! Nonsingular dynamic surface control, eqs. (7)-(8), read as docs/CONTROL_LAWS.md does:
//! `l_i = -gamma sig(I_i, p/q)` with `I_i = integral z_i dt`, and
//! `i_i = l_i' = -gamma (p/q) |I_i|^((p-q)/q) z_i` (bounded: the exponent is positive).

use nalgebra::SVector;

use super::frac::{abs_pow, sig, OddRatio};
use super::switching::Switching;

/// `(i_i, l_i)` with one power per element: `|I|^(p/q) = |I| |I|^((p-q)/q)`, so
/// `i_i = -gamma (p/q) |I|^((p-q)/q) z` and `l_i = -gamma sign(I) |I| |I|^((p-q)/q)`.
#[inline]
pub fn i_and_l<const D: usize>(
    gamma: f64,
    ratio: OddRatio,
    integral: &SVector<f64, D>,
    z: &SVector<f64, D>,
) -> (SVector<f64, D>, SVector<f64, D>) {
    let (a, e) = (ratio.ratio(), ratio.excess());
    let mut i = SVector::<f64, D>::zeros();
    let mut l = SVector::<f64, D>::zeros();
    for c in 0..D {
        let m = abs_pow(integral[c], e);
        i[c] = -gamma * a * m * z[c];
        l[c] = -gamma * integral[c] * m; // sign(I)|I| = I
    }
    (i, l)
}

/// `l_i = -gamma sig(I_i, p/q)` (defined after eq. 7).
#[inline]
pub fn l_term<const D: usize>(
    gamma: f64,
    ratio: OddRatio,
    integral: &SVector<f64, D>,
) -> SVector<f64, D> {
    let a = ratio.ratio();
    integral.map(|i| -gamma * sig(i, a))
}

/// The nonsingular hypersurface, eq. (7): `s = z_N + gamma sig(I_N, p/q)`.
#[inline]
pub fn hypersurface<const D: usize>(
    gamma: f64,
    ratio: OddRatio,
    z_n: &SVector<f64, D>,
    integral_n: &SVector<f64, D>,
) -> SVector<f64, D> {
    z_n - l_term(gamma, ratio, integral_n)
}

/// Virtual control of eq. (8): `Phi_1 = i_1 - f_1 + x_d'`, `Phi_i = i_i - f_i + Phihat_{i-1}'`.
#[inline]
pub fn virtual_control<const D: usize>(
    i: &SVector<f64, D>,
    f: &SVector<f64, D>,
    upstream_dot: &SVector<f64, D>,
) -> SVector<f64, D> {
    i - f + upstream_dot
}

/// Robust part of the control of eq. (8): `-(K + eta) sw(s)`, elementwise.
#[inline]
pub fn robust_term<const D: usize>(
    k_sw: f64,
    eta: f64,
    switching: Switching,
    phi: f64,
    s: &SVector<f64, D>,
) -> SVector<f64, D> {
    s.map(|s| -(k_sw + eta) * switching.eval(s, phi))
}

/// The control of eq. (8): `u = i_N - f_N + Phihat_{N-1}' - (K + eta) sw(s)`.
#[inline]
pub fn control<const D: usize>(
    i_n: &SVector<f64, D>,
    f_n: &SVector<f64, D>,
    upstream_dot: &SVector<f64, D>,
    robust: &SVector<f64, D>,
) -> SVector<f64, D> {
    virtual_control(i_n, f_n, upstream_dot) + robust
}
