//! The simulator facade: trimmed flight held open loop, turbulence statistics and
//! reproducibility, ground contact, command sanitising.
use std::path::PathBuf;

use ndsc_sim::scenario::Turbulence;
use ndsc_sim::wind::{dryden_params, Dryden};
use ndsc_sim::{ActuatorCommand, Airframe, Scenario, Simulator};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn airframe(name: &str) -> Airframe {
    Airframe::load(&root().join(format!("configs/airframes/{name}.toml"))).unwrap()
}

fn scenario(airspeed: f64, down_m: f64, turbulence: &str, seed: u64) -> Scenario {
    scenario_gamma(airspeed, down_m, 0.0, turbulence, seed)
}

fn scenario_gamma(airspeed: f64, down_m: f64, gamma: f64, turbulence: &str, seed: u64) -> Scenario {
    let text = format!(
        r#"
name = "test"
airframe = "configs/airframes/cessna182.toml"
duration_s = 60.0
seed = {seed}
[initial]
pos_ned_m = [0.0, 0.0, {down_m}]
airspeed_mps = {airspeed}
heading_rad = 0.7
flight_path_rad = {gamma}
[wind]
turbulence = "{turbulence}"
[trajectory]
kind = "loiter"
center_ne_m = [0.0, 0.0]
radius_m = 500.0
alt_m = 100.0
speed_mps = 50.0
"#
    );
    Scenario::parse(&text).unwrap()
}

/// Holds the trim command for 60 s and returns the worst deviations
/// (airspeed m/s, altitude m, bank rad, heading rad).
fn hold_trim(af: Airframe, airspeed: f64, down_m: f64) -> (f64, f64, f64, f64) {
    let sc = scenario(airspeed, down_m, "none", 1);
    let mut sim = Simulator::new(af, &sc).unwrap();
    let cmd = sim.trim_command();
    let s0 = *sim.state();
    let (_, _, psi0) = s0.body.q_nb.euler_angles();
    let (phi0, ..) = s0.body.q_nb.euler_angles();
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..(60 * 50) {
        sim.step(&cmd, 0.02);
        let s = sim.state();
        assert!(!s.crashed);
        let (phi, _, psi) = s.body.q_nb.euler_angles();
        // Straight flight at the trim's flight path (0): altitude should stay.
        worst.0 = worst.0.max((s.airspeed_mps - airspeed).abs());
        worst.1 = worst.1.max((s.body.pos_ned_m.z - down_m).abs());
        worst.2 = worst.2.max((phi - phi0).abs());
        worst.3 = worst.3.max((psi - psi0).abs());
    }
    assert!((sim.state().time_s - 60.0).abs() < 1e-9);
    worst
}

#[test]
fn trimmed_cessna_holds_60s_open_loop() {
    let w = hold_trim(airframe("cessna182"), 50.0, -100.0);
    println!("cessna182 50 m/s: max |dVa| {:.2e} m/s, |dh| {:.2e} m, |dphi| {:.2e} rad, |dpsi| {:.2e} rad", w.0, w.1, w.2, w.3);
    // The trim is an exact equilibrium of the model the simulator integrates (same density,
    // same command round trip): nothing may move beyond rounding.
    assert!(
        w.0 < 1e-6 && w.1 < 1e-6 && w.2 < 1e-6 && w.3 < 1e-6,
        "{w:?}"
    );
}

#[test]
fn trimmed_aerosonde_holds_60s_open_loop() {
    let w = hold_trim(airframe("aerosonde"), 25.0, -100.0);
    println!("aerosonde 25 m/s: max |dVa| {:.2e} m/s, |dh| {:.2e} m, |dphi| {:.2e} rad, |dpsi| {:.2e} rad", w.0, w.1, w.2, w.3);
    assert!(
        w.0 < 1e-6 && w.1 < 1e-6 && w.2 < 1e-6 && w.3 < 1e-6,
        "{w:?}"
    );
}

