//! The mission transfer machine: upload, download and clear, one transfer at a time, with the
//! retry and silence timeouts. It fills and reads the vehicle's stores (mission, and the fence
//! and rally points when the vehicle has them: [`PlanStore`]), which it borrows.

use super::messages::*;
use crate::protocol::{Endpoint, Severity, StatusText};
use crate::vehicle::geofence::{self, FenceError, FenceItem};
pub use crate::vehicle::geofence::{GeoStores, PlanStore, PlanStores};
use crate::vehicle::mission::{ItemFields, MissionItem, MAX_ITEMS};

/// "Mission", "Geofence", "Rally points": what a transfer of `mission_type` carries.
fn what(mission_type: u8) -> &'static str {
    match mission_type {
        MISSION_TYPE_FENCE => "Geofence",
        MISSION_TYPE_RALLY => "Rally points",
        _ => "Mission",
    }
}

impl From<&FenceError> for MissionResult {
    fn from(e: &FenceError) -> Self {
        match e {
            FenceError::Item(i) => MissionResult::from(i),
            FenceError::Polygon { .. } => MissionResult::InvalidParam1,
            FenceError::ExcludesHome(_) => MissionResult::Invalid,
        }
    }
}

/// Re-request an item after this long without it [s] (PX4 MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT).
pub const ITEM_RETRY_S: f64 = 0.25;
/// Re-requests of one item before the upload is abandoned (QGC's mission retry count).
pub const MAX_ITEM_RETRIES: u32 = 5;
/// A transfer is abandoned after this long without a message from its partner [s]
/// (PX4 MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT).
pub const PROTOCOL_TIMEOUT_S: f64 = 5.0;

/// The protocol's timers, [`Default`] = the constants above. The daemon runs them on its one
/// clock (simulated time); it may lengthen them when the simulation runs much faster than the
/// ground station can answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionTimeouts {
    /// Re-request a missing item after this long [s].
    pub item_retry_s: f64,
    /// Re-requests of one item before giving up.
    pub max_item_retries: u32,
    /// Give up a transfer after this long without a message from the partner [s].
    pub protocol_timeout_s: f64,
}

