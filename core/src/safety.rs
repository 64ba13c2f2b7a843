//! What the boat can do, how fast it may go, and the last line of defence.
//!
//! **Capability** ([`Capability::of`], from the vessel model and its thrust limits, eqs 11-13).
//! Each thruster's force lies in `[-max_reverse, max_forward]` and reaches the generalized
//! force through its column `b` of `B`, so the largest forward surge force is
//! `X⁺ = Σ max(b_X F⁺, -b_X F⁻)`, the largest braking force `X⁻ = -Σ min(b_X F⁺, -b_X F⁻)` and
//! the largest yaw moment the smaller of the two directions' `Σ max(±b_N F⁺, ∓b_N F⁻)`
//! (N, N, N·m). From them:
//! - braking deceleration at speed `u`: `a_b(u) = (X⁻ + d11 u) / m11` (m/s², eq 11's surge row);
//! - usable turn rate `r_t = η_N N_max / d33` (rad/s): the steady yaw rate (eq 11's yaw row,
//!   Munk moment neglected) of the share `η_N` of the largest moment the schedule may spend on
//!   turning (the rest is kept for the heading loop);
//! - lateral acceleration in a steady turn `a_lat = U r`: a path of curvature `κ` (1/m) can be
//!   flown at `U ≤ r_t / |κ|`;
//! - cruise speed `U_c = min(U, U_s)`: `U` the guidance (or planner) speed and `U_s` the speed
//!   whose stopping distance under full reverse thrust is the design distance `s_d` (m); the
//!   stopping distance from `u₀` is `∫₀^{u₀} m11 u / (X⁻ + d11 u) du`
//!   `= (m11/d11)·(u₀ - (X⁻/d11) ln(1 + d11 u₀ / X⁻))`.
//!
//! Figures for the two vessels shipped (`vessels/*.toml`, `η_N = 0.5`, `s_d = 1 m`):
//!
//! | vessel | X⁺ (N) | X⁻ (N) | N_max (N·m) | a_b(0) (m/s²) | r_t (rad/s) | U_s (m/s) |
//! |---|---|---|---|---|---|---|
//! | Otter (paper layout) | 359.1 | 200.1 | 73.6 | 2.34 | 0.86 | 2.43 |
//! | CyberShip II | 1.5 | 0.8 | 0.218 | 0.031 | 0.057 | 0.26 |
//!
//! (the CyberShip's yaw figure counts its bow thruster, whose side force the allocation has to
//! trade against the yaw it gives).
//!
//! **Speed schedule** ([`SpeedSchedule`]). Along the planned path (arc length `s`, curvature
//! `κ(s)`, clearance `c(s)`), the speed allowed at a point is
//! `U_lim(s) = min(U_c, r_t/|κ(s)|, U_c·clamp(c(s)/c_slow, f_min, 1))`, and 0 at the end of the
//! path (the goal, or where a stalled plan stops). The reference at the boat's arc length `s_b`
//! is the largest speed from which every point ahead can still be met with the design
//! deceleration `a_d = η_a·a_b(0)`, after the surge loop's lag of `T_l = 1/k_u`:
//! `U_ref = min_{s ≥ s_b} sqrt(U_lim(s)² + 2 a_d max(0, s - s_b - U T_l))`: the boat slows
//! *before* a sharp turn, a narrow passage and the goal, not after them.
//!
//! **Safety layer** ([`predict_stop`]). Every control slot the boat's motion is predicted with
//! the vessel model (RK4): one slot `ΔT` under the commanded generalized force, then braking
//! ([`brake_force`]) until the speed over ground falls below `stop_speed`. If the predicted
//! track enters the band `D0/2` of an obstacle (or, for a boat already inside it, comes closer
//! than it is now), the controller brakes instead and re-plans from where the boat stops (a
//! boat stopped closer than `D0` first backs straight out to `D0`).
//! The clearance of the predicted track is checked by sphere tracing: the clearance is
//! 1-Lipschitz, so a point at clearance `c` certifies every point within `c - band` of it and
//! only a few exact distances are needed per slot.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error};
use crate::vessel::{rk4_step, VesselParams, VesselState};

