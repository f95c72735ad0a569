//! The navigator (pure): which reference source flies now: the scenario's built-in trajectory
//! or an offboard setpoint (OFFBOARD), the mission (AUTO.MISSION), a loiter circle
//! (AUTO.LOITER), RTL (AUTO.RTL), the climb-out (AUTO.TAKEOFF).
//!
//! Every switch starts the new generator from the reference flown until then (its position,
//! velocity and acceleration), so the reference stays continuous and the laws need no reset; a
//! new arming does reset them (the commander's engage), because while disarmed the aircraft
//! glided on neutral surfaces and the integrators hold stale values. The one jump: switching
//! back to the built-in trajectory, which is a function of time (the paper's helix) and is
//! rejoined where it is now.

use nalgebra::Vector2;
use nalgebra::Vector3;

use crate::guidance::landing::{AutoLand, LandPhase, LandingParams, LandingStatus, RunwayGeometry};
use crate::guidance::mission::{MissionEvent, MissionGuidance, NavParams};
use crate::guidance::path::{AirData, Leader, LeaderLimits, PathTarget, PosVel};
use crate::guidance::rtl::Rtl;
use crate::guidance::runway::{GroundRoll, GroundThrottle};
use crate::guidance::runway_takeoff::{
    AbortReason, RunwayTakeoff, RunwayTakeoffParams, RunwayTakeoffPhase,
};
use crate::guidance::takeoff::Takeoff;
use crate::guidance::{Reference, ReferenceGenerator, TrajectoryReference};
use crate::vehicle::commander::Refusal;
use crate::vehicle::frame::Frame;
use crate::vehicle::land_detector::NavPhase;
use crate::vehicle::mission::{land_start_seq, MissionItem};
use crate::vehicle::modes::FlightMode;
use crate::vehicle::params::ParamStore;

/// A new generator takes over from the last reference when the aircraft is within this of it
/// [m] (continuous p_d, nothing for the laws to notice); from the aircraft's own position and
/// velocity otherwise.
pub const HANDOVER_M: f64 = 20.0;

/// The leash: when the aircraft is this far from a path generator's reference [m], the
/// generator is restarted from the aircraft's position and velocity. A virtual leader that runs
/// away (a turn the airframe cannot follow, a disarmed glide) otherwise leaves the aircraft
/// chasing a point behind it, where the position loop asks for zero thrust (seen: RTL after a
/// mission leg, the aircraft 1 km past the reference, stalled into the ground).
pub const LEASH_M: f64 = 200.0;

/// At most one leash restart per this long [s].
pub const LEASH_HOLDOFF_S: f64 = 5.0;

/// An offboard setpoint older than this is not used when OFFBOARD is entered [s] (PX4's
/// COM_OF_LOSS_T default is 1 s; ours is looser because a fixed-wing setpoint is a place to go).
pub const SETPOINT_FRESH_S: f64 = 2.0;

/// The landing's roll-out brake [0, 1]: full, as the parked aircraft's (the wheels' friction
/// bounds what it does), reached [`ROLLOUT_BRAKE_RAMP_S`] after the touchdown.
pub const ROLLOUT_BRAKE: f64 = 1.0;

/// The roll-out's brake ramps from 0 at the touchdown to [`ROLLOUT_BRAKE`] over this long [s]
/// (our choice, as a pilot lets the nose wheel down before braking). Measured on the landing
/// Monte Carlo's draws that crashed after touching down: full brake at the touchdown, at
/// 38-40 m/s, pitched the aircraft onto its nose wheel (down to -11 deg) and lifted the main
/// wheels, and the heading diverged on the nose wheel alone (wheelbarrowing) until a wing
/// tip struck.
pub const ROLLOUT_BRAKE_RAMP_S: f64 = 5.0;

/// The roll-out's pitch attitude setpoint [rad]: the attitude at which the Cessna 182 model
/// rests on its three wheels (2.5 deg, batch CSV at t = 0 on configs/scenarios/airfield.toml),
/// so that the elevator neither holds the nose wheel off nor pushes it down. The roll-out
/// starts within `TOUCHDOWN_HEIGHT_M` of the ground, a moment before the wheels touch: with
/// RWTO_PSP's 0 deg there, the elevator pushed the nose down and a quarter of the landings
/// touched down nose wheel first.
pub const ROLLOUT_PITCH_RAD: f64 = 2.5 * std::f64::consts::PI / 180.0;

