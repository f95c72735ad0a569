//! The fixed-wing landing's reference (pure): the final approach on the glide slope towards the
//! touchdown point, the flare, the touchdown and the roll-out on the centre line.
//!
//! Geometry. The final is the straight line through the touchdown point `L` along the approach
//! course `c` (unit, north-east): from the previous waypoint or the loiter's exit towards `L`,
//! or the runway's course when the landing is on a runway. `s` is the along-track distance from
//! `L` (negative before it), `e` the cross-track offset (positive right of the course).
//!
//! Height profile `H(s)`: the height of the aircraft's reference point above where it rests on
//! its gear (0 = wheels on the ground), a function of `s` only (a spatial profile: the
//! aircraft's speed does not move it). Three pieces, joined so that `H`, `H'` and `H''` are
//! continuous except at the flare's start (where `H''` steps, see below):
//!
//! 1. level at the final's start height `h_a`, then onto the glide slope `H = -tan(gamma) s`
//!    (gamma = FW_LND_ANG, aimed at `L`) through a blend of length `l_b` centred on the
//!    intercept `s_g = -h_a / tan(gamma)`, in which the slope runs from 0 to `-tan(gamma)` as
//!    the quintic smoothstep `S(u) = 10u^3 - 15u^4 + 6u^5`; so
//!    `H = h_a - tan(gamma) l_b I(u)`, `I(u) = u^6 - 3u^5 + 2.5u^4`, `u = (s - s_g)/l_b + 1/2`.
//!    `l_b = 1.875 tan(gamma) V^2 / a_v` keeps the vertical acceleration `H'' V^2` within
//!    `a_v` (1.875 = max S');
//! 2. from the flare height `h_f` (FW_LND_FLALT), at `s_f = -h_f / tan(gamma)`, the flare:
//!    `H(s) = (h_f + h_c) exp(-(s - s_f) / l) - h_c` with `l = (h_f + h_c) / tan(gamma)` (the
//!    slope is the glide slope's at `s_f`) and the offset `h_c = r h_f / (1 - r)`,
//!    `r = w_td / (V tan(gamma))`, chosen so that the slope where `H` reaches 0 is
//!    `H'(s_td) = -h_c / l = -w_td / V`: at the touchdown speed `V` the sink rate is
//!    `w_td` = FW_LND_FL_SINK. Touchdown at `s_td = s_f + l ln((h_f + h_c) / h_c)`, past `L`
//!    (PX4 too aims the glide slope at the land point and flares beyond it). `H''` steps from
//!    0 to `tan(gamma)^2 / (h_f + h_c)` at `s_f` (1.6 m/s^2 of vertical acceleration at the
//!    defaults: 5 deg, 6 m, 0.4 m/s, 42 m/s): a step in the position loop's feed-forward, not in `p_d` or `p_d'`;
//! 3. past `s_td` the exponential goes on below the ground towards `-h_c`: the position loop
//!    tracks with a lag, and a profile flattening out at 0 would let the aircraft float
//!    (measured: 600 m long); aimed below the ground, the aircraft meets it still sinking at
//!    about `w_td`. On the ground (the roll-out) the reference height is `min(H, 0)` with no
//!    vertical motion: pinned at (or just below) the ground, holding the wheels on it.
//!
//! The reference in time. On the final, a virtual leader ([`super::path::Leader`]) flies the
//! line at the approach speed (FW_LND_AIRSPD); its along-track position `s(t)` gives the
//! height: `h = H(s)`, `h' = H' s'`, `h'' = H'' s'^2 + H' s''`,
//! `h''' = H''' s'^3 + 3 H'' s' s'' + H' s'''`. From the flare on, the reference's along-track
//! position is the aircraft's own (`s'` its along-track speed, `s'' = 0`) on the centre line,
//! and its height `H(s)` there: the reference no longer asks for a speed, so the throttle can be
//! cut without the position loop chasing a leader ahead ([`LandingStatus::throttle_cut`]: the
//! pilot replaces the cascade's throttle by 0 from the flare on; the thrust loop holds no
//! integral, so nothing winds up). Touchdown is the aircraft's height within
//! [`TOUCHDOWN_HEIGHT_M`] of resting on its gear; then the roll-out: on the centre line at
//! ground height until the ground speed is below [`STOPPED_MPS`].

use nalgebra::{Vector2, Vector3};

use super::path::{AirData, Leader, LeaderLimits, OrbitProgress, PathTarget, PosVel};
use super::Reference;

/// The aircraft has touched down when its height above resting on the gear is below this [m]
/// (or below [`GROUNDED_HEIGHT_M`] and no longer sinking: the gear holds it).
pub const TOUCHDOWN_HEIGHT_M: f64 = 0.1;
/// See [`TOUCHDOWN_HEIGHT_M`] [m].
pub const GROUNDED_HEIGHT_M: f64 = 1.0;
/// "No longer sinking": a sink rate below this [m/s].
pub const GROUNDED_SINK_MPS: f64 = 0.05;
/// The roll-out is over below this ground speed [m/s].
pub const STOPPED_MPS: f64 = 0.5;
/// On the loiter-down before a landing and on the final the leader stays within this far of
/// the aircraft along track [m] ([`Leader::hold_along`]): the approach flies an airspeed, and
/// an aircraft that overran its leader (it cannot shed speed while it descends at idle) is not
/// asked to fly slower than the approach speed to fall back (measured before: a draw 117 m
/// ahead of its leader slowed to 35 m/s in the loiter's bank and stalled).
pub const APPROACH_ALONG_HOLD_M: f64 = 20.0;
/// ... and its speed within this of the aircraft's ground speed [m/s] (the speed error the
/// position loop sees: enough to accelerate out of an underspeed, too little to saturate it).
pub const APPROACH_SPEED_HOLD_MPS: f64 = 5.0;
/// The flare starts at most this many times FW_LND_FLALT up when the aircraft sinks faster
/// than the glide slope ([`Landing`]'s flare height) [-]. Our choice, measured on the landing
/// Monte Carlo (NDSC, light turbulence): 1.3 took the worst mean sink over the last metre from
/// 3.24 to 2.70 m/s with all 200 draws still landed (moderate: 174 against 175, the same within
/// a draw); 3 lost a draw whose flare began during a gust's sink well above the runway.
pub const FLARE_RAISE_MAX: f64 = 1.3;
/// Largest `r = w_td / (V tan(gamma))` of the flare (a glide slope already gentler than the
/// touchdown sink needs almost no flare) [-].
const FLARE_R_MAX: f64 = 0.9;

