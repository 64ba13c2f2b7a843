//! How an ArduPilot Rover flies a mission's corners, and the mission speeds that keep its
//! target path as clear as the legs.
//!
//! # What ArduPilot does (read in its public source: `AR_WPNav`, `AP_Math/SCurve`, `AP_Mission`)
//! Each leg is a jerk-limited S-curve from rest to rest (speed `WP_SPEED`, or the last
//! `DO_CHANGE_SPEED`; acceleration `WP_ACCEL`, else `min(ATC_ACCEL_MAX, ATC_DECEL_MAX)`; jerk
//! `WP_JERK`, else the acceleration). At a waypoint with a next one and no hold ("fast
//! waypoint") the next leg's S-curve starts while this one decelerates: the target is the sum of
//! both, so it leaves the corner inside. The blend starts at the first instant of this leg's
//! deceleration, with the time `r` left on it no longer than the next leg's acceleration, at
//! which the *turn mid point* (this leg `r/2` before its end plus the next leg `r/2` after its
//! start) is closer than `max(WP_RADIUS, TURN_RADIUS)` to the corner, slower than the legs'
//! speed and with less acceleration than `ATC_TURN_MAX_G`. A waypoint with a hold (param1 > 0 s)
//! is flown to a stop: no blend. A `DO_CHANGE_SPEED` is run when the navigation item before it
//! starts, i.e. it sets the speed of the leg that follows it in the list; ArduPilot applies at
//! most one speed change per 0.5 s.
//!
//! # The speeds ([`speed_plan`])
//! For every corner the blended target path ([`blend`]) is computed at a trial speed and its
//! clearance compared with what the two legs keep (at most `D0 + margin`): the corner's speed is
//! the largest, up to the scenario's speed `C`, whose blend keeps that, found by bisection down
//! to [`MIN_SPEED`]; a corner no speed keeps is flown to a stop (a 1 s hold). Each leg is flown
//! at the lower of the speeds of its two corners, so that the boat is slow both *before* a sharp
//! or tight corner and while it comes out of it.

use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MISSION_ITEM_INT_DATA};
use rescue_core::Vec3;

use super::session::MissionPlan;

/// Gravity used by ArduPilot for `ATC_TURN_MAX_G`, m/s².
const GRAVITY: f64 = 9.80665;

/// Slowest corner speed tried before a corner is flown to a stop, m/s.
pub const MIN_SPEED: f64 = 0.3;

/// The waypoint navigation settings of an ArduPilot Rover that shape its corners.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WpNav {
    /// `WP_SPEED`, m/s: the speed of a mission without `DO_CHANGE_SPEED`.
    pub speed: f64,
    /// `WP_RADIUS`, m.
    pub wp_radius: f64,
    /// `TURN_RADIUS`, m (not used by skid-steered vehicles; counted here all the same, which
    /// only makes the blend model more cautious).
    pub turn_radius: f64,
    /// Along-track acceleration of the S-curves, m/s².
    pub accel: f64,
    /// Along-track jerk of the S-curves, m/s³.
    pub jerk: f64,
    /// Lateral acceleration limit (`ATC_TURN_MAX_G` · g), m/s².
    pub lat_accel: f64,
}

impl WpNav {
    /// The parameters read from an ArduPilot to fill a [`WpNav`] ([`WpNav::from_params`]).
    pub const PARAMS: [&'static str; 8] = [
        "WP_SPEED",
        "WP_RADIUS",
        "TURN_RADIUS",
        "ATC_ACCEL_MAX",
        "ATC_DECEL_MAX",
        "WP_ACCEL",
        "WP_JERK",
        "ATC_TURN_MAX_G",
    ];

    /// ArduPilot Rover's defaults (`WP_SPEED` 2, `WP_RADIUS` 2, `TURN_RADIUS` 0.9,
    /// `ATC_ACCEL_MAX` 1, `ATC_DECEL_MAX` 0 (= the acceleration), `WP_ACCEL` 0, `WP_JERK` 0,
    /// `ATC_TURN_MAX_G` 0.6).
    pub fn ardupilot_default() -> Self {
        Self::from_params(|_| None)
    }

