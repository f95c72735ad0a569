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
//! with `tau = L / Va` (Beard eq. 4.15 in time-constant form). The first-order filter is
//! discretised exactly; the second-order ones with the exact transition of their double pole.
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
        let n: [f64; 3] = [
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
            StandardNormal.sample(&mut self.rng),
        ];
        // u: exact AR(1) discretisation of the first-order Gauss-Markov process.
        let tau_u = p.scale_m[0] / va;
        let a = (-h_s / tau_u).exp();
        self.u = a * self.u + p.sigma_mps[0] * (1.0 - a * a).sqrt() * n[0];
        let gv = second_order(&mut self.v, p.sigma_mps[1], p.scale_m[1] / va, h_s, n[1]);
        let gw = second_order(&mut self.w, p.sigma_mps[2], p.scale_m[2] / va, h_s, n[2]);
        [self.u, gv, gw]
    }
}

/// One step of `H(s) = sigma sqrt(tau) (1 + sqrt3 tau s) / (1 + tau s)^2` in the realisation
/// `x1' = x2`, `x2' = -x1/tau^2 - 2 x2/tau + n` (unit white noise n), output
/// `y = sigma sqrt(tau) / tau^2 (x1 + sqrt3 tau x2)`; exact state transition of the double pole,
/// noise injected as the exact-variance impulse `n_k sqrt(h)` into x2 (accurate for h << tau).
fn second_order(x: &mut [f64; 2], sigma: f64, tau: f64, h: f64, n: f64) -> f64 {
    let a = 1.0 / tau;
    let e = (-a * h).exp();
    // Transition matrix of [[0, 1], [-a^2, -2a]] over h.
    let phi11 = e * (1.0 + a * h);
    let phi12 = e * h;
    let phi21 = -e * a * a * h;
    let phi22 = e * (1.0 - a * h);
    let (x1, x2) = (x[0], x[1]);
    x[0] = phi11 * x1 + phi12 * x2;
    x[1] = phi21 * x1 + phi22 * x2 + h.sqrt() * n;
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
