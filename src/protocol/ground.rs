//! The ground session (pure): every message from the ground links, dispatched to the parameter,
//! mission and command handling and to the vehicle; every message to them, with its route. The
//! daemon runs it inside the control tick, on the loop's clock (`now_s`, simulated time in
//! lockstep); `src/link` translates MAVLink to [`GroundIn`] and [`Out`] to MAVLink.
//!
//! Routing: answers to one partner (COMMAND_ACK, a parameter list, a mission transfer) go back
//! on the link they came from; the heartbeat, streams, STATUSTEXT, parameter set echoes (PX4
//! broadcasts them) and mission progress go to every link.

use nalgebra::Vector3;

use super::commands::{self, Action, CmdResult, CommandIn, Rejected};
use super::identity::{HeartbeatInfo, SystemStatus};
use super::mission::{self as mproto, MissionProtocol, MissionState};
use super::params::{ParamEvent, ParamOutgoing, ParamProtocol, ParamValueOut};
use super::streams::{Stream, Streams};
use super::{targets_us, Endpoint, Severity, StatusText};
use crate::guidance::mission::{MissionEvent, NavParams};
use crate::guidance::path::{LeaderLimits, PosVel};
use crate::guidance::Reference;
use crate::vehicle::aggregate::{Refusal, Vehicle, VehicleCommand, VehicleNote};
use crate::vehicle::modes::FlightMode;
use crate::vehicle::params::{DatalinkLossAction, ParamStore};

/// Which ground link (0 = GCS, 1 = API in the daemon).
pub type LinkId = u8;

/// Where an outgoing message goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// Every link, every peer.
    All,
    /// One link.
    Link(LinkId),
}

/// NAV_FW_ALT_RAD: altitude acceptance of a fixed-wing climb [m] (PX4's default, 10 m).
pub const ALT_ACCEPTANCE_M: f64 = 10.0;

/// The references turn at most at this share of what the cascade can follow: the bank limit
/// (FW_R_LIM) and, tighter with the default gains, the bank whose lateral acceleration the
/// position loop can still command, `atan(u_max / g)` (its output saturates at `u_max` per
/// axis). The rest is the loop's reserve for corrections: with the whole limit any error in a
/// turn can only grow (seen: 1 km behind after an RTL turn; guidance::mission's NavParams
/// default reaches the same 20 deg by measurement).
pub const REFERENCE_BANK_SHARE: f64 = 0.8;

/// A message from a ground link, in project types (target checked here unless said).
#[derive(Clone, Debug, PartialEq)]
pub enum GroundIn {
    /// A HEARTBEAT from a ground station.
    Heartbeat,
    /// From the link task, a few times a second once a ground station was heard: the WALL time
    /// since the last ground-station heartbeat [s]. Ground stations send heartbeats on the wall
    /// clock (1 Hz), so their absence is judged on it too: on the loop's clock a sped-up run
    /// would see a 1 Hz heartbeat as 20 s of silence at --speed 20.
    LinkSilence { wall_s: f64 },
    /// COMMAND_LONG / COMMAND_INT.
    Command(CommandIn),
    /// SET_MODE.
    SetMode {
        target_system: u8,
        base_mode: u8,
        custom_mode: u32,
    },
    /// PARAM_* (the protocol checks the target).
    Param(ParamEvent),
    /// MISSION_* (target already checked by the link).
    Mission(mproto::Incoming),
    /// SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT with a position, already in local NED [m]
    /// (None: the message carried no position, e.g. a velocity-only setpoint).
    PositionTarget {
        target_system: u8,
        target_component: u8,
        pos_ned_m: Option<Vector3<f64>>,
    },
    /// PING (a request: target 0/0 or us).
    Ping {
        target_system: u8,
        target_component: u8,
        seq: u32,
        time_usec: u64,
    },
    /// FILE_TRANSFER_PROTOCOL (MAVFTP) request header.
    Ftp {
        target_system: u8,
        target_component: u8,
        seq: u16,
        session: u8,
        opcode: u8,
    },
}

