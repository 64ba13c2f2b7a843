//! Moving-harbour benchmarks: one re-plan on the paper's scene with three moving vessels
//! (target ≤ 0.1 ms median) and one closed-loop slot with its re-plan (target ≤ 0.2 ms
//! median). The re-plan's states are those of a kinematic run of the scene (the boat flying
//! each plan's first slot), taken in order so the warm start is the one a run sees; the slot's
//! are the closed loop's own, one after the other through whole runs (a run that ends starts
//! again from a copy of its start).
//! They print figures; they assert nothing. Medians:
//! `target/criterion/<name>/new/estimates.json`, key `median`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rescue_core::moving::{snapshot, MovingConfig, MovingField, Replanner};
use rescue_core::moving_run::{MovingRun, MovingRunConfig};
use rescue_core::scenario::Scenario;
use rescue_core::traffic::TrafficSpec;
use rescue_core::traffic::{Traffic, Vec2};
use rescue_core::vessel::VesselParams;

const PAPER: &str = include_str!("../../scenarios/paper-table2.toml");

fn paper_with_traffic() -> (MovingField, Vec<Traffic>) {
    let sc = Scenario::from_toml_str(PAPER, "scenarios/paper-table2.toml").unwrap();
    let field = MovingField::new(
        sc.superquadrics(),
        [40.0, 40.0],
        &sc.planner,
        MovingConfig::default(),
    )
    .unwrap();
    let ships = TrafficSpec::paper_crossing()
        .iter()
        .enumerate()
        .map(|(i, v)| v.build(i).unwrap())
        .collect();
    (field, ships)
}

/// The boat's states `(t, position, velocity)` of a kinematic run, one per slot of 0.2 s.
fn states(field: &MovingField, ships: &[Traffic]) -> Vec<(f64, Vec2, Vec2)> {
    let mut rp = Replanner::new(field.clone());
    let (mut p, mut v, mut t) = ([0.0, 0.0], [0.0, 0.0], 0.0);
    let mut out = Vec::new();
    while t < 200.0 && (p[0] - 40.0f64).hypot(p[1] - 40.0) > 0.5 {
        out.push((t, p, v));
        let q = rp
            .replan(p, v, [40.0, 40.0], &snapshot(ships, t, false))
            .position_at(0.2);
        v = [(q[0] - p[0]) / 0.2, (q[1] - p[1]) / 0.2];
        p = q;
        t += 0.2;
    }
    out
}

fn replan(c: &mut Criterion) {
    let (field, ships) = paper_with_traffic();
    let run = states(&field, &ships);
    let mut rp = Replanner::new(field);
    // Warm: the backbone and the memory of a first pass.
    for (t, p, v) in &run {
        rp.replan(*p, *v, [40.0, 40.0], &snapshot(&ships, *t, false));
    }
    let backbones = rp.backbones;
    println!(
        "moving: {} slots in the run, {backbones} backbone plans",
        run.len()
    );
    let mut k = 0;
    c.bench_function("moving/re-plan, paper scene, 3 moving vessels", |b| {
        b.iter(|| {
            k = (k + 1) % run.len();
            let (t, p, v) = run[k];
            black_box(rp.replan(p, v, [40.0, 40.0], &snapshot(&ships, t, false)))
        })
    });
}

/// One closed-loop slot (re-plan, tracking, allocation, fitting, 10 RK4 steps, space-time
/// clearance) on the same scene, the Otter, the traffic moving; the run is cloned at each of its
/// slots and one slot is timed from there.
fn slot(c: &mut Criterion) {
    let mut sc = Scenario::from_toml_str(PAPER, "scenarios/paper-table2.toml").unwrap();
    sc.traffic = TrafficSpec::paper_crossing();
    let cfg = MovingRunConfig::new(sc, VesselParams::otter()).unwrap();
    let start = MovingRun::new(cfg).unwrap();
    let mut run = start.clone();
    let mut slots = 0;
    while !run.done() && run.sim().time() < 300.0 {
        run.step_slot(|_, _| {}).unwrap();
        slots += 1;
    }
    let s = run.status();
    println!(
        "moving: closed loop on the paper scene with 3 vessels: arrived {} at {:.1} s, least vessel distance {:.2} m, static clearance {:.3} m, {slots} slots",
        s.arrived, s.time, s.vessel_clearance, s.static_clearance
    );
    let mut run = start.clone();
    c.bench_function(
        "moving/closed-loop slot with its re-plan, paper scene, 3 vessels",
        |b| {
            b.iter(|| {
                if run.done() || run.sim().time() > 300.0 {
                    run = start.clone();
                }
                run.step_slot(|_, _| {}).unwrap();
            })
        },
    );
}

criterion_group!(benches, replan, slot);
criterion_main!(benches);
