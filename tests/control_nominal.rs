//! Closed loop on the paper's nominal system, eq. (19): per NED axis `p' = v`, `v' = u` (N = 2,
//! f = 0), tracking the paper's helix `p_d = 1000 [cos 0.05t, sin 0.05t, 0.001t]` from the
//! bundled scenario's initial offset (60 m inside, 20 m behind, 25 m below), with NDSC, DSC, BSC.
//! The plant is integrated here independently of `ndscd::batch` (exact for held `u`).

use nalgebra::{SVector, Vector3};
use ndscd::control::{
    ChainInput, DerivativeEstimate, LawKind, LawParams, StrictFeedbackLaw, Switching,
};
use ndscd::guidance::{Helix, ReferenceGenerator};

const P0: [f64; 3] = [940.0, -20.0, -75.0];
const V0: [f64; 3] = [0.0, 50.0, 0.0];

struct Run {
    t: Vec<f64>,
    /// Position error per tick [m], NED.
    e: Vec<Vector3<f64>>,
    pos: Vec<Vector3<f64>>,
    s: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
    eps_rate_peak: f64,
}

impl Run {
    /// Largest |e| (3-D) over t in [t0, t1].
    fn max_err(&self, t0: f64, t1: f64) -> f64 {
        self.t
            .iter()
            .zip(&self.e)
            .filter(|(t, _)| **t >= t0 && **t <= t1)
            .map(|(_, e)| e.norm())
            .fold(0.0, f64::max)
    }
}

fn simulate(kind: LawKind, params: LawParams, dt: f64, duration: f64) -> Run {
    let helix = Helix::paper(100.0);
    let mut law = StrictFeedbackLaw::<2, 3>::new(kind, params).unwrap();
    let (mut p, mut v) = (Vector3::from(P0), Vector3::from(V0));
    let n = (duration / dt).round() as usize;
    let mut run = Run {
        t: vec![],
        e: vec![],
        pos: vec![],
        s: vec![],
        u: vec![],
        eps_rate_peak: 0.0,
    };
    for k in 0..=n {
        let t = k as f64 * dt;
        let r = helix.sample(t);
        let input = ChainInput::<2, 3> {
            x: [p, v],
            f: [SVector::zeros(); 2],
            xd: r.pos_ned_m,
            xd_dot: r.vel_ned_mps,
            xd_ddot: r.acc_ned_mps2,
            bsc_phi_dot: None,
        };
        let u = law.step(&input, dt);
        assert!(law.internals().fault.is_none());
        run.t.push(t);
        run.e.push(p - r.pos_ned_m);
        run.pos.push(p);
        run.s.push(law.internals().s);
        run.u.push(u);
        p += v * dt + u * (0.5 * dt * dt);
        v += u * dt;
    }
    run.eps_rate_peak = law.internals().eps_rate_peak;
    run
}

fn unlimited() -> LawParams {
    LawParams {
        u_max: vec![f64::INFINITY],
        ..LawParams::position_loop()
    }
}

/// Closed loop of eq. (5) on the double integrator: `e'' + (k1 + k2) e' + (1 + k1 k2) e = d`
/// for a feed-forward error `d`; its gain at the helix frequency w = 0.05 rad/s.
fn loop_gain(k1: f64, k2: f64) -> f64 {
    let w = 0.05f64;
    1.0 / ((1.0 + k1 * k2 - w * w).powi(2) + ((k1 + k2) * w).powi(2)).sqrt()
}

#[test]
fn all_three_laws_converge_on_the_helix_with_the_default_limits() {
    for kind in [LawKind::Bsc, LawKind::Dsc, LawKind::Ndsc] {
        let run = simulate(kind, LawParams::position_loop(), 0.004, 300.0);
        let start = run.max_err(0.0, 0.0);
        let late = run.max_err(200.0, 300.0);
        assert!(start > 60.0);
        // "Converge": the error falls by more than two orders of magnitude and stays there
        // (the DSC and NDSC floors are the filter bias quantified in the next tests).
        assert!(late < 0.15, "{kind}: late error {late} m");
        let umax = run.u.iter().map(|u| u.amax()).fold(0.0, f64::max);
        assert!(umax <= 4.5 + 1e-12, "{kind}: limit broken {umax}");
    }
}

