//! The moving harbour's planner: a flow field that knows the traffic's velocities, a space-time
//! streamline re-planned from the boat every control slot, and the COLREG starboard alteration.
//!
//! **The field.** At a point `ξ` and a time `τ` from now the undisturbed flow is
//! `v_T = C (ξ_T - ξ)/‖ξ_T - ξ‖` as in [`crate::flow`]. A static obstacle perturbs it by its
//! `P_k` (eqs 41-53, [`FlowField::sample_towards`]). A moving vessel `k`, at its position
//! predicted for `τ` (`c_k + u_k τ`: constant velocity, as an AIS report gives it) and moving at
//! `u_k`, perturbs the velocity *relative to it*:
//!
//! `v_k = u_k + P_k (v_T - u_k)`
//!
//! with `P_k = I - n̂ n̂ᵀ / h^ρ + λ T̂ n̂ᵀ / h^σ` in the paper reading (eq 41, `h = D*/D_k`,
//! `ρ = ρ0 exp(1/(1-h))` outside the band, `λ` eq 42 floored by the approach as in
//! [`crate::flow`]) applied to the relative velocity `v_r = v_T - u_k`. In the vessel's frame
//! this is the static field of a fixed hull, so on its band `h = 1` the *relative* normal
//! velocity vanishes, `n̂ᵀ(v_k - u_k) = (1 - h^-ρ) n̂ᵀ v_r = 0`: the streamline can slide along
//! the moving band but never close on it (the no-collision argument of §4.3 in the vessel's
//! frame). The band of a vessel is `D_k = D0 + margin + T_r · max(0, -n̂ᵀ v_r)`: wider by the
//! closing speed times a reaction time, so a fast encounter starts its alteration early. All
//! contributions, static and moving, are combined with the IFDS weights on their `h`
//! (method.md §2), and the result is limited to the flow speed `C`.
//!
//! **Right of way** (COLREG rules 14 and 15, [`crate::traffic::classify`]). For a vessel met
//! head-on, or crossing from starboard (we give way), the side of the tangent `T̂` is forced to
//! starboard of the relative velocity: the streamline turns right, passes a head-on vessel port
//! to port and a crossing one astern. Overtaking (rule 13) keeps out of the way on whichever side
//! the flow agrees with; a vessel crossing from port, or overtaking us, is a stand-on situation
//! for us (rule 17): the rules ask us to keep course and speed, but no vessel here is trusted to
//! give way, so the field still avoids it on the side the flow agrees with (rule 17(b): action
//! to avoid collision). Not covered: rule 16's "early and substantial" beyond the band's reaction
//! time, rule 18 (vessel categories), rule 19 (restricted visibility), sound and light signals,
//! and the other vessel's own manoeuvres (every vessel is predicted at constant velocity).
//!
//! **The re-plan** ([`Replanner::replan`]). From the boat's position, every control slot, a
//! space-time streamline `ξ_{j+1} = ξ_j + ℓ_j v̄/‖v̄‖`, `τ_{j+1} = τ_j + ℓ_j/‖v̄‖` over a horizon
//! (20 s by default), each vessel where it will be at `τ_j`. Each step is certified: against the
//! static obstacles by [`FlowField::safe_step`], against each vessel in its own frame (the boat's
//! displacement relative to the hull is a segment, the distance to a convex hull is convex along
//! it, so `D + s n̂ᵀd̂ ≥ D0` bounds it), so no step of the plan comes within `D0` of a vessel or a
//! surface it started outside. Completeness among the static obstacles comes from a backbone:
//! the planner's path ([`crate::planner::plan`], with its global guide) from the boat to the aim,
//! planned once and again only when the aim moves or the boat leaves it; the streamline heads for
//! the backbone's point `lookahead` m ahead. Warm start: the field's memory (foot points, sides)
//! and the backbone carry from one re-plan to the next.

use serde::{Deserialize, Serialize};

use crate::distance::shortest_distance_2d;
use crate::error::Error;
use crate::flow::{FieldOptions, FlowField, FlowMemo, FlowSample, DEFAULT_CULL_RADIUS};
use crate::guidance::distance_to_polyline;
use crate::obstacle::Superquadric;
use crate::scenario::{Mode, PlannerConfig};
use crate::traffic::{classify, Encounter, EncounterRules, Motion, Traffic, Vec2};
use crate::Vec3;

/// Settings of the moving-harbour planner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MovingConfig {
    /// Look-ahead of the space-time streamline, s.
    pub horizon: f64,
    /// Band around a vessel beyond `D0`, m (the boat keeps `D0`; the margin absorbs tracking).
    pub margin: f64,
    /// Reaction time `T_r`: the band grows by the closing speed times this, s.
    pub reaction_time: f64,
    /// Vessels farther than this from a streamline point are left out there, m.
    pub reach: f64,
    /// Distance of the backbone sub-goal ahead of the streamline, m.
    pub lookahead: f64,
    /// Whether to apply the COLREG starboard alteration (rules 14-15).
    pub colreg: bool,
    /// Sector limits of the encounter classification (its `safe_distance` is added to each
    /// vessel's radius and band).
    pub rules: EncounterRules,
    /// Most streamline steps in one re-plan.
    pub max_steps: usize,
    /// Longest streamline step, m.
    pub max_step: f64,
    /// The aim or the boat moving this far from the backbone's re-plans it, m.
    pub backbone_tolerance: f64,
}

impl Default for MovingConfig {
    fn default() -> Self {
        Self {
            horizon: 20.0,
            margin: 1.0,
            reaction_time: 3.0,
            reach: 15.0,
            lookahead: 6.0,
            colreg: true,
            rules: EncounterRules {
                safe_distance: 3.0,
                ..EncounterRules::default()
            },
            max_steps: 80,
            max_step: 1.0,
            backbone_tolerance: 2.0,
        }
    }
}

