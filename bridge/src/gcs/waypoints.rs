//! From a planned path to the waypoints an autopilot flies, with a clearance margin that holds
//! where the report says it holds.
//!
//! # The rule
//! An autopilot flies straight legs between waypoints, within its tracking tolerance `m` (m: how
//! far off a leg it may fly, corner cuts included; `rescue bridge --margin`). A leg whose every
//! point is at least `need = D0 + m` from every obstacle surface keeps a boat that stays within
//! `m` of it at least `D0` (the minimum permitted distance, paper eq 42) from them. [`decimate`]
//! walks the planner's streamline (a point every `step` metres) and keeps, from the last kept
//! point `i`:
//! 1. a leg that **holds**: the furthest path point `j` (at most [`DecimateConfig::max_segment`]
//!    away, and not beyond the first path point that is itself closer than `need`) whose chord
//!    `i → j` is certified at least `need` from every obstacle; where the chords cut too close
//!    the legs get shorter, i.e. the mission keeps more waypoints;
//! 2. where no leg from `i` can hold, because the planned path itself passes closer than `need`
//!    (a gap narrower than the margin) or because even the next path point's chord dips below
//!    it, a **fallback** leg: the planned points are kept, and a chord skips some of them only
//!    where it is certified no closer than the least clearance `c` of the points it replaces,
//!    less [`DecimateConfig::fallback_slack`] but never more than [`DecimateConfig::min_probe`]
//!    below `min(c, D0)`. A fallback leg ends at the first path point that is
//!    clear by `need` again, so that the next leg can hold. Each leg carries its numbers
//!    ([`Leg`]) for an honest report.
//!
//! # Certificates
//! Clearance is the Euclidean distance to the nearest obstacle surface (the core's
//! `FlowField::clearance`), which is 1-Lipschitz: between two probes `a`, `b` of clearance
//! `c_a`, `c_b` on a segment, no point is closer than `(c_a + c_b - |ab|)/2`. [`segment_bound`]
//! steps by `c - need` (sphere tracing, at least [`DecimateConfig::min_probe`]) and returns the
//! least of these pair bounds: a lower bound on the segment's clearance, exact up to the
//! distance solver, not a sample.

use rescue_core::Vec3;

/// Settings of [`decimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecimateConfig {
    /// The autopilot's tracking tolerance `m`, m: every leg that holds keeps `D0 + m` from every
    /// obstacle surface (`rescue bridge --margin`).
    pub margin: f64,
    /// Longest leg, m (autopilots cross-track better over shorter legs).
    pub max_segment: f64,
    /// How much closer than the planned points it replaces a fallback chord may come, m.
    pub fallback_slack: f64,
    /// Smallest step of the clearance probe along a chord, m.
    pub min_probe: f64,
}

/// The tracking tolerance assumed of an autopilot when none is given (`--margin`), m: ArduPilot
/// Rover's motorboat (SITL, its defaults: 3 m/s wind, 0.5 m/s tide) was measured 0.24-0.30 m
/// off its legs where they thread a gap after a turn, plus 0.2 m of slack.
pub const TRACKING_TOLERANCE_M: f64 = 0.5;

impl Default for DecimateConfig {
    /// Margin [`TRACKING_TOLERANCE_M`], legs of at most 40 m, fallback slack 2 cm, probes of
    /// at least 5 mm.
    fn default() -> Self {
        Self {
            margin: TRACKING_TOLERANCE_M,
            max_segment: 40.0,
            fallback_slack: 0.02,
            min_probe: 0.005,
        }
    }
}

/// A certified lower bound of the clearance along the straight segment `a → b`, m, if that
/// bound is at least `need`; otherwise some value below `need` (the probe stops at the first
/// pair bound below `need`). See the module docs.
pub fn segment_bound(
    a: &Vec3,
    b: &Vec3,
    need: f64,
    min_probe: f64,
    clearance: &dyn Fn(&Vec3) -> f64,
) -> f64 {
    let len = (b - a).norm();
    let mut c_prev = clearance(a);
    if len == 0.0 || c_prev < need {
        return c_prev;
    }
    let dir = (b - a) / len;
    let mut bound = c_prev;
    let mut t = 0.0;
    loop {
        let step = (c_prev - need).max(min_probe).min(len - t);
        t += step;
        let c = clearance(&(a + dir * t));
        bound = bound.min(c).min(0.5 * (c_prev + c - step));
        if bound < need || t >= len {
            return bound;
        }
        c_prev = c;
    }
}

