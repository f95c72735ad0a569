//! MAVLink 2 message signing on the ground links: the secret key from a
//! file that must not be world-readable, and the check of incoming frames. When a key is
//! configured, the messages that change the vehicle (commands, mode changes, setpoints,
//! parameter sets, mission writes) are accepted only when signed with it; unsigned or wrongly
//! signed ones are refused and counted (`GcsStats::unsigned_refused`). Everything else (heartbeats, reads)
//! still passes, so a ground station can see the vehicle before it has the key, as in PX4
//! (`MAV_SIGN_CFG` 1: unsigned accepted only for a safe list). Outgoing frames are not signed.
//!
//! The signature (MAVLink 2 spec, "Message signing"): the first 48 bits of
//! SHA-256(key + header + payload + CRC + link id + timestamp), a timestamp that must grow per
//! (link id, system, component) stream; the crate's `SigningData` computes and checks both.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::path::Path;

use mavlink::{MAVLinkV2MessageRaw, SigningConfig, SigningData};
use ndsc_link::mav::MavMessage;

/// Why a key file was refused.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The file could not be read.
    #[error("signing key {path}: {cause}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        cause: std::io::Error,
    },
    /// Anyone on the machine could read it.
    #[error("signing key {0} is world-readable (chmod o-r, e.g. 600)")]
    WorldReadable(String),
    /// Not 64 hex digits nor 32 raw bytes.
    #[error("signing key {0}: expected 64 hex digits (32 bytes)")]
    Format(String),
}

/// Reads the 32-byte secret key: 64 hex digits (surrounding whitespace allowed) or 32 raw
/// bytes. A file readable by others than its owner and group is refused (Unix).
pub fn load_key(path: &Path) -> Result<[u8; 32], KeyError> {
    let name = path.display().to_string();
    let io = |cause| KeyError::Io {
        path: name.clone(),
        cause,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if meta.permissions().mode() & 0o004 != 0 {
            return Err(KeyError::WorldReadable(name));
        }
    }
    #[cfg(not(unix))]
    let _ = meta;
    let bytes = std::fs::read(path).map_err(io)?;
    if let Ok(text) = std::str::from_utf8(&bytes) {
        let t = text.trim();
        if t.len() == 64 && t.bytes().all(|b| b.is_ascii_hexdigit()) {
            let mut key = [0u8; 32];
            for (k, pair) in key.iter_mut().zip(t.as_bytes().chunks_exact(2)) {
                let s = std::str::from_utf8(pair).map_err(|_| KeyError::Format(name.clone()))?;
                *k = u8::from_str_radix(s, 16).map_err(|_| KeyError::Format(name.clone()))?;
            }
            return Ok(key);
        }
    }
    <[u8; 32]>::try_from(bytes.as_slice()).map_err(|_| KeyError::Format(name))
}

/// True for the messages that change the vehicle and so need a signature when signing is on
/// (the deprecated ones too: the ground session still reads them).
#[allow(deprecated)]
pub fn protected(msg: &MavMessage) -> bool {
    use MavMessage as M;
    matches!(
        msg,
        M::COMMAND_LONG(_)
            | M::COMMAND_INT(_)
            | M::SET_MODE(_)
            | M::PARAM_SET(_)
            | M::MISSION_COUNT(_)
            | M::MISSION_ITEM(_)
            | M::MISSION_ITEM_INT(_)
            | M::MISSION_CLEAR_ALL(_)
            | M::MISSION_SET_CURRENT(_)
            | M::MISSION_WRITE_PARTIAL_LIST(_)
            | M::SET_POSITION_TARGET_LOCAL_NED(_)
            | M::SET_POSITION_TARGET_GLOBAL_INT(_)
            | M::MANUAL_CONTROL(_)
    )
}

/// Checks signatures with one key (one per ground-link task; the replay state is inside).
pub struct Verifier(SigningData);

impl Verifier {
    /// For `key`.
    pub fn new(key: [u8; 32]) -> Self {
        Self(SigningData::from_config(SigningConfig::new(
            key, 0, false, false,
        )))
    }

    /// True when `frame` (one MAVLink frame's bytes) is MAVLink 2, signed, and its signature
    /// and timestamp check out.
    pub fn verify(&self, frame: &[u8]) -> bool {
        if frame.first() != Some(&0xFD) {
            return false;
        }
        let mut raw = MAVLinkV2MessageRaw::new();
        let Some(dst) = raw.as_mut_slice().get_mut(..frame.len()) else {
            return false;
        };
        dst.copy_from_slice(frame);
        self.0.verify_signature(&raw)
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
    use mavlink::MavHeader;
    use ndsc_link::mav;

    fn signed(key: [u8; 32], msg: &MavMessage) -> Vec<u8> {
        let mut raw = MAVLinkV2MessageRaw::new();
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        raw.serialize_message_for_signing(header, msg);
        SigningData::from_config(SigningConfig::new(key, 1, true, false)).sign_message(&mut raw);
        raw.raw_bytes().to_vec()
    }

    #[test]
    fn right_key_passes_wrong_key_and_unsigned_and_replay_fail() {
        let msg = MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA::default());
        let good = signed([7; 32], &msg);
        let bad = signed([8; 32], &msg);
        let v = Verifier::new([7; 32]);
        assert!(!v.verify(&bad));
        assert!(v.verify(&good));
        assert!(!v.verify(&good), "a replayed timestamp is refused");
        let mut unsigned = Vec::new();
        ndsc_link::Encoder::new(255, 190).encode(&msg, &mut unsigned);
        assert!(!v.verify(&unsigned));
        assert!(!v.verify(&[]));
        assert!(!v.verify(&[0xFD; 400]));
    }

    #[test]
    fn key_file_must_not_be_world_readable_and_must_hold_32_bytes() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("ndscd-signing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("key");
        std::fs::write(&p, format!("{}\n", "ab".repeat(32))).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        assert!(matches!(load_key(&p), Err(KeyError::WorldReadable(_))));
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert_eq!(load_key(&p).unwrap(), [0xab; 32]);
        std::fs::write(&p, "abc").unwrap();
        assert!(matches!(load_key(&p), Err(KeyError::Format(_))));
        std::fs::write(&p, [3u8; 32]).unwrap();
        assert_eq!(load_key(&p).unwrap(), [3; 32]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
