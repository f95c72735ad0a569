//! Ground contact of the Cessna 182 on the airfield scenario: the at-rest load split, holding
//! still on the brakes, a drop onto the gear, nose-wheel steering, the full-throttle ground
//! roll and the braking distance. Run with `--nocapture` to see the measured figures
//! (docs/SIMULATOR.md, "Ground", quotes them).
use std::path::PathBuf;

use nalgebra::Vector3;
use ndsc_sim::ground::CrashReason;
use ndsc_sim::{ActuatorCommand, Airframe, RigidBodyState, Scenario, Simulator};

/// The batch's control period [s] (250 Hz).
const DT_S: f64 = 0.004;
/// 1 kt in m/s (exact, 1852 m / 3600 s).
const KT_MPS: f64 = 1852.0 / 3600.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn airfield() -> (Simulator, Scenario) {
    let sc = Scenario::load(&root().join("configs/scenarios/airfield.toml")).unwrap();
    let af = Airframe::load(&sc.airframe).unwrap();
    (Simulator::new(af, &sc).unwrap(), sc)
}

fn cmd(throttle: f64, brake: f64, yaw: f64) -> ActuatorCommand {
    ActuatorCommand {
        throttle,
        brake,
        yaw,
        ..Default::default()
    }
}

/// The Cessna 182 POH ground roll scaled to this test's conditions [m] (docs/SIMULATOR.md,
/// "Ground"): 820 ft at 3100 lb, sea level, 20 deg flaps; / 0.8 for no flaps (the POH: 20 deg
/// flaps shorten the ground roll by about 20 %); x (2650 / 3100)^2 for the mass (lift-off
/// speed^2 and 1 / acceleration both scale with the weight).
const POH_ROLL_M: f64 = 820.0 * 0.3048 / 0.8 * (2650.0 / 3100.0) * (2650.0 / 3100.0);

/// The quasi-static 1-D roll along the runway: wings level at the at-rest pitch (no wind:
/// alpha = pitch), lift and drag from the airframe's polar, thrust from its propulsion model
/// through the CG, wheel loads from the vertical balance and the pitching-moment balance about
/// the CG (the friction acts at the ground, h below the CG; aero pitching moment left out).
struct QuasiStatic {
    af: Airframe,
    rho: f64,
    alpha: f64,
    h: f64,
    a_n: f64,
    a_m: f64,
    w: f64,
    mu_r: f64,
    mu_b: f64,
}

impl QuasiStatic {
    fn new(sim: &Simulator) -> Self {
        let af = sim.airframe().clone();
        let g = af.ground.clone().unwrap();
        let theta = sim.trim().theta;
        let h = -sim.state().body.pos_ned_m.z;
        Self {
            rho: ndsc_sim::atmosphere::density_kgpm3(h),
            alpha: theta,
            h,
            a_n: ahead(g.gear[0].pos_body_m, theta),
            a_m: -ahead(g.gear[1].pos_body_m, theta),
            w: af.mass.mass_kg * af.gravity_mps2,
            mu_r: g.mu_rolling,
            mu_b: g.mu_brake,
            af,
        }
    }

    /// Lift, drag [N] at ground speed `v`.
    fn aero(&self, v: f64) -> (f64, f64) {
        let a = &self.af.aero;
        let q_s = 0.5 * self.rho * v * v * self.af.geometry.s_m2;
        let c_l = a.c_l_0 + a.c_l_alpha * self.alpha;
        let k = 1.0
            / (std::f64::consts::PI * self.af.geometry.e_oswald * self.af.geometry.aspect_ratio());
        (q_s * c_l, q_s * (a.c_d_p + k * c_l * c_l))
    }

