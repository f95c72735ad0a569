//! The path follower behind every navigation reference (mission legs, loiters, RTL, takeoff): a
//! virtual "leader" aircraft, a point mass in coordinated flight, flown along straight lines and
//! circles by a vector field (Beard & McLain, "Small Unmanned Aircraft", ch. 10: eq. 10.8 for
//! lines, 10.14 for orbits). The reference the position loop tracks is the leader's state:
//!
//! - horizontal: `p' = V [cos chi, sin chi]`, `chi' = g tan(phi) / V` (coordinated turn, B&M
//!   eq. 9.14); the bank `phi` is clamped to `bank_max` and moves at a bounded rate, so the
//!   lateral acceleration `V chi' = g tan(phi)` never exceeds `g tan(bank_max)`: every turn has a
//!   radius of at least `V^2 / (g tan(bank_max))`, and `p''` is continuous;
//! - speed `V` (the commanded airspeed, read as ground speed: no wind estimate here) moves with
//!   bounded acceleration and jerk, so a DO_CHANGE_SPEED is smooth;
//! - altitude moves at a climb rate commanded within `max_climb` / `max_descent`, with bounded
//!   vertical acceleration and jerk (so the realised rate overshoots the bound by under 0.1 %).
//!
//! Position, velocity and acceleration are continuous in time by construction (integrated
//! states), whatever the path does: a corner, a leg shorter than the turn radius, a waypoint
//! behind the aircraft. The leader starts from the reference or vehicle state it takes over.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Vector2, Vector3};

use ndsc_geo::G0_MPS2;

use super::Reference;

/// Vector-field gains and smoothing time constants (our tuning; B&M ch. 10 gives the forms).
mod gains {
    /// chi_inf of the line field [rad] (B&M eq. 10.8: approach angle far from the line, < pi/2).
    pub const CHI_INF_RAD: f64 = 1.3;
    /// Line-field gain times the turn radius [-]: k_path = this / R_turn.
    pub const K_PATH_R: f64 = 1.0;
    /// Orbit-field gain k_orbit [-] (B&M eq. 10.14).
    pub const K_ORBIT: f64 = 2.0;
    /// Course-loop gain [1/s].
    pub const K_COURSE_PS: f64 = 0.8;
    /// Bank response time constant [s].
    pub const TAU_BANK_S: f64 = 0.3;
    /// Speed loop: gain on the speed error [1/s] and acceleration time constant [s].
    pub const K_SPEED_PS: f64 = 0.3;
    pub const TAU_SPEED_ACC_S: f64 = 0.5;
    /// Altitude loop: gain [1/s], climb-rate and vertical-acceleration time constants [s].
    pub const K_ALT_PS: f64 = 0.25;
    pub const TAU_CLIMB_S: f64 = 1.0;
    pub const TAU_VACC_S: f64 = 0.3;
}

/// Largest integration step of the leader [s].
pub const MAX_SUBSTEP_S: f64 = 0.005;

/// The vehicle's position and velocity, what mission sequencing checks against.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PosVel {
    /// Position NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
}

/// The leader's envelope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeaderLimits {
    /// Largest bank [rad] (the cascade's `max_bank_deg`).
    pub bank_max_rad: f64,
    /// Largest bank rate [rad/s].
    pub bank_rate_max_radps: f64,
    /// Largest climb rate [m/s] (> 0).
    pub max_climb_mps: f64,
    /// Largest descent rate [m/s] (> 0).
    pub max_descent_mps: f64,
    /// Largest vertical acceleration [m/s^2] and jerk [m/s^3].
    pub vert_acc_max_mps2: f64,
    pub vert_jerk_max_mps3: f64,
    /// Largest along-track acceleration [m/s^2] and jerk [m/s^3].
    pub speed_acc_max_mps2: f64,
    pub speed_jerk_max_mps3: f64,
    /// Slowest leader speed [m/s] (guards `chi' = g tan(phi) / V`).
    pub speed_min_mps: f64,
}