    /// From the parameter values `get` knows (ArduPilot's default for each it does not), with
    /// ArduPilot's rules: `WP_ACCEL` 0 → `min(ATC_ACCEL_MAX, ATC_DECEL_MAX)` (a deceleration
    /// of 0 is the acceleration, an acceleration of 0 is no limit: 20 m/s²), `WP_JERK` 0 → the
    /// acceleration, `ATC_TURN_MAX_G` at least 0.1.
    pub fn from_params(get: impl Fn(&str) -> Option<f64>) -> Self {
        let val = |n: &str, d: f64| get(n).filter(|v| v.is_finite()).unwrap_or(d);
        let atc_accel = val("ATC_ACCEL_MAX", 1.0).max(0.0);
        let atc_decel = match val("ATC_DECEL_MAX", 0.0) {
            d if d > 0.0 => d,
            _ => atc_accel,
        };
        let mut atc = atc_accel.min(atc_decel);
        if atc <= 0.0 {
            atc = 20.0;
        }
        let wp_accel = val("WP_ACCEL", 0.0);
        let accel = if wp_accel > 0.0 {
            wp_accel.min(atc)
        } else {
            atc
        };
        let wp_jerk = val("WP_JERK", 0.0);
        Self {
            speed: val("WP_SPEED", 2.0).max(0.05),
            wp_radius: val("WP_RADIUS", 2.0).max(0.0),
            turn_radius: val("TURN_RADIUS", 0.9).max(0.0),
            accel,
            jerk: if wp_jerk > 0.0 { wp_jerk } else { accel },
            lat_accel: val("ATC_TURN_MAX_G", 0.6).max(0.1) * GRAVITY,
        }
    }

    /// The radius the turn mid point must be inside for a blend, m.
    pub fn corner_radius(&self) -> f64 {
        self.wp_radius.max(self.turn_radius)
    }
}

/// One leg's S-curve from rest to rest, sampled every [`Profile::DT`] s.
#[derive(Clone, Debug)]
struct Profile {
    len: f64,
    /// Distance from the leg's start at each sample, m.
    x: Vec<f64>,
    /// Speed, m/s.
    v: Vec<f64>,
    /// End of the acceleration, s.
    accel_end: f64,
    /// Start of the deceleration, s.
    decel_start: f64,
}

impl Profile {
    const DT: f64 = 0.01;

    /// Time to go from rest to `v` with acceleration `a` and jerk `j` (s).
    fn ramp_time(v: f64, a: f64, j: f64) -> f64 {
        if v >= a * a / j {
            v / a + a / j
        } else {
            2.0 * (v / j).sqrt()
        }
    }

    /// Speed `t` s into the ramp from rest to `vp` (jerk-limited, point-symmetric).
    fn ramp_speed(t: f64, vp: f64, a: f64, j: f64) -> f64 {
        let tr = Self::ramp_time(vp, a, j);
        let t = t.clamp(0.0, tr);
        let half = |t: f64| {
            // rising half: jerk j up to accel a (or the peak of a short ramp), then constant a
            let tj = (a / j).min(tr / 2.0);
            if t <= tj {
                0.5 * j * t * t
            } else {
                0.5 * j * tj * tj + j * tj * (t - tj)
            }
        };
        if t <= tr / 2.0 {
            half(t)
        } else {
            vp - half(tr - t)
        }
    }

