//! The planner's global guide: a search on the D0-grown waterline.
//!
//! The water plane is covered by a grid of nodes `GUIDE_CELL` apart, aligned to multiples of the
//! cell (so any two grids of the same cell share their nodes). A node is *blocked* when it lies
//! within `D0` of an obstacle's waterline (inside it, or at an exact distance `D* < D0`,
//! [`shortest_distance_2d`]), *free* otherwise; nodes are classified lazily, the first time the
//! search touches them, so a search costs what it explores, not what the scene holds. Most nodes
//! need no exact distance: a convex waterline lies between two polygons (`Hull`), the chords
//! through points of the curve inside it and the tangents at those points outside, and a node
//! whose distance to the inner polygon is below `D0`, or whose distance to a tangent is `D0` or
//! more, is classified by that alone (the same answer as the exact distance); only the few nodes
//! between the two bounds get [`shortest_distance_2d`]. The node data live in tiles of 8 × 8
//! nodes allocated when first written (`Tiled`), so a search on a large grid does not pay for the
//! pages of dense arrays it barely touches. Moves are
//! 8-connected and a diagonal may not cut a blocked corner. The grid spans every obstacle's
//! grown bounding box, the start and the goal, with a free margin, so open water round the
//! whole scene is connected.
//!
//! The search is a bidirectional A* (octile heuristic), one expansion from each end in turn: it
//! ends when the two meet (a path) or when one side runs out of nodes. Then that end is
//! enclosed, and the obstacles blocking the rim of its region are the ones that enclose it; the
//! cost is at most twice the enclosed region, however large the open water on the other side.

use std::collections::BinaryHeap;

use crate::distance::shortest_distance_2d;
use crate::flow::FlowField;
use crate::obstacle::Superellipse;
use crate::Vec3;

/// Node spacing of the guide's fine grid, m: a gap the guide misses is narrower than
/// `2 D0 + √2 · GUIDE_CELL`.
pub const GUIDE_CELL: f64 = 0.1;

/// Node spacing of the guide's coarse grid, m: searched first (a sixth of the nodes); the fine
/// grid is searched only where the coarse one finds no path (through a gap it misses).
pub const COARSE_CELL: f64 = 0.25;

/// Most nodes along one side of the guide's grid (a larger scene gets a coarser cell).
const MAX_SIDE: usize = 4096;

const UNKNOWN: u8 = 0;
const FREE: u8 = 1;
const BLOCKED: u8 = 2;

/// What a search found.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Search {
    /// Node positions from the start's side to the goal's (the goal itself last).
    Path(Vec<Vec3>),
    /// No D0-clear path: the start (`goal_side == false`) or the goal is enclosed by these
    /// obstacles (indices, ascending).
    Enclosed {
        goal_side: bool,
        obstacles: Vec<usize>,
    },
}

/// The lazily classified grid of one scene. Node `(i, j)` (at `origin + cell·(i, j)`) has the
/// id `i << shift | j`. The obstacles near a node come from the field's own index
/// ([`FlowField::obstacles_near`]) on a large scene, from buckets of `BUCKET` m built here on a
/// small one (where the field has no index and would list every obstacle).
pub(crate) struct GuideGrid<'a> {
    field: &'a FlowField,
    cell: f64,
    /// `1 / cell`.
    inv_cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    /// Row stride of the node ids, a power of two `2^shift ≥ ny`.
    shift: u32,
    d0: f64,
    state: Tiled<u8>,
    /// The polygons that bound each obstacle's waterline, built on first use (shared between
    /// waterlines of one shape): `hull[k]` is 0 before, else its place in `hulls` plus one.
    hull: Vec<u32>,
    /// Every shape's axes and exponents with its hull (`None`: not convex).
    hulls: Vec<([f64; 4], Option<Hull>)>,
    /// Scratch for the index's answers.
    near: Vec<usize>,
    /// Per 8 × 8 tile of nodes (as in `state`): 0 before its candidates were looked up, else
    /// their place in `lists` plus one.
    tile_lists: Vec<u32>,
    /// The candidate obstacles of each tile looked up.
    lists: Vec<Vec<u32>>,
    /// The obstacles whose grown waterline box meets each bucket, where the field has no index.
    buckets: Option<Buckets>,
    /// The last local escape's search side, kept for the next one.
    spare: Option<Side>,
}

/// Side of a bucket of the guide's own index, m.
const BUCKET: f64 = 2.0;