impl LeaderLimits {
    /// Limits for a bank limit and climb/descent rates; the rest are our defaults: 30 deg/s bank
    /// rate, 2 m/s^2 and 2 m/s^3 vertically, 1 m/s^2 and 1 m/s^3 along track, 5 m/s minimum.
    pub fn new(bank_max_rad: f64, max_climb_mps: f64, max_descent_mps: f64) -> Self {
        Self {
            bank_max_rad,
            bank_rate_max_radps: 30f64.to_radians(),
            max_climb_mps,
            max_descent_mps,
            vert_acc_max_mps2: 2.0,
            vert_jerk_max_mps3: 2.0,
            speed_acc_max_mps2: 1.0,
            speed_jerk_max_mps3: 1.0,
            speed_min_mps: 5.0,
        }
    }

    /// Tightest turn radius at speed `v_mps` [m]: `V^2 / (g tan(bank_max))`.
    pub fn turn_radius_m(&self, v_mps: f64) -> f64 {
        v_mps * v_mps / (G0_MPS2 * self.bank_max_rad.tan())
    }
}

/// What the leader follows horizontally.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PathTarget {
    /// The straight line through `from` towards `to` (north, east [m]), continued past `to`.
    Line {
        from_ne_m: Vector2<f64>,
        to_ne_m: Vector2<f64>,
    },
    /// A circle: centre (north, east [m]), radius [m], direction.
    Orbit {
        center_ne_m: Vector2<f64>,
        radius_m: f64,
        clockwise: bool,
    },
}

fn wrap_pi(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// The virtual leader's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leader {
    /// Position north, east [m].
    pub pos_ne_m: Vector2<f64>,
    /// Course [rad] from north towards east.
    pub course_rad: f64,
    /// Bank [rad] (positive: turning right, clockwise from above).
    pub bank_rad: f64,
    bank_rate_radps: f64,
    /// Speed [m/s] and its first two derivatives.
    pub speed_mps: f64,
    speed_rate_mps2: f64,
    speed_jerk_mps3: f64,
    /// Altitude (up, = -down) [m] and its first three derivatives.
    pub alt_m: f64,
    alt_rate_mps: f64,
    alt_acc_mps2: f64,
    alt_jerk_mps3: f64,
    /// Time of the state [s].
    pub t_s: f64,
}

impl Leader {
    /// Takes over from a reference (continuous position, velocity and acceleration) at `t_s`.
    /// A horizontal speed below `lim.speed_min_mps` is raised to it along the same course.
    pub fn from_reference(r: &Reference, t_s: f64, lim: &LeaderLimits) -> Self {
        let v_ne = Vector2::new(r.vel_ned_mps.x, r.vel_ned_mps.y);
        let a_ne = Vector2::new(r.acc_ned_mps2.x, r.acc_ned_mps2.y);
        let speed = v_ne.norm();
        let course = if speed > 1e-6 {
            v_ne.y.atan2(v_ne.x)
        } else {
            0.0
        };
        let t = Vector2::new(course.cos(), course.sin());
        let n = Vector2::new(-course.sin(), course.cos());
        let speed = speed.max(lim.speed_min_mps);
        let bank = (a_ne.dot(&n) / G0_MPS2)
            .atan()
            .clamp(-lim.bank_max_rad, lim.bank_max_rad);
        Self {
            pos_ne_m: Vector2::new(r.pos_ned_m.x, r.pos_ned_m.y),
            course_rad: course,
            bank_rad: bank,
            bank_rate_radps: 0.0,
            speed_mps: speed,
            speed_rate_mps2: a_ne
                .dot(&t)
                .clamp(-lim.speed_acc_max_mps2, lim.speed_acc_max_mps2),
            speed_jerk_mps3: 0.0,
            alt_m: -r.pos_ned_m.z,
            alt_rate_mps: -r.vel_ned_mps.z,
            alt_acc_mps2: (-r.acc_ned_mps2.z).clamp(-lim.vert_acc_max_mps2, lim.vert_acc_max_mps2),
            alt_jerk_mps3: 0.0,
            t_s,
        }
    }

