//! The ground router (pure): every message from the ground links, dispatched to the parameter
//! and mission protocol machines (which borrow the autopilot's stores) or to the autopilot
//! ([`Autopilot::apply`]); every message to them, with its route. It keeps only what faces the
//! protocol: the transfer machines and the link each transfer is on, the stream intervals, the
//! heartbeat timing. The daemon runs it inside the control tick, on the loop's clock (`now_s`,
//! simulated time in lockstep); `src/link` translates MAVLink to [`GroundIn`] and [`Out`] to
//! MAVLink.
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
use super::{targets_us_or_all, Endpoint, Severity, StatusText};
use crate::guidance::mission::MissionEvent;
use crate::vehicle::autopilot::{Autopilot, Event};
use crate::vehicle::commander::{Refusal, VehicleCommand};
use crate::vehicle::modes::FlightMode;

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

fn text(severity: Severity, t: impl Into<String>) -> (Route, Out) {
    (
        Route::All,
        Out::Text(StatusText {
            severity,
            text: t.into(),
        }),
    )
}

/// The router.
#[derive(Clone, Debug)]
pub struct Router {
    param_proto: ParamProtocol,
    param_link: LinkId,
    mission: MissionProtocol,
    mission_link: LinkId,
    /// The telemetry streams.
    pub streams: Streams,
    next_heartbeat_s: Option<f64>,
    /// Loop time of the last ground-station heartbeat [s].
    pub last_gcs_heartbeat_s: Option<f64>,
    /// The MAVLink system id of the vehicle served (1; 1..N in a fleet).
    system_id: u8,
}

impl Default for Router {
    fn default() -> Self {
        Self::new()
    }
}

impl Router {
    /// Idle machines, default stream rates.
    pub fn new() -> Self {
        Self {
            param_proto: ParamProtocol::default(),
            param_link: 0,
            mission: MissionProtocol::new(),
            mission_link: 0,
            streams: Streams::default(),
            next_heartbeat_s: None,
            last_gcs_heartbeat_s: None,
            system_id: super::OURS.system_id,
        }
    }

    /// A router for the fleet's vehicle `system_id`: the messages it takes are addressed to
    /// that system ([`super::targets_us`]).
    pub fn for_system(system_id: u8) -> Self {
        let mut r = Self::new();
        r.system_id = system_id;
        r.param_proto = ParamProtocol::default().with_system_id(system_id);
        r
    }

    /// The MAVLink system id of the vehicle served.
    pub fn system_id(&self) -> u8 {
        self.system_id
    }

    /// The mission protocol machine.
    pub fn mission(&self) -> &MissionProtocol {
        &self.mission
    }

    /// MISSION_CURRENT as it stands.
    pub fn mission_current(&self, ap: &Autopilot) -> mproto::MissionCurrent {
        self.mission.mission_current(ap.mission())
    }

    /// The heartbeat of `ap` as it stands.
    pub fn heartbeat(&self, ap: &Autopilot, now_s: f64) -> HeartbeatInfo {
        let h = ap.health();
        let status = if h.crashed {
            SystemStatus::Emergency
        } else if h.last_state_s.is_none() {
            SystemStatus::Boot
        } else if h.check_arm(now_s).is_err() {
            SystemStatus::Critical
        } else if ap.armed() {
            SystemStatus::Active
        } else {
            SystemStatus::Standby
        };
        HeartbeatInfo {
            mode: ap.mode(),
            armed: ap.armed(),
            status,
        }
    }

    /// What the autopilot observed (texts only), as messages.
    pub fn observed(
        &mut self,
        ap: &mut Autopilot,
        events: Vec<Event>,
        now_s: f64,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        self.report(ap, events, now_s, &mut out, false);
        out
    }

    fn events(
        &mut self,
        ap: &mut Autopilot,
        events: Vec<Event>,
        now_s: f64,
        out: &mut Vec<(Route, Out)>,
    ) {
        self.report(ap, events, now_s, out, true);
    }

