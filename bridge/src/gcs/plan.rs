//! From a scenario to a mission: plan with the core for an autopilot that flies up to
//! `--margin` off its legs (the obstacles inflated by that tracking tolerance:
//! [`plan_for_autopilot`]), decimate the path into waypoints whose legs keep `D0 + --margin`
//! from the obstacles wherever the path leaves room (and say where it does not,
//! [`MarginReport`]), and put them on the WGS-84 ellipsoid about home.

use rescue_core::flow::FlowField;
use rescue_core::metrics::clearance_to;
use rescue_core::planner::{plan, Plan};
use rescue_core::scenario::Scenario;
use rescue_core::Vec3;

use super::mission::{home_item, waypoint_item};
use super::session::MissionPlan;
use super::waypoints::{decimate, segment_min, DecimateConfig, Decimation};
use crate::geo::{Geodetic, LocalFrame};

/// A planned path and the waypoints taken from it (local NED, m).
#[derive(Clone, Debug)]
pub struct PlannedPath {
    /// The flow field of the scenario.
    pub field: FlowField,
    /// The planner's result.
    pub plan: Plan,
    /// The waypoints, start left out, goal last.
    pub waypoints: Vec<Vec3>,
    /// Smallest clearance over the waypoint segments (start to first waypoint included), m.
    pub min_segment_clearance: f64,
    /// The decimation: the path (the plan's points, the goal appended), its kept points and
    /// legs. Leg `k` (from 1) ends at waypoint `k`, i.e. mission item `k` on ArduPilot.
    pub decimation: Decimation,
    /// The path the decimation took its points from, m (NED): the plan's points and the goal,
    /// out-and-back pockets cut off ([`crate::gcs::track::cut_pockets`]).
    pub path: Vec<Vec3>,
    /// Where the margin holds and where it does not.
    pub margin: MarginReport,
}

/// How far an uploaded waypoint may lie from the planned one, m: `MISSION_ITEM_INT` carries
/// 1e-7° (1.11 cm of latitude, less of longitude), rounded to the nearest, so each coordinate
/// moves by at most 0.56 cm. Legs are certified `need + ROUNDING_M` from the obstacles, so that
/// the uploaded legs keep `need`.
pub const ROUNDING_M: f64 = 0.01;

/// A run of consecutive legs where the margin does not hold (the planned path itself passes
/// closer than `D0 + margin`): there the mission keeps the planned points.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FallbackStretch {
    /// First leg of the run (leg `k` ends at waypoint `k`).
    pub first_leg: usize,
    /// Last leg of the run.
    pub last_leg: usize,
    /// Length of the run, m.
    pub length_m: f64,
    /// Least clearance of the planned points over the run, m.
    pub path_min_clearance_m: f64,
    /// Least clearance of the run's legs, m (measured, see [`segment_min`]).
    pub min_clearance_m: f64,
    /// The obstacle nearest to the run's closest point (index in the scenario).
    pub obstacle: usize,
}

/// Where the uploaded legs keep `D0 + margin` from every obstacle surface, and where not.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MarginReport {
    /// The scenario's minimum permitted distance `D0`, m.
    pub d0_m: f64,
    /// The autopilot's tracking tolerance asked for (`--margin`), m.
    pub margin_m: f64,
    /// `D0 + margin`, m: the clearance every leg that holds keeps.
    pub need_m: f64,
    /// Number of legs (= waypoints).
    pub legs: usize,
    /// Legs certified to keep `need_m` (after rounding to the mission's 1e-7°).
    pub legs_held: usize,
    /// Length of all legs, m.
    pub length_m: f64,
    /// Length of the legs that hold, m.
    pub held_length_m: f64,
    /// Least clearance over all legs, m (measured).
    pub min_clearance_m: f64,
    /// The runs of legs where it does not hold.
    pub stretches: Vec<FallbackStretch>,
    /// The distance the planner kept from the obstacles, m: `D0 + margin` (a gap narrower
    /// than twice that is not threaded), or `D0` where the planner found no way keeping
    /// `D0 + margin` ([`plan_for_autopilot`]).
    pub planned_d0_m: f64,
}

impl MarginReport {
    /// Whether every leg keeps `D0 + margin`.
    pub fn holds(&self) -> bool {
        self.legs_held == self.legs
    }

