//! Behaviour of the law's shell: non-finite input, reset, output limits and anti-windup,
//! N = 1, and no heap allocation in `step` (checked with a counting global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{SVector, Vector3};
use ndscd::control::{ChainInput, LawFault, LawKind, LawParams, StrictFeedbackLaw, Switching};

struct Counting;
thread_local! {
    // Per thread: the other tests of this binary run in parallel.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static A: Counting = Counting;

fn input(x1: Vector3<f64>, x2: Vector3<f64>) -> ChainInput<2, 3> {
    ChainInput {
        x: [x1, x2],
        f: [SVector::zeros(); 2],
        xd: Vector3::zeros(),
        xd_dot: Vector3::zeros(),
        xd_ddot: Vector3::zeros(),
        bsc_phi_dot: None,
    }
}

#[test]
fn step_does_not_allocate() {
    for kind in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
        let mut law = StrictFeedbackLaw::<2, 3>::new(kind, LawParams::default()).unwrap();
        let inp = input(Vector3::new(3.0, -2.0, 1.0), Vector3::new(0.1, 0.2, 0.3));
        law.step(&inp, 0.004);
        let before = ALLOCS.with(Cell::get);
        for _ in 0..1000 {
            std::hint::black_box(law.step(std::hint::black_box(&inp), 0.004));
        }
        assert_eq!(ALLOCS.with(Cell::get), before, "{kind} allocated in step");
    }
}

#[test]
fn non_finite_input_holds_the_last_good_output_and_flags_a_fault() {
    for kind in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
        let mut law = StrictFeedbackLaw::<2, 3>::new(kind, LawParams::default()).unwrap();
        // A twin that sees only the good steps: after the faults, `law` must continue exactly
        // as it does (filters, integrals and the previous Phi untouched by the faulty steps).
        let mut twin = law.clone();
        let good = input(Vector3::new(3.0, -2.0, 1.0), Vector3::zeros());
        let later = input(Vector3::new(2.5, -1.5, 0.5), Vector3::new(0.1, 0.0, -0.1));
        let mut u = law.step(&good, 0.004);
        u = law.step(&good, 0.004).zip_map(&u, |a, _| a);
        twin.step(&good, 0.004);
        twin.step(&good, 0.004);
        let snapshot = *law.internals();
        for bad in [
            input(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()),
            input(Vector3::zeros(), Vector3::new(0.0, f64::INFINITY, 0.0)),
            ChainInput {
                xd_dot: Vector3::new(f64::NAN, 0.0, 0.0),
                ..good
            },
        ] {
            assert_eq!(law.step(&bad, 0.004), u, "{kind}");
            assert_eq!(law.internals().fault, Some(LawFault::NonFiniteInput));
        }
        assert_eq!(law.step(&good, f64::NAN), u);
        assert_eq!(law.step(&good, 0.0), u);
        assert_eq!(law.internals().fault_count, 5);
        // States untouched by the faulty steps: the next good step continues as if none came.
        assert_eq!(law.internals().integral, snapshot.integral);
        for inp in [good, later, later] {
            assert_eq!(law.step(&inp, 0.004), twin.step(&inp, 0.004), "{kind}");
            assert_eq!(law.internals().fault, None);
            assert_eq!(
                law.internals().eps_rate,
                twin.internals().eps_rate,
                "{kind}"
            );
            assert_eq!(
                law.internals().integral,
                twin.internals().integral,
                "{kind}"
            );
        }
    }
}

#[test]
fn a_callers_band_is_a_limit_the_anti_windup_sees() {
    // step_within: u = clamp(clamp(u, -u_max, u_max), lo, hi). A band inside the box clips and
    // freezes that component's integrals; a band outside the box wins (it is applied last);
    // an empty or NaN band leaves u_max alone; the other components integrate.
    let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Ndsc, LawParams::default()).unwrap();
    let inf = f64::INFINITY;
    // 2 m behind on north, 3 m off on down: both ask for a command of a few m/s^2 after a
    // few ticks; the band holds down at [0.1, 0.2].
    let inp = input(Vector3::new(-2.0, 0.0, 3.0), Vector3::zeros());
    let (lo, hi) = (Vector3::new(-inf, -inf, 0.1), Vector3::new(inf, inf, 0.2));
    let mut prev = law.internals().integral;
    for k in 0..20 {
        let u = law.step_within(&inp, 0.004, &lo, &hi);
        let inn = *law.internals();
        assert!((0.1..=0.2).contains(&u.z), "tick {k}: {u}");
        if u.z != inn.u_unlimited.z {
            assert!(inn.saturated[2]);
            for (before, now) in prev.iter().zip(&inn.integral) {
                assert_eq!(before[2], now[2], "tick {k}");
            }
        }
        prev = inn.integral;
    }
    assert!(law.internals().saturated[2], "the band never clipped");
    assert!(prev[0][0] != 0.0, "north must integrate");
    // A band beyond the box: the band's bound, as the guard after the law gave.
    let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Dsc, LawParams::default()).unwrap();
    let far = input(Vector3::new(0.0, 0.0, 500.0), Vector3::zeros());
    let u = law.step_within(
        &far,
        0.004,
        &Vector3::new(-inf, -inf, 1e3),
        &Vector3::new(inf, inf, 2e3),
    );
    assert_eq!(u.z, 1e3);
    // Empty and NaN bands: u_max alone, as step.
    let mut plain = StrictFeedbackLaw::<2, 3>::new(LawKind::Dsc, LawParams::default()).unwrap();
    let want = plain.step(&far, 0.004);
    for (lo, hi) in [(1.0, -1.0), (f64::NAN, 1.0)] {
        let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Dsc, LawParams::default()).unwrap();
        let got = law.step_within(&far, 0.004, &Vector3::repeat(lo), &Vector3::repeat(hi));
        assert_eq!(got, want);
    }
}

