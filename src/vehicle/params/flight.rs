//! Mapping between the parameters and the configuration of the pure code: the flight
//! cascade's [`CascadeConfig`], the guidance and the failsafe settings. The daemon builds a
//! snapshot when [`ParamStore::generation`] changes and hands it to the cascade on its next
//! tick (the cascade never reads the store itself).

use crate::flight::config::{LoopGains, ThrustGains};
use crate::flight::{CascadeConfig, LimitsConfig, MappingKind};

use super::decl::{DERIVATIVE_VALUES, LAW_VALUES, SWITCHING_VALUES};
use super::store::{ParamStore, StoreError};
use super::value::ParamValue;

fn label(values: &'static [(i32, &'static str)], v: i32) -> &'static str {
    values
        .iter()
        .find(|(e, _)| *e == v)
        .map(|(_, l)| *l)
        .expect("enum values are validated on set")
}

fn code(values: &'static [(i32, &'static str)], label: &str) -> Option<i32> {
    values
        .iter()
        .find(|(_, l)| l.eq_ignore_ascii_case(label))
        .map(|(e, _)| *e)
}

/// What a ground-link loss does (NAV_DLL_ACT, PX4's numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DatalinkLossAction {
    /// 0: nothing.
    Disabled,
    /// 1: Hold mode, AUTO.LOITER at the current position.
    Hold,
    /// 2: Return mode, AUTO.RTL.
    Return,
    /// 3: Land mode, AUTO.LAND.
    Land,
}

/// Failsafe settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailsafeParams {
    /// COM_DL_LOSS_T: ground-link silence before the action [s].
    pub datalink_loss_timeout_s: f64,
    /// NAV_DLL_ACT.
    pub datalink_loss_action: DatalinkLossAction,
}

/// Guidance settings (missions, loiter, takeoff, RTL).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceParams {
    /// MIS_TAKEOFF_ALT: climb-out altitude above home [m].
    pub takeoff_alt_m: f64,
    /// RTL_RETURN_ALT: return altitude above home [m].
    pub rtl_return_alt_m: f64,
    /// NAV_LOITER_RAD: loiter radius [m].
    pub loiter_radius_m: f64,
    /// NAV_ACC_RAD: default mission-item acceptance radius (horizontal) [m].
    pub acceptance_radius_m: f64,
    /// FW_AIRSPD_TRIM [m/s].
    pub airspeed_trim_mps: f64,
    /// FW_AIRSPD_MIN [m/s].
    pub airspeed_min_mps: f64,
    /// FW_AIRSPD_MAX [m/s].
    pub airspeed_max_mps: f64,
    /// FW_LND_ANG: glide slope [deg].
    pub landing_slope_deg: f64,
    /// FW_LND_FLALT: flare height [m].
    pub flare_alt_m: f64,
    /// FW_LND_FL_SINK: touchdown sink rate [m/s].
    pub flare_sink_mps: f64,
    /// FW_LND_AIRSPD: approach airspeed [m/s] (<= 0: FW_AIRSPD_MIN).
    pub landing_airspeed_mps: f64,
    /// MIS_LND_ABRT_ALT: go-around height above the ground [m].
    pub abort_alt_m: f64,
}

