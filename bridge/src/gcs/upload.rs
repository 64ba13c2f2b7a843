//! The mission upload client as a pure, steppable state machine.
//!
//! `MISSION_COUNT → (MISSION_REQUEST_INT | MISSION_REQUEST)(seq) → MISSION_ITEM_INT(seq) → … →
//! MISSION_ACK`. The vehicle drives the transfer: it asks for each item (possibly twice, possibly
//! out of order) and this client answers exactly what is asked. ArduPilot asks with the
//! deprecated `MISSION_REQUEST` (id 40), PX4 with `MISSION_REQUEST_INT` (id 51); both are
//! answered with `MISSION_ITEM_INT`.
//!
//! Retries depend on where the transfer stands (as QGroundControl and MAVSDK do):
//!
//! - nothing asked yet: after [`UploadConfig::retry_interval`] of silence the count (or the first
//!   request) got lost, and the client sends `MISSION_COUNT` again;
//! - items being asked: the vehicle drives the transfer and re-asks a lost item itself (ArduPilot
//!   every ~1 s, PX4 every 250 ms), so a short silence is only a lost request and the client
//!   waits. Only after [`UploadConfig::stall_timeout`] (longer than the vehicle's own cancel
//!   timeout), or when the vehicle says `OPERATION_CANCELLED`, does it start over with a new
//!   `MISSION_COUNT` (a restart throws the items already taken away, so it is the last resort);
//! - last item sent: the vehicle's `MISSION_ACK` is a single message. After `retry_interval`
//!   of silence the client sends the last item again: a vehicle that lost it takes it now, a
//!   vehicle that already accepted the mission answers with its `MISSION_ACK` again (PX4 does,
//!   and so does the simulated boat). ArduPilot answers an item outside a transfer with
//!   `MAV_MISSION_ERROR` instead; then (or after [`UploadConfig::max_last_item_resends`] unanswered
//!   re-sends) the client uploads again with a new `MISSION_COUNT`.
//!
//! At most [`UploadConfig::max_restarts`] restarts, then the upload fails with
//! [`UploadError::Timeout`]. Time is passed in by the caller as a [`Duration`] since any fixed
//! epoch, so the machine is tested without clocks or sockets.

#![allow(deprecated)] // MISSION_REQUEST (id 40) is deprecated, and ArduPilot still sends it.

use std::time::Duration;

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_INT_DATA,
};
use mavlink::MavHeader;

/// Timing of the upload client.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UploadConfig {
    /// Silence after `MISSION_COUNT` (no request yet) after which the count is sent again, and
    /// after the last item (no `MISSION_ACK` yet) after which the last item is sent again.
    pub retry_interval: Duration,
    /// Silence in the middle of a transfer (the vehicle has asked for items) after which the
    /// vehicle must have given up, and the transfer is restarted with `MISSION_COUNT`.
    pub stall_timeout: Duration,
    /// Re-sends of the last item without an answer before the transfer is restarted.
    pub max_last_item_resends: u32,
    /// How many restarts (new `MISSION_COUNT`s) before giving up.
    pub max_restarts: u32,
}

impl Default for UploadConfig {
    fn default() -> Self {
        // ArduPilot re-asks an item every ~1 s and cancels after ~8 s of silence; PX4 retries
        // after 250 ms and gives up after 5 s. 1.5 s without an answer to the count, or to the
        // last item, means it (or the answer) got lost. While items are being asked, the
        // vehicle re-asks by itself: only a silence longer than its cancel timeout means it
        // gave up.
        Self {
            retry_interval: Duration::from_millis(1500),
            stall_timeout: Duration::from_secs(9),
            max_last_item_resends: 3,
            max_restarts: 6,
        }
    }
}

/// Why an upload failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UploadError {
    /// The vehicle rejected the mission with this `MISSION_ACK` result.
    #[error("vehicle rejected the mission: {0:?}")]
    Rejected(MavMissionResult),
    /// No progress after the allowed number of restarts.
    #[error("mission upload timed out after {restarts} restarts ({items} items, highest asked {highest_asked:?})")]
    Timeout {
        /// Restarts done.
        restarts: u32,
        /// Items in the mission (including a home slot).
        items: usize,
        /// Highest sequence number the vehicle asked for, if any.
        highest_asked: Option<u16>,
    },
}

