//! A closed-loop rescue in a moving harbour: the person drifts, the traffic moves, the boat
//! re-plans every control slot and flies each plan with the safe tracking of [`crate::sim`].
//!
//! Every slot `ΔT` (the thrusters' switching interval, 0.2 s by default):
//! 1. the traffic is seen as it is now, each vessel at its position and velocity (an AIS
//!    report; or, for the baseline, at rest: [`MovingRunConfig::frozen`]);
//! 2. the aim is the intercept point with the drifting person ([`crate::traffic::intercept`]
//!    at the boat's cruise speed: where the boat meets them on a straight run, not where they
//!    are now), or where they are now ([`Aim::Chase`]), or the scenario's goal without a
//!    person;
//! 3. [`Replanner::replan`] plans a space-time streamline from the boat (see
//!    [`crate::moving`]), and the simulation tracks it ([`Simulation::follow_plan`]: LOS along
//!    it, the speed schedule, no faster than the plan's own speed), while its safety layer
//!    predicts the stop against the static obstacles *and* the vessels at their predicted
//!    positions ([`Simulation::set_vessels`]) and brakes where it would enter `D0/2`;
//! 4. the slot is integrated (in internal steps `dt`, contact checked at each); between the
//!    samples (each internal step near a static obstacle, the slot's ends elsewhere) the boat and
//!    each vessel move linearly, and their least distance is measured in space-time
//!    ([`crate::traffic::track_clearance`] where the 1-Lipschitz bound cannot exclude it).
//!
//! The run ends when the boat is within the goal tolerance of the person (where they are at
//! that instant), at the goal without one, or on contact (terminal, as in [`crate::sim`]).

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::flow::FlowField;
use crate::moving::{snapshot, MovingConfig, MovingField, Replan, Replanner, Vessel};
use crate::scenario::Scenario;
use crate::sim::{SimConfig, SimInputs, SimOutputs, Simulation, SlotRecord};
use crate::traffic::{intercept, track_clearance, Encounter, TargetSpec, Traffic, Vec2};
use crate::vessel::{VesselParams, VesselState};

/// Where the boat heads for a drifting person.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Aim {
    /// The predicted meeting point (intercept).
    #[default]
    Intercept,
    /// Where the person is now (pure pursuit, the comparison).
    Chase,
}

/// Everything that defines a moving-harbour run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MovingRunConfig {
    /// The closed loop (scenario with `[current]`, `[target]`, `[[traffic]]`; vessel; gains).
    pub sim: SimConfig,
    /// The moving planner's settings.
    pub moving: MovingConfig,
    /// Intercept or chase.
    pub aim: Aim,
    /// The baseline: every re-plan sees the traffic frozen where it is (velocities zero).
    pub frozen: bool,
}

impl MovingRunConfig {
    /// Defaults for a scenario and vessel ([`SimConfig::new`], [`MovingConfig::default`],
    /// intercept, traffic predicted at constant velocity).
    pub fn new(scenario: Scenario, vessel: VesselParams) -> Result<Self, Error> {
        let mut sim = SimConfig::new(scenario, vessel)?;
        // A drifting person may lead the boat well past the straight distance.
        sim.time_limit *= 2.0;
        Ok(Self {
            sim,
            moving: MovingConfig::default(),
            aim: Aim::Intercept,
            frozen: false,
        })
    }
}

/// The state of a moving-harbour run after a slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MovingStatus {
    /// Time, s.
    pub time: f64,
    /// The closed loop's outputs (state, thrusts, static clearance, ...).
    pub sim: SimOutputs,
    /// The person's position now, if there is one, m.
    pub target: Option<Vec2>,
    /// The aim of the last re-plan, m.
    pub aim: Vec2,
    /// Each vessel's centre now, m.
    pub vessels: Vec<Vec2>,
    /// The encounter with each vessel at the last re-plan.
    pub encounters: Vec<Encounter>,
    /// Least distance from the boat to any vessel's hull so far (space-time), m.
    pub vessel_clearance: f64,
    /// Least distance from the boat to a static obstacle so far (a lower bound over each
    /// sampled segment from its ends), m.
    pub static_clearance: f64,
    /// The boat reached the person (or the goal).
    pub arrived: bool,
    /// The boat touched a vessel.
    pub vessel_contact: bool,
    /// The simulation latched a contact (with a static obstacle, or with a vessel: then
    /// `vessel_contact` is set too).
    pub collided: bool,
    /// Re-plans whose streamline could not move on.
    pub blocked: u64,
    /// Backbone plans so far.
    pub backbones: u64,
}

