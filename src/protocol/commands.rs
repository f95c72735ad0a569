//! COMMAND_LONG / COMMAND_INT / SET_MODE, decoded into what the vehicle or the link must do
//! (pure). Every command gets one COMMAND_ACK from compid 1 at once; anything not listed here is
//! MAV_RESULT_UNSUPPORTED (never silence: QGC and MAVSDK retry and wait on silence).
//!
//! Conventions of the real clients:
//! - unset parameters arrive as NaN (MAVSDK); a NaN position means "here";
//! - DO_SET_MODE: param1 base-mode flags (MAVSDK sets SAFETY_ARMED when armed: accepted and
//!   ignored; CUSTOM_MODE_ENABLED must be set), param2 PX4 main mode, param3 sub mode;
//! - in COMMAND_INT, `x`, `y` are degrees * 1e7 and `z` follows `frame`; in COMMAND_LONG
//!   param5/6 are degrees and param7 is AMSL (PX4's reading of MAV_FRAME_GLOBAL);
//! - the target component may be 0 (pymavlink's default).

use nalgebra::{Vector2, Vector3};
use ndsc_link::mav;

use super::identity::{mode_of, ModeError};
use super::{targets_us, Endpoint};
use crate::vehicle::commander::VehicleCommand;
use crate::vehicle::frame::Frame;
use crate::vehicle::mission::item::{
    FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT,
};
use crate::vehicle::modes::FlightMode;

/// MAV_CMD values, from the dialect (GET_MESSAGE_INTERVAL and REQUEST_AUTOPILOT_CAPABILITIES are
/// superseded by REQUEST_MESSAGE there; the clients still send them).
#[allow(deprecated)]
pub mod id {
    use ndsc_link::mav::MavCmd as C;

    pub const NAV_LOITER_UNLIM: u16 = C::MAV_CMD_NAV_LOITER_UNLIM as u16;
    pub const NAV_RETURN_TO_LAUNCH: u16 = C::MAV_CMD_NAV_RETURN_TO_LAUNCH as u16;
    pub const NAV_TAKEOFF: u16 = C::MAV_CMD_NAV_TAKEOFF as u16;
    pub const NAV_LAND: u16 = C::MAV_CMD_NAV_LAND as u16;
    pub const DO_LAND_START: u16 = C::MAV_CMD_DO_LAND_START as u16;
    pub const DO_GO_AROUND: u16 = C::MAV_CMD_DO_GO_AROUND as u16;
    pub const DO_SET_MODE: u16 = C::MAV_CMD_DO_SET_MODE as u16;
    pub const DO_CHANGE_SPEED: u16 = C::MAV_CMD_DO_CHANGE_SPEED as u16;
    pub const DO_SET_HOME: u16 = C::MAV_CMD_DO_SET_HOME as u16;
    pub const DO_REPOSITION: u16 = C::MAV_CMD_DO_REPOSITION as u16;
    pub const DO_ORBIT: u16 = C::MAV_CMD_DO_ORBIT as u16;
    pub const DO_CHANGE_ALTITUDE: u16 = C::MAV_CMD_DO_CHANGE_ALTITUDE as u16;
    pub const DO_SET_MISSION_CURRENT: u16 = C::MAV_CMD_DO_SET_MISSION_CURRENT as u16;
    pub const MISSION_START: u16 = C::MAV_CMD_MISSION_START as u16;
    pub const COMPONENT_ARM_DISARM: u16 = C::MAV_CMD_COMPONENT_ARM_DISARM as u16;
    pub const GET_MESSAGE_INTERVAL: u16 = C::MAV_CMD_GET_MESSAGE_INTERVAL as u16;
    pub const SET_MESSAGE_INTERVAL: u16 = C::MAV_CMD_SET_MESSAGE_INTERVAL as u16;
    pub const REQUEST_MESSAGE: u16 = C::MAV_CMD_REQUEST_MESSAGE as u16;
    pub const REQUEST_AUTOPILOT_CAPABILITIES: u16 =
        C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES as u16;
    #[allow(deprecated)]
    pub const REQUEST_PROTOCOL_VERSION: u16 = C::MAV_CMD_REQUEST_PROTOCOL_VERSION as u16;
}

/// MAVLink message ids answered on REQUEST_MESSAGE besides the streams.
pub mod msg {
    use mavlink::MessageData;
    use ndsc_link::mav;

