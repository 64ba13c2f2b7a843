//! A*, ant colony and the artificial-fluid planner on the same Table 1 scenes, in one run, so
//! their ratio (f1/f2 of eq 55) is measured under the same conditions.
//!
//! Each benchmark times the planner's whole call: A* and the colony rasterise the obstacles
//! (grown by D0) and search; ours builds the flow field and integrates the streamline.
//! Run: `cargo bench -p rescue-core --bench baselines`. Before timing, the path lengths
//! (g of eq 55) are printed so E = f1/f2 + g1/g2 can be read off together with the times.
//! Each obstacle count uses the first seed whose scene both our planner and A* solve (seed 0
//! unless printed otherwise): E is only defined where both find a path.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use rescue_core::baselines::{
    aco_plan, astar_plan, AcoConfig, CellSceneSpec, GridParams, Heuristic,
};
use rescue_core::flow::{FieldOptions, FlowField};
use rescue_core::metrics::path_metrics;
use rescue_core::planner::integrate;
use rescue_core::scenario::{Mode, PlannerConfig};
use rescue_core::Vec3;

/// D0 of the Table 1 scenes (the `rescue reproduce` default).
const D0: f64 = 0.25;
/// Our step Δt in the Table 1 scenes, s (the `rescue reproduce` default).
const STEP: f64 = 1.0;
/// Our culling radius in the Table 1 scenes, m (the `rescue reproduce` default).
const CULL: f64 = 1.0;

/// Our planner's whole call: build the field, integrate (no metrics).
fn ours(obs: Vec<rescue_core::obstacle::Superquadric>, start: Vec3, goal: Vec3) -> Vec<Vec3> {
    let f = FlowField::new(obs, goal, &planner())
        .expect("field")
        .with_options(FieldOptions {
            cull_radius: Some(CULL),
            ..FieldOptions::default()
        });
    integrate(&f, f.project(start)).0
}

fn params(cell: f64) -> GridParams {
    GridParams {
        min: Vec3::zeros(),
        max: Vec3::new(40.0, 40.0, 0.0),
        cell,
        d0: D0,
        three_d: false,
    }
}

fn planner() -> PlannerConfig {
    PlannerConfig {
        mode: Mode::Surface,
        d0: D0,
        step: STEP,
        max_steps: 20_000,
        ..PlannerConfig::default()
    }
}

fn table1(c: &mut Criterion) {
    let (start, goal) = (Vec3::zeros(), Vec3::new(40.0, 40.0, 0.0));
    let aco = AcoConfig {
        ants: 20,
        iterations: 40,
        ..AcoConfig::default()
    };
    let mut group = c.benchmark_group("table1");
    group.sample_size(20);
    let reached = |path: &[Vec3]| {
        path.last()
            .is_some_and(|p| (p - goal).norm() <= planner().goal_tolerance + 1e-9)
    };
    for count in [50usize, 200, 300] {
        // The first seed whose scene both our planner and A* (0.25 m) solve (E is only defined
        // there).
        let (seed, obstacles, ours_path) = (0..20u64)
            .map(|seed| {
                let obs = CellSceneSpec::table1(count, seed)
                    .draw()
                    .expect("Table 1 scene")
                    .obstacles;
                let path = ours(obs.clone(), start, goal);
                (seed, obs, path)
            })
            .find(|(_, obs, path)| {
                reached(path)
                    && astar_plan(obs, &start, &goal, &params(0.25), Heuristic::Octile)
                        .is_ok_and(|(_, r)| r.status.found())
            })
            .expect("both planners solve one of 20 seeds");
        let g2 = path_metrics(&ours_path, &obstacles).length;
        for cell in [1.0, 0.25] {
            let (_, r) = astar_plan(&obstacles, &start, &goal, &params(cell), Heuristic::Octile)
                .expect("grid");
            let g1 = if r.status.found() {
                path_metrics(&r.path, &obstacles).length
            } else {
                f64::NAN
            };
            eprintln!(
                "table1 n={count} seed {seed}: A* {cell} m length g1 = {g1:.3} m, ours g2 = \
                 {g2:.3} m, g1/g2 = {:.4}",
                g1 / g2
            );
            group.bench_with_input(
                BenchmarkId::new(format!("astar_{cell}m"), count),
                &obstacles,
                |b, obs| {
                    b.iter(|| astar_plan(obs, &start, &goal, &params(cell), Heuristic::Octile))
                },
            );
        }
        group.bench_with_input(BenchmarkId::new("aco_1m", count), &obstacles, |b, obs| {
            b.iter(|| aco_plan(obs, &start, &goal, &params(1.0), &aco))
        });
        group.bench_with_input(BenchmarkId::new("ours", count), &obstacles, |b, obs| {
            b.iter_batched(
                || obs.clone(),
                |o| black_box(ours(o, start, goal)),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, table1);
criterion_main!(benches);