impl Default for MissionTimeouts {
    fn default() -> Self {
        Self {
            item_retry_s: ITEM_RETRY_S,
            max_item_retries: MAX_ITEM_RETRIES,
            protocol_timeout_s: PROTOCOL_TIMEOUT_S,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Transfer {
    Idle,
    Receiving {
        partner: Endpoint,
        mission_type: u8,
        count: u16,
        /// The items received, as sent (every type).
        raw: Vec<ItemFields>,
        /// The mission items decoded (MISSION_TYPE_MISSION only).
        items: Vec<MissionItem>,
        flagged_current: Option<u16>,
        last_sent_s: f64,
        last_recv_s: f64,
        retries: u32,
    },
    Sending {
        partner: Endpoint,
        mission_type: u8,
        count: u16,
        last_recv_s: f64,
    },
}

/// The mission protocol: the transfer in progress and the run state. The mission store it fills
/// and serves is the vehicle's, borrowed for each call.
#[derive(Clone, Debug)]
pub struct MissionProtocol {
    transfer: Transfer,
    pub(super) run_state: MissionState,
    pub(super) mission_mode: u8,
    /// The last completed upload: partner, mission type, count, time [s], to repeat a lost
    /// final ACK.
    last_upload: Option<(Endpoint, u8, u16, f64)>,
    timeouts: MissionTimeouts,
}

impl Default for MissionProtocol {
    fn default() -> Self {
        Self::new()
    }
}

pub(super) fn text(severity: Severity, s: impl Into<String>) -> Outgoing {
    Outgoing::StatusText(StatusText {
        severity,
        text: s.into(),
    })
}

impl MissionProtocol {
    /// Idle.
    pub fn new() -> Self {
        Self {
            transfer: Transfer::Idle,
            run_state: MissionState::NotStarted,
            mission_mode: MISSION_MODE_UNKNOWN,
            last_upload: None,
            timeouts: MissionTimeouts::default(),
        }
    }

    /// Idle, with other timers.
    pub fn with_timeouts(timeouts: MissionTimeouts) -> Self {
        Self {
            timeouts,
            ..Self::new()
        }
    }

    /// Whether a transfer is in progress.
    pub fn busy(&self) -> bool {
        self.transfer != Transfer::Idle
    }

    /// One received mission message from `from` at `now_s` [s], on the vehicle's `store`.
    pub fn handle(
        &mut self,
        store: &mut impl PlanStore,
        ev: Incoming,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        match ev {
            Incoming::Count(c) => self.on_count(store, c, from, now_s),
            Incoming::Item(it) => self.on_item(store, it, from, now_s),
            Incoming::RequestInt(r) => self.on_request(store, r, true, from, now_s),
            Incoming::Request(r) => self.on_request(store, r, false, from, now_s),
            Incoming::Ack(a) => self.on_ack(a, from),
            Incoming::RequestList(r) => self.on_request_list(store, r, from, now_s),
            Incoming::ClearAll(c) => self.on_clear(store, c, from),
            Incoming::SetCurrent(s) => match self.set_current(store.mission_mut(), s.seq) {
                Ok(out) => out,
                Err(e) => vec![
                    text(Severity::Error, format!("Mission: {e}")),
                    Outgoing::Current(self.mission_current(store.mission())),
                ],
            },
        }
    }

    /// Timeouts: re-request a lost item, abandon a silent transfer (the old mission stays).
    pub fn poll(&mut self, now_s: f64) -> Vec<Outgoing> {
        let to = self.timeouts;
        match &mut self.transfer {
            Transfer::Idle => Vec::new(),
            Transfer::Receiving {
                partner,
                mission_type,
                raw,
                last_sent_s,
                last_recv_s,
                retries,
                ..
            } => {
                let (partner, mt) = (*partner, *mission_type);
                if now_s - *last_recv_s >= to.protocol_timeout_s
                    || (now_s - *last_sent_s >= to.item_retry_s && *retries >= to.max_item_retries)
                {
                    let seq = raw.len();
                    self.transfer = Transfer::Idle;
                    let w = what(mt);
                    return vec![
                        Outgoing::Ack {
                            to: partner,
                            msg: MissionAck::new(MissionResult::OperationCancelled, mt),
                        },
                        text(
                            Severity::Critical,
                            format!(
                                "{w} upload timed out at item {seq}: old {} kept",
                                w.to_lowercase()
                            ),
                        ),
                    ];
                }
                if now_s - *last_sent_s >= to.item_retry_s {
                    *retries += 1;
                    *last_sent_s = now_s;
                    return vec![Outgoing::RequestInt {
                        to: partner,
                        msg: MissionRequestInt {
                            seq: raw.len() as u16,
                            mission_type: mt,
                        },
                    }];
                }
                Vec::new()
            }
            Transfer::Sending { last_recv_s, .. } => {
                if now_s - *last_recv_s >= to.protocol_timeout_s {
                    self.transfer = Transfer::Idle;
                    vec![text(
                        Severity::Warning,
                        "Mission download timed out: no ACK from the partner",
                    )]
                } else {
                    Vec::new()
                }
            }
        }
    }

    fn deny_busy(&self, to: Endpoint, mission_type: u8) -> Vec<Outgoing> {
        vec![
            Outgoing::Ack {
                to,
                msg: MissionAck::new(MissionResult::Denied, mission_type),
            },
            text(
                Severity::Warning,
                "Mission transfer busy with another partner",
            ),
        ]
    }

    fn partner(&self) -> Option<Endpoint> {
        match &self.transfer {
            Transfer::Idle => None,
            Transfer::Receiving { partner, .. } | Transfer::Sending { partner, .. } => {
                Some(*partner)
            }
        }
    }

    fn on_count(
        &mut self,
        store: &mut impl PlanStore,
        c: MissionCount,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        if let Some(p) = self.partner() {
            if p != from {
                return self.deny_busy(from, c.mission_type);
            }
        }
        let supported = match c.mission_type {
            MISSION_TYPE_MISSION => true,
            MISSION_TYPE_FENCE | MISSION_TYPE_RALLY => store.geo().is_some(),
            _ => false,
        };
        if !supported {
            let result = if c.count == 0 {
                MissionResult::Accepted
            } else {
                MissionResult::Unsupported
            };
            return vec![Outgoing::Ack {
                to: from,
                msg: MissionAck::new(result, c.mission_type),
            }];
        }
        // A new count from the transfer partner starts over.
        self.transfer = Transfer::Idle;
        let mt = c.mission_type;
        let max = if mt == MISSION_TYPE_MISSION {
            MAX_ITEMS
        } else {
            geofence::MAX_FENCE_ITEMS
        };
        if c.count as usize > max {
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::NoSpace, mt),
                },
                text(
                    Severity::Error,
                    format!("{} of {} items refused: at most {max}", what(mt), c.count),
                ),
            ];
        }
        if c.count == 0 {
            let mut out = vec![Outgoing::Ack {
                to: from,
                msg: MissionAck::new(MissionResult::Accepted, mt),
            }];
            out.extend(self.clear_type(store, mt));
            return out;
        }
        self.transfer = Transfer::Receiving {
            partner: from,
            mission_type: mt,
            count: c.count,
            raw: Vec::with_capacity(c.count as usize),
            items: Vec::new(),
            flagged_current: None,
            last_sent_s: now_s,
            last_recv_s: now_s,
            retries: 0,
        };
        vec![Outgoing::RequestInt {
            to: from,
            msg: MissionRequestInt {
                seq: 0,
                mission_type: mt,
            },
        }]
    }

