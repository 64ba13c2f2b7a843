//! One bridge session (mission control, home given) fed arbitrary vehicle messages, operator
//! messages through the ground-station link and clock ticks. Checks: nothing panics, and while
//! the operator has control the session sends the vehicle nothing.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use mavlink::MavHeader;
use rescue_bridge::gcs::mission::{home_item, waypoint_item};
use rescue_bridge::gcs::session::{
    Control, MissionPlan, MissionSource, Session, SessionConfig, Until,
};
use rescue_fuzz::{next_message, Input, Step, SESSION_IDS};

fuzz_target!(|data: &[u8]| {
    let mut input = Input::new(data);
    let control = if input.byte() & 1 == 0 {
        Control::Mission
    } else {
        Control::Thrusters
    };
    let plan = MissionPlan {
        home: home_item(0, 0, 0.0),
        waypoints: vec![waypoint_item(10, 0), waypoint_item(20, 0)],
        local: vec![[10.0, 0.0], [20.0, 0.0]],
    };
    let cfg = SessionConfig::new(control, Until::Arrived, [20.0, 0.0], 1.0);
    let mut s = Session::new(cfg, MissionSource::Ready(plan), None, None);
    let mut now = Duration::ZERO;
    while !input.is_empty() {
        let kind = input.byte();
        let header = MavHeader {
            system_id: u32::from(kind % 3), // 0, 1 (the vehicle) or 2
            component_id: 1,
            sequence: 0,
        };
        if let Step::Message(m) = next_message(&mut input, SESSION_IDS) {
            if kind & 0x80 == 0 {
                let _ = s.on_message(now, &header, &m);
            } else {
                let _ = s.on_operator(now, &m);
            }
        }
        now += Duration::from_millis(u64::from(input.byte()) * 20);
        let operator = s.operator_in_control();
        let out = s.on_tick(now);
        // telemetry requests may go on while the operator has control; nothing else
        let out: Vec<_> = out
            .into_iter()
            .filter(|m| !matches!(m, mavlink::dialects::ardupilotmega::MavMessage::COMMAND_LONG(c)
                if c.command == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
                    || c.command == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_REQUEST_MESSAGE))
            .collect();
        if operator && !s.finished() {
            assert!(
                out.is_empty(),
                "commanded while the operator has control: {out:?}"
            );
        }
        let _ = s.progress(now);
        let _ = s.take_events();
    }
});
