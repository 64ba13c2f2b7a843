//! Constant-thrust fitting (eqs 15-40, 54, 57) and the online quantiser of the closed loop.
//!
//! A thruster can only hold the levels `L·F̂/N` (eq 16), `L` an integer, and may switch at most
//! every `ΔT` (the "shortest switching time interval"). Time is cut into slots of `ΔT` from `t0`
//! (eq 15: `T = MΔT`); the quantum of impulse is `Q = F̂ΔT/N`.
//!
//! **Offline fit** ([`fit_thrust`]) of a continuous profile `F*(t)`, given as its impulse per
//! slot `I_j = ∫_slot F* dt`:
//! - *thrust arcs* are the maximal runs of slots in which `F*` keeps one sign (slots where it
//!   is zero join the arc they are in; eq 15's `T_i = M_i ΔT`);
//! - each slot gets the level of eq 17, `L_j = sgn(I_j)·[N |I_j| / (F̂ΔT)]` (`[·]` the integer
//!   part). The paper writes `∫|F*|`; the signed slot impulse is the same whenever `F*` keeps its
//!   sign within the slot, and does not over-count when it does not;
//! - the arc's impulse error is `ΔI = Σ_j I_j - Σ_j L_j Q` (eqs 18, 23, 32);
//! - while `|ΔI| > γ` (eqs 21, 30, 39) a compensation quantum `±Q` (eqs 22, 31, 40) is added to
//!   the slot the `F*` curve favours most, the one with the largest remainder `I_j - L_j Q`
//!   (largest-remainder rounding), as long as a quantum still reduces `|ΔI|`. With
//!   `γ ≥ Q/2` and `F*` within the thruster's range this always ends with `|ΔI| ≤ γ`; otherwise
//!   the best reachable `|ΔI|` is returned and [`ArcFit::within_gamma`] says so.
//!   The paper's cases 1-3 (one slot, all slots, some slots working) are three sizes of this one
//!   arc problem (§4.7: the zero-thrust slots are the ones whose level stays 0).
//! - The switching law (eq 54) lists `(t_j, F_j)` wherever the level changes; [`paper_form`]
//!   prints it as eq 57, `S = {[x0, y0, z0]; [xT, yT, zT]; (3ΔT, 23.9 N); ...}` (the paper's
//!   `2N` reads as a force of 2 newtons).
//!
//! **Online quantiser** ([`OnlineQuantizer`]), error diffusion for the closed loop: at each slot
//! boundary with the slot's demand `F̄_k`, `q_k` = the nearest level to `F̄_k + e_{k-1}/ΔT`,
//! `e_k = e_{k-1} + (F̄_k - q_k)ΔT`. While `F̄` stays within the level range the running
//! impulse error obeys `|e_k| ≤ ½·(F̂/N)·ΔT`.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error};
use crate::thrusters::{Thruster, ThrusterLayout};

/// Settings of the fitting, shared by the offline fit and the online quantiser.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittingParams {
    /// `N`: levels per direction at full scale, `L·F̂/N` (eq 16), ≥ 1.
    pub levels: u32,
    /// `ΔT`: shortest switching interval (slot length), s.
    pub slot: f64,
    /// `γ`: impulse compensation threshold (eqs 19-21), N·s. `None`: `F̂ΔT/(2N)` per thruster,
    /// the smallest threshold that can always be met.
    pub gamma: Option<f64>,
    /// `F̂` per thruster, N. `None`: each thruster's `max_forward` (from the vessel file).
    pub full_scale: Option<Vec<f64>>,
}

impl Default for FittingParams {
    /// `N = 10`, `ΔT = 0.2 s`, `γ = F̂ΔT/(2N)`, `F̂` = each thruster's forward limit.
    fn default() -> Self {
        Self {
            levels: 10,
            slot: 0.2,
            gamma: None,
            full_scale: None,
        }
    }
}