    /// Takes over from the vehicle's position and velocity (zero acceleration).
    pub fn from_pos_vel(v: &PosVel, t_s: f64, lim: &LeaderLimits) -> Self {
        Self::from_reference(
            &Reference {
                pos_ned_m: v.pos_ned_m,
                vel_ned_mps: v.vel_ned_mps,
                ..Reference::default()
            },
            t_s,
            lim,
        )
    }

    /// Unit vector along the course.
    pub fn tangent(&self) -> Vector2<f64> {
        Vector2::new(self.course_rad.cos(), self.course_rad.sin())
    }

    /// Course rate [rad/s]: `g tan(phi) / V`.
    pub fn course_rate_radps(&self) -> f64 {
        G0_MPS2 * self.bank_rad.tan() / self.speed_mps
    }

    /// The desired course and its feed-forward rate for `target` [rad, rad/s].
    fn desired_course(&self, target: &PathTarget, lim: &LeaderLimits) -> (f64, f64) {
        let p = self.pos_ne_m;
        match *target {
            PathTarget::Line { from_ne_m, to_ne_m } => {
                let d = to_ne_m - from_ne_m;
                let chi_q = if d.norm() > 1e-6 {
                    d.y.atan2(d.x)
                } else {
                    self.course_rad
                };
                // B&M eq. 10.8: e_py cross-track error (positive right of the line).
                let rel = p - from_ne_m;
                let e_py = -chi_q.sin() * rel.x + chi_q.cos() * rel.y;
                let k_path = gains::K_PATH_R / lim.turn_radius_m(self.speed_mps).max(1.0);
                // chi_q unwrapped next to our course so the error is the short way round.
                let chi_q = self.course_rad + wrap_pi(chi_q - self.course_rad);
                let chi_d = chi_q - gains::CHI_INF_RAD * 2.0 / PI * (k_path * e_py).atan();
                (chi_d, 0.0)
            }
            PathTarget::Orbit {
                center_ne_m,
                radius_m,
                clockwise,
            } => {
                let rel = p - center_ne_m;
                let d = rel.norm();
                let lambda = if clockwise { 1.0 } else { -1.0 };
                let gamma = if d > 1e-6 {
                    rel.y.atan2(rel.x)
                } else {
                    self.course_rad - lambda * FRAC_PI_2
                };
                // B&M eq. 10.14, with the on-circle turn rate lambda V / rho as feed-forward.
                let chi_d = gamma
                    + lambda * (FRAC_PI_2 + (gains::K_ORBIT * (d - radius_m) / radius_m).atan());
                let chi_d = self.course_rad + wrap_pi(chi_d - self.course_rad);
                (chi_d, lambda * self.speed_mps / d.max(radius_m))
            }
        }
    }

    /// Advances to `t_s` [s] following `target` at `speed_cmd_mps` towards `alt_cmd_m` (up).
    pub fn advance(
        &mut self,
        t_s: f64,
        target: &PathTarget,
        speed_cmd_mps: f64,
        alt_cmd_m: f64,
        lim: &LeaderLimits,
    ) {
        let total = t_s - self.t_s;
        if !(total.is_finite() && total > 0.0) {
            return;
        }
        let n = (total / MAX_SUBSTEP_S).ceil().max(1.0) as usize;
        let dt = total / n as f64;
        let speed_cmd = if speed_cmd_mps.is_finite() {
            speed_cmd_mps.max(lim.speed_min_mps)
        } else {
            self.speed_mps
        };
        for _ in 0..n {
            self.substep(dt, target, speed_cmd, alt_cmd_m, lim);
        }
        self.t_s = t_s;
    }