/// The landing's settings (PX4's FW_LND_* parameters and the vehicle's geometry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandingParams {
    /// FW_LND_ANG: glide slope [rad] (> 0).
    pub glide_slope_rad: f64,
    /// FW_LND_FLALT: height above the ground where the flare starts [m] (> 0).
    pub flare_alt_m: f64,
    /// FW_LND_FL_SINK: sink rate at touchdown [m/s] (> 0).
    pub flare_sink_mps: f64,
    /// FW_LND_AIRSPD: approach speed [m/s] (PX4: <= 0 means FW_AIRSPD_MIN; resolved by the
    /// caller).
    pub approach_speed_mps: f64,
    /// MIS_LND_ABRT_ALT: the go-around climbs to this height above the ground [m].
    pub abort_alt_m: f64,
    /// Height of the aircraft's reference point above the ground when it rests on its gear [m].
    pub gear_height_m: f64,
}

impl Default for LandingParams {
    /// PX4's FW_LND_ANG (5 deg) and MIS_LND_ABRT_ALT (30 m); ndscd's FW_LND_FLALT (6 m),
    /// FW_LND_FL_SINK (0.4 m/s) and FW_LND_AIRSPD (42 m/s) for the Cessna 182 (the parameter
    /// registry's defaults, src/vehicle/params/decl.rs).
    fn default() -> Self {
        Self {
            glide_slope_rad: 5f64.to_radians(),
            flare_alt_m: 6.0,
            flare_sink_mps: 0.4,
            approach_speed_mps: 42.0,
            abort_alt_m: 30.0,
            gear_height_m: 0.0,
        }
    }
}

/// The glide slope and flare height profile `H(s)` (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlideProfile {
    h_a: f64,
    tan_g: f64,
    s_g: f64,
    l_b: f64,
    h_f: f64,
    s_f: f64,
    h_c: f64,
    l: f64,
    s_td: f64,
}

impl GlideProfile {
    /// The profile for a final starting at height `h_a_m` [m] above the ground `d_m` [m] before
    /// the touchdown point, flown at `v_mps` [m/s] with vertical acceleration within `a_v_mps2`.
    /// A final too short for FW_LND_ANG from its height (the intercept in its first fifth) is
    /// flown steeper: the slope whose intercept is a fifth of the way down the final.
    pub fn new(h_a_m: f64, d_m: f64, v_mps: f64, a_v_mps2: f64, p: &LandingParams) -> Self {
        let h_a = h_a_m.max(0.0);
        let h_f = p.flare_alt_m.min(h_a / 2.0).max(0.1);
        let mut tan_g = p.glide_slope_rad.tan().max(1e-3);
        if h_a / tan_g > 0.8 * d_m {
            tan_g = h_a / (0.8 * d_m).max(1.0);
        }
        let s_g = -h_a / tan_g;
        let s_f = -h_f / tan_g;
        let l_b = (1.875 * tan_g * v_mps * v_mps / a_v_mps2.max(0.1))
            .min(2.0 * (s_f - s_g).max(0.0))
            .min(2.0 * (d_m + s_g).max(0.0))
            .max(1e-3);
        let r = (p.flare_sink_mps / (v_mps.max(1.0) * tan_g)).clamp(1e-3, FLARE_R_MAX);
        let h_c = r * h_f / (1.0 - r);
        let l = (h_f + h_c) / tan_g;
        let s_td = s_f + l * ((h_f + h_c) / h_c).ln();
        Self {
            h_a,
            tan_g,
            s_g,
            l_b,
            h_f,
            s_f,
            h_c,
            l,
            s_td,
        }
    }

    /// `H`, `H'`, `H''`, `H'''` at `s` [m, -, 1/m, 1/m^2].
    pub fn at(&self, s: f64) -> [f64; 4] {
        let tg = self.tan_g;
        if s >= self.s_f {
            let k = (self.h_f + self.h_c) * (-(s - self.s_f) / self.l).exp();
            let l = self.l;
            return [k - self.h_c, -k / l, k / (l * l), -k / (l * l * l)];
        }
        let u = (s - self.s_g) / self.l_b + 0.5;
        if u <= 0.0 {
            return [self.h_a, 0.0, 0.0, 0.0];
        }
        if u >= 1.0 {
            return [-tg * s, -tg, 0.0, 0.0];
        }
        let lb = self.l_b;
        let i = u.powi(6) - 3.0 * u.powi(5) + 2.5 * u.powi(4);
        let sm = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
        let ds = 30.0 * u * u - 60.0 * u.powi(3) + 30.0 * u.powi(4);
        let dds = 60.0 * u - 180.0 * u * u + 120.0 * u.powi(3);
        [
            self.h_a - tg * lb * i,
            -tg * sm,
            -tg * ds / lb,
            -tg * dds / (lb * lb),
        ]
    }

    /// Where the flare starts [m] (along-track from the touchdown point).
    pub fn flare_start_s(&self) -> f64 {
        self.s_f
    }

    /// Where the profile reaches the ground [m] (along-track from the touchdown point, > 0).
    pub fn touchdown_s(&self) -> f64 {
        self.s_td
    }

    /// The slope flown (tan of the glide slope, steeper on a short final) [-].
    pub fn tan_glide(&self) -> f64 {
        self.tan_g
    }

    /// The flare's start height above resting on the gear [m].
    pub fn flare_height_m(&self) -> f64 {
        self.h_f
    }

    /// Where the glide slope's blend starts [m] (along-track from the touchdown point).
    pub fn glide_start_s(&self) -> f64 {
        self.s_g - self.l_b / 2.0
    }
}

