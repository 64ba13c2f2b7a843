//! Closed-loop tracking sweeps, for tuning and for the figures of the safety note: the paper
//! scene's four starts, or cluttered harbour scenes ([`rescue_core::harbour`]). Per run: arrival,
//! time, the ratio time / (plan length / cruise speed), the flown clearance (every integration
//! step, segments included, by the 1-Lipschitz bound), safety interventions and re-plans.
//!
//! ```text
//! cargo run --release -p rescue-core --example track_loop -- paper [flow|los|both] [otter|cybership2]
//! cargo run --release -p rescue-core --example track_loop -- harbour FIRST COUNT [flow|los|both] [otter|cybership2] [-v]
//! ```
//!
//! `CURRENT=1`: in the paper test's 0.3 m/s cross current with the 150 N push at 31-33 s;
//! `PUSH_AT=t1,t2,...` (with `CURRENT=1`): every run once per push start time `t_i` (s).

use rescue_core::guidance::GuidanceLaw;
use rescue_core::harbour::{harbour_scene, map_on_threads, HarbourConfig};
use rescue_core::scenario::Scenario;
use rescue_core::sim::{Flight, SimConfig, SimInputs, Simulation};
use rescue_core::vessel::VesselParams;

const SCENES: [(&str, &str); 4] = [
    ("(0,0)", include_str!("../../scenarios/paper-table2.toml")),
    (
        "(12,0)",
        include_str!("../../scenarios/paper-start-12-0.toml"),
    ),
    (
        "(0,10)",
        include_str!("../../scenarios/paper-start-0-10.toml"),
    ),
    (
        "(36,-2)",
        include_str!("../../scenarios/paper-start-36-m2.toml"),
    ),
];

/// One flown run.
struct Flown {
    planned: bool,
    arrived: bool,
    collided: bool,
    time: f64,
    ratio: f64,
    worst: f64,
    interventions: u64,
    replans: u64,
    /// Time and position of the worst clearance.
    at: (f64, [f64; 3]),
}

