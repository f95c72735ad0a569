//! The parameter values: get and set by name or index, every set validated against its
//! declaration and the cross-parameter rules; a refused set leaves the old value.

use std::collections::HashMap;

use ndsc_geo::G0_MPS2;

use super::decl::{DefaultValue, ParamDecl, PARAMS};
use super::value::{ParamType, ParamValue};

/// A refused set or an unknown name. Every variant names the parameter and the rule; the
/// texts are short enough for one STATUSTEXT (50 characters) in the common cases.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    /// No such parameter.
    #[error("unknown param: {0}")]
    Unknown(String),
    /// A parameter index past the end of the table.
    #[error("unknown param index: {0}")]
    UnknownIndex(usize),
    /// The parameter describes the vehicle and cannot be set.
    #[error("{name} is read-only")]
    ReadOnly {
        /// Parameter.
        name: &'static str,
    },
    /// A type MAVLink may declare but ndscd cannot accept for this parameter.
    #[error("{name}: MAV_PARAM_TYPE {got} not accepted ({expected})")]
    Type {
        /// Parameter.
        name: &'static str,
        /// Declared type of the incoming message.
        got: u8,
        /// Our type.
        expected: &'static str,
    },
    /// NaN or infinity.
    #[error("{name}={value} refused: not finite")]
    NotFinite {
        /// Parameter.
        name: &'static str,
        /// Refused value.
        value: String,
    },
    /// A REAL32 sent for an INT32 parameter with a fractional part.
    #[error("{name}={value} refused: not an integer")]
    NotInteger {
        /// Parameter.
        name: &'static str,
        /// Refused value.
        value: String,
    },
    /// Outside `[min, max]`.
    #[error("{name}={value} refused: range {min}..{max}")]
    Range {
        /// Parameter.
        name: &'static str,
        /// Refused value.
        value: String,
        /// Declared minimum.
        min: f64,
        /// Declared maximum.
        max: f64,
    },
    /// p or q even.
    #[error("{name}={value} refused: must be odd")]
    NotOdd {
        /// Parameter.
        name: &'static str,
        /// Refused value.
        value: i32,
    },
    /// Not one of an enum's values.
    #[error("{name}={value} refused: allowed {allowed}")]
    NotAllowed {
        /// Parameter.
        name: &'static str,
        /// Refused value.
        value: i32,
        /// The accepted values, e.g. `0,1,2`.
        allowed: String,
    },
    /// A rule across parameters (p/q, airspeed order, flyable loiter radius, the law's own
    /// validation).
    #[error("{name}={value} refused: {rule}")]
    Cross {
        /// Parameter being set.
        name: &'static str,
        /// Refused value.
        value: String,
        /// The rule, with the other parameter's value.
        rule: String,
    },
}

/// All values, index = position in [`PARAMS`]. Two stores are equal when their values are
/// (the generation counter is bookkeeping).
#[derive(Clone, Debug)]
pub struct ParamStore {
    values: Vec<ParamValue>,
    /// `values[i].as_f64()`, kept in step with `values` (the autopilot reads its parameters
    /// every tick; the REAL32 decimal conversion formats and parses a string).
    decoded: Vec<f64>,
    /// The settings the autopilot reads every tick, built from the values after every change
    /// (None in a scratch store: built on each read).
    pub(super) derived: Option<Derived>,
    defaults: Vec<ParamValue>,
    index: HashMap<&'static str, usize>,
    generation: u64,
}

/// The per-tick settings, derived from the values.
#[derive(Clone, Copy, Debug)]
pub(super) struct Derived {
    pub(super) land_detector: crate::vehicle::land_detector::LandDetectorParams,
    pub(super) disarm: crate::vehicle::arming::DisarmParams,
    pub(super) failsafe: super::flight::FailsafeParams,
    pub(super) safety: super::safety::SafetyParams,
}

impl Derived {
    fn of(s: &ParamStore) -> Self {
        Self {
            land_detector: s.compute_land_detector(),
            disarm: s.compute_disarm(),
            failsafe: s.compute_failsafe(),
            safety: s.compute_safety(),
        }
    }
}

impl PartialEq for ParamStore {
    fn eq(&self, other: &Self) -> bool {
        self.values == other.values
    }
}

impl Default for ParamStore {
    fn default() -> Self {
        Self::new()
    }
}