/// Buckets of `BUCKET` m over the grid, each listing the obstacles whose grown waterline box
/// meets it (`items[start[b]..start[b + 1]]`).
struct Buckets {
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Buckets {
    fn build(field: &FlowField, origin: [f64; 2], extent: [f64; 2]) -> Self {
        let d0 = field.config().d0;
        let nx = (extent[0] / BUCKET).ceil() as usize + 1;
        let ny = (extent[1] / BUCKET).ceil() as usize + 1;
        let range = |w: &Superellipse, a: usize, n: usize| {
            let r = w.axes[a] + d0;
            let lo = ((w.center[a] - r - origin[a]) / BUCKET).floor().max(0.0) as usize;
            let hi = ((w.center[a] + r - origin[a]) / BUCKET).floor().max(0.0) as usize;
            lo.min(n - 1)..=hi.min(n - 1)
        };
        let waterlines =
            || (0..field.obstacles().len()).filter_map(|k| field.waterline(k).map(|w| (k, w)));
        // Two passes: count per bucket, then fill behind the prefix sums.
        let mut start = vec![0u32; nx * ny + 1];
        for (_, w) in waterlines() {
            for i in range(w, 0, nx) {
                for j in range(w, 1, ny) {
                    start[i * ny + j + 1] += 1;
                }
            }
        }
        for b in 0..nx * ny {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[nx * ny] as usize];
        for (k, w) in waterlines() {
            for i in range(w, 0, nx) {
                for j in range(w, 1, ny) {
                    let b = i * ny + j;
                    items[fill[b] as usize] = k as u32;
                    fill[b] += 1;
                }
            }
        }
        Self {
            origin,
            nx,
            ny,
            start,
            items,
        }
    }

    /// The obstacles listed for the bucket holding `(x, y)`.
    fn near(&self, x: f64, y: f64) -> &[u32] {
        let i = ((x - self.origin[0]) / BUCKET).floor();
        let j = ((y - self.origin[1]) / BUCKET).floor();
        if i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny {
            let b = i as usize * self.ny + j as usize;
            &self.items[self.start[b] as usize..self.start[b + 1] as usize]
        } else {
            &[]
        }
    }
}

impl<'a> GuideGrid<'a> {
    /// The grid of `field`'s waterlines with nodes `cell` apart (m), covering every obstacle and
    /// the points `include`.
    pub(crate) fn new(field: &'a FlowField, cell: f64, include: &[Vec3]) -> Self {
        let d0 = field.config().d0;
        let n = field.obstacles().len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut widen = |a: [f64; 2], b: [f64; 2]| {
            for i in 0..2 {
                lo[i] = lo[i].min(a[i]);
                hi[i] = hi[i].max(b[i]);
            }
        };
        match field.index_extent() {
            // The index's box of every bounding circle holds every waterline's box.
            Some((a, b)) => widen([a[0] - d0, a[1] - d0], [b[0] + d0, b[1] + d0]),
            None => {
                for w in (0..n).filter_map(|k| field.waterline(k)) {
                    let r = [w.axes[0] + d0, w.axes[1] + d0];
                    widen(
                        [w.center[0] - r[0], w.center[1] - r[1]],
                        [w.center[0] + r[0], w.center[1] + r[1]],
                    );
                }
            }
        }
        for p in include {
            widen([p.x, p.y], [p.x, p.y]);
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let cell = cell.max(span / (MAX_SIDE - 8) as f64);
        // A free margin of three cells round everything, the origin on a multiple of the cell.
        let origin = [
            ((lo[0] / cell).floor() - 3.0) * cell,
            ((lo[1] / cell).floor() - 3.0) * cell,
        ];
        let nx = ((hi[0] - origin[0]) / cell).ceil() as usize + 4;
        let ny = ((hi[1] - origin[1]) / cell).ceil() as usize + 4;
        let shift = ny.next_power_of_two().trailing_zeros();
        Self {
            field,
            cell,
            inv_cell: 1.0 / cell,
            origin,
            nx,
            ny,
            shift,
            d0,
            state: Tiled::new(nx, shift, UNKNOWN),
            hull: vec![0; n],
            hulls: Vec::new(),
            near: Vec::new(),
            tile_lists: Vec::new(),
            lists: Vec::new(),
            buckets: (!field.is_indexed())
                .then(|| Buckets::build(field, origin, [nx as f64 * cell, ny as f64 * cell])),
            spare: None,
        }
    }

    /// Whether `p` lies inside the grid, away from its rim.
    pub(crate) fn covers(&self, p: &Vec3) -> bool {
        let i = (p.x - self.origin[0]) / self.cell;
        let j = (p.y - self.origin[1]) / self.cell;
        i >= 1.0 && j >= 1.0 && i < (self.nx - 2) as f64 && j < (self.ny - 2) as f64
    }

    fn position(&self, n: usize) -> [f64; 2] {
        let (i, j) = self.ij(n);
        [
            self.origin[0] + i as f64 * self.cell,
            self.origin[1] + j as f64 * self.cell,
        ]
    }

    fn node(&self, i: usize, j: usize) -> usize {
        (i << self.shift) | j
    }

    fn ij(&self, n: usize) -> (usize, usize) {
        (n >> self.shift, n & ((1 << self.shift) - 1))
    }

    /// The place in `lists` of the obstacles that may block some node of node `n`'s 8 × 8
    /// tile (the field's index asked once a tile, for the box of the tile's nodes widened by
    /// `D0`).
    fn tile_candidates(&mut self, n: usize) -> usize {
        let (t, _) = self.state.at(n);
        if self.tile_lists.len() <= t {
            self.tile_lists.resize(t + 1, 0);
        }
        if self.tile_lists[t] == 0 {
            let (i, j) = self.ij(n);
            // The tile's nodes span 7 cells from its first; its centre is 3.5 cells in.
            let centre = Vec3::new(
                self.origin[0] + ((i & !7) as f64 + 3.5) * self.cell,
                self.origin[1] + ((j & !7) as f64 + 3.5) * self.cell,
                0.0,
            );
            let half = 3.5 * self.cell;
            self.field
                .obstacles_near(&centre, half + self.d0, &mut self.near);
            // Only those whose grown waterline box meets the box of the tile's nodes.
            let field = self.field;
            let d0 = self.d0;
            let meets = |k: usize| {
                field.waterline(k).is_some_and(|w| {
                    (w.center[0] - centre.x).abs() < w.axes[0] + d0 + half
                        && (w.center[1] - centre.y).abs() < w.axes[1] + d0 + half
                })
            };
            self.lists.push(
                self.near
                    .iter()
                    .filter(|&&k| meets(k))
                    .map(|&k| k as u32)
                    .collect(),
            );
            self.tile_lists[t] = self.lists.len() as u32;
        }
        self.tile_lists[t] as usize - 1
    }

    /// The obstacle whose grown waterline holds node `n`, if any.
    fn blocker(&mut self, n: usize) -> Option<usize> {
        let [x, y] = self.position(n);
        // The candidates are lent out of their store while the hulls are looked at.
        if let Some(b) = self.buckets.take() {
            let found = self.first_blocking(b.near(x, y), x, y);
            self.buckets = Some(b);
            return found;
        }
        let slot = self.tile_candidates(n);
        let list = std::mem::take(&mut self.lists[slot]);
        let found = self.first_blocking(&list, x, y);
        self.lists[slot] = list;
        found
    }

    /// The first of `candidates` whose grown waterline holds `(x, y)`.
    fn first_blocking(&mut self, candidates: &[u32], x: f64, y: f64) -> Option<usize> {
        let field = self.field;
        let d0 = self.d0;
        candidates.iter().map(|&k| k as usize).find(|&k| {
            let Some(wl) = field.waterline(k) else {
                return false;
            };
            let (dx, dy) = (x - wl.center[0], y - wl.center[1]);
            // Outside the grown bounding box: at least D0 from the waterline.
            if dx.abs() >= wl.axes[0] + d0 || dy.abs() >= wl.axes[1] + d0 {
                return false;
            }
            match self
                .hull_of(k)
                .and_then(|h| h.within(dx.abs(), dy.abs(), d0))
            {
                Some(near) => near,
                None => {
                    wl.value(x, y) < 1.0 || shortest_distance_2d(wl, [x, y], None).distance < d0
                }
            }
        })
    }

    /// The hull of obstacle `k`'s waterline (built on first use, or shared with an earlier
    /// waterline of the same shape); `None` if it is not convex.
    fn hull_of(&mut self, k: usize) -> Option<&Hull> {
        if self.hull[k] == 0 {
            let wl = self.field.waterline(k)?;
            let key = [wl.axes[0], wl.axes[1], wl.exponents[0], wl.exponents[1]];
            let slot = match self.hulls.iter().position(|(k, _)| *k == key) {
                Some(s) => s,
                None => {
                    self.hulls.push((key, Hull::of(wl)));
                    self.hulls.len() - 1
                }
            };
            self.hull[k] = slot as u32 + 1;
        }
        self.hulls[self.hull[k] as usize - 1].1.as_ref()
    }

    /// Whether node `n` is free (classified on first use).
    #[inline]
    fn free(&mut self, n: usize) -> bool {
        match self.state.get(n) {
            UNKNOWN => self.classify(n),
            state => state == FREE,
        }
    }

    /// Classifies node `n`: whether it is free.
    #[inline(never)]
    fn classify(&mut self, n: usize) -> bool {
        let free = self.blocker(n).is_none();
        *self.state.get_mut(n) = if free { FREE } else { BLOCKED };
        free
    }

    /// Where a search from `p` starts: the corners of the cell holding `p` when all four are
    /// free; otherwise (`p` near or inside a safety band, a boat between two obstacles) every
    /// free node within `D0` plus two cells of it.
    ///
    /// With `first` (a local escape), of the nodes round `p` only the nearest rings that have
    /// free ones: it needs a way out, not every way.
    fn seeds(&mut self, p: &Vec3, first: bool) -> Vec<usize> {
        let fi = ((p.x - self.origin[0]) / self.cell).floor() as usize;
        let fj = ((p.y - self.origin[1]) / self.cell).floor() as usize;
        let corners: Vec<usize> = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .iter()
            .map(|(a, b)| self.node(fi + a, fj + b))
            .collect();
        if corners.iter().all(|&n| self.free(n)) {
            return corners;
        }
        self.seeds_within(p, fi, fj, first)
    }

    /// The free nodes within `D0` plus two cells of `p` (whose cell has the corner node
    /// `(fi, fj)`), ring by ring outwards; with `first`, only those of the first ring that has
    /// any and of the ring after it.
    fn seeds_within(&mut self, p: &Vec3, fi: usize, fj: usize, first: bool) -> Vec<usize> {
        let reach = self.d0 + 2.0 * self.cell;
        let r = (reach / self.cell).ceil() as usize + 1;
        let mut out = Vec::new();
        let mut stop = None;
        for ring in 0..=r {
            if stop.is_some_and(|s| ring > s) {
                break;
            }
            // The nodes at Chebyshev distance `ring` from the cell's corner (fi, fj).
            let (i0, i1) = (fi.saturating_sub(ring), (fi + ring).min(self.nx - 1));
            let (j0, j1) = (fj.saturating_sub(ring), (fj + ring).min(self.ny - 1));
            for i in i0..=i1 {
                for j in j0..=j1 {
                    if i.abs_diff(fi).max(j.abs_diff(fj)) != ring {
                        continue;
                    }
                    let n = self.node(i, j);
                    let q = self.position(n);
                    let (dx, dy) = (q[0] - p.x, q[1] - p.y);
                    if dx * dx + dy * dy <= reach * reach && self.free(n) {
                        out.push(n);
                    }
                }
            }
            if first && !out.is_empty() && stop.is_none() {
                stop = Some(ring);
            }
        }
        out
    }

    /// The neighbours of `n` a move may reach (free, on the grid, no corner cut), with the
    /// move's length in cells, into `out` (returns how many).
    fn neighbours(&mut self, n: usize, out: &mut [(usize, f64); 8]) -> usize {
        let (i, j) = self.ij(n);
        if i == 0 || j == 0 || i + 1 >= self.nx || j + 1 >= self.ny {
            return 0;
        }
        // Node (i + di, j + dj) is n + di·row + dj.
        let row = 1usize << self.shift;
        let id = |s: usize| (n + (s / 3) * row + s % 3) - row - 1;
        // The nine states, read from the node's tile at once where the 3 × 3 block lies in
        // it; unknown ones classified.
        let mut state = [UNKNOWN; 9];
        let (ti, tj) = (i & 7, j & 7);
        match self.state.tile(n) {
            Some(tile) if (1..7).contains(&ti) && (1..7).contains(&tj) => {
                for (s, v) in state.iter_mut().enumerate() {
                    *v = tile[((ti + s / 3 - 1) << 3) | (tj + s % 3 - 1)];
                }
            }
            _ => {
                for (s, v) in state.iter_mut().enumerate() {
                    *v = self.state.get(id(s));
                }
            }
        }
        let mut side = [false; 9];
        for (s, f) in side.iter_mut().enumerate() {
            *f = s == 4
                || match state[s] {
                    UNKNOWN => self.classify(id(s)),
                    v => v == FREE,
                };
        }
        let mut k = 0;
        // Edge moves first, then the diagonals whose two edge nodes are free (no corner
        // cutting).
        for s in [1, 3, 5, 7] {
            if side[s] {
                out[k] = (id(s), 1.0);
                k += 1;
            }
        }
        for (s, a, b) in [(0, 1, 3), (2, 1, 5), (6, 3, 7), (8, 5, 7)] {
            if side[s] && side[a] && side[b] {
                out[k] = (id(s), std::f64::consts::SQRT_2);
                k += 1;
            }
        }
        k
    }

    /// Whether the straight segment `a → b` stays on free nodes (sampled every half cell,
    /// leaving out the first cell next to `a`, which may lie in a band it is leaving).
    pub(crate) fn visible(&mut self, a: &Vec3, b: &Vec3) -> bool {
        let len = (b.xy() - a.xy()).norm();
        let n = (2.0 * len / self.cell).ceil() as usize;
        (1..=n).all(|k| {
            let t = k as f64 / n as f64;
            if t * len < self.cell {
                return true;
            }
            let x = a + (b - a) * t;
            let i = ((x.x - self.origin[0]) / self.cell).round();
            let j = ((x.y - self.origin[1]) / self.cell).round();
            i >= 0.0
                && j >= 0.0
                && (i as usize) < self.nx
                && (j as usize) < self.ny
                && self.free(self.node(i as usize, j as usize))
        })
    }

    /// Searches a D0-clear path from `from` to `to` on the water plane.
    pub(crate) fn search(&mut self, from: &Vec3, to: &Vec3) -> Search {
        let mut sides = [
            Side::new(*to, self.nx, self.shift),
            Side::new(*from, self.nx, self.shift),
        ];
        for (s, p) in [(0, from), (1, to)] {
            for n in self.seeds(p, false) {
                let h = self.heuristic(n, &sides[s].towards);
                sides[s].push(n, 0.0, h, None);
            }
        }
        let mut adj = [(0, 0.0); 8];
        loop {
            for s in 0..2 {
                let Some(n) = sides[s].pop() else {
                    return self.enclosed(&sides[s], s == 1);
                };
                if sides[1 - s].reached(n) {
                    return Search::Path(self.join(&sides[0], &sides[1], n, to));
                }
                let g = f64::from(sides[s].node.get(n).g);
                let k = self.neighbours(n, &mut adj);
                for &(m, len) in &adj[..k] {
                    let h = self.heuristic(m, &sides[s].towards);
                    sides[s].push(m, g + len, h, Some(n));
                }
            }
        }
    }

    /// A local escape: a search from `from` towards `to` (the same weighted A*, one side) that
    /// stops at the first node nearer to `to` than `within` (m), giving the path to it; `None`
    /// when it expands `budget` nodes or runs out of water first (the global [`Self::search`]
    /// then decides).
    pub(crate) fn escape(
        &mut self,
        from: &Vec3,
        to: &Vec3,
        within: f64,
        budget: usize,
    ) -> Option<Vec<Vec3>> {
        // The side of the last escape, cleared (its storage kept: escapes come one after
        // another on the same grid).
        let mut side = match self.spare.take() {
            Some(mut s) => {
                s.clear(*to);
                s
            }
            None => Side::new(*to, self.nx, self.shift),
        };
        side.weight = LOCAL_WEIGHT;
        let path = self.escape_from(&mut side, from, to, within, budget);
        self.spare = Some(side);
        path
    }

    fn escape_from(
        &mut self,
        side: &mut Side,
        from: &Vec3,
        to: &Vec3,
        within: f64,
        budget: usize,
    ) -> Option<Vec<Vec3>> {
        for n in self.seeds(from, true) {
            let h = self.heuristic(n, to);
            side.push(n, 0.0, h, None);
        }
        let mut adj = [(0, 0.0); 8];
        let near = (within / self.cell).powi(2);
        for _ in 0..budget {
            let n = side.pop()?;
            let q = self.position(n);
            let (dx, dy) = ((q[0] - to.x) * self.inv_cell, (q[1] - to.y) * self.inv_cell);
            if dx * dx + dy * dy < near {
                let mut nodes = vec![n];
                while let Some(m) = side.parent(*nodes.last().expect("non-empty")) {
                    nodes.push(m);
                }
                nodes.reverse();
                return Some(
                    nodes
                        .into_iter()
                        .map(|n| {
                            let [x, y] = self.position(n);
                            Vec3::new(x, y, 0.0)
                        })
                        .collect(),
                );
            }
            let g = f64::from(side.node.get(n).g);
            let k = self.neighbours(n, &mut adj);
            for &(m, len) in &adj[..k] {
                let h = self.heuristic(m, to);
                side.push(m, g + len, h, Some(n));
            }
        }
        None
    }

    /// Octile distance in cells from node `n` to `p`.
    fn heuristic(&self, n: usize, p: &Vec3) -> f64 {
        let q = self.position(n);
        let dx = ((q[0] - p.x) * self.inv_cell).abs();
        let dy = ((q[1] - p.y) * self.inv_cell).abs();
        dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
    }

    /// The path through the meeting node `m`: `from`'s side (`a`) to `m`, then `to`'s (`b`).
    fn join(&self, a: &Side, b: &Side, m: usize, to: &Vec3) -> Vec<Vec3> {
        let chain = |s: &Side| {
            let mut out = vec![m];
            while let Some(n) = s.parent(*out.last().expect("non-empty")) {
                out.push(n);
            }
            out
        };
        let mut nodes = chain(a);
        nodes.reverse();
        nodes.extend(chain(b).into_iter().skip(1));
        let mut path: Vec<Vec3> = nodes
            .into_iter()
            .map(|n| {
                let [x, y] = self.position(n);
                Vec3::new(x, y, 0.0)
            })
            .collect();
        path.push(Vec3::new(to.x, to.y, 0.0));
        path
    }

    /// The obstacles blocking the rim of the region a side exhausted.
    fn enclosed(&mut self, side: &Side, goal_side: bool) -> Search {
        let mut obstacles = Vec::new();
        for &n in &side.seen {
            let (i, j) = self.ij(n as usize);
            for (di, dj) in SQUARE {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a >= self.nx as i64 || b >= self.ny as i64 {
                    continue;
                }
                let m = self.node(a as usize, b as usize);
                if !self.free(m) {
                    if let Some(k) = self.blocker(m) {
                        obstacles.push(k);
                    }
                }
            }
        }
        obstacles.sort_unstable();
        obstacles.dedup();
        Search::Enclosed {
            goal_side,
            obstacles,
        }
    }
}

/// The 3 × 3 neighbourhood, row-major.
const SQUARE: [(i64, i64); 9] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 0),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

/// A heap entry: the key `f` (as the bits of a non-negative `f32`, which order as integers) in
/// the high half, the node in the low half; `Reverse` makes the max-heap a min-heap.
type Entry = std::cmp::Reverse<u64>;

fn entry(f: f64, n: usize) -> Entry {
    std::cmp::Reverse((u64::from((f as f32).to_bits()) << 32) | n as u64)
}

/// `link` value of a seed (no parent).
const ROOT: u32 = u32::MAX >> 1;
/// `link` bit of a closed node.
const CLOSED: u32 = 1 << 31;

/// A search's record of one node.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    /// Cost from this side's seeds, cells (valid where `link != 0`).
    g: f32,
    /// 0 unseen; else the parent node + 1 (or [`ROOT`]), with [`CLOSED`] set once expanded.
    link: u32,
}

