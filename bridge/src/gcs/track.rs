//! Thruster control that does not assume the vehicle: the core's planned path and speed
//! schedule as the reference, a speed loop and a heading loop closed on the bridge's own
//! picture of the boat, and an identified map from the two commands to the boat's motion.
//!
//! **Commands.** Two normalized commands, whatever the vehicle: throttle `τ ∈ [-τ_r, 1]`
//! (RC ch3, or each forward thruster's level) and steering `σ ∈ [-1, 1]` (RC ch1, or a
//! differential on the thrusters with a yaw moment arm), positive turning to starboard.
//! For SET_ACTUATOR_CONTROL_TARGET thruster `i` gets
//! `clamp(τ·sgn(b_X,i) + σ·sgn(b_N,i), -1, 1)`, `b_i` its column of `B` (eq 13): only the
//! wiring (which thruster pushes forward, which turns which way) is taken from the vessel
//! file, never its forces.
//!
//! **Identification** (recursive least squares, every feedback sample, from a generic prior
//! or the `--vessel` model). Two first-order models in the normalized commands:
//! - surge: `u̇ = α τ - β u`, so full throttle gives `K_u = α/β` m/s after a lag `T_u = 1/β`;
//! - yaw: `ṙ = (a + b u) σ - β_r r`: `a` covers boats that turn at rest (differential thrust),
//!   `b u` those that steer with speed (a rudder or an outboard: ArduPilot's motorboat). The
//!   steady yaw rate per unit steering at speed `u` is `K_r(u) = (a + b u)/β_r`.
//!
//! Both are fitted in their discrete form over intervals of at least [`IDENT_INTERVAL`] of
//! vehicle time, `u⁺ = p u + c τ` and `r⁺ = p_r r + (c_a + c_b u) σ` (well posed also for a
//! boat whose yaw rate follows the steering at once, `p_r = 0`), against the commands held
//! during the interval, for each candidate command latency of [`LATENCIES`]: the latency whose
//! models predict best is used. `c_a` and `c_b` cannot be told apart at one speed, so the
//! **identification step** opens with a probe: [`PROBE_TIME`] of steering [`PROBE_STEER`]
//! without throttle, at rest; the yaw rate of its second half over the steering is `K_r(0)`.
//! Below 0.25 rad/s the boat steers only with way on (`a = 0`), else `a = β_r K_r(0)`; `b`
//! keeps the fitted gain at the scenario's speed. Then, for the rest of [`IDENT_TIME`], the boat
//! follows the path at no more than half the scenario's speed while the estimates settle; the
//! latency is then fixed and the schedule rebuilt from what was identified.
//!
//! **Reference** (the core's, [`rescue_core::guidance::TrackedPath`]): the planner's path from
//! where the boat is, its curvature and clearance; its speed schedule
//! ([`rescue_core::safety::SpeedSchedule`]) with the scenario's speed `C` as cruise, the usable
//! turn rate `r_t = ½ K_r(C)` and a design deceleration of a quarter of the identified
//! full-reverse one. Line of sight: course `χ_d = χ_path - atan(e/Δ)`, `Δ = T_Δ U` shrunk with
//! the curvature and clearance ahead (as the core's tracker), and `U ≤ k_ψ Δ / 3` so that the
//! cross-track loop stays slower than the heading loop. Beyond the core's spot-turn heading
//! error the speed reference is 0 (a boat that cannot turn at rest crawls at `0.3 C`). Off the
//! path by more than the core's re-plan deviation: plan again from where the boat is.
//! **Pockets.** The planner's streamline can run into a dead end and back out of it (a cusp:
//! the boat would stop there and turn on the spot, or, if it cannot turn at rest, back out
//! stern first). The reference cuts such a pocket off by the straight chord that saves the most
//! length within [`POCKET_REACH`] m either side of the cusp, keeps the replaced stretch's own
//! least clearance and `D0 +` [`POCKET_MARGIN`], and turns by no more than a right angle where
//! it leaves and rejoins the path; a cusp without such a chord stays.
//!
//! **Loops.**
//! - heading: `r_d = clamp(r_ff + k_ψ e_ψ, ±0.7 K_r(u))`, `e_ψ = wrap(ψ_d - ψ)`, `r_ff = U κ`
//!   ahead; steering `σ = (β_r r_d + k_r (r_d - r))/(a + b u) + I_r`, `I_r` the integral of
//!   `k_i,r (r_d - r)` (bias, a current);
//! - speed: `τ = (β u_d + k_u (u_d - u))/α + I_u`, `I_u` the integral of `k_i,u (u_d - u)`;
//! - limits: `σ ∈ [-1, 1]`, `τ ∈ [-τ_r, 1]`, integrators frozen while saturated; no forward
//!   throttle at or above the scenario's speed `C` (measured over ground), ramped down over the
//!   last [`SPEED_RAMP`] m/s.

use rescue_core::flow::FlowField;
use rescue_core::guidance::{arrival_ramp, GuidanceGains, TrackedPath};
use rescue_core::safety::SpeedSchedule;
use rescue_core::scenario::Scenario;
use rescue_core::vessel::{wrap_angle, VesselParams};
use rescue_core::Vec3;

use super::session::{ThrustCommand, ThrustController};

/// Length of the identification step: driving time at half speed, s of vehicle time.
pub const IDENT_TIME: f64 = 8.0;
/// Distance short of a cusp the boat aims to stop at, m.
pub const CUSP_MARGIN: f64 = 0.3;
/// Stopped within this distance of a cusp, the boat takes the leg after it, m.
pub const CUSP_REACHED: f64 = 0.5;
/// Length of the probe that opens the identification step, s of vehicle time.
pub const PROBE_TIME: f64 = 2.0;
/// Steering during the probe (no throttle).
pub const PROBE_STEER: f64 = 0.4;
/// Shortest interval of vehicle time the derivatives are taken over, s.
pub const IDENT_INTERVAL: f64 = 0.15;
/// A chord replacing an out-and-back pocket starts and ends at most this far from its cusp,
/// m of arc length.
pub const POCKET_REACH: f64 = 10.0;
/// A chord replacing a pocket keeps at least D0 plus this from every obstacle, m.
pub const POCKET_MARGIN: f64 = 0.05;
/// The forward throttle is ramped to zero over the last this many m/s below the scenario's
/// speed.
pub const SPEED_RAMP: f64 = 0.3;

