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
//! accepted, output is always MAVLink 2 from sysid 1, compid 1. Under a flood a link wakes at
//! most once per [`GROUND_WAKE_GAP`] and reads what queued meanwhile.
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
    let mk = |id, sock, remote, tlog| {
        let mut sock = AsyncMavSocket::from_socket(sock, OURS.system_id, OURS.component_id);
        // Open to any sender: unframed datagrams are dropped (and counted) by the kernel,
        // not woken for and read (docs/PERFORMANCE.md, the ground-link flood).
        if let Err(e) = sock.drop_unframed_in_kernel() {
            tracing::debug!("ground link {id}: no socket filter ({e}); the decoder drops them");
        }
        // The loop takes the ground's messages once per tick: under a flood, one wake-up per
        // GROUND_WAKE_GAP rather than per burst.
        if let Err(e) = sock.pace_wake_ups(GROUND_WAKE_GAP) {
            tracing::debug!("ground link {id}: no wake-up pacing ({e})");
        }
        Link {
            id,
            sock,
            remote,
            frames: Vec::new(),
            tlog,
        }
    };
    let links = [
        mk(GCS, gcs, addrs.gcs_remote, tlog),
        mk(API, api, addrs.api_remote, None),
    ];
    let verifier = addrs.signing_key.map(super::signing::Verifier::new);
    tokio::spawn(run(links, in_tx, out_rx, stats, first, geo, verifier));
    Ok(handle)
}

async fn run(
    mut links: [Link; 2],
    in_tx: mpsc::Sender<Inbound>,
    mut out_rx: mpsc::Receiver<OutBatch>,
    stats: Arc<Mutex<GcsStats>>,
    first: HeartbeatInfo,
    mut geo: Geo,
    verifier: Option<super::signing::Verifier>,
) {
    let mut unsigned_refused = 0u64;
    let mut hb = first;
    let mut last_hb = Instant::now() - Duration::from_secs(2);
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut inbound_dropped = 0u64;
    let mut wall_heartbeats = 0u64;
    // Wall time of the last ground-station heartbeat (any link), for link-loss timing.
    let mut last_gcs_hb: Option<Instant> = None;
    loop {
        let [a, b] = &mut links;
        let received = tokio::select! {
            r = a.sock.recv_into(&mut a.frames) => Some((GCS, r)),
            r = b.sock.recv_into(&mut b.frames) => Some((API, r)),
            batch = out_rx.recv() => {
                let Some(batch) = batch else { break };
                geo = batch.geo;
                let mut per_link: [Vec<Wire>; 2] = [Vec::new(), Vec::new()];
                for (route, o) in &batch.msgs {
                    if let Out::Heartbeat(h) = o {
                        hb = *h;
                        last_hb = Instant::now();
                    }
                    let w = translate::encode(o, batch.telemetry.as_ref(), &batch.geo, &batch.mission_current);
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
                for (l, w) in links.iter_mut().zip(per_link.iter()) {
                    l.send_frames(w);
                }
                None
            }
            _ = tick.tick() => {
                for l in links.iter_mut() {
                    if let Some(t) = l.tlog.as_mut() {
                        t.flush_if_due();
                    }
                }
                if let Some(t) = last_gcs_hb {
                    let msg = GroundIn::LinkSilence { wall_s: t.elapsed().as_secs_f64() };
                    let from = Endpoint { system_id: 0, component_id: 0 };
                    if in_tx.try_send(Inbound { link: GCS, from, msg }).is_err() {
                        inbound_dropped += 1;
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
            let id = l.id;
            // Every datagram this wake-up brought, in one go (not one `select!` pass each).
            let mut next = Some(first);
            while let Some(r) = next.take() {
                match r {
                    Ok(info) => {
                        let datagram = l.sock.datagram();
                        if let Some(t) = l.tlog.as_mut() {
                            for f in &l.frames {
                                if let Some(b) = datagram.get(f.span.clone()) {
                                    t.frame(b);
                                }
                            }
                        }
                        // A command whose MAV_CMD the dialect lacks fails to parse after its CRC
                        // passed: decode it by hand so it gets its UNSUPPORTED. It starts where the
                        // decoded frames end (unless frames of unknown messages were skipped).
                        let mut extra = None;
                        if let Some(DecodeError::BadPayload { msgid }) = info.error {
                            let command_msg = msgid == mav::COMMAND_LONG_DATA::ID
                                || msgid == mav::COMMAND_INT_DATA::ID;
                            if command_msg && info.unknown == 0 {
                                let off = l.frames.last().map_or(0, |f| f.span.end);
                                let bytes = datagram.get(off..).unwrap_or_default();
                                // a command: needs the signature when signing is on
                                if verifier.as_ref().is_some_and(|v| !v.verify(bytes)) {
                                    unsigned_refused += 1;
                                } else {
                                    extra = translate::decode_unknown_command(bytes);
                                }
                            }
                        }
                        let extra_peer = extra.is_some();
                        let decoded = l
                            .frames
                            .drain(..)
                            .filter(|f| match &verifier {
                                Some(v)
                                    if super::signing::protected(&f.msg)
                                        && !v.verify(
                                            datagram.get(f.span.clone()).unwrap_or_default(),
                                        ) =>
                                {
                                    unsigned_refused += 1;
                                    false
                                }
                                _ => true,
                            })
                            .filter_map(|f| translate::decode(&f.header, &f.msg, &geo))
                            .chain(extra);
                        for (from, msg) in decoded {
                            if msg == GroundIn::Heartbeat {
                                last_gcs_hb = Some(Instant::now());
                            }
                            let m = Inbound {
                                link: l.id,
                                from,
                                msg,
                            };
                            if in_tx.try_send(m).is_err() {
                                inbound_dropped += 1;
                            }
                        }
                        if extra_peer {
                            // the socket remembers senders of decoded frames; this one too
                            l.sock.note_peer(info.from);
                        }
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
        if let Ok(mut s) = stats.try_lock() {
            s.gcs = links[0].sock.stats();
            s.api = links[1].sock.stats();
            s.inbound_dropped = inbound_dropped;
            s.wall_heartbeats = wall_heartbeats;
            s.unsigned_refused = unsigned_refused;
        }
    }
    if let Ok(mut s) = stats.lock() {
        s.gcs = links[0].sock.stats();
        s.api = links[1].sock.stats();
        s.inbound_dropped = inbound_dropped;
        s.wall_heartbeats = wall_heartbeats;
        s.unsigned_refused = unsigned_refused;
    }
}
