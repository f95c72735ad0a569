//! The runway takeoff (pure), in the phases of PX4's `RunwayTakeoff` state machine:
//!
//! 1. **Throttle ramp** (RWTO_RAMP_TIME): the throttle rises linearly from 0 to RWTO_MAX_THR; the
//!    aircraft is steered on the takeoff line by the ground-roll controller, wings level, pitch
//!    at RWTO_PSP.
//! 2. **Clamped to the runway**: full takeoff throttle, the same steering and pitch, until the
//!    airspeed reaches the rotation speed (RWTO_ROT_AIRSPD; unset: 0.9 x FW_TKO_AIRSPD, PX4's
//!    rule).
//! 3. **Rotation** (ours: PX4 starts its climb-out here with the pitch constraints ramped in over
//!    RWTO_ROT_TIME): still on the wheels, the pitch setpoint ramps from RWTO_PSP to the takeoff
//!    pitch FW_TKO_PITCH_MIN over RWTO_ROT_TIME, steering on, until the aircraft is
//!    [`LIFTOFF_HEIGHT_M`] above where it started.
//! 4. **Climb-out** (PX4's TECS climb-out: takeoff throttle, the airspeed held by the climb):
//!    airborne, the NDSC cascade flies a position reference whose along-track part is the
//!    aircraft's own (the throttle is RWTO_MAX_THR, [`TakeoffStep::takeoff_throttle`], so
//!    nothing is asked along the track), whose cross-track part is a virtual leader started at
//!    the aircraft and converging onto the takeoff line, and whose height climbs at a rate
//!    scheduled on the airspeed margin ([`climb_rate_mps`]): FW_T_CLMB_MAX at or above
//!    FW_TKO_AIRSPD, nothing at or below FW_AIRSPD_MIN, linear between, so a heavy or draggy
//!    aircraft that cannot climb at the full rate climbs slower instead of losing speed. The
//!    height reference stays within [`CLIMB_LEASH_M`] of the aircraft. Until the aircraft is
//!    within FW_CLMBOUT_DIFF of the takeoff altitude (PX4's clearance altitude).
//! 5. **Done**: the navigator hands over (the mission's next item, or the climb-then-loiter of
//!    `super::takeoff` after a command or AUTO.TAKEOFF).
//!
//! **Abort** (ours; PX4's runway takeoff has none, its failure detector stops the engine on an
//! attitude failure; ArduPlane's TKOFF_TIMEOUT disarms when the ground speed does not build):
//! on the wheels, before the aircraft is airborne, when it is farther than
//! [`RunwayTakeoffParams::abort_cross_track_m`] from the takeoff line or its heading more than
//! [`RunwayTakeoffParams::abort_heading_rad`] from the line's course, the takeoff is
//! **Aborted**: idle, full brake, steering on the line; **AbortStopped** once slower than
//! [`ABORT_STOPPED_MPS`] (the navigator parks and the autopilot disarms).
//!
//! Phases 1-3 and the abort emit a [`GroundRoll`] (the ground-roll controller flies them); 4 a
//! [`Reference`].

use nalgebra::{Vector2, Vector3};

use super::mission::NavParams;
use super::path::{Leader, PathTarget, PosVel};
use super::runway::{wrap_pi, GroundRoll, GroundThrottle};
use super::Reference;

/// The aircraft counts as airborne (the cascade takes over) this high above its height at the
/// start of the takeoff [m] (ours: clear of the gear's travel with margin; PX4's analogue is the
/// wheel-controller height RWTO_WHEEL_HGT of newer versions).
pub const LIFTOFF_HEIGHT_M: f64 = 2.0;

/// The climb-out's height reference stays within this of the aircraft's height [m] (ours: the
/// position loop's vertical error, and with it the pull-up it asks for, stays bounded when the
/// aircraft climbs slower than the schedule).
pub const CLIMB_LEASH_M: f64 = 3.0;

/// Time constant of the airspeed low-pass the climb schedule reads [s] (ours: turbulence
/// moves the airspeed by metres per second within a second; the climb should follow the
/// aircraft's energy, not each gust).
pub const CLIMB_AIRSPEED_TAU_S: f64 = 1.0;

/// Time constant of the climb-rate reference's response to the schedule [s] (ours).
pub const CLIMB_RATE_TAU_S: f64 = 1.0;

