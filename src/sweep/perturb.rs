//! Monte Carlo draws: the simulated airframe's mass, inertia and aerodynamic coefficients and a
//! steady wind. The cascade keeps the file's (nominal) airframe: the model mismatch a robustness
//! test needs (the controller's `f_2`, thrust and lift models differ from the truth).

use ndsc_sim::Airframe;

use super::config::MonteCarlo;

/// SplitMix64 (Steele, Lea & Flood 2014, "Fast splittable pseudorandom number generators"):
/// enough for reproducible uniform draws without a dependency.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [1 - r, 1 + r).
    pub fn factor(&mut self, r: f64) -> f64 {
        1.0 + r * (2.0 * self.uniform() - 1.0)
    }
}

/// Number of aerodynamic constants scaled: every field of `AeroCoefficients` except
/// `alpha0_rad` and `m_stall` (they place the stall rather than scale a force), and the
/// geometry's Oswald factor (the induced-drag constant of the polar).
pub const N_AERO: usize = 30;

/// One draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Perturbation {
    /// Mass factor.
    pub mass: f64,
    /// J_x, J_y, J_z factors.
    pub inertia: [f64; 3],
    /// Aerodynamic coefficient factors, in the order of [`apply`](Self::apply).
    pub aero: [f64; N_AERO],
    /// Steady wind NED [m/s] (horizontal).
    pub wind_ned_mps: [f64; 3],
}

impl Perturbation {
    /// Draw `sample` of `mc` (the same for every controller and grid cell).
    pub fn draw(mc: &MonteCarlo, sample: u32) -> Self {
        let mut rng = SplitMix64::new(
            mc.seed
                .wrapping_mul(0x1_0000_0001)
                .wrapping_add(sample as u64),
        );
        let mass = rng.factor(mc.mass);
        let inertia = [
            rng.factor(mc.inertia),
            rng.factor(mc.inertia),
            rng.factor(mc.inertia),
        ];
        let mut aero = [1.0; N_AERO];
        for a in aero.iter_mut() {
            *a = rng.factor(mc.aero);
        }
        let speed = mc.wind_max_mps * rng.uniform();
        let dir = 2.0 * std::f64::consts::PI * rng.uniform();
        let mut wind_ned_mps = [speed * dir.cos(), speed * dir.sin(), 0.0];
        if mc.crosswind_max_mps > 0.0 {
            // Drawn after everything else, so the draws above stay those of a file without it.
            let cross = mc.crosswind_max_mps * (2.0 * rng.uniform() - 1.0);
            let course = mc.crosswind_course_deg.to_radians();
            // Unit vector to the course's right: (-sin, cos) in (north, east).
            wind_ned_mps[0] += -cross * course.sin();
            wind_ned_mps[1] += cross * course.cos();
        }
        Self {
            mass,
            inertia,
            aero,
            wind_ned_mps,
        }
    }