/// A moving-harbour run (see the module docs): a plain value that can be stepped and copied.
#[derive(Clone, Debug)]
pub struct MovingRun {
    sim: Simulation,
    pilot: Pilot,
    traffic: Vec<Traffic>,
    target: Option<TargetSpec>,
    current: Vec2,
    aim_rule: Aim,
    frozen: bool,
    d0: f64,
    tolerance: f64,
    status: MovingStatus,
    last: Replan,
}

/// The re-planning half of a moving-harbour slot, for every host: the aim, the re-plan among
/// the vessels as seen now, and the hand-over of the plan to the simulation's tracking. A host
/// that knows the traffic only from reports (the FMU's obstacle inputs, AIS) drives a
/// [`Simulation`] with it directly; [`MovingRun`] drives it with the scenario's traffic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pilot {
    replanner: Replanner,
    d0: f64,
}

impl Pilot {
    /// A pilot over the static obstacles of `scenario` (surface mode), with `moving`'s settings.
    pub fn new(scenario: &Scenario, moving: MovingConfig) -> Result<Self, Error> {
        let field = MovingField::new(
            scenario.superquadrics(),
            [scenario.goal[0], scenario.goal[1]],
            &scenario.planner,
            moving,
        )?;
        Ok(Self {
            replanner: Replanner::new(field),
            d0: scenario.planner.d0,
        })
    }

    /// The re-planner inside.
    pub fn replanner(&self) -> &Replanner {
        &self.replanner
    }

    /// Where the boat at `boat`, cruising as `sim` schedules it, heads for a person at `person`
    /// drifting at `drift` (m, m/s): the meeting point ([`intercept`]) or where they are.
    pub fn aim(sim: &Simulation, rule: Aim, boat: Vec2, person: Vec2, drift: Vec2) -> Vec2 {
        match rule {
            Aim::Chase => person,
            Aim::Intercept => {
                let speed = sim.schedule().cruise;
                intercept(boat, speed, person, drift).map_or(person, |(_, p)| p)
            }
        }
    }

    /// Re-plans from `sim`'s boat towards `aim` among `vessels` (as of now, constant velocity).
    pub fn replan(&mut self, sim: &Simulation, aim: Vec2, vessels: &[Vessel]) -> Replan {
        let state = sim.outputs().state;
        let boat = [state.eta[0], state.eta[1]];
        self.replanner
            .replan(boat, ground_velocity(&state), aim, vessels)
    }

    /// Hands `plan` (towards `aim`) to `sim`'s tracking ([`Simulation::follow_plan`]). For a
    /// drifting person (`drifting`) a plan that reaches the aim goes on straight past the meeting
    /// point, so the boat meets them under way instead of stopping where they were going to be
    /// (the next re-plan aims again).
    pub fn follow(
        &self,
        sim: &mut Simulation,
        plan: &Replan,
        aim: Vec2,
        drifting: bool,
    ) -> Result<(), Error> {
        let cruise = sim.schedule().cruise;
        let cap = plan.speed.max(0.25 * cruise);
        let (mut points, mut clearance) = (plan.points.clone(), plan.clearance.clone());
        let mut ends = plan.reaches_aim;
        if plan.reaches_aim && drifting {
            let ext = 3.0_f64.max(4.0 * sim.schedule().horizon(cruise));
            ends = !extend_past(&mut points, &mut clearance, sim.flow(), self.d0, ext);
        }
        sim.follow_plan(points, clearance, aim, ends, Some(cap))
    }

    /// After the slot flown on `plan`: where the tracking has the boat on the backbone (the next
    /// re-plan searches from there).
    pub fn tracked(&mut self, sim: &Simulation, plan: &Replan) {
        if let Some(from) = plan.backbone_from {
            self.replanner.tracked(from + sim.segment());
        }
    }
}

