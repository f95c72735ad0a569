//! A socket filter (classic BPF, `SO_ATTACH_FILTER`, Linux `socket(7)`) that has the kernel
//! drop, before they are queued, the datagrams whose first MAVLink frame is not even framed:
//! empty, a first byte other than 0xFD / 0xFE, MAVLink 2 incompatibility flags other than
//! signing, or shorter than the first frame's header, payload, checksum (and signature) claim.
//! The decoder ([`crate::codec`]) drops exactly those datagrams whole at their first frame
//! (`BadMagic` / `Malformed`, no frame decoded), so the filter changes which counter sees them
//! (the kernel's drop count, [`crate::LinkStats::kernel_dropped`], for the link's `malformed`)
//! and nothing else: every datagram the decoder would take a frame from still arrives. Under a
//! flood of garbage the daemon then neither wakes nor reads for it (docs/PERFORMANCE.md).
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io;
use std::os::fd::RawFd;

// Classic BPF opcodes (linux/filter.h, linux/bpf_common.h).
const LD: u16 = 0x00;
const ST: u16 = 0x02;
const ALU: u16 = 0x04;
const JMP: u16 = 0x05;
const RET: u16 = 0x06;
const MISC: u16 = 0x07;
const W: u16 = 0x00;
const B: u16 = 0x10;
const ABS: u16 = 0x20;
const MEM: u16 = 0x60;
const LEN: u16 = 0x80;
const ADD: u16 = 0x00;
const MUL: u16 = 0x20;
const AND: u16 = 0x50;
const JEQ: u16 = 0x10;
const JGE: u16 = 0x30;
const JSET: u16 = 0x40;
const K: u16 = 0x00;
const X: u16 = 0x08;
const TAX: u16 = 0x00;

/// Where the UDP payload starts in what a UDP socket's filter sees: the UDP header, 8 bytes
/// (RFC 768), comes first.
const UDP_HEADER: u32 = 8;
/// MAVLink 1 / 2 header lengths with the magic byte, the checksum and the signature [bytes]
/// (mavlink.io, Serialization; the same constants as the codec's).
const V1_HEADER: u32 = 6;
const V2_HEADER: u32 = 10;
const CRC_LEN: u32 = 2;
const SIGNATURE_LEN: u32 = 13;

const fn op(code: u16, jt: u8, jf: u8, k: u32) -> libc::sock_filter {
    libc::sock_filter { code, jt, jf, k }
}

/// The program. A load past the end of the packet ends it with 0 (drop): an empty datagram, or
/// one too short for the header bytes read, goes that way. A jump's offsets count from the next
/// instruction; the labels (instruction numbers) are in the comments.
const PROGRAM: [libc::sock_filter; 25] = [
    // 0: M[0] = length of UDP header and payload
    op(LD | W | LEN, 0, 0, 0),
    op(ST, 0, 0, 0),
    // 2: the magic byte: 0xFD -> 10, 0xFE -> 5, anything else -> 23
    op(LD | B | ABS, 0, 0, UDP_HEADER),
    op(JMP | JEQ | K, 6, 0, 0xFD),
    op(JMP | JEQ | K, 0, 18, 0xFE),
    // 5: MAVLink 1: keep if the length is at least UDP header + 6 + payload length + 2
    op(LD | B | ABS, 0, 0, UDP_HEADER + 1),
    op(ALU | ADD | K, 0, 0, UDP_HEADER + V1_HEADER + CRC_LEN),
    op(MISC | TAX, 0, 0, 0),
    op(LD | MEM, 0, 0, 0),
    op(JMP | JGE | X, 14, 13, 0), // -> 24 / 23
    // 10: MAVLink 2: incompatibility flags other than signing -> 23
    op(LD | B | ABS, 0, 0, UDP_HEADER + 2),
    op(JMP | JSET | K, 11, 0, 0xFE),
    // 12: M[1] = signature length (13 if signed, else 0)
    op(ALU | AND | K, 0, 0, 1),
    op(ALU | MUL | K, 0, 0, SIGNATURE_LEN),
    op(ST, 0, 0, 1),
    // 15: keep if the length is at least UDP header + 10 + payload length + 2 + M[1]
    op(LD | B | ABS, 0, 0, UDP_HEADER + 1),
    op(ALU | ADD | K, 0, 0, UDP_HEADER + V2_HEADER + CRC_LEN),
    op(MISC | TAX, 0, 0, 0),
    op(LD | MEM, 0, 0, 1),
    op(ALU | ADD | X, 0, 0, 0),
    op(MISC | TAX, 0, 0, 0),
    op(LD | MEM, 0, 0, 0),
    op(JMP | JGE | X, 1, 0, 0), // -> 24 / 23
    // 23: drop
    op(RET | K, 0, 0, 0),
    // 24: keep all of it
    op(RET | K, 0, 0, u32::MAX),
];