    /// Smallest and largest aerodynamic factor.
    pub fn aero_range(&self) -> (f64, f64) {
        self.aero
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            })
    }

    /// The simulated airframe: `nominal` with the factors applied.
    pub fn apply(&self, nominal: &Airframe) -> Airframe {
        let mut a = nominal.clone();
        a.mass.mass_kg *= self.mass;
        a.mass.jx_kgm2 *= self.inertia[0];
        a.mass.jy_kgm2 *= self.inertia[1];
        a.mass.jz_kgm2 *= self.inertia[2];
        a.mass.jxz_kgm2 *= (self.inertia[0] * self.inertia[2]).sqrt();
        let c = &mut a.aero;
        let fields: [&mut f64; N_AERO] = [
            &mut c.c_l_0,
            &mut c.c_l_alpha,
            &mut c.c_l_q,
            &mut c.c_l_delta_e,
            &mut c.c_d_p,
            &mut c.c_d_q,
            &mut c.c_d_delta_e,
            &mut c.c_m_0,
            &mut c.c_m_alpha,
            &mut c.c_m_q,
            &mut c.c_m_delta_e,
            &mut c.c_y_0,
            &mut c.c_y_beta,
            &mut c.c_y_p,
            &mut c.c_y_r,
            &mut c.c_y_delta_a,
            &mut c.c_y_delta_r,
            &mut c.c_ell_0,
            &mut c.c_ell_beta,
            &mut c.c_ell_p,
            &mut c.c_ell_r,
            &mut c.c_ell_delta_a,
            &mut c.c_ell_delta_r,
            &mut c.c_n_0,
            &mut c.c_n_beta,
            &mut c.c_n_p,
            &mut c.c_n_r,
            &mut c.c_n_delta_a,
            &mut c.c_n_delta_r,
            &mut a.geometry.e_oswald,
        ];
        for (f, k) in fields.into_iter().zip(self.aero) {
            *f *= k;
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mc() -> MonteCarlo {
        MonteCarlo {
            samples: 100,
            seed: 7,
            mass: 0.2,
            inertia: 0.2,
            aero: 0.2,
            wind_max_mps: 10.0,
            crosswind_max_mps: 0.0,
            crosswind_course_deg: 0.0,
        }
    }

    #[test]
    fn a_crosswind_is_at_right_angles_to_the_course_and_leaves_the_other_draws() {
        let plain = mc();
        let mut cross = mc();
        cross.wind_max_mps = 0.0;
        cross.crosswind_max_mps = 8.0;
        cross.crosswind_course_deg = 90.0; // a runway heading east: the crosswind is north/south
        let mut both_sides = (false, false);
        for i in 0..200 {
            let p = Perturbation::draw(&cross, i);
            let q = Perturbation::draw(&plain, i);
            assert_eq!((p.mass, p.inertia, p.aero), (q.mass, q.inertia, q.aero));
            assert!(p.wind_ned_mps[1].abs() < 1e-12, "{:?}", p.wind_ned_mps);
            assert!(p.wind_ned_mps[0].abs() <= 8.0);
            both_sides.0 |= p.wind_ned_mps[0] > 4.0;
            both_sides.1 |= p.wind_ned_mps[0] < -4.0;
        }
        assert!(
            both_sides.0 && both_sides.1,
            "from both sides, up to the bound"
        );
    }

    #[test]
    fn draws_are_reproducible_bounded_and_cover_the_range() {
        let mc = mc();
        let a = Perturbation::draw(&mc, 3);
        assert_eq!(a, Perturbation::draw(&mc, 3));
        assert_ne!(a, Perturbation::draw(&mc, 4));
        let mut lo: f64 = 2.0;
        let mut hi: f64 = 0.0;
        for i in 0..200 {
            let p = Perturbation::draw(&mc, i);
            for f in std::iter::once(p.mass).chain(p.inertia).chain(p.aero) {
                assert!((0.8..1.2).contains(&f), "{f}");
                lo = lo.min(f);
                hi = hi.max(f);
            }
            let w = (p.wind_ned_mps[0].powi(2) + p.wind_ned_mps[1].powi(2)).sqrt();
            assert!(w <= 10.0 && p.wind_ned_mps[2] == 0.0);
        }
        assert!(lo < 0.81 && hi > 1.19, "{lo} {hi}");
        // Mean of U(0,1) over 1e5 draws (sigma of the mean 0.0009).
        let mut r = SplitMix64::new(1);
        let m: f64 = (0..100_000).map(|_| r.uniform()).sum::<f64>() / 100_000.0;
        assert!((m - 0.5).abs() < 0.005, "{m}");
    }

    #[test]
    fn splitmix64_matches_the_published_test_vector() {
        // Rosetta Code "Pseudo-random numbers/Splitmix64", seed 1234567.
        let mut r = SplitMix64::new(1_234_567);
        assert_eq!(r.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(r.next_u64(), 3_203_168_211_198_807_973);
        assert_eq!(r.next_u64(), 9_817_491_932_198_370_423);
    }

    #[test]
    fn apply_scales_the_simulated_airframe_only() {
        let nominal =
            Airframe::parse(include_str!("../../configs/airframes/cessna182.toml")).unwrap();
        let mut p = Perturbation::draw(&mc(), 0);
        p.mass = 1.2;
        p.aero = [0.9; N_AERO];
        let a = p.apply(&nominal);
        assert!((a.mass.mass_kg - 1.2 * nominal.mass.mass_kg).abs() < 1e-9);
        assert!((a.aero.c_l_alpha - 0.9 * nominal.aero.c_l_alpha).abs() < 1e-12);
        assert!((a.aero.c_n_delta_r - 0.9 * nominal.aero.c_n_delta_r).abs() < 1e-12);
        assert_eq!(a.aero.alpha0_rad, nominal.aero.alpha0_rad);
        assert_eq!(a.gravity_mps2, nominal.gravity_mps2);
    }
}
