//! The one declaration of every parameter (the single source): name, type, unit, range, default,
//! description and, for PX4's names, where the meaning was read. The MAVLink table (index =
//! position in [`PARAMS`]), validation, persistence, the flight-config mapping and
//! docs/PARAMETERS.md are all derived from this table.
//!
//! Controller defaults are not repeated here: they are the compiled flight defaults
//! (src/flight/default_controller.toml, the `[controller]` section of configs/ndscd.toml),
//! [`DefaultValue::Flight`].

use super::value::ParamType;

/// What a parameter belongs to (one section of the reference each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// Law choice and mapping of the cascade.
    Controller,
    /// Position loop, gains shared by the laws (eq. 19).
    Position,
    /// Position loop, NDSC-only gains (eqs. 7-8).
    PositionNdsc,
    /// Attitude loop, gains shared by the laws.
    Attitude,
    /// Attitude loop, NDSC-only gains.
    AttitudeNdsc,
    /// Thrust loop.
    Thrust,
    /// Flight envelope.
    Limits,
    /// Missions, loiter, takeoff, RTL, airspeeds.
    Guidance,
    /// Ground-link loss.
    Failsafe,
    /// The runway takeoff.
    Takeoff,
    /// The land detector and the automatic disarms.
    LandDetector,
    /// Read-only description of the simulated vehicle for ground stations.
    Vehicle,
}

impl Group {
    /// Every group, in reference order.
    pub const ALL: [Group; 12] = [
        Group::Controller,
        Group::Position,
        Group::PositionNdsc,
        Group::Attitude,
        Group::AttitudeNdsc,
        Group::Thrust,
        Group::Limits,
        Group::Guidance,
        Group::Failsafe,
        Group::Takeoff,
        Group::LandDetector,
        Group::Vehicle,
    ];

    /// Section title in the reference.
    pub fn title(self) -> &'static str {
        match self {
            Group::Controller => "Controller",
            Group::Position => "Position loop",
            Group::PositionNdsc => "Position loop, NDSC",
            Group::Attitude => "Attitude loop",
            Group::AttitudeNdsc => "Attitude loop, NDSC",
            Group::Thrust => "Thrust loop",
            Group::Limits => "Flight envelope",
            Group::Guidance => "Guidance",
            Group::Failsafe => "Failsafes",
            Group::Takeoff => "Runway takeoff",
            Group::LandDetector => "Land detector and automatic disarm",
            Group::Vehicle => "Vehicle identity (read-only, for ground stations)",
        }
    }
}

/// One parameter's declaration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDecl {
    /// MAVLink name, at most 16 characters, `[A-Z0-9_]`.
    pub name: &'static str,
    /// Section.
    pub group: Group,
    /// INT32 or REAL32.
    pub ty: ParamType,
    /// Unit (`""` for dimensionless / enums).
    pub unit: &'static str,
    /// Smallest accepted value (inclusive).
    pub min: f64,
    /// Largest accepted value (inclusive).
    pub max: f64,
    /// Default (integral for INT32).
    pub default: DefaultValue,
    /// For enums: the accepted values and their meaning. Empty = any value in range.
    pub values: &'static [(i32, &'static str)],
    /// Must be an odd integer (NDSC exponents p, q).
    pub odd: bool,
    /// Refused on set: it describes the simulated vehicle, it is not a setting.
    pub read_only: bool,
    /// What it is and does.
    pub description: &'static str,
    /// Where the name, meaning or default was read (PX4 names), or the field of the
    /// `[controller]` section it maps to.
    pub source: &'static str,
}

/// Where a parameter's default comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DefaultValue {
    /// This number (integral for INT32).
    Fixed(f64),
    /// The compiled flight defaults (src/flight/default_controller.toml, the same text as the
    /// `[controller]` section of configs/ndscd.toml), through the mapping of
    /// [`super::flight`]: the flight cascade owns its tuned gains, the registry does not
    /// repeat them. [`super::store::defaults`] resolves them.
    Flight,
}

use DefaultValue::Fixed;
const FLIGHT: DefaultValue = DefaultValue::Flight;

const fn real(
    name: &'static str,
    group: Group,
    unit: &'static str,
    min: f64,
    max: f64,
    default: DefaultValue,
    description: &'static str,
) -> ParamDecl {
    ParamDecl {
        name,
        group,
        ty: ParamType::Real32,
        unit,
        min,
        max,
        default,
        values: &[],
        odd: false,
        read_only: false,
        description,
        source: "",
    }
}

const fn int(
    name: &'static str,
    group: Group,
    unit: &'static str,
    min: f64,
    max: f64,
    default: DefaultValue,
    description: &'static str,
) -> ParamDecl {
    ParamDecl {
        ty: ParamType::Int32,
        ..real(name, group, unit, min, max, default, description)
    }
}

