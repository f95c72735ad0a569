//! MAVLink over UDP, one datagram at a time: the codec shared by the simulator's shell and the
//! daemon's links.
//!
//! Why not rust-mavlink's own UDP connection: it keeps one byte-stream parser across datagrams
//! (so a truncated datagram can swallow the start of the next one), retries errors silently, and
//! hides the peer address. Here every datagram is decoded on its own with the crate's frame
//! pieces (`calculate_crc`, `Message::extra_crc`, `Message::parse`): each frame is
//! length-checked and CRC-checked; at the first framing error (bad magic, truncated frame, bad
//! CRC, bad payload) the rest of that datagram is dropped and counted, and nothing is carried to
//! the next datagram. A frame with a message id outside the common dialect is skipped (its length
//! is known, its CRC cannot be checked) and counted as unknown. Several frames in one datagram
//! (PX4 packs them that way) are all decoded.
//!
//! One socket answers several peers: every address that sent at least one valid frame is
//! remembered (up to [`MAX_PEERS`]) and [`MavSocket::send_to_peers`] serves them all. Outgoing
//! frames are MAVLink 2 with this end's system/component id and a wrapping sequence counter,
//! framed here (header, the crate's `Message::ser` payload, our own table-driven checksum in
//! the private `crc` module) rather than through `MAVLinkV2MessageRaw`, whose bit-at-a-time CRC
//! dominated the lockstep profile.
// Untrusted bytes (network, files) must never panic here (DESIGN.md, Bad input and faults).
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod crc;

use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::Duration;

use mav::MavMessage;
pub use mavlink::dialects::common as mav;
use mavlink::{MavHeader, MavlinkVersion, Message};

/// Most peers one socket remembers; later newcomers are served only once a slot is free.
pub const MAX_PEERS: usize = 16;
/// Largest datagram read [bytes] (the largest UDP payload).
pub const MAX_DATAGRAM: usize = 65_507;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const IFLAG_SIGNED: u8 = 0x01;
const V2_HEADER: usize = 10; // STX + 9 header bytes
const V1_HEADER: usize = 6; // STX + 5 header bytes
const CRC_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
/// Largest MAVLink payload [bytes] (the length field is one byte).
const MAX_PAYLOAD: usize = 255;

/// Why (the rest of) a datagram was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// A frame does not start with 0xFD or 0xFE, or the datagram is empty.
    BadMagic,
    /// A frame is longer than what is left of the datagram, or MAVLink 2 incompatibility flags
    /// this codec does not know (anything but signing).
    Malformed,
    /// The checksum does not match.
    BadCrc {
        /// Message id claimed by the frame.
        msgid: u32,
    },
    /// The payload does not decode as its message (e.g. an invalid enum value).
    BadPayload {
        /// Message id.
        msgid: u32,
    },
}

/// One decoded frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Sender's system id, component id and sequence.
    pub header: MavHeader,
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// The message.
    pub msg: MavMessage,
    /// The frame's bytes as received (for `.tlog` files).
    pub raw: Vec<u8>,
}

/// One decoded frame without a copy of its bytes: `span` says where they are in the datagram
/// (the receive path of a loop that wants no allocation per datagram, [`decode_datagram_at`]).
#[derive(Clone, Debug)]
pub struct FrameAt {
    /// Sender's system id, component id and sequence.
    pub header: MavHeader,
    /// MAVLink 1 or 2.
    pub version: MavlinkVersion,
    /// The message.
    pub msg: MavMessage,
    /// The frame's bytes in the datagram it was decoded from.
    pub span: std::ops::Range<usize>,
}