    /// Nose and total main load [N]: N_n + N_m = W - L and
    /// N_n (a_n - mu_n h) = N_m (a_m + mu_m h) with the wheels' longitudinal coefficients.
    fn loads(&self, v: f64, _throttle: f64, brake: f64) -> (f64, f64) {
        let (l, _) = self.aero(v);
        let mu_m = self.mu_r + brake * (self.mu_b - self.mu_r);
        let k = (self.a_m + mu_m * self.h) / (self.a_n - self.mu_r * self.h);
        let n_m = (self.w - l) / (1.0 + k);
        (self.w - l - n_m, n_m)
    }

    /// Acceleration along the runway [m/s^2] at ground speed `v` (> 0 rolling forward).
    fn accel(&self, v: f64, throttle: f64, brake: f64) -> f64 {
        let (n_n, n_m) = self.loads(v, throttle, brake);
        let (_, d) = self.aero(v);
        let (t, _) =
            ndsc_sim::propulsion::thrust_torque(&self.af.propulsion, self.rho, v, throttle);
        let mu_m = self.mu_r + brake * (self.mu_b - self.mu_r);
        let friction = if v > 0.0 {
            self.mu_r * n_n + mu_m * n_m
        } else {
            0.0
        };
        (t - d - friction) / self.af.mass.mass_kg
    }
}

/// Horizontal distance of body point (x, z) ahead of the CG at pitch `theta` (wings level).
fn ahead(p: [f64; 3], theta: f64) -> f64 {
    p[0] * theta.cos() + p[2] * theta.sin()
}

#[test]
fn at_rest_the_gear_carries_the_weight_split_by_the_lever_rule_and_nothing_moves() {
    let (mut sim, _) = airfield();
    let af = sim.airframe().clone();
    let g = af.ground.clone().unwrap();
    let weight = af.mass.mass_kg * af.gravity_mps2;
    let s0 = *sim.state();
    assert!(s0.on_ground && !s0.crashed && sim.mains_on_ground());
    let theta = sim.trim().theta;
    let loads = sim.wheel_loads_n();
    let total: f64 = loads.iter().map(|(_, f)| f).sum();
    // The equilibrium solver stops at 1e-6 W: the sum is the weight to that.
    assert!(
        (total - weight).abs() < 1e-5 * weight,
        "{total} vs {weight}"
    );
    // Moment balance about the CG with the wheels' horizontal distances: the nose carries
    // -a_main / (a_nose - a_main) of the weight (two equal mains, same distance).
    let a_nose = ahead(g.gear[0].pos_body_m, theta);
    let a_main = ahead(g.gear[1].pos_body_m, theta);
    let expected = -a_main / (a_nose - a_main);
    let nose_share = loads[0].1 / weight;
    println!(
        "at rest: pitch {:.2} deg, CG {:.3} m up; loads {:?} N; nose share {:.4} (lever rule \
         {:.4})",
        theta.to_degrees(),
        -s0.body.pos_ned_m.z,
        loads
            .iter()
            .map(|(n, f)| format!("{n} {f:.0}"))
            .collect::<Vec<_>>(),
        nose_share,
        expected
    );
    assert!(
        (nose_share - expected).abs() < 1e-4,
        "{nose_share} vs {expected}"
    );
    assert!((loads[1].1 - loads[2].1).abs() < 1e-6 * weight);
    // No drop, no bounce, no drift over 10 s at idle, brakes released: the start is the
    // equilibrium to the solver's 1e-6 W, i.e. micrometres of strut.
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..2500 {
        sim.step(&cmd(0.0, 0.0, 0.0), DT_S);
        let s = sim.state();
        let d = s.body.pos_ned_m - s0.body.pos_ned_m;
        worst.0 = worst.0.max(d.z.abs());
        worst.1 = worst.1.max(d.xy().norm());
        worst.2 = worst.2.max(s.body.q_nb.angle_to(&s0.body.q_nb));
    }
    println!(
        "at rest 10 s: max |dz| {:.2e} m, drift {:.2e} m, attitude {:.2e} rad",
        worst.0, worst.1, worst.2
    );
    assert!(!sim.state().crashed);
    assert!(
        worst.0 < 1e-4 && worst.1 < 1e-4 && worst.2 < 1e-5,
        "{worst:?}"
    );
}