/// The flare as it is flown: the exponential of the profile's flare, started from where the
/// aircraft is when the flare begins (its height `h_0` above resting on its gear at along-track
/// `s_0`, its sink rate `w_0` and along-track speed `V`), so that the reference begins on the
/// aircraft, with its sink, and the position loop starts the flare with no error to take out:
///
/// ```text
/// H(s) = (h_0 + h_c) exp(-(s - s_0) / l) - h_c,  l = (h_0 + h_c) V / w_0,  h_c = r h_0 / (1 - r),
/// r = w_td / w_0
/// ```
///
/// (`H'(s_0) = -w_0 / V`; where `H` reaches 0 its slope is `-w_td / V`, the touchdown sink
/// FW_LND_FL_SINK at the speed `V`). It replaces the planned flare because the aircraft is
/// rarely exactly on the profile when it gets there: measured on the landing Monte Carlo, heavy
/// or low-lift draws flew the glide slope 1.5 to 2.5 m below it, so the planned flare began at
/// 4-5 m of real height with a 2 m error on top of the flare's own demand, the position loop
/// saturated and they touched down at 3.3-3.6 m/s. PX4 too starts its flare from the measured
/// height and sink rate (the height-rate setpoint ramps from the sink at the flare's start to
/// FW_LND_FL_SINK).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlareCurve {
    s_0: f64,
    h_0c: f64,
    h_c: f64,
    l: f64,
}

impl FlareCurve {
    /// The flare from height `h_0_m` [m] at along-track `s_0_m` [m], sinking at `w_0_mps`
    /// [m/s] (down positive) while moving along track at `v_mps` [m/s], to touch down at
    /// `w_td_mps` [m/s].
    pub fn from_state(s_0_m: f64, h_0_m: f64, w_0_mps: f64, v_mps: f64, w_td_mps: f64) -> Self {
        let h_0 = h_0_m.max(0.05);
        let w_0 = w_0_mps.max(w_td_mps / FLARE_R_MAX).max(0.05);
        let r = (w_td_mps / w_0).clamp(1e-3, FLARE_R_MAX);
        let h_c = r * h_0 / (1.0 - r);
        let l = (h_0 + h_c) * v_mps.max(1.0) / w_0;
        Self {
            s_0: s_0_m,
            h_0c: h_0 + h_c,
            h_c,
            l,
        }
    }

    /// `H`, `H'`, `H''`, `H'''` at `s` [m, -, 1/m, 1/m^2] (before `s_0`, its value there).
    pub fn at(&self, s: f64) -> [f64; 4] {
        let k = self.h_0c * (-(s - self.s_0).max(0.0) / self.l).exp();
        let l = self.l;
        [k - self.h_c, -k / l, k / (l * l), -k / (l * l * l)]
    }

    /// Where the curve reaches the ground [m] (along-track from the touchdown point).
    pub fn touchdown_s(&self) -> f64 {
        self.s_0 + self.l * (self.h_0c / self.h_c).ln()
    }
}

/// The final approach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    /// Touchdown point north, east [m].
    pub land_ne_m: Vector2<f64>,
    /// Approach course, unit north-east vector towards (and past) the touchdown point.
    pub course: Vector2<f64>,
    /// Altitude (up) of the ground at the touchdown point [m].
    pub ground_up_m: f64,
}

impl Approach {
    /// The approach from `from_ne_m` to `land_ne_m` (its course; north when they coincide).
    pub fn between(from_ne_m: Vector2<f64>, land_ne_m: Vector2<f64>, ground_up_m: f64) -> Self {
        let d = land_ne_m - from_ne_m;
        let course = if d.norm() > 1e-6 {
            d / d.norm()
        } else {
            Vector2::new(1.0, 0.0)
        };
        Self {
            land_ne_m,
            course,
            ground_up_m,
        }
    }

    /// Along-track `s` (from the touchdown point, positive past it) and cross-track `e`
    /// (positive right of the course) of `p_ne` [m].
    pub fn along_cross(&self, p_ne: &Vector2<f64>) -> (f64, f64) {
        let r = p_ne - self.land_ne_m;
        let c = self.course;
        (r.dot(&c), -c.y * r.x + c.x * r.y)
    }

    /// The point on the centre line at along-track `s` [m].
    pub fn point_at(&self, s: f64) -> Vector2<f64> {
        self.land_ne_m + self.course * s
    }
}

/// The landing's phase (PX4's: the land detector reports LANDING from the final to the
/// touchdown).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandPhase {
    /// On the glide slope (and the level segment before it).
    Final,
    /// Flaring, throttle cut.
    Flare,
    /// On the ground, rolling out on the centre line.
    Rollout,
    /// Stopped on the ground.
    Stopped,
}

/// What one landing step produced besides the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandingStatus {
    /// The phase after the step.
    pub phase: LandPhase,
    /// The throttle is to be cut (flare, roll-out, stopped).
    pub throttle_cut: bool,
    /// The phase changed on this step.
    pub changed: bool,
    /// Time since the touchdown [s] (roll-out and stopped; `None` before).
    pub since_touchdown_s: Option<f64>,
}

/// The landing reference generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landing {
    approach: Approach,
    profile: GlideProfile,
    params: LandingParams,
    limits: LeaderLimits,
    leader: Leader,
    phase: LandPhase,
    /// The flare flown, from the flare's start on.
    flare: Option<FlareCurve>,
    /// When the roll-out began [s].
    touchdown_t_s: Option<f64>,
    /// What the vehicle measures of the air.
    air: AirData,
}

impl Landing {
    /// Lands on `approach` from `start` (the reference flown until now) at `t_s` [s]; the final
    /// starts where `start` is (its height above the ground and its distance to go).
    pub fn new(
        start: &Reference,
        t_s: f64,
        approach: Approach,
        params: LandingParams,
        limits: LeaderLimits,
    ) -> Self {
        let leader = Leader::from_reference(start, t_s, &limits);
        let (s0, _) = approach.along_cross(&leader.pos_ne_m);
        let h_a = leader.alt_m - approach.ground_up_m - params.gear_height_m;
        let v = params.approach_speed_mps;
        let profile = GlideProfile::new(h_a, -s0, v, limits.vert_acc_max_mps2 / 2.0, &params);
        Self {
            approach,
            profile,
            params,
            limits,
            leader,
            phase: LandPhase::Final,
            flare: None,
            touchdown_t_s: None,
            air: AirData::default(),
        }
    }

    /// What the vehicle measures of the air: the final flies the approach speed as an
    /// airspeed.
    pub fn set_air_data(&mut self, air: AirData) {
        self.air = air;
    }

