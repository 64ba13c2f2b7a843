//! Streamline integration of the flow field: the planned path (§4.2), made complete by a global
//! guide.
//!
//! **The streamline.** `ξ_{k+1} = ξ_k + s_k v̄(ξ_k)/‖v̄‖` (the paper's "recursive integration"),
//! one named step after another (`Streamline::run`): sample the field, guard the velocity
//! inside overlapping safety bands, watch the progress, choose the step, certify it, advance.
//! The step `s_k` adapts (`StepControl`): it grows with the clearance (far from every obstacle
//! the flow is nearly straight) and by at most a factor of two a step, and shrinks with the
//! curvature, so that the flow turns by at most [`TURN`] rad a step; it is never shorter than
//! `C Δt` (the configured step) unless the certificate says so. The certificate is
//! [`FlowField::safe_step`]: along or away from a convex obstacle freely, towards one no farther
//! than its safety band `D0` (or half-way to its surface from inside the band), so no step can
//! reach a surface: in discrete time, not only in the limit, every point and every segment stays
//! outside (F ≥ 1), and outside the bands it started outside. Only the obstacles that can act
//! are evaluated: those within the culling radius ([`DEFAULT_CULL_RADIUS`] unless the field sets
//! its own, [`crate::flow::FieldOptions::cull_radius`]), through the field's grid index on large
//! scenes. The output is cut into pieces of at most
//! `[planner] spacing` ([`resample`]): the same polyline, a point at least every 0.1 m by
//! default, as every host has seen it.
//!
//! **Completeness.** When the streamline is caught — the speed vanishes, it creeps (many steps
//! without getting closer), or it loops (many metres without getting closer) — a global guide
//! takes over: a bidirectional A* on a 0.1 m grid of the D0-grown waterline
//! ([`GUIDE_CELL`], module `guide`), whose path becomes the flow's sub-goals: at each step the
//! flow heads for the farthest node of the guide's path it can see (every grid node on the
//! straight line free), so the path stays a streamline, smooth, and goes where the search says
//! there is water. A grid rather than a visibility graph because the grown waterlines of
//! superquadrics are curves, not polygons, and because a lazily classified grid costs only what
//! the search explores; rather than Bug2/TangentBug because boundary following is complete only
//! with an exact boundary and the return-to-hit-point test, and a streamline that follows a
//! band at finite steps cannot provide either (the earlier Bug-style escape failed exactly
//! there: a pier followed the wrong way, a notch between two boxes). The grid is complete up to
//! its cell: a gap it misses is narrower than `2 D0 + √2 · 0.1 m`.
//!
//! **Local escape first.** Most catches are a pocket the flow ran into, not a maze: before the
//! global search the guide tries (up to [`MAX_LOCAL`] times a plan) a one-sided search on the
//! coarse grid from where the streamline is, which stops at the first node `LOCAL_GAIN · D0`
//! nearer the goal than the streamline has ever come, within `LOCAL_BUDGET` expansions (a
//! weighted A* leaning harder on its heuristic than the global search: any way out will do).
//! Its path is
//! followed like the global one; at its end the flow heads for the goal again. It costs the
//! pocket, not the way to the goal. It changes nothing about completeness: when it finds no such
//! node (budget spent, region exhausted), when its limit is used up, or when the streamline is
//! caught again after the limit, the global search decides, as before.
//!
//! **Honest failure.** When the search runs out of water on one side, the start or the goal is
//! enclosed: the plan stops there with `unreachable: the goal is enclosed by obstacles ...`,
//! naming the obstacles that block the rim of the enclosed region ([`Stall::enclosing`]). One
//! expansion from each end in turn makes that cost at most twice the enclosed region. In 3d mode
//! the guide searches the water plane; when the plane has no path, the flow is sent over the
//! obstacles (up to above the highest, across, down to the goal): every obstacle centred on the
//! plane lies inside the vertical cylinder over its waterline, so that route keeps D0 from all.

mod guide;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::flow::{FieldOptions, FlowField, FlowMemo, FlowSample, DEFAULT_CULL_RADIUS};
use crate::metrics::{path_metrics, PathMetrics};
use crate::scenario::Mode;
use crate::Vec3;
use guide::{GuideGrid, Search};
pub use guide::{COARSE_CELL, GUIDE_CELL};

