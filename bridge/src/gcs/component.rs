//! The bridge as its own MAVLink component towards ground stations, and what an operator's
//! messages mean to it (sans-I/O).
//!
//! A ground station lists a component only once it has heard its HEARTBEAT: the bridge beats
//! as component [`BRIDGE_COMPONENT_ID`] (MAV_COMP_ID_ONBOARD_COMPUTER) of the vehicle's system,
//! MAV_TYPE_ONBOARD_CONTROLLER, and says what it does in STATUSTEXT from that component, in
//! MAVLink 2 chunks when a text is longer than 50 characters (MAVProxy and QGroundControl join
//! them by `id` and `chunk_seq`).
//!
//! **The operator wins.** Every message a ground station sends through the bridge is read by
//! [`operator_action`]: a mode change away from the bridge's run mode, a disarm, HOLD, RTL, a
//! reposition, a GUIDED position target or manual input means the person took control, and the
//! bridge stops commanding
//! until they start the mission again (MISSION_START, or the run mode itself); a new or cleared
//! mission ends a mission-control run that can no longer reach its goal with its own mission.
//! What a ground station addresses to the bridge's component itself ([`for_bridge`]: a
//! DO_REPOSITION or SET_POSITION_TARGET_GLOBAL_INT for component 191) is not the operator
//! taking the boat: it sets the rescue's target (a moving scenario) and stays in the bridge.

// MAVProxy's `mode HOLD` still sends the superseded SET_MODE: reading it is the point.
#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavMessage, MavMissionType, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA,
};

use super::session::Event;
use super::vehicle::mode;
use crate::link::frame::statustext_chunks;

/// Component id of the bridge (MAV_COMP_ID_ONBOARD_COMPUTER).
pub const BRIDGE_COMPONENT_ID: u8 = 191;

/// The bridge's own component: its heartbeat and its numbered, chunked STATUSTEXT.
#[derive(Debug, Default)]
pub struct BridgeComponent {
    text_id: u16,
}

impl BridgeComponent {
    /// A component that has sent nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The 1 Hz HEARTBEAT: an onboard controller, no autopilot, active.
    pub fn heartbeat(&self) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    /// `event` as STATUSTEXT, prefixed `bridge: `, whole (chunked when longer than 50).
    pub fn statustext(&mut self, event: &Event) -> Vec<MavMessage> {
        self.text_id = self.text_id.wrapping_add(1).max(1);
        statustext_chunks(
            event.severity(),
            &format!("bridge: {}", event.text),
            self.text_id,
        )
    }
}

/// Whether a ground station addressed `msg` to the bridge's own component ([`BRIDGE_COMPONENT_ID`]):
/// a command or a position target for the bridge (a new target for the rescue), not for the
/// vehicle.
pub fn for_bridge(msg: &MavMessage) -> bool {
    match msg {
        MavMessage::COMMAND_LONG(c) => c.target_component == BRIDGE_COMPONENT_ID,
        MavMessage::COMMAND_INT(c) => c.target_component == BRIDGE_COMPONENT_ID,
        MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => m.target_component == BRIDGE_COMPONENT_ID,
        _ => false,
    }
}

/// What an operator's message means to the bridge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OperatorAction {
    /// The person took control (what they did).
    TookControl(String),
    /// They started the mission again: the bridge may command again.
    HandBack,
    /// They uploaded or cleared a mission.
    ReplacedMission,
}

