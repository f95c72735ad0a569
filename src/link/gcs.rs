//! The ground links (I/O): the GCS link (QGroundControl, MAVProxy, pymavlink; default bind
//! 127.0.0.1:18570, telemetry to 127.0.0.1:14550) and the API link (MAVSDK, offboard scripts;
//! bind 127.0.0.1:14580, to 127.0.0.1:14540). Each also answers every peer that sends it a valid
//! frame ([`Peers`]).
//!
//! One tokio task owns both sockets, so the control loop never waits on the network: it talks
//! to the task through two bounded queues ([`GcsHandle::inbound`], [`GcsHandle::outbound`]),
//! polled without blocking at each tick; when a queue is full the newest item is dropped and
//! counted. Every datagram is decoded on its own ([`AsyncMavSocket`]: malformed, bad-CRC and
//! unknown frames counted and dropped; on Linux a datagram whose first frame is not even framed
//! is dropped by the kernel before it is queued, counted as `kernel_drop`); MAVLink 1 input is
//! accepted, output is always MAVLink 2 from sysid 1, compid 1. Under a flood a link leaves the
//! reactor and what queued is read when the task wakes for the loop's next batch (a tick's
//! messages; [`GROUND_BACKSTOP`] when none comes), so the flood costs no wake-ups of its own
//! (the fleet's links, [`start_fleet`], are neither paced nor filtered).
//!
//! With a [`GroundTlog`] every frame the GCS link sends or receives is logged as it goes
//! (the API link is not logged: it carries the same telemetry).
//!
//! The heartbeat is the one message on the wall clock: besides those the session sends on the
//! loop's clock (1 Hz simulated, and at once on a mode change), the task sends the latest
//! heartbeat whenever a wall-clock second passed without one, so a slow or stalled loop never
//! makes QGC (3.5 s) or MAVSDK (3 s) declare the link lost.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::MessageData;
use ndsc_link::{mav, AsyncMavSocket, DecodeError, FrameAt, LinkStats};
use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use super::translate::{self, Geo, Wire};
use crate::logs::GroundTlog;
use crate::protocol::identity::HeartbeatInfo;
use crate::protocol::mission::MissionCurrent;
use crate::protocol::router::{GroundIn, LinkId, Out, Route};
use crate::protocol::streams::Telemetry;
use crate::protocol::{Endpoint, OURS};

/// The GCS link's id.
pub const GCS: LinkId = 0;
/// The API link's id.
pub const API: LinkId = 1;
/// Inbound queue length [messages].
pub const INBOUND_QUEUE: usize = 4096;
/// Outbound queue length [batches, one per tick at most].
pub const OUTBOUND_QUEUE: usize = 1024;
/// Largest datagram we build [bytes] (several frames per datagram, as PX4 does).
pub const DATAGRAM_BUDGET: usize = 1400;
/// Under a flood the ground links wake at most once per this long
/// ([`AsyncMavSocket::pace_wake_ups`]): one control period at the default 250 Hz, the most
/// a message then waits beyond its tick.
pub const GROUND_WAKE_GAP: Duration = Duration::from_millis(4);
/// A parked ground link is read when the loop's batch of a tick arrives (the task is awake
/// then anyway), so under a flood the links cost no wake-up of their own; its own timer
/// ([`AsyncMavSocket::pace_wake_ups_read_by_owner`]) waits this long after the last read, for
/// when no batches come (a loop that stalled or has nothing to send).
pub const GROUND_BACKSTOP: Duration = Duration::from_millis(8);

/// Addresses of the ground links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GcsAddrs {
    pub gcs_bind: SocketAddr,
    pub gcs_remote: Option<SocketAddr>,
    pub api_bind: SocketAddr,
    pub api_remote: Option<SocketAddr>,
    /// MAVLink 2 signing key: when set, vehicle-changing messages must be signed with it
    /// ([`super::signing`]).
    pub signing_key: Option<[u8; 32]>,
}

/// A message from the ground, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct Inbound {
    pub link: LinkId,
    pub from: Endpoint,
    pub msg: GroundIn,
}

