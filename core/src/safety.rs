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
//! the vessel model (RK4) in the known current: one slot `ΔT` under the commanded generalized
//! force, then the hold law ([`brake_force`]: station keeping over ground, the boat turned in
//! line with the current when it cannot push sideways), as the allocation gives it
//! ([`Attainable`]), until the boat has stopped over ground ([`is_stopped`]); the slot's force
//! is the one the fitted thrust levels will really give
//! ([`crate::fitting::OnlineQuantizer::peek`]). If the predicted
//! track enters the band `band_fraction·D0` (default 0.99 `D0`) of an obstacle, the controller
//! holds the boat instead and re-plans from where it stops (a boat stopped closer than `D0`
//! first backs straight out to `D0` along the clearance's gradient; one stopped below the floor
//! flies that leg before it goes on along the plan: where the guidance cut that leg of a few
//! centimetres, CyberShip II crept along walls, 5 of 100 harbour runs below `D0 - 0.05`). A
//! boat already inside the band may manoeuvre as long as its predicted stop keeps the floor
//! `floor_fraction·D0` (default 0.94 `D0`), and below the floor it may come no closer. In a current across a boat without a sway thruster, band and
//! floor are lowered by the drift no stop can avoid (`|V_c| (π/2 / r_t + m22/d22)`, the turn in
//! line), never below `D0/2` (the band).
//!
//! Why near `D0` and not `D0/2`: the band is where the layer acts, and the flown track comes
//! a few centimetres inside it (the fitted thrust levels, the prediction's step); with `D0/2`
//! 7 of 100 harbour runs came closer than `D0 - 0.05`, with `0.99 D0` none
//! (`core/tests/tracking_harbour.rs`).
//! The clearance of the predicted track is checked by sphere tracing: the clearance is
//! 1-Lipschitz, so a point at clearance `c` certifies every point within `c - band` of it and
//! only a few exact distances are needed per slot.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error};
use crate::vessel::{rk4_step, VesselParams, VesselState};

/// What the vessel's thrusters can give (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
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

/// `(lowest, highest)` thrust of each of `p`'s thrusters, N: full reverse to full forward.
pub(crate) fn thrust_limits(p: &VesselParams) -> Vec<(f64, f64)> {
    p.thrusters
        .thrusters
        .iter()
        .map(|t| (-t.max_reverse, t.max_forward))
        .collect()
}

impl Capability {
    /// The capability of `p`'s thrusters.
    pub fn of(p: &VesselParams) -> Self {
        let limits = thrust_limits(p);
        Self::with_limits(p, &limits)
    }

    /// The capability of `p`'s thrusters held to `limits` (`(lowest, highest)` thrust per
    /// thruster, N): e.g. the fitting's level grids, whose extreme levels can fall short of the
    /// thrusters' limits.
    pub fn with_limits(p: &VesselParams, limits: &[(f64, f64)]) -> Self {
        Self::of_layout(&p.thrusters, limits)
    }

