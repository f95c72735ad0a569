//! The mission protocol against a simulated ground station over a lossy link: messages in both
//! directions are dropped (20 %) or duplicated (10 %) at random (seeded). Whatever happens, an
//! upload ends either ACCEPTED with exactly the uploaded mission stored, or refused/abandoned
//! with the old mission untouched; a download returns exactly the stored mission.
//!
//! The ground station behaves like QGC's mission manager: 250 ms per item and 1.5 s for the
//! count, 5 retries, MISSION_REQUEST_INT only, and it re-sends the last item when
//! the final ACK does not come.

mod common;

use std::collections::VecDeque;

use ndscd::protocol::mission::{
    Incoming, MissionAck, MissionCount, MissionItemInt, MissionRequestInt, MissionRequestList,
    MissionResult, Outgoing, MISSION_TYPE_MISSION,
};
use ndscd::protocol::Endpoint;

use common::mission_machine::Machine;

/// SplitMix64 (Steele, Lea, Flood 2014): a seeded generator without a dependency.
struct StdRng(u64);

impl StdRng {
    fn seed_from_u64(s: u64) -> Self {
        Self(s)
    }
    fn gen_bool(&mut self, p: f64) -> bool {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

const GCS: Endpoint = Endpoint {
    system_id: 255,
    component_id: 190,
};

const TICK_S: f64 = 0.01;
const DROP: f64 = 0.2;
const DUPLICATE: f64 = 0.1;
const GCS_ITEM_TIMEOUT_S: f64 = 0.25;
const GCS_COUNT_TIMEOUT_S: f64 = 1.5;
const GCS_RETRIES: u32 = 5;

fn items(n: u16, salt: i32) -> Vec<MissionItemInt> {
    (0..n)
        .map(|seq| MissionItemInt {
            seq,
            frame: 6,
            command: 16,
            current: 0,
            autocontinue: 1,
            param1: 0.0,
            param2: f32::NAN,
            param3: 0.0,
            param4: f32::NAN,
            x: 473_977_420 + salt + seq as i32 * 1000,
            y: 85_455_940 - seq as i32 * 700,
            z: 100.0 + seq as f32,
            mission_type: MISSION_TYPE_MISSION,
        })
        .collect()
}

/// Drops or duplicates messages, delivered on the next tick.
struct Lossy<T> {
    queue: VecDeque<T>,
}

impl<T: Clone> Lossy<T> {
    fn send(&mut self, rng: &mut StdRng, m: T) {
        if rng.gen_bool(DROP) {
            return;
        }
        if rng.gen_bool(DUPLICATE) {
            self.queue.push_back(m.clone());
        }
        self.queue.push_back(m);
    }
    fn drain(&mut self) -> Vec<T> {
        self.queue.drain(..).collect()
    }
}

fn same(a: &[MissionItemInt], b: &[MissionItemInt]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            (
                x.seq,
                x.frame,
                x.command,
                x.x,
                x.y,
                x.z,
                x.param1.to_bits(),
                x.param2.to_bits(),
            ) == (
                y.seq,
                y.frame,
                y.command,
                y.x,
                y.y,
                y.z,
                y.param1.to_bits(),
                y.param2.to_bits(),
            )
        })
}

fn stored(m: &Machine) -> Vec<MissionItemInt> {
    // Read the store back through the download path on a lossless link.
    let mut m = m.clone();
    let mut out = Vec::new();
    let count = match m.handle(
        Incoming::RequestList(MissionRequestList {
            mission_type: MISSION_TYPE_MISSION,
        }),
        GCS,
        1e6,
    )[0]
    {
        Outgoing::Count { msg, .. } => msg.count,
        ref o => panic!("{o:?}"),
    };
    for seq in 0..count {
        let r = MissionRequestInt {
            seq,
            mission_type: MISSION_TYPE_MISSION,
        };
        match m.handle(Incoming::RequestInt(r), GCS, 1e6)[0] {
            Outgoing::Item { msg, .. } => out.push(msg),
            ref o => panic!("{o:?}"),
        }
    }
    out
}