    fn substep(
        &mut self,
        dt: f64,
        target: &PathTarget,
        speed_cmd: f64,
        alt_cmd: f64,
        lim: &LeaderLimits,
    ) {
        // Lateral: course loop -> bank command -> first-order bank with a rate limit.
        let (chi_d, chi_rate_ff) = self.desired_course(target, lim);
        let chi_rate_cmd = gains::K_COURSE_PS * (chi_d - self.course_rad) + chi_rate_ff;
        let bank_cmd = (self.speed_mps * chi_rate_cmd / G0_MPS2)
            .atan()
            .clamp(-lim.bank_max_rad, lim.bank_max_rad);
        self.bank_rate_radps = ((bank_cmd - self.bank_rad) / gains::TAU_BANK_S)
            .clamp(-lim.bank_rate_max_radps, lim.bank_rate_max_radps);
        // Speed: rate command from the error, acceleration with bounded jerk.
        let acc_des = (gains::K_SPEED_PS * (speed_cmd - self.speed_mps))
            .clamp(-lim.speed_acc_max_mps2, lim.speed_acc_max_mps2);
        self.speed_jerk_mps3 = ((acc_des - self.speed_rate_mps2) / gains::TAU_SPEED_ACC_S)
            .clamp(-lim.speed_jerk_max_mps3, lim.speed_jerk_max_mps3);
        // Altitude: climb-rate command bounded by the climb/descent limits, then acceleration
        // and jerk bounded.
        let alt_cmd = if alt_cmd.is_finite() {
            alt_cmd
        } else {
            self.alt_m
        };
        let rate_des = (gains::K_ALT_PS * (alt_cmd - self.alt_m))
            .clamp(-lim.max_descent_mps, lim.max_climb_mps);
        let vacc_des = ((rate_des - self.alt_rate_mps) / gains::TAU_CLIMB_S)
            .clamp(-lim.vert_acc_max_mps2, lim.vert_acc_max_mps2);
        self.alt_jerk_mps3 = ((vacc_des - self.alt_acc_mps2) / gains::TAU_VACC_S)
            .clamp(-lim.vert_jerk_max_mps3, lim.vert_jerk_max_mps3);

        // Semi-implicit Euler: rates first, then the states they drive.
        self.bank_rad =
            (self.bank_rad + self.bank_rate_radps * dt).clamp(-lim.bank_max_rad, lim.bank_max_rad);
        self.speed_rate_mps2 += self.speed_jerk_mps3 * dt;
        self.speed_mps = (self.speed_mps + self.speed_rate_mps2 * dt).max(lim.speed_min_mps);
        self.course_rad = wrap_pi(self.course_rad + self.course_rate_radps() * dt);
        self.pos_ne_m += self.tangent() * (self.speed_mps * dt);
        self.alt_acc_mps2 += self.alt_jerk_mps3 * dt;
        self.alt_rate_mps += self.alt_acc_mps2 * dt;
        self.alt_m += self.alt_rate_mps * dt;
    }

    /// Keeps the leader on the vehicle `v` for a flight by airspeed (a landing's loiter-down
    /// and final): within `max_along_m` [m] of it along the leader's course (when the vehicle
    /// is further ahead or behind, the leader moves along its tangent by the excess) and its
    /// speed within `max_speed_diff_mps` [m/s] of the vehicle's horizontal ground speed. The
    /// position loop then never sees a large along-track error or speed error: it is not asked
    /// to fall back onto a leader it overran (flying slower than the approach speed), nor to
    /// follow a leader that slows faster than the aircraft can at idle in a descent (the
    /// deceleration demand then saturates the loop and leaves nothing for the turn).
    pub fn hold_on(&mut self, v: &PosVel, max_along_m: f64, max_speed_diff_mps: f64) {
        let t = self.tangent();
        let d = (v.pos_ned_m.xy() - self.pos_ne_m).dot(&t);
        let max = max_along_m.max(0.0);
        if d > max {
            self.pos_ne_m += t * (d - max);
        } else if d < -max {
            self.pos_ne_m += t * (d + max);
        }
        let gs = v.vel_ned_mps.xy().norm();
        let dv = max_speed_diff_mps.max(0.0);
        let lo = (gs - dv).max(0.0);
        let clamped = self.speed_mps.clamp(lo, gs + dv);
        if clamped != self.speed_mps {
            self.speed_mps = clamped;
            self.speed_rate_mps2 = 0.0;
            self.speed_jerk_mps3 = 0.0;
        }
    }

