//! The mission protocol machine over a store of its own (the vehicle's, in the daemon).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use super::*;
use crate::protocol::Endpoint;
use crate::vehicle::mission::item::{
    CMD_DO_JUMP, CMD_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION,
};
use crate::vehicle::mission::{MissionItem, MissionStore};

const GCS: Endpoint = Endpoint {
    system_id: 255,
    component_id: 190,
};
const OTHER: Endpoint = Endpoint {
    system_id: 245,
    component_id: 1,
};

/// The machine and the store it borrows, called as the machine was before the store moved
/// to the vehicle.
struct Harness {
    proto: MissionProtocol,
    store: MissionStore,
}

impl Harness {
    fn new() -> Self {
        Self::with_timeouts(MissionTimeouts::default())
    }
    fn with_timeouts(t: MissionTimeouts) -> Self {
        Self {
            proto: MissionProtocol::with_timeouts(t),
            store: MissionStore::default(),
        }
    }
    fn handle(&mut self, ev: Incoming, from: Endpoint, now_s: f64) -> Vec<Outgoing> {
        self.proto.handle(&mut self.store, ev, from, now_s)
    }
    fn poll(&mut self, now_s: f64) -> Vec<Outgoing> {
        self.proto.poll(now_s)
    }
    fn busy(&self) -> bool {
        self.proto.busy()
    }
    fn store(&self) -> &MissionStore {
        &self.store
    }
    fn mission_current(&self) -> MissionCurrent {
        self.proto.mission_current(&self.store)
    }
    fn set_current(&mut self, seq: u16) -> Result<Vec<Outgoing>, SetCurrentError> {
        self.proto.set_current(&mut self.store, seq)
    }
    fn set_run_state(&mut self, s: MissionState, mode: u8) {
        self.proto.set_run_state(s, mode)
    }
}

/// A waypoint 100 m above home at `lat_e7` (the router's tests use it too).
pub(crate) fn wp(seq: u16, lat_e7: i32) -> MissionItemInt {
    MissionItemInt {
        seq,
        frame: FRAME_GLOBAL_RELATIVE_ALT_INT,
        command: CMD_WAYPOINT,
        current: 0,
        autocontinue: 1,
        param1: f32::NAN,
        param2: f32::NAN,
        param3: f32::NAN,
        param4: f32::NAN,
        x: lat_e7,
        y: 85_455_940,
        z: 100.0,
        mission_type: MISSION_TYPE_MISSION,
    }
}

fn count(n: u16) -> Incoming {
    Incoming::Count(MissionCount {
        count: n,
        mission_type: MISSION_TYPE_MISSION,
    })
}

fn req(seq: u16) -> Outgoing {
    Outgoing::RequestInt {
        to: GCS,
        msg: MissionRequestInt {
            seq,
            mission_type: MISSION_TYPE_MISSION,
        },
    }
}

fn ack(to: Endpoint, r: MissionResult) -> Outgoing {
    Outgoing::Ack {
        to,
        msg: MissionAck::new(r, MISSION_TYPE_MISSION),
    }
}

fn has(out: &[Outgoing], o: &Outgoing) -> bool {
    out.iter().any(|x| x == o)
}

fn upload(m: &mut Harness, items: &[MissionItemInt], t0: f64) -> Vec<Outgoing> {
    let mut out = m.handle(count(items.len() as u16), GCS, t0);
    for (i, it) in items.iter().enumerate() {
        out = m.handle(Incoming::Item(*it), GCS, t0 + 0.01 * (i + 1) as f64);
    }
    out
}

fn lats(m: &Harness) -> Vec<i32> {
    m.store().items().iter().map(|i| i.fields.x).collect()
}

