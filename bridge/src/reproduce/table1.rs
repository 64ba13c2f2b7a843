//! Table 1: A* against the artificial-fluid planner on random obstacle-node scenes (§5.1, eq 55).
//!
//! For each obstacle count and seed a scene is drawn ([`CellSceneSpec::table1`] with the chosen
//! cell), then each planner is given the same obstacle list and timed over its *whole* planning
//! call, median of repeats ([`super::timing`]):
//! - A*: rasterise the obstacles grown by `D0` onto the grid, search ([`astar_plan`]);
//! - ours: build the flow field ([`FlowField::new`]) and integrate the streamline
//!   ([`integrate`], the timed part of `plan`, without the metrics);
//! - ant colony (for the per-planner table): rasterise, run the colony ([`aco_plan`]).
//!
//! Every path is then measured by the same [`path_metrics`] against the true obstacles (via
//! [`measure`], which gives the same figures faster on scenes of hundreds of obstacles).
//! `E = f1/f2 + g1/g2` (eq 55) with `f` the planning times and `g` the path lengths, A* over ours,
//! for scenes where both found a path.

use rescue_core::baselines::{
    aco_plan, astar_plan, AcoConfig, CellSceneSpec, GridParams, Heuristic, SearchStatus,
};
use rescue_core::flow::{FieldOptions, FlowField};
use rescue_core::metrics::{clearance_to, path_metrics, PathMetrics};
use rescue_core::planner::integrate;
use rescue_core::scenario::PlannerConfig;
use rescue_core::Vec3;

use super::timing::{median_time, Repeats};

/// The paper's Table 1 row: obstacle nodes and `E`.
pub const PAPER_ROW: [(usize, f64); 6] = [
    (50, 0.51),
    (100, 0.77),
    (150, 1.34),
    (200, 1.97),
    (250, 2.21),
    (300, 2.77),
];

/// Settings of one Table 1 run.
#[derive(Clone, Debug)]
pub struct Table1Config {
    /// Obstacle node counts.
    pub counts: Vec<usize>,
    /// Seeds per count (`0..seeds`).
    pub seeds: u64,
    /// Obstacle cell side (and obstacle lattice spacing), m.
    pub obstacle_cell: f64,
    /// A* (and ant colony) grid spacing, m.
    pub grid_cell: f64,
    /// Our planner's settings (surface mode); its `d0` also grows the grid obstacles.
    pub planner: PlannerConfig,
    /// Our flow field's options (culling radius).
    pub field: FieldOptions,
    /// Ant colony settings, or `None` to skip it.
    pub aco: Option<AcoConfig>,
    /// Timing repeats.
    pub repeats: Repeats,
}

/// One planner's outcome on one scene.
#[derive(Clone, Debug)]
pub struct Run {
    /// A path to the goal was found.
    pub found: bool,
    /// Median wall time of the whole planning call, s.
    pub time_s: f64,
    /// Metrics of the path (against the true obstacles); `None` if no path.
    pub metrics: Option<PathMetrics>,
    /// The path, NED m (kept for figures).
    pub path: Vec<Vec3>,
}

impl Run {
    /// Path length, m (infinite if no path).
    pub fn length(&self) -> f64 {
        self.metrics
            .as_ref()
            .filter(|_| self.found)
            .map_or(f64::INFINITY, |m| m.length)
    }
}

/// All planners on one scene.
#[derive(Clone, Debug)]
pub struct SceneResult {
    /// Obstacle nodes.
    pub count: usize,
    /// Seed of the scene.
    pub seed: u64,
    /// A*.
    pub astar: Run,
    /// Ours.
    pub ours: Run,
    /// Ant colony, if run.
    pub aco: Option<Run>,
}

impl SceneResult {
    /// `E = f1/f2 + g1/g2` (eq 55), if both A* and ours found a path.
    pub fn e(&self) -> Option<f64> {
        (self.astar.found && self.ours.found).then(|| {
            self.astar.time_s / self.ours.time_s + self.astar.length() / self.ours.length()
        })
    }
}

/// Start and goal of every Table 1 scene, NED m.
pub fn ends() -> (Vec3, Vec3) {
    (Vec3::zeros(), Vec3::new(40.0, 40.0, 0.0))
}

/// Grid parameters for the Table 1 area with spacing `cell` and growth `d0`.
pub fn grid_params(cell: f64, d0: f64) -> GridParams {
    GridParams {
        min: Vec3::zeros(),
        max: Vec3::new(40.0, 40.0, 0.0),
        cell,
        d0,
        three_d: false,
    }
}

