//! The moving harbour, closed loop: the shipped scenarios, a property test over random crossing
//! traffic on the cluttered harbour scenes against a frozen-traffic baseline, and interception
//! against chase.

use rescue_core::moving_run::{Aim, MovingRun, MovingRunConfig, MovingStatus};
use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;

fn fly(sc: Scenario, aim: Aim, frozen: bool) -> MovingStatus {
    let mut cfg = MovingRunConfig::new(sc, VesselParams::otter()).unwrap();
    cfg.aim = aim;
    cfg.frozen = frozen;
    let mut run = MovingRun::new(cfg).unwrap();
    run.run(None).unwrap().clone()
}

const SHIPPED: [(&str, &str); 4] = [
    (
        "head-on",
        include_str!("../../scenarios/moving-head-on.toml"),
    ),
    (
        "crossing from starboard",
        include_str!("../../scenarios/moving-crossing-starboard.toml"),
    ),
    (
        "overtaking",
        include_str!("../../scenarios/moving-overtaking.toml"),
    ),
    (
        "harbour mouth",
        include_str!("../../scenarios/moving-harbour-mouth.toml"),
    ),
];

#[test]
fn shipped_scenarios_reach_the_person_keeping_d0() {
    for (name, text) in SHIPPED {
        let sc = Scenario::from_toml_str(text, name).unwrap();
        let d0 = sc.planner.d0;
        let s = fly(sc, Aim::Intercept, false);
        eprintln!(
            "{name}: arrived {} at {:.1} s, least vessel distance {:.2} m, static clearance {:.3} m, interventions {}, blocked {}, backbones {}",
            s.arrived, s.time, s.vessel_clearance, s.static_clearance, s.sim.safety_interventions, s.blocked, s.backbones
        );
        assert!(
            s.arrived && !s.collided && !s.vessel_contact,
            "{name}: {s:?}"
        );
        assert!(s.vessel_clearance >= d0, "{name}: {}", s.vessel_clearance);
        assert!(
            s.static_clearance >= d0 - 0.05,
            "{name}: {}",
            s.static_clearance
        );
    }
}

#[test]
fn interception_beats_chase_on_a_drifting_person() {
    // Open water: the person 40 m north, 15 m west, drifting east at 0.5 m/s (current 0.4 m/s
    // plus 0.1 m/s leeway) across the boat's bow; and the harbour mouth scenario.
    let open = "start = [0.0, 0.0, 0.0]\n[current]\nvelocity = [0.0, 0.4]\n[target]\nposition = [40.0, -15.0]\nleeway = [0.0, 0.1]\n";
    let cases = [("open water", open), SHIPPED[3]];
    for (name, text) in cases {
        let sc = Scenario::from_toml_str(text, name).unwrap();
        let a = fly(sc.clone(), Aim::Intercept, false);
        let b = fly(sc, Aim::Chase, false);
        eprintln!(
            "{name}: intercept {:.1} s (arrived {}), chase {:.1} s (arrived {}), ratio {:.3}",
            a.time,
            a.arrived,
            b.time,
            b.arrived,
            a.time / b.time
        );
        assert!(a.arrived && b.arrived, "{name}: {a:?}\n{b:?}");
        assert!(!a.vessel_contact && !a.collided && !b.vessel_contact && !b.collided);
        assert!(
            a.time < b.time,
            "{name}: intercept {} vs chase {}",
            a.time,
            b.time
        );
    }
}

/// One arm's figures over the seeds.
#[derive(Default)]
struct Arm {
    runs: usize,
    arrived: usize,
    vessel_contacts: usize,
    static_contacts: usize,
    below_d0: usize,
    worst_vessel: (f64, u64),
    worst_static: (f64, u64),
    times: Vec<f64>,
    slowest: (f64, u64),
}

impl Arm {
    fn add(&mut self, seed: u64, s: &MovingStatus, d0: f64) {
        self.runs += 1;
        self.arrived += usize::from(s.arrived);
        self.vessel_contacts += usize::from(s.vessel_contact);
        self.static_contacts += usize::from(s.collided && !s.vessel_contact);
        self.below_d0 += usize::from(s.vessel_clearance < d0);
        if self.runs == 1 || s.vessel_clearance < self.worst_vessel.0 {
            self.worst_vessel = (s.vessel_clearance, seed);
        }
        if self.runs == 1 || s.static_clearance < self.worst_static.0 {
            self.worst_static = (s.static_clearance, seed);
        }
        if s.arrived {
            self.times.push(s.time);
            if s.time > self.slowest.0 {
                self.slowest = (s.time, seed);
            }
        }
    }

    fn median_time(&self) -> f64 {
        let mut t = self.times.clone();
        t.sort_by(f64::total_cmp);
        t.get(t.len() / 2).copied().unwrap_or(f64::NAN)
    }
}