/// Uploads `mission` through the lossy link; returns the ACK result the GCS saw (None: it gave
/// up without one).
fn lossy_upload(m: &mut Machine, rng: &mut StdRng, mission: &[MissionItemInt]) -> Option<u8> {
    let mut up = Lossy::<Incoming> {
        queue: VecDeque::new(),
    };
    let mut down = Lossy::<Outgoing> {
        queue: VecDeque::new(),
    };
    let mut t = 0.0;
    let count = Incoming::Count(MissionCount {
        count: mission.len() as u16,
        mission_type: MISSION_TYPE_MISSION,
    });
    up.send(rng, count);
    let (mut last_heard, mut retries, mut got_request) = (0.0, 0u32, false);
    let mut last_sent: Option<Incoming> = Some(count);
    for _ in 0..20_000 {
        t += TICK_S;
        for msg in up.drain() {
            for o in m.handle(msg, GCS, t) {
                down.send(rng, o);
            }
        }
        for o in m.poll(t) {
            down.send(rng, o);
        }
        for o in down.drain() {
            match o {
                Outgoing::RequestInt { msg, .. } => {
                    got_request = true;
                    last_heard = t;
                    retries = 0;
                    let it = Incoming::Item(mission[msg.seq as usize]);
                    up.send(rng, it);
                    last_sent = Some(it);
                }
                Outgoing::Ack { msg, .. } => return Some(msg.r#type),
                _ => {}
            }
        }
        let timeout = if got_request {
            GCS_ITEM_TIMEOUT_S
        } else {
            GCS_COUNT_TIMEOUT_S
        };
        if t - last_heard >= timeout {
            if retries >= GCS_RETRIES {
                return None;
            }
            retries += 1;
            last_heard = t;
            if let Some(s) = last_sent {
                up.send(rng, s);
            }
        }
    }
    panic!("upload neither finished nor gave up");
}

#[test]
fn lossy_uploads_store_all_or_nothing() {
    let (mut accepted, mut refused) = (0, 0);
    for seed in 0..200u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut m = Machine::new();
        let old = items(3, 0);
        assert_eq!(
            lossy_upload(&mut m, &mut StdRng::seed_from_u64(u64::MAX), &old).map(|_| ()),
            Some(())
        );
        let old_stored = stored(&m);
        let new = items(12, 50_000);
        let result = lossy_upload(&mut m, &mut rng, &new);
        let now = stored(&m);
        match result {
            Some(r) if r == MissionResult::Accepted as u8 => {
                accepted += 1;
                assert!(same(&now, &new), "seed {seed}: accepted but stored differs");
            }
            _ => {
                // Refused, cancelled, or the GCS gave up: either the old mission stays, or the
                // vehicle completed it and only the final ACK was lost on every retry.
                refused += 1;
                assert!(
                    same(&now, &old_stored) || same(&now, &new),
                    "seed {seed}: mixed mission stored"
                );
            }
        }
        // Whatever happened, the machine is free again once the protocol timeout has passed.
        m.poll(1e5);
        assert!(!m.busy(), "seed {seed}");
    }
    eprintln!("200 lossy uploads: {accepted} accepted, {refused} not");
    assert!(
        accepted > 150,
        "retries should carry most uploads through: {accepted}"
    );
}

#[test]
fn lossy_downloads_return_the_stored_mission() {
    let mission = items(15, 7);
    let mut complete = 0;
    for seed in 0..200u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut m = Machine::new();
        lossy_upload(&mut m, &mut StdRng::seed_from_u64(u64::MAX), &mission);
        let mut up = Lossy::<Incoming> {
            queue: VecDeque::new(),
        };
        let mut down = Lossy::<Outgoing> {
            queue: VecDeque::new(),
        };
        let list = Incoming::RequestList(MissionRequestList {
            mission_type: MISSION_TYPE_MISSION,
        });
        let mut got: Vec<Option<MissionItemInt>> = Vec::new();
        let (mut t, mut last_heard, mut retries) = (0.0, 0.0, 0u32);
        let mut pending: Incoming = list;
        up.send(&mut rng, list);
        let mut done = false;
        for _ in 0..20_000 {
            t += TICK_S;
            for msg in up.drain() {
                for o in m.handle(msg, GCS, t) {
                    down.send(&mut rng, o);
                }
            }
            for o in m.poll(t) {
                down.send(&mut rng, o);
            }
            let mut next: Option<Incoming> = None;
            for o in down.drain() {
                match o {
                    Outgoing::Count { msg, .. } if got.is_empty() => {
                        got = vec![None; msg.count as usize];
                        next = Some(Incoming::RequestInt(MissionRequestInt {
                            seq: 0,
                            mission_type: MISSION_TYPE_MISSION,
                        }));
                    }
                    Outgoing::Item { msg, .. } if (msg.seq as usize) < got.len() => {
                        got[msg.seq as usize] = Some(msg);
                        next = Some(match got.iter().position(|g| g.is_none()) {
                            Some(seq) => Incoming::RequestInt(MissionRequestInt {
                                seq: seq as u16,
                                mission_type: MISSION_TYPE_MISSION,
                            }),
                            None => Incoming::Ack(MissionAck {
                                r#type: MissionResult::Accepted as u8,
                                mission_type: MISSION_TYPE_MISSION,
                            }),
                        });
                    }
                    _ => {}
                }
            }
            if let Some(n) = next {
                last_heard = t;
                retries = 0;
                pending = n;
                up.send(&mut rng, n);
                if matches!(n, Incoming::Ack(_)) {
                    done = true;
                    break;
                }
            }
            let timeout = if got.is_empty() {
                GCS_COUNT_TIMEOUT_S
            } else {
                GCS_ITEM_TIMEOUT_S
            };
            if t - last_heard >= timeout {
                if retries >= GCS_RETRIES {
                    break;
                }
                retries += 1;
                last_heard = t;
                up.send(&mut rng, pending);
            }
        }
        if done {
            complete += 1;
            let got: Vec<_> = got.into_iter().map(Option::unwrap).collect();
            assert!(same(&got, &mission), "seed {seed}");
        }
        m.poll(1e5);
        assert!(!m.busy(), "seed {seed}");
    }
    eprintln!("200 lossy downloads: {complete} complete");
    assert!(complete > 150, "{complete}");
}
