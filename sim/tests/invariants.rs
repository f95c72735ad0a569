//! Invariants of the rigid body and the integrator: torque-free tumbling conserves angular
//! momentum (inertial frame) and rotational energy, free fall matches g, the quaternion stays
//! unit, RK4's global error shrinks as h^4.
use nalgebra::{Matrix3, Vector3};
use ndsc_sim::integrator::rk4;
use ndsc_sim::rigid_body::{self, Inertia, StateVec};

/// The Aerosonde's inertia (Beard & McLain), with its product of inertia, so the tumbling is
/// not about principal axes.
fn inertia() -> Inertia {
    let j = Matrix3::new(0.8244, 0.0, -0.1204, 0.0, 1.135, 0.0, -0.1204, 0.0, 1.759);
    Inertia {
        mass_kg: 11.0,
        j,
        j_inv: j.try_inverse().unwrap(),
    }
}

fn tumble(x0: &StateVec, h: f64, t_end: f64) -> StateVec {
    let i = inertia();
    let n = (t_end / h).round() as usize;
    let mut x = *x0;
    for _ in 0..n {
        x = rk4(&x, h, |x| {
            rigid_body::derivative(
                x,
                &rigid_body::rotation_nb(x),
                &Vector3::zeros(),
                &Vector3::zeros(),
                &i,
            )
        });
        rigid_body::normalize_quaternion(&mut x);
    }
    x
}

fn x0() -> StateVec {
    // Spin mostly about the intermediate axis plus perturbations: a tumbling, non-trivial motion.
    [
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.3, 2.0, -0.4,
    ]
}

fn momentum_energy(x: &StateVec) -> (Vector3<f64>, f64) {
    let i = inertia();
    let w = Vector3::new(x[10], x[11], x[12]);
    let h_b = i.j * w;
    (rigid_body::rotation_nb(x) * h_b, 0.5 * w.dot(&h_b))
}

#[test]
fn torque_free_tumbling_conserves_momentum_and_energy() {
    let x = x0();
    let (h0, e0) = momentum_energy(&x);
    let x1 = tumble(&x, 1e-3, 20.0);
    let (h1, e1) = momentum_energy(&x1);
    // The body rates really moved (tumbling), while H in NED and the energy did not.
    let w0 = Vector3::new(x[10], x[11], x[12]);
    let w1 = Vector3::new(x1[10], x1[11], x1[12]);
    assert!((w1 - w0).norm() > 0.1, "no tumbling: {w0} -> {w1}");
    assert!((h1 - h0).norm() / h0.norm() < 1e-9, "H: {h0} -> {h1}");
    assert!((e1 - e0).abs() / e0 < 1e-9, "E: {e0} -> {e1}");
}

#[test]
fn quaternion_stays_unit_without_renormalisation_drift() {
    // Renormalisation is applied every step; check what it corrects is tiny (RK4 alone keeps
    // the norm to O(h^4)), and that the stored quaternion is unit to rounding.
    let i = inertia();
    let mut x = x0();
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        x = rk4(&x, 1e-3, |x| {
            rigid_body::derivative(
                x,
                &rigid_body::rotation_nb(x),
                &Vector3::zeros(),
                &Vector3::zeros(),
                &i,
            )
        });
        let n = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
        worst = worst.max((n - 1.0).abs());
        rigid_body::normalize_quaternion(&mut x);
        let n = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
        assert!((n - 1.0).abs() < 1e-15);
    }
    assert!(worst < 1e-12, "per-step norm error {worst}");
}

#[test]
fn free_fall_matches_g() {
    // Gravity only, arbitrary attitude and body rates zero: the NED velocity grows at g and
    // the drop is g t^2 / 2 (RK4 integrates these polynomials exactly).
    let i = inertia();
    let g = ndsc_geo::G0_MPS2;
    let q = nalgebra::UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2);
    let body = ndsc_sim::RigidBodyState {
        pos_ned_m: Vector3::new(0.0, 0.0, -1000.0),
        vel_body_mps: Vector3::zeros(),
        q_nb: q,
        omega_body_radps: Vector3::zeros(),
    };
    let mut x = rigid_body::pack(&body);
    let h = 1e-3;
    for _ in 0..3000 {
        x = rk4(&x, h, |x| {
            let r = rigid_body::rotation_nb(x);
            let f = rigid_body::gravity_body(&r, i.mass_kg, g);
            rigid_body::derivative(x, &r, &f, &Vector3::zeros(), &i)
        });
    }
    let s = rigid_body::unpack(&x);
    let t: f64 = 3.0;
    let v = s.vel_ned_mps();
    assert!((v.z - g * t).abs() < 1e-9, "{v}");
    assert!(v.x.abs() < 1e-9 && v.y.abs() < 1e-9, "{v}");
    assert!(
        (s.pos_ned_m.z - (-1000.0 + 0.5 * g * t * t)).abs() < 1e-8,
        "{}",
        s.pos_ned_m
    );
}

#[test]
fn rk4_error_shrinks_as_h4() {
    let x = x0();
    let t = 2.0;
    let reference = tumble(&x, 1e-4, t);
    let err = |h: f64| {
        let y = tumble(&x, h, t);
        (10..13)
            .map(|i| (y[i] - reference[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (e1, e2, e3) = (err(0.02), err(0.01), err(0.005));
    println!("RK4 rate error after 2 s: h = 20 ms {e1:.3e}, 10 ms {e2:.3e}, 5 ms {e3:.3e}; ratios {:.2} {:.2}", e1 / e2, e2 / e3);
    for (a, b) in [(e1, e2), (e2, e3)] {
        let ratio = a / b;
        assert!(
            (12.0..20.0).contains(&ratio),
            "error ratio {ratio} (errors {e1:.3e} {e2:.3e} {e3:.3e})"
        );
    }
}