/// Attaches the filter to the UDP socket `fd` and has the kernel report its drop count with
/// each datagram (`SO_RXQ_OVFL`, read by [`crate::mmsg`]): the datagrams the filter dropped
/// and those a full receive buffer dropped.
pub fn attach(fd: RawFd) -> io::Result<()> {
    let fprog = libc::sock_fprog {
        len: PROGRAM.len() as u16,
        filter: PROGRAM.as_ptr().cast_mut(),
    };
    // SAFETY: `fprog` points at the program, alive for the call; the kernel copies it and
    // writes nothing through the pointer.
    let r = unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_ATTACH_FILTER,
            (&fprog as *const libc::sock_fprog).cast(),
            std::mem::size_of::<libc::sock_fprog>() as libc::socklen_t,
        )
    };
    if r != 0 {
        return Err(io::Error::last_os_error());
    }
    let on: libc::c_int = 1;
    // SAFETY: a c_int option value of the size given.
    let r = unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RXQ_OVFL,
            (&on as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if r != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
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
    use crate::codec::tests::heartbeat;
    use crate::{decode_datagram_at, DecodeError, Encoder, LinkStats};
    use std::net::UdpSocket;
    use std::os::fd::AsRawFd;
    use std::time::Duration;

    /// The decoder's verdict: the datagram is dropped whole at its first frame's framing.
    fn unframed(d: &[u8]) -> bool {
        let mut frames = Vec::new();
        let mut st = LinkStats::default();
        let e = decode_datagram_at(d, &mut frames, &mut st);
        frames.is_empty()
            && st.unknown == 0
            && matches!(e, Some(DecodeError::BadMagic | DecodeError::Malformed))
    }

    /// Datagrams around every edge the filter tests: each magic, flags, and lengths from well
    /// short of the first frame's claim to past it, plus real frames (one, two, signed).
    fn datagrams() -> Vec<Vec<u8>> {
        let mut out: Vec<Vec<u8>> = vec![vec![], vec![0xFD], vec![0xFE], vec![0xFD, 3], vec![0]];
        let mut enc = Encoder::new(255, 190);
        let mut one = Vec::new();
        enc.encode(&heartbeat(), &mut one);
        let mut two = one.clone();
        enc.encode(&heartbeat(), &mut two);
        let mut signed = one.clone();
        signed[2] = 1;
        signed.extend([7u8; 13]);
        for d in [&one, &two, &signed] {
            for cut in [0, 1, 13, 14] {
                out.push(d[..d.len().saturating_sub(cut)].to_vec());
            }
        }
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for k in 0..600u64 {
            let magic = [0xFD, 0xFE, rnd() as u8][(k % 3) as usize];
            let len_byte = rnd() as u8;
            let flags = [0, 1, rnd() as u8][(k / 3 % 3) as usize];
            let (header, sig) = match magic {
                0xFD => (10, if flags == 1 { 13 } else { 0 }),
                _ => (6, 0),
            };
            let claim = header + len_byte as usize + 2 + sig;
            let len = match k % 5 {
                0 => (rnd() % 300) as usize,
                _ => (claim + (rnd() % 7) as usize).saturating_sub(3),
            };
            let mut d: Vec<u8> = (0..len).map(|_| rnd() as u8).collect();
            if let Some(b) = d.get_mut(0) {
                *b = magic;
            }
            if let Some(b) = d.get_mut(1) {
                *b = len_byte;
            }
            if let (Some(b), 0xFD) = (d.get_mut(2), magic) {
                *b = flags;
            }
            out.push(d);
        }
        out
    }

    #[test]
    fn the_kernel_drops_exactly_the_datagrams_the_decoder_drops_whole_at_their_first_frame() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        attach(rx.as_raw_fd()).unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = rx.local_addr().unwrap();
        let mut marker = Vec::new();
        Encoder::new(9, 9).encode(&heartbeat(), &mut marker);
        let all = datagrams();
        let (mut kept, mut dropped) = (0, 0);
        let mut buf = vec![0u8; 70_000];
        // In chunks (the receive buffer holds a few hundred small datagrams), each closed by a
        // marker that passes, so what the kernel kept of a chunk is what came before it.
        for chunk in all.chunks(32) {
            for d in chunk {
                tx.send_to(d, to).unwrap();
            }
            tx.send_to(&marker, to).unwrap();
            let mut got = Vec::new();
            loop {
                let n = rx.recv(&mut buf).expect("the marker within 5 s");
                if buf[..n] == marker[..] {
                    break;
                }
                got.push(buf[..n].to_vec());
            }
            let want: Vec<Vec<u8>> = chunk.iter().filter(|d| !unframed(d)).cloned().collect();
            assert_eq!(got, want);
            kept += want.len();
            dropped += chunk.len() - want.len();
        }
        // Both verdicts well represented.
        assert!(
            kept > 150 && dropped > 150,
            "kept {kept}, dropped {dropped}"
        );
    }
}
