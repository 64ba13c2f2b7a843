//! The artificial-fluid flow field (eqs 41-53): "which velocity here?".
//!
//! At a point `ξ` the undisturbed flow is the target velocity `v_T = C (ξ_T - ξ)/‖ξ_T - ξ‖`
//! (eq 50 prints the opposite sign). Each obstacle `k` perturbs it by
//!
//! `P_k = I - n̂ n̂ᵀ / h^ρ + λ T̂ n̂ᵀ / h^σ`            (eqs 41, 45; `I` is 3×3)
//!
//! with `n̂` the outward unit normal, `T̂` the unit tangent (eqs 49-53), `λ` the saturation
//! (eq 42) and `h` a dimensionless distance, `h = 1` on the safety boundary. Because `T̂ ⟂ n̂`,
//! `n̂ᵀ P_k v_T = (1 - h^-ρ) n̂ᵀ v_T`: on `h = 1` the normal component vanishes whatever `ρ, σ, λ`
//! (§4.3). Two readings of `h` ([`FieldKind`]): `paper`, `h = D*/D0` with
//! `ρ = ρ0 exp(1/(1-h))` for `h > 1` and `ρ0` inside the band; `ifds`, `h = F(ξ)` with exponents
//! `1/ρ`, `ρ = ρ0 exp(1 - 1/(d_o d_g))` (Wang et al. 2015). An obstacle acts only while the flow
//! approaches it (`n̂ᵀ v_T < 0`, the IFDS gate); several obstacles combine with the IFDS weights
//! `w_k = Π_{i≠k} (h_i - 1)/((h_k - 1) + (h_i - 1))` (h clamped to ≥ 1), normalised, so near a
//! boundary the nearest obstacle takes all the weight and no-penetration survives.
//!
//! Departures from the paper, each for a reason given at the line: the tangent's side is chosen to
//! agree with `v_T` (and remembered when head-on), and `λ` is floored by `n̂ᵀ v̂_T` while
//! approaching so the head-on case cannot stall (method.md §2).

use serde::{Deserialize, Serialize};

use crate::distance::{convex_distance_2d, shortest_distance, shortest_distance_2d};
use crate::error::Error;
use crate::obstacle::{Superellipse, Superquadric};
use crate::scenario::{FieldKind, Mode, PlannerConfig, Scenario};
use crate::Vec3;

/// Which tangent `T̂` the field uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TangentRule {
    /// The improved tangent (eqs 49-53): `T = λ1 t̂ + λ2 t̂_new`, with `t_new` the projection of
    /// `v_T` on the tangent plane and `t = (∂F/∂y, -∂F/∂x, 0)` the horizontal tangent, its side
    /// chosen to agree with `v_T`.
    #[default]
    Improved,
    /// The published IFDS tangent `t = (∂F/∂y, -∂F/∂x, 0)` as it is, no side choice.
    Horizontal,
}

/// Options of the field that are not scenario settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldOptions {
    /// Tangent rule (default improved).
    pub tangent: TangentRule,
    /// A fixed `λ` instead of the saturation of eq 42 (`Some(1.0)` = "no saturation").
    pub fixed_lambda: Option<f64>,
    /// Inspiration factors `(λ1, λ2)` of eq 53 (default (1, 1)).
    pub tangent_weights: (f64, f64),
    /// Obstacles whose bounding sphere is farther than this (m) are left out of the sum: only
    /// the obstacles that can act are evaluated (through a grid index on scenes of more than 32).
    ///
    /// `None` (the default) is exact; the planner culls at [`DEFAULT_CULL_RADIUS`] when the
    /// field leaves it exact. A left-out obstacle `j` had `h_j ≥ H` for the `H` its distance
    /// implies; it would have changed each near weight by a factor in `[1 - (h_k - 1)/(H - 1), 1]`
    /// and added `P_j = I - O(H^-ρ)`: at 8 m and `D0 = 0.5 m` (`H = 17`, `H^-ρ ≈ 0.07`) a change
    /// of the velocity's direction under 1 % where a near obstacle acts, and none where nothing
    /// does (`v_T` either way).
    pub cull_radius: Option<f64>,
}

impl Default for FieldOptions {
    fn default() -> Self {
        Self {
            tangent: TangentRule::Improved,
            fixed_lambda: None,
            tangent_weights: (1.0, 1.0),
            cull_radius: None,
        }
    }
}

/// The planner's culling radius ([`FieldOptions::cull_radius`]) where the field is exact, m.
pub const DEFAULT_CULL_RADIUS: f64 = 8.0;

/// Per-obstacle memory between queries: the foot point's parameters (warm start) and the side
/// the tangent went round last.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObstacleMemo {
    /// Radial parameters of the previous foot point.
    pub warm: Option<[f64; 2]>,
    /// +1 or -1: the side of the horizontal tangent chosen last; 0 before the first choice.
    pub side: i8,
}

/// The field's memory between queries, one entry per obstacle: a plain value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlowMemo {
    /// One entry per obstacle, in scenario order.
    pub obstacles: Vec<ObstacleMemo>,
}