/// Holding `c` from rest: how far the CG moved in the first 5 s (thrust ramp, the nose
/// dipping under it), then how far the left main wheel's contact point moved on the ground in
/// the next `t_s` (the creep) [m].
fn creep(c: ActuatorCommand, t_s: f64) -> (f64, f64) {
    let (mut sim, _) = airfield();
    let main = nalgebra::Vector3::from(sim.airframe().ground.as_ref().unwrap().gear[1].pos_body_m);
    let wheel = |s: &ndsc_sim::SimState| (s.body.pos_ned_m + s.body.q_nb * main).xy();
    let p0 = sim.state().body.pos_ned_m;
    let run = |sim: &mut Simulator, t: f64| {
        for _ in 0..(t / DT_S).round() as usize {
            sim.step(&c, DT_S);
        }
        assert!(!sim.state().crashed, "{:?}", sim.crash_reason());
    };
    run(&mut sim, 5.0);
    let settle = (sim.state().body.pos_ned_m - p0).xy().norm();
    let w0 = wheel(sim.state());
    run(&mut sim, t_s);
    (settle, (wheel(sim.state()) - w0).norm())
}

#[test]
fn the_brakes_hold_it_still() {
    let (idle_settle, idle) = creep(cmd(0.0, 1.0, 0.0), 60.0);
    // 30 % throttle: about 2.2 kN of static thrust (the propulsion model's momentum-theory
    // cap), under the mains' braking limit mu_brake N_main (about 3.6 kN with the nose
    // loaded by the thrust's pitching moment).
    let (runup_settle, runup) = creep(cmd(0.3, 1.0, 0.0), 60.0);
    let (_, free) = creep(cmd(0.3, 0.0, 0.0), 5.0);
    println!(
        "creep of a main wheel in 60 s on the brakes (after 5 s to settle): idle {idle:.2e} m, \
         30 % throttle {runup:.2e} m; CG moved in the first 5 s: {idle_settle:.2e} m, \
         {runup_settle:.3} m (the nose dips under thrust); released at 30 % throttle, next 5 s: \
         {free:.1} m"
    );
    assert!(idle < 0.01 && runup < 0.01, "{idle} {runup}");
    // The brakes are what holds it: released, the same thrust rolls it away.
    assert!(free > 10.0, "{free}");
}

struct Drop {
    crashed: Option<CrashReason>,
    /// Largest compression of each strut [m].
    compression_m: Vec<f64>,
    /// Highest CG rise above the rest height after the first compression peak [m].
    rebound_m: f64,
    /// Time after which the CG stays within 1 mm of the rest height [s].
    settle_s: f64,
}

/// Drops the aircraft from the at-rest pose lifted so that the lowest wheel is `clearance_m`
/// above the ground (the at-rest pose plus the largest static strut compression), zero
/// velocity, idle, brakes released, for 5 s. The first wheel touches at sqrt(2 g clearance).
fn drop_from(clearance_m: f64) -> Drop {
    let (mut sim, _) = airfield();
    let rest = sim.state().body;
    let g = sim.airframe().ground.clone().unwrap();
    let static_max = g
        .gear
        .iter()
        .zip(sim.wheel_loads_n())
        .map(|(w, (_, f))| f / w.spring_npm)
        .fold(0.0, f64::max);
    sim.place(&RigidBodyState {
        pos_ned_m: rest.pos_ned_m - Vector3::new(0.0, 0.0, clearance_m + static_max),
        ..rest
    });
    assert!(!sim.state().on_ground);
    let mut compression_m = vec![0.0f64; g.gear.len()];
    let (mut lowest, mut peaked, mut rebound_m, mut settle_s) = (f64::MIN, false, 0.0f64, 0.0);
    let mut t = 0.0;
    while t < 5.0 && !sim.state().crashed {
        sim.step(&cmd(0.0, 0.0, 0.0), DT_S);
        t += DT_S;
        let s = sim.state();
        let r = s.body.q_nb;
        for (c, w) in compression_m.iter_mut().zip(&g.gear) {
            let depth = s.body.pos_ned_m.z + (r * Vector3::from(w.pos_body_m)).z;
            *c = c.max(depth);
        }
        let dz = s.body.pos_ned_m.z - rest.pos_ned_m.z; // > 0: below rest
        if dz > lowest {
            lowest = dz;
        } else if s.on_ground && dz < lowest - 1e-4 {
            peaked = true;
        }
        if peaked {
            rebound_m = rebound_m.max(-dz);
        }
        if dz.abs() > 1e-3 {
            settle_s = t;
        }
    }
    Drop {
        crashed: sim.crash_reason().cloned(),
        compression_m,
        rebound_m,
        settle_s,
    }
}