/// The roll-out's heading setpoint turns at most this fast onto the line [rad/s] (our choice;
/// see [`GroundRoll::heading_rate_max_radps`]): a touchdown crabbed 12 deg into an 8 m/s
/// crosswind otherwise asks the nose wheel for the whole 12 deg at 38 m/s, and the heading
/// oscillation that followed grew into a wing-tip strike (two of the light-turbulence draws).
pub const ROLLOUT_HEADING_RATE_RADPS: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Time constant of the wind estimate's low-pass [s] (our choice: several periods of the
/// light-turbulence gusts at low altitude, a fraction of a loiter-down circle).
pub const WIND_FILTER_S: f64 = 5.0;

/// The wind is measured only above this airspeed [m/s] (in flight).
pub const WIND_MIN_AIRSPEED_MPS: f64 = 15.0;

/// NAV_FW_ALT_RAD: altitude acceptance of a fixed-wing climb [m] (PX4's default, 10 m).
pub const ALT_ACCEPTANCE_M: f64 = 10.0;

/// The references turn at most at this share of what the cascade can follow: the bank limit
/// (FW_R_LIM) and, tighter with the default gains, the bank whose lateral acceleration the
/// position loop can still command, `atan(u_max / g)` (its output saturates at `u_max` per
/// axis). The rest is the loop's reserve for corrections: with the whole limit any error in a
/// turn can only grow (seen: 1 km behind after an RTL turn; guidance::mission's NavParams
/// default reaches the same 20 deg by measurement).
pub const REFERENCE_BANK_SHARE: f64 = 0.8;

/// The bank limit of the references [rad] ([`REFERENCE_BANK_SHARE`]).
pub fn reference_bank_rad(c: &crate::flight::CascadeConfig) -> f64 {
    let u_lat = c
        .position
        .u_max
        .iter()
        .take(2)
        .copied()
        .fold(f64::INFINITY, f64::min);
    let by_accel = (u_lat / ndsc_geo::G0_MPS2).atan();
    REFERENCE_BANK_SHARE * by_accel.min(c.limits.max_bank_deg.to_radians())
}

/// The navigation parameters of the registry's values.
pub fn nav_params(store: &ParamStore) -> NavParams {
    let g = store.guidance();
    let c = store.cascade_config();
    NavParams {
        cruise_speed_mps: g.airspeed_trim_mps,
        speed_min_mps: g.airspeed_min_mps,
        speed_max_mps: g.airspeed_max_mps,
        nav_acc_rad_m: g.acceptance_radius_m,
        nav_loiter_rad_m: g.loiter_radius_m,
        alt_acc_rad_m: ALT_ACCEPTANCE_M,
        rtl_return_alt_m: g.rtl_return_alt_m,
        takeoff_alt_m: g.takeoff_alt_m,
        limits: LeaderLimits::new(
            reference_bank_rad(&c),
            c.limits.max_climb_mps,
            c.limits.max_descent_mps,
        ),
        landing: LandingParams {
            glide_slope_rad: g.landing_slope_deg.to_radians(),
            flare_alt_m: g.flare_alt_m,
            flare_sink_mps: g.flare_sink_mps,
            approach_speed_mps: if g.landing_airspeed_mps > 0.0 {
                g.landing_airspeed_mps
            } else {
                g.airspeed_min_mps
            },
            abort_alt_m: g.abort_alt_m,
            ..LandingParams::default()
        },
        runway: None,
    }
}

/// The reference source flown now.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Source {
    /// The scenario's trajectory at the loop time.
    Builtin,
    /// The leader following one target (loiter, offboard setpoint).
    Path {
        leader: Leader,
        target: PathTarget,
        alt_up_m: f64,
    },
    Mission(MissionGuidance),
    Rtl(Rtl),
    Takeoff(Takeoff),
    /// AUTO.LAND (and RTL onto the runway).
    Land(AutoLand),
    /// MAV_CMD_DO_GO_AROUND: the climb-out along the approach course, then a loiter.
    GoAround(Takeoff),
    /// On the ground, not flying (any mode while landed, until a takeoff starts): the reference
    /// is the aircraft itself.
    Parked,
    /// The runway takeoff, then what follows it.
    RunwayTakeoff {
        takeoff: RunwayTakeoff,
        then: AfterTakeoff,
    },
}

/// What follows a runway takeoff's climb-out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AfterTakeoff {
    /// The climb to the takeoff altitude, then a loiter (a command or AUTO.TAKEOFF).
    Loiter,
    /// The mission, after its NAV_TAKEOFF item `takeoff_seq`.
    Mission { takeoff_seq: u16 },
}