/// Reads a message a ground station sends towards the vehicle `vehicle_system` (see the module
/// doc); `run_mode` is the custom mode the bridge runs the boat in. None: not an operator's
/// decision (telemetry requests, parameter reads, ...).
pub fn operator_action(
    msg: &MavMessage,
    vehicle_system: u8,
    run_mode: u32,
) -> Option<OperatorAction> {
    use OperatorAction::*;
    let ours = |t: u8| t == 0 || t == vehicle_system;
    let mode_change = |n: u32| {
        if n == run_mode {
            HandBack
        } else {
            TookControl(mode::name(n))
        }
    };
    let command = |c: MavCmd, p1: f32, p2: f32| match c {
        MavCmd::MAV_CMD_DO_SET_MODE if p2.is_finite() && p2 >= 0.0 => Some(mode_change(p2 as u32)),
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM if p1 == 0.0 => Some(TookControl("disarm".into())),
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => Some(TookControl("RTL".into())),
        MavCmd::MAV_CMD_DO_REPOSITION => Some(TookControl("reposition (GUIDED)".into())),
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE if p1 == 0.0 => Some(TookControl("pause".into())),
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE if p1 == 1.0 => Some(HandBack),
        MavCmd::MAV_CMD_MISSION_START => Some(HandBack),
        _ => None,
    };
    match msg {
        MavMessage::COMMAND_LONG(c)
            if ours(c.target_system) && c.target_component != BRIDGE_COMPONENT_ID =>
        {
            command(c.command, c.param1, c.param2)
        }
        MavMessage::COMMAND_INT(c)
            if ours(c.target_system) && c.target_component != BRIDGE_COMPONENT_ID =>
        {
            command(c.command, c.param1, c.param2)
        }
        MavMessage::SET_MODE(m) if ours(m.target_system) => Some(mode_change(m.custom_mode)),
        MavMessage::MISSION_COUNT(m)
            if ours(m.target_system)
                && m.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION =>
        {
            Some(ReplacedMission)
        }
        MavMessage::MISSION_CLEAR_ALL(m)
            if ours(m.target_system)
                && matches!(
                    m.mission_type,
                    MavMissionType::MAV_MISSION_TYPE_MISSION | MavMissionType::MAV_MISSION_TYPE_ALL
                ) =>
        {
            Some(ReplacedMission)
        }
        MavMessage::RC_CHANNELS_OVERRIDE(m)
            if ours(m.target_system)
                && [m.chan1_raw, m.chan2_raw, m.chan3_raw, m.chan4_raw]
                    .iter()
                    .any(|&c| c != 0 && c != u16::MAX) =>
        {
            Some(TookControl("RC override".into()))
        }
        MavMessage::MANUAL_CONTROL(m) if ours(m.target) => {
            Some(TookControl("manual control".into()))
        }
        // GUIDED position targets for the vehicle (for the bridge's component they set the
        // rescue's target instead: `for_bridge`)
        MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m)
            if ours(m.target_system) && m.target_component != BRIDGE_COMPONENT_ID =>
        {
            Some(TookControl("position target (GUIDED)".into()))
        }
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) if ours(m.target_system) => {
            Some(TookControl("position target (GUIDED)".into()))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        MavSeverity, COMMAND_LONG_DATA, MISSION_COUNT_DATA, PARAM_REQUEST_LIST_DATA, SET_MODE_DATA,
    };

    fn long(command: MavCmd, p1: f32, p2: f32) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command,
            param1: p1,
            param2: p2,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    }

    #[test]
    fn operator_messages_are_read_as_ardupilot_means_them() {
        use OperatorAction::*;
        let a = |m: &MavMessage| operator_action(m, 1, mode::AUTO);
        assert_eq!(
            a(&long(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 4.0)),
            Some(TookControl("HOLD".into()))
        );
        assert_eq!(
            a(&long(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 10.0)),
            Some(HandBack)
        );
        assert_eq!(
            a(&long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0)),
            Some(TookControl("disarm".into()))
        );
        assert_eq!(
            a(&long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)),
            None
        );
        assert_eq!(
            a(&long(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0)),
            Some(HandBack)
        );
        assert_eq!(
            a(&MavMessage::SET_MODE(SET_MODE_DATA {
                custom_mode: 0,
                target_system: 1,
                base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            })),
            Some(TookControl("MANUAL".into()))
        );
        assert_eq!(
            a(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 3,
                target_system: 1,
                ..Default::default()
            })),
            Some(ReplacedMission)
        );
        // another vehicle, or a request that decides nothing
        assert_eq!(
            operator_action(&long(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 4.0), 2, 10),
            None
        );
        assert_eq!(
            a(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1
            })),
            None
        );
    }

    #[test]
    fn the_component_beats_and_says_long_texts_whole() {
        let mut c = BridgeComponent::new();
        let MavMessage::HEARTBEAT(h) = c.heartbeat() else {
            panic!()
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER);
        let text = "x".repeat(192); // with "bridge: " exactly 200
        let e = Event {
            t_s: 0.0,
            warning: false,
            text,
        };
        let chunks = c.statustext(&e);
        let mut joined = String::new();
        for m in &chunks {
            let MavMessage::STATUSTEXT(s) = m else {
                panic!()
            };
            assert_eq!(s.severity, MavSeverity::MAV_SEVERITY_INFO);
            assert_eq!(s.id, 1);
            joined.push_str(s.text.to_str().unwrap());
        }
        assert_eq!(joined.len(), 200);
        assert!(joined.starts_with("bridge: xxx"));
        // the next text has the next id
        let MavMessage::STATUSTEXT(s) = &c.statustext(&e)[0] else {
            panic!()
        };
        assert_eq!(s.id, 2);
    }
}
