//! The moving harbour: a uniform current, the drifting person and traffic, with the geometry a
//! rescue boat needs about them — where the person will be, where to meet them, how close a
//! vessel will pass, which encounter it is under the COLREGs, and the space-time clearance of a
//! flown track.
//!
//! Everything is in the local NED frame on the water plane (`[north, east]`, metres, seconds;
//! course and heading from north towards east). Times are from the start of the run.
//!
//! # Scenario keys
//! ```toml
//! [current]
//! velocity = [0.0, 0.3]          # m/s, NED, uniform and steady
//!
//! [target]                        # the person in the water; the goal follows them
//! position = [40.0, 10.0]         # at t = 0, m
//! leeway = [0.05, 0.0]            # m/s, wind drift on top of the current (optional)
//!
//! [[traffic]]                     # a moving vessel: a superquadric hull, centre at t = 0 …
//! shape = "ferry"
//! center = [20.0, 60.0, 0.0]
//! axes = [6.0, 6.0, 3.0]
//! exponents = [1.0, 1.0, 1.0]
//! velocity = [0.0, -1.5]          # … and either a constant velocity, m/s
//! # waypoints = [[20.0, 0.0], [30.0, 0.0]]   # or a loop centre → waypoints → centre …
//! # speed = 1.5                               # … at this speed, m/s
//! ```
//!
//! A traffic hull keeps its axes aligned with north and east while it moves (superquadrics here
//! are not rotated); use round hulls (`a = b`) for vessels that turn. The person is a point.

use serde::{Deserialize, Serialize};

use crate::distance::shortest_distance_2d;
use crate::obstacle::{Superellipse, Superquadric};
use crate::scenario::ObstacleSpec;
use crate::{Error, Vec3};

/// A planar vector `[north, east]`.
pub type Vec2 = [f64; 2];

fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: Vec2, k: f64) -> Vec2 {
    [a[0] * k, a[1] * k]
}
fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn norm(a: Vec2) -> f64 {
    a[0].hypot(a[1])
}

/// The `[current]` table: a uniform, steady water current.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentSpec {
    /// Velocity of the water, m/s, `[north, east]`.
    pub velocity: Vec2,
}

/// The `[target]` table: the person in the water, who drifts with the current plus a leeway.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Position at `t = 0`, m, `[north, east]`.
    pub position: Vec2,
    /// Wind drift relative to the water, m/s (default none).
    #[serde(default)]
    pub leeway: Vec2,
}

impl TargetSpec {
    /// Drift velocity over ground: the current plus the leeway, m/s.
    pub fn drift(&self, current: Vec2) -> Vec2 {
        add(current, self.leeway)
    }

    /// Position at time `t`, m.
    pub fn position_at(&self, current: Vec2, t: f64) -> Vec2 {
        add(self.position, scale(self.drift(current), t))
    }
}

/// One `[[traffic]]` entry: a hull and how it moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficSpec {
    /// A label ("ferry", "tug", ...).
    #[serde(default = "default_label")]
    pub shape: String,
    /// Centre `(x0, y0, z0)` at `t = 0`, m, NED.
    pub center: [f64; 3],
    /// Semi-axes `(a, b, c)`, m.
    pub axes: [f64; 3],
    /// Exponents `(d, e, f)`; `d, e ≥ 1` (a convex waterline).
    pub exponents: [f64; 3],
    /// Constant velocity over ground, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec2>,
    /// A loop: from the centre through these points and back to the centre, repeated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<Vec2>>,
    /// Speed along the loop, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
}

/// How a traffic vessel moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// A constant velocity, m/s.
    Constant(Vec2),
    /// A closed polyline sailed at a constant speed.
    Loop {
        /// Vertices, the first being the start; the last leg returns to it.
        points: Vec<Vec2>,
        /// Speed, m/s.
        speed: f64,
        /// Cumulative length at each vertex (and the whole loop last), m.
        cumulative: Vec<f64>,
    },
}