/// What one navigator step produced besides the reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NavNotes {
    /// The leash restarted the generator (the text to say).
    pub leash: Option<String>,
    /// Mission progress.
    pub mission: Vec<MissionEvent>,
    /// The climb-out reached its altitude on this step.
    pub climbed: bool,
    /// The landing's status, while a landing is flown (mission LAND item, AUTO.LAND).
    pub land: Option<LandingStatus>,
    /// The runway takeoff entered this phase on this step.
    pub takeoff_phase: Option<RunwayTakeoffPhase>,
    /// On the wheels: the ground roll to fly instead of the reference.
    pub ground: Option<GroundRoll>,
    /// The runway takeoff's climb-out: fly it at the takeoff throttle.
    pub takeoff_throttle: bool,
    /// Why the runway takeoff was aborted (with `takeoff_phase` = Aborted).
    pub takeoff_abort: Option<AbortReason>,
}

/// What AUTO.RTL flies, as the autopilot chose it from RTL_TYPE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RtlRoute {
    /// Straight home: the runway's landing pattern when the vehicle knows a runway (AUTO.LAND's
    /// own), else the loiter over home.
    Home,
    /// Straight to the rally point the RTL frame's home was moved to, and the loiter over it.
    Rally,
    /// The mission from item `seq` on: its DO_LAND_START (straight to the landing pattern) or
    /// the current item (the mission path to the landing).
    Mission(u16),
}

/// The navigator.
#[derive(Clone, Debug)]
pub struct Navigator {
    builtin: TrajectoryReference,
    source: Source,
    last_ref: Option<Reference>,
    speed_override_mps: Option<f64>,
    /// The last offboard setpoint NED [m] and when it came [s].
    setpoint: Option<(Vector3<f64>, f64)>,
    last_leash_s: Option<f64>,
    runway: Option<RunwayGeometry>,
    land_status: Option<LandingStatus>,
    gear_height_m: f64,
    /// The last airspeed observed [m/s] (the runway takeoff's rotation).
    airspeed_mps: f64,
    /// The horizontal wind measured from the air data, low-passed ([`WIND_FILTER_S`]),
    /// north-east [m/s], and the time of its last update [s].
    wind_ne_mps: Vector2<f64>,
    wind_t_s: Option<f64>,
    /// The last heading observed [rad] (the runway takeoff's abort).
    heading_rad: f64,
    /// The route AUTO.RTL flies when entered.
    rtl_route: RtlRoute,
}

impl Navigator {
    /// Flying the scenario's trajectory.
    pub fn new(builtin: TrajectoryReference) -> Self {
        Self {
            builtin,
            source: Source::Builtin,
            last_ref: None,
            speed_override_mps: None,
            setpoint: None,
            last_leash_s: None,
            runway: None,
            land_status: None,
            gear_height_m: 0.0,
            airspeed_mps: 0.0,
            wind_ne_mps: Vector2::zeros(),
            wind_t_s: None,
            heading_rad: f64::NAN,
            rtl_route: RtlRoute::Home,
        }
    }

    /// The route the next AUTO.RTL entry flies (the autopilot chooses it from RTL_TYPE).
    pub fn set_rtl_route(&mut self, route: RtlRoute) {
        self.rtl_route = route;
    }

    /// This tick's airspeed [m/s].
    pub fn observe_airspeed(&mut self, airspeed_mps: f64) {
        self.airspeed_mps = airspeed_mps;
    }

    /// This tick's horizontal wind measured at `now_s` [s] (ground velocity less air velocity,
    /// north-east [m/s]), taken only in flight (above [`WIND_MIN_AIRSPEED_MPS`]: on the ground
    /// alpha and beta mean nothing) and low-passed over [`WIND_FILTER_S`] (turbulence is not
    /// wind to fly a circuit by).
    pub fn observe_wind(&mut self, now_s: f64, wind_ne_mps: Vector2<f64>) {
        if !(wind_ne_mps.iter().all(|w| w.is_finite()) && self.airspeed_mps > WIND_MIN_AIRSPEED_MPS)
        {
            return;
        }
        match self.wind_t_s {
            None => self.wind_ne_mps = wind_ne_mps,
            Some(t0) => {
                let dt = (now_s - t0).max(0.0);
                let k = 1.0 - (-dt / WIND_FILTER_S).exp();
                self.wind_ne_mps += (wind_ne_mps - self.wind_ne_mps) * k;
            }
        }
        self.wind_t_s = Some(now_s);
    }

    /// The horizontal wind estimate, north-east [m/s].
    pub fn wind_ne_mps(&self) -> Vector2<f64> {
        self.wind_ne_mps
    }

    /// This tick's heading [rad].
    pub fn observe_heading(&mut self, heading_rad: f64) {
        self.heading_rad = heading_rad;
    }

    /// On the ground: fly nothing (the reference is the aircraft).
    pub fn park(&mut self) {
        self.source = Source::Parked;
        self.last_ref = None;
    }

