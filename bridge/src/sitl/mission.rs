//! The vehicle side of the MAVLink mission protocol, as a pure state machine.
//!
//! [`MissionServer`] holds the mission (ArduPilot layout: seq 0 is home) and serves
//!
//! - upload: `MISSION_COUNT → (MISSION_REQUEST | MISSION_REQUEST_INT)(seq) → MISSION_ITEM[_INT]
//!   → … → MISSION_ACK`, re-asking every [`MissionConfig::retry`] and cancelling after
//!   [`MissionConfig::timeout`] of silence; a wrong seq gets `INVALID_SEQUENCE`, a second uploader
//!   `DENIED`, `count = 0` clears; the last item sent again after the ACK (the uploader did not
//!   get it) gets the ACK again, as PX4 does;
//! - download: `MISSION_REQUEST_LIST → MISSION_COUNT`, then each requested item, answered in the
//!   form it was asked for (`MISSION_REQUEST_INT → MISSION_ITEM_INT`, the old `MISSION_REQUEST →
//!   MISSION_ITEM`), until the ground station's `MISSION_ACK`;
//! - `MISSION_CLEAR_ALL`; fence and rally lists are empty (count 0) and not stored.
//!
//! No sockets and no clocks: [`MissionServer::handle`] takes a message and the current time,
//! [`MissionServer::tick`] the time alone, and both return the messages to send. That makes the
//! protocol, its retries and its timeouts testable by stepping a value.

// MISSION_REQUEST and MISSION_ITEM are deprecated in the dialect, but ArduPilot and older
// ground stations still use them: serving them is the point here.
#![allow(deprecated)]

use std::time::Duration;

use crate::link::dialect::{
    MavCmd, MavFrame, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};
use crate::link::frame::RawMessage;
use crate::link::Message;

/// Which request message the vehicle uses to ask for upload items.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RequestStyle {
    /// `MISSION_REQUEST` (id 40), as ArduPilot asks.
    Legacy,
    /// `MISSION_REQUEST_INT` (id 51), as PX4 asks.
    Int,
}

/// Protocol settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionConfig {
    /// Our system id; messages targeted at another system are ignored.
    pub system_id: u8,
    /// Our component id (1, the autopilot).
    pub component_id: u8,
    /// How to ask for upload items.
    pub request_style: RequestStyle,
    /// Re-ask for the awaited item after this long without it (ArduPilot: about 1 s).
    pub retry: Duration,
    /// Give up a transfer after this long without any message from its partner (ArduPilot: 8 s).
    pub timeout: Duration,
    /// The most items (home included) the vehicle stores.
    pub capacity: u16,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            system_id: 1,
            component_id: 1,
            request_style: RequestStyle::Legacy,
            retry: Duration::from_millis(1000),
            timeout: Duration::from_secs(8),
            capacity: 724,
        }
    }
}

/// What changed in the stored mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionEvent {
    /// An upload completed: the mission was replaced (`count` items, home included).
    Replaced {
        /// Number of items including home.
        count: u16,
    },
    /// The mission was cleared (only home is left).
    Cleared,
    /// An upload was cancelled (timeout, or a new COUNT restarted it); the old mission stands.
    UploadCancelled,
}

/// Messages to send, and what changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reply {
    /// Messages to send, in order.
    pub messages: Vec<Message>,
    /// A change of the stored mission, if any.
    pub event: Option<MissionEvent>,
}

/// A system and component id pair.
pub type Partner = (u8, u8);

#[derive(Debug, Clone, PartialEq)]
enum State {
    Idle,
    Receiving {
        partner: Partner,
        count: u16,
        next: u16,
        items: Vec<MISSION_ITEM_INT_DATA>,
        last_heard: Duration,
        last_request: Duration,
    },
    Sending {
        partner: Partner,
        last_heard: Duration,
    },
}

/// The mission store and protocol state.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionServer {
    config: MissionConfig,
    /// Stored items; index = seq; index 0 is home.
    items: Vec<MISSION_ITEM_INT_DATA>,
    state: State,
    /// The uploader and item count of the upload completed last, until anything else happens
    /// to the mission: a repeat of its last item is answered with the ACK again.
    completed: Option<(Partner, u16)>,
}

