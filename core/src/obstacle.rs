//! Superquadric obstacles (eq 56) and their parametric surface (eq 1).
//!
//! `F(ξ) = |(x-x0)/a|^(2d) + |(y-y0)/b|^(2e) + |(z-z0)/c|^(2f)`: `F < 1` inside, `F = 1` on the
//! surface, `F > 1` outside. Absolute values everywhere: exponents such as `2f = 0.6` (the cones of
//! Table 2) are fractional.

use serde::{Deserialize, Serialize};

use crate::Vec3;

/// `sign(s)·|s|^p`, the signed power used by eq 1 and by `∇F`; `spow(0, p) = 0` for every `p`.
#[inline]
pub fn spow(s: f64, p: f64) -> f64 {
    if s == 0.0 {
        0.0
    } else if p == 1.0 {
        s
    } else {
        s.signum() * s.abs().powf(p)
    }
}

/// `|s|^m`, with the common `m = 2` (exponent 1) without a `powf`.
#[inline]
pub fn abs_pow(s: f64, m: f64) -> f64 {
    if m == 2.0 {
        s * s
    } else if s == 0.0 {
        0.0
    } else if m > 0.0 && m <= 64.0 && f64::from(m as u32) == m {
        // Integer exponents (box-like shapes, e = 10 → m = 20): squaring is far cheaper than
        // powf.
        ipow(s.abs(), m as u32)
    } else {
        s.abs().powf(m)
    }
}

/// `x^n` by binary exponentiation, inline (`powi` is an out-of-line loop).
#[inline]
pub fn ipow(mut x: f64, mut n: u32) -> f64 {
    let mut acc = 1.0;
    while n > 0 {
        if n & 1 == 1 {
            acc *= x;
        }
        x *= x;
        n >>= 1;
    }
    acc
}

/// A superquadric obstacle (eq 56), in the local NED frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Superquadric {
    /// A label for messages and plots ("sphere", "cone", ...).
    pub label: String,
    /// Centre `(x0, y0, z0)`, m.
    pub center: Vec3,
    /// Semi-axes `(a, b, c)`, m.
    pub axes: Vec3,
    /// Shape exponents `(d, e, f)`, dimensionless; `F` uses `2d, 2e, 2f`.
    pub exponents: Vec3,
}

impl Superquadric {
    /// A superquadric; inputs are validated by [`crate::scenario::Scenario::validate`].
    pub fn new(label: impl Into<String>, center: Vec3, axes: Vec3, exponents: Vec3) -> Self {
        Self {
            label: label.into(),
            center,
            axes,
            exponents,
        }
    }

    /// A sphere of radius `r`.
    pub fn sphere(center: Vec3, r: f64) -> Self {
        Self::new(
            "sphere",
            center,
            Vec3::new(r, r, r),
            Vec3::new(1.0, 1.0, 1.0),
        )
    }

    /// The scaled coordinates `s_i = (ξ_i - ξ0_i)/a_i`.
    #[inline]
    pub fn scaled(&self, p: &Vec3) -> Vec3 {
        (p - self.center).component_div(&self.axes)
    }

    /// `F(ξ)` (eq 56).
    #[inline]
    pub fn value(&self, p: &Vec3) -> f64 {
        let s = self.scaled(p);
        (0..3).map(|i| abs_pow(s[i], 2.0 * self.exponents[i])).sum()
    }

    /// `∇F(ξ)`: `∂F/∂ξ_i = 2e_i·sign(s_i)|s_i|^(2e_i-1)/a_i`.
    ///
    /// Where `2e_i < 1` the derivative is unbounded at `s_i = 0` (the cones' rim on the water
    /// plane); there the symmetric value 0 is returned, which is the limit of the component's
    /// average over both sides and keeps the horizontal gradient exact on `z = z0`.
    #[inline]
    pub fn gradient(&self, p: &Vec3) -> Vec3 {
        let s = self.scaled(p);
        Vec3::from_fn(|i, _| {
            let m = 2.0 * self.exponents[i];
            m * spow(s[i], m - 1.0) / self.axes[i]
        })
    }

