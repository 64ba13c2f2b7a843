//! Control-loop benchmarks: one thrust allocation (eq 14; target ≤ 10 µs median) and one
//! closed-loop control step (flow query + guidance + allocation + fitting + RK4 over one slot;
//! target ≤ 20 µs median), with the parts for reference. They print figures; they assert nothing.
//! Medians: `target/criterion/<name>/new/estimates.json`, key `median`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rescue_core::allocation::{allocate_by_enumeration, Allocator, QpOutcome, DEFAULT_EPSILON};
use rescue_core::flow::FlowMemo;
use rescue_core::scenario::Scenario;
use rescue_core::sim::{SimConfig, SimInputs, Simulation};
use rescue_core::vessel::{rk4_step, VesselParams, VesselState};
use rescue_core::Vec3;

const PAPER: &str = include_str!("../../scenarios/paper-table2.toml");

/// The desired forces `T_d` the controller asked for on the paper's scene from (0, 0).
fn paper_demands() -> Vec<[f64; 3]> {
    let scenario = Scenario::from_toml_str(PAPER, "scenarios/paper-table2.toml").unwrap();
    let cfg = SimConfig::new(scenario, VesselParams::otter()).unwrap();
    let mut sim = Simulation::new(cfg).unwrap();
    let mut log = Vec::new();
    while !sim
        .step_logged(0.1, &SimInputs::default(), Some(&mut log))
        .unwrap()
        .arrived
    {}
    log.iter().map(|r| r.td).collect()
}

fn allocation(c: &mut Criterion) {
    let layout = VesselParams::otter().thrusters;
    let mut alloc = Allocator::new(&layout, DEFAULT_EPSILON).unwrap();
    let paper = paper_demands();
    let sat_paper = paper
        .iter()
        .filter(|d| alloc.allocate(**d).outcome != QpOutcome::Unconstrained)
        .count();
    // A cycle of demands that all saturate: the clarabel path.
    let saturating: Vec<[f64; 3]> = (0..64)
        .map(|k| {
            let a = k as f64 * 0.37;
            [300.0 * a.cos() + 150.0, 0.0, 80.0 * (1.3 * a).sin()]
        })
        .filter(|d| alloc.allocate(*d).outcome != QpOutcome::Unconstrained)
        .collect();
    println!(
        "allocation: {sat_paper} of the {} demands of the paper run from (0, 0) saturate; saturating cycle of {}",
        paper.len(),
        saturating.len()
    );
    let mut k = 0;
    c.bench_function("allocation/paper-run demands (default)", |b| {
        b.iter(|| {
            k = (k + 1) % paper.len();
            black_box(alloc.allocate(black_box(paper[k])))
        })
    });
    c.bench_function("allocation/saturated demands (clarabel + polish)", |b| {
        b.iter(|| {
            k = (k + 1) % saturating.len();
            black_box(alloc.allocate(black_box(saturating[k])))
        })
    });
    let mut forced = Allocator::new(&layout, DEFAULT_EPSILON).unwrap();
    forced.set_fast_path(false);
    c.bench_function("allocation/paper-run demands, clarabel always", |b| {
        b.iter(|| {
            k = (k + 1) % paper.len();
            black_box(forced.allocate(black_box(paper[k])))
        })
    });
    c.bench_function("allocation/enumeration oracle (3^3 active sets)", |b| {
        b.iter(|| {
            k = (k + 1) % saturating.len();
            black_box(allocate_by_enumeration(
                &layout,
                DEFAULT_EPSILON,
                black_box(saturating[k]),
            ))
        })
    });
    c.bench_function("allocation/setup (clarabel solver build)", |b| {
        b.iter(|| black_box(Allocator::new(black_box(&layout), DEFAULT_EPSILON).unwrap()))
    });
}

fn closed_loop(c: &mut Criterion) {
    let scenario = Scenario::from_toml_str(PAPER, "scenarios/paper-table2.toml").unwrap();
    let cfg = SimConfig::new(scenario, VesselParams::otter()).unwrap();
    let slot = cfg.fitting.slot;
    let initial = Simulation::new(cfg).unwrap();
    let inputs = SimInputs::default();
    // One closed-loop step = one slot ΔT: a control decision (flow query with preview,
    // guidance, allocation, quantiser) and the RK4 substeps over the slot, then the clearance.
    let mut sim = initial.clone();
    c.bench_function("closed loop/one slot step (paper scene, otter)", |b| {
        b.iter(|| {
            let o = sim.step(black_box(slot), &inputs).unwrap();
            if o.arrived {
                sim = initial.clone();
            }
            black_box(o)
        })
    });
    // The same slot with LOS guidance (path projection, schedule, LOS course, safety check).
    let mut los_cfg = initial.config().clone();
    los_cfg.guidance.law = rescue_core::guidance::GuidanceLaw::Los;
    let los = Simulation::new(los_cfg.clone()).unwrap();
    let mut sim = los.clone();
    c.bench_function("closed loop/one slot step, LOS (paper scene, otter)", |b| {
        b.iter(|| {
            let o = sim.step(black_box(slot), &inputs).unwrap();
            if o.arrived {
                sim = los.clone();
            }
            black_box(o)
        })
    });
    // What `rescue simulate` computes for the paper scene, without the files: plan, then fly
    // every 0.02 s step to arrival (flown clearance checked per step).
    let mut whole = c.benchmark_group("closed loop/whole paper run (plan + fly to arrival)");
    whole.sample_size(10);
    for (name, cfg) in [("flow", initial.config().clone()), ("los", los_cfg)] {
        whole.bench_function(name, |b| {
            b.iter(|| {
                let limit = cfg.time_limit;
                let f = Simulation::new(cfg.clone())
                    .unwrap()
                    .fly(limit, &|_| SimInputs::default())
                    .unwrap();
                assert!(f.last.arrived);
                black_box(f)
            })
        });
    }
    whole.finish();
    let mut sim = initial.clone();
    c.bench_function("closed loop/communication step h = 0.1 s", |b| {
        b.iter(|| {
            let o = sim.step(black_box(0.1), &inputs).unwrap();
            if o.arrived {
                sim = initial.clone();
            }
            black_box(o)
        })
    });
    // Parts, at points along the straight line start → goal.
    let flow = initial.flow().clone();
    let pts: Vec<Vec3> = (0..64)
        .map(|k| Vec3::new(0.6 * k as f64, 0.6 * k as f64 + 0.3, 0.0))
        .filter(|p| flow.clearance(p) > 0.0)
        .collect();
    let mut memo = FlowMemo::default();
    let mut k = 0;
    c.bench_function("closed loop/part: flow velocity query", |b| {
        b.iter(|| {
            k = (k + 1) % pts.len();
            black_box(flow.velocity(black_box(&pts[k]), &mut memo))
        })
    });
    c.bench_function("closed loop/part: clearance", |b| {
        b.iter(|| {
            k = (k + 1) % pts.len();
            black_box(flow.clearance(black_box(&pts[k])))
        })
    });
    let p = VesselParams::otter();
    let s = VesselState {
        eta: [1.0, 2.0, 0.3],
        nu: [1.0, 0.1, 0.05],
    };
    c.bench_function("closed loop/part: one RK4 step", |b| {
        b.iter(|| {
            black_box(rk4_step(
                &p,
                black_box(&s),
                [80.0, 0.0, 5.0],
                [0.0; 2],
                0.02,
            ))
        })
    });
}

criterion_group!(benches, allocation, closed_loop);
criterion_main!(benches);
