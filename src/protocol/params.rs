//! The MAVLink parameter protocol (PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET ->
//! PARAM_VALUE), a pure state machine over the project's own types. `src/link` decodes the
//! messages into [`ParamEvent`]s and encodes [`ParamOutgoing`]s; the registry is
//! [`crate::vehicle::params`].
//!
//! Behaviour, after PX4's `MavlinkParametersManager` (src/modules/mavlink/mavlink_parameters.cpp)
//! and what QGroundControl expects:
//! - addressing: a request is for us when [`targets_us`] (target system ours exactly, 1 unless
//!   in a fleet; component 1 or 0); anything else, a broadcast system 0 too, is ignored,
//!   silently, as PX4 does;
//! - request-list starts one transfer of every value, index 0..count, paced by [`Pacing`]
//!   (at most `per_batch` values per [`ParamProtocol::poll`], batches at least `interval_s`
//!   apart), so a ground link is never flooded. A second request-list while streaming restarts
//!   from index 0 (PX4 does the same: the ground station lost track);
//! - request-read by index (`param_index >= 0`; the name is then ignored) or by name
//!   (`param_index < 0`, normally -1). An unknown name gets no answer (PX4: silent); an index
//!   past the end gets a STATUSTEXT (PX4: "[pm] unknown param ID") and no value;
//! - set: the PARAM_VALUE echo goes out in the same call (QGC waits 1 s for it): the new value
//!   when accepted, the OLD value plus a STATUSTEXT (severity ERROR) naming the parameter and
//!   the rule when refused. An unknown name gets only the STATUSTEXT (there is nothing to echo).
//!
//! Encoding (PARAM_ENCODE_BYTEWISE): the link hands a set's value as the raw 4 bytes of the
//! float field (`value_bits`, `f32::to_bits` of rust-mavlink's field) with the declared
//! MAV_PARAM_TYPE; an INT32 travels as its int32 bit pattern, a REAL32 as the float. The echo
//! carries the parameter's own type and encoding ([`ParamValueOut::value_bits`]).

use crate::vehicle::params::value::{
    MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_REAL32,
    MAV_PARAM_TYPE_UINT16, MAV_PARAM_TYPE_UINT32, MAV_PARAM_TYPE_UINT8,
};
use crate::vehicle::params::{ParamStore, ParamValue, StoreError, PARAMS};

use super::{targets_us, Endpoint, Severity, StatusText};

/// Longest parameter name on the wire (PARAM_VALUE's `param_id`, char[16]).
pub const PARAM_ID_LEN: usize = 16;

/// How fast a full list is streamed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pacing {
    /// Most values sent by one [`ParamProtocol::poll`] (PX4 sends up to 5 per stream update
    /// on UDP).
    pub per_batch: usize,
    /// Least time between two batches [s, the daemon's clock].
    pub interval_s: f64,
}

impl Default for Pacing {
    /// 5 values at most every 5 ms: at most 1000 PARAM_VALUE/s (about 40 kB/s), the whole
    /// table well inside QGC's 5 s initial and 3 s gap timeouts.
    fn default() -> Self {
        Self {
            per_batch: 5,
            interval_s: 0.005,
        }
    }
}

/// PARAM_REQUEST_LIST.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamRequestList {
    /// Who asked.
    pub sender: Endpoint,
    /// `target_system`.
    pub target_system: u8,
    /// `target_component`.
    pub target_component: u8,
}

/// PARAM_REQUEST_READ.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamRequestRead {
    /// Who asked.
    pub sender: Endpoint,
    /// `target_system`.
    pub target_system: u8,
    /// `target_component`.
    pub target_component: u8,
    /// `param_id` (NUL padding allowed; used when `param_index < 0`).
    pub param_id: String,
    /// `param_index`; -1 = by name.
    pub param_index: i16,
}

/// PARAM_SET.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSet {
    /// Who asked.
    pub sender: Endpoint,
    /// `target_system`.
    pub target_system: u8,
    /// `target_component`.
    pub target_component: u8,
    /// `param_id` (NUL padding allowed).
    pub param_id: String,
    /// The 4 bytes of `param_value`, bytewise encoding (module doc).
    pub value_bits: u32,
    /// `param_type` (MAV_PARAM_TYPE).
    pub param_type: u8,
}