/// A traffic vessel: a hull moving by a [`Motion`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Traffic {
    /// Hull at `t = 0`.
    pub hull: Superquadric,
    /// Its motion.
    pub motion: Motion,
}

fn default_label() -> String {
    "vessel".into()
}

impl TrafficSpec {
    /// A round vessel: a sphere of `radius` m centred at `center` (m, NED) at `t = 0`,
    /// moving at `velocity` (m/s over ground).
    pub fn round(center: Vec2, velocity: Vec2, radius: f64) -> Self {
        TrafficSpec {
            shape: default_label(),
            center: [center[0], center[1], 0.0],
            axes: [radius, radius, radius],
            exponents: [1.0, 1.0, 1.0],
            velocity: Some(velocity),
            waypoints: None,
            speed: None,
        }
    }

    /// The traffic that crosses the paper's scene in the moving-harbour benchmarks and tests:
    /// three round vessels of 1.5 m, from (14, 24) south at 0.6 m/s, from (38, 24) west at
    /// 0.5 m/s and from (26, 44) south at 0.5 m/s, across the boat's way to (40, 40).
    pub fn paper_crossing() -> Vec<Self> {
        [
            ([14.0, 24.0], [0.0, -0.6]),
            ([38.0, 24.0], [-0.5, 0.0]),
            ([26.0, 44.0], [0.0, -0.5]),
        ]
        .into_iter()
        .map(|(p, v)| TrafficSpec::round(p, v, 1.5))
        .collect()
    }

    /// The hull at `t = 0` as an obstacle entry.
    pub fn hull(&self) -> ObstacleSpec {
        ObstacleSpec {
            shape: self.shape.clone(),
            center: self.center,
            axes: self.axes,
            exponents: self.exponents,
        }
    }

    /// Validates the entry (`index` is its place in the file, for messages) and builds it.
    pub fn build(&self, index: usize) -> Result<Traffic, Error> {
        let what = |k: &str| format!("traffic {index} {k}");
        for (i, v) in self.center.iter().enumerate() {
            finite(&what(&format!("center[{i}]")), *v)?;
        }
        for i in 0..3 {
            positive(&what(&format!("axes[{i}]")), self.axes[i])?;
        }
        // Convex waterline (exponents ≥ 1): the space-time check brackets its distance minimum.
        for i in 0..2 {
            let e = self.exponents[i];
            if !(e.is_finite() && e >= 1.0) {
                return Err(Error::OutOfRange {
                    what: what(&format!("exponents[{i}]")),
                    value: e,
                    expected: "≥ 1 (a convex hull)".into(),
                });
            }
        }
        positive(&what("exponents[2]"), self.exponents[2])?;
        let motion = match (&self.velocity, &self.waypoints, self.speed) {
            (Some(v), None, None) => {
                finite(&what("velocity[0]"), v[0])?;
                finite(&what("velocity[1]"), v[1])?;
                Motion::Constant(*v)
            }
            (None, Some(wps), Some(speed)) => {
                positive(&what("speed"), speed)?;
                if wps.is_empty() {
                    return Err(Error::OutOfRange {
                        what: what("waypoints"),
                        value: 0.0,
                        expected: "at least one waypoint".into(),
                    });
                }
                let mut points = vec![[self.center[0], self.center[1]]];
                for (k, w) in wps.iter().enumerate() {
                    finite(&what(&format!("waypoints[{k}][0]")), w[0])?;
                    finite(&what(&format!("waypoints[{k}][1]")), w[1])?;
                    points.push(*w);
                }
                let mut cumulative = vec![0.0];
                for k in 0..points.len() {
                    let next = points[(k + 1) % points.len()];
                    cumulative.push(cumulative[k] + norm(sub(next, points[k])));
                }
                if *cumulative.last().unwrap_or(&0.0) <= 0.0 {
                    return Err(Error::OutOfRange {
                        what: what("waypoints"),
                        value: 0.0,
                        expected: "a loop of positive length".into(),
                    });
                }
                Motion::Loop {
                    points,
                    speed,
                    cumulative,
                }
            }
            _ => {
                return Err(Error::OutOfRange {
                    what: what("motion"),
                    value: f64::NAN,
                    expected: "either `velocity`, or `waypoints` with `speed`".into(),
                })
            }
        };
        Ok(Traffic {
            hull: self.hull().superquadric(),
            motion,
        })
    }
}