/// One end of the bidirectional search.
struct Side {
    towards: Vec3,
    /// The heuristic's weight (the search is `weight`-admissible).
    weight: f64,
    open: BinaryHeap<Entry>,
    node: Tiled<Node>,
    /// The nodes seen, in order.
    seen: Vec<u32>,
}

impl Side {
    fn new(towards: Vec3, nx: usize, shift: u32) -> Self {
        Self {
            towards,
            weight: WEIGHT,
            // Room for a local escape's search (a few hundred nodes) without regrowing.
            open: BinaryHeap::with_capacity(512),
            node: Tiled::new(nx, shift, Node::default()),
            seen: Vec::with_capacity(512),
        }
    }

    /// Empty again, heading for `towards` (the storage kept).
    fn clear(&mut self, towards: Vec3) {
        self.towards = towards;
        self.weight = WEIGHT;
        self.open.clear();
        self.node.clear();
        self.seen.clear();
    }

    fn reached(&self, n: usize) -> bool {
        self.node.get(n).link != 0
    }

    fn parent(&self, n: usize) -> Option<usize> {
        match self.node.get(n).link & !CLOSED {
            ROOT | 0 => None,
            l => Some(l as usize - 1),
        }
    }

    fn push(&mut self, n: usize, g: f64, h: f64, parent: Option<usize>) {
        // (A node's tile is written here unless the node was seen before: then it has one.)
        let node = self.node.get_mut(n);
        if node.link & CLOSED != 0 || (node.link != 0 && f64::from(node.g) <= g) {
            return;
        }
        let unseen = node.link == 0;
        *node = Node {
            g: g as f32,
            link: parent.map_or(ROOT, |p| p as u32 + 1),
        };
        if unseen {
            self.seen.push(n as u32);
        }
        self.open.push(entry(g + self.weight * h, n));
    }