/// The climb-out's leader banks at most [`CLIMB_BANK_LOW_RAD`] at lift-off, rising linearly to
/// [`CLIMB_BANK_MAX_RAD`] at this height above the start [m] (ours, after ArduPlane's
/// TKOFF_LVL_ALT, wings level to 10 m, and PX4's former RWTO_MAX_ROLL, 25 deg).
pub const CLIMB_BANK_FULL_HEIGHT_M: f64 = 15.0;
/// The leader's bank limit at lift-off [rad] (5 deg).
pub const CLIMB_BANK_LOW_RAD: f64 = 0.087_266_462_599_716_48;
/// The leader's bank limit in the climb-out [rad] (25 deg, PX4's former RWTO_MAX_ROLL).
pub const CLIMB_BANK_MAX_RAD: f64 = 0.436_332_312_998_582_4;

/// An aborted takeoff counts as stopped below this ground speed [m/s] (the landing's roll-out
/// uses the same).
pub const ABORT_STOPPED_MPS: f64 = 0.5;

/// The abort's wheel brake [0, 1] (full).
pub const ABORT_BRAKE: f64 = 1.0;

/// The climb-out's climb-rate schedule [m/s]: `max_climb_mps` at or above `v_takeoff_mps`,
/// 0 at or below `v_min_mps`, linear between (an airspeed margin below the takeoff airspeed
/// trades climb for speed, as TECS's airspeed priority does). With `v_takeoff_mps` not above
/// `v_min_mps` it is a step at `v_takeoff_mps`.
pub fn climb_rate_mps(
    airspeed_mps: f64,
    v_min_mps: f64,
    v_takeoff_mps: f64,
    max_climb_mps: f64,
) -> f64 {
    if !airspeed_mps.is_finite() {
        return 0.0;
    }
    let f = if v_takeoff_mps > v_min_mps {
        ((airspeed_mps - v_min_mps) / (v_takeoff_mps - v_min_mps)).clamp(0.0, 1.0)
    } else if airspeed_mps >= v_takeoff_mps {
        1.0
    } else {
        0.0
    };
    f * max_climb_mps.max(0.0)
}

/// The takeoff's settings (RWTO_*, FW_TKO_*, FW_CLMBOUT_DIFF, resolved).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayTakeoffParams {
    /// RWTO_RAMP_TIME [s].
    pub ramp_time_s: f64,
    /// RWTO_MAX_THR [0, 1].
    pub max_throttle: f64,
    /// RWTO_PSP: pitch on the ground roll [rad].
    pub roll_pitch_rad: f64,
    /// Rotation airspeed [m/s] (RWTO_ROT_AIRSPD, or 0.9 x the takeoff airspeed).
    pub rotation_airspeed_mps: f64,
    /// Takeoff (climb-out) airspeed [m/s] (FW_TKO_AIRSPD, or FW_AIRSPD_MIN).
    pub takeoff_airspeed_mps: f64,
    /// FW_TKO_PITCH_MIN: pitch of the rotation [rad].
    pub takeoff_pitch_rad: f64,
    /// RWTO_ROT_TIME [s].
    pub rotation_time_s: f64,
    /// FW_CLMBOUT_DIFF [m].
    pub climbout_diff_m: f64,
    /// FW_AIRSPD_MIN: the climb-out does not climb at or below it [m/s].
    pub airspeed_min_mps: f64,
    /// Abort on the wheels beyond this distance from the takeoff line [m].
    pub abort_cross_track_m: f64,
    /// Abort on the wheels beyond this heading error from the line's course [rad].
    pub abort_heading_rad: f64,
}

/// Abort bound on the heading error [deg] (ours: on the roll the heading stays within a few
/// degrees of the line even in an 8 m/s crosswind; 15 deg is the line-up tolerance the
/// autopilot's RUNWAY_ALIGN uses).
pub const ABORT_HEADING_DEG: f64 = 15.0;

/// Abort bound on the cross-track error for a runway of `width_m` [m]: the runway's half-width
/// less [`ABORT_EDGE_MARGIN_M`], at least 2 m (ours: room for the main wheels, 1.3 m either
/// side of the centre line on the Cessna 182, and for the swerve while braking).
pub fn abort_cross_track_m(width_m: f64) -> f64 {
    (0.5 * width_m - ABORT_EDGE_MARGIN_M).max(2.0)
}

/// The runway edge margin of [`abort_cross_track_m`] [m].
pub const ABORT_EDGE_MARGIN_M: f64 = 5.0;

/// The cross-track abort bound without a runway (the takeoff line from the aircraft) [m]
/// (ours: the bound of a 30 m runway).
pub const ABORT_CROSS_TRACK_NO_RUNWAY_M: f64 = 10.0;

