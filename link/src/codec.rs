//! MAVLink 2 framing, one datagram at a time: the decoder and the encoder both ends use.
//!
//! Why not rust-mavlink's own UDP connection: it keeps one byte-stream parser across datagrams
//! (so a truncated datagram can swallow the start of the next one), retries errors silently, and
//! hides the peer address. Here every datagram is decoded on its own with the crate's frame
//! pieces (`Message::extra_crc`, `Message::parse`) and our checksum: each frame is
//! length-checked and CRC-checked; at the first framing error (bad magic, truncated frame, bad
//! CRC, bad payload) the rest of that datagram is dropped and counted, and nothing is carried to
//! the next datagram. A frame with a message id outside the common dialect is skipped (its length
//! is known, its CRC cannot be checked) and counted as unknown. Several frames in one datagram
//! (PX4 packs them that way) are all decoded. A payload shorter than its message (MAVLink 2's
//! trailing zeros cut, a MAVLink 1 sender without the extension fields) reads as zeros past its
//! end, as the crate's `parse` does.
//!
//! Outgoing frames are MAVLink 2 with this end's system/component id and a wrapping sequence
//! counter, framed here (header, the crate's `Message::ser` payload with its extension fields,
//! our own table-driven checksum in [`crate::crc`]) rather than through `MAVLinkV2MessageRaw`,
//! whose bit-at-a-time CRC dominated the lockstep profile.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mavlink::{MavHeader, MavlinkVersion, Message};

use crate::crc;
use crate::mav::MavMessage;
use crate::LinkStats;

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
    // The dialect's CRC_EXTRA is a `match` on the id, 0 for an id outside it: cheaper than
    // building the id's default message only to learn that it exists. No message of the common
    // dialect has a CRC_EXTRA of 0; one that had would still be told apart by the second test.
    let extra = MavMessage::extra_crc(msgid);
    if extra == 0 && MavMessage::default_message_from_id(msgid).is_none() {
        return Ok((total, None));
    }
    let crc_at = header_len + payload_len;
    let crc_input = frame.get(1..crc_at).ok_or(DecodeError::Malformed)?;
    let crc = crc::frame_crc(crc_input, extra);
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
    /// id, message id (3 bytes little-endian), the payload (base fields, then the extension
    /// fields) with its trailing zero bytes cut (`Message::ser` does that for V2, keeping at
    /// least one byte), then the checksum over everything after the magic plus the message's
    /// CRC_EXTRA, little-endian.
    pub fn encode(&mut self, msg: &MavMessage, out: &mut Vec<u8>) -> usize {
        self.encode_with(msg.message_id(), out, |payload| {
            msg.ser(MavlinkVersion::V2, payload)
        })
    }

    /// [`Encoder::encode`] of a payload already in wire order (message id `msg_id`, at most
    /// 255 bytes kept), trailing zero bytes cut the same way: for a payload the dialect's
    /// types cannot hold (and for tests that need CRC-valid frames of arbitrary bytes).
    pub fn encode_raw(&mut self, msg_id: u32, payload: &[u8], out: &mut Vec<u8>) -> usize {
        self.encode_with(msg_id, out, |dst| {
            let len = payload
                .iter()
                .rposition(|&b| b != 0)
                .map_or(1, |last| last + 1)
                .min(payload.len())
                .min(dst.len());
            for (d, s) in dst.iter_mut().zip(payload.get(..len).unwrap_or_default()) {
                *d = *s;
            }
            len
        })
    }

    /// The one framer: room for the largest frame at the end of `out`, the payload written by
    /// `payload` (which returns its length), then header and checksum; the sequence advances.
    fn encode_with(
        &mut self,
        id: u32,
        out: &mut Vec<u8>,
        payload: impl FnOnce(&mut [u8]) -> usize,
    ) -> usize {
        let start = out.len();
        out.resize(start + V2_HEADER + MAX_PAYLOAD + CRC_LEN, 0);
        let n = self.frame_into(id, payload, out.get_mut(start..).unwrap_or_default());
        out.truncate(start + n);
        self.seq = self.seq.wrapping_add(1);
        n
    }

    /// Writes one frame at the start of `buf` (at least a header, the largest payload and a
    /// checksum long); returns its length, 0 if `buf` is too short (never, from `encode_with`).
    fn frame_into(
        &self,
        id: u32,
        payload: impl FnOnce(&mut [u8]) -> usize,
        buf: &mut [u8],
    ) -> usize {
        let Some((header, rest)) = buf.split_at_mut_checked(V2_HEADER) else {
            return 0;
        };
        let Some(dst) = rest.get_mut(..MAX_PAYLOAD) else {
            return 0;
        };
        // At most the message's encoded length, itself at most MAX_PAYLOAD.
        let len = payload(dst).min(MAX_PAYLOAD);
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
#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
pub(crate) mod tests {
    use super::*;
    use crate::mav;

    /// A PX4 fixed-wing heartbeat (the test modules of this crate share it).
    pub(crate) fn heartbeat() -> MavMessage {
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
                id: 0,
                chunk_seq: 0,
            }),
            MavMessage::STATUSTEXT(mav::STATUSTEXT_DATA {
                severity: mav::MavSeverity::MAV_SEVERITY_INFO,
                text: text.into(),
                id: 513,
                chunk_seq: 2,
            }),
            // Messages with extension fields (MAVLink 2 sends them, trailing zeros cut): all
            // zero, some set, the last one set.
            MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                command: mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                result: mav::MavResult::MAV_RESULT_ACCEPTED,
                ..Default::default()
            }),
            MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                command: mav::MavCmd::MAV_CMD_REQUEST_MESSAGE,
                result: mav::MavResult::MAV_RESULT_UNSUPPORTED,
                progress: 0,
                result_param2: 0,
                target_system: 255,
                target_component: 190,
            }),
            MavMessage::MISSION_CURRENT(mav::MISSION_CURRENT_DATA {
                seq: 3,
                total: 7,
                mission_state: mav::MissionState::MISSION_STATE_COMPLETE,
                mission_mode: 1,
                ..Default::default()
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
    fn sequence_wraps() {
        let mut enc = Encoder::new(1, 1);
        let mut out = Vec::new();
        for _ in 0..257 {
            out.clear();
            enc.encode(&heartbeat(), &mut out);
        }
        assert_eq!(out[4], 0); // 257th frame: sequence 256 mod 256
    }
}