fn finite(what: &str, v: f64) -> Result<(), Error> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::NotFinite {
            what: what.into(),
            value: v,
        })
    }
}

fn positive(what: &str, v: f64) -> Result<(), Error> {
    finite(what, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::NotPositive {
            what: what.into(),
            value: v,
        })
    }
}

impl Traffic {
    /// Centre `[north, east]` at time `t`, m.
    pub fn position_at(&self, t: f64) -> Vec2 {
        let c0 = [self.hull.center.x, self.hull.center.y];
        match &self.motion {
            Motion::Constant(v) => add(c0, scale(*v, t)),
            Motion::Loop {
                points,
                speed,
                cumulative,
            } => {
                let (k, s) = loop_leg(cumulative, speed * t);
                let a = points[k];
                let b = points[(k + 1) % points.len()];
                let len = cumulative[k + 1] - cumulative[k];
                if len <= 0.0 {
                    a
                } else {
                    add(a, scale(sub(b, a), s / len))
                }
            }
        }
    }

    /// Velocity over ground at time `t`, m/s.
    pub fn velocity_at(&self, t: f64) -> Vec2 {
        match &self.motion {
            Motion::Constant(v) => *v,
            Motion::Loop {
                points,
                speed,
                cumulative,
            } => {
                let (k, _) = loop_leg(cumulative, speed * t);
                let d = sub(points[(k + 1) % points.len()], points[k]);
                let len = norm(d);
                if len <= 0.0 {
                    [0.0, 0.0]
                } else {
                    scale(d, speed / len)
                }
            }
        }
    }

    /// The hull where it is at time `t`.
    pub fn hull_at(&self, t: f64) -> Superquadric {
        let p = self.position_at(t);
        let mut q = self.hull.clone();
        q.center = Vec3::new(p[0], p[1], q.center.z);
        q
    }

    /// The hull's waterline at time `t` (`None` if the hull does not reach the water plane).
    pub fn waterline_at(&self, t: f64) -> Option<Superellipse> {
        self.hull_at(t).cross_section(0.0)
    }
}

/// The leg `k` and the distance along it for an arc length `s` on the loop.
fn loop_leg(cumulative: &[f64], s: f64) -> (usize, f64) {
    let total = cumulative[cumulative.len() - 1];
    let s = s.rem_euclid(total);
    // cumulative is increasing: the last vertex at or before s.
    let k = cumulative.partition_point(|&c| c <= s).saturating_sub(1);
    let k = k.min(cumulative.len() - 2);
    (k, s - cumulative[k])
}