impl Default for RunwayTakeoffParams {
    /// PX4's defaults, with the airspeeds of ndscd's FW_AIRSPD_MIN (35 m/s).
    fn default() -> Self {
        Self {
            ramp_time_s: 2.0,
            max_throttle: 1.0,
            roll_pitch_rad: 0.0,
            rotation_airspeed_mps: 31.5,
            takeoff_airspeed_mps: 35.0,
            takeoff_pitch_rad: 10f64.to_radians(),
            rotation_time_s: 1.0,
            climbout_diff_m: 10.0,
            airspeed_min_mps: 35.0,
            abort_cross_track_m: ABORT_CROSS_TRACK_NO_RUNWAY_M,
            abort_heading_rad: ABORT_HEADING_DEG.to_radians(),
        }
    }
}

/// A phase of the runway takeoff.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunwayTakeoffPhase {
    ThrottleRamp,
    ClampedToRunway,
    Rotation,
    Climbout,
    Done,
    /// Aborted on the wheels: idle, full brake, steering on the line.
    Aborted,
    /// The aborted takeoff has stopped.
    AbortStopped,
}

impl RunwayTakeoffPhase {
    /// Whether the phase rolls on the wheels (the ground-roll controller flies it).
    pub fn on_ground(self) -> bool {
        matches!(
            self,
            RunwayTakeoffPhase::ThrottleRamp
                | RunwayTakeoffPhase::ClampedToRunway
                | RunwayTakeoffPhase::Rotation
                | RunwayTakeoffPhase::Aborted
                | RunwayTakeoffPhase::AbortStopped
        )
    }

    /// For the texts.
    pub fn name(self) -> &'static str {
        match self {
            RunwayTakeoffPhase::ThrottleRamp => "throttle ramp",
            RunwayTakeoffPhase::ClampedToRunway => "ground roll",
            RunwayTakeoffPhase::Rotation => "rotation",
            RunwayTakeoffPhase::Climbout => "climb-out",
            RunwayTakeoffPhase::Done => "done",
            RunwayTakeoffPhase::Aborted => "aborted",
            RunwayTakeoffPhase::AbortStopped => "aborted, stopped",
        }
    }
}

/// What one step asks to fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TakeoffStep {
    /// The position reference (on the ground: the aircraft itself, so the cascade's errors stay
    /// zero while it is not flown).
    pub reference: Reference,
    /// On the wheels: the ground roll to fly.
    pub ground: Option<GroundRoll>,
    /// The phase entered on this step, if any.
    pub entered: Option<RunwayTakeoffPhase>,
    /// Airborne in the climb-out: the throttle is RWTO_MAX_THR (PX4's climb-out), replacing the
    /// cascade's.
    pub takeoff_throttle: bool,
}

/// Why a takeoff was aborted (for the text).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AbortReason {
    /// This far from the takeoff line [m] (positive right of it).
    CrossTrack(f64),
    /// This heading error from the line's course [rad].
    Heading(f64),
}

impl std::fmt::Display for AbortReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AbortReason::CrossTrack(e) => write!(f, "{:.1} m off the centre line", e.abs()),
            AbortReason::Heading(h) => write!(f, "heading {:.0} deg off", h.abs().to_degrees()),
        }
    }
}

/// The climb-out's state: the cross-track leader and the height reference.
#[derive(Clone, Copy, Debug)]
struct Climb {
    leader: Leader,
    /// Height reference (up) [m], its rate [m/s] and acceleration [m/s^2].
    h_m: f64,
    w_mps: f64,
    a_mps2: f64,
    /// The low-passed airspeed [m/s] and the time of the last step [s].
    airspeed_f_mps: f64,
    t_s: f64,
}

/// The runway takeoff generator.
#[derive(Clone, Debug)]
pub struct RunwayTakeoff {
    phase: RunwayTakeoffPhase,
    phase_since_s: f64,
    /// A point of the takeoff line and its course [rad].
    from_ne_m: Vector2<f64>,
    course_rad: f64,
    start_alt_up_m: f64,
    target_alt_up_m: f64,
    climb: Option<Climb>,
    abort: Option<AbortReason>,
    nav: NavParams,
    p: RunwayTakeoffParams,
}

impl RunwayTakeoff {
    /// Starts at `t_s` [s] with the aircraft at `pv`, on the line through `from_ne_m` on
    /// `course_rad` [rad], climbing to `target_alt_up_m` [m up].
    pub fn new(
        t_s: f64,
        pv: &PosVel,
        from_ne_m: Vector2<f64>,
        course_rad: f64,
        target_alt_up_m: f64,
        nav: NavParams,
        p: RunwayTakeoffParams,
    ) -> Self {
        Self {
            phase: RunwayTakeoffPhase::ThrottleRamp,
            phase_since_s: t_s,
            from_ne_m,
            course_rad,
            start_alt_up_m: -pv.pos_ned_m.z,
            target_alt_up_m,
            climb: None,
            abort: None,
            nav,
            p,
        }
    }

