//! The ground-roll controller (pure): flies a [`GroundRoll`] (an "on the runway" phase of the
//! navigator: the takeoff's ground roll, the landing's roll-out) on the wheels, where the
//! position loop has nothing to work with (no lift to turn with, no climb to command).
//!
//! **Steering: a Stanley-type law** (Hoffmann, Tomlin, Montemerlo & Thrun, "Autonomous
//! Automobile Trajectory Tracking for Off-Road Driving", ACC 2007, the steering law of Stanford's
//! DARPA Grand Challenge car): the heading to hold is the line's course corrected by the
//! cross-track error,
//!
//! ```text
//! psi_d = chi_line - atan(k_xt * e / (v + v_soft))        (e > 0: right of the line)
//! yaw   = k_psi * wrap(psi_d - psi) - k_r * r
//! ```
//!
//! and the yaw channel (rudder and nose wheel together, positive = nose right) turns the heading
//! error into a command, damped with the yaw rate `r`. Why this law: for the kinematic model
//! `e' = v sin(psi - chi)` it gives `e' = -v sin(atan(k e / v))`, i.e. `e' ~ -k_xt e` for small
//! errors, a cross-track time constant `1 / k_xt` that does not depend on the ground speed,
//! which runs from 0 to 35 m/s in one takeoff roll; a PD on the cross-track error would need its
//! gains scheduled with the speed (its heading authority grows with `v`). It has no integrator
//! to wind up while the aircraft stands, and the softening speed `v_soft` keeps it defined at
//! rest. The correction is bounded ([`GroundRollGains::max_correction_rad`]) so a large offset
//! is joined at a moderate angle instead of a sharp swerve.
//!
//! **Crosswind** (what a pilot does on a crosswind roll: rudder against the weathervane,
//! aileron into the wind): the heading law above is a pure P on the heading error, and with
//! the nose wheel unloaded at rotation the weathervane moment `C_n_beta beta` of a crosswind
//! leaves a steady heading error that grows with the sideslip (measured: 4 deg and 12 m of
//! drift in a 6 m/s crosswind on a perturbed airframe). Three terms cancel it:
//!
//! ```text
//! yaw  += -k_beta_yaw  n(theta) w(V_a) beta  +  k_i integral(e_psi dt)   weathervane, integral
//! roll +=  k_beta_roll w(V_a) beta                                          upwind aileron
//! ```
//!
//! `w(V_a)` ramps from 0 to 1 between [`GroundRollGains::beta_from_mps`] and
//! [`GroundRollGains::beta_full_mps`] of airspeed (at a walking pace the sideslip of a
//! crosswind is large and means nothing to the aerodynamics), `beta` is bounded by
//! [`GroundRollGains::beta_max_rad`]. `n(theta)` ramps from 0 to 1 as the pitch attitude rises
//! from [`GroundRollGains::nose_up_from_rad`] by [`GroundRollGains::nose_up_span_rad`]: the
//! weathervane feed-forward is the rudder's alone, so it is whole only once the rotation has
//! lifted the nose wheel (the yaw channel also steers the nose wheel, which on the roll holds
//! the heading with far less deflection than the rudder needs; measured: with the
//! feed-forward on the whole roll the integral wound to its bound against it before the
//! rotation, and keyed to the rotation's pitch setpoint it steered the still loaded nose wheel
//! downwind for the second the nose takes to rise). The feed-forward gains are the nominal
//! airframe's moment balances (`C_n_beta / (C_n_delta_r delta_r,max)`, `C_l_beta /
//! (C_l_delta_a delta_a,max)`); the integral (only while rolling faster than
//! [`GroundRollGains::integrate_from_mps`], bounded) takes up what they miss on a perturbed
//! airframe. It lives in [`GroundRollController`], the law's only state, reset whenever a
//! ground roll starts.
//!
//! **Attitude on the wheels** (the cascade's attitude loop needs the position loop's setpoint,
//! which does not exist here): wings level by a PD on roll angle and rate, and the pitch
//! attitude `GroundRoll::pitch_rad` (RWTO_PSP on the takeoff roll, raised to the takeoff pitch at
//! rotation) by a PD on pitch angle and rate, both in the normalised channels. Throttle: the
//! fixed value, or a proportional hold of the target ground speed; the brake as given.
//!
//! The gains are ours, chosen for the Cessna 182 of `configs/airframes/cessna182.toml` on the
//! airfield scenario (docs/RUNWAY.md gives the figures they reach).