/// One obstacle's contribution at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contribution {
    /// Obstacle index.
    pub index: usize,
    /// Dimensionless distance `h` (`D*/D0` or `F`).
    pub h: f64,
    /// Euclidean distance to the surface, m (negative inside), where it was computed.
    pub distance: Option<f64>,
    /// Outward unit normal `n̂`.
    pub normal: Vec3,
    /// Unit vector from the nearest surface point to the point: the distance's gradient, the
    /// direction the step certificate needs. The paper field's `n̂`; in the IFDS field `n̂` is
    /// `∇F/‖∇F‖`, which differs off a circle.
    pub away: Vec3,
    /// Unit tangent `T̂`.
    pub tangent: Vec3,
    /// Saturation `λ` (eq 42).
    pub lambda: f64,
    /// `h^-ρ`, the repulsive factor.
    pub repulsion: f64,
    /// `h^-σ`, the tangential factor.
    pub tangential: f64,
    /// Whether the gate let it act (`n̂ᵀ v_T < 0`).
    pub active: bool,
    /// Normalised weight `w̃_k`.
    pub weight: f64,
    /// `1/(max(h, 1) - 1 + 1e-12)`, the weights' input.
    pub excess: f64,
}

/// Everything the field computed at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowSample {
    /// The point (in the planning space), m.
    pub point: Vec3,
    /// Target velocity `v_T`, m/s.
    pub target: Vec3,
    /// Disturbed velocity `v̄ = P̄ v_T` (eq 43), m/s.
    pub velocity: Vec3,
    /// The obstacles that were evaluated.
    pub contributions: Vec<Contribution>,
    /// A lower bound on the distance to every obstacle's surface (in the planning space), m:
    /// a step shorter than this cannot enter an obstacle.
    pub clearance_bound: f64,
    /// A lower bound on the distance to every obstacle *not* among the contributions with an
    /// exact distance (culled, gated off without one, or out of the water plane), m.
    pub far_bound: f64,
    /// Every obstacle within this distance of the point was looked at (m): those not among
    /// the contributions count in `far_bound`.
    looked: f64,
}

impl Default for FlowSample {
    fn default() -> Self {
        Self {
            point: Vec3::zeros(),
            target: Vec3::zeros(),
            velocity: Vec3::zeros(),
            contributions: Vec::new(),
            clearance_bound: f64::INFINITY,
            far_bound: f64::INFINITY,
            looked: f64::INFINITY,
        }
    }
}

/// The artificial-fluid flow field of a scene: obstacles, goal and settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowField {
    obstacles: Vec<Superquadric>,
    /// Waterline cross-sections (surface mode), `None` where the obstacle misses `z = 0`.
    waterlines: Vec<Option<Superellipse>>,
    /// Bounding radius of each obstacle in the planning space (its waterline's in surface mode).
    bounds: Vec<f64>,
    goal: Vec3,
    cfg: PlannerConfig,
    options: FieldOptions,
    /// Spatial index of the obstacles' bounding circles, built when culling is on (derived:
    /// not serialized; a deserialized field scans linearly until `with_options` rebuilds it).
    #[serde(skip)]
    grid: ObstacleGrid,
}

