//! The land detector (pure): PX4's fixed-wing detector (`FixedwingLandDetector`,
//! src/modules/land_detector/FixedwingLandDetector.cpp), which infers "landed" from the state
//! the vehicle gets, never from the simulator's contact flag. Like PX4 it low-passes what it
//! looks at before comparing with the thresholds: the horizontal ground speed, the magnitude of
//! the vertical speed and the airspeed, each through a first-order filter whose per-sample
//! weights PX4 fixes for its 50 Hz loop (LandDetector.h: `LAND_DETECTOR_UPDATE_INTERVAL` =
//! 20 ms): it keeps 0.97 of the old horizontal speed, 0.99 of the old vertical speed and 0.95 of
//! the old airspeed per 20 ms, i.e. time constants of 0.66 s, 1.99 s and 0.39 s. Here the same
//! weights are raised to the power (tick period / 20 ms), so the filters have PX4's time
//! constants at any tick rate. The aircraft counts as landed when the filtered horizontal
//! speed is below LNDFW_VEL_XY_MAX, the filtered vertical speed below LNDFW_VEL_Z_MAX and the
//! filtered airspeed below LNDFW_AIRSPD_MAX, all of them for LNDFW_TRIG_TIME without a break;
//! flying again as soon as one of them fails (PX4's `FLYING_TRIGGER_TIME_US` = 0). Disarmed,
//! PX4 judges the conditions met without looking (and leaves its filters as they are): a
//! disarmed aircraft counts as landed after the trigger time whatever the wind does to its
//! airspeed. An armed aircraft whose filtered airspeed is above LNDFW_AIRSPD_MAX counts as
//! flying, in PX4 as here. PX4 starts its filters at zero (it boots on the ground); they start
//! here at the first sample, so an air start does not read as still for the filters' rise.
//! PX4 also bounds the filtered horizontal acceleration (LNDFW_XYACC_MAX) and tightens the
//! speed thresholds by 0.7 without a valid airspeed; the state here carries no acceleration and
//! its airspeed is always valid, so neither is done.
//!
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

/// PX4's land detector period, for which its filter weights are given [s]
/// (LandDetector.h: `LAND_DETECTOR_UPDATE_INTERVAL` = 20 ms).
pub const PX4_PERIOD_S: f64 = 0.02;
/// The share of the old horizontal speed PX4 keeps per period (FixedwingLandDetector.cpp).
pub const KEEP_XY: f64 = 0.97;
/// The share of the old vertical speed magnitude PX4 keeps per period (same file).
pub const KEEP_Z: f64 = 0.99;
/// The share of the old airspeed PX4 keeps per period (same file).
pub const KEEP_AIRSPEED: f64 = 0.95;

/// The filtered values the thresholds are compared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered {
    /// Horizontal ground speed [m/s].
    pub speed_xy_mps: f64,
    /// Magnitude of the vertical speed [m/s].
    pub speed_z_mps: f64,
    /// Airspeed [m/s].
    pub airspeed_mps: f64,
}

/// The fixed-wing land detector.
#[derive(Clone, Debug, PartialEq)]
pub struct LandDetector {
    landed: bool,
    /// Since when the landed conditions have held without a break [s] (None: they do not).
    holding_since_s: Option<f64>,
    /// The filters' state and the time of their last sample [s] (None before the first).
    filtered: Option<(Filtered, f64)>,
}

/// The new value of a first-order filter keeping `keep` of the old value per PX4 period,
/// after `dt_s` [s].
fn low_pass(old: f64, new: f64, keep: f64, dt_s: f64) -> f64 {
    let k = keep.powf(dt_s / PX4_PERIOD_S);
    k * old + (1.0 - k) * new
}

impl LandDetector {
    /// A detector starting landed (a ground start) or flying (an air start).
    pub fn new(landed: bool) -> Self {
        Self {
            landed,
            holding_since_s: None,
            filtered: None,
        }
    }

    /// Landed, as last judged.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// The filtered values (None before the first armed sample).
    pub fn filtered(&self) -> Option<Filtered> {
        self.filtered.map(|(f, _)| f)
    }

