//! Telemetry streams: which message is due when, on the daemon's one clock (pure).
//!
//! Default rates are PX4's `MAVLINK_MODE_NORMAL` (PX4-Autopilot src/modules/mavlink/
//! mavlink_main.cpp, `configure_streams_to_default`), the mode PX4 gives a UDP ground-station
//! link; ATTITUDE_QUATERNION and MISSION_CURRENT are not in that list and get 5 Hz and 1 Hz
//! (PX4's mission manager sends MISSION_CURRENT about once a second). MAV_CMD_SET_MESSAGE_INTERVAL
//! changes a rate (interval -1 = off, 0 = back to the default), GET_MESSAGE_INTERVAL reads it.
//! A stream whose rate is changed restarts its phase at once (so a faster rate applies within
//! one new interval).

use nalgebra::Vector3;

use crate::flight::{ActuatorSetpoint, StateSample};
use crate::guidance::Reference;
use crate::vehicle::modes::FlightMode;

/// A periodic message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stream {
    SysStatus,
    SystemTime,
    ExtendedSysState,
    HomePosition,
    GlobalPositionInt,
    GpsRawInt,
    LocalPositionNed,
    Attitude,
    AttitudeQuaternion,
    VfrHud,
    NavControllerOutput,
    AttitudeTarget,
    PositionTargetGlobalInt,
    ServoOutputRaw,
    MissionCurrent,
    BatteryStatus,
    WindCov,
    Altitude,
    /// The controller's own figures as NAMED_VALUE_FLOAT (several messages per period).
    ControllerFigures,
}

impl Stream {
    /// Every stream.
    pub const ALL: [Stream; 19] = [
        Stream::SysStatus,
        Stream::SystemTime,
        Stream::ExtendedSysState,
        Stream::HomePosition,
        Stream::GlobalPositionInt,
        Stream::GpsRawInt,
        Stream::LocalPositionNed,
        Stream::Attitude,
        Stream::AttitudeQuaternion,
        Stream::VfrHud,
        Stream::NavControllerOutput,
        Stream::AttitudeTarget,
        Stream::PositionTargetGlobalInt,
        Stream::ServoOutputRaw,
        Stream::MissionCurrent,
        Stream::BatteryStatus,
        Stream::WindCov,
        Stream::Altitude,
        Stream::ControllerFigures,
    ];

    /// The MAVLink message id (common.xml).
    pub fn msg_id(self) -> u32 {
        match self {
            Stream::SysStatus => 1,
            Stream::SystemTime => 2,
            Stream::GpsRawInt => 24,
            Stream::Attitude => 30,
            Stream::AttitudeQuaternion => 31,
            Stream::LocalPositionNed => 32,
            Stream::GlobalPositionInt => 33,
            Stream::ServoOutputRaw => 36,
            Stream::MissionCurrent => 42,
            Stream::NavControllerOutput => 62,
            Stream::VfrHud => 74,
            Stream::AttitudeTarget => 83,
            Stream::PositionTargetGlobalInt => 87,
            Stream::Altitude => 141,
            Stream::BatteryStatus => 147,
            Stream::WindCov => 231,
            Stream::HomePosition => 242,
            Stream::ExtendedSysState => 245,
            Stream::ControllerFigures => 251,
        }
    }

    /// The stream of a message id.
    pub fn from_msg_id(id: u32) -> Option<Stream> {
        Stream::ALL.into_iter().find(|s| s.msg_id() == id)
    }