/// Extends a path that ends at a meeting point with a drifting person straight on past it, up
/// to `length` m in steps of 0.25 m while the water is `d0` clear of `field`'s static
/// obstacles (each point's clearance appended to `clearance`), so that the boat meets the
/// person under way instead of stopping where they were going to be (the next re-plan aims
/// again). Returns whether it extended the path (not when its last leg has no direction).
pub fn extend_past(
    points: &mut Vec<Vec2>,
    clearance: &mut Vec<f64>,
    field: &FlowField,
    d0: f64,
    length: f64,
) -> bool {
    let n = points.len();
    if n < 2 {
        return false;
    }
    let (a, b) = (points[n - 2], points[n - 1]);
    let l = (b[0] - a[0]).hypot(b[1] - a[1]);
    if l <= 1e-9 {
        return false;
    }
    let dir = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
    let mut extended = false;
    for k in 1..=(length / 0.25).ceil() as usize {
        let d = (0.25 * k as f64).min(length);
        let q = [b[0] + dir[0] * d, b[1] + dir[1] * d];
        let c = field.clearance(&crate::Vec3::new(q[0], q[1], 0.0));
        if c < d0 {
            break;
        }
        points.push(q);
        clearance.push(c);
        extended = true;
    }
    extended
}

/// Least distance over the internal step `a → b` (time, boat position; the boat moving
/// linearly) from the boat to any of `vessels`' hulls, m (`+∞` without vessels): the
/// 1-Lipschitz bound from the ends where it stays `0.5 m` clear of `d0`, else exact in
/// space-time ([`track_clearance`]).
pub fn step_vessel_clearance(a: (f64, Vec2), b: (f64, Vec2), vessels: &[Traffic], d0: f64) -> f64 {
    let mut least = f64::INFINITY;
    for tr in vessels {
        let Some(wl) = tr.waterline_at(a.0) else {
            continue;
        };
        let da = crate::distance::shortest_distance_2d(&wl, a.1, None).distance;
        let mut wb = wl;
        wb.center = tr.position_at(b.0);
        let db = crate::distance::shortest_distance_2d(&wb, b.1, None).distance;
        let (ca, cb) = (wl.center, wb.center);
        let rel = [
            (b.1[0] - a.1[0]) - (cb[0] - ca[0]),
            (b.1[1] - a.1[1]) - (cb[1] - ca[1]),
        ];
        let lower = 0.5 * (da + db - rel[0].hypot(rel[1]));
        let d = if lower >= d0 + 0.5 {
            da.min(db)
        } else {
            track_clearance(&[a, b], tr).map_or(da.min(db), |(d, _)| d)
        };
        least = least.min(d);
    }
    least
}

impl MovingRun {
    /// Starts a run at the scenario's start (the simulation's initial plan is replaced by the
    /// first re-plan).
    pub fn new(cfg: MovingRunConfig) -> Result<Self, Error> {
        let scenario = cfg.sim.scenario.clone();
        let traffic = scenario.traffic()?;
        let current = scenario.current_velocity();
        let pilot = Pilot::new(&scenario, cfg.moving.clone())?;
        let sim = Simulation::new(cfg.sim)?;
        let o = sim.outputs();
        let mut run = Self {
            sim,
            pilot,
            traffic,
            target: scenario.target.clone(),
            current,
            aim_rule: cfg.aim,
            frozen: cfg.frozen,
            d0: scenario.planner.d0,
            tolerance: scenario.planner.goal_tolerance,
            status: MovingStatus {
                time: 0.0,
                target: None,
                aim: [scenario.goal[0], scenario.goal[1]],
                vessels: Vec::new(),
                encounters: Vec::new(),
                vessel_clearance: f64::INFINITY,
                static_clearance: o.clearance,
                arrived: false,
                vessel_contact: false,
                collided: false,
                blocked: 0,
                backbones: 0,
                sim: o,
            },
            last: Replan::default(),
        };
        run.refresh();
        Ok(run)
    }

