//! MAVLink over UDP: a blocking socket ([`MavSocket`], the simulator's loops) and a tokio one
//! ([`AsyncMavSocket`], the daemon's links) around the same receive path ([`Rx`]) and the same
//! encoder.
//!
//! One socket answers several peers: every address that sent at least one valid frame is
//! remembered (up to [`MAX_PEERS`]) and [`MavSocket::send_to_peers`] serves them all.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::Duration;

use crate::codec::{decode_datagram_at, DecodeError, Encoder, Frame, FrameAt};
use crate::mav::MavMessage;
use crate::LinkStats;

/// Most peers one socket remembers; later newcomers are served only once a slot is free.
pub const MAX_PEERS: usize = 16;
/// Largest datagram read [bytes] (the largest UDP payload).
pub const MAX_DATAGRAM: usize = 65_507;

/// Peers that sent at least one valid frame, in order of first contact.
#[derive(Clone, Debug, Default)]
pub struct Peers {
    addrs: Vec<SocketAddr>,
}

impl Peers {
    /// Remembers `addr`; returns true if it is new (and was stored).
    pub fn note(&mut self, addr: SocketAddr) -> bool {
        if self.addrs.contains(&addr) || self.addrs.len() >= MAX_PEERS {
            return false;
        }
        self.addrs.push(addr);
        true
    }

    /// The peers known.
    pub fn all(&self) -> &[SocketAddr] {
        &self.addrs
    }
}

/// What one `recv` produced, the frames with a copy of their bytes.
#[derive(Debug)]
pub struct Received {
    /// Sender.
    pub from: SocketAddr,
    /// The sender had not been seen before (and was remembered).
    pub new_peer: bool,
    /// Frames decoded (possibly none when the datagram was garbage).
    pub frames: Vec<Frame>,
    /// Why the rest of the datagram was dropped.
    pub error: Option<DecodeError>,
}

/// What one `recv_into` produced besides the frames, which went to the caller's vector; their
/// `span`s index the socket's `datagram()` until its next receive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecvInfo {
    /// Sender.
    pub from: SocketAddr,
    /// The sender had not been seen before (and was remembered).
    pub new_peer: bool,
    /// Why the rest of the datagram was dropped.
    pub error: Option<DecodeError>,
    /// Frames of this datagram skipped as outside the dialect.
    pub unknown: u64,
}

/// The receive side both sockets share: buffer, counters, peers, and what a read becomes.
#[derive(Debug)]
struct Rx {
    buf: Vec<u8>,
    /// Where the last datagram starts in `buf` (a batch slot; 0 for the blocking socket).
    start: usize,
    /// Length of the last datagram in `buf` [bytes].
    len: usize,
    stats: LinkStats,
    peers: Peers,
}

impl Rx {
    fn new() -> Self {
        Self::with_buffer(MAX_DATAGRAM)
    }

    fn with_buffer(bytes: usize) -> Self {
        Self {
            buf: vec![0; bytes],
            start: 0,
            len: 0,
            stats: LinkStats::default(),
            peers: Peers::default(),
        }
    }

    fn datagram(&self) -> &[u8] {
        self.buf
            .get(self.start..self.start + self.len)
            .unwrap_or_default()
    }

    /// Decodes the datagram a read left in `buf` (`frames` cleared first), or counts the read
    /// error.
    fn take(
        &mut self,
        read: io::Result<(usize, SocketAddr)>,
        frames: &mut Vec<FrameAt>,
    ) -> io::Result<RecvInfo> {
        frames.clear();
        self.len = 0;
        let (n, from) = read.inspect_err(|_| self.stats.recv_errors += 1)?;
        self.len = n.min(self.buf.len().saturating_sub(self.start));
        let unknown_before = self.stats.unknown;
        let datagram = self
            .buf
            .get(self.start..self.start + self.len)
            .unwrap_or_default();
        let error = decode_datagram_at(datagram, frames, &mut self.stats);
        let new_peer = !frames.is_empty() && self.peers.note(from);
        Ok(RecvInfo {
            from,
            new_peer,
            error,
            unknown: self.stats.unknown - unknown_before,
        })
    }

    /// The frames of the last datagram with a copy of their bytes.
    fn owned(&self, info: RecvInfo, frames: Vec<FrameAt>) -> Received {
        let datagram = self.datagram();
        Received {
            from: info.from,
            new_peer: info.new_peer,
            frames: frames
                .into_iter()
                .map(|f| Frame {
                    raw: datagram.get(f.span).unwrap_or_default().to_vec(),
                    header: f.header,
                    version: f.version,
                    msg: f.msg,
                })
                .collect(),
            error: info.error,
        }
    }
}

/// Counts a send's outcome.
fn count_sent(stats: &mut LinkStats, sent: io::Result<usize>, frames: usize) -> io::Result<()> {
    match sent {
        Ok(_) => {
            stats.frames_sent += frames as u64;
            Ok(())
        }
        Err(e) => {
            stats.send_errors += 1;
            Err(e)
        }
    }
}

/// Encodes `msgs` back to back into `out` (cleared first).
fn encode_all(encoder: &mut Encoder, msgs: &[MavMessage], out: &mut Vec<u8>) {
    out.clear();
    for m in msgs {
        encoder.encode(m, out);
    }
}

/// A blocking read that timed out or found nothing (poll) is not an error.
fn timed_out(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
    )
}

