//! Tests of both mappings.

mod basic {
    use super::super::*;
    use crate::flight::model::test_model::{TestModel, CL0};
    use crate::flight::state::VehicleState;
    use nalgebra::{UnitQuaternion, Vector3};
    use ndsc_geo::G0_MPS2;

    fn state_with(v: Vector3<f64>, q_nb: UnitQuaternion<f64>) -> VehicleState {
        VehicleState {
            pos_ned_m: Vector3::zeros(),
            vel_ned_mps: v,
            q_nb,
            omega_body_radps: Vector3::zeros(),
            airspeed_mps: v.norm(),
            alpha_rad: 0.0,
            beta_rad: 0.0,
            air_density_kgpm3: 1.225,
        }
    }

    /// A state flying along `v` with the body aligned to the velocity (alpha = beta = 0).
    fn aligned(v: Vector3<f64>) -> VehicleState {
        let (q, _) = paper_frame(&v, 0.0);
        state_with(v, q)
    }

    #[test]
    fn paper_frame_satisfies_eq20() {
        for v in [
            Vector3::new(30.0, 40.0, 0.0),
            Vector3::new(-10.0, 5.0, -3.0),
            Vector3::new(0.0, -50.0, 2.0),
            Vector3::new(-49.0, 0.1, 0.0),
            Vector3::new(1.0, 0.0, -50.0),
        ] {
            let (q, deg) = paper_frame(&v, 0.0);
            assert!(!deg);
            let vd = q.inverse_transform_vector(&v); // R_n^d v^n
            assert!(
                (vd - Vector3::new(v.norm(), 0.0, 0.0)).norm() < 1e-9,
                "{v} -> {vd}"
            );
            // eq. (21)'s angle: theta = acos(v_hat_x).
            let theta = (v.x / v.norm()).acos();
            assert!((q.angle() - theta).abs() < 1e-9);
        }
    }