    /// The closed loop inside.
    pub fn sim(&self) -> &Simulation {
        &self.sim
    }

    /// The traffic, as it moves.
    pub fn traffic(&self) -> &[Traffic] {
        &self.traffic
    }

    /// The person's position at time `t`, if there is one, m.
    pub fn target_at(&self, t: f64) -> Option<Vec2> {
        self.target.as_ref().map(|p| p.position_at(self.current, t))
    }

    /// The status now.
    pub fn status(&self) -> &MovingStatus {
        &self.status
    }

    /// The last re-plan.
    pub fn last_plan(&self) -> &Replan {
        &self.last
    }

    /// Whether the run is over (arrived or in contact).
    pub fn done(&self) -> bool {
        self.status.arrived || self.status.collided || self.status.vessel_contact
    }

    /// One control slot: re-plan, track, integrate (see the module docs). `on_step` sees every
    /// sample `(time, outputs)` (each internal step near a static obstacle, else the slot's end).
    pub fn step_slot(
        &mut self,
        on_step: impl FnMut(f64, &SimOutputs),
    ) -> Result<&MovingStatus, Error> {
        self.step_slot_logged(on_step, None)
    }

    /// [`MovingRun::step_slot`], appending the slot's [`SlotRecord`] (the controller's decision:
    /// `T_d`, continuous and fitted thrusts) to `log`.
    pub fn step_slot_logged(
        &mut self,
        mut on_step: impl FnMut(f64, &SimOutputs),
        mut log: Option<&mut Vec<SlotRecord>>,
    ) -> Result<&MovingStatus, Error> {
        let t = self.sim.time();
        let state = self.sim.outputs().state;
        let boat = [state.eta[0], state.eta[1]];
        let aim = self.aim(t, boat);
        let predicted = snapshot(&self.traffic, t, self.frozen);
        let plan = self.pilot.replan(&self.sim, aim, &predicted);
        if !self.done() {
            let drifting = self.target.as_ref().is_some_and(|target| {
                let d = target.drift(self.current);
                d[0].hypot(d[1]) > 1e-3
            });
            self.pilot.follow(&mut self.sim, &plan, aim, drifting)?;
        }
        self.sim.set_vessels(predicted);
        self.status.blocked += u64::from(plan.blocked);
        self.status.aim = aim;
        self.status.encounters = plan.encounters.clone();
        self.last = plan;
        let inputs = SimInputs {
            current: self.current,
            ..SimInputs::default()
        };
        // Near a static obstacle the slot is stepped in internal steps `dt` (the flown
        // clearance is measured on each step's segment); elsewhere in one call (the same
        // trajectory: steps on the `dt` grid chunk alike), measured on the slot's segment.
        let slot = self.sim.config().fitting.slot;
        let dt = self.sim.config().dt;
        let pieces = if self.status.sim.clearance < self.d0 + 1.0 {
            (slot / dt).round().max(1.0) as usize
        } else {
            1
        };
        let mut prev = (t, boat, self.status.sim.clearance);
        for _ in 0..pieces {
            let o = self
                .sim
                .step_logged(slot / pieces as f64, &inputs, log.as_deref_mut())?;
            let now = (self.sim.time(), [o.state.eta[0], o.state.eta[1]]);
            self.measure((prev.0, prev.1), now);
            // A lower bound over the segment from its two ends (the clearance is 1-Lipschitz),
            // as the static closed loop's tests measure it.
            let seg = (now.1[0] - prev.1[0]).hypot(now.1[1] - prev.1[1]);
            let flown = (0.5 * (prev.2 + o.clearance - seg)).min(o.clearance);
            self.status.static_clearance = self.status.static_clearance.min(flown);
            prev = (now.0, now.1, o.clearance);
            on_step(now.0, &o);
            if self.check_arrival(now.0, now.1) || o.collided {
                break;
            }
        }
        self.pilot.tracked(&self.sim, &self.last);
        self.refresh();
        Ok(&self.status)
    }

    /// Runs slots until done or `limit` s (the configuration's time limit by default).
    pub fn run(&mut self, limit: Option<f64>) -> Result<&MovingStatus, Error> {
        let limit = limit.unwrap_or(self.sim.config().time_limit);
        while !self.done() && self.sim.time() < limit {
            self.step_slot(|_, _| {})?;
        }
        Ok(&self.status)
    }

