//! Plans Table 1 scenes in a loop (for profiling and tuning):
//! `cargo run --release --example table1_loop -- [COUNT|all] [SEEDS] [REPEATS] [-v]`.
//!
//! Prints, per obstacle count, the median planning time over the seeds (each the median of the
//! repeats), the mean number of path points, the escapes used and how many reached the goal.
//! The settings are `rescue reproduce`'s (D0 0.25 m, Δt 1 s, culling radius 1 m); the
//! environment variables `STEP` and `CULL` override Δt and the radius (`CULL=inf`: exact),
//! `NOMETRICS` skips the clearance metrics (for profiling the planner alone). `ASTAR=1` also
//! times A* on the 1 m and 0.25 m grids (rasterise and search, the median of as many repeats) and
//! prints the mean E = f1/f2 + g1/g2 (eq 55) over the seeds, as `rescue reproduce` computes it.
//! Instruction counts of the timed call alone, robust to the machine's load:
//! `valgrind --tool=callgrind --toggle-collect='*plan_once*' ./target/release/examples/table1_loop 300 10 1`.
use rescue_core::baselines::{astar_plan, CellSceneSpec, GridParams, Heuristic};
use rescue_core::flow::{FieldOptions, FlowField};
use rescue_core::metrics::path_metrics;
use rescue_core::planner::integrate;
use rescue_core::scenario::{Mode, PlannerConfig};
use rescue_core::Vec3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let verbose = args.iter().any(|a| a == "-v");
    let counts: Vec<usize> = match args.get(1).map(String::as_str) {
        None | Some("all") => vec![50, 100, 150, 200, 250, 300],
        Some(n) => vec![n.parse().expect("COUNT")],
    };
    let arg = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (seeds, reps) = (arg(2, 10) as u64, arg(3, 10));
    let cfg = PlannerConfig {
        mode: Mode::Surface,
        d0: 0.25,
        step: env("STEP", 1.0),
        max_steps: 20_000,
        ..PlannerConfig::default()
    };
    let goal = Vec3::new(40.0, 40.0, 0.0);
    for count in counts {
        let (mut times, mut points, mut escapes, mut reached) = (Vec::new(), 0, 0, 0);
        let (mut length, mut min_clear) = (0.0, f64::INFINITY);
        let astar = std::env::var("ASTAR").is_ok();
        let mut es = [Vec::new(), Vec::new()];
        for seed in std::env::var("SEED")
            .ok()
            .and_then(|v| v.parse().ok())
            .map_or(0..seeds, |s: u64| s..s + 1)
        {
            let obs = CellSceneSpec::table1(count, seed).draw().unwrap().obstacles;
            let (ms, out) = median_ms(reps, || {
                let o = obs.clone();
                let cfg = &cfg;
                move || plan_once(o, goal, cfg)
            });
            let out = out.1;
            let m = if std::env::var("NOMETRICS").is_ok() {
                path_metrics(&out.0, &[])
            } else {
                path_metrics(&out.0, &obs)
            };
            if verbose {
                println!(
                    "  n={count} seed {seed}: {ms:.3} ms, {} points, reached {}, escapes {}, \
                     length {:.2} m, min clearance {:.3} m",
                    out.0.len(),
                    out.1,
                    out.3,
                    m.length,
                    m.min_clearance
                );
            }
            if astar && out.1 {
                for (e, cell) in es.iter_mut().zip([1.0, 0.25]) {
                    let params = GridParams {
                        min: Vec3::zeros(),
                        max: goal,
                        cell,
                        d0: cfg.d0,
                        three_d: false,
                    };
                    let (a_ms, r) = median_ms(reps, || {
                        || astar_plan(&obs, &Vec3::zeros(), &goal, &params, Heuristic::Octile)
                    });
                    let r = r.unwrap().1;
                    if r.status.found() {
                        let g1 = path_metrics(&r.path, &[]).length;
                        e.push(a_ms / ms + g1 / m.length);
                        if verbose {
                            println!("    A* {cell} m: {a_ms:.3} ms, length {g1:.2} m");
                        }
                    }
                }
            }
            times.push(ms);
            points += out.0.len();
            escapes += out.3;
            reached += usize::from(out.1);
            length += m.length;
            min_clear = f64::min(min_clear, m.min_clearance);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "n={count}: median {:.3} ms, {:.0} points, {:.1} escapes, reached {reached}/{seeds}, \
             mean length {:.2} m, min clearance {:.3} m",
            times[times.len() / 2],
            points as f64 / seeds as f64,
            escapes as f64 / seeds as f64,
            length / seeds as f64,
            min_clear
        );
        for (e, cell) in es.iter().zip([1.0, 0.25]) {
            if !e.is_empty() {
                let mean = e.iter().sum::<f64>() / e.len() as f64;
                let (lo, hi) = e
                    .iter()
                    .fold((f64::INFINITY, 0f64), |(a, b), x| (a.min(*x), b.max(*x)));
                println!(
                    "  E against A* {cell} m: mean {mean:.2} [{lo:.2}, {hi:.2}] over {}",
                    e.len()
                );
            }
        }
    }
}

/// What one plan returns: the points, reached, the stall, the guide calls.
type Planned = (Vec<Vec3>, bool, Option<rescue_core::planner::Stall>, usize);

/// The timed call, as `rescue reproduce` times ours: build the field and its index, integrate;
/// the field is returned (dropped after the timing, as the obstacle list is cloned before it).
/// Not inlined, so that `valgrind --tool=callgrind --toggle-collect='*plan_once*'` counts
/// exactly the timed instructions.
#[inline(never)]
fn plan_once(
    obstacles: Vec<rescue_core::obstacle::Superquadric>,
    goal: Vec3,
    cfg: &PlannerConfig,
) -> (FlowField, Planned) {
    let f = FlowField::new(obstacles, goal, cfg)
        .unwrap()
        .with_options(FieldOptions {
            cull_radius: Some(env("CULL", 1.0)),
            ..FieldOptions::default()
        });
    let out = integrate(&f, Vec3::zeros());
    (f, out)
}

/// The median wall time of `reps` calls (each prepared by `setup`, untimed), ms, and the last
/// call's output.
fn median_ms<F: FnOnce() -> T, T>(reps: usize, mut setup: impl FnMut() -> F) -> (f64, T) {
    let mut times = Vec::new();
    let mut out = None;
    for _ in 0..reps.max(1) {
        let call = setup();
        let t = std::time::Instant::now();
        let o = call();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        drop(out.replace(o)); // the previous output dropped outside the timed region
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], out.expect("at least one call"))
}

fn env(key: &str, default: f64) -> f64 {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
