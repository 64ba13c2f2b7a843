//! The simulated boat's `handle` / `handle_unparsed` fed arbitrary message sequences from a
//! ground station and from strangers, with the clock and the physics stepped in between.
//! Checks: nothing panics, the state stays finite, every COMMAND_LONG/INT addressed to the boat
//! gets exactly one COMMAND_ACK, every AIS_VESSEL of the moving harbour (a vessel and a person
//! drifting, from the first arming) reads back with a position.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use rescue_bridge::geo::Geodetic;
use rescue_bridge::link::Message;
use rescue_bridge::ais::AisReport;
use rescue_bridge::sitl::harbour::Harbour;
use rescue_bridge::sitl::plant::VesselState;
use rescue_bridge::sitl::vehicle::{Superquadrics, Vehicle, VehicleConfig};
use rescue_core::obstacle::Superquadric;
use rescue_core::scenario::Scenario;
use rescue_fuzz::{next_message, Input, Step, VEHICLE_IDS};

fuzz_target!(|data: &[u8]| {
    let Ok(home) = Geodetic::new(47.261, 8.666, 406.0) else {
        return;
    };
    let Ok(mut v) = Vehicle::new(VehicleConfig::new(home), VesselState::default()) else {
        return;
    };
    v.set_obstacles(Box::new(Superquadrics(vec![Superquadric::sphere(
        [15.0, 5.0, 0.0].into(),
        4.0,
    )])));
    // a ferry crossing the boat's way and a person drifting
    const HARBOUR: &str = "start = [0.0, 0.0, 0.0]\n[current]\nvelocity = [0.0, 0.4]\n\
        [target]\nposition = [30.0, 0.0]\n[[traffic]]\nshape = \"ferry\"\n\
        center = [20.0, 10.0, 0.0]\naxes = [3.0, 3.0, 2.0]\nexponents = [1.0, 1.0, 1.0]\n\
        velocity = [0.0, -1.0]\n";
    if let Ok(Some(h)) = Scenario::from_toml_str(HARBOUR, "harbour")
        .map_err(|e| e.to_string())
        .and_then(|s| Harbour::from_scenario(&s).map_err(|e| e.to_string()))
    {
        v.set_harbour(h);
    }
    let mut input = Input::new(data);
    let mut wall = Duration::ZERO;
    while !input.is_empty() {
        let from = match input.byte() % 4 {
            0 => (77, 1),
            _ => (255, 190),
        };
        match next_message(&mut input, VEHICLE_IDS) {
            Step::Message(m) => {
                let out = v.handle(wall, from, &m);
                let for_us = |s: u8, c: u8| (s == 0 || s == 1) && (c == 0 || c == 1);
                let asked = match &m {
                    Message::COMMAND_LONG(c) => for_us(c.target_system, c.target_component),
                    Message::COMMAND_INT(c) => for_us(c.target_system, c.target_component),
                    _ => false,
                };
                let acks = out
                    .iter()
                    .filter(|o| matches!(o, Message::COMMAND_ACK(_)))
                    .count();
                assert_eq!(
                    acks,
                    usize::from(asked),
                    "one COMMAND_ACK per command: {m:?}"
                );
            }
            Step::Raw(r) => {
                let _ = v.handle_unparsed(wall, from, &r);
            }
            Step::Nothing => {}
        }
        // time: up to 0.7 s of wall time, up to 0.03 s simulated (three physics steps)
        let b = input.byte();
        wall += Duration::from_millis(u64::from(b % 8) * 100);
        for m in v.step(wall, f64::from(b / 64) * 0.01) {
            if let Message::AIS_VESSEL(a) = &m {
                assert!(AisReport::from_message(a).is_ok(), "{a:?}");
            }
        }
        let _ = v.due_telemetry(wall);
        let s = v.state();
        assert!(
            s.eta.iter().chain(s.nu.iter()).all(|x| x.is_finite()),
            "state {s:?}"
        );
    }
});