    /// The aim at time `t` from `boat`.
    fn aim(&self, t: f64, boat: Vec2) -> Vec2 {
        let Some(target) = &self.target else {
            let g = self.sim.config().scenario.goal;
            return [g[0], g[1]];
        };
        let now = target.position_at(self.current, t);
        Pilot::aim(
            &self.sim,
            self.aim_rule,
            boat,
            now,
            target.drift(self.current),
        )
    }

    /// Space-time clearance of the internal step `a → b` from every vessel.
    fn measure(&mut self, a: (f64, Vec2), b: (f64, Vec2)) {
        let d = step_vessel_clearance(a, b, &self.traffic, self.d0);
        self.status.vessel_clearance = self.status.vessel_clearance.min(d);
        if d < 0.0 {
            self.status.vessel_contact = true;
        }
    }

    /// Latches arrival at the person (or the goal).
    fn check_arrival(&mut self, t: f64, p: Vec2) -> bool {
        let arrived = match self.target_at(t) {
            Some(q) => (p[0] - q[0]).hypot(p[1] - q[1]) <= self.tolerance,
            None => {
                let g = self.sim.config().scenario.goal;
                (p[0] - g[0]).hypot(p[1] - g[1]) <= self.tolerance
            }
        };
        if arrived && !self.status.collided && !self.status.vessel_contact {
            self.status.arrived = true;
        }
        self.status.arrived
    }

    fn refresh(&mut self) {
        let t = self.sim.time();
        let o = self.sim.outputs();
        self.status.time = t;
        self.status.target = self.target_at(t);
        self.status.vessels = self.traffic.iter().map(|v| v.position_at(t)).collect();
        self.status.collided = o.collided;
        self.status.backbones = self.pilot.replanner.backbones;
        self.status.sim = o;
    }
}

/// Velocity over ground `[north, east]` of a state, m/s.
pub fn ground_velocity(s: &VesselState) -> Vec2 {
    let (sn, cs) = s.eta[2].sin_cos();
    [cs * s.nu[0] - sn * s.nu[1], sn * s.nu[0] + cs * s.nu[1]]
}

/// Random crossing traffic for a scene (the property test's distribution): 1-3 round vessels
/// (radius 1-2.5 m, speed 0.3-0.9 `C`), each on a straight track that crosses the straight
/// line from start to goal at 35°-145°, timed to meet the boat there (were it to run straight
/// at `C`, ± 5 s), and kept `radius + D0 + 0.5 m` clear of every static obstacle while it is
/// within 15 m of the scene (vessels do not run through piers). Seeded (ChaCha8): the same
/// traffic on every machine. Fewer vessels where no clear track is found in 60 draws.
pub fn crossing_traffic(sc: &Scenario, seed: u64) -> Vec<crate::traffic::TrafficSpec> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x7AFF_1C00_5EED);
    let (s, g) = ([sc.start[0], sc.start[1]], [sc.goal[0], sc.goal[1]]);
    let len = (g[0] - s[0]).hypot(g[1] - s[1]);
    let e = [(g[0] - s[0]) / len, (g[1] - s[1]) / len];
    let c = sc.planner.speed;
    let d0 = sc.planner.d0;
    let obstacles = sc.superquadrics();
    let (lo, hi) = bounds(sc);
    let count = rng.gen_range(1..=3);
    let mut out = Vec::new();
    for _ in 0..count {
        for _ in 0..60 {
            let f = rng.gen_range(0.25..0.75);
            let p = [s[0] + f * len * e[0], s[1] + f * len * e[1]];
            let t_c = (f * len / c + rng.gen_range(-5.0..5.0)).max(0.0);
            let speed = rng.gen_range(0.3..0.9) * c;
            let r = rng.gen_range(1.0..2.5);
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let th = side * rng.gen_range(35f64..145.0).to_radians();
            let (sn, cs) = th.sin_cos();
            let dir = [cs * e[0] - sn * e[1], sn * e[0] + cs * e[1]];
            let c0 = [p[0] - dir[0] * speed * t_c, p[1] - dir[1] * speed * t_c];
            // Not on top of the boat at the start.
            if (c0[0] - s[0]).hypot(c0[1] - s[1]) < r + 6.0 {
                continue;
            }
            // Clear of the static obstacles while near the scene, over twice the straight run.
            let horizon = 2.0 * len / c + 30.0;
            let steps = (speed * horizon / 0.5).ceil() as usize;
            let clear = (0..=steps).all(|k| {
                let d = 0.5 * k as f64;
                let q = [c0[0] + dir[0] * d, c0[1] + dir[1] * d];
                let near = q[0] > lo[0] - 15.0
                    && q[0] < hi[0] + 15.0
                    && q[1] > lo[1] - 15.0
                    && q[1] < hi[1] + 15.0;
                !near
                    || crate::metrics::clearance(
                        &obstacles,
                        &crate::Vec3::new(q[0], q[1], 0.0),
                        &mut Vec::new(),
                    ) >= r + d0 + 0.5
            });
            if !clear {
                continue;
            }
            out.push(crate::traffic::TrafficSpec {
                shape: format!("vessel {}", out.len()),
                center: [c0[0], c0[1], 0.0],
                axes: [r, r, 1.5],
                exponents: [1.0, 1.0, 1.0],
                velocity: Some([dir[0] * speed, dir[1] * speed]),
                waypoints: None,
                speed: None,
            });
            break;
        }
    }
    out
}

