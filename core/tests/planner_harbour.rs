//! The planner on cluttered harbour scenes (`rescue_core::harbour`), against a fine grid.
//!
//! For each seed, the truth is A* on the D0-grown waterline at 0.1 m
//! (`baselines::waterline_search`). The planner must, in both fields and both modes:
//! - in surface mode reach the goal exactly where that search finds a path, and otherwise say
//!   "unreachable" naming the obstacles that enclose the start or the goal;
//! - in 3d mode reach it on every scene (every obstacle is centred on the water plane, so it
//!   lies inside the vertical cylinder over its waterline and the route over all of them keeps
//!   D0: a D0-clear path always exists);
//! - keep every point outside every obstacle (F ≥ 1), every segment too (checked at eight
//!   points), and every point at least D0 - 1 mm from every surface (start and goal lie in open
//!   water, so no start on a surface needs excusing).
//!
//! Every eighth scene also gets a closed ring of spheres round its goal, so that "unreachable"
//! is exercised too (the generator's own scenes almost always have a path).
//!
//! `HARBOUR_SCENES=N` (default 200) sets the number of seeds; `HARBOUR_FIRST` the first.
//! Release build: `cargo test --release -p rescue-core --test planner_harbour -- --nocapture`.

use rescue_core::baselines::waterline_search;
use rescue_core::flow::FlowField;
use rescue_core::harbour::{harbour_scene, HarbourConfig};
use rescue_core::planner::{plan, Plan};
use rescue_core::scenario::{FieldKind, Mode, ObstacleSpec, Scenario};

fn env(key: &str, default: u64) -> u64 {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Why the plan of `s` breaks a property, if it does.
fn check(s: &Scenario, p: &Plan, truth: bool) -> Option<String> {
    let mode = s.planner.mode;
    let d0 = s.planner.d0;
    let obstacles = s.superquadrics();
    let want = truth || mode == Mode::ThreeD;
    if p.reached != want {
        return Some(format!(
            "reached {} where the grid says {truth}: {:?}",
            p.reached, p.stall
        ));
    }
    if let (false, Some(st)) = (p.reached, &p.stall) {
        if !st.reason.starts_with("unreachable") || st.enclosing.is_empty() {
            return Some(format!("dishonest failure: {st:?}"));
        }
    }
    for (i, w) in p.points.windows(2).enumerate() {
        for j in 0..8 {
            let x = w[0] + (w[1] - w[0]) * (j as f64 / 8.0);
            if let Some(k) = obstacles.iter().position(|q| q.value(&x) < 1.0) {
                return Some(format!("segment {i} enters obstacle {k} at {x:?}"));
            }
        }
    }
    if p.metrics.min_clearance < d0 - 1e-3 - 1e-9 {
        return Some(format!(
            "clearance {:.4} m < D0 - 1 mm",
            p.metrics.min_clearance
        ));
    }
    None
}

/// Adds a closed ring of 20 overlapping spheres (radius 1 m, 4 m from the goal) round the goal.
fn enclose_goal(s: &mut Scenario) {
    let g = s.goal;
    for k in 0..20 {
        let a = k as f64 * std::f64::consts::PI / 10.0;
        s.obstacles.push(ObstacleSpec {
            shape: "ring sphere".into(),
            center: [g[0] + 4.0 * a.cos(), g[1] + 4.0 * a.sin(), 0.0],
            axes: [1.0; 3],
            exponents: [1.0; 3],
        });
    }
}

#[test]
fn reached_exactly_where_the_fine_grid_finds_a_path() {
    let first = env("HARBOUR_FIRST", 0);
    let n = env("HARBOUR_SCENES", 200);
    let cfg = HarbourConfig::default();
    let mut failures = Vec::new();
    let (mut solvable, mut plans) = (0, 0);
    let mut times: Vec<f64> = Vec::new();
    let mut guided = 0;
    for seed in first..first + n {
        let mut base = harbour_scene(seed, &cfg);
        if seed % 8 == 7 {
            enclose_goal(&mut base);
        }
        let obstacles = base.superquadrics();
        let truth = waterline_search(
            &obstacles,
            &base.start_vec(),
            &base.goal_vec(),
            base.planner.d0,
            0.1,
        )
        .expect("grid")
        .status
        .found();
        solvable += usize::from(truth);
        for mode in [Mode::Surface, Mode::ThreeD] {
            for field in [FieldKind::Paper, FieldKind::Ifds] {
                let mut s = base.clone();
                s.planner.mode = mode;
                s.planner.field = field;
                let f = FlowField::from_scenario(&s).expect("field");
                let p = plan(&f, s.start_vec());
                plans += 1;
                let ms = p.metrics.planning_time_s * 1e3;
                times.push(ms);
                if ms > 5.0 {
                    eprintln!(
                        "seed {seed} {mode:?}/{field:?}: {ms:.1} ms, {} guide calls, {} points",
                        p.escapes,
                        p.points.len()
                    );
                }
                guided += usize::from(p.escapes > 0);
                if let Some(why) = check(&s, &p, truth) {
                    failures.push(format!("seed {seed} {mode:?}/{field:?}: {why}"));
                }
            }
        }
    }
    times.sort_by(f64::total_cmp);
    eprintln!(
        "{n} scenes (seeds {first}..{}), {solvable} with a path on the 0.1 m grid; {plans} plans, \
         {guided} guided; planning time median {:.3} ms, max {:.3} ms; {} failures",
        first + n,
        times[times.len() / 2],
        times[times.len() - 1],
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