/// `points` (with their `clearance`, m) with their out-and-back pockets cut off (module
/// docs): around each cusp, from the last to the first, the stretch from `i` (at most
/// [`POCKET_REACH`] m before it) to `k` (as far after it) that saves the most length and whose
/// chord keeps the stretch's own least clearance and at least `d0 +` [`POCKET_MARGIN`]
/// (walked by the 1-Lipschitz bound, steps of at least 5 cm), without turning by more than a
/// right angle where it leaves and rejoins the path, is replaced by the chord (points at the
/// path's spacing). A cusp without such a chord stays.
pub fn cut_pockets(
    field: &FlowField,
    d0: f64,
    mut points: Vec<[f64; 2]>,
    mut clearance: Vec<f64>,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    // the cusps do not depend on the schedule
    let sched = SpeedSchedule {
        cruise: 1.0,
        turn_rate: 1.0,
        decel: 1.0,
        lag: 0.0,
    };
    let path = TrackedPath::new(
        points.clone(),
        clearance.clone(),
        true,
        &sched,
        &GuidanceGains::default(),
    );
    let n = points.len();
    if n < 3 {
        return (points, clearance);
    }
    let spacing = (path.length() / (n - 1) as f64).max(0.02);
    let stride = ((0.4 / spacing).round() as usize).max(1);
    // whether the chord a → b keeps `bar`: its midpoint first (most chords across a pocket's
    // wall fail there), then walked from `a` in steps of the clearance to spare (clearance is
    // 1-Lipschitz), at least 5 cm
    let clear = |a: [f64; 2], b: [f64; 2], bar: f64| {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let at = |d: f64| {
            let t = if len > 0.0 { d / len } else { 0.0 };
            field.clearance(&Vec3::new(
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                0.0,
            ))
        };
        if at(0.5 * len) < bar {
            return false;
        }
        let mut d = 0.0;
        loop {
            let c = at(d);
            if c < bar {
                return false;
            }
            if d >= len {
                return true;
            }
            d = (d + (c - bar).max(0.05)).min(len);
        }
    };
    let dir = |a: [f64; 2], b: [f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
    let right = std::f64::consts::FRAC_PI_2;
    let mut upto = n; // points from here on were already replaced or kept
    for j in (1..n - 1).rev().filter(|&j| path.cusp[j]) {
        if j >= upto {
            continue;
        }
        let is: Vec<usize> = (0..j)
            .rev()
            .step_by(stride)
            .take_while(|&i| path.s[j] - path.s[i] <= POCKET_REACH)
            .collect();
        let ks: Vec<usize> = (j + 1..upto)
            .step_by(stride)
            .take_while(|&k| path.s[k] - path.s[j] <= POCKET_REACH)
            .collect();
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &i in &is {
            for &k in &ks {
                let (a, b) = (points[i], points[k]);
                let chord = (b[0] - a[0]).hypot(b[1] - a[1]);
                if chord < 1e-6 {
                    continue;
                }
                let c = dir(a, b);
                let turn_in = if i > 0 {
                    wrap_angle(c - dir(path.at(i, path.s[i] - 0.5), a)).abs()
                } else {
                    0.0
                };
                let turn_out = if k + 1 < n {
                    wrap_angle(dir(b, path.at(k, path.s[k] + 0.5)) - c).abs()
                } else {
                    0.0
                };
                if turn_in <= right && turn_out <= right {
                    pairs.push((path.s[k] - path.s[i] - chord, i, k));
                }
            }
        }
        pairs.sort_by(|x, y| y.0.total_cmp(&x.0));
        let found = pairs.into_iter().find(|&(_, i, k)| {
            let least = clearance[i..=k]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            clear(points[i], points[k], least.max(d0 + POCKET_MARGIN))
        });
        if let Some((_, i, k)) = found {
            let (a, b) = (points[i], points[k]);
            let m = (((b[0] - a[0]).hypot(b[1] - a[1]) / spacing).ceil() as usize).max(1);
            let inner: Vec<[f64; 2]> = (1..m)
                .map(|q| {
                    let t = q as f64 / m as f64;
                    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
                })
                .collect();
            let inner_clear: Vec<f64> = inner
                .iter()
                .map(|q| field.clearance(&Vec3::new(q[0], q[1], 0.0)))
                .collect();
            points.splice(i + 1..k, inner);
            clearance.splice(i + 1..k, inner_clear);
            upto = i;
        }
    }
    (points, clearance)
}

/// Recursive least squares with `N` parameters.
#[derive(Clone, Debug)]
struct Rls<const N: usize> {
    theta: [f64; N],
    p: [[f64; N]; N],
    updates: u64,
}

impl<const N: usize> Rls<N> {
    fn new(theta: [f64; N], var: [f64; N]) -> Self {
        let mut p = [[0.0; N]; N];
        for i in 0..N {
            p[i][i] = var[i];
        }
        Self {
            theta,
            p,
            updates: 0,
        }
    }

    fn predict(&self, phi: &[f64; N]) -> f64 {
        (0..N).map(|i| self.theta[i] * phi[i]).sum()
    }

    /// One observation `y = θ·φ + noise`.
    fn update(&mut self, phi: [f64; N], y: f64) {
        let mut pphi = [0.0; N];
        for (i, out) in pphi.iter_mut().enumerate() {
            *out = (0..N).map(|j| self.p[i][j] * phi[j]).sum();
        }
        let den = 1.0 + (0..N).map(|i| phi[i] * pphi[i]).sum::<f64>();
        let e = y - (0..N).map(|i| self.theta[i] * phi[i]).sum::<f64>();
        if !(den.is_finite() && e.is_finite()) {
            return;
        }
        for (th, k) in self.theta.iter_mut().zip(&pphi) {
            *th += k / den * e;
        }
        for (row, ki) in self.p.iter_mut().zip(&pphi) {
            for (pij, kj) in row.iter_mut().zip(&pphi) {
                *pij -= ki * kj / den;
            }
        }
        self.updates += 1;
    }
}

/// Candidate command latencies of the identification, s (the one whose models predict the
/// measured accelerations best is used).
pub const LATENCIES: [f64; 5] = [0.0, 0.05, 0.1, 0.2, 0.3];

/// The two models identified for each candidate latency (module docs).
#[derive(Clone, Debug)]
struct Identifier {
    surge: Vec<Rls<2>>,
    yaw: Vec<Rls<3>>,
    /// Running mean of each candidate's squared prediction error (surge + yaw, each over the
    /// running mean square of what it predicts).
    err: Vec<f64>,
    scale: [f64; 2],
    /// Commands sent: (vehicle time, τ, σ), the last 1 s.
    sent: std::collections::VecDeque<(f64, f64, f64)>,
    anchor: Option<Sample>,
    updates: u64,
    /// The latency chosen at the end of the identification step.
    locked: Option<usize>,
}

impl Identifier {
    fn new(prior: &ResponseMap) -> Self {
        // the prior counts as about one sample's worth: the data take over within seconds
        let n = LATENCIES.len();
        let p = (-prior.beta * IDENT_INTERVAL).exp();
        let pr = (-prior.yaw_beta * IDENT_INTERVAL).exp();
        let surge = Rls::new([p, (1.0 - p) * prior.top_speed()], [1.0; 2]);
        let yaw = Rls::new(
            [
                pr,
                (1.0 - pr) * prior.yaw_a / prior.yaw_beta,
                (1.0 - pr) * prior.yaw_b / prior.yaw_beta,
            ],
            [1.0; 3],
        );
        Self {
            surge: vec![surge; n],
            yaw: vec![yaw; n],
            err: vec![0.0; n],
            scale: [1e-3; 2],
            sent: Default::default(),
            anchor: None,
            updates: 0,
            locked: None,
        }
    }

    /// The map of candidate `k`: from the discrete models `u⁺ = p u + c τ`,
    /// `r⁺ = p_r r + (c_a + c_b u) σ` over [`IDENT_INTERVAL`], `β = -ln p / ΔT`,
    /// `K_u = c/(1 - p)` (and alike for yaw), within physical bounds.
    fn map(&self, k: usize, reverse: f64) -> ResponseMap {
        let [p, c] = self.surge[k].theta;
        let [pr, ca, cb] = self.yaw[k].theta;
        let (p, pr) = (p.clamp(0.0, 0.99), pr.clamp(0.0, 0.99));
        let rate = |p: f64| (-(p.max(1e-3)).ln() / IDENT_INTERVAL).clamp(0.02, 50.0);
        let (beta, yaw_beta) = (rate(p), rate(pr));
        let top = (c / (1.0 - p)).clamp(0.2, 50.0);
        ResponseMap {
            alpha: beta * top,
            beta,
            yaw_a: yaw_beta * (ca / (1.0 - pr)).clamp(0.0, 50.0),
            yaw_b: yaw_beta * (cb / (1.0 - pr)).clamp(0.0, 50.0),
            yaw_beta,
            reverse,
        }
    }

    /// The mean command held over `[t0, t1]` (vehicle time), from what was sent.
    fn held(&self, t0: f64, t1: f64) -> Option<(f64, f64)> {
        let first = self.sent.front()?;
        if first.0 > t0 {
            return None;
        }
        let (mut acc, mut sum) = ([0.0; 2], 0.0);
        for (k, &(t, tau, sigma)) in self.sent.iter().enumerate() {
            let end = self.sent.get(k + 1).map_or(f64::INFINITY, |n| n.0);
            let (a, b) = (t.max(t0), end.min(t1));
            if b > a {
                acc[0] += tau * (b - a);
                acc[1] += sigma * (b - a);
                sum += b - a;
            }
        }
        (sum > 0.0).then(|| (acc[0] / sum, acc[1] / sum))
    }

    /// The measured sample `s`.
    fn observe(&mut self, s: Sample) {
        let Some(a) = self.anchor else {
            self.anchor = Some(s);
            return;
        };
        let dt = s.t - a.t;
        if !(0.0..=1.0).contains(&dt) {
            // a gap or a clock going back: start again
            self.anchor = Some(s);
            self.sent.clear();
            return;
        }
        if dt < IDENT_INTERVAL {
            return;
        }
        self.anchor = Some(s);
        let (du, dr) = (s.u - a.u, s.r - a.r);
        self.scale[0] += 0.05 * (du * du - self.scale[0]);
        self.scale[1] += 0.05 * (dr * dr - self.scale[1]);
        let u = a.u.max(0.0);
        for (k, d) in LATENCIES.iter().enumerate() {
            let Some((tau, sigma)) = self.held(a.t - d, s.t - d) else {
                continue;
            };
            let ps = [a.u, tau];
            let py = [a.r, sigma, sigma * u];
            let e = (s.u - self.surge[k].predict(&ps)).powi(2) / self.scale[0].max(1e-6)
                + (s.r - self.yaw[k].predict(&py)).powi(2) / self.scale[1].max(1e-6);
            self.err[k] += 0.02 * (e.min(100.0) - self.err[k]);
            self.surge[k].update(ps, s.u);
            self.yaw[k].update(py, s.r);
        }
        self.updates += 1;
    }

    /// Records the command sent at `t`.
    fn sent(&mut self, t: f64, tau: f64, sigma: f64) {
        self.sent.push_back((t, tau, sigma));
        while self.sent.len() > 2 && self.sent[1].0 < t - 1.0 {
            self.sent.pop_front();
        }
    }

    /// The candidate latency that predicts best (index into [`LATENCIES`]).
    fn best(&self) -> usize {
        if let Some(k) = self.locked {
            return k;
        }
        if self.updates < 10 {
            return 2;
        }
        (0..self.err.len())
            .min_by(|&a, &b| self.err[a].total_cmp(&self.err[b]))
            .unwrap_or(2)
    }
}

/// What the two commands do to this boat (see the module docs), identified or from a model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponseMap {
    /// Surge acceleration per unit throttle `α`, m/s².
    pub alpha: f64,
    /// Surge damping rate `β = 1/T_u`, 1/s.
    pub beta: f64,
    /// Yaw acceleration per unit steering at rest `a`, rad/s².
    pub yaw_a: f64,
    /// Yaw acceleration per unit steering and m/s of speed `b`, rad/s² per m/s.
    pub yaw_b: f64,
    /// Yaw damping rate `β_r`, 1/s.
    pub yaw_beta: f64,
    /// Largest reverse throttle the loop uses `τ_r`, in [0, 1].
    pub reverse: f64,
}