    /// The reference: the leader's position and its first three derivatives, NED.
    pub fn reference(&self) -> Reference {
        let (s, c) = self.course_rad.sin_cos();
        let t = Vector2::new(c, s);
        let n = Vector2::new(-s, c);
        let v = self.speed_mps;
        let vd = self.speed_rate_mps2;
        let w = self.course_rate_radps();
        let sec2 = 1.0 + self.bank_rad.tan().powi(2);
        let wd = G0_MPS2 * sec2 * self.bank_rate_radps / v - w * vd / v;
        let acc = t * vd + n * (v * w);
        let jerk = t * (self.speed_jerk_mps3 - v * w * w) + n * (2.0 * vd * w + v * wd);
        Reference {
            pos_ned_m: Vector3::new(self.pos_ne_m.x, self.pos_ne_m.y, -self.alt_m),
            vel_ned_mps: Vector3::new(v * c, v * s, -self.alt_rate_mps),
            acc_ned_mps2: Vector3::new(acc.x, acc.y, -self.alt_acc_mps2),
            jerk_ned_mps3: Vector3::new(jerk.x, jerk.y, -self.alt_jerk_mps3),
        }
    }
}

/// What the vehicle measures of the air, for the sources that fly an airspeed (a landing's
/// loiter-down and final).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AirData {
    /// True airspeed [m/s]; 0 when not measured (then speeds are flown as ground speeds).
    pub airspeed_mps: f64,
    /// Horizontal wind, north-east [m/s] (low-passed).
    pub wind_ne_mps: Vector2<f64>,
}

impl AirData {
    /// The leader's speed command that flies the airspeed `target_mps` [m/s] with the vehicle
    /// `v`: its horizontal ground speed plus the airspeed error, so the leader (its speed held
    /// near the vehicle's by [`Leader::hold_on`]) runs ahead of a slow aircraft and behind a
    /// fast one whatever the wind; the leader's bounded speed rate filters the gusts. Without an
    /// airspeed, `target_mps` itself (a ground speed).
    pub fn speed_cmd_mps(&self, target_mps: f64, v: &PosVel) -> f64 {
        if self.airspeed_mps > 0.0 && self.airspeed_mps.is_finite() {
            (v.vel_ned_mps.xy().norm() + target_mps - self.airspeed_mps).max(0.0)
        } else {
            target_mps
        }
    }
}

/// Progress around a loiter circle: "on the circle" once the leader is within 5 % of the radius
/// (at least 5 m) of it and flying along it within 20 deg; then the angle swept is counted.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct OrbitProgress {
    /// Time the leader got onto the circle [s].
    pub on_since_s: Option<f64>,
    /// Angle swept since then [rad] (in the loiter's direction).
    pub swept_rad: f64,
    last_bearing_rad: Option<f64>,
}