    /// The phase flown.
    pub fn phase(&self) -> RunwayTakeoffPhase {
        self.phase
    }

    /// The takeoff line's course [rad].
    pub fn course_rad(&self) -> f64 {
        self.course_rad
    }

    /// The takeoff altitude [m up].
    pub fn target_alt_up_m(&self) -> f64 {
        self.target_alt_up_m
    }

    /// Why the takeoff was aborted, once it was.
    pub fn abort_reason(&self) -> Option<AbortReason> {
        self.abort
    }

    /// The abort criteria on the wheels at `pv` with heading `heading_rad` [rad].
    fn abort_check(&self, pv: &PosVel, heading_rad: f64) -> Option<AbortReason> {
        let (s, c) = self.course_rad.sin_cos();
        let rel = pv.pos_ned_m.xy() - self.from_ne_m;
        let e = -s * rel.x + c * rel.y;
        let dpsi = wrap_pi(heading_rad - self.course_rad);
        // A non-finite position aborts too.
        if e.is_nan() || e.abs() > self.p.abort_cross_track_m {
            Some(AbortReason::CrossTrack(e))
        } else if heading_rad.is_finite() && dpsi.abs() > self.p.abort_heading_rad {
            Some(AbortReason::Heading(dpsi))
        } else {
            None
        }
    }

    fn enter(&mut self, phase: RunwayTakeoffPhase, t_s: f64) -> Option<RunwayTakeoffPhase> {
        self.phase = phase;
        self.phase_since_s = t_s;
        Some(phase)
    }

    fn roll(&self, throttle: f64, pitch_rad: f64) -> GroundRoll {
        GroundRoll {
            from_ne_m: self.from_ne_m,
            course_rad: self.course_rad,
            throttle: GroundThrottle::Fixed(throttle),
            brake: 0.0,
            pitch_rad,
            heading_rate_max_radps: None,
        }
    }

    /// Advances to `t_s` [s] with the aircraft at `pv`, `airspeed_mps` [m/s] and heading
    /// `heading_rad` [rad].
    pub fn step(
        &mut self,
        t_s: f64,
        pv: &PosVel,
        airspeed_mps: f64,
        heading_rad: f64,
    ) -> TakeoffStep {
        use RunwayTakeoffPhase as P;
        let mut entered = None;
        let height = -pv.pos_ned_m.z - self.start_alt_up_m;
        // Transitions first (each judged on this tick's state), then the output of the phase.
        // Before the rotation only: once rotating, the wheels unload and the takeoff is
        // committed (an idle, braked aircraft floating a metre up would fall onto the runway).
        if matches!(self.phase, P::ThrottleRamp | P::ClampedToRunway) {
            if let Some(why) = self.abort_check(pv, heading_rad) {
                self.abort = Some(why);
                entered = self.enter(P::Aborted, t_s);
            }
        }
        if self.phase == P::ThrottleRamp && t_s - self.phase_since_s >= self.p.ramp_time_s {
            entered = self.enter(P::ClampedToRunway, t_s);
        }
        if self.phase == P::ClampedToRunway && airspeed_mps >= self.p.rotation_airspeed_mps {
            entered = self.enter(P::Rotation, t_s);
        }
        if self.phase == P::Rotation && height >= LIFTOFF_HEIGHT_M {
            entered = self.enter(P::Climbout, t_s);
            let lim = &self.nav.limits;
            self.climb = Some(Climb {
                leader: Leader::from_pos_vel(pv, t_s, lim),
                h_m: -pv.pos_ned_m.z,
                w_mps: -pv.vel_ned_mps.z,
                a_mps2: 0.0,
                airspeed_f_mps: airspeed_mps,
                t_s,
            });
        }
        if self.phase == P::Climbout
            && -pv.pos_ned_m.z >= self.target_alt_up_m - self.p.climbout_diff_m
        {
            entered = self.enter(P::Done, t_s);
        }
        // Stopped: judged from the step after the abort's (each phase is said once).
        if self.phase == P::Aborted
            && entered.is_none()
            && pv.vel_ned_mps.xy().norm() < ABORT_STOPPED_MPS
        {
            entered = self.enter(P::AbortStopped, t_s);
        }
        let here = Reference {
            pos_ned_m: pv.pos_ned_m,
            vel_ned_mps: pv.vel_ned_mps,
            ..Reference::default()
        };
        let (reference, ground) = match self.phase {
            P::ThrottleRamp => {
                let ramp = ((t_s - self.phase_since_s) / self.p.ramp_time_s).clamp(0.0, 1.0);
                (
                    here,
                    Some(self.roll(ramp * self.p.max_throttle, self.p.roll_pitch_rad)),
                )
            }
            P::ClampedToRunway => (
                here,
                Some(self.roll(self.p.max_throttle, self.p.roll_pitch_rad)),
            ),
            P::Rotation => {
                let s = ((t_s - self.phase_since_s) / self.p.rotation_time_s).clamp(0.0, 1.0);
                let pitch =
                    self.p.roll_pitch_rad + s * (self.p.takeoff_pitch_rad - self.p.roll_pitch_rad);
                (here, Some(self.roll(self.p.max_throttle, pitch)))
            }
            P::Aborted | P::AbortStopped => (
                here,
                Some(GroundRoll {
                    throttle: GroundThrottle::Speed(0.0),
                    brake: ABORT_BRAKE,
                    ..self.roll(0.0, self.p.roll_pitch_rad)
                }),
            ),
            P::Climbout | P::Done => (self.climb_reference(t_s, pv, airspeed_mps), None),
        };
        TakeoffStep {
            reference,
            ground,
            entered,
            takeoff_throttle: self.phase == P::Climbout,
        }
    }