    /// `F(ξ)` and `∇F(ξ)` together, one power per axis (the field's hot path).
    #[inline]
    pub fn value_and_gradient(&self, p: &Vec3) -> (f64, Vec3) {
        let s = self.scaled(p);
        let mut f = 0.0;
        let mut g = Vec3::zeros();
        for i in 0..3 {
            let m = 2.0 * self.exponents[i];
            let si = s[i];
            if si == 0.0 {
                continue;
            }
            if m == 2.0 {
                f += si * si;
                g[i] = 2.0 * si / self.axes[i];
            } else {
                // |s|^(m-1), then F_i = |s|·that and ∂F/∂ξ_i = m sign(s) that / a_i.
                let a = si.abs();
                let pw = a.powf(m - 1.0);
                f += pw * a;
                g[i] = m * si.signum() * pw / self.axes[i];
            }
        }
        (f, g)
    }

    /// The parametric surface point `f(u, v)` (eq 1), `u ∈ [-π, π]`, `v ∈ [-π/2, π/2]`.
    pub fn surface(&self, u: f64, v: f64) -> Vec3 {
        let (a, b, c) = (self.axes.x, self.axes.y, self.axes.z);
        let (d, e, f) = (self.exponents.x, self.exponents.y, self.exponents.z);
        self.center
            + Vec3::new(
                a * spow(v.cos() * u.cos(), 1.0 / d),
                b * spow(v.cos() * u.sin(), 1.0 / e),
                c * spow(v.sin(), 1.0 / f),
            )
    }

    /// The partial derivatives `(f_u, f_v)` of the parametric surface (eq 1).
    ///
    /// Unbounded where a signed power with exponent below 1 meets 0; such points are returned as
    /// non-finite values and callers must not rely on them (the distance solver does not).
    pub fn surface_derivatives(&self, u: f64, v: f64) -> (Vec3, Vec3) {
        let (a, b, c) = (self.axes.x, self.axes.y, self.axes.z);
        let (d, e, f) = (self.exponents.x, self.exponents.y, self.exponents.z);
        // d/dx spow(x, p) = p |x|^(p-1)
        let dp = |x: f64, p: f64| p * x.abs().powf(p - 1.0);
        let (cu, su, cv, sv) = (u.cos(), u.sin(), v.cos(), v.sin());
        let fu = Vec3::new(
            a * dp(cv * cu, 1.0 / d) * (-cv * su),
            b * dp(cv * su, 1.0 / e) * (cv * cu),
            0.0,
        );
        let fv = Vec3::new(
            a * dp(cv * cu, 1.0 / d) * (-sv * cu),
            b * dp(cv * su, 1.0 / e) * (-sv * su),
            c * dp(sv, 1.0 / f) * cv,
        );
        (fu, fv)
    }

    /// Radius of a bounding sphere about the centre, m.
    ///
    /// With every exponent ≤ 1 the body lies inside the ellipsoid of the same axes
    /// (`|s|^(2e) ≥ s²` for `|s| ≤ 1`), so the largest axis bounds it; otherwise the box corner.
    pub fn bounding_radius(&self) -> f64 {
        if self.exponents.iter().all(|&e| e <= 1.0) {
            self.axes.max()
        } else {
            self.axes.norm()
        }
    }

    /// The obstacle's cross-section with the plane `z = z`, as `(centre, semi-axes (a', b'),
    /// exponents (d, e))`, or `None` if the plane misses the obstacle.
    ///
    /// From eq 56: `|x'/a|^(2d) + |y'/b|^(2e) ≤ 1 - |(z-z0)/c|^(2f) =: k`, a superellipse with
    /// semi-axes `a·k^(1/2d)`, `b·k^(1/2e)`.
    pub fn cross_section(&self, z: f64) -> Option<Superellipse> {
        let k = 1.0 - abs_pow((z - self.center.z) / self.axes.z, 2.0 * self.exponents.z);
        if k <= 0.0 {
            return None;
        }
        // Through the centre (k = 1, every Table 1 box) the section keeps the semi-axes.
        let shrink = |e: f64| if k == 1.0 { 1.0 } else { k.powf(0.5 / e) };
        Some(Superellipse {
            center: [self.center.x, self.center.y],
            axes: [
                self.axes.x * shrink(self.exponents.x),
                self.axes.y * shrink(self.exponents.y),
            ],
            exponents: [self.exponents.x, self.exponents.y],
        })
    }
}

