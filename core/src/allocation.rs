//! Box-constrained QP thrust allocation (eq 14) with clarabel.
//!
//! Eq 14 is `min ‖Bτ - T_d‖²  s.t. τ_min ≤ τ ≤ τ_max`. The paper's `B` (eq 13) has rank 2, so
//! that minimiser is not unique; a small Tikhonov term makes it unique and continuous in `T_d`:
//!
//! `min ‖Bτ - T_d‖² + ε‖τ‖²  s.t. τ_min ≤ τ ≤ τ_max`,
//!
//! i.e. clarabel's `min ½τᵀPτ + qᵀτ, Aτ + s = b, s ≥ 0` with `P = BᵀB + εI` (upper triangle,
//! CSC), `q = -BᵀT_d`, `A = [I; -I]`, `b = [τ_max; -τ_min]` and one nonnegative cone.
//! `P`, `A` and `b` depend only on the vessel: [`Allocator`] builds the solver once (presolve off
//! so that clarabel accepts data updates) and each call only rewrites `q`.
//!
//! **Sway weight.** The rows of `‖Bτ - T_d‖²` are in N (X, Y) and N·m (N). For a layout that
//! can push sideways (a tunnel thruster), the sway row is weighted by `W_Y = (N_max / Y_max)²`
//! (m², [`sway_weight`]), `N_max`, `Y_max` the largest yaw moment and sway force the thrusters
//! give ([`crate::safety::Capability`]): a sway error then counts in N·m like a yaw error of
//! the same share of its capability, `min ‖W^½ (Bτ - T_d)‖² + ε‖τ‖²`. Without it a bow
//! thruster, which gives yaw only together with sway, was held back by the sway the guidance
//! asks to be 0: CyberShip II (`W_Y` = 0.30 m²) turned on the spot at 0.024 rad/s with 0.3 rad of
//! heading error (main propellers only, 0.04 of its 0.22 N·m), and took 1.50 times the plan's
//! time on the harbour scenes with LOS; weighted, 1.45 (see `core/tests/tracking_harbour.rs`).
//! The paper's layout has no sway row (`B`'s second row is 0, eq 13): `W_Y = 1`, eq 14 as it is.
//!
//! Clarabel's interior-point answer is then *polished* by a primal active-set method started
//! from it. This matters: `H` has the eigenvalue `ε` along `B`'s null space, where the objective
//! is so flat that clarabel's default stopping rule can leave `τ` several centinewtons from the
//! optimum. The polish ends on the exact optimum of a fixed active set, checked against the KKT
//! conditions; the answer is then exact to rounding and depends only on that active set, not on
//! the solver's iteration history (so a rebuilt solver gives bit-identical thrusts).
//! [`allocate_by_enumeration`] solves the same problem by enumerating all `3^n` active sets: the
//! test oracle.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error};
use crate::thrusters::ThrusterLayout;

/// Whether the allocation could stay inside the limits without any of them binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AllocationStatus {
    /// No limit is active: the unconstrained (regularized) least-squares answer.
    Exact,
    /// At least one thruster sits at a limit.
    Saturated,
}

/// How the QP was solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum QpOutcome {
    /// The unconstrained minimiser `H⁻¹ Bᵀ T_d` lies in the box, so it is the QP's optimum
    /// (no limit binds) and clarabel was not needed.
    Unconstrained,
    /// Clarabel solved it and the active-set polish confirmed the optimum.
    Polished,
    /// Clarabel solved it (possibly to reduced accuracy); the polish was not accepted and the
    /// interior-point answer, clipped to the box, is returned.
    Solved,
    /// Clarabel failed; the answer comes from the active-set enumeration.
    Enumerated,
}

/// The result of one allocation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Allocation {
    /// Thrust per thruster, N, always within `[τ_min, τ_max]`.
    pub thrust: Vec<f64>,
    /// Exact or saturated.
    pub status: AllocationStatus,
    /// The generalized force actually produced, `Bτ = [X N, Y N, N N·m]`.
    pub achieved: [f64; 3],
    /// How the QP was solved.
    pub outcome: QpOutcome,
}

