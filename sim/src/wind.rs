//! Wind: a steady part in NED plus Dryden turbulence (MIL-F-8785C, section 3.7, low altitude),
//! the gust along body axes as Beard & McLain apply it (section 4.4).
//!
//! Low-altitude model (h < 1000 ft, h in ft, W20 = wind speed at 20 ft):
//! `sigma_w = 0.1 W20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`,
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`; W20 = 15 kt (light), 30 kt
//! (moderate). Above 1000 ft this model holds the 1000-ft values (the spec's medium/high
//! altitude table is not implemented) and below 10 ft it holds the 10-ft ones.
//!
//! Forming filters driven by unit-intensity white noise (variance exactly sigma^2):
//! `H_u = sigma_u sqrt(2 tau_u) / (1 + tau_u s)`,
//! `H_v = sigma_v sqrt(tau_v) (1 + sqrt(3) tau_v s) / (1 + tau_v s)^2`, same for w,
//! with `tau = L / Va` (Beard eq. 4.15 in time-constant form). Every filter is discretised
//! exactly over the step (transition and noise covariance, Van Loan's integral in closed
//! form), so the gust's variance is sigma^2 at any step: the first-order one as an AR(1), the
//! second-order ones with the transition of their double pole and the Cholesky factor of the
//! step's noise covariance (two unit normals each).
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::scenario::Turbulence;

const FT_M: f64 = 0.3048;
const KT_MPS: f64 = 1852.0 / 3600.0;

/// Dryden intensities and scales at one altitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrydenParams {
    /// sigma_u, sigma_v, sigma_w [m/s].
    pub sigma_mps: [f64; 3],
    /// L_u, L_v, L_w [m].
    pub scale_m: [f64; 3],
    /// The level's wind speed at 20 ft, W20 [m/s] (15 kt light, 30 kt moderate).
    pub w20_mps: f64,
}

/// MIL-F-8785C low-altitude intensities and scale lengths at altitude `alt_m` [m];
/// `None` for no turbulence.
pub fn dryden_params(turb: Turbulence, alt_m: f64) -> Option<DrydenParams> {
    let w20_kt = match turb {
        Turbulence::None => return None,
        Turbulence::Light => 15.0,
        Turbulence::Moderate => 30.0,
    };
    let h_ft = (alt_m / FT_M).clamp(10.0, 1000.0);
    let sigma_w = 0.1 * w20_kt * KT_MPS;
    let k = 0.177 + 0.000823 * h_ft;
    let sigma_uv = sigma_w / k.powf(0.4);
    let l_uv = h_ft / k.powf(1.2) * FT_M;
    let l_w = h_ft * FT_M;
    Some(DrydenParams {
        sigma_mps: [sigma_uv, sigma_uv, sigma_w],
        scale_m: [l_uv, l_uv, l_w],
        w20_mps: w20_kt * KT_MPS,
    })
}

/// Dryden gust generator, seeded and reproducible.
#[derive(Clone, Debug)]
pub struct Dryden {
    turb: Turbulence,
    rng: StdRng,
    /// u gust state [m/s].
    u: f64,
    /// (x1, x2) states of the v and w filters.
    v: [f64; 2],
    w: [f64; 2],
}

impl Dryden {
    /// A generator for intensity `turb` seeded with `seed`; starts from zero gust.
    pub fn new(turb: Turbulence, seed: u64) -> Self {
        Self {
            turb,
            rng: StdRng::seed_from_u64(seed),
            u: 0.0,
            v: [0.0; 2],
            w: [0.0; 2],
        }
    }

    /// Advances by `h_s` [s] at altitude `alt_m` and airspeed `va_mps` and returns the gust
    /// [u, v, w] along body axes [m/s].
    pub fn step(&mut self, h_s: f64, alt_m: f64, va_mps: f64) -> [f64; 3] {
        let Some(p) = dryden_params(self.turb, alt_m) else {
            return [0.0; 3];
        };
        // Taylor's frozen field passes the aircraft at its airspeed; a slow or parked aircraft
        // still sees the field carried past it by the wind the turbulence level belongs to,
        // so the filters' speed is held at W20 or above. Below that the time form (tau = L/Va,
        // Va including the gust) fed its own gust back: its output gain sigma sqrt(tau)/tau^2
        // grows as Va^1.5 while the states keep the old tau's variance, and on a parked Cessna
        // (Va 1-5 m/s) it ran away to a 1369 m/s airspeed. In flight (Va > W20) nothing changes.
        let va = va_mps.max(p.w20_mps);
        let mut n = [0.0f64; 5];
        for x in &mut n {
            *x = StandardNormal.sample(&mut self.rng);
        }
        // u: exact AR(1) discretisation of the first-order Gauss-Markov process.
        let tau_u = p.scale_m[0] / va;
        let a = (-h_s / tau_u).exp();
        self.u = a * self.u + p.sigma_mps[0] * (1.0 - a * a).sqrt() * n[0];
        let gv = second_order(
            &mut self.v,
            p.sigma_mps[1],
            p.scale_m[1] / va,
            h_s,
            [n[1], n[2]],
        );
        let gw = second_order(
            &mut self.w,
            p.sigma_mps[2],
            p.scale_m[2] / va,
            h_s,
            [n[3], n[4]],
        );
        [self.u, gv, gw]
    }
}

/// `I_n = integral_0^h s^n e^(-b s) ds` for n = 0, 1, 2: a series for small `b h` (the
/// closed forms cancel there), the closed forms otherwise.
fn exp_moments(b: f64, h: f64) -> [f64; 3] {
    let x = b * h;
    if x < 0.5 {
        // sum_k (-b)^k h^(k+n+1) / (k! (k+n+1)); 30 terms: the next is below 0.5^30/30!.
        let mut out = [0.0; 3];
        for (n, o) in out.iter_mut().enumerate() {
            let mut term = h.powi(n as i32 + 1); // (-b)^k h^(k+n+1) / k!
            for k in 0..30 {
                *o += term / (k + n + 1) as f64;
                term *= -x / (k + 1) as f64;
            }
        }
        out
    } else {
        let e = (-x).exp();
        [
            (1.0 - e) / b,
            (1.0 - e * (1.0 + x)) / (b * b),
            (2.0 - e * (2.0 + 2.0 * x + x * x)) / (b * b * b),
        ]
    }
}

/// One step of `H(s) = sigma sqrt(tau) (1 + sqrt3 tau s) / (1 + tau s)^2` in the realisation
/// `x1' = x2`, `x2' = -x1/tau^2 - 2 x2/tau + n` (unit white noise n), output
/// `y = sigma sqrt(tau) / tau^2 (x1 + sqrt3 tau x2)`: the exact transition of the double pole
/// and the exact noise of the step, `L [n1, n2]` with `L L^T = Q = integral_0^h Phi(s) B B^T
/// Phi(s)^T ds`, `B = [0, 1]^T`, so that the discrete process has the continuous one's
/// covariance at the sample times whatever `h / tau`.
fn second_order(x: &mut [f64; 2], sigma: f64, tau: f64, h: f64, n: [f64; 2]) -> f64 {
    let a = 1.0 / tau;
    let e = (-a * h).exp();
    // Transition matrix of [[0, 1], [-a^2, -2a]] over h.
    let phi11 = e * (1.0 + a * h);
    let phi12 = e * h;
    let phi21 = -e * a * a * h;
    let phi22 = e * (1.0 - a * h);
    // Phi(s) B = e^(-a s) [s, 1 - a s]: Q from the moments of e^(-2 a s).
    let [i0, i1, i2] = exp_moments(2.0 * a, h);
    let q11 = i2;
    let q12 = i1 - a * i2;
    let q22 = i0 - 2.0 * a * i1 + a * a * i2;
    let l11 = q11.sqrt();
    let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
    let l22 = (q22 - l21 * l21).max(0.0).sqrt();
    let (x1, x2) = (x[0], x[1]);
    x[0] = phi11 * x1 + phi12 * x2 + l11 * n[0];
    x[1] = phi21 * x1 + phi22 * x2 + l21 * n[0] + l22 * n[1];
    sigma * tau.sqrt() * a * a * (x[0] + 3f64.sqrt() * tau * x[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_intensities_at_1000_ft() {
        // At 1000 ft: k = 1.0, so sigma_u = sigma_w and L_u = L_w = 1000 ft.
        let p = dryden_params(Turbulence::Moderate, 1000.0 * FT_M).unwrap();
        let sigma_w = 3.0 * KT_MPS;
        for s in p.sigma_mps {
            assert!((s - sigma_w).abs() < 1e-12);
        }
        assert!((p.scale_m[0] - 304.8).abs() < 1e-9);
        assert!(dryden_params(Turbulence::None, 100.0).is_none());
    }

    /// Stationary output variance of [`second_order`]'s discrete process, by iterating
    /// `P = Phi P Phi^T + Q` (no random numbers): the transition and Q are read back from the
    /// function's response to unit states and its noise inputs.
    fn discrete_output_variance(tau: f64, h: f64) -> f64 {
        let resp = |x0: [f64; 2], n: [f64; 2]| {
            let mut x = x0;
            second_order(&mut x, 1.0, tau, h, n);
            x
        };
        let (c1, c2) = (resp([1.0, 0.0], [0.0; 2]), resp([0.0, 1.0], [0.0; 2]));
        let phi = [[c1[0], c2[0]], [c1[1], c2[1]]];
        let (l1, l2) = (resp([0.0; 2], [1.0, 0.0]), resp([0.0; 2], [0.0, 1.0]));
        let q = [
            [l1[0] * l1[0] + l2[0] * l2[0], l1[0] * l1[1] + l2[0] * l2[1]],
            [l1[1] * l1[0] + l2[1] * l2[0], l1[1] * l1[1] + l2[1] * l2[1]],
        ];
        let mut p = [[0.0f64; 2]; 2];
        for _ in 0..(200.0 * tau / h) as usize + 1000 {
            let mut next = q;
            for i in 0..2 {
                for j in 0..2 {
                    for k in 0..2 {
                        for l in 0..2 {
                            next[i][j] += phi[i][k] * p[k][l] * phi[j][l];
                        }
                    }
                }
            }
            p = next;
        }
        let c = [1.0, 3f64.sqrt() * tau];
        let a = 1.0 / tau;
        let mut v = 0.0;
        for i in 0..2 {
            for j in 0..2 {
                v += c[i] * p[i][j] * c[j];
            }
        }
        tau * a.powi(4) * v
    }

    #[test]
    fn second_order_filters_have_the_spec_variance_at_any_step() {
        // Continuous: Var x1 = 1/(4 a^3), Var x2 = 1/(4 a), so Var y = sigma^2 exactly. The
        // noise injected as an impulse sqrt(h) n (the earlier discretisation) gives 1.103
        // sigma^2 at tau = 0.06 s (L_w = 3 m at 50 m/s) and h = 4 ms, 1.025 at 1 ms.
        for tau in [0.06, 0.12, 0.5, 4.0, 40.0] {
            for h in [1e-4, 1e-3, 4e-3, 0.02, 0.1] {
                let v = discrete_output_variance(tau, h);
                assert!((v - 1.0).abs() < 1e-6, "tau {tau} s, h {h} s: {v}");
            }
        }
    }

    #[test]
    fn exp_moments_series_and_closed_forms_agree_at_the_switch() {
        let b = 2.0;
        let (lo, hi) = (exp_moments(b, 0.25 - 1e-12), exp_moments(b, 0.25 + 1e-12));
        for n in 0..3 {
            assert!((lo[n] - hi[n]).abs() < 1e-9 * hi[n], "{n}: {lo:?} {hi:?}");
        }
        // I_0 .. I_2 at b = 0 are h, h^2/2, h^3/3.
        let z = exp_moments(0.0, 0.3);
        assert!((z[0] - 0.3).abs() < 1e-15 && (z[1] - 0.045).abs() < 1e-15);
        assert!((z[2] - 0.009).abs() < 1e-15);
    }

    #[test]
    fn a_parked_aircraft_fed_its_own_gust_as_airspeed_stays_bounded() {
        // The loop of the simulator at rest: the airspeed the filters get is the gust itself.
        for turb in [Turbulence::Light, Turbulence::Moderate] {
            let p = dryden_params(turb, 1.4).unwrap();
            let mut d = Dryden::new(turb, 7);
            let mut g = [0.0f64; 3];
            let mut peak: f64 = 0.0;
            for _ in 0..600_000 {
                let va = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                g = d.step(1e-3, 1.4, va);
                peak = peak.max(g.iter().fold(0.0f64, |m, x| m.max(x.abs())));
            }
            // A Gaussian process of 600 s with correlation times of seconds: |gust| beyond
            // 6 sigma has a negligible chance; a runaway goes far past it.
            let bound = 6.0 * p.sigma_mps[0].max(p.sigma_mps[2]);
            assert!(peak < bound, "{turb:?}: peak {peak} m/s, bound {bound} m/s");
        }
    }
}