/// Where and when a boat at `boat`, sailing straight at `speed`, meets a target at `target`
/// drifting at `drift` (intercept, not chase).
///
/// `|target + drift·t − boat| = speed·t` is the quadratic
/// `(|v|² − s²) t² + 2 (d·v) t + |d|² = 0` with `d = target − boat`, `v = drift`; the least
/// non-negative root is the earliest meeting. `None` when the boat can never catch up.
pub fn intercept(boat: Vec2, speed: f64, target: Vec2, drift: Vec2) -> Option<(f64, Vec2)> {
    let d = sub(target, boat);
    let a = dot(drift, drift) - speed * speed;
    let b = 2.0 * dot(d, drift);
    let c = dot(d, d);
    if c == 0.0 {
        return Some((0.0, target));
    }
    let t = if a.abs() < 1e-12 {
        // Equal speeds: a linear equation; only a target coming closer is met.
        if b < 0.0 {
            -c / b
        } else {
            return None;
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let r = disc.sqrt();
        // Stable roots of a t² + b t + c.
        let q = -0.5 * (b + b.signum() * r);
        let (t1, t2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        let (lo, hi) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
        if lo >= 0.0 {
            lo
        } else if hi >= 0.0 {
            hi
        } else {
            return None;
        }
    };
    Some((t, add(target, scale(drift, t))))
}

/// Closest point of approach of two points moving at constant velocities: time from now
/// (never negative) and distance, from the relative position `rel = other − own` and relative
/// velocity `rel_vel = v_other − v_own`.
pub fn closest_approach(rel: Vec2, rel_vel: Vec2) -> (f64, f64) {
    let vv = dot(rel_vel, rel_vel);
    let t = if vv <= 1e-18 {
        0.0
    } else {
        (-dot(rel, rel_vel) / vv).max(0.0)
    };
    (t, norm(add(rel, scale(rel_vel, t))))
}

/// An encounter between our boat and another vessel, from our side (COLREG rules 13-17).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Encounter {
    /// No risk of collision within the horizon.
    Clear,
    /// Rule 14: reciprocal courses; both alter course to starboard.
    HeadOn,
    /// Rule 15: the other vessel crosses from our starboard side; we keep out of its way and,
    /// in this implementation, do so by altering to starboard (passing astern of it).
    CrossingGiveWay,
    /// Rule 15/17: the other vessel crosses from our port side; we stand on (keep course and
    /// speed) while the other gives way, and act only to avoid collision.
    CrossingStandOn,
    /// Rule 13: we overtake it; we keep out of its way (either side).
    Overtaking,
    /// Rule 13/17: it overtakes us; we stand on.
    BeingOvertaken,
}

impl Encounter {
    /// Whether we must keep out of the other vessel's way.
    pub fn give_way(self) -> bool {
        matches!(
            self,
            Encounter::HeadOn | Encounter::CrossingGiveWay | Encounter::Overtaking
        )
    }

    /// Whether the rules ask us to alter course to starboard (rule 14; rule 15 as implemented).
    pub fn alter_to_starboard(self) -> bool {
        matches!(self, Encounter::HeadOn | Encounter::CrossingGiveWay)
    }
}

/// Settings of [`classify`]: when there is a risk of collision, and the sector limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncounterRules {
    /// Closest approach below which there is a risk of collision, m.
    pub safe_distance: f64,
    /// Look-ahead within which the closest approach counts, s.
    pub horizon: f64,
    /// Half-width of the head-on sector about the bow (and of the other's bow), deg. Rule 14
    /// speaks of "nearly reciprocal"; 10° is a common reading.
    pub head_on_deg: f64,
    /// Limit of "abaft the beam" for overtaking, deg from the bow (rule 13: 22.5° abaft the beam).
    pub overtaking_deg: f64,
}

impl Default for EncounterRules {
    fn default() -> Self {
        Self {
            safe_distance: 10.0,
            horizon: 60.0,
            head_on_deg: 10.0,
            overtaking_deg: 112.5,
        }
    }
}

/// Relative bearing of `to` seen from `from` with course `course`, deg in (−180, 180]:
/// positive to starboard.
pub fn relative_bearing(from: Vec2, course: f64, to: Vec2) -> f64 {
    let d = sub(to, from);
    let bearing = d[1].atan2(d[0]);
    wrap_deg((bearing - course).to_degrees())
}