    /// One line for the operator, with the numbers.
    pub fn text(&self) -> String {
        let mut head = format!(
            "margin {:.2} m (D0 {:.2} + tolerance {:.2})",
            self.need_m, self.d0_m, self.margin_m
        );
        if self.margin_m > 0.0 {
            if self.planned_d0_m > self.d0_m {
                head.push_str(&format!(
                    ", planned round gaps under {:.2} m",
                    2.0 * self.planned_d0_m
                ));
            } else {
                head.push_str(
                    ", NO way keeping it found: planned with D0 (gaps down to 2 D0 threaded)",
                );
            }
        }
        if self.holds() {
            return format!(
                "{head} holds on all {} legs, least clearance {:.2} m",
                self.legs, self.min_clearance_m
            );
        }
        let mut s = format!(
            "{head} holds on {} of {} legs ({:.1} of {:.1} m); NOT where the planned path itself \
             passes closer, where the mission keeps its points:",
            self.legs_held, self.legs, self.held_length_m, self.length_m
        );
        const SHOWN: usize = 4;
        let mut worst: Vec<&FallbackStretch> = self.stretches.iter().collect();
        worst.sort_by(|a, b| a.min_clearance_m.total_cmp(&b.min_clearance_m));
        for (k, f) in worst.iter().take(SHOWN).enumerate() {
            s.push_str(&format!(
                "{} legs {}-{} ({:.1} m) down to {:.2} m from obstacle {} (path {:.2} m)",
                if k == 0 { "" } else { ";" },
                f.first_leg,
                f.last_leg,
                f.length_m,
                f.min_clearance_m,
                f.obstacle,
                f.path_min_clearance_m
            ));
        }
        if worst.len() > SHOWN {
            s.push_str(&format!("; and {} more stretches", worst.len() - SHOWN));
        }
        s
    }
}

/// The margin report of a decimation of `path` in `field`.
fn margin_report(
    field: &FlowField,
    path: &[Vec3],
    d: &Decimation,
    d0: f64,
    cfg: &DecimateConfig,
) -> MarginReport {
    let clearance = |p: &Vec3| field.clearance(p);
    let mut r = MarginReport {
        d0_m: d0,
        margin_m: cfg.margin,
        need_m: d0 + cfg.margin,
        legs: d.legs.len(),
        legs_held: 0,
        length_m: 0.0,
        held_length_m: 0.0,
        min_clearance_m: f64::INFINITY,
        stretches: Vec::new(),
        planned_d0_m: d0,
    };
    let mut open: Option<(FallbackStretch, Vec3)> = None;
    for (k, leg) in d.legs.iter().enumerate() {
        let (a, b) = (&path[leg.from], &path[leg.to]);
        let len = (b - a).norm();
        let c = segment_min(a, b, cfg.min_probe, &clearance);
        r.length_m += len;
        r.min_clearance_m = r.min_clearance_m.min(c);
        if leg.holds {
            r.legs_held += 1;
            r.held_length_m += len;
            if let Some((f, _)) = open.take() {
                r.stretches.push(f);
            }
            continue;
        }
        // the leg's closest path point, for the obstacle it is near
        let closest = (leg.from..=leg.to)
            .min_by(|&i, &j| clearance(&path[i]).total_cmp(&clearance(&path[j])))
            .map_or(*a, |i| path[i]);
        match &mut open {
            Some((f, at)) => {
                f.last_leg = k + 1;
                f.length_m += len;
                f.min_clearance_m = f.min_clearance_m.min(c);
                if leg.path_min < f.path_min_clearance_m {
                    f.path_min_clearance_m = leg.path_min;
                    *at = closest;
                }
            }
            None => {
                open = Some((
                    FallbackStretch {
                        first_leg: k + 1,
                        last_leg: k + 1,
                        length_m: len,
                        path_min_clearance_m: leg.path_min,
                        min_clearance_m: c,
                        obstacle: 0,
                    },
                    closest,
                ))
            }
        }
        if let Some((f, at)) = &mut open {
            f.obstacle = nearest_obstacle(field, at);
        }
    }
    if let Some((f, _)) = open {
        r.stretches.push(f);
    }
    r
}

