//! AUTO.MISSION's reference: the stored mission flown by the path follower of [`super::path`],
//! item by item, with the sequencing rules of a fixed-wing autopilot.
//!
//! - Waypoints are joined by straight legs (the line from the previous waypoint, or from where
//!   the mission started, to this one); the leader turns onto each leg no tighter than the bank
//!   limit allows (`R >= V^2 / (g tan(bank_max))`), so a leg shorter than the turn radius, or a
//!   waypoint behind the aircraft, still gives a flyable reference: the turn simply takes longer.
//! - A waypoint counts as reached when the aircraft is within its acceptance radius (param2 when
//!   set, NAV_ACC_RAD otherwise; horizontal distance) OR has crossed the line through the waypoint
//!   perpendicular to the incoming leg, whichever comes first (ArduPlane's rule,
//!   `AP_Mission`/`location_passed_point`). With MAVSDK's default 1 m radius a fixed-wing will
//!   seldom pass within 1 m of a point: the crossing rule reaches it as it flies past.
//! - LOITER_UNLIM circles for ever; LOITER_TURNS n turns; LOITER_TIME t seconds, counted from
//!   the moment the reference is on the circle (radius param3 or NAV_LOITER_RAD, sign =
//!   direction, never below 1.25 turn radii so the leader keeps bank in reserve).
//! - TAKEOFF (air start) climbs on the current course (or towards its position when given) until
//!   the aircraft is within NAV_FW_ALT_RAD below its altitude.
//! - DO_CHANGE_SPEED sets the commanded speed (within FW_AIRSPD_MIN/MAX); the leader changes
//!   speed with bounded acceleration and jerk. DO_JUMP jumps `repeat` times (-1: for ever);
//!   a chain of DO_ items that loops without a NAV_ item between is cut after
//!   [`MAX_DO_STEPS_PER_ENTRY`] steps and the mission ends there.
//! - RETURN_TO_LAUNCH ends the mission with the RTL behaviour ([`super::rtl`]); reached (and
//!   COMPLETE) when the reference is on the circle over home. (The vehicle's autopilot enters
//!   AUTO.RTL when the item becomes current instead, as PX4 does.)
//! - LOITER_TO_ALT circles its point (radius param2) until the aircraft is within
//!   NAV_FW_ALT_RAD of its altitude and, with param1 = 1 ("heading required", what QGC's landing
//!   pattern writes), until the course points at the next positioned item: the tangent exit.
//! - DO_LAND_START only marks where a landing sequence begins (reached when passed).
//! - LAND flies the final from where the previous item left the aircraft (the loiter's exit,
//!   the waypoint) to the touchdown point, then the flare, touchdown and roll-out of
//!   [`super::landing`]; reached (and the mission COMPLETE) when the aircraft has stopped.
//! - An item with autocontinue = 0 holds (loiters) at its point once reached.
//! - After the last item the mission is COMPLETE and the reference loiters at the last point.
//!
//! Every item, DO_ items included, is reported reached once each time it is executed, in order.

use std::f64::consts::PI;

use nalgebra::Vector2;

use super::landing::{Approach, LandPhase, Landing, LandingParams, LandingStatus, RunwayGeometry};
use super::landing::{APPROACH_ALONG_HOLD_M, APPROACH_SPEED_HOLD_MPS};
use super::path::{AirData, Leader, LeaderLimits, OrbitProgress, PathTarget, PosVel};
use super::rtl::rtl_orbit;
use super::Reference;
use crate::vehicle::mission::{ItemKind, MissionItem};

/// Loiter circles are at least this many turn radii [-] (bank in reserve for the vector field).
pub const LOITER_RADIUS_MARGIN: f64 = 1.25;
/// Upper bound on DO_ items executed in one go (a DO_JUMP loop without NAV_ items).
pub const MAX_DO_STEPS_PER_ENTRY: usize = 1000;

/// Where the mission's coordinates are measured from: the vehicle's local frame (origin and
/// home), which does every global <-> local conversion.
pub use crate::vehicle::frame::Frame as MissionContext;

/// The navigation parameters (a snapshot of the parameter registry's values, pushed by the shell).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavParams {
    /// Default commanded speed [m/s] (FW_AIRSPD_TRIM).
    pub cruise_speed_mps: f64,
    /// Speed range for DO_CHANGE_SPEED [m/s] (FW_AIRSPD_MIN, FW_AIRSPD_MAX).
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Default acceptance radius [m] (NAV_ACC_RAD).
    pub nav_acc_rad_m: f64,
    /// Default loiter radius [m] (NAV_LOITER_RAD).
    pub nav_loiter_rad_m: f64,
    /// Altitude acceptance of a climb [m] (NAV_FW_ALT_RAD).
    pub alt_acc_rad_m: f64,
    /// RTL altitude above home [m] (RTL_RETURN_ALT).
    pub rtl_return_alt_m: f64,
    /// Takeoff altitude above home [m] (MIS_TAKEOFF_ALT).
    pub takeoff_alt_m: f64,
    /// Bank, climb and acceleration limits of the reference.
    pub limits: LeaderLimits,
    /// The landing's settings (FW_LND_*).
    pub landing: LandingParams,
    /// The runway (from the scenario): a LAND item on it lands along its centre line.
    pub runway: Option<RunwayGeometry>,
}

