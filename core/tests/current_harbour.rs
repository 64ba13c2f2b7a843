//! Closed-loop tracking on the cluttered harbour distribution ([`rescue_core::harbour`], seeds
//! 0-99) in a current: the Otter (no side thruster), flow and LOS guidance, in the safe-tracking
//! issue's 0.3 m/s current setting north-west (`SimInputs::cross_current_and_push` without its
//! push), flown to arrival, contact or 60 s plus four times the plan at cruise speed; the flown
//! clearance checked at every integration step, segments included ([`Simulation::fly`]).
//!
//! Asserted, both laws, wherever the plan reaches the goal: every run arrives, none touches, and
//! every run keeps `D0 - 0.05 m` (measured: 100 of 100 arrive, worst 0.924 m). Before plans in
//! a current kept `D0` plus the stop's drift (`Simulation::current_margin`) and the escape from
//! below the floor drove out (`safety::drive_out`): flow 86 / LOS 85 of 100 arrived, 12 / 15
//! touched, 23 / 27 below `D0 - 0.05` — the current set held boats onto walls and through gaps
//! of `2 D0`.

use rescue_core::guidance::GuidanceLaw;
use rescue_core::harbour::{harbour_scene, map_on_threads, HarbourConfig};
use rescue_core::sim::{SimConfig, SimInputs, Simulation};
use rescue_core::vessel::VesselParams;

const SCENES: u64 = 100;

/// `(seed, arrived, collided, flown clearance m)` of one run whose plan reached the goal.
type Run = (u64, bool, bool, f64);

fn fly(seed: u64, law: GuidanceLaw) -> Option<Run> {
    let sc = harbour_scene(seed, &HarbourConfig::default());
    let mut cfg = SimConfig::new(sc, VesselParams::otter()).unwrap();
    cfg.guidance.law = law;
    let mut sim = Simulation::new(cfg).unwrap();
    if !sim.tracked_path().reaches_goal {
        return None;
    }
    let limit = 60.0 + 4.0 * sim.tracked_path().length() / sim.schedule().cruise;
    let current = SimInputs::cross_current_and_push(0.0).current;
    let inputs = move |_| SimInputs {
        current,
        ..SimInputs::default()
    };
    let f = sim.fly(limit, &inputs).unwrap();
    Some((seed, f.last.arrived, f.last.collided, f.flown_clearance))
}

#[test]
fn otter_in_a_cross_current_arrives_without_contact_keeping_d0() {
    let d0 = HarbourConfig::default().planner.d0;
    for law in [GuidanceLaw::Flow, GuidanceLaw::Los] {
        let seeds: Vec<u64> = (0..SCENES).collect();
        let runs: Vec<Run> = map_on_threads(&seeds, 2, |_, &seed| fly(seed, law))
            .into_iter()
            .flatten()
            .collect();
        let arrived = runs.iter().filter(|r| r.1).count();
        let touched: Vec<u64> = runs.iter().filter(|r| r.2).map(|r| r.0).collect();
        let below: Vec<u64> = runs
            .iter()
            .filter(|r| r.3 < d0 - 0.05)
            .map(|r| r.0)
            .collect();
        let worst = runs
            .iter()
            .map(|r| (r.3, r.0))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        eprintln!(
            "{law:?}: {} planned, {arrived} arrived, touched {touched:?}, below D0 - 0.05 {below:?}, worst flown clearance {:.3} m (seed {})",
            runs.len(),
            worst.0,
            worst.1
        );
        assert!(runs.len() >= 95, "{law:?}: only {} plans", runs.len());
        assert_eq!(arrived, runs.len(), "{law:?}: not every run arrived");
        assert!(touched.is_empty(), "{law:?}: contact on seeds {touched:?}");
        assert!(below.is_empty(), "{law:?}: below D0 - 0.05 on {below:?}");
    }
}
