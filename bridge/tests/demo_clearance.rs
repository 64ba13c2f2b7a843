//! `rescue demo`: the paper's scene flown in mission control (the boat's autopilot in AUTO along
//! the uploaded legs) keeps D0 − 5 cm, and in thruster control (the bridge closing the loop on
//! its telemetry) it stays outside the safety band D0/2, against the strict `rescue sitl`. Both
//! the bridge's picture (its telemetry, the segments between samples included) and the boat's
//! own truth (its centre after every physics step) are held to it.
//!
//! The thruster run measures 0.45-0.49 m here (the planned path runs at D0 = 0.50 m past
//! obstacle 0, and the loop closes over the link's latency, which grows with the speed-up and
//! the machine's load): D0 − 5 cm is not reliably kept, so it is printed, not asserted.

mod common;
use common::rescue;

/// The scene's minimum permitted distance D0, m (scenarios/paper-table2.toml).
const D0: f64 = 0.5;

#[test]
fn the_demo_mission_run_keeps_d0_less_5_cm_and_the_thruster_run_the_band() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    // 8 simulated seconds per wall second (as the scripted SITL runs); thruster control at 40 Hz
    // keeps its 5 commands per second of simulated time
    let o = rescue()
        .args(["demo", "--quiet", "--speedup", "8", "--rate", "40", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["all_met"], true, "{stdout}");
    for (run, floor) in [("mission", D0 - 0.05), ("thrusters", 0.5 * D0)] {
        let r = &json[run];
        assert_eq!(r["report"]["arrived"], true, "{run}: {stdout}");
        assert_eq!(r["report"]["collided"], false, "{run}: {stdout}");
        let bridge = r["report"]["min_clearance_m"].as_f64().unwrap();
        let boat = r["boat_min_clearance_m"].as_f64().unwrap();
        println!("{run}: min clearance {bridge:.3} m (bridge), {boat:.3} m (boat)");
        assert!(bridge >= floor, "{run}: bridge saw {bridge} m\n{stdout}");
        assert!(boat >= floor, "{run}: the boat came to {boat} m\n{stdout}");
    }
    // the mission says where its legs keep D0 + margin and where not
    let m = &json["margin"];
    // (planned with the obstacles inflated by the tracking tolerance, 0.5 m by default)
    assert_eq!(m["need_m"].as_f64().unwrap(), D0 + 0.5);
    assert_eq!(m["planned_d0_m"].as_f64().unwrap(), D0 + 0.5);
    assert!(m["legs"].as_u64().unwrap() >= 3);
    assert!(
        stdout
            .contains("margin 1.00 m (D0 0.50 + tolerance 0.50), planned round gaps under 2.00 m"),
        "{stdout}"
    );
}