impl Default for NavParams {
    /// For the bundled Cessna 182 at the helix's 50 m/s and the cascade's default gains.
    /// The reference's bank limit is 20 deg, not the cascade's 45: the position loop saturates
    /// its output at `u_max` = 4.5 m/s^2 per axis (`[controller.position]`), so a reference
    /// turning harder than atan(4.5 / g) = 24.6 deg of bank cannot be tracked (measured: with
    /// 45 deg the aircraft ran 250 m wide of the leader in the corners); 20 deg (3.6 m/s^2)
    /// leaves the loop 0.9 m/s^2 for corrections. The turn radius at 50 m/s is then 700 m, so
    /// NAV_LOITER_RAD is 900 m (loiters keep [`LOITER_RADIUS_MARGIN`] = 1.25 turn radii, 875 m).
    /// NAV_ACC_RAD and NAV_FW_ALT_RAD are PX4's defaults (10 m); climb 4 m/s and descent 6 m/s
    /// are the cascade's `[controller.limits]`.
    fn default() -> Self {
        Self {
            cruise_speed_mps: 50.0,
            speed_min_mps: 40.0,
            speed_max_mps: 60.0,
            nav_acc_rad_m: 10.0,
            nav_loiter_rad_m: 900.0,
            alt_acc_rad_m: 10.0,
            rtl_return_alt_m: 100.0,
            takeoff_alt_m: 100.0,
            limits: LeaderLimits::new(20f64.to_radians(), 4.0, 6.0),
            landing: LandingParams::default(),
            runway: None,
        }
    }
}

impl NavParams {
    /// A loiter radius: the item's, else NAV_LOITER_RAD, never below
    /// [`LOITER_RADIUS_MARGIN`] turn radii at `speed_mps`.
    pub fn loiter_radius_m(&self, item_radius_m: Option<f32>, speed_mps: f64) -> f64 {
        let r = item_radius_m.map_or(self.nav_loiter_rad_m, |r| r as f64);
        r.max(LOITER_RADIUS_MARGIN * self.limits.turn_radius_m(speed_mps))
    }
}

/// What the mission reports to the protocol (MISSION_ITEM_REACHED, MISSION_CURRENT).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionEvent {
    /// Item `seq` was reached (or executed, for DO_ items).
    ItemReached(u16),
    /// Item `seq` is now the one being flown.
    CurrentChanged(u16),
    /// The mission is complete (MISSION_CURRENT mission_state COMPLETE).
    Complete,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Until {
    Forever,
    SweptRad(f64),
    TimeS(f64),
    /// The RTL item: done on arrival.
    Arrival,
    /// LOITER_TO_ALT: done at the altitude and, when `exit_towards` is set, once the course
    /// points at it (the tangent exit).
    AltitudeThenExit {
        exit_towards: Option<Vector2<f64>>,
    },
}

/// The tangent exit: the course is within this of the bearing to the next item [rad].
pub const EXIT_COURSE_TOL_RAD: f64 = 0.05;

// One phase per mission: the size of the landing variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Flying the leg `from -> to`, reached by the acceptance radius or the crossing rule.
    Leg {
        seq: u16,
        from_ne_m: Vector2<f64>,
        to_ne_m: Vector2<f64>,
        alt_m: f64,
        acc_radius_m: f64,
        /// Unit direction of the incoming leg (the crossing rule's normal).
        dir: Vector2<f64>,
    },
    /// Climbing out along `line` to `alt_m`.
    Climb {
        seq: u16,
        line: PathTarget,
        alt_m: f64,
    },
    /// Circling.
    Orbit {
        seq: u16,
        orbit: PathTarget,
        alt_m: f64,
        until: Until,
        progress: OrbitProgress,
    },
    /// Holding at a circle: mission complete (or stopped by autocontinue = 0).
    Hold { orbit: PathTarget, alt_m: f64 },
    /// Landing (final, flare, roll-out), then stopped: the mission is complete.
    Land { seq: u16, landing: Landing },
}

/// The mission's reference generator.
#[derive(Clone, Debug)]
pub struct MissionGuidance {
    items: Vec<MissionItem>,
    ctx: MissionContext,
    params: NavParams,
    leader: Leader,
    speed_cmd_mps: f64,
    jumps_left: Vec<Option<i32>>,
    phase: Phase,
    current: u16,
    /// Where the next leg starts (north, east [m]).
    leg_from_ne_m: Vector2<f64>,
    /// The last positioned item's circle centre and altitude, for the final loiter.
    last_point: Option<(Vector2<f64>, f64)>,
    complete: bool,
    pending: Vec<MissionEvent>,
    land_status: Option<LandingStatus>,
    /// What the vehicle measures of the air ([`Self::set_air_data`]).
    air: AirData,
    /// Flying a loiter-down before a LAND: the approach airspeed (not ground speed) and the
    /// leader held along track at the aircraft ([`APPROACH_ALONG_HOLD_M`]).
    approach_config: bool,
}