#[test]
fn a_drop_settles_without_bouncing_and_a_hard_one_is_a_crash() {
    let af = airfield().0.airframe().clone();
    let g = af.ground.unwrap();
    let d = drop_from(0.3);
    println!(
        "drop 0.3 m (2.43 m/s): compression {:?} m, rebound {:.4} m, settled (1 mm) after \
         {:.2} s, crash {:?}",
        d.compression_m
            .iter()
            .map(|c| format!("{c:.3}"))
            .collect::<Vec<_>>(),
        d.rebound_m,
        d.settle_s,
        d.crashed
    );
    assert_eq!(d.crashed, None);
    for (c, w) in d.compression_m.iter().zip(&g.gear) {
        assert!(*c < w.compression_max_m, "{} {c}", w.name);
    }
    // No bounce: after the first compression the CG never rises more than 1 cm above its
    // rest height (the JSBSim struts are over-damped, zeta ~ 1.7 on the mains), and it is
    // within 1 mm of rest after 2 s.
    assert!(d.rebound_m < 0.01, "{}", d.rebound_m);
    assert!(d.settle_s < 2.0, "{}", d.settle_s);
    // The sink-rate criterion (3.18 m/s): 3.0 m/s is survived, 3.4 m/s is a hard landing.
    let g0 = af.gravity_mps2;
    let survived = drop_from(3.0f64.powi(2) / (2.0 * g0));
    assert_eq!(survived.crashed, None);
    let hard = drop_from(3.4f64.powi(2) / (2.0 * g0));
    println!(
        "drop at 3.0 m/s: compression {:?} m; at 3.4 m/s: {:?}",
        survived.compression_m, hard.crashed
    );
    assert!(matches!(hard.crashed, Some(CrashReason::HardLanding(v)) if v > 3.18));
}

/// The at-rest pose rolling at `v_mps` along the runway (body velocity along the body x).
fn rolling(v_mps: f64) -> Simulator {
    let (mut sim, _) = airfield();
    let rest = sim.state().body;
    let theta = sim.trim().theta;
    sim.place(&RigidBodyState {
        vel_body_mps: Vector3::new(v_mps * theta.cos(), 0.0, v_mps * theta.sin()),
        ..rest
    });
    sim
}

#[test]
fn the_nose_wheel_steers_right_with_positive_yaw_on_the_bicycle_radius() {
    let g = airfield().0.airframe().ground.clone().unwrap();
    let wheelbase = g.gear[0].pos_body_m[0] - g.gear[1].pos_body_m[0];
    let mut sim = rolling(5.0);
    for _ in 0..500 {
        sim.step(&cmd(0.1, 0.0, 1.0), DT_S);
    }
    let s = sim.state();
    let r = (s.body.q_nb * s.body.omega_body_radps).z;
    let v = s.vel_ned_mps.xy().norm();
    // Kinematic (no-slip) turn about the main axle: R = L / tan(delta_max).
    let radius = wheelbase / g.max_steer_rad.tan();
    println!(
        "steering full right at {v:.2} m/s: yaw rate {r:.4} rad/s, radius {:.2} m \
         (kinematic {radius:.2} m)",
        v / r
    );
    assert!(!s.crashed && s.on_ground);
    assert!(r > 0.0, "positive yaw turns right");
    // Tyres barely slip at 5 m/s (side force ~ 0.1 of its limit): 5 %.
    assert!((v / r / radius - 1.0).abs() < 0.05, "{} vs {radius}", v / r);
}

