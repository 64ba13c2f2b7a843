//! MAVLink 2 message signing: the shared secret, the signer of outgoing frames and the checker
//! of incoming ones (sans-I/O: the clock is an argument).
//!
//! A signed frame carries, after its checksum, a link id (1 byte), a timestamp (48 bits, units
//! of 10 µs since 2015-01-01 00:00 UTC) and the first 6 bytes of
//! `SHA-256(secret ‖ header ‖ payload ‖ checksum ‖ link id ‖ timestamp)`. A receiver keeps the
//! newest timestamp of each stream (link id, system, component) and drops a frame whose
//! timestamp is not newer (a replay); a stream it has not seen yet must not be more than one
//! minute older than the newest timestamp it knows. Unsigned frames are dropped, except
//! RADIO_STATUS (id 109), which radios inject unsigned: the one entry of ArduPilot's allow-list.
//!
//! The secret comes from a file holding 64 hexadecimal characters ([`SigningKey::from_hex`]) or
//! from a passphrase, as SHA-256 of its text ([`SigningKey::from_passphrase`], what MAVProxy's
//! `signing setup PASSPHRASE` does).

use std::collections::HashMap;
use std::path::Path;

use mavlink::MAVLinkMessageRaw;
use sha2::{Digest, Sha256};

/// Message id of RADIO_STATUS: accepted unsigned on a signed link (ArduPilot's allow-list).
pub const RADIO_STATUS_ID: u32 = 109;
/// A new stream may start at most this much before the newest timestamp seen (1 minute, in
/// units of 10 µs).
pub const NEW_STREAM_WINDOW: u64 = 60 * 100_000;
/// Seconds from the Unix epoch to 2015-01-01 00:00 UTC, the signing timestamps' origin.
const EPOCH_2015_S: u64 = 1_420_070_400;

/// Errors reading a signing key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SigningKeyError {
    /// The key file could not be read.
    #[error("cannot read signing key file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not 64 hexadecimal characters.
    #[error("signing key {source_name}: {message} (expected 64 hexadecimal characters, the 32-byte secret, on one line)")]
    Format {
        /// Where the text came from.
        source_name: String,
        /// What is wrong.
        message: String,
    },
}

/// The 32-byte secret shared by the signed peers. Its `Debug` does not print it.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; 32]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SigningKey(..)")
    }
}

impl SigningKey {
    /// The key with these bytes.
    pub fn from_bytes(bytes: [u8; 32]) -> Self {
        Self(bytes)
    }

    /// The key's bytes.
    pub fn bytes(&self) -> &[u8; 32] {
        &self.0
    }

    /// SHA-256 of the passphrase's UTF-8 bytes (MAVProxy's `signing setup PASSPHRASE`).
    pub fn from_passphrase(text: &str) -> Self {
        Self(Sha256::digest(text.as_bytes()).into())
    }

    /// 64 hexadecimal characters (either case; surrounding whitespace and one trailing newline
    /// are allowed). `source_name` names the text in errors.
    pub fn from_hex(text: &str, source_name: &str) -> Result<Self, SigningKeyError> {
        let bad = |message: String| SigningKeyError::Format {
            source_name: source_name.to_string(),
            message,
        };
        let t = text.trim();
        if t.lines().count() > 1 {
            return Err(bad("more than one line".into()));
        }
        if t.len() != 64 {
            return Err(bad(format!("{} characters", t.chars().count())));
        }
        let mut key = [0u8; 32];
        for (i, pair) in t.as_bytes().chunks(2).enumerate() {
            let hex = |c: u8| (c as char).to_digit(16);
            match (hex(pair[0]), hex(pair[1])) {
                (Some(h), Some(l)) => key[i] = (h * 16 + l) as u8,
                _ => {
                    return Err(bad(format!(
                        "character {} is not hexadecimal",
                        2 * i + 1 + usize::from(hex(pair[0]).is_some())
                    )))
                }
            }
        }
        Ok(Self(key))
    }

    /// Reads a key file (see [`Self::from_hex`]).
    pub fn from_file(path: &Path) -> Result<Self, SigningKeyError> {
        let text = std::fs::read_to_string(path).map_err(|source| SigningKeyError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_hex(&text, &path.display().to_string())
    }
}

/// Now as a signing timestamp (units of 10 µs since 2015-01-01 UTC).
pub fn timestamp_now() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros())
        .unwrap_or(0);
    (us.saturating_sub(u128::from(EPOCH_2015_S) * 1_000_000) / 10) as u64 & 0xFFFF_FFFF_FFFF
}

/// The 6-byte signature of the signed frame `bytes` (header through the timestamp, i.e. the
/// frame without its last 6 bytes).
pub fn signature(key: &SigningKey, signed_part: &[u8]) -> [u8; 6] {
    let mut h = Sha256::new();
    h.update(key.0);
    h.update(signed_part);
    let d = h.finalize();
    let mut s = [0u8; 6];
    s.copy_from_slice(&d[..6]);
    s
}