#[test]
fn upload_requests_every_item_with_request_int_then_accepts() {
    let mut m = Harness::new();
    let out = m.handle(count(3), GCS, 0.0);
    assert_eq!(out, vec![req(0)]);
    let out = m.handle(Incoming::Item(wp(0, 473_900_000)), GCS, 0.1);
    assert_eq!(out, vec![req(1)]);
    let out = m.handle(Incoming::Item(wp(1, 473_910_000)), GCS, 0.2);
    assert_eq!(out, vec![req(2)]);
    let out = m.handle(Incoming::Item(wp(2, 473_920_000)), GCS, 0.3);
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
    assert!(has(&out, &Outgoing::Changed(MissionChange::Replaced)));
    assert_eq!(lats(&m), vec![473_900_000, 473_910_000, 473_920_000]);
    assert!(!m.busy());
    assert_eq!(
        m.mission_current().mission_state,
        MissionState::NotStarted as u8
    );
    // Lost final ACK: the last item again gets ACCEPTED again.
    let out = m.handle(Incoming::Item(wp(2, 473_920_000)), GCS, 0.5);
    assert_eq!(out, vec![ack(GCS, MissionResult::Accepted)]);
}

#[test]
fn lost_item_is_re_requested_then_the_upload_completes() {
    let mut m = Harness::new();
    m.handle(count(2), GCS, 0.0);
    m.handle(Incoming::Item(wp(0, 1)), GCS, 0.05);
    // item 1 lost: nothing before the retry timeout, then a re-request.
    assert!(m.poll(0.05 + ITEM_RETRY_S * 0.9).is_empty());
    assert_eq!(m.poll(0.05 + ITEM_RETRY_S), vec![req(1)]);
    assert!(m.poll(0.05 + ITEM_RETRY_S * 1.5).is_empty());
    assert_eq!(m.poll(0.05 + ITEM_RETRY_S * 2.0), vec![req(1)]);
    let out = m.handle(Incoming::Item(wp(1, 2)), GCS, 0.6);
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
    assert_eq!(lats(&m), vec![1, 2]);
}

#[test]
fn timers_can_be_lengthened() {
    let mut m = Harness::with_timeouts(MissionTimeouts {
        item_retry_s: 2.0,
        max_item_retries: 1,
        protocol_timeout_s: 50.0,
    });
    m.handle(count(2), GCS, 0.0);
    assert!(m.poll(1.99).is_empty());
    assert_eq!(m.poll(2.0), vec![req(0)]);
    assert!(m.poll(3.9).is_empty());
    assert!(matches!(m.poll(4.0)[0], Outgoing::Ack { .. }));
    assert!(!m.busy());
}

#[test]
fn duplicate_item_is_ignored_and_out_of_order_re_requests() {
    let mut m = Harness::new();
    m.handle(count(3), GCS, 0.0);
    m.handle(Incoming::Item(wp(0, 1)), GCS, 0.01);
    assert!(m.handle(Incoming::Item(wp(0, 1)), GCS, 0.02).is_empty());
    assert_eq!(m.handle(Incoming::Item(wp(2, 3)), GCS, 0.03), vec![req(1)]);
    m.handle(Incoming::Item(wp(1, 2)), GCS, 0.04);
    let out = m.handle(Incoming::Item(wp(2, 3)), GCS, 0.05);
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
    assert_eq!(lats(&m), vec![1, 2, 3]);
}

#[test]
fn a_second_partner_is_denied_mid_transfer() {
    let mut m = Harness::new();
    m.handle(count(2), GCS, 0.0);
    let out = m.handle(count(5), OTHER, 0.01);
    assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
    let out = m.handle(Incoming::Item(wp(0, 9)), OTHER, 0.02);
    assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
    let out = m.handle(
        Incoming::RequestList(MissionRequestList {
            mission_type: MISSION_TYPE_MISSION,
        }),
        OTHER,
        0.03,
    );
    assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
    // The first partner's transfer is untouched.
    assert_eq!(m.handle(Incoming::Item(wp(0, 1)), GCS, 0.04), vec![req(1)]);
    let out = m.handle(Incoming::Item(wp(1, 2)), GCS, 0.05);
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
    assert_eq!(lats(&m), vec![1, 2]);
}

