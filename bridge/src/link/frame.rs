//! MAVLink 2 framing without sockets: frames out of messages (signed or not), the receive path's
//! verdict on one CRC-valid frame, raw messages for what the dialect cannot decode, and
//! STATUSTEXT split into chunks.
//!
//! The `mavlink` crate refuses a whole message when one enum field holds a value it does not
//! know (`ParserError::InvalidEnum`): a COMMAND_LONG with command 12345, a MISSION_ITEM_INT with
//! frame 99. A vehicle must still answer those (COMMAND_ACK UNSUPPORTED, MISSION_ACK
//! UNSUPPORTED_FRAME), and a router must still forward them, so such a frame is kept as a
//! [`RawMessage`]: its id and payload bytes, read by wire offset.

use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkVersion, Message as _};

use super::dialect::{MavResult, MavSeverity, COMMAND_ACK_DATA, STATUSTEXT_DATA};
use super::signing::{Rejection, Signer, Verifier};
use super::Message;

/// Characters in one STATUSTEXT chunk.
pub const STATUSTEXT_CHUNK: usize = 50;
/// The longest text sent as STATUSTEXT chunks (MAVLink allows 255 chunks; ground stations
/// keep far less): longer texts are cut here.
pub const STATUSTEXT_MAX: usize = 50 * 20;

/// Message ids whose fields the raw path reads.
pub mod ids {
    /// MISSION_ITEM (float x/y).
    pub const MISSION_ITEM: u32 = 39;
    /// MISSION_ITEM_INT.
    pub const MISSION_ITEM_INT: u32 = 73;
    /// COMMAND_INT.
    pub const COMMAND_INT: u32 = 75;
    /// COMMAND_LONG.
    pub const COMMAND_LONG: u32 = 76;
    /// COMMAND_ACK.
    pub const COMMAND_ACK: u32 = 77;
}

/// A message kept as its id and payload (zero bytes MAVLink 2 trimmed off the end are read
/// back as zeros, as the protocol says).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// The message id.
    pub msgid: u32,
    /// The payload as received (at most 255 bytes).
    pub payload: Vec<u8>,
}

impl RawMessage {
    /// The message's payload bytes as MAVLink 2 sends them.
    pub fn from_message(m: &Message) -> Self {
        let mut buf = [0u8; 255];
        let n = m.ser(MavlinkVersion::V2, &mut buf);
        Self {
            msgid: m.message_id(),
            payload: buf[..n].to_vec(),
        }
    }

    /// The byte at wire offset `at` (0 past the end).
    pub fn u8_at(&self, at: usize) -> u8 {
        self.payload.get(at).copied().unwrap_or(0)
    }

    fn bytes<const N: usize>(&self, at: usize) -> [u8; N] {
        std::array::from_fn(|i| self.u8_at(at + i))
    }

    /// The little-endian u16 at wire offset `at`.
    pub fn u16_at(&self, at: usize) -> u16 {
        u16::from_le_bytes(self.bytes(at))
    }

    /// The little-endian i32 at wire offset `at`.
    pub fn i32_at(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.bytes(at))
    }

    /// The little-endian f32 at wire offset `at`.
    pub fn f32_at(&self, at: usize) -> f32 {
        f32::from_le_bytes(self.bytes(at))
    }

    /// Decodes it with the dialect (fails again for an unknown enum value).
    pub fn parse(&self) -> Result<Message, mavlink::error::ParserError> {
        Message::parse(MavlinkVersion::V2, self.msgid, &self.payload)
    }

    /// A COMMAND_ACK for a command id the dialect may not know (its `command` field is written
    /// by offset: COMMAND_ACK's wire layout is command u16 at 0, result u8 at 2, then the
    /// extensions progress, result_param2, target_system, target_component).
    pub fn command_ack(command: u16, result: MavResult, target: (u8, u8)) -> Self {
        let ack = Message::COMMAND_ACK(COMMAND_ACK_DATA {
            result,
            target_system: target.0,
            target_component: target.1,
            ..COMMAND_ACK_DATA::DEFAULT
        });
        let mut raw = Self::from_message(&ack);
        if raw.payload.len() < 2 {
            raw.payload.resize(2, 0);
        }
        raw.payload[..2].copy_from_slice(&command.to_le_bytes());
        raw
    }
}

/// The frame of `payload` (message `msgid`) from `header`: MAVLink 2, zero bytes at the end of
/// the payload trimmed, signed when `signer` is given (timestamp from its clock `now`).
pub fn encode(
    header: MavHeader,
    msgid: u32,
    payload: &[u8],
    signer: Option<(&mut Signer, u64)>,
) -> Vec<u8> {
    let mut len = payload.len().min(255);
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let payload: &[u8] = if payload.is_empty() {
        &[0]
    } else {
        &payload[..len]
    };
    let signed = signer.is_some();
    let mut f = Vec::with_capacity(12 + payload.len() + 13);
    f.push(mavlink::MAV_STX_V2);
    f.push(payload.len() as u8);
    f.push(if signed {
        mavlink::consts::v2::IFLAG_SIGNED
    } else {
        0
    });
    f.push(0); // compatibility flags
    f.push(header.sequence);
    f.push(header.system_id.min(255) as u8);
    f.push(header.component_id);
    f.extend_from_slice(&msgid.to_le_bytes()[..3]);
    f.extend_from_slice(payload);
    let crc = mavlink::calculate_crc(&f[1..], Message::extra_crc(msgid));
    f.extend_from_slice(&crc.to_le_bytes());
    if let Some((s, now)) = signer {
        let ts = s.next_timestamp(now);
        f.push(s.link_id());
        f.extend_from_slice(&ts.to_le_bytes()[..6]);
        let sig = super::signing::signature(s.key(), &f);
        f.extend_from_slice(&sig);
    }
    f
}