    /// Holds the leader on the aircraft (an airspeed-flown final), when the airspeed is known.
    fn hold_leader(&mut self, vehicle: &PosVel) {
        if self.air.airspeed_mps > 0.0 {
            self.leader
                .hold_on(vehicle, APPROACH_ALONG_HOLD_M, APPROACH_SPEED_HOLD_MPS);
        }
    }

    /// The phase.
    pub fn phase(&self) -> LandPhase {
        self.phase
    }

    /// The approach flown.
    pub fn approach(&self) -> &Approach {
        &self.approach
    }

    /// The height profile flown.
    pub fn profile(&self) -> &GlideProfile {
        &self.profile
    }

    fn ground_ref_up(&self) -> f64 {
        self.approach.ground_up_m + self.params.gear_height_m
    }

    /// The flare starts at this height above resting on the gear [m] for a sink rate of
    /// `sink_mps` [m/s] (down positive): FW_LND_FLALT, raised for a sink faster than the glide
    /// slope's at the approach speed so that the flare's first vertical acceleration,
    /// `w_0^2 / (h_0 + h_c)`, stays the planned flare's, by at most [`FLARE_RAISE_MAX`]. PX4
    /// raises its flare height with the sink rate too (`max(FW_LND_FLALT, FW_LND_FL_TIME *
    /// sink)`).
    fn flare_height_m(&self, sink_mps: f64) -> f64 {
        let h_f = self.profile.flare_height_m();
        let w_p = self.profile.tan_glide() * self.params.approach_speed_mps;
        if !(sink_mps.is_finite() && w_p > 0.0) || sink_mps <= w_p {
            return h_f;
        }
        (h_f * (sink_mps / w_p).powi(2)).min(FLARE_RAISE_MAX * h_f)
    }

    /// The flare flown, once it has started.
    pub fn flare(&self) -> Option<&FlareCurve> {
        self.flare.as_ref()
    }

    /// Advances to `t_s` [s] with the vehicle at `vehicle`.
    pub fn step(&mut self, t_s: f64, vehicle: &PosVel) -> (Reference, LandingStatus) {
        let before = self.phase;
        let p_ne = vehicle.pos_ned_m.xy();
        let v_ne = vehicle.vel_ned_mps.xy();
        let (s_v, _) = self.approach.along_cross(&p_ne);
        let height = -vehicle.pos_ned_m.z - self.ground_ref_up();
        match self.phase {
            LandPhase::Final
                if s_v >= self.profile.flare_start_s()
                    || (height <= self.flare_height_m(vehicle.vel_ned_mps.z)
                        && s_v >= self.profile.glide_start_s()) =>
            {
                self.phase = LandPhase::Flare;
                let v_along = v_ne.dot(&self.approach.course);
                self.flare = Some(FlareCurve::from_state(
                    s_v,
                    height,
                    vehicle.vel_ned_mps.z,
                    v_along,
                    self.params.flare_sink_mps,
                ));
            }
            LandPhase::Flare
                if height <= TOUCHDOWN_HEIGHT_M
                    || (height <= GROUNDED_HEIGHT_M
                        && vehicle.vel_ned_mps.z < GROUNDED_SINK_MPS) =>
            {
                self.phase = LandPhase::Rollout;
                self.touchdown_t_s = Some(t_s);
            }
            LandPhase::Rollout if v_ne.norm() < STOPPED_MPS => self.phase = LandPhase::Stopped,
            _ => {}
        }
        let r = match self.phase {
            LandPhase::Final => self.final_reference(t_s, vehicle),
            LandPhase::Flare => self.flare_reference(t_s, vehicle),
            _ => self.on_centre_line(vehicle),
        };
        let status = LandingStatus {
            phase: self.phase,
            throttle_cut: self.phase != LandPhase::Final,
            changed: self.phase != before,
            since_touchdown_s: self.touchdown_t_s.map(|t| (t_s - t).max(0.0)),
        };
        (r, status)
    }

    /// The leader on the approach line, its height replaced by the profile at its along-track
    /// position.
    fn final_reference(&mut self, t_s: f64, vehicle: &PosVel) -> Reference {
        let a = self.approach;
        let target = super::path::PathTarget::Line {
            from_ne_m: a.point_at(-1000.0),
            to_ne_m: a.land_ne_m,
        };
        let (s, _) = a.along_cross(&self.leader.pos_ne_m);
        let alt_cmd = self.ground_ref_up() + self.profile.at(s)[0];
        let speed = self
            .air
            .speed_cmd_mps(self.params.approach_speed_mps, vehicle);
        self.leader
            .advance(t_s, &target, speed, alt_cmd, &self.limits);
        self.hold_leader(vehicle);
        let mut r = self.leader.reference();
        let c = a.course;
        let along = |v: &Vector3<f64>| v.x * c.x + v.y * c.y;
        let (s, _) = a.along_cross(&r.pos_ned_m.xy());
        let (sd, sdd, sddd) = (
            along(&r.vel_ned_mps),
            along(&r.acc_ned_mps2),
            along(&r.jerk_ned_mps3),
        );
        let [h, h1, h2, h3] = self.profile.at(s);
        r.pos_ned_m.z = -(self.ground_ref_up() + h);
        r.vel_ned_mps.z = -(h1 * sd);
        r.acc_ned_mps2.z = -(h2 * sd * sd + h1 * sdd);
        r.jerk_ned_mps3.z = -(h3 * sd * sd * sd + 3.0 * h2 * sd * sdd + h1 * sddd);
        r
    }

    /// The flare: along track the aircraft's own position and speed, across track the
    /// leader's (still converging onto the centre line: no lateral jump at the flare's start),
    /// the profile's height at the aircraft.
    fn flare_reference(&mut self, t_s: f64, vehicle: &PosVel) -> Reference {
        let a = self.approach;
        let target = super::path::PathTarget::Line {
            from_ne_m: a.point_at(-1000.0),
            to_ne_m: a.land_ne_m,
        };
        let speed = self
            .air
            .speed_cmd_mps(self.params.approach_speed_mps, vehicle);
        self.leader
            .advance(t_s, &target, speed, self.leader.alt_m, &self.limits);
        self.hold_leader(vehicle);
        let l = self.leader.reference();
        let right = Vector3::new(-a.course.y, a.course.x, 0.0);
        let (_, e) = a.along_cross(&l.pos_ned_m.xy());
        let mut r = self.on_centre_line(vehicle);
        r.pos_ned_m += right * e;
        r.vel_ned_mps += right * l.vel_ned_mps.dot(&right);
        r.acc_ned_mps2 += right * l.acc_ned_mps2.dot(&right);
        r.jerk_ned_mps3 += right * l.jerk_ned_mps3.dot(&right);
        r
    }