impl MissionGuidance {
    /// Starts flying `items` at `start_seq` at `t_s` [s], taking over from `start` (the reference
    /// flown until now, or the vehicle's state as a reference) for continuity.
    pub fn new(
        items: &[MissionItem],
        start_seq: u16,
        ctx: MissionContext,
        params: NavParams,
        start: &Reference,
        t_s: f64,
    ) -> Self {
        let leader = Leader::from_reference(start, t_s, &params.limits);
        let mut g = Self {
            items: items.to_vec(),
            ctx,
            params,
            leader,
            speed_cmd_mps: params.cruise_speed_mps,
            jumps_left: vec![None; items.len()],
            phase: Phase::Hold {
                orbit: PathTarget::Line {
                    from_ne_m: leader.pos_ne_m,
                    to_ne_m: leader.pos_ne_m + leader.tangent(),
                },
                alt_m: leader.alt_m,
            },
            current: start_seq,
            leg_from_ne_m: leader.pos_ne_m,
            last_point: None,
            complete: false,
            pending: Vec::new(),
            land_status: None,
            air: AirData::default(),
            approach_config: false,
        };
        g.enter(start_seq);
        g
    }

    /// The item being flown.
    pub fn current(&self) -> u16 {
        self.current
    }

    /// Whether the mission has ended (loitering at the last point or over home).
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// The commanded speed [m/s].
    pub fn speed_cmd_mps(&self) -> f64 {
        self.speed_cmd_mps
    }

    /// What the vehicle measures of the air: the loiter-down before a landing and the final
    /// fly the approach speed as an airspeed.
    pub fn set_air_data(&mut self, air: AirData) {
        self.air = air;
    }

    /// Jumps to item `seq` (MISSION_SET_CURRENT while flying); the next leg starts where the
    /// reference is.
    pub fn set_current(&mut self, seq: u16) {
        self.complete = false;
        self.leg_from_ne_m = self.leader.pos_ne_m;
        self.enter(seq);
    }

    /// Advances to `t_s` [s] with the vehicle's `pos_vel`; returns the reference and what happened.
    pub fn step(&mut self, t_s: f64, vehicle: &PosVel) -> (Reference, Vec<MissionEvent>) {
        self.check_progress(vehicle);
        if let Phase::Land { seq, landing } = &mut self.phase {
            let seq = *seq;
            landing.set_air_data(self.air);
            let (r, st) = landing.step(t_s, vehicle);
            self.land_status = Some(st);
            self.leader = Leader::from_reference(&r, t_s, &self.params.limits);
            if st.changed && st.phase == LandPhase::Stopped && !self.complete {
                self.pending.push(MissionEvent::ItemReached(seq));
                self.complete = true;
                self.pending.push(MissionEvent::Complete);
            }
            return (r, std::mem::take(&mut self.pending));
        }
        self.land_status = None;
        let (target, alt) = self.target();
        let speed = if self.approach_config {
            self.air.speed_cmd_mps(self.speed_cmd_mps, vehicle)
        } else {
            self.speed_cmd_mps
        };
        self.leader
            .advance(t_s, &target, speed, alt, &self.params.limits);
        if self.approach_config && self.air.airspeed_mps > 0.0 {
            self.leader
                .hold_on(vehicle, APPROACH_ALONG_HOLD_M, APPROACH_SPEED_HOLD_MPS);
        }
        if let Phase::Orbit {
            orbit, progress, ..
        } = &mut self.phase
        {
            progress.update(&self.leader, orbit);
        }
        (self.leader.reference(), std::mem::take(&mut self.pending))
    }

    fn target(&self) -> (PathTarget, f64) {
        match self.phase {
            Phase::Leg {
                from_ne_m,
                to_ne_m,
                alt_m,
                ..
            } => (PathTarget::Line { from_ne_m, to_ne_m }, alt_m),
            Phase::Climb { line, alt_m, .. } => (line, alt_m),
            Phase::Orbit { orbit, alt_m, .. } | Phase::Hold { orbit, alt_m } => (orbit, alt_m),
            Phase::Land { ref landing, .. } => {
                let a = landing.approach();
                (
                    PathTarget::Line {
                        from_ne_m: a.point_at(-1.0),
                        to_ne_m: a.land_ne_m,
                    },
                    a.ground_up_m,
                )
            }
        }
    }

    /// The landing's status of the last step, while a LAND item is flown.
    pub fn land_status(&self) -> Option<LandingStatus> {
        self.land_status
    }

    /// The ground's altitude (up) of the LAND item being flown [m], if one is.
    pub fn landing_ground_up_m(&self) -> Option<f64> {
        match &self.phase {
            Phase::Land { landing, .. } => Some(landing.approach().ground_up_m),
            _ => None,
        }
    }

    /// The approach of the LAND item being flown, if one is.
    pub fn landing_approach(&self) -> Option<Approach> {
        match &self.phase {
            Phase::Land { landing, .. } => Some(*landing.approach()),
            _ => None,
        }
    }

    /// The sequence number of the LAND item being flown, if one is.
    pub fn landing_seq(&self) -> Option<u16> {
        match self.phase {
            Phase::Land { seq, .. } => Some(seq),
            _ => None,
        }
    }