fn wrap_deg(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

/// The encounter with a vessel at `other` moving at `other_vel`, seen from our boat at `own`
/// moving at `own_vel` (COLREG rules 13-15 geometry; risk of collision by closest approach).
///
/// Courses come from the velocities; a vessel at rest has no course, and an encounter with it
/// is [`Encounter::Clear`] for the rules (it is still an obstacle to keep clear of).
pub fn classify(
    own: Vec2,
    own_vel: Vec2,
    other: Vec2,
    other_vel: Vec2,
    rules: &EncounterRules,
) -> Encounter {
    const STILL: f64 = 0.05; // m/s
    if norm(own_vel) < STILL || norm(other_vel) < STILL {
        return Encounter::Clear;
    }
    let (t_cpa, d_cpa) = closest_approach(sub(other, own), sub(other_vel, own_vel));
    if d_cpa >= rules.safe_distance || t_cpa > rules.horizon {
        return Encounter::Clear;
    }
    let own_course = own_vel[1].atan2(own_vel[0]);
    let other_course = other_vel[1].atan2(other_vel[0]);
    // Where the other is from our bow, and where we are from its bow.
    let beta = relative_bearing(own, own_course, other);
    let alpha = relative_bearing(other, other_course, own);
    if beta.abs() > rules.overtaking_deg {
        return Encounter::BeingOvertaken;
    }
    if alpha.abs() > rules.overtaking_deg {
        return Encounter::Overtaking;
    }
    if beta.abs() <= rules.head_on_deg && alpha.abs() <= rules.head_on_deg {
        return Encounter::HeadOn;
    }
    if beta > 0.0 {
        Encounter::CrossingGiveWay
    } else {
        Encounter::CrossingStandOn
    }
}

/// Least distance between a flown track and a moving hull, in space and time.
///
/// `track` holds `(t, [north, east])` samples in time order. Between two samples both the boat
/// and the hull move linearly, so the boat's path relative to the hull is a segment; the
/// distance to the hull's convex waterline is a convex function along it, and its minimum is
/// bracketed by golden-section search (to 1 mm). Negative inside the hull. Returns the distance
/// and the time it occurs.
pub fn track_clearance(track: &[(f64, Vec2)], traffic: &Traffic) -> Option<(f64, f64)> {
    let first = track.first()?;
    let wl0 = traffic.waterline_at(0.0)?;
    let c0 = wl0.center;
    // Relative position of the boat in the hull's frame at t: p(t) − (c(t) − c0).
    let rel = |t: f64, p: Vec2| sub(p, sub(traffic.position_at(t), c0));
    let dist = |q: Vec2| shortest_distance_2d(&wl0, q, None).distance;
    let mut best = (dist(rel(first.0, first.1)), first.0);
    for w in track.windows(2) {
        let ((ta, pa), (tb, pb)) = (w[0], w[1]);
        if tb.partial_cmp(&ta) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let (ra, rb) = (rel(ta, pa), rel(tb, pb));
        // Golden-section search for the minimum over s ∈ [0, 1]. A loop vessel may turn within
        // the window; its position is then piecewise linear, and the search still gives an
        // upper bound checked at the ends below.
        let at = |s: f64| {
            let t = ta + s * (tb - ta);
            let p = add(pa, scale(sub(pb, pa), s));
            (dist(rel(t, p)), t)
        };
        let seg = norm(sub(rb, ra));
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        let g = 0.5 * (5.0_f64.sqrt() - 1.0);
        let mut x1 = hi - g * (hi - lo);
        let mut x2 = lo + g * (hi - lo);
        let (mut f1, mut f2) = (at(x1).0, at(x2).0);
        while (hi - lo) * seg > 1e-3 {
            if f1 < f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - g * (hi - lo);
                f1 = at(x1).0;
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + g * (hi - lo);
                f2 = at(x2).0;
            }
        }
        for s in [0.0, 0.5 * (lo + hi), 1.0] {
            let (d, t) = at(s);
            if d < best.0 {
                best = (d, t);
            }
        }
    }
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_hull(center: Vec2, r: f64, velocity: Option<Vec2>) -> TrafficSpec {
        TrafficSpec {
            shape: "vessel".into(),
            center: [center[0], center[1], 0.0],
            axes: [r, r, 2.0],
            exponents: [1.0, 1.0, 1.0],
            velocity,
            waypoints: None,
            speed: None,
        }
    }

    fn constant(center: Vec2, r: f64, v: Vec2) -> Traffic {
        round_hull(center, r, Some(v)).build(0).unwrap()
    }

    #[test]
    fn intercept_meets_the_drifting_target_at_the_same_instant() {
        // A closed form checked by construction on a spread of cases: the boat's straight run
        // and the target's drift end at the same point at the same time.
        for (k, (target, drift, speed)) in [
            ([30.0, 0.0], [0.0, 0.5], 2.0),
            ([0.0, 30.0], [-0.3, -0.2], 1.5),
            ([10.0, -5.0], [1.0, 0.0], 1.2),
            ([-20.0, 4.0], [0.0, 0.0], 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            let (t, p) = intercept([0.0, 0.0], speed, target, drift).expect("reachable");
            assert!(t > 0.0, "case {k}");
            assert!(
                (norm(p) - speed * t).abs() < 1e-9,
                "case {k}: boat arrives at t"
            );
            let q = add(target, scale(drift, t));
            assert!(norm(sub(p, q)) < 1e-9, "case {k}: target is there at t");
        }
        // A target faster than the boat running away is never met.
        assert!(intercept([0.0, 0.0], 1.0, [10.0, 0.0], [2.0, 0.0]).is_none());
        // Intercepting beats chasing: aiming at where the person is now, re-aimed every 0.1 s,
        // takes longer than the intercept time.
        let (target, drift, speed) = ([30.0, 0.0], [0.0, 0.8], 1.5);
        let (t_int, _) = intercept([0.0, 0.0], speed, target, drift).unwrap();
        let (mut boat, mut t) = ([0.0, 0.0], 0.0);
        let dt = 0.01;
        while norm(sub(add(target, scale(drift, t)), boat)) > 0.05 {
            let d = sub(add(target, scale(drift, t)), boat);
            boat = add(boat, scale(d, speed * dt / norm(d)));
            t += dt;
        }
        assert!(t > t_int * 1.02, "chase {t:.2} s vs intercept {t_int:.2} s");
    }

    #[test]
    fn closest_approach_of_crossing_tracks() {
        // Other 10 m east moving west at 1 m/s, we move north at 1 m/s: closest after 5 s, at
        // 5·√2 m.
        let (t, d) = closest_approach([0.0, 10.0], [-1.0, -1.0]);
        assert!((t - 5.0).abs() < 1e-12);
        assert!((d - 50f64.sqrt()).abs() < 1e-12);
        // Other 10 m east moving west at 1 m/s, we at rest: it runs us down after 10 s.
        let (t, d) = closest_approach([0.0, 10.0], [0.0, -1.0]);
        assert!((t - 10.0).abs() < 1e-12 && d.abs() < 1e-12);
        let (t, d) = closest_approach([0.0, 10.0], [0.0, 1.0]);
        assert_eq!(t, 0.0, "opening: closest now");
        assert!((d - 10.0).abs() < 1e-12);
    }

    #[test]
    fn encounters_follow_rules_13_to_15() {
        let r = EncounterRules::default();
        // Head-on: it comes down our course.
        assert_eq!(
            classify([0.0, 0.0], [1.0, 0.0], [40.0, 0.5], [-1.0, 0.0], &r),
            Encounter::HeadOn
        );
        // From starboard, crossing westwards ahead of us: we give way.
        assert_eq!(
            classify([0.0, 0.0], [1.0, 0.0], [20.0, 20.0], [0.0, -1.0], &r),
            Encounter::CrossingGiveWay
        );
        // From port, crossing eastwards: we stand on.
        assert_eq!(
            classify([0.0, 0.0], [1.0, 0.0], [20.0, -20.0], [0.0, 1.0], &r),
            Encounter::CrossingStandOn
        );
        // We overtake a slower vessel ahead on the same course.
        assert_eq!(
            classify([0.0, 0.0], [2.0, 0.0], [20.0, 1.0], [0.5, 0.0], &r),
            Encounter::Overtaking
        );
        assert_eq!(
            classify([20.0, 1.0], [0.5, 0.0], [0.0, 0.0], [2.0, 0.0], &r),
            Encounter::BeingOvertaken
        );
        // Far apart: no risk, no encounter.
        assert_eq!(
            classify([0.0, 0.0], [1.0, 0.0], [0.0, 100.0], [1.0, 0.0], &r),
            Encounter::Clear
        );
        assert!(Encounter::HeadOn.alter_to_starboard() && Encounter::HeadOn.give_way());
        assert!(!Encounter::CrossingStandOn.give_way());
    }

    #[test]
    fn looping_traffic_follows_its_waypoints() {
        let t = TrafficSpec {
            waypoints: Some(vec![[10.0, 0.0], [10.0, 10.0]]),
            speed: Some(2.0),
            ..round_hull([0.0, 0.0], 1.0, None)
        }
        .build(3)
        .unwrap();
        // Loop 10 + 10 + √200 m at 2 m/s.
        assert_eq!(t.position_at(0.0), [0.0, 0.0]);
        assert_eq!(t.position_at(2.5), [5.0, 0.0]);
        assert_eq!(t.position_at(7.5), [10.0, 5.0]);
        assert_eq!(t.velocity_at(7.5), [0.0, 2.0]);
        let period = (20.0 + 200f64.sqrt()) / 2.0;
        let p = t.position_at(period + 2.5);
        assert!((p[0] - 5.0).abs() < 1e-9 && p[1].abs() < 1e-9);
    }

    #[test]
    fn bad_traffic_names_the_entry_and_the_key() {
        let mut spec = round_hull([0.0, 0.0], 1.0, Some([1.0, f64::NAN]));
        let e = spec.build(4).unwrap_err().to_string();
        assert!(e.contains("traffic 4 velocity[1]"), "{e}");
        spec.velocity = None;
        let e = spec.build(4).unwrap_err().to_string();
        assert!(e.contains("traffic 4 motion"), "{e}");
        spec.waypoints = Some(vec![[1.0, 1.0]]);
        spec.speed = Some(-1.0);
        let e = spec.build(4).unwrap_err().to_string();
        assert!(e.contains("traffic 4 speed"), "{e}");
        spec.speed = Some(1.0);
        spec.exponents = [0.5, 1.0, 1.0];
        let e = spec.build(4).unwrap_err().to_string();
        assert!(e.contains("traffic 4 exponents[0]"), "{e}");
    }

    #[test]
    fn space_time_clearance_sees_a_pass_between_samples() {
        // A vessel of radius 2 crosses eastwards along x = 10 at 2 m/s, passing x = 10,
        // y = 0 at t = 5; our boat runs north at 2 m/s and passes (10, 0) at t = 5 too.
        // Sampled every 4 s (t = 0, 4, 8) neither sample is close, but in between they collide.
        let ship = constant([10.0, -10.0], 2.0, [0.0, 2.0]);
        let track: Vec<(f64, Vec2)> = [0.0, 4.0, 8.0]
            .iter()
            .map(|&t| (t, [2.0 * t, 0.0]))
            .collect();
        let at_samples = track
            .iter()
            .map(|&(t, p)| norm(sub(p, ship.position_at(t))) - 2.0)
            .fold(f64::INFINITY, f64::min);
        assert!(at_samples > 0.0, "{at_samples}");
        let (d, t) = track_clearance(&track, &ship).unwrap();
        assert!((d + 2.0).abs() < 1e-2, "fully inside at the crossing: {d}");
        assert!((t - 5.0).abs() < 0.05, "{t}");
        // A parallel track 5 m away keeps 3 m.
        let track: Vec<(f64, Vec2)> = (0..=8)
            .map(|k| (f64::from(k), [10.0 + 5.0, -10.0 + 2.0 * f64::from(k)]))
            .collect();
        let (d, _) = track_clearance(&track, &ship).unwrap();
        assert!((d - 3.0).abs() < 1e-3, "{d}");
    }

    #[test]
    fn target_drifts_with_current_and_leeway() {
        let t = TargetSpec {
            position: [40.0, 10.0],
            leeway: [0.1, 0.0],
        };
        assert_eq!(t.drift([0.0, 0.5]), [0.1, 0.5]);
        let p = t.position_at([0.0, 0.5], 10.0);
        assert!((p[0] - 41.0).abs() < 1e-12 && (p[1] - 15.0).abs() < 1e-12);
    }
}