/// Index of the obstacle nearest to `p`.
fn nearest_obstacle(field: &FlowField, p: &Vec3) -> usize {
    field
        .obstacles()
        .iter()
        .enumerate()
        .map(|(i, q)| (i, clearance_to(q, p, true)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(i, _)| i)
}

/// Plans `scenario` and decimates the path. Errors (as text naming the scenario) when the
/// scenario is invalid or the planner does not reach the goal.
pub fn plan_waypoints(scenario: &Scenario, cfg: &DecimateConfig) -> Result<PlannedPath, String> {
    let field = FlowField::from_scenario(scenario).map_err(|e| e.to_string())?;
    let (plan, planned_d0) = plan_for_autopilot(scenario, &field, cfg.margin);
    if !plan.reached {
        let why = plan
            .stall
            .as_ref()
            .map(|s| {
                format!(
                    "{} at ({:.2}, {:.2}, {:.2})",
                    s.reason, s.at.x, s.at.y, s.at.z
                )
            })
            .unwrap_or_else(|| "unknown".into());
        return Err(format!(
            "the planner did not reach the goal of {:?}: {why}",
            scenario.name
        ));
    }
    let mut p = mission_from_plan(scenario, field, plan, cfg);
    p.margin.planned_d0_m = planned_d0;
    Ok(p)
}

/// The plan an autopilot that flies up to `margin` m off its legs is sent along: planned with
/// the obstacles inflated by that tracking tolerance (the planner's `D0` raised to
/// `D0 + margin`, every other setting the scenario's), so the path keeps `D0 + margin` and a
/// gap narrower than `2 (D0 + margin)` is gone round, not threaded with `D0` on both sides.
/// Where the planner finds no such way (or `margin` is 0) it is the plan with the scenario's
/// own `D0` in `field`. Returns the plan (its metrics are the real obstacles' either way) and
/// the distance the planner kept, m.
pub fn plan_for_autopilot(scenario: &Scenario, field: &FlowField, margin: f64) -> (Plan, f64) {
    let wide = inflated_field(scenario, margin).ok().flatten();
    let (p, inflated) = plan_inflated_first(wide.as_ref(), field, scenario.start_vec());
    let d0 = scenario.planner.d0;
    (p, if inflated { d0 + margin } else { d0 })
}

/// The field of `scenario` with the obstacles inflated by `margin` m (the planner's `D0`
/// raised to `D0 + margin`, every other setting the scenario's); `None` for a margin of 0.
pub fn inflated_field(scenario: &Scenario, margin: f64) -> Result<Option<FlowField>, String> {
    if margin <= 0.0 {
        return Ok(None);
    }
    let mut wide = scenario.clone();
    wide.planner.d0 += margin;
    FlowField::from_scenario(&wide)
        .map(Some)
        .map_err(|e| e.to_string())
}

/// The plan from `at` in the inflated field `wide` where it reaches the goal, else in `field`;
/// and whether it is the inflated one.
pub fn plan_inflated_first(wide: Option<&FlowField>, field: &FlowField, at: Vec3) -> (Plan, bool) {
    match wide.map(|f| plan(f, at)) {
        Some(p) if p.reached => (p, true),
        _ => (plan(field, at), false),
    }
}

/// The waypoints of a plan that reached the goal of `scenario` in `field` (see
/// [`plan_waypoints`]).
pub fn mission_from_plan(
    scenario: &Scenario,
    field: FlowField,
    plan: Plan,
    cfg: &DecimateConfig,
) -> PlannedPath {
    let mut path = plan.points.clone();
    // the last point is within the goal tolerance; the mission ends on the goal itself
    let goal = field.project(scenario.goal_vec());
    if path.last().is_some_and(|p| (p - goal).norm() > 1e-9) {
        path.push(goal);
    }
    let d0 = scenario.planner.d0;
    // out-and-back pockets (cusps) cut off by clear chords, as the thruster control's
    // reference does: no autopilot is sent into a dead end it must turn round in
    let z = path.first().map_or(0.0, |p| p.z);
    let flat: Vec<[f64; 2]> = path.iter().map(|p| [p.x, p.y]).collect();
    let clear: Vec<f64> = path.iter().map(|p| field.clearance(p)).collect();
    let (flat, _) = crate::gcs::track::cut_pockets(&field, d0, flat, clear);
    let path: Vec<Vec3> = flat.iter().map(|p| Vec3::new(p[0], p[1], z)).collect();
    let clearance = |p: &Vec3| field.clearance(p);
    let decimation = decimate(&path, d0 + cfg.margin + ROUNDING_M, d0, cfg, &clearance);
    let margin = margin_report(&field, &path, &decimation, d0, cfg);
    let waypoints = decimation.keep.iter().skip(1).map(|&i| path[i]).collect();
    PlannedPath {
        min_segment_clearance: margin.min_clearance_m,
        field,
        plan,
        waypoints,
        decimation,
        path,
        margin,
    }
}

/// The mission items of `waypoints` (local NED) about `home`.
pub fn mission_plan(home: Geodetic, waypoints: &[Vec3]) -> MissionPlan {
    let frame = LocalFrame::new(home);
    let items = waypoints
        .iter()
        .map(|p| {
            let g = frame.to_geodetic([p.x, p.y, 0.0]);
            waypoint_item(g.lat_e7(), g.lon_e7())
        })
        .collect();
    MissionPlan {
        home: home_item(home.lat_e7(), home.lon_e7(), home.alt_m),
        waypoints: items,
        local: waypoints.iter().map(|p| [p.x, p.y]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = include_str!("../../../scenarios/paper-table2.toml");

    /// From where ArduPilot's motorboat is once ready (it drifted to N -7.34 E -0.04 while
    /// booting) the planned path runs into a dead end at (15.9, 21.7) and back out: the
    /// mission does not (no two legs turn by more than a right angle, the path it is taken
    /// from keeps 1 m off the tip and D0 + the cut's margin there), and it is shorter.
    #[test]
    fn the_mission_skips_the_planned_paths_dead_end() {
        let mut s = Scenario::from_toml_str(SCENE, "paper-table2.toml").unwrap();
        s.start = [-7.34, -0.04, s.start[2]];
        // planned with D0 itself (no tolerance): the path that has the dead end
        let cfg = DecimateConfig {
            margin: 0.0,
            ..Default::default()
        };
        let p = plan_waypoints(&s, &cfg).unwrap();
        assert_eq!(p.margin.planned_d0_m, s.planner.d0);
        let mut w = vec![p.path[0]];
        w.extend(p.waypoints.iter().copied());
        for k in 1..w.len() - 1 {
            let (a, b) = (w[k] - w[k - 1], w[k + 1] - w[k]);
            let turn = (b.y.atan2(b.x) - a.y.atan2(a.x) + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(
                turn.abs() <= std::f64::consts::FRAC_PI_2,
                "waypoint {k} at ({:.2}, {:.2}) turns {:.0}°",
                w[k].x,
                w[k].y,
                turn.to_degrees()
            );
        }
        // nowhere near the dead end's tip, and the chord that replaced it keeps D0 + margin
        let tip = Vec3::new(15.93, 21.67, w[0].z);
        for q in p.path.iter().filter(|q| (**q - tip).norm() < 3.0) {
            assert!((q - tip).norm() > 1.0, "({:.2}, {:.2})", q.x, q.y);
            assert!(
                p.field.clearance(q) >= s.planner.d0 + crate::gcs::track::POCKET_MARGIN - 1e-9,
                "({:.2}, {:.2})",
                q.x,
                q.y
            );
        }
        let mission: f64 = w.windows(2).map(|l| (l[1] - l[0]).norm()).sum();
        assert!(mission < p.plan.metrics.length - 3.0, "{mission:.1} m");
    }

    #[test]
    fn paper_scene_gives_few_clear_waypoints_ending_at_the_goal() {
        let s = Scenario::from_toml_str(SCENE, "paper-table2.toml").unwrap();
        let cfg = DecimateConfig::default();
        let p = plan_waypoints(&s, &cfg).unwrap();
        assert!(p.plan.points.len() > 100);
        assert!(
            p.waypoints.len() >= 2 && p.waypoints.len() < 40,
            "{}",
            p.waypoints.len()
        );
        let goal = s.goal_vec();
        assert!((p.waypoints.last().unwrap() - goal).norm() < 1e-9);
        // planned with the obstacles inflated by the tolerance: the path goes round the
        // scene's narrow passages (the 1.0 m gap at (8, 18.5) among them) and every leg keeps
        // D0 + margin
        let m = &p.margin;
        assert_eq!(m.need_m, s.planner.d0 + cfg.margin);
        assert_eq!(m.planned_d0_m, m.need_m);
        assert_eq!(m.legs, p.waypoints.len());
        assert!(m.holds(), "{}", m.text());
        assert!(m.min_clearance_m >= m.need_m, "{}", m.text());
        assert!(
            m.text().contains("planned round gaps under"),
            "{}",
            m.text()
        );
        let path_min = p.plan.metrics.min_clearance;
        for (k, leg) in p.decimation.legs.iter().enumerate() {
            let (a, b) = (p.path[leg.from], p.path[leg.to]);
            let mut c = f64::INFINITY;
            for i in 0..=400 {
                c = c.min(p.field.clearance(&(a + (b - a) * (i as f64 / 400.0))));
            }
            if leg.holds {
                assert!(c >= m.need_m, "leg {} {leg:?}: {c}", k + 1);
            } else {
                assert!(
                    c >= leg.path_min - cfg.fallback_slack - 1e-3 && c >= path_min - 0.03,
                    "leg {} {leg:?}: {c}",
                    k + 1
                );
            }
        }
        assert!(p.min_segment_clearance >= path_min - cfg.fallback_slack - 1e-3);
    }

    /// Two round islands with a gap of `gap` m between them across the straight way from
    /// start to goal, the pair turned by `angle` and shifted across by `offset`.
    fn gap_scene(gap: f64, angle: f64, offset: f64) -> Scenario {
        let r = 3.0;
        let (s, c) = angle.sin_cos();
        // centres on the line across the way (east), the gap about (20, offset)
        let half = r + gap / 2.0;
        let centre = |k: f64| {
            let (e, n) = (offset + k * half * c, k * half * s);
            format!("[{:.4}, {:.4}, 0.0]", 20.0 + n, e)
        };
        let island = |k: f64| {
            format!(
                "[[obstacles]]\nshape = \"sphere\"\ncenter = {}\naxes = [{r}, {r}, {r}]\n\
                 exponents = [1.0, 1.0, 1.0]\n",
                centre(k)
            )
        };
        let text = format!(
            "name = \"gap {gap}\"\nstart = [0.0, 0.0, 0.0]\ngoal = [40.0, 0.0, 0.0]\n\
             [planner]\nmode = \"surface\"\nd0 = 0.5\n{}{}",
            island(-1.0),
            island(1.0)
        );
        Scenario::from_toml_str(&text, "gap scene").unwrap()
    }

    /// A gap narrower than 2 (D0 + margin) in the way is gone round, not threaded with D0 on
    /// both sides (as ArduPilot's 0.25-0.3 m off-leg tracking took 0.25 m of it in the paper
    /// scene's 1.0 m gap): over gaps of 1.0-1.9 m (≥ 2 D0, the planner with D0 alone threads
    /// them), turned and shifted, every leg keeps D0 + margin. Planned with D0, the mission
    /// would come to about D0 of the islands inside the gap.
    #[test]
    fn missions_go_round_gaps_narrower_than_twice_d0_plus_the_tolerance() {
        let cfg = DecimateConfig::default();
        let (mut cases, mut threaded_by_d0) = (0, 0);
        let mut worst = f64::INFINITY;
        for gap in [1.0, 1.3, 1.6, 1.9] {
            for angle in [0.0f64, 20.0, -35.0] {
                for offset in [0.0, 0.4, -0.7] {
                    let s = gap_scene(gap, angle.to_radians(), offset);
                    let need = s.planner.d0 + cfg.margin;
                    let p = plan_waypoints(&s, &cfg).unwrap();
                    cases += 1;
                    let m = &p.margin;
                    assert_eq!(
                        m.planned_d0_m,
                        need,
                        "gap {gap} {angle}° {offset}: {}",
                        m.text()
                    );
                    // (where the planned path runs along D0 + margin itself the mission
                    // keeps its points: within the planner's 1 mm and the 1e-7° rounding)
                    assert!(
                        p.min_segment_clearance >= need - 0.01,
                        "gap {gap} {angle}° {offset}: {}",
                        m.text()
                    );
                    worst = worst.min(p.min_segment_clearance);
                    // the plan with D0 alone goes through (the old mission)
                    let field = FlowField::from_scenario(&s).unwrap();
                    let old = plan(&field, s.start_vec());
                    if old.reached && old.metrics.min_clearance < need - 0.1 {
                        threaded_by_d0 += 1;
                    }
                }
            }
        }
        assert!(
            worst >= 0.5 + cfg.margin - 0.01,
            "least leg clearance {worst:.3} m"
        );
        // the scene is a gap scene: the planner with D0 alone threads most of them
        assert!(threaded_by_d0 * 2 > cases, "{threaded_by_d0} of {cases}");
    }

    #[test]
    fn mission_items_round_trip_through_geodetic() {
        let home: Geodetic = "47.3977419,8.5455938,488".parse().unwrap();
        let wps = [Vec3::new(40.0, 40.0, 0.0), Vec3::new(-10.0, 5.0, 0.0)];
        let m = mission_plan(home, &wps);
        let frame = LocalFrame::new(home);
        for (item, w) in m.waypoints.iter().zip(&wps) {
            let ne = frame.to_ned_surface_e7(item.x, item.y);
            assert!(
                (ne[0] - w.x).abs() < 0.02 && (ne[1] - w.y).abs() < 0.02,
                "{ne:?} vs {w:?}"
            );
        }
        assert_eq!(m.home.x, home.lat_e7());
        assert_eq!(m.local[0], [40.0, 40.0]);
    }
}