/// Receive and send counters of one socket. Every datagram lands in exactly one of
/// `datagrams_ok` or `datagrams_dropped` (dropped = at least one frame was thrown away).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Datagrams read.
    pub datagrams: u64,
    /// Datagrams whose every frame decoded.
    pub datagrams_ok: u64,
    /// Datagrams with at least one frame dropped.
    pub datagrams_dropped: u64,
    /// Frames decoded.
    pub frames: u64,
    /// Bad magic, truncated or unsupported frames.
    pub malformed: u64,
    /// Frames with a bad checksum.
    pub bad_crc: u64,
    /// Frames with a message id outside the dialect (skipped).
    pub unknown: u64,
    /// Frames whose payload did not decode.
    pub bad_payload: u64,
    /// Socket read errors (logged, counted, never fatal).
    pub recv_errors: u64,
    /// Socket send errors.
    pub send_errors: u64,
    /// Frames sent.
    pub frames_sent: u64,
}

impl LinkStats {
    /// All frames thrown away for any reason.
    pub fn rejected(&self) -> u64 {
        self.malformed + self.bad_crc + self.unknown + self.bad_payload
    }

    /// A one-line summary, e.g. for STATUSTEXT or stderr.
    pub fn summary(&self) -> String {
        format!(
            "rx dgrams={} frames={} malformed={} bad_crc={} unknown={} bad_payload={} recv_err={} tx frames={} send_err={}",
            self.datagrams,
            self.frames,
            self.malformed,
            self.bad_crc,
            self.unknown,
            self.bad_payload,
            self.recv_errors,
            self.frames_sent,
            self.send_errors
        )
    }
}

/// Decodes every frame of one datagram into `out` (appended), updating `stats`. Returns the
/// error that dropped the rest of the datagram, if any. Pure: no state survives the call.
pub fn decode_datagram(
    buf: &[u8],
    out: &mut Vec<Frame>,
    stats: &mut LinkStats,
) -> Option<DecodeError> {
    decode_each(buf, stats, |f| {
        out.push(Frame {
            header: f.header,
            version: f.version,
            msg: f.msg,
            raw: buf.get(f.span).unwrap_or_default().to_vec(),
        })
    })
}

/// [`decode_datagram`] without copying each frame's bytes: the frames are appended to `out`
/// with their place in `buf`. Same checks, same counters.
pub fn decode_datagram_at(
    buf: &[u8],
    out: &mut Vec<FrameAt>,
    stats: &mut LinkStats,
) -> Option<DecodeError> {
    decode_each(buf, stats, |f| out.push(f))
}

/// The datagram loop of both decoders: every good frame goes to `sink`.
fn decode_each(
    buf: &[u8],
    stats: &mut LinkStats,
    mut sink: impl FnMut(FrameAt),
) -> Option<DecodeError> {
    stats.datagrams += 1;
    let mut at = 0;
    let mut skipped = false;
    let err = loop {
        let rest = buf.get(at..).unwrap_or_default();
        if rest.is_empty() {
            if buf.is_empty() {
                stats.malformed += 1;
                break Some(DecodeError::BadMagic);
            }
            break None;
        }
        match decode_frame(rest) {
            Ok((len, Some((header, version, msg)))) => {
                stats.frames += 1;
                sink(FrameAt {
                    header,
                    version,
                    msg,
                    span: at..at + len,
                });
                at += len;
            }
            Ok((len, None)) => {
                stats.unknown += 1;
                skipped = true;
                at += len;
            }
            Err(e) => {
                match e {
                    DecodeError::BadMagic | DecodeError::Malformed => stats.malformed += 1,
                    DecodeError::BadCrc { .. } => stats.bad_crc += 1,
                    DecodeError::BadPayload { .. } => stats.bad_payload += 1,
                }
                break Some(e);
            }
        }
    };
    if err.is_some() || skipped {
        stats.datagrams_dropped += 1;
    } else {
        stats.datagrams_ok += 1;
    }
    err
}

/// A decoded frame's header, version and message.
type Decoded = (MavHeader, MavlinkVersion, MavMessage);

