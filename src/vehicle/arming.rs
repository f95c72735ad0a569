//! Arming checks (pure): the vehicle may be armed only when its state is healthy and, like
//! PX4's pre-arm checks, when the frame (origin and home) is valid, the mode allows arming and
//! AUTO.MISSION has a valid mission to fly ([`prearm`]). Disarmed means neutral surfaces and zero
//! throttle (the daemon replaces the cascade's output). The automatic disarms ([`AutoDisarm`]):
//! COM_DISARM_LAND after a landing, COM_DISARM_PRFLT when no takeoff follows the arming.

/// What the arming check looks at, refreshed every control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Health {
    /// Loop-clock time of the last state from the simulator [s] (None before the first).
    pub last_state_s: Option<f64>,
    /// The last state was finite in every field.
    pub state_finite: bool,
    /// The simulator reported a crash (final).
    pub crashed: bool,
}

impl Default for Health {
    fn default() -> Self {
        Self {
            last_state_s: None,
            state_finite: true,
            crashed: false,
        }
    }
}

/// A state older than this is stale for arming [s, the daemon's clock] (PX4's estimator
/// timeouts are of this order).
pub const STATE_STALE_S: f64 = 0.5;

/// Why arming was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ArmRefusal {
    /// No state yet, or none for [`STATE_STALE_S`].
    #[error("Arming denied: no recent state (estimator stale)")]
    StaleState,
    /// A state field is NaN or infinite.
    #[error("Arming denied: state not finite")]
    NonFinite,
    /// The aircraft crashed.
    #[error("Arming denied: vehicle crashed")]
    Crashed,
    /// The local frame's origin or home is not a finite position.
    #[error("Arming denied: home position invalid")]
    HomeInvalid,
    /// AUTO.MISSION without a mission to fly.
    #[error("Arming denied: no valid mission (AUTO.MISSION)")]
    NoMission,
    /// Outside the geofence with a GF_ACTION other than none (PX4's geofence pre-arm check).
    #[error("Arming denied: vehicle outside geofence")]
    OutsideGeofence,
    /// A mode that cannot start from the ground (PX4: "mode prevents arming").
    #[error("Arming denied: {0} prevents arming on the ground")]
    ModePreventsArming(&'static str),
}

/// What the pre-arm checks look at besides [`Health`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreArm {
    /// The origin and home are finite.
    pub frame_valid: bool,
    /// The mode selected.
    pub mode: crate::vehicle::modes::FlightMode,
    /// Items of the stored mission (validated when stored).
    pub mission_items: usize,
    /// The land detector says landed.
    pub landed: bool,
    /// Outside the geofence, and GF_ACTION is not "none".
    pub outside_fence: bool,
}

/// PX4-like pre-arm checks at `now_s` [s], in PX4's order (health first): Ok when the vehicle
/// may be armed.
pub fn prearm(health: &Health, p: &PreArm, now_s: f64) -> Result<(), ArmRefusal> {
    use crate::vehicle::modes::FlightMode;
    health.check_arm(now_s)?;
    if !p.frame_valid {
        return Err(ArmRefusal::HomeInvalid);
    }
    if p.mode == FlightMode::Mission && p.mission_items == 0 {
        return Err(ArmRefusal::NoMission);
    }
    if p.outside_fence {
        return Err(ArmRefusal::OutsideGeofence);
    }
    if p.landed && p.mode == FlightMode::Rtl {
        return Err(ArmRefusal::ModePreventsArming(FlightMode::Rtl.name()));
    }
    Ok(())
}

/// The automatic disarm's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisarmParams {
    /// COM_DISARM_LAND [s] (<= 0: off).
    pub after_landing_s: f64,
    /// COM_DISARM_PRFLT [s] (<= 0: off).
    pub preflight_s: f64,
}

impl Default for DisarmParams {
    /// PX4's defaults: 2 s and 10 s.
    fn default() -> Self {
        Self {
            after_landing_s: 2.0,
            preflight_s: 10.0,
        }
    }
}