/// What one control tick sends.
#[derive(Clone, Debug)]
pub struct OutBatch {
    /// The telemetry the streams in `msgs` are encoded from.
    pub telemetry: Option<Telemetry>,
    /// Frame origin and home (also used to decode positions of incoming messages).
    pub geo: Geo,
    /// MISSION_CURRENT as it stands.
    pub mission_current: MissionCurrent,
    /// The messages and their routes.
    pub msgs: Vec<(Route, Out)>,
    /// The system id of the vehicle the batch is from (1 unless in a fleet).
    pub system_id: u8,
}

/// Counters of both links.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GcsStats {
    pub gcs: LinkStats,
    pub api: LinkStats,
    /// Inbound messages dropped because the loop's queue was full.
    pub inbound_dropped: u64,
    /// Outbound batches dropped because the task's queue was full.
    pub outbound_dropped: u64,
    /// Heartbeats sent by the wall-clock timer.
    pub wall_heartbeats: u64,
    /// Vehicle-changing messages refused for a missing or wrong signature (signing on).
    pub unsigned_refused: u64,
}

impl GcsStats {
    /// One line for the end of a run.
    pub fn summary(&self) -> String {
        format!(
            "gcs link: {} | api link: {} | queue drops in={} out={} wall heartbeats={} unsigned refused={}",
            self.gcs.summary(),
            self.api.summary(),
            self.inbound_dropped,
            self.outbound_dropped,
            self.wall_heartbeats,
            self.unsigned_refused
        )
    }
}

/// The loop's end of the links.
pub struct GcsHandle {
    /// Decoded messages from the ground.
    pub inbound: mpsc::Receiver<Inbound>,
    /// Batches to send.
    pub outbound: mpsc::Sender<OutBatch>,
    /// Bound addresses.
    pub gcs_addr: SocketAddr,
    pub api_addr: SocketAddr,
    /// Counters (shared with the task).
    pub stats: Arc<Mutex<GcsStats>>,
}

impl GcsHandle {
    /// Queues a batch without waiting; a full queue drops it (counted).
    pub fn send(&self, b: OutBatch) {
        if self.outbound.try_send(b).is_err() {
            if let Ok(mut s) = self.stats.lock() {
                s.outbound_dropped += 1;
            }
        }
    }
}

async fn bind_or_ephemeral(addr: SocketAddr, what: &str) -> io::Result<UdpSocket> {
    match UdpSocket::bind(addr).await {
        Ok(s) => Ok(s),
        Err(e) if e.kind() == io::ErrorKind::AddrInUse && addr.port() != 0 => {
            let mut any = addr;
            any.set_port(0);
            let s = UdpSocket::bind(any).await?;
            tracing::warn!(
                "{what} address {addr} is in use (another ndscd?); bound {} instead",
                s.local_addr()?
            );
            Ok(s)
        }
        Err(e) => Err(e),
    }
}

struct Link {
    id: LinkId,
    sock: AsyncMavSocket,
    remote: Option<SocketAddr>,
    /// The frames of the last datagram (reused).
    frames: Vec<FrameAt>,
    /// The log of this link's frames, both directions.
    tlog: Option<GroundTlog>,
}

impl Link {
    fn destinations(&self) -> Vec<SocketAddr> {
        let mut d: Vec<SocketAddr> = self.remote.into_iter().collect();
        d.extend(
            self.sock
                .peers()
                .all()
                .iter()
                .filter(|a| Some(**a) != self.remote),
        );
        d
    }

    fn send_frames(&mut self, wires: &[Wire]) {
        if wires.is_empty() {
            return;
        }
        let dests = self.destinations();
        if dests.is_empty() {
            return;
        }
        let mut dgram = Vec::with_capacity(DATAGRAM_BUDGET + 300);
        let mut n = 0;
        for wire in wires {
            let before = dgram.len();
            wire.encode(&mut self.sock.encoder, &mut dgram);
            if let (Some(t), Some(f)) = (self.tlog.as_mut(), dgram.get(before..)) {
                t.frame(f);
            }
            if dgram.len() > DATAGRAM_BUDGET && before > 0 {
                // this frame starts the next datagram
                self.flush(&dests, dgram.get(..before).unwrap_or_default(), n);
                dgram.drain(..before);
                n = 0;
            }
            n += 1;
        }
        self.flush(&dests, &dgram, n);
    }

