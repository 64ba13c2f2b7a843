//! The shortest distance `D*` from a point to an obstacle's surface and its foot point (eqs 2-9).
//!
//! The paper finds the foot `Q` from `RQ × n_q = 0` by Gauss-Newton on eq 1's `(u, v)`. That map
//! is badly conditioned for the shapes of Table 2: for the flat-topped cylinders (`f = 10`) the
//! whole side wall lives in `|v| < 10⁻³`, and for the cones (`f = 0.3`) `f_v` is unbounded on the
//! rim. We therefore parametrise the same surface radially: a direction `ω(θ, φ)` in the scaled
//! space `s = (ξ-ξ0)/a` meets the surface at the radius `r(ω)` solving `Σ|r ω_i|^(2e_i) = 1`
//! (monotone in `r`, solved by Newton in `ln r`), and `Q = ξ0 + r·(a ω_x, b ω_y, c ω_z)`.
//! The foot-point condition `RQ ∥ n_q` is the stationarity of `½‖Q(θ, φ) - R‖²`, which we solve
//! by damped Newton (Levenberg-Marquardt), warm-started from the previous foot and guarded by the
//! radial projection of `R` (eq 2's initial guess). Ridges where `∇F` is unbounded (an exponent
//! `2e_i < 1`, e.g. the cones' rim) are tried as explicit candidates, where the smooth solver
//! cannot converge. Tests hold the result against a brute-force search to 1e-6 m.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use crate::obstacle::{ipow, Superellipse, Superquadric};
use crate::Vec3;

/// A foot point on an obstacle's surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Foot {
    /// Signed shortest distance `D*`, m: positive outside, negative inside.
    pub distance: f64,
    /// The foot point `Q`, m.
    pub point: Vec3,
    /// Outward unit normal at `Q` (the direction `Q → R` outside).
    pub normal: Vec3,
    /// Radial parameters `(θ, φ)` of `Q`, for warm starts (in 2-D, `φ = 0`).
    pub param: [f64; 2],
}

