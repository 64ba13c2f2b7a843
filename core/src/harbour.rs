//! Seeded generator of cluttered harbour scenes, the distribution the planner and the closed
//! loop are tested and benchmarked on.
//!
//! A square basin (default 60 m × 60 m, NED, corner at the origin) holds 8-30 superquadrics of
//! five kinds, all centred on the water plane `z = 0`:
//!
//! | kind | waterline | exponents `(d, e, f)` |
//! |---|---|---|
//! | sphere | circle, r 1.5-5 m | (1, 1, 1) |
//! | cylinder (flat-topped) | circle, r 1.5-5 m | (1, 1, 10) |
//! | rounded box | 1.5-6 m × 1.5-6 m half-sides | (k, k, 10), k ∈ {3, …, 10} |
//! | cone | circle, r 2-8 m, height 1-1.7 r | (1, 1, 0.3) |
//! | pier | 6-15 m long, 0.4-1 m wide half-sides, north or east | (10, 10, 10) |
//!
//! About a third of the obstacles (`overlap`) are placed so that they overlap one placed before
//! (their inscribed discs intersect), so clusters form concave pockets and notches. Start and
//! goal lie in open water (at least `open_water` from every surface, default 2 m) and at least
//! `min_separation` (default 25 m) apart. The same seed gives the same scene on every machine
//! (ChaCha8).
//!
//! Nothing here says whether a D0-clear path exists: that is for an independent check (a fine
//! grid search on the D0-grown waterline) to decide.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::metrics::clearance;
use crate::scenario::{ObstacleSpec, PlannerConfig, Scenario};
use crate::Vec3;

/// Settings of the generator. `Default` is the distribution of the safety and planner issues.
#[derive(Clone, Debug, PartialEq)]
pub struct HarbourConfig {
    /// Side of the square basin, m.
    pub basin: f64,
    /// Fewest obstacles in a scene.
    pub min_obstacles: usize,
    /// Most obstacles in a scene.
    pub max_obstacles: usize,
    /// Fraction of obstacles placed overlapping an earlier one, 0-1.
    pub overlap: f64,
    /// Least distance between start and goal, m.
    pub min_separation: f64,
    /// Least clearance of start and goal from every obstacle surface, m.
    pub open_water: f64,
    /// The planner settings written into each scene (`d0` 0.5 m by default).
    pub planner: PlannerConfig,
}

impl Default for HarbourConfig {
    fn default() -> Self {
        Self {
            basin: 60.0,
            min_obstacles: 8,
            max_obstacles: 30,
            overlap: 1.0 / 3.0,
            min_separation: 25.0,
            open_water: 2.0,
            planner: PlannerConfig::default(),
        }
    }
}

/// The kinds of obstacle the generator draws, with their relative weights.
const KINDS: [(Kind, f64); 5] = [
    (Kind::Sphere, 0.2),
    (Kind::Cylinder, 0.2),
    (Kind::RoundedBox, 0.25),
    (Kind::Cone, 0.15),
    (Kind::Pier, 0.2),
];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Sphere,
    Cylinder,
    RoundedBox,
    Cone,
    Pier,
}

/// Attempts at placing start and goal before the obstacles are drawn again.
const ENDPOINT_ATTEMPTS: usize = 400;

/// The scene of `seed` under `cfg`.
///
/// # Panics
/// If `cfg` admits no scene (an empty obstacle range, a separation longer than the basin's
/// diagonal or open water wider than the basin): a broken test setup, not user data.
pub fn harbour_scene(seed: u64, cfg: &HarbourConfig) -> Scenario {
    assert!(
        cfg.min_obstacles <= cfg.max_obstacles
            && cfg.min_separation < cfg.basin * std::f64::consts::SQRT_2
            && 2.0 * cfg.open_water < cfg.basin,
        "harbour: no scene satisfies {cfg:?}"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    loop {
        let count = rng.gen_range(cfg.min_obstacles..=cfg.max_obstacles);
        let obstacles = draw_obstacles(&mut rng, cfg, count);
        if let Some((start, goal)) = draw_endpoints(&mut rng, cfg, &obstacles) {
            return Scenario {
                name: format!("harbour seed {seed}"),
                start,
                goal,
                vessel: None,
                planner: cfg.planner.clone(),
                obstacles,
                current: None,
                target: None,
                traffic: Vec::new(),
            };
        }
    }
}

/// Scenes for the seeds `seeds`, in order.
pub fn harbour_scenes(
    seeds: std::ops::Range<u64>,
    cfg: &HarbourConfig,
) -> impl Iterator<Item = Scenario> + '_ {
    seeds.map(move |s| harbour_scene(s, cfg))
}