    /// Takes in the datagram `info` received: logs its frames, drops protected ones without a
    /// valid signature (signing on, counted in `unsigned_refused`), hand-decodes a command
    /// outside the dialect, and gives each frame (or that command) to `each`.
    fn receive(
        &mut self,
        info: ndsc_link::RecvInfo,
        verifier: Option<&super::signing::Verifier>,
        unsigned_refused: &mut u64,
        mut each: impl FnMut(Decoded<'_>),
    ) {
        let datagram = self.sock.datagram();
        if let Some(t) = self.tlog.as_mut() {
            for f in &self.frames {
                if let Some(b) = datagram.get(f.span.clone()) {
                    t.frame(b);
                }
            }
        }
        // A command whose MAV_CMD the dialect lacks fails to parse after its CRC passed:
        // decode it by hand so it gets its UNSUPPORTED. It starts where the decoded frames end
        // (unless frames of unknown messages were skipped).
        let mut extra = None;
        if let Some(DecodeError::BadPayload { msgid }) = info.error {
            let command_msg =
                msgid == mav::COMMAND_LONG_DATA::ID || msgid == mav::COMMAND_INT_DATA::ID;
            if command_msg && info.unknown == 0 {
                let off = self.frames.last().map_or(0, |f| f.span.end);
                let bytes = datagram.get(off..).unwrap_or_default();
                // a command: needs the signature when signing is on
                if verifier.is_some_and(|v| !v.verify(bytes)) {
                    *unsigned_refused += 1;
                } else {
                    extra = translate::decode_unknown_command(bytes);
                }
            }
        }
        let extra_peer = extra.is_some();
        for f in &self.frames {
            let refused = verifier.is_some_and(|v| {
                super::signing::protected(&f.msg)
                    && !v.verify(datagram.get(f.span.clone()).unwrap_or_default())
            });
            if refused {
                *unsigned_refused += 1;
                continue;
            }
            each(Decoded::Frame(&f.header, &f.msg));
        }
        if let Some((from, msg)) = extra {
            each(Decoded::Extra(from, msg));
        }
        self.frames.clear();
        if extra_peer {
            // the socket remembers senders of decoded frames; this one too
            self.sock.note_peer(info.from);
        }
    }

    fn flush(&mut self, dests: &[SocketAddr], dgram: &[u8], frames: usize) {
        if dgram.is_empty() {
            return;
        }
        for d in dests {
            // Nobody listening (ICMP), or the socket buffer full: telemetry is lossy (counted).
            let _ = self.sock.try_send_encoded(dgram, frames, *d);
        }
    }
}

/// One frame of a datagram, or a command outside the dialect decoded by hand.
enum Decoded<'a> {
    Frame(&'a mavlink::MavHeader, &'a mav::MavMessage),
    Extra(Endpoint, GroundIn),
}

/// A batch's messages as frames for the GCS link (0) and the API link (1), by their routes;
/// the newest heartbeat in it becomes `hb` (sent at `last_hb`).
fn route_batch(batch: &OutBatch, hb: &mut HeartbeatInfo, last_hb: &mut Instant) -> [Vec<Wire>; 2] {
    let mut per_link: [Vec<Wire>; 2] = [Vec::new(), Vec::new()];
    for (route, o) in &batch.msgs {
        if let Out::Heartbeat(h) = o {
            *hb = *h;
            *last_hb = Instant::now();
        }
        let w = translate::encode(
            o,
            batch.telemetry.as_ref(),
            &batch.geo,
            &batch.mission_current,
        );
        match route {
            Route::All => {
                per_link[0].extend(w.iter().cloned());
                per_link[1].extend(w);
            }
            Route::Link(i) => {
                if let Some(v) = per_link.get_mut((*i as usize).min(1)) {
                    v.extend(w);
                }
            }
        }
    }
    per_link
}

/// Binds both links and starts their task. A busy default port falls back to an ephemeral
/// one (said on stderr; the printed address line tells the truth). `first` is the heartbeat
/// sent until the loop produces one.
pub async fn start(addrs: GcsAddrs, first: HeartbeatInfo, geo: Geo) -> io::Result<GcsHandle> {
    start_logged(addrs, first, geo, None).await
}

