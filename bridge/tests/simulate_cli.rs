//! `rescue simulate` as a user runs it: the paper's scene with the Otter from all four starts,
//! the files, the exit codes.

mod common;
use common::{refused, rescue, run_ok, scenario, summary};

#[test]
fn paper_scene_reached_from_all_four_starts_without_touching() {
    let tmp = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for name in [
        "paper-table2.toml",
        "paper-start-12-0.toml",
        "paper-start-0-10.toml",
        "paper-start-36-m2.toml",
    ] {
        let out = tmp.path().join(name);
        run_ok("simulate", name, &out);
        let s = summary(&out);
        assert_eq!(s["reached"], true, "{name}");
        assert_eq!(s["collided"], false, "{name}");
        assert!(s["min_clearance"].as_f64().unwrap() >= 0.0, "{name}: {s}");
        assert!(s["time_s"].as_f64().unwrap() < 120.0, "{name}: {s}");
        assert!(s["switches"].as_u64().unwrap() > 0);
        // The flown law's running impulse error stays within half a quantum (F̂ΔT/(2N)) for
        // every thruster whose ideal thrust stayed on the grid's range (unsaturated).
        let law: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("switching-law.json")).unwrap())
                .unwrap();
        let thrust = std::fs::read_to_string(out.join("thrust.csv")).unwrap();
        let rows: Vec<Vec<f64>> = thrust
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        for (i, t) in law["thrusters"].as_array().unwrap().iter().enumerate() {
            let f = t["full_scale_n"].as_f64().unwrap();
            let n = t["levels"].as_f64().unwrap();
            let q = f / n;
            let lo = t["min_level"].as_f64().unwrap() * q;
            let hi = t["max_level"].as_f64().unwrap() * q;
            let on_grid = rows
                .iter()
                .all(|r| r[4 + i] >= lo - 1e-9 && r[4 + i] <= hi + 1e-9);
            if on_grid {
                let half = q * t["slot_s"].as_f64().unwrap() / 2.0;
                assert!(t["max_running_error_ns"].as_f64().unwrap() <= half * (1.0 + 1e-9));
                checked += 1;
            }
        }
        // The safety band is 0.99 D0: the start (0, 10) lies on an obstacle's surface, inside
        // it, and the layer holds the boat a few times on the way out; elsewhere it never acts.
        let most = if name == "paper-start-0-10.toml" {
            10
        } else {
            0
        };
        assert!(
            s["safety_interventions"].as_u64().unwrap() <= most,
            "{name}: {s}"
        );
        // The track ends within the goal tolerance of (40, 40).
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let last: Vec<f64> = csv
            .lines()
            .last()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            (last[1] - 40.0).hypot(last[2] - 40.0) <= 0.5 + 1e-9,
            "{name}: {last:?}"
        );
    }
    // Turning on the spot saturates the thrusters of some runs, not of all.
    assert!(checked >= 1, "every thruster of every run saturated");
}

#[test]
fn time_limit_gives_exit_1_with_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("short");
    let o = rescue()
        .arg("simulate")
        .arg(scenario("paper-table2.toml"))
        .args(["--control", "los", "--time-limit", "5", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let s = summary(&out);
    assert_eq!(s["reached"], false);
    assert!((s["time_s"].as_f64().unwrap() - 5.0).abs() < 1e-9);
    assert_eq!(s["control"], "los");
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("bad");
    for (args, needles) in [
        (vec!["--control", "sideways"], ["--control", "sideways"]),
        (vec!["--dt=-1"], ["--dt", "-1"]),
        (vec!["--slot", "0.05"], ["slot 0.05", "dt 0.02"]),
        (
            vec!["--vessel", "/nonexistent/boat.toml"],
            ["/nonexistent/boat.toml", "No such file"],
        ),
    ] {
        refused(
            rescue()
                .arg("simulate")
                .arg(scenario("paper-table2.toml"))
                .args(&args)
                .arg("--out")
                .arg(&out),
            &needles,
            Some(&out),
        );
    }
}
