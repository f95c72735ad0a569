//! `ndsc-link`: MAVLink over UDP for both processes, the daemon (`ndscd`) and the simulator's
//! shell (`ndsc-sim`).
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `codec.rs` | MAVLink 2 framing one datagram at a time (no parser state between datagrams): the decoder and the encoder |
//! | `crc.rs` | MAVLink's checksum (CRC-16/MCRF4XX), table-driven |
//! | `stats.rs` | [`LinkStats`]: what the decoder threw away and why, what the socket sent |
//! | `mmsg.rs`, `filter.rs` | Linux: several datagrams per system call; a socket filter that has the kernel drop unframed datagrams |
//! | `socket.rs` | [`MavSocket`] (blocking) and [`AsyncMavSocket`] (tokio) around one receive path; the [`Peers`] a socket answers |
//! | `rt.rs` | real-time helpers for the loop threads: a precise wait on a socket, timer slack, SCHED_FIFO |
//!
//! The message types are rust-mavlink's common dialect, re-exported as [`mav`], built with the
//! MAVLink 2 extension fields.

pub mod codec;
pub mod crc;
#[cfg(target_os = "linux")]
pub mod filter;
#[cfg(target_os = "linux")]
pub mod mmsg;
pub mod rt;
pub mod socket;
pub mod stats;

pub use codec::{
    decode_datagram, decode_datagram_at, split_frames, DecodeError, Encoder, Frame, FrameAt,
};
pub use mavlink::dialects::common as mav;
pub use socket::{AsyncMavSocket, MavSocket, Peers, Received, RecvInfo, MAX_DATAGRAM, MAX_PEERS};
pub use stats::LinkStats;

/// The dialect's enum value of a number kept as an integer elsewhere, e.g.
/// `mav_enum::<mav::MavCmd>(400u16)`; `None` when the dialect has no such value.
pub fn mav_enum<T: num_traits::FromPrimitive>(v: impl Into<u64>) -> Option<T> {
    T::from_u64(v.into())
}