impl MovingConfig {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        use crate::error::check_positive;
        check_positive(|| "moving.horizon (s)".into(), self.horizon)?;
        check_positive(|| "moving.reach (m)".into(), self.reach)?;
        check_positive(|| "moving.lookahead (m)".into(), self.lookahead)?;
        check_positive(|| "moving.max_step (m)".into(), self.max_step)?;
        check_positive(
            || "moving.backbone_tolerance (m)".into(),
            self.backbone_tolerance,
        )?;
        for (what, v) in [
            ("moving.margin (m)", self.margin),
            ("moving.reaction_time (s)", self.reaction_time),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::OutOfRange {
                    what: what.into(),
                    value: v,
                    expected: "finite and ≥ 0".into(),
                });
            }
        }
        if self.max_steps == 0 {
            return Err(Error::NotPositive {
                what: "moving.max_steps".into(),
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// A vessel as the planner knows it: hull where it is now and a constant velocity (an AIS
/// report; times are from now). Built from a [`Traffic`] at time `t` by [`snapshot`].
pub type Vessel = Traffic;

/// Every vessel of `traffic` as seen at time `t`: where it is, moving at its velocity then
/// (`frozen`: at rest, the baseline that re-plans with the traffic frozen).
pub fn snapshot(traffic: &[Traffic], t: f64, frozen: bool) -> Vec<Vessel> {
    traffic
        .iter()
        .map(|tr| {
            let p = tr.position_at(t);
            let mut hull = tr.hull.clone();
            hull.center = Vec3::new(p[0], p[1], hull.center.z);
            Traffic {
                hull,
                motion: Motion::Constant(if frozen { [0.0; 2] } else { tr.velocity_at(t) }),
            }
        })
        .collect()
}

/// The farthest aim the re-planner plans to, m from the boat; farther, the plan is `blocked`.
pub const MAX_AIM_RANGE_M: f64 = 2_000.0;

/// A round vessel (`radius` m) at `[x, y]` moving at `velocity` (the FMU's and the bridge's
/// obstacle inputs).
pub fn round_vessel(position: Vec2, velocity: Vec2, radius: f64) -> Vessel {
    Traffic {
        hull: Superquadric::sphere(Vec3::new(position[0], position[1], 0.0), radius),
        motion: Motion::Constant(velocity),
    }
}

fn velocity_of(v: &Vessel) -> Vec2 {
    match &v.motion {
        Motion::Constant(u) => *u,
        Motion::Loop { .. } => v.velocity_at(0.0),
    }
}

/// One vessel's part of the field at a point and time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VesselContribution {
    /// Vessel index.
    pub index: usize,
    /// Distance to its waterline, m (negative inside).
    pub distance: f64,
    /// Its band `D_k`, m.
    pub band: f64,
    /// `h = D/D_k`.
    pub h: f64,
    /// Outward unit normal at the foot.
    pub normal: Vec3,
    /// Whether the relative flow approaches it (`n̂ᵀ v_r < 0`).
    pub active: bool,
    /// `v_k = u_k + P_k (v_T - u_k)`, m/s.
    pub velocity: Vec3,
    /// The vessel's velocity `u_k`, m/s.
    pub vessel_velocity: Vec3,
    /// The IFDS weight (normalised over every contribution).
    pub weight: f64,
}

/// The memory of the field between queries and re-plans (warm starts, sides).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MovingMemo {
    /// The static field's memory.
    pub flow: FlowMemo,
    /// Per vessel: the tangent's side last chosen (±1, 0 before the first choice).
    pub sides: Vec<i8>,
    /// Per vessel: the foot's parameter (warm start).
    pub warm: Vec<Option<f64>>,
}

/// The field at a point and time: the static sample and each vessel's part.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MovingSample {
    /// The static field's sample (`v_T`, contributions, clearance bounds).
    pub fixed: FlowSample,
    /// The vessels within reach.
    pub vessels: Vec<VesselContribution>,
    /// The combined velocity over ground `v̄`, limited to `C`, m/s.
    pub velocity: Vec3,
}

/// The flow field of a moving harbour: the static field plus the traffic (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MovingField {
    field: FlowField,
    cfg: MovingConfig,
}

impl MovingField {
    /// A field over the static `obstacles` (surface mode is enforced) towards `goal`.
    pub fn new(
        obstacles: Vec<Superquadric>,
        goal: Vec2,
        planner: &PlannerConfig,
        cfg: MovingConfig,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        let mut planner = planner.clone();
        planner.mode = Mode::Surface;
        let field = FlowField::new(obstacles, Vec3::new(goal[0], goal[1], 0.0), &planner)?
            .with_options(FieldOptions {
                cull_radius: Some(DEFAULT_CULL_RADIUS),
                ..FieldOptions::default()
            });
        Ok(Self { field, cfg })
    }

    /// The static field.
    pub fn fixed(&self) -> &FlowField {
        &self.field
    }

    /// The settings.
    pub fn config(&self) -> &MovingConfig {
        &self.cfg
    }

    /// The field at `p`, `tau` s from now, heading for `aim`, with `vessels` (as of now) and,
    /// per vessel, whether its tangent is forced to starboard (`starboard`, may be shorter).
    #[allow(clippy::too_many_arguments)]
    pub fn sample(
        &self,
        p: Vec2,
        tau: f64,
        aim: Vec2,
        vessels: &[Vessel],
        starboard: &[bool],
        memo: &mut MovingMemo,
        out: &mut MovingSample,
    ) {
        let cfg = self.field.config();
        let c = cfg.speed;
        let pv = Vec3::new(p[0], p[1], 0.0);
        self.field.sample_towards(
            &pv,
            &Vec3::new(aim[0], aim[1], 0.0),
            &mut memo.flow,
            &mut out.fixed,
        );
        let vt = out.fixed.target;
        if memo.sides.len() != vessels.len() {
            memo.sides = vec![0; vessels.len()];
            memo.warm = vec![None; vessels.len()];
        }
        out.vessels.clear();
        for (k, v) in vessels.iter().enumerate() {
            let u = velocity_of(v);
            let centre = v.position_at(tau);
            let Some(mut wl) = v.hull.cross_section(0.0) else {
                continue;
            };
            wl.center = centre;
            let gap = (p[0] - centre[0]).hypot(p[1] - centre[1]) - wl.bounding_radius();
            if gap > self.cfg.reach {
                continue;
            }
            let foot = shortest_distance_2d(&wl, p, memo.warm[k]);
            memo.warm[k] = Some(foot.param);
            let uv = Vec3::new(u[0], u[1], 0.0);
            let vr = vt - uv;
            let n = foot.normal;
            let approach = n.dot(&vr);
            let band = cfg.d0
                + self.cfg.margin
                + self.cfg.reaction_time * (-approach).max(0.0).min(2.0 * c);
            let h = foot.distance / band;
            let active = approach < 0.0;
            let velocity = if active {
                let e = if h > 1.0 {
                    (1.0 / (1.0 - h)).exp()
                } else {
                    1.0
                };
                let (rho, sigma) = (cfg.rho0 * e, cfg.sigma0 * e);
                let hh = h.max(0.05);
                let (rep, tan) = (hh.powf(-rho), hh.powf(-sigma));
                // Horizontal tangent t = (n_y, -n_x); its side: starboard of v_r when forced,
                // else the side that agrees with v_r (kept when head-on).
                let t_hat = Vec3::new(n.y, -n.x, 0.0);
                let forced = starboard.get(k).copied().unwrap_or(false);
                let along = t_hat.dot(&vr);
                let side = if forced {
                    let stbd = Vec3::new(-vr.y, vr.x, 0.0);
                    if t_hat.dot(&stbd) >= 0.0 {
                        1
                    } else {
                        -1
                    }
                } else if along.abs() > 1e-6 * c {
                    along.signum() as i8
                } else if memo.sides[k] != 0 {
                    memo.sides[k]
                } else {
                    1
                };
                memo.sides[k] = side;
                let th = t_hat * f64::from(side);
                // The improved tangent (eqs 49-53) where t_new agrees with the side.
                let t_new = vr - n * approach;
                let tn = t_new.norm();
                let tangent = if tn > 1e-3 * c && t_new.dot(&th) > 0.0 {
                    (th + t_new / tn).normalize()
                } else {
                    th
                };
                // |λ| from the saturation (eq 42), floored by the approach (no head-on stall).
                let s = tangent.dot(&vr) * approach / (c * c);
                let lam = (s / cfg.lambda0)
                    .clamp(-1.0, 1.0)
                    .abs()
                    .max(-approach / c)
                    .min(1.0);
                let pv = vr - n * (approach * rep) + tangent * (lam * (-approach) * tan);
                uv + pv
            } else {
                vt
            };
            out.vessels.push(VesselContribution {
                index: k,
                distance: foot.distance,
                band,
                h,
                normal: n,
                active,
                velocity,
                vessel_velocity: uv,
                weight: 0.0,
            });
        }
        out.velocity = combine(&vt, &mut out.fixed, &mut out.vessels, c);
    }
}