/// Decodes the frame at the start of `buf`: its length and the frame, or `None` for a
/// well-framed message outside the dialect.
fn decode_frame(buf: &[u8]) -> Result<(usize, Option<Decoded>), DecodeError> {
    let (version, header_len, sig_len) = match buf.first() {
        Some(&STX_V2) => {
            let flags = *buf.get(2).ok_or(DecodeError::Malformed)?;
            if flags & !IFLAG_SIGNED != 0 {
                return Err(DecodeError::Malformed);
            }
            let sig = if flags & IFLAG_SIGNED != 0 {
                SIGNATURE_LEN
            } else {
                0
            };
            (MavlinkVersion::V2, V2_HEADER, sig)
        }
        Some(&STX_V1) => (MavlinkVersion::V1, V1_HEADER, 0),
        _ => return Err(DecodeError::BadMagic),
    };
    let byte = |i: usize| buf.get(i).copied().ok_or(DecodeError::Malformed);
    let payload_len = byte(1)? as usize;
    let total = header_len + payload_len + CRC_LEN + sig_len;
    // everything below reads inside `frame`, whose length is now known to be `total`
    let frame = buf.get(..total).ok_or(DecodeError::Malformed)?;
    let (header, msgid) = match version {
        MavlinkVersion::V2 => (
            MavHeader {
                sequence: byte(4)?,
                system_id: byte(5)? as u32,
                component_id: byte(6)?,
            },
            u32::from_le_bytes([byte(7)?, byte(8)?, byte(9)?, 0]),
        ),
        MavlinkVersion::V1 => (
            MavHeader {
                sequence: byte(2)?,
                system_id: byte(3)? as u32,
                component_id: byte(4)?,
            },
            byte(5)? as u32,
        ),
    };
    if MavMessage::default_message_from_id(msgid).is_none() {
        return Ok((total, None));
    }
    let crc_at = header_len + payload_len;
    let crc_input = frame.get(1..crc_at).ok_or(DecodeError::Malformed)?;
    let crc = crc::frame_crc(crc_input, MavMessage::extra_crc(msgid));
    if crc != u16::from_le_bytes([byte(crc_at)?, byte(crc_at + 1)?]) {
        return Err(DecodeError::BadCrc { msgid });
    }
    let payload = frame
        .get(header_len..crc_at)
        .ok_or(DecodeError::Malformed)?;
    let msg = MavMessage::parse(version, msgid, payload)
        .map_err(|_| DecodeError::BadPayload { msgid })?;
    Ok((total, Some((header, version, msg))))
}

/// Encodes MAVLink 2 frames from one system/component with a wrapping sequence counter.
#[derive(Clone, Debug)]
pub struct Encoder {
    /// Our system id.
    pub system_id: u8,
    /// Our component id.
    pub component_id: u8,
    seq: u8,
}

impl Encoder {
    /// An encoder starting at sequence 0.
    pub fn new(system_id: u8, component_id: u8) -> Self {
        Self {
            system_id,
            component_id,
            seq: 0,
        }
    }

    /// Appends one frame carrying `msg` to `out`; returns the frame's length [bytes].
    ///
    /// MAVLink 2 (mavlink.io, Serialization): magic 0xFD, payload length, incompatibility and
    /// compatibility flags (both 0: unsigned, 8-bit system id), sequence, system id, component
    /// id, message id (3 bytes little-endian), the payload with its trailing zero bytes cut
    /// (`Message::ser` does that for V2, keeping at least one byte), then the checksum over
    /// everything after the magic plus the message's CRC_EXTRA, little-endian.
    pub fn encode(&mut self, msg: &MavMessage, out: &mut Vec<u8>) -> usize {
        let start = out.len();
        out.resize(start + V2_HEADER + MAX_PAYLOAD + CRC_LEN, 0);
        let n = self.frame_into(msg, out.get_mut(start..).unwrap_or_default());
        out.truncate(start + n);
        self.seq = self.seq.wrapping_add(1);
        n
    }