#[test]
fn bsc_follows_the_linear_error_dynamics_to_the_sampling_floor() {
    // BSC with the analytic Phi_1' turns eq. (19) into e'' + (k1 + k2) e' + (1 + k1 k2) e = 0,
    // for k = (0.2, 2): roots -1.1 +- 0.4359i. Compare with the closed-form solution from
    // e(0) = (-60, -20, 25) m, e'(0) = v0 - v_d(0) = (0, 0, 1) m/s.
    let run = simulate(LawKind::Bsc, unlimited(), 0.0005, 8.0);
    let (sig, w) = (-1.1f64, 0.19f64.sqrt());
    let e0 = Vector3::new(-60.0, -20.0, 25.0);
    let de0 = Vector3::new(0.0, 0.0, 1.0);
    for (t, e) in run.t.iter().zip(&run.e).filter(|(t, _)| **t <= 8.0) {
        let an = (e0 * (w * t).cos() + (de0 - e0 * sig) * ((w * t).sin() / w)) * (sig * t).exp();
        // Sampling (u held over dt) perturbs the rates by O(dt |lambda|^2): < 0.5 % by t = 8 s.
        assert!(
            (e - an).norm() <= 0.01 * e0.norm() * (sig * t).exp() + 1e-3,
            "t={t}: {e} vs {an}"
        );
    }
    // The only steady error is sampled-data: u held over dt lags the needed x_d'' by dt/2 on
    // average, a feed-forward error (dt/2) R w^3 = (dt/2) 0.125 m/s^2 through the loop gain.
    let dt = 0.004;
    let run = simulate(LawKind::Bsc, unlimited(), dt, 60.0);
    let floor = 0.5 * dt * 1000.0 * 0.05f64.powi(3) * loop_gain(0.2, 2.0);
    let late = run.max_err(40.0, 60.0);
    assert!((late - floor).abs() < 0.1 * floor, "{late} vs {floor}");
}

#[test]
fn dsc_steady_error_matches_the_filter_derivative_bias() {
    // With Phihat' = (Phi - Phihat)/tau on a sampled input, a ramp's slope is over-estimated by
    // x/(1 - exp(-x)) - 1, x = dt/tau; on the helix Phi_1' ~ x_d'' (2.5 m/s^2) so the
    // feed-forward error is that fraction of 2.5 m/s^2, and the position error is it times the
    // closed-loop gain. (Lag, ~ w tau |x_d''|, is small at tau = 0.01..0.05.)
    let (dt, k) = (0.004, (0.2, 2.0));
    for tau in [0.01, 0.05] {
        let x: f64 = dt / tau;
        let predicted = (x / -(-x).exp_m1() - 1.0) * 2.5 * loop_gain(k.0, k.1);
        let run = simulate(
            LawKind::Dsc,
            LawParams {
                tau_s: tau,
                ..unlimited()
            },
            dt,
            300.0,
        );
        let measured = run.max_err(200.0, 300.0);
        assert!(
            (measured - predicted).abs() < 0.1 * predicted,
            "tau={tau}: {measured} vs {predicted}"
        );
    }
}

fn dsc_late_error(tau: f64, est: DerivativeEstimate) -> f64 {
    let p = LawParams {
        tau_s: tau,
        derivative: est,
        ..unlimited()
    };
    simulate(LawKind::Dsc, p, 0.004, 300.0).max_err(200.0, 300.0)
}

#[test]
fn dsc_steady_error_grows_with_tau() {
    // With the sample-consistent estimate (exact for ramps) only the lag remains and the error
    // grows with tau over the paper's whole sweep.
    let sweep = [0.01, 0.05, 0.1, 0.5, 1.0];
    let errs: Vec<f64> = sweep
        .iter()
        .map(|&t| dsc_late_error(t, DerivativeEstimate::SampleConsistent))
        .collect();
    for w in errs.windows(2) {
        assert!(w[1] > w[0], "{errs:?}");
    }
    // Lag dominated at large tau: the feed-forward error ~ w tau |x_d''|, so doubling tau from
    // 0.5 to 1 about doubles the error.
    let r = errs[4] / errs[3];
    assert!(r > 1.7 && r < 2.3, "{errs:?}");
    // With the paper's estimate it grows with tau once the lag dominates the bias ...
    let cont: Vec<f64> = [0.25, 0.5, 1.0]
        .iter()
        .map(|&t| dsc_late_error(t, DerivativeEstimate::Continuous))
        .collect();
    assert!(cont[0] < cont[1] && cont[1] < cont[2], "{cont:?}");
    // ... but at 250 Hz it is not monotone: tau = 0.01 is worse than tau = 0.1 (bias ~ dt/2tau).
    let small = dsc_late_error(0.01, DerivativeEstimate::Continuous);
    let mid = dsc_late_error(0.1, DerivativeEstimate::Continuous);
    assert!(small > 3.0 * mid, "{small} vs {mid}");
}