/// Where and why the integration gave up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stall {
    /// The point, m.
    pub at: Vec3,
    /// What happened ("unreachable: the goal is enclosed by obstacles 3 (pier), 7 (cone)",
    /// "non-finite velocity", "step limit reached", ...).
    pub reason: String,
    /// The obstacles enclosing the start or the goal (indices, ascending) when unreachable.
    #[serde(default)]
    pub enclosing: Vec<usize>,
}

/// A planned path and its figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The path, start first, m.
    pub points: Vec<Vec3>,
    /// Whether the goal was reached within the tolerance.
    pub reached: bool,
    /// Why not, where not.
    pub stall: Option<Stall>,
    /// Length, smoothness, clearance, steps, planning time.
    pub metrics: PathMetrics,
    /// How many times the global guide was called.
    pub escapes: usize,
}

/// Plans from `start` through `field` (the start is projected into the planning space).
pub fn plan(field: &FlowField, start: Vec3) -> Plan {
    let t0 = Instant::now();
    let (points, reached, stall, escapes) = integrate(field, field.project(start));
    let planning_time_s = t0.elapsed().as_secs_f64();
    let mut metrics = path_metrics(&points, field.obstacles());
    metrics.planning_time_s = planning_time_s;
    Plan {
        points,
        reached,
        stall,
        metrics,
        escapes,
    }
}

/// Plans without computing the metrics (the timed part of [`plan`]): the points (resampled at
/// `[planner] spacing`), whether the goal was reached, the stall, and the guide calls.
///
/// A field without a culling radius is integrated with [`DEFAULT_CULL_RADIUS`] (only the
/// obstacles that can act are evaluated; the bound on what that changes is at
/// [`crate::flow::FieldOptions::cull_radius`]).
pub fn integrate(field: &FlowField, start: Vec3) -> (Vec<Vec3>, bool, Option<Stall>, usize) {
    let culled;
    let field = if field.options().cull_radius.is_none() {
        culled = field.clone().with_options(FieldOptions {
            cull_radius: Some(DEFAULT_CULL_RADIUS),
            ..field.options().clone()
        });
        &culled
    } else {
        field
    };
    let mut run = Streamline::new(field, start);
    let stall = run.run();
    let points = resample(&run.points, field.config().spacing);
    (points, stall.is_none(), stall, run.escapes)
}

/// Largest turn of the flow's direction over one step, rad.
pub const TURN: f64 = 0.12;

/// A step may be up to `C Δt` plus this many times the clearance.
pub const CLEARANCE_GAIN: f64 = 2.0;

/// Most guide calls in one plan (a streamline that cannot follow its guide gives up).
const MAX_GUIDES: usize = 12;

/// Most local escapes in one plan (then only the global search guides).
pub const MAX_LOCAL: usize = 4;

/// A local escape ends this many `D0` nearer the goal than the streamline has come (3 m at the
/// harbour scenes' 0.5 m, 1.5 m at Table 1's 0.25 m: a pocket is measured in safety distances;
/// 3 m on Table 1 cost a fifth more on its 200-node scenes and made the paths no shorter).
const LOCAL_GAIN: f64 = 6.0;

/// Most nodes a local escape expands before the global search takes over.
const LOCAL_BUDGET: usize = 400;

/// Steps without getting closer to the target after which the streamline counts as creeping.
const CREEP_STEPS: usize = 60;

/// Metres travelled without getting closer to the target after which the streamline counts as
/// looping (at least this, and 20 D0).
const LOOP_LENGTH: f64 = 10.0;

/// The integration's state: where it is, what it heads for, what it has seen.
struct Streamline<'a> {
    field: &'a FlowField,
    goal: Vec3,
    p: Vec3,
    points: Vec<Vec3>,
    memo: FlowMemo,
    sample: FlowSample,
    step: StepControl,
    progress: Progress,
    /// The sub-goals being followed, if the guide was called.
    guide: Option<Follow>,
    /// The guide's coarse and fine grids (each built on first use, reused by later calls).
    grids: [Option<GuideGrid<'a>>; 2],
    escapes: usize,
    /// Whether only the fine grid guides (after a coarse path could not be followed).
    fine_only: bool,
    /// Local escapes tried.
    locals: usize,
    /// The nearest the streamline has come to the goal, m.
    best_goal: f64,
    near: Vec<usize>,
    /// Where the last step went nowhere, and its target.
    stuck: Option<(Vec3, Vec3)>,
}

