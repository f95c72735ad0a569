//! The flight modes ndscd flies, in PX4's terms (ground stations see a PX4 vehicle). Their
//! wire encoding (PX4's `custom_mode`) is `crate::protocol::identity`.

/// A flight mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FlightMode {
    /// OFFBOARD: external setpoints (SET_POSITION_TARGET_*), or the scenario's built-in
    /// trajectory (the paper's helix) when none has come.
    Offboard,
    /// AUTO.MISSION: the stored mission.
    Mission,
    /// AUTO.LOITER ("Hold"): a circle of NAV_LOITER_RAD.
    Loiter,
    /// AUTO.RTL: home at RTL_RETURN_ALT, then loiter over home.
    Rtl,
    /// AUTO.TAKEOFF (air start): climb out to MIS_TAKEOFF_ALT, then loiter.
    Takeoff,
    /// AUTO.LAND: land on the runway when there is one (the vehicle's own approach), else
    /// straight ahead on the current course.
    Land,
}

impl FlightMode {
    /// Every mode, in the order AVAILABLE_MODES lists them (index 1..).
    pub const ALL: [FlightMode; 6] = [
        FlightMode::Offboard,
        FlightMode::Mission,
        FlightMode::Loiter,
        FlightMode::Rtl,
        FlightMode::Takeoff,
        FlightMode::Land,
    ];

    /// PX4's name (what QGC and pymavlink print).
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Offboard => "OFFBOARD",
            FlightMode::Mission => "AUTO.MISSION",
            FlightMode::Loiter => "AUTO.LOITER",
            FlightMode::Rtl => "AUTO.RTL",
            FlightMode::Takeoff => "AUTO.TAKEOFF",
            FlightMode::Land => "AUTO.LAND",
        }
    }
}

impl std::fmt::Display for FlightMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