    /// The flare's along-track part and the roll-out: on the centre line abeam the aircraft,
    /// at the profile's height there, moving with the aircraft along the course.
    fn on_centre_line(&self, vehicle: &PosVel) -> Reference {
        let a = self.approach;
        let (s, _) = a.along_cross(&vehicle.pos_ned_m.xy());
        let sd = vehicle.vel_ned_mps.xy().dot(&a.course).max(0.0);
        let flare = |s: f64| match self.flare {
            Some(f) => f.at(s),
            None => self.profile.at(s),
        };
        let [h, h1, h2, h3] = match self.phase {
            LandPhase::Flare => flare(s),
            _ => [flare(s)[0].min(0.0), 0.0, 0.0, 0.0],
        };
        let p = a.point_at(s);
        Reference {
            pos_ned_m: Vector3::new(p.x, p.y, -(self.ground_ref_up() + h)),
            vel_ned_mps: Vector3::new(a.course.x * sd, a.course.y * sd, -(h1 * sd)),
            acc_ned_mps2: Vector3::new(0.0, 0.0, -(h2 * sd * sd)),
            jerk_ned_mps3: Vector3::new(0.0, 0.0, -(h3 * sd * sd * sd)),
        }
    }
}

/// AUTO.LAND's final starts this high above the ground [m] (QGC's fixed-wing landing pattern
/// is drawn with its loiter at a comparable height; our choice, 2 x MIS_LND_ABRT_ALT's default).
pub const AUTO_APPROACH_HEIGHT_M: f64 = 60.0;
/// AUTO.LAND's final has this much level flight before the glide slope's blend [m] (time for
/// the aircraft to settle on the line after the loiter's exit: 8 s at 35 m/s).
pub const AUTO_LEVEL_FINAL_M: f64 = 300.0;
/// The touchdown point is this far past the threshold [m] (at most a quarter of the runway).
pub const AUTO_AIM_PAST_THRESHOLD_M: f64 = 150.0;

/// A runway as the landing needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunwayGeometry {
    /// Landing threshold north, east [m].
    pub threshold_ne_m: Vector2<f64>,
    /// Unit vector along the runway from the threshold, north-east.
    pub course: Vector2<f64>,
    /// Length [m].
    pub length_m: f64,
    /// Width [m].
    pub width_m: f64,
}

impl From<&super::runway::Runway> for RunwayGeometry {
    fn from(r: &super::runway::Runway) -> Self {
        Self {
            threshold_ne_m: r.threshold_ne_m(),
            course: r.along(),
            length_m: r.length_m(),
            width_m: r.width_m(),
        }
    }
}

impl RunwayGeometry {
    /// Whether `p_ne` is on the runway (along 0..length, within half the width of the centre
    /// line).
    pub fn contains(&self, p_ne: &Vector2<f64>) -> bool {
        let r = p_ne - self.threshold_ne_m;
        let along = r.dot(&self.course);
        let cross = -self.course.y * r.x + self.course.x * r.y;
        (0.0..=self.length_m).contains(&along) && cross.abs() <= self.width_m / 2.0
    }

    /// The approach to a touchdown point on the runway: the point moved onto the centre line,
    /// the runway's course.
    pub fn approach_to(&self, p_ne: &Vector2<f64>, ground_up_m: f64) -> Approach {
        let along = (p_ne - self.threshold_ne_m).dot(&self.course);
        Approach {
            land_ne_m: self.threshold_ne_m + self.course * along,
            course: self.course,
            ground_up_m,
        }
    }
}

/// AUTO.LAND's own landing pattern on a runway: the touchdown point, the loiter-down circle
/// beside the extended centre line and the final's height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnPattern {
    /// The approach (touchdown point, runway course).
    pub approach: Approach,
    /// The loiter-down circle; its tangent exit is on the extended centre line `final_m`
    /// before the touchdown point.
    pub orbit: PathTarget,
    /// Altitude (up) of the loiter-down and of the final's start [m].
    pub alt_up_m: f64,
    /// Length of the final [m].
    pub final_m: f64,
}

impl OwnPattern {
    /// The pattern for `runway` (ground at `ground_up_m`) seen from `pos_ne_m`: touchdown
    /// [`AUTO_AIM_PAST_THRESHOLD_M`] past the threshold, the final from
    /// [`AUTO_APPROACH_HEIGHT_M`] on the glide slope after [`AUTO_LEVEL_FINAL_M`] of level
    /// flight, the circle of `radius_m` on the side of the centre line where the aircraft is
    /// (turning towards the runway at the exit).
    pub fn on_runway(
        runway: &RunwayGeometry,
        ground_up_m: f64,
        pos_ne_m: &Vector2<f64>,
        radius_m: f64,
        p: &LandingParams,
        v_mps: f64,
        a_v_mps2: f64,
    ) -> Self {
        let aim = AUTO_AIM_PAST_THRESHOLD_M.min(runway.length_m / 4.0);
        let land = runway.threshold_ne_m + runway.course * aim;
        let approach = Approach {
            land_ne_m: land,
            course: runway.course,
            ground_up_m,
        };
        let h_a = AUTO_APPROACH_HEIGHT_M;
        let tan_g = p.glide_slope_rad.tan().max(1e-3);
        let l_b = 1.875 * tan_g * v_mps * v_mps / a_v_mps2.max(0.1);
        let final_m = h_a / tan_g + l_b / 2.0 + AUTO_LEVEL_FINAL_M;
        let (_, e) = approach.along_cross(pos_ne_m);
        let side = if e >= 0.0 { 1.0 } else { -1.0 };
        let right = Vector2::new(-runway.course.y, runway.course.x);
        let exit = approach.point_at(-final_m);
        Self {
            approach,
            orbit: PathTarget::Orbit {
                center_ne_m: exit + right * (side * radius_m),
                radius_m,
                // Centre right of the course: turning right (clockwise) onto it.
                clockwise: side > 0.0,
            },
            alt_up_m: ground_up_m + p.gear_height_m + h_a,
            final_m,
        }
    }
}

