//! `NominalAirframe` on the bundled Cessna 182: the model services the cascade inverts agree with
//! the airframe file's numbers, and the whole cascade stays safe at low dynamic pressure.

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use ndsc_sim::Airframe;
use ndscd::airframe_model::NominalAirframe;
use ndscd::flight::{AircraftModel, Cascade, CascadeConfig, VehicleState};
use ndscd::guidance::Reference;

fn c182() -> (Airframe, NominalAirframe) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let af = Airframe::load(&root.join("configs/airframes/cessna182.toml")).unwrap();
    let n = NominalAirframe::new(af.clone(), &CascadeConfig::default().limits);
    (af, n)
}

fn state(airspeed: f64, alpha: f64) -> VehicleState {
    VehicleState {
        pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
        vel_ned_mps: Vector3::new(airspeed * alpha.cos(), 0.0, airspeed * alpha.sin()),
        q_nb: UnitQuaternion::identity(),
        omega_body_radps: Vector3::zeros(),
        airspeed_mps: airspeed,
        alpha_rad: alpha,
        beta_rad: 0.0,
        air_density_kgpm3: 1.2,
    }
}

#[test]
fn effectiveness_is_the_files_control_derivatives_times_qbar() {
    let (af, n) = c182();
    let s = state(50.0, 0.04);
    let qbar = 0.5 * 1.2 * 50.0 * 50.0;
    let (sw, b, c) = (af.geometry.s_m2, af.geometry.b_m, af.geometry.c_m);
    let bm = n.moment_model(&s, 0.5).b;
    let a = &af.aero;
    let want = [
        (0, 0, qbar * sw * b * a.c_ell_delta_a),
        (0, 2, qbar * sw * b * a.c_ell_delta_r),
        (1, 1, qbar * sw * c * a.c_m_delta_e),
        (2, 0, qbar * sw * b * a.c_n_delta_a),
        (2, 2, qbar * sw * b * a.c_n_delta_r),
    ];
    for (i, j, v) in want {
        assert!(
            (bm[(i, j)] - v).abs() < 1e-9 * v.abs(),
            "B[{i},{j}] = {} vs {v}",
            bm[(i, j)]
        );
    }
}

#[test]
fn inverses_round_trip() {
    let (_, n) = c182();
    for thr in [0.1, 0.37, 0.8] {
        let t = n.thrust_n(thr, 50.0, 1.2);
        assert!(
            (n.throttle_for_thrust(t, 50.0, 1.2) - thr).abs() < 1e-6,
            "{thr}"
        );
    }
    assert_eq!(n.throttle_for_thrust(-100.0, 50.0, 1.2), 0.0);
    assert_eq!(n.throttle_for_thrust(1e7, 50.0, 1.2), 1.0);
    for alpha in [-0.05, 0.0, 0.04, 0.12, 0.2] {
        let cl = n.lift_coefficient(alpha);
        // |C_L error| < 1e-9 (the solver's stop) is < 1e-9 / C_L_alpha in alpha.
        assert!(
            (n.alpha_for_lift_coefficient(cl) - alpha).abs() < 1e-9,
            "{alpha}"
        );
    }
}

#[test]
fn cascade_is_safe_at_low_dynamic_pressure() {
    // What the allocation's model says, not what the final clamp guarantees (the command is
    // `sanitized()`, so its range alone cannot fail): the deflections the allocation solves,
    // `(B^T B + lambda^2 I) delta = B^T tau` with `B` proportional to qbar, are finite; at qbar
    // = 0 (V = 0) `B = 0` and the deflections are exactly zero, not NaN turned into zero by
    // the clamp; at every speed each deflection is inside its travel and the command is that
    // deflection over its travel with PX4's signs (roll +aileron, pitch -elevator, yaw
    // -rudder), so a NaN or an out-of-travel surface hidden by sanitized() fails here.
    let (af, n) = c182();
    let act = &af.actuators;
    let mut c = Cascade::new(&CascadeConfig::default(), n).unwrap();
    let r = Reference {
        pos_ned_m: Vector3::new(50.0, 0.0, -120.0),
        vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
        ..Reference::default()
    };
    for v in [0.0, 0.05, 1.0, 5.0, 15.0] {
        for k in 0..50 {
            let (cmd, inn) = c.step(&state(v, 0.1), &r, 0.004);
            assert!(!inn.held, "V = {v}");
            let sf = inn.surfaces;
            let travel = [
                (sf.aileron_rad, act.aileron_max_rad, cmd.roll, 1.0),
                (sf.elevator_rad, act.elevator_max_rad, cmd.pitch, -1.0),
                (sf.rudder_rad, act.rudder_max_rad, cmd.yaw, -1.0),
            ];
            for (i, (d, max, ch, sign)) in travel.into_iter().enumerate() {
                assert!(
                    d.is_finite() && d.abs() <= max + 1e-12,
                    "V = {v} tick {k} surface {i}: {d}"
                );
                assert!(
                    (ch - sign * d / max).abs() < 1e-12,
                    "V = {v} tick {k} channel {i}: {ch} vs {d}"
                );
                if v == 0.0 {
                    assert_eq!(d, 0.0, "qbar = 0: B = 0 must give zero deflection");
                }
            }
        }
    }
}