struct LoopNames {
    k1: &'static str,
    k2: &'static str,
    tau: &'static str,
    deriv: &'static str,
    umax: [&'static str; 3],
    gamma: &'static str,
    p: &'static str,
    q: &'static str,
    k_sw: &'static str,
    eta: &'static str,
    sw: &'static str,
    phi: &'static str,
    ilim: &'static str,
}

const POSITION: LoopNames = LoopNames {
    k1: "POS_K1",
    k2: "POS_K2",
    tau: "POS_TAU",
    deriv: "POS_DERIV",
    umax: ["POS_UMAX_N", "POS_UMAX_E", "POS_UMAX_D"],
    gamma: "NDSC_POS_GAMMA",
    p: "NDSC_POS_P",
    q: "NDSC_POS_Q",
    k_sw: "NDSC_POS_K",
    eta: "NDSC_POS_ETA",
    sw: "NDSC_POS_SW",
    phi: "NDSC_POS_PHI",
    ilim: "NDSC_POS_ILIM",
};

const ATTITUDE: LoopNames = LoopNames {
    k1: "ATT_K1",
    k2: "ATT_K2",
    tau: "ATT_TAU",
    deriv: "ATT_DERIV",
    umax: ["ATT_UMAX_X", "ATT_UMAX_Y", "ATT_UMAX_Z"],
    gamma: "NDSC_ATT_GAMMA",
    p: "NDSC_ATT_P",
    q: "NDSC_ATT_Q",
    k_sw: "NDSC_ATT_K",
    eta: "NDSC_ATT_ETA",
    sw: "NDSC_ATT_SW",
    phi: "NDSC_ATT_PHI",
    ilim: "NDSC_ATT_ILIM",
};

impl ParamStore {
    fn loop_gains(&self, n: &LoopNames) -> LoopGains {
        LoopGains {
            k: vec![self.f(n.k1), self.f(n.k2)],
            tau_s: self.f(n.tau),
            gamma: self.f(n.gamma),
            p: self.i(n.p) as u32,
            q: self.i(n.q) as u32,
            k_sw: self.f(n.k_sw),
            eta: self.f(n.eta),
            switching: label(SWITCHING_VALUES, self.i(n.sw)).to_string(),
            phi: self.f(n.phi),
            integral_limit: self.f(n.ilim),
            u_max: n.umax.iter().map(|u| self.f(u)).collect(),
            derivative: label(DERIVATIVE_VALUES, self.i(n.deriv)).to_string(),
        }
    }

    /// The cascade's configuration with these values (always valid: every accepted set was
    /// checked with [`CascadeConfig::validate`]).
    pub fn cascade_config(&self) -> CascadeConfig {
        CascadeConfig {
            law: label(LAW_VALUES, self.i("CTL_LAW")).to_string(),
            // No parameter: the cascade keeps the attitude law of its configuration.
            attitude_law: None,
            mapping: match self.i("CTL_MAPPING") {
                1 => MappingKind::Paper,
                _ => MappingKind::Coordinated,
            },
            mapping_rate_tau_s: self.f("CTL_MAP_RATE_TC"),
            position: self.loop_gains(&POSITION),
            attitude: self.loop_gains(&ATTITUDE),
            thrust: ThrustGains {
                k_accel: self.f("THR_K_ACC"),
                accel_tau_s: self.f("THR_ACC_TC"),
            },
            limits: LimitsConfig {
                max_load_factor: self.f("LIM_LOAD_MAX"),
                max_bank_deg: self.f("FW_R_LIM"),
                max_climb_mps: self.f("FW_T_CLMB_MAX"),
                max_descent_mps: self.f("FW_T_SINK_MAX"),
                alpha_stall_margin_deg: self.f("LIM_STALL_MARG"),
                min_alpha_deg: self.f("LIM_ALPHA_MIN"),
            },
        }
    }

    /// Guidance settings.
    pub fn guidance(&self) -> GuidanceParams {
        GuidanceParams {
            takeoff_alt_m: self.f("MIS_TAKEOFF_ALT"),
            rtl_return_alt_m: self.f("RTL_RETURN_ALT"),
            loiter_radius_m: self.f("NAV_LOITER_RAD"),
            acceptance_radius_m: self.f("NAV_ACC_RAD"),
            airspeed_trim_mps: self.f("FW_AIRSPD_TRIM"),
            airspeed_min_mps: self.f("FW_AIRSPD_MIN"),
            airspeed_max_mps: self.f("FW_AIRSPD_MAX"),
            landing_slope_deg: self.f("FW_LND_ANG"),
            flare_alt_m: self.f("FW_LND_FLALT"),
            flare_sink_mps: self.f("FW_LND_FL_SINK"),
            landing_airspeed_mps: self.f("FW_LND_AIRSPD"),
            abort_alt_m: self.f("MIS_LND_ABRT_ALT"),
        }
    }