use crate::guidance::runway::{wrap_pi, GroundRoll, GroundThrottle};

use super::actuators::ActuatorSetpoint;
use super::mapping::heading_of;
use super::state::VehicleState;

/// The ground-roll controller's gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundRollGains {
    /// Stanley cross-track gain `k_xt` [1/s] (the cross-track time constant is `1 / k_xt`).
    pub k_cross_per_s: f64,
    /// Softening speed `v_soft` [m/s] (keeps the law defined at rest).
    pub v_soft_mps: f64,
    /// Largest cross-track heading correction [rad].
    pub max_correction_rad: f64,
    /// Heading gain `k_psi` [1/rad] (yaw command per heading error).
    pub k_heading_per_rad: f64,
    /// Yaw-rate damping `k_r` [s/rad].
    pub k_yaw_rate_s: f64,
    /// Roll angle and rate gains [1/rad, s/rad].
    pub k_roll_per_rad: f64,
    pub k_roll_rate_s: f64,
    /// Pitch angle and rate gains [1/rad, s/rad].
    pub k_pitch_per_rad: f64,
    pub k_pitch_rate_s: f64,
    /// Ground-speed hold gain [1/(m/s)] (throttle per speed error).
    pub k_speed_per_mps: f64,
    /// Heading-error integral gain `k_i` [1/(rad s)].
    pub k_heading_i_per_rad_s: f64,
    /// Largest yaw command of the integral [-].
    pub heading_i_max: f64,
    /// The integral runs above this ground speed along the line [m/s].
    pub integrate_from_mps: f64,
    /// Weathervane feed-forward `k_beta_yaw` [1/rad] (yaw command per rad of sideslip).
    pub k_beta_yaw_per_rad: f64,
    /// Upwind aileron `k_beta_roll` [1/rad] (roll command per rad of sideslip).
    pub k_beta_roll_per_rad: f64,
    /// The sideslip terms start at this airspeed [m/s] and are whole at the next [m/s].
    pub beta_from_mps: f64,
    pub beta_full_mps: f64,
    /// Largest sideslip the terms use [rad].
    pub beta_max_rad: f64,
    /// The weathervane feed-forward starts at this pitch attitude [rad] and is whole this much
    /// above it [rad].
    pub nose_up_from_rad: f64,
    pub nose_up_span_rad: f64,
}

impl Default for GroundRollGains {
    /// Ours (module doc): a 3 s cross-track time constant, full yaw command at 20 deg of
    /// heading error, corrections up to 20 deg.
    fn default() -> Self {
        Self {
            k_cross_per_s: 1.0 / 3.0,
            v_soft_mps: 1.0,
            max_correction_rad: 20f64.to_radians(),
            k_heading_per_rad: 1.0 / 20f64.to_radians(),
            k_yaw_rate_s: 1.0,
            k_roll_per_rad: 2.0,
            k_roll_rate_s: 0.5,
            k_pitch_per_rad: 3.0,
            k_pitch_rate_s: 1.0,
            k_speed_per_mps: 0.2,
            // A 2 s integral time on the heading loop: k_psi / 2.
            k_heading_i_per_rad_s: 0.5 / 20f64.to_radians(),
            heading_i_max: 0.5,
            integrate_from_mps: 5.0,
            // configs/airframes/cessna182.toml: C_n_beta 0.0587, C_n_delta_r -0.0645 per rad,
            // rudder travel 0.4189 rad: 0.0587 / (0.0645 x 0.4189) = 2.17 per rad of sideslip.
            k_beta_yaw_per_rad: 2.17,
            // C_l_beta -0.0923, C_l_delta_a 0.229 per rad, aileron travel 0.2618 rad:
            // 0.0923 / (0.229 x 0.2618) = 1.54 per rad of sideslip.
            k_beta_roll_per_rad: 1.54,
            beta_from_mps: 10.0,
            beta_full_mps: 20.0,
            beta_max_rad: 20f64.to_radians(),
            // The Cessna 182 model rests on its three wheels at 2.5 deg of pitch (batch CSV at
            // t = 0, configs/scenarios/airfield.toml); from 3 deg the nose wheel is unloading,
            // at 7 deg it is clear.
            nose_up_from_rad: 3f64.to_radians(),
            nose_up_span_rad: 4f64.to_radians(),
        }
    }
}

