//! Fractional powers in the laws' notation: `sig(x, a) = sign(x) |x|^a`, and the odd-integer
//! ratio `p/q` whose powers are real for negative arguments (`x^(p/q)` is an odd root).

/// `sign(x)` with `sign(0) = 0` (`f64::signum` returns 1 for +0, which would bias every law at
/// rest).
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `sig(x, a) = sign(x) |x|^a`: for `a = p/q` with p, q odd this is the real value of `x^(p/q)`
/// (e.g. `sig(-8, 1/3) = -2`). `sig(0, a) = 0` for every `a > 0`.
#[inline]
pub fn sig(x: f64, a: f64) -> f64 {
    sign(x) * x.abs().powf(a)
}

/// `|x|^a`, i.e. `x^(p/q - 1)` when `a = (p - q)/q` with `p - q` even (never negative).
/// `abs_pow(0, a) = 0` for `a > 0`.
#[inline]
pub fn abs_pow(x: f64, a: f64) -> f64 {
    x.abs().powf(a)
}

/// The exponent `p/q` of eq. (7): p, q positive odd integers with `1 < p/q < 2`
/// (validated by [`crate::control::LawParams::validate`], not here).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OddRatio {
    /// Numerator p (positive, odd).
    pub p: u32,
    /// Denominator q (positive, odd).
    pub q: u32,
}

impl OddRatio {
    /// `p/q`.
    #[inline]
    pub fn ratio(self) -> f64 {
        f64::from(self.p) / f64::from(self.q)
    }

    /// `(p - q)/q`, the exponent of `|I|` in `i_i` (eq. 8 read as `l_i'`).
    #[inline]
    pub fn excess(self) -> f64 {
        (f64::from(self.p) - f64::from(self.q)) / f64::from(self.q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_roots_of_negatives_are_real_and_negative() {
        assert_eq!(sig(-8.0, 1.0 / 3.0), -2.0);
        assert!((sig(-8.0, 5.0 / 3.0) + 32.0).abs() < 1e-12);
        assert!((abs_pow(-8.0, 2.0 / 3.0) - 4.0).abs() < 1e-12);
        assert!((sig(27.0, 5.0 / 3.0) - 243.0).abs() < 1e-9);
    }

    #[test]
    fn zero_is_zero_not_one() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sig(0.0, 5.0 / 3.0), 0.0);
        assert_eq!(abs_pow(0.0, 2.0 / 3.0), 0.0);
    }

    #[test]
    fn near_zero_behaviour() {
        // |x|^(2/3) at 1e-9 is 1e-6: small but far larger than x (the gain vanishes slowly).
        assert!((abs_pow(1e-9, 2.0 / 3.0) - 1e-6).abs() < 1e-15);
        assert!((sig(-1e-9, 5.0 / 3.0) + 1e-15).abs() < 1e-24);
    }

    #[test]
    fn ratio_and_excess() {
        let r = OddRatio { p: 5, q: 3 };
        assert!((r.ratio() - 5.0 / 3.0).abs() < 1e-15);
        assert!((r.excess() - 2.0 / 3.0).abs() < 1e-15);
    }
}