    /// Writes one frame at the start of `buf` (at least a header, the largest payload and a
    /// checksum long); returns its length, 0 if `buf` is too short (never, from `encode`).
    fn frame_into(&self, msg: &MavMessage, buf: &mut [u8]) -> usize {
        let Some((header, rest)) = buf.split_at_mut_checked(V2_HEADER) else {
            return 0;
        };
        let Some(payload) = rest.get_mut(..MAX_PAYLOAD) else {
            return 0;
        };
        // At most the message's encoded length, itself at most MAX_PAYLOAD.
        let len = msg.ser(MavlinkVersion::V2, payload).min(MAX_PAYLOAD);
        let id = msg.message_id();
        let [id0, id1, id2, _] = id.to_le_bytes();
        header.copy_from_slice(&[
            STX_V2,
            len as u8,
            0,
            0,
            self.seq,
            self.system_id,
            self.component_id,
            id0,
            id1,
            id2,
        ]);
        let crc_at = V2_HEADER + len;
        let Some(covered) = buf.get(1..crc_at) else {
            return 0;
        };
        let crc = crc::frame_crc(covered, MavMessage::extra_crc(id));
        let Some(dst) = buf.get_mut(crc_at..crc_at + CRC_LEN) else {
            return 0;
        };
        dst.copy_from_slice(&crc.to_le_bytes());
        crc_at + CRC_LEN
    }
}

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

/// One UDP socket speaking MAVLink (blocking std socket; the simulator's shell uses it, the
/// daemon wraps the same codec around a tokio socket).
pub struct MavSocket {
    sock: UdpSocket,
    /// Outgoing framing.
    pub encoder: Encoder,
    /// Counters.
    pub stats: LinkStats,
    /// Known peers.
    pub peers: Peers,
    buf: Vec<u8>,
    out: Vec<u8>,
    /// The blocking mode and read timeout last set (None = not set yet), to spare two
    /// syscalls per receive when they do not change.
    mode: Option<(bool, Option<Duration>)>,
}

/// What one [`MavSocket::recv`] produced.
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

/// What one `recv_into` produced besides the frames, which went to the caller's vector.
#[derive(Debug)]
pub struct RecvInfo<'a> {
    /// Sender.
    pub from: SocketAddr,
    /// The sender had not been seen before (and was remembered).
    pub new_peer: bool,
    /// Why the rest of the datagram was dropped.
    pub error: Option<DecodeError>,
    /// The datagram, which the frames' `span`s index (the socket's buffer, until its next
    /// receive).
    pub datagram: &'a [u8],
}