/// The least clearance along `a → b`, m, measured (not certified): probes `max(c/20, probe)`
/// apart, so that between two probes the true minimum is below the least probe by at most a few
/// millimetres.
pub fn segment_min(a: &Vec3, b: &Vec3, probe: f64, clearance: &dyn Fn(&Vec3) -> f64) -> f64 {
    let len = (b - a).norm();
    let mut worst = clearance(a);
    if len == 0.0 {
        return worst;
    }
    let dir = (b - a) / len;
    let mut t = 0.0;
    let mut c = worst;
    while t < len {
        t = (t + (c.abs() / 20.0).max(probe)).min(len);
        c = clearance(&(a + dir * t));
        worst = worst.min(c);
    }
    worst
}

/// One leg of a decimated path: from path point `from` to path point `to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// Index of the path point the leg starts at.
    pub from: usize,
    /// Index of the path point the leg ends at.
    pub to: usize,
    /// Whether the leg is certified at least `need` from every obstacle surface.
    pub holds: bool,
    /// The certified lower bound of the leg's clearance, m: `≥ need` where it holds; a fallback
    /// leg that skips planned points is at least [`Leg::fallback_target`] (a leg between
    /// consecutive planned points is what the planner made, its bound whatever it is).
    pub bound: f64,
    /// Least clearance of the planned points `from..=to`, m.
    pub path_min: f64,
}

impl Leg {
    /// What a fallback chord over points of least clearance `path_min` must keep (m): that less
    /// the slack of `cfg`, but no more than its `min_probe` below `min(path_min, d0)`.
    pub fn fallback_target(path_min: f64, d0: f64, cfg: &DecimateConfig) -> f64 {
        (path_min - cfg.fallback_slack).max(path_min.min(d0) - cfg.min_probe)
    }
}

/// The result of [`decimate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Decimation {
    /// The clearance every holding leg keeps, m.
    pub need: f64,
    /// Indices of the kept path points, the first and the last included.
    pub keep: Vec<usize>,
    /// The legs between consecutive kept points.
    pub legs: Vec<Leg>,
}

/// Decimates `path` into legs that keep `need` (m) from every obstacle wherever the path leaves
/// room, and fall back to the planned points where it does not (see the module docs; `d0` the
/// minimum permitted distance, m).
pub fn decimate(
    path: &[Vec3],
    need: f64,
    d0: f64,
    cfg: &DecimateConfig,
    clearance: &dyn Fn(&Vec3) -> f64,
) -> Decimation {
    let n = path.len();
    let clear: Vec<f64> = path.iter().map(clearance).collect();
    let mut out = Decimation {
        need,
        keep: if n == 0 { Vec::new() } else { vec![0] },
        legs: Vec::new(),
    };
    let mut i = 0;
    while i + 1 < n {
        // The furthest candidate: within max_segment, and (for a leg that holds) not beyond the
        // first path point closer than `need`.
        let within = |j: usize| j == i + 1 || (path[j] - path[i]).norm() <= cfg.max_segment;
        let mut last_wide = i;
        if clear[i] >= need {
            let mut j = i + 1;
            while j < n && clear[j] >= need && within(j) {
                last_wide = j;
                j += 1;
            }
        }
        let holds_to = |j: usize| segment_bound(&path[i], &path[j], need, cfg.min_probe, clearance);
        if let Some(j) = gallop(i, last_wide, |j| holds_to(j) >= need) {
            out.legs.push(Leg {
                from: i,
                to: j,
                holds: true,
                bound: holds_to(j),
                path_min: clear[i..=j].iter().copied().fold(f64::INFINITY, f64::min),
            });
            out.keep.push(j);
            i = j;
            continue;
        }
        // Fallback: the planned points, a chord only where it is as clear as the points it
        // replaces (less the slack), up to the first point that is clear by `need` again.
        let mut end = i + 1;
        while end + 1 < n && clear[end] < need && within(end + 1) {
            end += 1;
        }
        let path_min = |j: usize| clear[i..=j].iter().copied().fold(f64::INFINITY, f64::min);
        let target = |j: usize| Leg::fallback_target(path_min(j), d0, cfg);
        let ok = |j: usize| {
            segment_bound(&path[i], &path[j], target(j), cfg.min_probe, clearance) >= target(j)
        };
        let j = gallop(i + 1, end, ok).unwrap_or(i + 1);
        out.legs.push(Leg {
            from: i,
            to: j,
            holds: false,
            bound: segment_bound(
                &path[i],
                &path[j],
                f64::NEG_INFINITY,
                cfg.min_probe,
                clearance,
            )
            .max(segment_bound(
                &path[i],
                &path[j],
                target(j),
                cfg.min_probe,
                clearance,
            )),
            path_min: path_min(j),
        });
        out.keep.push(j);
        i = j;
    }
    out
}