    fn new(len: f64, vmax: f64, a: f64, j: f64) -> Self {
        // the peak: the fastest speed ≤ vmax whose ramps up and down fit the leg
        let ramp_dist = |v: f64| v * Self::ramp_time(v, a, j) / 2.0;
        let mut vp = vmax;
        if 2.0 * ramp_dist(vp) > len {
            let (mut lo, mut hi) = (0.0, vmax);
            for _ in 0..50 {
                let m = 0.5 * (lo + hi);
                if 2.0 * ramp_dist(m) > len {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            vp = lo;
        }
        let tr = Self::ramp_time(vp, a, j);
        let tc = if vp > 1e-9 {
            ((len - 2.0 * ramp_dist(vp)) / vp).max(0.0)
        } else {
            0.0
        };
        let total = 2.0 * tr + tc;
        let n = (total / Self::DT).ceil() as usize + 1;
        let (mut x, mut v) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut pos = 0.0;
        let mut last = 0.0;
        for k in 0..n {
            let t = (k as f64 * Self::DT).min(total);
            let s = if t < tr {
                Self::ramp_speed(t, vp, a, j)
            } else if t < tr + tc {
                vp
            } else {
                Self::ramp_speed(total - t, vp, a, j)
            };
            if k > 0 {
                pos += 0.5 * (s + last) * Self::DT;
            }
            last = s;
            x.push(pos.min(len));
            v.push(s);
        }
        if let Some(e) = x.last_mut() {
            *e = len;
        }
        Self {
            len,
            x,
            v,
            accel_end: tr,
            decel_start: tr + tc,
        }
    }

    fn duration(&self) -> f64 {
        (self.x.len().saturating_sub(1)) as f64 * Self::DT
    }

    fn at(&self, t: f64) -> (f64, f64, f64) {
        let k = ((t / Self::DT).round().max(0.0) as usize).min(self.x.len() - 1);
        let k1 = (k + 1).min(self.x.len() - 1);
        let k0 = k.saturating_sub(1);
        let acc = if k1 > k0 {
            (self.v[k1] - self.v[k0]) / ((k1 - k0) as f64 * Self::DT)
        } else {
            0.0
        };
        (self.x[k], self.v[k], acc)
    }
}

/// The longest leg profile [`blend`] samples, s (30,000 samples of 0.01 s).
const MAX_PROFILE_S: f64 = 300.0;

/// The blended target path ArduPilot flies round the corner `b` between the legs `a → b`
/// (speed `v_in`) and `b → c` (speed `v_out`), every 0.05 s of the blend; empty when it does
/// not blend there (it then flies to `b` and turns). The last point is where the target is back
/// on the leg `b → c`.
pub fn blend(
    nav: &WpNav,
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    v_in: f64,
    v_out: f64,
) -> Vec<[f64; 2]> {
    let d1 = [b[0] - a[0], b[1] - a[1]];
    let d2 = [c[0] - b[0], c[1] - b[1]];
    let (l1, l2) = (d1[0].hypot(d1[1]), d2[0].hypot(d2[1]));
    if l1 < 1e-6 || l2 < 1e-6 || v_in <= 0.0 || v_out <= 0.0 {
        return Vec::new();
    }
    // A leg whose speed profile would last longer than MAX_PROFILE_S is not blended (flown to
    // the corner, then turned): it bounds the profile's samples for a mission of any extent
    // (an upload from anywhere on the globe, a speed near zero). NaN lands here too.
    let lasts = |l: f64, v: f64| l / v + 2.0 * Profile::ramp_time(v, nav.accel, nav.jerk);
    if !(lasts(l1, v_in) <= MAX_PROFILE_S && lasts(l2, v_out) <= MAX_PROFILE_S) {
        return Vec::new();
    }
    let u1 = [d1[0] / l1, d1[1] / l1];
    let u2 = [d2[0] / l2, d2[1] / l2];
    let p1 = Profile::new(l1, v_in, nav.accel, nav.jerk);
    let p2 = Profile::new(l2, v_out, nav.accel, nav.jerk);
    let t1 = p1.duration();
    let speed_min = v_in.min(v_out);
    let radius = nav.corner_radius();
    let mut t = p1.decel_start;
    let mut start = None;
    while t <= t1 {
        let r = t1 - t;
        if r <= p2.accel_end {
            let (x1, v1, a1) = p1.at(t + 0.5 * r);
            let (x2, v2, a2) = p2.at(0.5 * r);
            let pos = [
                (x1 - l1) * u1[0] + x2 * u2[0],
                (x1 - l1) * u1[1] + x2 * u2[1],
            ];
            let vel = [v1 * u1[0] + v2 * u2[0], v1 * u1[1] + v2 * u2[1]];
            let acc = [a1 * u1[0] + a2 * u2[0], a1 * u1[1] + a2 * u2[1]];
            if pos[0].hypot(pos[1]) < radius
                && vel[0].hypot(vel[1]) < speed_min
                && acc[0].hypot(acc[1]) < nav.lat_accel
            {
                start = Some(t);
                break;
            }
        }
        t += Profile::DT;
    }
    let Some(ts) = start else {
        return Vec::new();
    };
    let r = t1 - ts;
    let n = (r / 0.05).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let tau = r * k as f64 / n as f64;
            let (x1, _, _) = p1.at(ts + tau);
            let (x2, _, _) = p2.at(tau);
            [
                b[0] + (x1 - p1.len) * u1[0] + x2 * u2[0],
                b[1] + (x1 - p1.len) * u1[1] + x2 * u2[1],
            ]
        })
        .collect()
}

/// What the mission asks of the autopilot on each leg.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpeedPlan {
    /// Speed of leg `k` (from the start or waypoint `k - 1` to waypoint `k`, counted from 0),
    /// m/s.
    pub leg_speed: Vec<f64>,
    /// Waypoints flown to a stop (1 s hold): no speed kept the blend clear there.
    pub stops: Vec<bool>,
    /// Least clearance of the blended target path, over all corners, m (∞ without corners).
    pub min_blend_clearance: f64,
}