impl FittingParams {
    /// Checks the numbers against a layout of `n` thrusters.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        if self.levels == 0 || self.levels > 1_000_000 {
            return Err(Error::OutOfRange {
                what: "fitting.levels N".into(),
                value: f64::from(self.levels),
                expected: "an integer in 1..=1000000".into(),
            });
        }
        check_positive(|| "fitting.slot ΔT (s)".into(), self.slot)?;
        if let Some(g) = self.gamma {
            check_positive(|| "fitting.gamma γ (N·s)".into(), g)?;
        }
        if let Some(f) = &self.full_scale {
            if f.len() != n {
                return Err(Error::Invalid {
                    what: "fitting.full_scale".into(),
                    message: format!("{} values for {n} thrusters", f.len()),
                });
            }
            for (i, &v) in f.iter().enumerate() {
                check_positive(|| format!("fitting.full_scale[{i}] F̂ (N)"), v)?;
            }
        }
        Ok(())
    }

    /// The level grids of a layout's thrusters.
    pub fn grids(&self, layout: &ThrusterLayout) -> Result<Vec<LevelGrid>, Error> {
        self.validate(layout.len())?;
        layout
            .thrusters
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let f = self.full_scale.as_ref().map_or(t.max_forward, |f| f[i]);
                LevelGrid::for_thruster(t, f, self.levels)
            })
            .collect()
    }

    /// `γ` for a grid: the given threshold, or `F̂ΔT/(2N)`.
    pub fn gamma_for(&self, grid: &LevelGrid) -> f64 {
        self.gamma.unwrap_or(0.5 * grid.quantum() * self.slot)
    }
}

/// The levels one thruster can hold: `L·F̂/N` for `L` in `min_level..=max_level` (eq 16, with
/// the reverse side cut at the thruster's reverse limit).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelGrid {
    /// Full scale `F̂`, N.
    pub full_scale: f64,
    /// `N`.
    pub levels: u32,
    /// Lowest level (≤ 0): `-⌊N·max_reverse/F̂⌋`.
    pub min_level: i32,
    /// Highest level (≥ 1): `min(N, ⌊N·max_forward/F̂⌋)`.
    pub max_level: i32,
}

impl LevelGrid {
    /// The grid of `thruster` at full scale `full_scale` (N) with `levels` = `N`.
    pub fn for_thruster(thruster: &Thruster, full_scale: f64, levels: u32) -> Result<Self, Error> {
        check_positive(
            || format!("full scale F̂ of thruster {}", thruster.label),
            full_scale,
        )?;
        let q = full_scale / f64::from(levels);
        // A hair of slack so that exact multiples are not lost to rounding.
        let max = ((thruster.max_forward / q) * (1.0 + 1e-12))
            .floor()
            .min(f64::from(levels));
        let min = ((thruster.max_reverse / q) * (1.0 + 1e-12)).floor();
        if max < 1.0 {
            return Err(Error::Invalid {
                what: format!("fitting of thruster {}", thruster.label),
                message: format!(
                    "full scale {full_scale} N with N = {levels} gives no forward level within the limit {} N",
                    thruster.max_forward
                ),
            });
        }
        Ok(Self {
            full_scale,
            levels,
            min_level: -(min.min(1e9) as i32),
            max_level: max as i32,
        })
    }

    /// Force step `F̂/N`, N.
    pub fn quantum(&self) -> f64 {
        self.full_scale / f64::from(self.levels)
    }

    /// The force of level `level`, N.
    pub fn force(&self, level: i32) -> f64 {
        f64::from(level) * self.quantum()
    }

    /// Lowest and highest force of the grid, N.
    pub fn range(&self) -> (f64, f64) {
        (self.force(self.min_level), self.force(self.max_level))
    }

    /// The level nearest to `force` (N), ties towards zero, clamped to the grid.
    pub fn nearest_level(&self, force: f64) -> i32 {
        if !force.is_finite() {
            return 0;
        }
        let x = force / self.quantum();
        // Round half towards zero (with a hair of slack for rounding): |x| = 0.5 → 0, so a
        // positive demand never gets a negative level.
        let m = (x.abs() - 0.5 - 1e-9).ceil().max(0.0);
        let l = (x.signum() * m).clamp(f64::from(self.min_level), f64::from(self.max_level));
        l as i32
    }
}

/// One thrust arc of an offline fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArcFit {
    /// First slot of the arc.
    pub start_slot: usize,
    /// One past the last slot.
    pub end_slot: usize,
    /// Sign of `F*` on the arc: +1, -1, or 0 (an arc with no thrust at all).
    pub sign: i8,
    /// `∫F* dt` over the arc, N·s.
    pub ideal_impulse: f64,
    /// `Σ F_j ΔT` of the fitted levels, N·s.
    pub fitted_impulse: f64,
    /// Impulse error before compensation (eq 23/32), N·s.
    pub initial_error: f64,
    /// Impulse error after compensation, `ΔI = ideal - fitted`, N·s.
    pub impulse_error: f64,
    /// Compensation quanta added (eqs 22, 31, 40).
    pub compensations: u32,
    /// `|ΔI| ≤ γ`.
    pub within_gamma: bool,
}

