//! Guidance: from the planner's flow (or LOS following of the planned path) to the desired
//! force and moment `T_d = [X N, Y N, N N·m]` that the allocation (eq 14) distributes.
//!
//! **Desired velocity.** [`GuidanceLaw::Flow`]: the disturbed velocity `v̄ = P̄ v_T` of the
//! artificial fluid (eq 43) at the boat's position, rescaled to the cruise speed `U`.
//! [`GuidanceLaw::Los`]: line-of-sight following of the planned polyline (Fossen 2011, §10.3.2),
//! course `χ_d = χ_path - atan(e/Δ)` with cross-track error `e` (m, positive to starboard of the
//! path) and lookahead `Δ` (m), at speed `U`. In both, the speed is ramped down linearly inside
//! `arrival_radius` of the goal so the boat stops there instead of orbiting it, and in tight
//! passages: by the factor `clamp(c / slow_clearance, min_speed_factor, 1)`, `c` the clearance
//! (flow: at the boat; LOS: of the planned path just ahead), since the tracking error of a boat
//! that cannot push sideways grows with its speed.
//!
//! **From velocity to heading and surge.** The desired velocity is over ground (NED). With a
//! known current `V_c` the boat must make `w = v_d - V_c` through the water: the desired heading
//! is `ψ_d = atan2(w_E, w_N)` and the desired surge speed through the water
//! `u_d = ‖w‖·max(cos(ψ_d - ψ), 0)` (no thrust towards a goal behind the boat).
//!
//! **Loops** (model-based, on the vessel's own `M`, `D`, eqs 11-12):
//! - speed: `X = d11 u_d - m22 v_r r + m11 k_u (u_d - u_r)`, so `u̇_r = k_u (u_d - u_r)` with the
//!   surge loop bandwidth `k_u` (1/s);
//! - heading: `N = d33 r + (m22 - m11) u_r v_r + m33 (ω² e_ψ + 2ζω (r_d - r))`,
//!   `e_ψ = wrap(ψ_d - ψ)`, so the heading error obeys `ë + 2ζω ė + ω² e = 0` (for slowly
//!   varying `r_d`) with natural frequency `ω` (rad/s) and damping ratio `ζ`. The desired yaw rate
//!   `r_d` is a feed-forward of the course's turning: the change of the desired course between the
//!   boat and a point `preview` metres ahead along it, times the speed (`r_d = U·κ`, κ the
//!   curvature of the streamline or path); without it the boat lags the curve by about
//!   `2ζ/ω` seconds;
//! - sway: `Y = 0` (the paper's thrusters cannot push sideways, eq 13).
//!
//! The loops assume no saturation; the allocation's limits and the fitting's levels make them
//! approximate, the closed-loop tests check the result.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, Error};
use crate::vessel::{wrap_angle, VesselParams, VesselState};

/// Which desired velocity the guidance tracks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum GuidanceLaw {
    /// The artificial fluid's disturbed velocity at the boat (eq 43). The default.
    #[default]
    #[serde(rename = "flow")]
    Flow,
    /// Line-of-sight following of the planned path.
    #[serde(rename = "los")]
    Los,
}

impl std::str::FromStr for GuidanceLaw {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "flow" => Ok(Self::Flow),
            "los" => Ok(Self::Los),
            _ => Err(Error::Unknown {
                what: "control".into(),
                value: s.into(),
                expected: "flow, los".into(),
            }),
        }
    }
}

/// Gains and settings of the guidance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuidanceGains {
    /// Flow or LOS.
    pub law: GuidanceLaw,
    /// Cruise speed `U`, m/s. `None`: the planner's flow speed `C`.
    pub speed: Option<f64>,
    /// Surge loop bandwidth `k_u`, 1/s.
    pub speed_gain: f64,
    /// Heading loop natural frequency `ω`, rad/s.
    pub heading_omega: f64,
    /// Heading loop damping ratio `ζ`.
    pub heading_zeta: f64,
    /// Radius around the goal inside which the speed ramps down to 0, m.
    pub arrival_radius: f64,
    /// LOS lookahead distance `Δ`, m.
    pub lookahead: f64,
    /// Whether the known current is compensated (feed-forward).
    pub current_feedforward: bool,
    /// Preview distance for the yaw-rate feed-forward, m (0: no feed-forward).
    pub preview: f64,
    /// Clearance below which the speed is reduced, m (0: never).
    pub slow_clearance: f64,
    /// Smallest speed factor of that reduction, in (0, 1].
    pub min_speed_factor: f64,
    /// Lookahead time `T_Δ`: the LOS lookahead is `Δ = T_Δ·U` within `[min_lookahead,
    /// lookahead]`, s.
    pub lookahead_time: f64,
    /// Smallest LOS lookahead `Δ_min`, m.
    pub min_lookahead: f64,
    /// Heading error at and beyond which the boat turns on the spot (no surge), rad. (The
    /// simulation's law lowers it for a vessel with a large turn radius: [`spot_turn_angle`].)
    pub spot_turn: f64,
    /// Flow guidance: clearance (of the boat and of the path ahead) beyond which the boat may
    /// follow the flow's direction instead of holding the planned path, m.
    pub far_clearance: f64,
    /// Distance from the planned path beyond which the boat re-plans from where it is, m.
    pub replan_deviation: f64,
    /// Whether the planner's dead ends and chatter are cut out of the tracked path
    /// ([`cut_detours`]).
    #[serde(default = "yes")]
    pub cut_detours: bool,
    /// Whether a sharp turn at the end of a leg that runs at an obstacle is a cusp
    /// ([`KINK_TURN`]). Off by default (a tracker that stops short of a cusp and cuts to the
    /// leg after it, as the bridge's thruster control does, comes closer for it); the
    /// simulation's law ([`crate::sim::SimConfig::new`]), which stops at the cusp and turns on
    /// the spot there, switches it on.
    #[serde(default)]
    pub kink_cusps: bool,
    /// The speed schedule's vessel shares and design stopping distance.
    pub schedule: crate::safety::ScheduleParams,
}