/// The paper's helix as a steady turning climb: C182, Va = 50 m/s, R = 1000 m, climb 1 m/s
/// (gamma = asin(1/50)), trimmed at 100 m and held open loop for 60 s. The density falls by
/// 0.6 % over the 60 m climbed, which the trim does not know: bounds stated for that.
#[test]
fn turning_climb_trim_flies_the_helix_for_60s() {
    let gamma = (1.0f64 / 50.0).asin();
    let sc = scenario_gamma(50.0, -100.0, gamma, "none", 1);
    let mut sim = Simulator::new_turning(airframe("cessna182"), &sc, Some(1000.0)).unwrap();
    let cmd = sim.trim_command();
    let s0 = *sim.state();
    let v0 = s0.vel_ned_mps;
    // Right turn: centre 1000 m to the right of the horizontal velocity.
    let right = nalgebra::Vector3::new(-v0.y, v0.x, 0.0).normalize();
    let centre = s0.body.pos_ned_m + right * 1000.0;
    let (mut worst_r, mut worst_va) = (0.0f64, 0.0f64);
    for _ in 0..(60 * 50) {
        sim.step(&cmd, 0.02);
        let s = sim.state();
        let d = s.body.pos_ned_m - centre;
        worst_r = worst_r.max(((d.x * d.x + d.y * d.y).sqrt() - 1000.0).abs());
        worst_va = worst_va.max((s.airspeed_mps - 50.0).abs());
    }
    let s = sim.state();
    let climbed = -(s.body.pos_ned_m.z - s0.body.pos_ned_m.z);
    println!("helix trim 60 s: max |R - 1000| {worst_r:.3} m, max |Va - 50| {worst_va:.4} m/s, climbed {climbed:.2} m (ideal 60)");
    assert!(worst_r < 5.0, "radius error {worst_r} m");
    assert!(worst_va < 0.5, "airspeed error {worst_va} m/s");
    assert!((climbed - 60.0).abs() < 3.0, "climbed {climbed} m");
}

/// Long seeded runs of the Dryden generator: the variance of each component is within 10 %
/// of MIL-F-8785C's sigma^2 (the estimate's own standard deviation is about 2-3 % for 20 000 s
/// with correlation times of 2-5 s), and the u component's autocorrelation at one time constant
/// is exp(-1).
#[test]
fn dryden_statistics_match_the_spec() {
    let (alt, va, h) = (100.0, 50.0, 0.02);
    let p = dryden_params(Turbulence::Moderate, alt).unwrap();
    let mut d = Dryden::new(Turbulence::Moderate, 7);
    let n = (20_000.0 / h) as usize;
    let tau_u = p.scale_m[0] / va;
    let lag = (tau_u / h).round() as usize;
    let mut hist = std::collections::VecDeque::with_capacity(lag + 1);
    let (mut sum, mut sum2, mut cross, mut ncross) = ([0.0f64; 3], [0.0f64; 3], 0.0, 0usize);
    for k in 0..n {
        let g = d.step(h, alt, va);
        if k < 5000 {
            continue; // let the filters forget their zero start
        }
        for i in 0..3 {
            sum[i] += g[i];
            sum2[i] += g[i] * g[i];
        }
        hist.push_back(g[0]);
        if hist.len() > lag {
            cross += hist.front().unwrap() * g[0];
            ncross += 1;
            hist.pop_front();
        }
    }
    let m = (n - 5000) as f64;
    for i in 0..3 {
        let mean = sum[i] / m;
        let var = sum2[i] / m - mean * mean;
        let want = p.sigma_mps[i] * p.sigma_mps[i];
        println!("component {i}: variance {var:.4} (spec {want:.4}), mean {mean:.4}");
        assert!(
            (var / want - 1.0).abs() < 0.10,
            "component {i}: variance {var}, spec {want}"
        );
    }
    let var_u = sum2[0] / m;
    let rho = cross / ncross as f64 / var_u;
    println!("u autocorrelation at tau_u = {tau_u:.2} s: {rho:.3} (exp(-1) = 0.368)");
    assert!((rho - (-1.0f64).exp()).abs() < 0.06, "{rho}");
}