/// The largest `j` in `lo + 1..=hi` with `ok(j)`, searched by doubling then bisection (for the
/// greedy rule "as far as the chord stays clear", `ok` is taken as monotone; every `j` returned
/// satisfies `ok`). `lo` itself is not tested; `None` if the range is empty or `ok(lo + 1)`
/// fails.
fn gallop(lo: usize, hi: usize, ok: impl Fn(usize) -> bool) -> Option<usize> {
    if hi <= lo || !ok(lo + 1) {
        return None;
    }
    let mut good = lo + 1;
    let mut step = 1;
    let mut bad = None;
    while good < hi {
        let probe = (good + step).min(hi);
        if ok(probe) {
            good = probe;
            step *= 2;
        } else {
            bad = Some(probe);
            break;
        }
    }
    if let Some(mut bad) = bad {
        while bad - good > 1 {
            let mid = good + (bad - good) / 2;
            if ok(mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
    }
    Some(good)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of radius 5 at (20, 0) in the plane.
    fn disc(p: &Vec3) -> f64 {
        (Vec3::new(p.x - 20.0, p.y, 0.0)).norm() - 5.0
    }

    /// Brute-force minimum clearance along a segment (1 mm samples).
    fn dense_min(a: &Vec3, b: &Vec3, f: &dyn Fn(&Vec3) -> f64) -> f64 {
        let n = ((b - a).norm() / 0.001).ceil().max(1.0) as usize;
        (0..=n)
            .map(|k| f(&(a + (b - a) * (k as f64 / n as f64))))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_segment_bound_is_a_lower_bound_and_tight() {
        // chords passing the disc at 0.3 .. 3 m, and one through it
        for (k, y) in [5.3, 5.8, 6.5, 8.0, 2.0].iter().enumerate() {
            let (a, b) = (Vec3::new(0.0, *y, 0.0), Vec3::new(40.0, *y, 0.0));
            let truth = dense_min(&a, &b, &disc);
            let need = truth - 0.01;
            let bound = segment_bound(&a, &b, need, 0.005, &disc);
            if truth > 0.0 {
                assert!(
                    bound >= need && bound <= truth + 1e-9,
                    "{k}: {bound} {truth}"
                );
            }
            // asking for a little more than the truth always fails
            assert!(segment_bound(&a, &b, truth + 1e-6, 0.005, &disc) < truth + 1e-6);
            assert!((segment_min(&a, &b, 0.005, &disc) - truth).abs() < 0.003);
        }
    }

    #[test]
    fn gallop_finds_the_last_good_index() {
        for limit in 0..20 {
            let got = gallop(3, 15, |j| j <= limit);
            let want = if limit < 4 { None } else { Some(limit.min(15)) };
            assert_eq!(got, want, "limit {limit}");
        }
        assert_eq!(gallop(3, 3, |_| true), None);
    }

    #[test]
    fn straight_clear_path_keeps_ends_only() {
        let path: Vec<Vec3> = (0..=30).map(|i| Vec3::new(0.0, i as f64, 0.0)).collect();
        let far = |_: &Vec3| 100.0;
        let d = decimate(&path, 2.0, 0.5, &DecimateConfig::default(), &far);
        assert_eq!(d.keep, vec![0, 30]);
        assert!(d.legs.iter().all(|l| l.holds));
    }

    #[test]
    fn max_segment_splits_long_legs() {
        let path: Vec<Vec3> = (0..=100).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect();
        let far = |_: &Vec3| 100.0;
        let cfg = DecimateConfig {
            max_segment: 30.0,
            ..Default::default()
        };
        let k = decimate(&path, 2.0, 0.5, &cfg, &far).keep;
        assert_eq!(k.first(), Some(&0));
        assert_eq!(k.last(), Some(&100));
        for w in k.windows(2) {
            assert!((path[w[1]] - path[w[0]]).norm() <= 30.0);
        }
    }

    /// From (0,0) round the disc at radius `r` to (40,0): `n` arc points.
    fn round_the_disc(r: f64, n: usize) -> Vec<Vec3> {
        let mut path = vec![Vec3::new(0.0, 0.0, 0.0)];
        for k in 0..=n {
            let a = std::f64::consts::PI * (1.0 - k as f64 / n as f64);
            path.push(Vec3::new(20.0 + r * a.cos(), r * a.sin(), 0.0));
        }
        path.push(Vec3::new(40.0, 0.0, 0.0));
        path
    }

    #[test]
    fn a_wide_path_round_a_disc_keeps_the_margin_on_every_leg() {
        // the path passes 3 m from the disc, the margin asks 2 m: chords cut the corner, so the
        // legs get shorter, but every one holds
        let path = round_the_disc(8.0, 200);
        let cfg = DecimateConfig::default();
        let d = decimate(&path, 2.0, 0.5, &cfg, &disc);
        assert!(
            d.keep.len() >= 3 && d.keep.len() < 40,
            "kept {}",
            d.keep.len()
        );
        for l in &d.legs {
            assert!(l.holds, "{l:?}");
            let c = dense_min(&path[l.from], &path[l.to], &disc);
            assert!(
                c >= 2.0 && l.bound >= 2.0 && l.bound <= c + 1e-9,
                "{l:?} {c}"
            );
        }
        // a single chord from start to goal would cross the disc
        assert!(segment_bound(&path[0], path.last().unwrap(), 0.0, 0.05, &disc) < 0.0);
    }

    #[test]
    fn a_path_closer_than_the_margin_falls_back_to_its_own_points_and_says_so() {
        // the path hugs the disc at 0.6 m: no leg can keep 2 m there; the fallback legs keep
        // the planned points (a chord only where it is as clear as them less 2 cm)
        let path = round_the_disc(5.6, 400);
        let cfg = DecimateConfig::default();
        let d = decimate(&path, 2.0, 0.5, &cfg, &disc);
        let fallback: Vec<&Leg> = d.legs.iter().filter(|l| !l.holds).collect();
        assert!(!fallback.is_empty());
        for l in &d.legs {
            let c = dense_min(&path[l.from], &path[l.to], &disc);
            assert!(l.bound <= c + 1e-9, "{l:?} {c}");
            if l.holds {
                assert!(c >= 2.0, "{l:?} {c}");
            } else {
                assert!((l.path_min - 0.6).abs() < 1e-6 || l.path_min > 0.6, "{l:?}");
                assert!(c >= l.path_min - cfg.fallback_slack, "{l:?} {c}");
                assert!(c >= 0.5 - cfg.min_probe, "{l:?} {c}");
            }
        }
        // the arc is thinned (chords of about 0.9 m keep the 2 cm), not kept point by point
        assert!(d.keep.len() < 100, "{}", d.keep.len());
        let on_arc = |i: usize| (1..=401).contains(&i);
        for l in d.legs.iter().filter(|l| on_arc(l.from) && on_arc(l.to)) {
            // chords of the arc at 0.6 m that keep 0.58 m: at most 2·sqrt(2·5.6·0.02) ≈ 0.95 m
            assert!((path[l.to] - path[l.from]).norm() < 0.95, "{l:?}");
        }
    }
}