    /// Default rate [Hz] (module doc).
    pub fn default_rate_hz(self) -> f64 {
        match self {
            Stream::SysStatus => 1.0,
            Stream::SystemTime => 1.0,
            Stream::ExtendedSysState => 1.0,
            Stream::HomePosition => 0.5,
            Stream::GlobalPositionInt => 5.0,
            Stream::GpsRawInt => 1.0,
            Stream::LocalPositionNed => 1.0,
            Stream::Attitude => 15.0,
            Stream::AttitudeQuaternion => 5.0,
            Stream::VfrHud => 4.0,
            Stream::NavControllerOutput => 1.0,
            Stream::AttitudeTarget => 2.0,
            Stream::PositionTargetGlobalInt => 1.0,
            Stream::ServoOutputRaw => 1.0,
            Stream::MissionCurrent => 1.0,
            Stream::BatteryStatus => 0.5,
            Stream::WindCov => 0.5,
            Stream::Altitude => 1.0,
            Stream::ControllerFigures => 1.0,
        }
    }
}

/// Shortest interval a stream may be set to [s] (1 kHz; the loop runs at most that fast).
pub const MIN_INTERVAL_S: f64 = 0.001;

/// Why SET_MESSAGE_INTERVAL was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum IntervalError {
    /// Not a message we stream.
    #[error("message {0} is not streamed by this vehicle")]
    NotStreamed(u32),
    /// Neither -1, 0 nor a positive interval.
    #[error("interval {0} us is not valid (-1 off, 0 default, > 0 us)")]
    BadInterval(i64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    /// None = off.
    interval_s: Option<f64>,
    /// Next time it is due [s] (None = at the next poll).
    next_s: Option<f64>,
}

/// The scheduler.
#[derive(Clone, Debug, PartialEq)]
pub struct Streams {
    slots: [Slot; Stream::ALL.len()],
}

impl Default for Streams {
    fn default() -> Self {
        Self {
            slots: Stream::ALL.map(|s| Slot {
                interval_s: Some(1.0 / s.default_rate_hz()),
                next_s: None,
            }),
        }
    }
}

fn index(s: Stream) -> usize {
    Stream::ALL.iter().position(|&x| x == s).expect("listed")
}

impl Streams {
    /// The streams due at `now_s` [s] (each at most once per call, however late the call:
    /// a stalled loop never bursts). A clock that went backwards re-phases every stream.
    pub fn due(&mut self, now_s: f64) -> Vec<Stream> {
        let mut out = Vec::new();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let Some(iv) = slot.interval_s else { continue };
            let due = match slot.next_s {
                None => true,
                Some(n) => now_s >= n || n - now_s > iv,
            };
            if due {
                out.push(Stream::ALL[i]);
                // Keep the phase when on time; restart it after a gap of more than a period.
                let next = slot.next_s.map_or(now_s + iv, |n| n + iv);
                slot.next_s = Some(if next <= now_s || next - now_s > iv {
                    now_s + iv
                } else {
                    next
                });
            }
        }
        out
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: `interval_us` -1 = off, 0 = default, > 0 = that interval
    /// (raised to [`MIN_INTERVAL_S`]).
    pub fn set_interval(&mut self, msg_id: u32, interval_us: i64) -> Result<(), IntervalError> {
        let s = Stream::from_msg_id(msg_id).ok_or(IntervalError::NotStreamed(msg_id))?;
        let slot = &mut self.slots[index(s)];
        slot.interval_s = match interval_us {
            -1 => None,
            0 => Some(1.0 / s.default_rate_hz()),
            us if us > 0 => Some((us as f64 * 1e-6).max(MIN_INTERVAL_S)),
            us => return Err(IntervalError::BadInterval(us)),
        };
        slot.next_s = None;
        Ok(())
    }

    /// MESSAGE_INTERVAL's value for `msg_id`: the interval [us], -1 when off, 0 when not a
    /// stream of ours (MAVLink: "0 = not available").
    pub fn interval_us(&self, msg_id: u32) -> i32 {
        match Stream::from_msg_id(msg_id) {
            None => 0,
            Some(s) => match self.slots[index(s)].interval_s {
                None => -1,
                Some(iv) => (iv * 1e6).round() as i32,
            },
        }
    }
}