#[test]
fn timeout_mid_way_keeps_the_old_mission() {
    let mut m = Harness::new();
    upload(&mut m, &[wp(0, 7), wp(1, 8)], 0.0);
    m.handle(count(3), GCS, 1.0);
    m.handle(Incoming::Item(wp(0, 100)), GCS, 1.01);
    let mut t = 1.01;
    let mut requests = 0;
    let mut ended = None;
    while t < 1.01 + 2.0 * PROTOCOL_TIMEOUT_S {
        t += 0.01;
        for o in m.poll(t) {
            match o {
                Outgoing::RequestInt { msg, .. } => {
                    assert_eq!(msg.seq, 1);
                    requests += 1;
                }
                Outgoing::Ack { msg, .. } => {
                    assert_eq!(msg.r#type, MissionResult::OperationCancelled as u8);
                    ended.get_or_insert(t);
                }
                _ => {}
            }
        }
        if ended.is_some() {
            break;
        }
    }
    assert_eq!(requests, MAX_ITEM_RETRIES);
    let t_end = ended.expect("upload abandoned");
    let want = 1.01 + (MAX_ITEM_RETRIES + 1) as f64 * ITEM_RETRY_S;
    // Each re-request goes out on the first 10 ms poll at or after its due time.
    let late_max = (MAX_ITEM_RETRIES + 1) as f64 * 0.0101;
    assert!(
        t_end >= want - 1e-9 && t_end <= want + late_max,
        "{t_end} vs {want}"
    );
    assert!(!m.busy());
    assert_eq!(lats(&m), vec![7, 8]);
}

#[test]
fn unsupported_item_is_refused_and_the_old_mission_kept() {
    let mut m = Harness::new();
    upload(&mut m, &[wp(0, 7)], 0.0);
    let mut land = wp(1, 8);
    land.command = 21; // NAV_LAND
    let out = upload(&mut m, &[wp(0, 1), land, wp(2, 3)][..2], 1.0);
    assert_eq!(out[0], ack(GCS, MissionResult::Unsupported));
    assert!(!m.busy());
    assert_eq!(lats(&m), vec![7]);
    let mut local = wp(0, 1);
    local.frame = 1; // MAV_FRAME_LOCAL_NED
    let out = upload(&mut m, &[local], 2.0);
    assert_eq!(out[0], ack(GCS, MissionResult::UnsupportedFrame));
    let mut jump = wp(1, 0);
    jump.command = CMD_DO_JUMP;
    jump.frame = FRAME_MISSION;
    jump.param1 = 5.0;
    jump.param2 = 1.0;
    let out = upload(&mut m, &[wp(0, 1), jump], 3.0);
    assert_eq!(out[0], ack(GCS, MissionResult::InvalidSequence));
    let mut bad_acc = wp(0, 1);
    bad_acc.param2 = -3.0;
    let out = upload(&mut m, &[bad_acc], 4.0);
    assert_eq!(out[0], ack(GCS, MissionResult::InvalidParam2));
    assert_eq!(lats(&m), vec![7]);
}

#[test]
fn download_serves_items_until_the_ack_and_times_out() {
    let mut m = Harness::new();
    let mut first = wp(0, 11);
    first.current = 1;
    upload(&mut m, &[first, wp(1, 12)], 0.0);
    let list = Incoming::RequestList(MissionRequestList {
        mission_type: MISSION_TYPE_MISSION,
    });
    let out = m.handle(list, GCS, 1.0);
    assert_eq!(
        out,
        vec![Outgoing::Count {
            to: GCS,
            msg: MissionCount {
                count: 2,
                mission_type: MISSION_TYPE_MISSION
            }
        }]
    );
    let r = |seq| MissionRequestInt {
        seq,
        mission_type: MISSION_TYPE_MISSION,
    };
    let out = m.handle(Incoming::RequestInt(r(0)), GCS, 1.1);
    match &out[0] {
        Outgoing::Item { msg, int_form, .. } => {
            assert!(*int_form);
            assert_eq!((msg.seq, msg.x, msg.current), (0, 11, 1));
            assert!(msg.param2.is_nan(), "fields echoed as uploaded");
        }
        o => panic!("{o:?}"),
    }
    // Duplicate request (our item was lost): served again. Plain REQUEST: float form.
    assert_eq!(m.handle(Incoming::RequestInt(r(0)), GCS, 1.2).len(), 1);
    match &m.handle(Incoming::Request(r(1)), GCS, 1.3)[0] {
        Outgoing::Item { msg, int_form, .. } => {
            assert!(!*int_form);
            assert_eq!((msg.seq, msg.x, msg.current), (1, 12, 0));
        }
        o => panic!("{o:?}"),
    }
    // Wrong sender.
    let out = m.handle(Incoming::RequestInt(r(1)), OTHER, 1.35);
    assert_eq!(out[0], ack(OTHER, MissionResult::Denied));
    m.handle(
        Incoming::Ack(MissionAck::new(
            MissionResult::Accepted,
            MISSION_TYPE_MISSION,
        )),
        GCS,
        1.4,
    );
    assert!(!m.busy());
    // A partner that never ACKs: freed after the protocol timeout.
    m.handle(list, GCS, 2.0);
    m.handle(Incoming::RequestInt(r(0)), GCS, 2.1);
    assert!(m.poll(2.1 + PROTOCOL_TIMEOUT_S * 0.99).is_empty());
    assert!(m.busy());
    assert_eq!(m.poll(2.1 + PROTOCOL_TIMEOUT_S).len(), 1);
    assert!(!m.busy());
    // Out of range ends the download.
    m.handle(list, GCS, 10.0);
    let out = m.handle(Incoming::RequestInt(r(2)), GCS, 10.1);
    assert_eq!(out[0], ack(GCS, MissionResult::InvalidSequence));
    assert!(!m.busy());
}

#[test]
fn fence_and_rally_never_hang_a_client() {
    let mut m = Harness::new();
    let out = m.handle(
        Incoming::Count(MissionCount {
            count: 4,
            mission_type: MISSION_TYPE_FENCE,
        }),
        GCS,
        0.0,
    );
    assert_eq!(
        out,
        vec![Outgoing::Ack {
            to: GCS,
            msg: MissionAck::new(MissionResult::Unsupported, MISSION_TYPE_FENCE)
        }]
    );
    let out = m.handle(
        Incoming::RequestList(MissionRequestList {
            mission_type: MISSION_TYPE_RALLY,
        }),
        GCS,
        0.0,
    );
    assert_eq!(
        out,
        vec![Outgoing::Count {
            to: GCS,
            msg: MissionCount {
                count: 0,
                mission_type: MISSION_TYPE_RALLY
            }
        }]
    );
    assert!(!m.busy());
}

#[test]
fn clear_set_current_and_mission_current() {
    let mut m = Harness::new();
    assert_eq!(
        m.mission_current().mission_state,
        MissionState::NoMission as u8
    );
    upload(&mut m, &[wp(0, 1), wp(1, 2), wp(2, 3)], 0.0);
    let out = m.handle(Incoming::SetCurrent(MissionSetCurrent { seq: 2 }), GCS, 1.0);
    assert!(has(&out, &Outgoing::Changed(MissionChange::CurrentSet(2))));
    assert_eq!(m.mission_current().seq, 2);
    let out = m.handle(Incoming::SetCurrent(MissionSetCurrent { seq: 3 }), GCS, 1.1);
    assert!(matches!(out[0], Outgoing::StatusText(_)));
    assert_eq!(m.mission_current().seq, 2);
    assert_eq!(
        m.set_current(7),
        Err(SetCurrentError::NotInMission { seq: 7, count: 3 })
    );
    m.set_run_state(MissionState::Complete, MISSION_MODE_IN_MISSION);
    let c = m.mission_current();
    assert_eq!((c.total, c.mission_state, c.mission_mode), (3, 5, 1));
    let out = m.handle(
        Incoming::ClearAll(MissionClearAll {
            mission_type: MISSION_TYPE_MISSION,
        }),
        GCS,
        2.0,
    );
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
    assert!(m.store().is_empty());
    assert_eq!(
        m.mission_current().mission_state,
        MissionState::NoMission as u8
    );
}

#[test]
fn float_items_convert_to_the_int_form() {
    let it = MissionItemInt::from_float_item(
        0,
        3,
        CMD_WAYPOINT,
        0,
        1,
        [0.0; 4],
        47.397_742,
        8.545_594,
        50.0,
        0,
    );
    // f32 holds 47.397742 to about 2e-6 deg.
    assert!((it.x - 473_977_420).abs() < 30, "{}", it.x);
    assert!((it.y - 85_455_940).abs() < 10, "{}", it.y);
    let bad = MissionItemInt::from_float_item(0, 3, 16, 0, 1, [0.0; 4], f32::NAN, 0.0, 0.0, 0);
    assert!(MissionItem::decode(bad.fields()).is_err());
}

/// The machine over a vehicle's three stores (the autopilot's, in the daemon).
#[derive(Default)]
struct Vehicle {
    proto: MissionProtocol,
    mission: MissionStore,
    fence: crate::vehicle::geofence::FenceStore,
    rally: crate::vehicle::geofence::RallyStore,
    frame: crate::vehicle::frame::Frame,
}

impl Vehicle {
    fn handle(&mut self, ev: Incoming, now_s: f64) -> Vec<Outgoing> {
        let mut stores = PlanStores {
            mission: &mut self.mission,
            fence: &mut self.fence,
            rally: &mut self.rally,
            frame: &self.frame,
        };
        self.proto.handle(&mut stores, ev, GCS, now_s)
    }

    /// Uploads `items` of `mission_type`, answering each request; the last answer.
    fn upload(
        &mut self,
        mission_type: u8,
        items: &[crate::vehicle::mission::ItemFields],
    ) -> Vec<Outgoing> {
        let mut out = self.handle(
            Incoming::Count(MissionCount {
                count: items.len() as u16,
                mission_type,
            }),
            0.0,
        );
        for (seq, f) in items.iter().enumerate() {
            let want = Outgoing::RequestInt {
                to: GCS,
                msg: MissionRequestInt {
                    seq: seq as u16,
                    mission_type,
                },
            };
            assert!(has(&out, &want), "item {seq} not requested: {out:?}");
            let mut it = MissionItemInt::from_fields(seq as u16, f, false, mission_type);
            it.mission_type = mission_type;
            out = self.handle(Incoming::Item(it), 0.01 * (seq + 1) as f64);
        }
        out
    }

    /// Downloads the store of `mission_type`: the items' fields.
    fn download(&mut self, mission_type: u8) -> Vec<crate::vehicle::mission::ItemFields> {
        let out = self.handle(
            Incoming::RequestList(MissionRequestList { mission_type }),
            1.0,
        );
        let [Outgoing::Count { msg, .. }] = &out[..] else {
            panic!("{out:?}")
        };
        assert_eq!(msg.mission_type, mission_type);
        let mut got = Vec::new();
        for seq in 0..msg.count {
            let out = self.handle(
                Incoming::RequestInt(MissionRequestInt { seq, mission_type }),
                1.1,
            );
            let [Outgoing::Item { msg, .. }] = &out[..] else {
                panic!("{out:?}")
            };
            assert_eq!((msg.seq, msg.mission_type), (seq, mission_type));
            got.push(msg.fields());
        }
        self.handle(
            Incoming::Ack(MissionAck::new(MissionResult::Accepted, mission_type)),
            1.2,
        );
        assert!(!self.proto.busy());
        got
    }
}

fn fence_ack(r: MissionResult, mission_type: u8) -> Outgoing {
    Outgoing::Ack {
        to: GCS,
        msg: MissionAck::new(r, mission_type),
    }
}

#[test]
fn fence_and_rally_upload_download_and_clear_beside_the_mission() {
    use crate::vehicle::geofence::tests::{item, ll, square_and_hole};
    use crate::vehicle::geofence::CMD_RALLY_POINT;
    let mut v = Vehicle::default();
    upload_wps(&mut v);
    let fence = square_and_hole(1000.0);
    let out = v.upload(MISSION_TYPE_FENCE, &fence);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::Accepted, MISSION_TYPE_FENCE)
    );
    assert!(has(&out, &Outgoing::Changed(MissionChange::Fence)));
    let rally = vec![item(CMD_RALLY_POINT, 0.0, ll(300.0, 0.0))];
    let out = v.upload(MISSION_TYPE_RALLY, &rally);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::Accepted, MISSION_TYPE_RALLY)
    );
    assert_eq!(v.download(MISSION_TYPE_FENCE), fence);
    assert_eq!(v.download(MISSION_TYPE_RALLY), rally);
    assert_eq!(v.mission.len(), 2, "the mission is untouched");
    assert_eq!(v.fence.fence().polygons.len(), 1);
    // Clearing the fence leaves the rest; ALL clears everything.
    let out = v.handle(
        Incoming::ClearAll(MissionClearAll {
            mission_type: MISSION_TYPE_FENCE,
        }),
        2.0,
    );
    assert_eq!(
        out,
        vec![
            fence_ack(MissionResult::Accepted, MISSION_TYPE_FENCE),
            Outgoing::Changed(MissionChange::Fence)
        ]
    );
    assert!(v.fence.items().is_empty());
    assert_eq!((v.rally.items().len(), v.mission.len()), (1, 2));
    v.handle(
        Incoming::ClearAll(MissionClearAll {
            mission_type: MISSION_TYPE_ALL,
        }),
        2.1,
    );
    assert!(v.rally.items().is_empty() && v.mission.is_empty());
}