/// `v̄ = Σ w̃_k v_k` over the static and the moving contributions, with the IFDS weights on
/// their `h` (clamped to ≥ 1), limited to `c`; `v_T` where nothing acts.
fn combine(vt: &Vec3, fixed: &mut FlowSample, vessels: &mut [VesselContribution], c: f64) -> Vec3 {
    if vessels.is_empty() {
        return cap(fixed.velocity, c);
    }
    let eps = 1e-12;
    // e_k = h_k - 1 (≥ 0); w_k = Π_{i≠k} e_i/(e_k + e_i) = Π_{i≠k} 1/(1 + e_k/e_i).
    let mut e: Vec<f64> = fixed
        .contributions
        .iter()
        .map(|c| c.h)
        .chain(vessels.iter().map(|v| v.h))
        .map(|h| h.max(1.0) - 1.0 + eps)
        .collect();
    let w: Vec<f64> = (0..e.len())
        .map(|k| {
            let ek = e[k];
            2.0 / e.iter().map(|&ei| 1.0 + ek / ei).product::<f64>()
        })
        .collect();
    let sum: f64 = w.iter().sum();
    e.clear();
    let mut v = Vec3::zeros();
    let nf = fixed.contributions.len();
    for (k, ck) in fixed.contributions.iter_mut().enumerate() {
        ck.weight = w[k] / sum;
        let vk = if ck.active {
            let nv = ck.normal.dot(vt);
            vt - ck.normal * (nv * ck.repulsion) + ck.tangent * (ck.lambda * nv * ck.tangential)
        } else {
            *vt
        };
        v += vk * ck.weight;
    }
    for (k, vc) in vessels.iter_mut().enumerate() {
        vc.weight = w[nf + k] / sum;
        v += vc.velocity * vc.weight;
    }
    cap(v, c)
}

fn cap(v: Vec3, c: f64) -> Vec3 {
    let n = v.norm();
    if n > c {
        v * (c / n)
    } else {
        v
    }
}

/// A re-planned space-time path.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Replan {
    /// Points `[x, y]`, m, the boat's position first.
    pub points: Vec<Vec2>,
    /// Time of each point from now, s.
    pub times: Vec<f64>,
    /// A lower bound on each point's clearance from the static obstacles, m (what the tracking's
    /// speed schedule slows for; the vessels are the plan's business, not a reason to crawl).
    pub clearance: Vec<f64>,
    /// The least predicted distance to a vessel's hull over the plan, m.
    pub vessel_clearance: f64,
    /// The encounter with each vessel (COLREG rules 13-15), from the boat's state now.
    pub encounters: Vec<Encounter>,
    /// Speed of the plan's first steps (the least over its first slot-worth of 2 s), m/s.
    pub speed: f64,
    /// Whether the plan ends at the aim.
    pub reaches_aim: bool,
    /// Whether the streamline could not move on (a vessel pressing the boat against a limit).
    pub blocked: bool,
    /// Whether the backbone was planned again for this re-plan.
    pub new_backbone: bool,
    /// Whether no vessel comes near and the plan is the backbone itself.
    pub along_backbone: bool,
    /// Along the backbone: the backbone index of the plan's first point.
    pub backbone_from: Option<usize>,
}

impl Replan {
    /// Where the plan is `t` s from now (linear between its points; the last point after it).
    pub fn position_at(&self, t: f64) -> Vec2 {
        match self.times.iter().position(|&s| s >= t) {
            Some(0) => self.points[0],
            None => *self.points.last().unwrap_or(&[0.0; 2]),
            Some(k) => {
                let (ta, tb) = (self.times[k - 1], self.times[k]);
                let (a, b) = (self.points[k - 1], self.points[k]);
                let s = if tb > ta { (t - ta) / (tb - ta) } else { 1.0 };
                [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
            }
        }
    }
}

/// The backbone: the static planner's path to the aim.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Backbone {
    points: Vec<Vec2>,
    /// Arc length at each point, m.
    s: Vec<f64>,
    /// Clearance of each point from the static obstacles, m.
    clearance: Vec<f64>,
    aim: Vec2,
    reached: bool,
}

/// The online re-planner: every call plans a space-time streamline from the boat, warm-started
/// from the last (see the module docs). Serializable (an FMU state holds one); the scratch
/// buffers are not kept.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replanner {
    field: MovingField,
    memo: MovingMemo,
    backbone: Option<Backbone>,
    /// Scratch: the last sample.
    #[serde(skip)]
    sample: MovingSample,
    /// Scratch: vessels within reach.
    #[serde(skip)]
    near: Vec<usize>,
    /// Scratch: the normals of the bands the streamline is inside.
    #[serde(skip)]
    normals: Vec<Vec3>,
    /// The backbone point nearest the boat at the last re-plan.
    cursor: usize,
    /// Per vessel: the starboard alteration is on.
    latched: Vec<bool>,
    /// The stable id of each vessel of the last keyed re-plan ([`Replanner::replan_keyed`]).
    #[serde(default)]
    keys: Vec<u64>,
    /// Backbone re-plans so far.
    pub backbones: u64,
}