    /// Starts the runway takeoff at `t_s` [s] from `pv` on the line through `from_ne_m` on
    /// `course_rad` [rad], to `target_alt_up_m` [m up]; `then` follows the climb-out.
    #[allow(clippy::too_many_arguments)]
    pub fn runway_takeoff(
        &mut self,
        t_s: f64,
        pv: &PosVel,
        from_ne_m: Vector2<f64>,
        course_rad: f64,
        target_alt_up_m: f64,
        then: AfterTakeoff,
        p: &NavParams,
        rp: RunwayTakeoffParams,
    ) {
        self.last_ref = None;
        self.source = Source::RunwayTakeoff {
            takeoff: RunwayTakeoff::new(t_s, pv, from_ne_m, course_rad, target_alt_up_m, *p, rp),
            then,
        };
    }

    /// The phase flown, for the landed state. A landing source reports
    /// [`NavPhase::Landing`] here.
    pub fn phase(&self) -> NavPhase {
        match &self.source {
            Source::RunwayTakeoff { .. } => NavPhase::Takeoff,
            Source::Takeoff(g) if !g.climbed() => NavPhase::Takeoff,
            _ if self.land_status.is_some() => NavPhase::Landing,
            _ => NavPhase::Cruise,
        }
    }

    /// Whether the source flies on the wheels when the aircraft is landed (a takeoff roll; a
    /// landing's roll-out): otherwise a landed aircraft is parked whatever the mode.
    pub fn flies_on_ground(&self) -> bool {
        matches!(&self.source, Source::RunwayTakeoff { .. })
            || matches!(self.land_phase(), Some(LandPhase::Rollout))
    }

    /// The runway takeoff's phase, when one is flown.
    pub fn runway_takeoff_phase(&self) -> Option<RunwayTakeoffPhase> {
        match &self.source {
            Source::RunwayTakeoff { takeoff, .. } => Some(takeoff.phase()),
            _ => None,
        }
    }

    /// The runway AUTO.LAND and RTL land on (None: land straight ahead, RTL loiters).
    pub fn set_runway(&mut self, runway: Option<RunwayGeometry>) {
        self.runway = runway;
    }

    /// The CG's height above the ground when the main wheels touch it [m] (the landing's
    /// ground reference).
    pub fn set_gear_height_m(&mut self, h_m: f64) {
        self.gear_height_m = if h_m.is_finite() { h_m.max(0.0) } else { 0.0 };
    }

    /// `p` with the runway and the gear height.
    fn with_runway(&self, p: &NavParams) -> NavParams {
        let mut q = NavParams {
            runway: self.runway,
            ..*p
        };
        q.landing.gear_height_m = self.gear_height_m;
        q
    }

    /// The landing's phase while one is flown (what the land detector is told: LANDING from
    /// the final to the touchdown).
    pub fn land_phase(&self) -> Option<LandPhase> {
        self.land_status.map(|s| s.phase)
    }

    /// AUTO.LAND's source: the runway's own pattern, else straight ahead; the ground at home.
    fn land_source(&self, start: &Reference, now_s: f64, p: &NavParams, frame: &Frame) -> Source {
        let ground_up = -frame.home_ned_m.z;
        let mut lp = p.landing;
        lp.approach_speed_mps = lp
            .approach_speed_mps
            .clamp(p.speed_min_mps, p.speed_max_mps);
        Source::Land(match &self.runway {
            Some(rw) => AutoLand::on_runway(
                start,
                now_s,
                rw,
                ground_up,
                crate::guidance::mission::LOITER_RADIUS_MARGIN
                    * p.limits
                        .turn_radius_m(lp.approach_speed_mps + self.wind_ne_mps.norm()),
                p.alt_acc_rad_m,
                lp,
                p.limits,
            ),
            None => AutoLand::straight_ahead(start, now_s, ground_up, lp, p.limits),
        })
    }

    /// DO_LAND_START: the mission from its landing sequence (AUTO.MISSION). Refused when the
    /// mission does not land: nothing changed.
    pub fn land_start(
        &mut self,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
        frame: &Frame,
        mission: &[MissionItem],
    ) -> Result<(), Refusal> {
        let p = &self.with_runway(p);
        let Some(seq) = land_start_seq(mission) else {
            return Err(Refusal::Invalid(
                "DO_LAND_START: the mission has no landing (no DO_LAND_START ... NAV_LAND)".into(),
            ));
        };
        let start = self.start_ref(pv);
        self.source = Source::Mission(MissionGuidance::new(
            mission, seq, *frame, *p, &start, now_s,
        ));
        Ok(())
    }