    #[test]
    fn paper_zero_speed_falls_back_to_heading() {
        let (q, deg) = paper_frame(&Vector3::zeros(), 0.7);
        assert!(deg);
        assert!((heading_of(&q) - 0.7).abs() < 1e-12);
        let w = paper_rate(&q, 0.0, &Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(w, Vector3::zeros());
        // Through the mapping: finite, flagged, no rates.
        let s = state_with(
            Vector3::zeros(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
        );
        let mut m = Mapping::new(MappingKind::Paper, 0.1);
        let sp = m.map(&TestModel, &s, &Vector3::new(1.0, 2.0, 3.0), 0.004);
        assert!(sp.degenerate && sp.omega_d_radps == Vector3::zeros());
        assert!(sp.q_nd.coords.iter().all(|x| x.is_finite()) && sp.thrust_n.is_finite());
        let mut c = Mapping::new(MappingKind::Coordinated, 0.1);
        let sp = c.map(&TestModel, &s, &Vector3::new(1.0, 2.0, 3.0), 0.004);
        assert!(sp.degenerate && sp.q_nd.coords.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn paper_velocity_along_plus_x_is_identity() {
        let (q, deg) = paper_frame(&Vector3::new(50.0, 0.0, 0.0), 1.0);
        assert!(deg);
        assert!(q.angle() < 1e-15);
        // Nearly parallel: continuous, finite, and eq. (20) still holds.
        let v = Vector3::new(50.0, 1e-10, -1e-10);
        let (q, _) = paper_frame(&v, 0.0);
        assert!(q.angle() < 1e-9);
        assert!((q.inverse_transform_vector(&v) - Vector3::new(v.norm(), 0.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn paper_velocity_along_minus_x_turns_about_down() {
        let v = Vector3::new(-50.0, 0.0, 0.0);
        let (q, deg) = paper_frame(&v, 0.0);
        assert!(deg);
        // eq. (20) holds, and the frame stays upright (its z axis is NED down).
        assert!((q.inverse_transform_vector(&v) - Vector3::new(50.0, 0.0, 0.0)).norm() < 1e-9);
        assert!((q * Vector3::z() - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn paper_rate_signs_eq24() {
        // Flying north, accelerating east (right) and down: yaw right, pitch down.
        let (q, _) = paper_frame(&Vector3::new(50.0, 0.0, 0.0), 0.0);
        let w = paper_rate(&q, 50.0, &Vector3::new(0.0, 2.5, 1.0));
        assert!(
            (w - Vector3::new(0.0, -1.0 / 50.0, 2.5 / 50.0)).norm() < 1e-12,
            "{w}"
        );
        // Flying east, centripetal acceleration toward the north (left): yaw left.
        let (q, _) = paper_frame(&Vector3::new(0.0, 50.0, 0.0), 0.0);
        let w = paper_rate(&q, 50.0, &Vector3::new(2.5, 0.0, 0.0));
        assert!((w.z + 2.5 / 50.0).abs() < 1e-12, "{w}");
    }

    /// u_n that asks for exactly the lift C_L(0) qbar S straight up (alpha = 0, bank = 0), plus
    /// an along-track part and a vertical-plane normal part.
    fn zero_alpha_zero_bank_command(s: &VehicleState, along_mps2: f64) -> Vector3<f64> {
        let m = TestModel;
        let x = s.vel_ned_mps.normalize();
        let lift = CL0 * s.dynamic_pressure_pa() * m.wing_area_m2();
        // Normal specific force: lift / m along the level frame's -z.
        let y_l = Vector3::z().cross(&x).normalize();
        let z_l = x.cross(&y_l);
        let f = x * along_mps2 - z_l * (lift / m.mass_kg());
        f + Vector3::new(0.0, 0.0, G0_MPS2)
    }

    #[test]
    fn coordinated_reduces_to_paper_at_zero_alpha_and_bank() {
        // Level flight on any heading, and climbing/diving in the north-down plane: there the
        // paper's shortest-rotation frame is the level frame, so both mappings must agree.
        for v in [
            Vector3::new(50.0, 0.0, 0.0),
            Vector3::new(30.0, 40.0, 0.0),
            Vector3::new(-35.0, -35.0, 0.0),
            Vector3::new(0.0, 50.0, 0.0),
            Vector3::new(49.0, 0.0, -8.0),
            Vector3::new(45.0, 0.0, 12.0),
        ] {
            let s = aligned(v);
            let u_n = zero_alpha_zero_bank_command(&s, 0.7);
            let mut paper = Mapping::new(MappingKind::Paper, 0.1);
            let mut coord = Mapping::new(MappingKind::Coordinated, 0.1);
            let p = paper.map(&TestModel, &s, &u_n, 0.004);
            let c = coord.map(&TestModel, &s, &u_n, 0.004);
            assert!(
                c.alpha_rad.abs() < 1e-9 && c.bank_rad.abs() < 1e-9,
                "{v}: {c:?}"
            );
            assert!(
                p.q_nd.angle_to(&c.q_nd) < 1e-9,
                "{v}: {:?} vs {:?}",
                p.q_nd,
                c.q_nd
            );
            assert!(
                (p.omega_d_radps - c.omega_d_radps).norm() < 1e-9,
                "{v}: {} vs {}",
                p.omega_d_radps,
                c.omega_d_radps
            );
            assert!((p.specific_force_along_mps2 - c.specific_force_along_mps2).abs() < 1e-12);
            assert!(
                (p.thrust_n - c.thrust_n).abs() < 1e-6,
                "{} vs {}",
                p.thrust_n,
                c.thrust_n
            );
        }
    }

    #[test]
    fn coordinated_banks_into_the_turn_and_pitches_up_for_lift() {
        // Flying north at 50 m/s, asked 2.5 m/s^2 to the east (right) in level flight.
        let s = aligned(Vector3::new(50.0, 0.0, 0.0));
        let mut c = Mapping::new(MappingKind::Coordinated, 0.1);
        let sp = c.map(&TestModel, &s, &Vector3::new(0.0, 2.5, 0.0), 0.004);
        let expected_bank = (2.5 / G0_MPS2).atan();
        assert!(
            (sp.bank_rad - expected_bank).abs() < 1e-9,
            "{}",
            sp.bank_rad
        );
        let (roll, pitch, yaw) = sp.q_nd.euler_angles();
        assert!((roll - expected_bank).abs() < 0.02, "roll {roll}");
        assert!(
            pitch > 0.0 && (pitch - sp.alpha_rad).abs() < 0.01,
            "pitch {pitch} alpha {}",
            sp.alpha_rad
        );
        assert!(yaw.abs() < 0.01);
        // Lift of the load factor sqrt(1 + (a/g)^2) at alpha.
        let n = (1.0 + (2.5 / G0_MPS2).powi(2)).sqrt();
        assert!((sp.lift_n + sp.thrust_n * sp.alpha_rad.sin() - n * 1000.0 * G0_MPS2).abs() < 1e-6);
        // Turning right: body yaw rate positive.
        assert!(
            sp.omega_d_radps.z > 0.0 && sp.omega_d_radps.y > 0.0,
            "{}",
            sp.omega_d_radps
        );
    }

    #[test]
    fn coordinated_limits_bank_and_load() {
        let s = aligned(Vector3::new(50.0, 0.0, 0.0));
        let mut c = Mapping::new(MappingKind::Coordinated, 0.1);
        let sp = c.map(&TestModel, &s, &Vector3::new(0.0, 30.0, 0.0), 0.004);
        assert!(sp.limited);
        assert!((sp.bank_rad - 45f64.to_radians()).abs() < 1e-12);
        assert!(sp.lift_n <= 2.5 * 1000.0 * G0_MPS2 + 1e-6);
        assert!(sp.alpha_rad <= 0.2);
    }

    #[test]
    fn coordinated_vertical_velocity_is_finite() {
        let s = aligned(Vector3::new(0.0, 0.0, -30.0));
        let mut c = Mapping::new(MappingKind::Coordinated, 0.1);
        let sp = c.map(&TestModel, &s, &Vector3::new(1.0, 0.0, 0.0), 0.004);
        assert!(sp.degenerate);
        assert!(sp.q_nd.coords.iter().all(|x| x.is_finite()));
        assert!(sp.omega_d_radps.iter().all(|x| x.is_finite()));
    }
}

mod rates {
    //! The feed-forward rate `w^d` against the finite-difference rate of the desired frame itself
    //! along a steady climbing turn (bank and alpha constant there, so their rates are zero).
    use super::super::*;
    use crate::flight::model::test_model::TestModel;
    use crate::flight::state::VehicleState;
    use crate::guidance::{Helix, ReferenceGenerator};
    use nalgebra::{UnitQuaternion, Vector3};

    /// Angular velocity of `q(t)` in its own axes from two samples `h` apart.
    fn fd_rate(q0: &UnitQuaternion<f64>, q1: &UnitQuaternion<f64>, h: f64) -> Vector3<f64> {
        (q0.inverse() * q1).scaled_axis() / h
    }

    fn on_helix(h: &Helix, t: f64) -> (VehicleState, Vector3<f64>) {
        let r = h.sample(t);
        let (q, _) = paper_frame(&r.vel_ned_mps, 0.0);
        let s = VehicleState {
            pos_ned_m: r.pos_ned_m,
            vel_ned_mps: r.vel_ned_mps,
            q_nb: q,
            omega_body_radps: Vector3::zeros(),
            airspeed_mps: r.vel_ned_mps.norm(),
            alpha_rad: 0.0,
            beta_rad: 0.0,
            air_density_kgpm3: 1.225,
        };
        (s, r.acc_ned_mps2)
    }

    #[test]
    fn coordinated_rate_is_the_rate_of_the_desired_frame() {
        // A steep helix: 10 m/s climb at 50 m/s (gamma ~ 0.2 rad), 2.5 m/s^2 centripetal, so the
        // level frame's own roll rate (-psi' sin(gamma) ~ -0.01 rad/s) is tested too.
        let helix = Helix {
            climb_mps: 10.0,
            ..Helix::paper(100.0)
        };
        let h = 1e-4;
        for t in [0.0, 7.0, 31.0] {
            let (s0, u0) = on_helix(&helix, t);
            let (s1, u1) = on_helix(&helix, t + h);
            let sp0 = Mapping::new(MappingKind::Coordinated, 0.1).map(&TestModel, &s0, &u0, 0.004);
            let sp1 = Mapping::new(MappingKind::Coordinated, 0.1).map(&TestModel, &s1, &u1, 0.004);
            assert!(!sp0.limited && !sp0.degenerate);
            assert!(
                (sp0.bank_rad - sp1.bank_rad).abs() < 1e-9
                    && (sp0.alpha_rad - sp1.alpha_rad).abs() < 1e-9
            );
            let fd = fd_rate(&sp0.q_nd, &sp1.q_nd, h);
            assert!(
                (fd - sp0.omega_d_radps).norm() < 1e-5,
                "t {t}: fd {fd} vs w^d {}",
                sp0.omega_d_radps
            );
            assert!(
                fd.x.abs() > 1e-3,
                "the test must exercise a roll rate: {fd}"
            );
        }
    }

    #[test]
    fn paper_rate_is_the_pitch_and_yaw_rate_of_the_paper_frame() {
        // Eq. (24) is the minimum-norm solution of eq. (23): it gives the frame's pitch and yaw
        // rates; the shortest-rotation frame may also roll, which eq. (24) leaves out.
        let helix = Helix {
            climb_mps: 10.0,
            ..Helix::paper(100.0)
        };
        let h = 1e-4;
        for t in [0.0, 7.0, 31.0] {
            let r0 = helix.sample(t);
            let r1 = helix.sample(t + h);
            let (q0, _) = paper_frame(&r0.vel_ned_mps, 0.0);
            let (q1, _) = paper_frame(&r1.vel_ned_mps, 0.0);
            let w = paper_rate(&q0, r0.vel_ned_mps.norm(), &r0.acc_ned_mps2);
            let fd = fd_rate(&q0, &q1, h);
            assert!(
                (fd.y - w.y).abs() < 1e-5 && (fd.z - w.z).abs() < 1e-5,
                "t {t}: fd {fd} vs {w}"
            );
        }
    }
}