/// Why the vehicle disarmed itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AutoDisarmReason {
    /// COM_DISARM_LAND after a landing.
    Landed,
    /// COM_DISARM_PRFLT: armed on the ground and no takeoff followed.
    NoTakeoff,
}

impl AutoDisarmReason {
    /// The STATUSTEXT said (PX4's wording).
    pub fn text(self) -> &'static str {
        match self {
            AutoDisarmReason::Landed => "Disarmed by auto disarm on land",
            AutoDisarmReason::NoTakeoff => "Disarmed by auto preflight disarming",
        }
    }
}

/// The automatic disarm timers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AutoDisarm {
    /// When the vehicle was armed [s] (None: disarmed).
    armed_at_s: Option<f64>,
    /// The vehicle was in the air since the arming.
    flown: bool,
    /// Since when it has been landed after a flight [s].
    landed_since_s: Option<f64>,
}

impl AutoDisarm {
    /// Timers for a vehicle armed (in the air) or not at start.
    pub fn new(armed: bool, now_s: f64) -> Self {
        Self {
            armed_at_s: armed.then_some(now_s),
            ..Self::default()
        }
    }

    /// The vehicle was armed at `now_s` [s].
    pub fn armed(&mut self, now_s: f64) {
        *self = Self::new(true, now_s);
    }

    /// Judges the tick at `now_s` [s]: whether to disarm now, and why.
    pub fn update(
        &mut self,
        now_s: f64,
        armed: bool,
        landed: bool,
        p: &DisarmParams,
    ) -> Option<AutoDisarmReason> {
        if !armed {
            *self = Self::default();
            return None;
        }
        let armed_at = *self.armed_at_s.get_or_insert(now_s);
        if !landed {
            self.flown = true;
            self.landed_since_s = None;
            return None;
        }
        if self.flown {
            let since = *self.landed_since_s.get_or_insert(now_s);
            if p.after_landing_s > 0.0 && now_s - since >= p.after_landing_s {
                return Some(AutoDisarmReason::Landed);
            }
        } else if p.preflight_s > 0.0 && now_s - armed_at >= p.preflight_s {
            return Some(AutoDisarmReason::NoTakeoff);
        }
        None
    }
}

impl Health {
    /// The pre-arm check at `now_s` [s]: Ok when the vehicle may be armed.
    pub fn check_arm(&self, now_s: f64) -> Result<(), ArmRefusal> {
        if self.crashed {
            return Err(ArmRefusal::Crashed);
        }
        match self.last_state_s {
            Some(t) if now_s - t <= STATE_STALE_S => {}
            _ => return Err(ArmRefusal::StaleState),
        }
        if !self.state_finite {
            return Err(ArmRefusal::NonFinite);
        }
        Ok(())
    }

