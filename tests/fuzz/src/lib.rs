//! Shared pieces of the fuzz targets: turning fuzzer bytes into MAVLink messages.
//!
//! A message is built from a message id chosen among those a target handles and payload bytes
//! taken from the input, decoded by the dialect as a received frame would be (the CRC is not
//! the fuzzer's problem: the receive path is fuzzed on its own by `raw_frames`). A payload the
//! dialect refuses (an unknown enum value) becomes a raw message, as the link delivers it.

use mavlink::{MavlinkVersion, Message as _};
use rescue_bridge::link::frame::RawMessage;
use rescue_bridge::link::Message;

/// A cursor over the fuzzer's bytes.
#[derive(Debug)]
pub struct Input<'a> {
    data: &'a [u8],
}

impl<'a> Input<'a> {
    /// The whole input.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// True when nothing is left.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next byte (0 when exhausted).
    pub fn byte(&mut self) -> u8 {
        match self.data.split_first() {
            Some((b, rest)) => {
                self.data = rest;
                *b
            }
            None => 0,
        }
    }

    /// The next `n` bytes (fewer when exhausted).
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let n = n.min(self.data.len());
        let (a, b) = self.data.split_at(n);
        self.data = b;
        a
    }
}

/// What one input step decodes to.
#[derive(Debug)]
pub enum Step {
    /// A message of the dialect.
    Message(Message),
    /// A payload the dialect refuses, kept raw.
    Raw(RawMessage),
    /// Nothing (the payload did not decode at all).
    Nothing,
}

/// The next message among `ids`: one byte picks the id, one the payload length, then the
/// payload.
pub fn next_message(input: &mut Input<'_>, ids: &[u32]) -> Step {
    let id = ids[input.byte() as usize % ids.len()];
    let len = input.byte() as usize;
    let payload = input.take(len).to_vec();
    match Message::parse(MavlinkVersion::V2, id, &payload) {
        Ok(m) => Step::Message(m),
        Err(mavlink::error::ParserError::InvalidEnum { .. }) => {
            Step::Raw(RawMessage { msgid: id, payload })
        }
        Err(_) => Step::Nothing,
    }
}

/// A message's id (for seed corpora and checks).
pub fn id_of(m: &Message) -> u32 {
    m.message_id()
}

/// The message ids a vehicle or a mission server handles.
pub const VEHICLE_IDS: &[u32] = &[
    0,   // HEARTBEAT
    11,  // SET_MODE
    20,  // PARAM_REQUEST_READ
    21,  // PARAM_REQUEST_LIST
    23,  // PARAM_SET
    39,  // MISSION_ITEM
    40,  // MISSION_REQUEST
    41,  // MISSION_SET_CURRENT
    43,  // MISSION_REQUEST_LIST
    44,  // MISSION_COUNT
    45,  // MISSION_CLEAR_ALL
    47,  // MISSION_ACK
    51,  // MISSION_REQUEST_INT
    70,  // RC_CHANNELS_OVERRIDE
    73,  // MISSION_ITEM_INT
    75,  // COMMAND_INT
    76,  // COMMAND_LONG
    84,  // SET_POSITION_TARGET_LOCAL_NED
    86,  // SET_POSITION_TARGET_GLOBAL_INT
    139, // SET_ACTUATOR_CONTROL_TARGET
];

/// The message ids a bridge session reads from a vehicle (and an operator sends).
pub const SESSION_IDS: &[u32] = &[
    0,   // HEARTBEAT
    11,  // SET_MODE
    24,  // GPS_RAW_INT
    30,  // ATTITUDE
    32,  // LOCAL_POSITION_NED
    33,  // GLOBAL_POSITION_INT
    40,  // MISSION_REQUEST
    42,  // MISSION_CURRENT
    44,  // MISSION_COUNT
    45,  // MISSION_CLEAR_ALL
    46,  // MISSION_ITEM_REACHED
    47,  // MISSION_ACK
    51,  // MISSION_REQUEST_INT
    69,  // MANUAL_CONTROL
    70,  // RC_CHANNELS_OVERRIDE
    76,  // COMMAND_LONG
    77,  // COMMAND_ACK
    242, // HOME_POSITION
    253, // STATUSTEXT
    75,  // COMMAND_INT
    84,  // SET_POSITION_TARGET_LOCAL_NED
    86,  // SET_POSITION_TARGET_GLOBAL_INT
    301, // AIS_VESSEL
];