/// A reusable eq-14 allocator for one thruster layout.
pub struct Allocator {
    layout: ThrusterLayout,
    epsilon: f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// `B`, 3 × n.
    b: DMatrix<f64>,
    /// `H = BᵀB + εI`, n × n.
    h: DMatrix<f64>,
    /// `√W_Y` ([`sway_weight`]), m: the sway row of `B` and of `T_d` is scaled by it.
    sway_scale: f64,
    /// Cholesky factor of `H` for the unconstrained minimiser.
    h_chol: nalgebra::linalg::Cholesky<f64, nalgebra::Dyn>,
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    fast_path: bool,
}

impl std::fmt::Debug for Allocator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Allocator")
            .field("thrusters", &self.layout.len())
            .field("epsilon", &self.epsilon)
            .field("lower", &self.lower)
            .field("upper", &self.upper)
            .finish_non_exhaustive()
    }
}

/// The weight `W_Y = (N_max / Y_max)²` (m²) of the sway row in the allocation (module docs) of
/// `layout`; 1 for a layout that cannot push sideways (or cannot yaw).
pub fn sway_weight(layout: &ThrusterLayout) -> f64 {
    let limits: Vec<(f64, f64)> = layout
        .min_thrust()
        .into_iter()
        .zip(layout.max_thrust())
        .collect();
    let cap = crate::safety::Capability::of_layout(layout, &limits);
    if cap.max_sway > 0.0 && cap.max_yaw > 0.0 {
        (cap.max_yaw / cap.max_sway).powi(2)
    } else {
        1.0
    }
}

/// `B` with its sway row scaled by `√W_Y` ([`sway_weight`]), and `√W_Y` (m).
fn weighted_configuration(layout: &ThrusterLayout) -> (DMatrix<f64>, f64) {
    let mut b = layout.configuration_matrix();
    let w = sway_weight(layout);
    let scale = w.sqrt();
    if w != 1.0 {
        for c in 0..b.ncols() {
            b[(1, c)] *= scale;
        }
    }
    (b, scale)
}

/// `T_d` with its sway component scaled by `scale` (`√W_Y`, m), non-finite components 0.
fn weighted_demand(td: [f64; 3], scale: f64) -> [f64; 3] {
    let td = td.map(|v| if v.is_finite() { v } else { 0.0 });
    if scale == 1.0 {
        td
    } else {
        [td[0], scale * td[1], td[2]]
    }
}

/// Default regularization `ε` of the allocation (dimensionless; `B` has entries of order 1).
pub const DEFAULT_EPSILON: f64 = 1e-4;

/// Clarabel settings: presolve off (data updates need it), no equilibration and no iterative
/// refinement (the data are well scaled and tiny), tolerances 1e-4: the active-set polish
/// finishes the answer exactly, clarabel only has to find the active set.
fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .equilibrate_enable(false)
        .iterative_refinement_enable(false)
        .tol_gap_abs(1e-4)
        .tol_gap_rel(1e-4)
        .tol_feas(1e-4)
        .tol_ktratio(1e-4)
        .max_iter(100)
        .build()
        .expect("static clarabel settings are valid")
}

