//! Coordinates that start with a minus sign after a flag (`--home -35.36,149.16`, ArduPilot's own
//! default home; `--start -1,-2,0`) are values, not unknown flags, in every command that takes
//! one.

mod common;
use common::{refused, rescue, scenario};

#[test]
fn sitl_takes_a_southern_home_after_a_space() {
    let out = rescue()
        .args([
            "sitl",
            "--listen",
            "udpin:127.0.0.1:0",
            "--home",
            "-35.363261,149.165230",
            "--duration",
            "0.3",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("-35.36"), "{stdout}");
    // a western longitude and a negative altitude too
    let out = rescue()
        .args([
            "sitl",
            "--listen",
            "udpin:127.0.0.1:0",
            "--home",
            "-12.5,-77.0,-3",
            "--duration",
            "0.3",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // still a clear error for a bad value
    refused(
        rescue().args(["sitl", "--home", "-95,10", "--duration", "0.3"]),
        &["--home"],
        None,
    );
}

#[test]
fn bridge_and_plan_take_negative_values_after_a_space() {
    let tmp = tempfile::tempdir().unwrap();
    // bridge: parsing succeeds and planning runs; the vehicle address is refused afterwards
    // (bad input, exit 2), which shows --home itself was understood
    let stderr = refused(
        rescue()
            .arg("bridge")
            .arg(scenario("paper-table2.toml"))
            .args([
                "--home",
                "-35.363261,149.165230",
                "--vehicle",
                "serial:/dev/x",
            ]),
        &["--vehicle"],
        None,
    );
    assert!(!stderr.contains("unexpected argument"), "{stderr}");
    let out = rescue()
        .arg("plan")
        .arg(scenario("paper-table2.toml"))
        .args(["--start", "-2,-3,0", "--out"])
        .arg(tmp.path().join("p"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() != Some(2), "{stderr}");
    let path = std::fs::read_to_string(tmp.path().join("p/path.json")).unwrap();
    assert!(path.contains("\"start\""), "{path}");
    assert!(path.contains("-2.0") || path.contains("-2,"), "{path}");
}