    /// The next node to expand (closed now), `None` when the side has run out.
    fn pop(&mut self) -> Option<usize> {
        while let Some(std::cmp::Reverse(e)) = self.open.pop() {
            let n = (e & 0xffff_ffff) as usize;
            // Closed already: a stale entry (a node is pushed again when its cost drops).
            if self.node.get(n).link & CLOSED != 0 {
                continue;
            }
            self.node.get_mut(n).link |= CLOSED;
            return Some(n);
        }
        None
    }
}

/// Per-node data of a grid (ids `i << shift | j`) in tiles of 8 × 8 nodes, each allocated when
/// first written; an unwritten node reads as `blank`.
struct Tiled<T: Copy> {
    shift: u32,
    /// Tiles per row of tiles, as a power of two.
    col_shift: u32,
    blank: T,
    /// Tile `(i >> 3, j >> 3)`'s place in `tiles` plus one (0: not allocated).
    index: Vec<u32>,
    tiles: Vec<[T; 64]>,
}

impl<T: Copy> Tiled<T> {
    fn new(nx: usize, shift: u32, blank: T) -> Self {
        let rows = nx.div_ceil(8);
        let col_shift = shift.saturating_sub(3);
        Self {
            shift,
            col_shift,
            blank,
            index: vec![0; rows << col_shift],
            tiles: Vec::with_capacity(16),
        }
    }