#[test]
fn full_throttle_ground_roll_to_the_rotation_speed() {
    let (mut sim, sc) = airfield();
    let p0 = sim.state().body.pos_ned_m;
    let course = sc.runway.unwrap().heading_deg.to_radians();
    let along = Vector3::new(course.cos(), course.sin(), 0.0);
    // Rotation speed: 50 KIAS (the Cessna 182 POH's lift-off speed at max weight is 49 KIAS
    // with 20 deg flaps; this model has no flaps).
    let vr = 50.0 * KT_MPS;
    let model = QuasiStatic::new(&sim);
    let (mut v1, mut x1, mut qs) = (0.0, 0.0, None);
    let mut t = 0.0;
    while sim.state().airspeed_mps < vr || qs.is_none() {
        sim.step(&cmd(1.0, 0.0, 0.0), DT_S);
        t += DT_S;
        if qs.is_none() {
            let a = model.accel(v1, sim.state().throttle, 0.0);
            x1 += v1 * DT_S + 0.5 * a * DT_S * DT_S;
            v1 += a * DT_S;
            if v1 >= vr {
                qs = Some(x1);
            }
        }
        assert!(t < 60.0 && !sim.state().crashed, "{:?}", sim.crash_reason());
        assert!(sim.state().on_ground, "lifted off before Vr at t={t}");
    }
    let d = sim.state().body.pos_ned_m - p0;
    let roll = d.dot(&along);
    let cross = (d - along * roll).norm();
    println!(
        "ground roll, full throttle from rest to {vr:.2} m/s (50 KIAS), ISA sea-level density \
         (the simulator counts altitude from the runway), {:.0} kg, no flaps, no wind: {roll:.1} m in {t:.2} s, {cross:.2} m off the centre line",
        sim.airframe().mass.mass_kg
    );
    // Straight: the model is symmetric (no P-factor; the propeller torque only rolls).
    assert!(cross < 0.5, "{cross}");
    // Against the physics, independently: the quasi-static 1-D model integrated beside it
    // with the same throttle (after the actuator's lag), 3 %.
    let qs_roll = qs.unwrap_or(0.0);
    println!(
        "  quasi-static 1-D model: {qs_roll:.1} m; POH-scaled figure {POH_ROLL_M:.0} m \
         (ratio {:.2})",
        roll / POH_ROLL_M
    );
    assert!((roll / qs_roll - 1.0).abs() < 0.03, "{roll} vs {qs_roll}");
}

#[test]
fn full_brakes_stop_it_in_the_weight_transfer_distance() {
    let v0 = 20.0;
    let mut sim = rolling(v0);
    let p0 = sim.state().body.pos_ned_m;
    let mut t = 0.0;
    while sim.state().vel_ned_mps.norm() > 0.05 {
        sim.step(&cmd(0.0, 1.0, 0.0), DT_S);
        t += DT_S;
        assert!(t < 60.0 && !sim.state().crashed, "{:?}", sim.crash_reason());
    }
    let d = (sim.state().body.pos_ned_m - p0).xy().norm();
    let (sim0, _) = airfield();
    let model = QuasiStatic::new(&sim0);
    let (mut v1, mut d_expected) = (v0, 0.0);
    let h1 = 1e-3;
    while v1 > 0.05 {
        let a = model.accel(v1, 0.0, 1.0);
        d_expected += v1 * h1 + 0.5 * a * h1 * h1;
        v1 += a * h1;
    }
    let (a, n_m) = (model.accel(1e-3, 0.0, 1.0), model.loads(1e-3, 0.0, 1.0).1);
    let w = model.w;
    println!(
        "full brakes from {v0} m/s: stopped in {d:.1} m, {t:.2} s (quasi-static weight transfer \
         {d_expected:.1} m; at low speed decel {:.2} m/s^2, mains {n_m:.0} N of {w:.0} N)",
        -a
    );
    // Left out of the quasi-static model: the aero pitching moment and the nose dipping
    // (less lift), the pitch dynamics at the brakes' onset: 3 %.
    assert!((d / d_expected - 1.0).abs() < 0.03, "{d} vs {d_expected}");
}