/// The frames whose x/y are latitude/longitude.
#[allow(deprecated)]
pub fn is_global_frame(frame: MavFrame) -> bool {
    matches!(
        frame,
        MavFrame::MAV_FRAME_GLOBAL
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT
            | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

/// Commands whose x/y are a position (latitude/longitude in a global frame).
fn has_position(command: MavCmd) -> bool {
    matches!(
        command,
        MavCmd::MAV_CMD_NAV_WAYPOINT
            | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
            | MavCmd::MAV_CMD_NAV_LOITER_TURNS
            | MavCmd::MAV_CMD_NAV_LOITER_TIME
            | MavCmd::MAV_CMD_NAV_SPLINE_WAYPOINT
            | MavCmd::MAV_CMD_DO_SET_HOME
            | MavCmd::MAV_CMD_DO_SET_ROI
            | MavCmd::MAV_CMD_DO_SET_ROI_LOCATION
    )
}

/// The mission commands a Rover boat stores; anything else is MAV_MISSION_UNSUPPORTED.
fn is_supported(command: MavCmd) -> bool {
    has_position(command)
        || matches!(
            command,
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH
                | MavCmd::MAV_CMD_NAV_DELAY
                | MavCmd::MAV_CMD_CONDITION_DELAY
                | MavCmd::MAV_CMD_CONDITION_DISTANCE
                | MavCmd::MAV_CMD_CONDITION_YAW
                | MavCmd::MAV_CMD_DO_JUMP
                | MavCmd::MAV_CMD_DO_CHANGE_SPEED
                | MavCmd::MAV_CMD_DO_SET_SERVO
                | MavCmd::MAV_CMD_DO_REPEAT_SERVO
                | MavCmd::MAV_CMD_DO_SET_RELAY
                | MavCmd::MAV_CMD_DO_REPEAT_RELAY
                | MavCmd::MAV_CMD_DO_SET_REVERSE
                | MavCmd::MAV_CMD_DO_SET_ROI_NONE
        )
}

/// Checks an upload item as ArduPilot's `AP_Mission::mavlink_int_to_mission_cmd` does: the
/// command must be one the boat stores (MAV_MISSION_UNSUPPORTED), the frame MISSION or a global
/// one (MAV_MISSION_UNSUPPORTED_FRAME; local frames are refused), and a position within
/// ±90° latitude (MAV_MISSION_INVALID_PARAM5_X) and ±180° longitude (INVALID_PARAM6_Y).
#[allow(deprecated)]
pub fn check_item(item: &MISSION_ITEM_INT_DATA) -> Result<(), MavMissionResult> {
    if !is_supported(item.command) {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
    }
    if !(item.frame == MavFrame::MAV_FRAME_MISSION || is_global_frame(item.frame)) {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    if has_position(item.command) && is_global_frame(item.frame) {
        if item.x.unsigned_abs() > 900_000_000 {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
        }
        if item.y.unsigned_abs() > 1_800_000_000 {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
        }
    }
    Ok(())
}

/// A float MISSION_ITEM's position before it is converted to degrees × 1e7: NaN, ±inf and
/// values beyond ±90° / ±180° are refused (ArduPilot refuses what does not fit the integer
/// form), so NaN never becomes the equator.
fn check_float_position(m: &MISSION_ITEM_DATA) -> Result<(), MavMissionResult> {
    if m.seq == 0 || !has_position(m.command) || !is_global_frame(m.frame) {
        return Ok(());
    }
    if !(m.x.is_finite() && m.x.abs() <= 90.0) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
    }
    if !(m.y.is_finite() && m.y.abs() <= 180.0) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
    }
    Ok(())
}

/// A NAV_WAYPOINT item in frame GLOBAL_RELATIVE_ALT_INT (as ground stations upload them).
#[allow(deprecated)]
pub fn waypoint(seq: u16, lat_e7: i32, lon_e7: i32, hold_s: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: hold_s,
        x: lat_e7,
        y: lon_e7,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..MISSION_ITEM_INT_DATA::DEFAULT
    }
}

fn home_item(lat_e7: i32, lon_e7: i32, alt_m: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        z: alt_m,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        ..waypoint(0, lat_e7, lon_e7, 0.0)
    }
}

/// MISSION_ITEM (float x/y) → MISSION_ITEM_INT (degrees × 1e7 in global frames).
fn item_to_int(m: &MISSION_ITEM_DATA) -> MISSION_ITEM_INT_DATA {
    let (x, y) = if is_global_frame(m.frame) {
        (
            (f64::from(m.x) * 1e7).round() as i32,
            (f64::from(m.y) * 1e7).round() as i32,
        )
    } else {
        (m.x.round() as i32, m.y.round() as i32)
    };
    MISSION_ITEM_INT_DATA {
        param1: m.param1,
        param2: m.param2,
        param3: m.param3,
        param4: m.param4,
        x,
        y,
        z: m.z,
        seq: m.seq,
        command: m.command,
        target_system: m.target_system,
        target_component: m.target_component,
        frame: m.frame,
        current: m.current,
        autocontinue: m.autocontinue,
        mission_type: m.mission_type,
    }
}

