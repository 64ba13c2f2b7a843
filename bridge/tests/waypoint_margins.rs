//! The uploaded mission keeps `D0 + --margin` from every obstacle wherever its report says so,
//! on a distribution of cluttered harbour scenes (`rescue_core::harbour`, fixed seeds).
//!
//! Truth: the core's shortest distance to each superquadric (`distance::shortest_distance`,
//! a cold start, so the global foot), independent of the flow field's clearance the decimation
//! certifies with, sampled along every leg as uploaded (the waypoints rounded to the mission
//! items' 1e-7° and converted back), at most 1 cm apart where a leg comes within 1 cm of what it
//! promises. `RESCUE_MARGIN_SEEDS=N` runs N scenes instead of 100.

use rescue_bridge::gcs::plan::{mission_plan, plan_waypoints};
use rescue_bridge::gcs::waypoints::{DecimateConfig, Leg};
use rescue_bridge::geo::{Geodetic, LocalFrame};
use rescue_core::distance::shortest_distance;
use rescue_core::harbour::{harbour_scene, HarbourConfig};
use rescue_core::obstacle::Superquadric;
use rescue_core::Vec3;

/// Clearance of `p` from the truth: the least cold shortest distance over the obstacles.
fn truth(obstacles: &[Superquadric], p: &Vec3) -> f64 {
    obstacles
        .iter()
        .map(|q| shortest_distance(q, p, None).distance)
        .fold(f64::INFINITY, f64::min)
}

/// The least clearance along `a → b` if it is at least `target`, else the first sample below
/// it: samples `max(c - target, 1 cm)` apart (1-Lipschitz: nothing between two samples at least
/// 1 cm above `target` dips below it by more than 5 mm).
fn leg_min(obstacles: &[Superquadric], a: &Vec3, b: &Vec3, target: f64) -> f64 {
    let len = (b - a).norm();
    let mut t = 0.0;
    let mut worst = f64::INFINITY;
    loop {
        let p = if len > 0.0 {
            a + (b - a) * (t / len)
        } else {
            *a
        };
        let c = truth(obstacles, &p);
        worst = worst.min(c);
        if c < target || t >= len {
            return worst;
        }
        t = (t + (c - target).max(0.01)).min(len);
    }
}

#[test]
fn uploaded_legs_keep_the_margin_where_the_report_says_it_holds() {
    // a tight autopilot (ours) and the default tolerance
    for margin in [0.5, 1.5] {
        check(margin);
    }
}

fn check(margin: f64) {
    let seeds: u64 = std::env::var("RESCUE_MARGIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let home: Geodetic = "-35.363261,149.165230,584".parse().unwrap();
    let frame = LocalFrame::new(home);
    let cfg = DecimateConfig {
        margin,
        ..Default::default()
    };
    let hc = HarbourConfig::default();
    let (mut scenes, mut planned, mut legs, mut held, mut stretches) = (0, 0, 0, 0, 0);
    let (mut len_all, mut len_held) = (0.0, 0.0);
    let (mut worst_held, mut worst_fallback) = ((f64::INFINITY, 0), (f64::INFINITY, 0));
    let mut all_hold = 0;
    for seed in 0..seeds {
        scenes += 1;
        let s = harbour_scene(seed, &hc);
        let Ok(p) = plan_waypoints(&s, &cfg) else {
            continue;
        };
        planned += 1;
        let obstacles = s.superquadrics();
        let m = &p.margin;
        let need = s.planner.d0 + cfg.margin;
        assert_eq!(m.need_m, need);
        assert_eq!(m.legs, p.waypoints.len(), "seed {seed}");
        // the legs as uploaded: the mission items' integers back in the local frame
        let items = mission_plan(home, &p.waypoints);
        let mut at = vec![p.path[0]];
        at.extend(items.waypoints.iter().map(|it| {
            let ne = frame.to_ned_surface_e7(it.x, it.y);
            Vec3::new(ne[0], ne[1], 0.0)
        }));
        assert_eq!(at.len(), p.decimation.legs.len() + 1);
        let mut seed_min = f64::INFINITY;
        for (k, leg) in p.decimation.legs.iter().enumerate() {
            let (a, b) = (at[k], at[k + 1]);
            assert!((a - p.path[leg.from]).norm() < 0.01 && (b - p.path[leg.to]).norm() < 0.01);
            legs += 1;
            len_all += (b - a).norm();
            let target = if leg.holds {
                need
            } else {
                Leg::fallback_target(leg.path_min, s.planner.d0, &cfg) - 0.01
            };
            let c = leg_min(&obstacles, &a, &b, target);
            seed_min = seed_min.min(c);
            if leg.holds {
                held += 1;
                len_held += (b - a).norm();
                assert!(
                    c >= need,
                    "seed {seed}: leg {} said to hold {need} m comes to {c:.4} m ({leg:?})",
                    k + 1
                );
                if c < worst_held.0 {
                    worst_held = (c, seed);
                }
            } else {
                // a fallback leg is as clear as the planned points it replaces, less the slack
                // (and the rounding), and never inside an obstacle
                assert!(
                    c >= target && c > 0.0,
                    "seed {seed}: fallback leg {} comes to {c:.4} m, its points {:.4} m",
                    k + 1,
                    leg.path_min
                );
                if c < worst_fallback.0 {
                    worst_fallback = (c, seed);
                }
            }
        }
        assert_eq!(
            m.legs_held,
            p.decimation.legs.iter().filter(|l| l.holds).count()
        );
        stretches += m.stretches.len();
        if m.holds() {
            all_hold += 1;
            assert!(m.stretches.is_empty() && !m.text().contains("NOT"));
        } else {
            assert!(m.text().contains("NOT where"), "seed {seed}: {}", m.text());
        }
        // the report's least clearance is the legs' (the planned ones; rounding ≤ 1 cm)
        assert!(
            (m.min_clearance_m - seed_min).abs() < 0.02 || seed_min >= m.min_clearance_m,
            "seed {seed}: reported {} truth {seed_min}",
            m.min_clearance_m
        );
    }
    println!(
        "{scenes} harbour scenes, {planned} planned; need D0 + {} m; {legs} legs, {held} hold \
         ({:.1} % of the legs, {:.1} % of the length); {all_hold} missions hold everywhere; \
         {stretches} fallback stretches; worst holding leg {:.3} m (seed {}), worst fallback leg \
         {:.3} m (seed {})",
        cfg.margin,
        100.0 * held as f64 / legs.max(1) as f64,
        100.0 * len_held / len_all.max(1e-9),
        worst_held.0,
        worst_held.1,
        worst_fallback.0,
        worst_fallback.1
    );
    assert!(planned * 10 >= scenes * 8, "{planned} of {scenes} planned");
    assert!(held > 0);
}
