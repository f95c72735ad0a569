//! The autopilot core (pure): the one owner of the vehicle's state: modes and arming
//! ([`Commander`]), the parameter store, the mission store, the local frame and home
//! ([`Frame`]), the failsafes and the navigator. PX4's commander and navigator in one object;
//! the ground protocol machines borrow its stores, the shell feeds it observations.
//!
//! Per tick: [`Autopilot::observe`] takes the state (health, bad-state failsafe), the ground's
//! commands are applied ([`Autopilot::apply`], judged on this tick's state), then
//! [`Autopilot::step`] gives the reference to fly, what to report, and whether the output is
//! overridden. A refused command changes nothing and says why ([`Refusal`]).

use crate::guidance::mission::{MissionEvent, NavParams};
use crate::guidance::path::PosVel;
use crate::guidance::{Reference, TrajectoryReference};
use crate::protocol::Severity;
use crate::vehicle::arming::Health;
use crate::vehicle::commander::{Commander, Refusal, VehicleCommand};
use crate::vehicle::failsafe::{LinkChange, LinkFailsafe, Observation, StateFailsafe};
use crate::vehicle::frame::Frame;
use crate::vehicle::mission::{ItemError, MissionItem, MissionStore};
use crate::vehicle::modes::FlightMode;
use crate::vehicle::navigator::{nav_params, Navigator};
use crate::vehicle::params::{DatalinkLossAction, ParamStore};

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

/// Why a flight could not start on a mission ([`Autopilot::start_on_mission`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MissionStartError {
    /// The mission failed the upload's validation.
    #[error("mission refused: {0}")]
    Invalid(#[from] ItemError),
    /// AUTO.MISSION was refused.
    #[error("AUTO.MISSION refused: {0}")]
    Refused(#[from] Refusal),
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
}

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
    nav: NavParams,
    nav_generation: u64,
    /// The vehicle's position and velocity of this tick's observation.
    pv: PosVel,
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
            pv: PosVel::default(),
        }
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
        self.state_fs
            .observe(now_s, obs, &mut self.commander.health)
            .into_iter()
            .map(|(s, t)| Event::Text(s, t))
            .collect()
    }

    /// Applies a command at `now_s` [s] to the vehicle as last observed. Refused: nothing
    /// changed.
    pub fn apply(&mut self, cmd: VehicleCommand, now_s: f64) -> Result<Vec<Event>, Refusal> {
        self.refresh_nav();
        let before = self.commander.mode;
        let was_armed = self.commander.armed;
        let (pv, p, frame) = (self.pv, self.nav, self.frame);
        let mut home_changed = false;
        let nav = &mut self.navigator;
        let items = self.mission.items();
        let current = self.mission.current();
        match cmd {
            VehicleCommand::Arm => self.commander.arm(now_s)?,
            VehicleCommand::Disarm { forced } => self.commander.disarm(forced)?,
            VehicleCommand::SetMode(m) => {
                if m != self.commander.mode {
                    nav.enter(m, &pv, now_s, &p, &frame, items, current)?;
                    self.commander.mode = m;
                }
            }
            VehicleCommand::Takeoff { alt_above_home_m } => {
                if let Some(a) = alt_above_home_m {
                    if !(a.is_finite() && a > 0.0) {
                        return Err(Refusal::Invalid(format!("Takeoff altitude {a} m invalid")));
                    }
                }
                let p2 = NavParams {
                    takeoff_alt_m: alt_above_home_m.unwrap_or(p.takeoff_alt_m),
                    ..p
                };
                nav.enter(FlightMode::Takeoff, &pv, now_s, &p2, &frame, items, current)?;
                self.commander.mode = FlightMode::Takeoff;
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
                home_changed = true;
            }
            VehicleCommand::OffboardPosition(sp) => {
                let in_offboard = self.commander.mode == FlightMode::Offboard;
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
        Ok(events)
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
    /// from there (`apply(SetMode(Mission))`), armed as the vehicle starts. What `ndscd batch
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
        Ok(events)
    }

    /// The landing's phase while one is flown (the land detector's LANDING hook).
    pub fn land_phase(&self) -> Option<crate::guidance::landing::LandPhase> {
        self.navigator.land_phase()
    }

    /// The runway AUTO.LAND and RTL land on (from the scenario; None: none).
    pub fn set_runway(&mut self, runway: Option<crate::guidance::landing::RunwayGeometry>) {
        self.navigator.set_runway(runway);
    }

    /// The ground set the store's current item: the mission flown goes there.
    pub fn mission_current_set(&mut self, seq: u16) {
        self.navigator.mission_set_current(seq);
    }

    /// The tick at `now_s` [s]: the reference, what happened, and the output override.
    pub fn step(&mut self, now_s: f64) -> Step {
        self.refresh_nav();
        let (reference, notes) = self.navigator.step(
            now_s,
            &self.pv,
            &self.nav,
            &self.frame,
            self.mission.items(),
        );
        let mut events = Vec::new();
        if let Some(t) = notes.leash {
            events.push(info(t));
        }
        for ev in notes.mission {
            match ev {
                MissionEvent::CurrentChanged(seq) => self.mission.note_progress(seq),
                MissionEvent::Complete => events.push(info("Mission finished, loitering")),
                MissionEvent::ItemReached(_) => {}
            }
            events.push(Event::Mission(ev));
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
        let engage = self.commander.take_engage();
        let recovered = self.state_fs.take_recovered();
        if engage || recovered {
            events.push(Event::ResetLaws);
        }
        let output = if !self.armed() {
            Override::Neutral
        } else if self.state_fs.active() {
            Override::FailsafeTrim
        } else if notes.land.is_some_and(|s| s.throttle_cut) {
            Override::ThrottleCut
        } else {
            Override::None
        };
        Step {
            reference,
            events,
            output,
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

    #[test]
    fn takeoff_climbs_then_reports_loiter() {
        let mut a = autopilot();
        let (r, _) = fly(&mut a, 0.0, 1.0);
        a.apply(
            VehicleCommand::Takeoff {
                alt_above_home_m: Some(-r.pos_ned_m.z + 30.0),
            },
            1.0,
        )
        .unwrap();
        assert_eq!(a.mode(), FlightMode::Takeoff);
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

    fn runway_east() -> crate::guidance::landing::RunwayGeometry {
        crate::guidance::landing::RunwayGeometry {
            threshold_ne_m: Vector2::zeros(),
            course: Vector2::new(0.0, 1.0),
            length_m: 1500.0,
            width_m: 30.0,
        }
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
        let cut_from = outputs.iter().position(|o| *o == Override::ThrottleCut);
        assert!(cut_from.is_some());
        assert!(outputs[cut_from.unwrap()..]
            .iter()
            .all(|o| *o == Override::ThrottleCut));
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
}