    /// The capability of the thrusters `layout` held to `limits` (`(lowest, highest)` thrust
    /// per thruster, N).
    pub fn of_layout(layout: &crate::thrusters::ThrusterLayout, limits: &[(f64, f64)]) -> Self {
        let mut xp = 0.0;
        let mut xm = 0.0;
        let (mut np, mut nm) = (0.0, 0.0);
        let (mut yp, mut ym) = (0.0, 0.0);
        for (t, &(lo, hi)) in layout.thrusters.iter().zip(limits) {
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
    /// The floor as a fraction of `D0` (at most `band_fraction`): a boat already inside the
    /// band may manoeuvre (turn, back out, drift while it turns) as long as its predicted stop
    /// keeps the floor; below the floor it may not come any closer.
    #[serde(default = "default_floor")]
    pub floor_fraction: f64,
    /// Speed over ground below which the boat counts as stopped, m/s.
    pub stop_speed: f64,
    /// Longest prediction, s.
    pub horizon: f64,
    /// Prediction step, s.
    pub step: f64,
}

impl Default for SafetyConfig {
    /// On, band `0.99 D0` (floor `0.94 D0`), stopped below 0.03 m/s, predictions up to 30 s in
    /// 0.1 s steps.
    fn default() -> Self {
        Self {
            enabled: true,
            band_fraction: 0.99,
            floor_fraction: 0.94,
            stop_speed: 0.03,
            horizon: 30.0,
            step: 0.1,
        }
    }
}

fn default_floor() -> f64 {
    SafetyConfig::default().floor_fraction
}

impl SafetyConfig {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.floor_fraction >= 0.0 && self.floor_fraction <= self.band_fraction) {
            return Err(Error::OutOfRange {
                what: "safety.floor_fraction".into(),
                value: self.floor_fraction,
                expected: format!("in [0, band_fraction = {}]", self.band_fraction),
            });
        }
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

/// Gains of the hold law ([`brake_force`]): the time `T` (s, about one slot `ΔT`) within
/// which the speeds over ground are brought to 0, and the heading loop (`ω` rad/s, `ζ`) that
/// turns the boat in line with the current.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HoldGains {
    /// Time constant `T` of the speed hold, s.
    pub time: f64,
    /// Heading loop natural frequency `ω`, rad/s.
    pub omega: f64,
    /// Heading loop damping ratio `ζ`.
    pub zeta: f64,
}

/// Surge speed over ground below which the hold law turns the boat in line with the current
/// instead of only damping its yaw rate, m/s (a boat drifting sideways with the current turns
/// all the same).
pub const WEATHERVANE_SPEED: f64 = 0.3;

/// The braking law: the boat held **over ground** (station keeping), not only stopped in the
/// water. From eq 11 with the current (the model's `ν̇ = ν̇_r + ν̇_c`, [`crate::vessel`]), the
/// forces that bring the speeds over ground `u`, `v` to 0 with time constant `T`:
/// `X = m11 (-u/T - r v_c) - m22 v_r r + d11 u_r`,
/// `Y = m22 (-v/T + r u_c) + m11 u_r r + d22 v_r`, each within the vessel's largest force (a
/// boat without a sway thruster gets no `Y`). A boat that cannot push sideways cannot hold
/// against a current across it, so once its surge over ground is below [`WEATHERVANE_SPEED`] it
/// turns bow or stern (the nearer) into the current, `ψ_c = atan2(-V_E, -V_N)` (mod π), with the
/// heading loop `N = d33 r + (m22 - m11) u_r v_r + m33 (ω² e_ψ - 2ζω r)`; otherwise, given the
/// planned path's `course` (and faster than [`STEER_SPEED`]), the same loop holds the heading
/// on it (a slow boat's stop is long, and should follow the path, not its tangent); otherwise
/// (and in still water) the yaw rate is damped, `N = d33 r + (m22 - m11) u_r v_r - m33 r / T`; within
/// the largest moment.
pub fn brake_force(
    p: &VesselParams,
    cap: &Capability,
    s: &VesselState,
    current: [f64; 2],
    g: &HoldGains,
    course: Option<f64>,
) -> [f64; 3] {
    let [u, v, r] = s.nu;
    let ([uc, vc], [ur, vr]) = through_water(s, current);
    let t = g.time;
    let x = (p.m11 * (-u / t - r * vc) - p.m22 * vr * r + p.d11 * ur)
        .clamp(-cap.max_reverse, cap.max_surge);
    let y = (p.m22 * (-v / t + r * uc) + p.m11 * ur * r + p.d22 * vr)
        .clamp(-cap.max_sway, cap.max_sway);
    let munk = p.d33 * r + (p.m22 - p.m11) * ur * vr;
    let n = if current[0].hypot(current[1]) > 1e-3 && u.abs() < WEATHERVANE_SPEED {
        let psi_c = (-current[1]).atan2(-current[0]);
        let mut e = crate::vessel::wrap_angle(psi_c - s.eta[2]);
        if e.abs() > std::f64::consts::FRAC_PI_2 {
            e = crate::vessel::wrap_angle(e + std::f64::consts::PI);
        }
        munk + p.m33 * (g.omega * g.omega * e - 2.0 * g.zeta * g.omega * r)
    } else if let Some(chi) = course.filter(|_| ground_speed(s) > STEER_SPEED) {
        // Braking along the planned path: the heading kept on its course (never more than a
        // quarter turn away), so that the stop follows the path rather than its tangent.
        let e = crate::vessel::wrap_angle(chi - s.eta[2])
            .clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        munk + p.m33 * (g.omega * g.omega * e - 2.0 * g.zeta * g.omega * r)
    } else {
        munk - p.m33 * r / t
    };
    [x, y, n.clamp(-cap.max_yaw, cap.max_yaw)]
}

/// The current `[V_N, V_E]` (m/s) in the body frame of a boat in state `s`, `[u_c, v_c]`, and the
/// boat's velocity through the water `[u_r, v_r] = [u − u_c, v − v_c]` (m/s, eq 11).
fn through_water(s: &VesselState, current: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let (sn, cs) = s.eta[2].sin_cos();
    let uc = cs * current[0] + sn * current[1];
    let vc = -sn * current[0] + cs * current[1];
    ([uc, vc], [s.nu[0] - uc, s.nu[1] - vc])
}

/// Ground speed above which the hold law steers along a given course, m/s.
pub const STEER_SPEED: f64 = 0.05;

/// Smallest `|e_x · n|` (the cosine between the hull's axis and the way out `n`) that
/// [`drive_out_heading`] turns to: a hull nearer to parallel with the wall is turned first, no
/// further than to this (60°, ahead or astern), so that the boat does not run along the wall
/// faster than it leaves it.
pub const DRIVE_OUT_COS: f64 = 0.5;

/// The heading [`drive_out`] holds: `heading` (rad, the one the boat has) turned no further
/// than to within `acos(`[`DRIVE_OUT_COS`]`)` of the way out `n` (rad, `outward`) or of `-n`,
/// whichever is nearer (ahead or astern).
pub fn drive_out_heading(heading: f64, outward: f64) -> f64 {
    use std::f64::consts::PI;
    let reach = DRIVE_OUT_COS.acos();
    let e = crate::vessel::wrap_angle(heading - outward);
    crate::vessel::wrap_angle(if e.abs() <= 0.5 * PI {
        outward + e.clamp(-reach, reach)
    } else {
        outward + PI + crate::vessel::wrap_angle(e - PI).clamp(-reach, reach)
    })
}

/// Escape from below `D0` in a current, for a boat that cannot push sideways against it: the
/// boat moves through the water only along its axis `e_x(ψ*)` (its sway through the water
/// dies out, `m22/d22`), so its velocity over ground is `V_c + u_r e_x` and it gains clearance
/// at `w = V_c·n + u_r (e_x·n)` (`n` the unit way out, the clearance's gradient). Turning on
/// the spot towards the way out (the still-water escape) lets the current set the boat in
/// sideways while it turns; here the heading `ψ*` is held by the heading loop (the one the
/// boat had when it stopped, turned no further than [`drive_out_heading`]; chosen once, so that
/// ahead and astern do not alternate as `n` turns along a wall), and the surge through the
/// water is set to `u_r* = (U_e - V_c·n) / (e_x·n)` (ahead or astern, whichever gains
/// clearance with the current's set), within `±max_speed` (m/s), so that the boat leaves at
/// `U_e` (m/s).
///
/// Returns the generalized force (eq 11 with the current, as [`brake_force`]):
/// `X = m11 (u_r* - u_r)/T - m22 v_r r + d11 u_r`, `Y = -m22 v_r/T + m11 u_r r + d22 v_r`
/// (only with a side thruster), `N = d33 r + (m22 - m11) u_r v_r + m33 (ω² (ψ* - ψ) - 2ζω r)`,
/// each within the largest force, with the velocity over ground it aims at
/// `[V_N, V_E]` (m/s); `None` where the hull is within 0.1 of parallel to the wall
/// (`|e_x·n| < 0.1`) or `u_r*` within the limit would leave at less than `U_e / 4` (a
/// current setting in faster than the boat can drive out).
#[allow(clippy::too_many_arguments)]
pub fn drive_out(
    p: &VesselParams,
    cap: &Capability,
    s: &VesselState,
    current: [f64; 2],
    g: &HoldGains,
    outward: [f64; 2],
    speed: f64,
    heading: f64,
    max_speed: f64,
) -> Option<([f64; 3], [f64; 2])> {
    let (s0, c0) = heading.sin_cos();
    let k = c0 * outward[0] + s0 * outward[1];
    if k.abs() < 0.1 {
        return None;
    }
    let set = current[0] * outward[0] + current[1] * outward[1];
    let ur_d = ((speed - set) / k).clamp(-max_speed, max_speed);
    if set + ur_d * k < 0.25 * speed {
        return None;
    }
    let r = s.nu[2];
    let (_, [ur, vr]) = through_water(s, current);
    let t = g.time;
    let x = (p.m11 * (ur_d - ur) / t - p.m22 * vr * r + p.d11 * ur)
        .clamp(-cap.max_reverse, cap.max_surge);
    let y = (-p.m22 * vr / t + p.m11 * ur * r + p.d22 * vr).clamp(-cap.max_sway, cap.max_sway);
    let e = crate::vessel::wrap_angle(heading - s.eta[2]);
    let n = p.d33 * r
        + (p.m22 - p.m11) * ur * vr
        + p.m33 * (g.omega * g.omega * e - 2.0 * g.zeta * g.omega * r);
    Some((
        [x, y, n.clamp(-cap.max_yaw, cap.max_yaw)],
        [current[0] + ur_d * c0, current[1] + ur_d * s0],
    ))
}

/// Largest thruster count [`Attainable`] handles exactly.
const ATTAINABLE_MAX: usize = 6;

fn unit_weight() -> f64 {
    1.0
}

/// The generalized force the allocation (eq 14, regularized) gives for a demand `T_d` within
/// the thrusters' fitted ranges: `B τ*` with `τ* = argmin ‖Bτ - T_d‖² + ε‖τ‖²` over the box,
/// solved exactly by its active set (each thruster free, at its lower or its upper limit; the
/// last set found is tried first, then all `3^n`). The safety layer predicts with it, so that
/// a demand the thrusters cannot meet together (CyberShip II's bow thruster asked for sway and
/// yaw at once) is predicted as what the boat will really get. The sway row is weighted as in
/// the allocator, `W_Y` ([`crate::allocation::sway_weight`], from the thrusters' own limits).
/// Without thrusters (or with more than six) the demand is returned unchanged.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Attainable {
    /// Columns of `B`.
    columns: Vec<[f64; 3]>,
    /// The allocation's sway weight `W_Y`, m².
    #[serde(default = "unit_weight")]
    sway_weight: f64,
    /// `H = BᵀWB + εI`, `W = diag(1, W_Y, 1)`, row-major n × n.
    h: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The active set last found (base-3 code: 0 free, 1 lower, 2 upper).
    last: std::cell::Cell<u32>,
}

