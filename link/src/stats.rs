//! The counters of one link: what the decoder threw away and why, and what the socket sent.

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
    /// Datagrams the kernel dropped before queueing them for us: unframed ones, by the socket
    /// filter of a link that has it (they are not counted in `datagrams` or `malformed`), and
    /// any a full receive buffer dropped. As of the last datagram received (the kernel reports
    /// the count with each datagram); 0 on a socket without the filter.
    pub kernel_dropped: u64,
}

impl LinkStats {
    /// All frames thrown away for any reason.
    pub fn rejected(&self) -> u64 {
        self.malformed + self.bad_crc + self.unknown + self.bad_payload
    }

    /// A one-line summary, e.g. for STATUSTEXT or stderr.
    pub fn summary(&self) -> String {
        format!(
            "rx dgrams={} frames={} malformed={} bad_crc={} unknown={} bad_payload={} recv_err={} kernel_drop={} tx frames={} send_err={}",
            self.datagrams,
            self.frames,
            self.malformed,
            self.bad_crc,
            self.unknown,
            self.bad_payload,
            self.recv_errors,
            self.kernel_dropped,
            self.frames_sent,
            self.send_errors
        )
    }
}
