//! `rescue plan` as a user runs it: exit codes, outputs, nothing written on bad input.

mod common;
use common::{refused, rescue, run_ok, scenario};

#[test]
fn paper_scene_is_reached_and_files_are_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plan");
    run_ok("plan", "paper-table2.toml", &out);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(json["reached"], true);
    assert!(json["stall"].is_null());
    let points = json["points"].as_array().unwrap();
    assert_eq!(json["steps"].as_u64().unwrap() as usize + 1, points.len());
    assert!(json["min_clearance"].as_f64().unwrap() >= 0.25);
    for key in ["length", "smoothness", "mean_clearance", "planning_time_s"] {
        assert!(json[key].as_f64().is_some(), "{key}");
    }
    let csv = std::fs::read_to_string(out.join("path.csv")).unwrap();
    assert!(csv.starts_with("x,y,z,clearance\n"));
    assert_eq!(csv.lines().count(), points.len() + 1);
    let svg = std::fs::read_to_string(out.join("path.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("</svg>"));
}

#[test]
fn three_d_mode_adds_a_side_view() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("p3");
    let o = rescue()
        .args(["plan", "--mode", "3d", "--field", "ifds", "--out"])
        .arg(&out)
        .arg(scenario("paper-start-36-m2.toml"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let svg = std::fs::read_to_string(out.join("path.svg")).unwrap();
    assert!(svg.contains("side view"));
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--start".into(), "20,20,0".into()],
            "inside obstacle 0",
        ),
        (vec!["--goal".into(), "0,0,0".into()], "equals start"),
        (vec!["--start".into(), "1,2".into()], "X,Y,Z"),
        (vec!["--mode".into(), "air".into()], "mode"),
    ];
    for (i, (extra, needle)) in cases.into_iter().enumerate() {
        let out = tmp.path().join(format!("bad{i}"));
        refused(
            rescue()
                .arg("plan")
                .arg(scenario("paper-table2.toml"))
                .args(&extra)
                .arg("--out")
                .arg(&out),
            &[needle],
            Some(&out),
        );
    }
    // A malformed file: the message names the file and what is wrong in it (the key, the line).
    let bad = tmp.path().join("bad.toml");
    let out = tmp.path().join("never");
    for (text, needles) in [
        (
            "start = [0.0, 0.0, 0.0]\ngoal = [1.0, 1.0, 0.0]\n[planner]\nspeed = -1.0\n",
            ["bad.toml", "planner.speed"],
        ),
        (
            "start = [0.0, 0.0, 0.0]\ngoal = [1.0, 1.0, 0.0]\nspeeed = 1\n",
            ["line 3", "speeed"],
        ),
    ] {
        std::fs::write(&bad, text).unwrap();
        refused(
            rescue().arg("plan").arg(&bad).arg("--out").arg(&out),
            &needles,
            Some(&out),
        );
    }
}

#[test]
fn an_unreachable_goal_exits_1_with_the_stall() {
    let tmp = tempfile::tempdir().unwrap();
    let mut text = String::from(
        "start = [0.0, 0.0, 0.0]\ngoal = [20.0, 20.0, 0.0]\n[planner]\nmax_steps = 30000\n",
    );
    for k in 0..24 {
        let a = k as f64 * std::f64::consts::PI / 12.0;
        text += &format!(
            "[[obstacles]]\ncenter = [{}, {}, 0.0]\naxes = [1.2, 1.2, 1.2]\nexponents = [1.0, 1.0, 1.0]\n",
            20.0 + 6.0 * a.cos(),
            20.0 + 6.0 * a.sin()
        );
    }
    let file = tmp.path().join("ring.toml");
    std::fs::write(&file, text).unwrap();
    let out = tmp.path().join("ring");
    let o = rescue()
        .arg("plan")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(json["reached"], false);
    assert!(json["stall"]["reason"].as_str().unwrap().len() > 3);
    assert_eq!(json["stall"]["at"].as_array().unwrap().len(), 3);
    // The ring encloses the goal: all 24 spheres are named, by index.
    let enclosing: Vec<u64> = json["stall"]["enclosing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_u64().unwrap())
        .collect();
    assert_eq!(enclosing, (0..24).collect::<Vec<u64>>());
}
