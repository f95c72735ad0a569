//! The land detector (pure): PX4's fixed-wing detector (`FixedwingLandDetector`), which infers
//! "landed" from the state the vehicle gets, never from the simulator's contact flag: the
//! aircraft counts as landed when its horizontal ground speed is below LNDFW_VEL_XY_MAX, its
//! vertical speed below LNDFW_VEL_Z_MAX (up or down) and its airspeed below LNDFW_AIRSPD_MAX,
//! all of them for LNDFW_TRIG_TIME without a break; it counts as flying again as soon as one of
//! them fails (PX4 leaves the landed state without a delay for fixed-wings). PX4 also low-passes
//! the airspeed and checks a horizontal acceleration bound (LNDFW_XYACC_MAX); ndscd's state is
//! exact and carries no acceleration, so neither is done here.
//!
//! The [`LandedState`] the ground sees (EXTENDED_SYS_STATE.landed_state) adds the navigator's
//! phase to the detector's verdict, as PX4's mavlink stream does with its position setpoint:
//! landed = ON_GROUND; otherwise TAKEOFF while a takeoff is flown, LANDING while a landing is,
//! IN_AIR else.

/// What EXTENDED_SYS_STATE's landed_state says (MAV_LANDED_STATE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandedState {
    /// MAV_LANDED_STATE_ON_GROUND.
    OnGround,
    /// MAV_LANDED_STATE_TAKEOFF: not landed, a takeoff is flown (its ground roll included once
    /// the detector has seen the aircraft move).
    Takeoff,
    /// MAV_LANDED_STATE_IN_AIR.
    InAir,
    /// MAV_LANDED_STATE_LANDING: not landed yet, the landing guidance says it is landing.
    Landing,
}

impl LandedState {
    /// The name the batch CSV writes (MAVLink's, without the prefix).
    pub fn name(self) -> &'static str {
        match self {
            LandedState::OnGround => "ON_GROUND",
            LandedState::Takeoff => "TAKEOFF",
            LandedState::InAir => "IN_AIR",
            LandedState::Landing => "LANDING",
        }
    }
}

/// The phase the navigator flies, as the landed state needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NavPhase {
    /// Anything but a takeoff or a landing.
    Cruise,
    /// A takeoff (runway or climb-out).
    Takeoff,
    /// A landing (approach, flare, roll-out).
    Landing,
}

/// The detector's thresholds (LNDFW_*).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandDetectorParams {
    /// LNDFW_VEL_XY_MAX [m/s].
    pub vel_xy_max_mps: f64,
    /// LNDFW_VEL_Z_MAX [m/s].
    pub vel_z_max_mps: f64,
    /// LNDFW_AIRSPD_MAX [m/s].
    pub airspeed_max_mps: f64,
    /// LNDFW_TRIG_TIME [s].
    pub trigger_time_s: f64,
}

impl Default for LandDetectorParams {
    /// PX4's defaults (parameter reference, group Land Detector): 5 m/s, 1 m/s, 6 m/s, 2 s.
    fn default() -> Self {
        Self {
            vel_xy_max_mps: 5.0,
            vel_z_max_mps: 1.0,
            airspeed_max_mps: 6.0,
            trigger_time_s: 2.0,
        }
    }
}

/// What the detector looks at, one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Horizontal ground speed [m/s].
    pub speed_xy_mps: f64,
    /// Vertical speed, down positive [m/s].
    pub vel_down_mps: f64,
    /// Airspeed [m/s].
    pub airspeed_mps: f64,
}

/// The fixed-wing land detector.
#[derive(Clone, Debug, PartialEq)]
pub struct LandDetector {
    landed: bool,
    /// Since when the landed conditions have held without a break [s] (None: they do not).
    holding_since_s: Option<f64>,
}

impl LandDetector {
    /// A detector starting landed (a ground start) or flying (an air start).
    pub fn new(landed: bool) -> Self {
        Self {
            landed,
            holding_since_s: None,
        }
    }