impl Default for GuidanceGains {
    /// Flow guidance at the planner speed, `k_u = 1 /s`, `ω = 2.5 rad/s`, `ζ = 0.9`, arrival
    /// radius 2 m, lookahead `Δ = 1.5 s × U` within 0.6-2 m, current feed-forward on, preview
    /// 0.4 m, slow below 0.8 m of clearance down to 50 % of the speed, turn on the spot beyond
    /// 0.4 rad (23°) of heading error, flow direction only beyond 2.5 m of clearance, re-plan
    /// beyond 0.5 m off the path, dead ends and chatter cut out of the path, the default schedule
    /// shares.
    fn default() -> Self {
        Self {
            law: GuidanceLaw::Flow,
            speed: None,
            speed_gain: 1.0,
            heading_omega: 2.5,
            heading_zeta: 0.9,
            arrival_radius: 2.0,
            lookahead: 2.0,
            current_feedforward: true,
            preview: 0.4,
            slow_clearance: 0.8,
            min_speed_factor: 0.5,
            lookahead_time: 1.5,
            min_lookahead: 0.6,
            spot_turn: 0.4,
            far_clearance: 2.5,
            replan_deviation: 0.5,
            cut_detours: true,
            kink_cusps: false,
            schedule: crate::safety::ScheduleParams::default(),
        }
    }
}

fn yes() -> bool {
    true
}

impl GuidanceGains {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(u) = self.speed {
            check_positive(|| "guidance.speed U (m/s)".into(), u)?;
        }
        check_positive(|| "guidance.speed_gain k_u (1/s)".into(), self.speed_gain)?;
        check_positive(
            || "guidance.heading_omega ω (rad/s)".into(),
            self.heading_omega,
        )?;
        check_positive(|| "guidance.heading_zeta ζ".into(), self.heading_zeta)?;
        check_positive(|| "guidance.arrival_radius (m)".into(), self.arrival_radius)?;
        check_positive(|| "guidance.lookahead Δ (m)".into(), self.lookahead)?;
        check_positive(
            || "guidance.lookahead_time T_Δ (s)".into(),
            self.lookahead_time,
        )?;
        check_positive(
            || "guidance.min_lookahead Δ_min (m)".into(),
            self.min_lookahead,
        )?;
        check_positive(|| "guidance.spot_turn (rad)".into(), self.spot_turn)?;
        check_positive(|| "guidance.far_clearance (m)".into(), self.far_clearance)?;
        check_positive(
            || "guidance.replan_deviation (m)".into(),
            self.replan_deviation,
        )?;
        self.schedule.validate()?;
        for (what, v) in [
            ("guidance.preview (m)", self.preview),
            ("guidance.slow_clearance (m)", self.slow_clearance),
        ] {
            crate::error::check_finite(|| what.into(), v)?;
            if v < 0.0 {
                return Err(Error::OutOfRange {
                    what: what.into(),
                    value: v,
                    expected: "≥ 0".into(),
                });
            }
        }
        if !(self.min_speed_factor > 0.0 && self.min_speed_factor <= 1.0) {
            return Err(Error::OutOfRange {
                what: "guidance.min_speed_factor".into(),
                value: self.min_speed_factor,
                expected: "in (0, 1]".into(),
            });
        }
        Ok(())
    }
}

/// What the guidance computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GuidanceOutput {
    /// Desired generalized force `T_d = [X N, Y N, N N·m]`.
    pub td: [f64; 3],
    /// Desired heading `ψ_d`, rad.
    pub heading: f64,
    /// Desired surge speed through the water `u_d`, m/s.
    pub surge: f64,
}

/// Speed factor in tight passages: `clamp(clearance / slow_clearance, min_factor, 1)` (1 when
/// `slow_clearance` is 0).
pub fn clearance_factor(clearance: f64, g: &GuidanceGains) -> f64 {
    if g.slow_clearance <= 0.0 || !clearance.is_finite() {
        return 1.0;
    }
    (clearance / g.slow_clearance).clamp(g.min_speed_factor, 1.0)
}

/// Speed factor of the arrival ramp: `min(1, d / radius)`.
pub fn arrival_ramp(distance_to_goal: f64, radius: f64) -> f64 {
    (distance_to_goal / radius).clamp(0.0, 1.0)
}

/// Desired force and moment to track the over-ground velocity `desired_ned` (`[N, E]` m/s) in
/// the current `current_ned` (m/s), for the vessel `p` in state `s` (see the module docs for
/// the loops), with the yaw-rate feed-forward `yaw_rate_ff` (`r_d`, rad/s). A zero desired
/// velocity holds the present heading and stops the boat.
pub fn desired_force(
    p: &VesselParams,
    g: &GuidanceGains,
    s: &VesselState,
    desired_ned: [f64; 2],
    current_ned: [f64; 2],
    yaw_rate_ff: f64,
) -> GuidanceOutput {
    let psi = s.eta[2];
    let c = if g.current_feedforward {
        current_ned
    } else {
        [0.0; 2]
    };
    let w = [desired_ned[0] - c[0], desired_ned[1] - c[1]];
    let speed = w[0].hypot(w[1]);
    let heading = if speed > 1e-9 { w[1].atan2(w[0]) } else { psi };
    let e = wrap_angle(heading - psi);
    let u_d = speed * e.cos().max(0.0);
    loops(p, g, s, c, heading, u_d, yaw_rate_ff)
}

/// The surge and heading loops (module docs) for heading `heading` (rad) and surge speed
/// through the water `u_d` (m/s), in the feed-forward current `c` (m/s).
fn loops(
    p: &VesselParams,
    g: &GuidanceGains,
    s: &VesselState,
    c: [f64; 2],
    heading: f64,
    u_d: f64,
    yaw_rate_ff: f64,
) -> GuidanceOutput {
    let [u, v, r] = s.nu;
    let psi = s.eta[2];
    let e = wrap_angle(heading - psi);
    // Velocity through the water (the real current, which the dynamics use, is the feed-forward
    // one when it is on).
    let (sn, cs) = psi.sin_cos();
    let ur = u - (cs * c[0] + sn * c[1]);
    let vr = v - (-sn * c[0] + cs * c[1]);
    let x = p.d11 * u_d - p.m22 * vr * r + p.m11 * g.speed_gain * (u_d - ur);
    let om = heading_omega(p, g);
    let n = p.d33 * r
        + (p.m22 - p.m11) * ur * vr
        + p.m33 * (om * om * e + 2.0 * g.heading_zeta * om * (yaw_rate_ff - r));
    // Sway (only a vessel with a side thruster can act on it; eq 13's layout has no Y row):
    // the drift through the water damped, `v̇_r = -k_u v_r`.
    let y = -p.m22 * g.speed_gain * vr;
    GuidanceOutput {
        td: [x, y, n],
        heading,
        surge: u_d,
    }
}