impl<'a> Streamline<'a> {
    fn new(field: &'a FlowField, start: Vec3) -> Self {
        Self {
            field,
            goal: field.goal(),
            p: start,
            points: {
                let mut v = Vec::with_capacity(256);
                v.push(start);
                v
            },
            memo: FlowMemo::default(),
            sample: FlowSample::default(),
            step: StepControl::default(),
            progress: Progress::default(),
            guide: None,
            grids: [None, None],
            escapes: 0,
            fine_only: false,
            locals: 0,
            best_goal: (field.goal() - start).norm(),
            near: Vec::new(),
            stuck: None,
        }
    }

    /// Integrates until the goal (`None`) or a stall (where and why).
    fn run(&mut self) -> Option<Stall> {
        let cfg = self.field.config();
        for _ in 0..cfg.max_steps {
            let dgoal = (self.goal - self.p).norm();
            if dgoal <= cfg.goal_tolerance {
                return None;
            }
            let target = self.target();
            // The last step went nowhere from here towards the same target: the field (whose
            // memory settled in that sample) would repeat it, and the progress watch would
            // count it until caught. Caught now.
            let stuck = self.stuck == Some((self.p, target));
            self.stuck = None;
            if !stuck {
                self.field
                    .sample_towards(&self.p, &target, &mut self.memo, &mut self.sample);
            }
            let v = band_guard(self.field, &self.sample);
            if !v.iter().all(|c| c.is_finite()) {
                return Some(stall(self.p, "non-finite velocity"));
            }
            let dtarget = (target - self.p).norm();
            if stuck || self.progress.caught(v.norm() / cfg.speed, cfg.d0) {
                if let Err(s) = self.escape() {
                    return Some(s);
                }
                continue;
            }
            let Some(dir) = v.try_normalize(1e-12) else {
                self.progress.update(dtarget, 0.0);
                self.stuck = Some((self.p, target));
                continue;
            };
            let len = self
                .step
                .length(self.field, &self.sample, &dir, dtarget.min(dgoal));
            let len = self.certify(&dir, len);
            if len == 0.0 {
                self.stuck = Some((self.p, target));
            }
            self.advance(dir, len);
            self.progress.update((target - self.p).norm(), len);
        }
        Some(stall(self.p, "step limit reached"))
    }

    /// The point the flow heads for: the goal, or the guide's current sub-goal.
    fn target(&mut self) -> Vec3 {
        if let Some(f) = &mut self.guide {
            let grid = f.grid.and_then(|g| self.grids[g].as_mut());
            if f.advance(&self.p, grid, self.field.config().d0) {
                self.progress.reset();
            }
            let last = f.path.len() - 1;
            if !(f.local && f.index == last && (f.path[last] - self.p).norm() < 0.5) {
                return f.path[f.index];
            }
            // At the end of a local escape: on to the goal.
            self.guide = None;
            self.progress.reset();
        }
        self.goal
    }

    /// Shortens a step of `len` along `dir` to what [`FlowField::safe_step`] certifies, and
    /// halves it while its end would lie inside an obstacle (F < 1).
    fn certify(&mut self, dir: &Vec3, len: f64) -> f64 {
        let field = self.field;
        let band = field.config().d0;
        // The culled obstacles bound the step by the culling radius: look as far as the step
        // wants to go (beyond the band) for a better bound, where the sample's is too short.
        if len > self.sample.far_bound - band {
            let far = field.far_bound_within(&self.sample, len + band, &mut self.near);
            self.sample.far_bound = far;
        }
        let mut len = len.min(field.safe_step(&self.sample, dir));
        // The step is shorter than the bound on every obstacle without an exact distance
        // (`far_bound`, which `safe_step` keeps it below): only an obstacle whose exact
        // distance is no more than the step can hold its end.
        let sample = &self.sample;
        let inside = |x: &Vec3, len: f64| {
            sample.contributions.iter().any(|c| {
                let q = &field.obstacles()[c.index];
                // Bounding-sphere test first: F is only evaluated where it can be < 1.
                c.distance.is_some_and(|d| d <= len)
                    && (x - q.center).norm_squared() < q.bounding_radius().powi(2)
                    && q.value(x) < 1.0
            })
        };
        for _ in 0..40 {
            if !inside(&field.project(self.p + dir * len), len) {
                return len;
            }
            len *= 0.5;
        }
        0.0
    }

