//! Several datagrams per system call (Linux `recvmmsg(2)`): under a flood of the ground link
//! (10 000 datagrams/s) one `recvfrom` per datagram was the largest cost of the daemon's
//! receive path (docs/PERFORMANCE.md). The datagrams land in fixed slots of one buffer allocated
//! once, so nothing is allocated per datagram either.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, SocketAddrV6};
use std::os::fd::RawFd;

use crate::socket::MAX_DATAGRAM;

/// Datagrams taken per system call at most.
pub const BATCH: usize = 16;

/// The datagrams of the last `recvmmsg`, handed out one by one.
#[derive(Debug)]
pub(crate) struct Batch {
    /// (length [bytes], sender) of each datagram received, slot k at `k * MAX_DATAGRAM`.
    got: Vec<(usize, SocketAddr)>,
    next: usize,
    /// The last `fill` took a full batch: more may be queued.
    full: bool,
    /// The socket's drop count as the kernel last reported it with a datagram (`SO_RXQ_OVFL`,
    /// on when [`crate::filter::attach`]ed; reported only once non-zero).
    kernel_drops: u32,
}

impl Batch {
    pub(crate) fn new() -> Self {
        Self {
            got: Vec::with_capacity(BATCH),
            next: 0,
            full: false,
            kernel_drops: 0,
        }
    }

    /// Bytes of buffer the slots need.
    pub(crate) const fn buffer_len() -> usize {
        BATCH * MAX_DATAGRAM
    }

    /// The next datagram not handed out yet: (slot start in the buffer, length, sender).
    pub(crate) fn pop(&mut self) -> Option<(usize, usize, SocketAddr)> {
        let &(len, from) = self.got.get(self.next)?;
        let start = self.next * MAX_DATAGRAM;
        self.next += 1;
        Some((start, len, from))
    }

    /// Every datagram of the last [`Batch::fill`] was handed out.
    pub(crate) fn is_drained(&self) -> bool {
        self.next >= self.got.len()
    }

    /// The last [`Batch::fill`] took all [`BATCH`] slots, so more datagrams may be queued.
    pub(crate) fn maybe_more(&self) -> bool {
        self.full
    }

    /// Datagrams the kernel dropped for this socket before it queued them, as of the last
    /// datagram received: the socket filter's and a full receive buffer's.
    pub(crate) fn kernel_drops(&self) -> u32 {
        self.kernel_drops
    }

    /// Receives up to [`BATCH`] datagrams from `fd` without blocking into the slots of `buf`
    /// (at least [`Batch::buffer_len`] bytes). `WouldBlock` when the queue is empty now: none
    /// was queued, or fewer than [`BATCH`] (kept for [`Batch::pop`] all the same).
    pub(crate) fn fill(&mut self, fd: RawFd, buf: &mut [u8]) -> io::Result<usize> {
        self.got.clear();
        self.next = 0;
        self.full = false;
        // SAFETY: all-zero is a valid value of these plain C structs.
        let mut iov: [libc::iovec; BATCH] = unsafe { std::mem::zeroed() };
        let mut addrs: [libc::sockaddr_storage; BATCH] = unsafe { std::mem::zeroed() };
        let mut hdrs: [libc::mmsghdr; BATCH] = unsafe { std::mem::zeroed() };
        // Room for one SO_RXQ_OVFL message (a u32) per datagram, aligned as a cmsghdr.
        let mut ctrl = [[0u64; CTRL_WORDS]; BATCH];
        let mut slots = 0;
        for ((((chunk, v), a), h), c) in buf
            .chunks_exact_mut(MAX_DATAGRAM)
            .zip(iov.iter_mut())
            .zip(addrs.iter_mut())
            .zip(hdrs.iter_mut())
            .zip(ctrl.iter_mut())
        {
            *v = libc::iovec {
                iov_base: chunk.as_mut_ptr().cast(),
                iov_len: chunk.len(),
            };
            h.msg_hdr.msg_name = (a as *mut libc::sockaddr_storage).cast();
            h.msg_hdr.msg_namelen = std::mem::size_of::<libc::sockaddr_storage>() as _;
            h.msg_hdr.msg_iov = v as *mut libc::iovec;
            h.msg_hdr.msg_iovlen = 1;
            h.msg_hdr.msg_control = c.as_mut_ptr().cast();
            h.msg_hdr.msg_controllen = std::mem::size_of_val(c) as _;
            slots += 1;
        }
        // SAFETY: `hdrs[..slots]` point at live iovecs, addresses and buffer slots of the
        // sizes given, none of which is moved or otherwise touched until the call returns.
        let r = unsafe {
            libc::recvmmsg(
                fd,
                hdrs.as_mut_ptr(),
                slots as libc::c_uint,
                libc::MSG_DONTWAIT,
                std::ptr::null_mut(),
            )
        };
        if r < 0 {
            return Err(io::Error::last_os_error());
        }
        for (h, a) in hdrs.iter().zip(addrs.iter()).take(r as usize) {
            // A UDP socket of the inet families only ever reports those.
            let from = socket_addr(a).unwrap_or_else(|| (Ipv4Addr::UNSPECIFIED, 0).into());
            self.got
                .push(((h.msg_len as usize).min(MAX_DATAGRAM), from));
            if let Some(d) = rxq_ovfl(&h.msg_hdr) {
                self.kernel_drops = self.kernel_drops.max(d);
            }
        }
        if (r as usize) < slots {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        self.full = true;
        Ok(self.got.len())
    }
}

/// 64-bit words of control buffer per datagram: CMSG_SPACE(4) is 24 bytes on 64-bit Linux.
const CTRL_WORDS: usize = 4;

/// The drop count of an `SO_RXQ_OVFL` control message in `h`, if the kernel wrote one.
fn rxq_ovfl(h: &libc::msghdr) -> Option<u32> {
    // SAFETY: `h` is a header the kernel just filled: its control pointer and length describe
    // a buffer of ours that is still alive, and CMSG_* walk only inside that length.
    unsafe {
        let mut c = libc::CMSG_FIRSTHDR(h);
        while !c.is_null() {
            if (*c).cmsg_level == libc::SOL_SOCKET && (*c).cmsg_type == libc::SO_RXQ_OVFL {
                return Some(std::ptr::read_unaligned(libc::CMSG_DATA(c).cast::<u32>()));
            }
            c = libc::CMSG_NXTHDR(h, c);
        }
    }
    None
}

/// The sender's address in `a`, for the inet families.
fn socket_addr(a: &libc::sockaddr_storage) -> Option<SocketAddr> {
    match a.ss_family as libc::c_int {
        libc::AF_INET => {
            // SAFETY: the kernel wrote a sockaddr_in (family AF_INET) into the storage, which
            // is larger and at least as aligned.
            let s: &libc::sockaddr_in =
                unsafe { &*(a as *const libc::sockaddr_storage).cast::<libc::sockaddr_in>() };
            let ip = Ipv4Addr::from(u32::from_be(s.sin_addr.s_addr));
            Some(SocketAddr::from((ip, u16::from_be(s.sin_port))))
        }
        libc::AF_INET6 => {
            // SAFETY: as above, a sockaddr_in6 for AF_INET6.
            let s: &libc::sockaddr_in6 =
                unsafe { &*(a as *const libc::sockaddr_storage).cast::<libc::sockaddr_in6>() };
            Some(SocketAddr::V6(SocketAddrV6::new(
                Ipv6Addr::from(s.sin6_addr.s6_addr),
                u16::from_be(s.sin6_port),
                s.sin6_flowinfo,
                s.sin6_scope_id,
            )))
        }
        _ => None,
    }
}