/// What the vessel's thrusters can give (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Capability {
    /// Largest forward surge force `X⁺`, N.
    pub max_surge: f64,
    /// Largest braking (reverse) surge force `X⁻`, N (magnitude).
    pub max_reverse: f64,
    /// Largest yaw moment, either way, N·m.
    pub max_yaw: f64,
    /// Largest sway force, either way, N (0 for the paper's layout).
    pub max_sway: f64,
}

impl Capability {
    /// The capability of `p`'s thrusters.
    pub fn of(p: &VesselParams) -> Self {
        let limits: Vec<(f64, f64)> = p
            .thrusters
            .thrusters
            .iter()
            .map(|t| (-t.max_reverse, t.max_forward))
            .collect();
        Self::with_limits(p, &limits)
    }

    /// The capability of `p`'s thrusters held to `limits` (`(lowest, highest)` thrust per
    /// thruster, N): e.g. the fitting's level grids, whose extreme levels can fall short of the
    /// thrusters' limits.
    pub fn with_limits(p: &VesselParams, limits: &[(f64, f64)]) -> Self {
        let mut xp = 0.0;
        let mut xm = 0.0;
        let (mut np, mut nm) = (0.0, 0.0);
        let (mut yp, mut ym) = (0.0, 0.0);
        for (t, &(lo, hi)) in p.thrusters.thrusters.iter().zip(limits) {
            let b = t.column();
            let (f, r) = (hi.max(0.0), (-lo).max(0.0));
            xp += (b[0] * f).max(-b[0] * r);
            xm -= (b[0] * f).min(-b[0] * r);
            np += (b[2] * f).max(-b[2] * r);
            nm -= (b[2] * f).min(-b[2] * r);
            yp += (b[1] * f).max(-b[1] * r);
            ym -= (b[1] * f).min(-b[1] * r);
        }
        Self {
            max_surge: xp,
            max_reverse: xm,
            max_yaw: f64::min(np, nm),
            max_sway: f64::min(yp, ym),
        }
    }

    /// Braking deceleration at surge speed `u` (m/s) through the water, m/s².
    pub fn brake_decel(&self, p: &VesselParams, u: f64) -> f64 {
        (self.max_reverse + p.d11 * u.max(0.0)) / p.m11
    }

    /// Stopping distance from surge speed `u0` (m/s) under full reverse thrust, m (closed form,
    /// see the module docs).
    pub fn stopping_distance(&self, p: &VesselParams, u0: f64) -> f64 {
        let u0 = u0.max(0.0);
        let (x, d, m) = (self.max_reverse, p.d11, p.m11);
        if x <= 0.0 {
            return if d > 0.0 { m * u0 / d } else { f64::INFINITY };
        }
        if d * u0 < 1e-6 * x {
            // Series of the log: m u0² / (2 X⁻) (1 - 2 d u0 / (3 X⁻)).
            return m * u0 * u0 / (2.0 * x) * (1.0 - 2.0 * d * u0 / (3.0 * x));
        }
        m / d * (u0 - x / d * (1.0 + d * u0 / x).ln())
    }