    /// Moves `len` along `dir` and records the point.
    fn advance(&mut self, dir: Vec3, len: f64) {
        self.p = self.field.project(self.p + dir * len);
        self.best_goal = self.best_goal.min((self.goal - self.p).norm());
        self.step.taken(dir, len);
        self.points.push(self.p);
    }

    /// Calls the guide from here: sub-goals to follow, or the reason there are none.
    fn escape(&mut self) -> Result<(), Stall> {
        self.escapes += 1;
        self.progress.reset();
        self.step = StepControl::default();
        if self.escapes > MAX_GUIDES {
            return Err(stall(
                self.p,
                "trapped: the streamline could not follow the guide",
            ));
        }
        let flat = Vec3::new(self.p.x, self.p.y, 0.0);
        // A streamline caught while following a coarse path (whose moves can graze a band
        // between free nodes) is guided on the fine grid from then on.
        if self
            .guide
            .as_ref()
            .is_some_and(|f| f.grid == Some(0) && !f.local)
        {
            self.fine_only = true;
        }
        if !self.fine_only && self.locals < MAX_LOCAL {
            // First a local escape on the coarse grid: out of the pocket to a node LOCAL_GAIN D0
            // nearer the goal than the streamline has been.
            self.locals += 1;
            if !self.grids[0].as_ref().is_some_and(|g| g.covers(&flat)) {
                self.grids[0] = Some(GuideGrid::new(self.field, COARSE_CELL, &[flat, self.goal]));
            }
            let grid = self.grids[0].as_mut().expect("built above");
            let within = self.best_goal - LOCAL_GAIN * self.field.config().d0;
            if within > 0.0 {
                if let Some(path) = grid.escape(&flat, &self.goal, within, LOCAL_BUDGET) {
                    self.guide = Some(Follow {
                        local: true,
                        ..Follow::along(path, Some(0))
                    });
                    return Ok(());
                }
            }
        }
        let mut enclosed = None;
        let first = usize::from(self.fine_only);
        for (g, cell) in [COARSE_CELL, GUIDE_CELL]
            .into_iter()
            .enumerate()
            .skip(first)
        {
            if !self.grids[g]
                .as_ref()
                .is_some_and(|grid| grid.covers(&flat))
            {
                self.grids[g] = Some(GuideGrid::new(self.field, cell, &[flat, self.goal]));
            }
            let grid = self.grids[g].as_mut().expect("built above");
            match grid.search(&flat, &self.goal) {
                Search::Path(path) => {
                    self.guide = Some(Follow::along(path, Some(g)));
                    return Ok(());
                }
                Search::Enclosed {
                    goal_side,
                    obstacles,
                } => enclosed = Some((goal_side, obstacles)),
            }
        }
        let (goal_side, obstacles) = enclosed.expect("both grids searched");
        if self.field.config().mode == Mode::ThreeD {
            // Over the obstacles, from wherever the streamline is (again, if it was caught on
            // the way: every call counts against the limit).
            self.guide = Some(Follow::along(over_the_top(self.field, &self.p), None));
            return Ok(());
        }
        Err(self.unreachable(goal_side, obstacles))
    }

    /// The stall of an enclosed start or goal, naming the obstacles.
    fn unreachable(&self, goal_side: bool, obstacles: Vec<usize>) -> Stall {
        let which = if goal_side { "goal" } else { "start" };
        let names: Vec<String> = obstacles
            .iter()
            .map(|&k| format!("{k} ({})", self.field.obstacles()[k].label))
            .collect();
        let reason = if names.is_empty() {
            format!("unreachable: no free water within D0 of the {which}")
        } else {
            format!(
                "unreachable: the {which} is enclosed by obstacle{} {} (no path keeps D0 = {} m)",
                if names.len() > 1 { "s" } else { "" },
                names.join(", "),
                self.field.config().d0
            )
        };
        Stall {
            at: self.p,
            reason,
            enclosing: obstacles,
        }
    }
}

/// 3d mode's route over the obstacles: straight up from `p` to above the highest obstacle
/// (plus 2 D0), across to above the goal, down to the goal.
fn over_the_top(field: &FlowField, p: &Vec3) -> Vec<Vec3> {
    let d0 = field.config().d0;
    let top = field
        .obstacles()
        .iter()
        .map(|q| q.center.z - q.axes.z)
        .fold(0.0, f64::min)
        - 2.0 * d0;
    let g = field.goal();
    vec![Vec3::new(p.x, p.y, top), Vec3::new(g.x, g.y, top), g]
}