/// MISSION_ITEM_INT → MISSION_ITEM (for ground stations that ask with MISSION_REQUEST).
fn int_to_item(m: &MISSION_ITEM_INT_DATA) -> MISSION_ITEM_DATA {
    let (x, y) = if is_global_frame(m.frame) {
        (
            (f64::from(m.x) * 1e-7) as f32,
            (f64::from(m.y) * 1e-7) as f32,
        )
    } else {
        (m.x as f32, m.y as f32)
    };
    MISSION_ITEM_DATA {
        param1: m.param1,
        param2: m.param2,
        param3: m.param3,
        param4: m.param4,
        x,
        y,
        z: m.z,
        seq: m.seq,
        command: m.command,
        target_system: m.target_system,
        target_component: m.target_component,
        frame: m.frame,
        current: m.current,
        autocontinue: m.autocontinue,
        mission_type: m.mission_type,
    }
}

impl MissionServer {
    /// An empty mission (home only) with home at `lat_e7`, `lon_e7` (degrees × 1e7), `alt_m`.
    pub fn new(config: MissionConfig, lat_e7: i32, lon_e7: i32, alt_m: f32) -> Self {
        Self {
            config,
            items: vec![home_item(lat_e7, lon_e7, alt_m)],
            state: State::Idle,
            completed: None,
        }
    }

