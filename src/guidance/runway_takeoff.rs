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
//! 4. **Climb-out**: airborne, the NDSC cascade flies a position reference: a virtual leader
//!    started from the aircraft's position and velocity, following the takeoff line and climbing
//!    (at most FW_T_CLMB_MAX) towards the takeoff altitude at FW_TKO_AIRSPD, until the aircraft is
//!    within FW_CLMBOUT_DIFF of that altitude (PX4's clearance altitude).
//! 5. **Done**: the navigator hands over (the mission's next item, or the climb-then-loiter of
//!    `super::takeoff` after a command or AUTO.TAKEOFF).
//!
//! Phases 1-3 emit a [`GroundRoll`] (the ground-roll controller flies them); 4 a [`Reference`].

use nalgebra::Vector2;

use super::mission::NavParams;
use super::path::{Leader, PathTarget, PosVel};
use super::runway::{GroundRoll, GroundThrottle};
use super::Reference;

/// The aircraft counts as airborne (the cascade takes over) this high above its height at the
/// start of the takeoff [m] (ours: clear of the gear's travel with margin; PX4's analogue is the
/// wheel-controller height RWTO_WHEEL_HGT of newer versions).
pub const LIFTOFF_HEIGHT_M: f64 = 2.0;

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
}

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
}

impl RunwayTakeoffPhase {
    /// Whether the phase rolls on the wheels (the ground-roll controller flies it).
    pub fn on_ground(self) -> bool {
        matches!(
            self,
            RunwayTakeoffPhase::ThrottleRamp
                | RunwayTakeoffPhase::ClampedToRunway
                | RunwayTakeoffPhase::Rotation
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
    leader: Option<Leader>,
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
            leader: None,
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
        }
    }

    /// Advances to `t_s` [s] with the aircraft at `pv` and `airspeed_mps` [m/s].
    pub fn step(&mut self, t_s: f64, pv: &PosVel, airspeed_mps: f64) -> TakeoffStep {
        use RunwayTakeoffPhase as P;
        let mut entered = None;
        let height = -pv.pos_ned_m.z - self.start_alt_up_m;
        // Transitions first (each judged on this tick's state), then the output of the phase.
        if self.phase == P::ThrottleRamp && t_s - self.phase_since_s >= self.p.ramp_time_s {
            entered = self.enter(P::ClampedToRunway, t_s);
        }
        if self.phase == P::ClampedToRunway && airspeed_mps >= self.p.rotation_airspeed_mps {
            entered = self.enter(P::Rotation, t_s);
        }
        if self.phase == P::Rotation && height >= LIFTOFF_HEIGHT_M {
            entered = self.enter(P::Climbout, t_s);
            let lim = &self.nav.limits;
            self.leader = Some(Leader::from_pos_vel(pv, t_s, lim));
        }
        if self.phase == P::Climbout
            && -pv.pos_ned_m.z >= self.target_alt_up_m - self.p.climbout_diff_m
        {
            entered = self.enter(P::Done, t_s);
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
            P::Climbout | P::Done => {
                let target = PathTarget::Line {
                    from_ne_m: self.from_ne_m,
                    to_ne_m: self.from_ne_m
                        + Vector2::new(self.course_rad.cos(), self.course_rad.sin()) * 10_000.0,
                };
                let lim = self.nav.limits;
                let leader = self
                    .leader
                    .get_or_insert_with(|| Leader::from_pos_vel(pv, t_s, &lim));
                leader.advance(
                    t_s,
                    &target,
                    self.p.takeoff_airspeed_mps,
                    self.target_alt_up_m,
                    &lim,
                );
                (leader.reference(), None)
            }
        };
        TakeoffStep {
            reference,
            ground,
            entered,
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
            let s = tk.step(t, &pv(0.0, e, up, v, vz), v);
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
                P::Climbout | P::Done => {
                    assert!(s.ground.is_none());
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
                v = s.reference.vel_ned_mps.y;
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
        tk.step(0.2, &pv(0.0, 10.0, 1.0, 33.0, 0.0), 33.0);
        assert_eq!(tk.phase(), RunwayTakeoffPhase::Rotation);
        let a = pv(0.5, 40.0, 3.5, 34.0, 2.0);
        let s = tk.step(0.3, &a, 34.0);
        assert_eq!(s.entered, Some(RunwayTakeoffPhase::Climbout));
        assert!((s.reference.pos_ned_m - a.pos_ned_m).norm() < 1e-9);
        assert!((s.reference.vel_ned_mps - a.vel_ned_mps).norm() < 1e-9);
    }
}