/// Everything the streams report at one tick, in project types (the link encodes it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Telemetry {
    /// Loop-clock time [s] (time_boot_ms / time_usec of the messages).
    pub t_s: f64,
    /// The state the tick used.
    pub state: StateSample,
    /// The command sent (after the disarmed override).
    pub cmd: ActuatorSetpoint,
    /// The reference tracked.
    pub reference: Reference,
    /// Commanded bank [rad] and angle of attack [rad] (ATTITUDE_TARGET, NAV_CONTROLLER_OUTPUT).
    pub bank_cmd_rad: f64,
    pub alpha_cmd_rad: f64,
    /// Position-loop hypersurface `s` per NED axis.
    pub s_pos: Vector3<f64>,
    /// |z_1| of the position loop [m] and of the attitude loop [rad].
    pub z1_pos_m: f64,
    pub z1_att_rad: f64,
    /// Filter error rate peak of the position / attitude loop this step and their `eta`.
    pub eps_rate_pos: f64,
    pub eps_rate_att: f64,
    pub eta_pos: f64,
    pub eta_att: f64,
    /// Flight mode and arming.
    pub mode: FlightMode,
    pub armed: bool,
    /// Home, NED [m].
    pub home_ned_m: Vector3<f64>,
    /// Whether the pre-arm checks pass (SYS_STATUS PREARM_CHECK health).
    pub armable: bool,
    /// The state is stale or not finite (SYS_STATUS health bits cleared, MAV_STATE_CRITICAL).
    pub state_bad: bool,
    /// The vehicle is outside its geofence (SYS_STATUS GEOFENCE health cleared).
    pub fence_breached: bool,
    /// Target airspeed [m/s] (NAV_CONTROLLER_OUTPUT.aspd_error).
    pub airspeed_target_mps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(s: &mut Streams, stream: Stream, t0: f64, t1: f64, dt: f64) -> usize {
        let mut n = 0;
        let mut t = t0;
        while t < t1 - 1e-12 {
            n += s.due(t).iter().filter(|&&x| x == stream).count();
            t += dt;
        }
        n
    }

    #[test]
    fn default_rates_over_ten_seconds_at_250_hz() {
        let mut s = Streams::default();
        assert_eq!(count(&mut s, Stream::Attitude, 0.0, 10.0, 0.004), 150);
        let mut s = Streams::default();
        assert_eq!(count(&mut s, Stream::HomePosition, 0.0, 10.0, 0.004), 5);
        let mut s = Streams::default();
        assert_eq!(
            count(&mut s, Stream::GlobalPositionInt, 0.0, 10.0, 0.004),
            50
        );
    }

    #[test]
    fn set_interval_changes_reads_back_and_turns_off() {
        let mut s = Streams::default();
        s.set_interval(33, 20_000).unwrap(); // GLOBAL_POSITION_INT at 50 Hz
        assert_eq!(s.interval_us(33), 20_000);
        assert_eq!(
            count(&mut s, Stream::GlobalPositionInt, 0.0, 1.0, 0.004),
            50
        );
        s.set_interval(33, -1).unwrap();
        assert_eq!(s.interval_us(33), -1);
        assert_eq!(count(&mut s, Stream::GlobalPositionInt, 1.0, 2.0, 0.004), 0);
        s.set_interval(33, 0).unwrap();
        assert_eq!(s.interval_us(33), 200_000);
        assert_eq!(
            s.set_interval(9999, 1000),
            Err(IntervalError::NotStreamed(9999))
        );
        assert_eq!(s.set_interval(33, -5), Err(IntervalError::BadInterval(-5)));
        assert_eq!(s.interval_us(9999), 0);
    }

    #[test]
    fn a_stalled_clock_does_not_burst() {
        let mut s = Streams::default();
        s.due(0.0);
        let n = s
            .due(100.0)
            .iter()
            .filter(|&&x| x == Stream::Attitude)
            .count();
        assert_eq!(n, 1);
        // Backwards (a restarted simulation): re-phased, still once.
        assert_eq!(
            s.due(1.0)
                .iter()
                .filter(|&&x| x == Stream::Attitude)
                .count(),
            1
        );
    }
}