#[test]
fn random_crossing_traffic_on_harbour_scenes() {
    use rescue_core::harbour::{harbour_scene, HarbourConfig};
    use rescue_core::moving_run::crossing_traffic;
    let seeds: u64 = std::env::var("MOVING_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let hc = HarbourConfig::default();
    let (mut ours, mut frozen) = (Arm::default(), Arm::default());
    let (mut both_arrived, mut faster, mut skipped) = (Vec::new(), 0, 0);
    let mut seed = 0;
    let mut failures = Vec::new();
    let mut static_worst = (f64::INFINITY, 0);
    while ours.runs < seeds as usize {
        let mut sc = harbour_scene(seed, &hc);
        // Only scenes the static planner completes (the planner issue's business otherwise).
        let field = rescue_core::flow::FlowField::from_scenario(&sc).unwrap();
        if !rescue_core::planner::plan(&field, sc.start_vec()).reached {
            skipped += 1;
            seed += 1;
            continue;
        }
        // The static closed loop on the scene without traffic: the safety to match (with the
        // tracking law the moving run gets: its path is made outside, so neither the static
        // loop's dead-end cut nor its kink cusps apply to it).
        let fixed = {
            use rescue_core::sim::{SimConfig, SimInputs, Simulation};
            let mut cfg = SimConfig::new(sc.clone(), VesselParams::otter()).unwrap();
            cfg.guidance.cut_detours = false;
            cfg.guidance.kink_cusps = false;
            let mut sim = Simulation::new(cfg).unwrap();
            let mut least = f64::INFINITY;
            while sim.time() < sim.config().time_limit {
                let o = sim.step(0.2, &SimInputs::default()).unwrap();
                least = least.min(o.clearance);
                if o.arrived || o.collided {
                    break;
                }
            }
            least
        };
        if fixed < static_worst.0 {
            static_worst = (fixed, seed);
        }
        sc.traffic = crossing_traffic(&sc, seed);
        let d0 = sc.planner.d0;
        let a = fly(sc.clone(), Aim::Intercept, false);
        let b = fly(sc, Aim::Intercept, true);
        ours.add(seed, &a, d0);
        frozen.add(seed, &b, d0);
        if a.vessel_contact || a.collided || a.vessel_clearance < d0 || !a.arrived {
            failures.push(format!(
                "seed {seed}: arrived {} at {:.1} s, vessel contact {}, collided {}, least vessel distance {:.2} m, static {:.3} m",
                a.arrived, a.time, a.vessel_contact, a.collided, a.vessel_clearance, a.static_clearance
            ));
        }
        if a.arrived && b.arrived {
            both_arrived.push(a.time / b.time);
            faster += usize::from(a.time <= b.time);
        }
        seed += 1;
    }
    for (name, arm) in [
        ("predicted traffic", &ours),
        ("frozen at each re-plan", &frozen),
    ] {
        eprintln!(
            "{name}: {} runs, arrived {}, vessel contacts {}, static contacts {}, below D0 of a vessel {}, worst vessel distance {:.2} m (seed {}), worst static clearance {:.3} m (seed {}), median arrival {:.1} s, slowest {:.1} s (seed {})",
            arm.runs, arm.arrived, arm.vessel_contacts, arm.static_contacts, arm.below_d0,
            arm.worst_vessel.0, arm.worst_vessel.1, arm.worst_static.0, arm.worst_static.1, arm.median_time(),
            arm.slowest.0, arm.slowest.1
        );
    }
    both_arrived.sort_by(f64::total_cmp);
    eprintln!(
        "arrival time ratio ours/frozen where both arrived ({}): median {:.3}, ours not slower in {faster}; {skipped} scenes skipped (no static path)",
        both_arrived.len(),
        both_arrived.get(both_arrived.len() / 2).copied().unwrap_or(f64::NAN)
    );
    eprintln!(
        "the static closed loop on the same scenes without traffic: worst static clearance {:.3} m (seed {})",
        static_worst.0, static_worst.1
    );
    for f in &failures {
        eprintln!("  {f}");
    }
    assert_eq!(
        ours.vessel_contacts + ours.static_contacts,
        0,
        "{failures:#?}"
    );
    assert_eq!(ours.below_d0, 0, "{failures:#?}");
    // Arrival is not the property (a few scenes strand the tracking at a cusp of the static
    // backbone, see the README): at least 95 %.
    assert!(ours.arrived * 100 >= 95 * ours.runs, "{failures:#?}");
    // As safe among the static obstacles as the static closed loop is on the same scenes (to
    // within 1 cm: with the safety band at 0.99 D0 both come to about 0.42-0.43 m).
    assert!(
        ours.worst_static.0 >= (0.5 - 0.05_f64).min(static_worst.0) - 0.01,
        "static clearance {:?} vs the static loop's {static_worst:?}",
        ours.worst_static
    );
}

#[test]
fn paper_scene_with_three_crossing_vessels() {
    let mut sc =
        Scenario::from_toml_str(include_str!("../../scenarios/paper-table2.toml"), "paper")
            .unwrap();
    sc.traffic = rescue_core::traffic::TrafficSpec::paper_crossing();
    let d0 = sc.planner.d0;
    let s = fly(sc, Aim::Intercept, false);
    eprintln!(
        "paper scene, 3 vessels: arrived {} at {:.1} s, least vessel distance {:.2} m, static clearance {:.3} m, interventions {}",
        s.arrived, s.time, s.vessel_clearance, s.static_clearance, s.sim.safety_interventions
    );
    assert!(s.arrived && !s.collided && !s.vessel_contact, "{s:?}");
    assert!(
        s.vessel_clearance >= d0 && s.static_clearance >= d0 - 0.05,
        "{s:?}"
    );
}