    /// Judges the sample `m` at `now_s` [s], `armed` or not; returns the new verdict when it
    /// changed. A non-finite sample changes nothing.
    pub fn update(
        &mut self,
        now_s: f64,
        m: &Motion,
        armed: bool,
        p: &LandDetectorParams,
    ) -> Option<bool> {
        if !(now_s.is_finite()
            && m.speed_xy_mps.is_finite()
            && m.vel_down_mps.is_finite()
            && m.airspeed_mps.is_finite())
        {
            return None;
        }
        let still = if armed {
            let f = self.filter(now_s, m);
            f.speed_xy_mps < p.vel_xy_max_mps
                && f.speed_z_mps < p.vel_z_max_mps
                && f.airspeed_mps < p.airspeed_max_mps
        } else {
            true
        };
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

    /// Feeds the filters the sample `m` at `now_s` [s]; their new values.
    fn filter(&mut self, now_s: f64, m: &Motion) -> Filtered {
        let raw = Filtered {
            speed_xy_mps: m.speed_xy_mps,
            speed_z_mps: m.vel_down_mps.abs(),
            airspeed_mps: m.airspeed_mps,
        };
        let f = match self.filtered {
            None => raw,
            Some((old, last_s)) => {
                let dt_s = (now_s - last_s).max(0.0);
                Filtered {
                    speed_xy_mps: low_pass(old.speed_xy_mps, raw.speed_xy_mps, KEEP_XY, dt_s),
                    speed_z_mps: low_pass(old.speed_z_mps, raw.speed_z_mps, KEEP_Z, dt_s),
                    airspeed_mps: low_pass(old.airspeed_mps, raw.airspeed_mps, KEEP_AIRSPEED, dt_s),
                }
            }
        };
        self.filtered = Some((f, now_s));
        f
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

    /// Turbulence-like noise: a first-order Gauss-Markov process with standard deviation
    /// `sigma` and correlation time `tau_s` [s], driven by a fixed-seed xorshift generator
    /// (the sum of twelve uniforms less six stands for a unit normal draw).
    struct Gust {
        x: f64,
        sigma: f64,
        tau_s: f64,
        seed: u64,
    }

    impl Gust {
        fn new(sigma: f64, tau_s: f64, seed: u64) -> Self {
            Self {
                x: 0.0,
                sigma,
                tau_s,
                seed,
            }
        }
        fn uniform(&mut self) -> f64 {
            self.seed ^= self.seed << 13;
            self.seed ^= self.seed >> 7;
            self.seed ^= self.seed << 17;
            (self.seed >> 11) as f64 / (1u64 << 53) as f64
        }
        fn step(&mut self, dt_s: f64) -> f64 {
            let w: f64 = (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0;
            let a = (-dt_s / self.tau_s).exp();
            self.x = a * self.x + self.sigma * (1.0 - a * a).sqrt() * w;
            self.x
        }
    }

    /// Parks the aircraft for `duration_s` at 100 Hz with the airspeed `mean + gust`, wheel
    /// jitter on the ground and vertical speeds; (samples whose raw airspeed is above
    /// LNDFW_AIRSPD_MAX, samples below it, verdict changes).
    fn park(
        d: &mut LandDetector,
        armed: bool,
        mean_airspeed_mps: f64,
        gust: &mut Gust,
        duration_s: f64,
    ) -> (usize, usize, Vec<(f64, bool)>) {
        let p = LandDetectorParams::default();
        let dt = 0.01;
        let mut jitter_xy = Gust::new(0.3, 0.2, 7);
        let mut jitter_z = Gust::new(0.2, 0.1, 11);
        let (mut above, mut below, mut changes) = (0, 0, Vec::new());
        for k in 0..(duration_s / dt) as usize {
            let t = k as f64 * dt;
            let air = (mean_airspeed_mps + gust.step(dt)).max(0.0);
            if air >= p.airspeed_max_mps {
                above += 1;
            } else {
                below += 1;
            }
            let s = m(jitter_xy.step(dt).abs(), jitter_z.step(dt), air);
            if let Some(v) = d.update(t, &s, armed, &p) {
                changes.push((t, v));
            }
        }
        (above, below, changes)
    }

    #[test]
    fn a_parked_disarmed_aircraft_in_a_gusty_7_mps_wind_stays_on_the_ground() {
        // Steady 7 m/s with gusts of 1.5 m/s (0.5 s correlation): the raw airspeed crosses
        // LNDFW_AIRSPD_MAX both ways many times, which flickered the unfiltered detector.
        let mut d = LandDetector::new(true);
        let mut gust = Gust::new(1.5, 0.5, 1);
        let (above, below, changes) = park(&mut d, false, 7.0, &mut gust, 600.0);
        assert!(above > 1000 && below > 1000, "{above} {below}");
        assert_eq!(changes, vec![]);
        assert!(d.landed());
    }

    #[test]
    fn a_parked_armed_aircraft_in_airspeed_noise_across_the_threshold_stays_on_the_ground() {
        // A 4.5 m/s wind read with 1 m/s of fast noise (0.05 s): the raw airspeed is above
        // 6 m/s in thousands of samples; PX4's 0.39 s airspeed filter keeps it below.
        let mut d = LandDetector::new(true);
        let mut gust = Gust::new(1.0, 0.05, 3);
        let (above, _, changes) = park(&mut d, true, 4.5, &mut gust, 600.0);
        assert!(above > 1000, "{above}");
        assert_eq!(changes, vec![]);
        let f = d.filtered().unwrap_or(Filtered {
            speed_xy_mps: f64::NAN,
            speed_z_mps: f64::NAN,
            airspeed_mps: f64::NAN,
        });
        assert!(f.airspeed_mps < 6.0, "{f:?}");
    }

    #[test]
    fn an_armed_aircraft_in_a_steady_wind_above_the_threshold_reads_as_flying_as_in_px4() {
        let mut d = LandDetector::new(true);
        let mut gust = Gust::new(0.3, 0.5, 5);
        let (_, _, changes) = park(&mut d, true, 7.0, &mut gust, 60.0);
        assert_eq!(changes.len(), 1, "{changes:?}");
        assert!(!changes[0].1);
    }

    #[test]
    fn a_takeoff_roll_reads_as_flying_within_the_trigger_time() {
        // Armed at rest, then accelerating at 2.5 m/s^2 from t = 1 s: the raw ground speed
        // passes LNDFW_VEL_XY_MAX (5 m/s) at t = 3 s; the filtered one later, but within
        // LNDFW_TRIG_TIME.
        let p = LandDetectorParams::default();
        let mut d = LandDetector::new(true);
        let mut detected = None;
        for k in 0..2000 {
            let t = k as f64 * 0.004;
            let v = (2.5 * (t - 1.0)).max(0.0);
            if let Some(v) = d.update(t, &m(v, 0.0, v), true, &p) {
                detected = Some((t, v));
                break;
            }
        }
        let Some((t, verdict)) = detected else {
            panic!("no takeoff detected");
        };
        assert!(!verdict);
        assert!(t > 3.0 && t <= 3.0 + p.trigger_time_s, "{t}");
    }

    #[test]
    fn the_filters_have_px4s_time_constants_at_any_tick_rate() {
        // A step of the airspeed from 0 to 10 m/s: after 1 s PX4 has taken 50 samples
        // keeping 0.95 each, so 10 (1 - 0.95^50) m/s; the same at 100 Hz and 250 Hz.
        let p = LandDetectorParams::default();
        let expect = 10.0 * (1.0 - 0.95f64.powi(50));
        for hz in [100.0, 250.0] {
            let mut d = LandDetector::new(false);
            d.update(0.0, &m(0.0, 0.0, 0.0), true, &p);
            let n = hz as usize;
            for k in 1..=n {
                d.update(k as f64 / hz, &m(0.0, 0.0, 10.0), true, &p);
            }
            let f = d.filtered().map(|f| f.airspeed_mps).unwrap_or(f64::NAN);
            assert!((f - expect).abs() < 1e-9, "{hz}: {f} {expect}");
        }
    }

    #[test]
    fn landed_only_after_the_trigger_time_of_unbroken_stillness() {
        let p = LandDetectorParams::default();
        let mut d = LandDetector::new(false);
        // Rolling out at 4 m/s, airspeed 4 m/s: still by every threshold.
        let mut t = 10.0;
        while t < 11.5 {
            assert_eq!(d.update(t, &m(4.0, 0.0, 4.0), true, &p), None);
            t += 0.01;
        }
        // A gust of 12 m/s for half a second lifts the filtered airspeed above
        // LNDFW_AIRSPD_MAX: the timer restarts once it has decayed below again.
        let mut restart = None;
        while t < 20.0 {
            let air = if t < 12.0 { 12.0 } else { 3.0 };
            if let Some(v) = d.update(t, &m(3.0, 0.0, air), true, &p) {
                assert!(v);
                break;
            }
            let f = d.filtered().map(|f| f.airspeed_mps).unwrap_or(f64::NAN);
            if f >= p.airspeed_max_mps {
                restart = None;
            } else if restart.is_none() {
                restart = Some(t);
            }
            t += 0.01;
        }
        let since = restart.unwrap_or(f64::NAN);
        assert!(since > 12.0, "{since}");
        assert!((t - since - p.trigger_time_s).abs() < 0.011, "{t} {since}");
        assert!(d.landed());
    }

    #[test]
    fn each_threshold_alone_keeps_it_flying_and_disarmed_it_lands() {
        let p = LandDetectorParams::default();
        for moving in [
            m(5.1, 0.0, 0.0),
            m(0.0, 1.1, 0.0),
            m(0.0, -1.1, 0.0),
            m(0.0, 0.0, 6.1),
        ] {
            let mut d = LandDetector::new(false);
            for k in 0..1000 {
                assert_eq!(
                    d.update(k as f64 * 0.01, &moving, true, &p),
                    None,
                    "{moving:?}"
                );
            }
            assert!(!d.landed());
        }
        // Disarmed, PX4 does not look: landed after the trigger time even at 30 m/s.
        let mut d = LandDetector::new(false);
        assert_eq!(d.update(0.0, &m(30.0, 0.0, 30.0), false, &p), None);
        assert_eq!(d.update(1.99, &m(30.0, 0.0, 30.0), false, &p), None);
        assert_eq!(d.update(2.0, &m(30.0, 0.0, 30.0), false, &p), Some(true));
        // Armed again and moving: flying as soon as the filtered speed passes.
        assert_eq!(d.update(2.01, &m(f64::NAN, 0.0, 0.0), true, &p), None);
        assert!(d.landed());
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