    /// The speed whose stopping distance is `s` (m), by bisection on the monotone closed form.
    pub fn speed_for_stopping_distance(&self, p: &VesselParams, s: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        while self.stopping_distance(p, hi) < s && hi < 1e3 {
            hi *= 2.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.stopping_distance(p, mid) < s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// Parameters of the speed schedule (see the module docs), per vessel through [`Capability`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScheduleParams {
    /// Share `η_N` of the largest yaw moment the schedule plans turns with, in (0, 1].
    pub yaw_share: f64,
    /// Share `η_a` of the braking deceleration the schedule plans with, in (0, 1].
    pub decel_share: f64,
    /// Design stopping distance `s_d` that bounds the cruise speed, m.
    pub stopping_distance: f64,
}

impl Default for ScheduleParams {
    /// `η_N = 0.5`, `η_a = 0.3`, `s_d = 1 m`.
    fn default() -> Self {
        Self {
            yaw_share: 0.5,
            decel_share: 0.3,
            stopping_distance: 1.0,
        }
    }
}

impl ScheduleParams {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        for (what, v) in [
            ("schedule.yaw_share η_N", self.yaw_share),
            ("schedule.decel_share η_a", self.decel_share),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Error::OutOfRange {
                    what: what.into(),
                    value: v,
                    expected: "in (0, 1]".into(),
                });
            }
        }
        check_positive(
            || "schedule.stopping_distance s_d (m)".into(),
            self.stopping_distance,
        )
    }
}

/// The speed schedule of one vessel: cruise speed, usable turn rate and design deceleration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedSchedule {
    /// Cruise speed `U_c`, m/s.
    pub cruise: f64,
    /// Usable turn rate `r_t`, rad/s.
    pub turn_rate: f64,
    /// Design deceleration `a_d`, m/s².
    pub decel: f64,
    /// Surge loop lag `T_l`, s.
    pub lag: f64,
}

impl SpeedSchedule {
    /// The schedule of vessel `p` asked to go at `speed` (m/s) with surge bandwidth
    /// `speed_gain` (1/s).
    pub fn new(p: &VesselParams, speed: f64, speed_gain: f64, sp: &ScheduleParams) -> Self {
        let cap = Capability::of(p);
        let us = cap.speed_for_stopping_distance(p, sp.stopping_distance);
        let turn_rate = if p.d33 > 0.0 {
            sp.yaw_share * cap.max_yaw / p.d33
        } else {
            f64::INFINITY
        };
        Self {
            cruise: speed.min(us).max(1e-3),
            turn_rate,
            decel: (sp.decel_share * cap.brake_decel(p, 0.0)).max(1e-6),
            lag: 1.0 / speed_gain,
        }
    }

    /// `U_lim` at a point of curvature `kappa` (1/m) with clearance factor `clearance_factor`.
    pub fn limit(&self, kappa: f64, clearance_factor: f64) -> f64 {
        let turn = if kappa.abs() > 1e-9 {
            self.turn_rate / kappa.abs()
        } else {
            f64::INFINITY
        };
        (self.cruise * clearance_factor).min(turn).min(self.cruise)
    }

    /// The largest speed at which a point `ahead` m further along with limit `limit` (m/s) can
    /// still be met, for a boat now at `speed` (m/s).
    pub fn reach(&self, limit: f64, ahead: f64, speed: f64) -> f64 {
        let d = (ahead - speed * self.lag).max(0.0);
        (limit * limit + 2.0 * self.decel * d).sqrt()
    }

    /// How far ahead a limit can matter for a boat at `speed`, m.
    pub fn horizon(&self, speed: f64) -> f64 {
        let u = self.cruise.max(speed);
        u * u / (2.0 * self.decel) + u * self.lag + 0.1
    }
}

/// Settings of the safety layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SafetyConfig {
    /// Whether the layer acts (switched off only by tests that show what it prevents).
    pub enabled: bool,
    /// The band as a fraction of `D0` (the issue's `D0/2`: 0.5).
    pub band_fraction: f64,
    /// Speed over ground below which the boat counts as stopped, m/s.
    pub stop_speed: f64,
    /// Longest prediction, s.
    pub horizon: f64,
    /// Prediction step, s.
    pub step: f64,
}