    /// Every node blank again (the storage kept).
    fn clear(&mut self) {
        self.index.fill(0);
        self.tiles.clear();
    }

    /// The tile's slot in `index` and the node's place in the tile.
    #[inline]
    fn at(&self, n: usize) -> (usize, usize) {
        let (i, j) = (n >> self.shift, n & ((1 << self.shift) - 1));
        (
            ((i >> 3) << self.col_shift) | (j >> 3),
            ((i & 7) << 3) | (j & 7),
        )
    }

    /// The tile holding node `n`, if it was written.
    #[inline]
    fn tile(&self, n: usize) -> Option<&[T; 64]> {
        match self.index[self.at(n).0] {
            0 => None,
            s => Some(&self.tiles[s as usize - 1]),
        }
    }

    fn get(&self, n: usize) -> T {
        let (t, k) = self.at(n);
        match self.index[t] {
            0 => self.blank,
            s => self.tiles[s as usize - 1][k],
        }
    }

    fn get_mut(&mut self, n: usize) -> &mut T {
        let (t, k) = self.at(n);
        if self.index[t] == 0 {
            self.tiles.push([self.blank; 64]);
            self.index[t] = self.tiles.len() as u32;
        }
        let s = self.index[t] as usize - 1;
        &mut self.tiles[s][k]
    }
}