/// Signs outgoing frames of one link: its link id and a strictly increasing timestamp.
#[derive(Debug, Clone)]
pub struct Signer {
    key: SigningKey,
    link_id: u8,
    last: u64,
}

impl Signer {
    /// A signer with `key` for the link numbered `link_id`.
    pub fn new(key: SigningKey, link_id: u8) -> Self {
        Self {
            key,
            link_id,
            last: 0,
        }
    }

    /// The link id written into every frame.
    pub fn link_id(&self) -> u8 {
        self.link_id
    }

    /// The key.
    pub fn key(&self) -> &SigningKey {
        &self.key
    }

    /// The timestamp for the next frame at clock `now`: never the same twice.
    pub fn next_timestamp(&mut self, now: u64) -> u64 {
        let t = now.max(self.last + 1) & 0xFFFF_FFFF_FFFF;
        self.last = t;
        t
    }
}

/// Why a frame was dropped by the signature check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Not signed (and not on the allow-list), or MAVLink 1.
    Unsigned,
    /// Signed, but the signature does not match our key.
    BadSignature,
    /// Signed correctly, with a timestamp not newer than its stream's last: a replay.
    Replay,
    /// A new stream whose timestamp is more than a minute older than the newest we know.
    Stale,
}

/// Checks incoming frames of one link against the key (see the module doc).
#[derive(Debug, Clone)]
pub struct Verifier {
    key: SigningKey,
    streams: HashMap<(u8, u32, u8), u64>,
    newest: u64,
}

/// The most streams remembered; a full table forgets the oldest one (only frames with a valid
/// signature create streams, so only key holders can fill it).
const MAX_STREAMS: usize = 1024;

impl Verifier {
    /// A checker for `key`.
    pub fn new(key: SigningKey) -> Self {
        Self {
            key,
            streams: HashMap::new(),
            newest: 0,
        }
    }

    /// Accepts or rejects `frame` at clock `now` (signing timestamp units).
    pub fn check(&mut self, frame: &MAVLinkMessageRaw, now: u64) -> Result<(), Rejection> {
        let allowed = frame_message_id(frame) == RADIO_STATUS_ID;
        let MAVLinkMessageRaw::V2(v2) = frame else {
            return if allowed {
                Ok(())
            } else {
                Err(Rejection::Unsigned)
            };
        };
        if v2.incompatibility_flags() & mavlink::consts::v2::IFLAG_SIGNED == 0 {
            return if allowed {
                Ok(())
            } else {
                Err(Rejection::Unsigned)
            };
        }
        let bytes = v2.raw_bytes();
        let (signed_part, sig) = bytes.split_at(bytes.len() - 6);
        if signature(&self.key, signed_part) != sig {
            return Err(Rejection::BadSignature);
        }
        let ts = v2.signature_timestamp();
        let stream = (v2.signature_link_id(), v2.system_id(), v2.component_id());
        let local = self.newest.max(now);
        match self.streams.get(&stream) {
            Some(&last) if ts <= last => return Err(Rejection::Replay),
            Some(_) => {}
            None if ts + NEW_STREAM_WINDOW < local => return Err(Rejection::Stale),
            None => {
                if self.streams.len() >= MAX_STREAMS {
                    if let Some(oldest) = self
                        .streams
                        .iter()
                        .min_by_key(|(_, t)| **t)
                        .map(|(k, _)| *k)
                    {
                        self.streams.remove(&oldest);
                    }
                }
            }
        }
        self.streams.insert(stream, ts);
        self.newest = self.newest.max(ts);
        Ok(())
    }
}

fn frame_message_id(frame: &MAVLinkMessageRaw) -> u32 {
    frame.message_id()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_from_hex_and_passphrase() {
        let hex = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF\n";
        let k = SigningKey::from_hex(hex, "test").unwrap();
        assert_eq!(k.bytes()[1], 0x11);
        assert_eq!(k.bytes()[31], 0xFF);
        for (bad, want) in [
            ("abc", "3 characters"),
            (&"g".repeat(64), "character 1 is not hexadecimal"),
            (
                &format!("{}\n{}", "0".repeat(32), "0".repeat(32)),
                "more than one line",
            ),
        ] {
            let e = SigningKey::from_hex(bad, "key.txt")
                .unwrap_err()
                .to_string();
            assert!(e.contains(want) && e.contains("key.txt"), "{e}");
        }
        // SHA-256("") is e3b0c442...
        let p = SigningKey::from_passphrase("");
        assert_eq!(&p.bytes()[..4], &[0xe3, 0xb0, 0xc4, 0x42]);
        assert_eq!(format!("{p:?}"), "SigningKey(..)");
    }

    #[test]
    fn signer_timestamps_strictly_increase() {
        let mut s = Signer::new(SigningKey::from_passphrase("x"), 3);
        let a = s.next_timestamp(1000);
        let b = s.next_timestamp(1000);
        let c = s.next_timestamp(10);
        assert!(a < b && b < c, "{a} {b} {c}");
        assert_eq!(s.link_id(), 3);
    }
}