/// An incoming parameter message.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamEvent {
    /// PARAM_REQUEST_LIST.
    RequestList(ParamRequestList),
    /// PARAM_REQUEST_READ.
    RequestRead(ParamRequestRead),
    /// PARAM_SET.
    Set(ParamSet),
}

/// PARAM_VALUE to send (broadcast, from [`super::OURS`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamValueOut {
    /// `param_id`, at most [`PARAM_ID_LEN`] characters.
    pub name: String,
    /// The value, with its type.
    pub value: ParamValue,
    /// `param_index`.
    pub index: u16,
    /// `param_count`.
    pub count: u16,
}

impl ParamValueOut {
    /// `param_value`'s 4 bytes, bytewise encoding (`f32::from_bits` for rust-mavlink).
    pub fn value_bits(&self) -> u32 {
        self.value.to_bits()
    }

    /// `param_type` (MAV_PARAM_TYPE_INT32 = 6 or MAV_PARAM_TYPE_REAL32 = 9).
    pub fn param_type(&self) -> u8 {
        self.value.ty().mav_param_type()
    }
}

/// What the protocol sends.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamOutgoing {
    /// PARAM_VALUE.
    Value(ParamValueOut),
    /// STATUSTEXT.
    Status(StatusText),
}

/// The transfer state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamState {
    /// No list transfer.
    Idle,
    /// Streaming the list.
    Streaming {
        /// Who asked (the values are broadcast).
        requester: Endpoint,
        /// Next index to send.
        next: u16,
        /// When the last batch went out [s]; `None` before the first.
        last_batch_s: Option<f64>,
    },
}

/// The parameter protocol of one link.
#[derive(Clone, Debug)]
pub struct ParamProtocol {
    state: ParamState,
    pacing: Pacing,
    /// The system id of the vehicle served (1 unless in a fleet).
    system_id: u8,
}

impl Default for ParamProtocol {
    fn default() -> Self {
        Self::new(Pacing::default())
    }
}

fn clean_name(raw: &str) -> &str {
    raw.trim_end_matches('\0')
}

fn value_out(store: &ParamStore, index: usize) -> Option<ParamValueOut> {
    let (d, v) = store.get_index(index)?;
    Some(ParamValueOut {
        name: d.name.to_string(),
        value: v,
        index: index as u16,
        count: store.len() as u16,
    })
}

fn status(severity: Severity, text: String) -> ParamOutgoing {
    ParamOutgoing::Status(StatusText { severity, text })
}

/// Decodes a PARAM_SET's 4 bytes by its declared MAV_PARAM_TYPE (bytewise encoding: smaller
/// integers sit in the low bytes). `None` for a type ndscd does not take (64-bit ones).
pub fn decode_set_value(value_bits: u32, param_type: u8) -> Option<ParamValue> {
    Some(match param_type {
        MAV_PARAM_TYPE_REAL32 => ParamValue::Real32(f32::from_bits(value_bits)),
        MAV_PARAM_TYPE_INT32 => ParamValue::Int32(value_bits as i32),
        MAV_PARAM_TYPE_UINT32 => ParamValue::Int32(i32::try_from(value_bits).ok()?),
        MAV_PARAM_TYPE_INT16 => ParamValue::Int32(value_bits as u16 as i16 as i32),
        MAV_PARAM_TYPE_UINT16 => ParamValue::Int32(value_bits as u16 as i32),
        MAV_PARAM_TYPE_INT8 => ParamValue::Int32(value_bits as u8 as i8 as i32),
        MAV_PARAM_TYPE_UINT8 => ParamValue::Int32(value_bits as u8 as i32),
        _ => return None,
    })
}

impl ParamProtocol {
    /// A protocol with the given list pacing.
    pub fn new(pacing: Pacing) -> Self {
        Self {
            state: ParamState::Idle,
            pacing,
            system_id: super::OURS.system_id,
        }
    }

    /// The same protocol serving the vehicle `system_id` (a fleet's vehicle).
    pub fn with_system_id(mut self, system_id: u8) -> Self {
        self.system_id = system_id;
        self
    }

    /// The transfer state.
    pub fn state(&self) -> ParamState {
        self.state
    }