/// Runs every planner on one scene; `ours` reuses our run of the same scene from another grid
/// spacing (our planner has no grid, so its run does not depend on it).
pub fn run_scene(
    cfg: &Table1Config,
    count: usize,
    seed: u64,
    ours_done: Option<&Run>,
) -> Result<SceneResult, rescue_core::Error> {
    let (start, goal) = ends();
    let scene = CellSceneSpec {
        cell: cfg.obstacle_cell,
        ..CellSceneSpec::table1(count, seed)
    }
    .draw()?;
    let obstacles = scene.obstacles;
    let params = grid_params(cfg.grid_cell, cfg.planner.d0);

    let a = median_time(
        cfg.repeats,
        || (),
        |_| astar_plan(&obstacles, &start, &goal, &params, Heuristic::Octile),
    );
    let (_, ar) = a.value?;
    let astar = grid_run(ar.status, ar.path, a.median_s, &obstacles);

    let ours = match ours_done {
        Some(r) => r.clone(),
        None => ours(
            &obstacles,
            start,
            goal,
            &cfg.planner,
            &cfg.field,
            cfg.repeats,
        )?,
    };

    let aco = match &cfg.aco {
        None => None,
        Some(ac) => {
            let ac = AcoConfig {
                seed: seed.wrapping_mul(7919).wrapping_add(count as u64),
                ..ac.clone()
            };
            let t = median_time(
                cfg.repeats,
                || (),
                |_| aco_plan(&obstacles, &start, &goal, &params, &ac),
            );
            let (_, r) = t.value?;
            Some(grid_run(r.status, r.path, t.median_s, &obstacles))
        }
    };
    Ok(SceneResult {
        count,
        seed,
        astar,
        ours,
        aco,
    })
}

/// The metrics of a path: [`path_metrics`], evaluated nearest-obstacle-first on scenes with many
/// obstacles.
///
/// `path_metrics` computes each point's clearance over the obstacles in list order, skipping
/// those whose bounding sphere is farther than the best so far; on a 300-box scene with a
/// 20 000-point stalled streamline that is millions of exact distances. Here the obstacle with the
/// nearest bounding sphere is measured first and only those whose bounding sphere is nearer than
/// that distance are measured after it, which gives the same minimum with the same distance
/// function (`clearance_to`; on the water plane, as in Table 1, it is the exact 2-D waterline
/// distance with no warm start, as in `path_metrics`). Length, smoothness and steps come from
/// `path_metrics` itself.
pub fn measure(points: &[Vec3], obstacles: &[rescue_core::obstacle::Superquadric]) -> PathMetrics {
    if obstacles.len() <= 20 {
        return path_metrics(points, obstacles);
    }
    let mut m = path_metrics(points, &[]);
    if points.is_empty() {
        return m;
    }
    let radius: Vec<f64> = obstacles.iter().map(|q| q.bounding_radius()).collect();
    let mut lower = vec![0.0; obstacles.len()];
    let (mut min_c, mut sum) = (f64::INFINITY, 0.0);
    for p in points {
        let mut first = 0;
        for (k, q) in obstacles.iter().enumerate() {
            lower[k] = (p - q.center).norm() - radius[k];
            if lower[k] < lower[first] {
                first = k;
            }
        }
        let mut best = clearance_to(&obstacles[first], p, true);
        for (k, q) in obstacles.iter().enumerate() {
            if k != first && lower[k] < best {
                best = best.min(clearance_to(q, p, true));
            }
        }
        min_c = min_c.min(best);
        sum += best;
    }
    m.min_clearance = min_c;
    m.mean_clearance = sum / points.len() as f64;
    m
}

/// Our planner's whole call, timed like the baselines: build the field, integrate the
/// streamline from the (projected) start. The path is measured afterwards, untimed. The field
/// owns the obstacle list the call is given (cloned before the timed region, like every
/// planner's input); it is returned with the path and dropped after the timed region, as every
/// output is ([`median_time`]).
pub fn ours(
    obstacles: &[rescue_core::obstacle::Superquadric],
    start: Vec3,
    goal: Vec3,
    cfg: &PlannerConfig,
    field: &FieldOptions,
    rep: Repeats,
) -> Result<Run, rescue_core::Error> {
    let t = median_time(
        rep,
        || obstacles.to_vec(),
        |obs| {
            FlowField::new(obs, goal, cfg).map(|f| {
                let f = f.with_options(field.clone());
                let out = integrate(&f, f.project(start));
                (f, out)
            })
        },
    );
    let (_field, (points, reached, _stall, _escapes)) = t.value?;
    Ok(Run {
        found: reached,
        time_s: t.median_s,
        metrics: Some(measure(&points, obstacles)),
        path: points,
    })
}

fn grid_run(
    status: SearchStatus,
    path: Vec<Vec3>,
    time_s: f64,
    obstacles: &[rescue_core::obstacle::Superquadric],
) -> Run {
    let found = status.found();
    Run {
        found,
        time_s,
        metrics: found.then(|| measure(&path, obstacles)),
        path,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measure_agrees_with_path_metrics() {
        let scene = CellSceneSpec::table1(150, 4).draw().unwrap();
        let pts: Vec<Vec3> = (0..=80)
            .map(|i| {
                let t = i as f64 / 80.0;
                Vec3::new(40.0 * t, 40.0 * t * t + 0.3 * (7.0 * t).sin(), 0.0)
            })
            .collect();
        let a = path_metrics(&pts, &scene.obstacles);
        let b = measure(&pts, &scene.obstacles);
        assert_eq!(a.steps, b.steps);
        assert_eq!(a.length, b.length);
        assert_eq!(a.smoothness, b.smoothness);
        assert!(
            (a.min_clearance - b.min_clearance).abs() < 1e-12,
            "{a:?} {b:?}"
        );
        assert!(
            (a.mean_clearance - b.mean_clearance).abs() < 1e-9,
            "{a:?} {b:?}"
        );
        assert!(a.min_clearance < 0.0, "the test path crosses boxes");
    }
}
