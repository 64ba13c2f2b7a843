//! Baseline planners on an occupancy grid: A* and ant colony optimisation (§5.1, Table 1,
//! Figs 2-5), sharing the scenario format ([`Superquadric`] obstacles) and the path metrics
//! ([`crate::metrics::path_metrics`]) with the artificial-fluid planner.
//!
//! # Layout
//! - [`grid`]: the occupancy grid (2-D on the water plane or 3-D), obstacles grown by `D0`.
//! - [`mod@astar`]: A*, 8/26-connected, octile or Euclidean heuristic, closed and open nodes.
//! - [`aco`]: ant colony (ants, α, β, evaporation, iterations, seed), best fitness per iteration.
//! - [`scene`]: Table 1's random obstacle-node scenes, each node a small box superquadric.
//!
//! Both searches are deterministic: A* breaks ties by a fixed rule and the colony draws from a
//! seeded `ChaCha8Rng`.

pub mod aco;
pub mod astar;
pub mod grid;
pub mod scene;

pub use aco::{ant_colony, AcoConfig, AcoResult};
pub use astar::{astar, AStarResult, Heuristic};
pub use grid::OccupancyGrid;
pub use scene::{CellScene, CellSceneSpec};

use crate::error::Error;
use crate::obstacle::Superquadric;
use crate::Vec3;

/// Outcome of a grid search.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchStatus {
    /// A path from the start node to the goal node was found.
    Found,
    /// The goal node cannot be reached from the start node.
    NoPath,
    /// The start node is blocked (inside an obstacle grown by `D0`).
    StartBlocked,
    /// The goal node is blocked (inside an obstacle grown by `D0`).
    GoalBlocked,
}

impl SearchStatus {
    /// `true` for [`SearchStatus::Found`].
    pub fn found(self) -> bool {
        self == SearchStatus::Found
    }
}

/// Where and how finely to rasterise the obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct GridParams {
    /// Lower corner of the grid, NED m (its z is the water plane in 2-D).
    pub min: Vec3,
    /// Upper corner of the grid, NED m.
    pub max: Vec3,
    /// Node spacing, m.
    pub cell: f64,
    /// Minimum permitted distance `D0`, m: obstacles are grown by it.
    pub d0: f64,
    /// 3-D (26-connected) instead of the water plane (8-connected).
    pub three_d: bool,
}

impl GridParams {
    /// The grid with every node inside an obstacle grown by `d0` blocked.
    pub fn rasterise(&self, obstacles: &[Superquadric]) -> Result<OccupancyGrid, Error> {
        let mut g = OccupancyGrid::new(self.min, self.max, self.cell, self.three_d)?;
        g.block_obstacles(obstacles, self.d0);
        Ok(g)
    }
}

/// The whole A* planning call, as timed in Table 1: rasterise the obstacles, then search.
///
/// The returned path runs from `start` to `goal` exactly: the ends are added to the lattice
/// path when they are not on a node.
pub fn astar_plan(
    obstacles: &[Superquadric],
    start: &Vec3,
    goal: &Vec3,
    params: &GridParams,
    heuristic: Heuristic,
) -> Result<(OccupancyGrid, AStarResult), Error> {
    let grid = params.rasterise(obstacles)?;
    let mut r = astar(&grid, start, goal, heuristic)?;
    close_ends(&mut r.path, start, goal);
    Ok((grid, r))
}

/// A* on the D0-grown waterline: the water plane rasterised at `cell` (m) over every
/// obstacle's grown bounding box, `start` and `goal`, with a free margin of three cells and the
/// nodes on multiples of `cell`; a node is blocked within `d0` of a waterline
/// ([`OccupancyGrid::block_waterline_bands`]). `found` exactly where a D0-clear path exists up
/// to the cell: a gap it misses is narrower than `2 d0 + √2 cell`. The independent truth of the
/// planner's completeness tests (the planner's own guide classifies its nodes lazily, in its
/// own code).
pub fn waterline_search(
    obstacles: &[Superquadric],
    start: &Vec3,
    goal: &Vec3,
    d0: f64,
    cell: f64,
) -> Result<AStarResult, Error> {
    let (mut lo, mut hi) = (start.inf(goal), start.sup(goal));
    for o in obstacles {
        if let Some(w) = o.cross_section(0.0) {
            let c = Vec3::new(w.center[0], w.center[1], 0.0);
            let half = Vec3::new(w.axes[0] + d0, w.axes[1] + d0, 0.0);
            lo = lo.inf(&(c - half));
            hi = hi.sup(&(c + half));
        }
    }
    let snap = |v: f64, up: bool| {
        let k = (v / cell).floor() + if up { 4.0 } else { -3.0 };
        k * cell
    };
    let min = Vec3::new(snap(lo.x, false), snap(lo.y, false), 0.0);
    let max = Vec3::new(snap(hi.x, true), snap(hi.y, true), 0.0);
    let mut grid = OccupancyGrid::new(min, max, cell, false)?;
    grid.block_waterline_bands(obstacles, d0);
    let flat = |p: &Vec3| Vec3::new(p.x, p.y, 0.0);
    astar(&grid, &flat(start), &flat(goal), Heuristic::Octile)
}

/// The whole ant colony planning call: rasterise the obstacles, then run the colony.
pub fn aco_plan(
    obstacles: &[Superquadric],
    start: &Vec3,
    goal: &Vec3,
    params: &GridParams,
    cfg: &AcoConfig,
) -> Result<(OccupancyGrid, AcoResult), Error> {
    let grid = params.rasterise(obstacles)?;
    let mut r = ant_colony(&grid, start, goal, cfg)?;
    close_ends(&mut r.path, start, goal);
    Ok((grid, r))
}

/// Puts the exact `start` and `goal` at the ends of a non-empty lattice path.
fn close_ends(path: &mut Vec<Vec3>, start: &Vec3, goal: &Vec3) {
    if path.is_empty() {
        return;
    }
    if (path[0] - start).norm() > 1e-9 {
        path.insert(0, *start);
    }
    if path.last().is_some_and(|p| (p - goal).norm() > 1e-9) {
        path.push(*goal);
    }
}
