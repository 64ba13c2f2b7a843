//! Occupancy grid for the baseline planners (§5.1): a regular lattice of nodes, 2-D on the water
//! plane (`z = 0`) or 3-D, each node free or blocked.
//!
//! Node `(i, j, k)` sits at `origin + cell·(i, j, k)` (NED metres), so the paper's start
//! `(0, 0, 0)` and goal `(40, 40, 0)` fall exactly on nodes of a grid with origin `(0, 0, 0)`.
//! A node is *blocked* when it lies inside any obstacle grown by the permitted distance `D0`
//! ([`OccupancyGrid::block_obstacles`]); moves between nodes are 8-connected in 2-D and
//! 26-connected in 3-D, and a diagonal move may not cut a corner (every node of the unit box
//! it crosses must be free).

use crate::distance::shortest_distance_2d;
use crate::error::Error;
use crate::obstacle::Superquadric;
use crate::Vec3;

/// Largest number of nodes a grid may have (guards against a tiny cell on a big area).
pub const MAX_NODES: usize = 50_000_000;

/// One neighbour move: the lattice offset, its length in cells, and the offsets of the nodes
/// of the unit box it crosses that must be free as well (no corner cutting).
#[derive(Clone, Debug, PartialEq)]
pub struct Move {
    /// Offset in nodes along x, y, z (each −1, 0 or 1).
    pub offset: [i64; 3],
    /// Length of the move in cells: 1, √2 or √3.
    pub length: f64,
    /// Offsets (relative to the source node) that must be free for the move to be allowed.
    pub sides: Vec<[i64; 3]>,
}

/// A regular lattice of free/blocked nodes in the NED frame.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    blocked: Vec<bool>,
    moves: Vec<Move>,
    three_d: bool,
}

impl OccupancyGrid {
    /// An all-free grid covering the box `[min, max]` with node spacing `cell` (m).
    ///
    /// With `three_d == false` the grid is the plane `z = min.z` (one layer, 8-connected);
    /// otherwise it spans `min.z..=max.z` (26-connected). The box is rounded up to whole cells.
    pub fn new(min: Vec3, max: Vec3, cell: f64, three_d: bool) -> Result<Self, Error> {
        crate::error::check_positive(|| "grid cell size".into(), cell)?;
        for (name, v) in [("grid min", min), ("grid max", max)] {
            for c in v.iter() {
                crate::error::check_finite(|| name.into(), *c)?;
            }
        }
        let axes = if three_d { 3 } else { 2 };
        let mut dims = [1usize; 3];
        for a in 0..axes {
            let span = max[a] - min[a];
            if span <= 0.0 {
                return Err(Error::OutOfRange {
                    what: format!("grid extent along axis {a} (max - min)"),
                    value: span,
                    expected: "> 0".into(),
                });
            }
            // The small tolerance keeps an exact multiple (40 m / 0.25 m) from gaining a node.
            dims[a] = (span / cell - 1e-9).ceil() as usize + 1;
        }
        let n = dims.iter().try_fold(1usize, |acc, d| acc.checked_mul(*d));
        match n {
            Some(n) if n <= MAX_NODES => {}
            _ => {
                return Err(Error::OutOfRange {
                    what: "grid node count".into(),
                    value: dims.iter().map(|d| *d as f64).product(),
                    expected: format!("at most {MAX_NODES} nodes: use a larger cell"),
                })
            }
        }
        let n = dims[0] * dims[1] * dims[2];
        Ok(Self {
            origin: min,
            cell,
            dims,
            blocked: vec![false; n],
            moves: moves(three_d),
            three_d,
        })
    }

    /// Node spacing, m.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Position of node `(0, 0, 0)`, NED m.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Nodes along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// `true` for a 3-D (26-connected) grid.
    pub fn is_3d(&self) -> bool {
        self.three_d
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.blocked.len()
    }