/// A guide's sub-goal nearer than this (m) is moved on along the path while the nodes ahead
/// are in sight.
const LOOK_AHEAD: f64 = 2.0;

/// Sub-goals being followed.
struct Follow {
    path: Vec<Vec3>,
    /// The current sub-goal.
    index: usize,
    /// The guide grid (0 coarse, 1 fine) whose path this is (sub-goals advance by sight), or
    /// `None` for a few waypoints (they advance when near).
    grid: Option<usize>,
    /// A local escape's path (it ends short of the goal: from its end the flow heads for the
    /// goal again).
    local: bool,
}

impl Follow {
    fn along(path: Vec<Vec3>, grid: Option<usize>) -> Self {
        Self {
            path,
            index: 0,
            grid,
            local: false,
        }
    }

    /// Moves the sub-goal on: past every node within reach of `p`, then (grid paths), once the
    /// sub-goal is nearer than [`LOOK_AHEAD`], ahead while the next nodes are in sight (a
    /// sub-goal farther away is headed for as it is: no sight lines are drawn every step).
    /// Returns whether it moved.
    fn advance(&mut self, p: &Vec3, grid: Option<&mut GuideGrid<'_>>, d0: f64) -> bool {
        let before = self.index;
        let last = self.path.len() - 1;
        let reach = if self.grid.is_some() {
            0.5
        } else {
            d0.max(0.5)
        };
        while self.index < last && (self.path[self.index] - p).norm() < reach {
            self.index += 1;
        }
        if let Some(g) = grid.filter(|_| (self.path[self.index] - p).norm() < LOOK_AHEAD) {
            // Look ahead in strides of eight nodes, a few strides a step, up to 12 m away.
            let stride = 8;
            for _ in 0..4 {
                let next = (self.index + stride).min(last);
                if next == self.index
                    || (self.path[next] - p).norm() > 12.0
                    || !g.visible(p, &self.path[next])
                {
                    break;
                }
                self.index = next;
            }
        }
        self.index != before
    }
}

/// The step length: grows with the clearance, shrinks with the curvature.
#[derive(Clone, Copy, Debug, Default)]
struct StepControl {
    /// The previous step's direction and length, m.
    previous: Option<(Vec3, f64)>,
}

impl StepControl {
    /// The next step along `dir`, m (before the certificate): `C Δt` plus half the clearance
    /// beyond the safety band, at most twice the previous step, at most the step over which the
    /// flow would turn by [`TURN`] at the curvature just seen, at least `C Δt`, at most `limit`.
    fn length(&self, field: &FlowField, sample: &FlowSample, dir: &Vec3, limit: f64) -> f64 {
        let cfg = field.config();
        let ds = cfg.speed * cfg.step;
        let clear = sample.clearance_bound.min(1e6);
        let mut len = ds + CLEARANCE_GAIN * clear.max(0.0);
        match self.previous {
            None => len = ds,
            Some((prev, prev_len)) => {
                len = len.min(2.0 * prev_len.max(ds));
                let turn = angle_between(&prev, dir);
                if turn > 1e-9 {
                    // Curvature κ = turn / previous length; a step of TURN/κ turns by TURN.
                    len = len.min(TURN * prev_len / turn);
                }
            }
        }
        len.max(ds).min(limit.max(0.0))
    }

    fn taken(&mut self, dir: Vec3, len: f64) {
        if len > 0.0 {
            self.previous = Some((dir, len));
        }
    }
}

/// The angle between two unit vectors, rad: `2 asin(c/2)` of their chord `c`, by its series
/// where the angle is small (the common case, a step's turn; within 1e-12 rad), else by `acos`.
fn angle_between(a: &Vec3, b: &Vec3) -> f64 {
    let c2 = (a - b).norm_squared();
    if c2 < 0.01 {
        // 2 asin(c/2) = c (1 + c²/24 + 3c⁴/640 + 5c⁶/7168 + 35c⁸/294912 + …), c < 0.1.
        let c = c2.sqrt();
        c * (1.0
            + c2 * (1.0 / 24.0
                + c2 * (3.0 / 640.0 + c2 * (5.0 / 7168.0 + c2 * (35.0 / 294_912.0)))))
    } else {
        a.dot(b).clamp(-1.0, 1.0).acos()
    }
}