#[test]
fn output_is_limited_elementwise_and_integrals_freeze_while_saturated() {
    let p = LawParams {
        u_max: vec![1.0, 2.0, 0.5],
        ..LawParams::default()
    };
    let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Ndsc, p).unwrap();
    // Large north error saturates north only; the east axis is left small.
    let inp = input(Vector3::new(-500.0, 0.01, 0.0), Vector3::zeros());
    for _ in 0..200 {
        let u = law.step(&inp, 0.004);
        assert!(u[0].abs() <= 1.0 && u[1].abs() <= 2.0 && u[2].abs() <= 0.5);
    }
    let int = law.internals();
    assert!(int.saturated[0] && !int.saturated[1]);
    assert_eq!(int.u[0], 1.0);
    // North integral frozen after the first step saturated; east keeps integrating.
    assert!(
        int.integral[0][0].abs() <= 500.0 * 0.004 + 1e-12,
        "{}",
        int.integral[0][0]
    );
    assert!(
        (int.integral[0][1] - 200.0 * 0.01 * 0.004).abs() < 1e-6,
        "{}",
        int.integral[0][1]
    );
}

#[test]
fn integrals_are_clamped_to_their_bound() {
    let p = LawParams {
        integral_limit: 0.5,
        u_max: vec![f64::INFINITY],
        ..LawParams::default()
    };
    let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Ndsc, p).unwrap();
    let inp = input(Vector3::new(10.0, -10.0, 0.0), Vector3::zeros());
    for _ in 0..100 {
        law.step(&inp, 0.01);
        for i in law.internals().integral {
            assert!(i.amax() <= 0.5);
        }
    }
    assert_eq!(law.internals().integral[0][0], 0.5);
    assert_eq!(law.internals().integral[0][1], -0.5);
}

#[test]
fn reset_re_engages() {
    let mut law = StrictFeedbackLaw::<2, 3>::new(LawKind::Ndsc, LawParams::default()).unwrap();
    let inp = input(Vector3::new(3.0, -2.0, 1.0), Vector3::zeros());
    let mut fresh = law.clone();
    let first = fresh.step(&inp, 0.004);
    for _ in 0..50 {
        law.step(&inp, 0.004);
    }
    assert!(law.internals().integral[0].norm() > 0.0);
    law.reset();
    assert_eq!(law.step(&inp, 0.004), first);
    assert_eq!(law.internals(), fresh.internals());
}

fn n1_input(x: f64) -> ChainInput<1, 1> {
    ChainInput {
        x: [SVector::from([x])],
        f: [SVector::zeros()],
        xd: SVector::from([2.0]),
        xd_dot: SVector::zeros(),
        xd_ddot: SVector::zeros(),
        bsc_phi_dot: None,
    }
}

#[test]
fn first_order_chain_n1() {
    // N = 1: x' = u tracking x_d = 2 (constant). BSC: u = -k1 z1 (eq. 5 with z_0 = 0).
    let p = LawParams {
        k: vec![2.0],
        u_max: vec![f64::INFINITY],
        ..LawParams::default()
    };
    for kind in [LawKind::Bsc, LawKind::Dsc] {
        let mut law = StrictFeedbackLaw::<1, 1>::new(kind, p.clone()).unwrap();
        let (mut x, dt) = (0.0, 0.001);
        for _ in 0..20_000 {
            x += law.step(&n1_input(x), dt)[0] * dt;
        }
        assert!((x - 2.0).abs() < 1e-9, "{kind}: {x}");
    }
    let mut law = StrictFeedbackLaw::<1, 1>::new(LawKind::Bsc, p).unwrap();
    let inp = ChainInput::<1, 1> {
        x: [SVector::from([1.0])],
        f: [SVector::from([0.5])],
        xd: SVector::zeros(),
        xd_dot: SVector::from([0.25]),
        xd_ddot: SVector::zeros(),
        bsc_phi_dot: None,
    };
    assert_eq!(law.step(&inp, 0.01)[0], -2.0 * 1.0 + 0.25 - 0.5);
}