    /// The climb-out's reference (module doc, phase 4).
    fn climb_reference(&mut self, t_s: f64, pv: &PosVel, airspeed_mps: f64) -> Reference {
        let mut lim = self.nav.limits;
        // Wings nearly level close to the runway (a wing tip of the Cessna 182 is 5.5 m out:
        // 10 deg of bank lowers it by 1 m), the full bank from CLIMB_BANK_FULL_HEIGHT_M up.
        let height = -pv.pos_ned_m.z - self.start_alt_up_m;
        let f = ((height - LIFTOFF_HEIGHT_M) / (CLIMB_BANK_FULL_HEIGHT_M - LIFTOFF_HEIGHT_M))
            .clamp(0.0, 1.0);
        lim.bank_max_rad = lim
            .bank_max_rad
            .min(CLIMB_BANK_LOW_RAD + f * (CLIMB_BANK_MAX_RAD - CLIMB_BANK_LOW_RAD));
        let along = Vector2::new(self.course_rad.cos(), self.course_rad.sin());
        let right = Vector2::new(-along.y, along.x);
        let target = PathTarget::Line {
            from_ne_m: self.from_ne_m,
            to_ne_m: self.from_ne_m + along * 10_000.0,
        };
        let c = self.climb.get_or_insert_with(|| Climb {
            leader: Leader::from_pos_vel(pv, t_s, &lim),
            h_m: -pv.pos_ned_m.z,
            w_mps: -pv.vel_ned_mps.z,
            a_mps2: 0.0,
            airspeed_f_mps: airspeed_mps,
            t_s,
        });
        let dt = t_s - c.t_s;
        let h = -pv.pos_ned_m.z;
        if dt.is_finite() && dt > 0.0 {
            c.t_s = t_s;
            if airspeed_mps.is_finite() {
                let k = (dt / CLIMB_AIRSPEED_TAU_S).min(1.0);
                c.airspeed_f_mps += k * (airspeed_mps - c.airspeed_f_mps);
            }
            let w_cmd = climb_rate_mps(
                c.airspeed_f_mps,
                self.p.airspeed_min_mps,
                self.p.takeoff_airspeed_mps,
                lim.max_climb_mps,
            );
            // Towards the scheduled rate, the vertical acceleration bounded by the leader's.
            c.a_mps2 = ((w_cmd - c.w_mps) / CLIMB_RATE_TAU_S)
                .clamp(-lim.vert_acc_max_mps2, lim.vert_acc_max_mps2);
            c.w_mps += c.a_mps2 * dt;
            c.h_m += c.w_mps * dt;
            // Never above the takeoff altitude.
            if c.h_m >= self.target_alt_up_m {
                c.h_m = self.target_alt_up_m;
                c.w_mps = c.w_mps.min(0.0);
                c.a_mps2 = c.a_mps2.min(0.0);
            }
            // The leader flies the line at the aircraft's speed along it: only its cross-track
            // state is used.
            let v_along = pv.vel_ned_mps.xy().dot(&along);
            c.leader
                .advance(t_s, &target, v_along, c.leader.alt_m, &lim);
        }
        // The leash, after the step (so it also holds at the first one).
        c.h_m = c.h_m.clamp(h - CLIMB_LEASH_M, h + CLIMB_LEASH_M);
        let l = c.leader.reference();
        let rel = pv.pos_ned_m.xy() - self.from_ne_m;
        let s = rel.dot(&along);
        let s_dot = pv.vel_ned_mps.xy().dot(&along);
        let e = (l.pos_ned_m.xy() - self.from_ne_m).dot(&right);
        let p = self.from_ne_m + along * s + right * e;
        let v = along * s_dot + right * l.vel_ned_mps.xy().dot(&right);
        let a = right * l.acc_ned_mps2.xy().dot(&right);
        let j = right * l.jerk_ned_mps3.xy().dot(&right);
        Reference {
            pos_ned_m: Vector3::new(p.x, p.y, -c.h_m),
            vel_ned_mps: Vector3::new(v.x, v.y, -c.w_mps),
            acc_ned_mps2: Vector3::new(a.x, a.y, -c.a_mps2),
            jerk_ned_mps3: Vector3::new(j.x, j.y, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::path::LeaderLimits;
    use nalgebra::Vector3;

    fn nav() -> NavParams {
        NavParams {
            limits: LeaderLimits::new(20f64.to_radians(), 4.0, 4.0),
            ..NavParams::default()
        }
    }

    fn pv(n: f64, e: f64, up: f64, v_e: f64, v_up: f64) -> PosVel {
        PosVel {
            pos_ned_m: Vector3::new(n, e, -up),
            vel_ned_mps: Vector3::new(0.0, v_e, -v_up),
        }
    }

    /// The phases in PX4's order, each entered on its own condition; a crude point-mass
    /// "aircraft" accelerates on the runway, lifts off after rotation and climbs.
    #[test]
    fn phases_follow_ramp_speed_height_and_altitude() {
        use RunwayTakeoffPhase as P;
        let p = RunwayTakeoffParams::default();
        let east = 90f64.to_radians();
        let mut tk = RunwayTakeoff::new(
            0.0,
            &pv(0.0, 0.0, 1.0, 0.0, 0.0),
            Vector2::zeros(),
            east,
            101.0,
            nav(),
            p,
        );
        let (mut e, mut up, mut v, mut vz) = (0.0, 1.0, 0.0, 0.0);
        let mut seen = vec![(0.0, P::ThrottleRamp)];
        let dt = 0.01;
        for k in 1..=20_000 {
            let t = k as f64 * dt;
            let s = tk.step(t, &pv(0.0, e, up, v, vz), v, east);
            if let Some(ph) = s.entered {
                seen.push((t, ph));
            }
            match tk.phase() {
                P::ThrottleRamp => {
                    let g = s.ground.expect("on the wheels");
                    let GroundThrottle::Fixed(thr) = g.throttle else {
                        panic!()
                    };
                    assert!((thr - t / p.ramp_time_s).abs() < 1e-9, "ramp at {t}: {thr}");
                    assert_eq!(g.pitch_rad, p.roll_pitch_rad);
                }
                P::ClampedToRunway => {
                    let g = s.ground.expect("on the wheels");
                    assert_eq!(g.throttle, GroundThrottle::Fixed(1.0));
                    assert!(v < p.rotation_airspeed_mps + 0.1);
                }
                P::Rotation => {
                    assert!(s.ground.unwrap().pitch_rad <= p.takeoff_pitch_rad + 1e-12);
                }
                P::Aborted | P::AbortStopped => panic!("aborted on the centre line"),
                P::Climbout | P::Done => {
                    assert!(s.ground.is_none());
                    assert_eq!(s.takeoff_throttle, tk.phase() == P::Climbout);
                    // The reference follows the runway line and climbs.
                    assert!(
                        s.reference.pos_ned_m.x.abs() < 1.0,
                        "{}",
                        s.reference.pos_ned_m
                    );
                }
            }
            // The point mass: 2.5 m/s^2 along the runway; lifts 1.5 m/s once rotated for 1 s;
            // in the climb-out it flies the reference exactly.
            if tk.phase().on_ground() {
                v += 2.5
                    * dt
                    * if t > p.ramp_time_s {
                        1.0
                    } else {
                        t / p.ramp_time_s
                    };
                if tk.phase() == P::Rotation {
                    vz = 1.5;
                }
            } else {
                // Takeoff throttle: it keeps accelerating; it climbs at the reference's rate.
                v += 1.0 * dt;
                vz = -s.reference.vel_ned_mps.z;
            }
            e += v * dt;
            up += vz * dt;
        }
        let phases: Vec<P> = seen.iter().map(|(_, p)| *p).collect();
        assert_eq!(
            phases,
            vec![
                P::ThrottleRamp,
                P::ClampedToRunway,
                P::Rotation,
                P::Climbout,
                P::Done
            ]
        );
        let at = |ph| seen.iter().find(|(_, p)| *p == ph).unwrap().0;
        assert!((at(P::ClampedToRunway) - p.ramp_time_s).abs() < 0.011);
        // Rotation at 31.5 m/s: 2 s of ramp (2.5 m/s gained) then 29 m/s at 2.5 m/s^2.
        assert!(
            (at(P::Rotation) - (2.0 + 29.0 / 2.5)).abs() < 0.05,
            "{}",
            at(P::Rotation)
        );
        // Airborne after 2 m at 1.5 m/s.
        assert!((at(P::Climbout) - at(P::Rotation) - 2.0 / 1.5).abs() < 0.05);
        // Done within FW_CLMBOUT_DIFF of 101 m.
        assert!(up >= 101.0 - p.climbout_diff_m - 1.0, "{up}");
    }

    #[test]
    fn the_climb_out_starts_from_the_aircraft_without_a_jump() {
        let p = RunwayTakeoffParams {
            ramp_time_s: 0.1,
            rotation_airspeed_mps: 0.0,
            ..RunwayTakeoffParams::default()
        };
        let mut tk = RunwayTakeoff::new(
            0.0,
            &pv(0.0, 0.0, 1.0, 0.0, 0.0),
            Vector2::zeros(),
            90f64.to_radians(),
            100.0,
            nav(),
            p,
        );
        tk.step(
            0.2,
            &pv(0.0, 10.0, 1.0, 33.0, 0.0),
            33.0,
            90f64.to_radians(),
        );
        assert_eq!(tk.phase(), RunwayTakeoffPhase::Rotation);
        let a = pv(0.5, 40.0, 3.5, 34.0, 2.0);
        let s = tk.step(0.3, &a, 34.0, 90f64.to_radians());
        assert_eq!(s.entered, Some(RunwayTakeoffPhase::Climbout));
        assert!((s.reference.pos_ned_m - a.pos_ned_m).norm() < 1e-9);
        assert!((s.reference.vel_ned_mps - a.vel_ned_mps).norm() < 1e-9);
    }

    #[test]
    fn the_climb_schedule_trades_climb_for_airspeed() {
        // FW_AIRSPD_MIN 35, FW_TKO_AIRSPD 40, FW_T_CLMB_MAX 4.
        assert_eq!(climb_rate_mps(30.0, 35.0, 40.0, 4.0), 0.0);
        assert_eq!(climb_rate_mps(35.0, 35.0, 40.0, 4.0), 0.0);
        assert!((climb_rate_mps(37.5, 35.0, 40.0, 4.0) - 2.0).abs() < 1e-12);
        assert_eq!(climb_rate_mps(40.0, 35.0, 40.0, 4.0), 4.0);
        assert_eq!(climb_rate_mps(55.0, 35.0, 40.0, 4.0), 4.0);
        assert_eq!(climb_rate_mps(f64::NAN, 35.0, 40.0, 4.0), 0.0);
        // Takeoff airspeed not above the minimum: a step at the takeoff airspeed.
        assert_eq!(climb_rate_mps(34.9, 35.0, 35.0, 4.0), 0.0);
        assert_eq!(climb_rate_mps(35.0, 35.0, 35.0, 4.0), 4.0);
    }

    fn airborne(p: RunwayTakeoffParams) -> RunwayTakeoff {
        let east = 90f64.to_radians();
        let mut tk = RunwayTakeoff::new(
            0.0,
            &pv(0.0, 0.0, 1.0, 0.0, 0.0),
            Vector2::zeros(),
            east,
            100.0,
            nav(),
            RunwayTakeoffParams {
                ramp_time_s: 0.1,
                rotation_airspeed_mps: 0.0,
                ..p
            },
        );
        tk.step(0.2, &pv(0.0, 10.0, 1.0, 33.0, 0.0), 33.0, east);
        let s = tk.step(0.3, &pv(0.0, 20.0, 3.5, 33.0, 0.0), 33.0, east);
        assert_eq!(s.entered, Some(RunwayTakeoffPhase::Climbout));
        tk
    }

    /// Below FW_AIRSPD_MIN the climb-out does not climb and the height reference stays on the
    /// leash; above FW_TKO_AIRSPD it climbs at FW_T_CLMB_MAX. The along-track reference is the
    /// aircraft's own.
    #[test]
    fn the_climb_out_climbs_only_with_an_airspeed_margin() {
        let east = 90f64.to_radians();
        let p = RunwayTakeoffParams {
            takeoff_airspeed_mps: 40.0,
            airspeed_min_mps: 35.0,
            ..RunwayTakeoffParams::default()
        };
        // Slow (33 m/s) and level at 3.5 m for 20 s: the reference neither climbs nor leaves
        // the aircraft by more than the leash.
        let mut tk = airborne(p);
        let mut worst = 0.0f64;
        for k in 1..=2000 {
            let t = 0.3 + k as f64 * 0.01;
            let a = pv(0.0, 20.0 + 33.0 * (t - 0.3), 3.5, 33.0, 0.0);
            let s = tk.step(t, &a, 33.0, east);
            assert!(s.takeoff_throttle);
            worst = worst.max(-s.reference.pos_ned_m.z - 3.5);
            assert!(
                (s.reference.pos_ned_m.y - a.pos_ned_m.y).abs() < 1e-9,
                "along track"
            );
            assert!((s.reference.vel_ned_mps.y - 33.0).abs() < 1e-9);
        }
        assert!(worst <= CLIMB_LEASH_M + 1e-9, "{worst}");
        let s = tk.step(20.4, &pv(0.0, 700.0, 3.5, 33.0, 0.0), 33.0, east);
        assert!(
            s.reference.vel_ned_mps.z.abs() < 0.05,
            "{}",
            s.reference.vel_ned_mps.z
        );
        // Fast (45 m/s) and on the reference: it climbs at the full rate.
        let mut tk = airborne(p);
        let mut up = 3.5;
        let mut last = None;
        for k in 1..=1000 {
            let t = 0.3 + k as f64 * 0.01;
            let s = tk.step(t, &pv(0.0, 20.0, up, 45.0, 0.0), 45.0, east);
            up = -s.reference.pos_ned_m.z;
            last = Some(s);
        }
        let s = last.unwrap();
        assert!(
            (-s.reference.vel_ned_mps.z - 4.0).abs() < 0.05,
            "{}",
            s.reference.vel_ned_mps.z
        );
    }

    /// Off the line or askew on the wheels: aborted (idle, full brake, on the line), then
    /// stopped; never on the line in calm conditions (the phase test above).
    #[test]
    fn a_roll_off_the_line_or_askew_aborts_and_stops() {
        use RunwayTakeoffPhase as P;
        let east = 90f64.to_radians();
        let p = RunwayTakeoffParams {
            abort_cross_track_m: 10.0,
            ..RunwayTakeoffParams::default()
        };
        let new = || {
            RunwayTakeoff::new(
                0.0,
                &pv(0.0, 0.0, 1.0, 0.0, 0.0),
                Vector2::zeros(),
                east,
                100.0,
                nav(),
                p,
            )
        };
        // 9.9 m right of the line (south of an eastward line): rolls on.
        let mut tk = new();
        let s = tk.step(3.0, &pv(-9.9, 100.0, 1.0, 25.0, 0.0), 25.0, east);
        assert_eq!(tk.phase(), P::ClampedToRunway, "{s:?}");
        // 10.1 m: aborted.
        let s = tk.step(3.1, &pv(-10.1, 102.0, 1.0, 25.0, 0.0), 25.0, east);
        assert_eq!(s.entered, Some(P::Aborted));
        assert!(
            matches!(tk.abort_reason(), Some(AbortReason::CrossTrack(e)) if (e - 10.1).abs() < 1e-9)
        );
        let g = s.ground.expect("on the wheels");
        assert_eq!(g.throttle, GroundThrottle::Speed(0.0));
        assert_eq!(g.brake, ABORT_BRAKE);
        assert_eq!(g.course_rad, east);
        assert!(!s.takeoff_throttle);
        // Still aborted while it rolls, even back on the line and fast again.
        tk.step(4.0, &pv(0.0, 130.0, 1.0, 30.0, 0.0), 40.0, east);
        assert_eq!(tk.phase(), P::Aborted);
        // Stopped.
        let s = tk.step(9.0, &pv(-3.0, 200.0, 1.0, 0.3, 0.0), 5.0, east);
        assert_eq!(s.entered, Some(P::AbortStopped));
        assert!(s.ground.is_some_and(|g| g.brake == ABORT_BRAKE));
        // Heading 16 deg off the course: aborted.
        let mut tk = new();
        let s = tk.step(1.0, &pv(0.0, 5.0, 1.0, 5.0, 0.0), 5.0, 106f64.to_radians());
        assert_eq!(s.entered, Some(P::Aborted));
        assert!(matches!(tk.abort_reason(), Some(AbortReason::Heading(_))));
        // Airborne (2 m up), the same offset does not abort.
        let mut tk = airborne(p);
        tk.step(0.4, &pv(-12.0, 24.0, 4.0, 40.0, 0.0), 40.0, east);
        assert_eq!(tk.phase(), P::Climbout);
    }
}