impl Allocator {
    /// Sets up the QP for `layout` with regularization `epsilon` (> 0).
    pub fn new(layout: &ThrusterLayout, epsilon: f64) -> Result<Self, Error> {
        layout.validate("allocation")?;
        check_positive(|| "allocation regularization ε".into(), epsilon)?;
        let n = layout.len();
        let (b, sway_scale) = weighted_configuration(layout);
        let h = b.transpose() * &b + DMatrix::identity(n, n) * epsilon;
        // Upper triangle of P in CSC, all entries kept (explicit zeros too) so that the
        // sparsity pattern never depends on the layout's numbers.
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for c in 0..n {
            for r in 0..=c {
                rowval.push(r);
                nzval.push(h[(r, c)]);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // A = [I; -I] (2n × n).
        let a = CscMatrix::new(
            2 * n,
            n,
            (0..=n).map(|c| 2 * c).collect(),
            (0..n).flat_map(|c| [c, n + c]).collect(),
            (0..n).flat_map(|_| [1.0, -1.0]).collect(),
        );
        let lower = layout.min_thrust();
        let upper = layout.max_thrust();
        let bvec: Vec<f64> = upper
            .iter()
            .copied()
            .chain(lower.iter().map(|l| -l))
            .collect();
        let q = vec![0.0; n];
        let cones = [NonnegativeConeT(2 * n)];
        let solver = DefaultSolver::new(&p, &q, &a, &bvec, &cones, settings()).map_err(|e| {
            Error::Invalid {
                what: "allocation QP".into(),
                message: e.to_string(),
            }
        })?;
        let h_chol = h.clone().cholesky().ok_or_else(|| Error::Invalid {
            what: "allocation QP".into(),
            message: "BᵀB + εI is not positive definite".into(),
        })?;
        Ok(Self {
            layout: layout.clone(),
            epsilon,
            lower,
            upper,
            b,
            h,
            sway_scale,
            h_chol,
            solver,
            q,
            fast_path: true,
        })
    }

    /// The thruster layout.
    pub fn layout(&self) -> &ThrusterLayout {
        &self.layout
    }

    /// The regularization `ε`.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// With `true` (the default) a demand whose unconstrained minimiser lies inside the limits
    /// is answered without calling clarabel ([`QpOutcome::Unconstrained`]); with `false` every
    /// call goes through clarabel (for tests and benchmarks).
    pub fn set_fast_path(&mut self, on: bool) {
        self.fast_path = on;
    }

    /// Allocates the desired generalized force `td = [X N, Y N, N N·m]` (eq 14, regularized,
    /// sway weighted: module docs). Non-finite components of `td` are treated as 0.
    pub fn allocate(&mut self, td: [f64; 3]) -> Allocation {
        let td = td.map(|v| if v.is_finite() { v } else { 0.0 });
        let n = self.layout.len();
        let wtd = weighted_demand(td, self.sway_scale);
        let btd = self.b.transpose() * DVector::from_row_slice(&wtd);
        if self.fast_path {
            let t = self.h_chol.solve(&btd);
            if (0..n).all(|i| t[i] >= self.lower[i] && t[i] <= self.upper[i]) {
                return self.finish(t.as_slice().to_vec(), QpOutcome::Unconstrained);
            }
        }
        for i in 0..n {
            self.q[i] = -btd[i];
        }
        let solved = self.solver.update_q(&self.q).is_ok() && {
            self.solver.solve();
            matches!(
                self.solver.solution.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            )
        };
        let (thrust, outcome) = if solved {
            let sol = &self.solver.solution;
            let (x, z, sl) = (sol.x.clone(), sol.z.clone(), sol.s.clone());
            match self.polish(&x, &z, &sl, &btd) {
                Some(t) => (t, QpOutcome::Polished),
                None => (self.clip(x), QpOutcome::Solved),
            }
        } else {
            let t = allocate_by_enumeration(&self.layout, self.epsilon, td)
                .unwrap_or_else(|| self.clip(vec![0.0; n]));
            (t, QpOutcome::Enumerated)
        };
        self.finish(thrust, outcome)
    }

    fn clip(&self, mut x: Vec<f64>) -> Vec<f64> {
        for (i, v) in x.iter_mut().enumerate() {
            *v = v.clamp(self.lower[i], self.upper[i]);
        }
        x
    }

    fn finish(&self, thrust: Vec<f64>, outcome: QpOutcome) -> Allocation {
        let status = if thrust
            .iter()
            .enumerate()
            .any(|(i, &t)| at_bound(t, self.lower[i], self.upper[i]))
        {
            AllocationStatus::Saturated
        } else {
            AllocationStatus::Exact
        };
        Allocation {
            achieved: self.layout.generalized_force(&thrust),
            thrust,
            status,
            outcome,
        }
    }

    /// Finishes clarabel's answer `x` exactly with a primal active-set method (Nocedal & Wright,
    /// *Numerical Optimization*, alg. 16.3) started from `x` clipped to the box, with the
    /// bounds clarabel reports active as the working set (multiplier `z` larger than slack `s`,
    /// or `x` within a hair of the bound). Each iteration solves the reduced
    /// equality problem `H_FF τ_F = (Bᵀ T_d)_F - H_FW τ_W` on the free set `F`, then either
    /// steps to it (adding the blocking bound if it leaves the box) or drops the working bound
    /// with the most wrongly signed multiplier. Returns `None` if it has not converged after a
    /// few iterations (it normally needs 0-2 from clarabel's point).
    fn polish(&self, x: &[f64], z: &[f64], sl: &[f64], btd: &DVector<f64>) -> Option<Vec<f64>> {
        let n = x.len();
        let (lo, hi) = (&self.lower, &self.upper);
        // bound[i]: 0 free, -1 at lower, +1 at upper.
        let mut bound = vec![0i8; n];
        let mut t = self.clip(x.to_vec());
        // Rows 0..n of A are the upper bounds, rows n..2n the lower ones.
        let active = |row: usize| z.get(row).zip(sl.get(row)).is_some_and(|(z, s)| z > s);
        for i in 0..n {
            let tol = 1e-6 * (hi[i] - lo[i]).max(1.0);
            if active(i) && !active(n + i) {
                bound[i] = 1;
                t[i] = hi[i];
            } else if active(n + i) && !active(i) {
                bound[i] = -1;
                t[i] = lo[i];
            } else if t[i] >= hi[i] - tol {
                bound[i] = 1;
                t[i] = hi[i];
            } else if t[i] <= lo[i] + tol {
                bound[i] = -1;
                t[i] = lo[i];
            }
        }
        for _ in 0..(4 * n + 8) {
            let target = self.reduced_solution(&bound, btd)?;
            // Largest step α ∈ [0, 1] from t towards target that stays in the box.
            let mut alpha = 1.0;
            let mut blocking = None;
            for i in 0..n {
                let d = target[i] - t[i];
                if bound[i] == 0 && d > 0.0 && target[i] > hi[i] {
                    let a = (hi[i] - t[i]) / d;
                    if a < alpha {
                        alpha = a;
                        blocking = Some((i, 1));
                    }
                } else if bound[i] == 0 && d < 0.0 && target[i] < lo[i] {
                    let a = (lo[i] - t[i]) / d;
                    if a < alpha {
                        alpha = a;
                        blocking = Some((i, -1));
                    }
                }
            }
            if let Some((i, side)) = blocking {
                for j in 0..n {
                    t[j] += alpha * (target[j] - t[j]);
                }
                bound[i] = side;
                t[i] = if side > 0 { hi[i] } else { lo[i] };
                continue;
            }
            t = target;
            // Multipliers of the working bounds: g = Hτ - Bᵀ T_d must be ≤ 0 at an upper bound
            // and ≥ 0 at a lower bound.
            let scale = btd.amax().max(1.0);
            let mut worst = None;
            let mut worst_g = 1e-9 * scale;
            for i in 0..n {
                if bound[i] == 0 {
                    continue;
                }
                let g: f64 = (0..n).map(|j| self.h[(i, j)] * t[j]).sum::<f64>() - btd[i];
                let wrong = f64::from(bound[i]) * g;
                if wrong > worst_g {
                    worst_g = wrong;
                    worst = Some(i);
                }
            }
            match worst {
                Some(i) => bound[i] = 0,
                None => return kkt_holds(&self.h, btd, lo, hi, &t).then_some(t),
            }
        }
        None
    }

    /// Solution of the equality problem with the working bounds fixed (`bound[i]` = ±1) and the
    /// other coordinates free.
    fn reduced_solution(&self, bound: &[i8], btd: &DVector<f64>) -> Option<Vec<f64>> {
        let n = bound.len();
        let mut t = vec![0.0; n];
        for i in 0..n {
            t[i] = match bound[i] {
                1 => self.upper[i],
                -1 => self.lower[i],
                _ => 0.0,
            };
        }
        let free: Vec<usize> = (0..n).filter(|&i| bound[i] == 0).collect();
        if free.is_empty() {
            return Some(t);
        }
        let k = free.len();
        let hff = DMatrix::from_fn(k, k, |r, c| self.h[(free[r], free[c])]);
        let rhs = DVector::from_fn(k, |r, _| {
            let i = free[r];
            btd[i]
                - (0..n)
                    .filter(|&j| bound[j] != 0)
                    .map(|j| self.h[(i, j)] * t[j])
                    .sum::<f64>()
        });
        let sol = hff.cholesky()?.solve(&rhs);
        for (r, &i) in free.iter().enumerate() {
            t[i] = sol[r];
        }
        Some(t)
    }
}

fn at_bound(t: f64, lo: f64, hi: f64) -> bool {
    let tol = 1e-9 * (hi - lo).max(1.0);
    t >= hi - tol || t <= lo + tol
}

/// KKT conditions of `min ½τᵀHτ - cᵀτ` on the box: feasible; gradient `g = Hτ - c` zero on free
/// coordinates, `≤ 0` at an upper bound, `≥ 0` at a lower bound (to a small tolerance).
fn kkt_holds(h: &DMatrix<f64>, c: &DVector<f64>, lo: &[f64], hi: &[f64], t: &[f64]) -> bool {
    let n = t.len();
    let scale = c.amax().max(1.0);
    for i in 0..n {
        let feas_tol = 1e-9 * (hi[i] - lo[i]).max(1.0);
        if !t[i].is_finite() || t[i] > hi[i] + feas_tol || t[i] < lo[i] - feas_tol {
            return false;
        }
        let g: f64 = (0..n).map(|j| h[(i, j)] * t[j]).sum::<f64>() - c[i];
        let gtol = 1e-7 * scale;
        let at_hi = t[i] >= hi[i] - feas_tol;
        let at_lo = t[i] <= lo[i] + feas_tol;
        let ok = if at_hi && at_lo {
            true
        } else if at_hi {
            g <= gtol
        } else if at_lo {
            g >= -gtol
        } else {
            g.abs() <= gtol
        };
        if !ok {
            return false;
        }
    }
    true
}

/// Exact solution of the regularized eq 14 by enumerating all `3^n` active sets (each thruster
/// free, at its lower or at its upper limit) and returning the one candidate that satisfies the
/// KKT conditions (the problem is strictly convex, so that candidate is the unique optimum).
///
/// Meant as a test oracle and a fallback for small layouts: returns `None` for more than 8
/// thrusters, for `ε ≤ 0` or when no candidate passes (which rounding alone cannot cause).
pub fn allocate_by_enumeration(
    layout: &ThrusterLayout,
    epsilon: f64,
    td: [f64; 3],
) -> Option<Vec<f64>> {
    let n = layout.len();
    if n == 0 || n > 8 || epsilon.is_nan() || epsilon <= 0.0 {
        return None;
    }
    let (b, scale) = weighted_configuration(layout);
    let h = b.transpose() * &b + DMatrix::identity(n, n) * epsilon;
    let c = b.transpose() * DVector::from_row_slice(&weighted_demand(td, scale));
    let (lo, hi) = (layout.min_thrust(), layout.max_thrust());
    let mut best: Option<(f64, Vec<f64>)> = None;
    for code in 0..3usize.pow(n as u32) {
        // state of thruster i: 0 free, 1 lower, 2 upper.
        let mut t = vec![0.0; n];
        let mut free = Vec::new();
        let mut rest = code;
        for i in 0..n {
            match rest % 3 {
                0 => free.push(i),
                1 => t[i] = lo[i],
                _ => t[i] = hi[i],
            }
            rest /= 3;
        }
        if !free.is_empty() {
            let k = free.len();
            let m = DMatrix::from_fn(k, k, |r, cc| h[(free[r], free[cc])]);
            let rhs = DVector::from_fn(k, |r, _| {
                c[free[r]]
                    - (0..n)
                        .filter(|j| !free.contains(j))
                        .map(|j| h[(free[r], j)] * t[j])
                        .sum::<f64>()
            });
            let Some(sol) = m.lu().solve(&rhs) else {
                continue;
            };
            for (r, &i) in free.iter().enumerate() {
                t[i] = sol[r];
            }
        }
        if kkt_holds(&h, &c, &lo, &hi, &t) {
            // Several sets can describe the same point (a weakly active bound); keep the
            // best objective.
            let tv = DVector::from_column_slice(&t);
            let obj = 0.5 * (tv.transpose() * &h * &tv)[0] - c.dot(&tv);
            if best.as_ref().is_none_or(|(o, _)| obj < *o) {
                best = Some((obj, t));
            }
        }
    }
    best.map(|(_, t)| t)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn otter() -> ThrusterLayout {
        crate::vessel::VesselParams::otter().thrusters
    }

    /// Objective of the regularized eq 14.
    fn objective(layout: &ThrusterLayout, eps: f64, td: [f64; 3], t: &[f64]) -> f64 {
        let f = layout.generalized_force(t);
        let w = [1.0, sway_weight(layout), 1.0];
        (0..3).map(|k| w[k] * (f[k] - td[k]).powi(2)).sum::<f64>()
            + eps * t.iter().map(|x| x * x).sum::<f64>()
    }

    #[test]
    fn sway_weight_is_the_square_of_yaw_over_sway_capability() {
        assert_eq!(
            sway_weight(&otter()),
            1.0,
            "the paper's layout has no sway row"
        );
        // CyberShip II: mains at ±0.055 m (+0.75 / -0.4 N), bow 0.3875 m ahead (±0.4 N).
        let l = crate::vessel::VesselParams::cybership2().thrusters;
        let n_max: f64 = 0.055 * 0.75 + 0.055 * 0.4 + 0.3875 * 0.4;
        let w = sway_weight(&l);
        assert!((w - (n_max / 0.4).powi(2)).abs() < 1e-12, "{w}");
        assert!((w - 0.297).abs() < 1e-3, "{w}");
    }

    #[test]
    fn a_bow_thruster_is_used_for_yaw() {
        // A turn on the spot that also asks for no sway (the guidance's hold): the unweighted
        // eq 14 left the bow idle (0.013 N) and gave 0.047 N·m, from the mains; weighted, the
        // bow helps turn the boat (at the price of sway, which only the bow can give): more
        // than the mains can give at all, 0.055 m × (0.75 + 0.4) N = 0.063 N·m.
        let l = crate::vessel::VesselParams::cybership2().thrusters;
        let td = [-0.05, -0.05, 0.21];
        let mut a = Allocator::new(&l, DEFAULT_EPSILON).unwrap();
        let r = a.allocate(td);
        let o = allocate_by_enumeration(&l, DEFAULT_EPSILON, td).unwrap();
        for i in 0..3 {
            assert!((r.thrust[i] - o[i]).abs() < 1e-6, "{r:?} vs {o:?}");
        }
        assert!(r.thrust[2] > 0.1, "bow thrust {r:?}");
        assert!(r.achieved[2] > 0.08, "yaw moment {r:?}");
        // It is the weighted optimum: no box point sampled does better.
        let best = objective(&l, DEFAULT_EPSILON, td, &r.thrust);
        for k in 0..2000 {
            let p: Vec<f64> = l
                .thrusters
                .iter()
                .enumerate()
                .map(|(i, th)| {
                    let s = ((k * 7 + i * 13) % 50) as f64 / 49.0;
                    -th.max_reverse + s * (th.max_forward + th.max_reverse)
                })
                .collect();
            assert!(objective(&l, DEFAULT_EPSILON, td, &p) >= best - 1e-9);
        }
    }

    #[test]
    fn inside_the_limits_the_demand_is_met() {
        let l = otter();
        let mut a = Allocator::new(&l, DEFAULT_EPSILON).unwrap();
        let r = a.allocate([150.0, 0.0, 20.0]);
        assert_eq!(r.status, AllocationStatus::Exact);
        assert_eq!(r.outcome, QpOutcome::Unconstrained);
        a.set_fast_path(false);
        let r2 = a.allocate([150.0, 0.0, 20.0]);
        assert_eq!(r2.outcome, QpOutcome::Polished);
        assert_eq!(r2.status, AllocationStatus::Exact);
        for i in 0..3 {
            assert!((r.thrust[i] - r2.thrust[i]).abs() < 1e-9);
        }
        assert!(
            (r.achieved[0] - 150.0).abs() < 0.1 && (r.achieved[2] - 20.0).abs() < 0.1,
            "{r:?}"
        );
    }

    #[test]
    fn beyond_the_limits_it_saturates() {
        let l = otter();
        let mut a = Allocator::new(&l, DEFAULT_EPSILON).unwrap();
        let r = a.allocate([1000.0, 0.0, 0.0]);
        assert_eq!(r.status, AllocationStatus::Saturated);
        for t in &r.thrust {
            assert!((t - 119.7).abs() < 1e-9, "{r:?}");
        }
        let r = a.allocate([-1000.0, 0.0, 0.0]);
        for t in &r.thrust {
            assert!((t + 66.7).abs() < 1e-9, "{r:?}");
        }
    }

    #[test]
    fn cybership_layout_with_a_bow_thruster() {
        let l = crate::vessel::VesselParams::cybership2().thrusters;
        let mut a = Allocator::new(&l, DEFAULT_EPSILON).unwrap();
        let r = a.allocate([0.5, 0.1, 0.02]);
        let o = allocate_by_enumeration(&l, DEFAULT_EPSILON, [0.5, 0.1, 0.02]).unwrap();
        for i in 0..3 {
            assert!((r.thrust[i] - o[i]).abs() < 1e-6);
        }
        assert!(
            (r.achieved[1] - 0.1).abs() < 1e-3,
            "sway is reachable: {r:?}"
        );
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(Allocator::new(&otter(), 0.0).is_err());
        assert!(Allocator::new(&otter(), f64::NAN).is_err());
        assert!(Allocator::new(&ThrusterLayout { thrusters: vec![] }, 1e-4).is_err());
    }

    #[test]
    fn non_finite_demand_does_not_panic() {
        let mut a = Allocator::new(&otter(), DEFAULT_EPSILON).unwrap();
        let r = a.allocate([f64::NAN, f64::INFINITY, 3.0]);
        assert!(r.thrust.iter().all(|t| t.is_finite()));
    }

    fn td_strategy() -> impl Strategy<Value = [f64; 3]> {
        // In and well beyond the Otter's reach (X up to 359 N, N up to ±73 N·m).
        (-800.0..800.0f64, -100.0..100.0f64, -200.0..200.0f64).prop_map(|(x, y, n)| [x, y, n])
    }

    /// A layout with different limits per thruster, some unidirectional.
    fn random_layout() -> impl Strategy<Value = ThrusterLayout> {
        (
            0.1..2.0f64,
            prop::collection::vec((1.0..200.0f64, 0.0..150.0f64), 3),
        )
            .prop_map(|(l, lims)| {
                let mut layout = ThrusterLayout::paper(l, 1.0, 1.0);
                for (t, (f, r)) in layout.thrusters.iter_mut().zip(lims) {
                    t.max_forward = f;
                    t.max_reverse = r;
                }
                layout
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn equals_the_enumeration_oracle(layout in random_layout(), td in td_strategy()) {
            let mut a = Allocator::new(&layout, DEFAULT_EPSILON).unwrap();
            let o = allocate_by_enumeration(&layout, DEFAULT_EPSILON, td).unwrap();
            let fast = a.allocate(td);
            a.set_fast_path(false);
            let r = a.allocate(td);
            prop_assert_eq!(r.outcome, QpOutcome::Polished);
            for i in 0..3 {
                prop_assert!((fast.thrust[i] - o[i]).abs() <= 1e-6, "fast path, thruster {i}");
                prop_assert!((r.thrust[i] - o[i]).abs() <= 1e-6, "thruster {i}: {} vs {}", r.thrust[i], o[i]);
                let th = &layout.thrusters[i];
                prop_assert!(r.thrust[i] <= th.max_forward && r.thrust[i] >= -th.max_reverse);
            }
            // And the oracle really is optimal: no random feasible point does better.
            let best = objective(&layout, DEFAULT_EPSILON, td, &o);
            for k in 0..50 {
                let p: Vec<f64> = layout.thrusters.iter().enumerate().map(|(i, th)| {
                    let s = ((k * 7 + i * 13) % 50) as f64 / 49.0;
                    -th.max_reverse + s * (th.max_forward + th.max_reverse)
                }).collect();
                prop_assert!(objective(&layout, DEFAULT_EPSILON, td, &p) >= best - 1e-9);
            }
        }

        #[test]
        fn is_continuous_in_td(td in td_strategy(), dir in td_strategy(), h in 1e-4..1.0f64) {
            // Nonexpansive in the H-norm: ‖Δτ‖ ≤ ‖Δ T_d‖ / √ε.
            let layout = otter();
            let mut a = Allocator::new(&layout, DEFAULT_EPSILON).unwrap();
            let norm = (dir[0].powi(2) + dir[1].powi(2) + dir[2].powi(2)).sqrt().max(1e-9);
            let td2 = [td[0] + h * dir[0] / norm, td[1] + h * dir[1] / norm, td[2] + h * dir[2] / norm];
            let r1 = a.allocate(td);
            let r2 = a.allocate(td2);
            let d = (0..3).map(|i| (r1.thrust[i] - r2.thrust[i]).powi(2)).sum::<f64>().sqrt();
            prop_assert!(d <= h / DEFAULT_EPSILON.sqrt() + 1e-6, "jump {d} for a step {h}");
            // In the surge/yaw plane B has full row rank and the bound is much tighter.
            let mut a2 = Allocator::new(&layout, DEFAULT_EPSILON).unwrap();
            let r3 = a2.allocate([td2[0], td[1], td[2]]);
            let d = (0..3).map(|i| (r1.thrust[i] - r3.thrust[i]).powi(2)).sum::<f64>().sqrt();
            prop_assert!(d <= 10.0 * h + 1e-6, "surge step {h} moved τ by {d}");
        }
    }
}