#[test]
fn ndsc_on_its_surface_converges_polynomially_not_in_finite_time() {
    // NDSC's first weak spot (docs/CONTROL_LAWS.md). N = 1: once s = z + gamma sig(I, a) = 0,
    // I' = z = -gamma sig(I, a) with a = p/q > 1, solved by
    // I(t) = (I0^(1-a) + (a-1) gamma t)^(-1/(a-1)): algebraic decay, never zero in finite time.
    let p = LawParams {
        k: vec![1.0],
        u_max: vec![f64::INFINITY],
        switching: Switching::Sat,
        phi: 0.01,
        ..LawParams::default()
    };
    let (g, a) = (p.gamma, p.ratio().ratio());
    let mut law = StrictFeedbackLaw::<1, 1>::new(LawKind::Ndsc, p).unwrap();
    let (mut x, dt) = (0.0, 0.001);
    let at = |law: &mut StrictFeedbackLaw<1, 1>, x: &mut f64, until: usize| {
        for _ in 0..until {
            *x += law.step(&n1_input(*x), dt)[0] * dt;
        }
        (
            law.internals().integral[0][0],
            law.internals().z[0][0],
            law.internals().s[0],
        )
    };
    let (i10, _, s10) = at(&mut law, &mut x, 10_000);
    assert!(s10.abs() < 1e-3, "on the surface: {s10}");
    let (i40, z40, _) = at(&mut law, &mut x, 30_000);
    let predicted =
        (i10.abs().powf(1.0 - a) + (a - 1.0) * g * 30.0).powf(-1.0 / (a - 1.0)) * i10.signum();
    assert!(
        (i40 - predicted).abs() < 0.02 * predicted.abs(),
        "{i40} vs {predicted}"
    );
    // z = -gamma sig(I, a) on the surface: still far from zero after 40 s.
    assert!((z40 + g * i40.signum() * i40.abs().powf(a)).abs() < 1e-3);
    assert!(z40.abs() > 5e-3, "{z40}");
}

#[test]
fn eq8_by_hand_for_one_step() {
    // NDSC, N = 2, one axis, after one step with known I: compare with eqs. (7)-(8) by hand.
    let p = LawParams {
        gamma: 0.5,
        p: 5,
        q: 3,
        k_sw: 1.0,
        eta: 0.5,
        switching: Switching::Tanh,
        phi: 2.0,
        u_max: vec![f64::INFINITY],
        ..LawParams::default()
    };
    let mut law = StrictFeedbackLaw::<2, 1>::new(LawKind::Ndsc, p).unwrap();
    let dt = 0.1;
    let mk = |x1: f64, x2: f64| ChainInput::<2, 1> {
        x: [SVector::from([x1]), SVector::from([x2])],
        f: [SVector::from([0.1]), SVector::from([-0.2])],
        xd: SVector::from([0.0]),
        xd_dot: SVector::from([0.3]),
        xd_ddot: SVector::zeros(),
        bsc_phi_dot: None,
    };
    law.step(&mk(-8.0, 1.0), dt);
    // After step 1: I_1 = -8 dt = -0.8, I_2 = z_2 dt with z_2 = 1 - Phi_1, Phi_1 = 0 - 0.1 + 0.3.
    let i1 = -0.8f64;
    let i2 = (1.0 - 0.2) * dt;
    assert!((law.internals().integral[0][0] - i1).abs() < 1e-12);
    assert!((law.internals().integral[1][0] - i2).abs() < 1e-12);
    let phihat1 = law.internals().phi[0][0]; // Phihat_1 after step 1 (initialised to Phi_1(0)) ...
    let a = 5.0f64 / 3.0;
    let (x1, x2) = (-6.0f64, 0.5);
    let z1 = x1;
    let ii1 = -0.5 * a * i1.abs().powf(2.0 / 3.0) * z1;
    let phi1 = ii1 - 0.1 + 0.3;
    let phihat1_dot = (phi1 - phihat1) / 0.05; // tau of the defaults
    let z2 = x2 - phi1;
    let s = z2 + 0.5 * i2.signum() * i2.abs().powf(a);
    let ii2 = -0.5 * a * i2.abs().powf(2.0 / 3.0) * z2;
    let u = ii2 + 0.2 + phihat1_dot - 1.5 * (s / 2.0).tanh();
    let got = law.step(&mk(x1, x2), dt)[0];
    assert!((got - u).abs() < 1e-12, "{got} vs {u}");
    assert!((law.internals().s[0] - s).abs() < 1e-12);
    assert!((law.internals().z[1][0] - z2).abs() < 1e-12);
}