    /// The stored items, index = seq, index 0 = home.
    pub fn items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.items
    }

    /// Number of stored items after home (what MISSION_CURRENT.total reports).
    pub fn total(&self) -> u16 {
        (self.items.len() - 1) as u16
    }

    /// Whether an upload is under way.
    pub fn is_receiving(&self) -> bool {
        matches!(self.state, State::Receiving { .. })
    }

    /// Moves the home slot (seq 0).
    pub fn set_home(&mut self, lat_e7: i32, lon_e7: i32, alt_m: f32) {
        self.items[0] = home_item(lat_e7, lon_e7, alt_m);
    }

    fn targets_us(&self, target_system: u8, target_component: u8) -> bool {
        (target_system == 0 || target_system == self.config.system_id)
            && (target_component == 0 || target_component == self.config.component_id)
    }

    fn ack(&self, to: Partner, result: MavMissionResult, mission_type: MavMissionType) -> Message {
        Message::MISSION_ACK(MISSION_ACK_DATA {
            target_system: to.0,
            target_component: to.1,
            mavtype: result,
            mission_type,
            opaque_id: 0,
        })
    }

    fn request(&self, to: Partner, seq: u16) -> Message {
        let mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
        match self.config.request_style {
            RequestStyle::Legacy => Message::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: to.0,
                target_component: to.1,
                mission_type,
            }),
            RequestStyle::Int => Message::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: to.0,
                target_component: to.1,
                mission_type,
            }),
        }
    }

    /// Handles one incoming message from `from` at time `now`. Messages that are not part of
    /// the mission protocol, or are addressed to another system, give an empty reply.
    pub fn handle(&mut self, now: Duration, from: Partner, msg: &Message) -> Reply {
        let mut out = Reply::default();
        match msg {
            Message::MISSION_COUNT(m) if self.targets_us(m.target_system, m.target_component) => {
                self.on_count(now, from, m, &mut out)
            }
            Message::MISSION_ITEM_INT(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                self.on_item(now, from, m.clone(), &mut out)
            }
            Message::MISSION_ITEM(m) if self.targets_us(m.target_system, m.target_component) => {
                match check_float_position(m) {
                    Ok(()) => self.on_item(now, from, item_to_int(m), &mut out),
                    Err(e) => self.on_item_refused(now, from, m.seq, e, &mut out),
                }
            }
            Message::MISSION_REQUEST_LIST(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                let count = if m.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION {
                    self.state = State::Sending {
                        partner: from,
                        last_heard: now,
                    };
                    self.items.len() as u16
                } else {
                    0
                };
                out.messages
                    .push(Message::MISSION_COUNT(MISSION_COUNT_DATA {
                        count,
                        target_system: from.0,
                        target_component: from.1,
                        mission_type: m.mission_type,
                        opaque_id: 0,
                    }));
            }
            Message::MISSION_REQUEST_INT(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                self.on_request(now, from, m.seq, m.mission_type, true, &mut out)
            }
            Message::MISSION_REQUEST(m) if self.targets_us(m.target_system, m.target_component) => {
                self.on_request(now, from, m.seq, m.mission_type, false, &mut out)
            }
            Message::MISSION_ACK(m) if self.targets_us(m.target_system, m.target_component) => {
                if let State::Sending { partner, .. } = self.state {
                    if partner == from {
                        self.state = State::Idle;
                    }
                }
            }
            Message::MISSION_CLEAR_ALL(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                if matches!(
                    m.mission_type,
                    MavMissionType::MAV_MISSION_TYPE_MISSION | MavMissionType::MAV_MISSION_TYPE_ALL
                ) {
                    self.items.truncate(1);
                    self.state = State::Idle;
                    self.completed = None;
                    out.event = Some(MissionEvent::Cleared);
                }
                out.messages.push(self.ack(
                    from,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    m.mission_type,
                ));
            }
            _ => {}
        }
        out
    }

    fn on_count(&mut self, now: Duration, from: Partner, m: &MISSION_COUNT_DATA, out: &mut Reply) {
        if m.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            // Fences and rally points are not stored; an empty list is fine.
            let result = if m.count == 0 {
                MavMissionResult::MAV_MISSION_ACCEPTED
            } else {
                MavMissionResult::MAV_MISSION_UNSUPPORTED
            };
            out.messages.push(self.ack(from, result, m.mission_type));
            return;
        }
        // A count always starts something new (ArduPilot and PX4 alike): even with the same
        // number of items it may be another mission, so it is never answered with the old ACK.
        self.completed = None;
        if let State::Receiving {
            partner,
            last_heard,
            ..
        } = self.state
        {
            // Another uploader is refused while the transfer is alive. One whose partner has
            // not answered two requests (a stray MISSION_COUNT from a peer that then went
            // silent) gives way at once, instead of blocking the real ground station until the
            // 8 s timeout: a departure from ArduPilot, which waits out the timeout.
            let stale = now.saturating_sub(last_heard) >= 2 * self.config.retry;
            if partner != from && !stale {
                out.messages.push(self.ack(
                    from,
                    MavMissionResult::MAV_MISSION_DENIED,
                    m.mission_type,
                ));
                return;
            }
            // The same uploader starts over, or a new one takes over a dead transfer.
            out.event = Some(MissionEvent::UploadCancelled);
        }
        if m.count == 0 {
            self.items.truncate(1);
            self.state = State::Idle;
            out.event = Some(MissionEvent::Cleared);
            out.messages.push(self.ack(
                from,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                m.mission_type,
            ));
            return;
        }
        if m.count > self.config.capacity {
            self.state = State::Idle;
            out.messages.push(self.ack(
                from,
                MavMissionResult::MAV_MISSION_NO_SPACE,
                m.mission_type,
            ));
            return;
        }
        self.state = State::Receiving {
            partner: from,
            count: m.count,
            next: 0,
            items: Vec::with_capacity(m.count as usize),
            last_heard: now,
            last_request: now,
        };
        out.messages.push(self.request(from, 0));
    }

    fn on_item(
        &mut self,
        now: Duration,
        from: Partner,
        item: MISSION_ITEM_INT_DATA,
        out: &mut Reply,
    ) {
        let mission_type = item.mission_type;
        let home = self.items[0].clone();
        let State::Receiving {
            partner,
            count,
            next,
            items,
            last_heard,
            last_request,
        } = &mut self.state
        else {
            // Not uploading. The last item again from the uploader that just completed: it did
            // not get the ACK (lost on the link) and asks again, so answer it again (PX4 does;
            // ArduPilot answers any item outside a transfer with MAV_MISSION_ERROR, and the
            // uploader has to upload again). Any other stray item is ignored.
            if self.completed == Some((from, item.seq.saturating_add(1))) {
                out.messages.push(self.ack(
                    from,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    MavMissionType::MAV_MISSION_TYPE_MISSION,
                ));
            }
            return;
        };
        if *partner != from {
            out.messages.push(Message::MISSION_ACK(MISSION_ACK_DATA {
                target_system: from.0,
                target_component: from.1,
                mavtype: MavMissionResult::MAV_MISSION_DENIED,
                mission_type,
                opaque_id: 0,
            }));
            return;
        }
        *last_heard = now;
        if item.seq < *next {
            return; // a duplicate of an item we already have
        }
        if item.seq > *next {
            out.messages.push(Message::MISSION_ACK(MISSION_ACK_DATA {
                target_system: from.0,
                target_component: from.1,
                mavtype: MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
                opaque_id: 0,
            }));
            return;
        }
        if item.seq > 0 {
            if let Err(e) = check_item(&item) {
                let seq = item.seq;
                self.on_item_refused(now, from, seq, e, out);
                return;
            }
        }
        let mut item = item;
        item.target_system = 0;
        item.target_component = 0;
        item.current = 0;
        if item.seq == 0 {
            item = home; // ArduPilot ignores the uploaded home slot
        }
        items.push(item);
        *next += 1;
        if *next == *count {
            let count = *count;
            self.items = std::mem::take(items);
            self.state = State::Idle;
            self.completed = Some((from, count));
            out.event = Some(MissionEvent::Replaced { count });
            out.messages.push(self.ack(
                from,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                MavMissionType::MAV_MISSION_TYPE_MISSION,
            ));
        } else {
            *last_request = now;
            let seq = *next;
            out.messages.push(self.request(from, seq));
        }
    }

    /// An item of the current upload that cannot be stored: the uploader gets the reason as
    /// MISSION_ACK and the upload ends (ArduPilot frees the transfer on the first bad item);
    /// the stored mission is left as it was. An item from anyone else, or not the one awaited,
    /// is treated as [`Self::on_item`] treats it.
    fn on_item_refused(
        &mut self,
        now: Duration,
        from: Partner,
        seq: u16,
        result: MavMissionResult,
        out: &mut Reply,
    ) {
        match &self.state {
            State::Receiving { partner, next, .. } if *partner == from && seq == *next => {
                self.state = State::Idle;
                out.event = Some(MissionEvent::UploadCancelled);
                out.messages
                    .push(self.ack(from, result, MavMissionType::MAV_MISSION_TYPE_MISSION));
            }
            State::Receiving { .. } => {
                // not the awaited item: the same answer as for a valid one (DENIED to another
                // uploader, INVALID_SEQUENCE ahead, silence for a duplicate)
                let item = MISSION_ITEM_INT_DATA {
                    seq,
                    ..MISSION_ITEM_INT_DATA::DEFAULT
                };
                self.on_item(now, from, item, out);
            }
            _ => {}
        }
    }

    /// A MISSION_ITEM or MISSION_ITEM_INT the dialect could not decode (an unknown command,
    /// frame or mission type), kept raw: refused with MAV_MISSION_UNSUPPORTED (command) or
    /// MAV_MISSION_UNSUPPORTED_FRAME (frame), as ArduPilot does, instead of stalling the upload.
    pub fn handle_unparsed_item(
        &mut self,
        now: Duration,
        from: Partner,
        raw: &RawMessage,
    ) -> Reply {
        let mut out = Reply::default();
        // both items: seq u16 at 28, command u16 at 30, targets at 32 and 33, frame at 34,
        // mission_type (extension) at 37
        if !self.targets_us(raw.u8_at(32), raw.u8_at(33)) {
            return out;
        }
        let seq = raw.u16_at(28);
        let with = |patches: &[(usize, &[u8])]| {
            let mut r = raw.clone();
            r.payload.resize(38, 0);
            for (at, bytes) in patches {
                r.payload[*at..*at + bytes.len()].copy_from_slice(bytes);
            }
            r.parse().is_ok()
        };
        let nav_waypoint = 16u16.to_le_bytes();
        let global_int = [6u8];
        // the command is checked first (an unknown command and frame: UNSUPPORTED)
        let result = if with(&[(30, &nav_waypoint)]) {
            MavMissionResult::MAV_MISSION_UNSUPPORTED
        } else if with(&[(34, &global_int)]) {
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
        } else {
            MavMissionResult::MAV_MISSION_UNSUPPORTED
        };
        if seq == 0 {
            // the home slot's content is ignored (see on_item)
            let home = MISSION_ITEM_INT_DATA {
                seq: 0,
                ..MISSION_ITEM_INT_DATA::DEFAULT
            };
            self.on_item(now, from, home, &mut out);
        } else {
            self.on_item_refused(now, from, seq, result, &mut out);
        }
        out
    }

    fn on_request(
        &mut self,
        now: Duration,
        from: Partner,
        seq: u16,
        mission_type: MavMissionType,
        int: bool,
        out: &mut Reply,
    ) {
        if let State::Sending {
            partner,
            last_heard,
        } = &mut self.state
        {
            if *partner == from {
                *last_heard = now;
            }
        }
        if mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            out.messages.push(self.ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
            ));
            return;
        }
        let Some(stored) = self.items.get(seq as usize) else {
            out.messages.push(self.ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
            ));
            return;
        };
        let mut item = stored.clone();
        item.seq = seq;
        item.target_system = from.0;
        item.target_component = from.1;
        item.mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
        out.messages.push(if int {
            Message::MISSION_ITEM_INT(item)
        } else {
            Message::MISSION_ITEM(int_to_item(&item))
        });
    }

    /// Advances time: re-asks for an awaited upload item, cancels a silent transfer.
    pub fn tick(&mut self, now: Duration) -> Reply {
        let mut out = Reply::default();
        match &mut self.state {
            State::Idle => {}
            State::Receiving {
                partner,
                next,
                last_heard,
                last_request,
                ..
            } => {
                let (partner, next) = (*partner, *next);
                if now.saturating_sub(*last_heard) >= self.config.timeout {
                    self.state = State::Idle;
                    out.event = Some(MissionEvent::UploadCancelled);
                    out.messages.push(self.ack(
                        partner,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        MavMissionType::MAV_MISSION_TYPE_MISSION,
                    ));
                } else if now.saturating_sub(*last_request) >= self.config.retry {
                    *last_request = now;
                    out.messages.push(self.request(partner, next));
                }
            }
            State::Sending { last_heard, .. } => {
                if now.saturating_sub(*last_heard) >= self.config.timeout {
                    self.state = State::Idle;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::{MISSION_CLEAR_ALL_DATA, MISSION_REQUEST_LIST_DATA};

    const GCS: Partner = (255, 190);
    const OTHER: Partner = (200, 1);

    fn server(style: RequestStyle) -> MissionServer {
        let config = MissionConfig {
            request_style: style,
            ..MissionConfig::default()
        };
        MissionServer::new(config, 472_610_000, 86_660_000, 406.0)
    }

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    fn count(n: u16) -> Message {
        Message::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn item(seq: u16) -> Message {
        let mut w = waypoint(seq, 472_610_000 + i32::from(seq) * 100, 86_660_000, 0.0);
        w.target_system = 1;
        w.target_component = 1;
        Message::MISSION_ITEM_INT(w)
    }

    fn requested_seq(m: &Message) -> Option<u16> {
        match m {
            Message::MISSION_REQUEST(r) => Some(r.seq),
            Message::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        }
    }

    fn ack_of(m: &Message) -> Option<MavMissionResult> {
        match m {
            Message::MISSION_ACK(a) => Some(a.mavtype),
            _ => None,
        }
    }

    /// Plays a well-behaved uploader against the server until ACK; returns the ACK.
    fn upload(s: &mut MissionServer, n: u16) -> MavMissionResult {
        let mut pending = s.handle(ms(0), GCS, &count(n)).messages;
        for step in 0..(4 * n as u64 + 10) {
            let m = pending.pop().expect("server went silent");
            if let Some(r) = ack_of(&m) {
                return r;
            }
            let seq = requested_seq(&m).expect("a request");
            pending = s.handle(ms(step), GCS, &item(seq)).messages;
        }
        panic!("upload did not finish");
    }

    #[test]
    fn upload_then_download_round_trips() {
        for style in [RequestStyle::Legacy, RequestStyle::Int] {
            let mut s = server(style);
            let first = s.handle(ms(0), GCS, &count(4)).messages;
            assert_eq!(first.len(), 1);
            match (&first[0], style) {
                (Message::MISSION_REQUEST(r), RequestStyle::Legacy) => assert_eq!(r.seq, 0),
                (Message::MISSION_REQUEST_INT(r), RequestStyle::Int) => assert_eq!(r.seq, 0),
                other => panic!("unexpected {other:?}"),
            }
            let mut s = server(style);
            assert_eq!(upload(&mut s, 4), MavMissionResult::MAV_MISSION_ACCEPTED);
            assert_eq!(s.total(), 3);
            // seq 0 keeps the vehicle's home, not what was uploaded
            assert_eq!(s.items()[0].x, 472_610_000);
            assert_eq!(s.items()[2].x, 472_610_200);

            // download with REQUEST_LIST / REQUEST_INT
            let r = s.handle(
                ms(10),
                GCS,
                &Message::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }),
            );
            assert!(matches!(&r.messages[0], Message::MISSION_COUNT(c) if c.count == 4));
            for seq in 0..4 {
                let r = s.handle(
                    ms(11),
                    GCS,
                    &Message::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                        seq,
                        target_system: 1,
                        target_component: 1,
                        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                    }),
                );
                match &r.messages[0] {
                    Message::MISSION_ITEM_INT(i) => {
                        assert_eq!(i.seq, seq);
                        assert_eq!(i.target_system, 255);
                        assert_eq!(i.x, 472_610_000 + i32::from(seq) * 100);
                    }
                    other => panic!("{other:?}"),
                }
            }
            // the old request gets the old (float) item
            let r = s.handle(
                ms(12),
                GCS,
                &Message::MISSION_REQUEST(MISSION_REQUEST_DATA {
                    seq: 3,
                    target_system: 1,
                    target_component: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }),
            );
            match &r.messages[0] {
                Message::MISSION_ITEM(i) => assert!((i.x - 47.26103).abs() < 1e-5, "{}", i.x),
                other => panic!("{other:?}"),
            }
            // out of range
            let r = s.handle(
                ms(12),
                GCS,
                &Message::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq: 9,
                    target_system: 1,
                    target_component: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }),
            );
            assert_eq!(
                ack_of(&r.messages[0]),
                Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
            );
        }
    }

    #[test]
    fn float_items_are_accepted() {
        let mut s = server(RequestStyle::Legacy);
        s.handle(ms(0), GCS, &count(2));
        #[allow(deprecated)]
        let f = |seq| {
            Message::MISSION_ITEM(MISSION_ITEM_DATA {
                x: 47.2615,
                y: 8.6671,
                seq,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                target_system: 1,
                target_component: 1,
                ..MISSION_ITEM_DATA::DEFAULT
            })
        };
        s.handle(ms(1), GCS, &f(0));
        let r = s.handle(ms(2), GCS, &f(1));
        assert_eq!(r.event, Some(MissionEvent::Replaced { count: 2 }));
        assert!(
            (s.items()[1].x - 472_615_000).abs() <= 20,
            "{}",
            s.items()[1].x
        );
    }

    #[test]
    fn retries_then_timeout() {
        let mut s = server(RequestStyle::Int);
        s.handle(ms(0), GCS, &count(3));
        s.handle(ms(100), GCS, &item(0));
        assert!(s.tick(ms(900)).messages.is_empty(), "too early to re-ask");
        let r = s.tick(ms(1150));
        assert_eq!(r.messages.len(), 1);
        assert_eq!(
            requested_seq(&r.messages[0]),
            Some(1),
            "re-asks for the awaited item"
        );
        assert!(s.tick(ms(1500)).messages.is_empty());
        assert_eq!(s.tick(ms(2200)).messages.len(), 1);
        // silence since t = 100 ms: cancelled at 8.1 s
        assert!(s.is_receiving());
        let r = s.tick(ms(8200));
        assert_eq!(r.event, Some(MissionEvent::UploadCancelled));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        );
        assert!(!s.is_receiving());
        assert_eq!(s.total(), 0, "old (empty) mission kept");
    }

    #[test]
    fn duplicates_and_wrong_sequence() {
        let mut s = server(RequestStyle::Int);
        s.handle(ms(0), GCS, &count(3));
        s.handle(ms(1), GCS, &item(0));
        // a duplicate of 0 is ignored
        assert!(s.handle(ms(2), GCS, &item(0)).messages.is_empty());
        // an item from the future is refused, the transfer goes on
        let r = s.handle(ms(3), GCS, &item(2));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        assert!(s.is_receiving());
        s.handle(ms(4), GCS, &item(1));
        let r = s.handle(ms(5), GCS, &item(2));
        assert_eq!(r.event, Some(MissionEvent::Replaced { count: 3 }));
        // a late duplicate of an earlier item after the ACK changes nothing
        assert_eq!(s.handle(ms(6), GCS, &item(1)), Reply::default());
    }

    #[test]
    fn repeated_last_item_after_the_ack_gets_the_ack_again() {
        let mut s = server(RequestStyle::Legacy);
        assert_eq!(upload(&mut s, 3), MavMissionResult::MAV_MISSION_ACCEPTED);
        let stored = s.items().to_vec();
        // the uploader did not get the ACK and sends the last item again
        let r = s.handle(ms(100), GCS, &item(2));
        assert_eq!(r.messages.len(), 1);
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(r.event, None, "the mission is not replaced again");
        assert_eq!(s.items(), &stored[..]);
        assert!(!s.is_receiving());
        // ... as often as it asks
        assert_eq!(s.handle(ms(200), GCS, &item(2)).messages.len(), 1);
        // not to another system, nor for another item
        assert_eq!(s.handle(ms(300), OTHER, &item(2)), Reply::default());
        assert_eq!(s.handle(ms(300), GCS, &item(1)), Reply::default());
        // a new count starts a new upload: the old ACK is not given for it
        s.handle(ms(400), GCS, &count(3));
        s.tick(ms(9000)); // that upload times out
        assert!(!s.is_receiving());
        assert_eq!(s.handle(ms(9100), GCS, &item(2)), Reply::default());
    }

    #[test]
    fn second_uploader_is_denied_and_count_zero_clears() {
        let mut s = server(RequestStyle::Int);
        assert_eq!(upload(&mut s, 3), MavMissionResult::MAV_MISSION_ACCEPTED);
        s.handle(ms(0), GCS, &count(5));
        let r = s.handle(ms(1), OTHER, &count(2));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_DENIED)
        );
        let r = s.handle(ms(1), OTHER, &item(0));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_DENIED)
        );
        // the first uploader restarts with count 0: cleared
        let r = s.handle(ms(2), GCS, &count(0));
        assert_eq!(r.event, Some(MissionEvent::Cleared));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(s.total(), 0);
        assert_eq!(s.items().len(), 1, "home stays");
    }

    #[test]
    fn clear_all_fence_and_other_targets() {
        let mut s = server(RequestStyle::Int);
        upload(&mut s, 3);
        // addressed to system 7: ignored
        let mut c = count(2);
        if let Message::MISSION_COUNT(d) = &mut c {
            d.target_system = 7;
        }
        assert_eq!(s.handle(ms(0), GCS, &c), Reply::default());
        // fence list is empty
        let r = s.handle(
            ms(0),
            GCS,
            &Message::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            }),
        );
        assert!(matches!(&r.messages[0], Message::MISSION_COUNT(c) if c.count == 0));
        let r = s.handle(
            ms(0),
            GCS,
            &Message::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            }),
        );
        assert_eq!(r.event, Some(MissionEvent::Cleared));
        assert_eq!(s.total(), 0);
    }

    #[test]
    fn too_many_items() {
        let mut s = server(RequestStyle::Int);
        let r = s.handle(ms(0), GCS, &count(10_000));
        assert_eq!(
            ack_of(&r.messages[0]),
            Some(MavMissionResult::MAV_MISSION_NO_SPACE)
        );
        assert!(!s.is_receiving());
    }

    /// Starts an upload of `n` items and sends seq 0 (home): the server then awaits seq 1.
    fn upload_to_seq1(s: &mut MissionServer, n: u16) {
        s.handle(ms(0), GCS, &count(n));
        let r = s.handle(ms(1), GCS, &item(0)).messages;
        assert_eq!(requested_seq(&r[0]), Some(1));
    }

    #[test]
    #[allow(deprecated)]
    fn bad_positions_frames_and_commands_are_refused_and_end_the_upload() {
        let lat = |deg: f64| (deg * 1e7) as i32;
        let cases: Vec<(MISSION_ITEM_INT_DATA, MavMissionResult)> = vec![
            (
                waypoint(1, lat(91.0), 0, 0.0),
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (
                waypoint(1, lat(-90.5), 0, 0.0),
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (
                waypoint(1, 0, lat(181.0), 0.0),
                MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
            ),
            (
                MISSION_ITEM_INT_DATA {
                    frame: MavFrame::MAV_FRAME_LOCAL_NED,
                    ..waypoint(1, 100, 100, 0.0)
                },
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            ),
            (
                MISSION_ITEM_INT_DATA {
                    command: MavCmd::MAV_CMD_NAV_TAKEOFF,
                    ..waypoint(1, 0, 0, 0.0)
                },
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ),
        ];
        for (bad, want) in cases {
            let mut s = server(RequestStyle::Int);
            upload_to_seq1(&mut s, 3);
            let mut m = bad.clone();
            m.target_system = 1;
            m.target_component = 1;
            let r = s.handle(ms(2), GCS, &Message::MISSION_ITEM_INT(m));
            assert_eq!(r.messages.iter().find_map(ack_of), Some(want), "{bad:?}");
            assert_eq!(r.event, Some(MissionEvent::UploadCancelled));
            assert!(!s.is_receiving());
            assert_eq!(s.total(), 0, "nothing stored");
        }
        // the float MISSION_ITEM: NaN, inf and 1e30 never become the equator
        for (x, y, want) in [
            (
                f32::NAN,
                8.0,
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (
                f32::INFINITY,
                8.0,
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (1e30, 8.0, MavMissionResult::MAV_MISSION_INVALID_PARAM5_X),
            (
                47.0,
                f32::NEG_INFINITY,
                MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
            ),
            (47.0, 181.0, MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y),
        ] {
            let mut s = server(RequestStyle::Legacy);
            upload_to_seq1(&mut s, 2);
            let m = MISSION_ITEM_DATA {
                x,
                y,
                seq: 1,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                target_system: 1,
                target_component: 1,
                ..MISSION_ITEM_DATA::DEFAULT
            };
            let r = s.handle(ms(2), GCS, &Message::MISSION_ITEM(m));
            assert_eq!(r.messages.iter().find_map(ack_of), Some(want), "{x} {y}");
            assert_eq!(s.total(), 0);
        }
    }

    #[test]
    fn unknown_frame_or_command_in_a_raw_item_is_refused_not_stalled() {
        for (offset, bytes, want) in [
            (
                34usize,
                vec![99u8],
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            ),
            (
                30,
                12345u16.to_le_bytes().to_vec(),
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ),
            (
                30,
                0u16.to_le_bytes().to_vec(),
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ),
        ] {
            let mut s = server(RequestStyle::Int);
            upload_to_seq1(&mut s, 3);
            let mut raw = RawMessage::from_message(&item(1));
            raw.payload.resize(38, 0);
            raw.payload[offset..offset + bytes.len()].copy_from_slice(&bytes);
            assert!(raw.parse().is_err(), "the dialect refuses it");
            let r = s.handle_unparsed_item(ms(2), GCS, &raw);
            assert_eq!(r.messages.iter().find_map(ack_of), Some(want));
            assert!(!s.is_receiving());
            // another uploader can start at once
            let r = s.handle(ms(3), OTHER, &count(2));
            assert!(r.messages.iter().any(|m| requested_seq(m) == Some(0)));
        }
    }

    #[test]
    fn a_stray_count_gives_way_to_the_real_uploader_after_two_retries() {
        let mut s = server(RequestStyle::Int);
        // a stray peer counts and goes silent
        s.handle(ms(0), OTHER, &count(5));
        let r = s.handle(ms(500), GCS, &count(3));
        assert_eq!(
            r.messages.iter().find_map(ack_of),
            Some(MavMissionResult::MAV_MISSION_DENIED),
            "a live transfer is not taken over"
        );
        let r = s.handle(ms(2000), GCS, &count(3));
        assert_eq!(r.event, Some(MissionEvent::UploadCancelled));
        assert_eq!(r.messages.iter().find_map(requested_seq), Some(0));
        assert_eq!(
            upload_continue(&mut s, 3),
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
    }

    /// Answers the requests of an upload already started by GCS until its ACK.
    fn upload_continue(s: &mut MissionServer, n: u16) -> MavMissionResult {
        for seq in 0..n {
            let r = s.handle(ms(2100 + u64::from(seq)), GCS, &item(seq));
            if let Some(a) = r.messages.iter().find_map(ack_of) {
                return a;
            }
        }
        panic!("no ACK");
    }
}