impl Default for SafetyConfig {
    /// On, band `D0/2`, stopped below 0.03 m/s, predictions up to 30 s in 0.1 s steps.
    fn default() -> Self {
        Self {
            enabled: true,
            band_fraction: 0.5,
            stop_speed: 0.03,
            horizon: 30.0,
            step: 0.1,
        }
    }
}

impl SafetyConfig {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.band_fraction >= 0.0 && self.band_fraction < 1.0) {
            return Err(Error::OutOfRange {
                what: "safety.band_fraction".into(),
                value: self.band_fraction,
                expected: "in [0, 1)".into(),
            });
        }
        check_positive(|| "safety.stop_speed (m/s)".into(), self.stop_speed)?;
        check_positive(|| "safety.horizon (s)".into(), self.horizon)?;
        check_positive(|| "safety.step (s)".into(), self.step)
    }
}

/// The braking law: surge speed through the water `u_r` driven to 0 within about one slot
/// (`X = -min(X⁻, m11 u_r / ΔT)`, never pushing a boat backwards that has stopped), sway and
/// yaw rate damped the same way (`Y = -m22 v_r / ΔT`, `N = -m33 r / ΔT`, within the largest
/// force and moment; a boat without a sway thruster gets no `Y`).
pub fn brake_force(
    p: &VesselParams,
    cap: &Capability,
    s: &VesselState,
    current: [f64; 2],
    slot: f64,
) -> [f64; 3] {
    let (sn, cs) = s.eta[2].sin_cos();
    let ur = s.nu[0] - (cs * current[0] + sn * current[1]);
    let x = if ur > 0.0 {
        -(p.m11 * ur / slot).min(cap.max_reverse)
    } else {
        (p.m11 * -ur / slot).min(cap.max_surge)
    };
    let vr = s.nu[1] - (-sn * current[0] + cs * current[1]);
    let y = (-p.m22 * vr / slot).clamp(-cap.max_sway, cap.max_sway);
    let n = (-p.m33 * s.nu[2] / slot).clamp(-cap.max_yaw, cap.max_yaw);
    [x, y, n]
}

/// Speed over ground of `s`, m/s.
pub fn ground_speed(s: &VesselState) -> f64 {
    s.nu[0].hypot(s.nu[1])
}