impl Replanner {
    /// A re-planner over `field`.
    pub fn new(field: MovingField) -> Self {
        Self {
            field,
            memo: MovingMemo::default(),
            backbone: None,
            sample: MovingSample::default(),
            near: Vec::new(),
            normals: Vec::new(),
            cursor: 0,
            latched: Vec::new(),
            keys: Vec::new(),
            backbones: 0,
        }
    }

    /// The field.
    pub fn field(&self) -> &MovingField {
        &self.field
    }

    /// The backbone path being followed (empty before the first re-plan).
    pub fn backbone(&self) -> &[Vec2] {
        self.backbone.as_ref().map_or(&[], |b| &b.points)
    }

    /// The tracking has the boat on the backbone's segment from point `index` (it may have
    /// turned past a cusp there, so the nearest point is no longer the way on): the next re-plan
    /// searches from there.
    pub fn tracked(&mut self, index: usize) {
        let n = self.backbone.as_ref().map_or(0, |b| b.points.len());
        self.cursor = self.cursor.max(index.min(n.saturating_sub(1)));
    }

    /// [`Replanner::replan`] with a stable id per vessel (`keys[k]` for `vessels[k]`, e.g. an
    /// MMSI): the per-vessel state (the COLREG latch, the avoidance side, the warm foot point)
    /// follows each vessel by its id when vessels appear, disappear or change order between
    /// re-plans; a vessel not seen before starts fresh. Without ids (or with as many ids as
    /// vessels not given) the state goes by index, as in [`Replanner::replan`].
    pub fn replan_keyed(
        &mut self,
        boat: Vec2,
        boat_vel: Vec2,
        aim: Vec2,
        vessels: &[Vessel],
        keys: &[u64],
    ) -> Replan {
        if keys.len() == vessels.len() {
            self.rekey(keys);
        }
        self.replan(boat, boat_vel, aim, vessels)
    }

    /// Re-orders the per-vessel state from the last keys to `keys`.
    fn rekey(&mut self, keys: &[u64]) {
        if self.keys == keys {
            return;
        }
        let old = std::mem::take(&mut self.keys);
        let from: Vec<Option<usize>> = keys
            .iter()
            .map(|k| old.iter().position(|o| o == k))
            .collect();
        let pick = |i: Option<usize>, n: usize| i.filter(|&i| i < n);
        let (latched, sides, warm) = (
            std::mem::take(&mut self.latched),
            std::mem::take(&mut self.memo.sides),
            std::mem::take(&mut self.memo.warm),
        );
        self.latched = from
            .iter()
            .map(|&i| pick(i, latched.len()).is_some_and(|i| latched[i]))
            .collect();
        self.memo.sides = from
            .iter()
            .map(|&i| pick(i, sides.len()).map_or(0, |i| sides[i]))
            .collect();
        self.memo.warm = from
            .iter()
            .map(|&i| pick(i, warm.len()).and_then(|i| warm[i]))
            .collect();
        self.keys = keys.to_vec();
    }

