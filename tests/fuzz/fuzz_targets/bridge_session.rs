//! One bridge session (mission or thruster control, home given; half the runs a moving
//! scenario: AIS from both links, targets for the bridge's component, GUIDED or the moving
//! pilot's thruster commands) fed arbitrary vehicle messages, operator messages through the
//! ground-station link and clock ticks. Checks: nothing panics, and while
//! the operator has control the session sends the vehicle nothing.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use mavlink::MavHeader;
use rescue_bridge::gcs::mission::{home_item, waypoint_item};
use rescue_bridge::gcs::moving::{MovingSession, PictureConfig};
use rescue_bridge::gcs::session::{
    Control, MissionPlan, MissionSource, Session, SessionConfig, Until,
};
use rescue_bridge::gcs::track::{ResponseMap, TrackController};
use rescue_bridge::geo::Geodetic;
use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;
use rescue_fuzz::{next_message, Input, Step, SESSION_IDS};

/// A ferry crossing and a person drifting (the moving runs).
const HARBOUR: &str = "start = [0.0, 0.0, 0.0]\n[current]\nvelocity = [0.0, 0.4]\n\
    [target]\nposition = [30.0, 0.0]\n[[traffic]]\nshape = \"ferry\"\n\
    center = [20.0, 10.0, 0.0]\naxes = [3.0, 3.0, 2.0]\nexponents = [1.0, 1.0, 1.0]\n\
    velocity = [0.0, -1.0]\n";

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
    let mut cfg = SessionConfig::new(control, Until::Arrived, [20.0, 0.0], 1.0);
    let moving = input.byte() & 1 == 1;
    if moving {
        cfg.datum = Geodetic::new(47.261, 8.666, 406.0).ok();
    }
    let mut s = Session::new(cfg, MissionSource::Ready(plan), None, None);
    if moving {
        let Ok(sc) = Scenario::from_toml_str(HARBOUR, "harbour") else {
            return;
        };
        let track = match control {
            Control::Thrusters => {
                TrackController::new(&sc, ResponseMap::generic(), &VesselParams::otter()).ok()
            }
            Control::Mission => None,
        };
        let Ok(m) = MovingSession::new(&sc, PictureConfig::default(), track) else {
            return;
        };
        s.set_moving(m);
    }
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
        // telemetry and parameter reads may go on while the operator has control (they change
        // nothing on the vehicle); nothing else
        let out: Vec<_> =
            out.into_iter()
                .filter(|m| match m {
                    mavlink::dialects::ardupilotmega::MavMessage::COMMAND_LONG(c) => !(c.command
                        == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
                        || c.command
                            == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_REQUEST_MESSAGE),
                    mavlink::dialects::ardupilotmega::MavMessage::PARAM_REQUEST_READ(_) => false,
                    _ => true,
                })
                .collect();
        if operator && !s.finished() {
            assert!(
                out.is_empty(),
                "commanded while the operator has control: {out:?}"
            );
        }
        let _ = s.progress(now);
        let _ = s.take_events();
        let _ = s.take_gcs_replies();
    }
});