/// State of an upload.
#[derive(Clone, Debug, PartialEq)]
pub enum UploadStatus {
    /// Not started yet ([`MissionUpload::start`] not called).
    Idle,
    /// Transfer under way.
    InProgress,
    /// The vehicle acknowledged the whole mission.
    Done,
    /// The upload failed.
    Failed(UploadError),
}

/// Counters of an upload, for progress and the summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct UploadStats {
    /// `MISSION_COUNT` messages sent (1 + restarts).
    pub counts_sent: u32,
    /// `MISSION_ITEM_INT` messages sent (including repeats).
    pub items_sent: u32,
    /// Requests for an item that had already been sent.
    pub repeated_requests: u32,
    /// Requests whose seq was out of range (answered with nothing).
    pub invalid_requests: u32,
    /// `MISSION_ACK` with `INVALID_SEQUENCE` (ArduPilot's reply to a late duplicate item; not
    /// fatal).
    pub sequence_acks: u32,
    /// Re-sends of the last item while waiting for the vehicle's `MISSION_ACK` (also counted in
    /// `items_sent`).
    pub last_item_resends: u32,
    /// `MISSION_ACK` DENIED to a count (the vehicle was busy with another uploader).
    pub denied: u32,
}

/// A mission upload to one vehicle: a value you step with messages and clock ticks.
#[derive(Clone, Debug)]
pub struct MissionUpload {
    items: Vec<MISSION_ITEM_INT_DATA>,
    target_system: u8,
    target_component: u8,
    cfg: UploadConfig,
    status: UploadStatus,
    /// Time of the last message from the vehicle about this transfer (or of the last count).
    last_activity: Duration,
    restarts: u32,
    highest_asked: Option<u16>,
    /// Which items were sent in the current round.
    sent: Vec<bool>,
    /// Re-sends of the last item in the current round.
    last_item_resends: u32,
    stats: UploadStats,
    /// Our system id: requests and acks addressed to another system (another uploader's
    /// transfer on the same vehicle) are not ours. None: every one is.
    own_system: Option<u8>,
}

/// Where the current round stands, which decides what a silence means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// `MISSION_COUNT` sent, nothing asked yet.
    Counted,
    /// The vehicle is asking for items (and re-asks lost ones itself).
    Transferring,
    /// The last item went out; waiting for the `MISSION_ACK`.
    AwaitingAck,
}

impl MissionUpload {
    /// A new upload of `items` (in order; `seq` is set from the position) to the vehicle
    /// `target_system`/`target_component`.
    pub fn new(
        mut items: Vec<MISSION_ITEM_INT_DATA>,
        target_system: u8,
        target_component: u8,
        cfg: UploadConfig,
    ) -> Self {
        for (i, it) in items.iter_mut().enumerate() {
            it.seq = i as u16;
            it.target_system = target_system;
            it.target_component = target_component;
            it.mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
        }
        let n = items.len();
        Self {
            items,
            target_system,
            target_component,
            cfg,
            status: UploadStatus::Idle,
            last_activity: Duration::ZERO,
            restarts: 0,
            highest_asked: None,
            sent: vec![false; n],
            last_item_resends: 0,
            stats: UploadStats::default(),
            own_system: None,
        }
    }

    /// Answers only requests and acks addressed to `system` (or to every system, 0).
    pub fn from_system(mut self, system: u8) -> Self {
        self.own_system = Some(system);
        self
    }