/// The box of the scene's obstacles, start and goal, m.
fn bounds(sc: &Scenario) -> (Vec2, Vec2) {
    let mut lo = [sc.start[0].min(sc.goal[0]), sc.start[1].min(sc.goal[1])];
    let mut hi = [sc.start[0].max(sc.goal[0]), sc.start[1].max(sc.goal[1])];
    for o in &sc.obstacles {
        for i in 0..2 {
            lo[i] = lo[i].min(o.center[i] - o.axes[i]);
            hi[i] = hi[i].max(o.center[i] + o.axes[i]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacle::Superquadric;
    use crate::scenario::PlannerConfig;
    use crate::Vec3;

    #[test]
    fn a_path_goes_on_past_the_meeting_point_while_the_water_is_clear() {
        let cfg = PlannerConfig::default();
        // a round obstacle of 2 m at (20, 0): the path heads for it along the x axis
        let wall = Superquadric::sphere(Vec3::new(20.0, 0.0, 0.0), 2.0);
        let field = FlowField::new(vec![wall], Vec3::new(30.0, 0.0, 0.0), &cfg).unwrap();
        let (mut pts, mut cl) = (vec![[0.0, 0.0], [5.0, 0.0]], vec![10.0, 10.0]);
        assert!(extend_past(&mut pts, &mut cl, &field, cfg.d0, 6.0));
        assert_eq!(pts.len(), 2 + 24);
        assert_eq!(*pts.last().unwrap(), [11.0, 0.0]);
        assert_eq!(cl.len(), pts.len());
        // on towards the obstacle: it stops before D0 of it
        let (mut pts, mut cl) = (vec![[0.0, 0.0], [10.0, 0.0]], vec![7.0, 7.0]);
        assert!(extend_past(&mut pts, &mut cl, &field, cfg.d0, 20.0));
        let end = pts.last().unwrap();
        assert!(
            end[0] < 20.0 - 2.0 - cfg.d0 + 1e-9 && end[0] > 17.0,
            "{end:?}"
        );
        assert!(cl.iter().skip(2).all(|&c| c >= cfg.d0));
        // a last leg without a direction, or a single point: nothing to extend
        let (mut pts, mut cl) = (vec![[1.0, 1.0], [1.0, 1.0]], vec![5.0, 5.0]);
        assert!(!extend_past(&mut pts, &mut cl, &field, cfg.d0, 5.0));
        assert_eq!(pts.len(), 2);
        assert!(!extend_past(
            &mut vec![[0.0, 0.0]],
            &mut vec![1.0],
            &field,
            cfg.d0,
            5.0
        ));
    }
}