    /// Plans from `boat` (moving at `boat_vel` over ground) towards `aim` among `vessels` (as of
    /// now, constant velocities). Never fails: a plan that cannot move says `blocked`.
    pub fn replan(&mut self, boat: Vec2, boat_vel: Vec2, aim: Vec2, vessels: &[Vessel]) -> Replan {
        let new_backbone = self.update_backbone(boat, aim);
        let pcfg = self.field.field.config().clone();
        let mcfg = self.field.cfg.clone();
        let c = pcfg.speed;
        // Encounters from the boat's state (its velocity, or the flow's direction when slow).
        let own_vel = if boat_vel[0].hypot(boat_vel[1]) > 0.2 * c {
            boat_vel
        } else {
            let d = [aim[0] - boat[0], aim[1] - boat[1]];
            let n = d[0].hypot(d[1]).max(1e-9);
            [c * d[0] / n, c * d[1] / n]
        };
        let encounters: Vec<Encounter> = vessels
            .iter()
            .map(|v| {
                let r = v
                    .hull
                    .cross_section(0.0)
                    .map_or(0.0, |w| w.bounding_radius());
                let rules = EncounterRules {
                    safe_distance: mcfg.rules.safe_distance + r + pcfg.d0 + mcfg.margin,
                    ..mcfg.rules.clone()
                };
                classify(boat, own_vel, v.position_at(0.0), velocity_of(v), &rules)
            })
            .collect();
        // The starboard alteration is latched while the vessel is still closing (so that the
        // boat's own turn, which changes the geometry, does not release it half-way).
        self.latched.resize(vessels.len(), false);
        for (k, v) in vessels.iter().enumerate() {
            let rel = sub2(v.position_at(0.0), boat);
            let closing = dot2(rel, sub2(velocity_of(v), boat_vel)) < 0.0;
            self.latched[k] =
                mcfg.colreg && (encounters[k].alter_to_starboard() || (self.latched[k] && closing));
        }
        let starboard = self.latched.clone();
        let backbone = self.backbone.take().unwrap_or_default();
        // The backbone point nearest the boat, searched forward from the last re-plan's.
        let from = if new_backbone { 0 } else { self.cursor };
        let mut j = (from..backbone.points.len().min(from + 400))
            .min_by(|&a, &b| {
                let (pa, pb) = (backbone.points[a], backbone.points[b]);
                ((pa[0] - boat[0]).hypot(pa[1] - boat[1]))
                    .total_cmp(&(pb[0] - boat[0]).hypot(pb[1] - boat[1]))
            })
            .unwrap_or(0);
        self.cursor = j;
        let mut near_j = j;
        if !backbone.points.is_empty() && self.traffic_clear_of(&backbone, j, vessels) {
            // No vessel comes near the backbone ahead within the horizon: fly the static plan
            // itself (as the static closed loop does).
            let end = backbone.points.len();
            let s0 = backbone.s[j];
            let k1 = (j..end)
                .find(|&k| backbone.s[k] - s0 > c * mcfg.horizon)
                .unwrap_or(end);
            let from = j.saturating_sub(1);
            let points = backbone.points[from..k1].to_vec();
            let times = backbone.s[from..k1]
                .iter()
                .map(|&s| ((s - s0) / c).max(0.0))
                .collect();
            let clearance = backbone.clearance[from..k1].to_vec();
            let reaches_aim = backbone.reached && k1 == end;
            self.backbone = Some(backbone);
            return Replan {
                points,
                times,
                clearance,
                vessel_clearance: f64::INFINITY,
                encounters,
                speed: c,
                reaches_aim,
                blocked: false,
                new_backbone,
                along_backbone: true,
                backbone_from: Some(from),
            };
        }
        let mut p = boat;
        let mut tau = 0.0;
        let mut out = Replan {
            points: vec![boat],
            times: vec![0.0],
            clearance: Vec::new(),
            vessel_clearance: f64::INFINITY,
            encounters,
            speed: c,
            reaches_aim: false,
            blocked: false,
            new_backbone,
            along_backbone: false,
            backbone_from: None,
        };
        let mut stuck = 0;
        let mut sample = std::mem::take(&mut self.sample);
        for _ in 0..mcfg.max_steps {
            if (p[0] - aim[0]).hypot(p[1] - aim[1]) <= pcfg.goal_tolerance {
                out.reaches_aim = true;
                break;
            }
            if tau >= mcfg.horizon {
                break;
            }
            // Sub-goal: the backbone point `lookahead` m of arc ahead of the point nearest the
            // streamline (searched forward), so that it stays on the backbone's side of every
            // obstacle the backbone goes round.
            let last = backbone.points.len().saturating_sub(1);
            while near_j < last
                && dist2(backbone.points[near_j + 1], p) <= dist2(backbone.points[near_j], p)
            {
                near_j += 1;
            }
            while j < last && backbone.s[j] < backbone.s[near_j] + mcfg.lookahead {
                j += 1;
            }
            let sub = if backbone.points.is_empty() || (j == last && backbone.reached) {
                aim
            } else {
                backbone.points[j]
            };
            self.field.sample(
                p,
                tau,
                sub,
                vessels,
                &starboard,
                &mut self.memo,
                &mut sample,
            );
            let clear = point_clearance(&sample);
            out.clearance.push(point_clearance_static(&sample.fixed));
            out.vessel_clearance = sample
                .vessels
                .iter()
                .map(|v| v.distance)
                .fold(out.vessel_clearance, f64::min);
            // Inside a static obstacle's band (the boat's tracking can put a re-plan's start
            // there) the streamline may slide along it or leave, never approach: re-plans from
            // inside would otherwise ratchet closer slot after slot.
            self.normals.clear();
            self.normals.extend(
                sample
                    .fixed
                    .contributions
                    .iter()
                    .filter(|c| c.distance.is_some_and(|d| d < pcfg.d0))
                    .map(|c| c.away),
            );
            let v = if self.normals.is_empty() {
                sample.velocity
            } else {
                crate::flow::no_approach(sample.velocity, &self.normals)
            };
            let speed = v.norm();
            if tau < 2.0 {
                out.speed = out.speed.min(speed);
            }
            if !speed.is_finite() || speed < 1e-3 * c {
                stuck += 1;
                if stuck > 3 {
                    out.blocked = true;
                    break;
                }
                // Wait: time passes, the boat holds.
                tau += 0.5;
                out.points.push(p);
                out.times.push(tau);
                continue;
            }
            let dir = v / speed;
            let dist_aim = (p[0] - aim[0]).hypot(p[1] - aim[1]);
            let want = (0.5 * clear)
                .clamp(c * pcfg.step, mcfg.max_step)
                .min(dist_aim.max(0.05));
            let len = self.certify(&sample, &dir, speed, want);
            if len < 1e-4 {
                stuck += 1;
                if stuck > 3 {
                    out.blocked = true;
                    break;
                }
                tau += 0.2;
                out.points.push(p);
                out.times.push(tau);
                continue;
            }
            stuck = 0;
            p = [p[0] + dir.x * len, p[1] + dir.y * len];
            tau += len / speed;
            out.points.push(p);
            out.times.push(tau);
        }
        // The last point's clearance (one more static query).
        self.field.field.sample_towards(
            &Vec3::new(p[0], p[1], 0.0),
            &Vec3::new(aim[0], aim[1], 0.0),
            &mut self.memo.flow,
            &mut sample.fixed,
        );
        let last_static = point_clearance_static(&sample.fixed);
        let last_vessels = vessels
            .iter()
            .filter_map(|v| {
                let mut wl = v.hull.cross_section(0.0)?;
                wl.center = v.position_at(tau);
                Some(shortest_distance_2d(&wl, p, None).distance)
            })
            .fold(f64::INFINITY, f64::min);
        out.clearance.push(last_static);
        out.vessel_clearance = out.vessel_clearance.min(last_vessels);
        while out.clearance.len() < out.points.len() {
            out.clearance.push(last_static);
        }
        out.clearance.truncate(out.points.len());
        self.sample = sample;
        self.backbone = Some(backbone);
        out
    }

    /// Whether every vessel stays farther than its reach from the backbone ahead of point `j`
    /// over the horizon (each backbone point at the time the boat would pass it at `C`,
    /// checked every metre, the vessel's motion between checks bounded by its speed).
    fn traffic_clear_of(&self, b: &Backbone, j: usize, vessels: &[Vessel]) -> bool {
        let cfg = &self.field.cfg;
        let c = self.field.field.config().speed;
        let s0 = b.s[j];
        let mut k = j;
        let mut next = s0;
        while k < b.points.len() && b.s[k] - s0 <= c * cfg.horizon {
            if b.s[k] >= next {
                next = b.s[k] + 1.0;
                let tau = (b.s[k] - s0) / c;
                for v in vessels {
                    let r = v
                        .hull
                        .cross_section(0.0)
                        .map_or(0.0, |w| w.bounding_radius());
                    let u = velocity_of(v);
                    let slack = 0.5 + 0.5 * u[0].hypot(u[1]) / c;
                    let q = v.position_at(tau);
                    if (q[0] - b.points[k][0]).hypot(q[1] - b.points[k][1]) - r < cfg.reach + slack
                    {
                        return false;
                    }
                }
            }
            k += 1;
        }
        true
    }

