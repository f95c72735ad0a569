//! The commander (pure): the flight mode, arming, and what a ground command asks of the
//! vehicle. Arming is allowed only on a healthy state ([`Health`]); a disarm in the air only
//! when forced, as PX4 does.

use nalgebra::{Vector2, Vector3};

use crate::vehicle::arming::{ArmRefusal, Health};
use crate::vehicle::modes::FlightMode;

/// What a ground command asks of the vehicle (decoded and unit-converted by the protocol).
#[derive(Clone, Debug, PartialEq)]
pub enum VehicleCommand {
    /// Arm (refused when unhealthy).
    Arm,
    /// Disarm. As PX4 does, refused in the air unless forced: MAV_CMD_COMPONENT_ARM_DISARM
    /// param2 = 21196 ([`FORCE_ARM_DISARM`]); on the ground (the land detector says landed)
    /// always accepted. Forced in the air, the aircraft glides on neutral surfaces.
    Disarm {
        /// param2 carried PX4's force value.
        forced: bool,
    },
    /// Switch mode.
    SetMode(FlightMode),
    /// NAV_TAKEOFF: on the ground, the runway takeoff to this altitude above home [m] (None =
    /// MIS_TAKEOFF_ALT), then a loiter; refused in the air.
    Takeoff { alt_above_home_m: Option<f64> },
    /// DO_REPOSITION / NAV_LOITER_UNLIM: loiter around a point (NED [m]; None = here), at an
    /// altitude up [m] (None = the current one), radius [m] (None = NAV_LOITER_RAD).
    LoiterAt {
        center_ne_m: Option<Vector2<f64>>,
        alt_up_m: Option<f64>,
        radius_m: Option<f64>,
    },
    /// MISSION_START: fly the mission from `first` (None = the current item).
    MissionStart { first: Option<u16> },
    /// DO_CHANGE_SPEED [m/s] (None = back to FW_AIRSPD_TRIM).
    ChangeSpeed(Option<f64>),
    /// DO_SET_HOME at a point NED [m] (None = the current position).
    SetHome(Option<Vector3<f64>>),
    /// An offboard position setpoint NED [m] (SET_POSITION_TARGET_*).
    OffboardPosition(Vector3<f64>),
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// The pre-arm checks failed.
    #[error(transparent)]
    Arm(#[from] ArmRefusal),
    /// AUTO.MISSION without a mission.
    #[error("Mission rejected: no mission uploaded")]
    NoMission,
    /// A value out of its range.
    #[error("{0}")]
    Invalid(String),
    /// Disarm in the air without PX4's force value.
    #[error("Disarm refused: in the air (force with param2 = 21196, as PX4)")]
    DisarmInAir,
    /// Not now, in this state (MAV_RESULT_TEMPORARILY_REJECTED): e.g. a takeoff in the air.
    #[error("{0}")]
    NotNow(String),
}

impl Refusal {
    /// Whether the refusal is of the vehicle's present state rather than of the command
    /// (MAV_RESULT_TEMPORARILY_REJECTED instead of MAV_RESULT_DENIED).
    pub fn temporary(&self) -> bool {
        matches!(self, Refusal::NotNow(_))
    }
}

/// PX4's "force" value for MAV_CMD_COMPONENT_ARM_DISARM's param2 (PX4 Commander: a disarm in
/// the air, or an arm that skips checks, needs it).
pub const FORCE_ARM_DISARM: f64 = 21196.0;

/// Mode and arming.
#[derive(Clone, Debug)]
pub struct Commander {
    pub(super) mode: FlightMode,
    pub(super) armed: bool,
    /// Set by an arming, taken by the step that resets the laws.
    engage: bool,
    /// Health, refreshed from every observation.
    pub health: Health,
}

impl Commander {
    /// `up` starts ARMED in OFFBOARD (the aircraft starts in the air).
    pub fn new() -> Self {
        Self {
            mode: FlightMode::Offboard,
            armed: true,
            engage: false,
            health: Health::default(),
        }
    }

    /// On the ground: DISARMED in AUTO.LOITER (PX4's HOLD, the mode PX4 boots into without RC).
    pub fn on_ground() -> Self {
        Self {
            mode: FlightMode::Loiter,
            armed: false,
            ..Self::new()
        }
    }

    /// The mode flown.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// Armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Arms at `now_s` [s] after the health check (already armed: nothing to do; the autopilot
    /// runs the rest of the pre-arm checks first).
    pub fn arm(&mut self, now_s: f64) -> Result<(), Refusal> {
        if !self.armed {
            self.health.check_arm(now_s)?;
            self.armed = true;
            self.engage = true;
        }
        Ok(())
    }

    /// Disarms; in the air only when `forced` (`landed`: on the ground, always).
    pub fn disarm(&mut self, forced: bool, landed: bool) -> Result<(), Refusal> {
        if self.armed && !forced && !landed {
            return Err(Refusal::DisarmInAir);
        }
        self.armed = false;
        Ok(())
    }

    /// True once after an arming: the laws are reset (engage).
    pub fn take_engage(&mut self) -> bool {
        std::mem::take(&mut self.engage)
    }
}

impl Default for Commander {
    fn default() -> Self {
        Self::new()
    }
}