/// As [`start`], logging the GCS link's frames to `tlog`.
pub async fn start_logged(
    addrs: GcsAddrs,
    first: HeartbeatInfo,
    geo: Geo,
    tlog: Option<GroundTlog>,
) -> io::Result<GcsHandle> {
    let gcs = bind_or_ephemeral(addrs.gcs_bind, "GCS link").await?;
    let api = bind_or_ephemeral(addrs.api_bind, "API link").await?;
    let (in_tx, in_rx) = mpsc::channel(INBOUND_QUEUE);
    let (out_tx, out_rx) = mpsc::channel(OUTBOUND_QUEUE);
    let stats = Arc::new(Mutex::new(GcsStats::default()));
    let handle = GcsHandle {
        inbound: in_rx,
        outbound: out_tx,
        gcs_addr: gcs.local_addr()?,
        api_addr: api.local_addr()?,
        stats: stats.clone(),
    };
    let mk = |id, sock, remote, tlog| -> io::Result<Link> {
        let mut sock = AsyncMavSocket::from_socket(sock, OURS.system_id, OURS.component_id)?;
        // Open to any sender: unframed datagrams are dropped (and counted) by the kernel,
        // not woken for and read (docs/PERFORMANCE.md, the ground-link flood).
        if let Err(e) = sock.drop_unframed_in_kernel() {
            tracing::debug!("ground link {id}: no socket filter ({e}); the decoder drops them");
        }
        // The loop takes the ground's messages once per tick: under a flood, read when the
        // tick's batch comes (`run`) rather than on a wake-up per burst.
        if let Err(e) = sock.pace_wake_ups_read_by_owner(GROUND_WAKE_GAP, GROUND_BACKSTOP) {
            tracing::debug!("ground link {id}: no wake-up pacing ({e})");
        }
        Ok(Link {
            id,
            sock,
            remote,
            frames: Vec::new(),
            tlog,
        })
    };
    let links = [
        mk(GCS, gcs, addrs.gcs_remote, tlog)?,
        mk(API, api, addrs.api_remote, None)?,
    ];
    let verifier = addrs.signing_key.map(super::signing::Verifier::new);
    tokio::spawn(run(links, in_tx, out_rx, stats, first, geo, verifier));
    Ok(handle)
}

/// What the single vehicle's task keeps between wake-ups, besides the links.
struct RxState {
    in_tx: mpsc::Sender<Inbound>,
    geo: Geo,
    verifier: Option<super::signing::Verifier>,
    unsigned_refused: u64,
    inbound_dropped: u64,
    /// Wall time of the last ground-station heartbeat (any link), for link-loss timing.
    last_gcs_hb: Option<Instant>,
}

impl RxState {
    /// Takes in `first` and every further datagram the link's last read brought (one pass for
    /// all of them, not one `select!` pass each), each frame decoded and queued for the loop.
    fn take_all(&mut self, l: &mut Link, first: io::Result<ndsc_link::RecvInfo>) {
        let id = l.id;
        let mut next = Some(first);
        while let Some(r) = next.take() {
            match r {
                Ok(info) => {
                    let (geo, in_tx) = (&self.geo, &self.in_tx);
                    let (last_gcs_hb, inbound_dropped) =
                        (&mut self.last_gcs_hb, &mut self.inbound_dropped);
                    l.receive(
                        info,
                        self.verifier.as_ref(),
                        &mut self.unsigned_refused,
                        |d| {
                            let decoded = match d {
                                Decoded::Frame(h, m) => translate::decode(h, m, geo),
                                Decoded::Extra(from, msg) => Some((from, msg)),
                            };
                            let Some((from, msg)) = decoded else { return };
                            if msg == GroundIn::Heartbeat {
                                *last_gcs_hb = Some(Instant::now());
                            }
                            if in_tx
                                .try_send(Inbound {
                                    link: id,
                                    from,
                                    msg,
                                })
                                .is_err()
                            {
                                *inbound_dropped += 1;
                            }
                        },
                    );
                }
                Err(e) => {
                    // ICMP port unreachable from a remote not listening, etc.: counted by the
                    // socket, go on.
                    tracing::debug!("ground link {id}: {e}");
                }
            }
            next = l.sock.try_recv_into(&mut l.frames);
        }
    }
}