fn upload_wps(v: &mut Vehicle) {
    let items = [wp(0, 473_900_000), wp(1, 473_910_000)].map(|w| w.fields());
    let out = v.upload(MISSION_TYPE_MISSION, &items);
    assert_eq!(out[0], ack(GCS, MissionResult::Accepted));
}

#[test]
fn a_bad_fence_is_refused_with_its_result_and_the_old_one_kept() {
    use crate::vehicle::geofence::tests::{item, ll, square_and_hole};
    use crate::vehicle::geofence::{CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_POLYGON_INCLUSION};
    let mut v = Vehicle::default();
    let good = square_and_hole(1000.0);
    v.upload(MISSION_TYPE_FENCE, &good);
    let text_has = |out: &[Outgoing], needle: &str| {
        out.iter()
            .any(|o| matches!(o, Outgoing::StatusText(t) if t.text.contains(needle)))
    };
    // Home outside the only inclusion circle: refused at the end, with the reason.
    let away = [item(CMD_FENCE_CIRCLE_INCLUSION, 100.0, ll(3000.0, 0.0))];
    let out = v.upload(MISSION_TYPE_FENCE, &away);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::Invalid, MISSION_TYPE_FENCE)
    );
    assert!(
        text_has(&out, "home is outside every inclusion zone"),
        "{out:?}"
    );
    // A polygon that stops short of its count.
    let short = [
        item(CMD_FENCE_POLYGON_INCLUSION, 4.0, ll(-1000.0, -1000.0)),
        item(CMD_FENCE_POLYGON_INCLUSION, 4.0, ll(-1000.0, 1000.0)),
        item(CMD_FENCE_POLYGON_INCLUSION, 4.0, ll(1000.0, 1000.0)),
    ];
    let out = v.upload(MISSION_TYPE_FENCE, &short);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::InvalidParam1, MISSION_TYPE_FENCE)
    );
    // A zero radius is refused as the item arrives.
    let zero = [item(CMD_FENCE_CIRCLE_INCLUSION, 0.0, ll(0.0, 0.0))];
    let out = v.upload(MISSION_TYPE_FENCE, &zero);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::InvalidParam1, MISSION_TYPE_FENCE)
    );
    // A waypoint is not a fence item.
    let out = v.upload(MISSION_TYPE_FENCE, &[wp(0, 473_900_000).fields()]);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::Unsupported, MISSION_TYPE_FENCE)
    );
    assert_eq!(
        v.download(MISSION_TYPE_FENCE),
        good,
        "the old fence is kept"
    );
    // A rally point with an infinite altitude.
    let mut bad = item(crate::vehicle::geofence::CMD_RALLY_POINT, 0.0, ll(0.0, 0.0));
    bad.z = f32::INFINITY;
    let out = v.upload(MISSION_TYPE_RALLY, &[bad]);
    assert_eq!(
        out[0],
        fence_ack(MissionResult::InvalidParam7, MISSION_TYPE_RALLY)
    );
    assert!(v.rally.items().is_empty());
}