/// A message to the ground, in project types.
#[derive(Clone, Debug, PartialEq)]
pub enum Out {
    Heartbeat(HeartbeatInfo),
    Ack {
        to: Endpoint,
        command: u16,
        result: CmdResult,
    },
    Text(StatusText),
    AutopilotVersion,
    /// A stream's message now (also HOME_POSITION on request).
    Stream(Stream),
    MessageInterval {
        msg_id: u32,
        interval_us: i32,
    },
    AvailableModes {
        index: u8,
        count: u8,
        mode: FlightMode,
    },
    Param(ParamValueOut),
    Mission(mproto::Outgoing),
    Pong {
        to: Endpoint,
        seq: u32,
        time_usec: u64,
    },
    /// MAVFTP NAK (the `error` is a MAVFTP error code).
    FtpNak {
        to: Endpoint,
        seq: u16,
        session: u8,
        req_opcode: u8,
        error: u8,
    },
}

/// MAVFTP opcodes and error codes (MAVLink FTP protocol spec).
pub mod ftp {
    pub const OP_LIST_DIRECTORY: u8 = 3;
    pub const OP_OPEN_FILE_RO: u8 = 4;
    pub const OP_CREATE_FILE: u8 = 6;
    pub const OP_OPEN_FILE_WO: u8 = 11;
    pub const OP_NAK: u8 = 129;
    pub const ERR_UNKNOWN_COMMAND: u8 = 7;
    pub const ERR_FILE_NOT_FOUND: u8 = 10;
}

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
    }
}

fn text(severity: Severity, t: impl Into<String>) -> (Route, Out) {
    (
        Route::All,
        Out::Text(StatusText {
            severity,
            text: t.into(),
        }),
    )
}

/// The session.
#[derive(Clone, Debug)]
pub struct Session {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// The parameter registry.
    pub params: ParamStore,
    param_proto: ParamProtocol,
    param_link: LinkId,
    /// The mission protocol and its store.
    pub mission: MissionProtocol,
    mission_link: LinkId,
    /// The telemetry streams.
    pub streams: Streams,
    nav: NavParams,
    nav_generation: u64,
    next_heartbeat_s: Option<f64>,
    pv: PosVel,
    /// Loop time of the last ground-station heartbeat [s].
    pub last_gcs_heartbeat_s: Option<f64>,
    /// The ground link is lost (COM_DL_LOSS_T exceeded) and NAV_DLL_ACT was taken.
    pub link_lost: bool,
}

impl Session {
    /// A session over `vehicle` and `params`.
    pub fn new(vehicle: Vehicle, params: ParamStore) -> Self {
        Self {
            vehicle,
            nav: nav_params(&params),
            nav_generation: params.generation(),
            params,
            param_proto: ParamProtocol::default(),
            param_link: 0,
            mission: MissionProtocol::new(),
            mission_link: 0,
            streams: Streams::default(),
            next_heartbeat_s: None,
            pv: PosVel::default(),
            last_gcs_heartbeat_s: None,
            link_lost: false,
        }
    }

    /// The navigation parameters in force.
    pub fn nav(&self) -> &NavParams {
        &self.nav
    }

    /// The heartbeat as it stands.
    pub fn heartbeat(&self, now_s: f64) -> HeartbeatInfo {
        let h = &self.vehicle.health;
        let status = if h.crashed {
            SystemStatus::Emergency
        } else if h.last_state_s.is_none() {
            SystemStatus::Boot
        } else if h.check_arm(now_s).is_err() {
            SystemStatus::Critical
        } else if self.vehicle.armed() {
            SystemStatus::Active
        } else {
            SystemStatus::Standby
        };
        HeartbeatInfo {
            mode: self.vehicle.mode(),
            armed: self.vehicle.armed(),
            status,
        }
    }

    /// The vehicle's position and velocity for this tick (before [`handle`](Self::handle)).
    pub fn observe(&mut self, pv: PosVel) {
        self.pv = pv;
    }

    fn refresh_nav(&mut self) {
        if self.params.generation() != self.nav_generation {
            self.nav = nav_params(&self.params);
            self.nav_generation = self.params.generation();
        }
    }

