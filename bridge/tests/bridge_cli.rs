//! `rescue bridge` and `rescue demo` as a user runs them: exit codes, messages, files.

mod common;
use common::{refused, rescue};

fn scene() -> String {
    format!(
        "{}/../scenarios/paper-table2.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn bad_input_exits_2_naming_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let summary = tmp.path().join("s.json");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["no/such/scene.toml".into()], "no/such/scene.toml"),
        (
            vec![scene(), "--vehicle".into(), "serial:/dev/x".into()],
            "--vehicle",
        ),
        (
            vec![scene(), "--gcs".into(), "udpout:nowhere".into()],
            "--gcs",
        ),
        (vec![scene(), "--rate".into(), "5".into()], "--rate"),
        (vec![scene(), "--timeout".into(), "0".into()], "--timeout"),
    ];
    for (args, needle) in cases {
        refused(
            rescue()
                .arg("bridge")
                .args(&args)
                .arg("--summary")
                .arg(&summary),
            &[needle],
            Some(&summary),
        );
    }
    refused(
        rescue().args(["bridge", "--home", "91,0"]).arg(scene()),
        &["latitude"],
        None,
    );
}

#[test]
fn unmet_until_exits_1_with_a_summary() {
    // nobody listens there: no heartbeat, the run times out
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sock.local_addr().unwrap().port();
    drop(sock);
    let tmp = tempfile::tempdir().unwrap();
    let summary = tmp.path().join("s.json");
    let out = rescue()
        .args([
            "bridge",
            &scene(),
            "--vehicle",
            &format!("udpout:127.0.0.1:{port}"),
        ])
        .args([
            "--until",
            "uploaded",
            "--timeout",
            "1.5",
            "--quiet",
            "--summary",
        ])
        .arg(&summary)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("NOT MET") && stdout.contains("timed out"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["report"]["until_met"], false);
    assert!(json["waypoints"].as_array().unwrap().len() >= 2);
}

#[test]
fn demo_rejects_bad_options_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("demo");
    refused(
        rescue()
            .args(["demo", "--speedup", "0", "--out"])
            .arg(&out_dir),
        &["--speedup"],
        Some(&out_dir),
    );
}
