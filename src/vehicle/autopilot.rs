//! The autopilot core (pure): the one owner of the vehicle's state: modes and arming
//! ([`Commander`]), the parameter store, the mission store, the local frame and home
//! ([`Frame`]), the failsafes and the navigator. PX4's commander and navigator in one object;
//! the ground protocol machines borrow its stores, the shell feeds it observations.
//!
//! Per tick: [`Autopilot::observe`] takes the state (health, bad-state failsafe), the ground's
//! commands are applied ([`Autopilot::apply`], judged on this tick's state), then
//! [`Autopilot::step`] gives the reference to fly, what to report, and whether the output is
//! overridden. A refused command changes nothing and says why ([`Refusal`]).
//!
//! On the ground (a scenario with `[runway]` and `on_ground`, [`Autopilot::on_ground`]) the
//! vehicle boots DISARMED in AUTO.LOITER (PX4's HOLD) and parked: whatever the mode, a landed
//! aircraft does not fly until a takeoff starts (AUTO.TAKEOFF or NAV_TAKEOFF, or AUTO.MISSION
//! whose first item is a NAV_TAKEOFF, each once armed). The land detector
//! ([`crate::vehicle::land_detector`]) gives the landed state and drives the automatic disarms.

use nalgebra::Vector2;

use crate::guidance::mission::{MissionEvent, NavParams};
use crate::guidance::path::PosVel;
use crate::guidance::runway::{wrap_pi, GroundRoll, Runway};
use crate::guidance::runway_takeoff::RunwayTakeoffPhase;
use crate::guidance::{Reference, TrajectoryReference};
use crate::protocol::Severity;
use crate::vehicle::arming::{prearm, AutoDisarm, Health, PreArm};
use crate::vehicle::commander::{Commander, Refusal, VehicleCommand};
use crate::vehicle::failsafe::{
    LinkChange, LinkFailsafe, Observation, OffboardFailsafe, StateFailsafe,
};
use crate::vehicle::frame::Frame;
use crate::vehicle::geofence::{self, Breach, FenceError, FenceStore, RallyStore};
use crate::vehicle::land_detector::{landed_state, LandDetector, LandedState, Motion};
use crate::vehicle::mission::land_start_seq;
use crate::vehicle::mission::{ItemError, ItemKind, MissionItem, MissionStore};
use crate::vehicle::modes::FlightMode;
use crate::vehicle::navigator::{nav_params, AfterTakeoff, Navigator, RtlRoute};
use crate::vehicle::params::{
    DatalinkLossAction, FenceAction, OffboardLossAction, ParamStore, RtlType,
};

/// Something the ground (or the shell) should hear about.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The mode changed (send a heartbeat now).
    ModeChanged(FlightMode),
    /// Armed or disarmed (the heartbeat's SAFETY_ARMED flag changed: send a heartbeat now, or
    /// the link's wall-clock heartbeat would repeat the old flag for up to a second).
    ArmedChanged(bool),
    /// Mission progress (the store's current item already follows it).
    Mission(MissionEvent),
    /// A text for the ground.
    Text(Severity, String),
    /// Home moved (send HOME_POSITION).
    HomeChanged,
    /// Engage or the end of a failsafe: the shell resets the laws.
    ResetLaws,
}

fn info(t: impl Into<String>) -> Event {
    Event::Text(Severity::Info, t.into())
}

/// Why a flight could not start on a mission ([`Autopilot::start_on_mission`]). The message
/// says the cause, so the cause is not also its `source` (a report would print it twice).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MissionStartError {
    /// The mission failed the upload's validation.
    #[error("mission refused: {0}")]
    Invalid(ItemError),
    /// AUTO.MISSION was refused.
    #[error("AUTO.MISSION refused: {0}")]
    Refused(Refusal),
}

impl From<ItemError> for MissionStartError {
    fn from(e: ItemError) -> Self {
        Self::Invalid(e)
    }
}

impl From<Refusal> for MissionStartError {
    fn from(e: Refusal) -> Self {
        Self::Refused(e)
    }
}

/// Whether the shell replaces the laws' output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Override {
    /// Fly the laws' output.
    None,
    /// Disarmed: neutral surfaces, zero throttle.
    Neutral,
    /// Bad state (armed): the trim command the shell computed once.
    FailsafeTrim,
    /// Landing from the flare on: the laws' output with the throttle at 0.
    ThrottleCut,
    /// The runway takeoff's climb-out: the laws' output with the takeoff throttle
    /// (RWTO_MAX_THR), PX4's climb-out.
    TakeoffThrottle,
    /// Armed and landed, nothing flown on the wheels: neutral surfaces, zero throttle, the
    /// brake set.
    Parked,
}

/// What one step produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The reference to fly.
    pub reference: Reference,
    /// What to report, in order.
    pub events: Vec<Event>,
    /// Whether the output is replaced.
    pub output: Override,
    /// On the wheels (a takeoff roll, a roll-out): the ground roll to fly instead of the
    /// reference (with [`Override::None`]).
    pub ground_roll: Option<GroundRoll>,
}

/// A takeoff's course closer than this to the runway's flies the runway's centre line [rad].
pub const RUNWAY_ALIGN_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// The lowest takeoff altitude above the aircraft accepted [m] (MIS_TAKEOFF_ALT's minimum).
pub const TAKEOFF_MIN_CLIMB_M: f64 = 10.0;

/// The autopilot core.
#[derive(Clone, Debug)]
pub struct Autopilot {
    commander: Commander,
    navigator: Navigator,
    params: ParamStore,
    mission: MissionStore,
    frame: Frame,
    state_fs: StateFailsafe,
    link_fs: LinkFailsafe,
    fence: FenceStore,
    rally: RallyStore,
    /// Why the vehicle is outside its fence (None: inside, or not checked).
    fence_breach: Option<Breach>,
    offboard_fs: OffboardFailsafe,
    nav: NavParams,
    nav_generation: u64,
    /// The vehicle's position and velocity of this tick's observation.
    pv: PosVel,
    /// Heading of this tick's observation [rad].
    heading_rad: f64,
    /// The runway the vehicle knows (the scenario's `[runway]`).
    runway: Option<Runway>,
    detector: LandDetector,
    auto_disarm: AutoDisarm,
    /// The altitude of a NAV_TAKEOFF accepted before the arming [m up].
    pending_takeoff_up_m: Option<f64>,
}

impl Autopilot {
    /// ARMED in OFFBOARD flying `builtin` (the aircraft starts in the air), in `frame`, with
    /// the parameters `params`, no mission.
    pub fn new(builtin: TrajectoryReference, frame: Frame, params: ParamStore) -> Self {
        Self {
            commander: Commander::new(),
            navigator: Navigator::new(builtin),
            nav: nav_params(&params),
            nav_generation: params.generation(),
            params,
            mission: MissionStore::default(),
            frame,
            state_fs: StateFailsafe::default(),
            link_fs: LinkFailsafe::default(),
            fence: FenceStore::default(),
            rally: RallyStore::default(),
            fence_breach: None,
            offboard_fs: OffboardFailsafe::default(),
            pv: PosVel::default(),
            heading_rad: 0.0,
            runway: None,
            detector: LandDetector::new(false),
            auto_disarm: AutoDisarm::new(true, 0.0),
            pending_takeoff_up_m: None,
        }
    }

    /// On the ground (at rest on its wheels): DISARMED in AUTO.LOITER, landed, parked, with
    /// the runway it stands on when known.
    pub fn on_ground(
        builtin: TrajectoryReference,
        frame: Frame,
        params: ParamStore,
        runway: Option<Runway>,
    ) -> Self {
        let mut a = Self::new(builtin, frame, params);
        a.commander = Commander::on_ground();
        a.navigator.park();
        a.detector = LandDetector::new(true);
        a.auto_disarm = AutoDisarm::new(false, 0.0);
        a.set_runway(runway);
        a
    }

    /// The CG's height above the ground when the main wheels touch it [m] (the airframe's;
    /// the landing flares down to it).
    pub fn set_gear_height_m(&mut self, h_m: f64) {
        self.navigator.set_gear_height_m(h_m);
    }

    /// The runway known to the vehicle.
    pub fn runway(&self) -> Option<&Runway> {
        self.runway.as_ref()
    }

    /// Sets the runway (the scenario's `[runway]`).
    pub fn set_runway(&mut self, runway: Option<Runway>) {
        self.runway = runway;
        self.navigator.set_runway(
            runway
                .as_ref()
                .map(crate::guidance::landing::RunwayGeometry::from),
        );
    }

    /// The land detector's verdict.
    pub fn landed(&self) -> bool {
        self.detector.landed()
    }

    /// EXTENDED_SYS_STATE's landed state.
    pub fn landed_state(&self) -> LandedState {
        landed_state(self.detector.landed(), self.navigator.phase())
    }

    /// The runway takeoff's phase, when one is flown.
    pub fn runway_takeoff_phase(&self) -> Option<RunwayTakeoffPhase> {
        self.navigator.runway_takeoff_phase()
    }

    /// The mode flown.
    pub fn mode(&self) -> FlightMode {
        self.commander.mode()
    }

    /// Armed.
    pub fn armed(&self) -> bool {
        self.commander.armed()
    }

    /// Health as last observed.
    pub fn health(&self) -> &Health {
        &self.commander.health
    }

    /// Health, to set it directly (tests).
    pub fn health_mut(&mut self) -> &mut Health {
        &mut self.commander.health
    }