/// Points of the curve along a quarter of a waterline.
const HULL_POINTS: usize = 13;

/// The points of the hull whose rectangles the quick test tries.
const QUICK: [usize; 3] = [HULL_POINTS / 2, 2, HULL_POINTS - 3];

/// The polygons between which a convex waterline lies, in its first quadrant (a point
/// `(|x - x0|, |y - y0|)` relative to the centre; the waterline is symmetric about both axes):
/// points `q_i` of the curve from `(a, 0)` to `(0, b)`, whose chords lie inside it (it is
/// convex), and its outward unit normals `n_i` there, whose tangents it lies inside.
#[derive(Clone, Debug)]
struct Hull {
    points: [[f64; 2]; HULL_POINTS],
    normals: [[f64; 2]; HULL_POINTS],
}

impl Hull {
    /// The hull of a convex waterline (exponents `d, e ≥ 1/2`); `None` otherwise.
    fn of(w: &Superellipse) -> Option<Self> {
        let [a, b] = w.axes;
        let [d, e] = w.exponents;
        if !(d >= 0.5 && e >= 0.5 && a > 0.0 && b > 0.0) {
            return None;
        }
        let mut points = [[0.0; 2]; HULL_POINTS];
        let mut normals = [[0.0; 2]; HULL_POINTS];
        for i in 0..HULL_POINTS {
            let u = std::f64::consts::FRAC_PI_2 * i as f64 / (HULL_POINTS - 1) as f64;
            let (su, cu) = if i == HULL_POINTS - 1 {
                (1.0, 0.0)
            } else {
                u.sin_cos()
            };
            // x = a cos^(1/d) u, y = b sin^(1/e) u: |x/a|^(2d) + |y/b|^(2e) = cos² + sin² = 1.
            let (sx, sy) = (cu.powf(1.0 / d), su.powf(1.0 / e));
            points[i] = [a * sx, b * sy];
            // ∇F ∝ (d sx^(2d-1) / a, e sy^(2e-1) / b); at the axis ends the bounding box's
            // sides (|x| ≤ a, |y| ≤ b) are tangents whatever the exponents.
            let n = if i == 0 {
                [1.0, 0.0]
            } else if i == HULL_POINTS - 1 {
                [0.0, 1.0]
            } else {
                [
                    d * sx.powf(2.0 * d - 1.0) / a,
                    e * sy.powf(2.0 * e - 1.0) / b,
                ]
            };
            let len = n[0].hypot(n[1]);
            if !(len > 0.0 && len.is_finite()) {
                return None;
            }
            normals[i] = [n[0] / len, n[1] / len];
        }
        Some(Self { points, normals })
    }