/// The speeds of the legs through `points` (the start first, then the waypoints) for an
/// autopilot with `nav`: at most `cruise`, and at each corner the fastest whose blended target
/// path keeps `min(need, the two legs' clearance) - 1 cm` (see the module). `clearance` is the
/// distance to the nearest obstacle surface.
pub fn speed_plan(
    nav: &WpNav,
    points: &[[f64; 2]],
    cruise: f64,
    need: f64,
    z: f64,
    clearance: &dyn Fn(&Vec3) -> f64,
) -> SpeedPlan {
    let n = points.len();
    let legs = n.saturating_sub(1);
    let cl = |p: [f64; 2]| clearance(&Vec3::new(p[0], p[1], z));
    let seg = |a: [f64; 2], b: [f64; 2]| {
        let a3 = Vec3::new(a[0], a[1], z);
        let b3 = Vec3::new(b[0], b[1], z);
        super::waypoints::segment_min(&a3, &b3, 0.005, clearance)
    };
    let cruise = cruise.max(MIN_SPEED);
    let mut corner_speed = vec![cruise; n];
    let mut stops = vec![false; n];
    let mut min_blend = f64::INFINITY;
    for k in 1..n.saturating_sub(1) {
        let (a, b, c) = (points[k - 1], points[k], points[k + 1]);
        let want = need.min(seg(a, b)).min(seg(b, c)) - 0.01;
        let worst = |v: f64| {
            blend(nav, a, b, c, v, v)
                .into_iter()
                .map(cl)
                .fold(f64::INFINITY, f64::min)
        };
        let w = worst(cruise);
        if w >= want {
            min_blend = min_blend.min(w);
            continue;
        }
        if worst(MIN_SPEED) < want {
            stops[k] = true;
            corner_speed[k] = MIN_SPEED;
            continue;
        }
        let (mut lo, mut hi) = (MIN_SPEED, cruise);
        for _ in 0..12 {
            let m = 0.5 * (lo + hi);
            if worst(m) >= want {
                lo = m;
            } else {
                hi = m;
            }
        }
        corner_speed[k] = lo;
        min_blend = min_blend.min(worst(lo));
    }
    let leg_speed = (0..legs)
        .map(|k| corner_speed[k].min(corner_speed[k + 1]).min(cruise))
        .collect();
    SpeedPlan {
        leg_speed,
        stops,
        min_blend_clearance: min_blend,
    }
}

/// A `DO_CHANGE_SPEED` item (frame MISSION): ground speed `speed` m/s, throttle unchanged.
pub fn change_speed_item(speed: f64) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: 1.0,
        param2: speed as f32,
        param3: -1.0,
        x: 0,
        y: 0,
        command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        frame: MavFrame::MAV_FRAME_MISSION,
        ..super::mission::waypoint_item(0, 0)
    }
}