    /// `true` if the grid has no nodes (never, for a grid built by [`OccupancyGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty()
    }

    /// The neighbour moves (8 in 2-D, 26 in 3-D).
    pub fn moves(&self) -> &[Move] {
        &self.moves
    }

    /// Linear index of node `(i, j, k)`.
    pub fn index(&self, ijk: [usize; 3]) -> usize {
        (ijk[2] * self.dims[1] + ijk[1]) * self.dims[0] + ijk[0]
    }

    /// Node coordinates of linear index `idx`.
    pub fn ijk(&self, idx: usize) -> [usize; 3] {
        let i = idx % self.dims[0];
        let j = (idx / self.dims[0]) % self.dims[1];
        let k = idx / (self.dims[0] * self.dims[1]);
        [i, j, k]
    }

    /// Position of node `idx`, NED m.
    pub fn position(&self, idx: usize) -> Vec3 {
        let [i, j, k] = self.ijk(idx);
        self.origin + Vec3::new(i as f64, j as f64, k as f64) * self.cell
    }

    /// The node nearest to `p`, or `None` if `p` is more than half a cell outside the grid.
    pub fn nearest(&self, p: &Vec3) -> Option<usize> {
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.origin[a]) / self.cell).round();
            if !t.is_finite() || t < 0.0 || t >= self.dims[a] as f64 {
                return None;
            }
            ijk[a] = t as usize;
        }
        Some(self.index(ijk))
    }

    /// The free node nearest to `p` among the corners of the grid cell containing `p` (so a
    /// straight move from `p` to it stays within one cell), else the nearest node even if
    /// blocked; `None` if `p` is more than half a cell outside the grid.
    pub fn nearest_free(&self, p: &Vec3) -> Option<usize> {
        let nearest = self.nearest(p)?;
        if !self.blocked[nearest] {
            return Some(nearest);
        }
        let mut cand = [[0usize; 2]; 3];
        for a in 0..3 {
            let t = ((p[a] - self.origin[a]) / self.cell).clamp(0.0, self.dims[a] as f64 - 1.0);
            cand[a] = [t.floor() as usize, t.ceil() as usize];
        }
        let mut best: Option<(f64, usize)> = None;
        for &k in &cand[2] {
            for &j in &cand[1] {
                for &i in &cand[0] {
                    let idx = self.index([i, j, k]);
                    if self.blocked[idx] {
                        continue;
                    }
                    let d = (self.position(idx) - p).norm();
                    if best.is_none_or(|(bd, bi)| d < bd || (d == bd && idx < bi)) {
                        best = Some((d, idx));
                    }
                }
            }
        }
        Some(best.map_or(nearest, |(_, i)| i))
    }

    /// Whether node `idx` is blocked.
    pub fn is_blocked(&self, idx: usize) -> bool {
        self.blocked[idx]
    }

    /// Sets node `idx` blocked or free.
    pub fn set_blocked(&mut self, idx: usize, blocked: bool) {
        self.blocked[idx] = blocked;
    }

    /// Number of blocked nodes.
    pub fn blocked_count(&self) -> usize {
        self.blocked.iter().filter(|b| **b).count()
    }

    /// Indices of the blocked nodes, ascending.
    pub fn blocked_nodes(&self) -> Vec<usize> {
        (0..self.len()).filter(|i| self.blocked[*i]).collect()
    }

    /// Blocks every node in the box `[lo, hi]` for which `inside(position)` holds.
    pub fn block_where(&mut self, lo: &Vec3, hi: &Vec3, inside: impl Fn(&Vec3) -> bool) {
        let mut range = [(0usize, 0usize); 3];
        for a in 0..3 {
            let l = ((lo[a] - self.origin[a]) / self.cell).ceil().max(0.0);
            let h = ((hi[a] - self.origin[a]) / self.cell)
                .floor()
                .min(self.dims[a] as f64 - 1.0);
            if l.is_nan() || h.is_nan() || l > h {
                return; // box misses the grid (or is NaN)
            }
            range[a] = (l as usize, h as usize);
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    let idx = self.index([i, j, k]);
                    if !self.blocked[idx] && inside(&self.position(idx)) {
                        self.blocked[idx] = true;
                    }
                }
            }
        }
    }

    /// Blocks every node inside an obstacle grown by `d0` (m).
    ///
    /// The grown obstacle is the superquadric with the same centre and exponents and semi-axes
    /// `a + d0, b + d0, c + d0`: `F_grown(ξ) < 1` (eq 56). For spheres this is exactly the set of
    /// points closer than `d0` to the surface; for ellipsoids and boxes (the Table 1 cells) it
    /// contains that set. Only nodes in the grown obstacle's bounding box
    /// `centre ± (axes + d0)` are tested (F < 1 implies |x − x0| < a, and likewise for y, z).
    pub fn block_obstacles(&mut self, obstacles: &[Superquadric], d0: f64) {
        let d0 = if d0.is_finite() { d0.max(0.0) } else { 0.0 };
        for o in obstacles {
            let grown = Superquadric {
                axes: o.axes.add_scalar(d0),
                ..o.clone()
            };
            let half = grown.axes;
            self.block_where(&(o.center - half), &(o.center + half), |p| {
                grown.value(p) < 1.0
            });
        }
    }

    /// Blocks every node of the water plane within `d0` (m) of an obstacle's waterline: inside
    /// it (`F < 1`) or at an exact distance `D* < d0` ([`shortest_distance_2d`]). Unlike
    /// [`OccupancyGrid::block_obstacles`] (axes grown by `d0`, which an elongated shape's safety
    /// band overhangs at its tips) this is the D0-grown waterline itself: the truth the
    /// planner's completeness is tested against.
    pub fn block_waterline_bands(&mut self, obstacles: &[Superquadric], d0: f64) {
        let d0 = if d0.is_finite() { d0.max(0.0) } else { 0.0 };
        let z = self.origin.z;
        for o in obstacles {
            let Some(w) = o.cross_section(z) else {
                continue;
            };
            let half = Vec3::new(w.axes[0] + d0, w.axes[1] + d0, 0.0);
            let c = Vec3::new(w.center[0], w.center[1], z);
            self.block_where(&(c - half), &(c + half), |p| {
                w.value(p.x, p.y) < 1.0 || shortest_distance_2d(&w, [p.x, p.y], None).distance < d0
            });
        }
    }

    /// The node reached from `idx` by `m`, if it is on the grid, free, and no corner is cut.
    #[inline]
    pub fn step(&self, idx: usize, m: &Move) -> Option<usize> {
        let to = self.offset(idx, m.offset)?;
        if self.blocked[to] {
            return None;
        }
        for s in &m.sides {
            match self.offset(idx, *s) {
                Some(n) if !self.blocked[n] => {}
                _ => return None,
            }
        }
        Some(to)
    }

    #[inline]
    fn offset(&self, idx: usize, d: [i64; 3]) -> Option<usize> {
        let ijk = self.ijk(idx);
        let mut out = [0usize; 3];
        for a in 0..3 {
            let v = ijk[a] as i64 + d[a];
            if v < 0 || v >= self.dims[a] as i64 {
                return None;
            }
            out[a] = v as usize;
        }
        Some(self.index(out))
    }
}