    /// The item-completion rules, checked before each advance.
    fn check_progress(&mut self, vehicle: &PosVel) {
        let p_ne = Vector2::new(vehicle.pos_ned_m.x, vehicle.pos_ned_m.y);
        let done = match self.phase {
            Phase::Leg {
                seq,
                to_ne_m,
                acc_radius_m,
                dir,
                ..
            } => {
                let within = (p_ne - to_ne_m).norm() <= acc_radius_m;
                let crossed = (p_ne - to_ne_m).dot(&dir) >= 0.0;
                (within || crossed).then(|| {
                    self.leg_from_ne_m = to_ne_m;
                    seq
                })
            }
            Phase::Climb { seq, alt_m, .. } => {
                (-vehicle.pos_ned_m.z >= alt_m - self.params.alt_acc_rad_m).then(|| {
                    self.leg_from_ne_m = self.leader.pos_ne_m;
                    seq
                })
            }
            Phase::Orbit {
                seq,
                until,
                progress,
                ..
            } => {
                let finished = match (until, progress.on_since_s) {
                    (_, None) | (Until::Forever, _) => false,
                    (Until::SweptRad(a), Some(_)) => progress.swept_rad >= a,
                    (Until::TimeS(s), Some(t0)) => self.leader.t_s - t0 >= s,
                    (Until::Arrival, Some(_)) => true,
                    (Until::AltitudeThenExit { exit_towards }, Some(_)) => {
                        let at_alt = (-vehicle.pos_ned_m.z - self.target().1).abs()
                            <= self.params.alt_acc_rad_m;
                        at_alt
                            && exit_towards.is_none_or(|p| {
                                let to = p - self.leader.pos_ne_m;
                                to.norm() > 1e-6
                                    && self.leader.tangent().dot(&(to / to.norm()))
                                        >= EXIT_COURSE_TOL_RAD.cos()
                            })
                    }
                };
                finished.then(|| {
                    self.leg_from_ne_m = self.leader.pos_ne_m;
                    seq
                })
            }
            Phase::Hold { .. } | Phase::Land { .. } => None,
        };
        let Some(seq) = done else { return };
        self.pending.push(MissionEvent::ItemReached(seq));
        let item = self.items[seq as usize];
        if matches!(item.kind, ItemKind::ReturnToLaunch) {
            self.finish_at(self.phase_target_hold());
            return;
        }
        if !item.fields.autocontinue {
            self.phase = self.hold_at_last_point();
            return;
        }
        self.enter(seq + 1);
    }

    fn phase_target_hold(&self) -> Phase {
        let (orbit, alt_m) = self.target();
        Phase::Hold { orbit, alt_m }
    }

    fn finish_at(&mut self, hold: Phase) {
        self.phase = hold;
        self.complete = true;
        self.pending.push(MissionEvent::Complete);
    }

    /// A circle at the last positioned item (or tangent to the course here when there is none).
    fn hold_at_last_point(&self) -> Phase {
        let speed = self.speed_cmd_mps.max(self.leader.speed_mps);
        let r = self.params.loiter_radius_m(None, speed);
        if let Phase::Orbit { orbit, alt_m, .. } = self.phase {
            return Phase::Hold { orbit, alt_m };
        }
        let (center, alt_m) = self.last_point.unwrap_or_else(|| {
            let t = self.leader.tangent();
            (
                self.leader.pos_ne_m + Vector2::new(-t.y, t.x) * r,
                self.leader.alt_m,
            )
        });
        Phase::Hold {
            orbit: PathTarget::Orbit {
                center_ne_m: center,
                radius_m: r,
                clockwise: true,
            },
            alt_m,
        }
    }

    /// Executes DO_ items from `seq` on and starts the next NAV_ item (or completes).
    fn enter(&mut self, mut seq: u16) {
        for _ in 0..MAX_DO_STEPS_PER_ENTRY {
            let Some(item) = self.items.get(seq as usize).copied() else {
                let hold = self.hold_at_last_point();
                self.finish_at(hold);
                return;
            };
            match item.kind {
                ItemKind::DoChangeSpeed {
                    speed_mps,
                    to_default,
                    ..
                } => {
                    if to_default {
                        self.speed_cmd_mps = self.params.cruise_speed_mps;
                    } else if let Some(v) = speed_mps {
                        self.speed_cmd_mps =
                            (v as f64).clamp(self.params.speed_min_mps, self.params.speed_max_mps);
                    }
                    self.pending.push(MissionEvent::ItemReached(seq));
                    seq += 1;
                }
                ItemKind::LandStart { .. } => {
                    self.pending.push(MissionEvent::ItemReached(seq));
                    seq += 1;
                }
                ItemKind::DoJump { target_seq, repeat } => {
                    self.pending.push(MissionEvent::ItemReached(seq));
                    let left = self.jumps_left[seq as usize].get_or_insert(repeat);
                    if *left == -1 {
                        seq = target_seq;
                    } else if *left > 0 {
                        *left -= 1;
                        seq = target_seq;
                    } else {
                        seq += 1;
                    }
                }
                _ => {
                    self.start_nav(seq, &item);
                    return;
                }
            }
        }
        let hold = self.hold_at_last_point();
        self.finish_at(hold);
    }