fn typed(d: &ParamDecl, v: f64) -> ParamValue {
    match d.ty {
        ParamType::Int32 => ParamValue::Int32(v as i32),
        ParamType::Real32 => ParamValue::Real32(v as f32),
    }
}

/// Every parameter's default, in table order: [`DefaultValue::Fixed`] as declared,
/// [`DefaultValue::Flight`] from the compiled flight defaults (`CascadeConfig::default()`).
pub fn defaults() -> Vec<ParamValue> {
    let flight = super::flight::default_items();
    PARAMS
        .iter()
        .map(|d| match d.default {
            DefaultValue::Fixed(v) => typed(d, v),
            DefaultValue::Flight => flight
                .iter()
                .find(|(n, _)| n == d.name)
                .map(|(_, v)| match (d.ty, *v) {
                    (ParamType::Int32, ParamValue::Real32(x)) => ParamValue::Int32(x as i32),
                    (ParamType::Real32, ParamValue::Int32(i)) => ParamValue::Real32(i as f32),
                    (_, v) => v,
                })
                .unwrap_or_else(|| panic!("{} has no field in the flight config mapping", d.name)),
        })
        .collect()
}

impl ParamStore {
    /// Every parameter at its default ([`defaults`]).
    pub fn new() -> Self {
        let defaults = defaults();
        let mut s = Self {
            decoded: decode(&defaults),
            derived: None,
            values: defaults.clone(),
            defaults,
            index: PARAMS
                .iter()
                .enumerate()
                .map(|(i, d)| (d.name, i))
                .collect(),
            generation: 0,
        };
        s.derived = Some(Derived::of(&s));
        s
    }

    /// The default of the parameter at `index`.
    pub fn default_at(&self, index: usize) -> Option<ParamValue> {
        self.defaults.get(index).copied()
    }

    /// Number of parameters (PARAM_VALUE's `param_count`).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Never true (the table is not empty); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Incremented by every accepted set that changed a value: the daemon rebuilds its
    /// parameter snapshot when it differs from the one it holds.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Index of `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    /// Declaration and value at `index`.
    pub fn get_index(&self, index: usize) -> Option<(&'static ParamDecl, ParamValue)> {
        Some((PARAMS.get(index)?, *self.values.get(index)?))
    }

    /// Value of `name`.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        self.index_of(name).map(|i| self.values[i])
    }

    /// Value of `name` as f64 (see [`ParamValue::as_f64`]). Panics on a name that is not
    /// declared: only for names of this module's own mappings, which the tests cover.
    pub(crate) fn f(&self, name: &str) -> f64 {
        self.index_of(name)
            .and_then(|i| self.decoded.get(i).copied())
            .unwrap_or_else(|| panic!("parameter {name} is not declared"))
    }

    /// Value of the INT32 `name`. Panics like [`f`](Self::f).
    pub(crate) fn i(&self, name: &str) -> i32 {
        match self.get(name) {
            Some(ParamValue::Int32(v)) => v,
            other => panic!("parameter {name} is not a declared INT32 ({other:?})"),
        }
    }

    /// Sets `name`; returns the value now held (after type coercion).
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<ParamValue, StoreError> {
        let index = self
            .index_of(name)
            .ok_or_else(|| StoreError::Unknown(name.to_string()))?;
        self.set_index(index, value)
    }

    /// Sets the parameter at `index`; returns the value now held.
    pub fn set_index(&mut self, index: usize, value: ParamValue) -> Result<ParamValue, StoreError> {
        let decl = PARAMS.get(index).ok_or(StoreError::UnknownIndex(index))?;
        let v = check_single(decl, value)?;
        let mut candidate = self.values.clone();
        candidate[index] = v;
        check_cross(&candidate, self).map_err(|rule| StoreError::Cross {
            name: decl.name,
            value: v.to_string(),
            rule,
        })?;
        if self.values[index] != v {
            self.values[index] = v;
            self.decoded[index] = v.as_f64();
            self.derived = Some(Derived::of(self));
            self.generation += 1;
        }
        Ok(v)
    }

    /// Sets several parameters as one change (the persistent file, the `[controller]`
    /// section): each is checked alone, the cross rules on the whole, so that a pair such as
    /// p/q = 5/3 (unreachable one value at a time from 9/7) can be loaded. When the whole set
    /// breaks a cross rule, the values are tried one at a time, repeatedly while progress is
    /// made. Returns the refusals (the rest is applied).
    pub fn set_batch(&mut self, items: &[(String, ParamValue)]) -> Vec<StoreError> {
        let mut errors = Vec::new();
        let mut ok: Vec<(usize, ParamValue)> = Vec::new();
        for (name, value) in items {
            let Some(index) = self.index_of(name) else {
                errors.push(StoreError::Unknown(name.clone()));
                continue;
            };
            match check_single(&PARAMS[index], *value) {
                Ok(v) => ok.push((index, v)),
                Err(e) => errors.push(e),
            }
        }
        let mut candidate = self.values.clone();
        for &(i, v) in &ok {
            candidate[i] = v;
        }
        if check_cross(&candidate, self).is_ok() {
            if candidate != self.values {
                self.decoded = decode(&candidate);
                self.values = candidate;
                self.derived = Some(Derived::of(self));
                self.generation += 1;
            }
            return errors;
        }
        let mut pending = ok;
        loop {
            let before = pending.len();
            let mut last = Vec::new();
            pending.retain(|&(i, v)| match self.set_index(i, v) {
                Ok(_) => false,
                Err(e) => {
                    last.push(e);
                    true
                }
            });
            if pending.is_empty() || pending.len() == before {
                errors.extend(last);
                return errors;
            }
        }
    }

    /// `(declaration, value)` of every parameter whose value differs from its default.
    pub fn non_default(&self) -> impl Iterator<Item = (&'static ParamDecl, ParamValue)> + '_ {
        PARAMS
            .iter()
            .zip(self.values.iter().zip(self.defaults.iter()))
            .filter(|(_, (v, def))| v != def)
            .map(|(d, (v, _))| (d, *v))
    }
}

