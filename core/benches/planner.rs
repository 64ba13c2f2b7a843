//! The planner's speed targets (issue 10), in one run:
//! - `plan paper scene from (0,0,0)`: the Table 2 scene, each mode and field;
//! - `harbour`: the cluttered harbour scenes (`rescue_core::harbour`, seeds 0..40, surface/paper)
//!   as a group, with A* at 0.1 m on the D0-grown waterline (`baselines::waterline_search`) on
//!   the same scenes as the reference ratio.
//!
//! Before criterion runs, every plan of the harbour seeds 0..200 in both fields and both modes
//! is timed (the median of five calls each) and the median and the largest are printed: the
//! "every plan ≤ 20 ms, median ≤ 0.5 ms" target.
//!
//! `cargo bench -p rescue-core --bench planner`; criterion prints the median of each.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rescue_core::baselines::waterline_search;
use rescue_core::flow::{FlowField, FlowMemo};
use rescue_core::harbour::{harbour_scene, HarbourConfig};
use rescue_core::planner::integrate;
use rescue_core::scenario::{FieldKind, Mode, Scenario};

fn scene() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-table2.toml"
    );
    let text = std::fs::read_to_string(path).expect("scenario file");
    Scenario::from_toml_str(&text, path).expect("valid scenario")
}

const MODES: [(Mode, &str); 2] = [(Mode::Surface, "surface"), (Mode::ThreeD, "3d")];
const FIELDS: [(FieldKind, &str); 2] = [(FieldKind::Paper, "paper"), (FieldKind::Ifds, "ifds")];

fn bench_plan(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan paper scene from (0,0,0)");
    group.sample_size(100);
    for (mode, mname) in MODES {
        for (field, fname) in FIELDS {
            let mut s = scene();
            s.planner.mode = mode;
            s.planner.field = field;
            let f = FlowField::from_scenario(&s).expect("field");
            group.bench_function(format!("{mname}/{fname}"), |b| {
                b.iter(|| {
                    let (points, reached, _, _) = integrate(black_box(&f), s.start_vec());
                    assert!(reached);
                    points.len()
                })
            });
        }
    }
    group.finish();
}

/// The harbour scene of `seed` in `mode` and `field`, and its field.
fn harbour(seed: u64, mode: Mode, field: FieldKind) -> (Scenario, FlowField) {
    let mut s = harbour_scene(seed, &HarbourConfig::default());
    s.planner.mode = mode;
    s.planner.field = field;
    let f = FlowField::from_scenario(&s).expect("field");
    (s, f)
}

/// Wall time of one call of `f`, ms: the median of five.
fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..5)
        .map(|_| {
            let t0 = std::time::Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[2]
}

/// Prints the median and largest planning time over every harbour plan of seeds 0..200.
fn every_plan() {
    for (mode, mname) in MODES {
        for (field, fname) in FIELDS {
            let mut times: Vec<(f64, u64)> = (0..200)
                .map(|seed| {
                    let (s, f) = harbour(seed, mode, field);
                    let ms = median_ms(|| {
                        black_box(integrate(&f, s.start_vec()));
                    });
                    (ms, seed)
                })
                .collect();
            times.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (max, worst) = times[times.len() - 1];
            eprintln!(
                "harbour {mname}/{fname}, seeds 0..200: median {:.3} ms, 90 % {:.3} ms, max \
                 {max:.3} ms (seed {worst})",
                times[times.len() / 2].0,
                times[times.len() * 9 / 10].0,
            );
        }
    }
}

fn bench_harbour(c: &mut Criterion) {
    every_plan();
    let scenes: Vec<(Scenario, FlowField)> = (0..40)
        .map(|seed| harbour(seed, Mode::Surface, FieldKind::Paper))
        .collect();
    let mut group = c.benchmark_group("harbour");
    group.sample_size(10);
    group.bench_function("ours, 40 scenes (surface/paper)", |b| {
        b.iter(|| {
            scenes
                .iter()
                .map(|(s, f)| integrate(f, s.start_vec()).1 as usize)
                .sum::<usize>()
        })
    });
    group.bench_function("astar 0.1 m waterline, 40 scenes", |b| {
        b.iter(|| {
            scenes
                .iter()
                .map(|(s, f)| {
                    waterline_search(
                        f.obstacles(),
                        &s.start_vec(),
                        &s.goal_vec(),
                        s.planner.d0,
                        0.1,
                    )
                    .expect("grid")
                    .status
                    .found() as usize
                })
                .sum::<usize>()
        })
    });
    group.finish();
}

fn bench_query(c: &mut Criterion) {
    let s = scene();
    let f = FlowField::from_scenario(&s).expect("field");
    let p = rescue_core::Vec3::new(15.0, 14.0, 0.0);
    let mut memo = FlowMemo::default();
    c.bench_function("flow velocity query (surface/paper, 10 obstacles)", |b| {
        b.iter(|| f.velocity(black_box(&p), &mut memo))
    });
}

criterion_group!(benches, bench_plan, bench_harbour, bench_query);
criterion_main!(benches);