#[test]
fn dsc_approaches_bsc_as_tau_goes_to_zero() {
    // Max over the whole run (transient included) of |p_DSC(t) - p_BSC(t)|, same plant, same
    // start, unlimited u. With the sample-consistent estimate at a fixed rate, and with
    // the paper's estimate when dt/tau -> 0 as well (dt = tau/50 here).
    let dev = |tau: f64, dt: f64, est| {
        let b = simulate(LawKind::Bsc, unlimited(), dt, 10.0);
        let d = simulate(
            LawKind::Dsc,
            LawParams {
                tau_s: tau,
                derivative: est,
                ..unlimited()
            },
            dt,
            10.0,
        );
        b.pos
            .iter()
            .zip(&d.pos)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
    };
    // Filter lag ~ tau: each step of the sweep (/3.3) should shrink the deviation ~ 3x.
    // Sample-consistent estimate: dt = tau/50 is enough.
    let d: Vec<f64> = [0.1, 0.03, 0.01]
        .iter()
        .map(|&t| dev(t, t / 50.0, DerivativeEstimate::SampleConsistent))
        .collect();
    assert!(
        d[1] < 0.5 * d[0] && d[2] < 0.5 * d[1],
        "sample-consistent: {d:?}"
    );
    // The paper's estimate carries a bias ~ dt/(2 tau) on top: it needs dt/tau -> 0 as well.
    let c: Vec<f64> = [0.1, 0.03, 0.01]
        .iter()
        .map(|&t| dev(t, t * t / 5.0, DerivativeEstimate::Continuous))
        .collect();
    assert!(c[1] < 0.5 * c[0] && c[2] < 0.5 * c[1], "continuous: {c:?}");
    // At a fixed rate its limit is not BSC: tau = 0.01 deviates more than tau = 0.03 at 250 Hz.
    let fixed: Vec<f64> = [0.03, 0.01]
        .iter()
        .map(|&t| dev(t, 0.004, DerivativeEstimate::Continuous))
        .collect();
    assert!(fixed[1] > fixed[0], "{fixed:?}");
}

#[test]
fn ndsc_surface_enters_its_band_in_bounded_time() {
    // Outside the boundary layer |s| >= phi, eq. (10) gives d|s|/dt <= -K while |eps'| <= eta,
    // so |s| reaches phi within |s|_max / K and stays inside. Unlimited u (no saturation).
    let p = LawParams {
        switching: Switching::Sat,
        ..unlimited()
    };
    let (phi, k) = (p.phi, p.k_sw);
    let run = simulate(LawKind::Ndsc, p, 0.004, 120.0);
    let smax = run.s.iter().map(|s| s.amax()).fold(0.0, f64::max);
    let last_out = run
        .s
        .iter()
        .rposition(|s| s.amax() > phi)
        .map(|i| run.t[i])
        .unwrap_or(0.0);
    assert!(
        last_out <= smax / k + 1.0,
        "left the band at {last_out} s, bound {} s",
        smax / k
    );
    // And the paper's sign switching keeps s in a chattering band of ~ (K + eta) dt.
    let p = LawParams {
        switching: Switching::Sign,
        ..unlimited()
    };
    let run = simulate(LawKind::Ndsc, p, 0.004, 120.0);
    let late = run
        .s
        .iter()
        .zip(&run.t)
        .filter(|(_, t)| **t > 60.0)
        .map(|(s, _)| s.amax())
        .fold(0.0, f64::max);
    assert!(late < 2.0 * (1.0 + 0.5) * 0.004, "{late}");
}

#[test]
fn ndsc_with_sign_tracks_to_millimetres() {
    let p = LawParams {
        switching: Switching::Sign,
        ..LawParams::position_loop()
    };
    let run = simulate(LawKind::Ndsc, p, 0.004, 300.0);
    let late = run.max_err(250.0, 300.0);
    assert!(late < 0.01, "{late}");
}

#[test]
fn ndsc_breaks_assumption_1_at_engage() {
    // NDSC's weak spot: i_1 = -gamma (p/q) |I_1|^((p-q)/q) z_1 jumps from 0 when I_1 leaves
    // 0, so Phi_1 jumps on the first integration step: eps_1' ~ |i_1(dt)| / dt >> eta.
    // Predicted first-step jump on the north axis: gamma (p/q) |z dt|^((p-q)/q) |z|, z = 60 m.
    let p = unlimited();
    let (g, a, e) = (p.gamma, p.ratio().ratio(), p.ratio().excess());
    let dt = 0.004;
    let jump = g * a * (60.0f64 * dt).powf(e) * 60.0;
    // eps' = Phi' - Phihat': the jump over dt, less the filter's response jump/tau.
    let predicted = jump * (1.0 / dt - 1.0 / p.tau_s);
    let run = simulate(LawKind::Ndsc, p.clone(), dt, 1.0);
    assert!(run.eps_rate_peak > 100.0 * p.eta);
    assert!(
        (run.eps_rate_peak - predicted).abs() < 0.02 * predicted,
        "{} vs {predicted}",
        run.eps_rate_peak
    );
}