impl ParamDecl {
    const fn src(self, source: &'static str) -> Self {
        ParamDecl { source, ..self }
    }
    const fn values(self, values: &'static [(i32, &'static str)]) -> Self {
        ParamDecl { values, ..self }
    }
    const fn odd(self) -> Self {
        ParamDecl { odd: true, ..self }
    }
    const fn read_only(self) -> Self {
        ParamDecl {
            read_only: true,
            ..self
        }
    }
}

/// `CTL_LAW` values (index = [`crate::control::LawKind`] order).
pub const LAW_VALUES: &[(i32, &str)] = &[(0, "ndsc"), (1, "dsc"), (2, "bsc")];
/// `CTL_MAPPING` values.
pub const MAPPING_VALUES: &[(i32, &str)] = &[(0, "coordinated"), (1, "paper")];
/// `NDSC_*_SW` values.
pub const SWITCHING_VALUES: &[(i32, &str)] = &[(0, "sign"), (1, "sat"), (2, "tanh")];
/// `*_DERIV` values.
pub const DERIVATIVE_VALUES: &[(i32, &str)] = &[(0, "continuous"), (1, "sample")];
/// `NAV_DLL_ACT` values ndscd implements, with PX4's numbers (commander_params.yaml:
/// 0 Disabled, 1 Hold mode, 2 Return mode, 3 Land mode, 5 Terminate, 6 Disarm). Terminate and
/// Disarm would drop the aircraft: refused.
pub const DLL_ACT_VALUES: &[(i32, &str)] = &[
    (0, "Disabled"),
    (1, "Hold mode (AUTO.LOITER)"),
    (2, "Return mode (AUTO.RTL)"),
    (3, "Land mode (AUTO.LAND)"),
];
/// `COM_OBL_RC_ACT` values ndscd implements, with PX4's numbers (commander_params.yaml:
/// 0 Position mode, 1 Altitude mode, 2 Manual, 3 Return mode, 4 Land mode, 5 Hold mode,
/// 6 Terminate, 7 Disarm).
pub const OBL_ACT_VALUES: &[(i32, &str)] = &[
    (0, "Position mode (held: AUTO.LOITER)"),
    (1, "Altitude mode (held: AUTO.LOITER)"),
    (3, "Return mode (AUTO.RTL)"),
    (4, "Land mode (AUTO.LAND)"),
    (5, "Hold mode (AUTO.LOITER)"),
];
/// `GF_ACTION` values ndscd implements, with PX4's numbers (geofence_params.c: 0 None,
/// 1 Warning, 2 Hold mode, 3 Return mode, 4 Terminate, 5 Land mode).
pub const GF_ACTION_VALUES: &[(i32, &str)] = &[
    (0, "None"),
    (1, "Warning"),
    (2, "Hold mode (AUTO.LOITER)"),
    (3, "Return mode (AUTO.RTL)"),
    (5, "Land mode (AUTO.LAND)"),
];
/// `RTL_TYPE` values, PX4's meaning (rtl_params.c: 0 closest safe point, home or rally point;
/// 1 closest safe point other than home, mission landing or rally point, else home; 2 mission
/// landing using the mission path, else home by the reversed mission, no rally points;
/// 3 closest of home, mission landing and rally points).
pub const RTL_TYPE_VALUES: &[(i32, &str)] = &[
    (0, "Closest of home and the rally points"),
    (
        1,
        "Closest of the mission landing and the rally points, else home",
    ),
    (
        2,
        "Mission landing along the mission path (from the current item), else home straight",
    ),
    (
        3,
        "Closest of home, the mission landing and the rally points",
    ),
];
const PX4_GEOFENCE: &str = "PX4 src/modules/navigator/geofence_params.c";
const FLTMODE_VALUES: &[(i32, &str)] = &[(-1, "Unassigned")];
const RC_IN_MODE_VALUES: &[(i32, &str)] =
    &[(1, "MAVLink only. RC and related checks are disabled")];

const PX4_COMMANDER: &str = "PX4 src/modules/commander/commander_params.yaml";
const PX4_SITL_RCS: &str = "PX4 ROMFS/px4fmu_common/init.d-posix/rcS (SITL values)";
const PX4_RWTO: &str = "PX4 src/modules/fw_pos_control/runway_takeoff/runway_takeoff_params.c";
const PX4_FW_POS: &str = "PX4 src/modules/fw_pos_control/fw_pos_control_params.c";
const PX4_LNDFW: &str =
    "PX4 parameter reference, group Land Detector (src/modules/land_detector/land_detector_params_fw.c)";
const QGC_SENSORS: &str = "QGC src/AutoPilotPlugins/PX4/SensorsComponent.cc";

use Group::*;