/// A level change of a switching law: from `time` on, the thruster holds `force`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Switch {
    /// Slot index `j` (the switch happens at `t0 + jΔT`).
    pub slot: usize,
    /// Time of the switch, s.
    pub time: f64,
    /// The new level `L`.
    pub level: i32,
    /// The new force `L·F̂/N`, N.
    pub force: f64,
}

/// The offline fit of one thruster's profile (eqs 15-40).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThrustFit {
    /// The grid.
    pub grid: LevelGrid,
    /// `ΔT`, s.
    pub slot: f64,
    /// Time of slot 0, s.
    pub t0: f64,
    /// `γ`, N·s.
    pub gamma: f64,
    /// Ideal impulse per slot `∫_slot F* dt`, N·s.
    pub slot_impulse: Vec<f64>,
    /// Fitted level per slot.
    pub levels: Vec<i32>,
    /// The thrust arcs.
    pub arcs: Vec<ArcFit>,
}

impl ThrustFit {
    /// Fitted force of slot `j`, N.
    pub fn force(&self, j: usize) -> f64 {
        self.grid.force(self.levels[j])
    }

    /// The switching law (eq 54): every slot where the level differs from the one before
    /// (the level before slot 0 is 0).
    pub fn switches(&self) -> Vec<Switch> {
        switches_of(&self.levels, &self.grid, self.t0, self.slot)
    }

    /// Largest `|ΔI|` over the arcs, N·s.
    pub fn max_impulse_error(&self) -> f64 {
        self.arcs
            .iter()
            .map(|a| a.impulse_error.abs())
            .fold(0.0, f64::max)
    }

    /// Whether every arc met `γ`.
    pub fn within_gamma(&self) -> bool {
        self.arcs.iter().all(|a| a.within_gamma)
    }

    /// `∫|F| dt` of the fitted law, N·s.
    pub fn energy(&self) -> f64 {
        self.levels
            .iter()
            .map(|&l| self.grid.force(l).abs() * self.slot)
            .sum()
    }

    /// Total impulse error `∫F* dt - ∫F dt` over the whole profile, N·s.
    pub fn final_impulse_error(&self) -> f64 {
        self.arcs.iter().map(|a| a.impulse_error).sum()
    }

    /// RMS of the per-slot mean force error `I_j/ΔT - F_j`, N.
    pub fn rms_force_error(&self) -> f64 {
        if self.levels.is_empty() {
            return 0.0;
        }
        let s: f64 = self
            .slot_impulse
            .iter()
            .zip(&self.levels)
            .map(|(i, &l)| (i / self.slot - self.grid.force(l)).powi(2))
            .sum();
        (s / self.levels.len() as f64).sqrt()
    }
}

/// The level changes of a per-slot level sequence (level 0 before the first slot).
pub fn switches_of(levels: &[i32], grid: &LevelGrid, t0: f64, slot: f64) -> Vec<Switch> {
    let mut out = Vec::new();
    let mut prev = 0;
    for (j, &l) in levels.iter().enumerate() {
        if l != prev {
            out.push(Switch {
                slot: j,
                time: t0 + j as f64 * slot,
                level: l,
                force: grid.force(l),
            });
            prev = l;
        }
    }
    out
}

/// Impulse per slot of a profile sampled as a zero-order hold: `samples[i]` (N) holds over
/// `[i·dt, (i+1)·dt)`. Slot `j` covers `[jΔT, (j+1)ΔT)`; the last slot is partial if the profile
/// does not fill it. `dt` and `slot` in s.
pub fn slot_impulses(samples: &[f64], dt: f64, slot: f64) -> Result<Vec<f64>, Error> {
    check_positive(|| "sample step dt (s)".into(), dt)?;
    check_positive(|| "slot ΔT (s)".into(), slot)?;
    let total = samples.len() as f64 * dt;
    let n_slots = (total / slot - 1e-9).ceil().max(0.0) as usize;
    let mut out = vec![0.0; n_slots];
    for (i, &f) in samples.iter().enumerate() {
        let (mut a, b) = (i as f64 * dt, (i + 1) as f64 * dt);
        while a < b - 1e-12 * dt {
            let j = ((a / slot) + 1e-9).floor() as usize;
            let end = ((j + 1) as f64 * slot).min(b);
            if j < n_slots {
                out[j] += f * (end - a);
            }
            a = end;
        }
    }
    Ok(out)
}