    /// MAV_CMD_DO_GO_AROUND: aborts the landing flown (before the touchdown) with a climb-out
    /// on the present course to `alt_above_ground_m` (None = MIS_LND_ABRT_ALT), then a loiter.
    /// Refused when no landing is flown or the aircraft is on the ground: nothing changed.
    pub fn go_around(
        &mut self,
        alt_above_ground_m: Option<f64>,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
        frame: &Frame,
    ) -> Result<(), Refusal> {
        let ground_up = match (&self.source, self.land_status) {
            (Source::Land(l), _) => l.approach().ground_up_m,
            (Source::Mission(m), Some(_)) if m.landing_seq().is_some() => {
                m.landing_ground_up_m().unwrap_or(-frame.home_ned_m.z)
            }
            _ => return Err(Refusal::Invalid("Go-around: no landing in progress".into())),
        };
        if matches!(
            self.land_phase(),
            Some(LandPhase::Rollout | LandPhase::Stopped)
        ) {
            return Err(Refusal::Invalid("Go-around: already on the ground".into()));
        }
        let alt = alt_above_ground_m.unwrap_or(p.landing.abort_alt_m);
        if !(alt.is_finite() && alt > 0.0) {
            return Err(Refusal::Invalid(format!(
                "Go-around altitude {alt} m invalid"
            )));
        }
        let start = self.start_ref(pv);
        let climb = NavParams {
            takeoff_alt_m: ground_up + alt + frame.home_ned_m.z,
            ..*p
        };
        self.source = Source::GoAround(Takeoff::new(&start, now_s, frame, climb));
        self.land_status = None;
        Ok(())
    }

    /// The source flown.
    pub fn source(&self) -> &Source {
        &self.source
    }

    /// Commanded airspeed [m/s].
    pub fn speed_cmd_mps(&self, p: &NavParams) -> f64 {
        match &self.source {
            Source::Mission(m) => m.speed_cmd_mps(),
            _ => self.speed_override_mps.unwrap_or(p.cruise_speed_mps),
        }
    }

    /// The reference to take over from: the last one flown when the aircraft is near it
    /// ([`HANDOVER_M`]), else the aircraft's position and velocity.
    pub fn start_ref(&self, pv: &PosVel) -> Reference {
        match self.last_ref {
            Some(r) if (r.pos_ned_m - pv.pos_ned_m).norm() <= HANDOVER_M => r,
            _ => Reference {
                pos_ned_m: pv.pos_ned_m,
                vel_ned_mps: pv.vel_ned_mps,
                ..Reference::default()
            },
        }
    }

    /// A loiter circle tangent to the course from the reference taken over.
    pub fn loiter_here(&self, pv: &PosVel, now_s: f64, p: &NavParams) -> Source {
        let start = self.start_ref(pv);
        let leader = Leader::from_reference(&start, now_s, &p.limits);
        let r = p.loiter_radius_m(None, leader.speed_mps.max(self.speed_cmd_mps(p)));
        let t = leader.tangent();
        // Tangent to the course, clockwise: the reference turns onto it without a transient.
        Source::Path {
            target: PathTarget::Orbit {
                center_ne_m: leader.pos_ne_m + Vector2::new(-t.y, t.x) * r,
                radius_m: r,
                clockwise: true,
            },
            alt_up_m: leader.alt_m,
            leader,
        }
    }

    fn orbit_at(
        &self,
        center: Vector2<f64>,
        alt_up_m: f64,
        radius_m: Option<f64>,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
    ) -> Source {
        let leader = Leader::from_reference(&self.start_ref(pv), now_s, &p.limits);
        let r = p.loiter_radius_m(radius_m.map(|r| r as f32), self.speed_cmd_mps(p));
        Source::Path {
            leader,
            target: PathTarget::Orbit {
                center_ne_m: center,
                radius_m: r,
                clockwise: true,
            },
            alt_up_m,
        }
    }