    /// Landed, as last judged.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// Judges the sample `m` at `now_s` [s]; returns the new verdict when it changed. A
    /// non-finite sample changes nothing.
    pub fn update(&mut self, now_s: f64, m: &Motion, p: &LandDetectorParams) -> Option<bool> {
        if !(m.speed_xy_mps.is_finite() && m.vel_down_mps.is_finite() && m.airspeed_mps.is_finite())
        {
            return None;
        }
        let still = m.speed_xy_mps < p.vel_xy_max_mps
            && m.vel_down_mps.abs() < p.vel_z_max_mps
            && m.airspeed_mps < p.airspeed_max_mps;
        if !still {
            self.holding_since_s = None;
            if self.landed {
                self.landed = false;
                return Some(false);
            }
            return None;
        }
        let since = *self.holding_since_s.get_or_insert(now_s);
        if !self.landed && now_s - since >= p.trigger_time_s {
            self.landed = true;
            return Some(true);
        }
        None
    }
}

/// The landed state of the detector's verdict and the navigator's phase.
pub fn landed_state(landed: bool, phase: NavPhase) -> LandedState {
    match (landed, phase) {
        (true, _) => LandedState::OnGround,
        (false, NavPhase::Takeoff) => LandedState::Takeoff,
        (false, NavPhase::Landing) => LandedState::Landing,
        (false, NavPhase::Cruise) => LandedState::InAir,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(xy: f64, z: f64, air: f64) -> Motion {
        Motion {
            speed_xy_mps: xy,
            vel_down_mps: z,
            airspeed_mps: air,
        }
    }

    #[test]
    fn landed_only_after_the_trigger_time_of_unbroken_stillness() {
        let p = LandDetectorParams::default();
        let mut d = LandDetector::new(false);
        // Rolling out at 4 m/s, airspeed 4 m/s: still by every threshold.
        assert_eq!(d.update(10.0, &m(4.0, 0.0, 4.0), &p), None);
        assert_eq!(d.update(11.9, &m(4.0, 0.0, 4.0), &p), None);
        // A gust above LNDFW_AIRSPD_MAX breaks it: the timer restarts.
        assert_eq!(d.update(11.95, &m(4.0, 0.0, 7.0), &p), None);
        assert_eq!(d.update(12.0, &m(3.0, 0.0, 3.0), &p), None);
        assert_eq!(d.update(13.99, &m(3.0, 0.0, 3.0), &p), None);
        assert_eq!(d.update(14.0, &m(3.0, 0.0, 3.0), &p), Some(true));
        assert!(d.landed());
        assert_eq!(d.update(15.0, &m(0.0, 0.0, 0.0), &p), None);
    }

    #[test]
    fn each_threshold_alone_keeps_it_flying_and_leaving_is_immediate() {
        let p = LandDetectorParams::default();
        for moving in [
            m(5.0, 0.0, 0.0),
            m(0.0, 1.0, 0.0),
            m(0.0, -1.0, 0.0),
            m(0.0, 0.0, 6.0),
        ] {
            let mut d = LandDetector::new(false);
            for k in 0..1000 {
                assert_eq!(d.update(k as f64 * 0.01, &moving, &p), None, "{moving:?}");
            }
            assert!(!d.landed());
        }
        let mut d = LandDetector::new(true);
        assert_eq!(d.update(0.0, &m(0.0, 0.0, 0.0), &p), None);
        assert_eq!(d.update(0.1, &m(5.5, 0.0, 5.0), &p), Some(false));
        assert_eq!(d.update(0.2, &m(f64::NAN, 0.0, 0.0), &p), None);
        assert!(!d.landed());
    }

    #[test]
    fn the_landed_state_adds_the_navigators_phase() {
        use LandedState as L;
        assert_eq!(landed_state(true, NavPhase::Takeoff), L::OnGround);
        assert_eq!(landed_state(true, NavPhase::Landing), L::OnGround);
        assert_eq!(landed_state(false, NavPhase::Takeoff), L::Takeoff);
        assert_eq!(landed_state(false, NavPhase::Landing), L::Landing);
        assert_eq!(landed_state(false, NavPhase::Cruise), L::InAir);
        assert_eq!(L::OnGround.name(), "ON_GROUND");
    }
}