/// Every parameter, declared once. The MAVLink index is the position in this table.
pub static PARAMS: &[ParamDecl] = &[
    // ----- Controller -----
    int("CTL_LAW", Controller, "", 0.0, 2.0, FLIGHT,
        "Law flown by both loops: NDSC (eqs. 7-8), DSC (eq. 6) or backstepping (eq. 5).")
        .values(LAW_VALUES).src("controller.law"),
    int("CTL_MAPPING", Controller, "", 0.0, 1.0, FLIGHT,
        "Position-loop output to attitude: coordinated flight (thrust, bank, angle of attack) or the paper's eqs. (20)-(24).")
        .values(MAPPING_VALUES).src("controller.mapping"),
    real("CTL_MAP_RATE_TC", Controller, "s", 0.001, 5.0, FLIGHT,
        "Time constant of the bank / angle-of-attack rate estimate in the coordinated mapping.")
        .src("controller.mapping_rate_tau_s"),
    // ----- Position loop (x_1 = position [m], x_2 = velocity [m/s], u = acceleration [m/s^2]) -----
    real("POS_K1", Position, "1/s", 0.01, 10.0, FLIGHT,
        "k_1 of the position loop (DSC, BSC; eqs. 5-6).").src("controller.position.k[0]"),
    real("POS_K2", Position, "1/s", 0.01, 50.0, FLIGHT,
        "k_2 of the position loop (DSC, BSC; eqs. 5-6).").src("controller.position.k[1]"),
    real("POS_TAU", Position, "s", 0.001, 5.0, FLIGHT,
        "First-order filter time constant tau of the position loop (DSC, NDSC).")
        .src("controller.position.tau_s"),
    int("POS_DERIV", Position, "", 0.0, 1.0, FLIGHT,
        "Filter derivative estimate: continuous (the paper's) or sample-consistent.")
        .values(DERIVATIVE_VALUES).src("controller.position.derivative"),
    real("POS_UMAX_N", Position, "m/s^2", 0.1, 50.0, FLIGHT,
        "Output limit of the position loop, north axis.").src("controller.position.u_max[0]"),
    real("POS_UMAX_E", Position, "m/s^2", 0.1, 50.0, FLIGHT,
        "Output limit of the position loop, east axis.").src("controller.position.u_max[1]"),
    real("POS_UMAX_D", Position, "m/s^2", 0.1, 50.0, FLIGHT,
        "Output limit of the position loop, down axis.").src("controller.position.u_max[2]"),
    real("NDSC_POS_GAMMA", PositionNdsc, "", 0.0001, 100.0, FLIGHT,
        "gamma of eqs. (7)-(8), position loop [units of x_i^(1-p/q) s^(-p/q)].")
        .src("controller.position.gamma"),
    int("NDSC_POS_P", PositionNdsc, "", 1.0, 99.0, FLIGHT,
        "Numerator p of the exponent p/q, position loop: odd, 1 < p/q < 2 with NDSC_POS_Q.")
        .odd().src("controller.position.p"),
    int("NDSC_POS_Q", PositionNdsc, "", 1.0, 99.0, FLIGHT,
        "Denominator q of the exponent p/q, position loop: odd, 1 < p/q < 2 with NDSC_POS_P.")
        .odd().src("controller.position.q"),
    real("NDSC_POS_K", PositionNdsc, "m/s^2", 0.001, 100.0, FLIGHT,
        "Switching gain K of eq. (8), position loop.").src("controller.position.k_sw"),
    real("NDSC_POS_ETA", PositionNdsc, "m/s^2", 0.001, 100.0, FLIGHT,
        "eta, bound on the filter error rate (Assumption 1), added to K in eq. (8), position loop.")
        .src("controller.position.eta"),
    int("NDSC_POS_SW", PositionNdsc, "", 0.0, 2.0, FLIGHT,
        "Switching function sw(s) of eq. (8), position loop.")
        .values(SWITCHING_VALUES).src("controller.position.switching"),
    real("NDSC_POS_PHI", PositionNdsc, "m/s", 0.001, 100.0, FLIGHT,
        "Boundary-layer width phi of sat/tanh, position loop.").src("controller.position.phi"),
    real("NDSC_POS_ILIM", PositionNdsc, "m s", 0.001, 1.0e6, FLIGHT,
        "Anti-windup bound on the NDSC integrals, position loop.")
        .src("controller.position.integral_limit"),
    // ----- Attitude loop (x_1 = attitude error [rad], x_2 = body rate [rad/s], u = angular acceleration [rad/s^2]) -----
    real("ATT_K1", Attitude, "1/s", 0.01, 100.0, FLIGHT,
        "k_1 of the attitude loop (DSC, BSC; eqs. 5-6).").src("controller.attitude.k[0]"),
    real("ATT_K2", Attitude, "1/s", 0.01, 100.0, FLIGHT,
        "k_2 of the attitude loop (DSC, BSC; eqs. 5-6).").src("controller.attitude.k[1]"),
    real("ATT_TAU", Attitude, "s", 0.001, 5.0, FLIGHT,
        "First-order filter time constant tau of the attitude loop (DSC, NDSC).")
        .src("controller.attitude.tau_s"),
    int("ATT_DERIV", Attitude, "", 0.0, 1.0, FLIGHT,
        "Filter derivative estimate: continuous (the paper's) or sample-consistent.")
        .values(DERIVATIVE_VALUES).src("controller.attitude.derivative"),
    real("ATT_UMAX_X", Attitude, "rad/s^2", 0.1, 1000.0, FLIGHT,
        "Output limit of the attitude loop, body x (roll).").src("controller.attitude.u_max[0]"),
    real("ATT_UMAX_Y", Attitude, "rad/s^2", 0.1, 1000.0, FLIGHT,
        "Output limit of the attitude loop, body y (pitch).").src("controller.attitude.u_max[1]"),
    real("ATT_UMAX_Z", Attitude, "rad/s^2", 0.1, 1000.0, FLIGHT,
        "Output limit of the attitude loop, body z (yaw).").src("controller.attitude.u_max[2]"),
    real("NDSC_ATT_GAMMA", AttitudeNdsc, "", 0.0001, 100.0, FLIGHT,
        "gamma of eqs. (7)-(8), attitude loop [units of x_i^(1-p/q) s^(-p/q)].")
        .src("controller.attitude.gamma"),
    int("NDSC_ATT_P", AttitudeNdsc, "", 1.0, 99.0, FLIGHT,
        "Numerator p of the exponent p/q, attitude loop: odd, 1 < p/q < 2 with NDSC_ATT_Q.")
        .odd().src("controller.attitude.p"),
    int("NDSC_ATT_Q", AttitudeNdsc, "", 1.0, 99.0, FLIGHT,
        "Denominator q of the exponent p/q, attitude loop: odd, 1 < p/q < 2 with NDSC_ATT_P.")
        .odd().src("controller.attitude.q"),
    real("NDSC_ATT_K", AttitudeNdsc, "rad/s^2", 0.001, 1000.0, FLIGHT,
        "Switching gain K of eq. (8), attitude loop.").src("controller.attitude.k_sw"),
    real("NDSC_ATT_ETA", AttitudeNdsc, "rad/s^2", 0.001, 1000.0, FLIGHT,
        "eta, bound on the filter error rate (Assumption 1), added to K in eq. (8), attitude loop.")
        .src("controller.attitude.eta"),
    int("NDSC_ATT_SW", AttitudeNdsc, "", 0.0, 2.0, FLIGHT,
        "Switching function sw(s) of eq. (8), attitude loop.")
        .values(SWITCHING_VALUES).src("controller.attitude.switching"),
    real("NDSC_ATT_PHI", AttitudeNdsc, "rad/s", 0.001, 100.0, FLIGHT,
        "Boundary-layer width phi of sat/tanh, attitude loop.").src("controller.attitude.phi"),
    real("NDSC_ATT_ILIM", AttitudeNdsc, "rad s", 0.001, 1.0e6, FLIGHT,
        "Anti-windup bound on the NDSC integrals, attitude loop.")
        .src("controller.attitude.integral_limit"),
    // ----- Thrust loop -----
    real("THR_K_ACC", Thrust, "", 0.0, 10.0, FLIGHT,
        "Proportional gain on the along-track acceleration error (thrust += m k (a_d - a)).")
        .src("controller.thrust.k_accel"),
    real("THR_ACC_TC", Thrust, "s", 0.001, 5.0, FLIGHT,
        "Time constant of the measured along-track acceleration's dirty derivative.")
        .src("controller.thrust.accel_tau_s"),
    // ----- Flight envelope -----
    real("LIM_LOAD_MAX", Limits, "", 1.0, 6.0, FLIGHT,
        "Largest load factor the position loop may ask for.")
        .src("controller.limits.max_load_factor"),
    real("FW_R_LIM", Limits, "deg", 5.0, 75.0, FLIGHT,
        "Maximum roll (bank) angle setpoint. PX4's meaning (\"Maximum roll angle setpoint\"); PX4's range is 35..75 deg, ndscd allows gentler limits.")
        .src("controller.limits.max_bank_deg; PX4 fixed-wing position control params (FW_R_LIM)"),
    real("FW_T_CLMB_MAX", Limits, "m/s", 0.5, 15.0, FLIGHT,
        "Maximum climb rate commanded. PX4's meaning (TECS maximum climb rate; PX4 range 1..15 m/s).")
        .src("controller.limits.max_climb_mps; PX4 fixed-wing TECS params (FW_T_CLMB_MAX)"),
    real("FW_T_SINK_MAX", Limits, "m/s", 0.5, 15.0, FLIGHT,
        "Maximum descent rate commanded. PX4's meaning (\"maximum descent rate that the controller will use\").")
        .src("controller.limits.max_descent_mps; PX4 fixed-wing TECS params (FW_T_SINK_MAX)"),
    real("LIM_STALL_MARG", Limits, "deg", 0.0, 15.0, FLIGHT,
        "Margin kept below the airframe's stall-blending angle alpha_0 for the commanded angle of attack.")
        .src("controller.limits.alpha_stall_margin_deg"),
    real("LIM_ALPHA_MIN", Limits, "deg", -20.0, 0.0, FLIGHT,
        "Most negative angle of attack commanded.").src("controller.limits.min_alpha_deg"),
    // ----- Guidance (PX4 names, ndscd defaults for the Cessna 182 at the helix speed) -----
    real("MIS_TAKEOFF_ALT", Guidance, "m", 10.0, 1000.0, Fixed(100.0),
        "AUTO.TAKEOFF climb-out altitude above home; from the air start ndscd climbs to it, then loiters. Default: the helix's start height h0.")
        .src("PX4 src/modules/navigator/mission_params.c (MIS_TAKEOFF_ALT)"),
    real("RTL_RETURN_ALT", Guidance, "m", 20.0, 1000.0, Fixed(120.0),
        "AUTO.RTL: altitude above home at which the aircraft returns, then loiters over home.")
        .src("PX4 src/modules/navigator/rtl_params.c (RTL_RETURN_ALT)"),
    int("RTL_TYPE", Guidance, "", 0.0, 3.0, Fixed(0.0),
        "AUTO.RTL destination, PX4's values: 0 the closest of home and the rally points; 1 the closest of the mission landing and the rally points (home when there is neither); 2 the mission landing along the mission path, i.e. the mission from its current item (a NAV_TAKEOFF there skipped), and without a mission landing home straight (PX4 flies the mission backwards; rally points are not considered); 3 the closest of home, the mission landing and the rally points. Distances are from the aircraft to home, the nearest rally point and the mission landing's start (the DO_LAND_START's coordinate, else the first positioned item after it). A mission landing is flown from its DO_LAND_START (the mode stays AUTO.RTL). When home is the destination and the scenario has a runway, RTL lands on it with AUTO.LAND's own pattern (PX4 has no runway pattern: it loiters over home); else it loiters over the destination. PX4's default, 0.")
        .values(RTL_TYPE_VALUES).src("PX4 src/modules/navigator/rtl_params.c (RTL_TYPE)"),
    real("NAV_LOITER_RAD", Guidance, "m", 50.0, 5000.0, Fixed(900.0),
        "Loiter radius (AUTO.LOITER, RTL, after takeoff). Must be flyable: at least FW_AIRSPD_TRIM^2 / (g tan FW_R_LIM). Default: 16 deg of bank at 50 m/s, inside the 20 deg the guidance plans turns with so the position loop keeps margin (docs/MISSIONS.md); the guidance never flies a loiter tighter than 1.25 planned turn radii.")
        .src("PX4 src/modules/navigator/navigator_params.c (NAV_LOITER_RAD)"),
    real("NAV_ACC_RAD", Guidance, "m", 1.0, 1000.0, Fixed(50.0),
        "Mission item acceptance radius, used when an item's param2 is not set. A fixed-wing at 50 m/s covers it in 1 s: an item counts as reached when the horizontal distance falls below it, or when the aircraft crosses the line through the waypoint perpendicular to the incoming leg (ArduPlane's rule), so even a 1 m radius is reached.")
        .src("PX4 src/modules/navigator/navigator_params.c (NAV_ACC_RAD)"),
    real("FW_AIRSPD_TRIM", Guidance, "m/s", 10.0, 100.0, Fixed(50.0),
        "Trim (cruise) airspeed of missions, loiter and RTL. Default: the paper's helix speed, 50 m/s.")
        .src("PX4 fixed-wing TECS / performance params (FW_AIRSPD_TRIM)"),
    real("FW_AIRSPD_MIN", Guidance, "m/s", 10.0, 100.0, Fixed(35.0),
        "Minimum airspeed commanded. Default: 1.25 x the Cessna 182's clean stall speed (54 KIAS = 27.8 m/s, POH as quoted in configs/airframes/cessna182.toml).")
        .src("PX4 fixed-wing TECS / performance params (FW_AIRSPD_MIN)"),
    real("FW_AIRSPD_MAX", Guidance, "m/s", 10.0, 100.0, Fixed(67.0),
        "Maximum airspeed commanded. Default: the cruise condition of the airframe's data, U1 = 67.1 m/s (Roskam, configs/airframes/cessna182.toml).")
        .src("PX4 fixed-wing TECS / performance params (FW_AIRSPD_MAX)"),
    // ----- Landing (PX4 names) -----
    real("FW_LND_ANG", Guidance, "deg", 1.0, 15.0, Fixed(5.0),
        "Glide slope of the final approach, aimed at the touchdown point (PX4's default and range).")
        .src("PX4 src/modules/fw_pos_control/fw_path_navigation_params.c (FW_LND_ANG)"),
    real("FW_LND_FLALT", Guidance, "m", 0.5, 30.0, Fixed(6.0),
        "Height above the ground where the flare starts (PX4's meaning). Default: 6 m for the Cessna 182 (PX4's 0.5 m is a small UAV's): at 42 m/s the exponential flare then asks for at most 2.0 m/s^2 of vertical acceleration (docs/MISSIONS.md).")
        .src("PX4 src/modules/fw_pos_control/fw_path_navigation_params.c (FW_LND_FLALT)"),
    real("FW_LND_FL_SINK", Guidance, "m/s", 0.05, 2.0, Fixed(0.4),
        "Sink rate at touchdown the flare's height profile is shaped for (PX4's name; ndscd's default).")
        .src("PX4 src/modules/fw_pos_control/fw_path_navigation_params.c (FW_LND_FL_SINK)"),
    real("FW_LND_AIRSPD", Guidance, "m/s", -1.0, 100.0, Fixed(42.0),
        "Approach airspeed of the landing, flown as an airspeed on the loiter-down and the final; <= 0: FW_AIRSPD_MIN (PX4's meaning; PX4's default is -1). Default: 42 m/s = 82 KIAS, 1.5 x the Cessna 182's clean stall speed (54 KIAS = 27.8 m/s, POH) and 1.23 x the stall speed of the heaviest, least lifting airframe of the landing Monte Carlo (+20 % mass, -20 % lift coefficients: 34.1 m/s), so that airframe touches down at about 10 deg of angle of attack, below the 11 deg pitch at which the tail strikes (docs/RUNWAY.md); at 38 m/s such draws stalled in the loiter-down's bank and struck the tail in the flare (measured, docs/RUNWAY.md).")
        .src("PX4 src/modules/fw_pos_control/fw_path_navigation_params.c (FW_LND_AIRSPD)"),
    real("MIS_LND_ABRT_ALT", Guidance, "m", 5.0, 1000.0, Fixed(30.0),
        "Go-around (MAV_CMD_DO_GO_AROUND, an aborted landing): climb out along the approach course to this height above the ground, then loiter (PX4's meaning and default).")
        .src("PX4 src/modules/navigator/mission_params.c (MIS_LND_ABRT_ALT)"),
    // ----- Failsafes -----
    int("COM_DL_LOSS_T", Failsafe, "s", 5.0, 300.0, Fixed(10.0),
        "Ground-link loss time: after this long without a ground-station heartbeat NAV_DLL_ACT is taken (PX4's type, default and range).")
        .src(PX4_COMMANDER),
    int("NAV_DLL_ACT", Failsafe, "", 0.0, 6.0, Fixed(0.0),
        "Ground-link loss action, PX4's numbering; ndscd implements 0, 1, 2 and 3 (Land: AUTO.LAND, onto the scenario's runway when it has one, else straight ahead; 5 Terminate and 6 Disarm are refused). PX4's default, 0 (disabled).")
        .values(DLL_ACT_VALUES).src(PX4_COMMANDER),
    real("COM_OF_LOSS_T", Failsafe, "s", 0.0, 60.0, Fixed(1.0),
        "Offboard loss time: armed in OFFBOARD and flying a ground setpoint, after this long of vehicle time without a new setpoint COM_OBL_RC_ACT is taken (PX4's type, range and default). The built-in trajectory has no setpoint stream and is never lost.")
        .src(PX4_COMMANDER),
    int("COM_OBL_RC_ACT", Failsafe, "", 0.0, 7.0, Fixed(0.0),
        "Offboard loss action, PX4's numbering. 0 Position and 1 Altitude mode hold course and altitude on a fixed-wing without sticks: ndscd holds (AUTO.LOITER); 3 Return: AUTO.RTL; 4 Land: AUTO.LAND (onto the scenario's runway when it has one, else straight ahead); 5 Hold: AUTO.LOITER. 2 Manual, 6 Terminate, 7 Disarm are refused. PX4's default, 0.")
        .values(OBL_ACT_VALUES).src(PX4_COMMANDER),
    int("GF_ACTION", Failsafe, "", 0.0, 5.0, Fixed(1.0),
        "Geofence breach action, PX4's numbering: 0 none, 1 warning (STATUSTEXT only), 2 Hold (AUTO.LOITER), 3 Return (AUTO.RTL), 5 Land (AUTO.LAND: onto the scenario's runway when it has one, else straight ahead). 4 Terminate is refused (it would drop the aircraft). Checked each tick while armed and a fence or a distance limit exists. PX4's default, 1.")
        .values(GF_ACTION_VALUES).src(PX4_GEOFENCE),
    real("GF_MAX_HOR_DIST", Failsafe, "m", 0.0, 10000.0, Fixed(0.0),
        "Geofence: largest horizontal distance from home before the breach action; 0 = off (PX4's meaning, range and default).")
        .src(PX4_GEOFENCE),
    real("GF_MAX_VER_DIST", Failsafe, "m", 0.0, 10000.0, Fixed(0.0),
        "Geofence: largest height above home before the breach action; 0 = off (PX4's meaning, range and default).")
        .src(PX4_GEOFENCE),
    // ----- Vehicle identity (read-only) -----
    int("SYS_AUTOSTART", Vehicle, "", 0.0, 9_999_999.0, Fixed(1030.0),
        "PX4 airframe id; 1030 is PX4's SITL fixed-wing 'plane' airframe (init.d-posix/airframes/1030_plane). Nonzero so QGC's airframe setup reads as done.")
        .read_only().src("PX4 ROMFS/px4fmu_common/init.d-posix/airframes/1030_plane"),
    int("SYS_AUTOCONFIG", Vehicle, "", 0.0, 0.0, Fixed(0.0),
        "0: keep parameters at start (PX4 meaning); ndscd has no airframe reset.")
        .read_only().src(PX4_SITL_RCS),
    int("COM_FLTMODE1", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 1: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_FLTMODE2", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 2: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_FLTMODE3", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 3: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_FLTMODE4", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 4: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_FLTMODE5", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 5: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_FLTMODE6", Vehicle, "", -1.0, -1.0, Fixed(-1.0),
        "RC mode slot 6: unassigned (no RC).").values(FLTMODE_VALUES).read_only().src(PX4_COMMANDER),
    int("COM_RC_IN_MODE", Vehicle, "", 1.0, 1.0, Fixed(1.0),
        "Manual control source: 1 = MAVLink only, RC and its checks disabled (PX4 SITL's default). QGC skips radio and flight-mode setup only for 1. ndscd accepts no stick input at all.")
        .values(RC_IN_MODE_VALUES).read_only().src("PX4 commander_params.yaml; PX4 init.d-posix/rcS; QGC PX4RadioComponent.cc"),
    int("CAL_GYRO0_ID", Vehicle, "", 1310988.0, 1310988.0, Fixed(1310988.0),
        "Device id of the calibrated gyro: PX4 SITL's simulated IMU (DRV_IMU_DEVTYPE_SIM, bus 1, address 1, bus type SIMULATION).")
        .read_only().src(PX4_SITL_RCS),
    int("CAL_ACC0_ID", Vehicle, "", 1310988.0, 1310988.0, Fixed(1310988.0),
        "Device id of the calibrated accelerometer: PX4 SITL's simulated IMU.")
        .read_only().src(PX4_SITL_RCS),
    int("CAL_MAG0_ID", Vehicle, "", 197388.0, 197388.0, Fixed(197388.0),
        "Device id of the calibrated magnetometer: PX4 SITL's simulated magnetometer. ndscd's heading comes from the simulator's attitude.")
        .read_only().src(PX4_SITL_RCS),
    int("SYS_HAS_MAG", Vehicle, "", 1.0, 1.0, Fixed(1.0),
        "Number of magnetometers (heading is sensed, from the simulated attitude).")
        .read_only().src(QGC_SENSORS),
    int("SYS_HAS_NUM_ASPD", Vehicle, "", 1.0, 1.0, Fixed(1.0),
        "Number of airspeed sensors: 1, the simulator reports airspeed. QGC (PX4 > 1.14) reads it.")
        .read_only().src(QGC_SENSORS),
    int("FW_ARSP_MODE", Vehicle, "", 0.0, 0.0, Fixed(0.0),
        "0: airspeed used by the controller (PX4 <= 1.14 meaning). QGC (PX4 <= 1.14) reads it.")
        .read_only().src(QGC_SENSORS),
    int("CBRK_AIRSPD_CHK", Vehicle, "", 0.0, 0.0, Fixed(0.0),
        "Airspeed check circuit breaker: 0, checks not bypassed (PX4 SITL's default; 162128 would disable).")
        .read_only().src("QGC SensorsComponent.cc; PX4 init.d-posix/rcS"),
    real("SENS_DPRES_OFF", Vehicle, "Pa", 0.001, 0.001, Fixed(0.001),
        "Differential-pressure (airspeed) sensor offset: the value PX4 SITL sets for its calibrated simulated sensor; 0 would mean 'needs calibration' to QGC.")
        .read_only().src(PX4_SITL_RCS),
    int("MAV_SYS_ID", Vehicle, "", 1.0, 1.0, Fixed(1.0),
        "MAVLink system id of ndscd (1, like PX4).")
        .read_only().src("PX4 src/modules/mavlink/mavlink_params.c; crate::protocol::OURS"),
    int("MAV_COMP_ID", Vehicle, "", 1.0, 1.0, Fixed(1.0),
        "MAVLink component id of ndscd (1, MAV_COMP_ID_AUTOPILOT1).")
        .read_only().src("PX4 src/modules/mavlink/mavlink_params.c; crate::protocol::OURS"),
    // ----- Runway takeoff (PX4's names, meanings and defaults unless said) -----
    real("RWTO_RAMP_TIME", Takeoff, "s", 1.0, 15.0, Fixed(2.0),
        "Throttle ramp-up time of the runway takeoff, from 0 to RWTO_MAX_THR (PX4's range and default).")
        .src(PX4_RWTO),
    real("RWTO_MAX_THR", Takeoff, "", 0.0, 1.0, Fixed(1.0),
        "Throttle of the runway takeoff's ground roll and rotation (PX4's default, full throttle).")
        .src(PX4_RWTO),
    real("RWTO_PSP", Takeoff, "deg", -10.0, 20.0, Fixed(0.0),
        "Pitch setpoint of the ground roll, before the rotation airspeed (PX4's default: 0 deg, nose wheel on the runway).")
        .src(PX4_RWTO),
    real("RWTO_ROT_AIRSPD", Takeoff, "m/s", -1.0, 100.0, Fixed(-1.0),
        "Rotation airspeed: the ground roll rotates above it. <= 0: 0.9 x the takeoff airspeed (PX4's rule), 36 m/s with the defaults, 1.29 x the Cessna 182's clean stall speed (the POH's 50 KIAS rotation is flown with 0-20 deg of flap; the model has no flaps, and its clean stall speed, 54 KIAS = 27.8 m/s, is above it; in a strong crosswind the POH accelerates to a speed slightly higher than normal). Capped at the takeoff airspeed.")
        .src(PX4_RWTO),
    real("RWTO_ROT_TIME", Takeoff, "s", 0.1, 10.0, Fixed(1.0),
        "Time over which the rotation ramps the pitch setpoint from RWTO_PSP to FW_TKO_PITCH_MIN (PX4's default).")
        .src(PX4_RWTO),
    real("FW_TKO_AIRSPD", Takeoff, "m/s", -1.0, 100.0, Fixed(40.0),
        "Takeoff airspeed: the climb-out climbs at FW_T_CLMB_MAX at or above it, not at all at or below FW_AIRSPD_MIN, linearly between. <= 0: FW_AIRSPD_MIN (PX4's rule). Default (ours; PX4's is -1): 40 m/s, the best flaps-up rate-of-climb speed of the Cessna 182 (89 MPH, 1975 Owner's Manual, section 2, Take-off); at FW_AIRSPD_MIN a draw 20 % heavier with 20 % less lift climbs 3 % above its stall speed.")
        .src(PX4_FW_POS),
    real("FW_TKO_PITCH_MIN", Takeoff, "deg", 0.0, 30.0, Fixed(10.0),
        "Pitch setpoint the rotation ramps to; held until the aircraft is clear of the runway, then the cascade flies the climb-out (PX4's default, 10 deg).")
        .src(PX4_FW_POS),
    real("FW_CLMBOUT_DIFF", Takeoff, "m", 0.0, 150.0, Fixed(10.0),
        "Climb-out altitude difference: the climb-out ends (and navigation starts) this far below the takeoff altitude (PX4's default, 10 m).")
        .src(PX4_FW_POS),
    // ----- Land detector and automatic disarm (PX4's defaults) -----
    real("LNDFW_VEL_XY_MAX", LandDetector, "m/s", 0.5, 10.0, Fixed(5.0),
        "Largest horizontal ground speed of the landed state (low-passed as PX4 does, time constant 0.66 s).").src(PX4_LNDFW),
    real("LNDFW_VEL_Z_MAX", LandDetector, "m/s", 0.1, 20.0, Fixed(1.0),
        "Largest vertical speed (up or down) of the landed state (low-passed as PX4 does, time constant 1.99 s).").src(PX4_LNDFW),
    real("LNDFW_AIRSPD_MAX", LandDetector, "m/s", 2.0, 30.0, Fixed(6.0),
        "Largest airspeed of the landed state (low-passed as PX4 does, time constant 0.39 s).").src(PX4_LNDFW),
    real("LNDFW_TRIG_TIME", LandDetector, "s", 0.1, 10.0, Fixed(2.0),
        "How long every landed condition must hold before the vehicle counts as landed.")
        .src(PX4_LNDFW),
    real("COM_DISARM_LAND", LandDetector, "s", -1.0, 20.0, Fixed(2.0),
        "Automatic disarm this long after a landing was detected; <= 0: off.")
        .src(PX4_COMMANDER),
    real("COM_DISARM_PRFLT", LandDetector, "s", -1.0, 60.0, Fixed(10.0),
        "Automatic disarm when no takeoff follows the arming within this time; <= 0: off.")
        .src(PX4_COMMANDER),
];