async fn run(
    mut links: [Link; 2],
    in_tx: mpsc::Sender<Inbound>,
    mut out_rx: mpsc::Receiver<OutBatch>,
    stats: Arc<Mutex<GcsStats>>,
    first: HeartbeatInfo,
    geo: Geo,
    verifier: Option<super::signing::Verifier>,
) {
    let mut rx = RxState {
        in_tx,
        geo,
        verifier,
        unsigned_refused: 0,
        inbound_dropped: 0,
        last_gcs_hb: None,
    };
    let mut hb = first;
    let mut last_hb = Instant::now() - Duration::from_secs(2);
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut wall_heartbeats = 0u64;
    loop {
        let [a, b] = &mut links;
        let received = tokio::select! {
            r = a.sock.recv_into(&mut a.frames) => Some((GCS, r)),
            r = b.sock.recv_into(&mut b.frames) => Some((API, r)),
            batch = out_rx.recv() => {
                let Some(batch) = batch else { break };
                rx.geo = batch.geo;
                let per_link = route_batch(&batch, &mut hb, &mut last_hb);
                for (l, w) in links.iter_mut().zip(per_link.iter()) {
                    l.send_frames(w);
                }
                // Awake for the tick anyway: read what queued on a parked link now, instead
                // of on a wake-up of its own (GROUND_BACKSTOP).
                for l in links.iter_mut() {
                    if let Some(r) = l.sock.read_parked(&mut l.frames) {
                        rx.take_all(l, r);
                    }
                }
                None
            }
            _ = tick.tick() => {
                for l in links.iter_mut() {
                    if let Some(t) = l.tlog.as_mut() {
                        t.flush_if_due();
                    }
                }
                if let Some(t) = rx.last_gcs_hb {
                    let msg = GroundIn::LinkSilence { wall_s: t.elapsed().as_secs_f64() };
                    let from = Endpoint { system_id: 0, component_id: 0 };
                    if rx.in_tx.try_send(Inbound { link: GCS, from, msg }).is_err() {
                        rx.inbound_dropped += 1;
                    }
                }
                if last_hb.elapsed() >= Duration::from_secs(1) {
                    last_hb = Instant::now();
                    wall_heartbeats += 1;
                    let w = [Wire::Msg(translate::heartbeat(&hb))];
                    for l in links.iter_mut() {
                        l.send_frames(&w);
                    }
                }
                None
            }
        };
        if let Some((l, first)) =
            received.and_then(|(id, r)| Some((links.get_mut(id as usize)?, r)))
        {
            rx.take_all(l, first);
        }
        if let Ok(mut s) = stats.try_lock() {
            s.gcs = links[0].sock.stats();
            s.api = links[1].sock.stats();
            s.inbound_dropped = rx.inbound_dropped;
            s.wall_heartbeats = wall_heartbeats;
            s.unsigned_refused = rx.unsigned_refused;
        }
    }
    if let Ok(mut s) = stats.lock() {
        s.gcs = links[0].sock.stats();
        s.api = links[1].sock.stats();
        s.inbound_dropped = rx.inbound_dropped;
        s.wall_heartbeats = wall_heartbeats;
        s.unsigned_refused = rx.unsigned_refused;
    }
}

/// Addresses of a fleet's ground links: one GCS link for every vehicle, and each vehicle's own
/// API link (vehicle k's bind and remote at index k).
#[derive(Clone, Debug, PartialEq)]
pub struct FleetAddrs {
    pub gcs_bind: SocketAddr,
    pub gcs_remote: Option<SocketAddr>,
    pub api_binds: Vec<SocketAddr>,
    pub api_remotes: Vec<Option<SocketAddr>>,
    /// MAVLink 2 signing key, as [`GcsAddrs::signing_key`].
    pub signing_key: Option<[u8; 32]>,
}

/// What the fleet's GCS task gets from vehicle k's task: the frames for the GCS link, the
/// vehicle's frame (for decoding its positions) and its latest heartbeat.
struct ToGcs {
    vehicle: usize,
    geo: Geo,
    wires: Vec<Wire>,
}