    fn vehicle_cmd(
        &mut self,
        cmd: VehicleCommand,
        now_s: f64,
    ) -> Result<Vec<VehicleNote>, Refusal> {
        self.refresh_nav();
        let current = self.mission.store().current();
        let items = self.mission.store().items().to_vec();
        self.vehicle
            .handle(cmd, now_s, &self.pv, &self.nav, &items, current)
    }

    fn notes(&mut self, notes: Vec<VehicleNote>, now_s: f64, out: &mut Vec<(Route, Out)>) {
        for n in notes {
            match n {
                VehicleNote::ModeChanged(_) => {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(now_s))));
                    self.next_heartbeat_s = Some(now_s + 1.0);
                    out.push((Route::All, Out::Stream(Stream::MissionCurrent)));
                }
                VehicleNote::ArmedChanged(_) => {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(now_s))));
                    self.next_heartbeat_s = Some(now_s + 1.0);
                }
                VehicleNote::Info(t) => out.push(text(Severity::Info, t)),
                VehicleNote::Mission(ev) => {
                    let o = match ev {
                        MissionEvent::ItemReached(seq) => self.mission.item_reached(seq),
                        MissionEvent::CurrentChanged(seq) => self.mission.current_progressed(seq),
                        MissionEvent::Complete => {
                            self.mission.set_run_state(
                                MissionState::Complete,
                                mproto::MISSION_MODE_IN_MISSION,
                            );
                            out.push(text(Severity::Info, "Mission finished, loitering"));
                            vec![mproto::Outgoing::Current(self.mission.mission_current())]
                        }
                    };
                    out.extend(o.into_iter().map(|m| (Route::All, Out::Mission(m))));
                }
            }
        }
        self.sync_mission_state();
    }

    fn sync_mission_state(&mut self) {
        let in_mission = self.vehicle.mode() == FlightMode::Mission;
        let cur = self.mission.mission_current();
        let state = if in_mission {
            if self.vehicle.mission_complete() {
                MissionState::Complete
            } else {
                MissionState::Active
            }
        } else if cur.mission_state == MissionState::Active as u8 {
            MissionState::Paused
        } else if cur.mission_state == MissionState::Complete as u8 {
            MissionState::Complete
        } else if cur.mission_state == MissionState::Paused as u8 {
            MissionState::Paused
        } else {
            MissionState::NotStarted
        };
        let mode = if in_mission {
            mproto::MISSION_MODE_IN_MISSION
        } else {
            mproto::MISSION_MODE_SUSPENDED
        };
        self.mission.set_run_state(state, mode);
    }

    fn mission_out(
        &mut self,
        link: LinkId,
        o: Vec<mproto::Outgoing>,
        now_s: f64,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        for m in o {
            match m {
                mproto::Outgoing::Changed(c) => match c {
                    mproto::MissionChange::Replaced | mproto::MissionChange::Cleared => {
                        self.refresh_nav();
                        let n = self.vehicle.mission_replaced(&self.pv, now_s, &self.nav);
                        self.notes(n, now_s, &mut out);
                    }
                    mproto::MissionChange::CurrentSet(seq) => self.vehicle.mission_set_current(seq),
                },
                m @ (mproto::Outgoing::Current(_)
                | mproto::Outgoing::ItemReached(_)
                | mproto::Outgoing::StatusText(_)) => out.push((Route::All, Out::Mission(m))),
                m => out.push((Route::Link(link), Out::Mission(m))),
            }
        }
        out
    }

    /// One message from `from` on `link` at `now_s` [s].
    pub fn handle(
        &mut self,
        link: LinkId,
        from: Endpoint,
        msg: GroundIn,
        now_s: f64,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        match msg {
            GroundIn::Heartbeat => self.last_gcs_heartbeat_s = Some(now_s),
            GroundIn::LinkSilence { wall_s } => self.link_silence(wall_s, now_s, &mut out),
            GroundIn::Command(c) => {
                if c.for_us() {
                    self.command(link, c, now_s, &mut out);
                }
            }
            GroundIn::SetMode {
                target_system,
                base_mode,
                custom_mode,
            } => {
                if target_system == 0 || target_system == super::OURS.system_id {
                    match commands::decode_set_mode(base_mode, custom_mode) {
                        Ok(m) => match self.vehicle_cmd(VehicleCommand::SetMode(m), now_s) {
                            Ok(n) => self.notes(n, now_s, &mut out),
                            Err(e) => out.push(text(Severity::Critical, e.to_string())),
                        },
                        Err(r) => {
                            if let Some(t) = r.reason {
                                out.push(text(Severity::Critical, t));
                            }
                        }
                    }
                    // QGC judges a SET_MODE by the next heartbeats: one now either way.
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(now_s))));
                }
            }
            GroundIn::Param(ev) => {
                let is_set = matches!(ev, ParamEvent::Set(_));
                if matches!(ev, ParamEvent::RequestList(_)) {
                    self.param_link = link;
                }
                let o = self.param_proto.handle(&mut self.params, ev, now_s);
                for p in o {
                    match p {
                        ParamOutgoing::Value(v) => out.push((
                            if is_set {
                                Route::All
                            } else {
                                Route::Link(link)
                            },
                            Out::Param(v),
                        )),
                        ParamOutgoing::Status(s) => out.push((Route::All, Out::Text(s))),
                    }
                }
                self.refresh_nav();
            }
            GroundIn::Mission(m) => {
                self.mission_link = link;
                let o = self.mission.handle(m, from, now_s);
                out.extend(self.mission_out(link, o, now_s));
            }
            GroundIn::PositionTarget {
                target_system,
                target_component,
                pos_ned_m,
            } => {
                if targets_us(target_system, target_component) {
                    if let Some(p) = pos_ned_m {
                        match self.vehicle_cmd(VehicleCommand::OffboardPosition(p), now_s) {
                            Ok(n) => self.notes(n, now_s, &mut out),
                            Err(e) => out.push(text(Severity::Warning, e.to_string())),
                        }
                    }
                }
            }
            GroundIn::Ping {
                target_system,
                target_component,
                seq,
                time_usec,
            } => {
                // A request has target 0/0 (or us); a reply to someone else's ping is ignored.
                if target_system == 0 && target_component == 0
                    || target_system == super::OURS.system_id
                        && (target_component == 0 || target_component == super::OURS.component_id)
                {
                    out.push((
                        Route::Link(link),
                        Out::Pong {
                            to: from,
                            seq,
                            time_usec,
                        },
                    ));
                }
            }
            GroundIn::Ftp {
                target_system,
                target_component,
                seq,
                session,
                opcode,
            } => {
                if targets_us(target_system, target_component) && opcode != ftp::OP_NAK {
                    let error = match opcode {
                        ftp::OP_LIST_DIRECTORY
                        | ftp::OP_OPEN_FILE_RO
                        | ftp::OP_CREATE_FILE
                        | ftp::OP_OPEN_FILE_WO => ftp::ERR_FILE_NOT_FOUND,
                        _ => ftp::ERR_UNKNOWN_COMMAND,
                    };
                    out.push((
                        Route::Link(link),
                        Out::FtpNak {
                            to: from,
                            seq: seq.wrapping_add(1),
                            session,
                            req_opcode: opcode,
                            error,
                        },
                    ));
                }
            }
        }
        out
    }

    /// Ground-link loss (PX4's COM_DL_LOSS_T / NAV_DLL_ACT): after the timeout the configured
    /// mode is entered once (armed only); the link's return is said but changes nothing (PX4
    /// leaves the failsafe mode to the pilot too).
    fn link_silence(&mut self, wall_s: f64, now_s: f64, out: &mut Vec<(Route, Out)>) {
        let fs = self.params.failsafe();
        let lost = wall_s > fs.datalink_loss_timeout_s;
        if lost && !self.link_lost {
            self.link_lost = true;
            let mode = match fs.datalink_loss_action {
                DatalinkLossAction::Disabled => None,
                DatalinkLossAction::Hold => Some(FlightMode::Loiter),
                DatalinkLossAction::Return => Some(FlightMode::Rtl),
            };
            match mode {
                Some(m) if self.vehicle.armed() => {
                    out.push(text(Severity::Critical, format!("Data link lost: {m}")));
                    match self.vehicle_cmd(VehicleCommand::SetMode(m), now_s) {
                        Ok(n) => self.notes(n, now_s, out),
                        Err(e) => out.push(text(Severity::Critical, e.to_string())),
                    }
                }
                _ => out.push(text(Severity::Warning, "Data link lost")),
            }
        } else if !lost && self.link_lost {
            self.link_lost = false;
            out.push(text(Severity::Info, "Data link regained"));
        }
    }

    fn command(&mut self, link: LinkId, c: CommandIn, now_s: f64, out: &mut Vec<(Route, Out)>) {
        let ack = |result| {
            (
                Route::Link(link),
                Out::Ack {
                    to: c.sender,
                    command: c.command,
                    result,
                },
            )
        };
        let origin = self.vehicle.context().origin;
        let action = match commands::decode(&c, &origin, &self.vehicle.home_ned_m()) {
            Ok(a) => a,
            Err(Rejected { result, reason }) => {
                out.push(ack(result));
                if let Some(r) = reason {
                    out.push(text(Severity::Critical, r));
                }
                return;
            }
        };
        match action {
            Action::NoOp => out.push(ack(CmdResult::Accepted)),
            Action::Vehicle(v) => {
                let is_mode = matches!(v, VehicleCommand::SetMode(_));
                match self.vehicle_cmd(v, now_s) {
                    Ok(n) => {
                        out.push(ack(CmdResult::Accepted));
                        self.notes(n, now_s, out);
                        if c.command == commands::id::DO_SET_HOME {
                            out.push((Route::All, Out::Stream(Stream::HomePosition)));
                        }
                    }
                    Err(e) => {
                        out.push(ack(CmdResult::Denied));
                        out.push(text(Severity::Critical, e.to_string()));
                    }
                }
                if is_mode {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(now_s))));
                }
            }
            Action::SetMissionCurrent(seq) => match self.mission.set_current(seq) {
                Ok(o) => {
                    out.push(ack(CmdResult::Accepted));
                    out.extend(self.mission_out(link, o, now_s));
                }
                Err(e) => {
                    out.push(ack(CmdResult::Denied));
                    out.push(text(Severity::Critical, format!("Mission: {e}")));
                }
            },
            Action::RequestMessage { msg_id, param2 } => {
                if msg_id == commands::msg::AUTOPILOT_VERSION {
                    out.push(ack(CmdResult::Accepted));
                    out.push((Route::Link(link), Out::AutopilotVersion));
                } else if msg_id == commands::msg::AVAILABLE_MODES {
                    let n = FlightMode::ALL.len();
                    let i = if param2.is_finite() { param2 as i64 } else { 0 };
                    if (1..=n as i64).contains(&i) {
                        out.push(ack(CmdResult::Accepted));
                        out.push((
                            Route::Link(link),
                            Out::AvailableModes {
                                index: i as u8,
                                count: n as u8,
                                mode: FlightMode::ALL[i as usize - 1],
                            },
                        ));
                    } else if i == 0 {
                        out.push(ack(CmdResult::Accepted));
                        for (k, m) in FlightMode::ALL.iter().enumerate() {
                            out.push((
                                Route::Link(link),
                                Out::AvailableModes {
                                    index: k as u8 + 1,
                                    count: n as u8,
                                    mode: *m,
                                },
                            ));
                        }
                    } else {
                        out.push(ack(CmdResult::Denied));
                    }
                } else if let Some(s) = Stream::from_msg_id(msg_id) {
                    out.push(ack(CmdResult::Accepted));
                    out.push((Route::Link(link), Out::Stream(s)));
                } else {
                    out.push(ack(CmdResult::Unsupported));
                }
            }
            Action::SetInterval {
                msg_id,
                interval_us,
            } => {
                // A message we do not stream is DENIED without a STATUSTEXT: MAVSDK asks for
                // several we do not have at connect; a text each would be noise.
                out.push(ack(match self.streams.set_interval(msg_id, interval_us) {
                    Ok(()) => CmdResult::Accepted,
                    Err(_) => CmdResult::Denied,
                }));
            }
            Action::GetInterval { msg_id } => {
                out.push(ack(CmdResult::Accepted));
                out.push((
                    Route::Link(link),
                    Out::MessageInterval {
                        msg_id,
                        interval_us: self.streams.interval_us(msg_id),
                    },
                ));
            }
        }
    }

    /// The control tick at `now_s` [s]: the reference, then everything due (heartbeat at 1 Hz,
    /// streams, parameter list batches, mission timeouts).
    pub fn tick(&mut self, now_s: f64, pv: PosVel) -> (Reference, Vec<(Route, Out)>) {
        self.pv = pv;
        self.refresh_nav();
        let mut out = Vec::new();
        let (r, notes) = self.vehicle.step(now_s, &pv, &self.nav);
        self.notes(notes, now_s, &mut out);
        if self
            .next_heartbeat_s
            .is_none_or(|t| now_s >= t || t - now_s > 1.0)
        {
            out.push((Route::All, Out::Heartbeat(self.heartbeat(now_s))));
            self.next_heartbeat_s = Some(now_s + 1.0);
        }
        for s in self.streams.due(now_s) {
            out.push((Route::All, Out::Stream(s)));
        }
        for p in self.param_proto.poll(&self.params, now_s) {
            out.push(match p {
                ParamOutgoing::Value(v) => (Route::Link(self.param_link), Out::Param(v)),
                ParamOutgoing::Status(s) => (Route::All, Out::Text(s)),
            });
        }
        let o = self.mission.poll(now_s);
        let link = self.mission_link;
        out.extend(self.mission_out(link, o, now_s));
        (r, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::geo::GeoOrigin;
    use crate::guidance::mission::MissionContext;
    use crate::guidance::{Helix, TrajectoryReference};
    use crate::protocol::identity::custom_mode;
    use crate::vehicle::params::ParamValue;

    const GCS: Endpoint = Endpoint {
        system_id: 255,
        component_id: 190,
    };

    fn session() -> Session {
        let v = Vehicle::new(
            TrajectoryReference::Helix(Helix::paper(100.0)),
            MissionContext {
                origin: GeoOrigin::default(),
                home_ned_m: Vector3::zeros(),
            },
        );
        let mut s = Session::new(v, ParamStore::new());
        s.vehicle.health.last_state_s = Some(0.0);
        s
    }

    fn cmd(command: u16, params: [f32; 4]) -> GroundIn {
        GroundIn::Command(CommandIn {
            sender: GCS,
            target_system: 1,
            target_component: 0,
            command,
            params,
            p5: f64::NAN,
            p6: f64::NAN,
            p7: f32::NAN,
            int_frame: None,
        })
    }

    #[test]
    fn a_command_is_acked_on_its_link_and_the_mode_change_heartbeat_goes_everywhere() {
        let mut s = session();
        let out = s.handle(
            1,
            GCS,
            cmd(commands::id::DO_SET_MODE, [1.0, 4.0, 5.0, 0.0]),
            0.0,
        );
        assert_eq!(
            out[0],
            (
                Route::Link(1),
                Out::Ack {
                    to: GCS,
                    command: commands::id::DO_SET_MODE,
                    result: CmdResult::Accepted
                }
            )
        );
        let hb = out.iter().find_map(|(r, o)| match o {
            Out::Heartbeat(h) => Some((*r, h.custom_mode())),
            _ => None,
        });
        assert_eq!(hb, Some((Route::All, custom_mode(FlightMode::Rtl))));
        // Not for us (system 2): ignored, no ACK.
        let mut c = cmd(commands::id::DO_SET_MODE, [1.0, 4.0, 3.0, 0.0]);
        if let GroundIn::Command(c) = &mut c {
            c.target_system = 2;
        }
        assert!(s.handle(0, GCS, c, 0.0).is_empty());
        assert_eq!(s.vehicle.mode(), FlightMode::Rtl);
    }

    #[test]
    fn arming_refused_on_a_stale_state_says_why_and_stays_disarmed() {
        let mut s = session();
        // A disarm in the air needs PX4's force value.
        let force = crate::vehicle::aggregate::FORCE_ARM_DISARM as f32;
        s.handle(
            0,
            GCS,
            cmd(commands::id::COMPONENT_ARM_DISARM, [0.0, force, 0.0, 0.0]),
            0.0,
        );
        assert!(!s.vehicle.armed());
        // The last state is 2 s old.
        let out = s.handle(
            0,
            GCS,
            cmd(commands::id::COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0]),
            2.0,
        );
        assert!(
            matches!(
                out[0].1,
                Out::Ack {
                    result: CmdResult::Denied,
                    ..
                }
            ),
            "{out:?}"
        );
        assert!(
            matches!(&out[1].1, Out::Text(t) if t.text.contains("Arming denied")),
            "{out:?}"
        );
        assert!(!s.vehicle.armed());
    }

    #[test]
    fn link_loss_takes_nav_dll_act_once_on_the_wall_clock_silence() {
        let mut s = session();
        s.params.set("NAV_DLL_ACT", ParamValue::Int32(2)).unwrap();
        let timeout = s.params.failsafe().datalink_loss_timeout_s;
        assert!(s
            .handle(
                0,
                GCS,
                GroundIn::LinkSilence {
                    wall_s: timeout - 0.5
                },
                0.0
            )
            .is_empty());
        let out = s.handle(
            0,
            GCS,
            GroundIn::LinkSilence {
                wall_s: timeout + 0.5,
            },
            0.0,
        );
        assert_eq!(s.vehicle.mode(), FlightMode::Rtl);
        assert!(out
            .iter()
            .any(|(_, o)| matches!(o, Out::Text(t) if t.text.contains("Data link lost"))));
        // Still silent: not taken again; back: said, the mode stays.
        s.handle(
            0,
            GCS,
            cmd(commands::id::DO_SET_MODE, [1.0, 4.0, 3.0, 0.0]),
            0.0,
        );
        assert!(s
            .handle(
                0,
                GCS,
                GroundIn::LinkSilence {
                    wall_s: timeout + 5.0
                },
                0.0
            )
            .is_empty());
        assert_eq!(s.vehicle.mode(), FlightMode::Loiter);
        let out = s.handle(0, GCS, GroundIn::LinkSilence { wall_s: 0.2 }, 0.0);
        assert!(out
            .iter()
            .any(|(_, o)| matches!(o, Out::Text(t) if t.text.contains("regained"))));
    }

    #[test]
    fn available_modes_one_index_at_a_time_like_qgc() {
        let mut s = session();
        for i in 1..=FlightMode::ALL.len() {
            let out = s.handle(
                0,
                GCS,
                cmd(commands::id::REQUEST_MESSAGE, [435.0, i as f32, 0.0, 0.0]),
                0.0,
            );
            assert!(matches!(
                out[0].1,
                Out::Ack {
                    result: CmdResult::Accepted,
                    ..
                }
            ));
            assert!(
                matches!(out[1].1, Out::AvailableModes { index, count: 5, mode }
                if index as usize == i && mode == FlightMode::ALL[i - 1])
            );
        }
        let out = s.handle(
            0,
            GCS,
            cmd(commands::id::REQUEST_MESSAGE, [435.0, 9.0, 0.0, 0.0]),
            0.0,
        );
        assert!(matches!(
            out[0].1,
            Out::Ack {
                result: CmdResult::Denied,
                ..
            }
        ));
    }

    #[test]
    fn references_turn_within_what_the_position_loop_can_command() {
        let c = crate::flight::CascadeConfig::default();
        let b = reference_bank_rad(&c).to_degrees();
        // u_max 4.5 m/s^2 -> atan(4.5 / g) = 24.6 deg; 80 % of it.
        assert!(
            (b - 0.8 * (4.5f64 / 9.80665).atan().to_degrees()).abs() < 1e-9,
            "{b}"
        );
        assert!(b < c.limits.max_bank_deg);
        // NAV_LOITER_RAD's default stays flyable with it (the loiter margin is not hit).
        let p = nav_params(&ParamStore::new());
        assert_eq!(
            p.loiter_radius_m(None, p.cruise_speed_mps),
            p.nav_loiter_rad_m
        );
    }
}