    /// A loiter-down before a landing on the runway is drawn tangent to the extended centre
    /// line (QGC's pattern: the tangent exit is the final's start). When the circle flown is
    /// wider than the item's (never tighter than [`LOITER_RADIUS_MARGIN`] turn radii), its
    /// centre moves away from the centre line by the difference, so the exit stays on the line
    /// (measured: a 300 m item flown at 514 m put the exit 230 m beside the line and the
    /// touchdown 9 m off it).
    fn keep_tangent_to_runway(
        &self,
        c: Vector2<f64>,
        radius: &crate::vehicle::mission::LoiterRadius,
        speed: f64,
        land: Option<Vector2<f64>>,
    ) -> Vector2<f64> {
        let (Some(rw), Some(land), Some(r_item)) = (self.params.runway, land, radius.radius_m)
        else {
            return c;
        };
        if !rw.contains(&land) {
            return c;
        }
        let flown = self.params.loiter_radius_m(Some(r_item), speed);
        let right = Vector2::new(-rw.course.y, rw.course.x);
        let side = (c - rw.threshold_ne_m).dot(&right).signum();
        c + right * (side * (flown - r_item as f64))
    }

    /// FW_LND_AIRSPD within FW_AIRSPD_MIN/MAX [m/s].
    fn approach_speed_mps(&self) -> f64 {
        self.params
            .landing
            .approach_speed_mps
            .clamp(self.params.speed_min_mps, self.params.speed_max_mps)
    }

    /// Whether the first NAV_ item after `seq` is a LAND.
    fn next_nav_is_land(&self, seq: u16) -> bool {
        self.items
            .iter()
            .skip(seq as usize + 1)
            .find(|it| it.is_nav())
            .is_some_and(|it| matches!(it.kind, ItemKind::Land { .. }))
    }

    /// The horizontal position of the first positioned NAV_ item after `seq`.
    fn next_point_after(&self, seq: u16) -> Option<Vector2<f64>> {
        self.items
            .iter()
            .skip(seq as usize + 1)
            .find_map(|it| match it.kind {
                ItemKind::Waypoint { point, .. }
                | ItemKind::LoiterUnlim { point, .. }
                | ItemKind::LoiterTurns { point, .. }
                | ItemKind::LoiterTime { point, .. }
                | ItemKind::LoiterToAlt { point, .. }
                | ItemKind::Land { point, .. } => Some(self.ctx.point(&point).0),
                _ => None,
            })
    }