/// The ground-roll law with its state (the heading-error integral).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundRollController {
    gains: GroundRollGains,
    /// The integral's yaw command [-].
    integral: f64,
    /// The heading held under [`GroundRoll::heading_rate_max_radps`] [rad] (`None` until the
    /// first limited step).
    heading_sp_rad: Option<f64>,
}

impl GroundRollController {
    /// A controller with `gains` and no integral.
    pub fn new(gains: GroundRollGains) -> Self {
        Self {
            gains,
            integral: 0.0,
            heading_sp_rad: None,
        }
    }

    /// Forgets the integral and the rate-limited heading (a new ground roll).
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.heading_sp_rad = None;
    }

    /// The integral's yaw command [-].
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// One step of `dt_s` [s] on `s` flying `g`: the law with the integral as it stands, then
    /// the integral advanced (conditional integration: not while the yaw command is
    /// saturated in the error's direction).
    pub fn step(
        &mut self,
        s: &VehicleState,
        g: &GroundRoll,
        dt_s: f64,
    ) -> (ActuatorSetpoint, GroundRollInternals) {
        let k = self.gains;
        let heading = match g.heading_rate_max_radps {
            Some(rate) if dt_s.is_finite() && dt_s > 0.0 => {
                let target = stanley_heading(s, g, &k).0;
                let held = self.heading_sp_rad.unwrap_or_else(|| heading_of(&s.q_nb));
                let step = rate.max(0.0) * dt_s;
                let next = wrap_pi(held + wrap_pi(target - held).clamp(-step, step));
                let next = if next.is_finite() { next } else { target };
                self.heading_sp_rad = Some(next);
                Some(next)
            }
            _ => None,
        };
        let (cmd, inn) = ground_roll_with(s, g, &k, self.integral, heading);
        if dt_s.is_finite() && dt_s > 0.0 && inn.speed_mps > k.integrate_from_mps {
            let saturated = cmd.yaw.abs() >= 1.0 && cmd.yaw * inn.heading_error_rad > 0.0;
            if !saturated && inn.heading_error_rad.is_finite() {
                self.integral = (self.integral
                    + k.k_heading_i_per_rad_s * inn.heading_error_rad * dt_s)
                    .clamp(-k.heading_i_max, k.heading_i_max);
            }
        }
        (cmd, inn)
    }
}

/// What one ground-roll step computed (for logs and tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundRollInternals {
    /// Cross-track error [m] (positive right of the line).
    pub cross_track_m: f64,
    /// Heading held [rad].
    pub heading_sp_rad: f64,
    /// Heading error `psi_d - psi` [rad].
    pub heading_error_rad: f64,
    /// Ground speed along the line [m/s].
    pub speed_mps: f64,
}

/// Roll and pitch [rad] of `q_nb` (ZYX Euler angles).
fn roll_pitch(s: &VehicleState) -> (f64, f64) {
    let (roll, pitch, _) = s.q_nb.euler_angles();
    (roll, pitch)
}

/// One step of the ground-roll law on `s` flying `g` without an integral (the stateless
/// part; [`GroundRollController`] adds the integral).
pub fn ground_roll(
    s: &VehicleState,
    g: &GroundRoll,
    k: &GroundRollGains,
) -> (ActuatorSetpoint, GroundRollInternals) {
    ground_roll_with(s, g, k, 0.0, None)
}

/// The Stanley law's heading to hold on `s` flying `g` [rad], with the cross-track error [m]
/// and the ground speed along the line [m/s].
fn stanley_heading(s: &VehicleState, g: &GroundRoll, k: &GroundRollGains) -> (f64, f64, f64) {
    let e = g.cross_track_m(&s.pos_ned_m.xy());
    let along = nalgebra::Vector2::new(g.course_rad.cos(), g.course_rad.sin());
    let v = s.vel_ned_mps.xy().dot(&along);
    let correction = (k.k_cross_per_s * e / (v.abs() + k.v_soft_mps))
        .atan()
        .clamp(-k.max_correction_rad, k.max_correction_rad);
    (wrap_pi(g.course_rad - correction), e, v)
}