impl MavSocket {
    /// Binds `addr` (e.g. `127.0.0.1:0` for an ephemeral port).
    pub fn bind<A: ToSocketAddrs>(addr: A, system_id: u8, component_id: u8) -> io::Result<Self> {
        Ok(Self {
            sock: UdpSocket::bind(addr)?,
            encoder: Encoder::new(system_id, component_id),
            stats: LinkStats::default(),
            peers: Peers::default(),
            buf: vec![0; MAX_DATAGRAM],
            out: Vec::with_capacity(1024),
            mode: None,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.sock.local_addr()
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

    /// Waits up to `timeout` (None = forever, zero = poll) for one datagram and decodes it.
    /// `Ok(None)` on timeout. Read errors are counted and returned.
    pub fn recv(&mut self, timeout: Option<Duration>) -> io::Result<Option<Received>> {
        self.set_mode(timeout)?;
        match self.sock.recv_from(&mut self.buf) {
            Ok((n, from)) => {
                let mut frames = Vec::new();
                let datagram = self.buf.get(..n).unwrap_or_default();
                let error = decode_datagram(datagram, &mut frames, &mut self.stats);
                let new_peer = !frames.is_empty() && self.peers.note(from);
                Ok(Some(Received {
                    from,
                    new_peer,
                    frames,
                    error,
                }))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) => {
                self.stats.recv_errors += 1;
                Err(e)
            }
        }
    }

    /// [`MavSocket::recv`] into the caller's `frames` (cleared first; reused, so a loop
    /// allocates nothing per datagram), the frames' bytes left in the socket's buffer.
    pub fn recv_into(
        &mut self,
        timeout: Option<Duration>,
        frames: &mut Vec<FrameAt>,
    ) -> io::Result<Option<RecvInfo<'_>>> {
        frames.clear();
        self.set_mode(timeout)?;
        match self.sock.recv_from(&mut self.buf) {
            Ok((n, from)) => {
                let datagram = self.buf.get(..n).unwrap_or_default();
                let error = decode_datagram_at(datagram, frames, &mut self.stats);
                let new_peer = !frames.is_empty() && self.peers.note(from);
                Ok(Some(RecvInfo {
                    from,
                    new_peer,
                    error,
                    datagram,
                }))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) => {
                self.stats.recv_errors += 1;
                Err(e)
            }
        }
    }

    /// Encodes `msgs` as one datagram (several frames) and sends it to `to`.
    pub fn send_to(&mut self, msgs: &[MavMessage], to: SocketAddr) -> io::Result<()> {
        self.out.clear();
        for m in msgs {
            self.encoder.encode(m, &mut self.out);
        }
        self.send_raw_counted(to, msgs.len())
    }

    /// Encodes `msgs` once and sends the datagram to every known peer.
    pub fn send_to_peers(&mut self, msgs: &[MavMessage]) -> io::Result<()> {
        self.out.clear();
        for m in msgs {
            self.encoder.encode(m, &mut self.out);
        }
        let mut first_err = None;
        for i in 0..self.peers.addrs.len() {
            let Some(&to) = self.peers.addrs.get(i) else {
                break;
            };
            if let Err(e) = self.send_raw_counted(to, msgs.len()) {
                first_err.get_or_insert(e);
            }
        }
        first_err.map_or(Ok(()), Err)
    }

    /// Sends already-encoded bytes (a datagram built with [`Encoder`]) to `to`.
    pub fn send_bytes(&mut self, bytes: &[u8], frames: usize, to: SocketAddr) -> io::Result<()> {
        match self.sock.send_to(bytes, to) {
            Ok(_) => {
                self.stats.frames_sent += frames as u64;
                Ok(())
            }
            Err(e) => {
                self.stats.send_errors += 1;
                Err(e)
            }
        }
    }

    fn send_raw_counted(&mut self, to: SocketAddr, frames: usize) -> io::Result<()> {
        match self.sock.send_to(&self.out, to) {
            Ok(_) => {
                self.stats.frames_sent += frames as u64;
                Ok(())
            }
            Err(e) => {
                self.stats.send_errors += 1;
                Err(e)
            }
        }
    }
}

/// The same codec around a tokio socket (the daemon's links).
pub struct AsyncMavSocket {
    sock: tokio::net::UdpSocket,
    /// Outgoing framing.
    pub encoder: Encoder,
    /// Counters.
    pub stats: LinkStats,
    /// Known peers.
    pub peers: Peers,
    buf: Vec<u8>,
    out: Vec<u8>,
}

impl AsyncMavSocket {
    /// Binds `addr` (e.g. `127.0.0.1:0`). Needs a tokio runtime with I/O enabled.
    pub async fn bind(addr: SocketAddr, system_id: u8, component_id: u8) -> io::Result<Self> {
        Ok(Self {
            sock: tokio::net::UdpSocket::bind(addr).await?,
            encoder: Encoder::new(system_id, component_id),
            stats: LinkStats::default(),
            peers: Peers::default(),
            buf: vec![0; MAX_DATAGRAM],
            out: Vec::with_capacity(1024),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// Waits for one datagram and decodes it (cancel-safe: use it inside `tokio::select!` or
    /// `tokio::time::timeout`). Read errors are counted and returned.
    pub async fn recv(&mut self) -> io::Result<Received> {
        match self.sock.recv_from(&mut self.buf).await {
            Ok((n, from)) => {
                let mut frames = Vec::new();
                let datagram = self.buf.get(..n).unwrap_or_default();
                let error = decode_datagram(datagram, &mut frames, &mut self.stats);
                let new_peer = !frames.is_empty() && self.peers.note(from);
                Ok(Received {
                    from,
                    new_peer,
                    frames,
                    error,
                })
            }
            Err(e) => {
                self.stats.recv_errors += 1;
                Err(e)
            }
        }
    }

    /// [`AsyncMavSocket::recv`] into the caller's `frames` (cleared first; reused, so a loop
    /// allocates nothing per datagram), the frames' bytes left in the socket's buffer.
    /// Cancel-safe like `recv` (cancelled, `frames` is left empty).
    pub async fn recv_into(&mut self, frames: &mut Vec<FrameAt>) -> io::Result<RecvInfo<'_>> {
        frames.clear();
        match self.sock.recv_from(&mut self.buf).await {
            Ok((n, from)) => {
                let datagram = self.buf.get(..n).unwrap_or_default();
                let error = decode_datagram_at(datagram, frames, &mut self.stats);
                let new_peer = !frames.is_empty() && self.peers.note(from);
                Ok(RecvInfo {
                    from,
                    new_peer,
                    error,
                    datagram,
                })
            }
            Err(e) => {
                self.stats.recv_errors += 1;
                Err(e)
            }
        }
    }

    /// Encodes `msgs` as one datagram and sends it to `to`; returns the bytes sent (the frames,
    /// back to back, for `.tlog` files).
    pub async fn send_to(&mut self, msgs: &[MavMessage], to: SocketAddr) -> io::Result<&[u8]> {
        self.out.clear();
        for m in msgs {
            self.encoder.encode(m, &mut self.out);
        }
        match self.sock.send_to(&self.out, to).await {
            Ok(_) => {
                self.stats.frames_sent += msgs.len() as u64;
                Ok(&self.out)
            }
            Err(e) => {
                self.stats.send_errors += 1;
                Err(e)
            }
        }
    }
}

/// Splits a buffer of frames we encoded ourselves into the individual frames (for `.tlog`).
pub fn split_frames(mut buf: &[u8]) -> impl Iterator<Item = &[u8]> {
    std::iter::from_fn(move || {
        let (true, Some(&STX_V2), Some(&len)) = (buf.len() >= V2_HEADER, buf.first(), buf.get(1))
        else {
            return None;
        };
        let total = (V2_HEADER + len as usize + CRC_LEN).min(buf.len());
        let (frame, rest) = buf.split_at(total);
        buf = rest;
        Some(frame)
    })
}

/// The socket's descriptor, for waiting on it with a precise deadline (`crate::rt`).
#[cfg(unix)]
impl std::os::fd::AsRawFd for MavSocket {
    fn as_raw_fd(&self) -> std::os::fd::RawFd {
        self.sock.as_raw_fd()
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

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
            custom_mode: 7,
            mavtype: mav::MavType::MAV_TYPE_FIXED_WING,
            autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: mav::MavModeFlag::empty(),
            system_status: mav::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn encoded(msgs: &[MavMessage]) -> Vec<u8> {
        let mut enc = Encoder::new(1, 1);
        let mut out = Vec::new();
        for m in msgs {
            enc.encode(m, &mut out);
        }
        out
    }

    #[test]
    fn round_trip_two_frames_in_one_datagram() {
        let hil = MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
            time_usec: 4000,
            controls: [0.25; 16],
            ..Default::default()
        });
        let buf = encoded(&[heartbeat(), hil]);
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        assert_eq!(decode_datagram(&buf, &mut frames, &mut st), None);
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].header.sequence, 0);
        assert_eq!(frames[1].header.sequence, 1);
        assert_eq!(frames[0].raw.len() + frames[1].raw.len(), buf.len());
        match &frames[1].msg {
            MavMessage::HIL_ACTUATOR_CONTROLS(d) => {
                assert_eq!(d.time_usec, 4000);
                assert_eq!(d.controls[3], 0.25);
            }
            m => panic!("{m:?}"),
        }
        assert_eq!(st.datagrams_ok, 1);
        assert_eq!(st.rejected(), 0);
        assert_eq!(split_frames(&buf).count(), 2);
    }

    #[test]
    fn every_truncation_is_rejected_and_leaves_nothing_behind() {
        let good = encoded(&[heartbeat()]);
        let mut st = LinkStats::default();
        for cut in 0..good.len() {
            let mut frames = Vec::new();
            let e = decode_datagram(&good[..cut], &mut frames, &mut st);
            assert!(e.is_some(), "cut at {cut} accepted");
            assert!(frames.is_empty());
            // The next, intact datagram decodes: no parser state survived.
            let mut f2 = Vec::new();
            assert_eq!(decode_datagram(&good, &mut f2, &mut st), None);
            assert_eq!(f2.len(), 1);
        }
        assert_eq!(st.datagrams_dropped, good.len() as u64);
        assert_eq!(st.datagrams_ok, good.len() as u64);
    }

    #[test]
    fn flipped_byte_is_a_bad_crc() {
        let mut buf = encoded(&[heartbeat()]);
        buf[12] ^= 0x40; // inside the payload
        let mut st = LinkStats::default();
        let e = decode_datagram(&buf, &mut Vec::new(), &mut st);
        assert_eq!(e, Some(DecodeError::BadCrc { msgid: 0 }));
        assert_eq!(st.bad_crc, 1);
    }

    #[test]
    fn unknown_message_is_skipped_and_the_next_frame_kept() {
        let mut buf = encoded(&[heartbeat()]);
        // A well-framed message with an id no dialect uses (0xFFFFFF), 3-byte payload.
        let mut alien = vec![STX_V2, 3, 0, 0, 0, 9, 9, 0xFF, 0xFF, 0xFF, 1, 2, 3, 0, 0];
        alien.extend_from_slice(&buf);
        buf = alien;
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        assert_eq!(decode_datagram(&buf, &mut frames, &mut st), None);
        assert_eq!(frames.len(), 1);
        assert_eq!(st.unknown, 1);
        assert_eq!(st.datagrams_dropped, 1);
    }

    #[test]
    fn garbage_is_bad_magic() {
        let mut st = LinkStats::default();
        let e = decode_datagram(b"hello world", &mut Vec::new(), &mut st);
        assert_eq!(e, Some(DecodeError::BadMagic));
        assert_eq!(st.malformed, 1);
        assert_eq!(
            decode_datagram(&[], &mut Vec::new(), &mut st),
            Some(DecodeError::BadMagic)
        );
    }

    /// Our framing against the crate's `MAVLinkV2MessageRaw::serialize_message`, frame by frame.
    fn assert_same_as_crate(enc: &mut Encoder, msg: &MavMessage) {
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.serialize_message(
            MavHeader {
                system_id: enc.system_id as u32,
                component_id: enc.component_id,
                sequence: enc.seq,
            },
            msg,
        );
        let mut out = vec![0xAA]; // appended, not overwritten
        let n = enc.encode(msg, &mut out);
        assert_eq!(n, raw.raw_bytes().len(), "{msg:?}");
        assert_eq!(&out[1..], raw.raw_bytes(), "{msg:?}");
        assert_eq!(out[0], 0xAA);
    }

    fn spread() -> Vec<MavMessage> {
        let mut param_id = [0u8; 16];
        param_id[..8].copy_from_slice(b"NDSC_K_X");
        let mut text = [0u8; 50];
        text[..11].copy_from_slice(b"hello world");
        vec![
            heartbeat(),
            MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
                time_usec: 123_456_789,
                controls: [
                    0.1, -0.2, 0.3, 0.9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                ],
                mode: mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                    | mav::MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
                flags: mav::HilActuatorControlsFlags::from_bits_truncate(1),
            }),
            MavMessage::HIL_STATE_QUATERNION(mav::HIL_STATE_QUATERNION_DATA {
                time_usec: 4000,
                attitude_quaternion: [0.9, 0.1, -0.2, 0.3],
                rollspeed: 0.01,
                pitchspeed: -0.02,
                yawspeed: 0.03,
                lat: 473_977_420,
                lon: 85_455_940,
                alt: 488_000,
                vx: 1500,
                vy: -20,
                vz: 3,
                ind_airspeed: 1500,
                true_airspeed: 1510,
                xacc: 1,
                yacc: -2,
                zacc: -1000,
            }),
            // Trailing zero bytes (the value 0.0, type and index at the end of the wire order
            // are zero except param_type): truncated in MAVLink 2.
            MavMessage::PARAM_VALUE(mav::PARAM_VALUE_DATA {
                param_value: 0.0,
                param_count: 0,
                param_index: 0,
                param_id: param_id.into(),
                param_type: mav::MavParamType::MAV_PARAM_TYPE_UINT8,
            }),
            MavMessage::PARAM_VALUE(mav::PARAM_VALUE_DATA {
                param_value: 0.0,
                param_count: 0,
                param_index: 0,
                param_id: [0u8; 16].into(),
                param_type: mav::MavParamType::DEFAULT,
            }),
            MavMessage::STATUSTEXT(mav::STATUSTEXT_DATA {
                severity: mav::MavSeverity::MAV_SEVERITY_WARNING,
                text: text.into(),
            }),
            // A message with extension fields in the XML (progress, result_param2, targets):
            // this build of the crate does not emit extensions, so only the base fields go out.
            MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                command: mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                result: mav::MavResult::MAV_RESULT_ACCEPTED,
            }),
            MavMessage::default_message_from_id(0).unwrap(),
        ]
    }

    #[test]
    fn frames_are_byte_identical_to_the_crates() {
        let mut enc = Encoder::new(1, 1);
        for m in spread() {
            assert_same_as_crate(&mut enc, &m);
        }
        let mut gcs = Encoder::new(255, 190);
        for m in spread() {
            assert_same_as_crate(&mut gcs, &m);
        }
    }

    #[test]
    fn sequence_wraps_at_255_and_frames_stay_identical() {
        let mut enc = Encoder::new(7, 42);
        let msgs = spread();
        for k in 0..300 {
            assert_eq!(enc.seq, (k % 256) as u8);
            assert_same_as_crate(&mut enc, &msgs[k % msgs.len()]);
        }
    }

    #[test]
    fn decode_at_finds_the_same_frames_and_their_bytes() {
        let mut buf = encoded(&spread());
        // An unknown frame in the middle, then garbage: skipped, then the rest dropped.
        let mut alien = vec![STX_V2, 3, 0, 0, 0, 9, 9, 0xFF, 0xFF, 0xFF, 1, 2, 3, 0, 0];
        alien.extend_from_slice(&encoded(&[heartbeat()]));
        buf.extend_from_slice(&alien);
        buf.extend_from_slice(b"junk");
        let (mut owned, mut at) = (Vec::new(), Vec::new());
        let (mut st1, mut st2) = (LinkStats::default(), LinkStats::default());
        let e1 = decode_datagram(&buf, &mut owned, &mut st1);
        let e2 = decode_datagram_at(&buf, &mut at, &mut st2);
        assert_eq!(e1, Some(DecodeError::BadMagic));
        assert_eq!(e1, e2);
        assert_eq!(st1, st2);
        assert_eq!(owned.len(), spread().len() + 1);
        assert_eq!(owned.len(), at.len());
        let mut end = 0;
        for (o, a) in owned.iter().zip(&at) {
            assert_eq!(o.header, a.header);
            assert_eq!(o.msg, a.msg);
            assert_eq!(o.raw, &buf[a.span.clone()]);
            assert!(a.span.start >= end); // in order, not overlapping
            end = a.span.end;
        }
    }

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
        let first = r.datagram.to_vec();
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
        assert_eq!(frames[0].span, 0..r.datagram.len());
        assert_eq!(frames.capacity(), cap);
        assert_eq!(a.stats.frames, 4);
    }

    #[test]
    fn sequence_wraps() {
        let mut enc = Encoder::new(1, 1);
        let mut out = Vec::new();
        for _ in 0..257 {
            out.clear();
            enc.encode(&heartbeat(), &mut out);
        }
        assert_eq!(out[4], 0); // 257th frame: sequence 256 mod 256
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
        assert_eq!(a.peers.all(), &[b.local_addr().unwrap()]);
        a.send_to_peers(&[heartbeat(), heartbeat()]).unwrap();
        let r = b
            .recv(Some(Duration::from_secs(5)))
            .unwrap()
            .expect("reply");
        assert_eq!(r.frames.len(), 2);
        assert_eq!(a.stats.frames_sent, 2);
    }
}