/// One UDP socket speaking MAVLink (blocking std socket; the simulator's shell uses it).
pub struct MavSocket {
    sock: UdpSocket,
    /// Outgoing framing.
    pub encoder: Encoder,
    rx: Rx,
    out: Vec<u8>,
    /// The blocking mode and read timeout last set (None = not set yet), to spare two
    /// syscalls per receive when they do not change.
    mode: Option<(bool, Option<Duration>)>,
}

impl MavSocket {
    /// Binds `addr` (e.g. `127.0.0.1:0` for an ephemeral port).
    pub fn bind<A: ToSocketAddrs>(addr: A, system_id: u8, component_id: u8) -> io::Result<Self> {
        Ok(Self {
            sock: UdpSocket::bind(addr)?,
            encoder: Encoder::new(system_id, component_id),
            rx: Rx::new(),
            out: Vec::with_capacity(1024),
            mode: None,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// Counters.
    pub fn stats(&self) -> LinkStats {
        self.rx.stats
    }

    /// Known peers.
    pub fn peers(&self) -> &Peers {
        &self.rx.peers
    }

    /// The last datagram received (what the frames' `span`s of `recv_into` index).
    pub fn datagram(&self) -> &[u8] {
        self.rx.datagram()
    }

    fn set_mode(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        let want = match timeout {
            Some(t) if t.is_zero() => (true, None),
            t => (false, t),
        };
        if self.mode == Some(want) {
            return Ok(());
        }
        match want {
            (true, _) => self.sock.set_nonblocking(true)?,
            (false, t) => {
                self.sock.set_nonblocking(false)?;
                self.sock.set_read_timeout(t)?;
            }
        }
        self.mode = Some(want);
        Ok(())
    }

    /// Waits up to `timeout` (None = forever, zero = poll) for one datagram and decodes it
    /// into the caller's `frames` (cleared first; reused, so a loop allocates nothing per
    /// datagram), the frames' bytes left in [`MavSocket::datagram`]. `Ok(None)` on timeout.
    /// Read errors are counted and returned.
    pub fn recv_into(
        &mut self,
        timeout: Option<Duration>,
        frames: &mut Vec<FrameAt>,
    ) -> io::Result<Option<RecvInfo>> {
        frames.clear();
        self.set_mode(timeout)?;
        self.rx.start = 0;
        match self.sock.recv_from(&mut self.rx.buf) {
            Err(e) if timed_out(&e) => Ok(None),
            read => self.rx.take(read, frames).map(Some),
        }
    }

    /// [`MavSocket::recv_into`] with a copy of each frame's bytes.
    pub fn recv(&mut self, timeout: Option<Duration>) -> io::Result<Option<Received>> {
        let mut frames = Vec::new();
        Ok(self
            .recv_into(timeout, &mut frames)?
            .map(|info| self.rx.owned(info, frames)))
    }

    /// Encodes `msgs` as one datagram (several frames) and sends it to `to`.
    pub fn send_to(&mut self, msgs: &[MavMessage], to: SocketAddr) -> io::Result<()> {
        encode_all(&mut self.encoder, msgs, &mut self.out);
        let sent = self.sock.send_to(&self.out, to);
        count_sent(&mut self.rx.stats, sent, msgs.len())
    }

    /// Encodes `msgs` once and sends the datagram to every known peer.
    pub fn send_to_peers(&mut self, msgs: &[MavMessage]) -> io::Result<()> {
        encode_all(&mut self.encoder, msgs, &mut self.out);
        let mut first_err = None;
        for &to in &self.rx.peers.addrs {
            let sent = self.sock.send_to(&self.out, to);
            if let Err(e) = count_sent(&mut self.rx.stats, sent, msgs.len()) {
                first_err.get_or_insert(e);
            }
        }
        first_err.map_or(Ok(()), Err)
    }

    /// Sends a datagram of `frames` frames the caller encoded (with encoders of its own, e.g.
    /// one per system id of a fleet) to `to`, or to every known peer when `to` is None.
    /// Counted like every send.
    pub fn send_encoded(
        &mut self,
        dgram: &[u8],
        frames: usize,
        to: Option<SocketAddr>,
    ) -> io::Result<()> {
        let Some(to) = to else {
            let mut first_err = None;
            for &to in &self.rx.peers.addrs {
                let sent = self.sock.send_to(dgram, to);
                if let Err(e) = count_sent(&mut self.rx.stats, sent, frames) {
                    first_err.get_or_insert(e);
                }
            }
            return first_err.map_or(Ok(()), Err);
        };
        let sent = self.sock.send_to(dgram, to);
        count_sent(&mut self.rx.stats, sent, frames)
    }
}

/// The socket's descriptor, for waiting on it with a precise deadline ([`crate::rt`]).
#[cfg(unix)]
impl std::os::fd::AsRawFd for MavSocket {
    fn as_raw_fd(&self) -> std::os::fd::RawFd {
        self.sock.as_raw_fd()
    }
}

/// The socket as the reactor knows it, and the few calls the async socket makes on it.
///
/// On Linux the socket is registered for readability only: tokio's `UdpSocket` also registers
/// for writability, edge-triggered, and a UDP socket raises a new write edge each time a sent
/// datagram's buffer is released, so every datagram sent woke the runtime once more for nothing
/// (an `epoll_wait` returning at once after each tick, and after each lockstep command:
/// docs/PERFORMANCE.md). Sends never wait for writability here: a UDP send that finds the
/// socket's send buffer full is retried a few times after a short sleep, then counted as an
/// error (on loopback and for the links' datagram sizes it does not happen).
#[cfg(target_os = "linux")]
mod registered {
    use std::io;
    use std::net::SocketAddr;
    use std::time::Duration;

    pub(super) type Registered = tokio::io::unix::AsyncFd<std::net::UdpSocket>;

    /// Sends that find the send buffer full: retries, and the wait before each.
    const SEND_RETRIES: u32 = 20;
    const SEND_RETRY_WAIT: Duration = Duration::from_micros(250);

    /// Registers `s` (made non-blocking) for readability.
    pub(super) fn register(s: std::net::UdpSocket) -> io::Result<Registered> {
        s.set_nonblocking(true)?;
        // SAFETY: the `AsyncFd` owns the socket, whose descriptor stays open and the same
        // until the `AsyncFd` is dropped (a `std::net::UdpSocket` closes it only on drop).
        let r = unsafe {
            tokio::io::unix::AsyncFd::register_with_interest(s, tokio::io::Interest::READABLE)
        };
        Ok(r?)
    }

    pub(super) fn from_tokio(s: tokio::net::UdpSocket) -> io::Result<Registered> {
        register(s.into_std()?)
    }

    pub(super) fn local_addr(r: &Registered) -> io::Result<SocketAddr> {
        r.get_ref().local_addr()
    }

    /// One datagram now, or after the buffer drained (bounded).
    pub(super) async fn send_to(r: &Registered, d: &[u8], to: SocketAddr) -> io::Result<usize> {
        for _ in 0..SEND_RETRIES {
            match r.get_ref().send_to(d, to) {
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    tokio::time::sleep(SEND_RETRY_WAIT).await;
                }
                sent => return sent,
            }
        }
        r.get_ref().send_to(d, to)
    }

    pub(super) fn try_send_to(r: &Registered, d: &[u8], to: SocketAddr) -> io::Result<usize> {
        r.get_ref().send_to(d, to)
    }
}

/// Elsewhere tokio's socket as it is.
#[cfg(not(target_os = "linux"))]
mod registered {
    use std::io;
    use std::net::SocketAddr;

    pub(super) type Registered = tokio::net::UdpSocket;

    pub(super) fn from_tokio(s: tokio::net::UdpSocket) -> io::Result<Registered> {
        Ok(s)
    }

    pub(super) fn local_addr(r: &Registered) -> io::Result<SocketAddr> {
        r.local_addr()
    }

    pub(super) async fn send_to(r: &Registered, d: &[u8], to: SocketAddr) -> io::Result<usize> {
        r.send_to(d, to).await
    }

    pub(super) fn try_send_to(r: &Registered, d: &[u8], to: SocketAddr) -> io::Result<usize> {
        r.try_send_to(d, to)
    }
}

/// The same codec around a tokio socket (the daemon's links).
pub struct AsyncMavSocket {
    /// The socket as tokio's reactor knows it; `None` only while a paced socket is parked
    /// ([`AsyncMavSocket::pace_wake_ups`]).
    sock: Option<registered::Registered>,
    /// A second descriptor of the same socket, kept open while the tokio one is dropped
    /// (paced sockets only).
    raw: Option<std::net::UdpSocket>,
    /// Outgoing framing.
    pub encoder: Encoder,
    rx: Rx,
    out: Vec<u8>,
    /// Datagrams received by one `recvmmsg` and not yet handed out (their bytes in `rx.buf`).
    #[cfg(target_os = "linux")]
    batch: crate::mmsg::Batch,
    #[cfg(target_os = "linux")]
    pace: Pace,
}

/// Wake-up pacing of a socket open to floods ([`AsyncMavSocket::pace_wake_ups`]).
#[cfg(target_os = "linux")]
#[derive(Debug, Default)]
struct Pace {
    /// Least time between two wake-ups under load (None: pacing off).
    gap: Option<Duration>,
    /// How long a parked socket waits for its own timer: `gap`, or longer when its owner reads
    /// it on wake-ups of its own ([`AsyncMavSocket::read_parked`]) and the timer is only the
    /// backstop.
    park_for: Duration,
    /// The last two wake-ups that found datagrams, newest first.
    wakes: [Option<tokio::time::Instant>; 2],
    /// The last read, found datagrams or not.
    last_read: Option<tokio::time::Instant>,
    /// Re-registering with the reactor failed once: from then on the socket is only polled,
    /// once per `gap`.
    poll_only: bool,
}

#[cfg(target_os = "linux")]
impl Pace {
    /// A read at `at` that found datagrams, or found none (then pacing rests until two
    /// wake-ups come close again).
    fn read(&mut self, at: tokio::time::Instant, found: bool) {
        self.last_read = Some(at);
        self.wakes = if found {
            [Some(at), self.wakes[0]]
        } else {
            [None, None]
        };
    }

    /// Until when the socket stays parked before its next read, if it is to be: the last two
    /// reads that found datagrams were less than 1.5 `gap` apart (a paced read comes `gap`
    /// after the one before, plus the timer's lateness), so datagrams keep coming at least that
    /// fast; or polling is all that is left (then `gap` after the last read: a fixed deadline,
    /// so a caller that re-creates the receive more often than `gap` still gets there).
    fn park_until(&self) -> Option<tokio::time::Instant> {
        let gap = self.gap?;
        let park_for = self.park_for.max(gap);
        if self.poll_only {
            return Some(
                self.last_read
                    .map_or_else(tokio::time::Instant::now, |l| l + park_for),
            );
        }
        match self.wakes {
            [Some(last), Some(prev)] if last - prev < park_for + gap / 2 => Some(last + park_for),
            _ => None,
        }
    }
}

impl AsyncMavSocket {
    /// Binds `addr` (e.g. `127.0.0.1:0`). Needs a tokio runtime with I/O enabled.
    pub async fn bind(addr: SocketAddr, system_id: u8, component_id: u8) -> io::Result<Self> {
        let sock = tokio::net::UdpSocket::bind(addr).await?;
        Self::from_socket(sock, system_id, component_id)
    }

    /// Wraps a socket already bound (re-registered with the reactor: on Linux for readability
    /// only). Needs a tokio runtime with I/O enabled.
    pub fn from_socket(
        sock: tokio::net::UdpSocket,
        system_id: u8,
        component_id: u8,
    ) -> io::Result<Self> {
        let sock = registered::from_tokio(sock)?;
        #[cfg(target_os = "linux")]
        let rx = Rx::with_buffer(crate::mmsg::Batch::buffer_len());
        #[cfg(not(target_os = "linux"))]
        let rx = Rx::new();
        Ok(Self {
            sock: Some(sock),
            raw: None,
            encoder: Encoder::new(system_id, component_id),
            rx,
            out: Vec::with_capacity(1024),
            #[cfg(target_os = "linux")]
            batch: crate::mmsg::Batch::new(),
            #[cfg(target_os = "linux")]
            pace: Pace::default(),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        match (&self.sock, &self.raw) {
            (Some(s), _) => registered::local_addr(s),
            (None, Some(r)) => r.local_addr(),
            (None, None) => Err(io::ErrorKind::NotConnected.into()),
        }
    }

    /// The socket's descriptor for system calls of our own (registered or parked).
    #[cfg(target_os = "linux")]
    fn fd(&self) -> std::os::fd::RawFd {
        use std::os::fd::AsRawFd;
        match (&self.sock, &self.raw) {
            (_, Some(r)) => r.as_raw_fd(),
            (Some(s), None) => s.as_raw_fd(),
            (None, None) => -1,
        }
    }

    /// Under load, wakes for this socket at most once per `gap`: when two wake-ups in a row
    /// found datagrams less than 1.5 `gap` apart, the socket leaves tokio's reactor (its
    /// datagrams queue in the kernel without waking anyone) until `gap` after the last one,
    /// then what queued is read in batches and the socket waits on readiness again. Sparser
    /// traffic is read as it comes, as without pacing. A datagram waits at most `gap` longer
    /// than it would; nothing is lost that the kernel's receive buffer holds. For the ground
    /// links, whose messages the control loop takes only once per tick anyway: a flood in bursts
    /// every millisecond then costs a wake-up per `gap`, not per burst (docs/PERFORMANCE.md).
    /// Linux only (elsewhere an `Unsupported` error, nothing changed).
    pub fn pace_wake_ups(&mut self, gap: Duration) -> io::Result<()> {
        #[cfg(target_os = "linux")]
        {
            if self.raw.is_none() {
                let Some(s) = &self.sock else {
                    return Err(io::ErrorKind::NotConnected.into());
                };
                self.raw = Some(s.get_ref().try_clone()?);
            }
            self.pace.gap = Some(gap);
            self.pace.park_for = self.pace.park_for.max(gap);
            Ok(())
        }
        #[cfg(not(target_os = "linux"))]
        {
            let _ = gap;
            Err(io::ErrorKind::Unsupported.into())
        }
    }

    /// [`AsyncMavSocket::pace_wake_ups`] for an owner that also reads the parked socket on
    /// wake-ups of its own, at least once per `gap` while it runs
    /// ([`AsyncMavSocket::read_parked`]; the ground links on each tick's outgoing batch): the
    /// socket's own timer then waits `backstop` (at least `gap`) after the last read, so under
    /// load the owner's wake-ups are the only ones and the timer fires only when the owner
    /// stops reading. Linux only (elsewhere an `Unsupported` error, nothing changed).
    pub fn pace_wake_ups_read_by_owner(
        &mut self,
        gap: Duration,
        backstop: Duration,
    ) -> io::Result<()> {
        self.pace_wake_ups(gap)?;
        #[cfg(target_os = "linux")]
        {
            self.pace.park_for = backstop.max(gap);
        }
        #[cfg(not(target_os = "linux"))]
        let _ = backstop;
        Ok(())
    }

    /// A parked socket ([`AsyncMavSocket::pace_wake_ups`]) read now, on its owner's wake-up
    /// instead of its own timer's: the first datagram of what queued since the last read, the
    /// rest from [`AsyncMavSocket::try_recv_into`] as after any receive; the read counts for the
    /// pacing as a timer's would (one that finds nothing puts the socket back into the
    /// reactor on its next [`AsyncMavSocket::recv_into`]). `None` when the socket is not
    /// parked (the reactor wakes for its datagrams), when datagrams of an earlier read are
    /// still to be handed out, or when nothing queued.
    pub fn read_parked(&mut self, frames: &mut Vec<FrameAt>) -> Option<io::Result<RecvInfo>> {
        frames.clear();
        #[cfg(target_os = "linux")]
        {
            if self.sock.is_some() || self.pace.gap.is_none() || !self.batch.is_drained() {
                return None;
            }
            let got = self.batch.fill(self.fd(), &mut self.rx.buf);
            self.pace
                .read(tokio::time::Instant::now(), !self.batch.is_drained());
            if let Some(failed) = self.read_failed(got, frames) {
                return Some(failed);
            }
            self.next_of_batch(frames)
        }
        #[cfg(not(target_os = "linux"))]
        None
    }

    /// The next datagram of the last batch read, decoded into `frames` (`None`: drained).
    #[cfg(target_os = "linux")]
    fn next_of_batch(&mut self, frames: &mut Vec<FrameAt>) -> Option<io::Result<RecvInfo>> {
        let (start, n, from) = self.batch.pop()?;
        self.rx.start = start;
        Some(self.rx.take(Ok((n, from)), frames))
    }

    /// A batch read's error, counted and handed out; `None` for success and for `WouldBlock`
    /// (it only says that nothing was queued).
    #[cfg(target_os = "linux")]
    fn read_failed(
        &mut self,
        got: io::Result<usize>,
        frames: &mut Vec<FrameAt>,
    ) -> Option<io::Result<RecvInfo>> {
        match got {
            Err(e) if e.kind() != io::ErrorKind::WouldBlock => {
                self.rx.start = 0;
                Some(self.rx.take(Err(e), frames))
            }
            _ => None,
        }
    }

    /// The socket is parked (paced and out of the reactor until its next read).
    pub fn is_parked(&self) -> bool {
        self.sock.is_none()
    }

    /// Counters.
    pub fn stats(&self) -> LinkStats {
        #[cfg(target_os = "linux")]
        {
            let mut s = self.rx.stats;
            s.kernel_dropped = u64::from(self.batch.kernel_drops());
            s
        }
        #[cfg(not(target_os = "linux"))]
        self.rx.stats
    }

    /// Has the kernel drop the datagrams whose first frame is not framed (empty, bad magic,
    /// unknown incompatibility flags, shorter than the frame claims) before they are queued,
    /// instead of this socket reading and counting them as `malformed`: they are counted in
    /// [`LinkStats::kernel_dropped`], and every datagram the decoder would take a frame from
    /// still arrives ([`crate::filter`]). For a socket open to untrusted senders: a flood of
    /// garbage then costs the receiver neither a wake-up nor a read. Linux only (elsewhere an
    /// `Unsupported` error, nothing changed).
    pub fn drop_unframed_in_kernel(&mut self) -> io::Result<()> {
        #[cfg(target_os = "linux")]
        {
            crate::filter::attach(self.fd())
        }
        #[cfg(not(target_os = "linux"))]
        Err(io::ErrorKind::Unsupported.into())
    }

    /// Known peers.
    pub fn peers(&self) -> &Peers {
        &self.rx.peers
    }

    /// Remembers a peer the caller found valid by other means; true if new.
    pub fn note_peer(&mut self, addr: SocketAddr) -> bool {
        self.rx.peers.note(addr)
    }

    /// The last datagram received (what the frames' `span`s of `recv_into` index).
    pub fn datagram(&self) -> &[u8] {
        self.rx.datagram()
    }

    /// Waits for one datagram and decodes it into the caller's `frames` (cleared first;
    /// reused, so a loop allocates nothing per datagram), the frames' bytes left in
    /// [`AsyncMavSocket::datagram`]. Cancel-safe: use it inside `tokio::select!` or
    /// `tokio::time::timeout` (cancelled, `frames` is left empty). Read errors are counted
    /// and returned.
    pub async fn recv_into(&mut self, frames: &mut Vec<FrameAt>) -> io::Result<RecvInfo> {
        frames.clear();
        #[cfg(target_os = "linux")]
        loop {
            // Up to `mmsg::BATCH` datagrams per system call. Still cancel safe: a batch, once
            // received, is kept in `self` and handed out by later calls; the only await is on
            // readiness.
            if let Some(got) = self.next_of_batch(frames) {
                return got;
            }
            let fd = self.fd();
            if let Some(at) = self.pace.park_until() {
                // Paced: out of the reactor (dropping tokio's descriptor deregisters it; `raw`
                // keeps the socket open) until `at`, then read what queued meanwhile. While
                // every such read finds datagrams the socket stays parked.
                self.sock = None;
                tokio::time::sleep_until(at).await;
                let got = self.batch.fill(fd, &mut self.rx.buf);
                let found = !self.batch.is_drained();
                self.pace.read(tokio::time::Instant::now(), found);
                if let Some(failed) = self.read_failed(got, frames) {
                    return failed;
                }
                if found {
                    continue;
                }
            }
            if self.sock.is_none() && !self.pace.poll_only {
                // Back into the reactor, which reports at once what queued since the read.
                match self
                    .raw
                    .as_ref()
                    .map(|r| r.try_clone().and_then(registered::register))
                {
                    Some(Ok(s)) => self.sock = Some(s),
                    _ => self.pace.poll_only = true,
                }
            }
            let Some(sock) = self.sock.as_ref() else {
                // only polling is left (re-registering failed)
                continue;
            };
            let (batch, buf) = (&mut self.batch, &mut self.rx.buf);
            // A `WouldBlock` from the read clears the readiness (the guard's `try_io`).
            let got = match sock.readable().await {
                Ok(mut ready) => ready
                    .try_io(|_| batch.fill(fd, buf))
                    .unwrap_or_else(|_| Err(io::ErrorKind::WouldBlock.into())),
                Err(e) => Err(e),
            };
            if !self.batch.is_drained() {
                self.pace.read(tokio::time::Instant::now(), true);
            }
            // `WouldBlock` also when a short batch drained the queue: that clears the
            // readiness, saving the call that would only have said so (tokio keeps a
            // readiness that arrived since).
            if let Some(failed) = self.read_failed(got, frames) {
                return failed;
            }
        }
        #[cfg(not(target_os = "linux"))]
        {
            let read = match &self.sock {
                Some(s) => s.recv_from(&mut self.rx.buf).await,
                None => Err(io::ErrorKind::NotConnected.into()),
            };
            self.rx.take(read, frames)
        }
    }

    /// [`AsyncMavSocket::recv_into`] without waiting: the next datagram a receive already took
    /// from the kernel, or, when that batch filled every slot, the first of another batch;
    /// `None` when nothing is pending. A loop that calls it after each `recv_into` until `None`
    /// handles every datagram of a wake-up in one go (one pass through the caller's `select!`
    /// per wake-up, not per datagram). Without `recvmmsg` (not Linux) always `None`.
    pub fn try_recv_into(&mut self, frames: &mut Vec<FrameAt>) -> Option<io::Result<RecvInfo>> {
        frames.clear();
        #[cfg(target_os = "linux")]
        {
            if self.batch.maybe_more() && self.batch.is_drained() {
                let fd = self.fd();
                let (batch, buf) = (&mut self.batch, &mut self.rx.buf);
                let got = match &self.sock {
                    Some(s) => s.try_io(tokio::io::Interest::READABLE, |_| batch.fill(fd, buf)),
                    None => batch.fill(fd, buf),
                };
                if let Some(failed) = self.read_failed(got, frames) {
                    return Some(failed);
                }
            }
            self.next_of_batch(frames)
        }
        #[cfg(not(target_os = "linux"))]
        None
    }

    /// Encodes `msgs` as one datagram and sends it to `to`; returns the bytes sent (the frames,
    /// back to back, for `.tlog` files).
    pub async fn send_to(&mut self, msgs: &[MavMessage], to: SocketAddr) -> io::Result<&[u8]> {
        encode_all(&mut self.encoder, msgs, &mut self.out);
        let sent = match (&self.sock, &self.raw) {
            (Some(s), _) => registered::send_to(s, &self.out, to).await,
            (None, Some(r)) => r.send_to(&self.out, to),
            (None, None) => Err(io::ErrorKind::NotConnected.into()),
        };
        count_sent(&mut self.rx.stats, sent, msgs.len())?;
        Ok(&self.out)
    }

    /// Sends a datagram of `frames` frames the caller encoded with [`AsyncMavSocket::encoder`]
    /// to `to` without waiting (a full socket buffer is an error: the caller's traffic is
    /// lossy). Counted like every send.
    pub fn try_send_encoded(
        &mut self,
        dgram: &[u8],
        frames: usize,
        to: SocketAddr,
    ) -> io::Result<()> {
        // A paced socket sends on its own descriptor, registered or parked.
        let sent = match (&self.sock, &self.raw) {
            (_, Some(r)) => r.send_to(dgram, to),
            (Some(s), None) => registered::try_send_to(s, dgram, to),
            (None, None) => Err(io::ErrorKind::NotConnected.into()),
        };
        count_sent(&mut self.rx.stats, sent, frames)
    }
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod tests {
    use super::*;
    use crate::codec::split_frames;
    use crate::codec::tests::heartbeat;

    #[test]
    fn recv_into_clears_and_reuses_the_callers_vector() {
        let mut a = MavSocket::bind("127.0.0.1:0", 1, 1).unwrap();
        let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
        let a_addr = a.local_addr().unwrap();
        b.send_to(&[heartbeat(), heartbeat(), heartbeat()], a_addr)
            .unwrap();
        b.send_to(&[heartbeat()], a_addr).unwrap();
        let mut frames = Vec::new();
        let wait = Some(Duration::from_secs(5));
        let r = a.recv_into(wait, &mut frames).unwrap().expect("datagram");
        assert!(r.new_peer);
        assert_eq!(r.error, None);
        let first = a.datagram().to_vec();
        assert_eq!(frames.len(), 3);
        assert_eq!(
            &first[frames[2].span.clone()],
            split_frames(&first).nth(2).unwrap()
        );
        let cap = frames.capacity();
        let r = a.recv_into(wait, &mut frames).unwrap().expect("datagram");
        assert!(!r.new_peer);
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].header.sequence, 3);
        assert_eq!(frames[0].span, 0..a.datagram().len());
        assert_eq!(frames.capacity(), cap);
        assert_eq!(a.stats().frames, 4);
    }

    #[test]
    fn async_socket_hands_out_a_burst_one_datagram_at_a_time_in_order() {
        // 40 datagrams queued before the first receive: more than one batch of `recvmmsg`,
        // valid ones (1 to 3 frames) from one sender, garbage and empty ones from another.
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let local = "127.0.0.1:0".parse().unwrap();
            let mut a = AsyncMavSocket::bind(local, 1, 1).await.unwrap();
            let to = a.local_addr().unwrap();
            let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
            let c = UdpSocket::bind("127.0.0.1:0").unwrap();
            let frames_in = |k: usize| k % 3 + 1;
            for k in 0..40 {
                match k % 8 {
                    3 => drop(c.send_to(b"garbage", to).unwrap()),
                    7 => drop(c.send_to(b"", to).unwrap()),
                    _ => b.send_to(&vec![heartbeat(); frames_in(k)], to).unwrap(),
                }
            }
            let mut frames = Vec::new();
            let mut seq = 0u8;
            for k in 0..40 {
                let wait = Duration::from_secs(5);
                let r = tokio::time::timeout(wait, a.recv_into(&mut frames))
                    .await
                    .expect("datagram")
                    .unwrap();
                match k % 8 {
                    3 | 7 => {
                        assert_eq!(r.from, c.local_addr().unwrap(), "datagram {k}");
                        assert!(frames.is_empty());
                        assert_eq!(a.datagram().len(), if k % 8 == 3 { 7 } else { 0 });
                    }
                    _ => {
                        assert_eq!(r.from, b.local_addr().unwrap(), "datagram {k}");
                        assert_eq!(frames.len(), frames_in(k), "datagram {k}");
                        for f in &frames {
                            assert_eq!(f.header.sequence, seq, "datagram {k}");
                            seq = seq.wrapping_add(1);
                        }
                        let last = frames.last().unwrap().span.end;
                        assert_eq!(last, a.datagram().len());
                    }
                }
            }
            let st = a.stats();
            assert_eq!(st.datagrams, 40);
            assert_eq!(st.datagrams_dropped, 10, "{}", st.summary());
            assert_eq!(a.peers().all(), &[b.local_addr().unwrap()]);
        });
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn unframed_datagrams_are_dropped_and_counted_by_the_kernel_and_a_burst_drains_without_waiting()
    {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let mut a = AsyncMavSocket::bind("127.0.0.1:0".parse().unwrap(), 1, 1)
                .await
                .unwrap();
            a.drop_unframed_in_kernel().unwrap();
            let to = a.local_addr().unwrap();
            let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
            let c = UdpSocket::bind("127.0.0.1:0").unwrap();
            // 20 unframed (garbage, empty, a frame cut short) among 20 valid datagrams, and one
            // with a bad CRC, which is framed and so still read and counted by the decoder.
            let mut cut = Vec::new();
            b.encoder.encode(&heartbeat(), &mut cut);
            cut.pop();
            let mut bad_crc = Vec::new();
            b.encoder.encode(&heartbeat(), &mut bad_crc);
            *bad_crc.last_mut().unwrap() ^= 0xFF;
            for k in 0..40 {
                match k % 6 {
                    1 => drop(c.send_to(b"garbage", to).unwrap()),
                    3 => drop(c.send_to(b"", to).unwrap()),
                    5 => drop(c.send_to(&cut, to).unwrap()),
                    _ => b.send_to(&[heartbeat()], to).unwrap(),
                }
            }
            c.send_to(&bad_crc, to).unwrap();
            let mut frames = Vec::new();
            let wait = Duration::from_secs(5);
            let first = tokio::time::timeout(wait, a.recv_into(&mut frames))
                .await
                .expect("datagram")
                .unwrap();
            assert_eq!(first.from, b.local_addr().unwrap());
            let mut valid = 1;
            let mut rest = 0;
            // The rest is queued already: taken without waiting, more than one batch of it.
            let deadline = std::time::Instant::now() + wait;
            while valid + rest < 21 && std::time::Instant::now() < deadline {
                match a.try_recv_into(&mut frames) {
                    Some(r) => {
                        let r = r.unwrap();
                        if r.error.is_none() {
                            assert_eq!(frames.len(), 1);
                            valid += 1;
                        } else {
                            assert_eq!(r.error, Some(DecodeError::BadCrc { msgid: 0 }));
                            rest += 1;
                        }
                    }
                    None => tokio::task::yield_now().await,
                }
            }
            assert_eq!((valid, rest), (20, 1));
            assert!(a.try_recv_into(&mut frames).is_none());
            let st = a.stats();
            assert_eq!(st.datagrams, 21, "{}", st.summary());
            assert_eq!(st.malformed, 0, "{}", st.summary());
            assert_eq!(st.bad_crc, 1, "{}", st.summary());
            assert_eq!(st.kernel_dropped, 20, "{}", st.summary());
        });
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_parked_socket_is_read_on_its_owners_wake_up_in_order_and_unparks_when_quiet() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let mut a = AsyncMavSocket::bind("127.0.0.1:0".parse().unwrap(), 1, 1)
                .await
                .unwrap();
            // A backstop far beyond the test: only the owner's reads can take what queues.
            a.pace_wake_ups_read_by_owner(Duration::from_secs(2), Duration::from_secs(600))
                .unwrap();
            let to = a.local_addr().unwrap();
            let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
            let mut frames = Vec::new();
            let wait = Duration::from_secs(10);
            let mut seq: Vec<u8> = Vec::new();
            // Not parked: nothing for the owner to read, the reactor wakes for datagrams.
            b.send_to(&[heartbeat()], to).unwrap();
            assert!(a.read_parked(&mut frames).is_none());
            for k in 0..2 {
                if k > 0 {
                    b.send_to(&[heartbeat()], to).unwrap();
                }
                tokio::time::timeout(wait, a.recv_into(&mut frames))
                    .await
                    .expect("datagram")
                    .unwrap();
                seq.extend(frames.iter().map(|f| f.header.sequence));
            }
            tokio::select! {
                biased;
                _ = a.recv_into(&mut frames) => panic!("nothing was sent"),
                _ = std::future::ready(()) => {}
            }
            assert!(a.is_parked());
            // 40 datagrams queue while parked (more than one batch); the owner's read takes
            // them all, in order, without the socket's own timer.
            for _ in 0..40 {
                b.send_to(&[heartbeat()], to).unwrap();
            }
            let deadline = std::time::Instant::now() + wait;
            while seq.len() < 42 && std::time::Instant::now() < deadline {
                let mut next = a.read_parked(&mut frames);
                while let Some(r) = next {
                    r.unwrap();
                    seq.extend(frames.iter().map(|f| f.header.sequence));
                    next = a.try_recv_into(&mut frames);
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            assert_eq!(seq, (0..42).collect::<Vec<u8>>());
            // Still parked after a read that found datagrams; a read that finds none leaves it
            // to the reactor again, which then hands out a datagram on arrival.
            assert!(a.is_parked());
            assert!(a.read_parked(&mut frames).is_none());
            b.send_to(&[heartbeat()], to).unwrap();
            tokio::time::timeout(wait, a.recv_into(&mut frames))
                .await
                .expect("read on arrival, not after the backstop")
                .unwrap();
            assert_eq!(frames[0].header.sequence, 42);
            assert!(!a.is_parked());
            assert_eq!(a.stats().datagrams, 43);
        });
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_paced_socket_parks_after_two_close_wake_ups_and_loses_nothing() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let mut a = AsyncMavSocket::bind("127.0.0.1:0".parse().unwrap(), 1, 1)
                .await
                .unwrap();
            // Long enough that the two receives below are always closer than 1.5 gaps.
            a.pace_wake_ups(Duration::from_secs(2)).unwrap();
            let to = a.local_addr().unwrap();
            let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
            let mut frames = Vec::new();
            let wait = Duration::from_secs(10);
            let mut seq: Vec<u8> = Vec::new();
            for _ in 0..2 {
                b.send_to(&[heartbeat()], to).unwrap();
                tokio::time::timeout(wait, a.recv_into(&mut frames))
                    .await
                    .expect("datagram")
                    .unwrap();
                seq.extend(frames.iter().map(|f| f.header.sequence));
                assert!(!a.is_parked());
            }
            // Two wake-ups in a row: the next receive parks the socket (polled once here).
            tokio::select! {
                biased;
                _ = a.recv_into(&mut frames) => panic!("nothing was sent"),
                _ = std::future::ready(()) => {}
            }
            assert!(a.is_parked());
            // Parked: it still sends, and what arrives meanwhile queues in the kernel.
            a.send_to(&[heartbeat()], b.local_addr().unwrap())
                .await
                .unwrap();
            let back = b.recv(Some(wait)).unwrap().expect("sent while parked");
            assert_eq!(back.frames.len(), 1);
            for _ in 0..3 {
                b.send_to(&[heartbeat()], to).unwrap();
            }
            tokio::time::timeout(wait, a.recv_into(&mut frames))
                .await
                .expect("the queued datagrams")
                .unwrap();
            seq.extend(frames.iter().map(|f| f.header.sequence));
            while let Some(r) = a.try_recv_into(&mut frames) {
                r.unwrap();
                seq.extend(frames.iter().map(|f| f.header.sequence));
            }
            assert_eq!(seq, vec![0, 1, 2, 3, 4]);
            // Quiet again: an empty paced read puts it back into the reactor, and a datagram
            // is read on its arrival.
            let late = async {
                tokio::time::sleep(Duration::from_secs(5)).await;
                b.send_to(&[heartbeat()], to).unwrap();
                std::future::pending::<()>().await;
            };
            tokio::select! {
                r = tokio::time::timeout(wait, a.recv_into(&mut frames)) => {
                    r.expect("the late datagram").unwrap();
                }
                _ = late => unreachable!(),
            }
            assert_eq!(frames.len(), 1);
            assert_eq!(frames[0].header.sequence, 5);
            assert!(!a.is_parked());
            assert_eq!(a.stats().datagrams, 6);
        });
    }

    #[test]
    fn socket_remembers_peers_and_answers_them() {
        let mut a = MavSocket::bind("127.0.0.1:0", 1, 1).unwrap();
        let mut b = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
        let a_addr = a.local_addr().unwrap();
        b.send_to(&[heartbeat()], a_addr).unwrap();
        let r = a
            .recv(Some(Duration::from_secs(5)))
            .unwrap()
            .expect("datagram");
        assert!(r.new_peer);
        assert_eq!(r.frames[0].header.system_id, 255);
        assert_eq!(a.peers().all(), &[b.local_addr().unwrap()]);
        a.send_to_peers(&[heartbeat(), heartbeat()]).unwrap();
        let r = b
            .recv(Some(Duration::from_secs(5)))
            .unwrap()
            .expect("reply");
        assert_eq!(r.frames.len(), 2);
        assert_eq!(a.stats().frames_sent, 2);
    }
}