/// The thrust arcs of a profile given by its slot impulses: `(first slot, one past the last,
/// sign)`, split where the sign of the slot impulse flips (zero slots join the arc they are in; a
/// profile with no thrust at all is one arc of sign 0).
pub fn thrust_arcs(slot_impulse: &[f64]) -> Vec<(usize, usize, i8)> {
    let sign = |x: f64| -> i8 {
        if x > 0.0 {
            1
        } else if x < 0.0 {
            -1
        } else {
            0
        }
    };
    let mut bounds: Vec<(usize, usize, i8)> = Vec::new();
    let mut start = 0;
    let mut s_cur = 0i8;
    for (j, &i) in slot_impulse.iter().enumerate() {
        let s = sign(i);
        if s != 0 && s_cur != 0 && s != s_cur {
            bounds.push((start, j, s_cur));
            start = j;
        }
        if s != 0 {
            s_cur = s;
        }
    }
    if start < slot_impulse.len() {
        bounds.push((start, slot_impulse.len(), s_cur));
    }
    bounds
}

/// Evaluates a given per-slot level sequence `levels` (e.g. the online quantiser's) against the
/// ideal slot impulses `slot_impulse` (N·s) arc by arc, as a [`ThrustFit`] (no compensation is
/// added: `compensations` is 0 and `initial_error` equals `impulse_error`).
pub fn evaluate_law(
    slot_impulse: &[f64],
    levels: &[i32],
    grid: &LevelGrid,
    slot: f64,
    t0: f64,
    gamma: f64,
) -> Result<ThrustFit, Error> {
    if levels.len() != slot_impulse.len() {
        return Err(Error::Invalid {
            what: "switching law".into(),
            message: format!("{} levels for {} slots", levels.len(), slot_impulse.len()),
        });
    }
    let arcs = thrust_arcs(slot_impulse)
        .into_iter()
        .map(|(a, b, s)| {
            let ideal: f64 = slot_impulse[a..b].iter().sum();
            let fitted: f64 = levels[a..b].iter().map(|&l| grid.force(l) * slot).sum();
            let e = ideal - fitted;
            ArcFit {
                start_slot: a,
                end_slot: b,
                sign: s,
                ideal_impulse: ideal,
                fitted_impulse: fitted,
                initial_error: e,
                impulse_error: e,
                compensations: 0,
                within_gamma: e.abs() <= gamma * (1.0 + 1e-9),
            }
        })
        .collect();
    Ok(ThrustFit {
        grid: *grid,
        slot,
        t0,
        gamma,
        slot_impulse: slot_impulse.to_vec(),
        levels: levels.to_vec(),
        arcs,
    })
}