/// The heading loop's natural frequency for vessel `p`: `ω` of the gains, but no more than
/// `sqrt(N_max / (m33 · 0.25 rad))`, so that a heading error of a quarter radian asks for no
/// more than the largest yaw moment the thrusters give ([`crate::safety::Capability`]): a
/// saturated heading loop overshoots. Otter (paper layout): 2.63 rad/s; CyberShip II:
/// 0.56 rad/s.
pub fn heading_omega(p: &VesselParams, g: &GuidanceGains) -> f64 {
    let cap = crate::safety::Capability::of(p);
    g.heading_omega.min((cap.max_yaw / (p.m33 * 0.25)).sqrt())
}

/// Path-following force: course over ground `course` (rad) at speed `speed` (m/s) in the
/// current `current_ned`, with the yaw-rate feed-forward `yaw_rate_ff` (rad/s).
///
/// The heading is the course through the water less the measured drift angle
/// `β = atan2(v_r, u_r)` (sway through the water makes a boat's course differ from its
/// heading in a turn; clamped to ±0.5 rad and only above 0.1 m/s of surge). The surge speed is
/// `speed` scaled by `clamp((cos e - cos e_s)/(1 - cos e_s), 0, 1)`, `e` the heading error and
/// `e_s` [`GuidanceGains::spot_turn`]: beyond `e_s` the boat turns on the spot (differential
/// thrust) before it moves on, held over ground (see below). At zero speed the heading turns
/// to `course` itself and the boat is held over ground as in a spot turn.
pub fn track_force(
    p: &VesselParams,
    g: &GuidanceGains,
    s: &VesselState,
    course: f64,
    speed: f64,
    current_ned: [f64; 2],
    yaw_rate_ff: f64,
) -> GuidanceOutput {
    let psi = s.eta[2];
    let c = if g.current_feedforward {
        current_ned
    } else {
        [0.0; 2]
    };
    let (sc, cc) = course.sin_cos();
    let w = [speed * cc - c[0], speed * sc - c[1]];
    let ws = w[0].hypot(w[1]);
    // (At zero speed: the heading `course` itself, the boat held over ground below.)
    let chi_w = if ws > 1e-6 && speed > 1e-9 {
        w[1].atan2(w[0])
    } else {
        course
    };
    let (sn, cs) = psi.sin_cos();
    let ur = s.nu[0] - (cs * c[0] + sn * c[1]);
    let vr = s.nu[1] - (-sn * c[0] + cs * c[1]);
    let beta = if ur > 0.1 {
        vr.atan2(ur).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let heading = chi_w - beta;
    let e = wrap_angle(heading - psi);
    let ce = g.spot_turn.min(std::f64::consts::PI).cos();
    let f = if speed > 1e-9 {
        ((e.cos() - ce) / (1.0 - ce)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut out = loops(p, g, s, c, heading, ws * f, yaw_rate_ff);
    if f == 0.0 {
        // Turning on the spot: held over ground, not only in the water (a turn that drifts
        // drifts towards whatever made the path turn, and a current sets the boat on): the
        // speeds over ground `u`, `v` brought to 0 within `1/(5 k_u)` (eq 11 with the current,
        // as in [`crate::safety::brake_force`]; `Y` only for a vessel with a side thruster).
        let (uc, vc) = (s.nu[0] - ur, s.nu[1] - vr);
        let (u, v, r) = (s.nu[0], s.nu[1], s.nu[2]);
        let k = 5.0 * g.speed_gain;
        out.td[0] = p.m11 * (-k * u - r * vc) - p.m22 * vr * r + p.d11 * ur;
        out.td[1] = p.m22 * (-k * v + r * uc) + p.m11 * ur * r + p.d22 * vr;
    }
    out
}

/// The heading error beyond which a vessel with the speed schedule `sched` turns on the spot,
/// rad: [`GuidanceGains::spot_turn`] `e_s`, but no more than `acos(1 - δ/R)` with the turn
/// radius at cruise `R = U_c / r_t` (m) and the drift `δ` (m) a turn under way may cost. A boat
/// that turns through `e` at cruise at its usable turn rate `r_t` flies an arc of radius `R`
/// and ends up `R (1 - cos e)` off the line of its new course, on the outside of the turn; a
/// hull with a large turn radius (CyberShip II: 4.6 m, with `δ` = 0.25 m turns on the spot
/// beyond 0.33 rad) had better stop and turn. For the Otter (`R` = 1.2 m: 0.67 rad) the gain's
/// 0.4 rad stays.
pub fn spot_turn_angle(g: &GuidanceGains, sched: &crate::safety::SpeedSchedule, drift: f64) -> f64 {
    let radius = sched.cruise / sched.turn_rate.max(1e-9);
    g.spot_turn
        .min((1.0 - drift / radius.max(1e-9)).max(-1.0).acos())
}

/// Turn within ±0.5 m beyond which a corner at the end of a leg that runs at an obstacle is a
/// cusp ([`TrackedPath`]), rad.
pub const KINK_TURN: f64 = std::f64::consts::FRAC_PI_4;

/// Fall of clearance per metre of path (over the last 0.5 m) beyond which a leg runs at an
/// obstacle ([`KINK_TURN`]).
pub const KINK_APPROACH: f64 = 0.5;

/// Half-window of the curvature that the speed limit `U_lim = min(U_c, r_t/|κ|)` of a
/// [`TrackedPath`] is taken over, per metre of the vessel's turn radius at cruise
/// `R = U_c / r_t` (m/m; never less than the 0.5 m of [`TrackedPath::curvature`]). A hull whose
/// turn radius is several metres does not fly a kink of the path: its lookahead (at least
/// `0.3 R` near walls, [`crate::sim`]) rounds it over a few metres, so the speed it needs there
/// is the one of the curvature averaged over about that length, not of the kink itself.
/// CyberShip II: `R` = 4.6 m, window ±0.92 m; the Otter (`R` = 1.2 m) keeps ±0.5 m, unchanged
/// (for any Otter cruise below 2.15 m/s).
pub const LIMIT_WINDOW_PER_RADIUS: f64 = 0.2;

/// A planned path prepared for tracking: points, arc length, clearance, curvature and the
/// speed each point allows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackedPath {
    /// Points `[x, y]`, m (NED).
    pub points: Vec<[f64; 2]>,
    /// Arc length at each point, m.
    pub s: Vec<f64>,
    /// Clearance of each point, m.
    pub clearance: Vec<f64>,
    /// Signed curvature `κ = dχ/ds` at each point (positive turning to starboard), 1/m,
    /// averaged over a window of about 0.5 m (the streamline's steps are short and can zig-zag
    /// in a band).
    pub curvature: Vec<f64>,
    /// Speed allowed at each point ([`crate::safety::SpeedSchedule::limit`]; 0 at the end and
    /// at cusps, where the path turns by more than a right angle within ±0.5 m), m/s.
    pub limit: Vec<f64>,
    /// Cusps: points where the path turns by more than a right angle within ±0.5 m.
    pub cusp: Vec<bool>,
    /// Whether the path ends at the goal (a stalled plan ends where it stalled).
    pub reaches_goal: bool,
}

/// Where the boat is relative to a [`TrackedPath`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Segment index (points `k`, `k + 1`).
    pub segment: usize,
    /// Arc length of the nearest point, m.
    pub s: f64,
    /// Cross-track error, m, positive to starboard of the path.
    pub cross_track: f64,
    /// Course of the segment, rad.
    pub course: f64,
}

impl TrackedPath {
    /// Prepares `points` (with their `clearance`, m) for the schedule `sched` and gains `g`.
    pub fn new(
        points: Vec<[f64; 2]>,
        clearance: Vec<f64>,
        reaches_goal: bool,
        sched: &crate::safety::SpeedSchedule,
        g: &GuidanceGains,
    ) -> Self {
        let n = points.len();
        let mut s = vec![0.0; n];
        for k in 1..n {
            s[k] =
                s[k - 1] + (points[k][0] - points[k - 1][0]).hypot(points[k][1] - points[k - 1][1]);
        }
        let mut path = Self {
            points,
            s,
            clearance,
            curvature: vec![0.0; n],
            limit: Vec::new(),
            cusp: vec![false; n],
            reaches_goal,
        };
        // Curvature at each point from the triangle of the path's points `w` m before and after
        // it (κ = 2θ/(|AB| + |BC|), θ the turn at B): a kink of θ counts as θ over 2w, and the
        // streamline's short zig-zags within a band average out.
        let w = 0.5;
        let mut cusp = std::mem::take(&mut path.cusp);
        let mut turn = vec![0.0_f64; n];
        for k in 1..n.saturating_sub(1) {
            if let Some((th, kappa)) = path.turn_within(k, w) {
                path.curvature[k] = kappa;
                // A turn of more than a right angle within ±w (a trap's dead end, the way back
                // out of it) is a cusp: the boat stops there and turns on the spot.
                cusp[k] = th.abs() > std::f64::consts::FRAC_PI_2;
                // So is a sharp turn (more than `KINK_TURN`) at the end of a leg that runs at an
                // obstacle (its clearance falls by more than `KINK_APPROACH` m per m over the
                // last `w`) close to it (within `slow_clearance`): a boat that rounds it
                // overshoots towards the obstacle.
                if g.kink_cusps
                    && !cusp[k]
                    && th.abs() > KINK_TURN
                    && path.clearance[k] < g.slow_clearance
                {
                    let mut j = k;
                    while j > 0 && path.s[j] > path.s[k] - w {
                        j -= 1;
                    }
                    let ds = path.s[k] - path.s[j];
                    cusp[k] =
                        ds > 1e-9 && (path.clearance[j] - path.clearance[k]) / ds > KINK_APPROACH;
                }
                // The turn at the point itself, between its two segments.
                let (p0, b, p2) = (path.points[k - 1], path.points[k], path.points[k + 1]);
                turn[k] = wrap_angle(
                    (p2[1] - b[1]).atan2(p2[0] - b[0]) - (b[1] - p0[1]).atan2(b[0] - p0[0]),
                )
                .abs();
            }
        }
        // Of a run of neighbouring cusp points only the one with the sharpest turn between its
        // own two segments is the cusp (the dead end itself).
        let mut k = 0;
        while k < n {
            if !cusp[k] {
                k += 1;
                continue;
            }
            let mut end = k;
            while end + 1 < n && cusp[end + 1] {
                end += 1;
            }
            let best = (k..=end)
                .max_by(|&a, &b| turn[a].total_cmp(&turn[b]))
                .unwrap_or(k);
            for (j, c) in cusp.iter_mut().enumerate().take(end + 1).skip(k) {
                *c = j == best;
            }
            k = end + 1;
        }
        // The speed limit's curvature over `±w_l`, `w_l = max(w, LIMIT_WINDOW_PER_RADIUS · R)`
        // with the turn radius at cruise `R = U_c / r_t` (see [`LIMIT_WINDOW_PER_RADIUS`]).
        let radius = sched.cruise / sched.turn_rate.max(1e-9);
        let w_l = w.max(LIMIT_WINDOW_PER_RADIUS * radius);
        let limit_curvature = |k: usize| {
            if w_l > w {
                path.turn_within(k, w_l).map_or(0.0, |(_, kappa)| kappa)
            } else {
                path.curvature[k]
            }
        };
        let mut limit: Vec<f64> = (0..n)
            .map(|k| {
                if cusp[k] {
                    0.0
                } else {
                    sched.limit(limit_curvature(k), clearance_factor(path.clearance[k], g))
                }
            })
            .collect();
        if let Some(l) = limit.last_mut() {
            *l = 0.0;
        }
        path.limit = limit;
        path.cusp = cusp;
        path
    }

    /// The turn `θ` (rad, positive to starboard) at point `k` between the path's points `w` m
    /// before and after it (along the path), and the curvature `κ = 2θ/(|AB| + |BC|)` (1/m) of
    /// that triangle `A B C`; `None` where either side is shorter than 1 nm (the ends).
    fn turn_within(&self, k: usize, w: f64) -> Option<(f64, f64)> {
        let b = self.points[k];
        let a = self.at(k, self.s[k] - w);
        let c = self.at(k, self.s[k] + w);
        let (l1, l2) = (
            (b[0] - a[0]).hypot(b[1] - a[1]),
            (c[0] - b[0]).hypot(c[1] - b[1]),
        );
        (l1 > 1e-9 && l2 > 1e-9).then(|| {
            let th =
                wrap_angle((c[1] - b[1]).atan2(c[0] - b[0]) - (b[1] - a[1]).atan2(b[0] - a[0]));
            (th, 2.0 * th / (l1 + l2))
        })
    }

    /// The first cusp after segment `k` within `ahead` m of arc length `s_b`, if any.
    pub fn cusp_ahead(&self, k: usize, s_b: f64, ahead: f64) -> Option<usize> {
        (k + 1..self.points.len())
            .take_while(|&j| self.s[j] <= s_b + ahead)
            .find(|&j| self.cusp[j])
    }

    /// Length of the path, m.
    pub fn length(&self) -> f64 {
        self.s.last().copied().unwrap_or(0.0)
    }

    /// The nearest point of the segments from `*segment - 1` up to `window` m ahead of it;
    /// `segment` is updated. `None` for a path of fewer than two points.
    pub fn project(&self, p: [f64; 2], segment: &mut usize, window: f64) -> Option<Projection> {
        let n = self.points.len();
        if n < 2 {
            return None;
        }
        let first = (*segment).min(n - 2).saturating_sub(1);
        let s_end = self.s[first + 1] + window;
        let mut best = (f64::INFINITY, first, 0.0);
        let mut k = first;
        while k < n - 1 && (k == first || self.s[k] <= s_end) {
            let (a, b) = (self.points[k], self.points[k + 1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dist = (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1]);
            if dist < best.0 - 1e-12 {
                best = (dist, k, t);
            }
            k += 1;
        }
        let (dist, k, t) = best;
        *segment = k;
        let sb = self.s[k] + t * (self.s[k + 1] - self.s[k]);
        // The path's course at the projection: the chord over ±0.25 m (the streamline's short
        // steps can kink by a few degrees); the cross-track error is the distance to the
        // nearest point, signed by the side of that course the boat is on.
        let (a, b) = (self.at(k, sb - 0.25), self.at(k, sb + 0.25));
        let chi = (b[1] - a[1]).atan2(b[0] - a[0]);
        let (a, d) = (
            self.points[k],
            [
                self.points[k + 1][0] - self.points[k][0],
                self.points[k + 1][1] - self.points[k][1],
            ],
        );
        let q = [a[0] + t * d[0], a[1] + t * d[1]];
        let side = -(p[0] - q[0]) * chi.sin() + (p[1] - q[1]) * chi.cos();
        Some(Projection {
            segment: k,
            s: sb,
            cross_track: if side >= 0.0 { dist } else { -dist },
            course: chi,
        })
    }

    /// The path's course at arc length `s` (m), searching from segment `k`: the chord over
    /// ±0.25 m, rad.
    pub fn course_at(&self, k: usize, s: f64) -> f64 {
        let (a, b) = (self.at(k, s - 0.25), self.at(k, s + 0.25));
        (b[1] - a[1]).atan2(b[0] - a[0])
    }

    /// The point at arc length `s` (m), clamped to the path, searching from segment `k`.
    pub fn at(&self, mut k: usize, s: f64) -> [f64; 2] {
        let n = self.points.len();
        if n < 2 {
            return self.points.first().copied().unwrap_or([0.0; 2]);
        }
        let s = s.clamp(0.0, self.s[n - 1]);
        k = k.min(n - 2);
        while k > 0 && self.s[k] > s {
            k -= 1;
        }
        while k + 2 < n && self.s[k + 1] < s {
            k += 1;
        }
        let l = self.s[k + 1] - self.s[k];
        let t = if l > 0.0 {
            ((s - self.s[k]) / l).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, b) = (self.points[k], self.points[k + 1]);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The scheduled speed at arc length `s_b` (m) of segment `k`, for a boat at `speed` (m/s):
    /// the least [`crate::safety::SpeedSchedule::reach`] of the points ahead within the
    /// schedule's horizon, and the largest curvature magnitude and least clearance met within
    /// `lookahead` m.
    pub fn schedule(
        &self,
        sched: &crate::safety::SpeedSchedule,
        k: usize,
        s_b: f64,
        speed: f64,
        lookahead: f64,
    ) -> (f64, f64, f64) {
        let horizon = sched.horizon(speed).max(lookahead);
        let mut u = sched.cruise;
        let mut kappa: f64 = 0.0;
        let mut clear = f64::INFINITY;
        for j in (k + 1)..self.points.len() {
            let ahead = self.s[j] - s_b;
            if ahead > horizon {
                break;
            }
            u = u.min(sched.reach(self.limit[j], ahead, speed));
            if ahead <= lookahead {
                kappa = kappa.max(self.curvature[j].abs());
                clear = clear.min(self.clearance[j]);
            }
        }
        (u, kappa, clear)
    }
}

/// Line-of-sight guidance along a polyline `path` (`[x, y]` m, NED).
///
/// `index` is the segment the boat was on (kept monotone: the search only looks ahead, up to
/// `window` segments); it is updated. Returns the desired over-ground velocity `[N, E]` (m/s) at
/// speed `speed` and the cross-track error (m, positive to starboard of the path).
pub fn los_velocity(
    path: &[[f64; 2]],
    index: &mut usize,
    position: [f64; 2],
    lookahead: f64,
    speed: f64,
    window: usize,
) -> ([f64; 2], f64) {
    if path.len() < 2 {
        let goal = path.first().copied().unwrap_or(position);
        let d = [goal[0] - position[0], goal[1] - position[1]];
        let n = d[0].hypot(d[1]);
        return if n > 1e-9 {
            ([speed * d[0] / n, speed * d[1] / n], 0.0)
        } else {
            ([0.0; 2], 0.0)
        };
    }
    let last = path.len() - 2;
    let start = (*index).min(last);
    let mut best = (f64::INFINITY, start, 0.0);
    for k in start..=(start + window).min(last) {
        let (a, b) = (path[k], path[k + 1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((position[0] - a[0]) * d[0] + (position[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + t * d[0], a[1] + t * d[1]];
        let dist = (position[0] - q[0]).hypot(position[1] - q[1]);
        if dist < best.0 - 1e-12 {
            best = (dist, k, t);
        }
    }
    *index = best.1;
    let (a, b) = (path[best.1], path[best.1 + 1]);
    let chi_p = (b[1] - a[1]).atan2(b[0] - a[0]);
    // Cross-track error, positive to starboard (east of a northbound path).
    let e = -(position[0] - a[0]) * chi_p.sin() + (position[1] - a[1]) * chi_p.cos();
    let chi_d = chi_p - (e / lookahead).atan();
    ([speed * chi_d.cos(), speed * chi_d.sin()], e)
}

/// Longest chord that [`cut_detours`] puts in place of a detour, m.
pub const DETOUR_CHORD: f64 = 3.0;

/// Step of the points put on a chord by [`cut_detours`], m.
pub const DETOUR_STEP: f64 = 0.1;

/// Chords tried from one point by [`cut_detours`].
const DETOUR_TRIES: usize = 8;

/// Passes of [`cut_detours`] over a path.
const DETOUR_PASSES: usize = 4;

/// Longest stretch of path (arc length) that [`cut_detours`] looks along for a detour, m.
pub const DETOUR_ARC: f64 = 40.0;

/// Cuts the planner's detours out of a path: dead ends (the streamline runs into a pocket, turns
/// and comes back out) and chatter (it zig-zags on the spot at the `D0` boundary before it gets
/// free). From each point `p_i` (in order), the furthest later point `p_j` within
/// [`DETOUR_ARC`] m of arc whose chord is at most [`DETOUR_CHORD`] m long and less than half
/// the arc it replaces (`s_j − s_i ≥ 2|p_i p_j| + 0.1 m`: a real detour, not a rounded
/// corner) takes the place of the points between, if the chord is clear: every point of it at
/// least `min(D0, c_i, c_j) − 10 mm` from every obstacle surface, certified by sphere tracing
/// with `clear` (the clearance, m, 1-Lipschitz: from a probe of clearance `c` the next is
/// `max(c − need + 10 mm, 5 mm)` further, and every probe must keep `need − 5 mm`). The
/// clearance of the points (`clearance`, m) is cut with them. Returns the number of cuts.
///
/// The tracking law stops at every cusp ([`TrackedPath`]): a dead end costs a stop, a spot turn
/// and a slow creep along its walls at `D0`, and the chatter a stall, where the boat drifts
/// closer than the path. The chord keeps the boat in the open mouth of the pocket.
pub fn cut_detours(
    points: &mut Vec<[f64; 2]>,
    clearance: &mut Vec<f64>,
    d0: f64,
    mut clear: impl FnMut([f64; 2]) -> f64,
) -> usize {
    // A chord can end at the tip of a shorter detour (a long loop that came back to a dead
    // end's tip): a few passes cut that too.
    let mut cuts = 0;
    for _ in 0..DETOUR_PASSES {
        let c = cut_detours_once(points, clearance, d0, &mut clear);
        cuts += c;
        if c == 0 {
            break;
        }
    }
    cuts
}

/// One pass of [`cut_detours`].
fn cut_detours_once(
    points: &mut Vec<[f64; 2]>,
    clearance: &mut Vec<f64>,
    d0: f64,
    mut clear: impl FnMut([f64; 2]) -> f64,
) -> usize {
    let n = points.len();
    if n < 3 || clearance.len() != n {
        return 0;
    }
    let dist = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).hypot(b[1] - a[1]);
    let mut s = vec![0.0; n];
    for k in 1..n {
        s[k] = s[k - 1] + dist(points[k - 1], points[k]);
    }
    let (mut out, mut out_c) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut cuts = 0;
    let mut i = 0;
    while i < n {
        out.push(points[i]);
        out_c.push(clearance[i]);
        // The candidates: later points within reach of a chord that replaces a detour. Tried
        // furthest first, then a few spread down to the nearest (neighbouring candidates of a
        // failed chord mostly fail too).
        let mut cands = Vec::new();
        let mut j = i + 2;
        while j < n && s[j] - s[i] <= DETOUR_ARC {
            let l = dist(points[i], points[j]);
            if l <= DETOUR_CHORD && s[j] - s[i] >= 2.0 * l + 0.1 {
                cands.push(j);
            }
            j += 1;
        }
        let m = cands.len();
        let tries = m.min(DETOUR_TRIES);
        let cut = (0..tries)
            .map(|t| {
                let k = if tries > 1 {
                    t * (m - 1) / (tries - 1)
                } else {
                    0
                };
                cands[m - 1 - k]
            })
            .find(|&j| {
                let need = d0.min(clearance[i]).min(clearance[j]);
                chord_keeps(&mut clear, points[i], points[j], need)
            });
        match cut {
            Some(j) => {
                // The chord in steps of at most `DETOUR_STEP` (like the planner's own), each
                // with its clearance, so that the tracking sees its curvature and clearance.
                let (a, b) = (points[i], points[j]);
                let m = (dist(a, b) / DETOUR_STEP).ceil().max(1.0) as usize;
                for k in 1..m {
                    let t = k as f64 / m as f64;
                    let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                    out.push(q);
                    out_c.push(clear(q));
                }
                cuts += 1;
                i = j;
            }
            None => i += 1,
        }
    }
    *points = out;
    *clearance = out_c;
    cuts
}

/// Whether every point of the chord `ab` keeps `need − 10 mm` of `clear` (1-Lipschitz), by
/// sphere tracing (see [`cut_detours`]).
fn chord_keeps(
    clear: &mut impl FnMut([f64; 2]) -> f64,
    a: [f64; 2],
    b: [f64; 2],
    need: f64,
) -> bool {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let at = |x: f64| {
        let t = if len > 0.0 { x / len } else { 0.0 };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    };
    // The middle first: most chords that cross an obstacle fail there.
    if clear(at(0.5 * len)) < need - 5e-3 {
        return false;
    }
    let mut x = 0.0;
    loop {
        let c = clear(at(x));
        if c < need - 5e-3 {
            return false;
        }
        if x >= len {
            return true;
        }
        x = (x + (c - need + 1e-2).max(5e-3)).min(len);
    }
}

/// Distance from `p` to the polyline `path` (m); `+∞` for an empty path.
pub fn distance_to_polyline(path: &[[f64; 2]], p: [f64; 2]) -> f64 {
    match path.len() {
        0 => f64::INFINITY,
        1 => (p[0] - path[0][0]).hypot(p[1] - path[0][1]),
        _ => path
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l2 = d[0] * d[0] + d[1] * d[1];
                let t = if l2 > 0.0 {
                    (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
            })
            .fold(f64::INFINITY, f64::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vessel::rk4_step;

    /// Closed loop with the continuous T_d applied directly through an ideal actuator.
    fn fly(
        p: &VesselParams,
        g: &GuidanceGains,
        mut s: VesselState,
        vd: [f64; 2],
        t: f64,
    ) -> VesselState {
        let dt = 0.02;
        for _ in 0..(t / dt) as usize {
            let out = desired_force(p, g, &s, vd, [0.0; 2], 0.0);
            s = rk4_step(p, &s, out.td, [0.0; 2], dt);
        }
        s
    }

    #[test]
    fn spot_turn_angle_follows_the_turn_radius() {
        let g = GuidanceGains::default();
        let sp = crate::safety::ScheduleParams::default();
        // The Otter at 1 m/s: R = 1.16 m, acos(1 - 0.25/R) = 0.67 rad > 0.4: the gain stays.
        let otter = crate::safety::SpeedSchedule::new(&VesselParams::otter(), 1.0, 1.0, &sp);
        assert_eq!(spot_turn_angle(&g, &otter, 0.25), g.spot_turn);
        // CyberShip II: R = U_c / r_t ≈ 4.7 m, so R (1 - cos e_s) = 0.25 m at e_s ≈ 0.33 rad.
        let cs2 = crate::safety::SpeedSchedule::new(&VesselParams::cybership2(), 1.0, 1.0, &sp);
        let radius = cs2.cruise / cs2.turn_rate;
        let e = spot_turn_angle(&g, &cs2, 0.25);
        assert!(
            (radius * (1.0 - e.cos()) - 0.25).abs() < 1e-12,
            "{e} rad, R {radius} m"
        );
        assert!(e > 0.3 && e < 0.36, "{e}");
        // No drift allowed: never turn under way; a tiny radius: the gain.
        assert_eq!(spot_turn_angle(&g, &cs2, 0.0), 0.0);
        assert_eq!(spot_turn_angle(&g, &otter, 10.0), g.spot_turn);
    }

    #[test]
    fn limit_window_grows_with_the_turn_radius() {
        // A 30° kink: the Otter's limit sees it over ±0.5 m, CyberShip II's over ±0.2 R, so its
        // limit there is higher than `r_t` over the kink's own curvature.
        let a = std::f64::consts::FRAC_PI_6;
        let mut pts: Vec<[f64; 2]> = (0..=100).map(|i| [0.1 * i as f64, 0.0]).collect();
        pts.extend((1..=100).map(|i| [10.0 + 0.1 * i as f64 * a.cos(), 0.1 * i as f64 * a.sin()]));
        let n = pts.len();
        let g = GuidanceGains::default();
        let sp = crate::safety::ScheduleParams::default();
        let k = 100;
        for (p, widened) in [
            (VesselParams::otter(), false),
            (VesselParams::cybership2(), true),
        ] {
            let sched = crate::safety::SpeedSchedule::new(&p, 1.0, 1.0, &sp);
            let t = TrackedPath::new(pts.clone(), vec![f64::INFINITY; n], true, &sched, &g);
            let own = sched.limit(t.curvature[k], 1.0);
            let radius = sched.cruise / sched.turn_rate;
            let w = (LIMIT_WINDOW_PER_RADIUS * radius).max(0.5);
            // The triangle over ±w around the kink, both sides on straight legs (length w):
            // κ = 2θ/(w + w) = θ/w.
            let expect = sched.limit(a / w, 1.0);
            assert!(
                (t.limit[k] - expect).abs() < 1e-9,
                "{}: {} vs {expect}",
                p.name,
                t.limit[k]
            );
            assert_eq!(
                t.limit[k] > own,
                widened,
                "{}: {} vs {own}",
                p.name,
                t.limit[k]
            );
        }
    }

    #[test]
    fn heading_and_speed_loops_converge() {
        let p = VesselParams::otter();
        let g = GuidanceGains::default();
        let s = fly(&p, &g, VesselState::default(), [0.0, 1.0], 30.0);
        assert!(
            (wrap_angle(s.eta[2] - std::f64::consts::FRAC_PI_2)).abs() < 1e-3,
            "ψ = {}",
            s.eta[2]
        );
        assert!((s.nu[0] - 1.0).abs() < 1e-3, "u = {}", s.nu[0]);
    }

    #[test]
    fn heading_loop_is_the_designed_second_order_system() {
        // From rest, small step of ψ_d, u_d = 0 ⇒ ψ(t) of ψ̈ + 2ζωψ̇ + ω²ψ = ω²ψ_d exactly
        // (u = v = 0 keeps the Munk and Coriolis terms 0).
        let p = VesselParams::otter();
        let g = GuidanceGains {
            heading_zeta: 0.5,
            ..GuidanceGains::default()
        };
        let psi_d = 0.3_f64;
        // A desired velocity pointing at ψ_d but with u_d = 0 needs e ≥ 90°; instead apply
        // the heading loop alone by asking for velocity with zero surge part: use the output's
        // N only.
        let dt = 0.001;
        let mut s = VesselState::default();
        for _ in 0..2000 {
            let out = desired_force(
                &p,
                &g,
                &s,
                [1e-3 * psi_d.cos(), 1e-3 * psi_d.sin()],
                [0.0; 2],
                0.0,
            );
            s = rk4_step(&p, &s, [0.0, 0.0, out.td[2]], [0.0; 2], dt);
        }
        let (w, z) = (g.heading_omega, g.heading_zeta);
        let wd = w * (1.0 - z * z).sqrt();
        let t = 2.0;
        let expected =
            psi_d * (1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin()));
        // The moment is held over each 1 ms step (zero-order hold): O(dt) agreement.
        assert!(
            (s.eta[2] - expected).abs() < 3e-4,
            "{} vs {expected}",
            s.eta[2]
        );
    }

    #[test]
    fn current_feedforward_keeps_the_course() {
        let p = VesselParams::otter();
        let g = GuidanceGains::default();
        let c = [0.0, 0.3];
        let dt = 0.02;
        let mut s = VesselState::default();
        for _ in 0..2000 {
            let out = desired_force(&p, &g, &s, [1.0, 0.0], c, 0.0);
            s = rk4_step(&p, &s, out.td, c, dt);
        }
        // Over-ground velocity is north at 1 m/s.
        let (sn, cs) = s.eta[2].sin_cos();
        let vn = cs * s.nu[0] - sn * s.nu[1];
        let ve = sn * s.nu[0] + cs * s.nu[1];
        assert!((vn - 1.0).abs() < 1e-2 && ve.abs() < 1e-2, "{vn} {ve}");
    }

    #[test]
    fn los_converges_to_the_path() {
        let path = [[0.0, 0.0], [10.0, 0.0], [20.0, 10.0]];
        let mut k = 0;
        let (v, e) = los_velocity(&path, &mut k, [5.0, 1.0], 2.0, 1.0, 4);
        assert_eq!(k, 0);
        assert!((e - 1.0).abs() < 1e-12);
        // Steers back to port (negative east component).
        assert!(v[1] < 0.0 && v[0] > 0.0);
        let (_, e) = los_velocity(&path, &mut k, [15.0, 4.0], 2.0, 1.0, 4);
        assert_eq!(k, 1);
        assert!(e.abs() < 1.0);
        assert!((distance_to_polyline(&path, [5.0, 1.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ramp_and_validation() {
        assert_eq!(arrival_ramp(5.0, 2.0), 1.0);
        assert_eq!(arrival_ramp(1.0, 2.0), 0.5);
        let g = GuidanceGains {
            heading_omega: 0.0,
            ..GuidanceGains::default()
        };
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("heading_omega"));
        assert!("nope".parse::<GuidanceLaw>().is_err());
        assert_eq!("los".parse::<GuidanceLaw>().unwrap(), GuidanceLaw::Los);
    }

    /// A polyline from `corners` in steps of at most `step` m.
    fn polyline(corners: &[[f64; 2]], step: f64) -> Vec<[f64; 2]> {
        let mut out = vec![corners[0]];
        for w in corners.windows(2) {
            let (a, b) = (w[0], w[1]);
            let m = ((b[0] - a[0]).hypot(b[1] - a[1]) / step).ceil().max(1.0) as usize;
            for k in 1..=m {
                let t = k as f64 / m as f64;
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        out
    }

    #[test]
    fn a_dead_end_and_chatter_are_cut_out() {
        // A wall below y = -1 (clearance y + 1). Along y = 0 with a 2 m dead end up at x = 5,
        // then 40 zig-zags of 5 cm on the spot at x = 8 (the planner's chatter at D0).
        let clear = |q: [f64; 2]| q[1] + 1.0;
        let mut points = polyline(&[[0.0, 0.0], [5.0, 0.0], [5.0, 2.0], [5.0, 0.05]], 0.1);
        points.extend(
            polyline(&[[5.0, 0.05], [8.0, 0.0]], 0.1)
                .into_iter()
                .skip(1),
        );
        for k in 0..40 {
            points.push(if k % 2 == 0 { [8.05, 0.0] } else { [8.0, 0.0] });
        }
        points.extend(
            polyline(&[[8.0, 0.0], [12.0, 0.0]], 0.1)
                .into_iter()
                .skip(1),
        );
        let mut c: Vec<f64> = points.iter().map(|&q| clear(q)).collect();
        let cuts = cut_detours(&mut points, &mut c, 0.5, clear);
        assert!(cuts >= 2, "{cuts} cuts");
        assert_eq!(points.len(), c.len());
        // What is left runs along y = 0, forward only, in steps of at most 0.1 m.
        for w in points.windows(2) {
            assert!(w[1][0] >= w[0][0] - 1e-9, "goes back: {w:?}");
            assert!((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) <= 0.1 + 1e-9);
        }
        assert!(
            points.iter().all(|q| q[1].abs() <= 0.05 + 1e-9),
            "{points:?}"
        );
        assert_eq!(points.last(), Some(&[12.0, 0.0]));
        for (q, cq) in points.iter().zip(&c) {
            assert!((clear(*q) - cq).abs() < 1e-12);
        }
    }

    #[test]
    fn a_detour_round_a_pier_is_not_cut_through_it() {
        // A thin pier from (0, 0) to (3, 0); the path runs out along its south side at 0.5 m,
        // round its tip and back along the north side: every short chord crosses the pier.
        let clear = |q: [f64; 2]| {
            let x = q[0].clamp(0.0, 3.0);
            (q[0] - x).hypot(q[1])
        };
        let mut points = polyline(&[[0.0, -0.5], [3.0, -0.5]], 0.1);
        for k in 1..=16 {
            let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 16.0;
            points.push([3.0 + 0.5 * a.cos(), 0.5 * a.sin()]);
        }
        points.extend(polyline(&[[3.0, 0.5], [0.0, 0.5]], 0.1).into_iter().skip(1));
        let before = points.clone();
        let mut c: Vec<f64> = points.iter().map(|&q| clear(q)).collect();
        assert_eq!(cut_detours(&mut points, &mut c, 0.5, clear), 0);
        assert_eq!(points, before);
    }

    #[test]
    fn a_sharp_turn_at_the_end_of_a_leg_run_at_an_obstacle_is_a_cusp() {
        // A wall above y = 1.5: north-east at it, then a 80° turn to run along it at 0.5 m; the
        // same turn 3 m off the wall is not a cusp, nor is it with `kink_cusps` off.
        let sched = crate::safety::SpeedSchedule::new(
            &VesselParams::otter(),
            1.0,
            1.0,
            &Default::default(),
        );
        let on = GuidanceGains {
            kink_cusps: true,
            ..GuidanceGains::default()
        };
        let track = |corners: &[[f64; 2]], wall: f64, g: &GuidanceGains| {
            let pts = polyline(corners, 0.1);
            let c = pts.iter().map(|q| wall - q[1]).collect();
            TrackedPath::new(pts, c, true, &sched, g)
        };
        let (a, d) = (80f64.to_radians(), 50f64.to_radians());
        let corner = [0.0, 1.0];
        let lead = [corner[0] - 3.0 * d.cos(), corner[1] - 3.0 * d.sin()];
        let out = [
            corner[0] + 3.0 * (d - a).cos(),
            corner[1] + 3.0 * (d - a).sin(),
        ];
        let at_wall = track(&[lead, corner, out], 1.5, &on);
        let k = at_wall.cusp.iter().position(|&c| c).expect("no cusp");
        let p = at_wall.points[k];
        assert!((p[0] - corner[0]).hypot(p[1] - corner[1]) < 0.15, "{p:?}");
        assert_eq!(at_wall.limit[k], 0.0);
        assert!(!track(&[lead, corner, out], 4.5, &on)
            .cusp
            .iter()
            .any(|&c| c));
        let off = GuidanceGains::default();
        assert!(!track(&[lead, corner, out], 1.5, &off)
            .cusp
            .iter()
            .any(|&c| c));
    }
}