/// The declaration named `name`, if any.
pub fn find(name: &str) -> Option<(usize, &'static ParamDecl)> {
    PARAMS.iter().enumerate().find(|(_, d)| d.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn names_are_unique_short_and_mavlink_safe() {
        let mut seen = HashSet::new();
        for d in PARAMS {
            assert!(seen.insert(d.name), "{} declared twice", d.name);
            assert!(
                !d.name.is_empty() && d.name.len() <= 16,
                "{} too long",
                d.name
            );
            assert!(
                d.name
                    .bytes()
                    .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_'),
                "{}",
                d.name
            );
        }
        assert!(PARAMS.len() < u16::MAX as usize);
    }

    #[test]
    fn declarations_are_consistent() {
        for d in PARAMS {
            assert!(d.min <= d.max, "{}", d.name);
            if d.ty == ParamType::Int32 {
                assert_eq!(d.min.fract(), 0.0, "{}", d.name);
                assert_eq!(d.max.fract(), 0.0, "{}", d.name);
            } else {
                assert!(d.values.is_empty() && !d.odd, "{}", d.name);
            }
            let flight = matches!(d.default, DefaultValue::Flight);
            assert_eq!(flight, d.source.starts_with("controller."), "{}", d.name);
            assert!(
                !d.description.is_empty() && !d.source.is_empty(),
                "{}",
                d.name
            );
        }
    }
}