    /// Starts the source of `mode` (the mission from item `first`). Refused: nothing changed.
    #[allow(clippy::too_many_arguments)]
    pub fn enter(
        &mut self,
        mode: FlightMode,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
        frame: &Frame,
        mission: &[MissionItem],
        first: u16,
    ) -> Result<(), Refusal> {
        let p = &self.with_runway(p);
        let start = self.start_ref(pv);
        self.source = match mode {
            FlightMode::Offboard => match self.setpoint {
                Some((sp, t)) if now_s - t <= SETPOINT_FRESH_S => {
                    self.orbit_at(Vector2::new(sp.x, sp.y), -sp.z, None, pv, now_s, p)
                }
                _ => Source::Builtin,
            },
            FlightMode::Loiter => self.loiter_here(pv, now_s, p),
            FlightMode::Rtl => match self.rtl_route {
                // The mission's landing (RTL_TYPE 1, 3) or the mission path to it (2).
                RtlRoute::Mission(seq) if (seq as usize) < mission.len() => Source::Mission(
                    MissionGuidance::new(mission, seq, *frame, *p, &start, now_s),
                ),
                RtlRoute::Home if self.runway.is_some() => {
                    self.land_source(&start, now_s, p, frame)
                }
                _ => Source::Rtl(Rtl::new(&start, now_s, frame, *p)),
            },
            FlightMode::Land => self.land_source(&start, now_s, p, frame),
            FlightMode::Takeoff => Source::Takeoff(Takeoff::new(&start, now_s, frame, *p)),
            FlightMode::Mission => {
                if mission.is_empty() {
                    return Err(Refusal::NoMission);
                }
                let first = first.min(mission.len() as u16 - 1);
                Source::Mission(MissionGuidance::new(
                    mission, first, *frame, *p, &start, now_s,
                ))
            }
        };
        Ok(())
    }