    pub const AUTOPILOT_VERSION: u32 = mav::AUTOPILOT_VERSION_DATA::ID;
    pub const HOME_POSITION: u32 = mav::HOME_POSITION_DATA::ID;
    pub const AVAILABLE_MODES: u32 = mav::AVAILABLE_MODES_DATA::ID;
    pub const MESSAGE_INTERVAL: u32 = mav::MESSAGE_INTERVAL_DATA::ID;
}

/// MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.
pub const BASE_MODE_CUSTOM_ENABLED: u8 = mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits();

/// MAV_RESULT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum CmdResult {
    Accepted = mav::MavResult::MAV_RESULT_ACCEPTED as u8,
    TemporarilyRejected = mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED as u8,
    Denied = mav::MavResult::MAV_RESULT_DENIED as u8,
    Unsupported = mav::MavResult::MAV_RESULT_UNSUPPORTED as u8,
    Failed = mav::MavResult::MAV_RESULT_FAILED as u8,
}

/// A command as received (COMMAND_LONG, or COMMAND_INT with `int_frame` set).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandIn {
    pub sender: Endpoint,
    pub target_system: u8,
    pub target_component: u8,
    /// MAV_CMD.
    pub command: u16,
    /// param1..param4.
    pub params: [f32; 4],
    /// param5 (COMMAND_LONG) or `x` as a number (COMMAND_INT).
    pub p5: f64,
    /// param6 or `y`.
    pub p6: f64,
    /// param7 or `z`.
    pub p7: f32,
    /// COMMAND_INT's MAV_FRAME (None = COMMAND_LONG).
    pub int_frame: Option<u8>,
}

/// What a command asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// A change of the vehicle.
    Vehicle(VehicleCommand),
    /// Send message `msg_id` once (REQUEST_MESSAGE; `param2` is its first parameter, e.g. the
    /// AVAILABLE_MODES index).
    RequestMessage { msg_id: u32, param2: f32 },
    /// SET_MESSAGE_INTERVAL.
    SetInterval { msg_id: u32, interval_us: i64 },
    /// GET_MESSAGE_INTERVAL.
    GetInterval { msg_id: u32 },
    /// DO_SET_MISSION_CURRENT.
    SetMissionCurrent(u16),
    /// Accepted, nothing to do (e.g. DO_CHANGE_SPEED with speed -1).
    NoOp,
}

/// A command refused before reaching the vehicle: the ACK result and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Rejected {
    pub result: CmdResult,
    pub reason: Option<String>,
}

impl Rejected {
    fn unsupported() -> Self {
        Self {
            result: CmdResult::Unsupported,
            reason: None,
        }
    }
    fn denied(reason: impl Into<String>) -> Self {
        Self {
            result: CmdResult::Denied,
            reason: Some(reason.into()),
        }
    }
}

impl CommandIn {
    /// Whether the command is for the vehicle `system_id` (PX4's `evaluate_target_ok`: our
    /// system exactly, component ours or 0; REQUEST_AUTOPILOT_CAPABILITIES and
    /// REQUEST_PROTOCOL_VERSION also broadcast, any component).
    pub fn for_us(&self, system_id: u8) -> bool {
        match self.command {
            id::REQUEST_AUTOPILOT_CAPABILITIES | id::REQUEST_PROTOCOL_VERSION => {
                self.target_system == 0 || self.target_system == system_id
            }
            _ => targets_us(system_id, self.target_system, self.target_component),
        }
    }

    /// Latitude, longitude [deg] of params 5/6, None when unset (NaN, or 0/0 in COMMAND_INT).
    fn lat_lon_deg(&self) -> Option<(f64, f64)> {
        let (lat, lon) = match self.int_frame {
            Some(_) => {
                if self.p5 == 0.0 && self.p6 == 0.0 {
                    return None;
                }
                (self.p5 * 1e-7, self.p6 * 1e-7)
            }
            None => (self.p5, self.p6),
        };
        (lat.is_finite() && lon.is_finite()).then_some((lat, lon))
    }

    /// Altitude up in the local frame [m] of param7, None when unset.
    fn alt_up_m(&self, frame: &Frame) -> Option<f64> {
        let z = self.p7 as f64;
        if !z.is_finite() {
            return None;
        }
        Some(match self.int_frame {
            Some(FRAME_GLOBAL_RELATIVE_ALT) | Some(FRAME_GLOBAL_RELATIVE_ALT_INT) => {
                frame.up_of_rel(z)
            }
            _ => frame.up_of_msl(z), // AMSL
        })
    }