/// A uniform grid over the horizontal plane: each obstacle is listed in the cell of its centre,
/// all in one array (cell `c` holds `items[start[c]..start[c + 1]]`); a query widens its box by
/// the largest bounding radius, so it returns each candidate once, with no sort.
#[derive(Clone, Debug, Default, PartialEq)]
struct ObstacleGrid {
    cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    /// The largest bounding radius, m.
    reach: f64,
    /// The box of every obstacle's bounding circle (lower, upper corner), m.
    extent: [[f64; 2]; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl ObstacleGrid {
    /// The index for queries of radius up to `r`: cells of side `r` plus the largest bounding
    /// radius (at least 0.5 m), so that a query spans two or three cells a side.
    fn build(obstacles: &[Superquadric], radii: &[f64], r: f64) -> Self {
        let reach = radii.iter().copied().fold(0.0, f64::max);
        let cell = (r + reach).max(0.5);
        if obstacles.is_empty() || cell.is_nan() {
            return Self::default();
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for q in obstacles {
            let c = [q.center.x, q.center.y];
            for i in 0..2 {
                lo[i] = lo[i].min(c[i]);
                hi[i] = hi[i].max(c[i]);
            }
        }
        let nx = (((hi[0] - lo[0]) / cell).floor() as usize + 1).clamp(1, 4096);
        let ny = (((hi[1] - lo[1]) / cell).floor() as usize + 1).clamp(1, 4096);
        let mut g = Self {
            cell,
            origin: lo,
            nx,
            ny,
            reach,
            extent: [
                [lo[0] - reach, lo[1] - reach],
                [hi[0] + reach, hi[1] + reach],
            ],
            start: vec![0; nx * ny + 1],
            items: vec![0; obstacles.len()],
        };
        // Two passes: count per cell (in the slot after it) and sum up, so that `start[c]` is
        // where cell c's items begin; fill, moving each cell's cursor `start[c]` on to its
        // end (the next cell's beginning); shift the cursors back by one cell.
        let cells: Vec<u32> = obstacles
            .iter()
            .map(|q| (g.index(q.center.x, 0) * ny + g.index(q.center.y, 1)) as u32)
            .collect();
        for &c in &cells {
            g.start[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            g.start[c + 1] += g.start[c];
        }
        for (k, &c) in cells.iter().enumerate() {
            let cursor = &mut g.start[c as usize];
            g.items[*cursor as usize] = k as u32;
            *cursor += 1;
        }
        g.start.copy_within(0..nx * ny, 1);
        g.start[0] = 0;
        g
    }

    fn is_empty(&self) -> bool {
        self.start.is_empty()
    }

    /// The cell index of coordinate `v` along `axis`, clamped to the grid.
    #[inline]
    fn index(&self, v: f64, axis: usize) -> usize {
        let n = if axis == 0 { self.nx } else { self.ny };
        let x = (v - self.origin[axis]) / self.cell;
        // Truncation is the floor for x ≥ 0; the clamp keeps NaN and far points in range.
        if x > 0.0 {
            (x as usize).min(n - 1)
        } else {
            0
        }
    }

    /// Indices (each once, in cell order) of the obstacles whose bounding circle may meet the
    /// box `[p - r, p + r]`; returns the radius (at least `r`) within which every obstacle's
    /// bounding circle that meets it was returned ([`ObstacleGrid::span`]).
    fn query(&self, p: &Vec3, r: f64, out: &mut Vec<usize>) -> f64 {
        out.clear();
        let (cells, covered) = self.span(p, r);
        self.for_each_in(cells, |k| out.push(k));
        covered
    }

    /// The cells `[x0, x1] × [y0, y1]` a query of radius `r` at `p` reads, and the radius (at
    /// least `r`) within which every obstacle's bounding circle lies in them: the cells read
    /// span the box `[p - r, p + r]` widened by the largest bounding radius and more, and an
    /// obstacle not in them has its centre outside them (or the grid holds no centre beyond
    /// them).
    #[inline]
    fn span(&self, p: &Vec3, r: f64) -> ([usize; 4], f64) {
        let w = r + self.reach;
        let (x0, x1) = (self.index(p.x - w, 0), self.index(p.x + w, 0));
        let (y0, y1) = (self.index(p.y - w, 1), self.index(p.y + w, 1));
        // The distance from p to the nearest side of the cells read that has centres beyond
        // it, less the largest bounding radius.
        let side = |lo: usize, hi: usize, n: usize, v: f64, o: f64| {
            let below = if lo == 0 {
                f64::INFINITY
            } else {
                v - (o + lo as f64 * self.cell)
            };
            let above = if hi + 1 >= n {
                f64::INFINITY
            } else {
                o + (hi + 1) as f64 * self.cell - v
            };
            below.min(above)
        };
        let gap = side(x0, x1, self.nx, p.x, self.origin[0]).min(side(
            y0,
            y1,
            self.ny,
            p.y,
            self.origin[1],
        ));
        ([x0, x1, y0, y1], (gap - self.reach).max(r))
    }

    /// Calls `f` with every obstacle listed in the cells `[x0, x1, y0, y1]` (each once).
    #[inline]
    fn for_each_in(&self, [x0, x1, y0, y1]: [usize; 4], mut f: impl FnMut(usize)) {
        for ix in x0..=x1 {
            let row = ix * self.ny;
            let cells =
                &self.items[self.start[row + y0] as usize..self.start[row + y1 + 1] as usize];
            for &k in cells {
                f(k as usize);
            }
        }
    }
}

impl FlowField {
    /// A field towards `goal` (validated: finite; in surface mode `z` is set to 0).
    pub fn new(
        obstacles: Vec<Superquadric>,
        goal: Vec3,
        cfg: &PlannerConfig,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        let mut waterlines = Vec::with_capacity(obstacles.len());
        let mut bounds = Vec::with_capacity(obstacles.len());
        for q in &obstacles {
            let w = q.cross_section(0.0);
            bounds.push(match (cfg.mode, &w) {
                (Mode::Surface, Some(w)) => w.bounding_radius(),
                _ => q.bounding_radius(),
            });
            waterlines.push(w);
        }
        let mut field = Self {
            obstacles,
            waterlines,
            bounds,
            goal: Vec3::zeros(),
            cfg: cfg.clone(),
            options: FieldOptions::default(),
            grid: ObstacleGrid::default(),
        };
        field.set_goal(goal)?;
        Ok(field.with_options(FieldOptions::default()))
    }

    /// The field of a scenario.
    pub fn from_scenario(s: &Scenario) -> Result<Self, Error> {
        s.validate()?;
        Self::new(s.superquadrics(), s.goal_vec(), &s.planner)
    }

    /// Replaces the options.
    pub fn with_options(mut self, options: FieldOptions) -> Self {
        self.options = options;
        self.grid = match self.options.cull_radius {
            Some(r) if r.is_finite() && r > 0.0 && self.obstacles.len() > 32 => {
                ObstacleGrid::build(&self.obstacles, &self.bounds, r)
            }
            _ => ObstacleGrid::default(),
        };
        self
    }

    /// Indices of the obstacles that may lie within `r` of `p` (bounding-circle test; every
    /// obstacle when no index is built), each once.
    pub fn obstacles_near(&self, p: &Vec3, r: f64, out: &mut Vec<usize>) {
        if self.grid.is_empty() {
            out.clear();
            out.extend(0..self.obstacles.len());
        } else {
            let _ = self.grid.query(p, r, out);
        }
    }

    /// The box (lower, upper corner, m) holding every obstacle's bounding circle, from the
    /// spatial index; `None` where there is none.
    pub fn index_extent(&self) -> Option<([f64; 2], [f64; 2])> {
        (!self.grid.is_empty()).then(|| (self.grid.extent[0], self.grid.extent[1]))
    }

    /// Whether [`FlowField::obstacles_near`] answers from a spatial index (culling on, more
    /// than 32 obstacles) rather than with every obstacle.
    pub fn is_indexed(&self) -> bool {
        !self.grid.is_empty()
    }

    /// The options.
    pub fn options(&self) -> &FieldOptions {
        &self.options
    }

    /// The goal `ξ_T`, m.
    pub fn goal(&self) -> Vec3 {
        self.goal
    }

    /// Retargets the field.
    pub fn set_goal(&mut self, mut goal: Vec3) -> Result<(), Error> {
        for i in 0..3 {
            crate::error::check_finite(|| format!("goal[{i}]"), goal[i])?;
        }
        if self.cfg.mode == Mode::Surface {
            goal.z = 0.0;
        }
        self.goal = goal;
        Ok(())
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Superquadric] {
        &self.obstacles
    }

    /// The settings.
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// Projects a point into the planning space (surface mode: `z = 0`).
    pub fn project(&self, mut p: Vec3) -> Vec3 {
        if self.cfg.mode == Mode::Surface {
            p.z = 0.0;
        }
        p
    }

    /// Target velocity `v_T = C (ξ_T - ξ)/‖ξ_T - ξ‖` (eq 50, sign corrected), m/s.
    pub fn target_velocity(&self, p: &Vec3) -> Vec3 {
        let d = self.project(self.goal - p);
        let n = d.norm();
        if n == 0.0 {
            Vec3::zeros()
        } else {
            d * (self.cfg.speed / n)
        }
    }

    /// Disturbed velocity `v̄ = P̄ v_T` at `p` (eq 43), m/s; surface mode keeps `z = 0`.
    pub fn velocity(&self, p: &Vec3, memo: &mut FlowMemo) -> Vec3 {
        self.sample(p, memo).velocity
    }

    /// Euclidean distance from `p` to the nearest obstacle surface, m, negative inside.
    pub fn clearance(&self, p: &Vec3) -> f64 {
        crate::metrics::clearance(&self.obstacles, p, &mut Vec::new())
    }

    /// The field at `p` with every intermediate quantity, updating `memo`.
    pub fn sample(&self, p: &Vec3, memo: &mut FlowMemo) -> FlowSample {
        let mut out = FlowSample::default();
        self.sample_into(p, memo, &mut out);
        out
    }

    /// [`FlowField::sample`] into a reused value (no allocation once its buffer has grown).
    pub fn sample_into(&self, p: &Vec3, memo: &mut FlowMemo, out: &mut FlowSample) {
        self.sample_towards(p, &self.goal, memo, out);
    }

    /// [`FlowField::sample_into`] with the flow heading for `target` instead of the goal (a
    /// sub-goal of the planner's guide): `v_T` and the IFDS `d_g` are taken towards `target`.
    pub fn sample_towards(
        &self,
        p: &Vec3,
        target: &Vec3,
        memo: &mut FlowMemo,
        out: &mut FlowSample,
    ) {
        let p = self.project(*p);
        let n_obs = self.obstacles.len();
        if memo.obstacles.len() != n_obs {
            memo.obstacles = vec![ObstacleMemo::default(); n_obs];
        }
        let to_target = self.project(target - p);
        let dg = to_target.norm();
        let vt = if dg == 0.0 {
            Vec3::zeros()
        } else {
            to_target * (self.cfg.speed / dg)
        };
        let mut contributions = std::mem::take(&mut out.contributions);
        let (clearance_bound, far_bound, looked) =
            self.contributions_at(&p, &vt, dg, memo, &mut contributions);
        normalised_weights(&mut contributions);
        *out = FlowSample {
            point: p,
            target: vt,
            velocity: self.project(disturbed_velocity(&vt, &contributions)),
            contributions,
            clearance_bound,
            far_bound,
            looked,
        };
    }

    /// Every obstacle's contribution at `p` (those the culling radius leaves out only bound the
    /// clearance), the two clearance bounds of [`FlowSample`], and the radius within which
    /// every obstacle was looked at.
    fn contributions_at(
        &self,
        p: &Vec3,
        vt: &Vec3,
        dg: f64,
        memo: &mut FlowMemo,
        contributions: &mut Vec<Contribution>,
    ) -> (f64, f64, f64) {
        contributions.clear();
        let mut clearance_bound = f64::INFINITY;
        let mut far_bound = f64::INFINITY;
        let mut looked = f64::INFINITY;
        let indexed = match self.options.cull_radius {
            Some(r) if !self.grid.is_empty() => {
                // Obstacles not read are farther than the radius the cells read cover (at
                // least r): it bounds their clearance.
                let (cells, covered) = self.grid.span(p, r);
                looked = covered;
                clearance_bound = looked;
                far_bound = looked;
                Some(cells)
            }
            _ => None,
        };
        let visit = |k: usize| {
            let q = &self.obstacles[k];
            let centre_gap = (self.project(q.center) - p).norm() - self.bounds[k];
            if let Some(r) = self.options.cull_radius {
                if centre_gap > r {
                    clearance_bound = clearance_bound.min(centre_gap);
                    far_bound = far_bound.min(centre_gap);
                    return;
                }
            }
            if let Some(c) = self.contribution(k, p, vt, dg, centre_gap, &mut memo.obstacles[k]) {
                clearance_bound = clearance_bound.min(c.distance.unwrap_or(centre_gap));
                if c.distance.is_none() {
                    far_bound = far_bound.min(centre_gap);
                }
                contributions.push(c);
            } else {
                clearance_bound = clearance_bound.min(centre_gap.max(0.0));
                far_bound = far_bound.min(centre_gap.max(0.0));
            }
        };
        match indexed {
            Some(cells) => self.grid.for_each_in(cells, visit),
            None => (0..self.obstacles.len()).for_each(visit),
        }
        (clearance_bound, far_bound, looked)
    }

    /// A lower bound on the distance from the sample's point to every obstacle without an exact
    /// distance among its contributions, looking `r` (m) round it through the index (each
    /// obstacle's bounding-circle gap; at least `r` for those not found), or the sample's own
    /// [`FlowSample::far_bound`] where that is larger. The culling radius bounds the sample's
    /// own figure; this one lets a step through open water be as long as its other bounds allow.
    /// Where the sample itself looked `r` round (or farther), or where an obstacle it looked at
    /// set its figure (that obstacle lies within `r` then and is found again), its own figure
    /// is the answer.
    pub fn far_bound_within(&self, sample: &FlowSample, r: f64, near: &mut Vec<usize>) -> f64 {
        if r <= sample.looked || sample.far_bound < sample.looked {
            return sample.far_bound;
        }
        let p = &sample.point;
        let gap = |k: usize| {
            let exact = sample
                .contributions
                .iter()
                .any(|c| c.index == k && c.distance.is_some());
            if exact {
                f64::INFINITY
            } else {
                (self.project(self.obstacles[k].center) - p).norm() - self.bounds[k]
            }
        };
        let far = if self.grid.is_empty() {
            self.obstacles_near(p, r, near);
            near.iter().map(|&k| gap(k)).fold(r, f64::min)
        } else {
            let (cells, covered) = self.grid.span(p, r);
            let mut far = covered;
            self.grid.for_each_in(cells, |k| far = far.min(gap(k)));
            far
        };
        far.max(sample.far_bound)
    }

    /// Obstacle `k`'s waterline (its cross-section at `z = 0`), if it meets the water plane.
    pub fn waterline(&self, k: usize) -> Option<&Superellipse> {
        self.waterlines.get(k).and_then(Option::as_ref)
    }

    /// Whether obstacle `k` is convex in the planning space (every exponent `≥ 1/2`; in
    /// surface mode those of its waterline), so that its distance is a convex function.
    pub fn is_convex(&self, k: usize) -> bool {
        match (self.cfg.mode, &self.waterlines[k]) {
            (Mode::Surface, Some(w)) => w.exponents.iter().all(|&e| e >= 0.5),
            (Mode::Surface, None) => true,
            (Mode::ThreeD, _) => self.obstacles[k].exponents.iter().all(|&e| e >= 0.5),
        }
    }

    /// The longest step from the sample's point along the unit direction `dir` that provably
    /// never reaches a surface, m: it ends at least half as far from every surface as it
    /// started, and outside every safety boundary `D = D0` it started outside.
    ///
    /// The distance to a convex obstacle is a convex function, so along `dir` it stays above
    /// its tangent `D + s n̂ᵀdir` (`n̂` the unit normal at the foot, the distance's gradient):
    /// moving along or away from a convex obstacle is unbounded by it, approaching it is bounded
    /// by `(D - 0.9981 D0) / |n̂ᵀdir|` from outside the band and `D / (2 |n̂ᵀdir|)` inside it (the
    /// flow's normal component vanishes on the band, so the bound does not shrink to nothing
    /// there). A non-convex obstacle (the cones in 3-D) bounds any step from outside its band by
    /// `D - 0.9981 D0` (the distance is 1-Lipschitz), from inside it a step towards it by half
    /// its distance; those without an exact distance ([`FlowSample::far_bound`]) by the same
    /// Lipschitz bound `far - 0.9981 D0` where that is more than half of `far`, else by half of
    /// it, whatever the direction.
    pub fn safe_step(&self, sample: &FlowSample, dir: &Vec3) -> f64 {
        // The planner keeps D0 in both readings (the paper field's streamlines keep
        // h = D*/D0 ≥ 1; the IFDS field's h = F knows no D0, the planner's band guard slides it
        // along the band): a step from outside a safety boundary also stops at it.
        let band = self.cfg.d0;
        let far = sample.far_bound.max(0.0);
        let mut len = (0.5 * far).max(far - band + BAND_SLACK * band);
        for c in &sample.contributions {
            let Some(d) = c.distance else { continue };
            let closing = -c.away.dot(dir);
            // From an obstacle's plane of symmetry z = z0 the obstacle lies inside the vertical
            // cylinder over its central cross-section, whose distance is convex if that section
            // is, equals D here and has the same (horizontal) gradient: the convex bound holds.
            let planar = sample.point.z == self.obstacles[c.index].center.z
                && self.obstacles[c.index]
                    .cross_section(sample.point.z)
                    .is_some_and(|w| w.exponents.iter().all(|&e| e >= 0.5));
            let convex = planar || self.is_convex(c.index);
            let outside = band > 0.0 && d > band - BAND_SLACK * band;
            if !convex && outside {
                // The distance is 1-Lipschitz: whatever the direction, a step this short ends
                // outside the band (a non-convex obstacle gives no better certificate).
                len = len.min(d - band + BAND_SLACK * band);
                continue;
            }
            if closing <= 0.0 {
                // Along or away from the nearest point: no bound from a convex obstacle; from a
                // non-convex one inside its band none either (the caller still checks the end
                // point, F ≥ 1), so a start on its surface can move off.
                continue;
            }
            let d = d.max(0.0);
            let bound = if !convex {
                0.5 * d
            } else if outside {
                // At most to the band (less a slack, so that a gap exactly 2 D0 wide, where
                // D - D0 → 0 at the pinch, is still passed in finite steps).
                (d - band + BAND_SLACK * band) / closing
            } else {
                0.5 * d / closing
            };
            len = len.min(bound);
        }
        len
    }

    /// Obstacle `k`'s `h`, normal, tangent and factors at `p`.
    fn contribution(
        &self,
        k: usize,
        p: &Vec3,
        vt: &Vec3,
        dg: f64,
        centre_gap: f64,
        memo: &mut ObstacleMemo,
    ) -> Option<Contribution> {
        let q = &self.obstacles[k];
        let cfg = &self.cfg;
        let surface = cfg.mode == Mode::Surface;
        // h, n̂, the gradient direction for the horizontal tangent, and the distance.
        // (h, n̂, distance, d_o: the IFDS centre distance)
        let (h, normal, distance, away, d_o) = match cfg.field {
            FieldKind::Paper => {
                let (d, n) = self.exact_distance(k, p, memo)?;
                (d / cfg.d0, n, Some(d), n, 0.0)
            }
            FieldKind::Ifds => {
                if surface && self.waterlines[k].is_none() {
                    return None;
                }
                let (gamma, g) = q.value_and_gradient(p);
                let g = self.project(g);
                let gn = g.norm();
                let radial = self
                    .project(p - q.center)
                    .try_normalize(0.0)
                    .unwrap_or(Vec3::x());
                let n = if gn > 0.0 && gn.is_finite() {
                    g / gn
                } else {
                    radial
                };
                let d_o = (p - q.center).norm();
                let circle = surface
                    && self.waterlines[k]
                        .is_some_and(|w| w.exponents == [1.0, 1.0] && w.axes[0] == w.axes[1]);
                let (distance, away) = if circle {
                    // A circular waterline: the bounding-circle gap is the distance.
                    (Some(centre_gap), radial)
                } else if centre_gap < (cfg.speed * cfg.step * 4.0).max(3.0 * cfg.d0) {
                    // Only near the obstacle is the exact distance needed (for the step bound).
                    let (d, a) = self.exact_distance(k, p, memo)?;
                    (Some(d), a)
                } else {
                    (None, n)
                };
                (gamma, n, distance, away, d_o)
            }
        };
        let approach = normal.dot(vt);
        let active = approach < 0.0;
        if !active {
            // Gated off: only h (for the weights) matters.
            return Some(Contribution {
                index: k,
                h,
                distance,
                normal,
                away,
                tangent: Vec3::zeros(),
                lambda: 0.0,
                repulsion: 0.0,
                tangential: 0.0,
                active,
                weight: 0.0,
                excess: 0.0,
            });
        }
        // Exponents, only for obstacles that act.
        let (rho, sigma) = match cfg.field {
            // ρ = ρ0 exp(1/(1-h)) → 0 on the boundary, → ρ0 far away (eq 42/44); ρ0 inside.
            FieldKind::Paper if h > 1.0 => {
                let e = (1.0 / (1.0 - h)).exp();
                (cfg.rho0 * e, cfg.sigma0 * e)
            }
            FieldKind::Paper => (cfg.rho0, cfg.sigma0),
            // ρ = ρ0 exp(1 - 1/(d_o d_g)); the exponents are 1/ρ, 1/σ (Yao et al. 2015).
            FieldKind::Ifds => {
                let e = (1.0 - 1.0 / (d_o * dg).max(1e-12)).exp();
                (1.0 / (cfg.rho0 * e), 1.0 / (cfg.sigma0 * e))
            }
        };
        let hh = h.max(0.05); // inside the obstacle h ≤ 0: keep a strong, finite push out
        let repulsion = hh.powf(-rho);
        let tangential = if sigma == rho {
            repulsion
        } else {
            hh.powf(-sigma)
        };
        let (tangent, lambda) = self.tangent(p, q, &normal, vt, approach, memo);
        Some(Contribution {
            index: k,
            h,
            distance,
            normal,
            away,
            tangent,
            lambda,
            repulsion,
            tangential,
            active,
            weight: 0.0,
            excess: 0.0,
        })
    }

    /// Obstacle `k`'s exact distance `D*` from `p` (its waterline's in surface mode) and the
    /// unit normal at the foot, warm-started from and updating `memo`.
    fn exact_distance(&self, k: usize, p: &Vec3, memo: &mut ObstacleMemo) -> Option<(f64, Vec3)> {
        if self.cfg.mode == Mode::Surface {
            let wl = self.waterlines[k].as_ref()?;
            if let Some((d, n)) = convex_distance_2d(wl, [p.x, p.y]) {
                // Outside a convex waterline no warm start is used (nor kept: a later general
                // search starts from its own scan).
                memo.warm = None;
                return Some((d, n));
            }
            let f = shortest_distance_2d(wl, [p.x, p.y], memo.warm.map(|w| w[0]));
            memo.warm = Some([f.param, 0.0]);
            Some((f.distance, f.normal))
        } else {
            let f = shortest_distance(&self.obstacles[k], p, memo.warm);
            memo.warm = Some(f.param);
            Some((f.distance, f.normal))
        }
    }

    /// The unit tangent `T̂` (eqs 49-53) and the saturation `λ` (eq 42).
    fn tangent(
        &self,
        p: &Vec3,
        q: &Superquadric,
        n: &Vec3,
        vt: &Vec3,
        approach: f64,
        memo: &mut ObstacleMemo,
    ) -> (Vec3, f64) {
        let c = self.cfg.speed;
        // Horizontal tangent t = (∂F/∂y, -∂F/∂x, 0) (eq 53 drops the minus); n̂ ∥ ∇F.
        let grad = if self.cfg.field == FieldKind::Ifds {
            self.project(q.gradient(p))
        } else {
            *n
        };
        let mut t = Vec3::new(grad.y, -grad.x, 0.0);
        let tn = t.norm();
        let t_hat = if tn > 1e-12 {
            t /= tn;
            t
        } else {
            Vec3::zeros()
        };
        let (tangent, floor) = match self.options.tangent {
            TangentRule::Horizontal => (t_hat, false),
            TangentRule::Improved => {
                // t_new = v_T - (v_Tᵀn̂)n̂, the projection on the tangent plane (eq 52, sign fixed).
                let t_new = vt - n * approach;
                let tnew_n = t_new.norm();
                let head_on = tnew_n < 1e-3 * c;
                // Side of t: agree with v_T; when head-on keep the previous side (or +1).
                let along = t_hat.dot(vt);
                let side = if !head_on && along.abs() > 1e-6 * c {
                    along.signum() as i8
                } else if memo.side != 0 {
                    memo.side
                } else {
                    1
                };
                memo.side = side;
                let th = t_hat * f64::from(side);
                let (l1, l2) = self.options.tangent_weights;
                let mut tt = if head_on || tnew_n == 0.0 {
                    th
                } else {
                    th * l1 + t_new * (l2 / tnew_n)
                };
                if tt.norm() < 1e-12 {
                    // Vertical normal (top of an obstacle in 3-D) with v_T ∥ n̂: any tangent.
                    tt = n.cross(&Vec3::x()).try_normalize(0.0).unwrap_or(Vec3::y());
                }
                (tt.normalize(), true)
            }
        };
        let lambda = match self.options.fixed_lambda {
            Some(l) => l,
            None => {
                // s = (v_Tᵀ T̂)(n̂ᵀ v_T), λ = clamp(s/λ0, -1, 1) (eq 42), with v_T in units of C.
                let s = tangent.dot(vt) * approach / (c * c);
                let l = (s / self.cfg.lambda0).clamp(-1.0, 1.0);
                if floor && approach < 0.0 {
                    // Head-on s → 0 and the flow would stall on the boundary: floor |λ| by the
                    // approach n̂ᵀv̂_T, which is continuous with the gate at n̂ᵀv_T = 0.
                    l.min(approach / c)
                } else {
                    l
                }
            }
        };
        (tangent, lambda)
    }
}

/// How far (as a fraction of D0) a step may reach into a safety band from outside it (0.95 mm at
/// D0 = 0.5 m: within the 1 mm the paths are held to, with room for rounding).
const BAND_SLACK: f64 = 0.0019;

/// The IFDS weights `w̃_k` (normalised `w_k = Π_{i≠k} (h_i - 1)/((h_k - 1) + (h_i - 1))`), with h
/// clamped to ≥ 1 first (negative weights otherwise).
fn normalised_weights(contributions: &mut [Contribution]) {
    let eps = 1e-12;
    for c in contributions.iter_mut() {
        // Stored inverted: (h_i - 1)/((h_k - 1) + (h_i - 1)) = 1/(1 + (h_k - 1)/(h_i - 1)).
        c.excess = 1.0 / (c.h.max(1.0) - 1.0 + eps);
    }
    for k in 0..contributions.len() {
        let hk = 1.0 / contributions[k].excess;
        // Π over all i, the i = k factor (1 + 1) divided out: one division per obstacle.
        let prod: f64 = contributions
            .iter()
            .map(|ci| 1.0 + hk * ci.excess)
            .product();
        contributions[k].weight = 2.0 / prod;
    }
    let sum: f64 = contributions.iter().map(|c| c.weight).sum();
    if sum > 0.0 {
        contributions.iter_mut().for_each(|c| c.weight /= sum);
    }
}

/// Disturbed velocity `v̄ = Σ w̃_k P_k v_T` (eq 43 with the IFDS weights); `v_T` where nothing
/// acts.
fn disturbed_velocity(vt: &Vec3, contributions: &[Contribution]) -> Vec3 {
    let mut velocity = Vec3::zeros();
    let mut total_w = 0.0;
    for c in contributions {
        total_w += c.weight;
        let vk = if c.active {
            // P_k v_T = v_T - n̂ (n̂ᵀv_T)/h^ρ + λ T̂ (n̂ᵀv_T)/h^σ
            let nv = c.normal.dot(vt);
            vt - c.normal * (nv * c.repulsion) + c.tangent * (c.lambda * nv * c.tangential)
        } else {
            *vt
        };
        velocity += vk * c.weight;
    }
    if contributions.is_empty() || total_w == 0.0 {
        *vt
    } else {
        velocity
    }
}

/// The nearest vector to `v` with `v·n_k ≥ 0` for every unit normal `n_k`: the projection on a
/// polyhedral cone, found among its candidates (`v` itself, its projections on each face and on
/// each pair of faces' common edge, and zero) as the nearest that is feasible.
pub fn no_approach(v: Vec3, normals: &[Vec3]) -> Vec3 {
    let tol = -1e-12 * (1.0 + v.norm());
    let feasible = |w: &Vec3| normals.iter().all(|n| n.dot(w) >= tol);
    if feasible(&v) {
        return v;
    }
    let mut best = (v.norm_squared(), Vec3::zeros());
    let mut consider = |w: Vec3| {
        let d = (v - w).norm_squared();
        if d < best.0 && feasible(&w) {
            best = (d, w);
        }
    };
    for (i, n) in normals.iter().enumerate() {
        let vn = v.dot(n);
        if vn < 0.0 {
            consider(v - n * vn);
        }
        for m in &normals[i + 1..] {
            if let Some(l) = n.cross(m).try_normalize(1e-12) {
                consider(l * l.dot(&v));
            }
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_approach_projects_on_the_cone() {
        let (nx, ny) = (Vec3::x(), Vec3::y());
        // Feasible: unchanged.
        let v = Vec3::new(1.0, 2.0, 0.0);
        assert_eq!(no_approach(v, &[nx, ny]), v);
        // One face violated: its normal component removed.
        assert_eq!(
            no_approach(Vec3::new(-1.0, 2.0, 0.0), &[nx, ny]),
            Vec3::new(0.0, 2.0, 0.0)
        );
        // Into a concave corner (normals 90° apart, both violated): zero.
        assert_eq!(
            no_approach(Vec3::new(-1.0, -2.0, 0.0), &[nx, ny]),
            Vec3::zeros()
        );
        // Normals 60° apart, v along one face but into the other: slides along the edge ray.
        let n2 = Vec3::new(0.5, 0.75f64.sqrt(), 0.0);
        let w = no_approach(Vec3::new(0.2, -1.0, 0.0), &[nx, n2]);
        assert!(nx.dot(&w) >= -1e-12 && n2.dot(&w) >= -1e-12, "{w:?}");
        // In 3-D the edge of two faces: v = (-1, -1, 1) with walls x ≥ 0, y ≥ 0 keeps its z.
        let w = no_approach(Vec3::new(-1.0, -1.0, 1.0), &[nx, ny]);
        assert!((w - Vec3::z()).norm() < 1e-12, "{w:?}");
    }

    fn ifds_sphere() -> FlowField {
        let cfg = PlannerConfig {
            field: FieldKind::Ifds,
            ..PlannerConfig::default()
        };
        FlowField::new(
            vec![Superquadric::sphere(Vec3::new(20.0, 20.0, 0.0), 5.0)],
            Vec3::new(40.0, 40.0, 0.0),
            &cfg,
        )
        .unwrap()
        .with_options(FieldOptions {
            tangent: TangentRule::Horizontal,
            fixed_lambda: Some(1.0),
            ..FieldOptions::default()
        })
    }

    #[test]
    fn ifds_reproduces_published_values() {
        let f = ifds_sphere();
        let mut m = FlowMemo::default();
        let v = f.velocity(&Vec3::new(10.0, 12.0, 0.0), &mut m);
        assert!(
            (v - Vec3::new(0.653206, -0.018321, 0.0)).norm() < 1e-6,
            "{v:?}"
        );
        let v = f.velocity(&Vec3::new(15.0, 19.0, 0.0), &mut m);
        assert!(
            (v - Vec3::new(0.087662, -0.373872, 0.0)).norm() < 1e-6,
            "{v:?}"
        );
    }

    #[test]
    fn saturation_pushes_along_the_side_that_agrees_with_vt() {
        // Approach (n̂ᵀv_T < 0) with T̂ᵀv_T > 0 gives λ = -1 and a push along +T̂.
        let cfg = PlannerConfig::default();
        let f = FlowField::new(
            vec![Superquadric::sphere(Vec3::new(10.0, 10.0, 0.0), 3.0)],
            Vec3::new(20.0, 20.0, 0.0),
            &cfg,
        )
        .unwrap();
        let mut m = FlowMemo::default();
        let s = f.sample(&Vec3::new(5.0, 7.0, 0.0), &mut m);
        let c = s.contributions[0];
        assert!(c.active);
        assert!(c.tangent.dot(&s.target) > 0.0);
        assert_eq!(c.lambda, -1.0);
        let push = c.tangent * (c.lambda * c.normal.dot(&s.target) * c.tangential);
        assert!(push.dot(&c.tangent) > 0.0);
    }

    #[test]
    fn normal_component_vanishes_on_the_boundary() {
        let cfg = PlannerConfig::default();
        let q = Superquadric::sphere(Vec3::new(10.0, 10.0, 0.0), 3.0);
        let f = FlowField::new(vec![q], Vec3::new(20.0, 20.0, 0.0), &cfg).unwrap();
        for k in 0..36 {
            let a = k as f64 * std::f64::consts::PI / 18.0;
            let p = Vec3::new(10.0 + 3.5 * a.cos(), 10.0 + 3.5 * a.sin(), 0.0);
            let mut m = FlowMemo::default();
            let s = f.sample(&p, &mut m);
            let n = s.contributions[0].normal;
            if n.dot(&s.target) >= 0.0 {
                // Departing: the gate leaves the flow as it is.
                assert_eq!(s.velocity, s.target);
                continue;
            }
            assert!(
                n.dot(&s.velocity).abs() < 1e-9,
                "angle {a}: {}",
                n.dot(&s.velocity)
            );
        }
    }
}