// One AutoLand per flight: the size of the landing variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
enum AutoStage {
    /// Circling down beside the extended centre line.
    LoiterDown {
        orbit: PathTarget,
        alt_up_m: f64,
        progress: OrbitProgress,
    },
    /// On the final and after.
    Land(Landing),
}

/// AUTO.LAND: the vehicle's own approach to a runway, or a landing straight ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoLand {
    leader: Leader,
    stage: AutoStage,
    approach: Approach,
    params: LandingParams,
    limits: LeaderLimits,
    /// Altitude acceptance of the loiter-down [m] (NAV_FW_ALT_RAD).
    alt_acc_m: f64,
    /// What the vehicle measures of the air.
    air: AirData,
}

impl AutoLand {
    /// Lands on `runway` through its [`OwnPattern`] (circle of `radius_m`), from `start` at
    /// `t_s` [s].
    #[allow(clippy::too_many_arguments)]
    pub fn on_runway(
        start: &Reference,
        t_s: f64,
        runway: &RunwayGeometry,
        ground_up_m: f64,
        radius_m: f64,
        alt_acc_m: f64,
        params: LandingParams,
        limits: LeaderLimits,
    ) -> Self {
        let leader = Leader::from_reference(start, t_s, &limits);
        let pat = OwnPattern::on_runway(
            runway,
            ground_up_m,
            &leader.pos_ne_m,
            radius_m,
            &params,
            params.approach_speed_mps,
            limits.vert_acc_max_mps2 / 2.0,
        );
        Self {
            leader,
            stage: AutoStage::LoiterDown {
                orbit: pat.orbit,
                alt_up_m: pat.alt_up_m,
                progress: OrbitProgress::default(),
            },
            approach: pat.approach,
            params,
            limits,
            alt_acc_m,
            air: AirData::default(),
        }
    }

    /// Lands straight ahead on the course of `start` (ground at `ground_up_m`): the touchdown
    /// point where the glide slope from the present height meets the ground, plus the
    /// intercept's blend and [`AUTO_LEVEL_FINAL_M`] / 3 of level flight.
    pub fn straight_ahead(
        start: &Reference,
        t_s: f64,
        ground_up_m: f64,
        params: LandingParams,
        limits: LeaderLimits,
    ) -> Self {
        let leader = Leader::from_reference(start, t_s, &limits);
        let tan_g = params.glide_slope_rad.tan().max(1e-3);
        let h = (leader.alt_m - ground_up_m - params.gear_height_m).max(0.0);
        let v = params.approach_speed_mps;
        let l_b = 1.875 * tan_g * v * v / (limits.vert_acc_max_mps2 / 2.0).max(0.1);
        let d = h / tan_g + l_b / 2.0 + AUTO_LEVEL_FINAL_M / 3.0;
        let approach = Approach {
            land_ne_m: leader.pos_ne_m + leader.tangent() * d,
            course: leader.tangent(),
            ground_up_m,
        };
        let landing = Landing::new(start, t_s, approach, params, limits);
        Self {
            leader,
            stage: AutoStage::Land(landing),
            approach,
            params,
            limits,
            alt_acc_m: 0.0,
            air: AirData::default(),
        }
    }

    /// What the vehicle measures of the air: the loiter-down and the final fly the approach
    /// speed as an airspeed.
    pub fn set_air_data(&mut self, air: AirData) {
        self.air = air;
        if let AutoStage::Land(l) = &mut self.stage {
            l.set_air_data(air);
        }
    }

    /// The approach flown.
    pub fn approach(&self) -> &Approach {
        &self.approach
    }

    /// The landing's phase once on the final (`None` while circling down).
    pub fn phase(&self) -> Option<LandPhase> {
        match &self.stage {
            AutoStage::Land(l) => Some(l.phase()),
            AutoStage::LoiterDown { .. } => None,
        }
    }