    /// Whether the point `(x, y)` of the first quadrant (relative to the centre) is within `d0`
    /// of the waterline (inside included), if the polygons decide it: `Some(false)` when a
    /// tangent is `d0` or more away, `Some(true)` when the point is inside the chords' polygon
    /// or nearer than `d0` to a chord, `None` between.
    fn within(&self, x: f64, y: f64, d0: f64) -> Option<bool> {
        let (p, n) = (&self.points, &self.normals);
        // Quick tests first: within D0 of a rectangle `[0, x_i] × [0, y_i]` under a point of
        // the curve (inside the waterline: it is convex and symmetric), or beyond the tangent
        // at the scaled diagonal.
        for &i in &QUICK {
            let (ex, ey) = ((x - p[i][0]).max(0.0), (y - p[i][1]).max(0.0));
            if ex * ex + ey * ey < d0 * d0 {
                return Some(true);
            }
        }
        let m = HULL_POINTS / 2;
        if n[m][0] * (x - p[m][0]) + n[m][1] * (y - p[m][1]) >= d0 {
            return Some(false);
        }
        // Lower bound: the waterline lies behind each tangent.
        for i in 0..HULL_POINTS {
            if n[i][0] * (x - p[i][0]) + n[i][1] * (y - p[i][1]) >= d0 {
                return Some(false);
            }
        }
        // Upper bound: every chord lies inside.
        let mut inside = true;
        // The square of the distance to the nearest chord.
        let mut upper = f64::INFINITY;
        for i in 0..HULL_POINTS - 1 {
            let (q, r) = (p[i], p[i + 1]);
            let (ex, ey) = (r[0] - q[0], r[1] - q[1]);
            let (wx, wy) = (x - q[0], y - q[1]);
            // The chord runs counter-clockwise: the outside is on its right.
            if ey * wx - ex * wy > 0.0 {
                inside = false;
            }
            let len2 = ex * ex + ey * ey;
            let t = if len2 > 0.0 {
                ((wx * ex + wy * ey) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (fx, fy) = (wx - t * ex, wy - t * ey);
            upper = upper.min(fx * fx + fy * fy);
        }
        if inside || upper < d0 * d0 {
            return Some(true);
        }
        None
    }
}

/// Weight of the heuristic (weighted A*: a path at most this much longer than the shortest on
/// the grid, for far fewer expansions; the search stays exhaustive where there is none).
const WEIGHT: f64 = 2.0;

/// Weight of the heuristic in a local escape: it looks for any way out of a pocket, not the
/// shortest, so it leans on the heuristic more (fewer expansions; measured on the Table 1
/// scenes, whose paths it also shortened).
const LOCAL_WEIGHT: f64 = 5.0;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The hull decides a node exactly as the exact distance does, wherever it decides.
    #[test]
    fn hull_agrees_with_the_exact_distance() {
        let shapes = [
            ([0.52, 0.52], [10.0, 10.0]),
            ([2.0, 0.6], [10.0, 10.0]),
            ([1.5, 3.0], [1.0, 1.0]),
            ([4.0, 1.0], [2.0, 4.0]),
            ([1.0, 1.0], [0.6, 0.5]),
            ([6.0, 0.3], [1.0, 8.0]),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for (axes, exponents) in shapes {
            let w = Superellipse {
                center: [3.0, -2.0],
                axes,
                exponents,
            };
            let hull = Hull::of(&w).expect("convex");
            let (mut decided, mut total) = (0, 0);
            for d0 in [0.1, 0.25, 0.5] {
                for _ in 0..4000 {
                    let x = rng.gen_range(-(axes[0] + d0)..(axes[0] + d0));
                    let y = rng.gen_range(-(axes[1] + d0)..(axes[1] + d0));
                    let (px, py) = (w.center[0] + x, w.center[1] + y);
                    let exact = w.value(px, py) < 1.0
                        || shortest_distance_2d(&w, [px, py], None).distance < d0;
                    total += 1;
                    if let Some(near) = hull.within(x.abs(), y.abs(), d0) {
                        decided += 1;
                        assert_eq!(near, exact, "{w:?} at ({x}, {y}), D0 {d0}");
                    }
                }
            }
            // The polygons decide nearly every point: the exact distance is the exception.
            assert!(decided * 10 > total * 9, "{w:?}: {decided} of {total}");
        }
        let star = Superellipse {
            center: [0.0, 0.0],
            axes: [1.0, 1.0],
            exponents: [0.4, 0.4],
        };
        assert!(Hull::of(&star).is_none(), "not convex: no hull");
    }

    /// Tiles read blank until written, and keep what was written.
    #[test]
    fn tiles_store_per_node() {
        let mut t = Tiled::new(37, 6, 0u8);
        for (i, j) in [(0, 0), (36, 63), (8, 9), (7, 7)] {
            let n = (i << 6) | j;
            assert_eq!(t.get(n), 0);
            *t.get_mut(n) = (i + j) as u8;
        }
        for (i, j) in [(0, 0), (36, 63), (8, 9), (7, 7)] {
            assert_eq!(t.get((i << 6) | j), (i + j) as u8);
        }
        assert_eq!(t.get((8 << 6) | 8), 0);
        assert_eq!(t.tiles.len(), 3, "(7, 7) shares (0, 0)'s tile");
    }
}