/// Binds a fleet's ground links and starts their tasks; returns each vehicle's handle, vehicle
/// k (system id k + 1) at index k. `first[k]`: vehicle k's heartbeat until its loop produces
/// one, and its frame.
///
/// One task owns the GCS socket, shared as a PX4 SITL fleet presents itself to QGroundControl:
/// every vehicle's frames go out from its own system id (with its own sequence numbers), and a
/// frame from the ground goes to the vehicles it may be for (its target system, every vehicle
/// for a broadcast 0 or an untargeted message), each of which then checks it as PX4 does
/// (`crate::protocol::targets_us`). Each vehicle's task owns its API socket, translates its
/// batches and hands the GCS link's frames to the GCS task. A heartbeat of a ground station on
/// the GCS link counts for every vehicle's link-loss timing, one on an API link for its
/// vehicle.
pub async fn start_fleet(
    addrs: FleetAddrs,
    first: Vec<(HeartbeatInfo, Geo)>,
    tlog: Option<GroundTlog>,
) -> io::Result<Vec<GcsHandle>> {
    let n = first.len();
    if addrs.api_binds.len() != n || addrs.api_remotes.len() != n || n == 0 || n > 255 {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "one API address per vehicle (1..255 vehicles)",
        ));
    }
    let gcs = bind_or_ephemeral(addrs.gcs_bind, "GCS link").await?;
    let gcs_addr = gcs.local_addr()?;
    let verifier = addrs.signing_key.map(super::signing::Verifier::new);
    let gcs_hb: Arc<Mutex<Option<Instant>>> = Arc::new(Mutex::new(None));
    let (to_gcs_tx, to_gcs_rx) = mpsc::channel::<ToGcs>(OUTBOUND_QUEUE);
    let mut handles = Vec::with_capacity(n);
    let mut in_txs = Vec::with_capacity(n);
    let mut all_stats = Vec::with_capacity(n);
    let mut geos = Vec::with_capacity(n);
    for (k, (hb, geo)) in first.into_iter().enumerate() {
        let bind = addrs.api_binds.get(k).copied().unwrap_or(addrs.gcs_bind);
        let api = bind_or_ephemeral(bind, "API link").await?;
        let (in_tx, in_rx) = mpsc::channel(INBOUND_QUEUE);
        let (out_tx, out_rx) = mpsc::channel(OUTBOUND_QUEUE);
        let stats = Arc::new(Mutex::new(GcsStats::default()));
        handles.push(GcsHandle {
            inbound: in_rx,
            outbound: out_tx,
            gcs_addr,
            api_addr: api.local_addr()?,
            stats: stats.clone(),
        });
        let system_id = (k + 1) as u8;
        let link = Link {
            id: API,
            sock: AsyncMavSocket::from_socket(api, system_id, OURS.component_id)?,
            remote: addrs.api_remotes.get(k).copied().flatten(),
            frames: Vec::new(),
            tlog: None,
        };
        let v = FleetVehicle {
            system_id,
            api: link,
            in_tx: in_tx.clone(),
            out_rx,
            to_gcs: to_gcs_tx.clone(),
            stats: stats.clone(),
            hb,
            geo,
            gcs_hb: gcs_hb.clone(),
            verifier: addrs.signing_key.map(super::signing::Verifier::new),
        };
        tokio::spawn(v.run());
        in_txs.push(in_tx);
        all_stats.push(stats);
        geos.push(geo);
    }
    let g = FleetGcs {
        link: Link {
            id: GCS,
            sock: AsyncMavSocket::from_socket(gcs, OURS.system_id, OURS.component_id)?,
            remote: addrs.gcs_remote,
            frames: Vec::new(),
            tlog,
        },
        encoders: (1..=n)
            .map(|id| ndsc_link::Encoder::new(id as u8, OURS.component_id))
            .collect(),
        in_txs,
        stats: all_stats,
        geos,
        gcs_hb,
        verifier,
        rx: to_gcs_rx,
    };
    tokio::spawn(g.run());
    Ok(handles)
}