    /// The items being uploaded, with their final `seq`.
    pub fn items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.items
    }

    /// Current status.
    pub fn status(&self) -> &UploadStatus {
        &self.status
    }

    /// Counters.
    pub fn stats(&self) -> UploadStats {
        self.stats
    }

    /// Highest item sequence number the vehicle has asked for so far (progress).
    pub fn highest_asked(&self) -> Option<u16> {
        self.highest_asked
    }

    /// True once done or failed.
    pub fn finished(&self) -> bool {
        matches!(self.status, UploadStatus::Done | UploadStatus::Failed(_))
    }

    fn phase(&self) -> Phase {
        if self.sent.last().copied().unwrap_or(false) {
            Phase::AwaitingAck
        } else if self.sent.iter().any(|&s| s) {
            Phase::Transferring
        } else {
            Phase::Counted
        }
    }

    /// How long a silence may last in the current phase.
    fn patience(&self) -> Duration {
        match self.phase() {
            Phase::Counted | Phase::AwaitingAck => self.cfg.retry_interval,
            Phase::Transferring => self.cfg.stall_timeout,
        }
    }

    fn count_message(&mut self) -> MavMessage {
        self.stats.counts_sent += 1;
        self.last_item_resends = 0;
        self.sent.iter_mut().for_each(|s| *s = false);
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.items.len() as u16,
            target_system: self.target_system,
            target_component: self.target_component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    /// Starts the transfer at time `now`: returns the `MISSION_COUNT` to send.
    pub fn start(&mut self, now: Duration) -> Vec<MavMessage> {
        self.status = UploadStatus::InProgress;
        self.last_activity = now;
        vec![self.count_message()]
    }

    /// Feeds one received message. Returns the messages to send in reply.
    /// Messages from other systems, or not about the mission protocol, are ignored.
    pub fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Vec<MavMessage> {
        if self.status != UploadStatus::InProgress
            || header.system_id != u32::from(self.target_system)
        {
            return Vec::new();
        }
        let to = match msg {
            MavMessage::MISSION_REQUEST_INT(r) => r.target_system,
            MavMessage::MISSION_REQUEST(r) => r.target_system,
            MavMessage::MISSION_ACK(a) => a.target_system,
            _ => 0,
        };
        if self.own_system.is_some_and(|own| to != 0 && to != own) {
            return Vec::new(); // another uploader's transfer
        }
        let (seq, mission_type) = match msg {
            MavMessage::MISSION_REQUEST_INT(r) => (r.seq, r.mission_type),
            MavMessage::MISSION_REQUEST(r) => (r.seq, r.mission_type),
            MavMessage::MISSION_ACK(a) => {
                if a.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
                    return Vec::new();
                }
                return self.on_ack(now, a);
            }
            _ => return Vec::new(),
        };
        if mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            return Vec::new();
        }
        self.last_activity = now;
        let Some(item) = self.items.get(seq as usize) else {
            self.stats.invalid_requests += 1;
            return Vec::new();
        };
        let item = item.clone();
        let idx = seq as usize;
        if self.sent[idx] {
            self.stats.repeated_requests += 1;
        }
        self.sent[idx] = true;
        self.highest_asked = Some(self.highest_asked.map_or(seq, |h| h.max(seq)));
        self.stats.items_sent += 1;
        vec![MavMessage::MISSION_ITEM_INT(item)]
    }

    fn on_ack(&mut self, now: Duration, a: &MISSION_ACK_DATA) -> Vec<MavMessage> {
        self.last_activity = now;
        match a.mavtype {
            MavMissionResult::MAV_MISSION_ACCEPTED => {
                // An ACCEPTED counts only once the last item went out in this round; an
                // earlier one is a late duplicate from a previous round (or bogus).
                if self.sent.last().copied().unwrap_or(true) {
                    self.status = UploadStatus::Done;
                }
                Vec::new()
            }
            // ArduPilot answers an item it did not ask for (a late duplicate) with
            // INVALID_SEQUENCE and carries on with the transfer.
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE => {
                self.stats.sequence_acks += 1;
                Vec::new()
            }
            // DENIED to a count: the vehicle is busy with another uploader's transfer (ArduPilot
            // refuses a second link's upload while one runs). Not a verdict on the mission:
            // the count goes out again after `retry_interval` (a restart, within the limit).
            MavMissionResult::MAV_MISSION_DENIED if self.phase() == Phase::Counted => {
                self.stats.denied += 1;
                Vec::new()
            }
            // The vehicle gave up on a silent transfer: start over.
            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED => {
                self.restart(now, Some(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED))
            }
            // After the last item went out, ERROR is what ArduPilot says to an item when it is
            // not receiving: it may have taken the mission and its ACK got lost, or refused
            // it. Only a new transfer tells; a vehicle that keeps refusing fails with ERROR
            // once the restarts are used up.
            MavMissionResult::MAV_MISSION_ERROR if self.phase() == Phase::AwaitingAck => {
                self.restart(now, Some(MavMissionResult::MAV_MISSION_ERROR))
            }
            other => {
                self.status = UploadStatus::Failed(UploadError::Rejected(other));
                Vec::new()
            }
        }
    }

    /// Starts the transfer over with a new `MISSION_COUNT`, or fails when the restarts are used
    /// up: with `Rejected(result)` when the vehicle's last word was a refusal, else `Timeout`.
    fn restart(&mut self, now: Duration, why: Option<MavMissionResult>) -> Vec<MavMessage> {
        if self.restarts >= self.cfg.max_restarts {
            self.status = UploadStatus::Failed(match why {
                Some(result) => UploadError::Rejected(result),
                None => UploadError::Timeout {
                    restarts: self.restarts,
                    items: self.items.len(),
                    highest_asked: self.highest_asked,
                },
            });
            return Vec::new();
        }
        self.restarts += 1;
        self.last_activity = now;
        vec![self.count_message()]
    }

    /// Advances the clock to `now`: sends the count or the last item again, restarts a stalled
    /// transfer, or gives up. Returns messages to send.
    pub fn on_tick(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.status != UploadStatus::InProgress
            || now.saturating_sub(self.last_activity) < self.patience()
        {
            return Vec::new();
        }
        if self.phase() == Phase::AwaitingAck
            && self.last_item_resends < self.cfg.max_last_item_resends
        {
            // The last item or the vehicle's ACK got lost: send the last item again.
            self.last_item_resends += 1;
            self.stats.last_item_resends += 1;
            self.stats.items_sent += 1;
            self.last_activity = now;
            let last = self.items.last().expect("a round with a last item").clone();
            return vec![MavMessage::MISSION_ITEM_INT(last)];
        }
        self.restart(now, None)
    }

    /// When the machine next needs a tick (the caller may sleep until then).
    pub fn next_deadline(&self) -> Option<Duration> {
        (self.status == UploadStatus::InProgress).then(|| self.last_activity + self.patience())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        MavCmd, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
    };

    const SYS: u8 = 1;

    fn items(n: usize) -> Vec<MISSION_ITEM_INT_DATA> {
        (0..n)
            .map(|i| MISSION_ITEM_INT_DATA {
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                x: i as i32 * 10,
                seq: 999, // overwritten
                ..Default::default()
            })
            .collect()
    }

    fn hdr(sys: u8) -> MavHeader {
        MavHeader {
            system_id: sys.into(),
            component_id: 1,
            sequence: 0,
        }
    }

    fn req_int(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 255,
            target_component: 0,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    }

    fn req(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: 255,
            target_component: 0,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    }

    fn ack(r: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 0,
            mavtype: r,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn item_seq(out: &[MavMessage]) -> Vec<u16> {
        out.iter()
            .map(|m| match m {
                MavMessage::MISSION_ITEM_INT(i) => i.seq,
                other => panic!("expected an item, got {other:?}"),
            })
            .collect()
    }

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    #[test]
    fn happy_path_with_both_request_kinds() {
        let mut up = MissionUpload::new(items(4), SYS, 1, UploadConfig::default());
        let out = up.start(ms(0));
        match &out[..] {
            [MavMessage::MISSION_COUNT(c)] => {
                assert_eq!(c.count, 4);
                assert_eq!(c.target_system, SYS);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(item_seq(&up.on_message(ms(10), &hdr(SYS), &req(0))), [0]);
        assert_eq!(
            item_seq(&up.on_message(ms(20), &hdr(SYS), &req_int(1))),
            [1]
        );
        assert_eq!(item_seq(&up.on_message(ms(30), &hdr(SYS), &req(2))), [2]);
        let out = up.on_message(ms(40), &hdr(SYS), &req_int(3));
        match &out[..] {
            [MavMessage::MISSION_ITEM_INT(i)] => {
                assert_eq!(i.seq, 3);
                assert_eq!(i.x, 30, "content of item 3");
                assert_eq!(i.target_system, SYS);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(up.status(), &UploadStatus::InProgress);
        up.on_message(
            ms(50),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
        );
        assert_eq!(up.status(), &UploadStatus::Done);
        assert_eq!(up.stats().items_sent, 4);
        assert_eq!(up.stats().counts_sent, 1);
    }

    #[test]
    fn answers_repeats_and_out_of_order_and_ignores_others() {
        let mut up = MissionUpload::new(items(3), SYS, 1, UploadConfig::default());
        up.start(ms(0));
        assert_eq!(item_seq(&up.on_message(ms(1), &hdr(SYS), &req(2))), [2]);
        assert_eq!(item_seq(&up.on_message(ms(2), &hdr(SYS), &req(0))), [0]);
        assert_eq!(item_seq(&up.on_message(ms(3), &hdr(SYS), &req(0))), [0]);
        assert!(up.on_message(ms(4), &hdr(SYS), &req(7)).is_empty());
        assert!(
            up.on_message(ms(5), &hdr(42), &req(1)).is_empty(),
            "other system"
        );
        assert_eq!(up.stats().repeated_requests, 1);
        assert_eq!(up.stats().invalid_requests, 1);
        // INVALID_SEQUENCE is not fatal
        up.on_message(
            ms(6),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        );
        assert_eq!(up.status(), &UploadStatus::InProgress);
        assert_eq!(item_seq(&up.on_message(ms(7), &hdr(SYS), &req(1))), [1]);
        up.on_message(
            ms(8),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
        );
        assert_eq!(up.status(), &UploadStatus::Done);
    }

    #[test]
    fn lost_count_is_retried_then_times_out() {
        let cfg = UploadConfig {
            retry_interval: ms(100),
            max_restarts: 2,
            ..UploadConfig::default()
        };
        let mut up = MissionUpload::new(items(2), SYS, 1, cfg);
        up.start(ms(0));
        assert!(up.on_tick(ms(99)).is_empty());
        assert_eq!(up.next_deadline(), Some(ms(100)));
        let out = up.on_tick(ms(100));
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(_)]));
        assert!(matches!(
            &up.on_tick(ms(200))[..],
            [MavMessage::MISSION_COUNT(_)]
        ));
        assert!(up.on_tick(ms(300)).is_empty());
        assert!(matches!(
            up.status(),
            UploadStatus::Failed(UploadError::Timeout { restarts: 2, .. })
        ));
        assert_eq!(up.next_deadline(), None);
    }

    /// Short retry, long stall timeout (the shape of the defaults: 1.5 s and 9 s).
    fn lossy_cfg() -> UploadConfig {
        UploadConfig {
            retry_interval: ms(100),
            stall_timeout: ms(1000),
            max_last_item_resends: 2,
            max_restarts: 1,
        }
    }

    #[test]
    fn silence_mid_transfer_waits_for_the_vehicle_to_re_ask() {
        let mut up = MissionUpload::new(items(3), SYS, 1, lossy_cfg());
        up.start(ms(0));
        assert_eq!(item_seq(&up.on_message(ms(90), &hdr(SYS), &req(0))), [0]);
        // item 0 or the request for 1 got lost: the vehicle re-asks by itself (ArduPilot every
        // ~1 s), so no restart here, which would throw away the items it already has
        assert!(up.on_tick(ms(190)).is_empty());
        assert!(up.on_tick(ms(900)).is_empty());
        assert_eq!(up.next_deadline(), Some(ms(1090)));
        // its re-ask arrives and the transfer goes on where it was
        assert_eq!(item_seq(&up.on_message(ms(1000), &hdr(SYS), &req(1))), [1]);
        assert_eq!(up.stats().counts_sent, 1);
        // the vehicle goes silent for longer than its own cancel timeout: start over
        let out = up.on_tick(ms(2000));
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(_)]));
        for s in 0..3 {
            assert_eq!(
                item_seq(&up.on_message(ms(2010 + s as u64), &hdr(SYS), &req(s))),
                [s]
            );
        }
        up.on_message(
            ms(2020),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
        );
        assert_eq!(up.status(), &UploadStatus::Done);
        assert_eq!(up.stats().counts_sent, 2);
    }

    #[test]
    fn lost_final_ack_resends_the_last_item_not_the_count() {
        let mut up = MissionUpload::new(items(3), SYS, 1, lossy_cfg());
        up.start(ms(0));
        for s in 0..3 {
            up.on_message(ms(10 + s as u64), &hdr(SYS), &req(s));
        }
        // the vehicle's MISSION_ACK got lost: the last item goes out again, not a new count
        assert!(up.on_tick(ms(100)).is_empty());
        assert_eq!(up.next_deadline(), Some(ms(112)));
        assert_eq!(item_seq(&up.on_tick(ms(112))), [2]);
        assert_eq!(item_seq(&up.on_tick(ms(212))), [2], "answer lost too");
        // the vehicle answers the repeated last item with its ACK again
        up.on_message(
            ms(250),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
        );
        assert_eq!(up.status(), &UploadStatus::Done);
        let st = up.stats();
        assert_eq!(
            (st.counts_sent, st.items_sent, st.last_item_resends),
            (1, 5, 2)
        );
    }

    /// A two-item upload (lossy timing) whose items the vehicle asked for at 1 and 2 ms.
    fn two_items_asked() -> MissionUpload {
        let mut up = MissionUpload::new(items(2), SYS, 1, lossy_cfg());
        up.start(ms(0));
        up.on_message(ms(1), &hdr(SYS), &req(0));
        up.on_message(ms(2), &hdr(SYS), &req(1));
        up
    }

    #[test]
    fn unanswered_last_item_or_ardupilot_error_starts_over() {
        // no answer to the re-sent last items: a new count
        let mut up = two_items_asked();
        assert_eq!(item_seq(&up.on_tick(ms(102))), [1]);
        assert_eq!(item_seq(&up.on_tick(ms(202))), [1]);
        assert!(matches!(
            &up.on_tick(ms(302))[..],
            [MavMessage::MISSION_COUNT(_)]
        ));
        // ArduPilot, no longer receiving, answers a repeated last item with ERROR: a new count
        let mut up = two_items_asked();
        up.on_tick(ms(102));
        let out = up.on_message(
            ms(103),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ERROR),
        );
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(_)]));
        assert_eq!(up.status(), &UploadStatus::InProgress);
        up.on_message(ms(110), &hdr(SYS), &req(0));
        up.on_message(ms(111), &hdr(SYS), &req(1));
        // a vehicle that keeps refusing fails with its result once the restarts are used up
        up.on_message(
            ms(112),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ERROR),
        );
        assert_eq!(
            up.status(),
            &UploadStatus::Failed(UploadError::Rejected(MavMissionResult::MAV_MISSION_ERROR))
        );
    }

    #[test]
    fn vehicle_cancel_starts_over() {
        let mut up = MissionUpload::new(items(3), SYS, 1, lossy_cfg());
        up.start(ms(0));
        up.on_message(ms(1), &hdr(SYS), &req(0));
        let out = up.on_message(
            ms(2),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        );
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(_)]));
        assert_eq!(up.status(), &UploadStatus::InProgress);
    }

    #[test]
    fn stale_accept_before_last_item_is_not_done() {
        let mut up = MissionUpload::new(items(3), SYS, 1, UploadConfig::default());
        up.start(ms(0));
        up.on_message(ms(1), &hdr(SYS), &req(0));
        up.on_message(
            ms(2),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_ACCEPTED),
        );
        assert_eq!(up.status(), &UploadStatus::InProgress);
    }

    #[test]
    fn rejection_fails_with_the_result() {
        let mut up = MissionUpload::new(items(2), SYS, 1, UploadConfig::default());
        up.start(ms(0));
        up.on_message(
            ms(1),
            &hdr(SYS),
            &ack(MavMissionResult::MAV_MISSION_NO_SPACE),
        );
        assert_eq!(
            up.status(),
            &UploadStatus::Failed(UploadError::Rejected(
                MavMissionResult::MAV_MISSION_NO_SPACE
            ))
        );
        assert!(
            up.on_message(ms(2), &hdr(SYS), &req(0)).is_empty(),
            "finished"
        );
    }
}