    /// Plans the backbone again when there is none, the aim moved or the boat left it; returns
    /// whether it did.
    fn update_backbone(&mut self, boat: Vec2, aim: Vec2) -> bool {
        let tol = self.field.cfg.backbone_tolerance;
        if let Some(b) = &self.backbone {
            let moved = (b.aim[0] - aim[0]).hypot(b.aim[1] - aim[1]) > tol;
            let off = distance_to_polyline(&b.points, boat) > tol;
            if !moved && !off {
                return false;
            }
        }
        let mut f = self.field.field.clone();
        // An aim beyond the harbour planner's range (a report from far away) is not planned to:
        // the plan's points grow with the distance (found by the bridge_session fuzz target).
        let out_of_range = (aim[0] - boat[0]).hypot(aim[1] - boat[1]) > MAX_AIM_RANGE_M;
        if out_of_range || f.set_goal(Vec3::new(aim[0], aim[1], 0.0)).is_err() {
            self.backbone = Some(Backbone {
                aim,
                ..Backbone::default()
            });
            return true;
        }
        let plan = crate::planner::plan(&f, Vec3::new(boat[0], boat[1], 0.0));
        let mut points3 = plan.points;
        let goal = Vec3::new(aim[0], aim[1], 0.0);
        if plan.reached && points3.last().is_some_and(|q| (q - goal).norm() > 1e-9) {
            points3.push(goal);
        }
        let clearance = crate::metrics::point_clearances(&points3, f.obstacles());
        let (points3, clearance) = cut_loops(&points3, &clearance, f.obstacles(), f.config().d0);
        let points: Vec<Vec2> = points3.iter().map(|q| [q.x, q.y]).collect();
        let mut s = vec![0.0; points.len()];
        for k in 1..points.len() {
            s[k] =
                s[k - 1] + (points[k][0] - points[k - 1][0]).hypot(points[k][1] - points[k - 1][1]);
        }
        self.backbone = Some(Backbone {
            points,
            s,
            clearance,
            aim,
            reached: plan.reached,
        });
        self.backbones += 1;
        true
    }

    /// The longest step up to `want` along `dir` (at `speed`) that no static obstacle certifies
    /// against ([`FlowField::safe_step`], end point outside) and that keeps `D0` from every
    /// vessel it starts outside (in the vessel's frame, by convexity).
    fn certify(&mut self, sample: &MovingSample, dir: &Vec3, speed: f64, want: f64) -> f64 {
        let field = &self.field.field;
        let d0 = field.config().d0;
        let mut len = want.min(field.safe_step(&sample.fixed, dir));
        for vc in &sample.vessels {
            // Relative displacement per metre of step: dir − u/speed.
            let rel = dir - vc.vessel_velocity / speed;
            let rn = rel.norm();
            if rn < 1e-12 {
                continue;
            }
            let closing = -vc.normal.dot(&rel) / rn;
            if closing <= 0.0 {
                continue;
            }
            let d = vc.distance;
            let allowed = if d > d0 {
                (d - d0) / closing
            } else {
                0.5 * d.max(0.0) / closing
            };
            len = len.min(allowed / rn);
        }
        // The end point outside every static obstacle (F ≥ 1), halving until it is.
        let start = sample.fixed.point;
        let near = &mut self.near;
        for _ in 0..30 {
            let end = start + dir * len;
            field.obstacles_near(&end, 0.0, near);
            let inside = near.iter().any(|&k| {
                let q = &field.obstacles()[k];
                (end - q.center).norm_squared() < q.bounding_radius().powi(2) && q.value(&end) < 1.0
            });
            if !inside {
                return len;
            }
            len *= 0.5;
        }
        0.0
    }
}