/// The sideslip terms' weight at airspeed `v_a_mps` [m/s] (module doc: `w(V_a)`).
fn beta_weight(k: &GroundRollGains, v_a_mps: f64) -> f64 {
    if !v_a_mps.is_finite() {
        return 0.0;
    }
    let span = (k.beta_full_mps - k.beta_from_mps).max(1e-6);
    ((v_a_mps - k.beta_from_mps) / span).clamp(0.0, 1.0)
}

/// The law with the integral's yaw command `integral`, holding `heading_rad` instead of the
/// Stanley heading when it is given.
fn ground_roll_with(
    s: &VehicleState,
    g: &GroundRoll,
    k: &GroundRollGains,
    integral: f64,
    heading_rad: Option<f64>,
) -> (ActuatorSetpoint, GroundRollInternals) {
    let (stanley, e, v) = stanley_heading(s, g, k);
    let psi_d = heading_rad.unwrap_or(stanley);
    let psi = heading_of(&s.q_nb);
    let e_psi = wrap_pi(psi_d - psi);
    let [p, q, r] = [
        s.omega_body_radps.x,
        s.omega_body_radps.y,
        s.omega_body_radps.z,
    ];
    let (phi, theta) = roll_pitch(s);
    let throttle = match g.throttle {
        GroundThrottle::Fixed(t) => t,
        GroundThrottle::Speed(v_t) => k.k_speed_per_mps * (v_t - v),
    };
    let beta = if s.beta_rad.is_finite() {
        s.beta_rad.clamp(-k.beta_max_rad, k.beta_max_rad) * beta_weight(k, s.airspeed_mps)
    } else {
        0.0
    };
    let nose_up = if theta.is_finite() {
        ((theta - k.nose_up_from_rad) / k.nose_up_span_rad.max(1e-6)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let cmd = ActuatorSetpoint {
        roll: -k.k_roll_per_rad * phi - k.k_roll_rate_s * p + k.k_beta_roll_per_rad * beta,
        pitch: k.k_pitch_per_rad * (g.pitch_rad - theta) - k.k_pitch_rate_s * q,
        yaw: k.k_heading_per_rad * e_psi
            - k.k_yaw_rate_s * r
            - k.k_beta_yaw_per_rad * nose_up * beta
            + integral,
        throttle,
        brake: g.brake,
    }
    .sanitized();
    (
        cmd,
        GroundRollInternals {
            cross_track_m: e,
            heading_sp_rad: psi_d,
            heading_error_rad: e_psi,
            speed_mps: v,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::runway::Runway;
    use nalgebra::{UnitQuaternion, Vector3};

    fn at(n: f64, e: f64, heading_deg: f64, speed: f64) -> VehicleState {
        let psi = heading_deg.to_radians();
        VehicleState {
            pos_ned_m: Vector3::new(n, e, -1.0),
            vel_ned_mps: Vector3::new(psi.cos(), psi.sin(), 0.0) * speed,
            q_nb: UnitQuaternion::from_euler_angles(0.0, 0.0, psi),
            omega_body_radps: Vector3::zeros(),
            airspeed_mps: speed,
            alpha_rad: 0.0,
            beta_rad: 0.0,
            air_density_kgpm3: 1.225,
        }
    }

    fn east_roll() -> GroundRoll {
        Runway::new([0.0; 3], 90.0, 1200.0, 30.0)
            .unwrap()
            .ground_roll(GroundThrottle::Fixed(1.0), 0.0, 0.0)
    }

    #[test]
    fn a_rate_limited_roll_out_turns_the_heading_held_onto_the_line_gently() {
        // Touched down on the line crabbed 12 deg left of the runway's course at 38 m/s.
        let s = at(0.0, 400.0, 78.0, 38.0);
        let unlimited = east_roll();
        let limited = GroundRoll {
            heading_rate_max_radps: Some(5f64.to_radians()),
            ..unlimited
        };
        let dt = 0.004;
        let mut free = GroundRollController::default();
        let (_, i) = free.step(&s, &unlimited, dt);
        assert!(
            (i.heading_sp_rad - 90f64.to_radians()).abs() < 1e-9,
            "without a limit the whole crab at once: {}",
            i.heading_sp_rad.to_degrees()
        );
        let mut c = GroundRollController::default();
        let mut last = 78f64.to_radians();
        for k in 1..=1000 {
            let (_, i) = c.step(&s, &limited, dt);
            let moved = i.heading_sp_rad - last;
            assert!(
                moved >= -1e-12 && moved <= 5f64.to_radians() * dt + 1e-12,
                "step {k}: {}",
                moved.to_degrees()
            );
            last = i.heading_sp_rad;
        }
        // 4 s at 5 deg/s: 20 deg of room, so the 12 deg are taken up and it holds the line's
        // course.
        assert!(
            (last - 90f64.to_radians()).abs() < 1e-9,
            "{}",
            last.to_degrees()
        );
        // A new ground roll starts from the aircraft's heading again.
        c.reset();
        let (_, i) = c.step(&s, &limited, dt);
        assert!((i.heading_sp_rad - 78f64.to_radians()).abs() < 5f64.to_radians() * dt + 1e-9);
    }

    #[test]
    fn on_the_line_and_aligned_it_rolls_straight_with_wings_level() {
        let (c, i) = ground_roll(
            &at(0.0, 100.0, 90.0, 20.0),
            &east_roll(),
            &Default::default(),
        );
        assert!(i.cross_track_m.abs() < 1e-9);
        assert!(
            c.yaw.abs() < 1e-9 && c.roll.abs() < 1e-9 && c.pitch.abs() < 1e-9,
            "{c:?}"
        );
        assert_eq!(c.throttle, 1.0);
        assert_eq!(c.brake, 0.0);
    }

    #[test]
    fn right_of_the_line_it_steers_left_and_left_of_it_right() {
        let g = east_roll();
        let k = GroundRollGains::default();
        // South of an eastward line = right of it: nose left (negative yaw).
        let (c, i) = ground_roll(&at(-5.0, 100.0, 90.0, 20.0), &g, &k);
        assert!((i.cross_track_m - 5.0).abs() < 1e-9);
        assert!(c.yaw < 0.0, "{c:?}");
        let (c, _) = ground_roll(&at(5.0, 100.0, 90.0, 20.0), &g, &k);
        assert!(c.yaw > 0.0, "{c:?}");
        // Heading 10 deg left of the course, on the line: nose right.
        let (c, i) = ground_roll(&at(0.0, 100.0, 80.0, 20.0), &g, &k);
        assert!((i.heading_error_rad - 10f64.to_radians()).abs() < 1e-9);
        assert!(c.yaw > 0.0);
        // A yaw rate to the right is damped (nose-left command).
        let mut s = at(0.0, 100.0, 90.0, 20.0);
        s.omega_body_radps.z = 0.2;
        assert!(ground_roll(&s, &g, &k).0.yaw < 0.0);
    }

    #[test]
    fn the_correction_is_bounded_and_defined_at_rest() {
        let k = GroundRollGains::default();
        let (_, i) = ground_roll(&at(-500.0, 0.0, 90.0, 0.0), &east_roll(), &k);
        let corr = wrap_pi(90f64.to_radians() - i.heading_sp_rad);
        assert!((corr - k.max_correction_rad).abs() < 1e-9, "{corr}");
        assert!(i.heading_error_rad.is_finite());
    }

    /// The law's claim: on the kinematic model `e' = v sin(psi - chi)`, with the heading held
    /// exactly, the cross-track error decays with time constant `1 / k_xt` whatever the speed.
    #[test]
    fn on_the_kinematic_model_the_cross_track_time_constant_is_speed_independent() {
        let k = GroundRollGains {
            max_correction_rad: 1.5,
            ..GroundRollGains::default()
        };
        let g = east_roll();
        for v in [5.0, 15.0, 35.0] {
            let mut e = 2.0_f64; // right of the line
            let dt = 0.001;
            let tau = 1.0 / k.k_cross_per_s;
            let steps = (tau / dt).round() as usize;
            for _ in 0..steps {
                // Heading = psi_d exactly (an ideal heading loop).
                let s = at(-e, 0.0, 90.0, v);
                let (_, i) = ground_roll(&s, &g, &k);
                let dpsi = i.heading_sp_rad - g.course_rad;
                e += v * dpsi.sin() * dt;
            }
            // After one time constant: e0 / e ~ 2.72, within the softening speed's effect.
            let ratio = 2.0 / e;
            // exp(v / (v + v_soft)): 2.30 at 5 m/s, 2.64 at 35 m/s.
            assert!((2.2..2.8).contains(&ratio), "v = {v}: ratio {ratio}");
        }
    }

    #[test]
    fn wings_level_pitch_hold_speed_hold_and_brake() {
        let mut g = east_roll();
        g.pitch_rad = 5f64.to_radians();
        g.throttle = GroundThrottle::Speed(6.0);
        g.brake = 0.7;
        let mut s = at(0.0, 0.0, 90.0, 4.0);
        s.q_nb = UnitQuaternion::from_euler_angles(0.1, 0.0, 90f64.to_radians());
        let (c, _) = ground_roll(&s, &g, &GroundRollGains::default());
        assert!(c.roll < 0.0, "right wing down -> roll left: {c:?}");
        assert!(c.pitch > 0.0, "below the pitch setpoint -> nose up");
        assert!((c.throttle - 0.2 * 2.0).abs() < 1e-9, "{c:?}");
        assert_eq!(c.brake, 0.7);
        // Faster than the target: idle.
        let (c, _) = ground_roll(&at(0.0, 0.0, 90.0, 15.0), &g, &GroundRollGains::default());
        assert_eq!(c.throttle, 0.0);
    }

    /// A crosswind from the left (negative sideslip): rudder to the right against the
    /// weathervane, aileron to the left into the wind, both only with airspeed.
    #[test]
    fn a_crosswind_gets_right_rudder_and_upwind_aileron_with_airspeed() {
        let k = GroundRollGains::default();
        let g = east_roll();
        let mut s = at(0.0, 100.0, 90.0, 30.0);
        s.beta_rad = -0.1;
        // On the roll (level, nose wheel down): aileron only.
        let (c, _) = ground_roll(&s, &g, &k);
        assert!(c.yaw.abs() < 1e-9, "{c:?}");
        assert!((c.roll + k.k_beta_roll_per_rad * 0.1).abs() < 1e-9, "{c:?}");
        // Nose up 8 deg (the nose wheel clear; setpoint there): the rudder too.
        let psi = 90f64.to_radians();
        s.q_nb = UnitQuaternion::from_euler_angles(0.0, 8f64.to_radians(), psi);
        let mut rot = g;
        rot.pitch_rad = 8f64.to_radians();
        let (c, _) = ground_roll(&s, &rot, &k);
        assert!((c.yaw - k.k_beta_yaw_per_rad * 0.1).abs() < 1e-6, "{c:?}");
        // At a walking pace the sideslip of the same wind is large and ignored.
        let mut s = at(0.0, 100.0, 90.0, 3.0);
        s.beta_rad = -1.2;
        let (c, _) = ground_roll(&s, &g, &k);
        assert!(c.yaw.abs() < 1e-9 && c.roll.abs() < 1e-9, "{c:?}");
    }

    /// A steady heading error builds the integral until it is gone; none while standing; the
    /// reset forgets it.
    #[test]
    fn the_integral_takes_up_a_steady_heading_error_and_resets() {
        let mut ctl = GroundRollController::new(GroundRollGains::default());
        let g = east_roll();
        // Standing 5 deg askew: no integral.
        for _ in 0..100 {
            ctl.step(&at(0.0, 100.0, 85.0, 1.0), &g, 0.01);
        }
        assert_eq!(ctl.integral(), 0.0);
        // Rolling 5 deg left of the course for 1 s: it grows towards nose right.
        let (c0, _) = ctl.step(&at(0.0, 100.0, 85.0, 20.0), &g, 0.01);
        for _ in 0..100 {
            ctl.step(&at(0.0, 100.0, 85.0, 20.0), &g, 0.01);
        }
        let (c1, _) = ctl.step(&at(0.0, 100.0, 85.0, 20.0), &g, 0.01);
        let k = GroundRollGains::default();
        let expect = k.k_heading_i_per_rad_s * 5f64.to_radians() * 1.02;
        assert!((ctl.integral() - expect).abs() < 1e-3, "{}", ctl.integral());
        assert!(c1.yaw > c0.yaw);
        // Bounded.
        for _ in 0..100_000 {
            ctl.step(&at(0.0, 100.0, 89.0, 20.0), &g, 0.01);
        }
        assert!((ctl.integral() - k.heading_i_max).abs() < 1e-9);
        ctl.reset();
        assert_eq!(ctl.integral(), 0.0);
    }
}