/// `plan` (its first item a waypoint at the start, then the waypoints) with the speeds of
/// `speeds` ([`speed_plan`] of the start and the waypoints): after the start's waypoint a
/// `DO_CHANGE_SPEED` for the first leg, and one before every waypoint whose leg is flown at
/// another speed than the one before (ArduPilot runs it when the leg to that waypoint starts),
/// and a 1 s hold on the waypoints flown to a stop. The start is a waypoint of its own because
/// a boat in AUTO loiters until its first navigation item starts: a speed change before it
/// sets the loiter's speed, not the mission's (ArduPilot Rover's `ModeAuto::_enter`).
pub fn with_speeds(mut plan: MissionPlan, speeds: &SpeedPlan) -> MissionPlan {
    let mut items = Vec::with_capacity(plan.waypoints.len() * 2);
    let mut current = None;
    let mut given = plan.waypoints.drain(..);
    items.extend(given.next());
    for (k, mut w) in given.enumerate() {
        if let Some(&v) = speeds.leg_speed.get(k) {
            if current.is_none_or(|c: f64| (c - v).abs() > 0.005) {
                items.push(change_speed_item(v));
                current = Some(v);
            }
        }
        if speeds.stops.get(k + 1).copied().unwrap_or(false) {
            w.param1 = 1.0;
        }
        items.push(w);
    }
    plan.waypoints = items;
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ardupilot_rules_for_unset_parameters() {
        let d = WpNav::ardupilot_default();
        assert_eq!((d.speed, d.wp_radius, d.turn_radius), (2.0, 2.0, 0.9));
        assert_eq!((d.accel, d.jerk), (1.0, 1.0));
        assert!((d.lat_accel - 0.6 * GRAVITY).abs() < 1e-12);
        let m = WpNav::from_params(|n| match n {
            "WP_RADIUS" => Some(3.0),
            "WP_SPEED" => Some(5.0),
            "ATC_ACCEL_MAX" => Some(2.0),
            "ATC_DECEL_MAX" => Some(1.5),
            "WP_ACCEL" => Some(3.0),
            _ => None,
        });
        assert_eq!(
            (m.speed, m.corner_radius(), m.accel, m.jerk),
            (5.0, 3.0, 1.5, 1.5)
        );
    }

    #[test]
    fn a_leg_across_the_globe_or_at_a_crawl_is_not_blended() {
        // found by the `vehicle` fuzz target: a 3000 km leg once sampled 2 GB of profile
        let nav = WpNav::ardupilot_default();
        let far = blend(&nav, [0.0, 0.0], [3.0e6, 0.0], [3.0e6, 10.0], 1.0, 1.0);
        assert!(far.is_empty());
        let slow = blend(&nav, [0.0, 0.0], [10.0, 0.0], [10.0, 10.0], 1e-6, 1.0);
        assert!(slow.is_empty());
        let nan = blend(&nav, [0.0, 0.0], [10.0, 0.0], [10.0, 10.0], f64::NAN, 1.0);
        assert!(nan.is_empty());
        // a harbour corner still blends
        assert!(!blend(&nav, [0.0, 0.0], [10.0, 0.0], [10.0, 10.0], 1.0, 1.0).is_empty());
    }

    #[test]
    fn the_profile_covers_the_leg_at_no_more_than_its_speed() {
        for &(len, v) in &[(0.7, 1.0), (8.0, 1.0), (8.0, 5.0), (40.0, 2.0)] {
            let p = Profile::new(len, v, 1.0, 1.0);
            assert!((p.x.last().unwrap() - len).abs() < 1e-9);
            let top = p.v.iter().cloned().fold(0.0, f64::max);
            assert!(top <= v + 1e-9, "{len} {v}: {top}");
            // the integral of the speed is the leg (the last sample clamps the rounding)
            let walked: f64 =
                p.v.windows(2)
                    .map(|w| 0.5 * (w[0] + w[1]) * Profile::DT)
                    .sum();
            assert!(
                (walked - len).abs() < 0.02 * len + 0.01,
                "{len} {v}: {walked}"
            );
        }
    }

    /// Closed form for a right-angle corner between long legs: the blend starts as the
    /// deceleration starts, its mid point is `s (u2 - u1)` from the corner where `s` is the
    /// distance of the last half of the deceleration; for v = a²/j = 1 that half is the last
    /// jerk phase, `j t³/6` with t = 1 s: 1/6 m.
    #[test]
    fn a_right_angle_blend_cuts_by_the_closed_form() {
        let nav = WpNav::ardupilot_default();
        let pts = blend(&nav, [-20.0, 0.0], [0.0, 0.0], [0.0, 20.0], 1.0, 1.0);
        assert!(!pts.is_empty());
        // the largest distance from the two legs (x ≤ 0 on y = 0, then y ≥ 0 on x = 0)
        let deepest = pts
            .iter()
            .map(|p| p[1].max(0.0).min((-p[0]).max(0.0)))
            .fold(0.0, f64::max);
        let s = 1.0 / 6.0;
        assert!((deepest - s).abs() < 0.01, "{deepest}");
        // faster cuts deeper, until WP_RADIUS bounds the mid point
        let fast = blend(&nav, [-20.0, 0.0], [0.0, 0.0], [0.0, 20.0], 3.0, 3.0);
        let mid = fast[fast.len() / 2];
        assert!(mid[0].hypot(mid[1]) > s * 2f64.sqrt() + 0.2);
        assert!(mid[0].hypot(mid[1]) <= nav.corner_radius() + 0.05);
    }

    #[test]
    fn tight_corners_get_slower_legs_before_and_after_them() {
        // a round post (radius 0.4 m) inside a right-angle corner, 0.7 m from both legs
        let nav = WpNav::ardupilot_default();
        let pts = [[-20.0, 0.0], [0.0, 0.0], [0.0, 20.0]];
        let clearance = |p: &Vec3| {
            // distance to the point (−1.1, 1.1) less 0.4 (a round post inside the corner)
            (p.x + 1.1).hypot(p.y - 1.1) - 0.4
        };
        let fast = speed_plan(&nav, &pts, 3.0, 2.0, 0.0, &clearance);
        assert!(fast.leg_speed.iter().all(|&v| v < 3.0), "{fast:?}");
        assert_eq!(fast.leg_speed[0], fast.leg_speed[1]);
        let want = 2.0f64.min(1.1 - 0.4) - 0.01; // the legs keep 0.7 m
        assert!(
            fast.stops[1] || fast.min_blend_clearance >= want,
            "{fast:?}"
        );
        // open water: nothing to slow for
        let open = speed_plan(&nav, &pts, 1.0, 2.0, 0.0, &|_: &Vec3| 50.0);
        assert_eq!(open.leg_speed, vec![1.0, 1.0]);
    }
}
