//! Closed-loop tracking on the cluttered harbour distribution ([`rescue_core::harbour`], seeds
//! 0-199, default settings): every scene with flow and LOS guidance, the Otter and CyberShip II,
//! flown to arrival, contact or a generous time limit (60 s plus four times the plan at cruise
//! speed). The flown clearance is checked at every integration step, segments included
//! ([`Simulation::fly`]).
//!
//! Issue 9's bar, wherever the plan reaches the goal: no contact, flown clearance at least
//! `D0 - 0.05 m`, arrival, and a median time ratio (time to goal) / (plan length / cruise
//! speed) of at most 1.5. The test prints every figure against that bar and asserts, both
//! laws:
//! - both vessels: no contact in any run, every run arrives, and every run keeps
//!   `D0 - 0.05 m` (worst: Otter 0.453 m flow, 0.455 m LOS; CyberShip II 0.469 / 0.467 m);
//! - both vessels: median ratio ≤ 1.5 (Otter 1.25 / 1.29; CyberShip II 1.36 / 1.43: the slow
//!   boat, cruise 0.26 m/s, braking 0.031 m/s², turning at most 0.057 rad/s, flies with a
//!   lookahead and a speed limit's curvature that grow with its turn radius, turns on the spot
//!   beyond 0.33 rad, and its bow thruster is allocated for yaw: see `sim.rs`, `guidance.rs`,
//!   `allocation.rs`).
//!
//! Seeds 100-199 hold the flow law's open water to the plan: where the flow's direction leads
//! off the plan (seed 153: the plan goes round a cluster against the flow), following it looped re-plan after re-plan
//! and never arrived (Otter 275 re-plans in 606 s); the flow is followed there only within 45°
//! of the plan's course.

use rescue_core::guidance::GuidanceLaw;
use rescue_core::harbour::{harbour_scene, map_on_threads, HarbourConfig};
use rescue_core::scenario::Scenario;
use rescue_core::sim::{SimConfig, SimInputs, Simulation};
use rescue_core::vessel::VesselParams;

const SCENES: u64 = 200;

/// One run whose plan reached the goal.
struct Run {
    seed: u64,
    arrived: bool,
    collided: bool,
    clearance: f64,
    ratio: f64,
}

/// Flies `sc`; `None` when the plan does not reach the goal.
fn fly(seed: u64, sc: Scenario, vessel: &VesselParams, law: GuidanceLaw) -> Option<Run> {
    let mut cfg = SimConfig::new(sc, vessel.clone()).unwrap();
    cfg.guidance.law = law;
    let mut sim = Simulation::new(cfg).unwrap();
    if !sim.tracked_path().reaches_goal {
        return None;
    }
    let plan_time = sim.tracked_path().length() / sim.schedule().cruise;
    let f = sim
        .fly(60.0 + 4.0 * plan_time, &|_| SimInputs::default())
        .unwrap();
    Some(Run {
        seed,
        arrived: f.last.arrived,
        collided: f.last.collided,
        clearance: f.flown_clearance,
        ratio: f.time / plan_time,
    })
}

/// Figures of one vessel and law over the scenes.
#[derive(Debug)]
struct Summary {
    planned: usize,
    arrived: usize,
    collided: usize,
    below_bar: usize,
    worst: (f64, u64),
    median_ratio: f64,
}

fn sweep(scenes: &[Scenario], vessel: &VesselParams, law: GuidanceLaw, d0: f64) -> Summary {
    let runs: Vec<Run> = map_on_threads(scenes, 2, |i, sc| fly(i as u64, sc.clone(), vessel, law))
        .into_iter()
        .flatten()
        .collect();
    let mut ratios: Vec<f64> = runs.iter().filter(|r| r.arrived).map(|r| r.ratio).collect();
    ratios.sort_by(f64::total_cmp);
    let worst = runs
        .iter()
        .map(|r| (r.clearance, r.seed))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((f64::INFINITY, 0));
    Summary {
        planned: runs.len(),
        arrived: runs.iter().filter(|r| r.arrived).count(),
        collided: runs.iter().filter(|r| r.collided).count(),
        below_bar: runs.iter().filter(|r| r.clearance < d0 - 0.05).count(),
        worst,
        median_ratio: ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN),
    }
}

#[test]
fn harbour_scenes_are_flown_without_contact() {
    let hc = HarbourConfig::default();
    let d0 = hc.planner.d0;
    let scenes: Vec<Scenario> = (0..SCENES).map(|s| harbour_scene(s, &hc)).collect();
    let mut failures = Vec::new();
    for vessel in [VesselParams::otter(), VesselParams::cybership2()] {
        for law in [GuidanceLaw::Flow, GuidanceLaw::Los] {
            let m = sweep(&scenes, &vessel, law, d0);
            let arrival = m.arrived as f64 / m.planned.max(1) as f64;
            eprintln!(
                "{} {law:?}: plan reaches the goal on {} of {SCENES}; arrived {} ({:.0} %), contact {}, below D0 - 0.05 on {}; worst flown clearance {:.3} m (seed {}); median time ratio {:.2}",
                vessel.name, m.planned, m.arrived, 100.0 * arrival, m.collided, m.below_bar,
                m.worst.0, m.worst.1, m.median_ratio
            );
            let mut check = |ok: bool, what: String| {
                if !ok {
                    failures.push(format!("{} {law:?}: {what}", vessel.name));
                }
            };
            check(
                m.planned as u64 >= SCENES * 9 / 10,
                format!("only {} plans reach the goal", m.planned),
            );
            check(m.collided == 0, format!("{} runs touched", m.collided));
            check(
                m.arrived == m.planned,
                format!("{} of {} arrived", m.arrived, m.planned),
            );
            // The bar, D0 - 0.05 on every run, both vessels.
            check(
                m.worst.0 >= d0 - 0.05,
                format!("flown clearance {:.3} m (seed {})", m.worst.0, m.worst.1),
            );
            check(
                m.below_bar == 0,
                format!("{} runs closer than D0 - 0.05", m.below_bar),
            );
            check(
                m.median_ratio <= 1.5,
                format!("median time ratio {:.2}", m.median_ratio),
            );
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