    /// Handles one incoming message at `now_s` [s]. A set changes `store` when accepted (see
    /// [`ParamStore::generation`] for the daemon's snapshot and the parameter file).
    pub fn handle(
        &mut self,
        store: &mut ParamStore,
        event: ParamEvent,
        now_s: f64,
    ) -> Vec<ParamOutgoing> {
        match event {
            ParamEvent::RequestList(r) => {
                if !targets_us(self.system_id, r.target_system, r.target_component) {
                    return Vec::new();
                }
                self.state = ParamState::Streaming {
                    requester: r.sender,
                    next: 0,
                    last_batch_s: None,
                };
                self.poll(store, now_s)
            }
            ParamEvent::RequestRead(r) => {
                if !targets_us(self.system_id, r.target_system, r.target_component) {
                    return Vec::new();
                }
                if r.param_index >= 0 {
                    let i = r.param_index as usize;
                    match value_out(store, i) {
                        Some(v) => vec![ParamOutgoing::Value(v)],
                        None => vec![status(
                            Severity::Info,
                            StoreError::UnknownIndex(i).to_string(),
                        )],
                    }
                } else {
                    match store.index_of(clean_name(&r.param_id)) {
                        Some(i) => value_out(store, i)
                            .map(ParamOutgoing::Value)
                            .into_iter()
                            .collect(),
                        None => Vec::new(),
                    }
                }
            }
            ParamEvent::Set(s) => {
                if !targets_us(self.system_id, s.target_system, s.target_component) {
                    return Vec::new();
                }
                let name = clean_name(&s.param_id);
                let Some(index) = store.index_of(name) else {
                    return vec![status(
                        Severity::Error,
                        StoreError::Unknown(name.chars().take(PARAM_ID_LEN).collect()).to_string(),
                    )];
                };
                let result = match decode_set_value(s.value_bits, s.param_type) {
                    Some(v) => store.set_index(index, v),
                    None => Err(StoreError::Type {
                        name: PARAMS[index].name,
                        got: s.param_type,
                        expected: PARAMS[index].ty.as_str(),
                    }),
                };
                // The echo: the value now held, new or old.
                let mut out: Vec<ParamOutgoing> = value_out(store, index)
                    .map(ParamOutgoing::Value)
                    .into_iter()
                    .collect();
                if let Err(e) = result {
                    out.push(status(Severity::Error, e.to_string()));
                }
                out
            }
        }
    }