/// The fleet's GCS task: the shared GCS socket.
struct FleetGcs {
    link: Link,
    /// Vehicle k's frames go out with `encoders[k]` (system id k + 1).
    encoders: Vec<ndsc_link::Encoder>,
    in_txs: Vec<mpsc::Sender<Inbound>>,
    stats: Vec<Arc<Mutex<GcsStats>>>,
    geos: Vec<Geo>,
    gcs_hb: Arc<Mutex<Option<Instant>>>,
    verifier: Option<super::signing::Verifier>,
    rx: mpsc::Receiver<ToGcs>,
}

impl FleetGcs {
    async fn run(mut self) {
        let n = self.in_txs.len();
        let mut unsigned_refused = 0u64;
        let mut dropped = vec![0u64; n];
        let mut tick = tokio::time::interval(Duration::from_millis(250));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            let l = &mut self.link;
            tokio::select! {
                r = l.sock.recv_into(&mut l.frames) => {
                    let Ok(info) = r else { continue };
                    let (geos, in_txs, gcs_hb) = (&self.geos, &self.in_txs, &self.gcs_hb);
                    l.receive(info, self.verifier.as_ref(), &mut unsigned_refused, |d| {
                        // Who the frame may be for: its target system, or every vehicle.
                        let (target, fleet_echo) = match &d {
                            Decoded::Frame(h, m) => {
                                use mavlink::Message;
                                let echo = (1..=n).contains(&(h.system_id as usize))
                                    && h.component_id == OURS.component_id;
                                (m.target_system_id(), echo)
                            }
                            Decoded::Extra(_, GroundIn::Command(c)) => (Some(c.target_system), false),
                            Decoded::Extra(..) => (None, false),
                        };
                        if fleet_echo {
                            return; // a vehicle's own frame looped back
                        }
                        let to = match target {
                            None | Some(0) => 0..n,
                            Some(t) if usize::from(t) <= n => usize::from(t) - 1..usize::from(t),
                            Some(_) => return, // another system's
                        };
                        for k in to {
                            let system_id = (k + 1) as u8;
                            let decoded = match &d {
                                Decoded::Frame(h, m) => match geos.get(k) {
                                    Some(geo) => translate::decode_for(system_id, h, m, geo),
                                    None => None,
                                },
                                Decoded::Extra(from, msg) => Some((*from, msg.clone())),
                            };
                            let Some((from, msg)) = decoded else { continue };
                            if msg == GroundIn::Heartbeat {
                                if let Ok(mut t) = gcs_hb.lock() {
                                    *t = Some(Instant::now());
                                }
                            }
                            let full = in_txs
                                .get(k)
                                .is_none_or(|tx| tx.try_send(Inbound { link: GCS, from, msg }).is_err());
                            if full {
                                if let Some(c) = dropped.get_mut(k) {
                                    *c += 1;
                                }
                            }
                        }
                    });
                }
                m = self.rx.recv() => {
                    let Some(m) = m else { break };
                    if let Some(g) = self.geos.get_mut(m.vehicle) {
                        *g = m.geo;
                    }
                    if let Some(enc) = self.encoders.get_mut(m.vehicle) {
                        // The vehicle's own ids and sequence, on the shared socket.
                        std::mem::swap(enc, &mut self.link.sock.encoder);
                        self.link.send_frames(&m.wires);
                        std::mem::swap(enc, &mut self.link.sock.encoder);
                    }
                }
                _ = tick.tick() => {
                    if let Some(t) = self.link.tlog.as_mut() {
                        t.flush_if_due();
                    }
                    // The counters a few times a second, not per datagram: N locks each.
                    self.publish(&dropped, unsigned_refused);
                }
            }
        }
        self.publish(&dropped, unsigned_refused);
    }

    fn publish(&self, dropped: &[u64], unsigned_refused: u64) {
        let gcs = self.link.sock.stats();
        for (s, d) in self.stats.iter().zip(dropped) {
            if let Ok(mut s) = s.lock() {
                s.gcs = gcs;
                s.inbound_dropped = s.inbound_dropped.max(*d);
                s.unsigned_refused = s.unsigned_refused.max(unsigned_refused);
            }
        }
    }
}