fn dist2(a: Vec2, b: Vec2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn sub2(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot2(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn point_clearance_static(s: &FlowSample) -> f64 {
    s.contributions
        .iter()
        .filter_map(|c| c.distance)
        .fold(s.far_bound, f64::min)
        .min(s.clearance_bound)
}

fn point_clearance(s: &MovingSample) -> f64 {
    s.vessels
        .iter()
        .map(|v| v.distance)
        .fold(point_clearance_static(&s.fixed), f64::min)
}

/// A loop is cut where the path comes back within this of a point it left, m ...
pub const LOOP_RADIUS_M: f64 = 0.15;
/// ... after at least this much arc, m.
pub const LOOP_ARC_M: f64 = 1.0;

/// The path `points` (with each point's static clearance) without its loops: where it comes
/// back within [`LOOP_RADIUS_M`] of a point after more than [`LOOP_ARC_M`] of arc, the arc in
/// between is cut (the latest such return within 4000 points), when the straight step across
/// keeps D0 (`d0`) or its ends' clearance from `obstacles` (sampled every 1 cm). The static
/// planner's streamline can dither in place at a saddle of the field before it escapes
/// (harbour scene 4: 1100 points, 72 m of arc within 10 cm); a backbone with that arc in it
/// strands the tracking at its cusps (the boat turns on the spot, its plans along the backbone
/// end a few cm ahead).
pub fn cut_loops(
    points: &[Vec3],
    clearance: &[f64],
    obstacles: &[Superquadric],
    d0: f64,
) -> (Vec<Vec3>, Vec<f64>) {
    let n = points.len();
    let mut s = vec![0.0; n];
    for k in 1..n {
        s[k] = s[k - 1] + (points[k] - points[k - 1]).norm();
    }
    let (mut out, mut clr) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut i = 0;
    while i < n {
        out.push(points[i]);
        clr.push(clearance.get(i).copied().unwrap_or(f64::INFINITY));
        let back = (i + 2..n.min(i + 4000)).rev().find(|&j| {
            s[j] - s[i] > LOOP_ARC_M && (points[j] - points[i]).norm() <= LOOP_RADIUS_M && {
                let (a, b) = (points[i], points[j]);
                let need = d0.min(
                    clearance
                        .get(i)
                        .copied()
                        .unwrap_or(0.0)
                        .min(clearance.get(j).copied().unwrap_or(0.0)),
                );
                let m = ((b - a).norm() / 0.01).ceil().max(1.0) as usize;
                let across: Vec<Vec3> = (1..m)
                    .map(|k| a + (b - a) * (k as f64 / m as f64))
                    .collect();
                crate::metrics::point_clearances(&across, obstacles)
                    .iter()
                    .all(|&c| c >= need)
            }
        });
        i = back.unwrap_or(i + 1);
    }
    (out, clr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traffic::track_clearance;

    #[test]
    fn a_path_that_dithers_in_place_is_cut_and_a_plain_one_kept() {
        let obstacles: Vec<Superquadric> = Vec::new();
        let line: Vec<Vec3> = (0..50)
            .map(|k| Vec3::new(0.1 * k as f64, 0.0, 0.0))
            .collect();
        let c = vec![1.0; line.len()];
        assert_eq!(cut_loops(&line, &c, &obstacles, 0.5).0, line);
        // a U-turn wider than the loop radius is no loop
        let mut u = line.clone();
        u.extend((0..50).rev().map(|k| Vec3::new(0.1 * k as f64, 1.0, 0.0)));
        let c = vec![1.0; u.len()];
        assert_eq!(cut_loops(&u, &c, &obstacles, 0.5).0, u);
        // 5 m on, 300 steps of ±5 cm back and forth drifting 1 mm each, 5 m on
        let mut d: Vec<Vec3> = (0..50)
            .map(|k| Vec3::new(0.1 * k as f64, 0.0, 0.0))
            .collect();
        for k in 0..300 {
            let x = 5.0 + if k % 2 == 0 { 0.05 } else { -0.05 };
            d.push(Vec3::new(x, 0.001 * k as f64, 0.0));
        }
        d.extend((1..50).map(|k| Vec3::new(5.0 + 0.1 * k as f64, 0.3, 0.0)));
        let c = vec![1.0; d.len()];
        let (cut, cc) = cut_loops(&d, &c, &obstacles, 0.5);
        assert_eq!(cut.len(), cc.len());
        let arc: f64 = cut.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!(
            cut.len() < 120 && arc < 11.0,
            "{} points, {arc:.2} m",
            cut.len()
        );
        assert_eq!(cut.first(), d.first());
        assert_eq!(cut.last(), d.last());
        // no step of the cut path is longer than the loop radius or the path's own steps
        assert!(cut.windows(2).all(|w| (w[1] - w[0]).norm() <= 0.3));
    }

    fn open_field(goal: Vec2) -> MovingField {
        MovingField::new(
            Vec::new(),
            goal,
            &PlannerConfig::default(),
            MovingConfig::default(),
        )
        .unwrap()
    }

    /// Flies re-plans kinematically: every slot of 0.2 s the boat re-plans and moves along the
    /// plan's first 0.2 s (the plan's own speed). Returns the flown track and the re-plans.
    fn fly(
        field: MovingField,
        start: Vec2,
        aim: Vec2,
        traffic: &[Traffic],
        limit: f64,
    ) -> (Vec<(f64, Vec2)>, Vec<Replan>) {
        let mut rp = Replanner::new(field);
        let (mut p, mut v, mut t) = (start, [0.0, 0.0], 0.0);
        let mut track = vec![(0.0, p)];
        let mut plans = Vec::new();
        while t < limit && (p[0] - aim[0]).hypot(p[1] - aim[1]) > 0.5 {
            let plan = rp.replan(p, v, aim, &snapshot(traffic, t, false));
            let slot = 0.2;
            let q = plan.position_at(slot);
            v = [(q[0] - p[0]) / slot, (q[1] - p[1]) / slot];
            p = q;
            t += slot;
            track.push((t, p));
            plans.push(plan);
        }
        (track, plans)
    }

    fn vessel(center: Vec2, r: f64, v: Vec2) -> Traffic {
        round_vessel(center, v, r)
    }

    #[test]
    fn relative_normal_velocity_vanishes_on_the_band() {
        let f = open_field([40.0, 0.0]);
        let ship = vessel([20.0, 0.0], 3.0, [-1.0, 0.3]);
        let mut memo = MovingMemo::default();
        let mut s = MovingSample::default();
        let mut checked = 0;
        for k in 0..72 {
            let a = f64::from(k) * std::f64::consts::PI / 36.0;
            // Find the band radius along this ray by bisection on h = 1.
            let (mut lo, mut hi) = (3.0, 20.0);
            for _ in 0..60 {
                let r = 0.5 * (lo + hi);
                let p = [20.0 + r * a.cos(), r * a.sin()];
                f.sample(
                    p,
                    0.0,
                    [40.0, 0.0],
                    std::slice::from_ref(&ship),
                    &[],
                    &mut memo,
                    &mut s,
                );
                if s.vessels[0].h > 1.0 {
                    hi = r;
                } else {
                    lo = r;
                }
            }
            let p = [20.0 + lo * a.cos(), lo * a.sin()];
            f.sample(
                p,
                0.0,
                [40.0, 0.0],
                std::slice::from_ref(&ship),
                &[],
                &mut memo,
                &mut s,
            );
            let c = s.vessels[0];
            if !c.active {
                continue;
            }
            checked += 1;
            let rel = c.velocity - c.vessel_velocity;
            assert!(
                c.normal.dot(&rel).abs() < 1e-6,
                "angle {a}: {}",
                c.normal.dot(&rel)
            );
        }
        assert!(checked > 10, "{checked}");
    }

    #[test]
    fn head_on_passes_port_to_port() {
        // Reciprocal courses (ours north at 1 m/s, the other south at 1 m/s, 0.3 m to our
        // starboard), so that the flow alone would turn to port and pass it starboard to
        // starboard: with the rules we turn to starboard and pass port to port.
        let ship = vessel([30.0, 0.3], 2.0, [-1.0, 0.0]);
        for colreg in [true, false] {
            let cfg = MovingConfig {
                colreg,
                ..MovingConfig::default()
            };
            let field =
                MovingField::new(Vec::new(), [40.0, 0.0], &PlannerConfig::default(), cfg).unwrap();
            let (track, plans) = fly(
                field,
                [0.0, 0.0],
                [40.0, 0.0],
                std::slice::from_ref(&ship),
                90.0,
            );
            let (d, t) = track_clearance(&track, &ship).unwrap();
            let end = track.last().unwrap().1;
            assert!(
                (end[0] - 40.0).hypot(end[1]) <= 0.5,
                "colreg {colreg}: did not arrive {end:?}"
            );
            assert!(d >= 0.5, "colreg {colreg}: clearance {d} at {t}");
            assert_eq!(plans[0].encounters[0], Encounter::HeadOn);
            // Side at the closest approach: our y relative to the vessel's.
            let p = track
                .iter()
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .unwrap()
                .1;
            let side = p[1] - ship.position_at(t)[1];
            if colreg {
                assert!(side > 0.0, "passed on its starboard side: {side}");
            } else {
                assert!(side < 0.0, "the flow's own side is to port here: {side}");
            }
        }
    }

    #[test]
    fn crossing_from_starboard_passes_astern() {
        // It crosses from our starboard bow westwards on a collision course: we give way and
        // pass astern of it (east of it when we cross its track x = 20).
        let ship = vessel([20.0, 20.0], 2.0, [0.0, -1.0]);
        let (track, plans) = fly(
            open_field([40.0, 0.0]),
            [0.0, 0.0],
            [40.0, 0.0],
            std::slice::from_ref(&ship),
            90.0,
        );
        assert_eq!(plans[0].encounters[0], Encounter::CrossingGiveWay);
        let (d, t) = track_clearance(&track, &ship).unwrap();
        assert!(d >= 0.5, "clearance {d} at {t}");
        let cross = track
            .windows(2)
            .find(|w| w[0].1[0] < 20.0 && w[1].1[0] >= 20.0)
            .unwrap()[1];
        let other = ship.position_at(cross.0);
        assert!(
            cross.1[1] > other[1],
            "crossed ahead of it: ours {:?}, its {other:?}",
            cross.1
        );
        let end = track.last().unwrap().1;
        assert!((end[0] - 40.0).hypot(end[1]) <= 0.5, "{end:?}");
    }

    #[test]
    fn overtaking_and_stand_on_keep_clear() {
        // A slower vessel ahead on our course (we overtake), one crossing from port (we stand on,
        // but avoid it all the same), one overtaking us.
        let cases = [
            (vessel([12.0, 0.2], 2.0, [0.4, 0.0]), Encounter::Overtaking),
            (
                vessel([20.0, -20.0], 2.0, [0.0, 1.0]),
                Encounter::CrossingStandOn,
            ),
        ];
        for (ship, enc) in cases {
            let (track, plans) = fly(
                open_field([40.0, 0.0]),
                [0.0, 0.0],
                [40.0, 0.0],
                std::slice::from_ref(&ship),
                120.0,
            );
            assert_eq!(plans[0].encounters[0], enc);
            let (d, t) = track_clearance(&track, &ship).unwrap();
            assert!(d >= 0.5, "{enc:?}: clearance {d} at {t}");
            let end = track.last().unwrap().1;
            assert!((end[0] - 40.0).hypot(end[1]) <= 0.5, "{enc:?}: {end:?}");
        }
    }

    /// The paper's scene (Table 2) with three vessels crossing the boat's way.
    pub(crate) fn paper_with_traffic() -> (MovingField, Vec<Traffic>) {
        let sc = crate::scenario::Scenario::from_toml_str(
            include_str!("../../scenarios/paper-table2.toml"),
            "paper",
        )
        .unwrap();
        let field = MovingField::new(
            sc.superquadrics(),
            [40.0, 40.0],
            &sc.planner,
            MovingConfig::default(),
        )
        .unwrap();
        let ships = vec![
            vessel([14.0, 24.0], 1.5, [0.0, -0.6]),
            vessel([38.0, 24.0], 1.5, [-0.5, 0.0]),
            vessel([26.0, 44.0], 1.5, [0.0, -0.5]),
        ];
        (field, ships)
    }

    #[test]
    fn paper_scene_with_three_vessels() {
        let (field, ships) = paper_with_traffic();
        let obstacles = field.fixed().obstacles().to_vec();
        let (track, plans) = fly(field, [0.0, 0.0], [40.0, 40.0], &ships, 200.0);
        let end = track.last().unwrap().1;
        assert!(
            (end[0] - 40.0).hypot(end[1] - 40.0) <= 0.5,
            "{end:?} after {} s",
            track.last().unwrap().0
        );
        for (i, v) in ships.iter().enumerate() {
            let (d, t) = track_clearance(&track, v).unwrap();
            eprintln!("vessel {i}: least distance {d:.2} m at {t:.1} s");
            assert!(d >= 0.5, "vessel {i}: {d} at {t}");
        }
        let fixed = track
            .iter()
            .map(|(_, p)| {
                crate::metrics::clearance(&obstacles, &Vec3::new(p[0], p[1], 0.0), &mut Vec::new())
            })
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "static clearance {fixed:.3} m, {} re-plans, arrived at {:.1} s",
            plans.len(),
            track.last().unwrap().0
        );
        assert!(fixed >= 0.5 - 1e-3, "{fixed}");
    }

    #[test]
    fn every_plan_keeps_d0_in_space_time() {
        // A plan's own points, checked with the vessel's motion between them.
        let ships = [
            vessel([25.0, 15.0], 2.5, [0.0, -0.9]),
            vessel([35.0, -2.0], 2.0, [-0.8, 0.1]),
        ];
        let (_, plans) = fly(
            open_field([40.0, 0.0]),
            [0.0, 0.0],
            [40.0, 0.0],
            &ships,
            120.0,
        );
        for (k, plan) in plans.iter().enumerate() {
            let tr: Vec<(f64, Vec2)> = plan
                .times
                .iter()
                .copied()
                .zip(plan.points.iter().copied())
                .collect();
            let now = snapshot(&ships, 0.2 * k as f64, false);
            for (i, v) in now.iter().enumerate() {
                let (d, _) = track_clearance(&tr, v).unwrap();
                assert!(d >= 0.5 - 1e-6, "plan {k} vessel {i}: {d}");
            }
        }
    }

    #[test]
    fn keyed_state_follows_each_vessel_when_another_drops_out() {
        // A far vessel first, then a ferry met head-on (its starboard alteration latches).
        let far = vessel([-60.0, 80.0], 2.0, [0.0, 0.5]);
        let ferry = vessel([30.0, 0.3], 2.0, [-1.0, 0.0]);
        let mut rp = Replanner::new(open_field([40.0, 0.0]));
        let both = [far.clone(), ferry.clone()];
        rp.replan_keyed([0.0, 0.0], [1.0, 0.0], [40.0, 0.0], &both, &[7, 9]);
        assert_eq!(rp.latched, vec![false, true]);
        let (side, warm) = (rp.memo.sides[1], rp.memo.warm[1]);
        // The far vessel's track is dropped: the ferry is index 0 now, its state goes with it.
        rp.rekey(&[9]);
        assert_eq!(rp.latched, vec![true]);
        assert_eq!((rp.memo.sides[0], rp.memo.warm[0]), (side, warm));
        // A new vessel heard before it: fresh state for the new one, the ferry's kept.
        rp.rekey(&[5, 9]);
        assert_eq!(rp.latched, vec![false, true]);
        assert_eq!((rp.memo.sides[0], rp.memo.warm[0]), (0, None));
        assert_eq!(rp.memo.sides[1], side);
        // By index (no keys) the ferry would have taken the far vessel's state.
        let mut by_index = Replanner::new(open_field([40.0, 0.0]));
        by_index.replan([0.0, 0.0], [1.0, 0.0], [40.0, 0.0], &both);
        by_index.latched.truncate(1);
        assert_eq!(by_index.latched, vec![false]);
        // Keyed re-plans go on as before with the ferry alone.
        let plan = rp.replan_keyed([0.0, 0.0], [1.0, 0.0], [40.0, 0.0], &[ferry], &[9]);
        assert_eq!(plan.encounters[0], Encounter::HeadOn);
        assert_eq!(rp.latched, vec![true]);
    }
}