    /// The runway takeoff's settings, with PX4's rules for the unset airspeeds (FW_TKO_AIRSPD
    /// <= 0: FW_AIRSPD_MIN; RWTO_ROT_AIRSPD <= 0: 0.9 x the takeoff airspeed, else capped at it).
    pub fn runway_takeoff(&self) -> crate::guidance::runway_takeoff::RunwayTakeoffParams {
        let tko = match self.f("FW_TKO_AIRSPD") {
            v if v > 0.0 => v,
            _ => self.f("FW_AIRSPD_MIN"),
        };
        let rot = match self.f("RWTO_ROT_AIRSPD") {
            v if v > 0.0 => v.min(tko),
            _ => 0.9 * tko,
        };
        crate::guidance::runway_takeoff::RunwayTakeoffParams {
            ramp_time_s: self.f("RWTO_RAMP_TIME"),
            max_throttle: self.f("RWTO_MAX_THR"),
            roll_pitch_rad: self.f("RWTO_PSP").to_radians(),
            rotation_airspeed_mps: rot,
            takeoff_airspeed_mps: tko,
            takeoff_pitch_rad: self.f("FW_TKO_PITCH_MIN").to_radians(),
            rotation_time_s: self.f("RWTO_ROT_TIME"),
            climbout_diff_m: self.f("FW_CLMBOUT_DIFF"),
            airspeed_min_mps: self.f("FW_AIRSPD_MIN"),
            ..Default::default()
        }
    }

    /// The land detector's thresholds.
    pub fn land_detector(&self) -> crate::vehicle::land_detector::LandDetectorParams {
        match &self.derived {
            Some(d) => d.land_detector,
            None => self.compute_land_detector(),
        }
    }

    pub(super) fn compute_land_detector(
        &self,
    ) -> crate::vehicle::land_detector::LandDetectorParams {
        crate::vehicle::land_detector::LandDetectorParams {
            vel_xy_max_mps: self.f("LNDFW_VEL_XY_MAX"),
            vel_z_max_mps: self.f("LNDFW_VEL_Z_MAX"),
            airspeed_max_mps: self.f("LNDFW_AIRSPD_MAX"),
            trigger_time_s: self.f("LNDFW_TRIG_TIME"),
        }
    }

    /// The automatic disarms' times.
    pub fn disarm(&self) -> crate::vehicle::arming::DisarmParams {
        match &self.derived {
            Some(d) => d.disarm,
            None => self.compute_disarm(),
        }
    }

    pub(super) fn compute_disarm(&self) -> crate::vehicle::arming::DisarmParams {
        crate::vehicle::arming::DisarmParams {
            after_landing_s: self.f("COM_DISARM_LAND"),
            preflight_s: self.f("COM_DISARM_PRFLT"),
        }
    }

    /// Failsafe settings.
    pub fn failsafe(&self) -> FailsafeParams {
        match &self.derived {
            Some(d) => d.failsafe,
            None => self.compute_failsafe(),
        }
    }

    pub(super) fn compute_failsafe(&self) -> FailsafeParams {
        FailsafeParams {
            datalink_loss_timeout_s: self.f("COM_DL_LOSS_T"),
            datalink_loss_action: match self.i("NAV_DLL_ACT") {
                1 => DatalinkLossAction::Hold,
                2 => DatalinkLossAction::Return,
                3 => DatalinkLossAction::Land,
                _ => DatalinkLossAction::Disabled,
            },
        }
    }

    /// Seeds the values from a `[controller]` section (configs/ndscd.toml) as one batch.
    /// Returns what could not be represented or was refused (e.g. an infinite
    /// `integral_limit`, a name that is not a law); those keep their defaults.
    pub fn load_cascade_config(&mut self, c: &CascadeConfig) -> Vec<StoreError> {
        let (items, mut errors) = cascade_items(c);
        errors.extend(self.set_batch(&items));
        errors
    }