#[test]
fn dryden_is_reproducible_for_a_seed() {
    let run = |seed| {
        let mut d = Dryden::new(Turbulence::Light, seed);
        (0..1000)
            .map(|_| d.step(0.001, 150.0, 30.0))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
    // Whole simulator, turbulence on: identical trajectories for one seed.
    let fly = |seed| {
        let mut sim = Simulator::new(
            airframe("cessna182"),
            &scenario(50.0, -150.0, "moderate", seed),
        )
        .unwrap();
        let cmd = sim.trim_command();
        for _ in 0..250 {
            sim.step(&cmd, 0.004);
        }
        *sim.state()
    };
    let (a, b, c) = (fly(11), fly(11), fly(12));
    assert_eq!(a, b);
    assert_ne!(a.body.pos_ned_m, c.body.pos_ned_m);
    assert!(a.wind_ned_mps.norm() > 0.0);
}

#[test]
fn ground_contact_is_a_final_crash() {
    let mut sim = Simulator::new(airframe("aerosonde"), &scenario(25.0, -20.0, "none", 1)).unwrap();
    let dive = ActuatorCommand {
        roll: 0.0,
        pitch: -1.0,
        yaw: 0.0,
        throttle: 0.0,
        brake: 0.0,
    };
    let mut t = 0.0;
    while !sim.state().crashed {
        sim.step(&dive, 0.01);
        t += 0.01;
        assert!(t < 30.0, "never reached the ground");
        // Never below the ground.
        assert!(sim.state().body.pos_ned_m.z <= 0.0);
    }
    let frozen = *sim.state();
    assert_eq!(frozen.body.pos_ned_m.z, 0.0);
    // Final: further steps change nothing, whatever the command.
    sim.step(
        &ActuatorCommand {
            roll: 1.0,
            pitch: 1.0,
            yaw: 1.0,
            throttle: 1.0,
            brake: 1.0,
        },
        1.0,
    );
    assert_eq!(*sim.state(), frozen);
}

#[test]
fn bad_commands_and_steps_are_sanitised() {
    let mut sim =
        Simulator::new(airframe("cessna182"), &scenario(50.0, -300.0, "none", 1)).unwrap();
    let before = *sim.state();
    sim.step(&sim.trim_command(), f64::NAN);
    sim.step(&sim.trim_command(), -1.0);
    assert_eq!(*sim.state(), before);
    let bad = ActuatorCommand {
        roll: f64::NAN,
        pitch: 7.0,
        yaw: f64::INFINITY,
        throttle: -3.0,
        brake: f64::NAN,
    };
    sim.step(&bad, 0.5);
    let s = sim.state();
    assert!(s.surfaces.aileron_rad.abs() <= sim.airframe().actuators.aileron_max_rad);
    assert!(s.surfaces.elevator_rad >= -sim.airframe().actuators.elevator_max_rad - 1e-15);
    assert!((0.0..=1.0).contains(&s.throttle));
    assert!(s.body.pos_ned_m.iter().all(|v| v.is_finite()));
    assert!(sim.clone().with_step(0.0).is_err());
    assert!(sim.clone().with_step(f64::NAN).is_err());
    assert!(sim.clone().with_step(0.002).is_ok());
}

#[test]
fn actuators_lag_and_rate_limit() {
    // C182: 50 ms lag, 0.5236 rad/s rate limit: a full elevator step (0.2967 rad) takes at least
    // 0.2967 / 0.5236 = 0.567 s.
    let mut sim =
        Simulator::new(airframe("cessna182"), &scenario(50.0, -1000.0, "none", 1)).unwrap();
    let e0 = sim.state().surfaces.elevator_rad;
    let mut cmd = sim.trim_command();
    cmd.pitch = 1.0;
    sim.step(&cmd, 0.1);
    let e1 = sim.state().surfaces.elevator_rad;
    assert!(
        ((e0 - e1) - 0.05236).abs() < 1e-9,
        "moved {} in 0.1 s",
        e0 - e1
    );
    sim.step(&cmd, 2.0);
    assert!((sim.state().surfaces.elevator_rad + 0.2967).abs() < 1e-6);
}

/// In steady straight flight the accelerometer reads minus gravity in body axes,
/// `-R_nb^T [0, 0, g]`, and with a steady wind the aircraft keeps its trim airspeed while its
/// ground velocity is air velocity plus wind.
#[test]
fn accelerometer_and_steady_wind_in_trimmed_flight() {
    let text = r#"
name = "wind"
airframe = "configs/airframes/cessna182.toml"
duration_s = 10.0
[initial]
pos_ned_m = [0.0, 0.0, -300.0]
airspeed_mps = 50.0
heading_rad = 0.0
[wind]
steady_ned_mps = [-8.0, 3.0, 0.0]
[trajectory]
kind = "loiter"
center_ne_m = [0.0, 0.0]
radius_m = 500.0
alt_m = 300.0
speed_mps = 50.0
"#;
    let sc = Scenario::parse(text).unwrap();
    let mut sim = Simulator::new(airframe("cessna182"), &sc).unwrap();
    let cmd = sim.trim_command();
    for _ in 0..100 {
        sim.step(&cmd, 0.1);
    }
    let s = sim.state();
    let g = sim.airframe().gravity_mps2;
    let down_in_body = s.body.q_nb.inverse() * nalgebra::Vector3::new(0.0, 0.0, 1.0);
    let want = -down_in_body * g;
    assert!(
        (s.specific_force_body_mps2 - want).norm() < 1e-9,
        "{} vs {want}",
        s.specific_force_body_mps2
    );
    assert!((s.airspeed_mps - 50.0).abs() < 1e-9, "{}", s.airspeed_mps);
    let v_air_ned = s.vel_ned_mps - nalgebra::Vector3::new(-8.0, 3.0, 0.0);
    assert!((v_air_ned.norm() - 50.0).abs() < 1e-9);
    // Heading north: the air-relative velocity points north, the ground track drifts.
    assert!(
        v_air_ned.y.abs() < 0.05 && v_air_ned.x > 49.9,
        "{v_air_ned}"
    );
    assert_eq!(s.wind_ned_mps, nalgebra::Vector3::new(-8.0, 3.0, 0.0));
}

/// A ground roll with a long RK4 step and the default ground step: near the ground the
/// simulator takes exactly the steps of the short one (`[physics] ground_step_s`), so the two
/// runs agree to the last bit while a wheel touches.
#[test]
fn near_the_ground_a_long_step_is_split_into_ground_steps() {
    let sc = Scenario::load(&root().join("configs/scenarios/airfield.toml")).unwrap();
    let af = Airframe::load(&sc.airframe).unwrap();
    let fly = |step_s: f64, ground_step_s: Option<f64>| {
        let mut s = sc.clone();
        s.physics.step_s = step_s;
        s.physics.ground_step_s = ground_step_s;
        let mut sim = Simulator::new(af.clone(), &s).unwrap();
        let cmd = ActuatorCommand {
            throttle: 0.4,
            yaw: 0.1,
            ..Default::default()
        };
        for k in 0..1500 {
            sim.step(&cmd, 0.004);
            let s = sim.state();
            assert!(
                s.on_ground && !s.crashed,
                "step {step_s} s, tick {k}: {s:?}"
            );
        }
        *sim.state()
    };
    let short = fly(1e-3, None);
    let split = fly(4e-3, Some(1e-3));
    assert_eq!(split.body.pos_ned_m, short.body.pos_ned_m);
    assert_eq!(split.body.q_nb, short.body.q_nb);
    // Not split, the 4 ms run does differ (the test can tell the two apart).
    let long = fly(4e-3, None);
    assert_ne!(long.body.pos_ned_m, short.body.pos_ned_m);
    assert!(
        short.vel_ned_mps.norm() > 5.0,
        "it rolled: {:?}",
        short.vel_ned_mps
    );
}

/// With `[physics] turbulence_step_s` the gust is drawn on its own grid: runs at different
/// RK4 steps with one seed see the same gust samples.
#[test]
fn a_fixed_turbulence_grid_gives_every_step_the_same_gust() {
    let af = airframe("cessna182");
    let gusts = |step_s: f64| {
        let mut sc = scenario(50.0, -300.0, "moderate", 11);
        sc.physics.step_s = step_s;
        sc.physics.turbulence_step_s = Some(0.004);
        let mut sim = Simulator::new(af.clone(), &sc).unwrap();
        let cmd = sim.trim_command();
        (0..500)
            .map(|_| {
                sim.step(&cmd, 0.004);
                sim.state().wind_ned_mps
            })
            .collect::<Vec<_>>()
    };
    let (fine, coarse) = (gusts(1e-4), gusts(4e-3));
    let mut worst: f64 = 0.0;
    let mut size: f64 = 0.0;
    for (a, b) in fine.iter().zip(&coarse) {
        // The gust is the same; the wind in NED differs only by the attitudes' difference.
        worst = worst.max((a - b).norm());
        size = size.max(a.norm());
    }
    assert!(size > 0.5, "moderate turbulence: {size} m/s");
    assert!(worst < 1e-3 * size, "{worst} m/s of {size} m/s");
    // Without the grid the 4 ms run draws one sample per RK4 step: another realisation.
    let mut sc = scenario(50.0, -300.0, "moderate", 11);
    sc.physics.step_s = 1e-4;
    let mut sim = Simulator::new(af, &sc).unwrap();
    let cmd = sim.trim_command();
    sim.step(&cmd, 0.004);
    assert!((sim.state().wind_ned_mps - fine[0]).norm() > 1e-6);
}