    /// Clears the store of `mission_type` (MISSION_TYPE_ALL: every store); what changed.
    fn clear_type(&mut self, store: &mut impl PlanStore, mission_type: u8) -> Vec<Outgoing> {
        let mut out = Vec::new();
        if matches!(mission_type, MISSION_TYPE_MISSION | MISSION_TYPE_ALL) {
            store.mission_mut().clear();
            self.run_state = MissionState::NotStarted;
            out.push(Outgoing::Changed(MissionChange::Cleared));
        }
        if let Some(g) = store.geo() {
            if matches!(mission_type, MISSION_TYPE_FENCE | MISSION_TYPE_ALL) {
                g.fence.clear();
                out.push(Outgoing::Changed(MissionChange::Fence));
            }
            if matches!(mission_type, MISSION_TYPE_RALLY | MISSION_TYPE_ALL) {
                g.rally.clear();
                out.push(Outgoing::Changed(MissionChange::Rally));
            }
        }
        out
    }

    fn on_item(
        &mut self,
        store: &mut impl PlanStore,
        it: MissionItemInt,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        let Transfer::Receiving {
            partner,
            mission_type,
            count,
            raw,
            items,
            flagged_current,
            last_sent_s,
            last_recv_s,
            retries,
        } = &mut self.transfer
        else {
            // Idle (or downloading): the last item again means our final ACK was lost.
            if let Some((p, mt, n, t)) = self.last_upload {
                if p == from
                    && mt == it.mission_type
                    && it.seq + 1 == n
                    && now_s - t < self.timeouts.protocol_timeout_s
                {
                    return vec![Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::Accepted, mt),
                    }];
                }
            }
            if self.partner().is_some_and(|p| p != from) {
                return self.deny_busy(from, it.mission_type);
            }
            return Vec::new();
        };
        if *partner != from {
            return self.deny_busy(from, it.mission_type);
        }
        *last_recv_s = now_s;
        let mt = *mission_type;
        let expected = raw.len() as u16;
        if it.mission_type != mt || it.seq < expected {
            return Vec::new(); // duplicate: the retry timer covers a real loss
        }
        if it.seq > expected {
            *last_sent_s = now_s;
            return vec![Outgoing::RequestInt {
                to: from,
                msg: MissionRequestInt {
                    seq: expected,
                    mission_type: mt,
                },
            }];
        }
        let fields = it.fields();
        let decoded = match mt {
            MISSION_TYPE_FENCE => FenceItem::decode(&fields).map(|_| ()),
            MISSION_TYPE_RALLY => geofence::decode_rally(&fields).map(|_| ()),
            _ => MissionItem::decode(fields).map(|item| items.push(item)),
        };
        let w = what(mt);
        if let Err(e) = decoded {
            self.transfer = Transfer::Idle;
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::from(&e), mt),
                },
                text(
                    Severity::Error,
                    format!("{w} item {}: {e}; old {} kept", it.seq, w.to_lowercase()),
                ),
            ];
        }
        raw.push(fields);
        if it.current != 0 && flagged_current.is_none() {
            *flagged_current = Some(it.seq);
        }
        *retries = 0;
        *last_sent_s = now_s;
        if raw.len() < *count as usize {
            return vec![Outgoing::RequestInt {
                to: from,
                msg: MissionRequestInt {
                    seq: raw.len() as u16,
                    mission_type: mt,
                },
            }];
        }
        let raw = std::mem::take(raw);
        let items = std::mem::take(items);
        let n = *count;
        let cur = flagged_current.unwrap_or(0);
        self.transfer = Transfer::Idle;
        let stored = match (mt, store.geo()) {
            (MISSION_TYPE_FENCE, Some(g)) => g
                .fence
                .replace(raw, g.frame)
                .map(|()| MissionChange::Fence)
                .map_err(|e| (MissionResult::from(&e), e.to_string())),
            (MISSION_TYPE_RALLY, Some(g)) => g
                .rally
                .replace(raw)
                .map(|()| MissionChange::Rally)
                .map_err(|e| (MissionResult::from(&e), e.to_string())),
            _ => store
                .mission_mut()
                .replace(items, cur)
                .map(|()| MissionChange::Replaced)
                .map_err(|e| (MissionResult::from(&e), e.to_string())),
        };
        match stored {
            Err((result, e)) => vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(result, mt),
                },
                text(
                    Severity::Error,
                    format!("{w} refused: {e}; old {} kept", w.to_lowercase()),
                ),
            ],
            Ok(change) => {
                self.last_upload = Some((from, mt, n, now_s));
                let mut out = vec![
                    Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::Accepted, mt),
                    },
                    Outgoing::Changed(change),
                ];
                if change == MissionChange::Replaced {
                    self.run_state = MissionState::NotStarted;
                    out.push(Outgoing::Current(self.mission_current(store.mission())));
                }
                out
            }
        }
    }

    fn on_request_list(
        &mut self,
        store: &mut impl PlanStore,
        r: MissionRequestList,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        match self.partner() {
            Some(p) if p != from => return self.deny_busy(from, r.mission_type),
            // The partner abandons its own upload by asking for the list.
            _ => self.transfer = Transfer::Idle,
        }
        let count = match (r.mission_type, store.geo()) {
            (MISSION_TYPE_MISSION, _) => store.mission().len() as u16,
            (MISSION_TYPE_FENCE, Some(g)) => g.fence.items().len() as u16,
            (MISSION_TYPE_RALLY, Some(g)) => g.rally.items().len() as u16,
            _ => 0,
        };
        if count > 0 {
            self.transfer = Transfer::Sending {
                partner: from,
                mission_type: r.mission_type,
                count,
                last_recv_s: now_s,
            };
        }
        vec![Outgoing::Count {
            to: from,
            msg: MissionCount {
                count,
                mission_type: r.mission_type,
            },
        }]
    }

    fn on_request(
        &mut self,
        store: &mut impl PlanStore,
        r: MissionRequestInt,
        int_form: bool,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        let Transfer::Sending {
            partner,
            mission_type,
            count,
            last_recv_s,
        } = &mut self.transfer
        else {
            if self.partner().is_some_and(|p| p != from) {
                return self.deny_busy(from, r.mission_type);
            }
            return Vec::new(); // no download in progress: ignored like PX4 does
        };
        if *partner != from {
            return self.deny_busy(from, r.mission_type);
        }
        if r.mission_type != *mission_type {
            return Vec::new();
        }
        *last_recv_s = now_s;
        if r.seq >= *count {
            let n = *count;
            self.transfer = Transfer::Idle;
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::InvalidSequence, r.mission_type),
                },
                text(
                    Severity::Error,
                    format!("Mission download: item {} requested of {n}", r.seq),
                ),
            ];
        }
        let mt = r.mission_type;
        let (fields, current) = match (mt, store.geo()) {
            (MISSION_TYPE_FENCE, Some(g)) => (g.fence.items().get(r.seq as usize).copied(), false),
            (MISSION_TYPE_RALLY, Some(g)) => (g.rally.items().get(r.seq as usize).copied(), false),
            _ => {
                let m = store.mission();
                (
                    m.items().get(r.seq as usize).map(|i| i.fields),
                    r.seq == m.current(),
                )
            }
        };
        let Some(fields) = fields else {
            return Vec::new();
        };
        vec![Outgoing::Item {
            to: from,
            msg: MissionItemInt::from_fields(r.seq, &fields, current, mt),
            int_form,
        }]
    }

    fn on_ack(&mut self, a: MissionAck, from: Endpoint) -> Vec<Outgoing> {
        match &self.transfer {
            Transfer::Sending {
                partner,
                mission_type,
                ..
            } if *partner == from && *mission_type == a.mission_type => {
                self.transfer = Transfer::Idle;
            }
            // The partner gives up its upload (CANCELLED, or it cannot answer REQUEST_INT).
            Transfer::Receiving { partner, .. } if *partner == from => {
                self.transfer = Transfer::Idle;
                return vec![text(
                    Severity::Warning,
                    format!(
                        "Mission upload ended by the partner (result {}): old mission kept",
                        a.r#type
                    ),
                )];
            }
            _ => {}
        }
        Vec::new()
    }

    fn on_clear(
        &mut self,
        store: &mut impl PlanStore,
        c: MissionClearAll,
        from: Endpoint,
    ) -> Vec<Outgoing> {
        match self.partner() {
            Some(p) if p != from => return self.deny_busy(from, c.mission_type),
            _ => self.transfer = Transfer::Idle,
        }
        let mut out = vec![Outgoing::Ack {
            to: from,
            msg: MissionAck::new(MissionResult::Accepted, c.mission_type),
        }];
        let cleared = self.clear_type(store, c.mission_type);
        let mission = cleared.contains(&Outgoing::Changed(MissionChange::Cleared));
        out.extend(cleared);
        if mission {
            out.push(Outgoing::Current(self.mission_current(store.mission())));
        }
        out
    }
}