/// What the receive path makes of one CRC-valid frame.
// One per frame, moved once into the channel: boxing the message would only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// A message of the dialect.
    Message(MavHeader, MavlinkVersion, Message),
    /// A known message id whose payload holds a value the dialect refuses (an unknown enum
    /// entry): kept raw.
    Unparsed(MavHeader, RawMessage),
    /// Dropped by the signature check.
    Rejected(Rejection),
    /// Cannot be decoded at all.
    Bad,
}

/// The verdict on `frame` (CRC already checked by the reader): the signature when `verifier`
/// is given (at clock `now`), then the dialect.
pub fn decode(frame: &MAVLinkMessageRaw, verifier: Option<&mut Verifier>, now: u64) -> Decoded {
    if let Some(v) = verifier {
        if let Err(r) = v.check(frame, now) {
            return Decoded::Rejected(r);
        }
    }
    let header = MavHeader {
        system_id: frame.system_id(),
        component_id: frame.component_id(),
        sequence: frame.sequence(),
    };
    let version = frame.version();
    match Message::parse(version, frame.message_id(), frame.payload()) {
        Ok(m) => Decoded::Message(header, version, m),
        Err(mavlink::error::ParserError::InvalidEnum { .. }) => Decoded::Unparsed(
            header,
            RawMessage {
                msgid: frame.message_id(),
                payload: frame.payload().to_vec(),
            },
        ),
        Err(_) => Decoded::Bad,
    }
}