// (Index loops: the active-set algebra reads as the formulas do.)
#[allow(clippy::needless_range_loop)]
impl Attainable {
    /// For `p`'s thrusters held to `limits` (`(lowest, highest)` N per thruster) with the
    /// allocation's regularization `epsilon`.
    pub fn new(p: &VesselParams, limits: &[(f64, f64)], epsilon: f64) -> Self {
        let columns: Vec<[f64; 3]> = p.thrusters.thrusters.iter().map(|t| t.column()).collect();
        let n = columns.len();
        if n == 0 || n > ATTAINABLE_MAX || limits.len() != n {
            return Self::default();
        }
        let sway_weight = crate::allocation::sway_weight(&p.thrusters);
        let w = [1.0, sway_weight, 1.0];
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] = (0..3)
                    .map(|k| w[k] * columns[i][k] * columns[j][k])
                    .sum::<f64>()
                    + if i == j { epsilon } else { 0.0 };
            }
        }
        Self {
            columns,
            sway_weight,
            h,
            lower: limits.iter().map(|l| l.0).collect(),
            upper: limits.iter().map(|l| l.1).collect(),
            last: std::cell::Cell::new(0),
        }
    }

    /// `B τ*` for the demand `td` (N, N, N·m).
    pub fn force(&self, td: [f64; 3]) -> [f64; 3] {
        let n = self.columns.len();
        if n == 0 {
            return td;
        }
        let mut c = [0.0; ATTAINABLE_MAX];
        for (i, col) in self.columns.iter().enumerate() {
            c[i] = col[0] * td[0] + self.sway_weight * col[1] * td[1] + col[2] * td[2];
        }
        let t = self
            .candidate(self.last.get(), &c)
            .or_else(|| {
                (0..3u32.pow(n as u32)).find_map(|code| {
                    let t = self.candidate(code, &c)?;
                    self.last.set(code);
                    Some(t)
                })
            })
            .unwrap_or_else(|| {
                // (Rounding alone cannot leave every set failing; clip zero thrust.)
                let mut t = [0.0; ATTAINABLE_MAX];
                for i in 0..n {
                    t[i] = 0f64.clamp(self.lower[i], self.upper[i]);
                }
                t
            });
        let mut f = [0.0; 3];
        for (i, col) in self.columns.iter().enumerate() {
            for k in 0..3 {
                f[k] += col[k] * t[i];
            }
        }
        f
    }

    /// The thrusts of active set `code` if they satisfy the KKT conditions of the box QP.
    fn candidate(&self, code: u32, c: &[f64; ATTAINABLE_MAX]) -> Option<[f64; ATTAINABLE_MAX]> {
        let n = self.columns.len();
        let h = |i: usize, j: usize| self.h[i * n + j];
        let mut t = [0.0; ATTAINABLE_MAX];
        let mut free = [0usize; ATTAINABLE_MAX];
        let mut k = 0;
        let mut rest = code;
        for i in 0..n {
            match rest % 3 {
                0 => {
                    free[k] = i;
                    k += 1;
                }
                1 => t[i] = self.lower[i],
                _ => t[i] = self.upper[i],
            }
            rest /= 3;
        }
        if k > 0 {
            // H_FF t_F = c_F - H_FB t_B, Gaussian elimination with partial pivoting.
            let mut a = [[0.0; ATTAINABLE_MAX + 1]; ATTAINABLE_MAX];
            for r in 0..k {
                for q in 0..k {
                    a[r][q] = h(free[r], free[q]);
                }
                a[r][k] = c[free[r]] - (0..n).map(|j| h(free[r], j) * t[j]).sum::<f64>();
            }
            for col in 0..k {
                let piv = (col..k).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
                if a[piv][col].abs() < 1e-14 {
                    return None;
                }
                a.swap(col, piv);
                for r in col + 1..k {
                    let m = a[r][col] / a[col][col];
                    for q in col..=k {
                        a[r][q] -= m * a[col][q];
                    }
                }
            }
            for r in (0..k).rev() {
                let mut x = a[r][k];
                for q in r + 1..k {
                    x -= a[r][q] * t[free[q]];
                }
                t[free[r]] = x / a[r][r];
            }
        }
        // KKT: free within the box; the gradient g = Hτ - c pushes a bound thruster outwards.
        let tol = 1e-9;
        let mut rest = code;
        for i in 0..n {
            let g = (0..n).map(|j| h(i, j) * t[j]).sum::<f64>() - c[i];
            let scale = tol * (1.0 + self.upper[i].abs() + self.lower[i].abs());
            let ok = match rest % 3 {
                0 => t[i] >= self.lower[i] - scale && t[i] <= self.upper[i] + scale,
                1 => g >= -scale,
                _ => g <= scale,
            };
            if !ok {
                return None;
            }
            rest /= 3;
        }
        Some(t)
    }
}