/// Offline constant-thrust fit (eqs 15-40) of a profile given by its impulse per slot
/// `slot_impulse` (N·s), on `grid`, with slot length `slot` (s), first slot at `t0` (s) and
/// compensation threshold `gamma` (N·s). See the module documentation for the algorithm.
pub fn fit_thrust(
    slot_impulse: &[f64],
    grid: &LevelGrid,
    slot: f64,
    t0: f64,
    gamma: f64,
) -> Result<ThrustFit, Error> {
    check_positive(|| "slot ΔT (s)".into(), slot)?;
    check_positive(|| "γ (N·s)".into(), gamma)?;
    for (j, &i) in slot_impulse.iter().enumerate() {
        crate::error::check_finite(|| format!("impulse of slot {j}"), i)?;
    }
    let q = grid.quantum() * slot;
    let bounds = thrust_arcs(slot_impulse);
    let mut levels = vec![0i32; slot_impulse.len()];
    let mut arcs = Vec::with_capacity(bounds.len());
    for (a, b, s) in bounds {
        let ideal: f64 = slot_impulse[a..b].iter().sum();
        if s == 0 {
            arcs.push(ArcFit {
                start_slot: a,
                end_slot: b,
                sign: 0,
                ideal_impulse: ideal,
                fitted_impulse: 0.0,
                initial_error: ideal,
                impulse_error: ideal,
                compensations: 0,
                within_gamma: ideal.abs() <= gamma,
            });
            continue;
        }
        let sf = f64::from(s);
        // Largest level magnitude on this side.
        let cap = if s > 0 {
            grid.max_level
        } else {
            -grid.min_level
        };
        // Work with magnitudes a_j = s·I_j (≥ 0 except for zero slots).
        let mut rem: Vec<f64> = Vec::with_capacity(b - a);
        for j in a..b {
            let m = (sf * slot_impulse[j]).max(0.0);
            // Eq 17: L = [N ∫|F*| / (F̂ΔT)], clamped to the grid.
            let l = ((m / q) * (1.0 + 1e-12))
                .floor()
                .min(f64::from(cap))
                .max(0.0) as i32;
            levels[j] = s as i32 * l;
            rem.push(m - f64::from(l) * q);
        }
        // ΔI in magnitude terms, ≥ 0 (eqs 23, 32).
        let mut err: f64 = (0..b - a)
            .map(|k| sf * slot_impulse[a + k] - f64::from(levels[a + k].abs()) * q)
            .sum();
        let initial = sf * err;
        let mut comps = 0;
        // Compensation (eqs 21-22, 30-31, 39-40): add quanta where the remainder is largest
        // while |ΔI| > γ and a quantum still helps (ΔI > Q/2).
        while err > gamma && err > 0.5 * q {
            let mut best: Option<usize> = None;
            for k in 0..b - a {
                if levels[a + k].abs() < cap && best.is_none_or(|bk| rem[k] > rem[bk]) {
                    best = Some(k);
                }
            }
            let Some(k) = best else { break };
            levels[a + k] += s as i32;
            rem[k] -= q;
            err -= q;
            comps += 1;
        }
        let fitted: f64 = (a..b).map(|j| grid.force(levels[j]) * slot).sum();
        let d_i = ideal - fitted;
        arcs.push(ArcFit {
            start_slot: a,
            end_slot: b,
            sign: s,
            ideal_impulse: ideal,
            fitted_impulse: fitted,
            initial_error: initial,
            impulse_error: d_i,
            compensations: comps,
            within_gamma: d_i.abs() <= gamma * (1.0 + 1e-9),
        });
    }
    Ok(ThrustFit {
        grid: *grid,
        slot,
        t0,
        gamma,
        slot_impulse: slot_impulse.to_vec(),
        levels,
        arcs,
    })
}

/// The switching law in the paper's printed form (eq 57):
/// `S = {[x0, y0, z0]; [xT, yT, zT]; (3ΔT, 23.94 N); ...}`, the times as multiples of `ΔT`
/// counted from the law's `t0`, the forces in newtons.
pub fn paper_form(start: [f64; 3], goal: [f64; 3], switches: &[Switch]) -> String {
    let p = |v: [f64; 3]| format!("[{}, {}, {}]", fmt_num(v[0]), fmt_num(v[1]), fmt_num(v[2]));
    let mut s = format!("S = {{{}; {}", p(start), p(goal));
    for w in switches {
        s.push_str(&format!("; ({}ΔT, {} N)", w.slot, fmt_num(w.force)));
    }
    s.push('}');
    s
}

fn fmt_num(x: f64) -> String {
    let r = (x * 100.0).round() / 100.0;
    let r = if r == 0.0 { 0.0 } else { r };
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        let t = format!("{r:.2}");
        t.trim_end_matches('0').to_string()
    }
}

/// Error-diffusion quantiser for the closed loop: one level per thruster and slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OnlineQuantizer {
    grids: Vec<LevelGrid>,
    slot: f64,
    /// Running impulse error `e = Σ (F̄_k - q_k) ΔT` per thruster, N·s.
    error: Vec<f64>,
    /// Level held in the current slot, per thruster.
    level: Vec<i32>,
    /// Number of level changes so far, per thruster.
    switches: Vec<u64>,
}

impl OnlineQuantizer {
    /// A quantiser for `grids` with slot length `slot` (s), all levels 0.
    pub fn new(grids: Vec<LevelGrid>, slot: f64) -> Result<Self, Error> {
        check_positive(|| "slot ΔT (s)".into(), slot)?;
        let n = grids.len();
        Ok(Self {
            grids,
            slot,
            error: vec![0.0; n],
            level: vec![0; n],
            switches: vec![0; n],
        })
    }