    /// Advances to `t_s` [s]; the reference and, once on the final, the landing's status.
    pub fn step(&mut self, t_s: f64, vehicle: &PosVel) -> (Reference, Option<LandingStatus>) {
        if let AutoStage::LoiterDown {
            orbit,
            alt_up_m,
            mut progress,
        } = self.stage
        {
            let at_alt = (-vehicle.pos_ned_m.z - alt_up_m).abs() <= self.alt_acc_m.max(1.0);
            let aligned = self.leader.tangent().dot(&self.approach.course)
                >= super::mission::EXIT_COURSE_TOL_RAD.cos();
            let (s, _) = self.approach.along_cross(&self.leader.pos_ne_m);
            if progress.on_since_s.is_some() && at_alt && aligned && s < 0.0 {
                let landing = Landing::new(
                    &self.leader.reference(),
                    self.leader.t_s,
                    self.approach,
                    self.params,
                    self.limits,
                );
                let mut landing = landing;
                landing.set_air_data(self.air);
                self.stage = AutoStage::Land(landing);
            } else {
                let speed = self
                    .air
                    .speed_cmd_mps(self.params.approach_speed_mps, vehicle);
                self.leader
                    .advance(t_s, &orbit, speed, alt_up_m, &self.limits);
                if self.air.airspeed_mps > 0.0 {
                    self.leader
                        .hold_on(vehicle, APPROACH_ALONG_HOLD_M, APPROACH_SPEED_HOLD_MPS);
                }
                progress.update(&self.leader, &orbit);
                self.stage = AutoStage::LoiterDown {
                    orbit,
                    alt_up_m,
                    progress,
                };
                return (self.leader.reference(), None);
            }
        }
        match &mut self.stage {
            AutoStage::Land(l) => {
                let (r, st) = l.step(t_s, vehicle);
                self.leader = Leader::from_reference(&r, t_s, &self.limits);
                (r, Some(st))
            }
            AutoStage::LoiterDown { .. } => (self.leader.reference(), None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> LandingParams {
        LandingParams::default()
    }

    #[test]
    fn profile_is_continuous_and_its_derivatives_are_its_slopes() {
        let p = params();
        let g = GlideProfile::new(60.0, 1200.0, 35.0, 1.0, &p);
        let ds = 0.01;
        let mut s = -1200.0;
        let mut prev = g.at(s);
        // Up to the touchdown, where the slope -w_td / V meets the ground's 0.
        while s < g.touchdown_s() - 2.0 * ds {
            s += ds;
            let now = g.at(s);
            // H continuous everywhere (|H'| <= tan(5 deg) < 0.1); H' continuous (the flare's
            // start included).
            assert!((now[0] - prev[0]).abs() <= 0.1 * ds, "H jumps at {s}");
            assert!((now[1] - prev[1]).abs() < 1e-3, "H' jumps at {s}");
            // H' is the slope of H (central difference), away from the ends of the pieces.
            let mid = (now[0] - prev[0]) / ds;
            assert!((mid - 0.5 * (now[1] + prev[1])).abs() < 1e-3, "{s}: {mid}");
            prev = now;
        }
        assert_eq!(g.at(-1200.0), [60.0, 0.0, 0.0, 0.0]);
        // Aimed below the ground past the touchdown, towards -h_c.
        let below = g.at(g.touchdown_s() + 1000.0);
        assert!(
            below[0] < 0.0 && below[1] < 0.0 && below[1] > -1e-3,
            "{below:?}"
        );
        // On the glide slope between the blend and the flare: -tan(5 deg) s.
        let on = g.at(-300.0);
        assert!((on[0] - 300.0 * 5f64.to_radians().tan()).abs() < 1e-9);
    }

    #[test]
    fn flare_touches_down_at_the_target_sink_rate_past_the_land_point() {
        let p = params();
        let v = 35.0;
        let g = GlideProfile::new(60.0, 1200.0, v, 1.0, &p);
        let td = g.touchdown_s();
        let [h, h1, _, _] = g.at(td - 1e-9);
        assert!(h.abs() < 1e-6, "{h}");
        let sink = -h1 * v;
        assert!((sink - p.flare_sink_mps).abs() < 1e-6, "{sink}");
        // The flare starts where the glide slope is at FW_LND_FLALT.
        let sf = g.flare_start_s();
        assert!((g.at(sf)[0] - p.flare_alt_m).abs() < 1e-9);
        assert!(sf < 0.0 && td > 0.0 && td < 250.0, "{sf} {td}");
        // The sink rate falls monotonically through the flare.
        let mut last = f64::INFINITY;
        let mut s = sf;
        while s < td {
            let sink = -g.at(s)[1] * v;
            assert!(sink <= last + 1e-12);
            last = sink;
            s += 1.0;
        }
    }

    /// A landing with `p` on a runway heading east, the touchdown point 300 m along it, the
    /// final from 1200 m before it at 60 m and 42 m/s.
    fn east_final(p: LandingParams) -> Landing {
        let lim = LeaderLimits::new(20f64.to_radians(), 4.0, 6.0);
        let approach = Approach {
            land_ne_m: Vector2::new(0.0, 300.0),
            course: Vector2::new(0.0, 1.0),
            ground_up_m: 0.0,
        };
        let start = Reference {
            pos_ned_m: Vector3::new(0.0, -900.0, -60.0),
            vel_ned_mps: Vector3::new(0.0, 42.0, 0.0),
            ..Reference::default()
        };
        Landing::new(&start, 0.0, approach, p, lim)
    }

    #[test]
    fn the_flown_flare_starts_on_the_aircraft_and_touches_down_at_the_target_sink() {
        // Below and sinking faster than the profile (a heavy draw): 4.9 m up, 3.3 m/s down at
        // 41 m/s along track, 20 m before the land point.
        let (s0, h0, w0, v) = (-20.0, 4.9, 3.3, 41.0);
        let f = FlareCurve::from_state(s0, h0, w0, v, 0.4);
        let [h, h1, h2, _] = f.at(s0);
        assert!(
            (h - h0).abs() < 1e-9,
            "starts at the aircraft's height: {h}"
        );
        assert!((-h1 * v - w0).abs() < 1e-9, "with its sink: {}", -h1 * v);
        // The first vertical acceleration is w0^2 / (h0 + h_c), below the loop's 3 m/s^2.
        let a0 = h2 * v * v;
        assert!(a0 > 0.0 && a0 < 2.5, "{a0}");
        let td = f.touchdown_s();
        let [h, h1, _, _] = f.at(td);
        assert!(h.abs() < 1e-9, "{h}");
        assert!((-h1 * v - 0.4).abs() < 1e-9, "touchdown sink {}", -h1 * v);
        assert!(td > s0, "{td}");
        // Before its start it holds the start's value (no extrapolation upwards).
        assert_eq!(f.at(s0 - 10.0)[0], f.at(s0)[0]);
    }

    #[test]
    fn an_aircraft_below_the_glide_slope_flares_at_its_own_height_from_its_own_state() {
        let p = params();
        let mut land = east_final(p);
        let sf = land.profile().flare_start_s();
        let tan_g = land.profile().tan_glide();
        // On the glide slope but 2 m below it, sinking at the slope's rate: still flying the
        // final while higher than FW_LND_FLALT, flaring once at it, before the planned flare.
        let at = |s: f64, below: f64| PosVel {
            pos_ned_m: Vector3::new(0.0, 300.0 + s, -((-tan_g * s) - below)),
            vel_ned_mps: Vector3::new(0.0, 42.0, 42.0 * tan_g),
        };
        let s_high = -(p.flare_alt_m + 2.5) / tan_g;
        assert_eq!(land.step(1.0, &at(s_high, 2.0)).1.phase, LandPhase::Final);
        let s_at = -(p.flare_alt_m + 2.0) / tan_g;
        assert!(s_at < sf, "{s_at} {sf}");
        let (r, st) = land.step(1.1, &at(s_at, 2.0));
        assert_eq!(st.phase, LandPhase::Flare);
        assert!(st.changed && st.throttle_cut);
        let pv = at(s_at, 2.0);
        assert!(
            (r.pos_ned_m.z - pv.pos_ned_m.z).abs() < 1e-6,
            "the reference starts at the aircraft's height: {} {}",
            r.pos_ned_m.z,
            pv.pos_ned_m.z
        );
        assert!(
            (r.vel_ned_mps.z - pv.vel_ned_mps.z).abs() < 1e-6,
            "and with its sink: {} {}",
            r.vel_ned_mps.z,
            pv.vel_ned_mps.z
        );
        assert!(land.flare().is_some());
        assert_eq!(st.since_touchdown_s, None);
    }

    #[test]
    fn a_faster_sink_raises_the_flare_height_within_its_bound() {
        let p = params();
        let fresh = east_final(p);
        let tan_g = fresh.profile().tan_glide();
        let w_p = tan_g * p.approach_speed_mps;
        let h_f = p.flare_alt_m;
        // Well before the planned flare (s = -400 m), sinking 1.5 x the glide slope's rate:
        // the raise (2.25 x) is cut to FLARE_RAISE_MAX.
        let at = |h: f64| PosVel {
            pos_ned_m: Vector3::new(0.0, -100.0, -h),
            vel_ned_mps: Vector3::new(0.0, 42.0, 1.5 * w_p),
        };
        let mut l = fresh;
        let (_, st) = l.step(1.0, &at((FLARE_RAISE_MAX + 0.05) * h_f));
        assert_eq!(st.phase, LandPhase::Final);
        let (_, st) = l.step(1.1, &at((FLARE_RAISE_MAX - 0.05) * h_f));
        assert_eq!(st.phase, LandPhase::Flare);
        // At the glide slope's own sink, FW_LND_FLALT.
        let mut l = fresh;
        let slow = |h: f64| PosVel {
            vel_ned_mps: Vector3::new(0.0, 42.0, w_p),
            ..at(h)
        };
        assert_eq!(l.step(1.0, &slow(1.05 * h_f)).1.phase, LandPhase::Final);
        assert_eq!(l.step(1.1, &slow(0.95 * h_f)).1.phase, LandPhase::Flare);
    }

    #[test]
    fn vertical_acceleration_of_the_intercept_is_bounded() {
        let p = params();
        let v = 35.0;
        let a_v = 1.0;
        let g = GlideProfile::new(60.0, 1200.0, v, a_v, &p);
        let mut s = -1200.0;
        while s < g.flare_start_s() {
            assert!(g.at(s)[2].abs() * v * v <= a_v * 1.0001, "{s}");
            s += 0.5;
        }
    }

    #[test]
    fn a_short_final_is_flown_steeper() {
        let p = params();
        let g = GlideProfile::new(60.0, 400.0, 35.0, 1.0, &p);
        assert!(g.tan_glide() > p.glide_slope_rad.tan());
        assert!(g.at(-400.0)[0] <= 60.0 + 1e-9);
        let mut s = -400.0;
        while s < g.touchdown_s() {
            assert!(g.at(s)[0] <= 60.0 + 1e-9 && g.at(s)[1] <= 1e-12);
            s += 1.0;
        }
    }

    /// A point mass tracking the reference (PD on position and velocity plus the reference's
    /// acceleration), slowing along track with 1 m/s^2 of drag once the throttle is cut, and
    /// held by the ground at height 0.
    #[test]
    fn a_tracking_point_mass_lands_softly_on_the_centre_line_and_stops() {
        let p = LandingParams {
            gear_height_m: 1.0,
            ..params()
        };
        let lim = LeaderLimits::new(20f64.to_radians(), 4.0, 6.0);
        // Runway east from (0, 0); touchdown point 300 m along; final starts 1200 m before it,
        // 60 m up, 20 m right of the centre line.
        let approach = Approach {
            land_ne_m: Vector2::new(0.0, 300.0),
            course: Vector2::new(0.0, 1.0),
            ground_up_m: 0.0,
        };
        let start = Reference {
            pos_ned_m: Vector3::new(20.0, -900.0, -61.0),
            vel_ned_mps: Vector3::new(0.0, 35.0, 0.0),
            ..Reference::default()
        };
        let mut land = Landing::new(&start, 0.0, approach, p, lim);
        let (mut pos, mut vel) = (start.pos_ned_m, start.vel_ned_mps);
        let dt = 0.01;
        let mut phases = vec![LandPhase::Final];
        let mut touchdown = None;
        let mut last_sink = 0.0;
        let mut last_ref: Option<Vector2<f64>> = None;
        let mut max_jump = 0.0f64;
        for k in 1..=20_000 {
            let t = k as f64 * dt;
            let pv = PosVel {
                pos_ned_m: pos,
                vel_ned_mps: vel,
            };
            let (r, st) = land.step(t, &pv);
            if let Some(p) = last_ref {
                // Across-track continuity (the flare's start included).
                let (_, e0) = approach.along_cross(&p);
                let (_, e1) = approach.along_cross(&r.pos_ned_m.xy());
                if st.phase != LandPhase::Rollout && st.phase != LandPhase::Stopped {
                    max_jump = f64::max(max_jump, (e1 - e0).abs());
                }
            }
            last_ref = Some(r.pos_ned_m.xy());
            if st.changed {
                phases.push(st.phase);
                if st.phase == LandPhase::Rollout {
                    touchdown = Some((pos, last_sink));
                }
            }
            let mut a = r.acc_ned_mps2 + (r.vel_ned_mps - vel) * 1.8 + (r.pos_ned_m - pos);
            let ground = -(p.gear_height_m);
            if st.throttle_cut {
                // Along track: drag only; the reference follows the aircraft there.
                let rolling = vel.y > 0.05;
                a.y = match (rolling, st.phase) {
                    (false, _) => 0.0,
                    (true, LandPhase::Flare) => -1.0,
                    (true, _) => -3.0, // brakes
                };
            }
            last_sink = vel.z;
            vel += a * dt;
            pos += vel * dt;
            if pos.z >= ground {
                pos.z = ground;
                vel.z = vel.z.min(0.0);
            }
            if st.phase == LandPhase::Stopped {
                break;
            }
        }
        assert_eq!(
            phases,
            vec![
                LandPhase::Final,
                LandPhase::Flare,
                LandPhase::Rollout,
                LandPhase::Stopped
            ]
        );
        let (td, sink) = touchdown.expect("touched down");
        assert!(sink < 1.0, "sink at touchdown {sink}");
        let (s, e) = approach.along_cross(&td.xy());
        assert!(s > -50.0 && s < 250.0, "touchdown {s} m from the point");
        // The acceptance bound of a runway landing (within 5 m of the centre line); the start
        // 20 m off is still being corrected by the leader's line field at the flare.
        assert!(e.abs() < 5.0, "{e} m off the centre line");
        assert!(
            max_jump < 0.05,
            "the reference jumps {max_jump} m across track"
        );
        let (_, e_stop) = approach.along_cross(&pos.xy());
        assert!(e_stop.abs() < 1.0);
    }
}