/// Speed over ground of `s`, m/s.
pub fn ground_speed(s: &VesselState) -> f64 {
    s.nu[0].hypot(s.nu[1])
}

/// Heading error (mod π) from the current's line within which a boat held by
/// [`brake_force`] counts as turned in line with it, rad.
pub const IN_LINE: f64 = 0.05;

/// Whether a boat in state `s` has stopped over ground: the speed over ground below
/// `stop_speed`, the yaw rate below 0.05 rad/s and, in a current, the boat in line with it
/// (within [`IN_LINE`]; until then the current across it keeps setting it sideways) or slower
/// than `stop_speed / 3` (a boat that holds its sway with a side thruster).
pub fn is_stopped(cfg: &SafetyConfig, s: &VesselState, current: [f64; 2]) -> bool {
    is_held(cfg, ground_speed(s), s.nu[2], s.eta[2], current)
}

/// [`is_stopped`] for a boat at heading `heading` (rad) moving at `speed` over ground (m/s)
/// and turning at `yaw_rate` (rad/s): e.g. their averages over the last slot, for a boat whose
/// fitted thrust levels leave it rocking about a point.
pub fn is_held(
    cfg: &SafetyConfig,
    speed: f64,
    yaw_rate: f64,
    heading: f64,
    current: [f64; 2],
) -> bool {
    if !(speed < cfg.stop_speed && yaw_rate.abs() < 0.05) {
        return false;
    }
    if current[0].hypot(current[1]) <= 1e-3 || speed < cfg.stop_speed / 3.0 {
        return true;
    }
    let psi_c = (-current[1]).atan2(-current[0]);
    let e = crate::vessel::wrap_angle(psi_c - heading);
    e.abs().min(std::f64::consts::PI - e.abs()) < IN_LINE
}

