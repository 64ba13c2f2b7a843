//! `rescue simulate` on the moving-harbour scenarios: the boat reaches the person or the goal
//! without contact, and the files carry the person's and the traffic's motion.

mod common;
use common::{run_ok, summary};

#[test]
fn moving_scenarios_are_flown_and_written() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, vessels, person) in [
        ("moving-head-on.toml", 1, false),
        ("moving-crossing-starboard.toml", 1, false),
        ("moving-overtaking.toml", 1, false),
        ("moving-harbour-mouth.toml", 2, true),
    ] {
        let out = tmp.path().join(name);
        run_ok("simulate", name, &out);
        let s = summary(&out);
        assert_eq!(s["reached"], true, "{name}");
        assert_eq!(s["vessel_contact"], false, "{name}");
        assert_eq!(s["collided"], false, "{name}");
        assert!(
            s["min_vessel_distance"].as_f64().unwrap() >= 0.5,
            "{name}: {s}"
        );
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 11 + 2 * vessels, "{name}: {header:?}");
        assert_eq!(header[9], "target_x");
        assert_eq!(header[11], "vessel_0_x");
        // The traffic moves, and the person drifts (when there is one).
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        let (first, last) = (&rows[0], &rows[rows.len() - 1]);
        assert_ne!(first[11..13], last[11..13], "{name}: vessel 0 did not move");
        if person {
            assert_ne!(
                first[9..11],
                last[9..11],
                "{name}: the person did not drift"
            );
        } else {
            assert_eq!(first[9], "", "{name}");
        }
        // The controller's decision of every slot flown: T_d, continuous and fitted thrusts.
        let thrust = std::fs::read_to_string(out.join("thrust.csv")).unwrap();
        let mut tl = thrust.lines();
        let th: Vec<&str> = tl.next().unwrap().split(',').collect();
        assert_eq!(th[..4], ["t", "Td_X", "Td_Y", "Td_N"], "{name}");
        assert!(th[4].starts_with("tau_cont_"), "{name}: {th:?}");
        let slots: Vec<Vec<f64>> = tl
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        let end = s["time_s"].as_f64().unwrap();
        assert!(
            (slots.len() as f64 - end / 0.2).abs() <= 1.0,
            "{name}: {} slots in {end} s",
            slots.len()
        );
        assert!(slots.iter().all(|r| r.len() == th.len()), "{name}");
        assert!(
            slots.iter().any(|r| r[th.len() - 1] != 0.0),
            "{name}: no thrust fitted"
        );
        let html = std::fs::read_to_string(out.join("trajectory.html")).unwrap();
        assert!(html.contains("type=\"range\""), "{name}: no time slider");
        // One file, no network: nothing is fetched (the SVG namespace is a name, not a fetch).
        let fetched = html
            .replace("http://www.w3.org/2000/svg", "")
            .contains("http");
        assert!(!fetched, "{name}: the page refers to the network");
        let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
        assert!(
            svg.contains("0 s") && svg.contains("10 s"),
            "{name}: no time marks"
        );
    }
}