    fn point_ne(&self, frame: &Frame) -> Option<Vector2<f64>> {
        self.lat_lon_deg()
            .map(|(lat, lon)| frame.ne_of_deg(lat, lon))
    }
}

fn param_set(x: f32) -> Option<f32> {
    x.is_finite().then_some(x)
}

/// Decodes a command into its action (the local frame converts positions).
pub fn decode(c: &CommandIn, frame: &Frame) -> Result<Action, Rejected> {
    if let Some(f) = c.int_frame {
        let positional = matches!(
            c.command,
            id::NAV_LOITER_UNLIM
                | id::NAV_TAKEOFF
                | id::DO_REPOSITION
                | id::DO_ORBIT
                | id::DO_SET_HOME
        );
        if positional
            && !matches!(
                f,
                FRAME_GLOBAL
                    | FRAME_GLOBAL_INT
                    | FRAME_GLOBAL_RELATIVE_ALT
                    | FRAME_GLOBAL_RELATIVE_ALT_INT
            )
        {
            return Err(Rejected::denied(format!(
                "Command {}: frame {f} unsupported",
                c.command
            )));
        }
    }
    let [p1, p2, p3, _p4] = c.params;
    use VehicleCommand as V;
    Ok(match c.command {
        id::COMPONENT_ARM_DISARM => {
            if p1 == 1.0 {
                Action::Vehicle(V::Arm)
            } else if p1 == 0.0 {
                Action::Vehicle(V::Disarm {
                    forced: p2 == crate::vehicle::commander::FORCE_ARM_DISARM as f32,
                })
            } else {
                return Err(Rejected::denied(format!(
                    "Arm/disarm: param1 {p1} is not 0 or 1"
                )));
            }
        }
        id::DO_SET_MODE => {
            let base = if p1.is_finite() { p1 as u32 } else { 0 };
            if base & BASE_MODE_CUSTOM_ENABLED as u32 == 0 {
                return Err(Rejected::denied(
                    "Set mode: only PX4 custom modes (base mode flag 1)",
                ));
            }
            Action::Vehicle(V::SetMode(px4_mode(p2, p3)?))
        }
        id::NAV_RETURN_TO_LAUNCH => Action::Vehicle(V::SetMode(FlightMode::Rtl)),
        // AUTO.LAND (its own approach to the runway, or straight ahead); a position in the
        // command is not used (PX4's fixed-wing AUTO.LAND does not take one either).
        id::NAV_LAND => Action::Vehicle(V::SetMode(FlightMode::Land)),
        id::DO_LAND_START => Action::Vehicle(V::LandStart),
        // param1: the altitude to climb to [m] (0 or unset: MIS_LND_ABRT_ALT).
        id::DO_GO_AROUND => Action::Vehicle(V::GoAround {
            alt_above_ground_m: param_set(p1).filter(|a| *a != 0.0).map(|a| a as f64),
        }),
        id::NAV_TAKEOFF => Action::Vehicle(V::Takeoff {
            alt_above_home_m: c.alt_up_m(frame).map(|up| up + frame.home_ned_m.z),
        }),
        id::NAV_LOITER_UNLIM => Action::Vehicle(V::LoiterAt {
            center_ne_m: c.point_ne(frame),
            alt_up_m: c.alt_up_m(frame),
            radius_m: param_set(p3).filter(|r| *r != 0.0).map(|r| r.abs() as f64),
        }),
        id::DO_REPOSITION => Action::Vehicle(V::LoiterAt {
            center_ne_m: c.point_ne(frame),
            alt_up_m: c.alt_up_m(frame),
            radius_m: param_set(p3).filter(|r| *r > 0.0).map(|r| r as f64),
        }),
        // PX4's fixed-wing navigator flies DO_ORBIT as a reposition onto the circle: param1 the
        // radius (its sign, the direction, is not taken: the loiter keeps its own, as for
        // NAV_LOITER_UNLIM commands; 0 or unset: NAV_LOITER_RAD), params 2-4 (velocity, yaw
        // behaviour, orbits) not used (orbits for ever), the centre and altitude as
        // DO_REPOSITION's (unset: here).
        id::DO_ORBIT => Action::Vehicle(V::LoiterAt {
            center_ne_m: c.point_ne(frame),
            alt_up_m: c.alt_up_m(frame),
            radius_m: param_set(p1).filter(|r| *r != 0.0).map(|r| r.abs() as f64),
        }),
        // PX4's navigator: a loiter here at the new altitude (its commander enters AUTO.LOITER
        // for it). param1 the altitude, param2 its frame: GLOBAL_RELATIVE_ALT(_INT) above home,
        // anything else above mean sea level.
        id::DO_CHANGE_ALTITUDE => {
            let z = param_set(p1)
                .ok_or_else(|| Rejected::denied("Change altitude: no altitude given"))?
                as f64;
            let relative = matches!(
                p2 as u8,
                FRAME_GLOBAL_RELATIVE_ALT | FRAME_GLOBAL_RELATIVE_ALT_INT
            ) && p2.fract() == 0.0;
            Action::Vehicle(V::LoiterAt {
                center_ne_m: None,
                alt_up_m: Some(if relative {
                    frame.up_of_rel(z)
                } else {
                    frame.up_of_msl(z)
                }),
                radius_m: None,
            })
        }
        id::MISSION_START => Action::Vehicle(V::MissionStart {
            first: param_set(p1).filter(|x| *x >= 0.0).map(|x| x as u16),
        }),
        id::DO_CHANGE_SPEED => {
            // param2: speed [m/s]; -1 (or NaN) = no change, -2 = back to the default.
            if !p2.is_finite() || p2 == -1.0 {
                Action::NoOp
            } else if p2 == -2.0 {
                Action::Vehicle(V::ChangeSpeed(None))
            } else {
                Action::Vehicle(V::ChangeSpeed(Some(p2 as f64)))
            }
        }
        id::DO_SET_HOME => {
            if p1 == 1.0 {
                Action::Vehicle(V::SetHome(None))
            } else {
                let ne = c
                    .point_ne(frame)
                    .ok_or_else(|| Rejected::denied("Set home: no position given"))?;
                let up = c
                    .alt_up_m(frame)
                    .ok_or_else(|| Rejected::denied("Set home: no altitude given"))?;
                Action::Vehicle(V::SetHome(Some(Vector3::new(ne.x, ne.y, -up))))
            }
        }
        id::DO_SET_MISSION_CURRENT => {
            if !(p1.is_finite() && p1 >= 0.0) {
                return Err(Rejected::denied("Set mission current: bad item"));
            }
            Action::SetMissionCurrent(p1 as u16)
        }
        id::REQUEST_MESSAGE => {
            if !(p1.is_finite() && p1 >= 0.0) {
                return Err(Rejected::denied("Request message: bad message id"));
            }
            Action::RequestMessage {
                msg_id: p1 as u32,
                param2: p2,
            }
        }
        id::REQUEST_AUTOPILOT_CAPABILITIES => Action::RequestMessage {
            msg_id: msg::AUTOPILOT_VERSION,
            param2: f32::NAN,
        },
        id::SET_MESSAGE_INTERVAL => {
            if !(p1.is_finite() && p2.is_finite()) {
                return Err(Rejected::denied("Set message interval: bad parameters"));
            }
            Action::SetInterval {
                msg_id: p1 as u32,
                interval_us: p2 as i64,
            }
        }
        id::GET_MESSAGE_INTERVAL => Action::GetInterval {
            msg_id: if p1.is_finite() { p1 as u32 } else { u32::MAX },
        },
        _ => return Err(Rejected::unsupported()),
    })
}