    /// The local frame and home.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The parameter store.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The parameter store, for the parameter protocol (a change applies from the next use).
    pub fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.params
    }

    /// The mission store.
    pub fn mission(&self) -> &MissionStore {
        &self.mission
    }

    /// The mission store, for the mission protocol: it must report what it changed
    /// ([`Autopilot::mission_replaced`], [`Autopilot::mission_current_set`]).
    pub fn mission_mut(&mut self) -> &mut MissionStore {
        &mut self.mission
    }

    /// The geofence store.
    pub fn fence(&self) -> &FenceStore {
        &self.fence
    }

    /// The rally points.
    pub fn rally(&self) -> &RallyStore {
        &self.rally
    }

    /// The mission, fence and rally stores and the frame, for the mission protocol: it must
    /// report what it changed ([`Autopilot::mission_replaced`], [`Autopilot::fence_changed`]).
    pub fn plan_stores(&mut self) -> geofence::PlanStores<'_> {
        geofence::PlanStores {
            mission: &mut self.mission,
            fence: &mut self.fence,
            rally: &mut self.rally,
            frame: &self.frame,
        }
    }

    /// The fence was replaced or cleared: the breach is judged afresh (a breach of the new
    /// fence is acted on).
    pub fn fence_changed(&mut self) {
        self.fence_breach = None;
    }

    /// A geofence given outside the mission protocol (a plan file before the flight): the same
    /// validation as an upload, against the current home. Refused: the store stays.
    pub fn load_fence(
        &mut self,
        items: Vec<crate::vehicle::mission::ItemFields>,
    ) -> Result<(), FenceError> {
        self.fence.replace(items, &self.frame)?;
        self.fence_changed();
        Ok(())
    }

    /// Rally points given outside the mission protocol (a plan file). Refused: the store stays.
    pub fn load_rally(
        &mut self,
        items: Vec<crate::vehicle::mission::ItemFields>,
    ) -> Result<(), FenceError> {
        self.rally.replace(items)
    }

    /// The vehicle is outside its geofence (or beyond GF_MAX_HOR_DIST / GF_MAX_VER_DIST).
    pub fn fence_breached(&self) -> bool {
        self.fence_breach.is_some()
    }

    /// Where the mission's landing starts (north, east [m]) and its DO_LAND_START's index:
    /// the DO_LAND_START's coordinate when it has one, else the first positioned item after it
    /// (the final approach's start), as PX4 takes the landing's start position.
    fn mission_landing(&self) -> Option<(u16, nalgebra::Vector2<f64>)> {
        let items = self.mission.items();
        let seq = land_start_seq(items)?;
        let ne = items
            .iter()
            .skip(seq as usize)
            .find_map(|it| match it.kind {
                ItemKind::LandStart {
                    horizontal_e7: Some((lat, lon)),
                } => Some(self.frame.ne_of_deg(lat as f64 * 1e-7, lon as f64 * 1e-7)),
                ItemKind::Waypoint { point, .. }
                | ItemKind::LoiterUnlim { point, .. }
                | ItemKind::LoiterTurns { point, .. }
                | ItemKind::LoiterTime { point, .. }
                | ItemKind::LoiterToAlt { point, .. }
                | ItemKind::Land { point, .. } => Some(self.frame.point(&point).0),
                _ => None,
            })?;
        Some((seq, ne))
    }

    /// What AUTO.RTL flies, from RTL_TYPE: the frame it flies in (home moved horizontally to
    /// the rally point chosen, the return altitude still RTL_RETURN_ALT above the real home),
    /// the route, and what to say. Candidates, by distance from here: home, the nearest rally
    /// point, the mission landing's start ([`Self::mission_landing`]); RTL_TYPE 0 picks among
    /// home and the rally point, 1 among the rally point and the landing (home when neither
    /// exists), 3 among all three; 2 flies the mission from its current item when it lands
    /// (a NAV_TAKEOFF there is skipped: the vehicle is in the air), else straight home.
    fn rtl_plan(&self) -> (Frame, RtlRoute, Option<String>) {
        let pos = self.pv.pos_ned_m;
        let home = self.frame.home_ned_m;
        let dist = |ne: nalgebra::Vector2<f64>| (ne - pos.xy()).norm();
        let rally = self.rally.nearest(&self.frame, &pos);
        let landing = self.mission_landing();
        let rtl_type = self.params.safety().rtl_type;
        if rtl_type == RtlType::MissionPath {
            let items = self.mission.items();
            return match landing {
                Some(_) => {
                    let mut from = self.mission.current();
                    if items
                        .get(from as usize)
                        .is_some_and(|it| matches!(it.kind, ItemKind::Takeoff { .. }))
                    {
                        from += 1;
                    }
                    (
                        self.frame,
                        RtlRoute::Mission(from),
                        Some(format!(
                            "Return along the mission from item {from} to its landing"
                        )),
                    )
                }
                None => (self.frame, RtlRoute::Home, None),
            };
        }
        enum Dest {
            Home,
            Rally(nalgebra::Vector3<f64>),
            Landing(u16, nalgebra::Vector2<f64>),
        }
        let mut candidates = Vec::with_capacity(3);
        if matches!(rtl_type, RtlType::ClosestSafePoint | RtlType::Closest) {
            candidates.push((dist(home.xy()), Dest::Home));
        }
        if let Some(r) = rally {
            candidates.push((dist(r.xy()), Dest::Rally(r)));
        }
        if let (Some((seq, ne)), RtlType::ClosestNotHome | RtlType::Closest) = (landing, rtl_type) {
            candidates.push((dist(ne), Dest::Landing(seq, ne)));
        }
        let best = candidates
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(Dest::Home, |(_, d)| d);
        match best {
            Dest::Home => (self.frame, RtlRoute::Home, None),
            Dest::Rally(r) => {
                let mut f = self.frame;
                f.home_ned_m = nalgebra::Vector3::new(r.x, r.y, home.z);
                let d = dist(r.xy());
                (
                    f,
                    RtlRoute::Rally,
                    Some(format!("Return to the nearest rally point, {d:.0} m away")),
                )
            }
            Dest::Landing(seq, ne) => (
                self.frame,
                RtlRoute::Mission(seq),
                Some(format!(
                    "Return to the mission landing, {:.0} m away",
                    dist(ne)
                )),
            ),
        }
    }

    /// The navigation parameters in force.
    pub fn nav(&mut self) -> &NavParams {
        self.refresh_nav();
        &self.nav
    }

    /// The commanded airspeed [m/s].
    pub fn airspeed_target_mps(&mut self) -> f64 {
        self.refresh_nav();
        self.navigator.speed_cmd_mps(&self.nav)
    }

    /// Whether the mission is flown and complete.
    pub fn mission_complete(&self) -> bool {
        self.navigator.mission_complete()
    }

    /// The bad-state failsafe output is on.
    pub fn failsafe_active(&self) -> bool {
        self.state_fs.active()
    }

    /// The ground link is lost (COM_DL_LOSS_T exceeded) and NAV_DLL_ACT was taken.
    pub fn link_lost(&self) -> bool {
        self.link_fs.lost()
    }

    fn refresh_nav(&mut self) {
        if self.params.generation() != self.nav_generation {
            self.nav = nav_params(&self.params);
            self.nav_generation = self.params.generation();
        }
    }

    /// This tick's state at `now_s` [s]: health and the bad-state failsafe; what to say.
    pub fn observe(&mut self, now_s: f64, obs: &Observation) -> Vec<Event> {
        self.pv = obs.pv;
        self.heading_rad = obs.heading_rad;
        self.navigator.observe_airspeed(obs.airspeed_mps);
        self.navigator.observe_wind(now_s, obs.wind_ne_mps);
        self.navigator.observe_heading(obs.heading_rad);
        let mut events: Vec<Event> = self
            .state_fs
            .observe(now_s, obs, &mut self.commander.health)
            .into_iter()
            .map(|(s, t)| Event::Text(s, t))
            .collect();
        if obs.finite {
            let m = Motion {
                speed_xy_mps: obs.pv.vel_ned_mps.xy().norm(),
                vel_down_mps: obs.pv.vel_ned_mps.z,
                airspeed_mps: obs.airspeed_mps,
            };
            let armed = self.commander.armed();
            match self
                .detector
                .update(now_s, &m, armed, &self.params.land_detector())
            {
                Some(true) => events.push(info("Landing detected")),
                Some(false) => events.push(info("Takeoff detected")),
                None => {}
            }
        }
        events
    }

    /// The line a takeoff from here rolls on: the runway's centre line when the aircraft stands
    /// on the runway and the course (towards `toward_ne_m`, else the heading) is within
    /// [`RUNWAY_ALIGN_RAD`] of the runway's (a start on the runway too far from the centre line
    /// is then aborted: [`crate::guidance::runway_takeoff::abort_cross_track_m`]); else the line
    /// from the aircraft on that course, as PX4's runway takeoff rolls from where it starts (a
    /// field, or a fleet's aircraft parked on the grass beside the runway). (point, course
    /// [rad]).
    fn takeoff_line(&self, toward_ne_m: Option<Vector2<f64>>) -> (Vector2<f64>, f64) {
        let here = self.pv.pos_ned_m.xy();
        let course = match toward_ne_m {
            Some(t) if (t - here).norm() > 1.0 => (t.y - here.y).atan2(t.x - here.x),
            _ => self.heading_rad,
        };
        match &self.runway {
            Some(r)
                if r.contains(&here)
                    && wrap_pi(course - r.course_rad()).abs() <= RUNWAY_ALIGN_RAD =>
            {
                (r.threshold_ne_m(), r.course_rad())
            }
            _ => (here, course),
        }
    }

    /// The mission's takeoff from item `first` on the ground: its index, altitude [m up] and
    /// position (north, east [m]) when given. DO_CHANGE_SPEED items before it are skipped.
    fn mission_takeoff(&self, first: u16) -> Result<(u16, f64, Option<Vector2<f64>>), Refusal> {
        let items = self.mission.items();
        for (i, it) in items.iter().enumerate().skip(first as usize) {
            match it.kind {
                ItemKind::DoChangeSpeed { .. } => continue,
                ItemKind::Takeoff {
                    horizontal_e7,
                    alt_m,
                    alt_ref,
                } => {
                    let up = self.frame.alt_up_m(alt_m as f64, alt_ref);
                    let toward = horizontal_e7.map(|(lat, lon)| {
                        self.frame.ned_of_e7(lat, lon, self.frame.origin.alt_m).xy()
                    });
                    return Ok((i as u16, up, toward));
                }
                _ => break,
            }
        }
        Err(Refusal::Invalid(
            "Mission rejected: on the ground a fixed-wing mission must start with a NAV_TAKEOFF"
                .into(),
        ))
    }

    /// Checks a takeoff altitude [m up] against the aircraft's.
    fn check_takeoff_alt(&self, up_m: f64) -> Result<(), Refusal> {
        let here = -self.pv.pos_ned_m.z;
        if !(up_m.is_finite() && up_m - here >= TAKEOFF_MIN_CLIMB_M) {
            return Err(Refusal::Invalid(format!(
                "Takeoff denied: altitude {:.0} m is less than {TAKEOFF_MIN_CLIMB_M:.0} m above the aircraft",
                up_m + self.frame.home_ned_m.z
            )));
        }
        Ok(())
    }

    /// On the ground, armed, in AUTO.TAKEOFF or AUTO.MISSION: starts the runway takeoff of the
    /// mode (the mission from item `first`). Nothing changed when refused.
    fn start_ground_takeoff(&mut self, now_s: f64, first: u16) -> Result<Vec<Event>, Refusal> {
        let (up, toward, then) = match self.commander.mode {
            FlightMode::Mission => {
                let (seq, up, toward) = self.mission_takeoff(first)?;
                (up, toward, AfterTakeoff::Mission { takeoff_seq: seq })
            }
            _ => {
                let up = self
                    .pending_takeoff_up_m
                    .unwrap_or(-self.frame.home_ned_m.z + self.nav.takeoff_alt_m);
                (up, None, AfterTakeoff::Loiter)
            }
        };
        self.check_takeoff_alt(up)?;
        let (from, course) = self.takeoff_line(toward);
        let mut rp = self.params.runway_takeoff();
        // On the runway's centre line the abort bound is the runway's.
        if let Some(r) = self
            .runway
            .as_ref()
            .filter(|r| r.threshold_ne_m() == from && r.course_rad() == course)
        {
            rp.abort_cross_track_m =
                crate::guidance::runway_takeoff::abort_cross_track_m(r.width_m());
        }
        self.navigator
            .runway_takeoff(now_s, &self.pv, from, course, up, then, &self.nav, rp);
        self.pending_takeoff_up_m = None;
        Ok(vec![info(format!(
            "Takeoff: runway takeoff on course {:.0} deg to {:.0} m",
            course.to_degrees().rem_euclid(360.0),
            up + self.frame.home_ned_m.z
        ))])
    }

    /// A command on the ground (the land detector says landed). Refused: nothing changed.
    fn apply_on_ground(
        &mut self,
        cmd: VehicleCommand,
        now_s: f64,
        events: &mut Vec<Event>,
    ) -> Result<(), Refusal> {
        let armed = self.commander.armed;
        match cmd {
            VehicleCommand::Arm => {
                prearm(&self.commander.health, &self.prearm_state(), now_s)?;
                let takeoff_mode = matches!(
                    self.commander.mode,
                    FlightMode::Takeoff | FlightMode::Mission
                );
                if takeoff_mode && !armed {
                    // Judged before the arming: a refused takeoff leaves it disarmed.
                    let cur = self.mission.current();
                    events.extend(self.start_ground_takeoff(now_s, cur)?);
                }
                self.commander.arm(now_s)?;
                if !armed {
                    self.auto_disarm.armed(now_s);
                }
            }
            VehicleCommand::SetMode(m) => {
                if m == self.commander.mode {
                    return Ok(());
                }
                let before = self.commander.mode;
                self.commander.mode = m;
                let started = match m {
                    FlightMode::Mission if self.mission.is_empty() => Err(Refusal::NoMission),
                    FlightMode::Mission => {
                        let cur = self.mission.current();
                        self.mission_takeoff(cur).and_then(|_| {
                            if armed {
                                self.start_ground_takeoff(now_s, cur)
                            } else {
                                Ok(Vec::new())
                            }
                        })
                    }
                    FlightMode::Takeoff if armed => self.start_ground_takeoff(now_s, 0),
                    _ => Ok(Vec::new()),
                };
                match started {
                    Ok(ev) => events.extend(ev),
                    Err(e) => {
                        self.commander.mode = before;
                        return Err(e);
                    }
                }
                if !armed || !matches!(m, FlightMode::Takeoff | FlightMode::Mission) {
                    self.navigator.park();
                }
            }
            VehicleCommand::Takeoff { alt_above_home_m } => {
                let up =
                    -self.frame.home_ned_m.z + alt_above_home_m.unwrap_or(self.nav.takeoff_alt_m);
                self.check_takeoff_alt(up)?;
                let before = (self.commander.mode, self.pending_takeoff_up_m);
                self.commander.mode = FlightMode::Takeoff;
                self.pending_takeoff_up_m = Some(up);
                if armed {
                    match self.start_ground_takeoff(now_s, 0) {
                        Ok(ev) => events.extend(ev),
                        Err(e) => {
                            (self.commander.mode, self.pending_takeoff_up_m) = before;
                            return Err(e);
                        }
                    }
                } else {
                    self.navigator.park();
                }
            }
            VehicleCommand::MissionStart { first } => {
                if self.mission.is_empty() {
                    return Err(Refusal::NoMission);
                }
                let first = first.unwrap_or(self.mission.current());
                self.mission_takeoff(first)?;
                let before = self.commander.mode;
                self.commander.mode = FlightMode::Mission;
                if armed {
                    match self.start_ground_takeoff(now_s, first) {
                        Ok(ev) => events.extend(ev),
                        Err(e) => {
                            self.commander.mode = before;
                            return Err(e);
                        }
                    }
                } else {
                    self.navigator.park();
                }
            }
            VehicleCommand::LoiterAt { .. } => {
                return Err(Refusal::NotNow(
                    "Reposition denied: on the ground (take off first)".into(),
                ))
            }
            other => {
                let mut home_changed = false;
                self.apply_in_air(other, now_s, &mut home_changed, events)?;
            }
        }
        Ok(())
    }

    fn prearm_state(&self) -> PreArm {
        let f = &self.frame;
        PreArm {
            frame_valid: f.home_ned_m.iter().all(|x| x.is_finite())
                && f.origin.lat_deg.is_finite()
                && f.origin.lon_deg.is_finite()
                && f.origin.alt_m.is_finite(),
            mode: self.commander.mode,
            mission_items: self.mission.items().len(),
            landed: self.detector.landed(),
            outside_fence: {
                let s = self.params.safety();
                s.fence_action != FenceAction::None
                    && geofence::breach(
                        self.fence.fence(),
                        &self.pv.pos_ned_m,
                        &self.frame.home_ned_m,
                        s.fence_max_hor_m,
                        s.fence_max_ver_m,
                    )
                    .is_some()
            },
        }
    }

    /// Applies a command at `now_s` [s] to the vehicle as last observed. Refused: nothing
    /// changed.
    pub fn apply(&mut self, cmd: VehicleCommand, now_s: f64) -> Result<Vec<Event>, Refusal> {
        self.refresh_nav();
        let before = self.commander.mode;
        let was_armed = self.commander.armed;
        let mut home_changed = false;
        let landed = self.detector.landed();
        let on_ground_cmd = matches!(
            cmd,
            VehicleCommand::Arm
                | VehicleCommand::SetMode(_)
                | VehicleCommand::Takeoff { .. }
                | VehicleCommand::MissionStart { .. }
                | VehicleCommand::LoiterAt { .. }
        );
        if let VehicleCommand::Takeoff {
            alt_above_home_m: Some(a),
        } = &cmd
        {
            if !(a.is_finite() && *a > 0.0) {
                return Err(Refusal::Invalid(format!("Takeoff altitude {a} m invalid")));
            }
        }
        let mut ground_events = Vec::new();
        if landed && on_ground_cmd {
            self.apply_on_ground(cmd, now_s, &mut ground_events)?;
        } else {
            self.apply_in_air(cmd, now_s, &mut home_changed, &mut ground_events)?;
        }
        let mut events = Vec::new();
        if self.commander.mode != before {
            events.push(Event::ModeChanged(self.commander.mode));
        }
        if self.commander.armed != was_armed {
            events.push(Event::ArmedChanged(self.commander.armed));
        }
        if home_changed {
            events.push(Event::HomeChanged);
        }
        events.extend(ground_events);
        Ok(events)
    }

    /// A command in the air (and those the ground treats alike). Refused: nothing changed.
    fn apply_in_air(
        &mut self,
        cmd: VehicleCommand,
        now_s: f64,
        home_changed: &mut bool,
        extra: &mut Vec<Event>,
    ) -> Result<(), Refusal> {
        if let VehicleCommand::Arm = cmd {
            let was = self.commander.armed;
            prearm(&self.commander.health, &self.prearm_state(), now_s)?;
            self.commander.arm(now_s)?;
            if !was {
                self.auto_disarm.armed(now_s);
            }
            return Ok(());
        }
        let (pv, p, frame) = (self.pv, self.nav, self.frame);
        let landed = self.detector.landed();
        let (rtl_frame, rtl_route, rtl_text) = self.rtl_plan();
        let mut say_rtl = None;
        let nav = &mut self.navigator;
        let items = self.mission.items();
        let current = self.mission.current();
        match cmd {
            VehicleCommand::Arm => {}
            VehicleCommand::Disarm { forced } => self.commander.disarm(forced, landed)?,
            VehicleCommand::SetMode(m) => {
                if m != self.commander.mode {
                    let f = if m == FlightMode::Rtl {
                        &rtl_frame
                    } else {
                        &frame
                    };
                    if m == FlightMode::Rtl {
                        nav.set_rtl_route(rtl_route);
                    }
                    nav.enter(m, &pv, now_s, &p, f, items, current)?;
                    self.commander.mode = m;
                    if m == FlightMode::Rtl {
                        say_rtl = rtl_text;
                    }
                }
            }
            VehicleCommand::Takeoff { .. } => {
                return Err(Refusal::NotNow(
                    "Takeoff denied: already in the air (NAV_TAKEOFF starts a takeoff from the ground; AUTO.TAKEOFF climbs out from the air)"
                        .into(),
                ));
            }
            VehicleCommand::LoiterAt {
                center_ne_m,
                alt_up_m,
                radius_m,
            } => {
                nav.loiter_at(center_ne_m, alt_up_m, radius_m, &pv, now_s, &p)?;
                self.commander.mode = FlightMode::Loiter;
            }
            VehicleCommand::MissionStart { first } => {
                if items.is_empty() {
                    return Err(Refusal::NoMission);
                }
                let first = first.unwrap_or(current);
                if first as usize >= items.len() {
                    return Err(Refusal::Invalid(format!(
                        "Mission start item {first} not in the mission ({} items)",
                        items.len()
                    )));
                }
                // Always a fresh entry.
                nav.enter(FlightMode::Mission, &pv, now_s, &p, &frame, items, first)?;
                self.commander.mode = FlightMode::Mission;
            }
            VehicleCommand::ChangeSpeed(v) => nav.change_speed(v, &p)?,
            VehicleCommand::SetHome(at) => {
                let h = at.unwrap_or(pv.pos_ned_m);
                if !h.iter().all(|x| x.is_finite()) {
                    return Err(Refusal::Invalid("Home position not finite".into()));
                }
                self.frame.home_ned_m = h;
                *home_changed = true;
            }
            VehicleCommand::OffboardPosition(sp) => {
                let in_offboard = self.commander.mode == FlightMode::Offboard && !landed;
                nav.offboard(sp, in_offboard, &pv, now_s, &p)?;
            }
            VehicleCommand::LandStart => {
                nav.land_start(&pv, now_s, &p, &frame, items)?;
                self.commander.mode = FlightMode::Mission;
            }
            VehicleCommand::GoAround { alt_above_ground_m } => {
                nav.go_around(alt_above_ground_m, &pv, now_s, &p, &frame)?;
                self.commander.mode = FlightMode::Loiter;
            }
        }
        if let Some(t) = say_rtl {
            extra.push(info(t));
        }
        Ok(())
    }

    /// The ground stations have been silent for `wall_s` [s of wall time] (measured by the
    /// shell): after COM_DL_LOSS_T the NAV_DLL_ACT mode is entered once (armed only); the
    /// link's return is said but changes nothing (PX4 leaves the failsafe mode to the pilot
    /// too).
    pub fn ground_link_silence(&mut self, wall_s: f64, now_s: f64) -> Vec<Event> {
        let fs = self.params.failsafe();
        let mut events = Vec::new();
        match self.link_fs.silence(wall_s, fs.datalink_loss_timeout_s) {
            Some(LinkChange::Lost) => {
                let mode = match fs.datalink_loss_action {
                    DatalinkLossAction::Disabled => None,
                    DatalinkLossAction::Hold => Some(FlightMode::Loiter),
                    DatalinkLossAction::Return => Some(FlightMode::Rtl),
                    DatalinkLossAction::Land => Some(FlightMode::Land),
                };
                match mode {
                    Some(m) if self.armed() => {
                        events.push(Event::Text(
                            Severity::Critical,
                            format!("Data link lost: {m}"),
                        ));
                        match self.apply(VehicleCommand::SetMode(m), now_s) {
                            Ok(n) => events.extend(n),
                            Err(e) => events.push(Event::Text(Severity::Critical, e.to_string())),
                        }
                    }
                    _ => events.push(Event::Text(Severity::Warning, "Data link lost".into())),
                }
            }
            Some(LinkChange::Regained) => events.push(info("Data link regained")),
            None => {}
        }
        events
    }

    /// A new mission was stored or the mission was cleared while flying it: the mission is
    /// left for a loiter here (PX4 keeps flying the old one until restarted; we do not keep a
    /// copy of a mission the ground has replaced).
    pub fn mission_replaced(&mut self, now_s: f64) -> Vec<Event> {
        self.refresh_nav();
        if self.commander.mode == FlightMode::Mission {
            self.navigator.hold(&self.pv, now_s, &self.nav);
            self.commander.mode = FlightMode::Loiter;
            return vec![
                Event::ModeChanged(FlightMode::Loiter),
                info("Mission changed in flight: holding"),
            ];
        }
        Vec::new()
    }

    /// A mission given to the vehicle outside the mission protocol (a mission file before the
    /// flight, as if uploaded): stored through the same whole-mission replace and validation as
    /// an upload (current item 0), then handled as any replaced mission
    /// ([`Autopilot::mission_replaced`]). A refused mission leaves the store as it was.
    pub fn load_mission(
        &mut self,
        items: Vec<MissionItem>,
        now_s: f64,
    ) -> Result<Vec<Event>, ItemError> {
        self.mission.replace(items, 0)?;
        Ok(self.mission_replaced(now_s))
    }

    /// Starts the flight on `items`: the aircraft's state at the start `start` is observed at
    /// `now_s` [s], the mission loaded ([`Autopilot::load_mission`]) and AUTO.MISSION entered
    /// from there (`apply(SetMode(Mission))`), armed as the vehicle starts (on the ground:
    /// armed then, which starts the mission's runway takeoff). What `ndscd batch
    /// --mission` and `ndscd up --mission` do before t = 0.
    pub fn start_on_mission(
        &mut self,
        items: Vec<MissionItem>,
        start: &Observation,
        now_s: f64,
    ) -> Result<Vec<Event>, MissionStartError> {
        let mut events = self.observe(now_s, start);
        events.extend(self.load_mission(items, now_s)?);
        events.extend(self.apply(VehicleCommand::SetMode(FlightMode::Mission), now_s)?);
        if !self.armed() {
            // On the ground: armed as a pilot would, which starts the mission's takeoff.
            events.extend(self.apply(VehicleCommand::Arm, now_s)?);
        }
        Ok(events)
    }

    /// The landing's phase while one is flown (the land detector's LANDING hook).
    pub fn land_phase(&self) -> Option<crate::guidance::landing::LandPhase> {
        self.navigator.land_phase()
    }

    /// The ground set the store's current item: the mission flown goes there.
    pub fn mission_current_set(&mut self, seq: u16) {
        self.navigator.mission_set_current(seq);
    }

    /// A mode change taken by a failsafe: said with `why`, then applied (a refusal is said).
    fn failsafe_mode(&mut self, m: FlightMode, why: String, now_s: f64) -> Vec<Event> {
        let mut events = vec![Event::Text(Severity::Critical, why)];
        if m != self.commander.mode {
            match self.apply(VehicleCommand::SetMode(m), now_s) {
                Ok(n) => events.extend(n),
                Err(e) => events.push(Event::Text(Severity::Critical, e.to_string())),
            }
        }
        events
    }

    /// The geofence (GF_ACTION) and offboard-loss (COM_OF_LOSS_T, COM_OBL_RC_ACT) checks of
    /// this tick, on the state last observed; armed only.
    fn safety_checks(&mut self, now_s: f64) -> Vec<Event> {
        let s = self.params.safety();
        let mut events = Vec::new();
        let fenced =
            !self.fence.fence().is_empty() || s.fence_max_hor_m > 0.0 || s.fence_max_ver_m > 0.0;
        let breach = if self.armed() && fenced {
            geofence::breach(
                self.fence.fence(),
                &self.pv.pos_ned_m,
                &self.frame.home_ned_m,
                s.fence_max_hor_m,
                s.fence_max_ver_m,
            )
        } else {
            None
        };
        match (self.fence_breach, breach) {
            (None, Some(why)) => {
                let what = format!("Geofence breached: {why}");
                events.extend(match s.fence_action {
                    FenceAction::None => Vec::new(),
                    FenceAction::Warn => vec![Event::Text(Severity::Critical, what)],
                    FenceAction::Hold => {
                        self.failsafe_mode(FlightMode::Loiter, format!("{what}, holding"), now_s)
                    }
                    FenceAction::Return => {
                        self.failsafe_mode(FlightMode::Rtl, format!("{what}, returning"), now_s)
                    }
                    FenceAction::Land => {
                        self.failsafe_mode(FlightMode::Land, format!("{what}, landing"), now_s)
                    }
                });
            }
            (Some(_), None) if self.armed() && s.fence_action != FenceAction::None => {
                events.push(info("Geofence: back inside"));
            }
            _ => {}
        }
        self.fence_breach = breach;
        if self.armed() && self.commander.mode == FlightMode::Offboard {
            let since = self.navigator.setpoint_flown_since_s();
            if self
                .offboard_fs
                .lost(now_s, since, s.offboard_loss_timeout_s)
            {
                let m = match s.offboard_loss_action {
                    OffboardLossAction::Hold => FlightMode::Loiter,
                    OffboardLossAction::Return => FlightMode::Rtl,
                    OffboardLossAction::Land => FlightMode::Land,
                };
                let why = format!(
                    "Offboard setpoints lost for {:.1} s: {m}",
                    s.offboard_loss_timeout_s
                );
                events.extend(self.failsafe_mode(m, why, now_s));
            }
        }
        events
    }

    /// The tick at `now_s` [s]: the reference, what happened, and the output override.
    pub fn step(&mut self, now_s: f64) -> Step {
        self.refresh_nav();
        let safety = self.safety_checks(now_s);
        let (reference, notes) = self.navigator.step(
            now_s,
            &self.pv,
            &self.nav,
            &self.frame,
            self.mission.items(),
        );
        let mut events = safety;
        if let Some(t) = notes.leash {
            events.push(info(t));
        }
        let mut return_item = None;
        for ev in notes.mission {
            match ev {
                MissionEvent::CurrentChanged(seq) => {
                    self.mission.note_progress(seq);
                    let rtl = self
                        .mission
                        .items()
                        .get(seq as usize)
                        .is_some_and(|it| matches!(it.kind, ItemKind::ReturnToLaunch));
                    if rtl && self.commander.mode == FlightMode::Mission {
                        return_item = Some(seq);
                    }
                }
                MissionEvent::Complete => events.push(info("Mission finished, loitering")),
                MissionEvent::ItemReached(_) => {}
            }
            events.push(Event::Mission(ev));
        }
        if let Some(seq) = return_item {
            // PX4's navigator issues a NAV_RETURN_TO_LAUNCH item as the command, and the
            // commander enters AUTO.RTL: RTL_TYPE's destination, the runway's landing. The
            // item is reached; when it is the last, the mission is complete (MAVSDK's
            // is_mission_finished reads MISSION_CURRENT's COMPLETE).
            events.push(Event::Mission(MissionEvent::ItemReached(seq)));
            if seq as usize + 1 == self.mission.items().len() {
                events.push(Event::Mission(MissionEvent::Complete));
            }
            events.push(info(format!("Mission item {seq}: return to launch")));
            match self.apply(VehicleCommand::SetMode(FlightMode::Rtl), now_s) {
                Ok(n) => events.extend(n),
                Err(e) => events.push(Event::Text(Severity::Critical, e.to_string())),
            }
        }
        if notes.climbed {
            events.push(info("Takeoff: altitude reached, loitering"));
        }
        if let Some(st) = notes.land.filter(|s| s.changed) {
            use crate::guidance::landing::LandPhase as L;
            events.push(info(match st.phase {
                L::Final => "Landing: final approach",
                L::Flare => "Landing: flare, throttle cut",
                L::Rollout => "Landing: touchdown, rolling out",
                L::Stopped => "Landing: stopped",
            }));
        }
        // After the climb-out PX4 switches to AUTO.LOITER; the generator already loiters.
        if self.navigator.takeoff_climbed() && self.commander.mode == FlightMode::Takeoff {
            self.commander.mode = FlightMode::Loiter;
            events.push(Event::ModeChanged(FlightMode::Loiter));
        }
        let mut climbout = false;
        let mut abort_stopped = false;
        if let Some(ph) = notes.takeoff_phase {
            let text = match ph {
                RunwayTakeoffPhase::ThrottleRamp => "Takeoff: throttle ramp".to_string(),
                RunwayTakeoffPhase::ClampedToRunway => {
                    "Takeoff: ground roll at takeoff throttle".to_string()
                }
                RunwayTakeoffPhase::Rotation => {
                    "Takeoff: rotation airspeed reached, rotating".to_string()
                }
                RunwayTakeoffPhase::Climbout => "Takeoff: airborne, climbout".to_string(),
                RunwayTakeoffPhase::Done => "Takeoff: climbout done, navigating".to_string(),
                RunwayTakeoffPhase::Aborted => format!(
                    "Takeoff aborted: {}, braking",
                    notes
                        .takeoff_abort
                        .map_or_else(|| "off the runway".to_string(), |r| r.to_string())
                ),
                RunwayTakeoffPhase::AbortStopped => {
                    abort_stopped = true;
                    "Takeoff aborted: stopped on the runway, disarmed".to_string()
                }
            };
            let severity = match ph {
                RunwayTakeoffPhase::Aborted | RunwayTakeoffPhase::AbortStopped => {
                    Severity::Critical
                }
                _ => Severity::Info,
            };
            events.push(Event::Text(severity, text));
            // The cascade takes over from the ground-roll controller: it starts fresh.
            climbout = ph == RunwayTakeoffPhase::Climbout;
        }
        if abort_stopped {
            // Disarmed-safe: parked, disarmed, in HOLD (a new arming does not restart the roll).
            self.commander.armed = false;
            events.push(Event::ArmedChanged(false));
            self.navigator.park();
            if self.commander.mode != FlightMode::Loiter {
                self.commander.mode = FlightMode::Loiter;
                events.push(Event::ModeChanged(FlightMode::Loiter));
            }
        }
        // The automatic disarms (after a landing; no takeoff after the arming).
        let landed = self.detector.landed();
        if let Some(why) =
            self.auto_disarm
                .update(now_s, self.commander.armed, landed, &self.params.disarm())
        {
            self.commander.armed = false;
            events.push(Event::ArmedChanged(false));
            events.push(info(why.text()));
            self.navigator.park();
        }
        let engage = self.commander.take_engage();
        let recovered = self.state_fs.take_recovered();
        if engage || recovered || climbout {
            events.push(Event::ResetLaws);
        }
        let parked = landed && !self.navigator.flies_on_ground();
        let output = if !self.armed() {
            Override::Neutral
        } else if self.state_fs.active() {
            Override::FailsafeTrim
        } else if notes.land.is_some_and(|s| s.throttle_cut) && notes.ground.is_none() {
            Override::ThrottleCut
        } else if notes.takeoff_throttle && notes.ground.is_none() {
            Override::TakeoffThrottle
        } else if parked {
            Override::Parked
        } else {
            Override::None
        };
        let ground_roll = match output {
            Override::None => notes.ground,
            _ => None,
        };
        Step {
            reference,
            events,
            output,
            ground_roll,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Helix;
    use crate::vehicle::arming::ArmRefusal;
    use crate::vehicle::failsafe::STATE_STALE_S;
    use crate::vehicle::params::ParamValue;
    use nalgebra::{Vector2, Vector3};

    fn autopilot() -> Autopilot {
        Autopilot::new(
            TrajectoryReference::Helix(Helix::paper(100.0)),
            Frame::default(),
            ParamStore::new(),
        )
    }

    fn obs(pv: PosVel, sample_time_s: f64) -> Observation {
        Observation {
            pv,
            sample_time_s,
            finite: true,
            crashed: false,
            airspeed_mps: pv.vel_ned_mps.norm(),
            heading_rad: pv.vel_ned_mps.y.atan2(pv.vel_ned_mps.x),
            wind_ne_mps: nalgebra::Vector2::zeros(),
        }
    }

    fn pv_of(r: &Reference) -> PosVel {
        PosVel {
            pos_ned_m: r.pos_ned_m,
            vel_ned_mps: r.vel_ned_mps,
        }
    }

    /// One tick with the aircraft at `pv` (a new sample).
    fn tick(a: &mut Autopilot, t: f64, pv: PosVel) -> Step {
        a.observe(t, &obs(pv, t));
        a.step(t)
    }

    fn fly(a: &mut Autopilot, t0: f64, t1: f64) -> (Reference, Vec<Event>) {
        let mut t = t0;
        let mut events = Vec::new();
        let mut r = Reference::default();
        let mut last: Option<Reference> = None;
        while t < t1 {
            // The aircraft tracks the reference perfectly in this test.
            let s = tick(a, t, pv_of(&r));
            if let Some(l) = last {
                // Continuity: at 50 m/s, 4 ms steps move 0.2 m; no jumps.
                assert!(
                    (s.reference.pos_ned_m - l.pos_ned_m).norm() < 1.0,
                    "jump at t={t}"
                );
            }
            last = Some(s.reference);
            r = s.reference;
            events.extend(s.events);
            t += 0.004;
        }
        (r, events)
    }

    #[test]
    fn starts_armed_in_offboard_and_mode_switches_are_continuous() {
        let mut a = autopilot();
        let p = *a.nav();
        assert!(a.armed());
        assert_eq!(a.mode(), FlightMode::Offboard);
        fly(&mut a, 0.0, 5.0);
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Loiter), 5.0)
            .unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Loiter)]);
        fly(&mut a, 5.0, 30.0);
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Rtl), 30.0)
            .unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Rtl)]);
        // RTL climbs or descends to RTL_RETURN_ALT above home.
        let (r2, _) = fly(&mut a, 30.0, 150.0);
        assert!(
            (-r2.pos_ned_m.z - p.rtl_return_alt_m).abs() < 2.0,
            "{}",
            r2.pos_ned_m.z
        );
    }

    /// From the loiter circle after the helix, RTL ends on the NAV_LOITER_RAD circle over home.
    #[test]
    fn rtl_from_the_loiter_circle_ends_over_home() {
        let mut a = autopilot();
        let p = *a.nav();
        fly(&mut a, 0.0, 5.0);
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 5.0)
            .unwrap();
        fly(&mut a, 5.0, 30.0);
        a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 30.0)
            .unwrap();
        let (r2, _) = fly(&mut a, 30.0, 300.0);
        let d = r2.pos_ned_m.xy().norm();
        let want = p.loiter_radius_m(None, p.cruise_speed_mps);
        assert!((d - want).abs() < 20.0, "{d} m from home, want {want}");
    }

    #[test]
    fn refusals_change_nothing() {
        let mut a = autopilot();
        let p = *a.nav();
        assert_eq!(
            a.apply(VehicleCommand::SetMode(FlightMode::Mission), 0.0),
            Err(Refusal::NoMission)
        );
        assert_eq!(a.mode(), FlightMode::Offboard);
        // In the air a plain disarm is refused and changes nothing (PX4); forced, it disarms.
        assert_eq!(
            a.apply(VehicleCommand::Disarm { forced: false }, 0.0),
            Err(Refusal::DisarmInAir)
        );
        assert!(a.armed());
        a.apply(VehicleCommand::Disarm { forced: true }, 0.0)
            .unwrap();
        // No state yet: arming refused, still disarmed.
        assert!(matches!(
            a.apply(VehicleCommand::Arm, 0.0),
            Err(Refusal::Arm(ArmRefusal::StaleState))
        ));
        assert!(!a.armed());
        a.health_mut().last_state_s = Some(1.0);
        a.apply(VehicleCommand::Arm, 1.0).unwrap();
        assert!(a.armed());
        // The arming resets the laws once.
        assert!(a.step(1.0).events.contains(&Event::ResetLaws));
        assert!(!a.step(1.004).events.contains(&Event::ResetLaws));
        assert!(a
            .apply(VehicleCommand::ChangeSpeed(Some(500.0)), 1.0)
            .is_err());
        assert_eq!(a.airspeed_target_mps(), p.cruise_speed_mps);
    }

    /// Every refused command leaves the whole core as it was (its debug form is unchanged).
    #[test]
    fn a_refused_command_leaves_the_state_unchanged() {
        let mut a = autopilot();
        fly(&mut a, 0.0, 2.0);
        let nan = f64::NAN;
        let refused = [
            VehicleCommand::SetMode(FlightMode::Mission),
            VehicleCommand::MissionStart { first: None },
            VehicleCommand::Disarm { forced: false },
            VehicleCommand::ChangeSpeed(Some(500.0)),
            VehicleCommand::Takeoff {
                alt_above_home_m: Some(-5.0),
            },
            VehicleCommand::LoiterAt {
                center_ne_m: Some(Vector2::new(100.0, 0.0)),
                alt_up_m: Some(100.0),
                radius_m: Some(-1.0),
            },
            VehicleCommand::SetHome(Some(Vector3::new(nan, 0.0, 0.0))),
            VehicleCommand::OffboardPosition(Vector3::new(0.0, nan, 0.0)),
        ];
        for c in refused {
            let before = format!("{a:?}");
            assert!(a.apply(c.clone(), 2.0).is_err(), "{c:?} accepted");
            assert_eq!(format!("{a:?}"), before, "{c:?} changed the core");
        }
        // Disarmed, an arming refused on a stale state changes nothing either.
        a.apply(VehicleCommand::Disarm { forced: true }, 2.0)
            .unwrap();
        let before = format!("{a:?}");
        assert!(a.apply(VehicleCommand::Arm, 10.0).is_err());
        assert_eq!(format!("{a:?}"), before);
    }

    /// AUTO.TAKEOFF in the air (the air-start climb-out); NAV_TAKEOFF in the air is refused
    /// (it starts a takeoff from the ground) and changes nothing.
    #[test]
    fn takeoff_climbs_then_reports_loiter() {
        let mut a = autopilot();
        let (r, _) = fly(&mut a, 0.0, 1.0);
        let before = format!("{a:?}");
        let e = a
            .apply(
                VehicleCommand::Takeoff {
                    alt_above_home_m: Some(-r.pos_ned_m.z + 30.0),
                },
                1.0,
            )
            .unwrap_err();
        assert!(
            e.temporary() && e.to_string().contains("already in the air"),
            "{e}"
        );
        assert_eq!(format!("{a:?}"), before);
        a.params_mut()
            .set(
                "MIS_TAKEOFF_ALT",
                ParamValue::Real32((-r.pos_ned_m.z + 30.0) as f32),
            )
            .unwrap();
        a.apply(VehicleCommand::SetMode(FlightMode::Takeoff), 1.0)
            .unwrap();
        assert_eq!(a.mode(), FlightMode::Takeoff);
        assert_eq!(a.landed_state(), LandedState::Takeoff);
        let (_, events) = fly(&mut a, 1.0, 40.0);
        assert!(
            events.contains(&Event::ModeChanged(FlightMode::Loiter)),
            "{events:?}"
        );
        assert!(events.contains(&info("Takeoff: altitude reached, loitering")));
        assert_eq!(a.mode(), FlightMode::Loiter);
    }

    #[test]
    fn the_leash_restarts_a_runaway_reference_from_the_aircraft_once_per_holdoff() {
        let mut a = autopilot();
        let (r, _) = fly(&mut a, 0.0, 1.0);
        let pv = pv_of(&r);
        a.observe(1.0, &obs(pv, 1.0));
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 1.0)
            .unwrap();
        tick(&mut a, 1.004, pv);
        // The aircraft is suddenly 500 m off (e.g. it glided disarmed): re-anchored on it.
        let far = PosVel {
            pos_ned_m: r.pos_ned_m + Vector3::new(500.0, 0.0, 0.0),
            vel_ned_mps: r.vel_ned_mps,
        };
        let s = tick(&mut a, 1.008, far);
        assert!(
            (s.reference.pos_ned_m - far.pos_ned_m).norm() < 1.0,
            "{}",
            s.reference.pos_ned_m
        );
        assert!(
            matches!(&s.events[..], [Event::Text(Severity::Info, t)] if t.contains("re-anchored")),
            "{:?}",
            s.events
        );
        assert_eq!(a.mode(), FlightMode::Loiter);
        // Within the hold-off a second excursion is left alone.
        let s = tick(&mut a, 1.012, pv);
        assert!(s.events.is_empty(), "{:?}", s.events);
    }

    #[test]
    fn link_loss_takes_nav_dll_act_once_and_only_armed() {
        let mut a = autopilot();
        a.params_mut()
            .set("NAV_DLL_ACT", ParamValue::Int32(2))
            .unwrap();
        let timeout = a.params().failsafe().datalink_loss_timeout_s;
        fly(&mut a, 0.0, 1.0);
        assert!(a.ground_link_silence(timeout - 0.5, 1.0).is_empty());
        let ev = a.ground_link_silence(timeout + 0.5, 1.0);
        assert_eq!(
            ev,
            vec![
                Event::Text(Severity::Critical, "Data link lost: AUTO.RTL".into()),
                Event::ModeChanged(FlightMode::Rtl)
            ],
            "{ev:?}"
        );
        assert!(a.link_lost());
        // Still silent: not taken again, whatever the mode now.
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 1.0)
            .unwrap();
        assert!(a.ground_link_silence(timeout + 5.0, 1.0).is_empty());
        assert_eq!(a.mode(), FlightMode::Loiter);
        // Back: said, the mode stays.
        assert_eq!(
            a.ground_link_silence(0.2, 1.0),
            vec![info("Data link regained")]
        );
        assert_eq!(a.mode(), FlightMode::Loiter);
        // Disarmed: said, no mode change.
        a.apply(VehicleCommand::Disarm { forced: true }, 1.0)
            .unwrap();
        let ev = a.ground_link_silence(timeout + 0.5, 1.0);
        assert_eq!(
            ev,
            vec![Event::Text(Severity::Warning, "Data link lost".into())]
        );
        assert_eq!(a.mode(), FlightMode::Loiter);
    }

    #[test]
    fn a_stale_state_overrides_with_trim_and_a_new_one_resets_the_laws() {
        let mut a = autopilot();
        let pv = PosVel::default();
        a.observe(0.004, &obs(pv, 0.0));
        assert_eq!(a.step(0.004).output, Override::None);
        // The same sample (simulator time not moving) for up to STATE_STALE_S: still the laws.
        let mut t = 0.004;
        while t + 0.004 <= 0.004 + STATE_STALE_S {
            t += 0.004;
            assert!(a.observe(t, &obs(pv, 0.0)).is_empty(), "t = {t}");
            assert_eq!(a.step(t).output, Override::None, "t = {t}");
        }
        // One more period: the failsafe, said once.
        t += 0.004;
        let ev = a.observe(t, &obs(pv, 0.0));
        assert!(
            matches!(&ev[..], [Event::Text(Severity::Critical, s)] if s.contains("stale: failsafe")),
            "{ev:?}"
        );
        assert_eq!(a.step(t).output, Override::FailsafeTrim);
        assert!(a.failsafe_active());
        t += 0.004;
        assert!(a.observe(t, &obs(pv, 0.0)).is_empty());
        assert_eq!(a.step(t).output, Override::FailsafeTrim);
        // A new sample ends it on that very tick, with the laws reset once.
        t += 0.004;
        let ev = a.observe(t, &obs(pv, 1.0));
        assert_eq!(ev, vec![info("State fresh again: failsafe off")], "{ev:?}");
        let s = a.step(t);
        assert_eq!(s.output, Override::None);
        assert!(s.events.contains(&Event::ResetLaws));
        // Disarmed, the output is neutral whatever the state.
        a.apply(VehicleCommand::Disarm { forced: true }, t).unwrap();
        assert_eq!(a.step(t).output, Override::Neutral);
    }

    #[test]
    fn a_non_finite_state_and_a_crash_are_said_once() {
        let mut a = autopilot();
        let pv = PosVel::default();
        let mut o = obs(pv, 0.0);
        a.observe(0.004, &o);
        o.finite = false;
        o.sample_time_s = 0.004;
        let ev = a.observe(0.008, &o);
        assert_eq!(ev.len(), 1, "{ev:?}");
        o.sample_time_s = 0.008;
        assert!(a.observe(0.012, &o).is_empty());
        assert_eq!(a.step(0.012).output, Override::FailsafeTrim);
        o.finite = true;
        o.crashed = true;
        o.sample_time_s = 0.012;
        let ev = a.observe(0.016, &o);
        assert_eq!(
            ev,
            vec![
                info("State finite again: failsafe off"),
                Event::Text(
                    Severity::Emergency,
                    "Vehicle crashed (ground contact)".into()
                )
            ]
        );
        assert!(a.health().crashed);
        assert!(a.observe(0.020, &o).is_empty());
    }

    fn mission_item(command: u16, params: [f32; 4]) -> MissionItem {
        use crate::vehicle::mission::item::FRAME_GLOBAL_RELATIVE_ALT;
        use crate::vehicle::mission::ItemFields;
        MissionItem::decode(ItemFields {
            command,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            autocontinue: true,
            params,
            x: 474_049_376,
            y: 85_561_915,
            z: 100.0,
        })
        .unwrap()
    }

    /// A mission given before the flight goes through the upload's validation: refused, the
    /// store and the mode stay; accepted, AUTO.MISSION from the given state.
    #[test]
    fn start_on_mission_validates_like_an_upload_then_flies_auto_mission() {
        use crate::vehicle::mission::item::{CMD_DO_JUMP, CMD_WAYPOINT};
        let mut a = autopilot();
        let start = obs(PosVel::default(), 0.0);
        let bad = vec![
            mission_item(CMD_WAYPOINT, [0.0; 4]),
            mission_item(CMD_DO_JUMP, [5.0, 1.0, 0.0, 0.0]),
        ];
        assert!(matches!(
            a.start_on_mission(bad, &start, 0.0),
            Err(MissionStartError::Invalid(
                ItemError::JumpOutOfMission { .. }
            ))
        ));
        assert!(a.mission().is_empty());
        assert_eq!(a.mode(), FlightMode::Offboard);
        let good = vec![mission_item(CMD_WAYPOINT, [0.0; 4])];
        let ev = a.start_on_mission(good.clone(), &start, 0.0).unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Mission)]);
        assert_eq!(a.mission().items(), &good[..]);
        assert!(a.armed());
        assert_eq!(a.step(0.0).output, Override::None);
    }

    #[test]
    fn set_home_moves_home_in_the_frame_and_says_so() {
        let mut a = autopilot();
        let h = Vector3::new(10.0, 20.0, -5.0);
        assert_eq!(
            a.apply(VehicleCommand::SetHome(Some(h)), 0.0),
            Ok(vec![Event::HomeChanged])
        );
        assert_eq!(a.frame().home_ned_m, h);
    }

    /// Flies with the aircraft on the reference (one tick ahead) until `until` holds or `t1`
    /// [s].
    fn fly_until(
        a: &mut Autopilot,
        t0: f64,
        t1: f64,
        start: PosVel,
        until: impl Fn(&Autopilot) -> bool,
    ) -> (f64, PosVel, Vec<Event>, Vec<Override>) {
        let (mut t, mut pv) = (t0, start);
        let (mut events, mut outputs) = (Vec::new(), Vec::new());
        while t < t1 && !until(a) {
            let s = tick(a, t, pv);
            // Where the reference leads to by the next tick (a reference anchored on the
            // aircraft, the flare's, moves only with it).
            pv = pv_of(&s.reference);
            pv.pos_ned_m += pv.vel_ned_mps * 0.02;
            events.extend(s.events);
            outputs.push(s.output);
            t += 0.02;
        }
        (t, pv, events, outputs)
    }

    fn runway_east() -> Runway {
        Runway::new([0.0; 3], 90.0, 1500.0, 30.0).unwrap()
    }

    /// AUTO.LAND with a runway: its own pattern (circle down, tangent exit onto the extended
    /// centre line), the final, the flare with the throttle cut, touchdown on the runway's
    /// centre line (an aircraft exactly on its reference).
    #[test]
    fn auto_land_flies_its_own_pattern_onto_the_runway() {
        use crate::guidance::landing::LandPhase;
        let mut a = autopilot();
        a.set_runway(Some(runway_east()));
        let start = PosVel {
            pos_ned_m: Vector3::new(2000.0, -3000.0, -150.0),
            vel_ned_mps: Vector3::new(0.0, 40.0, 0.0),
        };
        a.observe(0.0, &obs(start, 0.0));
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Land), 0.0)
            .unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Land)]);
        assert_eq!(a.land_phase(), None, "circling down first");
        let (t, pv, events, outputs) = fly_until(&mut a, 0.02, 1500.0, start, |a| {
            a.land_phase() == Some(LandPhase::Rollout)
        });
        assert!(t < 1500.0, "never touched down");
        // On the runway, on its centre line (east from the threshold, north = 0).
        assert!(pv.pos_ned_m.x.abs() < 1.0, "{}", pv.pos_ned_m);
        assert!(
            pv.pos_ned_m.y > 0.0 && pv.pos_ned_m.y < 1500.0,
            "{}",
            pv.pos_ned_m
        );
        assert!(pv.pos_ned_m.z > -0.5);
        let said: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                Event::Text(_, t) if t.starts_with("Landing") => Some(t.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(
            said,
            vec![
                "Landing: flare, throttle cut",
                "Landing: touchdown, rolling out"
            ]
        );
        // The throttle is cut from the flare on; at the touchdown the ground roll takes over
        // (no override: the ground-roll controller flies the roll-out, the brake ramping in
        // from the touchdown, the nose at the resting attitude, the heading turned gently).
        let cut_from = outputs.iter().position(|o| *o == Override::ThrottleCut);
        let (last, flare) = outputs[cut_from.expect("cut")..].split_last().unwrap();
        assert!(flare.iter().all(|o| *o == Override::ThrottleCut));
        assert_eq!(*last, Override::None);
        use crate::vehicle::navigator::{
            ROLLOUT_BRAKE, ROLLOUT_BRAKE_RAMP_S, ROLLOUT_HEADING_RATE_RADPS, ROLLOUT_PITCH_RAD,
        };
        let s = tick(&mut a, t, pv);
        let g = s.ground_roll.expect("the roll-out on the wheels");
        assert!(
            g.brake < 0.05 * ROLLOUT_BRAKE,
            "brake at the touchdown {}",
            g.brake
        );
        assert_eq!(g.pitch_rad, ROLLOUT_PITCH_RAD);
        assert_eq!(g.heading_rate_max_radps, Some(ROLLOUT_HEADING_RATE_RADPS));
        let half = tick(&mut a, t + ROLLOUT_BRAKE_RAMP_S / 2.0, pv)
            .ground_roll
            .expect("rolling out");
        assert!(
            (half.brake - ROLLOUT_BRAKE / 2.0).abs() < 0.05,
            "brake half way through the ramp {}",
            half.brake
        );
        let full = tick(&mut a, t + ROLLOUT_BRAKE_RAMP_S + 0.1, pv)
            .ground_roll
            .expect("rolling out");
        assert_eq!(full.brake, ROLLOUT_BRAKE);
        assert!((g.course_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!(g.from_ne_m.x.abs() < 1e-9, "on the centre line");
        // Go-around is refused on the ground.
        assert!(a
            .apply(
                VehicleCommand::GoAround {
                    alt_above_ground_m: None
                },
                t
            )
            .is_err());
    }

    /// Without a runway AUTO.LAND lands straight ahead on the present course.
    #[test]
    fn auto_land_without_a_runway_lands_straight_ahead() {
        use crate::guidance::landing::LandPhase;
        let mut a = autopilot();
        let start = PosVel {
            pos_ned_m: Vector3::new(500.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(40.0, 0.0, 0.0),
        };
        a.observe(0.0, &obs(start, 0.0));
        a.apply(VehicleCommand::SetMode(FlightMode::Land), 0.0)
            .unwrap();
        let (t, pv, _, _) = fly_until(&mut a, 0.02, 600.0, start, |a| {
            a.land_phase() == Some(LandPhase::Rollout)
        });
        assert!(t < 600.0);
        assert!(pv.pos_ned_m.y.abs() < 1.0, "{}", pv.pos_ned_m);
        // 100 m at 5 deg is 1.14 km of glide slope, plus the intercept and the flare.
        assert!(pv.pos_ned_m.x > 500.0 + 1143.0 && pv.pos_ned_m.x < 500.0 + 2000.0);
    }

    /// The landing pattern of a mission: RTL (RTL_TYPE 1) continues at its DO_LAND_START; the
    /// DO_LAND_START command without a landing in the mission is refused; a go-around on the
    /// final climbs to MIS_LND_ABRT_ALT and loiters.
    #[test]
    fn rtl_flies_the_mission_landing_and_go_around_aborts_it() {
        use crate::guidance::landing::LandPhase;
        use crate::vehicle::mission::item::*;
        use crate::vehicle::mission::ItemFields;
        let f = Frame::default();
        let item = |command: u16, frame: u8, params: [f32; 4], ne: Option<(f64, f64)>, z: f32| {
            let (x, y) = ne.map_or((0, 0), |(n, e)| {
                let (lat, lon, _) = f.geodetic(&Vector3::new(n, e, 0.0));
                ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32)
            });
            MissionItem::decode(ItemFields {
                command,
                frame,
                autocontinue: true,
                params,
                x,
                y,
                z,
            })
            .unwrap()
        };
        let rel = FRAME_GLOBAL_RELATIVE_ALT;
        let wp = item(CMD_WAYPOINT, rel, [0.0; 4], Some((3000.0, 0.0)), 100.0);
        let mut a = autopilot();
        let start = PosVel {
            pos_ned_m: Vector3::new(0.0, -2000.0, -100.0),
            vel_ned_mps: Vector3::new(40.0, 0.0, 0.0),
        };
        a.observe(0.0, &obs(start, 0.0));
        a.load_mission(vec![wp], 0.0).unwrap();
        let no_landing = a.apply(VehicleCommand::LandStart, 0.0);
        assert!(
            matches!(&no_landing, Err(Refusal::Invalid(t)) if t.contains("no landing")),
            "{no_landing:?}"
        );
        assert_eq!(a.mode(), FlightMode::Offboard);
        assert!(a
            .apply(
                VehicleCommand::GoAround {
                    alt_above_ground_m: None
                },
                0.0
            )
            .is_err());
        let mission = vec![
            wp,
            item(CMD_DO_LAND_START, rel, [0.0; 4], None, 0.0),
            item(
                CMD_LOITER_TO_ALT,
                rel,
                [1.0, 400.0, 0.0, 1.0],
                Some((-400.0, -1500.0)),
                60.0,
            ),
            item(CMD_LAND, rel, [0.0; 4], Some((0.0, 300.0)), 0.0),
        ];
        a.load_mission(mission, 0.0).unwrap();
        // RTL_TYPE 1 (PX4: the closest of the mission landing and the rally points).
        a.params_mut()
            .set("RTL_TYPE", ParamValue::Int32(1))
            .unwrap();
        a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.0)
            .unwrap();
        let (t, pv, events, _) = fly_until(&mut a, 0.02, 900.0, start, |a| {
            a.land_phase() == Some(LandPhase::Final)
        });
        assert!(t < 900.0, "never on the final");
        let reached: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                Event::Mission(MissionEvent::ItemReached(s)) => Some(*s),
                _ => None,
            })
            .collect();
        assert_eq!(
            reached,
            vec![1, 2],
            "from the DO_LAND_START, not the waypoint"
        );
        assert_eq!(a.mode(), FlightMode::Rtl);
        // Abort on the final: AUTO.LOITER, climbing to 30 m above the ground.
        let ev = a
            .apply(
                VehicleCommand::GoAround {
                    alt_above_ground_m: None,
                },
                t,
            )
            .unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Loiter)]);
        assert_eq!(a.land_phase(), None);
        let (_, pv2, _, outputs) = fly_until(&mut a, t + 0.02, t + 120.0, pv, |_| false);
        assert!((-pv2.pos_ned_m.z - a.nav().landing.abort_alt_m).abs() < 1.0);
        assert!(outputs.iter().all(|o| *o == Override::None));
    }

    // ----- On the ground -----

    fn runway() -> Runway {
        Runway::new([0.0; 3], 90.0, 1200.0, 30.0).unwrap()
    }

    fn grounded() -> Autopilot {
        Autopilot::on_ground(
            TrajectoryReference::Helix(Helix::paper(100.0)),
            Frame::default(),
            ParamStore::new(),
            Some(runway()),
        )
    }

    /// Observes `c` at t = 0, then a takeoff to 60 m above home and arming: the runway takeoff
    /// starts.
    fn takeoff_armed(a: &mut Autopilot, c: &Crude) {
        a.observe(0.0, &c.obs(0.0));
        a.apply(
            VehicleCommand::Takeoff {
                alt_above_home_m: Some(60.0),
            },
            0.0,
        )
        .unwrap();
        a.apply(VehicleCommand::Arm, 0.0).unwrap();
    }

    /// A crude aircraft for the autopilot alone: on the wheels it accelerates with the
    /// throttle (3 m/s^2 at full) along the runway, slows with the brake (3 m/s^2 at full) and
    /// rises 2 m/s once rotated past 33 m/s; in the air it is exactly where the reference is,
    /// accelerating 1 m/s^2 along the runway at the takeoff throttle.
    struct Crude {
        pv: PosVel,
        up_since_rotation: bool,
    }

    impl Crude {
        fn at_rest() -> Self {
            Self {
                pv: PosVel {
                    pos_ned_m: Vector3::new(0.0, 10.0, -1.0),
                    vel_ned_mps: Vector3::zeros(),
                },
                up_since_rotation: false,
            }
        }

        fn obs(&self, t: f64) -> Observation {
            Observation {
                heading_rad: 90f64.to_radians(),
                ..obs(self.pv, t)
            }
        }

        fn advance(&mut self, s: &Step, dt: f64) {
            match (&s.ground_roll, s.output) {
                (Some(g), Override::None) => {
                    let thr = match g.throttle {
                        crate::guidance::runway::GroundThrottle::Fixed(t) => t,
                        crate::guidance::runway::GroundThrottle::Speed(_) => 0.0,
                    };
                    self.pv.vel_ned_mps.y =
                        (self.pv.vel_ned_mps.y + 3.0 * (thr - g.brake) * dt).max(0.0);
                    if g.pitch_rad > 0.05 && self.pv.vel_ned_mps.y > 33.0 {
                        self.up_since_rotation = true;
                    }
                    self.pv.vel_ned_mps.z = if self.up_since_rotation { -2.0 } else { 0.0 };
                    self.pv.pos_ned_m += self.pv.vel_ned_mps * dt;
                }
                (None, Override::None | Override::TakeoffThrottle) => {
                    let mut v = s.reference.vel_ned_mps;
                    if s.output == Override::TakeoffThrottle {
                        v.y += 1.0 * dt;
                    }
                    self.pv = PosVel {
                        pos_ned_m: s.reference.pos_ned_m,
                        vel_ned_mps: v,
                    }
                }
                _ => self.pv.vel_ned_mps = Vector3::zeros(),
            }
        }
    }

    fn at(n: f64, e: f64, up: f64) -> PosVel {
        PosVel {
            pos_ned_m: Vector3::new(n, e, -up),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
        }
    }

    /// The texts of `ev`, but the leash's (these tests move the aircraft by hand).
    fn texts(ev: &[Event]) -> Vec<String> {
        ev.iter()
            .filter_map(|e| match e {
                Event::Text(_, t) if !t.contains("re-anchored") => Some(t.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_ground_start_boots_disarmed_in_hold_on_the_ground_and_does_not_fly() {
        let mut a = grounded();
        assert!(!a.armed());
        assert_eq!(a.mode(), FlightMode::Loiter);
        assert_eq!(a.landed_state(), LandedState::OnGround);
        let c = Crude::at_rest();
        a.observe(0.0, &c.obs(0.0));
        let s = a.step(0.0);
        assert_eq!(s.output, Override::Neutral);
        assert!(s.ground_roll.is_none());
        assert_eq!(
            s.reference.pos_ned_m, c.pv.pos_ned_m,
            "HOLD on the ground holds nothing"
        );
        // Armed in HOLD: parked (brake), never flying; disarm without force is accepted.
        assert_eq!(
            a.apply(VehicleCommand::Arm, 0.0),
            Ok(vec![Event::ArmedChanged(true)])
        );
        assert_eq!(a.step(0.004).output, Override::Parked);
        a.apply(VehicleCommand::Disarm { forced: false }, 0.01)
            .unwrap();
        assert!(!a.armed());
        // RTL prevents arming on the ground; a reposition is not for the ground.
        a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.01)
            .unwrap();
        assert_eq!(
            a.apply(VehicleCommand::Arm, 0.01),
            Err(Refusal::Arm(ArmRefusal::ModePreventsArming("AUTO.RTL")))
        );
        let e = a
            .apply(
                VehicleCommand::LoiterAt {
                    center_ne_m: None,
                    alt_up_m: Some(100.0),
                    radius_m: None,
                },
                0.01,
            )
            .unwrap_err();
        assert!(e.temporary(), "{e}");
    }

    #[test]
    fn armed_without_a_takeoff_it_disarms_after_com_disarm_prflt() {
        let mut a = grounded();
        let c = Crude::at_rest();
        a.observe(0.0, &c.obs(0.0));
        a.apply(VehicleCommand::Arm, 0.0).unwrap();
        let mut t = 0.0;
        let mut ev = Vec::new();
        while t < 12.0 {
            t += 0.02;
            a.observe(t, &c.obs(t));
            ev.extend(a.step(t).events);
            if !a.armed() {
                break;
            }
        }
        assert!((t - 10.0).abs() < 0.03, "disarmed at {t}");
        assert!(ev.contains(&Event::ArmedChanged(false)));
        assert!(texts(&ev)
            .iter()
            .any(|x| x == "Disarmed by auto preflight disarming"));
    }

    /// NAV_TAKEOFF on the ground, disarmed: accepted (AUTO.TAKEOFF, waiting); the arming starts
    /// the runway takeoff on the runway's course; it goes through PX4's phases to a loiter at
    /// the altitude, with the landed state ON_GROUND -> TAKEOFF -> IN_AIR.
    #[test]
    fn a_takeoff_command_then_arming_flies_the_runway_takeoff_to_a_loiter() {
        let mut a = grounded();
        let mut c = Crude::at_rest();
        a.observe(0.0, &c.obs(0.0));
        let ev = a
            .apply(
                VehicleCommand::Takeoff {
                    alt_above_home_m: Some(60.0),
                },
                0.0,
            )
            .unwrap();
        assert_eq!(ev, vec![Event::ModeChanged(FlightMode::Takeoff)]);
        assert_eq!(a.step(0.0).output, Override::Neutral);
        let ev = a.apply(VehicleCommand::Arm, 0.0).unwrap();
        assert!(
            texts(&ev)
                .iter()
                .any(|x| x.contains("course 90 deg to 60 m")),
            "{ev:?}"
        );
        let (mut t, dt) = (0.0, 0.01);
        let mut ev = Vec::new();
        let mut states = vec![a.landed_state()];
        let mut max_xt = 0.0f64;
        while t < 200.0 && a.mode() != FlightMode::Loiter {
            t += dt;
            ev.extend(a.observe(t, &c.obs(t)));
            let s = a.step(t);
            if let Some(g) = &s.ground_roll {
                assert!(g.cross_track_m(&c.pv.pos_ned_m.xy()).abs() < 1e-9);
            }
            max_xt = max_xt.max(c.pv.pos_ned_m.x.abs());
            c.advance(&s, dt);
            if states.last() != Some(&a.landed_state()) {
                states.push(a.landed_state());
            }
            ev.extend(s.events);
        }
        assert_eq!(a.mode(), FlightMode::Loiter, "{:?}", texts(&ev));
        assert!(a.armed());
        assert_eq!(
            states,
            vec![
                LandedState::OnGround,
                LandedState::Takeoff,
                LandedState::InAir
            ]
        );
        let said = texts(&ev);
        for want in [
            "Takeoff detected",
            "Takeoff: ground roll at takeoff throttle",
            "Takeoff: rotation airspeed reached, rotating",
            "Takeoff: airborne, climbout",
            "Takeoff: climbout done, navigating",
            "Takeoff: altitude reached, loitering",
        ] {
            assert!(said.iter().any(|x| x == want), "{want} not in {said:?}");
        }
        // The cascade takes over at the climb-out with fresh laws.
        assert!(ev.iter().filter(|e| **e == Event::ResetLaws).count() >= 2);
        assert!(-c.pv.pos_ned_m.z >= 50.0 - 1.0, "{}", c.pv.pos_ned_m);
        assert!(
            max_xt < 1e-6,
            "stayed on the centre line (north = 0): {max_xt}"
        );
        // In the air now: a second takeoff is refused, nothing changes.
        let before = format!("{a:?}");
        assert!(a
            .apply(
                VehicleCommand::Takeoff {
                    alt_above_home_m: None
                },
                t
            )
            .unwrap_err()
            .temporary());
        assert_eq!(format!("{a:?}"), before);
    }

    /// A roll that leaves the heading bound (here the heading is fed askew at 20 m/s) aborts:
    /// idle and full brake on the centre line, a CRITICAL text, stopped on the runway,
    /// disarmed, HOLD; arming again parks (no second roll); off the line by more than the
    /// runway's bound (30 m wide: 10 m) at the start aborts at once.
    #[test]
    fn a_takeoff_that_cannot_hold_the_runway_aborts_stops_and_disarms() {
        let mut a = grounded();
        let mut c = Crude::at_rest();
        takeoff_armed(&mut a, &c);
        let (mut t, dt) = (0.0, 0.01);
        let mut ev = Vec::new();
        let mut braked_at = None;
        while t < 60.0 && a.armed() {
            t += dt;
            let mut o = c.obs(t);
            if c.pv.vel_ned_mps.y > 20.0 || braked_at.is_some() {
                o.heading_rad = 110f64.to_radians();
            }
            ev.extend(a.observe(t, &o));
            let s = a.step(t);
            if let Some(g) = &s.ground_roll {
                if g.brake > 0.0 && braked_at.is_none() {
                    braked_at = Some(c.pv.vel_ned_mps.y);
                    assert_eq!(
                        g.throttle,
                        crate::guidance::runway::GroundThrottle::Speed(0.0)
                    );
                    assert_eq!(g.course_rad, runway().course_rad());
                }
            }
            assert!(c.pv.pos_ned_m.z > -1.0 - 1e-9, "never airborne");
            c.advance(&s, dt);
            ev.extend(s.events);
        }
        let v_abort = braked_at.expect("aborted");
        assert!((20.0..21.0).contains(&v_abort), "{v_abort}");
        let said = texts(&ev);
        assert!(
            said.iter()
                .any(|x| x == "Takeoff aborted: heading 20 deg off, braking"),
            "{said:?}"
        );
        assert!(ev.contains(&Event::Text(
            Severity::Critical,
            "Takeoff aborted: stopped on the runway, disarmed".into()
        )));
        assert!(!a.armed());
        assert_eq!(a.mode(), FlightMode::Loiter);
        assert!(c.pv.vel_ned_mps.norm() < 0.5);
        assert!(
            runway().contains(&c.pv.pos_ned_m.xy()),
            "{}",
            c.pv.pos_ned_m
        );
        // Disarmed, the detector says landed after LNDFW_TRIG_TIME; armed again: parked.
        for k in 1..=300 {
            let tk = t + k as f64 * dt;
            a.observe(tk, &c.obs(tk));
            a.step(tk);
        }
        assert_eq!(a.landed_state(), LandedState::OnGround);
        t += 3.0;
        a.apply(VehicleCommand::Arm, t).unwrap();
        let s = a.step(t + dt);
        assert_eq!(s.output, Override::Parked);
        assert!(s.ground_roll.is_none());

        // 12 m right of the centre line at the start: aborted on the first step.
        let mut a = grounded();
        let mut c = Crude::at_rest();
        c.pv.pos_ned_m.x = -12.0;
        takeoff_armed(&mut a, &c);
        a.observe(0.01, &c.obs(0.01));
        let s = a.step(0.01);
        assert!(
            texts(&s.events)
                .iter()
                .any(|x| x == "Takeoff aborted: 12.0 m off the centre line, braking"),
            "{:?}",
            s.events
        );
    }

    /// Parked on the grass beside the runway (a fleet's aircraft 2..N stand 22.5 m, 37.5 m, ...
    /// right of the centre line of the 30 m runway), facing along it: the takeoff rolls on the
    /// aircraft's own line, parallel to the runway, and is not aborted for being off the centre
    /// line.
    #[test]
    fn beside_the_runway_the_takeoff_rolls_on_its_own_line() {
        for right_m in [15.5, 22.5, 37.5] {
            beside_the_runway(right_m);
        }
    }

    fn beside_the_runway(right_m: f64) {
        let mut a = grounded();
        let mut c = Crude::at_rest();
        c.pv.pos_ned_m.x = -right_m;
        takeoff_armed(&mut a, &c);
        let dt = 0.01;
        let mut said = Vec::new();
        for k in 1..=200 {
            let t = k as f64 * dt;
            a.observe(t, &c.obs(t));
            let s = a.step(t);
            said.extend(texts(&s.events));
            let g = s.ground_roll.expect("rolling on the wheels");
            assert!(wrap_pi(g.course_rad - runway().course_rad()).abs() < 1e-12);
            c.advance(&s, dt);
        }
        assert!(
            !said.iter().any(|x| x.contains("aborted")),
            "{right_m} m: {said:?}"
        );
        assert!(a.armed());
        let phase = a.runway_takeoff_phase().expect("taking off");
        assert!(
            phase.on_ground() && phase != RunwayTakeoffPhase::Aborted,
            "{phase:?}"
        );
        assert!(c.pv.vel_ned_mps.y > 1.0, "{}", c.pv.vel_ned_mps);
        assert!(
            (c.pv.pos_ned_m.x + right_m).abs() < 0.5,
            "{}",
            c.pv.pos_ned_m
        );
    }

    #[test]
    fn a_ground_mission_must_start_with_a_takeoff_and_continues_after_it() {
        use crate::vehicle::mission::item::{CMD_TAKEOFF, CMD_WAYPOINT};
        let mut a = grounded();
        let mut c = Crude::at_rest();
        a.observe(0.0, &c.obs(0.0));
        // Arming in AUTO.MISSION without a mission: refused.
        a.mission_mut()
            .replace(vec![mission_item(CMD_WAYPOINT, [0.0; 4])], 0)
            .unwrap();
        let e = a
            .apply(VehicleCommand::SetMode(FlightMode::Mission), 0.0)
            .unwrap_err();
        assert!(e.to_string().contains("NAV_TAKEOFF"), "{e}");
        assert_eq!(a.mode(), FlightMode::Loiter);
        let mut tko = mission_item(CMD_TAKEOFF, [0.0; 4]);
        tko.fields.x = 0;
        tko.fields.y = 0;
        let tko = MissionItem::decode(tko.fields).unwrap();
        let items = vec![tko, mission_item(CMD_WAYPOINT, [0.0; 4])];
        let ev = a.start_on_mission(items, &c.obs(0.0), 0.0).unwrap();
        assert!(a.armed() && a.mode() == FlightMode::Mission, "{ev:?}");
        let (mut t, dt) = (0.0, 0.01);
        let mut ev = Vec::new();
        while t < 200.0 && !ev.contains(&Event::Mission(MissionEvent::ItemReached(0))) {
            t += dt;
            a.observe(t, &c.obs(t));
            let s = a.step(t);
            c.advance(&s, dt);
            ev.extend(s.events);
        }
        assert!(
            ev.contains(&Event::Mission(MissionEvent::ItemReached(0))),
            "{:?}",
            texts(&ev)
        );
        // The takeoff item's altitude (100 m relative) less FW_CLMBOUT_DIFF.
        assert!(-c.pv.pos_ned_m.z >= 89.0, "{}", c.pv.pos_ned_m);
        assert_eq!(a.landed_state(), LandedState::InAir);
    }

    #[test]
    fn after_a_landing_it_disarms_after_com_disarm_land() {
        let mut a = autopilot();
        let moving = PosVel {
            pos_ned_m: Vector3::new(0.0, 0.0, -1.0),
            vel_ned_mps: Vector3::new(0.0, 20.0, 0.0),
        };
        a.observe(0.0, &obs(moving, 0.0));
        a.step(0.0);
        let still = PosVel {
            vel_ned_mps: Vector3::zeros(),
            ..moving
        };
        let (mut t, mut ev, mut landed_at) = (0.0, Vec::new(), None);
        while t < 10.0 && a.armed() {
            t += 0.01;
            let e = a.observe(t, &obs(still, t));
            if e.contains(&info("Landing detected")) {
                landed_at = Some(t);
            }
            ev.extend(e);
            ev.extend(a.step(t).events);
        }
        let landed_at = landed_at.expect("landing detected");
        // The detector's ground speed filter (PX4's: 0.97 kept per 20 ms) falls from 20 to
        // LNDFW_VEL_XY_MAX = 5 m/s after 0.02 ln(5/20) / ln(0.97) = 0.91 s; then the 2 s
        // LNDFW_TRIG_TIME.
        let below_s = 0.02 * (5.0f64 / 20.0).ln() / 0.97f64.ln();
        assert!((landed_at - below_s - 2.0).abs() < 0.02, "{landed_at}");
        assert!((t - landed_at - 2.0).abs() < 0.02, "disarmed {t} s");
        assert!(texts(&ev)
            .iter()
            .any(|x| x == "Disarmed by auto disarm on land"));
        assert_eq!(a.landed_state(), LandedState::OnGround);
    }

    /// Leaving the inclusion circle takes GF_ACTION once, says it, and clears the health; back
    /// inside is said; disarmed nothing is checked.
    #[test]
    fn a_geofence_breach_takes_gf_action_once() {
        use crate::vehicle::geofence::tests::{item, ll};
        use crate::vehicle::geofence::CMD_FENCE_CIRCLE_INCLUSION;
        let mut a = autopilot();
        a.params_mut()
            .set("GF_ACTION", ParamValue::Int32(3))
            .unwrap();
        a.load_fence(vec![item(CMD_FENCE_CIRCLE_INCLUSION, 1000.0, ll(0.0, 0.0))])
            .unwrap();
        let s = tick(&mut a, 0.0, at(900.0, 0.0, 100.0));
        assert!(!a.fence_breached());
        assert!(s.events.is_empty(), "{:?}", s.events);
        let s = tick(&mut a, 0.004, at(1001.0, 0.0, 100.0));
        assert!(a.fence_breached());
        assert_eq!(
            texts(&s.events),
            vec!["Geofence breached: outside the fence, returning".to_string()]
        );
        assert!(s.events.contains(&Event::ModeChanged(FlightMode::Rtl)));
        // Still outside: not again, even in another mode.
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 0.008)
            .unwrap();
        let s = tick(&mut a, 0.008, at(1100.0, 0.0, 100.0));
        assert!(s.events.is_empty(), "{:?}", s.events);
        assert_eq!(a.mode(), FlightMode::Loiter);
        let s = tick(&mut a, 0.012, at(500.0, 0.0, 100.0));
        assert!(!a.fence_breached());
        assert_eq!(texts(&s.events), vec!["Geofence: back inside".to_string()]);
        // GF_ACTION 2 holds; GF_MAX_VER_DIST counts as a fence of its own.
        a.params_mut()
            .set("GF_ACTION", ParamValue::Int32(2))
            .unwrap();
        a.params_mut()
            .set("GF_MAX_VER_DIST", ParamValue::Real32(150.0))
            .unwrap();
        a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.016)
            .unwrap();
        let s = tick(&mut a, 0.016, at(0.0, 0.0, 151.0));
        assert_eq!(
            texts(&s.events),
            vec!["Geofence breached: above GF_MAX_VER_DIST over home, holding".to_string()]
        );
        assert_eq!(a.mode(), FlightMode::Loiter);
        // GF_ACTION 5 lands (AUTO.LAND), as PX4's Land mode.
        a.params_mut()
            .set("GF_ACTION", ParamValue::Int32(5))
            .unwrap();
        let s = tick(&mut a, 0.018, at(0.0, 0.0, 100.0));
        assert!(!a.fence_breached(), "{:?}", s.events);
        let s = tick(&mut a, 0.019, at(0.0, 0.0, 152.0));
        assert_eq!(
            texts(&s.events),
            vec!["Geofence breached: above GF_MAX_VER_DIST over home, landing".to_string()]
        );
        assert!(s.events.contains(&Event::ModeChanged(FlightMode::Land)));
        assert_eq!(a.mode(), FlightMode::Land);
        // Disarmed: not checked, not breached.
        a.apply(VehicleCommand::Disarm { forced: true }, 0.02)
            .unwrap();
        let s = tick(&mut a, 0.02, at(5000.0, 0.0, 300.0));
        assert!(!a.fence_breached());
        assert!(!texts(&s.events).iter().any(|t| t.contains("Geofence")));
    }

    /// A fence that excludes home is refused by the core as by an upload: the old one stays.
    #[test]
    fn a_fence_excluding_home_is_refused_by_the_core() {
        use crate::vehicle::geofence::tests::{item, ll, square_and_hole};
        use crate::vehicle::geofence::CMD_FENCE_CIRCLE_EXCLUSION;
        let mut a = autopilot();
        a.load_fence(square_and_hole(1000.0)).unwrap();
        assert!(a
            .load_fence(vec![item(CMD_FENCE_CIRCLE_EXCLUSION, 50.0, ll(0.0, 0.0))])
            .is_err());
        assert_eq!(a.fence().items(), &square_and_hole(1000.0)[..]);
    }

    /// OFFBOARD flying a setpoint: COM_OF_LOSS_T of vehicle time after the last one, the
    /// COM_OBL_RC_ACT mode, said once; the built-in trajectory is never "lost".
    #[test]
    fn offboard_setpoints_lost_take_com_obl_rc_act() {
        let mut a = autopilot();
        // The built-in helix for 5 s: no setpoint stream, no loss.
        let (r, ev) = fly(&mut a, 0.0, 5.0);
        assert!(texts(&ev).is_empty(), "{ev:?}");
        a.params_mut()
            .set("COM_OBL_RC_ACT", ParamValue::Int32(3))
            .unwrap();
        let timeout = a.params().safety().offboard_loss_timeout_s;
        let sp = r.pos_ned_m + Vector3::new(0.0, 2000.0, 0.0);
        a.apply(VehicleCommand::OffboardPosition(sp), 5.0).unwrap();
        let (_, ev) = fly(&mut a, 5.0, 5.0 + timeout - 0.01);
        assert!(texts(&ev).is_empty(), "{ev:?}");
        assert_eq!(a.mode(), FlightMode::Offboard);
        let (_, ev) = fly(&mut a, 5.0 + timeout - 0.01, 5.0 + timeout + 0.1);
        assert_eq!(
            texts(&ev),
            vec![format!(
                "Offboard setpoints lost for {timeout:.1} s: AUTO.RTL"
            )]
        );
        assert!(ev.contains(&Event::ModeChanged(FlightMode::Rtl)));
        // Back in OFFBOARD with the old setpoint: too old to fly, the built-in trajectory
        // flies and nothing is lost.
        a.apply(VehicleCommand::SetMode(FlightMode::Offboard), 10.0)
            .unwrap();
        let (_, ev) = fly(&mut a, 10.0, 12.0);
        assert!(texts(&ev).is_empty(), "{ev:?}");
        assert_eq!(a.mode(), FlightMode::Offboard);
    }

    /// A mission item at (north, east) [m] of the default frame (none: x = y = 0), altitude `z`
    /// above home.
    fn relative_item(
        command: u16,
        params: [f32; 4],
        ne: Option<(f64, f64)>,
        z: f32,
    ) -> MissionItem {
        use crate::vehicle::mission::item::FRAME_GLOBAL_RELATIVE_ALT;
        use crate::vehicle::mission::ItemFields;
        let (x, y) = ne.map_or((0, 0), |(n, e)| {
            let (lat, lon, _) = Frame::default().geodetic(&Vector3::new(n, e, 0.0));
            ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32)
        });
        MissionItem::decode(ItemFields {
            command,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            autocontinue: true,
            params,
            x,
            y,
            z,
        })
        .unwrap()
    }

    /// A mission's NAV_RETURN_TO_LAUNCH item enters AUTO.RTL, as PX4's navigator issues it as
    /// the command: the item reached, the mission complete (the item is the last), said, the
    /// mode changed; RTL then flies (here home's loiter, RTL_TYPE 0 without a runway).
    #[test]
    fn a_mission_rtl_item_enters_auto_rtl() {
        use crate::vehicle::mission::item::*;
        let item = |command: u16, ne| relative_item(command, [0.0; 4], ne, 100.0);
        let mut a = autopilot();
        let mut pv = PosVel {
            pos_ned_m: Vector3::new(0.0, -2000.0, -100.0),
            vel_ned_mps: Vector3::new(40.0, 0.0, 0.0),
        };
        a.observe(0.0, &obs(pv, 0.0));
        a.load_mission(
            vec![
                item(CMD_WAYPOINT, Some((400.0, -2000.0))),
                item(CMD_RETURN_TO_LAUNCH, None),
            ],
            0.0,
        )
        .unwrap();
        a.apply(VehicleCommand::SetMode(FlightMode::Mission), 0.0)
            .unwrap();
        let dt = 0.02;
        let mut said = Vec::new();
        let mut reached = Vec::new();
        let mut complete_at = None;
        let mut t = 0.0;
        while t < 60.0 && a.mode() == FlightMode::Mission {
            t += dt;
            a.observe(t, &obs(pv, t));
            let s = a.step(t);
            said.extend(texts(&s.events));
            reached.extend(s.events.iter().filter_map(|e| match e {
                Event::Mission(MissionEvent::ItemReached(k)) => Some(*k),
                _ => None,
            }));
            if s.events.contains(&Event::Mission(MissionEvent::Complete)) {
                complete_at.get_or_insert(t);
            }
            // The aircraft flies the reference exactly.
            pv = PosVel {
                pos_ned_m: s.reference.pos_ned_m,
                vel_ned_mps: s.reference.vel_ned_mps,
            };
        }
        assert_eq!(a.mode(), FlightMode::Rtl, "{said:?}");
        assert_eq!(reached, vec![0, 1]);
        // The RTL item is the last: the mission is complete on that tick.
        assert_eq!(complete_at, Some(t));
        assert!(
            said.iter().any(|x| x == "Mission item 1: return to launch"),
            "{said:?}"
        );
        // The item was entered once the waypoint 400 m ahead was reached, about 10 s in.
        assert!((5.0..20.0).contains(&t), "{t}");
        let s = a.step(t + dt);
        assert!(s.reference.pos_ned_m.iter().all(|x| x.is_finite()));
    }

    /// RTL_TYPE 0 returns to the closer of home and the nearest rally point; 1 to the rally
    /// point whatever the distance.
    /// RTL_TYPE as PX4 means it (rtl_params.c): 0 home or the rally point, 1 the rally point or
    /// the mission landing (home when neither), 2 the mission path to the landing, 3 the
    /// closest of all three. From (0, -2000): home 2000 m away, the landing's start (the
    /// loiter at (-400, -1500)) 640 m, the rally point 3000 m, then 300 m.
    #[test]
    fn rtl_type_picks_its_destination_as_px4_does() {
        use crate::vehicle::geofence::tests::{item as rally_item, ll};
        use crate::vehicle::geofence::CMD_RALLY_POINT;
        use crate::vehicle::mission::item::*;
        let item = relative_item;
        let wp = item(CMD_WAYPOINT, [0.0; 4], Some((3000.0, 0.0)), 100.0);
        let landing = vec![
            wp,
            item(CMD_DO_LAND_START, [0.0; 4], None, 0.0),
            item(
                CMD_LOITER_TO_ALT,
                [1.0, 400.0, 0.0, 1.0],
                Some((-400.0, -1500.0)),
                60.0,
            ),
            item(CMD_LAND, [0.0; 4], Some((0.0, 300.0)), 0.0),
        ];
        let start = PosVel {
            pos_ned_m: Vector3::new(0.0, -2000.0, -100.0),
            vel_ned_mps: Vector3::new(40.0, 0.0, 0.0),
        };
        let said = |mission: &[MissionItem], rally_e_m: Option<f64>, rtl_type: i32| {
            let mut a = autopilot();
            a.observe(0.0, &obs(start, 0.0));
            a.load_mission(mission.to_vec(), 0.0).unwrap();
            if let Some(e) = rally_e_m {
                let n = if e > -3000.0 { -300.0 } else { 0.0 };
                a.load_rally(vec![rally_item(CMD_RALLY_POINT, 0.0, ll(n, e))])
                    .unwrap();
            }
            a.params_mut()
                .set("RTL_TYPE", ParamValue::Int32(rtl_type))
                .unwrap();
            let ev = a
                .apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.0)
                .unwrap();
            assert_eq!(a.mode(), FlightMode::Rtl);
            texts(&ev).join("; ")
        };
        let far = Some(-5000.0);
        let near = Some(-2000.0);
        let to_landing = "Return to the mission landing, 640 m away";
        let to_far = "Return to the nearest rally point, 3000 m away";
        let to_near = "Return to the nearest rally point, 300 m away";
        let along = "Return along the mission from item 0 to its landing";
        // 0: home (nearer than the far rally point) or the near rally point; never the landing.
        assert_eq!(said(&landing, far, 0), "");
        assert_eq!(said(&landing, near, 0), to_near);
        // 1: never home while something else exists.
        assert_eq!(said(&landing, far, 1), to_landing);
        assert_eq!(said(&landing, near, 1), to_near);
        assert_eq!(said(&[wp], far, 1), to_far);
        assert_eq!(said(&[wp], None, 1), "");
        // 2: the mission path, rally points not considered; without a landing, home.
        assert_eq!(said(&landing, near, 2), along);
        assert_eq!(said(&[wp], near, 2), "");
        // 3: the closest of all.
        assert_eq!(said(&landing, far, 3), to_landing);
        assert_eq!(said(&landing, near, 3), to_near);
        assert_eq!(said(&[wp], far, 3), "");
        // With a runway: home lands on it (AUTO.LAND's pattern), a rally point does not.
        for (rally, lands) in [(far, true), (near, false)] {
            let mut a = autopilot();
            a.set_runway(Some(runway_east()));
            a.observe(0.0, &obs(start, 0.0));
            if let Some(e) = rally {
                let n = if e > -3000.0 { -300.0 } else { 0.0 };
                a.load_rally(vec![rally_item(CMD_RALLY_POINT, 0.0, ll(n, e))])
                    .unwrap();
            }
            a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.0)
                .unwrap();
            let landing = matches!(
                a.navigator.source(),
                crate::vehicle::navigator::Source::Land(_)
            );
            assert_eq!(landing, lands, "{rally:?}");
        }
        // RTL_TYPE 2 flies the mission from its current item: the waypoint first.
        let mut a = autopilot();
        a.observe(0.0, &obs(start, 0.0));
        a.load_mission(landing.clone(), 0.0).unwrap();
        a.params_mut()
            .set("RTL_TYPE", ParamValue::Int32(2))
            .unwrap();
        a.apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.0)
            .unwrap();
        let (t, _, events, _) = fly_until(&mut a, 0.02, 400.0, start, |a| a.mission.current() >= 1);
        assert!(t < 400.0, "never reached the waypoint");
        assert!(
            events.contains(&Event::Mission(MissionEvent::ItemReached(0))),
            "not along the mission"
        );
        assert_eq!(a.mode(), FlightMode::Rtl);
    }

    #[test]
    fn rtl_goes_to_the_rally_point_rtl_type_chooses() {
        use crate::vehicle::geofence::tests::{item, ll};
        use crate::vehicle::geofence::CMD_RALLY_POINT;
        let mut a = autopilot();
        a.load_rally(vec![
            item(CMD_RALLY_POINT, 0.0, ll(3000.0, 0.0)),
            item(CMD_RALLY_POINT, 0.0, ll(0.0, 5000.0)),
        ])
        .unwrap();
        tick(&mut a, 0.0, at(2500.0, 0.0, 100.0));
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Rtl), 0.0)
            .unwrap();
        assert_eq!(
            texts(&ev),
            vec!["Return to the nearest rally point, 500 m away".to_string()]
        );
        // It flies to that point: the RTL circle ends around it.
        let (r, _) = fly(&mut a, 0.004, 200.0);
        let p = *a.nav();
        let want = p.loiter_radius_m(None, p.cruise_speed_mps);
        let d = (r.pos_ned_m.xy() - nalgebra::Vector2::new(3000.0, 0.0)).norm();
        assert!(
            (d - want).abs() < 30.0,
            "{d} m from the rally point, want {want}"
        );
        // Nearer home than any rally point: home (RTL_TYPE 0), the rally point (RTL_TYPE 1).
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 200.0)
            .unwrap();
        tick(&mut a, 200.0, at(-100.0, 0.0, 100.0));
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Rtl), 200.0)
            .unwrap();
        assert!(texts(&ev).is_empty(), "{ev:?}");
        a.apply(VehicleCommand::SetMode(FlightMode::Loiter), 200.0)
            .unwrap();
        a.params_mut()
            .set("RTL_TYPE", ParamValue::Int32(1))
            .unwrap();
        let ev = a
            .apply(VehicleCommand::SetMode(FlightMode::Rtl), 200.0)
            .unwrap();
        assert_eq!(
            texts(&ev),
            vec!["Return to the nearest rally point, 3100 m away".to_string()]
        );
    }
}