#[test]
fn an_airframe_without_gear_cannot_start_on_the_ground() {
    let sc = Scenario::load(&root().join("configs/scenarios/airfield.toml")).unwrap();
    let af = Airframe::load(&root().join("configs/airframes/aerosonde.toml")).unwrap();
    assert!(af.ground.is_none());
    let err = Simulator::new(af, &sc).unwrap_err().to_string();
    assert!(err.contains("no [ground] section"), "{err}");
}

/// Parked on the gear, disarmed (idle, brakes released, surfaces neutral) for 300 s in
/// Dryden turbulence with and without an 8 m/s crosswind (about the Cessna 182 POH's 15 kt
/// maximum demonstrated crosswind): no crash, the CG within 1 m of where it stood, and the
/// velocities those of an aircraft rocking on its tyres (under 2 m/s, under 1 rad/s). The gust
/// filters once fed their own gust back through the airspeed into their time constant and
/// blew up to a 1000 m/s "gust" on a parked aircraft.
#[test]
fn parked_in_turbulence_and_crosswind_it_stays_put() {
    use ndsc_sim::scenario::Turbulence;
    for (turb, cross_mps) in [
        (Turbulence::Light, 0.0),
        (Turbulence::Moderate, 0.0),
        (Turbulence::Light, 8.0),
        (Turbulence::Moderate, 8.0),
    ] {
        for seed in [1u64, 2, 3] {
            let (_, mut sc) = airfield();
            sc.seed = seed;
            sc.wind.turbulence = turb;
            // The runway heads east: a crosswind blows from the south (air moving north).
            sc.wind.steady_ned_mps = [cross_mps, 0.0, 0.0];
            let af = Airframe::load(&sc.airframe).unwrap();
            let mut sim = Simulator::new(af, &sc).unwrap();
            let p0 = sim.state().body.pos_ned_m;
            let (mut drift, mut v_max, mut w_max, mut va_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for _ in 0..(300.0 / DT_S).round() as usize {
                sim.step(&cmd(0.0, 0.0, 0.0), DT_S);
                let s = sim.state();
                assert!(
                    !s.crashed,
                    "{turb:?} {cross_mps} m/s seed {seed}: crashed at {:.3} s ({:?})",
                    s.time_s,
                    sim.crash_reason()
                );
                drift = drift.max((s.body.pos_ned_m - p0).norm());
                v_max = v_max.max(s.body.vel_body_mps.norm());
                w_max = w_max.max(s.body.omega_body_radps.norm());
                va_max = va_max.max(s.airspeed_mps);
            }
            println!(
                "parked 300 s, {turb:?}, crosswind {cross_mps} m/s, seed {seed}: drift {drift:.3} \
                 m, max |v| {v_max:.3} m/s, max |omega| {w_max:.3} rad/s, max airspeed \
                 {va_max:.2} m/s"
            );
            assert!(
                drift < 1.0 && v_max < 2.0 && w_max < 1.0,
                "{turb:?} {cross_mps} {seed}"
            );
            assert!(va_max.is_finite() && va_max < cross_mps + 30.0, "{va_max}");
        }
    }
}
