//! The mission transfer machine: upload, download and clear, one transfer at a time, with the
//! retry and silence timeouts. It fills and reads the vehicle's mission store, which it borrows.

use super::messages::*;
use crate::protocol::{Endpoint, Severity, StatusText};
use crate::vehicle::mission::{MissionItem, MissionStore, MAX_ITEMS};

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
        count: u16,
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
    /// The last completed upload: partner, count, time [s], to repeat a lost final ACK.
    last_upload: Option<(Endpoint, u16, f64)>,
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
        store: &mut MissionStore,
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
            Incoming::SetCurrent(s) => match self.set_current(store, s.seq) {
                Ok(out) => out,
                Err(e) => vec![
                    text(Severity::Error, format!("Mission: {e}")),
                    Outgoing::Current(self.mission_current(store)),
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
                items,
                last_sent_s,
                last_recv_s,
                retries,
                ..
            } => {
                let partner = *partner;
                if now_s - *last_recv_s >= to.protocol_timeout_s
                    || (now_s - *last_sent_s >= to.item_retry_s && *retries >= to.max_item_retries)
                {
                    let seq = items.len();
                    self.transfer = Transfer::Idle;
                    return vec![
                        Outgoing::Ack {
                            to: partner,
                            msg: MissionAck::new(
                                MissionResult::OperationCancelled,
                                MISSION_TYPE_MISSION,
                            ),
                        },
                        text(
                            Severity::Critical,
                            format!("Mission upload timed out at item {seq}: old mission kept"),
                        ),
                    ];
                }
                if now_s - *last_sent_s >= to.item_retry_s {
                    *retries += 1;
                    *last_sent_s = now_s;
                    return vec![Outgoing::RequestInt {
                        to: partner,
                        msg: MissionRequestInt {
                            seq: items.len() as u16,
                            mission_type: MISSION_TYPE_MISSION,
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
        store: &mut MissionStore,
        c: MissionCount,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        if let Some(p) = self.partner() {
            if p != from {
                return self.deny_busy(from, c.mission_type);
            }
        }
        if c.mission_type != MISSION_TYPE_MISSION {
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
        if c.count as usize > MAX_ITEMS {
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::NoSpace, c.mission_type),
                },
                text(
                    Severity::Error,
                    format!("Mission of {} items refused: at most {MAX_ITEMS}", c.count),
                ),
            ];
        }
        if c.count == 0 {
            store.clear();
            self.run_state = MissionState::NotStarted;
            return vec![
                Outgoing::Ack {
                    to: from,
                    msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
                },
                Outgoing::Changed(MissionChange::Cleared),
            ];
        }
        self.transfer = Transfer::Receiving {
            partner: from,
            count: c.count,
            items: Vec::with_capacity(c.count as usize),
            flagged_current: None,
            last_sent_s: now_s,
            last_recv_s: now_s,
            retries: 0,
        };
        vec![Outgoing::RequestInt {
            to: from,
            msg: MissionRequestInt {
                seq: 0,
                mission_type: MISSION_TYPE_MISSION,
            },
        }]
    }

    fn on_item(
        &mut self,
        store: &mut MissionStore,
        it: MissionItemInt,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        let Transfer::Receiving {
            partner,
            count,
            items,
            flagged_current,
            last_sent_s,
            last_recv_s,
            retries,
        } = &mut self.transfer
        else {
            // Idle (or downloading): the last item again means our final ACK was lost.
            if let Some((p, n, t)) = self.last_upload {
                if p == from && it.seq + 1 == n && now_s - t < self.timeouts.protocol_timeout_s {
                    return vec![Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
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
        let expected = items.len() as u16;
        if it.mission_type != MISSION_TYPE_MISSION || it.seq < expected {
            return Vec::new(); // duplicate: the retry timer covers a real loss
        }
        if it.seq > expected {
            *last_sent_s = now_s;
            return vec![Outgoing::RequestInt {
                to: from,
                msg: MissionRequestInt {
                    seq: expected,
                    mission_type: MISSION_TYPE_MISSION,
                },
            }];
        }
        match MissionItem::decode(it.fields()) {
            Err(e) => {
                self.transfer = Transfer::Idle;
                vec![
                    Outgoing::Ack {
                        to: from,
                        msg: MissionAck::new(MissionResult::from(&e), MISSION_TYPE_MISSION),
                    },
                    text(
                        Severity::Error,
                        format!("Mission item {}: {e}; old mission kept", it.seq),
                    ),
                ]
            }
            Ok(item) => {
                items.push(item);
                if it.current != 0 && flagged_current.is_none() {
                    *flagged_current = Some(it.seq);
                }
                *retries = 0;
                *last_sent_s = now_s;
                if items.len() < *count as usize {
                    return vec![Outgoing::RequestInt {
                        to: from,
                        msg: MissionRequestInt {
                            seq: items.len() as u16,
                            mission_type: MISSION_TYPE_MISSION,
                        },
                    }];
                }
                let items = std::mem::take(items);
                let n = *count;
                let cur = flagged_current.unwrap_or(0);
                self.transfer = Transfer::Idle;
                match store.replace(items, cur) {
                    Err(e) => vec![
                        Outgoing::Ack {
                            to: from,
                            msg: MissionAck::new(MissionResult::from(&e), MISSION_TYPE_MISSION),
                        },
                        text(Severity::Error, format!("Mission: {e}; old mission kept")),
                    ],
                    Ok(()) => {
                        self.run_state = MissionState::NotStarted;
                        self.last_upload = Some((from, n, now_s));
                        vec![
                            Outgoing::Ack {
                                to: from,
                                msg: MissionAck::new(MissionResult::Accepted, MISSION_TYPE_MISSION),
                            },
                            Outgoing::Changed(MissionChange::Replaced),
                            Outgoing::Current(self.mission_current(store)),
                        ]
                    }
                }
            }
        }
    }

    fn on_request_list(
        &mut self,
        store: &MissionStore,
        r: MissionRequestList,
        from: Endpoint,
        now_s: f64,
    ) -> Vec<Outgoing> {
        match self.partner() {
            Some(p) if p != from => return self.deny_busy(from, r.mission_type),
            // The partner abandons its own upload by asking for the list.
            _ => self.transfer = Transfer::Idle,
        }
        let count = if r.mission_type == MISSION_TYPE_MISSION {
            store.len() as u16
        } else {
            0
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
        store: &MissionStore,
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
        let Some(item) = store.items().get(r.seq as usize) else {
            return Vec::new();
        };
        vec![Outgoing::Item {
            to: from,
            msg: MissionItemInt::from_fields(r.seq, &item.fields, r.seq == store.current()),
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
        store: &mut MissionStore,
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
        if matches!(c.mission_type, MISSION_TYPE_MISSION | MISSION_TYPE_ALL) {
            store.clear();
            self.run_state = MissionState::NotStarted;
            out.push(Outgoing::Changed(MissionChange::Cleared));
            out.push(Outgoing::Current(self.mission_current(store)));
        }
        out
    }
}