    /// Loiter around `center_ne_m` (None = here) at `alt_up_m` [m] (None = the current one),
    /// radius `radius_m` [m] (None = NAV_LOITER_RAD). Refused: nothing changed.
    pub fn loiter_at(
        &mut self,
        center_ne_m: Option<Vector2<f64>>,
        alt_up_m: Option<f64>,
        radius_m: Option<f64>,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
    ) -> Result<(), Refusal> {
        let here = self.start_ref(pv);
        let alt = alt_up_m.unwrap_or(-here.pos_ned_m.z);
        if !alt.is_finite() || radius_m.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
            return Err(Refusal::Invalid(
                "Reposition: bad altitude or radius".into(),
            ));
        }
        self.source = match center_ne_m {
            Some(c) => self.orbit_at(c, alt, radius_m, pv, now_s, p),
            None => {
                let mut s = self.loiter_here(pv, now_s, p);
                if let Source::Path { alt_up_m, .. } = &mut s {
                    *alt_up_m = alt;
                }
                s
            }
        };
        Ok(())
    }

    /// DO_CHANGE_SPEED (None = back to FW_AIRSPD_TRIM). Refused: nothing changed.
    pub fn change_speed(&mut self, v: Option<f64>, p: &NavParams) -> Result<(), Refusal> {
        if let Some(v) = v {
            if !(v.is_finite() && (p.speed_min_mps..=p.speed_max_mps).contains(&v)) {
                return Err(Refusal::Invalid(format!(
                    "Speed {v:.1} m/s outside [{:.0}, {:.0}] (FW_AIRSPD_MIN/MAX)",
                    p.speed_min_mps, p.speed_max_mps
                )));
            }
        }
        self.speed_override_mps = v;
        Ok(())
    }

    /// An offboard setpoint NED [m]; flown at once when `in_offboard` and it moved.
    pub fn offboard(
        &mut self,
        sp: Vector3<f64>,
        in_offboard: bool,
        pv: &PosVel,
        now_s: f64,
        p: &NavParams,
    ) -> Result<(), Refusal> {
        if !sp.iter().all(|x| x.is_finite()) {
            return Err(Refusal::Invalid("Setpoint not finite".into()));
        }
        self.setpoint = Some((sp, now_s));
        if in_offboard {
            let moved = match &self.source {
                Source::Path {
                    target: PathTarget::Orbit { center_ne_m, .. },
                    alt_up_m,
                    ..
                } => {
                    (center_ne_m - Vector2::new(sp.x, sp.y)).norm() > 0.5
                        || (alt_up_m + sp.z).abs() > 0.5
                }
                _ => true,
            };
            if moved {
                self.source = self.orbit_at(Vector2::new(sp.x, sp.y), -sp.z, None, pv, now_s, p);
            }
        }
        Ok(())
    }

    /// When the offboard setpoint flown now arrived [s]: `Some` only while a ground setpoint is
    /// the source (a path to it), `None` on the built-in trajectory or any other source. What
    /// the offboard-loss failsafe watches in OFFBOARD.
    pub fn setpoint_flown_since_s(&self) -> Option<f64> {
        match (&self.source, self.setpoint) {
            (Source::Path { .. }, Some((_, t))) => Some(t),
            _ => None,
        }
    }

    /// Loiter here instead of what is flown.
    pub fn hold(&mut self, pv: &PosVel, now_s: f64, p: &NavParams) {
        self.source = self.loiter_here(pv, now_s, p);
    }

    /// MISSION_SET_CURRENT while flying the mission.
    pub fn mission_set_current(&mut self, seq: u16) {
        if let Source::Mission(m) = &mut self.source {
            m.set_current(seq);
        }
    }

    /// Restarts the path generator from the aircraft (the leash, [`LEASH_M`]); the mission
    /// one from the stored `mission`.
    fn leash(
        &mut self,
        t_s: f64,
        pv: &PosVel,
        p: &NavParams,
        frame: &Frame,
        mission: &[MissionItem],
    ) -> Option<String> {
        let last = self.last_ref?;
        let d = (last.pos_ned_m - pv.pos_ned_m).norm();
        if d <= LEASH_M
            || matches!(
                self.source,
                Source::Builtin | Source::Parked | Source::RunwayTakeoff { .. }
            )
        {
            return None;
        }
        if self
            .last_leash_s
            .is_some_and(|t| t_s - t < LEASH_HOLDOFF_S && t_s >= t)
        {
            return None;
        }
        self.last_leash_s = Some(t_s);
        let p = &self.with_runway(p);
        self.last_ref = None; // start from the aircraft
        let start = self.start_ref(pv);
        self.source = match &self.source {
            Source::Builtin | Source::Parked | Source::RunwayTakeoff { .. } => return None,
            Source::Path {
                target, alt_up_m, ..
            } => Source::Path {
                leader: Leader::from_reference(&start, t_s, &p.limits),
                target: *target,
                alt_up_m: *alt_up_m,
            },
            Source::Mission(m) => {
                let cur = m.current();
                Source::Mission(MissionGuidance::new(mission, cur, *frame, *p, &start, t_s))
            }
            Source::Rtl(g) => Source::Rtl(g.restart(&start, t_s, *p)),
            Source::Takeoff(_) => Source::Takeoff(Takeoff::new(&start, t_s, frame, *p)),
            // A landing or go-around that ran away is not restarted blindly: hold here.
            Source::Land(_) | Source::GoAround(_) => self.loiter_here(pv, t_s, p),
        };
        self.land_status = None;
        Some(format!("Guidance: reference re-anchored ({d:.0} m away)"))
    }

    /// The reference at `t_s` [s] for the vehicle at `pv`, and what happened on the way.
    pub fn step(
        &mut self,
        t_s: f64,
        pv: &PosVel,
        p: &NavParams,
        frame: &Frame,
        mission: &[MissionItem],
    ) -> (Reference, NavNotes) {
        let p = &self.with_runway(p);
        let speed = self.speed_cmd_mps(p);
        let mut notes = NavNotes {
            leash: self.leash(t_s, pv, p, frame, mission),
            ..NavNotes::default()
        };
        let mut land = None;
        let mut land_approach = None;
        let air = AirData {
            airspeed_mps: self.airspeed_mps,
            wind_ne_mps: self.wind_ne_mps,
        };
        let r = match &mut self.source {
            Source::Builtin => self.builtin.sample(t_s),
            Source::Path {
                leader,
                target,
                alt_up_m,
            } => {
                leader.advance(t_s, target, speed, *alt_up_m, &p.limits);
                leader.reference()
            }
            Source::Mission(m) => {
                m.set_air_data(air);
                let (r, ev) = m.step(t_s, pv);
                notes.mission = ev;
                land = m.land_status();
                land_approach = m.landing_approach();
                r
            }
            Source::Land(g) => {
                g.set_air_data(air);
                let (r, st) = g.step(t_s, pv);
                land = st;
                land_approach = Some(*g.approach());
                r
            }
            Source::GoAround(g) => g.step(t_s, pv).0,
            Source::Rtl(g) => g.step(t_s, pv).0,
            Source::Takeoff(g) => {
                let (r, climbed) = g.step(t_s, pv);
                notes.climbed = climbed;
                r
            }
            Source::Parked => Reference {
                pos_ned_m: pv.pos_ned_m,
                vel_ned_mps: pv.vel_ned_mps,
                ..Reference::default()
            },
            Source::RunwayTakeoff { takeoff, .. } => {
                let s = takeoff.step(t_s, pv, self.airspeed_mps, self.heading_rad);
                notes.takeoff_phase = s.entered;
                notes.ground = s.ground;
                notes.takeoff_throttle = s.takeoff_throttle;
                if s.entered == Some(RunwayTakeoffPhase::Aborted) {
                    notes.takeoff_abort = takeoff.abort_reason();
                }
                s.reference
            }
        };
        self.land_status = land;
        notes.land = land;
        // The roll-out on the wheels: the ground-roll controller on the centre line, engine
        // idle (a target speed of 0), brake on.
        if let (Some(st), Some(a)) = (land, land_approach) {
            if matches!(st.phase, LandPhase::Rollout | LandPhase::Stopped) {
                notes.ground = Some(GroundRoll {
                    from_ne_m: a.land_ne_m,
                    course_rad: a.course.y.atan2(a.course.x),
                    throttle: GroundThrottle::Speed(0.0),
                    brake: ROLLOUT_BRAKE
                        * st.since_touchdown_s
                            .map_or(0.0, |t| (t / ROLLOUT_BRAKE_RAMP_S).min(1.0)),
                    pitch_rad: ROLLOUT_PITCH_RAD,
                    heading_rate_max_radps: Some(ROLLOUT_HEADING_RATE_RADPS),
                });
            }
        }
        self.last_ref = Some(r);
        if notes.takeoff_phase == Some(RunwayTakeoffPhase::Done) {
            self.after_takeoff(t_s, pv, p, frame, mission, &mut notes);
        }
        (r, notes)
    }

    /// The climb-out is done: hand over to what follows it, from the reference flown.
    fn after_takeoff(
        &mut self,
        t_s: f64,
        pv: &PosVel,
        p: &NavParams,
        frame: &Frame,
        mission: &[MissionItem],
        notes: &mut NavNotes,
    ) {
        let Source::RunwayTakeoff { takeoff, then } = &self.source else {
            return;
        };
        let start = self.start_ref(pv);
        let target = takeoff.target_alt_up_m();
        self.source = match *then {
            AfterTakeoff::Mission { takeoff_seq } if !mission.is_empty() => {
                let next = (takeoff_seq + 1).min(mission.len() as u16 - 1);
                if next != takeoff_seq {
                    notes.mission.push(MissionEvent::ItemReached(takeoff_seq));
                }
                Source::Mission(MissionGuidance::new(mission, next, *frame, *p, &start, t_s))
            }
            _ => {
                // The air-start climb-out's end: climb the rest, then loiter.
                let p2 = NavParams {
                    takeoff_alt_m: target + frame.home_ned_m.z,
                    ..*p
                };
                Source::Takeoff(Takeoff::new(&start, t_s, frame, p2))
            }
        };
    }

    /// Whether the climb-out is flown and has reached its altitude.
    pub fn takeoff_climbed(&self) -> bool {
        matches!(&self.source, Source::Takeoff(g) if g.climbed())
    }

    /// Whether the mission generator is flying and complete.
    pub fn mission_complete(&self) -> bool {
        matches!(&self.source, Source::Mission(m) if m.is_complete())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Helix;

    /// The point mass follows any reference: a 45 deg bank limit and a 350 m loiter radius keep
    /// the test short.
    fn params() -> NavParams {
        NavParams {
            nav_loiter_rad_m: 350.0,
            limits: LeaderLimits::new(45f64.to_radians(), 4.0, 6.0),
            ..NavParams::default()
        }
    }

    #[test]
    fn hold_here_enters_its_circle_without_a_transient() {
        let p = params();
        let start = Reference {
            pos_ned_m: Vector3::new(100.0, 200.0, -120.0),
            vel_ned_mps: Vector3::new(0.0, 50.0, 0.0),
            ..Reference::default()
        };
        let mut n = Navigator::new(TrajectoryReference::Helix(Helix::paper(100.0)));
        let pv = PosVel {
            pos_ned_m: start.pos_ned_m,
            vel_ned_mps: start.vel_ned_mps,
        };
        n.hold(&pv, 10.0, &p);
        let Source::Path {
            target:
                PathTarget::Orbit {
                    center_ne_m,
                    radius_m,
                    ..
                },
            ..
        } = *n.source()
        else {
            panic!()
        };
        // Flying east, clockwise: the centre is south of us, one radius away.
        assert!((center_ne_m - Vector2::new(100.0 - radius_m, 200.0)).norm() < 1e-9);
        let frame = Frame::default();
        let mut worst = 0.0f64;
        for k in 1..=20_000 {
            // The aircraft stays on the reference (no leash restart).
            let (r, _) = n.step(10.0 + k as f64 * 0.01, &pv_of(&n, &pv), &p, &frame, &[]);
            worst = worst.max(((r.pos_ned_m.xy() - center_ne_m).norm() - radius_m).abs());
            assert!((r.pos_ned_m.z + 120.0).abs() < 1e-9);
        }
        // Only the bank build-up at the start (<= 30 deg/s) moves it off the circle.
        assert!(worst < 10.0, "{worst}");
    }

    /// The aircraft where the last reference was (`pv` before the first step).
    fn pv_of(n: &Navigator, pv: &PosVel) -> PosVel {
        match n.last_ref {
            Some(r) => PosVel {
                pos_ned_m: r.pos_ned_m,
                vel_ned_mps: r.vel_ned_mps,
            },
            None => *pv,
        }
    }
}