    /// The store with the declared defaults overlaid by `c` (see
    /// [`load_cascade_config`](Self::load_cascade_config)).
    pub fn from_cascade_config(c: &CascadeConfig) -> (Self, Vec<StoreError>) {
        let mut s = Self::new();
        let e = s.load_cascade_config(c);
        (s, e)
    }
}

fn real(name: &str, v: f64) -> (String, ParamValue) {
    (name.to_string(), ParamValue::Real32(v as f32))
}

fn int(name: &str, v: i64) -> (String, ParamValue) {
    (
        name.to_string(),
        ParamValue::Int32(v.clamp(i32::MIN as i64, i32::MAX as i64) as i32),
    )
}

/// The controller parameters' defaults: the compiled flight defaults, mapped.
pub(crate) fn default_items() -> Vec<(String, ParamValue)> {
    cascade_items(&CascadeConfig::default()).0
}

/// `(name, value)` of every controller parameter in `c`; lists of one entry broadcast.
fn cascade_items(c: &CascadeConfig) -> (Vec<(String, ParamValue)>, Vec<StoreError>) {
    let mut items = Vec::new();
    let mut errors = Vec::new();
    let mut enumerated = |items: &mut Vec<_>,
                          name: &'static str,
                          values: &'static [(i32, &'static str)],
                          l: &str| {
        match code(values, l) {
            Some(v) => items.push(int(name, v as i64)),
            None => errors.push(StoreError::Cross {
                name,
                value: l.to_string(),
                rule: "not a known name in [controller]".into(),
            }),
        }
    };
    enumerated(&mut items, "CTL_LAW", LAW_VALUES, &c.law);
    items.push(int(
        "CTL_MAPPING",
        match c.mapping {
            MappingKind::Coordinated => 0,
            MappingKind::Paper => 1,
        },
    ));
    items.push(real("CTL_MAP_RATE_TC", c.mapping_rate_tau_s));
    for (n, g) in [(&POSITION, &c.position), (&ATTITUDE, &c.attitude)] {
        let k = |i: usize| g.k.get(i).or(g.k.first()).copied().unwrap_or(f64::NAN);
        items.push(real(n.k1, k(0)));
        items.push(real(n.k2, k(1)));
        items.push(real(n.tau, g.tau_s));
        enumerated(&mut items, n.deriv, DERIVATIVE_VALUES, &g.derivative);
        for (i, name) in n.umax.iter().enumerate() {
            let u = g.u_max.get(i).or(g.u_max.first()).copied();
            items.push(real(name, u.unwrap_or(f64::NAN)));
        }
        items.push(real(n.gamma, g.gamma));
        items.push(int(n.p, g.p as i64));
        items.push(int(n.q, g.q as i64));
        items.push(real(n.k_sw, g.k_sw));
        items.push(real(n.eta, g.eta));
        let sw = match g.switching.to_ascii_lowercase().as_str() {
            "sgn" => "sign".to_string(),
            other => other.to_string(),
        };
        enumerated(&mut items, n.sw, SWITCHING_VALUES, &sw);
        items.push(real(n.phi, g.phi));
        items.push(real(n.ilim, g.integral_limit));
    }
    items.push(real("THR_K_ACC", c.thrust.k_accel));
    items.push(real("THR_ACC_TC", c.thrust.accel_tau_s));
    items.push(real("LIM_LOAD_MAX", c.limits.max_load_factor));
    items.push(real("FW_R_LIM", c.limits.max_bank_deg));
    items.push(real("FW_T_CLMB_MAX", c.limits.max_climb_mps));
    items.push(real("FW_T_SINK_MAX", c.limits.max_descent_mps));
    items.push(real("LIM_STALL_MARG", c.limits.alpha_stall_margin_deg));
    items.push(real("LIM_ALPHA_MIN", c.limits.min_alpha_deg));
    (items, errors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_defaults_are_the_compiled_flight_defaults() {
        assert_eq!(
            ParamStore::new().cascade_config(),
            CascadeConfig::default(),
            "src/flight/default_controller.toml changed: update the defaults in \
             src/vehicle/params/decl.rs and regenerate docs/PARAMETERS.md"
        );
    }

    #[test]
    fn seeding_from_the_default_config_changes_nothing() {
        let (s, errors) = ParamStore::from_cascade_config(&CascadeConfig::default());
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(s, ParamStore::new());
    }

    #[test]
    fn a_set_reaches_the_cascade_config() {
        let mut s = ParamStore::new();
        s.set("CTL_LAW", ParamValue::Int32(1)).unwrap();
        s.set("NDSC_ATT_SW", ParamValue::Int32(2)).unwrap();
        s.set("POS_K2", ParamValue::Real32(2.5)).unwrap();
        s.set("ATT_DERIV", ParamValue::Int32(1)).unwrap();
        s.set("FW_R_LIM", ParamValue::Real32(50.0)).unwrap();
        let c = s.cascade_config();
        assert_eq!(c.law, "dsc");
        assert_eq!(c.attitude.switching, "tanh");
        assert_eq!(c.position.k, vec![0.2, 2.5]);
        assert_eq!(c.attitude.derivative, "sample");
        assert_eq!(c.limits.max_bank_deg, 50.0);
        c.validate().unwrap();
    }

    #[test]
    fn config_values_ndscd_cannot_carry_are_reported_and_keep_defaults() {
        let mut c = CascadeConfig::default();
        c.position.integral_limit = f64::INFINITY;
        c.attitude.k = vec![4.0];
        c.thrust.k_accel = 0.7;
        let (s, errors) = ParamStore::from_cascade_config(&c);
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0].to_string().contains("NDSC_POS_ILIM"),
            "{}",
            errors[0]
        );
        let got = s.cascade_config();
        assert_eq!(
            got.position.integral_limit,
            CascadeConfig::default().position.integral_limit
        );
        assert_eq!(got.attitude.k, vec![4.0, 4.0]);
        assert_eq!(got.thrust.k_accel, 0.7);
    }

    #[test]
    fn guidance_and_failsafe_snapshots() {
        let mut s = ParamStore::new();
        assert_eq!(
            s.failsafe().datalink_loss_action,
            DatalinkLossAction::Disabled
        );
        s.set("NAV_DLL_ACT", ParamValue::Int32(2)).unwrap();
        s.set("COM_DL_LOSS_T", ParamValue::Int32(15)).unwrap();
        assert_eq!(
            s.failsafe(),
            FailsafeParams {
                datalink_loss_timeout_s: 15.0,
                datalink_loss_action: DatalinkLossAction::Return
            }
        );
        let g = s.guidance();
        assert_eq!(g.acceptance_radius_m, 50.0);
        assert_eq!(g.airspeed_trim_mps, 50.0);
        assert_eq!(g.loiter_radius_m, 900.0);
    }

    /// PX4's rules for the unset takeoff airspeeds: FW_TKO_AIRSPD <= 0 is FW_AIRSPD_MIN,
    /// RWTO_ROT_AIRSPD <= 0 is 0.9 of it, a set rotation speed is capped at the takeoff one.
    #[test]
    fn runway_takeoff_speeds_follow_px4s_rules() {
        let mut s = ParamStore::new();
        let p = s.runway_takeoff();
        assert_eq!(p.takeoff_airspeed_mps, 40.0);
        assert!((p.rotation_airspeed_mps - 36.0).abs() < 1e-9);
        assert_eq!(p.airspeed_min_mps, 35.0);
        assert_eq!(p.ramp_time_s, 2.0);
        assert!((p.takeoff_pitch_rad - 10f64.to_radians()).abs() < 1e-9);
        s.set("FW_TKO_AIRSPD", ParamValue::Real32(-1.0)).unwrap();
        assert_eq!(s.runway_takeoff().takeoff_airspeed_mps, 35.0);
        assert!((s.runway_takeoff().rotation_airspeed_mps - 31.5).abs() < 1e-9);
        s.set("FW_TKO_AIRSPD", ParamValue::Real32(40.0)).unwrap();
        assert!((s.runway_takeoff().rotation_airspeed_mps - 36.0).abs() < 1e-9);
        s.set("RWTO_ROT_AIRSPD", ParamValue::Real32(45.0)).unwrap();
        assert_eq!(s.runway_takeoff().rotation_airspeed_mps, 40.0);
        s.set("RWTO_ROT_AIRSPD", ParamValue::Real32(30.0)).unwrap();
        assert_eq!(s.runway_takeoff().rotation_airspeed_mps, 30.0);
        let d = s.disarm();
        assert_eq!((d.after_landing_s, d.preflight_s), (2.0, 10.0));
        let l = s.land_detector();
        assert_eq!(
            (
                l.vel_xy_max_mps,
                l.vel_z_max_mps,
                l.airspeed_max_mps,
                l.trigger_time_s
            ),
            (5.0, 1.0, 6.0, 2.0)
        );
    }
}