/// The mode of DO_SET_MODE's param2/param3 (floats carrying small integers).
fn px4_mode(main: f32, sub: f32) -> Result<FlightMode, Rejected> {
    let as_u8 = |x: f32| {
        if x.is_finite() && (0.0..=255.0).contains(&x) {
            x as u8
        } else {
            0
        }
    };
    mode_of(as_u8(main), as_u8(sub)).map_err(|e: ModeError| Rejected::denied(e.to_string()))
}

/// SET_MODE (the message): `custom_mode` word, base-mode flags.
pub fn decode_set_mode(base_mode: u8, custom_mode: u32) -> Result<FlightMode, Rejected> {
    if base_mode & BASE_MODE_CUSTOM_ENABLED == 0 {
        return Err(Rejected::denied(
            "Set mode: only PX4 custom modes (base mode flag 1)",
        ));
    }
    super::identity::mode_of_custom(custom_mode).map_err(|e| Rejected::denied(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::geo::GeoOrigin;

    fn cmd(command: u16, params: [f32; 4], p5: f64, p6: f64, p7: f32) -> CommandIn {
        CommandIn {
            sender: Endpoint {
                system_id: 255,
                component_id: 190,
            },
            target_system: 1,
            target_component: 0,
            command,
            params,
            p5,
            p6,
            p7,
            int_frame: None,
        }
    }

    const NAN: f32 = f32::NAN;

    #[test]
    fn mavsdk_set_mode_with_the_armed_flag_is_accepted() {
        // MAVSDK: base mode CUSTOM_MODE_ENABLED | SAFETY_ARMED (129), AUTO (4), MISSION (4).
        let c = cmd(
            id::DO_SET_MODE,
            [129.0, 4.0, 4.0, NAN],
            f64::NAN,
            f64::NAN,
            NAN,
        );
        assert_eq!(
            decode(&c, &Frame::default()),
            Ok(Action::Vehicle(VehicleCommand::SetMode(
                FlightMode::Mission
            )))
        );
        let c = cmd(id::DO_SET_MODE, [1.0, 4.0, 9.0, 0.0], 0.0, 0.0, 0.0); // AUTO.PRECLAND
        assert_eq!(
            decode(&c, &Frame::default()).unwrap_err().result,
            CmdResult::Denied
        );
        assert!(c.for_us(1));
    }

    #[test]
    fn commands_take_their_own_system_and_only_two_take_the_broadcast() {
        // PX4's evaluate_target_ok: the vehicle's system exactly, component ours or 0 ...
        let mut c = cmd(
            id::COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        );
        assert!(c.for_us(1));
        assert!(!c.for_us(2));
        c.target_system = 0;
        assert!(!c.for_us(1));
        c.target_system = 2;
        assert!(c.for_us(2));
        c.target_component = 190;
        assert!(!c.for_us(2));
        // ... but these two to system 0 too, any component.
        for command in [
            id::REQUEST_AUTOPILOT_CAPABILITIES,
            id::REQUEST_PROTOCOL_VERSION,
        ] {
            let mut c = cmd(command, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0);
            c.target_system = 0;
            c.target_component = 190;
            assert!(c.for_us(1) && c.for_us(3));
            c.target_system = 2;
            assert!(!c.for_us(3));
        }
    }

    #[test]
    fn unknown_command_is_unsupported() {
        let c = cmd(31000, [0.0; 4], 0.0, 0.0, 0.0);
        assert_eq!(
            decode(&c, &Frame::default()).unwrap_err(),
            Rejected::unsupported()
        );
    }

    /// The LoiterAt `c` decodes to: (centre, altitude up, radius).
    fn loiter_at(c: &CommandIn, f: &Frame) -> (Option<Vector2<f64>>, Option<f64>, Option<f64>) {
        match decode(c, f) {
            Ok(Action::Vehicle(VehicleCommand::LoiterAt {
                center_ne_m,
                alt_up_m,
                radius_m,
            })) => (center_ne_m, alt_up_m, radius_m),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn reposition_reads_degrees_and_amsl_and_nan_means_here() {
        let o = GeoOrigin::default();
        let (lat, lon, _) = o.to_geodetic(&Vector3::new(300.0, -200.0, 0.0));
        let c = cmd(
            id::DO_REPOSITION,
            [-1.0, 1.0, 400.0, NAN],
            lat,
            lon,
            o.alt_m as f32 + 150.0,
        );
        let Ok(Action::Vehicle(VehicleCommand::LoiterAt {
            center_ne_m: Some(ne),
            alt_up_m: Some(up),
            radius_m: Some(r),
        })) = decode(&c, &Frame::at(o))
        else {
            panic!()
        };
        assert!((ne - Vector2::new(300.0, -200.0)).norm() < 0.01, "{ne}");
        assert!((up - 150.0).abs() < 1e-3 && r == 400.0);
        let here = cmd(id::DO_REPOSITION, [NAN; 4], f64::NAN, f64::NAN, NAN);
        assert_eq!(loiter_at(&here, &Frame::at(o)), (None, None, None));
        // COMMAND_INT, relative altitude.
        let mut ci = cmd(
            id::DO_REPOSITION,
            [NAN; 4],
            (lat * 1e7).round(),
            (lon * 1e7).round(),
            80.0,
        );
        ci.int_frame = Some(FRAME_GLOBAL_RELATIVE_ALT_INT);
        let home = Vector3::new(0.0, 0.0, -10.0);
        let Ok(Action::Vehicle(VehicleCommand::LoiterAt {
            center_ne_m: Some(ne),
            alt_up_m: Some(up),
            ..
        })) = decode(
            &ci,
            &Frame {
                origin: o,
                home_ned_m: home,
            },
        )
        else {
            panic!()
        };
        assert!((ne - Vector2::new(300.0, -200.0)).norm() < 0.02);
        assert_eq!(up, 90.0);
    }

    #[test]
    fn orbit_is_a_loiter_at_its_centre_with_its_radius() {
        let o = GeoOrigin::default();
        let (lat, lon, _) = o.to_geodetic(&Vector3::new(-500.0, 250.0, 0.0));
        let mut ci = cmd(
            id::DO_ORBIT,
            [-350.0, NAN, NAN, NAN],
            (lat * 1e7).round(),
            (lon * 1e7).round(),
            120.0,
        );
        ci.int_frame = Some(FRAME_GLOBAL_RELATIVE_ALT_INT);
        let (Some(ne), up, r) = loiter_at(&ci, &Frame::at(o)) else {
            panic!("no centre")
        };
        assert!((ne - Vector2::new(-500.0, 250.0)).norm() < 0.02, "{ne}");
        assert_eq!((up, r), (Some(120.0), Some(350.0)));
        // No centre, altitude or radius: here, at this altitude, NAV_LOITER_RAD.
        let here = cmd(id::DO_ORBIT, [NAN; 4], f64::NAN, f64::NAN, NAN);
        assert_eq!(loiter_at(&here, &Frame::at(o)), (None, None, None));
        // A local frame is refused, as for the other positional commands.
        ci.int_frame = Some(1); // MAV_FRAME_LOCAL_NED
        assert!(decode(&ci, &Frame::at(o)).is_err());
    }

    #[test]
    fn change_altitude_loiters_here_at_the_altitude_in_its_frame() {
        let o = GeoOrigin::default();
        let f = Frame {
            origin: o,
            home_ned_m: Vector3::new(0.0, 0.0, -10.0),
        };
        let at = |alt: f32, frame: f32| {
            decode(
                &cmd(
                    id::DO_CHANGE_ALTITUDE,
                    [alt, frame, 0.0, 0.0],
                    0.0,
                    0.0,
                    0.0,
                ),
                &f,
            )
        };
        let loiter = |up: f64| {
            Ok(Action::Vehicle(VehicleCommand::LoiterAt {
                center_ne_m: None,
                alt_up_m: Some(up),
                radius_m: None,
            }))
        };
        // Above home (10 m up), and above mean sea level.
        assert_eq!(at(150.0, FRAME_GLOBAL_RELATIVE_ALT as f32), loiter(160.0));
        assert_eq!(
            at(o.alt_m as f32 + 150.0, FRAME_GLOBAL as f32),
            loiter(150.0)
        );
        assert!(at(NAN, FRAME_GLOBAL as f32).is_err());
    }

    #[test]
    fn change_speed_minus_one_or_nan_is_no_change_minus_two_default() {
        let o = GeoOrigin::default();
        for p2 in [-1.0, NAN] {
            let c = cmd(id::DO_CHANGE_SPEED, [0.0, p2, -1.0, 0.0], 0.0, 0.0, 0.0);
            assert_eq!(decode(&c, &Frame::at(o)), Ok(Action::NoOp));
        }
        let c = cmd(id::DO_CHANGE_SPEED, [0.0, -2.0, -1.0, 0.0], 0.0, 0.0, 0.0);
        assert_eq!(
            decode(&c, &Frame::at(o)),
            Ok(Action::Vehicle(VehicleCommand::ChangeSpeed(None)))
        );
        let c = cmd(id::DO_CHANGE_SPEED, [0.0, 45.0, -1.0, 0.0], 0.0, 0.0, 0.0);
        assert_eq!(
            decode(&c, &Frame::at(o)),
            Ok(Action::Vehicle(VehicleCommand::ChangeSpeed(Some(45.0))))
        );
    }

    #[test]
    fn set_mode_message_needs_the_custom_flag() {
        assert_eq!(decode_set_mode(1, 0).unwrap_err().result, CmdResult::Denied);
        assert_eq!(decode_set_mode(1, 0x0304_0000), Ok(FlightMode::Loiter));
        assert_eq!(
            decode_set_mode(0, 0x0304_0000).unwrap_err().result,
            CmdResult::Denied
        );
    }
}
