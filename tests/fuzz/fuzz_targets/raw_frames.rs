//! The link's receive path on arbitrary bytes: the framer, the signature check (with a key and
//! without) and the dialect, then the raw-message readers; and STATUSTEXT chunking of arbitrary
//! text. Checks: nothing panics, a frame re-encoded from what was decoded decodes to the same
//! message, chunks join to the (cut) text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mavlink::dialects::ardupilotmega::MavSeverity;
use rescue_bridge::link::frame::{self, Decoded, RawMessage};
use rescue_bridge::link::signing::{SigningKey, Verifier};
use rescue_bridge::link::Message;

fuzz_target!(|data: &[u8]| {
    let mut verifier = Verifier::new(SigningKey::from_passphrase("fuzz"));
    let mut reader = mavlink::MavlinkReader::new(data);
    let mut frames = 0;
    while let Ok(raw) = reader.read_any_raw_message::<Message>() {
        frames += 1;
        if frames > 64 {
            break;
        }
        let _ = frame::decode(&raw, Some(&mut verifier), 1 << 40);
        match frame::decode(&raw, None, 0) {
            Decoded::Message(h, _, m) => {
                let r = RawMessage::from_message(&m);
                let again = frame::encode(h, r.msgid, &r.payload, None);
                let back = mavlink::MavlinkReader::new(&again[..])
                    .read_any_raw_message::<Message>()
                    .expect("our own frame reads back");
                match frame::decode(&back, None, 0) {
                    Decoded::Message(_, _, m2) => {
                        assert_eq!(RawMessage::from_message(&m2), r, "re-encoded differently")
                    }
                    other => panic!("our frame of {m:?} decodes as {other:?}"),
                }
            }
            Decoded::Unparsed(_, r) => {
                for at in [0, 28, 30, 250, 300] {
                    let _ = (r.u8_at(at), r.u16_at(at), r.i32_at(at), r.f32_at(at));
                }
            }
            Decoded::Rejected(_) | Decoded::Bad => {}
        }
    }
    let text = String::from_utf8_lossy(data);
    let chunks = frame::statustext_chunks(MavSeverity::MAV_SEVERITY_INFO, &text, 1);
    let joined: String = chunks
        .iter()
        .map(|c| match c {
            Message::STATUSTEXT(s) => String::from_utf8_lossy(
                &s.text[..s.text.iter().position(|&b| b == 0).unwrap_or(50)],
            )
            .into_owned(),
            _ => String::new(),
        })
        .collect();
    assert!(text.starts_with(&joined), "chunks lost or changed text");
});