fn decode(values: &[ParamValue]) -> Vec<f64> {
    values.iter().map(|v| v.as_f64()).collect()
}

fn value_text(v: f64) -> String {
    format!("{v}")
}

/// Type coercion and the rules of one declaration. INT32 parameters accept a REAL32 message
/// holding an integral value (pymavlink's `param_set_send` defaults to REAL32); REAL32
/// parameters accept an integer.
pub fn check_single(d: &'static ParamDecl, value: ParamValue) -> Result<ParamValue, StoreError> {
    if d.read_only {
        return Err(StoreError::ReadOnly { name: d.name });
    }
    let v = match (d.ty, value) {
        (ParamType::Real32, ParamValue::Real32(x)) => {
            if !x.is_finite() {
                return Err(StoreError::NotFinite {
                    name: d.name,
                    value: x.to_string(),
                });
            }
            ParamValue::Real32(x)
        }
        (ParamType::Real32, ParamValue::Int32(i)) => ParamValue::Real32(i as f32),
        (ParamType::Int32, ParamValue::Int32(i)) => ParamValue::Int32(i),
        (ParamType::Int32, ParamValue::Real32(x)) => {
            if !x.is_finite() {
                return Err(StoreError::NotFinite {
                    name: d.name,
                    value: x.to_string(),
                });
            }
            if x.fract() != 0.0 || x.abs() > i32::MAX as f32 {
                return Err(StoreError::NotInteger {
                    name: d.name,
                    value: x.to_string(),
                });
            }
            ParamValue::Int32(x as i32)
        }
    };
    let x = v.as_f64();
    if !(d.min..=d.max).contains(&x) {
        return Err(StoreError::Range {
            name: d.name,
            value: value_text(x),
            min: d.min,
            max: d.max,
        });
    }
    if let ParamValue::Int32(i) = v {
        if d.odd && i.rem_euclid(2) != 1 {
            return Err(StoreError::NotOdd {
                name: d.name,
                value: i,
            });
        }
        if !d.values.is_empty() && !d.values.iter().any(|(e, _)| *e == i) {
            return Err(StoreError::NotAllowed {
                name: d.name,
                value: i,
                allowed: d
                    .values
                    .iter()
                    .map(|(e, _)| e.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
            });
        }
    }
    Ok(v)
}

/// The rules across parameters, on a candidate value vector: `Err(rule)`.
fn check_cross(candidate: &[ParamValue], like: &ParamStore) -> Result<(), String> {
    let s = ParamStore {
        decoded: decode(candidate),
        derived: None,
        values: candidate.to_vec(),
        defaults: Vec::new(),
        index: like.index.clone(),
        generation: 0,
    };
    for (pn, qn) in [("NDSC_POS_P", "NDSC_POS_Q"), ("NDSC_ATT_P", "NDSC_ATT_Q")] {
        let (p, q) = (s.i(pn), s.i(qn));
        // The paper's condition on the exponent: 1 < p/q < 2.
        if !(p > q && p < 2 * q) {
            return Err(format!("p/q={p}/{q} not in (1,2)"));
        }
    }
    let (vmin, vtrim, vmax) = (
        s.f("FW_AIRSPD_MIN"),
        s.f("FW_AIRSPD_TRIM"),
        s.f("FW_AIRSPD_MAX"),
    );
    if !(vmin < vtrim && vtrim < vmax) {
        return Err(format!("needs MIN<TRIM<MAX: {vmin},{vtrim},{vmax}"));
    }
    // A coordinated turn at airspeed V and bank phi has radius V^2 / (g tan phi): a loiter
    // circle tighter than that at trim speed cannot be flown within the bank limit.
    let r_min = vtrim * vtrim / (G0_MPS2 * s.f("FW_R_LIM").to_radians().tan());
    if s.f("NAV_LOITER_RAD") < r_min {
        return Err(format!("needs NAV_LOITER_RAD >= {r_min:.0} m"));
    }
    s.cascade_config()
        .validate()
        .map_err(|e| format!("controller: {e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_by_name_and_index_and_refusals_keep_the_old_value() {
        let mut s = ParamStore::new();
        let g0 = s.generation();
        assert_eq!(
            s.set("NDSC_POS_GAMMA", ParamValue::Real32(0.07)),
            Ok(ParamValue::Real32(0.07))
        );
        assert_eq!(s.generation(), g0 + 1);
        let i = s.index_of("NAV_ACC_RAD").unwrap();
        assert!(s.set_index(i, ParamValue::Real32(80.0)).is_ok());
        assert_eq!(s.get("NAV_ACC_RAD"), Some(ParamValue::Real32(80.0)));

        let before = s.clone();
        let e = s
            .set("NAV_ACC_RAD", ParamValue::Real32(5000.0))
            .unwrap_err();
        assert_eq!(e.to_string(), "NAV_ACC_RAD=5000 refused: range 1..1000");
        let e = s.set("POS_TAU", ParamValue::Real32(f32::NAN)).unwrap_err();
        assert!(
            matches!(
                e,
                StoreError::NotFinite {
                    name: "POS_TAU",
                    ..
                }
            ),
            "{e}"
        );
        let e = s.set("NDSC_POS_P", ParamValue::Int32(10)).unwrap_err();
        assert_eq!(e.to_string(), "NDSC_POS_P=10 refused: must be odd");
        let e = s.set("NDSC_POS_P", ParamValue::Int32(15)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "NDSC_POS_P=15 refused: p/q=15/7 not in (1,2)"
        );
        let e = s.set("NDSC_ATT_Q", ParamValue::Int32(9)).unwrap_err();
        assert!(e.to_string().contains("p/q=9/9"), "{e}");
        let e = s.set("CTL_LAW", ParamValue::Int32(3)).unwrap_err();
        assert!(e.to_string().contains("range 0..2"), "{e}");
        let e = s.set("NAV_DLL_ACT", ParamValue::Int32(5)).unwrap_err();
        assert_eq!(e.to_string(), "NAV_DLL_ACT=5 refused: allowed 0,1,2,3");
        let e = s.set("SYS_AUTOSTART", ParamValue::Int32(1)).unwrap_err();
        assert_eq!(
            e,
            StoreError::ReadOnly {
                name: "SYS_AUTOSTART"
            }
        );
        let e = s.set("NOPE", ParamValue::Int32(1)).unwrap_err();
        assert_eq!(e, StoreError::Unknown("NOPE".into()));
        assert_eq!(s, before, "refused sets changed the store");
        assert_eq!(s.generation(), before.generation());
    }

    #[test]
    fn p_q_move_through_valid_pairs() {
        let mut s = ParamStore::new();
        // 9/7 -> 9/5 (1.8) -> 7/5 (1.4).
        s.set("NDSC_POS_Q", ParamValue::Int32(5)).unwrap();
        s.set("NDSC_POS_P", ParamValue::Int32(7)).unwrap();
        assert_eq!(s.cascade_config().position.p, 7);
        assert_eq!(s.cascade_config().position.q, 5);
    }

    #[test]
    fn a_batch_reaches_the_island_5_over_3() {
        let mut s = ParamStore::new();
        // One at a time both fail (5/7 < 1, 9/3 > 2) ...
        assert!(s.set("NDSC_POS_P", ParamValue::Int32(5)).is_err());
        assert!(s.set("NDSC_POS_Q", ParamValue::Int32(3)).is_err());
        // ... together they are valid.
        let errs = s.set_batch(&[
            ("NDSC_POS_P".into(), ParamValue::Int32(5)),
            ("NDSC_POS_Q".into(), ParamValue::Int32(3)),
        ]);
        assert!(errs.is_empty(), "{errs:?}");
        assert_eq!((s.i("NDSC_POS_P"), s.i("NDSC_POS_Q")), (5, 3));
    }

    #[test]
    fn a_batch_applies_what_it_can_and_reports_the_rest() {
        let mut s = ParamStore::new();
        let errs = s.set_batch(&[
            ("NAV_ACC_RAD".into(), ParamValue::Real32(70.0)),
            ("NDSC_POS_P".into(), ParamValue::Int32(21)),
            ("BOGUS".into(), ParamValue::Int32(1)),
            ("POS_K1".into(), ParamValue::Real32(-1.0)),
        ]);
        assert_eq!(errs.len(), 3, "{errs:?}");
        assert_eq!(s.get("NAV_ACC_RAD"), Some(ParamValue::Real32(70.0)));
        assert_eq!(s.i("NDSC_POS_P"), 9);
    }

    #[test]
    fn type_coercion_for_clients_that_send_floats() {
        let mut s = ParamStore::new();
        assert_eq!(
            s.set("NAV_DLL_ACT", ParamValue::Real32(2.0)),
            Ok(ParamValue::Int32(2))
        );
        let e = s.set("NAV_DLL_ACT", ParamValue::Real32(1.5)).unwrap_err();
        assert!(matches!(e, StoreError::NotInteger { .. }), "{e}");
        assert_eq!(
            s.set("NAV_ACC_RAD", ParamValue::Int32(60)),
            Ok(ParamValue::Real32(60.0))
        );
    }

    #[test]
    fn airspeed_order_and_flyable_loiter_radius() {
        let mut s = ParamStore::new();
        let e = s
            .set("FW_AIRSPD_MIN", ParamValue::Real32(55.0))
            .unwrap_err();
        assert!(e.to_string().contains("MIN<TRIM<MAX"), "{e}");
        // 50^2 / (9.80665 tan 45 deg) = 254.9 m.
        assert!(s.set("NAV_LOITER_RAD", ParamValue::Real32(256.0)).is_ok());
        let e = s
            .set("NAV_LOITER_RAD", ParamValue::Real32(254.0))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "NAV_LOITER_RAD=254 refused: needs NAV_LOITER_RAD >= 255 m"
        );
        // Lowering the bank limit with the 256 m circle is refused too.
        let e = s.set("FW_R_LIM", ParamValue::Real32(40.0)).unwrap_err();
        // 50^2 / (9.80665 tan 40 deg) = 303.8 m.
        assert_eq!(
            e.to_string(),
            "FW_R_LIM=40 refused: needs NAV_LOITER_RAD >= 304 m"
        );
    }

    #[test]
    fn every_default_is_a_value_its_own_rules_accept() {
        let s = ParamStore::new();
        for (i, d) in PARAMS.iter().enumerate() {
            let v = s.default_at(i).unwrap();
            assert_eq!(v.ty(), d.ty, "{}", d.name);
            let x = v.as_f64();
            assert!(
                d.min <= x && x <= d.max,
                "{} default {x} outside {}..{}",
                d.name,
                d.min,
                d.max
            );
            if !d.read_only {
                assert_eq!(check_single(d, v), Ok(v), "{}", d.name);
            }
        }
        assert!(check_cross(&s.values, &s).is_ok());
    }

    #[test]
    fn unchanged_value_does_not_bump_the_generation() {
        let mut s = ParamStore::new();
        s.set("POS_K1", ParamValue::Real32(0.2)).unwrap();
        assert_eq!(s.generation(), 0);
        assert_eq!(s.non_default().count(), 0);
    }
}