/// What the safety layer brakes with: the thrusters' capability, the hold law's gains and the
/// force the allocation can give.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StopLaw {
    /// Capability on the fitted ranges.
    pub cap: Capability,
    /// Gains of [`brake_force`].
    pub hold: HoldGains,
    /// The allocation's attainable force.
    pub attainable: Attainable,
}

/// Predicts the motion of `s` for one slot under `tau` (body frame generalized force, N, N,
/// N·m) and then under [`brake_force`] (as the allocation gives it, [`Attainable`]; steered
/// along `steer(d)`, the planned path's course `d` m further along, when given) until stopped
/// over ground, calling `visit` with every predicted
/// position (NED, m); stops early when `visit` returns `false`. Returns whether it ran to the
/// end.
#[allow(clippy::too_many_arguments)]
pub fn predict_stop(
    p: &VesselParams,
    law: &StopLaw,
    cfg: &SafetyConfig,
    s: &VesselState,
    tau: [f64; 3],
    current: [f64; 2],
    slot: f64,
    steer: Option<&dyn Fn(f64) -> f64>,
    mut visit: impl FnMut([f64; 2]) -> bool,
) -> bool {
    let cap = &law.cap;
    let mut travelled = 0.0;
    let mut st = *s;
    let n1 = (slot / cfg.step).ceil().max(1.0);
    let h1 = slot / n1;
    for _ in 0..n1 as usize {
        let before = [st.eta[0], st.eta[1]];
        st = rk4_step(p, &st, tau, current, h1);
        travelled += (st.eta[0] - before[0]).hypot(st.eta[1] - before[1]);
        if !visit([st.eta[0], st.eta[1]]) {
            return false;
        }
    }
    let mut t = 0.0;
    let hold = HoldGains {
        time: law.hold.time.max(cfg.step),
        ..law.hold
    };
    while t < cfg.horizon {
        if is_stopped(cfg, &st, current) {
            break;
        }
        let course = steer.map(|f| f(travelled));
        let b = law
            .attainable
            .force(brake_force(p, cap, &st, current, &hold, course));
        let before = [st.eta[0], st.eta[1]];
        st = rk4_step(p, &st, b, current, cfg.step);
        travelled += (st.eta[0] - before[0]).hypot(st.eta[1] - before[1]);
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
    fn attainable_force_is_the_allocations() {
        // The exact active-set answer equals the QP allocator's (eq 14, clarabel + polish).
        for p in [VesselParams::otter(), VesselParams::cybership2()] {
            let limits = thrust_limits(&p);
            let att = Attainable::new(&p, &limits, crate::allocation::DEFAULT_EPSILON);
            let mut qp =
                crate::allocation::Allocator::new(&p.thrusters, crate::allocation::DEFAULT_EPSILON)
                    .unwrap();
            let cap = Capability::of(&p);
            let scale = [cap.max_surge, cap.max_sway.max(1e-3), cap.max_yaw];
            for i in 0..7 {
                for j in 0..7 {
                    for k in 0..7 {
                        let f = |m: usize, a: usize| scale[m] * (a as f64 - 3.0) / 1.5;
                        let td = [f(0, i), f(1, j), f(2, k)];
                        let want = qp.allocate(td).achieved;
                        let got = att.force(td);
                        for m in 0..3 {
                            assert!(
                                (got[m] - want[m]).abs() < 1e-6 * (1.0 + scale[m]),
                                "{} {td:?}: {got:?} vs {want:?}",
                                p.name
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_hold_law_keeps_a_boat_over_ground_in_a_current() {
        // At rest, heading north, in 0.3 m/s of current setting it west (across the hull): the
        // hold law turns the boat in line with the current and holds it over ground; braking
        // in the water alone would let it drift 6 m in 20 s.
        for p in [VesselParams::otter(), VesselParams::cybership2()] {
            let cap = Capability::of(&p);
            let limits = thrust_limits(&p);
            let att = Attainable::new(&p, &limits, crate::allocation::DEFAULT_EPSILON);
            let g = HoldGains {
                time: 0.2,
                omega: crate::guidance::heading_omega(
                    &p,
                    &crate::guidance::GuidanceGains::default(),
                ),
                zeta: 0.9,
            };
            let current = [0.0, -0.3];
            let mut s = VesselState::default();
            let mut far: f64 = 0.0;
            let cfg = SafetyConfig::default();
            for _ in 0..1000 {
                let tau = att.force(brake_force(&p, &cap, &s, current, &g, None));
                s = rk4_step(&p, &s, tau, current, 0.02);
                far = far.max(s.eta[0].hypot(s.eta[1]));
            }
            assert!(is_stopped(&cfg, &s, current), "{}: {s:?}", p.name);
            assert!(far < 1.5, "{}: drifted {far} m", p.name);
        }
    }

    #[test]
    fn driving_out_gains_clearance_in_a_current() {
        // The Otter held at rest over ground on 8 headings, a 0.3 m/s current from 8 directions and
        // the way out `n` in 8 directions: driven out (`U_e` 0.3 m/s) it gains ground along `n`
        // within 5 s in every case (measured: at least 0.57 m); a hull already within 60° of `n`
        // or `-n` (no turn first) loses none on the way, one nearer to parallel up to 5.5 cm
        // while it turns (what the simulation's escape prediction guards).
        let p = VesselParams::otter();
        let cap = Capability::of(&p);
        let att = Attainable::new(&p, &thrust_limits(&p), crate::allocation::DEFAULT_EPSILON);
        let g = HoldGains {
            time: 0.2,
            omega: crate::guidance::heading_omega(&p, &crate::guidance::GuidanceGains::default()),
            zeta: 0.9,
        };
        let angle = |k: usize| k as f64 * std::f64::consts::FRAC_PI_4;
        let (mut applied, mut worst_gain) = (0, f64::INFINITY);
        let (mut loss_straight, mut loss_turned) = (0.0f64, 0.0f64);
        for h in 0..8 {
            for c in 0..8 {
                for o in 0..8 {
                    let current = [0.3 * angle(c).cos(), 0.3 * angle(c).sin()];
                    let n = [angle(o).cos(), angle(o).sin()];
                    let psi = drive_out_heading(angle(h), angle(o));
                    let mut s = VesselState {
                        eta: [0.0, 0.0, angle(h)],
                        nu: [0.0; 3],
                    };
                    if drive_out(&p, &cap, &s, current, &g, n, 0.3, psi, 1.0).is_none() {
                        continue;
                    }
                    applied += 1;
                    let mut loss: f64 = 0.0;
                    for _ in 0..25 {
                        let Some((td, _)) = drive_out(&p, &cap, &s, current, &g, n, 0.3, psi, 1.0)
                        else {
                            break;
                        };
                        let f = att.force(td);
                        for _ in 0..10 {
                            s = rk4_step(&p, &s, f, current, 0.02);
                            loss = loss.max(-(s.eta[0] * n[0] + s.eta[1] * n[1]));
                        }
                    }
                    worst_gain = worst_gain.min(s.eta[0] * n[0] + s.eta[1] * n[1]);
                    if crate::vessel::wrap_angle(psi - angle(h)).abs() < 1e-9 {
                        loss_straight = loss_straight.max(loss);
                    } else {
                        loss_turned = loss_turned.max(loss);
                    }
                }
            }
        }
        eprintln!(
            "drive out: {applied} of 512 cases, worst gain {worst_gain:.3} m in 5 s, worst loss on \
             the way {loss_straight:.3} m (no turn) / {loss_turned:.3} m (turned first)"
        );
        assert_eq!(applied, 512);
        assert!(worst_gain > 0.5, "{worst_gain}");
        assert!(loss_straight < 0.005, "{loss_straight}");
        assert!(loss_turned < 0.1, "{loss_turned}");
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
        let law = StopLaw {
            cap,
            hold: HoldGains {
                time: 0.2,
                omega: 2.5,
                zeta: 0.9,
            },
            attainable: Attainable::new(
                &p,
                &[(-66.7, 119.7), (-66.7, 119.7), (-66.7, 119.7)],
                1e-4,
            ),
        };
        let done = predict_stop(
            &p,
            &law,
            &SafetyConfig::default(),
            &s,
            [p.d11, 0.0, 0.0],
            [0.0; 2],
            0.2,
            None,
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