fn fly(sc: Scenario, vessel: &VesselParams, law: GuidanceLaw, push_shift: f64) -> Flown {
    let mut cfg = SimConfig::new(sc, vessel.clone()).unwrap();
    cfg.guidance.law = law;
    // GAINS=name=value,...: tuning overrides of the guidance gains.
    if let Ok(v) = std::env::var("GAINS") {
        for kv in v.split(',').filter(|s| !s.is_empty()) {
            let (k, x) = kv.split_once('=').expect("GAINS: name=value");
            let x: f64 = x.parse().expect("GAINS: a number");
            let g = &mut cfg.guidance;
            match k {
                "slow_clearance" => g.slow_clearance = x,
                "min_speed_factor" => g.min_speed_factor = x,
                "spot_turn" => g.spot_turn = x,
                "lookahead_time" => g.lookahead_time = x,
                "min_lookahead" => g.min_lookahead = x,
                "lookahead" => g.lookahead = x,
                "heading_omega" => g.heading_omega = x,
                "replan_deviation" => g.replan_deviation = x,
                "yaw_share" => g.schedule.yaw_share = x,
                "decel_share" => g.schedule.decel_share = x,
                "band_fraction" => {
                    cfg.safety.band_fraction = x;
                    cfg.safety.floor_fraction = cfg.safety.floor_fraction.min(x);
                }
                "floor_fraction" => cfg.safety.floor_fraction = x,
                "cut_detours" => g.cut_detours = x != 0.0,
                _ => panic!("GAINS: unknown gain {k}"),
            }
        }
    }
    let mut sim = Simulation::new(cfg).unwrap();
    let planned = sim.tracked_path().reaches_goal;
    let len = sim.tracked_path().length();
    let cruise = sim.schedule().cruise;
    // Generous: 60 s plus four times the plan at cruise speed.
    let limit = 60.0 + 4.0 * len / cruise;
    // CURRENT=1: the paper test's 0.3 m/s cross current and 150 N push at t = 31-33 s.
    let current = std::env::var("CURRENT").is_ok_and(|v| v == "1");
    let inputs = move |t: f64| {
        if current {
            SimInputs::cross_current_and_push(t - push_shift)
        } else {
            SimInputs::default()
        }
    };
    let f = if planned {
        sim.fly(limit, &inputs).unwrap()
    } else {
        Flight {
            last: sim.outputs(),
            time: 0.0,
            flown_clearance: f64::INFINITY,
            worst_at: (0.0, [0.0; 3]),
        }
    };
    let o = f.last;
    let (worst, at) = (f.flown_clearance, f.worst_at);
    Flown {
        planned,
        arrived: o.arrived,
        collided: o.collided,
        time: sim.time(),
        ratio: sim.time() / (len / cruise),
        worst,
        interventions: o.safety_interventions,
        replans: o.replans,
        at,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "-v");
    let pos: Vec<&str> = args
        .iter()
        .map(String::as_str)
        .filter(|a| *a != "-v")
        .collect();
    let harbour = pos.first() == Some(&"harbour");
    let rest = if harbour {
        &pos[3.min(pos.len())..]
    } else {
        &pos[1.min(pos.len())..]
    };
    let laws: Vec<GuidanceLaw> = match rest.first().copied() {
        Some("flow") => vec![GuidanceLaw::Flow],
        Some("los") => vec![GuidanceLaw::Los],
        _ => vec![GuidanceLaw::Flow, GuidanceLaw::Los],
    };
    let vessel = match rest.get(1).copied() {
        Some("cybership2") => VesselParams::cybership2(),
        _ => VesselParams::otter(),
    };
    let scenes: Vec<(String, Scenario)> = if harbour {
        let first: u64 = pos.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
        let count: u64 = pos.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
        let hc = HarbourConfig::default();
        (first..first + count)
            .map(|s| (format!("seed {s}"), harbour_scene(s, &hc)))
            .collect()
    } else {
        SCENES
            .iter()
            .map(|(n, t)| (n.to_string(), Scenario::from_toml_str(t, n).unwrap()))
            .collect()
    };
    // (Scene, push shift s): the push moved to start at each `PUSH_AT` time.
    let runs: Vec<(String, Scenario, f64)> = match std::env::var("PUSH_AT") {
        Ok(v) if !v.is_empty() => {
            let at: Vec<f64> = v
                .split(',')
                .map(|x| x.parse().expect("PUSH_AT: numbers"))
                .collect();
            scenes
                .iter()
                .flat_map(|(n, sc)| {
                    at.iter()
                        .map(move |t| (format!("{n} push at {t} s"), sc.clone(), t - 31.0))
                })
                .collect()
        }
        _ => scenes.into_iter().map(|(n, sc)| (n, sc, 0.0)).collect(),
    };
    for law in laws {
        let results: Vec<(String, Flown)> = map_on_threads(&runs, 2, |_, (n, sc, sh)| {
            (n.clone(), fly(sc.clone(), &vessel, law, *sh))
        });
        let mut ratios = Vec::new();
        let (mut planned, mut arrived, mut collided, mut below) = (0, 0, 0, 0);
        let mut worst = (f64::INFINITY, String::new());
        let (mut iv, mut rp) = (0, 0);
        for (name, f) in &results {
            if verbose || (!harbour) || (f.planned && (!f.arrived || f.worst < 0.45)) {
                println!(
                    "{law:?} {} {name}: planned {} arrived {} collided {} t {:.1} s ratio {:.2} worst {:.3} m interventions {} replans {}",
                    vessel.name, f.planned, f.arrived, f.collided, f.time, f.ratio, f.worst, f.interventions, f.replans
                );
                if verbose {
                    println!("    worst at t {:.2} s, pose {:.3?}", f.at.0, f.at.1);
                }
            }
            if !f.planned {
                continue;
            }
            planned += 1;
            arrived += usize::from(f.arrived);
            collided += usize::from(f.collided);
            below += usize::from(f.worst < 0.45);
            iv += f.interventions;
            rp += f.replans;
            if f.worst < worst.0 {
                worst = (f.worst, name.clone());
            }
            if f.arrived {
                ratios.push(f.ratio);
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{law:?} {}: {} scenes, plan reaches the goal on {planned}; arrived {arrived}, collided {collided}, below D0 - 0.05: {below}; worst flown clearance {:.3} m ({}); median time ratio {median:.2}, worst {:.2}; interventions {iv}, re-plans {rp}",
            vessel.name,
            results.len(),
            worst.0,
            worst.1,
            ratios.last().copied().unwrap_or(f64::NAN)
        );
    }
}