/// Watches the distance to the target: caught when the speed vanishes, or after too many steps
/// or metres without getting closer.
#[derive(Clone, Copy, Debug)]
struct Progress {
    best: f64,
    stale_steps: usize,
    stale_length: f64,
    slow: usize,
}

impl Default for Progress {
    fn default() -> Self {
        Self {
            best: f64::INFINITY,
            stale_steps: 0,
            stale_length: 0.0,
            slow: 0,
        }
    }
}

impl Progress {
    fn reset(&mut self) {
        *self = Self::default();
    }

    fn update(&mut self, distance: f64, moved: f64) {
        if distance < self.best - 1e-3 {
            self.best = distance;
            self.stale_steps = 0;
            self.stale_length = 0.0;
        } else {
            self.stale_steps += 1;
            self.stale_length += moved;
        }
    }

    /// Whether the streamline is caught, given its speed in units of `C`.
    fn caught(&mut self, speed: f64, d0: f64) -> bool {
        if speed < 1e-3 {
            self.slow += 1;
        } else {
            self.slow = 0;
        }
        self.slow > 3
            || self.stale_steps > CREEP_STEPS
            || self.stale_length > LOOP_LENGTH.max(20.0 * d0)
    }
}

/// The polyline `points` with each segment cut into equal pieces no longer than `spacing` (m):
/// the same path, points at most `spacing` apart (`spacing = 0`: unchanged).
pub fn resample(points: &[Vec3], spacing: f64) -> Vec<Vec3> {
    if spacing <= 0.0 || points.len() < 2 {
        return points.to_vec();
    }
    // Each segment's number of pieces, then the pieces (the points k/n of the way along).
    let pieces: Vec<usize> = points
        .windows(2)
        .map(|w| ((w[1] - w[0]).norm() / spacing).ceil() as usize)
        .collect();
    let mut out = Vec::with_capacity(pieces.iter().sum::<usize>() + 1);
    out.push(points[0]);
    for (w, &n) in points.windows(2).zip(&pieces) {
        if n == 0 {
            continue;
        }
        let (a, d) = (w[0], w[1] - w[0]);
        let step = 1.0 / n as f64;
        out.extend((1..n).map(|k| a + d * (k as f64 * step)));
        out.push(w[1]);
    }
    out
}

/// The field's velocity, kept from approaching any obstacle whose safety band `D < D0` the
/// point is inside, and slowed in its approach to one it is near.
///
/// One obstacle's `P_k` already turns the paper field's flow away inside its band; where two
/// bands overlap (a concave corner between touching boxes) their weights share and one's
/// tangential push can drive the streamline into the other, creeping towards its surface in
/// ever shorter steps; and the IFDS field's `h = F` knows no band at all. The velocity is
/// therefore projected onto the cone of directions that approach none of the bands it is in
/// ([`crate::flow::no_approach`]; in a corner that is zero, a stall the guide takes over from),
/// and, within `D0` of a band, its approach is held to `-n̂ᵀv ≤ C (D - D0)/D0` (a barrier: the
/// distance to the band shrinks at most geometrically, so the streamline bends onto the band
/// instead of stepping into it and out again).
fn band_guard(field: &FlowField, sample: &FlowSample) -> Vec3 {
    let cfg = field.config();
    let d0 = cfg.d0;
    let mut v = sample.velocity;
    let mut guard = [Vec3::zeros(); 8];
    let mut n = 0;
    for c in &sample.contributions {
        let Some(d) = c.distance else { continue };
        let normal = field.project(c.away);
        if d < d0 {
            if n < guard.len() {
                guard[n] = normal;
                n += 1;
            }
        } else if d < 2.0 * d0 {
            let floor = -cfg.speed * (d - d0) / d0;
            let vn = normal.dot(&v);
            if vn < floor {
                v += normal * (floor - vn);
            }
        }
    }
    if n == 0 {
        v
    } else {
        field.project(crate::flow::no_approach(v, &guard[..n]))
    }
}

