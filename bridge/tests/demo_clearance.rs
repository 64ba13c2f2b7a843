//! `rescue demo` keeps D0 − 5 cm in both runs: the paper's scene flown in mission control (the
//! boat's autopilot in AUTO along the uploaded legs) and in thruster control (the bridge closing
//! the loop), against the strict `rescue sitl`. Both the bridge's picture (its telemetry, the
//! segments between samples included) and the boat's own truth (its centre after every physics
//! step) are held to it.

mod common;
use common::rescue;

/// The scene's minimum permitted distance D0, m (scenarios/paper-table2.toml).
const D0: f64 = 0.5;

#[test]
fn both_demo_runs_keep_d0_less_5_cm() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    // 10 simulated seconds per wall second; thruster control at 50 Hz keeps its 5 commands per
    // 0.2 s of simulated time
    let o = rescue()
        .args([
            "demo",
            "--quiet",
            "--speedup",
            "10",
            "--rate",
            "50",
            "--out",
        ])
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
    for run in ["mission", "thrusters"] {
        let r = &json[run];
        assert_eq!(r["report"]["arrived"], true, "{run}: {stdout}");
        assert_eq!(r["report"]["collided"], false, "{run}: {stdout}");
        let bridge = r["report"]["min_clearance_m"].as_f64().unwrap();
        let boat = r["boat_min_clearance_m"].as_f64().unwrap();
        println!("{run}: min clearance {bridge:.3} m (bridge), {boat:.3} m (boat)");
        assert!(
            bridge >= D0 - 0.05,
            "{run}: bridge saw {bridge} m\n{stdout}"
        );
        assert!(
            boat >= D0 - 0.05,
            "{run}: the boat came to {boat} m\n{stdout}"
        );
    }
    // the mission says where its legs keep D0 + margin and where not
    let m = &json["margin"];
    assert_eq!(m["need_m"].as_f64().unwrap(), D0 + 1.5);
    assert!(m["legs"].as_u64().unwrap() >= 3);
    assert!(
        stdout.contains("margin 2.00 m (D0 0.50 + tolerance 1.50)"),
        "{stdout}"
    );
}
