//! The controller-facing model services agree with the physics and invert each other.
use std::path::PathBuf;

use nalgebra::Vector3;
use ndsc_sim::model::{self, ControlEffectiveness};
use ndsc_sim::{ActuatorCommand, Airframe, SurfaceDeflections};

fn airframe(name: &str) -> Airframe {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../configs/airframes/{name}.toml"));
    Airframe::load(&p).unwrap()
}

#[test]
fn control_effectiveness_reproduces_the_moments() {
    for (name, v) in [
        ("aerosonde", Vector3::new(24.0, 1.0, 2.0)),
        ("cessna182", Vector3::new(49.0, -2.0, 3.0)),
    ] {
        let af = airframe(name);
        let w = Vector3::new(0.1, -0.05, 0.2);
        let ce: ControlEffectiveness = model::control_effectiveness(&af, 1.2, &v, &w, 0.6);
        let s = SurfaceDeflections {
            aileron_rad: 0.05,
            elevator_rad: -0.08,
            rudder_rad: 0.03,
        };
        let (_, m) = model::forces_moments(&af, 1.2, &v, &w, &s, 0.6);
        let d = Vector3::new(s.aileron_rad, s.elevator_rad, s.rudder_rad);
        let pred = ce.m0_nm + ce.b * d;
        assert!(
            (pred - m).norm() < 1e-9 * m.norm().max(1.0),
            "{name}: {pred} vs {m}"
        );
        // Allocation: the surfaces for the moment m are s again.
        let back = ce.surfaces_for_moment(&m).unwrap();
        assert!((back.aileron_rad - s.aileron_rad).abs() < 1e-9);
        assert!((back.elevator_rad - s.elevator_rad).abs() < 1e-9);
        assert!((back.rudder_rad - s.rudder_rad).abs() < 1e-9);
    }
}

#[test]
fn throttle_for_thrust_inverts_thrust() {
    for (name, va) in [("aerosonde", 25.0), ("cessna182", 50.0)] {
        let af = airframe(name);
        for dt in [0.2, 0.5, 0.9] {
            let t = model::thrust_n(&af, 1.1, va, dt);
            let back = model::throttle_for_thrust(&af, 1.1, va, t);
            assert!((back - dt).abs() < 1e-9, "{name}: {dt} -> {t} N -> {back}");
        }
        assert_eq!(model::throttle_for_thrust(&af, 1.1, va, 1e9), 1.0);
        // Below the thrust minimum: the throttle of the minimum (0 unless the propeller
        // windmills at low voltage).
        let low = model::throttle_for_thrust(&af, 1.1, va, -1e9);
        assert!(model::thrust_n(&af, 1.1, va, low) <= model::thrust_n(&af, 1.1, va, 0.0));
        assert_eq!(model::throttle_for_thrust(&af, 1.1, va, f64::NAN), 0.0);
    }
}

#[test]
fn cessna_thrust_stays_positive_beyond_55_mps() {
    let af = airframe("cessna182");
    for va in [0.0, 20.0, 50.0, 55.0, 70.0, 80.0] {
        assert!(model::thrust_n(&af, 1.2, va, 1.0) > 1000.0, "va {va}");
    }
    // Static thrust: momentum theory with the figure of merit, (FM P)^(2/3) (2 rho A)^(1/3).
    // At the ISA sea-level density the Gagg-Ferrar lapse is exactly 1.
    let rho0 = ndsc_sim::atmosphere::RHO0_KGPM3;
    let area = std::f64::consts::PI * 2.08f64 * 2.08 / 4.0;
    let ts = (0.7f64 * 171_511.0).powf(2.0 / 3.0) * (2.0 * rho0 * area).cbrt();
    assert!((model::thrust_n(&af, rho0, 0.0, 1.0) - ts).abs() < 1e-9 * ts);
    assert!((model::thrust_n(&af, rho0, 5.0, 1.0) - ts).abs() < 1e-9 * ts);
    // Power-limited regime: T V = eta P.
    let t = model::thrust_n(&af, rho0, 60.0, 1.0);
    assert!((t * 60.0 - 0.7 * 171_511.0).abs() < 1e-6 * t * 60.0, "{t}");
}

#[test]
fn lift_curve_and_its_inverse() {
    for name in ["aerosonde", "cessna182"] {
        let af = airframe(name);
        for cl in [0.2, 0.4, 0.6] {
            let a = model::alpha_for_cl(&af, cl);
            assert!((model::cl(&af, a) - cl).abs() < 1e-4, "{name}: {cl}");
        }
        // Past alpha_0 the flat-plate model takes over: less lift than the linear curve.
        let a = model::alpha_stall_rad(&af) + 0.15;
        assert!(model::cl(&af, a) < af.aero.c_l_0 + af.aero.c_l_alpha * a - 0.3);
    }
}

#[test]
fn command_mapping_signs_and_round_trip() {
    let af = airframe("cessna182");
    // PX4: pitch + = nose up -> Beard elevator negative (trailing edge up).
    let s = model::surfaces_from_command(
        &af,
        &ActuatorCommand {
            roll: 0.5,
            pitch: 1.0,
            yaw: 0.25,
            throttle: 0.3,
            brake: 0.0,
        },
    );
    assert!((s.elevator_rad + af.actuators.elevator_max_rad).abs() < 1e-15);
    assert!((s.aileron_rad - 0.5 * af.actuators.aileron_max_rad).abs() < 1e-15);
    assert!((s.rudder_rad + 0.25 * af.actuators.rudder_max_rad).abs() < 1e-15);
    let c = model::command_from_surfaces(&af, &s, 0.3);
    assert!(
        (c.roll - 0.5).abs() < 1e-12
            && (c.pitch - 1.0).abs() < 1e-12
            && (c.yaw - 0.25).abs() < 1e-12
            && c.throttle == 0.3
    );
    // Moment signs: roll + -> right wing down (Mx > 0), pitch + -> nose up (My > 0),
    // yaw + -> nose right (Mz > 0).
    let v = Vector3::new(50.0, 0.0, 0.0);
    let ce = model::control_effectiveness(&af, 1.2, &v, &Vector3::zeros(), 0.0);
    for (cmd, axis) in [
        (
            ActuatorCommand {
                roll: 1.0,
                ..Default::default()
            },
            0,
        ),
        (
            ActuatorCommand {
                pitch: 1.0,
                ..Default::default()
            },
            1,
        ),
        (
            ActuatorCommand {
                yaw: 1.0,
                ..Default::default()
            },
            2,
        ),
    ] {
        let s = model::surfaces_from_command(&af, &cmd);
        let m = ce.b * Vector3::new(s.aileron_rad, s.elevator_rad, s.rudder_rad);
        assert!(m[axis] > 0.0, "axis {axis}: {m}");
    }
    // Out-of-travel surfaces saturate the command.
    let c = model::command_from_surfaces(
        &af,
        &SurfaceDeflections {
            aileron_rad: 5.0,
            elevator_rad: 0.0,
            rudder_rad: 0.0,
        },
        2.0,
    );
    assert_eq!((c.roll, c.throttle), (1.0, 1.0));
}