    fn start_nav(&mut self, seq: u16, item: &MissionItem) {
        self.current = seq;
        self.approach_config = false;
        self.pending.push(MissionEvent::CurrentChanged(seq));
        let speed = self.speed_cmd_mps.max(self.leader.speed_mps);
        let orbit =
            |center: Vector2<f64>, r: &crate::vehicle::mission::LoiterRadius| PathTarget::Orbit {
                center_ne_m: center,
                radius_m: self.params.loiter_radius_m(r.radius_m, speed),
                clockwise: r.clockwise,
            };
        self.phase = match item.kind {
            ItemKind::Waypoint {
                point,
                acceptance_radius_m,
                ..
            } => {
                let (to, alt) = self.ctx.point(&point);
                self.last_point = Some((to, alt));
                let d = to - self.leg_from_ne_m;
                let dir = if d.norm() > 1e-3 {
                    d / d.norm()
                } else {
                    self.leader.tangent()
                };
                Phase::Leg {
                    seq,
                    from_ne_m: self.leg_from_ne_m,
                    to_ne_m: to,
                    alt_m: alt,
                    acc_radius_m: acceptance_radius_m
                        .map_or(self.params.nav_acc_rad_m, |r| r as f64),
                    dir,
                }
            }
            ItemKind::LoiterUnlim { point, radius }
            | ItemKind::LoiterTurns { point, radius, .. }
            | ItemKind::LoiterTime { point, radius, .. } => {
                let (c, alt) = self.ctx.point(&point);
                self.last_point = Some((c, alt));
                let until = match item.kind {
                    ItemKind::LoiterTurns { turns, .. } => Until::SweptRad(turns as f64 * 2.0 * PI),
                    ItemKind::LoiterTime { time_s, .. } => Until::TimeS(time_s as f64),
                    _ => Until::Forever,
                };
                Phase::Orbit {
                    seq,
                    orbit: orbit(c, &radius),
                    alt_m: alt,
                    until,
                    progress: OrbitProgress::default(),
                }
            }
            ItemKind::ReturnToLaunch => {
                let (o, alt_m) = rtl_orbit(&self.ctx, &self.params);
                Phase::Orbit {
                    seq,
                    orbit: o,
                    alt_m,
                    until: Until::Arrival,
                    progress: OrbitProgress::default(),
                }
            }
            ItemKind::Takeoff {
                horizontal_e7,
                alt_m,
                alt_ref,
            } => {
                let from = self.leader.pos_ne_m;
                let to = match horizontal_e7 {
                    Some((lat, lon)) => {
                        let n = self.ctx.ned_of_e7(lat, lon, self.ctx.origin.alt_m);
                        Vector2::new(n.x, n.y)
                    }
                    None => from + self.leader.tangent() * 10_000.0,
                };
                Phase::Climb {
                    seq,
                    line: PathTarget::Line {
                        from_ne_m: from,
                        to_ne_m: to,
                    },
                    alt_m: self.ctx.alt_up_m(alt_m as f64, alt_ref),
                }
            }
            ItemKind::LoiterToAlt {
                point,
                radius,
                heading_required,
                ..
            } => {
                let (c, alt) = self.ctx.point(&point);
                self.last_point = Some((c, alt));
                // Before a LAND: the landing configuration already on the loiter-down (PX4's
                // FW_LND_EARLYCFG = 1), the approach speed and its (tighter) circle, so the
                // final starts at the approach speed: on a 5 deg glide at idle the aircraft
                // cannot shed 15 m/s.
                // The circle is sized for the fastest ground speed flown on it once at the
                // approach speed, the wind behind.
                let speed = if self.next_nav_is_land(seq) {
                    self.speed_cmd_mps = self.approach_speed_mps();
                    self.approach_config = true;
                    self.speed_cmd_mps + self.air.wind_ne_mps.norm()
                } else {
                    speed
                };
                let orbit = |center: Vector2<f64>, r: &crate::vehicle::mission::LoiterRadius| {
                    PathTarget::Orbit {
                        center_ne_m: center,
                        radius_m: self.params.loiter_radius_m(r.radius_m, speed),
                        clockwise: r.clockwise,
                    }
                };
                let exit_towards = heading_required
                    .then(|| self.next_point_after(seq))
                    .flatten();
                let c = self.keep_tangent_to_runway(c, &radius, speed, exit_towards);
                Phase::Orbit {
                    seq,
                    orbit: orbit(c, &radius),
                    alt_m: alt,
                    until: Until::AltitudeThenExit { exit_towards },
                    progress: OrbitProgress::default(),
                }
            }
            ItemKind::Land { point, .. } => {
                let (to, ground_up) = self.ctx.point(&point);
                let approach = match self.params.runway {
                    Some(rw) if rw.contains(&to) => rw.approach_to(&to, ground_up),
                    _ => Approach::between(self.leg_from_ne_m, to, ground_up),
                };
                let mut lp = self.params.landing;
                lp.approach_speed_mps = self.approach_speed_mps();
                let landing = Landing::new(
                    &self.leader.reference(),
                    self.leader.t_s,
                    approach,
                    lp,
                    self.params.limits,
                );
                self.speed_cmd_mps = lp.approach_speed_mps;
                Phase::Land { seq, landing }
            }
            ItemKind::DoJump { .. }
            | ItemKind::DoChangeSpeed { .. }
            | ItemKind::LandStart { .. } => {
                unreachable!("DO_ items are executed in enter()")
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::geo::GeoOrigin;
    use crate::vehicle::mission::item::*;
    use crate::vehicle::mission::ItemFields;
    use nalgebra::Vector3;

    /// The point mass follows any reference: a 45 deg bank limit and a 350 m loiter radius keep
    /// the tests short (the guidance logic does not depend on the numbers).
    fn params() -> NavParams {
        NavParams {
            nav_loiter_rad_m: 350.0,
            limits: LeaderLimits::new(45f64.to_radians(), 4.0, 6.0),
            ..NavParams::default()
        }
    }

    fn ctx() -> MissionContext {
        MissionContext {
            origin: GeoOrigin::default(),
            home_ned_m: Vector3::zeros(),
        }
    }

    fn item(command: u16, frame: u8, params: [f32; 4], ne: (f64, f64), alt: f32) -> MissionItem {
        let (lat, lon, _) = GeoOrigin::default().to_geodetic(&Vector3::new(ne.0, ne.1, 0.0));
        MissionItem::decode(ItemFields {
            command,
            frame,
            autocontinue: true,
            params,
            x: (lat * 1e7).round() as i32,
            y: (lon * 1e7).round() as i32,
            z: alt,
        })
        .unwrap()
    }

    fn wp(n: f64, e: f64, acc: f32) -> MissionItem {
        item(
            CMD_WAYPOINT,
            FRAME_GLOBAL_RELATIVE_ALT_INT,
            [f32::NAN, acc, f32::NAN, f32::NAN],
            (n, e),
            100.0,
        )
    }

    fn do_item(command: u16, p1: f32, p2: f32) -> MissionItem {
        let mut it = item(
            command,
            FRAME_MISSION,
            [p1, p2, f32::NAN, f32::NAN],
            (0.0, 0.0),
            0.0,
        );
        it.fields.x = 0;
        it.fields.y = 0;
        it
    }

    /// A point mass tracking the reference with a PD law (natural frequency 1 rad/s, damping
    /// 0.9) plus the reference's acceleration: a stand-in for the aircraft and its cascade.
    struct PointMass {
        p: Vector3<f64>,
        v: Vector3<f64>,
    }

    impl PointMass {
        fn step(&mut self, r: &Reference, dt: f64) {
            let a = r.acc_ned_mps2 + (r.vel_ned_mps - self.v) * 1.8 + (r.pos_ned_m - self.p);
            self.v += a * dt;
            self.p += self.v * dt;
        }
        fn pv(&self) -> PosVel {
            PosVel {
                pos_ned_m: self.p,
                vel_ned_mps: self.v,
            }
        }
    }

    struct Run {
        reached: Vec<u16>,
        current: Vec<u16>,
        complete_at: Option<f64>,
        refs: Vec<Reference>,
    }

    /// Flies `items` from (0, 0, -100) heading north at 50 m/s for `duration_s`, control at 50 Hz.
    fn fly(items: &[MissionItem], params: NavParams, duration_s: f64) -> Run {
        let dt = 0.02;
        let start = Reference {
            pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
            ..Reference::default()
        };
        let mut g = MissionGuidance::new(items, 0, ctx(), params, &start, 0.0);
        let mut pm = PointMass {
            p: start.pos_ned_m,
            v: start.vel_ned_mps,
        };
        let mut run = Run {
            reached: vec![],
            current: vec![],
            complete_at: None,
            refs: vec![],
        };
        let n = (duration_s / dt) as usize;
        for k in 0..=n {
            let t = k as f64 * dt;
            let (r, ev) = g.step(t, &pm.pv());
            for e in ev {
                match e {
                    MissionEvent::ItemReached(s) => run.reached.push(s),
                    MissionEvent::CurrentChanged(s) => run.current.push(s),
                    MissionEvent::Complete => {
                        run.complete_at.get_or_insert(t);
                    }
                }
            }
            run.refs.push(r);
            pm.step(&r, dt);
        }
        run
    }

    /// A 2 km square, clockwise, back to the start corner.
    fn square(acc: f32) -> Vec<MissionItem> {
        vec![
            wp(2000.0, 0.0, acc),
            wp(2000.0, 2000.0, acc),
            wp(0.0, 2000.0, acc),
            wp(0.0, 0.0, acc),
        ]
    }

    #[test]
    fn square_mission_reaches_every_item_in_order_then_completes() {
        let run = fly(&square(f32::NAN), params(), 260.0);
        assert_eq!(run.reached, vec![0, 1, 2, 3]);
        assert_eq!(run.current, vec![0, 1, 2, 3]);
        // 8 km at 50 m/s is 160 s; the corners' overshoot and turn back add some.
        let t = run.complete_at.expect("complete");
        assert!(t > 150.0 && t < 230.0, "{t}");
        // Then loiters at the last point at NAV_LOITER_RAD.
        let last = run.refs.last().unwrap();
        let d = last.pos_ned_m.xy().norm();
        assert!((d - 350.0).abs() < 5.0, "{d}");
    }

    #[test]
    fn reference_is_continuous_and_respects_the_bank_limit() {
        let p = params();
        let run = fly(&square(f32::NAN), p, 260.0);
        let dt = 0.02;
        let a_lat_max = G0_MPS2 * p.limits.bank_max_rad.tan();
        let r_min = p.limits.turn_radius_m(p.cruise_speed_mps);
        for w in run.refs.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            // Position moves by the mean velocity; velocity by the mean acceleration.
            let dp = b.pos_ned_m - a.pos_ned_m - (a.vel_ned_mps + b.vel_ned_mps) * (dt / 2.0);
            let dv = b.vel_ned_mps - a.vel_ned_mps - (a.acc_ned_mps2 + b.acc_ned_mps2) * (dt / 2.0);
            assert!(dp.norm() < 0.01, "position jump {dp}");
            assert!(dv.norm() < 0.01, "velocity jump {dv}");
            assert!(
                (b.acc_ned_mps2 - a.acc_ned_mps2).norm() < 0.5,
                "acceleration jump"
            );
            let v = a.vel_ned_mps.xy();
            let n = Vector2::new(-v.y, v.x) / v.norm();
            let a_lat = a.acc_ned_mps2.xy().dot(&n).abs();
            assert!(a_lat <= a_lat_max + 1e-9, "{a_lat}");
            // Radius of the horizontal path >= V^2 / (g tan(bank_max)) at the leader's speed.
            if a_lat > 1e-6 {
                let radius = v.norm_squared() / a_lat;
                assert!(
                    radius >= r_min * (v.norm_squared() / 2500.0) - 1e-6,
                    "{radius}"
                );
            }
        }
    }

    #[test]
    fn one_metre_acceptance_radius_is_reached_by_the_crossing_rule() {
        let run = fly(&square(1.0), params(), 260.0);
        assert_eq!(run.reached, vec![0, 1, 2, 3]);
        assert!(run.complete_at.is_some());
    }

    #[test]
    fn legs_shorter_than_the_turn_radius_are_flown() {
        // 255 m turn radius at 50 m/s; legs of 100 m and a hairpin back.
        let items = vec![
            wp(600.0, 0.0, f32::NAN),
            wp(700.0, 0.0, f32::NAN),
            wp(700.0, 100.0, f32::NAN),
            wp(600.0, 100.0, f32::NAN),
            wp(600.0, 0.0, f32::NAN),
        ];
        let run = fly(&items, params(), 400.0);
        assert_eq!(run.reached, vec![0, 1, 2, 3, 4]);
        assert!(run.complete_at.is_some());
    }

    #[test]
    fn do_jump_repeats_and_do_change_speed_applies() {
        let items = vec![
            do_item(CMD_DO_CHANGE_SPEED, 0.0, 45.0),
            wp(1500.0, 0.0, f32::NAN),
            wp(1500.0, 1500.0, f32::NAN),
            do_item(CMD_DO_JUMP, 1.0, 2.0),
            wp(0.0, 0.0, f32::NAN),
        ];
        let run = fly(&items, params(), 900.0);
        assert_eq!(run.reached, vec![0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]);
        assert_eq!(run.current, vec![1, 2, 1, 2, 1, 2, 4]);
        assert!(run.complete_at.is_some());
        let v = run.refs[run.refs.len() / 2].vel_ned_mps.xy().norm();
        assert!((v - 45.0).abs() < 0.5, "{v}");
    }

    #[test]
    fn loiter_turns_and_time_then_rtl_item() {
        let p = params();
        let items = vec![
            item(
                CMD_LOITER_TURNS,
                FRAME_GLOBAL_RELATIVE_ALT,
                [2.0, 0.0, 400.0, 0.0],
                (1500.0, 0.0),
                150.0,
            ),
            item(
                CMD_LOITER_TIME,
                FRAME_GLOBAL_RELATIVE_ALT,
                [60.0, 0.0, -350.0, 0.0],
                (1500.0, 2000.0),
                120.0,
            ),
            do_item(CMD_RETURN_TO_LAUNCH, 0.0, 0.0),
        ];
        let run = fly(&items, p, 900.0);
        assert_eq!(run.reached, vec![0, 1, 2]);
        assert!(run.complete_at.is_some());
        let last = run.refs.last().unwrap();
        assert!((last.pos_ned_m.xy().norm() - p.nav_loiter_rad_m).abs() < 5.0);
        assert!((-last.pos_ned_m.z - p.rtl_return_alt_m).abs() < 1.0);
    }

    #[test]
    fn loiter_turn_count_and_time_are_honoured() {
        let p = params();
        let turns = vec![item(
            CMD_LOITER_TURNS,
            FRAME_GLOBAL_RELATIVE_ALT,
            [2.0, 0.0, 400.0, 0.0],
            (1000.0, 0.0),
            100.0,
        )];
        let run = fly(&turns, p, 600.0);
        let t_done = run.complete_at.expect("done");
        // Two turns of 400 m at 50 m/s are 100.5 s; reaching the circle takes about 12-25 s.
        assert!(t_done > 100.5 + 10.0 && t_done < 100.5 + 40.0, "{t_done}");
        let time = vec![item(
            CMD_LOITER_TIME,
            FRAME_GLOBAL_RELATIVE_ALT,
            [30.0, 0.0, 400.0, 0.0],
            (1000.0, 0.0),
            100.0,
        )];
        let run2 = fly(&time, p, 600.0);
        let t2 = run2.complete_at.expect("done");
        assert!((t_done - t2 - (100.5 - 30.0)).abs() < 1.0, "{t_done} {t2}");
    }

    #[test]
    fn unlimited_loiter_never_completes_and_takeoff_climbs() {
        let items = vec![
            item(
                CMD_TAKEOFF,
                FRAME_GLOBAL_RELATIVE_ALT,
                [0.0; 4],
                (0.0, 0.0),
                180.0,
            ),
            item(
                CMD_LOITER_UNLIM,
                FRAME_GLOBAL_RELATIVE_ALT,
                [0.0; 4],
                (2000.0, 0.0),
                180.0,
            ),
        ];
        let run = fly(&items, params(), 500.0);
        assert_eq!(run.reached, vec![0]);
        assert_eq!(run.current, vec![0, 1]);
        assert!(run.complete_at.is_none());
        let last = run.refs.last().unwrap();
        let d = (last.pos_ned_m.xy() - Vector2::new(2000.0, 0.0)).norm();
        assert!((d - 350.0).abs() < 5.0, "{d}");
    }

    #[test]
    fn do_jump_loop_without_nav_items_is_cut() {
        let items = vec![
            wp(1000.0, 0.0, f32::NAN),
            do_item(CMD_DO_CHANGE_SPEED, 0.0, 45.0),
            do_item(CMD_DO_JUMP, 1.0, -1.0),
        ];
        let run = fly(&items, params(), 60.0);
        assert!(run.complete_at.is_some());
        assert_eq!(run.reached[0], 0);
        assert_eq!(run.reached.len(), 1 + MAX_DO_STEPS_PER_ENTRY);
    }

    #[test]
    fn set_current_in_flight_retargets() {
        let dt = 0.02;
        let start = Reference {
            pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
            ..Reference::default()
        };
        let items = square(f32::NAN);
        let mut g = MissionGuidance::new(&items, 0, ctx(), params(), &start, 0.0);
        let mut pm = PointMass {
            p: start.pos_ned_m,
            v: start.vel_ned_mps,
        };
        let mut reached = vec![];
        for k in 0..=(200.0 / dt) as usize {
            let t = k as f64 * dt;
            if k == 500 {
                g.set_current(2); // at 10 s, skip to the third corner
            }
            let (r, ev) = g.step(t, &pm.pv());
            for e in ev {
                if let MissionEvent::ItemReached(s) = e {
                    reached.push(s);
                }
            }
            pm.step(&r, dt);
        }
        assert_eq!(reached, vec![2, 3]);
        assert!(g.is_complete());
    }

    use ndsc_geo::G0_MPS2;
}