/// One vehicle's task of a fleet: its API socket, its batches.
struct FleetVehicle {
    system_id: u8,
    api: Link,
    in_tx: mpsc::Sender<Inbound>,
    out_rx: mpsc::Receiver<OutBatch>,
    to_gcs: mpsc::Sender<ToGcs>,
    stats: Arc<Mutex<GcsStats>>,
    hb: HeartbeatInfo,
    geo: Geo,
    /// When a ground station's heartbeat last came on the GCS link (shared by the fleet).
    gcs_hb: Arc<Mutex<Option<Instant>>>,
    verifier: Option<super::signing::Verifier>,
}

impl FleetVehicle {
    async fn run(mut self) {
        let k = usize::from(self.system_id) - 1;
        let mut unsigned_refused = 0u64;
        let mut inbound_dropped = 0u64;
        let mut outbound_dropped = 0u64;
        let mut wall_heartbeats = 0u64;
        let mut last_hb = Instant::now() - Duration::from_secs(2);
        let mut api_hb: Option<Instant> = None;
        let mut tick = tokio::time::interval(Duration::from_millis(250));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            let l = &mut self.api;
            tokio::select! {
                r = l.sock.recv_into(&mut l.frames) => {
                    let Ok(info) = r else { continue };
                    let (geo, in_tx, system_id) = (&self.geo, &self.in_tx, self.system_id);
                    l.receive(info, self.verifier.as_ref(), &mut unsigned_refused, |d| {
                        let decoded = match d {
                            Decoded::Frame(h, m) => translate::decode_for(system_id, h, m, geo),
                            Decoded::Extra(from, msg) => Some((from, msg)),
                        };
                        let Some((from, msg)) = decoded else { return };
                        if msg == GroundIn::Heartbeat {
                            api_hb = Some(Instant::now());
                        }
                        if in_tx.try_send(Inbound { link: API, from, msg }).is_err() {
                            inbound_dropped += 1;
                        }
                    });
                }
                batch = self.out_rx.recv() => {
                    let Some(batch) = batch else { break };
                    self.geo = batch.geo;
                    let [gcs, api] = route_batch(&batch, &mut self.hb, &mut last_hb);
                    self.api.send_frames(&api);
                    if !gcs.is_empty() {
                        let m = ToGcs { vehicle: k, geo: self.geo, wires: gcs };
                        if self.to_gcs.try_send(m).is_err() {
                            outbound_dropped += 1;
                        }
                    }
                }
                _ = tick.tick() => {
                    let gcs_hb = self.gcs_hb.lock().ok().and_then(|t| *t);
                    let heard = match (gcs_hb, api_hb) {
                        (Some(a), Some(b)) => Some(a.max(b)),
                        (a, b) => a.or(b),
                    };
                    if let Some(t) = heard {
                        let msg = GroundIn::LinkSilence { wall_s: t.elapsed().as_secs_f64() };
                        let from = Endpoint { system_id: 0, component_id: 0 };
                        if self.in_tx.try_send(Inbound { link: GCS, from, msg }).is_err() {
                            inbound_dropped += 1;
                        }
                    }
                    if last_hb.elapsed() >= Duration::from_secs(1) {
                        last_hb = Instant::now();
                        wall_heartbeats += 1;
                        let w = vec![Wire::Msg(translate::heartbeat(&self.hb))];
                        self.api.send_frames(&w);
                        let m = ToGcs { vehicle: k, geo: self.geo, wires: w };
                        if self.to_gcs.try_send(m).is_err() {
                            outbound_dropped += 1;
                        }
                    }
                    let c = [inbound_dropped, outbound_dropped, wall_heartbeats, unsigned_refused];
                    self.publish(c);
                }
            }
        }
        self.publish([
            inbound_dropped,
            outbound_dropped,
            wall_heartbeats,
            unsigned_refused,
        ]);
    }

    /// The counters: inbound and outbound drops, wall-clock heartbeats, unsigned refused.
    fn publish(&self, [inb, outb, hbs, unsigned]: [u64; 4]) {
        if let Ok(mut s) = self.stats.lock() {
            s.api = self.api.sock.stats();
            s.inbound_dropped = s.inbound_dropped.max(inb);
            s.outbound_dropped = s.outbound_dropped.max(outb);
            s.wall_heartbeats = hbs;
            s.unsigned_refused = s.unsigned_refused.max(unsigned);
        }
    }
}