/// A superellipse `|x'/a|^(2d) + |y'/b|^(2e) = 1` in the horizontal plane: an obstacle's waterline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Superellipse {
    /// Centre `(x0, y0)`, m.
    pub center: [f64; 2],
    /// Semi-axes `(a, b)`, m.
    pub axes: [f64; 2],
    /// Exponents `(d, e)`.
    pub exponents: [f64; 2],
}

impl Superellipse {
    /// `F` of the superellipse at `(x, y)`.
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let sx = (x - self.center[0]) / self.axes[0];
        let sy = (y - self.center[1]) / self.axes[1];
        abs_pow(sx, 2.0 * self.exponents[0]) + abs_pow(sy, 2.0 * self.exponents[1])
    }

    /// Radius of a bounding circle about the centre, m (as [`Superquadric::bounding_radius`]).
    pub fn bounding_radius(&self) -> f64 {
        if self.exponents.iter().all(|&e| e <= 1.0) {
            self.axes[0].max(self.axes[1])
        } else {
            // sqrt(a² + b²) (hypot guards against overflow, which axes in metres never reach,
            // at ten times the cost).
            (self.axes[0] * self.axes[0] + self.axes[1] * self.axes[1]).sqrt()
        }
    }

    /// Points of the outline, counter-clockwise seen from above with x north, y east.
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        (0..=n)
            .map(|k| {
                let u = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                [
                    self.center[0] + self.axes[0] * spow(u.cos(), 1.0 / self.exponents[0]),
                    self.center[1] + self.axes[1] * spow(u.sin(), 1.0 / self.exponents[1]),
                ]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cone() -> Superquadric {
        Superquadric::new(
            "cone",
            Vec3::new(8.0, 10.0, 0.0),
            Vec3::new(8.0, 8.0, 13.6),
            Vec3::new(1.0, 1.0, 0.3),
        )
    }

    #[test]
    fn parametric_surface_has_f_one() {
        for q in [
            cone(),
            Superquadric::sphere(Vec3::new(1.0, 2.0, 3.0), 2.0),
            Superquadric::new(
                "cyl",
                Vec3::zeros(),
                Vec3::new(5.0, 5.0, 5.0),
                Vec3::new(1.0, 1.0, 10.0),
            ),
        ] {
            for i in 0..20 {
                for j in 0..10 {
                    let u = -3.1 + 0.31 * i as f64;
                    let v = -1.5 + 0.3 * j as f64;
                    let f = q.value(&q.surface(u, v));
                    assert!((f - 1.0).abs() < 1e-9, "{} F={f} at u={u} v={v}", q.label);
                }
            }
        }
    }

    #[test]
    fn gradient_matches_finite_differences_off_the_cusp() {
        let q = cone();
        let p = Vec3::new(3.0, 4.0, 1.5);
        let g = q.gradient(&p);
        for i in 0..3 {
            let mut e = Vec3::zeros();
            e[i] = 1e-6;
            let fd = (q.value(&(p + e)) - q.value(&(p - e))) / 2e-6;
            assert!(
                (fd - g[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "axis {i}: {fd} vs {}",
                g[i]
            );
        }
        let (f2, g2) = q.value_and_gradient(&p);
        assert!((f2 - q.value(&p)).abs() < 1e-12 && (g2 - g).norm() < 1e-12);
        // On the water plane the cusp component is the symmetric value 0, and finite.
        let g0 = q.gradient(&Vec3::new(3.0, 4.0, 0.0));
        assert!(g0.iter().all(|x| x.is_finite()));
        assert_eq!(g0.z, 0.0);
    }

    #[test]
    fn cross_section_of_centred_cone_is_its_base() {
        let s = cone().cross_section(0.0).unwrap();
        assert_eq!(s.axes, [8.0, 8.0]);
        assert!(cone().cross_section(14.0).is_none());
        let o = s.outline(16);
        assert!(o.iter().all(|p| (s.value(p[0], p[1]) - 1.0).abs() < 1e-9));
    }
}
