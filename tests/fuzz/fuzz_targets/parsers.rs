//! The scenario and vessel TOML parsers and the command line's value parsers (coordinates,
//! link addresses, signing keys) on arbitrary text. Checks: nothing panics; what parses is
//! valid (a scenario's start and goal are finite).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rescue_bridge::geo::Geodetic;
use rescue_bridge::link::signing::SigningKey;
use rescue_bridge::link::Address;
use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(s) = Scenario::from_toml_str(text, "fuzz.toml") {
        assert!(s.start.iter().chain(s.goal.iter()).all(|v| v.is_finite()));
    }
    let _ = VesselParams::from_toml_str(text, "fuzz.toml");
    if let Ok(g) = text.parse::<Geodetic>() {
        assert!(g.lat_deg.abs() <= 90.0 && g.lon_deg.abs() <= 180.0, "{g:?}");
    }
    let _ = text.parse::<Address>();
    let _ = SigningKey::from_hex(text, "fuzz");
});
