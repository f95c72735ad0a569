//! Helpers of the control laws: fractional powers, switching functions and the first-order
//! filter, checked against independently known values and by property tests.

use nalgebra::Vector1;
use ndscd::control::filter::{DerivativeEstimate, FirstOrderFilter};
use ndscd::control::frac::{abs_pow, sig, sign, OddRatio};
use ndscd::control::Switching;
use proptest::prelude::*;

#[test]
fn odd_roots_of_negative_numbers() {
    // Real odd roots: (-27)^(1/3) = -3, (-32)^(3/5) = -8, (-8)^(5/3) = -32.
    assert!((sig(-27.0, 1.0 / 3.0) + 3.0).abs() < 1e-12);
    assert!((sig(-32.0, 3.0 / 5.0) + 8.0).abs() < 1e-12);
    assert!((sig(-8.0, 5.0 / 3.0) + 32.0).abs() < 1e-12);
    // x^(p/q - 1) with p - q even is |x|^((p-q)/q): (-8)^(2/3) = 4, positive.
    let r = OddRatio { p: 5, q: 3 };
    assert!((abs_pow(-8.0, r.excess()) - 4.0).abs() < 1e-12);
}

#[test]
fn exponents_at_and_near_zero() {
    let r = OddRatio { p: 9, q: 7 };
    assert_eq!(sig(0.0, r.ratio()), 0.0);
    assert_eq!(abs_pow(0.0, r.excess()), 0.0);
    assert_eq!(sign(0.0), 0.0);
    // Near zero |x|^(2/7) decays far slower than x: at 1e-14 it is 1e-4.
    assert!((abs_pow(1e-14, r.excess()) - 1e-4).abs() < 1e-16);
    assert!((sig(-1e-14, r.ratio()) + 1e-18).abs() < 1e-30);
    // The derivative of sig(I, p/q), (p/q)|I|^((p-q)/q), is continuous through 0 ...
    let d = |x: f64| r.ratio() * abs_pow(x, r.excess());
    assert!(d(1e-12) < 1e-3 && d(-1e-12) < 1e-3);
    // ... while its own derivative ~ |I|^((p-2q)/q) blows up there (NDSC's weak spot):
    let dd = |x: f64| r.ratio() * r.excess() * abs_pow(x, r.excess() - 1.0);
    assert!(dd(1e-12) > 1e6);
}

#[test]
fn filter_exact_and_stable_for_dt_far_above_two_tau() {
    for (tau, dt) in [(0.01, 0.025), (0.01, 0.1), (0.001, 0.02)] {
        let mut f = FirstOrderFilter::<1>::new(tau);
        f.step(&Vector1::new(0.0), dt, DerivativeEstimate::Continuous);
        for n in 1..50 {
            let out = f.step(&Vector1::new(2.0), dt, DerivativeEstimate::Continuous);
            let want = 2.0 * (1.0 - (-((n - 1) as f64) * dt / tau).exp());
            assert!(
                (out.phihat[0] - want).abs() < 1e-12,
                "tau={tau} dt={dt} n={n}"
            );
            assert!(out.phihat[0] <= 2.0 && out.phihat[0] >= 0.0);
        }
    }
}

proptest! {
    #[test]
    fn sig_is_odd_and_inverts(x in -1e6f64..1e6, pq in prop::sample::select(vec![(5u32, 3u32), (7, 5), (9, 7), (11, 7), (13, 9)])) {
        let r = OddRatio { p: pq.0, q: pq.1 };
        let a = r.ratio();
        prop_assert_eq!(sig(-x, a), -sig(x, a));
        let y = sig(x, a);
        prop_assert!((sig(y, 1.0 / a) - x).abs() <= 1e-9 * x.abs().max(1.0));
        prop_assert!(abs_pow(x, r.excess()) >= 0.0);
        // d/dx sig(x, a) = a |x|^(a-1): check by central difference away from 0.
        if x.abs() > 1e-2 {
            let h = 1e-6 * x.abs();
            let num = (sig(x + h, a) - sig(x - h, a)) / (2.0 * h);
            let ana = a * abs_pow(x, r.excess());
            prop_assert!((num - ana).abs() <= 1e-5 * ana.abs().max(1.0));
        }
    }

    #[test]
    fn switching_is_odd_bounded_and_monotone(s in -100f64..100.0, ds in 0f64..10.0, phi in 1e-3f64..10.0) {
        for sw in [Switching::Sign, Switching::Sat, Switching::Tanh] {
            let v = sw.eval(s, phi);
            prop_assert!((-1.0..=1.0).contains(&v));
            prop_assert_eq!(sw.eval(-s, phi), -v);
            prop_assert!(sw.eval(s + ds, phi) >= v);
        }
    }

    #[test]
    fn filter_output_stays_in_the_input_hull(tau in 1e-4f64..2.0, dt in 1e-4f64..0.5, xs in prop::collection::vec(-50f64..50.0, 1..60)) {
        // Exact discretisation is a convex combination for every dt/tau: no overshoot, no
        // divergence (forward Euler leaves the hull as soon as dt > tau).
        let mut f = FirstOrderFilter::<1>::new(tau);
        let (lo, hi) = xs.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        for x in &xs {
            f.step(&Vector1::new(*x), dt, DerivativeEstimate::Continuous);
            prop_assert!(f.state()[0] >= lo - 1e-9 && f.state()[0] <= hi + 1e-9);
        }
    }
}
