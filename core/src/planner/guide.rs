//! The planner's global guide: a search on the D0-grown waterline.
//!
//! The water plane is covered by a grid of nodes `GUIDE_CELL` apart, aligned to multiples of the
//! cell (so any two grids of the same cell share their nodes). A node is *blocked* when it lies
//! within `D0` of an obstacle's waterline (inside it, or at an exact distance `D* < D0`,
//! [`shortest_distance_2d`]), *free* otherwise; nodes are classified lazily, the first time the
//! search touches them, so a search costs what it explores, not what the scene holds. Moves are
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

/// Side of a bucket of the obstacle index, m.
const BUCKET: f64 = 2.0;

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

/// The lazily classified grid of one scene.
pub(crate) struct GuideGrid {
    cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    d0: f64,
    state: Vec<u8>,
    /// Obstacle index and waterline of every obstacle that meets the water plane.
    waterlines: Vec<(usize, Superellipse)>,
    /// Buckets of `BUCKET` m listing the waterlines whose grown box meets them (CSR).
    buckets: Buckets,
}

struct Buckets {
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Buckets {
    fn of(&self, x: f64, y: f64) -> &[u32] {
        let i = ((x - self.origin[0]) / BUCKET).floor();
        let j = ((y - self.origin[1]) / BUCKET).floor();
        if !(i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny) {
            return &[];
        }
        let b = i as usize * self.ny + j as usize;
        &self.items[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

impl GuideGrid {
    /// The grid of `field`'s waterlines with nodes `cell` apart (m), covering every obstacle and
    /// the points `include`.
    pub(crate) fn new(field: &FlowField, cell: f64, include: &[Vec3]) -> Self {
        let d0 = field.config().d0;
        let waterlines: Vec<(usize, Superellipse)> = (0..field.obstacles().len())
            .filter_map(|k| field.waterline(k).map(|w| (k, *w)))
            .collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut widen = |a: [f64; 2], b: [f64; 2]| {
            for i in 0..2 {
                lo[i] = lo[i].min(a[i]);
                hi[i] = hi[i].max(b[i]);
            }
        };
        for (_, w) in &waterlines {
            let r = [w.axes[0] + d0, w.axes[1] + d0];
            widen(
                [w.center[0] - r[0], w.center[1] - r[1]],
                [w.center[0] + r[0], w.center[1] + r[1]],
            );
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
        let buckets = index_waterlines(
            &waterlines,
            d0,
            origin,
            [nx as f64 * cell, ny as f64 * cell],
        );
        Self {
            cell,
            origin,
            nx,
            ny,
            d0,
            state: vec![UNKNOWN; nx * ny],
            waterlines,
            buckets,
        }
    }

    /// Whether `p` lies inside the grid, away from its rim.
    pub(crate) fn covers(&self, p: &Vec3) -> bool {
        let i = (p.x - self.origin[0]) / self.cell;
        let j = (p.y - self.origin[1]) / self.cell;
        i >= 1.0 && j >= 1.0 && i < (self.nx - 2) as f64 && j < (self.ny - 2) as f64
    }

    fn position(&self, n: usize) -> [f64; 2] {
        [
            self.origin[0] + (n / self.ny) as f64 * self.cell,
            self.origin[1] + (n % self.ny) as f64 * self.cell,
        ]
    }

    fn node(&self, i: usize, j: usize) -> usize {
        i * self.ny + j
    }

    /// The obstacle whose grown waterline holds `(x, y)`, if any.
    fn blocker(&self, x: f64, y: f64) -> Option<usize> {
        for &w in self.buckets.of(x, y) {
            let (k, wl) = &self.waterlines[w as usize];
            let (dx, dy) = (x - wl.center[0], y - wl.center[1]);
            // Outside the grown bounding box: at least D0 from the waterline.
            if dx.abs() >= wl.axes[0] + self.d0 || dy.abs() >= wl.axes[1] + self.d0 {
                continue;
            }
            if wl.value(x, y) < 1.0 || shortest_distance_2d(wl, [x, y], None).distance < self.d0 {
                return Some(*k);
            }
        }
        None
    }

    /// Whether node `n` is free (classified on first use).
    fn free(&mut self, n: usize) -> bool {
        if self.state[n] == UNKNOWN {
            let [x, y] = self.position(n);
            self.state[n] = if self.blocker(x, y).is_some() {
                BLOCKED
            } else {
                FREE
            };
        }
        self.state[n] == FREE
    }

    /// Where a search from `p` starts: the corners of the cell holding `p` when all four are
    /// free; otherwise (`p` near or inside a safety band, a boat between two obstacles) every
    /// free node within `D0` plus two cells of it.
    fn seeds(&mut self, p: &Vec3) -> Vec<usize> {
        let fi = ((p.x - self.origin[0]) / self.cell).floor() as usize;
        let fj = ((p.y - self.origin[1]) / self.cell).floor() as usize;
        let corners: Vec<usize> = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .iter()
            .map(|(a, b)| self.node(fi + a, fj + b))
            .collect();
        if corners.iter().all(|&n| self.free(n)) {
            return corners;
        }
        let reach = self.d0 + 2.0 * self.cell;
        let r = (reach / self.cell).ceil() as usize + 1;
        let mut out = Vec::new();
        for i in fi.saturating_sub(r)..(fi + r + 1).min(self.nx) {
            for j in fj.saturating_sub(r)..(fj + r + 1).min(self.ny) {
                let n = self.node(i, j);
                let q = self.position(n);
                if (q[0] - p.x).hypot(q[1] - p.y) <= reach && self.free(n) {
                    out.push(n);
                }
            }
        }
        out
    }

    /// The neighbours of `n` a move may reach (free, on the grid, no corner cut), with the
    /// move's length in cells.
    fn neighbours(&mut self, n: usize, out: &mut Vec<(usize, f64)>) {
        out.clear();
        let (i, j) = (n / self.ny, n % self.ny);
        if i == 0 || j == 0 || i + 1 >= self.nx || j + 1 >= self.ny {
            return;
        }
        let mut side = [false; 9];
        for (s, (di, dj)) in SQUARE.iter().enumerate() {
            side[s] = self.free(self.node((i as i64 + di) as usize, (j as i64 + dj) as usize));
        }
        for (s, (di, dj)) in SQUARE.iter().enumerate() {
            if !side[s] || (*di == 0 && *dj == 0) {
                continue;
            }
            let m = self.node((i as i64 + di) as usize, (j as i64 + dj) as usize);
            if *di != 0 && *dj != 0 {
                // No corner cutting: both nodes beside the diagonal free.
                if !side[at(*di, 0)] || !side[at(0, *dj)] {
                    continue;
                }
                out.push((m, std::f64::consts::SQRT_2));
            } else {
                out.push((m, 1.0));
            }
        }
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
        let nodes = self.nx * self.ny;
        let mut sides = [Side::new(*to, nodes), Side::new(*from, nodes)];
        for (s, p) in [(0, from), (1, to)] {
            for n in self.seeds(p) {
                let h = self.heuristic(n, &sides[s].towards);
                sides[s].push(n, 0.0, h, None);
            }
        }
        let mut adj = Vec::with_capacity(8);
        loop {
            for s in 0..2 {
                let Some(n) = sides[s].pop() else {
                    return self.enclosed(&sides[s], s == 1);
                };
                if sides[1 - s].reached(n) {
                    return Search::Path(self.join(&sides[0], &sides[1], n, to));
                }
                let g = f64::from(sides[s].g[n]);
                self.neighbours(n, &mut adj);
                for &(m, len) in &adj {
                    let h = self.heuristic(m, &sides[s].towards);
                    sides[s].push(m, g + len, h, Some(n));
                }
            }
        }
    }

    /// Octile distance in cells from node `n` to `p`.
    fn heuristic(&self, n: usize, p: &Vec3) -> f64 {
        let q = self.position(n);
        let dx = ((q[0] - p.x) / self.cell).abs();
        let dy = ((q[1] - p.y) / self.cell).abs();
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
            let (i, j) = (n as usize / self.ny, n as usize % self.ny);
            for (di, dj) in SQUARE {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a >= self.nx as i64 || b >= self.ny as i64 {
                    continue;
                }
                let m = self.node(a as usize, b as usize);
                if !self.free(m) {
                    let [x, y] = self.position(m);
                    if let Some(k) = self.blocker(x, y) {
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

fn at(di: i64, dj: i64) -> usize {
    ((di + 1) * 3 + dj + 1) as usize
}

/// The waterlines listed per bucket of their grown bounding box.
fn index_waterlines(
    waterlines: &[(usize, Superellipse)],
    d0: f64,
    origin: [f64; 2],
    extent: [f64; 2],
) -> Buckets {
    let nx = (extent[0] / BUCKET).ceil() as usize + 1;
    let ny = (extent[1] / BUCKET).ceil() as usize + 1;
    let range = |w: &Superellipse, a: usize, n: usize| {
        let r = w.axes[a] + d0;
        let lo = ((w.center[a] - r - origin[a]) / BUCKET).floor().max(0.0) as usize;
        let hi = (((w.center[a] + r - origin[a]) / BUCKET).floor().max(0.0) as usize).min(n - 1);
        lo..=hi
    };
    let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
    for (w, (_, wl)) in waterlines.iter().enumerate() {
        for i in range(wl, 0, nx) {
            for j in range(wl, 1, ny) {
                lists[i * ny + j].push(w as u32);
            }
        }
    }
    let mut start = Vec::with_capacity(nx * ny + 1);
    let mut items = Vec::new();
    start.push(0);
    for l in lists {
        items.extend(l);
        start.push(items.len() as u32);
    }
    Buckets {
        origin,
        nx,
        ny,
        start,
        items,
    }
}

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

/// One end of the bidirectional search, on dense arrays over the grid (zeroed pages cost
/// nothing until touched, so a search pays for what it explores).
struct Side {
    towards: Vec3,
    open: BinaryHeap<Entry>,
    /// Cost from this side's seeds, cells (valid where `link != 0`).
    g: Vec<f32>,
    /// 0 unseen; else the parent node + 1 (or [`ROOT`]), with [`CLOSED`] set once expanded.
    link: Vec<u32>,
    /// The nodes seen, in order.
    seen: Vec<u32>,
}

impl Side {
    fn new(towards: Vec3, nodes: usize) -> Self {
        Self {
            towards,
            open: BinaryHeap::new(),
            g: vec![0.0; nodes],
            link: vec![0; nodes],
            seen: Vec::new(),
        }
    }

    fn reached(&self, n: usize) -> bool {
        self.link[n] != 0
    }

    fn parent(&self, n: usize) -> Option<usize> {
        match self.link[n] & !CLOSED {
            ROOT | 0 => None,
            l => Some(l as usize - 1),
        }
    }

    fn push(&mut self, n: usize, g: f64, h: f64, parent: Option<usize>) {
        let link = self.link[n];
        if link & CLOSED != 0 || (link != 0 && f64::from(self.g[n]) <= g) {
            return;
        }
        if link == 0 {
            self.seen.push(n as u32);
        }
        self.g[n] = g as f32;
        self.link[n] = parent.map_or(ROOT, |p| p as u32 + 1);
        self.open.push(entry(g + WEIGHT * h, n));
    }

    /// The next node to expand (closed now), `None` when the side has run out.
    fn pop(&mut self) -> Option<usize> {
        while let Some(std::cmp::Reverse(e)) = self.open.pop() {
            let n = (e & 0xffff_ffff) as usize;
            // Closed already: a stale entry (a node is pushed again when its cost drops).
            if self.link[n] & CLOSED != 0 {
                continue;
            }
            self.link[n] |= CLOSED;
            return Some(n);
        }
        None
    }
}

/// Weight of the heuristic (weighted A*: a path at most this much longer than the shortest on
/// the grid, for far fewer expansions; the search stays exhaustive where there is none).
const WEIGHT: f64 = 2.0;