/// Predicts the motion of `s` for one slot under `tau` (body frame generalized force, N, N,
/// N·m) and then under [`brake_force`] until stopped, calling `visit` with every predicted
/// position (NED, m); stops early when `visit` returns `false`. Returns whether it ran to the
/// end.
#[allow(clippy::too_many_arguments)]
pub fn predict_stop(
    p: &VesselParams,
    cap: &Capability,
    cfg: &SafetyConfig,
    s: &VesselState,
    tau: [f64; 3],
    current: [f64; 2],
    slot: f64,
    mut visit: impl FnMut([f64; 2]) -> bool,
) -> bool {
    let mut st = *s;
    let n1 = (slot / cfg.step).ceil().max(1.0);
    let h1 = slot / n1;
    for _ in 0..n1 as usize {
        st = rk4_step(p, &st, tau, current, h1);
        if !visit([st.eta[0], st.eta[1]]) {
            return false;
        }
    }
    let mut t = 0.0;
    while t < cfg.horizon {
        let rel = {
            let (sn, cs) = st.eta[2].sin_cos();
            let ur = st.nu[0] - (cs * current[0] + sn * current[1]);
            let vr = st.nu[1] - (-sn * current[0] + cs * current[1]);
            ur.hypot(vr)
        };
        if rel < cfg.stop_speed && st.nu[2].abs() < 0.05 {
            break;
        }
        let b = brake_force(p, cap, &st, current, slot.max(cfg.step));
        st = rk4_step(p, &st, b, current, cfg.step);
        t += cfg.step;
        if !visit([st.eta[0], st.eta[1]]) {
            return false;
        }
    }
    if t >= cfg.horizon {
        // Still moving at the horizon: the rest of the stop, straight on along the velocity
        // over ground, with the closed-form stopping distance.
        let (sn, cs) = st.eta[2].sin_cos();
        let (vn, ve) = (cs * st.nu[0] - sn * st.nu[1], sn * st.nu[0] + cs * st.nu[1]);
        let v = vn.hypot(ve);
        if v > 1e-9 {
            let d = cap.stopping_distance(p, v);
            if !visit([st.eta[0] + d * vn / v, st.eta[1] + d * ve / v]) {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capability_of_the_shipped_vessels() {
        let o = VesselParams::otter();
        let c = Capability::of(&o);
        assert!((c.max_surge - 3.0 * 119.7).abs() < 1e-9);
        assert!((c.max_reverse - 3.0 * 66.7).abs() < 1e-9);
        assert!((c.max_yaw - 0.395 * (119.7 + 66.7)).abs() < 1e-9);
        let cs = Capability::of(&VesselParams::cybership2());
        assert!((cs.max_surge - 1.5).abs() < 1e-9 && (cs.max_reverse - 0.8).abs() < 1e-9);
    }

    #[test]
    fn stopping_distance_matches_a_simulated_stop() {
        // Full reverse thrust from u0 until u = 0, integrated finely: the closed form.
        for p in [VesselParams::otter(), VesselParams::cybership2()] {
            let cap = Capability::of(&p);
            for u0 in [0.2, 1.0, 2.0] {
                let mut s = VesselState {
                    eta: [0.0; 3],
                    nu: [u0, 0.0, 0.0],
                };
                let dt = 1e-4;
                while s.nu[0] > 0.0 {
                    s = rk4_step(&p, &s, [-cap.max_reverse, 0.0, 0.0], [0.0; 2], dt);
                }
                let d = cap.stopping_distance(&p, u0);
                assert!(
                    (s.eta[0] - d).abs() < 1e-3 * d + 2.0 * u0 * dt,
                    "{} from {u0}: {} vs {d}",
                    p.name,
                    s.eta[0]
                );
                let back = cap.speed_for_stopping_distance(&p, d);
                assert!((back - u0).abs() < 1e-9, "{back} vs {u0}");
            }
        }
    }

    #[test]
    fn schedule_slows_before_a_limit_not_after() {
        let p = VesselParams::otter();
        let sc = SpeedSchedule::new(&p, 1.0, 1.0, &ScheduleParams::default());
        assert_eq!(sc.cruise, 1.0);
        // A point 0.5 m ahead limited to 0.2 m/s: a boat at 1 m/s must already be slow.
        let near = sc.reach(0.2, 0.5, 1.0);
        let far = sc.reach(0.2, 5.0, 1.0);
        assert!(near < 0.3 && far > 1.0, "{near} {far}");
        // The turn limit: U r_t / κ.
        assert!((sc.limit(2.0, 1.0) - sc.turn_rate / 2.0).abs() < 1e-12);
        let cs = SpeedSchedule::new(
            &VesselParams::cybership2(),
            1.0,
            1.0,
            &ScheduleParams::default(),
        );
        assert!(cs.cruise < 0.3, "{}", cs.cruise);
    }

    #[test]
    fn prediction_stops_the_boat() {
        let p = VesselParams::otter();
        let cap = Capability::of(&p);
        let s = VesselState {
            eta: [0.0; 3],
            nu: [1.0, 0.0, 0.0],
        };
        let mut last = [0.0; 2];
        let done = predict_stop(
            &p,
            &cap,
            &SafetyConfig::default(),
            &s,
            [p.d11, 0.0, 0.0],
            [0.0; 2],
            0.2,
            |q| {
                last = q;
                true
            },
        );
        assert!(done);
        // One slot at 1 m/s, then a stop of about the closed-form distance.
        let d = 0.2 + cap.stopping_distance(&p, 1.0);
        assert!(last[0] > 0.2 && last[0] < d + 0.1, "{last:?} vs {d}");
    }
}