impl ResponseMap {
    /// The prior without a vessel file: a boat of 4 m/s top speed and a 4 s surge lag that
    /// turns at 1 rad/s per unit steering at 1 m/s (half of it at rest).
    pub fn generic() -> Self {
        Self {
            alpha: 1.0,
            beta: 0.25,
            yaw_a: 0.5,
            yaw_b: 0.5,
            yaw_beta: 1.0,
            reverse: 0.5,
        }
    }

    /// The map of vessel `p` (eqs 11-13, linear damping) under the sitl's mixing: throttle on
    /// every forward thruster, steering as a differential on those with a yaw moment arm.
    pub fn of_vessel(p: &VesselParams) -> Self {
        let th = &p.thrusters.thrusters;
        let (mut x, mut n) = (0.0, 0.0);
        for t in th {
            let [bx, _, bn] = t.column();
            if bx.abs() > 1e-9 {
                x += bx.abs() * t.max_forward;
            }
            if bn.abs() > 1e-9 {
                n += bn.abs() * t.max_forward.min(t.max_reverse.max(1e-9));
            }
        }
        Self {
            alpha: x / p.m11,
            beta: p.d11 / p.m11,
            yaw_a: n / p.m33,
            yaw_b: 0.0,
            yaw_beta: p.d33 / p.m33,
            reverse: 0.5,
        }
    }

    /// Top speed at full throttle `K_u = α/β`, m/s.
    pub fn top_speed(&self) -> f64 {
        self.alpha / self.beta
    }

    /// Yaw acceleration per unit steering at speed `u`, rad/s².
    pub fn yaw_gain(&self, u: f64) -> f64 {
        (self.yaw_a + self.yaw_b * u.max(0.0)).max(1e-3)
    }