/// Radius `r` with `Σ |r ω_i|^(m_i) = 1`, for `ω` not all zero.
#[inline]
fn radial(w: &[f64], m: &[f64]) -> f64 {
    let wmax = w.iter().fold(0.0_f64, |acc, x| acc.max(x.abs()));
    if m.iter().all(|&mi| mi == m[0]) {
        // All exponents equal: closed form.
        let sum: f64 = w.iter().map(|&x| crate::obstacle::abs_pow(x, m[0])).sum();
        return sum.powf(-1.0 / m[0]);
    }
    // Newton on G(L) = Σ |ω_i|^m_i e^(m_i L) - 1, convex and increasing in L = ln r, started to
    // the right of the root (r ≤ 1/max|ω_i|), so it converges monotonically.
    let mut l = -wmax.ln();
    for _ in 0..60 {
        let mut g = -1.0;
        let mut dg = 0.0;
        for (wi, mi) in w.iter().zip(m) {
            if *wi != 0.0 {
                let t = (mi * (l + wi.abs().ln())).exp();
                g += t;
                dg += mi * t;
            }
        }
        let step = g / dg;
        l -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    l.exp()
}

/// Direction in scaled space for radial parameters `(θ, φ)`.
#[inline]
fn direction(t: f64, p: f64) -> [f64; 3] {
    let (st, ct) = t.sin_cos();
    let (sp, cp) = p.sin_cos();
    [cp * ct, cp * st, sp]
}

/// Surface point of `q` with radial parameters `(θ, φ)`.
#[inline]
pub fn radial_point(q: &Superquadric, t: f64, p: f64) -> Vec3 {
    let w = direction(t, p);
    let m = [
        2.0 * q.exponents.x,
        2.0 * q.exponents.y,
        2.0 * q.exponents.z,
    ];
    let r = radial(&w, &m);
    q.center
        + Vec3::new(
            r * q.axes.x * w[0],
            r * q.axes.y * w[1],
            r * q.axes.z * w[2],
        )
}

/// Radial parameters of the radial projection of `x` (eq 2's natural initial guess).
fn radial_param(q: &Superquadric, x: &Vec3) -> [f64; 2] {
    let s = q.scaled(x);
    if s.norm() == 0.0 {
        return [0.0, 0.0];
    }
    [s.y.atan2(s.x), s.z.atan2(s.x.hypot(s.y))]
}

fn wrap(t: f64) -> f64 {
    (t + PI).rem_euclid(2.0 * PI) - PI
}

/// Damped Newton on `ψ(θ, φ) = ½‖Q(θ, φ) - R‖²` with finite-difference derivatives.
fn refine3(q: &Superquadric, x: &Vec3, start: [f64; 2]) -> ([f64; 2], f64) {
    let psi = |t: f64, p: f64| 0.5 * (radial_point(q, t, p) - x).norm_squared();
    let (mut t, mut p) = (start[0], start[1].clamp(-FRAC_PI_2, FRAC_PI_2));
    let mut f = psi(t, p);
    let mut mu = 1e-6 * (1.0 + f);
    let h = 1e-5;
    for _ in 0..100 {
        let (fpt, fmt) = (psi(t + h, p), psi(t - h, p));
        let (fpp, fmp) = (psi(t, p + h), psi(t, p - h));
        let gt = (fpt - fmt) / (2.0 * h);
        let gp = (fpp - fmp) / (2.0 * h);
        let htt = (fpt - 2.0 * f + fmt) / (h * h);
        let hpp = (fpp - 2.0 * f + fmp) / (h * h);
        let htp = (psi(t + h, p + h) - psi(t + h, p - h) - psi(t - h, p + h) + psi(t - h, p - h))
            / (4.0 * h * h);
        let mut accepted = false;
        for _ in 0..30 {
            // (H + μ diag-free I) δ = -g, solved in closed form for 2×2.
            let a = htt.max(0.0) + mu;
            let d = hpp.max(0.0) + mu;
            let b = htp;
            let det = a * d - b * b;
            let (dt, dp) = if det > 0.0 {
                ((-gt * d + gp * b) / det, (gt * b - gp * a) / det)
            } else {
                (-gt / a, -gp / d)
            };
            let (nt, np) = (t + dt, (p + dp).clamp(-FRAC_PI_2, FRAC_PI_2));
            let nf = psi(nt, np);
            if nf <= f {
                let moved = dt.abs() + dp.abs();
                t = nt;
                p = np;
                let old = f;
                f = nf;
                mu = (mu * 0.2).max(1e-15);
                accepted = true;
                if moved < 1e-12 || old - nf < 1e-18 * (1.0 + old) {
                    return ([wrap(t), p], f);
                }
                break;
            }
            mu *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    ([wrap(t), p], f)
}

/// Golden-section minimisation of `f` on `[t - r, t + r]`, returns `(t*, f(t*))`.
fn golden(f: &impl Fn(f64) -> f64, t: f64, r: f64) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (t - r, t + r);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-13 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let m = 0.5 * (a + b);
    (m, f(m))
}

/// Compass (pattern) search on `(θ, φ)` from `start`, steps 1e-3 down to 1e-13 rad.
fn compass(psi: &impl Fn(f64, f64) -> f64, start: [f64; 2], f0: f64) -> ([f64; 2], f64) {
    let (mut t, mut p, mut f) = (start[0], start[1], f0);
    let mut step = 1e-3;
    while step > 1e-13 {
        let mut improved = false;
        for (dt, dp) in COMPASS {
            let (nt, np) = (t + dt * step, (p + dp * step).clamp(-FRAC_PI_2, FRAC_PI_2));
            let nf = psi(nt, np);
            if nf < f {
                t = nt;
                p = np;
                f = nf;
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    ([wrap(t), p], f)
}

/// Builds a [`Foot`] from a foot point.
fn make_foot(q: &Superquadric, x: &Vec3, point: Vec3, param: [f64; 2]) -> Foot {
    let inside = q.value(x) < 1.0;
    let d = (x - point).norm();
    let normal = if d > 1e-9 {
        let n = (x - point) / d;
        if inside {
            -n
        } else {
            n
        }
    } else {
        let g = q.gradient(&point);
        let n = g.norm();
        if n > 0.0 && n.is_finite() {
            g / n
        } else {
            q.scaled(&point).normalize()
        }
    };
    Foot {
        distance: if inside { -d } else { d },
        point,
        normal,
        param,
    }
}

/// Candidates on the ridges where `∇F` is unbounded (exponent `2e_i < 1`): the surface's
/// intersection with the plane `ξ_i = ξ0_i`, a superellipse in the other two axes.
fn ridge_candidates(q: &Superquadric, x: &Vec3, best: &mut (f64, Vec3, [f64; 2])) {
    for i in 0..3 {
        if 2.0 * q.exponents[i] >= 1.0 {
            continue;
        }
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let ring = Superellipse {
            center: [q.center[j], q.center[k]],
            axes: [q.axes[j], q.axes[k]],
            exponents: [q.exponents[j], q.exponents[k]],
        };
        let f2 = shortest_distance_2d(&ring, [x[j], x[k]], None);
        let mut point = q.center;
        point[j] = f2.point.x;
        point[k] = f2.point.y;
        let d2 = (point - x).norm_squared() * 0.5;
        if d2 < best.0 {
            *best = (d2, point, radial_param(q, &point));
        }
    }
}

/// Shortest distance from `x` to the surface of `q` (eqs 2-9), with its foot point.
///
/// `warm` is the previous foot's `param`; without it a coarse scan of the surface picks the
/// start, so a cold call finds the global foot.
pub fn shortest_distance(q: &Superquadric, x: &Vec3, warm: Option<[f64; 2]>) -> Foot {
    if x.z == q.center.z && q.value(x) >= 1.0 {
        // Outside, on the plane of symmetry z = z0: every cross-section z ≠ z0 lies inside the
        // central one (F grows with |z - z0|), so the foot is in that plane — the exact 2-D
        // waterline problem, which also sidesteps the cones' rim kink there.
        if let Some(ring) = q.cross_section(q.center.z) {
            let f = shortest_distance_2d(&ring, [x.x, x.y], warm.map(|w| w[0]));
            let point = Vec3::new(f.point.x, f.point.y, q.center.z);
            return Foot {
                distance: f.distance,
                point,
                normal: f.normal,
                param: radial_param(q, &point),
            };
        }
    }
    let psi = |t: f64, p: f64| 0.5 * (radial_point(q, t, p) - x).norm_squared();
    let mut starts: Vec<[f64; 2]> = Vec::with_capacity(4);
    let rp = radial_param(q, x);
    match warm {
        Some(w) => {
            starts.push(w);
            // The radial projection bounds D*: if it beats the warm start, start from it too.
            if psi(rp[0], rp[1]) < psi(w[0], w[1]) {
                starts.push(rp);
            }
            if q.exponents.z < 0.5 {
                // The foot may jump across the rim's kink: seed just off it on both sides.
                starts.push([w[0], 0.05]);
                starts.push([w[0], -0.05]);
            }
        }
        None => {
            starts.push(rp);
            // Coarse scan: the best few grid points seed the solver.
            let mut grid: Vec<(f64, [f64; 2])> = Vec::with_capacity(24 * 13);
            for i in 0..24 {
                for j in 0..13 {
                    let t = -PI + 2.0 * PI * i as f64 / 24.0;
                    let p = -FRAC_PI_2 + PI * j as f64 / 12.0;
                    grid.push((psi(t, p), [t, p]));
                }
            }
            grid.sort_by(|a, b| a.0.total_cmp(&b.0));
            starts.extend(grid.iter().take(3).map(|g| g.1));
        }
    }
    // Where `∇F` is unbounded on a ridge the distance has a kink there, which the smooth solver
    // cannot cross: seed it on both sides of each ridge as well.
    if warm.is_none() && q.exponents.z < 0.5 {
        let base = starts[0];
        for off in [0.01, 0.05, 0.15, 0.4] {
            starts.push([base[0], off]);
            starts.push([base[0], -off]);
        }
    }
    for axis in 0..2 {
        if warm.is_none() && q.exponents[axis] < 0.5 {
            let base = starts[0];
            for off in [0.01, 0.05, 0.15, 0.4] {
                // θ near ±π/2 (x ridge) or near 0/π (y ridge), both sides.
                let t0 = if axis == 0 { FRAC_PI_2 } else { 0.0 };
                for c in [t0, t0 - PI] {
                    starts.push([c + off, base[1]]);
                    starts.push([c - off, base[1]]);
                }
            }
        }
    }
    let mut best = (f64::INFINITY, Vec3::zeros(), [0.0, 0.0]);
    for s in starts {
        let (par, f) = refine3(q, x, s);
        if f < best.0 {
            best = (f, radial_point(q, par[0], par[1]), par);
        }
    }
    if warm.is_none() {
        // A cold call is the accurate one (clearance, tests): a compass-search polish settles
        // the last digits where the surface's curvature is extreme.
        let (par, f) = compass(&psi, best.2, best.0);
        if f < best.0 {
            best = (f, radial_point(q, par[0], par[1]), par);
        }
    }
    ridge_candidates(q, x, &mut best);
    make_foot(q, x, best.1, best.2)
}

/// A foot point on a horizontal superellipse (an obstacle's waterline).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foot2 {
    /// Signed distance, m (negative inside).
    pub distance: f64,
    /// Foot point `(x, y, 0)`, m (z is unused).
    pub point: Vec3,
    /// Outward unit normal `(n_x, n_y, 0)`.
    pub normal: Vec3,
    /// Radial angle `θ` of the foot, for warm starts.
    pub param: f64,
}

/// The superellipse point at radial angle `θ` and its first two derivatives in `θ`.
#[inline]
fn ring_point(s: &Superellipse, t: f64) -> [f64; 2] {
    let (st, ct) = t.sin_cos();
    let m = [2.0 * s.exponents[0], 2.0 * s.exponents[1]];
    let r = if m[0] == 2.0 && m[1] == 2.0 {
        1.0
    } else {
        radial(&[ct, st], &m)
    };
    [
        s.center[0] + r * s.axes[0] * ct,
        s.center[1] + r * s.axes[1] * st,
    ]
}

/// One quadrant-piece of a convex superellipse's outline as a graph: the scaled outline point
/// `(u(v), v)` with `u = (1 - v^my)^(1/mx)`, `v ∈ [0, end]`, in local metres `(a u, b v)`.
///
/// `eval(v)` gives `ψ = ½‖(a u - X, b v - Y)‖²`, `ψ'` and `ψ''`, all analytic: two powers per
/// evaluation instead of the finite differences of the general path.
struct Piece {
    a: f64,
    b: f64,
    mx: f64,
    my: f64,
    p: [f64; 2],
    end: f64,
}

impl Piece {
    #[inline]
    fn u(&self, v: f64) -> f64 {
        let r = 1.0 - crate::obstacle::abs_pow(v, self.my);
        root(r.max(0.0), self.mx)
    }

    #[inline]
    fn eval(&self, v: f64) -> (f64, f64, f64) {
        let (a, b, mx, my) = (self.a, self.b, self.mx, self.my);
        let w = crate::obstacle::abs_pow(v, my);
        let r = 1.0 - w;
        let u = root(r, mx);
        // r' = -my v^(my-1), r'' = -my (my-1) v^(my-2) (for v = 0: 0, or -2 when my = 2).
        let (r1, r2) = if v > 0.0 {
            (-my * w / v, -my * (my - 1.0) * w / (v * v))
        } else if my == 2.0 {
            (0.0, -2.0)
        } else {
            (0.0, 0.0)
        };
        let k = 1.0 / mx;
        let (u1, u2) = (
            k * (u / r) * r1,
            k * (k - 1.0) * (u / (r * r)) * r1 * r1 + k * (u / r) * r2,
        );
        let (ex, ey) = (a * u - self.p[0], b * v - self.p[1]);
        (
            0.5 * (ex * ex + ey * ey),
            ex * a * u1 + ey * b,
            a * a * u1 * u1 + ex * a * u2 + b * b,
        )
    }

    /// Whether `ψ` is convex on this piece: the point lies beyond its face (`X ≥ a`).
    fn is_convex(&self) -> bool {
        self.p[0] >= self.a
    }

    /// Lower bound on the distance from the point to this piece: its bounding box
    /// `x ∈ [a end, a]`, `y ∈ [0, b end]` (the piece ends on the scaled diagonal, `u = v`).
    fn lower_bound(&self) -> f64 {
        let gap = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
        let gx = gap(self.p[0], self.a * self.end, self.a);
        let gy = gap(self.p[1], 0.0, self.b * self.end);
        (gx * gx + gy * gy).sqrt()
    }

    /// Equal exponents `m`: the `v` where the normal `∝ (u^(m-1)/a, v^(m-1)/b)` is parallel to
    /// the direction from the piece's end `(a end, b end)` to the point (near the foot's when
    /// the point lies beyond the rounded corner), clamped to the piece.
    fn corner_guess(&self) -> f64 {
        let m = self.mx;
        let (dx, dy) = (self.p[0] - self.a * self.end, self.p[1] - self.b * self.end);
        if dx <= 0.0 || dy <= 0.0 {
            return self.end;
        }
        // u/v = k with k^(m-1) = (a dx)/(b dy); u^m + v^m = 1.
        let lk = ((self.a * dx) / (self.b * dy)).ln() / (m - 1.0);
        let v = (-(m * lk).exp().ln_1p() / m).exp();
        if v.is_finite() {
            v.clamp(0.0, self.end)
        } else {
            self.end
        }
    }

    /// The minimum of `ψ` over `[0, end]`: `(v*, ψ(v*))`.
    ///
    /// Where the point lies beyond the piece's face (`X ≥ a`) the piece is a concave graph seen
    /// from its outer side, so `ψ'' ≥ b² > 0`: `ψ` is convex and a bracketed Newton iteration from
    /// the point's own height converges in a few steps. Elsewhere (only near a rounded corner)
    /// the piece is sampled first and the same iteration polishes the best bracket.
    fn minimise(&self) -> (f64, f64) {
        let end = self.end;
        if self.is_convex() {
            // Start from the point's own height on the face; beside the rounded corner, from
            // where the outline's normal points along the corner-to-point direction.
            let face = self.p[1] / self.b;
            let start = if face < end || self.mx != self.my {
                face.min(end)
            } else {
                self.corner_guess()
            };
            return newton_bracketed(|v| self.eval(v), 0.0, end, start);
        }
        const N: usize = 16;
        let at = |i: usize| end * i as f64 / N as f64;
        let (mut best_i, mut best_f) = (0, f64::INFINITY);
        for i in 0..=N {
            let f = self.eval(at(i)).0;
            if f < best_f {
                (best_i, best_f) = (i, f);
            }
        }
        let (lo, hi) = (at(best_i.saturating_sub(1)), at((best_i + 1).min(N)));
        let (v, f) = newton_bracketed(|v| self.eval(v), lo, hi, at(best_i));
        if f <= best_f {
            (v, f)
        } else {
            (at(best_i), best_f)
        }
    }
}

/// `r^(1/m)` with square roots for the common exponents.
#[inline]
fn root(r: f64, m: f64) -> f64 {
    if m == 2.0 {
        r.sqrt()
    } else if m == 1.0 {
        r
    } else if r > 0.0 {
        // exp(ln r / m): a third of powf's cost, to within a few ulp.
        (r.ln() / m).exp()
    } else {
        0.0
    }
}

/// Minimises `f` (value, slope, curvature) on `[lo, hi]` from `start`: Newton steps that stay
/// inside a bracket shrunk by the slope's sign, bisection otherwise, and an end point taken when
/// the slope there says the minimum is on the boundary. Exact for convex `f`; for others it
/// settles on a local minimum within the bracket.
fn newton_bracketed(
    f: impl Fn(f64) -> (f64, f64, f64),
    lo: f64,
    hi: f64,
    start: f64,
) -> (f64, f64) {
    let (mut lo, mut hi) = (lo, hi);
    let (lo0, hi0) = (lo, hi);
    let mut s = start.clamp(lo, hi);
    let (mut tried_lo, mut tried_hi) = (false, false);
    let mut best = (s, f64::INFINITY);
    for _ in 0..80 {
        let (v, g, h) = f(s);
        if v < best.1 {
            best = (s, v);
        }
        if g == 0.0 {
            return (s, v);
        }
        if s == lo0 && g > 0.0 || s == hi0 && g < 0.0 {
            // The slope points out of the interval at its end: the minimum is there.
            return best;
        }
        if g < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let newton = if h > 0.0 { s - g / h } else { f64::NAN };
        // ψ is stationary at the minimum: a parameter within 1e-9 of it gives the distance to
        // ~1e-18 relative, the foot to ~1e-9 of the semi-axis.
        let tol = 1e-9 * (1.0 + s.abs());
        if (newton - s).abs() <= tol {
            // Converged (a step this small may round onto the bracket's end).
            return best;
        }
        let next = if newton > lo && newton < hi {
            newton
        } else if newton <= lo && lo == lo0 && !tried_lo {
            tried_lo = true;
            lo0
        } else if newton >= hi && hi == hi0 && !tried_hi {
            tried_hi = true;
            hi0
        } else {
            0.5 * (lo + hi)
        };
        if (next - s).abs() <= tol || hi - lo <= tol {
            let (v, _, _) = f(next);
            return if v < best.1 { (next, v) } else { best };
        }
        s = next;
    }
    best
}

/// The foot on a convex superellipse (`d, e ≥ 1`) of a point outside it, by symmetry reduced
/// to the point's quadrant (the foot lies in it: reflecting a foot from another quadrant brings
/// it nearer) and split there at the scaled diagonal into two graph pieces ([`Piece`]). `None`
/// when the point is not strictly outside or the exponents do not qualify; the caller then
/// takes the general path.
fn convex_foot_2d(s: &Superellipse, x: [f64; 2]) -> Option<Foot2> {
    let (distance, point, normal) = convex_parts(s, x)?;
    let (qx, qy) = (point.x - s.center[0], point.y - s.center[1]);
    Some(Foot2 {
        distance,
        point,
        normal,
        param: (qy / s.axes[1]).atan2(qx / s.axes[0]),
    })
}

/// [`shortest_distance_2d`]'s distance and outward normal for a point strictly outside a convex
/// superellipse other than an ellipse (`d, e ≥ 1`, not both 1), without the foot's parameter
/// (which only warm-starts the general path); `None` where that path is needed.
pub fn convex_distance_2d(s: &Superellipse, x: [f64; 2]) -> Option<(f64, Vec3)> {
    if s.exponents == [1.0, 1.0] {
        return None;
    }
    convex_parts(s, x).map(|(d, _, n)| (d, n))
}

/// [`convex_foot_2d`]'s distance, foot point and normal.
fn convex_parts(s: &Superellipse, x: [f64; 2]) -> Option<(f64, Vec3, Vec3)> {
    let [d, e] = s.exponents;
    if !(d >= 1.0 && e >= 1.0) {
        return None;
    }
    let (mx, my) = (2.0 * d, 2.0 * e);
    let (dx, dy) = (x[0] - s.center[0], x[1] - s.center[1]);
    let sign = [
        if dx < 0.0 { -1.0 } else { 1.0 },
        if dy < 0.0 { -1.0 } else { 1.0 },
    ];
    let p = [dx.abs(), dy.abs()];
    let [a, b] = s.axes;
    // Beyond a face the point is outside; elsewhere F decides.
    let outside = p[0] > a || p[1] > b || s.value(x[0], x[1]) > 1.0;
    if !outside {
        return None;
    }
    let (qx, qy) = match polynomial_foot(a, b, mx, my, p) {
        Some(q) => q,
        None => piecewise_foot(a, b, mx, my, p)?,
    };
    let (ex, ey) = (p[0] - qx, p[1] - qy);
    let dist = (ex * ex + ey * ey).sqrt();
    if dist.is_nan() || dist <= 1e-12 {
        return None;
    }
    let (qx, qy) = (sign[0] * qx, sign[1] * qy);
    Some((
        dist,
        Vec3::new(s.center[0] + qx, s.center[1] + qy, 0.0),
        Vec3::new(sign[0] * ex / dist, sign[1] * ey / dist, 0.0),
    ))
}

/// The foot `(a s, b t)` in the first quadrant of `s^mx + t^my = 1` nearest to `p` (outside,
/// `p ≥ 0`) for integer exponents (`2d, 2e` whole numbers, the boxes of Table 1 among them): a
/// Newton iteration on the two foot conditions themselves, the outline `g(s, t) = 0` and
/// `(p - Q) × ∇g = 0`, which are polynomials (no powers with real exponents, no roots), from
/// the point's projection on the face it lies beyond (or its scaled position pulled into the
/// unit square). `None` when the exponents are not whole numbers, or when the iteration does
/// not settle on a foot with the normal pointing at `p`: the piecewise path decides then.
///
/// In the quadrant the outward normal sweeps monotonically from `+x` to `+y`, so one foot has
/// the normal pointing at an outside point; the iteration finds it or gives up.
fn polynomial_foot(a: f64, b: f64, mx: f64, my: f64, p: [f64; 2]) -> Option<(f64, f64)> {
    let whole = |m: f64| (2.0..=64.0).contains(&m) && m.fract() == 0.0;
    if !(whole(mx) && whole(my)) {
        return None;
    }
    let (nx, ny) = (mx as u32, my as u32);
    let (sx, sy) = (p[0] / a, p[1] / b);
    let (mut s, mut t) = if sx >= 1.0 && sy < 1.0 {
        (1.0, sy)
    } else if sy >= 1.0 && sx < 1.0 {
        (sx, 1.0)
    } else {
        let k = sx.max(sy);
        (sx / k, sy / k)
    };
    // Reciprocals once: the loop multiplies (a division costs several multiplications).
    let (ia, ib) = (1.0 / a, 1.0 / b);
    let (cx, cy) = (mx * (mx - 1.0), my * (my - 1.0));
    for _ in 0..40 {
        let (sp, tp) = (ipow(s, nx - 2), ipow(t, ny - 2));
        // g and its derivatives: g_s = mx s^(mx-1), g_ss = mx (mx-1) s^(mx-2), likewise in t.
        let g = sp * s * s + tp * t * t - 1.0;
        let (gs, gt) = (mx * sp * s, my * tp * t);
        let (gss, gtt) = (cx * sp, cy * tp);
        let (ex, ey) = (p[0] - a * s, p[1] - b * t);
        // h = (p - Q) × n with n = (g_s / a, g_t / b) ∝ ∇g in metres.
        let (nxv, nyv) = (gs * ia, gt * ib);
        let h = ex * nyv - ey * nxv;
        let hs = -a * nyv - ey * gss * ia;
        let ht = ex * gtt * ib + b * nxv;
        let det = gs * ht - gt * hs;
        if !(det.is_finite() && det != 0.0) {
            return None;
        }
        let id = 1.0 / det;
        let ds = (gt * h - g * ht) * id;
        let dt = (g * hs - gs * h) * id;
        let (ns, nt) = ((s + ds).clamp(0.0, 1.0), (t + dt).clamp(0.0, 1.0));
        let moved = (ns - s).abs() + (nt - t).abs();
        (s, t) = (ns, nt);
        // Newton converges quadratically here: a move under 1e-8 leaves an error near 1e-16
        // (the checks below hold the answer to the outline and the normal either way).
        if moved < 1e-8 {
            let (sp, tp) = (ipow(s, nx - 2), ipow(t, ny - 2));
            let g = sp * s * s + tp * t * t - 1.0;
            let (nxv, nyv) = (mx * sp * s / a, my * tp * t / b);
            let (ex, ey) = (p[0] - a * s, p[1] - b * t);
            let (nn, en) = (nxv * nxv + nyv * nyv, ex * ex + ey * ey);
            // On the outline, the normal along p - Q (the sine of the angle between them ≈ 0,
            // the cosine positive).
            let on = g.abs() < 1e-12;
            let cross = ex * nyv - ey * nxv;
            let along = cross * cross <= 1e-18 * nn * en && ex * nxv + ey * nyv > 0.0;
            return (on && along).then_some((a * s, b * t));
        }
    }
    None
}

/// [`convex_foot_2d`]'s general path: the two graph pieces of the quadrant ([`Piece`]), the foot
/// in the quadrant's local metres.
fn piecewise_foot(a: f64, b: f64, mx: f64, my: f64, p: [f64; 2]) -> Option<(f64, f64)> {
    // The scaled diagonal meets the outline at u = v = t with t^mx + t^my = 1: the radius of
    // the direction (1, 1).
    let t = radial(&[1.0, 1.0], &[mx, my]);
    // Piece A faces +x (parameter v = y/b); piece B faces +y, the same problem transposed.
    let pa = Piece {
        a,
        b,
        mx,
        my,
        p,
        end: t,
    };
    let pb = Piece {
        a: b,
        b: a,
        mx: my,
        my: mx,
        p: [p[1], p[0]],
        end: t,
    };
    // The piece whose bounding box is nearer first. (Starting from the previous foot instead
    // was measured slower: recovering the piece parameter from its angle costs more than the
    // face and corner starts save.)
    let a_first = pa.lower_bound() <= pb.lower_bound();
    let (first, second, swapped) = if a_first {
        (pa, pb, false)
    } else {
        (pb, pa, true)
    };
    let (mut v, mut f) = first.minimise();
    let mut on_second = false;
    // An interior minimum of the first piece is the quadrant's when the second piece is convex
    // too (each piece's ψ is unimodal and the outline is C¹ where they meet, so ψ rises from
    // the junction into the second piece); otherwise the second piece is searched unless its
    // bounding box is already farther.
    let interior = v < first.end * (1.0 - 1e-12);
    if !(interior && second.is_convex()) && second.lower_bound().powi(2) * 0.5 < f {
        let (v2, f2) = second.minimise();
        if f2 < f {
            (v, f, on_second) = (v2, f2, true);
        }
    }
    let piece = if on_second { &second } else { &first };
    // The foot in the quadrant's local metres, in the piece's own axes, then back.
    let (fx, fy) = (piece.a * piece.u(v), piece.b * v);
    let transposed = swapped != on_second;
    f.is_finite()
        .then_some(if transposed { (fy, fx) } else { (fx, fy) })
}

/// Shortest distance from `(x, y)` to a horizontal superellipse, with its foot point.
///
/// The 2-D case of [`shortest_distance`], used by the planner's surface mode on each obstacle's
/// waterline. Ellipses (`d = e = 1`) use analytic derivatives, circles a closed form.
pub fn shortest_distance_2d(s: &Superellipse, x: [f64; 2], warm: Option<f64>) -> Foot2 {
    let (cx, cy) = (s.center[0], s.center[1]);
    let (dx, dy) = (x[0] - cx, x[1] - cy);
    let ellipse = s.exponents == [1.0, 1.0];
    if ellipse && s.axes[0] == s.axes[1] {
        // Circle: closed form (the parameter is not needed for warm starts).
        let rho = (dx * dx + dy * dy).sqrt();
        let n = if rho > 0.0 {
            Vec3::new(dx / rho, dy / rho, 0.0)
        } else {
            Vec3::x()
        };
        return Foot2 {
            distance: rho - s.axes[0],
            point: Vec3::new(cx + s.axes[0] * n.x, cy + s.axes[0] * n.y, 0.0),
            normal: n,
            param: 0.0,
        };
    }
    if !ellipse {
        if let Some(f) = convex_foot_2d(s, x) {
            return f;
        }
    }
    let inside = s.value(x[0], x[1]) < 1.0;
    if ellipse && !inside {
        if let Some(w) = warm {
            // Outside a convex curve the foot is unique: plain Newton from the warm start, one
            // sin_cos per iteration; the robust path below takes over if it does not settle.
            let (a, b) = (s.axes[0], s.axes[1]);
            let mut t = w;
            for _ in 0..8 {
                let (st, ct) = t.sin_cos();
                let (ex, ey) = (cx + a * ct - x[0], cy + b * st - x[1]);
                let (d1x, d1y) = (-a * st, b * ct);
                let g = ex * d1x + ey * d1y;
                let h = d1x * d1x + d1y * d1y - ex * a * ct - ey * b * st;
                if h <= 0.0 {
                    break;
                }
                let step = (-g / h).clamp(-0.5, 0.5);
                t += step;
                if step.abs() < 1e-12 {
                    let d = (ex * ex + ey * ey).sqrt();
                    let normal = if d > 1e-12 {
                        Vec3::new(-ex / d, -ey / d, 0.0)
                    } else {
                        Vec3::new(b * ct, a * st, 0.0).normalize()
                    };
                    return Foot2 {
                        distance: d,
                        point: Vec3::new(cx + a * ct, cy + b * st, 0.0),
                        normal,
                        param: wrap(t),
                    };
                }
            }
        }
    }
    let psi = |t: f64| {
        let q = ring_point(s, t);
        0.5 * ((q[0] - x[0]).powi(2) + (q[1] - x[1]).powi(2))
    };
    // ψ'(θ), ψ''(θ): analytic for ellipses, central differences otherwise.
    let derivs = |t: f64, f: f64| -> (f64, f64) {
        if ellipse {
            let (st, ct) = t.sin_cos();
            let (a, b) = (s.axes[0], s.axes[1]);
            let (ex, ey) = (cx + a * ct - x[0], cy + b * st - x[1]);
            let (d1x, d1y) = (-a * st, b * ct);
            let (d2x, d2y) = (-a * ct, -b * st);
            (
                ex * d1x + ey * d1y,
                d1x * d1x + d1y * d1y + ex * d2x + ey * d2y,
            )
        } else {
            let h = 1e-5;
            let (fp, fm) = (psi(t + h), psi(t - h));
            ((fp - fm) / (2.0 * h), (fp - 2.0 * f + fm) / (h * h))
        }
    };
    let refine = |t0: f64| -> (f64, f64) {
        let mut t = t0;
        let mut f = psi(t);
        for _ in 0..60 {
            let (g, h) = derivs(t, f);
            let mut step = if h > 0.0 { -g / h } else { -g.signum() * 0.1 };
            step = step.clamp(-0.5, 0.5);
            let mut moved = false;
            for _ in 0..40 {
                let nf = psi(t + step);
                if nf <= f {
                    t += step;
                    f = nf;
                    moved = true;
                    break;
                }
                step *= 0.5;
            }
            if !moved || step.abs() < 1e-13 {
                break;
            }
        }
        (wrap(t), f)
    };
    let rp = dy.atan2(dx * s.axes[1] / s.axes[0]);
    let mut starts: Vec<f64> = Vec::with_capacity(8);
    match warm {
        Some(w) => {
            starts.push(w);
            if psi(rp) < psi(w) {
                starts.push(rp);
            }
        }
        None => {
            starts.push(rp);
            let mut grid: Vec<(f64, f64)> = (0..48)
                .map(|i| {
                    let t = -PI + 2.0 * PI * i as f64 / 48.0;
                    (psi(t), t)
                })
                .collect();
            grid.sort_by(|a, b| a.0.total_cmp(&b.0));
            starts.extend(grid.iter().take(2).map(|g| g.1));
        }
    }
    let mut best = (f64::INFINITY, 0.0);
    for t0 in starts {
        let (t, f) = refine(t0);
        if f < best.0 {
            best = (f, t);
        }
    }
    if !ellipse && warm.is_none() {
        // Finite-difference Newton stalls where the outline's curvature is extreme (rounded box
        // corners, e ≫ 1): a golden-section polish on a small bracket settles the last digits.
        let (t, f) = golden(&psi, best.1, 1e-3);
        if f < best.0 {
            best = (f, t);
        }
    }
    // Corners where the outline is not smooth (exponent 2e < 1): the points on the axes.
    if 2.0 * s.exponents[0] < 1.0 || 2.0 * s.exponents[1] < 1.0 {
        for t in [0.0, FRAC_PI_2, PI, -FRAC_PI_2] {
            let f = psi(t);
            if f < best.0 {
                best = (f, t);
            }
        }
    }
    let q = ring_point(s, best.1);
    let d = (2.0 * best.0).sqrt();
    let normal = if d > 1e-9 {
        let n = Vec3::new(x[0] - q[0], x[1] - q[1], 0.0) / d;
        if inside {
            -n
        } else {
            n
        }
    } else {
        // On the outline: the gradient of the superellipse function.
        let sx = (q[0] - cx) / s.axes[0];
        let sy = (q[1] - cy) / s.axes[1];
        let mx = 2.0 * s.exponents[0];
        let my = 2.0 * s.exponents[1];
        let g = Vec3::new(
            mx * crate::obstacle::spow(sx, mx - 1.0) / s.axes[0],
            my * crate::obstacle::spow(sy, my - 1.0) / s.axes[1],
            0.0,
        );
        if g.norm() > 0.0 && g.norm().is_finite() {
            g.normalize()
        } else {
            Vec3::new(dx, dy, 0.0).normalize()
        }
    };
    Foot2 {
        distance: if inside { -d } else { d },
        point: Vec3::new(q[0], q[1], 0.0),
        normal,
        param: best.1,
    }
}

/// Reference shortest distance by exhaustive search (slow; for tests and verification).
///
/// Dense scans of the surface in two parametrisations — eq 1's `(u, v)`, which resolves the
/// faces of flat-topped shapes, and the radial one, which resolves their side walls — each
/// polished by a shrinking pattern search from its best samples. No Newton step, no warm start:
/// independent of [`shortest_distance`]'s solver. Returns the unsigned distance, m.
pub fn brute_force_distance(q: &Superquadric, x: &Vec3) -> f64 {
    let eq1 = |u: f64, v: f64| (q.surface(u, v) - x).norm();
    let radial = |t: f64, p: f64| (radial_point(q, t, p) - x).norm();
    scan_and_polish(&eq1).min(scan_and_polish(&radial))
}

/// Minimum of `dist(u, v)` over `u ∈ [-π, π]`, `v ∈ [-π/2, π/2]` by a 360×181 scan and a
/// pattern search from the ten best samples.
fn scan_and_polish(dist: &impl Fn(f64, f64) -> f64) -> f64 {
    let (nu, nv) = (360, 181);
    let mut samples: Vec<(f64, f64, f64)> = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let u = -PI + 2.0 * PI * i as f64 / nu as f64;
            let v = -FRAC_PI_2 + PI * j as f64 / (nv - 1) as f64;
            samples.push((dist(u, v), u, v));
        }
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples
        .iter()
        .take(10)
        .map(|&(d0, u0, v0)| {
            let (mut u, mut v, mut d) = (u0, v0, d0);
            let mut step = 2.0 * PI / nu as f64;
            while step > 1e-15 {
                let mut improved = false;
                for (du, dv) in COMPASS {
                    let (a, b) = (u + du * step, (v + dv * step).clamp(-FRAC_PI_2, FRAC_PI_2));
                    let nd = dist(a, b);
                    if nd < d {
                        u = a;
                        v = b;
                        d = nd;
                        improved = true;
                    }
                }
                if !improved {
                    step *= 0.5;
                }
            }
            d
        })
        .fold(f64::INFINITY, f64::min)
}

/// The eight directions of a compass search.
const COMPASS: [(f64, f64); 8] = [
    (1.0, 0.0),
    (-1.0, 0.0),
    (0.0, 1.0),
    (0.0, -1.0),
    (1.0, 1.0),
    (-1.0, -1.0),
    (1.0, -1.0),
    (-1.0, 1.0),
];

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub fn table2() -> Vec<Superquadric> {
        type Row = (&'static str, [f64; 3], [f64; 3], [f64; 3]);
        let rows: [Row; 10] = [
            (
                "sphere",
                [3.9, 3.9, 3.9],
                [1.0, 1.0, 1.0],
                [20.0, 20.0, 0.0],
            ),
            ("sphere", [6.0, 6.0, 6.0], [1.0, 1.0, 1.0], [30.0, 3.0, 0.0]),
            (
                "sphere",
                [4.0, 4.0, 4.0],
                [1.0, 1.0, 1.0],
                [20.0, 30.0, 0.0],
            ),
            (
                "cylinder",
                [5.0, 5.0, 5.0],
                [1.0, 1.0, 10.0],
                [22.0, 7.0, 0.0],
            ),
            (
                "cylinder",
                [5.0, 5.0, 5.0],
                [1.0, 1.0, 10.0],
                [35.0, 15.0, 0.0],
            ),
            ("cone", [2.0, 3.0, 2.0], [1.0, 1.0, 0.3], [33.0, 27.0, 0.0]),
            (
                "cone",
                [11.0, 11.0, 11.0],
                [1.0, 1.0, 0.3],
                [8.0, 30.0, 0.0],
            ),
            ("cone", [8.0, 8.0, 13.6], [1.0, 1.0, 0.3], [8.0, 10.0, 0.0]),
            ("cone", [5.0, 5.0, 5.0], [1.0, 1.0, 0.3], [30.0, 36.0, 0.0]),
            ("cone", [2.0, 3.0, 2.0], [1.0, 1.0, 0.3], [29.0, 22.0, 0.0]),
        ];
        rows.iter()
            .map(|(l, a, e, c)| {
                Superquadric::new(*l, Vec3::from(*c), Vec3::from(*a), Vec3::from(*e))
            })
            .collect()
    }

    #[test]
    fn radial_points_are_on_the_surface() {
        for q in table2() {
            for i in 0..17 {
                for j in 0..9 {
                    let t = -PI + 0.39 * i as f64;
                    let p = -1.5 + 0.37 * j as f64;
                    let f = q.value(&radial_point(&q, t, p));
                    assert!((f - 1.0).abs() < 1e-9, "{} {f}", q.label);
                }
            }
        }
    }

    #[test]
    fn table2_distances_match_brute_force() {
        let probes = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(15.0, 12.0, 0.0),
            Vec3::new(25.0, 25.0, 3.0),
            Vec3::new(30.0, 10.0, -4.0),
            Vec3::new(22.0, 7.0, 6.5),
            Vec3::new(28.0, 8.0, 4.9),
            Vec3::new(9.0, 11.0, 1.0),
            Vec3::new(33.0, 27.5, 0.3),
        ];
        for (k, q) in table2().iter().enumerate() {
            for x in &probes {
                let foot = shortest_distance(q, x, None);
                let bf = brute_force_distance(q, x);
                let d = foot.distance.abs();
                assert!(
                    (d - bf).abs() < 1e-6,
                    "obstacle {k} ({}), x = {x:?}: D* = {d}, brute force {bf}",
                    q.label
                );
                assert!((q.value(&foot.point) - 1.0).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn warm_start_tracks_a_moving_point() {
        let q = &table2()[5];
        let mut warm = None;
        for k in 0..200 {
            let x = Vec3::new(28.0 + 0.05 * k as f64, 24.0, 0.5);
            let f = shortest_distance(q, &x, warm);
            let cold = shortest_distance(q, &x, None);
            assert!((f.distance - cold.distance).abs() < 1e-7, "step {k}");
            warm = Some(f.param);
        }
    }

    /// Distance to a superellipse's outline by a 20 000-point scan of the radial angle and a
    /// golden-section polish round the best samples (no derivatives, no warm start).
    fn brute_force_2d(s: &Superellipse, x: [f64; 2]) -> f64 {
        let d = |t: f64| {
            let q = ring_point(s, t);
            (q[0] - x[0]).hypot(q[1] - x[1])
        };
        let n = 20_000;
        let mut samples: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let t = -PI + 2.0 * PI * i as f64 / n as f64;
                (d(t), t)
            })
            .collect();
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        samples
            .iter()
            .take(6)
            .map(|&(_, t)| golden(&d, t, 2.0 * PI / n as f64).1)
            .fold(f64::INFINITY, f64::min)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// The analytic convex path (d, e ≥ 1, the Table 1 boxes among them) against the scan,
        /// from every side, near the rounded corners and far away.
        #[test]
        fn convex_superellipse_distance_matches_brute_force(
            a in 0.2f64..6.0,
            b in 0.2f64..6.0,
            d in 1.0f64..12.0,
            e in 1.0f64..12.0,
            box_like in proptest::bool::ANY,
            angle in -PI..PI,
            gap in 1e-4f64..8.0,
        ) {
            let (d, e) = if box_like { (10.0, 10.0) } else { (d, e) };
            let s = Superellipse { center: [3.0, -2.0], axes: [a, b], exponents: [d, e] };
            // A point `gap` outside the outline along a radial direction (so also off the
            // faces' middles and at the corners).
            let q = ring_point(&s, angle);
            let dir = [q[0] - s.center[0], q[1] - s.center[1]];
            let n = dir[0].hypot(dir[1]);
            let x = [q[0] + gap * dir[0] / n, q[1] + gap * dir[1] / n];
            let foot = shortest_distance_2d(&s, x, None);
            let bf = brute_force_2d(&s, x);
            proptest::prop_assert!(
                (foot.distance - bf).abs() < 1e-6,
                "{s:?} at {x:?}: {} vs brute force {bf}", foot.distance
            );
            // The foot is on the outline and the normal points from it to the point.
            let fp = foot.point;
            proptest::prop_assert!((s.value(fp.x, fp.y) - 1.0).abs() < 1e-9);
            let back = Vec3::new(x[0], x[1], 0.0) - foot.normal * foot.distance;
            proptest::prop_assert!((back - fp).norm() < 1e-9);
            // The warm start the planner passes changes nothing.
            let warm = shortest_distance_2d(&s, x, Some(foot.param + 0.3));
            proptest::prop_assert!((warm.distance - foot.distance).abs() < 1e-9);
        }
    }

    /// The polynomial Newton path of whole-number exponents against the piecewise one, on
    /// shapes from squat to pier-like, exponents 2 to 24 (mixed too), points from 1e-5 m to 8 m
    /// outside in every direction: the same distance to 1e-9 m wherever it answers, and it
    /// answers nearly everywhere.
    #[test]
    fn polynomial_foot_agrees_with_the_pieces() {
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut answered, mut total, mut worst) = (0, 0, 0.0f64);
        for _ in 0..400 {
            let a = 0.2 + 6.0 * rnd();
            let b = if rnd() < 0.3 { a } else { 0.2 + 6.0 * rnd() };
            let mx = (2.0 + (23.0 * rnd()).floor()).min(24.0);
            let my = if rnd() < 0.5 {
                mx
            } else {
                (2.0 + (23.0 * rnd()).floor()).min(24.0)
            };
            for _ in 0..100 {
                // A point `gap` outside along a random direction from the centre.
                let th = 2.0 * PI * rnd();
                let gap = 10f64.powf(-5.0 + 6.0 * rnd()).min(8.0);
                let (c, sn) = (th.cos(), th.sin());
                let w = [c.abs(), sn.abs()];
                let r = radial(&[w[0] / a, w[1] / b], &[mx, my]);
                let p = [(r + gap) * w[0], (r + gap) * w[1]];
                total += 1;
                let Some((qx, qy)) = polynomial_foot(a, b, mx, my, p) else {
                    continue;
                };
                answered += 1;
                let (px, py) = piecewise_foot(a, b, mx, my, p).expect("outside");
                let d_fast = (p[0] - qx).hypot(p[1] - qy);
                let d_pieces = (p[0] - px).hypot(p[1] - py);
                worst = worst.max((d_fast - d_pieces).abs());
                assert!(
                    (d_fast - d_pieces).abs() < 1e-9,
                    "a {a} b {b} m ({mx}, {my}) p {p:?}: {d_fast} vs {d_pieces}"
                );
            }
        }
        assert!(
            answered * 100 >= 99 * total,
            "answered {answered} of {total}"
        );
        eprintln!("polynomial foot: answered {answered} of {total}, worst {worst:e} m");
    }

    #[test]
    fn waterline_distance_matches_3d_for_centred_obstacles() {
        for (k, q) in table2().iter().enumerate() {
            let ring = q.cross_section(0.0).unwrap();
            for x in [
                [0.0, 0.0],
                [15.0, 12.0],
                [25.0, 25.0],
                [31.0, 20.0],
                [8.0, 3.0],
            ] {
                let f2 = shortest_distance_2d(&ring, x, None);
                let f3 = shortest_distance(q, &Vec3::new(x[0], x[1], 0.0), None);
                if f2.distance < 0.0 {
                    // Inside, the nearest surface may lie off the water plane (a cone's flank).
                    assert!(f3.distance <= 0.0 && f3.distance >= f2.distance - 1e-9);
                    continue;
                }
                assert!(
                    (f2.distance - f3.distance).abs() < 1e-6,
                    "obstacle {k}: 2-D {} vs 3-D {}",
                    f2.distance,
                    f3.distance
                );
            }
        }
    }
}