    /// Chooses the levels of the next slot from the slot's demanded mean thrusts `demand`
    /// (N, one per thruster): `q_k` = the level nearest to `F̄_k + e_{k-1}/ΔT`, then
    /// `e_k = e_{k-1} + (F̄_k - q_k)ΔT`. Returns the levels. Missing or non-finite demands count
    /// as 0.
    pub fn step(&mut self, demand: &[f64]) -> &[i32] {
        for (i, g) in self.grids.iter().enumerate() {
            let d = demand
                .get(i)
                .copied()
                .filter(|v| v.is_finite())
                .unwrap_or(0.0);
            let l = g.nearest_level(d + self.error[i] / self.slot);
            if l != self.level[i] {
                self.switches[i] += 1;
            }
            self.level[i] = l;
            self.error[i] += (d - g.force(l)) * self.slot;
        }
        &self.level
    }

    /// The forces (N) that [`OnlineQuantizer::step`] with `demand` would hold next, without
    /// stepping: what the thrusters will really give in the coming slot (the safety layer
    /// predicts with it).
    pub fn peek(&self, demand: &[f64]) -> Vec<f64> {
        self.grids
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let d = demand
                    .get(i)
                    .copied()
                    .filter(|v| v.is_finite())
                    .unwrap_or(0.0);
                g.force(g.nearest_level(d + self.error[i] / self.slot))
            })
            .collect()
    }

    /// Levels held now.
    pub fn levels(&self) -> &[i32] {
        &self.level
    }

    /// Forces held now, N.
    pub fn forces(&self) -> Vec<f64> {
        self.grids
            .iter()
            .zip(&self.level)
            .map(|(g, &l)| g.force(l))
            .collect()
    }

    /// Running impulse errors, N·s.
    pub fn errors(&self) -> &[f64] {
        &self.error
    }

    /// Level changes so far, per thruster.
    pub fn switch_counts(&self) -> &[u64] {
        &self.switches
    }

    /// The grids.
    pub fn grids(&self) -> &[LevelGrid] {
        &self.grids
    }

    /// `ΔT`, s.
    pub fn slot(&self) -> f64 {
        self.slot
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn otter_grid(n: u32) -> LevelGrid {
        let t = &crate::vessel::VesselParams::otter().thrusters.thrusters[0];
        LevelGrid::for_thruster(t, t.max_forward, n).unwrap()
    }

    #[test]
    fn otter_grid_cuts_the_reverse_side() {
        let g = otter_grid(10);
        assert_eq!(g.max_level, 10);
        // 66.7 / 11.97 = 5.57 → 5 reverse levels.
        assert_eq!(g.min_level, -5);
        assert_eq!(g.nearest_level(5.98), 0);
        assert_eq!(g.nearest_level(-5.985), 0, "ties go to zero");
        assert_eq!(g.nearest_level(6.0), 1);
        assert_eq!(g.nearest_level(1e6), 10);
        assert_eq!(g.nearest_level(-1e6), -5);
        assert_eq!(g.nearest_level(f64::NAN), 0);
    }

    #[test]
    fn one_slot_arc_case_1() {
        // Case 1: F* works for one slot of 0.2 s at 50 N → I = 10 N·s, Q = 2.394 N·s:
        // eq 17 gives L = 4 (9.576), ΔI = 0.424 ≤ γ = Q/2 → no compensation.
        let g = otter_grid(10);
        let f = fit_thrust(&[0.0, 10.0, 0.0], &g, 0.2, 0.0, 0.5 * g.quantum() * 0.2).unwrap();
        assert_eq!(f.levels, vec![0, 4, 0]);
        assert_eq!(f.arcs.len(), 1);
        assert_eq!(f.arcs[0].compensations, 0);
        // At 55 N: I = 11, L = 4, ΔI = 1.424 > Q/2 → one quantum → L = 5, ΔI = -0.97.
        let f = fit_thrust(&[0.0, 11.0, 0.0], &g, 0.2, 0.0, 0.5 * g.quantum() * 0.2).unwrap();
        assert_eq!(f.levels, vec![0, 5, 0]);
        assert_eq!(f.arcs[0].compensations, 1);
        assert!((f.arcs[0].impulse_error - (11.0 - 5.0 * 2.394)).abs() < 1e-9);
    }

    #[test]
    fn compensation_goes_where_the_curve_favours() {
        // Case 2: every slot at 1.5 quanta except one at 1.9 → floor 1 everywhere, remainder
        // 0.5·4 + 0.9 = 2.9 Q → three quanta; the first goes to the 1.9 slot.
        let g = otter_grid(10);
        let q = g.quantum() * 0.2;
        let imp: Vec<f64> = [1.5, 1.5, 1.9, 1.5, 1.5].iter().map(|m| m * q).collect();
        let f = fit_thrust(&imp, &g, 0.2, 0.0, 0.5 * q).unwrap();
        assert_eq!(f.arcs[0].compensations, 3);
        assert_eq!(f.levels[2], 2);
        assert!(f.arcs[0].impulse_error.abs() <= 0.5 * q + 1e-12);
        assert_eq!(f.levels.iter().sum::<i32>(), 8);
    }

    #[test]
    fn arcs_split_at_sign_changes_and_law_prints_like_eq_57() {
        let g = otter_grid(10);
        let q = g.quantum() * 0.2;
        let imp = [0.0, 0.0, 0.0, 2.0 * q, 2.0 * q, 0.0, -3.0 * q, -3.2 * q];
        let f = fit_thrust(&imp, &g, 0.2, 0.0, 0.5 * q).unwrap();
        assert_eq!(f.arcs.len(), 2);
        assert_eq!(
            (f.arcs[0].start_slot, f.arcs[0].end_slot, f.arcs[0].sign),
            (0, 6, 1)
        );
        assert_eq!(
            (f.arcs[1].start_slot, f.arcs[1].end_slot, f.arcs[1].sign),
            (6, 8, -1)
        );
        let sw = f.switches();
        assert_eq!(
            sw.iter().map(|s| (s.slot, s.level)).collect::<Vec<_>>(),
            vec![(3, 2), (5, 0), (6, -3)]
        );
        let s = paper_form([0.0; 3], [40.0, 40.0, 0.0], &sw);
        assert_eq!(
            s,
            "S = {[0, 0, 0]; [40, 40, 0]; (3ΔT, 23.94 N); (5ΔT, 0 N); (6ΔT, -35.91 N)}"
        );
    }

    #[test]
    fn evaluating_a_given_law() {
        let g = otter_grid(10);
        let q = g.quantum() * 0.2;
        let imp = [1.4 * q, 1.6 * q, -0.5 * q];
        let f = evaluate_law(&imp, &[1, 2, -1], &g, 0.2, 0.0, 0.5 * q).unwrap();
        assert_eq!(f.arcs.len(), 2);
        assert!((f.arcs[0].impulse_error - 0.0).abs() < 1e-12);
        assert!((f.arcs[1].impulse_error - 0.5 * q).abs() < 1e-12);
        assert!(evaluate_law(&imp, &[1], &g, 0.2, 0.0, q).is_err());
    }

    #[test]
    fn unreachable_gamma_is_reported() {
        let g = otter_grid(10);
        let q = g.quantum() * 0.2;
        // γ below Q/2 cannot be met for a remainder of 0.5 Q.
        let f = fit_thrust(&[1.5 * q], &g, 0.2, 0.0, 0.1 * q).unwrap();
        assert!(!f.within_gamma());
        // Beyond the thruster's range (saturation) neither.
        let f = fit_thrust(&[3.0 * 119.7 * 0.2], &g, 0.2, 0.0, 0.5 * q).unwrap();
        assert_eq!(f.levels, vec![10]);
        assert!(!f.within_gamma());
    }

    #[test]
    fn slot_impulses_of_a_sampled_profile() {
        // 1 N for 0.25 s, then 2 N for 0.25 s, dt 0.05, slots 0.2 s.
        let s: Vec<f64> = (0..10).map(|i| if i < 5 { 1.0 } else { 2.0 }).collect();
        let imp = slot_impulses(&s, 0.05, 0.2).unwrap();
        assert_eq!(imp.len(), 3);
        assert!((imp[0] - 0.2).abs() < 1e-12);
        assert!((imp[1] - (0.05 + 0.3)).abs() < 1e-12);
        assert!((imp[2] - 0.2).abs() < 1e-12);
        assert!(slot_impulses(&s, 0.0, 0.2).is_err());
    }

    #[test]
    fn params_validation() {
        let layout = crate::vessel::VesselParams::otter().thrusters;
        let p = FittingParams::default();
        assert_eq!(p.grids(&layout).unwrap().len(), 3);
        let bad = FittingParams {
            levels: 0,
            ..p.clone()
        };
        assert!(bad
            .grids(&layout)
            .unwrap_err()
            .to_string()
            .contains("levels"));
        let bad = FittingParams {
            full_scale: Some(vec![1.0]),
            ..p.clone()
        };
        assert!(bad.grids(&layout).is_err());
        let bad = FittingParams { slot: -1.0, ..p };
        assert!(bad.grids(&layout).is_err());
    }

    fn profile() -> impl Strategy<Value = (u32, Vec<f64>)> {
        // A profile within the thruster's range, as fractions of the range per slot, with runs
        // of zeros and sign changes.
        (
            1u32..25,
            prop::collection::vec(prop_oneof![Just(0.0), -1.0..1.0f64], 1..80),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn offline_fit_on_grid_on_slots_and_within_gamma((n, fr) in profile(), gscale in 1.0..3.0f64, slot in 0.05..1.0f64) {
            let g = otter_grid(n);
            let (lo, hi) = g.range();
            let imp: Vec<f64> = fr.iter().map(|&x| if x >= 0.0 { x * hi * slot } else { -x * lo * slot }).collect();
            let q = g.quantum() * slot;
            let gamma = gscale * 0.5 * q; // γ ≥ F̂ΔT/(2N)
            let f = fit_thrust(&imp, &g, slot, 1.0, gamma).unwrap();
            prop_assert_eq!(f.levels.len(), imp.len());
            for &l in &f.levels {
                prop_assert!(l >= g.min_level && l <= g.max_level, "level {} off the grid", l);
            }
            for a in &f.arcs {
                prop_assert!(a.impulse_error.abs() <= gamma * (1.0 + 1e-9), "arc {:?}", a);
                prop_assert!(a.within_gamma);
                // The fitted thrust never opposes the arc's sign.
                for j in a.start_slot..a.end_slot {
                    prop_assert!(f.levels[j] * i32::from(a.sign) >= 0);
                }
            }
            // Arcs tile the profile.
            prop_assert_eq!(f.arcs.first().unwrap().start_slot, 0);
            prop_assert_eq!(f.arcs.last().unwrap().end_slot, imp.len());
            for w in f.arcs.windows(2) {
                prop_assert_eq!(w[0].end_slot, w[1].start_slot);
            }
            // Switches only on slot boundaries, at least ΔT apart.
            let sw = f.switches();
            for s in &sw {
                let k = (s.time - 1.0) / slot;
                prop_assert!((k - k.round()).abs() < 1e-9 && k.round() as usize == s.slot);
                prop_assert!((s.force - g.force(s.level)).abs() < 1e-12);
            }
            for w in sw.windows(2) {
                prop_assert!(w[1].time - w[0].time >= slot * (1.0 - 1e-9));
            }
        }

        #[test]
        fn online_error_stays_within_half_a_quantum((n, fr) in profile(), slot in 0.05..1.0f64) {
            let g = otter_grid(n);
            let (lo, hi) = g.range();
            let mut oq = OnlineQuantizer::new(vec![g, g], slot).unwrap();
            let bound = 0.5 * g.quantum() * slot;
            let mut e_direct = 0.0;
            for &x in &fr {
                let d = if x >= 0.0 { x * hi } else { -x * lo };
                // Second thruster gets the opposite demand (clamped into range).
                let d2 = (-d).clamp(lo, hi);
                let levels = oq.step(&[d, d2]).to_vec();
                for &l in &levels {
                    prop_assert!(l >= g.min_level && l <= g.max_level);
                }
                // A positive demand never gets a negative level and vice versa.
                prop_assert!(f64::from(levels[0]) * d >= 0.0);
                e_direct += (d - g.force(levels[0])) * slot;
                prop_assert!((oq.errors()[0] - e_direct).abs() < 1e-9);
                for &e in oq.errors() {
                    prop_assert!(e.abs() <= bound * (1.0 + 1e-9), "running error {} > {}", e, bound);
                }
            }
        }
    }
}