impl OrbitProgress {
    /// Updates with the leader's state on `target` (an `Orbit`); returns whether it is on the
    /// circle (from now on).
    pub fn update(&mut self, leader: &Leader, target: &PathTarget) -> bool {
        let PathTarget::Orbit {
            center_ne_m,
            radius_m,
            clockwise,
        } = *target
        else {
            return false;
        };
        let rel = leader.pos_ne_m - center_ne_m;
        let bearing = rel.y.atan2(rel.x);
        let lambda = if clockwise { 1.0 } else { -1.0 };
        if self.on_since_s.is_none() {
            let tangent_course = bearing + lambda * FRAC_PI_2;
            let aligned = wrap_pi(leader.course_rad - tangent_course).abs() < 20f64.to_radians();
            if (rel.norm() - radius_m).abs() <= (0.05 * radius_m).max(5.0) && aligned {
                self.on_since_s = Some(leader.t_s);
                self.last_bearing_rad = Some(bearing);
            }
            return self.on_since_s.is_some();
        }
        if let Some(b0) = self.last_bearing_rad {
            self.swept_rad += lambda * wrap_pi(bearing - b0);
        }
        self.last_bearing_rad = Some(bearing);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> LeaderLimits {
        LeaderLimits::new(45f64.to_radians(), 4.0, 6.0)
    }

    fn start(v: f64, course: f64) -> Leader {
        Leader::from_pos_vel(
            &PosVel {
                pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
                vel_ned_mps: Vector3::new(v * course.cos(), v * course.sin(), 0.0),
            },
            0.0,
            &lim(),
        )
    }

    #[test]
    fn converges_onto_a_line_and_holds_it() {
        let mut l = start(25.0, 0.0);
        // Line heading east, 200 m north of us.
        let target = PathTarget::Line {
            from_ne_m: Vector2::new(200.0, 0.0),
            to_ne_m: Vector2::new(200.0, 1000.0),
        };
        let mut peak_lat = 0.0f64;
        for k in 1..=12_000 {
            l.advance(k as f64 * 0.01, &target, 25.0, 100.0, &lim());
            let r = l.reference();
            let n = Vector2::new(-l.course_rad.sin(), l.course_rad.cos());
            peak_lat = peak_lat.max(
                Vector2::new(r.acc_ned_mps2.x, r.acc_ned_mps2.y)
                    .dot(&n)
                    .abs(),
            );
        }
        assert!((l.pos_ne_m.x - 200.0).abs() < 0.5, "{}", l.pos_ne_m);
        assert!(wrap_pi(l.course_rad - FRAC_PI_2).abs() < 0.01);
        assert!(
            peak_lat <= G0_MPS2 * 45f64.to_radians().tan() + 1e-9,
            "{peak_lat}"
        );
    }

    #[test]
    fn orbit_radius_and_direction() {
        let mut l = start(20.0, 0.0);
        let target = PathTarget::Orbit {
            center_ne_m: Vector2::new(500.0, 300.0),
            radius_m: 120.0,
            clockwise: false,
        };
        let mut prog = OrbitProgress::default();
        for k in 1..=20_000 {
            l.advance(k as f64 * 0.01, &target, 20.0, 100.0, &lim());
            prog.update(&l, &target);
        }
        let d = (l.pos_ne_m - Vector2::new(500.0, 300.0)).norm();
        assert!((d - 120.0).abs() < 1.0, "{d}");
        assert!(prog.on_since_s.is_some());
        assert!(
            prog.swept_rad > 2.0 * PI,
            "counter-clockwise sweep counted positive"
        );
        // Counter-clockwise: the course is the bearing minus 90 deg.
        let rel = l.pos_ne_m - Vector2::new(500.0, 300.0);
        let want = rel.y.atan2(rel.x) - FRAC_PI_2;
        assert!(wrap_pi(l.course_rad - want).abs() < 0.05);
    }

    /// An aircraft that cannot slow down (50 m/s at idle in a descent) following a leader told
    /// to fly 38 m/s: without the hold the aircraft is soon 100 m and more ahead of it; with it
    /// the leader is at most the hold's distance and speed away from the aircraft, whichever
    /// way the aircraft deviates.
    #[test]
    fn hold_on_bounds_the_along_track_and_speed_errors() {
        let mut l = start(50.0, 0.0);
        let line = PathTarget::Line {
            from_ne_m: Vector2::new(0.0, 0.0),
            to_ne_m: Vector2::new(10_000.0, 0.0),
        };
        let mut v = PosVel {
            pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
        };
        let dt = 0.01;
        for k in 1..=3000 {
            let t = k as f64 * dt;
            // 30 s: 10 s at 50 m/s, then 10 s crawling at 30 m/s, then 10 s at 50 again.
            let speed = if (10.0..20.0).contains(&t) {
                30.0
            } else {
                50.0
            };
            v.vel_ned_mps.x = speed;
            v.pos_ned_m.x += speed * dt;
            l.advance(t, &line, 38.0, 100.0, &lim());
            l.hold_on(&v, 5.0, 3.0);
            let along = v.pos_ned_m.x - l.pos_ne_m.x;
            assert!(along.abs() <= 5.0 + 1e-9, "{t}: {along} m");
            assert!(
                (l.speed_mps - speed).abs() <= 3.0 + 1e-9,
                "{t}: {}",
                l.speed_mps
            );
            // What the reference reports is the held state.
            let r = l.reference();
            assert!((r.pos_ned_m.x - l.pos_ne_m.x).abs() < 1e-9);
        }
    }

    #[test]
    fn the_approach_speed_command_flies_the_airspeed_whatever_the_wind() {
        let v = |gs: f64| PosVel {
            pos_ned_m: Vector3::zeros(),
            vel_ned_mps: Vector3::new(gs, 0.0, 0.0),
        };
        // 8 m/s of tailwind: 46 m/s over the ground at 38 m/s through the air; asked for
        // 42 m/s of airspeed, the leader is to fly 4 m/s faster over the ground.
        let tail = AirData {
            airspeed_mps: 38.0,
            wind_ne_mps: Vector2::new(8.0, 0.0),
        };
        assert!((tail.speed_cmd_mps(42.0, &v(46.0)) - 50.0).abs() < 1e-12);
        // A fast aircraft is slowed: 50 m/s of airspeed, asked 42.
        let fast = AirData {
            airspeed_mps: 50.0,
            ..AirData::default()
        };
        assert!((fast.speed_cmd_mps(42.0, &v(50.0)) - 42.0).abs() < 1e-12);
        // No air data: the target is a ground speed, as every other source flies.
        assert_eq!(AirData::default().speed_cmd_mps(42.0, &v(30.0)), 42.0);
    }

    #[test]
    fn climb_rate_and_speed_changes_are_bounded() {
        let mut l = start(20.0, 0.0);
        let target = PathTarget::Line {
            from_ne_m: Vector2::new(0.0, 0.0),
            to_ne_m: Vector2::new(1.0, 0.0),
        };
        let (mut peak_climb, mut peak_acc) = (0.0f64, 0.0f64);
        for k in 1..=8_000 {
            l.advance(k as f64 * 0.01, &target, 30.0, 250.0, &lim());
            let r = l.reference();
            peak_climb = peak_climb.max(-r.vel_ned_mps.z);
            peak_acc = peak_acc.max(r.acc_ned_mps2.x.abs());
        }
        // The commanded rate is clamped; the realised rate's overshoot (bounded jerk) stays
        // under 0.1 % (measured 4.0021 m/s of 4).
        assert!(
            peak_climb <= 4.0 * 1.001 && peak_climb > 3.9,
            "{peak_climb}"
        );
        assert!(peak_acc <= 1.0 + 1e-9, "{peak_acc}");
        assert!((l.alt_m - 250.0).abs() < 0.5, "{}", l.alt_m);
        assert!((l.speed_mps - 30.0).abs() < 0.05, "{}", l.speed_mps);
    }

    #[test]
    fn reference_derivatives_are_consistent() {
        let mut l = start(25.0, 0.3);
        let target = PathTarget::Orbit {
            center_ne_m: Vector2::new(100.0, 100.0),
            radius_m: 90.0,
            clockwise: true,
        };
        l.advance(20.0, &target, 28.0, 130.0, &lim());
        let dt = 0.001;
        let a = l.reference();
        let mut l2 = l;
        l2.advance(20.0 + dt, &target, 28.0, 130.0, &lim());
        let b = l2.reference();
        let fd_v = (b.pos_ned_m - a.pos_ned_m) / dt;
        let fd_a = (b.vel_ned_mps - a.vel_ned_mps) / dt;
        assert!((fd_v - (a.vel_ned_mps + b.vel_ned_mps) / 2.0).norm() < 1e-2);
        assert!(
            (fd_a - (a.acc_ned_mps2 + b.acc_ned_mps2) / 2.0).norm() < 0.05,
            "{fd_a} {}",
            a.acc_ned_mps2
        );
    }
}