/// `f(i, &items[i])` for every item, on up to `threads` scoped threads, in `items`' order: the
/// harbour sweeps (tests, `track_loop`) fly their scenes independently, two per core pair.
pub fn map_on_threads<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(usize, &T) -> R + Sync,
) -> Vec<R> {
    let chunk = items.len().div_ceil(threads.max(1)).max(1);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .enumerate()
            .map(|(c, part)| {
                s.spawn(move || {
                    part.iter()
                        .enumerate()
                        .map(|(i, item)| f(c * chunk + i, item))
                        .collect::<Vec<R>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a sweep thread panicked"))
            .collect()
    })
}

fn draw_obstacles(rng: &mut ChaCha8Rng, cfg: &HarbourConfig, count: usize) -> Vec<ObstacleSpec> {
    let mut out: Vec<ObstacleSpec> = Vec::with_capacity(count);
    for _ in 0..count {
        let kind = draw_kind(rng);
        let mut spec = draw_shape(rng, kind);
        let centre = if !out.is_empty() && rng.gen_bool(cfg.overlap) {
            let anchor = &out[rng.gen_range(0..out.len())];
            overlapping_centre(rng, anchor, &spec)
        } else {
            [rng.gen_range(0.0..cfg.basin), rng.gen_range(0.0..cfg.basin)]
        };
        spec.center = [centre[0], centre[1], 0.0];
        out.push(spec);
    }
    out
}

fn draw_kind(rng: &mut ChaCha8Rng) -> Kind {
    let total: f64 = KINDS.iter().map(|(_, w)| w).sum();
    let mut pick = rng.gen_range(0.0..total);
    for (kind, w) in KINDS {
        if pick < w {
            return kind;
        }
        pick -= w;
    }
    Kind::Sphere
}

/// A shape of `kind` centred at the origin (the caller places it).
fn draw_shape(rng: &mut ChaCha8Rng, kind: Kind) -> ObstacleSpec {
    let (shape, axes, exponents) = match kind {
        Kind::Sphere => {
            let r = rng.gen_range(1.5..5.0);
            ("sphere", [r, r, r], [1.0, 1.0, 1.0])
        }
        Kind::Cylinder => {
            let r = rng.gen_range(1.5..5.0);
            (
                "cylinder",
                [r, r, rng.gen_range(3.0..6.0)],
                [1.0, 1.0, 10.0],
            )
        }
        Kind::RoundedBox => {
            let k = f64::from(rng.gen_range(3u32..=10));
            let axes = [
                rng.gen_range(1.5..6.0),
                rng.gen_range(1.5..6.0),
                rng.gen_range(3.0..6.0),
            ];
            ("box", axes, [k, k, 10.0])
        }
        Kind::Cone => {
            let r = rng.gen_range(2.0..8.0);
            ("cone", [r, r, r * rng.gen_range(1.0..1.7)], [1.0, 1.0, 0.3])
        }
        Kind::Pier => {
            let long = rng.gen_range(6.0..15.0);
            let wide = rng.gen_range(0.4..1.0);
            let height = rng.gen_range(2.0..4.0);
            let axes = if rng.gen_bool(0.5) {
                [long, wide, height]
            } else {
                [wide, long, height]
            };
            ("pier", axes, [10.0, 10.0, 10.0])
        }
    };
    ObstacleSpec {
        shape: shape.into(),
        center: [0.0; 3],
        axes,
        exponents,
    }
}

/// A centre for `spec` that makes it overlap `anchor`.
///
/// Every waterline here (exponents ≥ 1) contains the disc of its smaller semi-axis about its
/// centre, and a pier the discs of its width along its long axis. Placing the new centre closer
/// to a point of the anchor's axis than the sum of the two disc radii makes the discs, and so
/// the obstacles, overlap.
fn overlapping_centre(
    rng: &mut ChaCha8Rng,
    anchor: &ObstacleSpec,
    spec: &ObstacleSpec,
) -> [f64; 2] {
    let [a, b, _] = anchor.axes;
    let anchor_disc = a.min(b);
    // A point on the anchor's long axis, inside it by one disc radius.
    let reach = (a.max(b) - anchor_disc).max(0.0) * rng.gen_range(-1.0..1.0);
    let along = if a >= b { [reach, 0.0] } else { [0.0, reach] };
    let own_disc = spec.axes[0].min(spec.axes[1]);
    let distance = (anchor_disc + own_disc) * rng.gen_range(0.5..0.95);
    let angle = rng.gen_range(0.0..std::f64::consts::TAU);
    [
        anchor.center[0] + along[0] + distance * angle.cos(),
        anchor.center[1] + along[1] + distance * angle.sin(),
    ]
}

fn draw_endpoints(
    rng: &mut ChaCha8Rng,
    cfg: &HarbourConfig,
    obstacles: &[ObstacleSpec],
) -> Option<([f64; 3], [f64; 3])> {
    let quadrics: Vec<_> = obstacles.iter().map(ObstacleSpec::superquadric).collect();
    let mut warm = Vec::new();
    let margin = cfg.open_water.min(cfg.basin / 2.0 - 1e-6);
    let mut open_point = |rng: &mut ChaCha8Rng| -> Option<[f64; 3]> {
        for _ in 0..ENDPOINT_ATTEMPTS {
            let p = Vec3::new(
                rng.gen_range(margin..cfg.basin - margin),
                rng.gen_range(margin..cfg.basin - margin),
                0.0,
            );
            if clearance(&quadrics, &p, &mut warm) >= cfg.open_water {
                return Some([p.x, p.y, 0.0]);
            }
        }
        None
    };
    let start = open_point(rng)?;
    for _ in 0..ENDPOINT_ATTEMPTS {
        let goal = open_point(rng)?;
        let d = ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt();
        if d >= cfg.min_separation {
            return Some((start, goal));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar_overlap(p: &ObstacleSpec, q: &ObstacleSpec) -> bool {
        // Sample p's waterline and test for points inside q.
        let sp = p.superquadric();
        let sq = q.superquadric();
        let Some(wl) = sp.cross_section(0.0) else {
            return false;
        };
        wl.outline(720)
            .iter()
            .any(|pt| sq.value(&Vec3::new(pt[0], pt[1], 0.0)) < 1.0)
    }

    #[test]
    fn scenes_follow_the_documented_distribution() {
        let cfg = HarbourConfig::default();
        let mut overlapping = 0usize;
        let mut total = 0usize;
        let mut kinds = std::collections::BTreeMap::<String, usize>::new();
        for s in harbour_scenes(0..200, &cfg) {
            s.validate().expect("a generated scene is valid");
            let n = s.obstacles.len();
            assert!(
                (cfg.min_obstacles..=cfg.max_obstacles).contains(&n),
                "{n} obstacles"
            );
            let d = ((s.goal[0] - s.start[0]).powi(2) + (s.goal[1] - s.start[1]).powi(2)).sqrt();
            assert!(d >= cfg.min_separation, "{}: start-goal {d}", s.name);
            let q = s.superquadrics();
            for p in [s.start_vec(), s.goal_vec()] {
                let c = clearance(&q, &p, &mut Vec::new());
                assert!(
                    c >= cfg.open_water - 1e-9,
                    "{}: endpoint clearance {c}",
                    s.name
                );
            }
            for (i, o) in s.obstacles.iter().enumerate() {
                *kinds.entry(o.shape.clone()).or_default() += 1;
                total += 1;
                if s.obstacles[..i]
                    .iter()
                    .any(|e| planar_overlap(o, e) || planar_overlap(e, o))
                {
                    overlapping += 1;
                }
            }
        }
        // Every kind appears; about a third overlap an earlier obstacle (the random ones add a
        // few chance overlaps).
        assert_eq!(kinds.len(), 5, "{kinds:?}");
        let share = overlapping as f64 / total as f64;
        assert!((0.25..0.55).contains(&share), "overlapping share {share}");
    }

    #[test]
    fn a_seed_gives_the_same_scene() {
        let cfg = HarbourConfig::default();
        assert_eq!(harbour_scene(7, &cfg), harbour_scene(7, &cfg));
        assert_ne!(harbour_scene(7, &cfg), harbour_scene(8, &cfg));
    }
}