    fn report(
        &mut self,
        ap: &mut Autopilot,
        events: Vec<Event>,
        now_s: f64,
        out: &mut Vec<(Route, Out)>,
        sync: bool,
    ) {
        for e in events {
            match e {
                Event::ModeChanged(_) => {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(ap, now_s))));
                    self.next_heartbeat_s = Some(now_s + 1.0);
                    out.push((Route::All, Out::Stream(Stream::MissionCurrent)));
                }
                Event::ArmedChanged(_) => {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(ap, now_s))));
                    self.next_heartbeat_s = Some(now_s + 1.0);
                }
                Event::Text(severity, t) => out.push(text(severity, t)),
                Event::HomeChanged => out.push((Route::All, Out::Stream(Stream::HomePosition))),
                Event::ResetLaws => {}
                Event::Mission(ev) => {
                    let o = match ev {
                        MissionEvent::ItemReached(seq) => self.mission.item_reached(seq),
                        MissionEvent::CurrentChanged(seq) => {
                            self.mission.current_progressed(ap.mission(), seq)
                        }
                        MissionEvent::Complete => {
                            self.mission.set_run_state(
                                MissionState::Complete,
                                mproto::MISSION_MODE_IN_MISSION,
                            );
                            vec![mproto::Outgoing::Current(self.mission_current(ap))]
                        }
                    };
                    out.extend(o.into_iter().map(|m| (Route::All, Out::Mission(m))));
                }
            }
        }
        if sync {
            self.sync_mission_state(ap);
        }
    }

    fn sync_mission_state(&mut self, ap: &Autopilot) {
        let in_mission = ap.mode() == FlightMode::Mission;
        let cur = self.mission_current(ap);
        let state = if in_mission {
            if ap.mission_complete() {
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

    fn apply(
        &mut self,
        ap: &mut Autopilot,
        cmd: VehicleCommand,
        now_s: f64,
        out: &mut Vec<(Route, Out)>,
    ) -> Result<(), Refusal> {
        let events = ap.apply(cmd, now_s)?;
        self.events(ap, events, now_s, out);
        Ok(())
    }

    fn mission_out(
        &mut self,
        ap: &mut Autopilot,
        link: LinkId,
        o: Vec<mproto::Outgoing>,
        now_s: f64,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        for m in o {
            match m {
                mproto::Outgoing::Changed(c) => match c {
                    mproto::MissionChange::Replaced | mproto::MissionChange::Cleared => {
                        let n = ap.mission_replaced(now_s);
                        self.events(ap, n, now_s, &mut out);
                    }
                    mproto::MissionChange::CurrentSet(seq) => ap.mission_current_set(seq),
                    mproto::MissionChange::Fence => ap.fence_changed(),
                    mproto::MissionChange::Rally => {}
                },
                m @ (mproto::Outgoing::Current(_)
                | mproto::Outgoing::ItemReached(_)
                | mproto::Outgoing::StatusText(_)) => out.push((Route::All, Out::Mission(m))),
                m => out.push((Route::Link(link), Out::Mission(m))),
            }
        }
        out
    }

    /// One message from `from` on `link` at `now_s` [s], for the autopilot `ap`.
    pub fn handle(
        &mut self,
        ap: &mut Autopilot,
        link: LinkId,
        from: Endpoint,
        msg: GroundIn,
        now_s: f64,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        match msg {
            GroundIn::Heartbeat => self.last_gcs_heartbeat_s = Some(now_s),
            GroundIn::LinkSilence { wall_s } => {
                let n = ap.ground_link_silence(wall_s, now_s);
                self.events(ap, n, now_s, &mut out);
            }
            GroundIn::Command(c) => {
                if c.for_us(self.system_id) {
                    self.command(ap, link, c, now_s, &mut out);
                }
            }
            GroundIn::SetMode {
                target_system,
                base_mode,
                custom_mode,
            } => {
                // PX4's commander takes a SET_MODE for its own system only.
                if target_system == self.system_id {
                    match commands::decode_set_mode(base_mode, custom_mode) {
                        Ok(m) => {
                            if let Err(e) =
                                self.apply(ap, VehicleCommand::SetMode(m), now_s, &mut out)
                            {
                                out.push(text(Severity::Critical, e.to_string()));
                            }
                        }
                        Err(r) => {
                            if let Some(t) = r.reason {
                                out.push(text(Severity::Critical, t));
                            }
                        }
                    }
                    // QGC judges a SET_MODE by the next heartbeats: one now either way.
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(ap, now_s))));
                }
            }
            GroundIn::Param(ev) => {
                let is_set = matches!(ev, ParamEvent::Set(_));
                if matches!(ev, ParamEvent::RequestList(_)) {
                    self.param_link = link;
                }
                let o = self.param_proto.handle(ap.params_mut(), ev, now_s);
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
            }
            GroundIn::Mission(m) => {
                self.mission_link = link;
                let o = self.mission.handle(&mut ap.plan_stores(), m, from, now_s);
                out.extend(self.mission_out(ap, link, o, now_s));
            }
            GroundIn::PositionTarget {
                target_system,
                target_component,
                pos_ned_m,
            } => {
                if targets_us_or_all(self.system_id, target_system, target_component) {
                    if let Some(p) = pos_ned_m {
                        if let Err(e) =
                            self.apply(ap, VehicleCommand::OffboardPosition(p), now_s, &mut out)
                        {
                            out.push(text(Severity::Warning, e.to_string()));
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
                    || target_system == self.system_id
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
                if targets_us_or_all(self.system_id, target_system, target_component)
                    && opcode != ftp::OP_NAK
                {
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

    fn command(
        &mut self,
        ap: &mut Autopilot,
        link: LinkId,
        c: CommandIn,
        now_s: f64,
        out: &mut Vec<(Route, Out)>,
    ) {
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
        let action = match commands::decode(&c, ap.frame()) {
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
                match ap.apply(v, now_s) {
                    Ok(n) => {
                        out.push(ack(CmdResult::Accepted));
                        self.events(ap, n, now_s, out);
                    }
                    Err(e) => {
                        out.push(ack(if e.temporary() {
                            CmdResult::TemporarilyRejected
                        } else {
                            CmdResult::Denied
                        }));
                        out.push(text(Severity::Critical, e.to_string()));
                    }
                }
                if is_mode {
                    out.push((Route::All, Out::Heartbeat(self.heartbeat(ap, now_s))));
                }
            }
            Action::SetMissionCurrent(seq) => match self.mission.set_current(ap.mission_mut(), seq)
            {
                Ok(o) => {
                    out.push(ack(CmdResult::Accepted));
                    out.extend(self.mission_out(ap, link, o, now_s));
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

    /// The control tick at `now_s` [s], after the autopilot's step that produced `events`:
    /// those, then everything due (heartbeat at 1 Hz, streams, parameter list batches, mission
    /// timeouts).
    pub fn tick(
        &mut self,
        ap: &mut Autopilot,
        now_s: f64,
        events: Vec<Event>,
    ) -> Vec<(Route, Out)> {
        let mut out = Vec::new();
        self.events(ap, events, now_s, &mut out);
        if self
            .next_heartbeat_s
            .is_none_or(|t| now_s >= t || t - now_s > 1.0)
        {
            out.push((Route::All, Out::Heartbeat(self.heartbeat(ap, now_s))));
            self.next_heartbeat_s = Some(now_s + 1.0);
        }
        for s in self.streams.due(now_s) {
            out.push((Route::All, Out::Stream(s)));
        }
        for p in self.param_proto.poll(ap.params(), now_s) {
            out.push(match p {
                ParamOutgoing::Value(v) => (Route::Link(self.param_link), Out::Param(v)),
                ParamOutgoing::Status(s) => (Route::All, Out::Text(s)),
            });
        }
        let o = self.mission.poll(now_s);
        let link = self.mission_link;
        out.extend(self.mission_out(ap, link, o, now_s));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::{Helix, TrajectoryReference};
    use crate::protocol::identity::custom_mode;
    use crate::vehicle::frame::Frame;
    use crate::vehicle::navigator::{nav_params, reference_bank_rad};
    use crate::vehicle::params::{ParamStore, ParamValue};

    const GCS: Endpoint = Endpoint {
        system_id: 255,
        component_id: 190,
    };

    /// The router and the autopilot it serves.
    struct Session {
        router: Router,
        vehicle: Autopilot,
    }

    impl Session {
        fn handle(
            &mut self,
            link: LinkId,
            from: Endpoint,
            msg: GroundIn,
            now_s: f64,
        ) -> Vec<(Route, Out)> {
            self.router
                .handle(&mut self.vehicle, link, from, msg, now_s)
        }
    }

    fn session() -> Session {
        let mut vehicle = Autopilot::new(
            TrajectoryReference::Helix(Helix::paper(100.0)),
            Frame::default(),
            ParamStore::new(),
        );
        vehicle.health_mut().last_state_s = Some(0.0);
        Session {
            router: Router::new(),
            vehicle,
        }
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
        let force = crate::vehicle::commander::FORCE_ARM_DISARM as f32;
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
        s.vehicle
            .params_mut()
            .set("NAV_DLL_ACT", ParamValue::Int32(2))
            .unwrap();
        let timeout = s.vehicle.params().failsafe().datalink_loss_timeout_s;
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
                matches!(out[1].1, Out::AvailableModes { index, count: 6, mode }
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

    /// The navigator's mission progress reaches the ground as MISSION_ITEM_REACHED and
    /// MISSION_CURRENT (the item of each change, ACTIVE in AUTO.MISSION), and the end as
    /// COMPLETE with its text (what MAVSDK waits for).
    #[test]
    fn mission_progress_becomes_reached_current_and_complete() {
        use crate::protocol::mission::tests::wp;
        let mut s = session();
        let count = mproto::Incoming::Count(mproto::MissionCount {
            count: 2,
            mission_type: mproto::MISSION_TYPE_MISSION,
        });
        s.handle(0, GCS, GroundIn::Mission(count), 0.0);
        s.handle(
            0,
            GCS,
            GroundIn::Mission(mproto::Incoming::Item(wp(0, 473_977_420))),
            0.0,
        );
        s.handle(
            0,
            GCS,
            GroundIn::Mission(mproto::Incoming::Item(wp(1, 473_987_420))),
            0.0,
        );
        assert_eq!(s.vehicle.mission().len(), 2);
        s.handle(0, GCS, cmd(commands::id::MISSION_START, [0.0; 4]), 0.0);
        assert_eq!(s.vehicle.mode(), FlightMode::Mission);
        let mission = |out: &[(Route, Out)]| -> Vec<mproto::Outgoing> {
            out.iter()
                .filter_map(|(r, o)| match o {
                    Out::Mission(m) => {
                        assert_eq!(*r, Route::All);
                        Some(m.clone())
                    }
                    _ => None,
                })
                .collect()
        };
        s.vehicle.mission_mut().note_progress(1);
        let out = s.router.tick(
            &mut s.vehicle,
            0.1,
            vec![
                Event::Mission(MissionEvent::CurrentChanged(0)),
                Event::Mission(MissionEvent::ItemReached(0)),
                Event::Mission(MissionEvent::CurrentChanged(1)),
            ],
        );
        let m = mission(&out);
        assert!(
            matches!(m[0], mproto::Outgoing::Current(c) if c.seq == 0),
            "{m:?}"
        );
        assert_eq!(
            m[1],
            mproto::Outgoing::ItemReached(mproto::MissionItemReached { seq: 0 })
        );
        match m[2] {
            mproto::Outgoing::Current(c) => {
                assert_eq!((c.seq, c.mission_state), (1, MissionState::Active as u8))
            }
            ref o => panic!("{o:?}"),
        }
        let out = s.router.tick(
            &mut s.vehicle,
            0.2,
            vec![
                Event::Mission(MissionEvent::ItemReached(1)),
                Event::Text(Severity::Info, "Mission finished, loitering".into()),
                Event::Mission(MissionEvent::Complete),
            ],
        );
        assert!(out
            .iter()
            .any(|(_, o)| matches!(o, Out::Text(t) if t.text == "Mission finished, loitering")));
        let m = mission(&out);
        match m[1] {
            mproto::Outgoing::Current(c) => {
                assert_eq!((c.seq, c.total, c.mission_state), (1, 2, 5))
            }
            ref o => panic!("{o:?}"),
        }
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
