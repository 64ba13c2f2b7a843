//! The mission protocol server fed arbitrary message sequences from two uploaders, with the
//! clock advanced in between. Checks: nothing panics, home stays in slot 0, the store never
//! exceeds its capacity, and every stored item passed the item check.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use rescue_bridge::sitl::mission::{check_item, MissionConfig, MissionServer};
use rescue_fuzz::{next_message, Input, Step, VEHICLE_IDS};

fuzz_target!(|data: &[u8]| {
    let cfg = MissionConfig {
        capacity: 32,
        ..MissionConfig::default()
    };
    let mut s = MissionServer::new(cfg, 472_610_000, 86_660_000, 406.0);
    let mut input = Input::new(data);
    let mut now = Duration::ZERO;
    while !input.is_empty() {
        let from = if input.byte() & 1 == 0 {
            (255, 190)
        } else {
            (200, 1)
        };
        match next_message(&mut input, VEHICLE_IDS) {
            Step::Message(m) => {
                let _ = s.handle(now, from, &m);
            }
            Step::Raw(r) => {
                let _ = s.handle_unparsed_item(now, from, &r);
            }
            Step::Nothing => {}
        }
        now += Duration::from_millis(u64::from(input.byte()) * 40);
        let _ = s.tick(now);
        let items = s.items();
        assert!(!items.is_empty() && items.len() <= 32);
        assert_eq!(items[0].x, 472_610_000, "home stays in slot 0");
        for it in &items[1..] {
            assert_eq!(check_item(it), Ok(()), "{it:?}");
        }
    }
});