    /// Whether SYS_STATUS may say PREARM_CHECK healthy.
    pub fn armable(&self, now_s: f64) -> bool {
        self.check_arm(now_s).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresh_finite_state_is_armable_and_every_fault_refuses() {
        let ok = Health {
            last_state_s: Some(10.0),
            state_finite: true,
            crashed: false,
        };
        assert_eq!(ok.check_arm(10.2), Ok(()));
        assert_eq!(ok.check_arm(10.6), Err(ArmRefusal::StaleState));
        assert_eq!(
            Health::default().check_arm(0.0),
            Err(ArmRefusal::StaleState)
        );
        let nan = Health {
            state_finite: false,
            ..ok
        };
        assert_eq!(nan.check_arm(10.0), Err(ArmRefusal::NonFinite));
        let crashed = Health {
            crashed: true,
            ..ok
        };
        assert_eq!(crashed.check_arm(10.0), Err(ArmRefusal::Crashed));
    }

    #[test]
    fn prearm_checks_frame_mode_and_mission_after_health() {
        use crate::vehicle::modes::FlightMode;
        let h = Health {
            last_state_s: Some(1.0),
            ..Health::default()
        };
        let ok = PreArm {
            frame_valid: true,
            mode: FlightMode::Loiter,
            mission_items: 0,
            landed: true,
            outside_fence: false,
        };
        assert_eq!(prearm(&h, &ok, 1.0), Ok(()));
        let fenced_out = PreArm {
            outside_fence: true,
            ..ok
        };
        assert_eq!(
            prearm(&h, &fenced_out, 1.0),
            Err(ArmRefusal::OutsideGeofence)
        );
        assert_eq!(prearm(&h, &ok, 5.0), Err(ArmRefusal::StaleState));
        let bad_home = PreArm {
            frame_valid: false,
            ..ok
        };
        assert_eq!(prearm(&h, &bad_home, 1.0), Err(ArmRefusal::HomeInvalid));
        let no_mission = PreArm {
            mode: FlightMode::Mission,
            ..ok
        };
        assert_eq!(prearm(&h, &no_mission, 1.0), Err(ArmRefusal::NoMission));
        let with_mission = PreArm {
            mission_items: 3,
            ..no_mission
        };
        assert_eq!(prearm(&h, &with_mission, 1.0), Ok(()));
        let rtl = PreArm {
            mode: FlightMode::Rtl,
            ..ok
        };
        assert_eq!(
            prearm(&h, &rtl, 1.0),
            Err(ArmRefusal::ModePreventsArming("AUTO.RTL"))
        );
        // In the air (after a forced disarm) RTL may be armed into.
        let rtl_air = PreArm {
            landed: false,
            ..rtl
        };
        assert_eq!(prearm(&h, &rtl_air, 1.0), Ok(()));
    }

    #[test]
    fn preflight_disarm_fires_only_without_a_takeoff() {
        let p = DisarmParams::default();
        let mut d = AutoDisarm::default();
        d.armed(100.0);
        assert_eq!(d.update(100.0, true, true, &p), None);
        assert_eq!(d.update(109.9, true, true, &p), None);
        assert_eq!(
            d.update(110.0, true, true, &p),
            Some(AutoDisarmReason::NoTakeoff)
        );
        // Re-armed, then takes off within the time: never.
        d.armed(200.0);
        assert_eq!(d.update(205.0, true, false, &p), None);
        assert_eq!(d.update(215.0, true, false, &p), None);
        // Off (<= 0): never.
        let off = DisarmParams {
            preflight_s: 0.0,
            ..p
        };
        let mut d = AutoDisarm::new(true, 0.0);
        assert_eq!(d.update(1000.0, true, true, &off), None);
    }

    #[test]
    fn landing_disarm_counts_from_the_landed_verdict_after_a_flight() {
        let p = DisarmParams::default();
        let mut d = AutoDisarm::new(true, 0.0);
        assert_eq!(d.update(1.0, true, false, &p), None); // flying
        assert_eq!(d.update(50.0, true, true, &p), None); // landed
        assert_eq!(d.update(51.9, true, true, &p), None);
        // A bounce (flying again) restarts the count.
        assert_eq!(d.update(51.95, true, false, &p), None);
        assert_eq!(d.update(52.0, true, true, &p), None);
        assert_eq!(d.update(53.99, true, true, &p), None);
        assert_eq!(
            d.update(54.0, true, true, &p),
            Some(AutoDisarmReason::Landed)
        );
        // Disarmed: the timers reset.
        assert_eq!(d.update(55.0, false, true, &p), None);
        assert_eq!(d, AutoDisarm::default());
        // COM_DISARM_LAND off: stays armed.
        let off = DisarmParams {
            after_landing_s: -1.0,
            ..p
        };
        let mut d = AutoDisarm::new(true, 0.0);
        d.update(1.0, true, false, &off);
        assert_eq!(d.update(100.0, true, true, &off), None);
    }
}