/// The 8 (2-D) or 26 (3-D) neighbour moves with their corner-cutting side nodes.
fn moves(three_d: bool) -> Vec<Move> {
    let zs: &[i64] = if three_d { &[-1, 0, 1] } else { &[0] };
    let mut out = Vec::new();
    for &dz in zs {
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let d = [dx, dy, dz];
                if d == [0, 0, 0] {
                    continue;
                }
                let nonzero = d.iter().filter(|c| **c != 0).count();
                // Every other corner of the unit box spanned by d: e_i ∈ {0, d_i}, e ∉ {0, d}.
                let mut sides = Vec::new();
                for mask in 1u8..7 {
                    let e = [
                        if mask & 1 != 0 { dx } else { 0 },
                        if mask & 2 != 0 { dy } else { 0 },
                        if mask & 4 != 0 { dz } else { 0 },
                    ];
                    if e != [0, 0, 0] && e != d && !sides.contains(&e) {
                        sides.push(e);
                    }
                }
                out.push(Move {
                    offset: d,
                    length: (nonzero as f64).sqrt(),
                    sides,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_maps_both_ways() {
        let g = OccupancyGrid::new(Vec3::zeros(), Vec3::new(40.0, 40.0, 0.0), 0.25, false).unwrap();
        assert_eq!(g.dims(), [161, 161, 1]);
        let goal = g.nearest(&Vec3::new(40.0, 40.0, 0.0)).unwrap();
        assert_eq!(g.position(goal), Vec3::new(40.0, 40.0, 0.0));
        assert_eq!(g.ijk(goal), [160, 160, 0]);
        assert!(g.nearest(&Vec3::new(40.2, 0.0, 0.0)).is_none());
        assert_eq!(g.moves().len(), 8);
        let g3 = OccupancyGrid::new(
            Vec3::new(0.0, 0.0, -4.0),
            Vec3::new(4.0, 4.0, 0.0),
            1.0,
            true,
        )
        .unwrap();
        assert_eq!(g3.dims(), [5, 5, 5]);
        assert_eq!(g3.moves().len(), 26);
        let m111 = g3.moves().iter().find(|m| m.offset == [1, 1, 1]).unwrap();
        assert_eq!(m111.sides.len(), 6);
        assert!((m111.length - 3f64.sqrt()).abs() < 1e-12);
        for idx in [0, 7, 124] {
            assert_eq!(g3.nearest(&g3.position(idx)), Some(idx));
        }
        // nearest_free: a blocked nearest node gives way to a free corner of the same cell
        let mut g =
            OccupancyGrid::new(Vec3::zeros(), Vec3::new(4.0, 4.0, 0.0), 1.0, false).unwrap();
        let p = Vec3::new(1.4, 1.3, 0.0);
        let n = g.nearest(&p).unwrap();
        assert_eq!(g.nearest_free(&p), Some(n));
        g.set_blocked(n, true);
        assert_eq!(g.nearest_free(&p), Some(g.index([2, 1, 0])));
        for ij in [[2, 1], [1, 2], [2, 2]] {
            let i = g.index([ij[0], ij[1], 0]);
            g.set_blocked(i, true);
        }
        assert_eq!(
            g.nearest_free(&p),
            Some(n),
            "all corners blocked: the nearest"
        );
    }

    #[test]
    fn bad_sizes_are_errors() {
        let z = Vec3::zeros();
        let p = Vec3::new(1.0, 1.0, 1.0);
        assert!(matches!(
            OccupancyGrid::new(z, p, 0.0, false),
            Err(Error::NotPositive { .. })
        ));
        assert!(matches!(
            OccupancyGrid::new(p, z, 0.1, false),
            Err(Error::OutOfRange { .. })
        ));
        assert!(matches!(
            OccupancyGrid::new(z, Vec3::new(1e6, 1e6, 1e6), 1e-3, true),
            Err(Error::OutOfRange { .. })
        ));
    }

    #[test]
    fn no_corner_cutting() {
        let mut g =
            OccupancyGrid::new(Vec3::zeros(), Vec3::new(2.0, 2.0, 0.0), 1.0, false).unwrap();
        let a = g.index([0, 0, 0]);
        let diag = g
            .moves()
            .iter()
            .find(|m| m.offset == [1, 1, 0])
            .unwrap()
            .clone();
        assert_eq!(g.step(a, &diag), Some(g.index([1, 1, 0])));
        let side = g.index([1, 0, 0]);
        g.set_blocked(side, true);
        assert_eq!(g.step(a, &diag), None, "diagonal past a blocked side node");
    }

    #[test]
    fn grown_box_blocks_its_neighbourhood() {
        let mut g =
            OccupancyGrid::new(Vec3::zeros(), Vec3::new(10.0, 10.0, 0.0), 0.5, false).unwrap();
        let b = Superquadric {
            label: "box".into(),
            center: Vec3::new(5.0, 5.0, 0.0),
            axes: Vec3::new(0.5, 0.5, 0.5),
            exponents: Vec3::new(10.0, 10.0, 10.0),
        };
        g.block_obstacles(std::slice::from_ref(&b), 1.0);
        // grown half-size 1.5: nodes at |dx|, |dy| <= 1.0 are surely inside, 2.0 surely outside
        for (x, y, want) in [
            (5.0, 5.0, true),
            (6.0, 6.0, true),
            (4.0, 5.0, true),
            (7.0, 5.0, false),
            (5.0, 3.0, false),
        ] {
            let i = g.nearest(&Vec3::new(x, y, 0.0)).unwrap();
            assert_eq!(g.is_blocked(i), want, "({x}, {y})");
        }
        assert_eq!(g.blocked_count(), 25);
    }
}