/// `text` (up to its first NUL) as STATUSTEXT: one message when it fits in 50 characters, else
/// chunks of 50 bytes
/// (cut at character boundaries) sharing the non-zero `id`, numbered by `chunk_seq`; a text
/// whose last chunk is exactly full ends with an empty chunk, so receivers know it is complete.
pub fn statustext_chunks(severity: MavSeverity, text: &str, id: u16) -> Vec<Message> {
    // a NUL ends a STATUSTEXT: the receiver would drop the rest of that chunk and join the next
    // chunk onto the cut one (found by the raw_frames fuzz target), so the text ends there
    let mut text = text.split('\0').next().unwrap_or("");
    if text.len() > STATUSTEXT_MAX {
        let mut cut = STATUSTEXT_MAX;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        text = &text[..cut];
    }
    let one = |t: &str, id: u16, seq: u8| {
        Message::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: t.into(),
            id,
            chunk_seq: seq,
        })
    };
    if text.len() <= STATUSTEXT_CHUNK {
        return vec![one(text, 0, 0)];
    }
    let id = id.max(1);
    let mut out = Vec::new();
    let mut rest = text;
    while !rest.is_empty() {
        let mut cut = rest.len().min(STATUSTEXT_CHUNK);
        while !rest.is_char_boundary(cut) {
            cut -= 1;
        }
        out.push(one(&rest[..cut], id, out.len() as u8));
        rest = &rest[cut..];
    }
    if text.len().is_multiple_of(STATUSTEXT_CHUNK) {
        out.push(one("", id, out.len() as u8));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::dialect::{MavCmd, COMMAND_LONG_DATA, HEARTBEAT_DATA};
    use super::super::signing::SigningKey;
    use super::*;

    fn read(bytes: &[u8]) -> MAVLinkMessageRaw {
        mavlink::MavlinkReader::new(bytes)
            .read_any_raw_message::<Message>()
            .expect("a frame")
    }

    #[test]
    fn frames_round_trip_signed_and_unsigned() {
        let m = Message::HEARTBEAT(HEARTBEAT_DATA::DEFAULT);
        let raw = RawMessage::from_message(&m);
        let h = MavHeader {
            system_id: 7,
            component_id: 9,
            sequence: 3,
        };
        let plain = encode(h, raw.msgid, &raw.payload, None);
        match decode(&read(&plain), None, 0) {
            Decoded::Message(hh, _, mm) => assert_eq!((hh, mm), (h, m.clone())),
            other => panic!("{other:?}"),
        }
        let key = SigningKey::from_passphrase("secret");
        let mut signer = Signer::new(key.clone(), 2);
        let signed = encode(h, raw.msgid, &raw.payload, Some((&mut signer, 1000)));
        assert_eq!(signed.len(), plain.len() + 13);
        let mut v = Verifier::new(key);
        assert!(matches!(
            decode(&read(&signed), Some(&mut v), 1000),
            Decoded::Message(..)
        ));
        // the same frame again is a replay; unsigned is refused; another key fails
        assert_eq!(
            decode(&read(&signed), Some(&mut v), 1000),
            Decoded::Rejected(Rejection::Replay)
        );
        assert_eq!(
            decode(&read(&plain), Some(&mut v), 1000),
            Decoded::Rejected(Rejection::Unsigned)
        );
        let mut other = Verifier::new(SigningKey::from_passphrase("other"));
        assert_eq!(
            decode(&read(&signed), Some(&mut other), 1000),
            Decoded::Rejected(Rejection::BadSignature)
        );
        // a new stream a minute older than what the link has seen is stale
        let mut old = Signer::new(SigningKey::from_passphrase("secret"), 5);
        let stale = encode(h, raw.msgid, &raw.payload, Some((&mut old, 10)));
        assert_eq!(
            decode(
                &read(&stale),
                Some(&mut v),
                1000 + super::super::signing::NEW_STREAM_WINDOW
            ),
            Decoded::Rejected(Rejection::Stale)
        );
    }

    #[test]
    fn radio_status_is_the_one_unsigned_message_a_signed_link_takes() {
        use super::super::dialect::{HEARTBEAT_DATA, RADIO_STATUS_DATA};
        let mut v = Verifier::new(SigningKey::from_passphrase("secret"));
        for (m, ok) in [
            (Message::RADIO_STATUS(RADIO_STATUS_DATA::DEFAULT), true),
            (Message::HEARTBEAT(HEARTBEAT_DATA::DEFAULT), false),
        ] {
            let raw = RawMessage::from_message(&m);
            let bytes = encode(MavHeader::default(), raw.msgid, &raw.payload, None);
            let d = decode(&read(&bytes), Some(&mut v), 0);
            assert_eq!(matches!(d, Decoded::Message(..)), ok, "{d:?}");
        }
    }

    #[test]
    fn unknown_command_id_is_kept_raw_and_acked_by_id() {
        let cmd = Message::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            param1: 2.5,
            ..COMMAND_LONG_DATA::DEFAULT
        });
        let mut raw = RawMessage::from_message(&cmd);
        raw.payload.resize(33, 0);
        assert_eq!(raw.u16_at(28), 16, "COMMAND_LONG.command at offset 28");
        assert_eq!(raw.f32_at(0), 2.5);
        raw.payload[28..30].copy_from_slice(&12345u16.to_le_bytes());
        let bytes = encode(MavHeader::default(), raw.msgid, &raw.payload, None);
        let Decoded::Unparsed(_, got) = decode(&read(&bytes), None, 0) else {
            panic!("not kept raw")
        };
        assert_eq!(got.u16_at(28), 12345);
        assert_eq!((got.u8_at(30), got.u8_at(31)), (1, 1));
        let ack = RawMessage::command_ack(12345, MavResult::MAV_RESULT_UNSUPPORTED, (255, 190));
        assert_eq!(ack.msgid, ids::COMMAND_ACK);
        assert_eq!((ack.u16_at(0), ack.u8_at(2)), (12345, 3));
        // a known id in the same ack parses
        let known = RawMessage::command_ack(16, MavResult::MAV_RESULT_UNSUPPORTED, (255, 190));
        assert!(matches!(known.parse(), Ok(Message::COMMAND_ACK(a)) if a.target_system == 255));
    }

    #[test]
    fn statustext_is_chunked_whole() {
        let text: String = (0..200)
            .map(|i| char::from(b'a' + (i % 26) as u8))
            .collect();
        let chunks = statustext_chunks(MavSeverity::MAV_SEVERITY_INFO, &text, 7);
        // 200 = 4 × 50: four full chunks and an empty one that ends the text
        assert_eq!(chunks.len(), 5);
        let mut joined = String::new();
        for (i, c) in chunks.iter().enumerate() {
            let Message::STATUSTEXT(s) = c else { panic!() };
            assert_eq!((s.id, s.chunk_seq as usize), (7, i));
            joined.push_str(s.text.to_str().unwrap());
        }
        assert_eq!(joined, text);
        assert_eq!(
            statustext_chunks(MavSeverity::MAV_SEVERITY_INFO, "short", 7).len(),
            1
        );
        // a NUL ends the text (regression: the raw_frames fuzz target joined garbled chunks)
        let nul = format!("{}\0{}", "a".repeat(30), "b".repeat(40));
        let c = statustext_chunks(MavSeverity::MAV_SEVERITY_INFO, &nul, 2);
        assert_eq!(c.len(), 1);
        let Message::STATUSTEXT(s) = &c[0] else {
            panic!()
        };
        assert_eq!(s.text.to_str().unwrap(), "a".repeat(30));
        // multi-byte characters are never split
        let t = "ü".repeat(60);
        for c in statustext_chunks(MavSeverity::MAV_SEVERITY_INFO, &t, 1) {
            let Message::STATUSTEXT(s) = c else { panic!() };
            assert!(s.text.to_str().is_ok());
        }
    }
}
