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
        }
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

/// One step of the ground-roll controller on `s` flying `g`.
pub fn ground_roll(
    s: &VehicleState,
    g: &GroundRoll,
    k: &GroundRollGains,
) -> (ActuatorSetpoint, GroundRollInternals) {
    let p_ne = s.pos_ned_m.xy();
    let e = g.cross_track_m(&p_ne);
    let along = nalgebra::Vector2::new(g.course_rad.cos(), g.course_rad.sin());
    let v = s.vel_ned_mps.xy().dot(&along);
    let correction = (k.k_cross_per_s * e / (v.abs() + k.v_soft_mps))
        .atan()
        .clamp(-k.max_correction_rad, k.max_correction_rad);
    let psi_d = wrap_pi(g.course_rad - correction);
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
    let cmd = ActuatorSetpoint {
        roll: -k.k_roll_per_rad * phi - k.k_roll_rate_s * p,
        pitch: k.k_pitch_per_rad * (g.pitch_rad - theta) - k.k_pitch_rate_s * q,
        yaw: k.k_heading_per_rad * e_psi - k.k_yaw_rate_s * r,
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
}
