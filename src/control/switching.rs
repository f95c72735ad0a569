//! Switching functions `sw(s)` for the robust term of eq. (8): the paper's `sign`, and the
//! boundary-layer variants `sat(s/phi)` and `tanh(s/phi)` (not the paper's).

use std::fmt;
use std::str::FromStr;

use super::frac::sign;

/// Which switching function the NDSC robust term uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Switching {
    /// `sign(s)`, the paper's eq. (8). Chatters at a finite rate.
    Sign,
    /// `sat(s/phi)`: linear inside the boundary layer `|s| < phi`.
    #[default]
    Sat,
    /// `tanh(s/phi)`.
    Tanh,
}

impl Switching {
    /// `sw(s)` with boundary layer `phi > 0` (ignored by `Sign`). Range `[-1, 1]`.
    #[inline]
    pub fn eval(self, s: f64, phi: f64) -> f64 {
        match self {
            Switching::Sign => sign(s),
            Switching::Sat => (s / phi).clamp(-1.0, 1.0),
            Switching::Tanh => (s / phi).tanh(),
        }
    }
}

/// Unknown switching name.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown switching `{0}`: expected sign, sat or tanh")]
pub struct UnknownSwitching(pub String);

impl FromStr for Switching {
    type Err = UnknownSwitching;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "sign" | "sgn" => Ok(Switching::Sign),
            "sat" => Ok(Switching::Sat),
            "tanh" => Ok(Switching::Tanh),
            _ => Err(UnknownSwitching(s.to_string())),
        }
    }
}

impl fmt::Display for Switching {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Switching::Sign => "sign",
            Switching::Sat => "sat",
            Switching::Tanh => "tanh",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values() {
        assert_eq!(Switching::Sign.eval(0.0, 1.0), 0.0);
        assert_eq!(Switching::Sign.eval(-1e-300, 1.0), -1.0);
        assert_eq!(Switching::Sat.eval(0.25, 0.5), 0.5);
        assert_eq!(Switching::Sat.eval(-3.0, 0.5), -1.0);
        assert!((Switching::Tanh.eval(0.5, 0.5) - 1f64.tanh()).abs() < 1e-15);
    }

    #[test]
    fn parses() {
        assert_eq!("tanh".parse::<Switching>().unwrap(), Switching::Tanh);
        assert!("bang"
            .parse::<Switching>()
            .unwrap_err()
            .to_string()
            .contains("bang"));
    }
}