    /// Steady yaw rate per unit steering at speed `u`, `K_r(u)`, rad/s.
    pub fn yaw_rate(&self, u: f64) -> f64 {
        self.yaw_gain(u) / self.yaw_beta
    }

    /// Whether the boat turns at rest (at least 0.25 rad/s at full steering).
    pub fn turns_at_rest(&self) -> bool {
        self.yaw_a / self.yaw_beta >= 0.25
    }
}

/// Gains of [`TrackController`]'s loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackGains {
    /// Heading loop gain `k_ψ`, 1/s.
    pub heading: f64,
    /// Yaw-rate loop gain `k_r` beyond the model's own damping, 1/s.
    pub yaw_rate: f64,
    /// Yaw-rate integral gain `k_i,r`, steering per rad.
    pub yaw_integral: f64,
    /// Speed loop gain `k_u` beyond the model's own damping, 1/s.
    pub speed: f64,
    /// Speed integral gain `k_i,u`, throttle per m.
    pub speed_integral: f64,
}

impl Default for TrackGains {
    /// `k_ψ = 1.5 /s`, `k_r = 2 /s`, `k_i,r = 0.3`, `k_u = 0.8 /s`, `k_i,u = 0.1 /m`.
    fn default() -> Self {
        Self {
            heading: 1.5,
            yaw_rate: 2.0,
            yaw_integral: 0.3,
            speed: 0.8,
            speed_integral: 0.1,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Sample {
    t: f64,
    u: f64,
    r: f64,
}

/// The vehicle-independent tracking controller (module docs).
#[derive(Clone, Debug)]
pub struct TrackController {
    field: FlowField,
    cruise: f64,
    guide: GuidanceGains,
    gains: TrackGains,
    /// Sign of each thruster's surge and yaw columns (the wiring), for actuator targets.
    wiring: Vec<(f64, f64)>,
    ident: Identifier,
    reverse: f64,
    track: Option<TrackedPath>,
    sched: SpeedSchedule,
    segment: usize,
    /// The probe's sum of yaw rates and their count.
    probe: (f64, f64),
    /// Its result: steady yaw rate per unit steering at rest, rad/s.
    rest: Option<f64>,
    /// Backing out of a cusp (a boat that cannot turn at rest).
    reversing: bool,
    /// Minimum permitted distance D0 of the scenario, m.
    d0: f64,
    /// Where the present turn on the spot started.
    turn_anchor: Option<[f64; 2]>,
    /// The lowest segment the projection may return (the leg after the last cusp taken).
    floor: usize,
    /// Vehicle time driving started, s.
    since: Option<f64>,
    identified: bool,
    last_time: Option<f64>,
    i_speed: f64,
    i_yaw: f64,
    last: ThrustCommand,
    /// Course, speed reference, surge reference and heading error of the last decision.
    dbg: [f64; 4],
    /// Thrust commands computed.
    pub decisions: u64,
    /// Plans made from where the boat was.
    pub plans: u64,
    /// Moving harbour ([`TrackController::follow_path`]): the path is set from outside every
    /// slot, towards this goal (m) at no more than this speed (m/s); no plans of its own.
    external: Option<([f64; 2], f64)>,
    /// The field with the obstacles inflated by the tracking tolerance
    /// ([`TrackController::with_margin`]): the reference is planned in it where it reaches the
    /// goal, else in the scenario's own.
    wide: Option<FlowField>,
}

impl TrackController {
    /// A controller flying `scenario` at no more than its speed `C`, identifying the boat from
    /// `prior` (see [`ResponseMap::generic`], [`ResponseMap::of_vessel`]); `wiring` is the
    /// vessel whose thruster columns say which actuator target pushes and turns which way.
    pub fn new(
        scenario: &Scenario,
        prior: ResponseMap,
        wiring: &VesselParams,
    ) -> Result<Self, String> {
        let field = FlowField::from_scenario(scenario).map_err(|e| e.to_string())?;
        let cruise = scenario.planner.speed;
        let wiring = wiring
            .thrusters
            .thrusters
            .iter()
            .map(|t| {
                let [bx, _, bn] = t.column();
                let s = |v: f64| if v.abs() > 1e-9 { v.signum() } else { 0.0 };
                (s(bx), s(bn))
            })
            .collect::<Vec<_>>();
        let n = wiring.len();
        let mut me = Self {
            field,
            cruise,
            guide: GuidanceGains::default(),
            gains: TrackGains::default(),
            wiring,
            ident: Identifier::new(&prior),
            reverse: prior.reverse,
            track: None,
            sched: SpeedSchedule {
                cruise,
                turn_rate: 0.0,
                decel: 0.0,
                lag: 0.0,
            },
            segment: 0,
            floor: 0,
            turn_anchor: None,
            reversing: false,
            d0: scenario.planner.d0,
            probe: (0.0, 0.0),
            rest: None,
            since: None,
            identified: false,
            last_time: None,
            i_speed: 0.0,
            i_yaw: 0.0,
            last: ThrustCommand {
                thrusters: vec![0.0; n],
                surge: 0.0,
                yaw: 0.0,
            },
            decisions: 0,
            plans: 0,
            dbg: [0.0; 4],
            external: None,
            wide: None,
        };
        me.sched = me.schedule_of(&me.map());
        Ok(me)
    }

    /// The map as identified so far (parameters kept within physical bounds).
    pub fn map(&self) -> ResponseMap {
        let mut m = self.ident.map(self.ident.best(), self.reverse);
        if let Some(k0) = self.rest {
            // the probe decides how the yaw gain splits between rest and way on; the fitted
            // gain at the scenario's speed is kept
            let at_c = m.yaw_a + m.yaw_b * self.cruise;
            m.yaw_a = if k0 >= 0.25 { m.yaw_beta * k0 } else { 0.0 };
            m.yaw_b = ((at_c - m.yaw_a) / self.cruise).max(0.0);
        }
        m
    }

    /// Steady yaw rate per unit steering at rest found by the probe, rad/s.
    pub fn rest_yaw_rate(&self) -> Option<f64> {
        self.rest
    }

    /// Whether the identification step is over.
    pub fn identified(&self) -> bool {
        self.identified
    }

    fn schedule_of(&self, m: &ResponseMap) -> SpeedSchedule {
        SpeedSchedule {
            cruise: self.cruise,
            turn_rate: 0.5 * m.yaw_rate(self.cruise),
            decel: (0.25 * m.alpha * m.reverse).max(0.02),
            lag: 1.0 / (m.beta + self.gains.speed),
        }
    }

    /// Moving harbour: from now on fly `points` (with their static `clearance`, m) towards
    /// `goal` at no more than `speed_cap` (m/s), instead of the controller's own plans; called
    /// again with every re-plan (`reaches_goal`: the path ends at the goal, the boat slows down
    /// for it).
    pub fn follow_path(
        &mut self,
        points: Vec<[f64; 2]>,
        clearance: Vec<f64>,
        reaches_goal: bool,
        goal: [f64; 2],
        speed_cap: f64,
    ) {
        self.external = Some((goal, speed_cap.min(self.cruise)));
        if points.len() < 2 || clearance.len() != points.len() {
            self.track = None;
            return;
        }
        self.track = Some(TrackedPath::new(
            points,
            clearance,
            reaches_goal,
            &self.sched,
            &self.guide,
        ));
        self.segment = 0;
        self.floor = 0;
    }

    /// Plans the reference with the obstacles inflated by `margin` m, the bridge's own
    /// tracking tolerance (as the mission's plan, [`crate::gcs::plan::plan_for_autopilot`]: the
    /// planner keeps `D0 + margin`, a gap narrower than twice that is gone round); from where
    /// no such way reaches the goal, the plan with the scenario's `D0`. Clearances, pockets
    /// and the slow-downs stay measured against the real obstacles and `D0`.
    pub fn with_margin(mut self, scenario: &Scenario, margin: f64) -> Result<Self, String> {
        self.wide = crate::gcs::plan::inflated_field(scenario, margin)?;
        Ok(self)
    }

    fn plan_from(&mut self, p: [f64; 2]) {
        if self.external.is_some() {
            return; // the path comes from outside (follow_path)
        }
        let at = Vec3::new(p[0], p[1], 0.0);
        let (plan, _) = crate::gcs::plan::plan_inflated_first(self.wide.as_ref(), &self.field, at);
        let mut points = plan.points;
        let goal = self.field.goal();
        if plan.reached && points.last().is_some_and(|q| (q - goal).norm() > 1e-9) {
            points.push(goal);
        }
        let clearance = points.iter().map(|q| self.field.clearance(q)).collect();
        let (points, clearance) = cut_pockets(
            &self.field,
            self.d0,
            points.iter().map(|q| [q.x, q.y]).collect(),
            clearance,
        );
        self.track = Some(TrackedPath::new(
            points,
            clearance,
            plan.reached,
            &self.sched,
            &self.guide,
        ));
        self.segment = 0;
        self.floor = 0;
        self.reversing = false;
        self.plans += 1;
    }

    /// The boat's projection on the path, never past the next cusp (the leg after a cusp is
    /// taken only once stopped at it).
    fn project(&mut self, pos: [f64; 2], window: f64) -> Option<rescue_core::guidance::Projection> {
        let track = self.track.as_ref()?;
        let n = track.points.len();
        if n < 2 {
            return None;
        }
        let first = self.segment.max(self.floor).min(n - 2).saturating_sub(1);
        let from = track.s[first + 1];
        let window = match track.cusp_ahead(first, track.s[first], f64::INFINITY) {
            Some(j) if j > first => window.min(track.s[j] - from - 1e-6),
            _ => window,
        };
        let mut seg = self.segment.max(self.floor);
        if self.floor > 0 && seg == self.floor {
            seg += 1; // searches from `floor` on, not the leg before the cusp
        }
        let p = track.project(pos, &mut seg, window.max(0.0));
        self.segment = seg;
        p
    }

    /// Stern first along `course` at no more than a third of `speed`... at least crawl speed
    /// (`0.15 C`): the heading is held at `course + π` with the steering's sign turned (a
    /// boat that steers with way on turns the other way going astern).
    #[allow(clippy::too_many_arguments)]
    fn reverse(
        &mut self,
        h: f64,
        course: f64,
        speed: f64,
        eta: [f64; 3],
        nu: [f64; 3],
        m: &ResponseMap,
        k_psi: f64,
    ) -> (f64, f64) {
        let (u, r) = (nu[0], nu[2]);
        let u_d = -(0.3 * speed).max(0.15 * self.cruise);
        let e = wrap_angle(course + std::f64::consts::PI - eta[2]);
        let r_max = 0.7 * m.yaw_rate(u.abs().max(0.15 * self.cruise));
        let r_d = (k_psi * e).clamp(-r_max, r_max);
        let ky = -(m.yaw_a.max(0.0) + m.yaw_b * u.abs().max(0.05 * self.cruise));
        let sigma = ((m.yaw_beta * r_d + self.gains.yaw_rate * (r_d - r)) / ky).clamp(-1.0, 1.0);
        let k_u = 3.0 * self.gains.speed;
        let tau_raw = (m.beta * u_d + k_u * (u_d - u)) / m.alpha + self.i_speed;
        let tau = tau_raw.clamp(-m.reverse, 1.0);
        if tau == tau_raw {
            self.i_speed =
                (self.i_speed + self.gains.speed_integral * (u_d - u) * h).clamp(-0.5, 0.5);
        }
        self.dbg = [course, speed, u_d, e];
        (tau, sigma)
    }

    /// The latency identified, s.
    pub fn latency(&self) -> f64 {
        LATENCIES[self.ident.best()]
    }

    /// The command for a boat at `eta`, `nu` after `h` s of vehicle time.
    fn decide(&mut self, t: f64, h: f64, eta: [f64; 3], nu: [f64; 3]) -> (f64, f64) {
        let pos = [eta[0], eta[1]];
        let (u, v, r) = (nu[0], nu[1], nu[2]);
        let ground = u.hypot(v);
        let since = *self.since.get_or_insert(t);
        if self.rest.is_none() {
            // the probe: steer at rest, no throttle; the yaw rate of its second half tells
            // whether the boat turns without way on
            if t - since < PROBE_TIME {
                if t - since >= 0.5 * PROBE_TIME {
                    self.probe.0 += r;
                    self.probe.1 += 1.0;
                }
                return (0.0, PROBE_STEER);
            }
            let rate = if self.probe.1 > 0.0 {
                self.probe.0 / self.probe.1 / PROBE_STEER
            } else {
                0.0
            };
            self.rest = Some(rate.max(0.0));
        }
        if !self.identified && t - since >= IDENT_TIME {
            // end of the identification step: the schedule from what was identified
            self.identified = true;
            self.ident.locked = Some(self.ident.best());
            let m = self.map();
            self.sched = self.schedule_of(&m);
            tracing::info!(
                top_speed = m.top_speed(),
                surge_lag = 1.0 / m.beta,
                yaw_rate_at_c = m.yaw_rate(self.cruise),
                yaw_rate_at_rest = m.yaw_a / m.yaw_beta,
                "identified"
            );
            self.plan_from(pos);
        }
        if self.track.is_none() {
            self.plan_from(pos);
        }
        let m = self.map();
        let g = self.guide.clone();
        let window = 0.5 + ground;
        // the heading loop no faster than half the yaw-rate loop
        let k_psi = self
            .gains
            .heading
            .min(0.5 * (m.yaw_beta + self.gains.yaw_rate));
        let mut proj = self.project(pos, window);
        if proj.is_some_and(|p| p.cross_track.abs() > g.replan_deviation) {
            self.plan_from(pos);
            proj = self.project(pos, window);
        }
        // the next cusp: stop short of it, and take the leg after it once stopped near it
        let mut cusp = proj.and_then(|pr| {
            let track = self.track.as_ref()?;
            let j = track.cusp_ahead(pr.segment, pr.s, f64::INFINITY)?;
            Some((j, track.s[j] - pr.s))
        });
        if let Some((j, d)) = cusp {
            if d < CUSP_REACHED && ground < 0.05 {
                self.floor = j;
                self.segment = j + 1;
                // a boat that cannot turn at rest backs out along the leg after the cusp
                self.reversing = !m.turns_at_rest();
                proj = self.project(pos, window);
                cusp = None;
            }
        }
        let Some(track) = self.track.as_ref() else {
            return (0.0, 0.0); // an external path not set yet
        };
        let goal = match self.external {
            Some((g, _)) => Vec3::new(g[0], g[1], 0.0),
            None => self.field.goal(),
        };
        let d_goal = (goal.x - pos[0]).hypot(goal.y - pos[1]);
        let (course, speed, r_ff) = match proj {
            Some(pr) => {
                let (u_sched, kappa, clear) =
                    track.schedule(&self.sched, pr.segment, pr.s, ground, g.lookahead);
                let la = (g.lookahead_time * u_sched.max(0.3 * self.cruise))
                    .clamp(g.min_lookahead, g.lookahead)
                    .min((0.5 / kappa.max(1e-9)).max(g.min_lookahead))
                    .min((2.0 * clear).max(g.min_lookahead));
                let mut speed = u_sched.min(k_psi * la / 4.0);
                if let Some((_, d)) = cusp {
                    let room = (d - CUSP_MARGIN - ground * self.sched.lag).max(0.0);
                    speed = speed.min((2.0 * self.sched.decel * room).sqrt());
                }
                if track.reaches_goal {
                    speed =
                        speed.min(self.cruise * arrival_ramp(d_goal, g.arrival_radius).max(0.15));
                }
                // yaw-rate feed-forward from the curvature `preview` m ahead, not across a cusp
                let mut j = pr.segment;
                while j + 1 < track.points.len()
                    && track.s[j] < pr.s + g.preview
                    && !track.cusp[j + 1]
                {
                    j += 1;
                }
                (
                    pr.course - (pr.cross_track / la).atan(),
                    speed,
                    ground * track.curvature[j],
                )
            }
            // no path from here (the planner stalled at once): hold the heading, stop, and
            // plan again at the next sample
            None => (eta[2], 0.0, 0.0),
        };
        if proj.is_none() {
            self.track = None;
        }
        let mut speed = speed.min(self.external.map_or(self.cruise, |e| e.1));
        if !self.identified {
            speed = speed.min(0.5 * self.cruise);
        }
        // heading: the course less the drift angle (sway in a turn, a cross current)
        let beta = if u > 0.1 {
            v.atan2(u).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        if self.reversing {
            // out of a cusp stern first, until there is room to turn with way on: a circle of
            // the turning radius at the steering the mixing headroom always leaves (0.5 of
            // the 0.7 K_r used), kept D0 clear
            let radius = m.yaw_beta / (0.35 * m.yaw_b.max(1e-3));
            let room = self.field.clearance(&Vec3::new(pos[0], pos[1], 0.0));
            if room >= 2.0 * radius + self.d0 || d_goal < g.arrival_radius {
                self.reversing = false;
                self.plan_from(pos);
            } else {
                return self.reverse(h, course, speed, eta, nu, &m, k_psi);
            }
        }
        let e = wrap_angle(course - beta - eta[2]);
        let ce = g.spot_turn.cos();
        let f = ((e.cos() - ce) / (1.0 - ce)).clamp(0.0, 1.0);
        let mut u_d = speed * f;
        if !m.turns_at_rest() {
            // it cannot turn without way on: crawl through the turn (unless told to stop)
            if speed > 0.05 * self.cruise {
                u_d = u_d.max((0.3 * self.cruise).min(speed.max(0.15 * self.cruise)));
            }
            self.turn_anchor = None;
        } else if f == 0.0 {
            // turning on the spot: hold the place the turn started at (along the heading)
            let a = *self.turn_anchor.get_or_insert(pos);
            let (sn, cs) = eta[2].sin_cos();
            u_d = (0.8 * ((a[0] - pos[0]) * cs + (a[1] - pos[1]) * sn)).clamp(-0.15, 0.15);
        } else {
            self.turn_anchor = None;
        }
        self.dbg = [course, speed, u_d, e];
        // heading loop → yaw-rate loop → steering
        let r_max = 0.7 * m.yaw_rate(u.max(0.3 * self.cruise));
        // no feed-forward of a cusp's curvature (the boat stops there and turns on the spot)
        let r_ff = if cusp.is_some_and(|(_, d)| d < 1.0) {
            0.0
        } else {
            r_ff.clamp(-0.5 * r_max, 0.5 * r_max)
        };
        let r_d = (r_ff + k_psi * e).clamp(-r_max, r_max);
        let ky = m.yaw_gain(u);
        let sigma_raw = (m.yaw_beta * r_d + self.gains.yaw_rate * (r_d - r)) / ky + self.i_yaw;
        let sigma = sigma_raw.clamp(-1.0, 1.0);
        if sigma == sigma_raw {
            self.i_yaw = (self.i_yaw + self.gains.yaw_integral * (r_d - r) * h).clamp(-0.5, 0.5);
        }
        // speed loop → throttle
        // braking (and holding still while turning on the spot) three times as stiff
        let k_u = if u > u_d || f == 0.0 { 3.0 } else { 1.0 } * self.gains.speed;
        let tau_raw = (m.beta * u_d + k_u * (u_d - u)) / m.alpha + self.i_speed;
        let mut tau = tau_raw.clamp(-m.reverse, 1.0);
        if tau == tau_raw {
            self.i_speed =
                (self.i_speed + self.gains.speed_integral * (u_d - u) * h).clamp(-0.5, 0.5);
        }
        // thrusters mixed from both commands saturate: keep |τ| + |σ| within reach, steering
        // first down to half
        let smax = if f == 0.0 && m.turns_at_rest() {
            0.5 // turning on the spot: gently, the thrusters' asymmetry pushes the boat on
        } else {
            (1.0 - tau.abs()).max(0.5)
        };
        let sigma = sigma.clamp(-smax, smax);
        // never faster than the scenario's speed: no forward throttle at or above C
        let cap = ((self.cruise - ground) / SPEED_RAMP).clamp(0.0, 1.0);
        if tau > 0.0 {
            tau *= cap;
        }
        (tau, sigma)
    }
}

impl ThrustController for TrackController {
    fn command(&mut self, time_s: f64, eta: [f64; 3], nu: [f64; 3]) -> ThrustCommand {
        let h = match self.last_time {
            None => 0.05,
            Some(t) => time_s - t,
        };
        if h.is_nan() || h <= 1e-6 || !eta.iter().chain(&nu).all(|x| x.is_finite()) {
            return self.last.clone();
        }
        self.last_time = Some(time_s);
        self.ident.observe(Sample {
            t: time_s,
            u: nu[0],
            r: nu[2],
        });
        let (tau, sigma) = self.decide(time_s, h.min(0.5), eta, nu);
        tracing::trace!(
            t = time_s,
            x = eta[0],
            y = eta[1],
            psi = eta[2],
            u = nu[0],
            r = nu[2],
            segment = self.segment,
            tau,
            sigma,
            course = self.dbg[0],
            speed = self.dbg[1],
            u_d = self.dbg[2],
            heading_error = self.dbg[3],
            "track"
        );
        self.ident.sent(time_s, tau, sigma);
        self.decisions += 1;
        self.last = ThrustCommand {
            thrusters: self
                .wiring
                .iter()
                .map(|(x, n)| (tau * x + sigma * n).clamp(-1.0, 1.0))
                .collect(),
            surge: tau,
            yaw: sigma,
        };
        self.last.clone()
    }

    fn reset(&mut self) {
        // the vehicle restarted: its clock and the boat's motion start again; what was
        // identified about the boat still holds
        self.last_time = None;
        self.ident.anchor = None;
        self.ident.sent.clear();
        self.since = None;
        self.i_speed = 0.0;
        self.i_yaw = 0.0;
        self.track = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rescue_core::vessel::{rk4_step, VesselState};

    fn scenario() -> Scenario {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/paper-table2.toml"
        );
        Scenario::from_toml_str(&std::fs::read_to_string(p).unwrap(), p).unwrap()
    }

    fn vessel(name: &str) -> VesselParams {
        let p = format!("{}/../vessels/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        VesselParams::from_toml_str(&std::fs::read_to_string(&p).unwrap(), &p).unwrap()
    }

    /// A boat the controller does not know.
    enum Plant {
        /// The vessel model (eqs 11-13) under the sitl's RC mixing.
        Model(VesselParams),
        /// ArduPilot SITL's rover-style boat (SIM_Rover.cpp): `u̇ = a (τ U - u)/U`, yaw rate
        /// `σ u / R` (no turning at rest), in a current.
        Kinematic {
            top: f64,
            accel: f64,
            radius: f64,
            current: [f64; 2],
        },
    }

    struct Flight {
        arrived: bool,
        min_clearance: f64,
        top_speed: f64,
        time: f64,
        worst_at: [f64; 3],
    }

    /// Flies `plant` from `start` (heading `psi`) with commands 0.1 s late, 20 Hz feedback, for
    /// at most `t_max` s or until within 2 m of the goal.
    fn fly(plant: &Plant, start: [f64; 2], psi: f64, t_max: f64) -> (Flight, TrackController) {
        let sc = scenario();
        let field = FlowField::from_scenario(&sc).unwrap();
        let mut c =
            TrackController::new(&sc, ResponseMap::generic(), &VesselParams::otter()).unwrap();
        let mut s = VesselState {
            eta: [start[0], start[1], psi],
            nu: [0.0; 3],
        };
        let goal = field.goal();
        let dt = 0.01;
        let mut queue = std::collections::VecDeque::from(vec![(0.0, 0.0); 2]);
        let mut cmd = (0.0, 0.0);
        let mut f = Flight {
            arrived: false,
            min_clearance: f64::INFINITY,
            top_speed: 0.0,
            time: 0.0,
            worst_at: [0.0; 3],
        };
        for k in 0..(t_max / dt) as usize {
            let t = k as f64 * dt;
            if k % 5 == 0 {
                let out = c.command(t, s.eta, s.nu);
                queue.push_back((out.surge, out.yaw));
                cmd = queue.pop_front().unwrap();
            }
            let (tau, sigma) = cmd;
            match plant {
                Plant::Model(p) => {
                    let th = &p.thrusters.thrusters;
                    let forces: Vec<f64> = th
                        .iter()
                        .map(|t| {
                            let [bx, _, bn] = t.column();
                            let l = (tau * bx.signum() * f64::from(u8::from(bx.abs() > 1e-9))
                                + if bn.abs() > 1e-9 {
                                    sigma * bn.signum()
                                } else {
                                    0.0
                                })
                            .clamp(-1.0, 1.0);
                            if l >= 0.0 {
                                l * t.max_forward
                            } else {
                                l * t.max_reverse
                            }
                        })
                        .collect();
                    let g = p.thrusters.generalized_force(&forces);
                    s = rk4_step(p, &s, [g[0], g[1], g[2]], [0.0; 2], dt);
                }
                Plant::Kinematic {
                    top,
                    accel,
                    radius,
                    current,
                } => {
                    // u through the water; the body velocity reported is over ground
                    let (sn, cs) = s.eta[2].sin_cos();
                    let uw = s.nu[0] - (cs * current[0] + sn * current[1]);
                    let uw = uw + accel * (tau * top - uw) / top * dt;
                    let r = sigma.clamp(-1.0, 1.0) * uw / radius;
                    s.eta[2] = wrap_angle(s.eta[2] + r * dt);
                    let (sn, cs) = s.eta[2].sin_cos();
                    let vn = uw * cs + current[0];
                    let ve = uw * sn + current[1];
                    s.eta[0] += vn * dt;
                    s.eta[1] += ve * dt;
                    s.nu = [cs * vn + sn * ve, -sn * vn + cs * ve, r];
                }
            }
            let p = Vec3::new(s.eta[0], s.eta[1], 0.0);
            let cl = field.clearance(&p);
            if cl < f.min_clearance {
                f.min_clearance = cl;
                f.worst_at = [t, p.x, p.y];
            }
            f.top_speed = f.top_speed.max(s.nu[0].hypot(s.nu[1]));
            f.time = t;
            if (p - goal).norm() < 2.0 {
                f.arrived = true;
                break;
            }
        }
        (f, c)
    }

    fn report(name: &str, f: &Flight, c: &TrackController) {
        let m = c.map();
        eprintln!(
            "{name}: arrived {} in {:.1} s, min clearance {:.3} m, top speed {:.2} m/s, \
             plans {}, worst at t {:.1} ({:.2}, {:.2}); latency {:.2} s, K_u {:.2} m/s, T_u {:.2} s, K_r(1) {:.2} rad/s, at rest {:.2}",
            f.arrived,
            f.time,
            f.min_clearance,
            f.top_speed,
            c.plans,
            f.worst_at[0],
            f.worst_at[1],
            f.worst_at[2],
            c.latency(),
            m.top_speed(),
            1.0 / m.beta,
            m.yaw_rate(1.0),
            m.yaw_a / m.yaw_beta
        );
    }

    /// Seeded starts south-west of the paper's start, in open water, any heading.
    fn starts(n: usize, seed: u64) -> Vec<([f64; 2], f64)> {
        use rand::{Rng, SeedableRng};
        let field = FlowField::from_scenario(&scenario()).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut out = vec![([-4.69, 0.55], 0.785)];
        while out.len() < n {
            let p = [rng.gen_range(-8.0..2.0), rng.gen_range(-4.0..4.0)];
            if field.clearance(&Vec3::new(p[0], p[1], 0.0)) > 1.5 {
                out.push((
                    p,
                    rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
                ));
            }
        }
        out
    }

    /// ArduPilot SITL's motorboat as the harness models it (SIM_Rover.cpp: 8 m/s, 2 s lag, a
    /// 0.9 m turning radius at full steering, no turning at rest) in the 0.17 m/s drift
    /// measured there while booting.
    fn ardupilot_like() -> Plant {
        Plant::Kinematic {
            top: 8.0,
            accel: 4.0,
            radius: 0.9,
            current: [-0.17, 0.0],
        }
    }

    /// The plan from where ArduPilot's motorboat is when it is ready (it drifted to N -7.34
    /// E -0.04 while booting) enters a dead-end pocket at (15.9, 21.7) and comes back out of
    /// it: the reference cuts it off by a chord at least D0 + margin clear, leaving no cusp
    /// and a shorter path; every point of the reference is checked against the obstacles.
    #[test]
    fn the_reference_cuts_an_out_and_back_pocket_off_by_a_clear_chord() {
        let sc = scenario();
        let field = FlowField::from_scenario(&sc).unwrap();
        let mut c =
            TrackController::new(&sc, ResponseMap::generic(), &VesselParams::otter()).unwrap();
        let start = [-7.34, -0.04];
        let plan = rescue_core::planner::plan(&field, Vec3::new(start[0], start[1], 0.0));
        let raw: Vec<[f64; 2]> = plan.points.iter().map(|q| [q.x, q.y]).collect();
        let raw_clear: Vec<f64> = plan.points.iter().map(|q| field.clearance(q)).collect();
        let before = TrackedPath::new(raw, raw_clear, plan.reached, &c.sched, &c.guide);
        let tip = before
            .cusp
            .iter()
            .position(|&k| k)
            .expect("the plan has its pocket");
        let p = before.points[tip];
        assert!((p[0] - 15.9).hypot(p[1] - 21.7) < 0.5, "cusp at {p:?}");
        let t0 = std::time::Instant::now();
        c.plan_from(start);
        eprintln!("plan + cut: {:.3} s", t0.elapsed().as_secs_f64());
        let after = c.track.clone().unwrap();
        assert!(!after.cusp.iter().any(|&k| k), "a cusp is left");
        assert!(
            after.length() < before.length() - 4.0,
            "{:.1} m vs {:.1} m",
            after.length(),
            before.length()
        );
        let mut least = f64::INFINITY;
        for w in after.points.windows(2) {
            for m in 0..=10 {
                let t = f64::from(m) / 10.0;
                let q = [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ];
                least = least.min(field.clearance(&Vec3::new(q[0], q[1], 0.0)));
            }
        }
        let floor = sc.planner.d0 + POCKET_MARGIN;
        let planned = before
            .clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert!(
            least >= floor.min(planned) - 1e-3,
            "reference {least:.3} m, plan {planned:.3} m"
        );
        eprintln!(
            "pocket cut: {:.1} m -> {:.1} m, least clearance {least:.3} m (plan {planned:.3} m)",
            before.length(),
            after.length()
        );
    }

    #[test]
    fn a_boat_that_steers_only_with_way_on_is_identified_as_such() {
        let (_, c) = fly(&ardupilot_like(), [-4.69, 0.55], 0.785, IDENT_TIME + 1.0);
        let m = c.map();
        assert_eq!(c.rest_yaw_rate().map(|k| k < 0.25), Some(true), "{m:?}");
        assert!(!m.turns_at_rest(), "{m:?}");
        // K_r(1 m/s) = 1/0.9 rad/s
        let k = m.yaw_rate(1.0);
        assert!((0.5..2.0).contains(&k), "K_r(1) = {k:.2} rad/s");
        let (_, c) = fly(
            &Plant::Model(vessel("otter")),
            [-4.69, 0.55],
            0.785,
            IDENT_TIME + 1.0,
        );
        assert!(c.map().turns_at_rest(), "{:?}", c.map());
    }

    /// A boat that cannot turn at rest, in a drift: the planned path's out-and-back pocket
    /// (a cusp it could leave only stern first) is cut off the reference, and it arrives
    /// D0 - 0.05 clear, never faster than C through the water.
    #[test]
    fn a_boat_that_steers_only_with_way_on_arrives_clear_of_d0() {
        let sc = scenario();
        let mut worst = f64::INFINITY;
        for (p, psi) in starts(6, 11) {
            let (f, c) = fly(&ardupilot_like(), p, psi, 400.0);
            report(&format!("ardupilot-like from {p:.2?}"), &f, &c);
            assert!(f.arrived, "from {p:?}");
            assert!(
                f.min_clearance >= sc.planner.d0 - 0.05,
                "from {p:?}: {:.3} m",
                f.min_clearance
            );
            // over ground: the drift adds to the speed through the water
            assert!(f.top_speed <= sc.planner.speed + 0.17 + 0.03, "from {p:?}");
            worst = worst.min(f.min_clearance);
        }
        eprintln!("ardupilot-like: worst clearance {worst:.3} m over 6 starts");
    }

    #[test]
    fn one_law_flies_unknown_boats_clear_of_d0_and_never_faster_than_c() {
        let sc = scenario();
        let (d0, c) = (sc.planner.d0, sc.planner.speed);
        let plants = [
            ("otter", Plant::Model(vessel("otter")), d0 - 0.05),
            ("motorboat", Plant::Model(vessel("motorboat")), d0 - 0.05),
        ];
        for (name, plant, floor) in &plants {
            let mut worst = f64::INFINITY;
            for (k, (p, psi)) in starts(6, 11).into_iter().enumerate() {
                let (f, ctl) = fly(plant, p, psi, 400.0);
                report(&format!("{name} start {k} {p:.2?}"), &f, &ctl);
                assert!(f.arrived, "{name} from {p:?}");
                assert!(
                    f.min_clearance >= *floor,
                    "{name} from {p:?}: {:.3} m",
                    f.min_clearance
                );
                // over ground: the current adds to the speed through the water
                let drift = if matches!(plant, Plant::Kinematic { .. }) {
                    0.5
                } else {
                    0.0
                };
                assert!(
                    f.top_speed <= c + drift + 0.03,
                    "{name} from {p:?}: {:.2} m/s",
                    f.top_speed
                );
                worst = worst.min(f.min_clearance);
            }
            eprintln!("{name}: worst clearance {worst:.3} m over 6 starts");
        }
    }
}