fn stall(at: Vec3, reason: &str) -> Stall {
    Stall {
        at,
        reason: reason.to_string(),
        enclosing: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacle::Superquadric;
    use crate::scenario::{FieldKind, PlannerConfig};

    fn field(obs: Vec<Superquadric>, goal: Vec3, field: FieldKind) -> FlowField {
        let cfg = PlannerConfig {
            field,
            ..PlannerConfig::default()
        };
        FlowField::new(obs, goal, &cfg).unwrap()
    }

    #[test]
    fn angle_between_matches_acos() {
        for k in 0..2000 {
            let t = 3.2 * f64::from(k) / 2000.0;
            let (a, b) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(t.cos(), t.sin(), 0.0));
            let want = a.dot(&b).clamp(-1.0, 1.0).acos();
            // acos itself is only good to ~1e-8 near 0 (its slope is unbounded there): compare
            // with the angle put in.
            let got = angle_between(&a, &b);
            let angle = t.min(2.0 * std::f64::consts::PI - t);
            assert!((got - angle).abs() < 1e-7, "{t}: {got} vs {want}");
            if t < 0.1 {
                assert!((got - t).abs() < 1e-14, "{t}: {got}");
            }
        }
    }

    #[test]
    fn free_space_is_a_straight_line() {
        let f = field(vec![], Vec3::new(10.0, 5.0, 0.0), FieldKind::Paper);
        let p = plan(&f, Vec3::zeros());
        assert!(p.reached);
        assert!(p.metrics.smoothness < 1e-9);
        assert!((p.metrics.length - 125f64.sqrt()).abs() < 0.5);
    }

    #[test]
    fn head_on_sphere_is_passed() {
        for kind in [FieldKind::Paper, FieldKind::Ifds] {
            let q = Superquadric::sphere(Vec3::new(10.0, 10.0, 0.0), 3.0);
            let f = field(vec![q.clone()], Vec3::new(20.0, 20.0, 0.0), kind);
            let p = plan(&f, Vec3::zeros());
            assert!(p.reached, "{kind:?}: {:?}", p.stall);
            assert!(p.points.iter().all(|x| q.value(x) >= 1.0));
        }
    }

    #[test]
    fn long_steps_never_jump_a_thin_wall() {
        // A 0.2 m thick box wall across the way, and 3 m steps: checking only the end points
        // would let a step land beyond the wall; the safe step keeps every segment clear.
        let wall = Superquadric::new(
            "wall",
            Vec3::new(10.0, 10.0, 0.0),
            Vec3::new(0.1, 4.0, 1.0),
            Vec3::new(10.0, 10.0, 10.0),
        );
        for kind in [FieldKind::Paper, FieldKind::Ifds] {
            let cfg = PlannerConfig {
                field: kind,
                step: 3.0,
                ..PlannerConfig::default()
            };
            let f = FlowField::new(vec![wall.clone()], Vec3::new(20.0, 10.0, 0.0), &cfg).unwrap();
            let p = plan(&f, Vec3::new(0.0, 10.5, 0.0));
            assert!(p.reached, "{kind:?}: {:?}", p.stall);
            for w in p.points.windows(2) {
                for j in 0..=16 {
                    let x = w[0] + (w[1] - w[0]) * (j as f64 / 16.0);
                    assert!(
                        wall.value(&x) >= 1.0,
                        "{kind:?}: segment through the wall at {x:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn sphere_pocket_is_escaped() {
        // A U of overlapping spheres opening towards the start, the goal behind it.
        let mut obs = Vec::new();
        for k in -3..=3 {
            obs.push(Superquadric::sphere(
                Vec3::new(15.0, 10.0 + 1.5 * k as f64, 0.0),
                1.5,
            ));
        }
        for k in 1..=3 {
            obs.push(Superquadric::sphere(
                Vec3::new(15.0 - 1.5 * k as f64, 5.5, 0.0),
                1.5,
            ));
            obs.push(Superquadric::sphere(
                Vec3::new(15.0 - 1.5 * k as f64, 14.5, 0.0),
                1.5,
            ));
        }
        for kind in [FieldKind::Paper, FieldKind::Ifds] {
            let f = field(obs.clone(), Vec3::new(25.0, 10.0, 0.0), kind);
            let p = plan(&f, Vec3::new(5.0, 10.0, 0.0));
            assert!(p.reached, "{kind:?}: {:?}", p.stall);
            for x in &p.points {
                assert!(
                    obs.iter().all(|q| q.value(x) >= 1.0),
                    "{kind:?} inside at {x:?}"
                );
            }
        }
    }
}

#[cfg(test)]
mod trap_tests {
    //! The two traps of issue 10 and an enclosed goal, in both fields and both modes.
    use super::*;
    use crate::obstacle::Superquadric;
    use crate::scenario::{FieldKind, PlannerConfig};

    fn rounded_box(x: f64, y: f64, a: f64, b: f64) -> Superquadric {
        Superquadric::new(
            "rounded box",
            Vec3::new(x, y, 0.0),
            Vec3::new(a, b, 2.0),
            Vec3::new(4.0, 4.0, 10.0),
        )
    }

    /// Plans in every field and mode and checks the path: reached, no point or segment inside
    /// an obstacle, every point at least D0 - 1 mm from every surface.
    fn plans_through(obs: &[Superquadric], start: Vec3, goal: Vec3) {
        for mode in [Mode::Surface, Mode::ThreeD] {
            for field in [FieldKind::Paper, FieldKind::Ifds] {
                let cfg = PlannerConfig {
                    field,
                    mode,
                    ..PlannerConfig::default()
                };
                let f = FlowField::new(obs.to_vec(), goal, &cfg).unwrap();
                let p = plan(&f, start);
                assert!(p.reached, "{mode:?}/{field:?}: {:?}", p.stall);
                assert!(
                    p.metrics.min_clearance >= cfg.d0 - 1e-3 - 1e-9,
                    "{mode:?}/{field:?}: clearance {}",
                    p.metrics.min_clearance
                );
                for w in p.points.windows(2) {
                    for j in 0..=8 {
                        let x = w[0] + (w[1] - w[0]) * (j as f64 / 8.0);
                        assert!(
                            obs.iter().all(|q| q.value(&x) >= 1.0),
                            "{mode:?}/{field:?}: inside at {x:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn u_pocket_facing_the_start_is_escaped() {
        // Three overlapping rounded boxes: a back wall across the way and two arms reaching
        // towards the start, with notches where they meet.
        let obs = vec![
            rounded_box(20.0, 10.0, 0.8, 6.5),
            rounded_box(15.5, 4.2, 5.0, 0.8),
            rounded_box(15.5, 15.8, 5.0, 0.8),
        ];
        plans_through(&obs, Vec3::new(5.0, 10.0, 0.0), Vec3::new(32.0, 10.0, 0.0));
    }

    #[test]
    fn long_pier_with_the_goal_behind_its_far_end() {
        // A 45 m pier between start and goal; the goal sits behind its far end, 3 m past the
        // pier and 3 m short of its end.
        let pier = Superquadric::new(
            "pier",
            Vec3::new(20.0, -7.5, 0.0),
            Vec3::new(0.6, 22.5, 2.0),
            Vec3::new(10.0, 10.0, 10.0),
        );
        plans_through(
            &[pier],
            Vec3::new(8.0, -12.0, 0.0),
            Vec3::new(23.0, 12.0, 0.0),
        );
    }
}

#[cfg(test)]
mod stall_tests {
    use super::*;
    use crate::obstacle::Superquadric;
    use crate::scenario::{FieldKind, PlannerConfig};

    #[test]
    fn an_enclosed_goal_is_reported_as_unreachable_naming_the_ring() {
        // A closed ring of overlapping spheres around the goal: no way in.
        let obs: Vec<Superquadric> = (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::PI / 12.0;
                Superquadric::sphere(
                    Vec3::new(20.0 + 6.0 * a.cos(), 20.0 + 6.0 * a.sin(), 0.0),
                    1.2,
                )
            })
            .collect();
        for kind in [FieldKind::Paper, FieldKind::Ifds] {
            let cfg = PlannerConfig {
                field: kind,
                ..PlannerConfig::default()
            };
            let f = FlowField::new(obs.clone(), Vec3::new(20.0, 20.0, 0.0), &cfg).unwrap();
            let p = plan(&f, Vec3::zeros());
            assert!(!p.reached, "{kind:?}");
            let s = p.stall.expect("a stall is reported");
            assert!(
                s.reason
                    .starts_with("unreachable: the goal is enclosed by obstacles"),
                "{kind:?}: {}",
                s.reason
            );
            assert_eq!(s.enclosing, (0..24).collect::<Vec<_>>(), "{kind:?}");
            // Where: at the ring, not at the start; quickly, not at the step limit.
            let r = ((s.at.x - 20.0).powi(2) + (s.at.y - 20.0).powi(2)).sqrt();
            assert!((4.0..9.0).contains(&r), "{kind:?}: stall at {:?}", s.at);
            assert!(p.metrics.length < 60.0, "{kind:?}: {} m", p.metrics.length);
            assert!(p
                .points
                .iter()
                .all(|x| obs.iter().all(|q| q.value(x) >= 1.0)));
        }
    }
}