    /// Sends the next batch of a list transfer when its time has come.
    pub fn poll(&mut self, store: &ParamStore, now_s: f64) -> Vec<ParamOutgoing> {
        let ParamState::Streaming {
            requester,
            next,
            last_batch_s,
        } = self.state
        else {
            return Vec::new();
        };
        if let Some(last) = last_batch_s {
            // A clock that went backwards (a restarted simulation) does not stall the list.
            let elapsed = now_s - last;
            if elapsed >= 0.0 && elapsed < self.pacing.interval_s {
                return Vec::new();
            }
        }
        let count = store.len();
        let end = (next as usize + self.pacing.per_batch.max(1)).min(count);
        let out: Vec<ParamOutgoing> = (next as usize..end)
            .filter_map(|i| value_out(store, i))
            .map(ParamOutgoing::Value)
            .collect();
        self.state = if end >= count {
            ParamState::Idle
        } else {
            ParamState::Streaming {
                requester,
                next: end as u16,
                last_batch_s: Some(now_s),
            }
        };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::params::ParamType;

    const GCS: Endpoint = Endpoint {
        system_id: 255,
        component_id: 190,
    };

    fn list(ts: u8, tc: u8) -> ParamEvent {
        ParamEvent::RequestList(ParamRequestList {
            sender: GCS,
            target_system: ts,
            target_component: tc,
        })
    }

    fn read_name(name: &str) -> ParamEvent {
        ParamEvent::RequestRead(ParamRequestRead {
            sender: GCS,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_index: -1,
        })
    }

    fn read_index(i: i16) -> ParamEvent {
        ParamEvent::RequestRead(ParamRequestRead {
            sender: GCS,
            target_system: 1,
            target_component: 0,
            param_id: String::new(),
            param_index: i,
        })
    }

    fn set(name: &str, v: ParamValue) -> ParamEvent {
        set_raw(name, v.to_bits(), v.ty().mav_param_type(), 1, 1)
    }

    fn set_raw(name: &str, bits: u32, ty: u8, ts: u8, tc: u8) -> ParamEvent {
        ParamEvent::Set(ParamSet {
            sender: GCS,
            target_system: ts,
            target_component: tc,
            param_id: name.into(),
            value_bits: bits,
            param_type: ty,
        })
    }

    fn values(out: &[ParamOutgoing]) -> Vec<&ParamValueOut> {
        out.iter()
            .filter_map(|o| match o {
                ParamOutgoing::Value(v) => Some(v),
                _ => None,
            })
            .collect()
    }

    fn texts(out: &[ParamOutgoing]) -> Vec<&StatusText> {
        out.iter()
            .filter_map(|o| match o {
                ParamOutgoing::Status(s) => Some(s),
                _ => None,
            })
            .collect()
    }

    /// Polls every `dt_s` until idle (bounded), returning everything sent.
    fn drain(p: &mut ParamProtocol, s: &ParamStore, mut t: f64, dt_s: f64) -> Vec<ParamOutgoing> {
        let mut all = Vec::new();
        for _ in 0..10_000 {
            if p.state() == ParamState::Idle {
                break;
            }
            t += dt_s;
            all.extend(p.poll(s, t));
        }
        all
    }

    #[test]
    fn full_list_streams_every_value_once_in_order_paced() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        let first = p.handle(&mut s, list(1, 0), 10.0);
        assert_eq!(values(&first).len(), 5, "first batch at once, bounded");
        // Not before the interval.
        assert!(p.poll(&s, 10.001).is_empty());
        let mut all = first;
        all.extend(drain(&mut p, &s, 10.0, 0.004));
        let v = values(&all);
        assert_eq!(v.len(), PARAMS.len());
        for (i, x) in v.iter().enumerate() {
            assert_eq!(x.index as usize, i);
            assert_eq!(x.count as usize, PARAMS.len());
            assert_eq!(x.name, PARAMS[i].name);
            assert!(x.name.len() <= PARAM_ID_LEN);
        }
        assert!(texts(&all).is_empty());
        assert_eq!(p.state(), ParamState::Idle);
        assert!(p.poll(&s, 20.0).is_empty());
    }

    #[test]
    fn pacing_bounds_every_batch_and_spaces_them() {
        let s = ParamStore::new();
        let mut st = s.clone();
        let mut p = ParamProtocol::new(Pacing {
            per_batch: 3,
            interval_s: 0.1,
        });
        assert_eq!(values(&p.handle(&mut st, list(1, 0), 0.0)).len(), 3);
        assert!(p.poll(&s, 0.05).is_empty());
        assert!(p.poll(&s, 0.099).is_empty());
        let b = p.poll(&s, 0.1);
        assert_eq!(
            values(&b).iter().map(|v| v.index).collect::<Vec<_>>(),
            [3, 4, 5]
        );
        assert!(p.poll(&s, 0.15).is_empty());
        // A clock that jumped back does not stall the transfer.
        assert_eq!(values(&p.poll(&s, 0.0)).len(), 3);
    }

    #[test]
    fn duplicate_request_list_restarts_from_zero() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        p.handle(&mut s, list(1, 1), 0.0);
        p.poll(&s, 0.01);
        assert!(matches!(p.state(), ParamState::Streaming { next: 10, .. }));
        let again = p.handle(&mut s, list(1, 1), 0.02);
        assert_eq!(values(&again)[0].index, 0);
        let rest = drain(&mut p, &s, 0.02, 0.01);
        assert_eq!(values(&again).len() + values(&rest).len(), PARAMS.len());
    }

    #[test]
    fn read_by_index_by_name_and_out_of_range() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        let i = s.index_of("SYS_AUTOSTART").unwrap();
        let out = p.handle(&mut s, read_index(i as i16), 0.0);
        let v = values(&out);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].name, "SYS_AUTOSTART");
        assert_eq!(v[0].value_bits(), 1030, "INT32 as its bit pattern");
        assert_eq!(v[0].param_type(), MAV_PARAM_TYPE_INT32);

        // By name, NUL-padded as on the wire.
        let out = p.handle(&mut s, read_name("NAV_ACC_RAD\0\0\0\0\0"), 0.0);
        let v = values(&out);
        assert_eq!(v[0].index as usize, s.index_of("NAV_ACC_RAD").unwrap());
        assert_eq!(v[0].value_bits(), 50.0f32.to_bits());

        // Index past the end: no value, a STATUSTEXT.
        let out = p.handle(&mut s, read_index(PARAMS.len() as i16), 0.0);
        assert!(values(&out).is_empty());
        assert_eq!(
            texts(&out)[0].text,
            format!("unknown param index: {}", PARAMS.len())
        );
        // Unknown name: silent, like PX4.
        assert!(p.handle(&mut s, read_name("NO_SUCH_PARAM"), 0.0).is_empty());
        // A read does not disturb the idle state.
        assert_eq!(p.state(), ParamState::Idle);
    }

    #[test]
    fn set_accepted_is_echoed_with_the_new_value_at_once() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        let out = p.handle(&mut s, set("NDSC_POS_GAMMA", ParamValue::Real32(0.08)), 1.0);
        assert_eq!(out.len(), 1);
        let v = values(&out)[0];
        assert_eq!(v.name, "NDSC_POS_GAMMA");
        assert_eq!(v.value, ParamValue::Real32(0.08));
        assert_eq!(v.param_type(), MAV_PARAM_TYPE_REAL32);
        assert_eq!(s.cascade_config().position.gamma, 0.08);

        // INT32 bytewise: 2 as bit pattern 0x00000002.
        let out = p.handle(
            &mut s,
            set_raw("NAV_DLL_ACT", 2, MAV_PARAM_TYPE_INT32, 1, 0),
            1.0,
        );
        assert_eq!(values(&out)[0].value, ParamValue::Int32(2));
        assert_eq!(values(&out)[0].value_bits(), 2);
    }

    fn refused(s: &mut ParamStore, ev: ParamEvent, name: &str, rule: &str) {
        let before = s.clone();
        let old = s.get(name).unwrap();
        let out = ParamProtocol::default().handle(s, ev, 0.0);
        let v = values(&out);
        assert_eq!(v.len(), 1, "{out:?}");
        assert_eq!(v[0].name, name);
        assert_eq!(v[0].value, old, "the old value is echoed");
        let t = texts(&out);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].severity, Severity::Error);
        assert!(
            t[0].text.contains(name) && t[0].text.contains(rule),
            "{}",
            t[0].text
        );
        assert_eq!(*s, before, "a refused set changed the store");
    }

    #[test]
    fn refused_sets_echo_the_old_value_and_say_why() {
        let mut s = ParamStore::new();
        refused(
            &mut s,
            set("NAV_ACC_RAD", ParamValue::Real32(2000.0)),
            "NAV_ACC_RAD",
            "range",
        );
        refused(
            &mut s,
            set("POS_TAU", ParamValue::Real32(f32::NAN)),
            "POS_TAU",
            "not finite",
        );
        refused(
            &mut s,
            set("POS_TAU", ParamValue::Real32(f32::INFINITY)),
            "POS_TAU",
            "not finite",
        );
        refused(
            &mut s,
            set("NDSC_POS_P", ParamValue::Int32(8)),
            "NDSC_POS_P",
            "odd",
        );
        refused(
            &mut s,
            set("NDSC_ATT_P", ParamValue::Int32(15)),
            "NDSC_ATT_P",
            "p/q=15/7",
        );
        refused(
            &mut s,
            set("NDSC_ATT_Q", ParamValue::Int32(11)),
            "NDSC_ATT_Q",
            "p/q=9/11",
        );
        refused(
            &mut s,
            set("SYS_AUTOSTART", ParamValue::Int32(4001)),
            "SYS_AUTOSTART",
            "read-only",
        );
        refused(
            &mut s,
            set_raw("CTL_LAW", 1, 8 /* INT64 */, 1, 1),
            "CTL_LAW",
            "MAV_PARAM_TYPE 8",
        );
        refused(
            &mut s,
            set("NAV_DLL_ACT", ParamValue::Real32(1.5)),
            "NAV_DLL_ACT",
            "not an integer",
        );
    }

    #[test]
    fn set_of_an_unknown_name_says_so_without_a_value() {
        let mut s = ParamStore::new();
        let out =
            ParamProtocol::default().handle(&mut s, set("NO_SUCH", ParamValue::Int32(1)), 0.0);
        assert!(values(&out).is_empty());
        assert_eq!(texts(&out)[0].text, "unknown param: NO_SUCH");
    }

    #[test]
    fn messages_for_someone_else_are_ignored() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        assert!(p.handle(&mut s, list(2, 1), 0.0).is_empty());
        assert!(p.handle(&mut s, list(1, 190), 0.0).is_empty());
        // PX4's parameter manager takes its own system id only: a broadcast 0 is not for us.
        assert!(p.handle(&mut s, list(0, 0), 0.0).is_empty());
        assert_eq!(p.state(), ParamState::Idle);
        // A fleet's vehicle 2 takes what is for 2, not what is for 1.
        let mut p2 = ParamProtocol::default().with_system_id(2);
        assert!(p2.handle(&mut s, list(1, 1), 0.0).is_empty());
        assert!(!p2.handle(&mut s, list(2, 0), 0.0).is_empty());
        let before = s.clone();
        let b = ParamValue::Real32(70.0).to_bits();
        assert!(p
            .handle(
                &mut s,
                set_raw("NAV_ACC_RAD", b, MAV_PARAM_TYPE_REAL32, 2, 1),
                0.0
            )
            .is_empty());
        assert!(p
            .handle(
                &mut s,
                set_raw("NAV_ACC_RAD", b, MAV_PARAM_TYPE_REAL32, 1, 2),
                0.0
            )
            .is_empty());
        assert_eq!(s, before);
        let mut r = read_index(0);
        if let ParamEvent::RequestRead(x) = &mut r {
            x.target_system = 3;
        }
        assert!(p.handle(&mut s, r, 0.0).is_empty());
    }

    #[test]
    fn an_int_parameter_sent_as_a_float_by_pymavlink_is_taken() {
        // pymavlink's param_set_send defaults to REAL32; MAVProxy and QGC send INT32 bytewise.
        let mut s = ParamStore::new();
        let out = ParamProtocol::default().handle(
            &mut s,
            set_raw(
                "COM_DL_LOSS_T",
                20.0f32.to_bits(),
                MAV_PARAM_TYPE_REAL32,
                1,
                1,
            ),
            0.0,
        );
        let v = values(&out)[0];
        assert_eq!(v.value, ParamValue::Int32(20));
        assert_eq!(v.value.ty(), ParamType::Int32, "echo in the declared type");
    }

    #[test]
    fn a_set_during_a_list_is_echoed_and_the_list_goes_on() {
        let mut s = ParamStore::new();
        let mut p = ParamProtocol::default();
        p.handle(&mut s, list(1, 1), 0.0);
        let out = p.handle(&mut s, set("POS_K1", ParamValue::Real32(0.3)), 0.001);
        assert_eq!(values(&out).len(), 1);
        let rest = drain(&mut p, &s, 0.001, 0.01);
        let k1 = values(&rest)
            .into_iter()
            .find(|v| v.name == "POS_K1")
            .cloned();
        // POS_K1 is index 3, inside the first batch of 5 already sent; the rest follows.
        assert!(k1.is_none());
        assert_eq!(values(&rest).len(), PARAMS.len() - 5);
    }

    #[test]
    fn small_integer_types_decode_from_the_low_bytes() {
        assert_eq!(
            decode_set_value(0xFF, MAV_PARAM_TYPE_INT8),
            Some(ParamValue::Int32(-1))
        );
        assert_eq!(
            decode_set_value(0xFF, MAV_PARAM_TYPE_UINT8),
            Some(ParamValue::Int32(255))
        );
        assert_eq!(
            decode_set_value(0xFFFF, MAV_PARAM_TYPE_INT16),
            Some(ParamValue::Int32(-1))
        );
        assert_eq!(decode_set_value(u32::MAX, MAV_PARAM_TYPE_UINT32), None);
        assert_eq!(decode_set_value(0, 10 /* REAL64 */), None);
    }
}
