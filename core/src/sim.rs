//! A closed-loop run as a plain value: plan query, guidance, allocation, fitting and dynamics.
//!
//! Every slot `ΔT` of the fitting (the thrusters' shortest switching interval) the controller
//! samples the flow at the boat (eq 43) or follows the planned path (LOS), computes the desired
//! force `T_d` ([`crate::guidance`]), allocates it to the thrusters (eq 14,
//! [`crate::allocation`]) and quantises the continuous thrusts `τ*` onto the level grid with the
//! online error-diffusion quantiser ([`crate::fitting`]). The fitted thrusts are held for the
//! slot while the vessel model (eqs 10-12, [`crate::vessel`]) is integrated with RK4 at the
//! internal step `dt` (`ΔT` must be a whole number of `dt`).
//!
//! [`Simulation::step`] advances by any `h > 0`: it integrates whole internal steps and, where
//! `h` does not end on the `dt` grid, a partial one, so the same sequence of `h` gives the same
//! trajectory bit for bit. A slot's decision is taken when the run first integrates past the
//! slot's start, with that step's inputs. The whole run is a serde value: clone it, or
//! serialize and restore it, and the continuation is identical (the clarabel solver is a cache
//! outside the serialized state, rebuilt on demand; the allocation's active-set polish makes
//! its answer independent of the solver's history).
//!
//! [`ControlMode::ControllerOnly`] leaves the boat to someone else (an external simulator, a
//! real boat over MAVLink): the state comes from [`SimInputs::measured`], nothing is
//! integrated, and the outputs are the commands.

use serde::{Deserialize, Serialize};

use crate::allocation::{Allocator, DEFAULT_EPSILON};
use crate::error::{check_finite, check_positive, Error};
use crate::fitting::{FittingParams, LevelGrid, OnlineQuantizer};
use crate::flow::{FlowField, FlowMemo};
use crate::guidance::{self, GuidanceGains, GuidanceLaw, TrackedPath};
use crate::safety::{self, Capability, SafetyConfig, SpeedSchedule};
use crate::scenario::{Mode, Scenario};
use crate::vessel::{rk4_step, wrap_angle, VesselParams, VesselState};
use crate::Vec3;

/// Clearance below which the boat is in contact with an obstacle, m (a start exactly on a
/// surface, F = 1, is not contact).
const CONTACT: f64 = -1e-9;

/// Heading error within which a boat turning on the spot after a cusp sets off again, rad.
const ALIGNED: f64 = 0.15;

/// Smallest LOS lookahead where the path is open, per metre of the vessel's turn radius at
/// cruise `U_c / r_t` (measured on the harbour scenes, with [`MIN_LOOKAHEAD_PER_RADIUS`]:
/// CyberShip II's median time ratio 1.60 → 1.42 flow, 1.92 → 1.55 LOS; no effect on the Otter,
/// whose own lookahead is longer).
const LOOKAHEAD_PER_RADIUS: f64 = 0.85;

/// Smallest LOS lookahead near walls, per metre of the vessel's turn radius at cruise (alone:
/// CyberShip II's median 1.60 → 1.48 flow, 1.92 → 1.62 LOS; the Otter keeps
/// [`crate::guidance::GuidanceGains::min_lookahead`]).
const MIN_LOOKAHEAD_PER_RADIUS: f64 = 0.3;

/// The drift a turn under way may cost, per metre of `D0`, m/m: the boat turns on the spot
/// beyond the heading error at which turning at cruise would set it further than that off its
/// new course ([`guidance::spot_turn_angle`]). Half of `D0`: a path that keeps `D0` so stays clear
/// of the `D0/2` band. (Measured on the harbour scenes with
/// [`guidance::LIMIT_WINDOW_PER_RADIUS`]: CyberShip II 0.4 → 0.33 rad; the Otter keeps 0.4.)
const TURN_DRIFT_PER_D0: f64 = 0.5;

/// Clearance a certified escape ([`Simulation::escape_gets_out`]) may lose on its way out, m
/// (at most half the clearance it starts from).
const ESCAPE_LOSS: f64 = 0.01;

/// How a boat stopped below the floor gets back to `D0` ([`Simulation::escape_command`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Escape {
    /// Out on the heading it has, ahead or astern ([`safety::drive_out`]; in a current it
    /// cannot hold sideways against).
    DriveOut,
    /// Turned towards the escape point and straight out to it ([`guidance::track_force`]).
    Turn,
}

/// Change of [`Simulation::current_margin`] beyond which the boat plans again, m.
const PLAN_MARGIN_STEP: f64 = 0.05;

/// Largest angle between the flow's direction and the planned path's course at which the flow
/// guidance follows the flow in open water (rad): beyond it the flow leads off the plan
/// ([`Simulation::flow_course_along`]).
const FLOW_ALONG_PLAN: f64 = std::f64::consts::FRAC_PI_4;

/// Who moves the boat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControlMode {
    /// 0: the vessel model is inside the simulation.
    #[default]
    Boat,
    /// 1: controller only; the state comes from [`SimInputs::measured`].
    ControllerOnly,
}

/// Everything that defines a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Scene, start, goal and planner settings (the run always plans on the water surface).
    pub scenario: Scenario,
    /// The vessel.
    pub vessel: VesselParams,
    /// Boat inside or controller only.
    pub control: ControlMode,
    /// Level count `N`, slot `ΔT`, threshold `γ`, full scale `F̂`.
    pub fitting: FittingParams,
    /// Guidance law and gains.
    pub guidance: GuidanceGains,
    /// Internal integration step, s; `fitting.slot` must be a whole multiple of it.
    pub dt: f64,
    /// Allocation regularization `ε` (eq 14).
    pub allocation_epsilon: f64,
    /// Initial heading, rad from north. `None`: along the flow at the start.
    pub initial_heading: Option<f64>,
    /// Time after which drivers give up, s (the simulation itself runs on).
    pub time_limit: f64,
    /// The safety layer (stopping-distance prediction, braking, re-planning).
    pub safety: SafetyConfig,
    /// Open loop: a constant desired force `T_d = [X N, Y N, N N·m]` instead of the guidance,
    /// the boat starting towards the goal (tests that drive a boat at an obstacle on purpose;
    /// the safety layer still acts unless switched off).
    pub open_loop: Option<[f64; 3]>,
}

impl SimConfig {
    /// Defaults for a scenario and vessel: the boat inside, `N = 10`, `ΔT = 0.2 s`,
    /// `γ = F̂ΔT/(2N)`, flow guidance with the default gains (and the sharp turns of legs run at
    /// an obstacle as cusps, [`GuidanceGains::kink_cusps`]), `dt = 0.02 s`, `ε = 1e-4`, heading
    /// along the initial flow, time limit `60 s + 4 × (straight distance / speed)`.
    pub fn new(scenario: Scenario, vessel: VesselParams) -> Result<Self, Error> {
        scenario.validate()?;
        vessel.validate(&vessel.name)?;
        let d = (scenario.goal_vec() - scenario.start_vec()).norm();
        let time_limit = 60.0 + 4.0 * d / scenario.planner.speed;
        let c = Self {
            scenario,
            vessel,
            control: ControlMode::Boat,
            fitting: FittingParams::default(),
            guidance: GuidanceGains {
                kink_cusps: true,
                ..GuidanceGains::default()
            },
            dt: 0.02,
            allocation_epsilon: DEFAULT_EPSILON,
            initial_heading: None,
            time_limit,
            safety: SafetyConfig::default(),
            open_loop: None,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks every part and that `ΔT` is a whole number of `dt`.
    pub fn validate(&self) -> Result<(), Error> {
        self.scenario.validate()?;
        self.vessel.validate(&self.vessel.name)?;
        self.fitting.validate(self.vessel.thrusters.len())?;
        self.guidance.validate()?;
        self.safety.validate()?;
        if let Some(td) = self.open_loop {
            for (i, v) in td.iter().enumerate() {
                check_finite(|| format!("open-loop T_d[{i}]"), *v)?;
            }
        }
        check_positive(|| "sim dt (s)".into(), self.dt)?;
        check_positive(|| "allocation ε".into(), self.allocation_epsilon)?;
        check_positive(|| "time limit (s)".into(), self.time_limit)?;
        if let Some(h) = self.initial_heading {
            check_finite(|| "initial heading (rad)".into(), h)?;
        }
        self.slot_ticks()?;
        Ok(())
    }

    /// `ΔT / dt` as an integer, or an error naming both.
    pub fn slot_ticks(&self) -> Result<u64, Error> {
        let k = self.fitting.slot / self.dt;
        let kr = k.round();
        if kr < 1.0 || (k - kr).abs() > 1e-6 * kr {
            return Err(Error::Invalid {
                what: "fitting.slot ΔT / sim dt".into(),
                message: format!(
                    "the slot {} s must be a whole multiple of dt {} s",
                    self.fitting.slot, self.dt
                ),
            });
        }
        Ok(kr as u64)
    }
}

/// Inputs held over one [`Simulation::step`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimInputs {
    /// A new goal `[x N, y E]`, m; `None` keeps the current one.
    pub goal: Option<[f64; 2]>,
    /// Ocean current `[V_N, V_E]`, m/s (constant, irrotational).
    pub current: [f64; 2],
    /// External force on the hull `[X N, Y N, N N·m]`, body frame.
    pub disturbance: [f64; 3],
    /// Measured state (used in [`ControlMode::ControllerOnly`], ignored with the boat inside).
    pub measured: Option<VesselState>,
}

impl SimInputs {
    /// The safe-tracking issue's disturbed run at time `t` (s): a 0.3 m/s current setting
    /// north-west (`[c, −c]`, across the paper scene's path to the north-east) and a 150 N push
    /// to starboard from 31 s to 33 s.
    pub fn cross_current_and_push(t: f64) -> Self {
        let c = 0.3 * std::f64::consts::FRAC_1_SQRT_2;
        SimInputs {
            current: [c, -c],
            disturbance: if (31.0..33.0).contains(&t) {
                [0.0, 150.0, 0.0]
            } else {
                [0.0; 3]
            },
            ..SimInputs::default()
        }
    }
}

/// The run's outputs after a step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimOutputs {
    /// Vessel state.
    pub state: VesselState,
    /// Fitted thrust per thruster (on the level grid), N.
    pub thrust: Vec<f64>,
    /// Continuous allocated thrust `τ*` per thruster (eq 14), N.
    pub thrust_cont: Vec<f64>,
    /// Desired force and moment `T_d = [X N, Y N, N N·m]`.
    pub td: [f64; 3],
    /// Desired over-ground velocity `[N, E]` (the flow's `v̄`, or LOS), m/s.
    pub vd: [f64; 2],
    /// Distance from the boat to the nearest obstacle surface, m (negative inside).
    pub clearance: f64,
    /// Horizontal distance to the goal, m.
    pub distance_to_goal: f64,
    /// The boat has come within the goal tolerance (latched until the goal changes).
    pub arrived: bool,
    /// The boat has touched an obstacle (latched; the boat rests where it touched).
    pub collided: bool,
    /// Slots in which the safety layer braked instead of following the guidance (counted once
    /// per braking manoeuvre).
    pub safety_interventions: u64,
    /// Re-plans from where the boat is (after braking, off the path, retargeting).
    pub replans: u64,
}

/// Summary of a run flown to its end by [`Simulation::fly`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Flight {
    /// The outputs at the end.
    pub last: SimOutputs,
    /// Simulated time at the end, s.
    pub time: f64,
    /// Flown clearance, m: the least lower bound over every internal step's segment `ab`,
    /// `min(c_b, (c_a + c_b - |ab|)/2)` (the clearance is 1-Lipschitz, so no point of the
    /// segment is closer), counted from when the track first has `D0` of clearance (a start on
    /// a surface is not held against it). `+∞` if the track never had `D0`.
    pub flown_clearance: f64,
    /// Time (s) and pose `[x m, y m, ψ rad]` of the flown clearance.
    pub worst_at: (f64, [f64; 3]),
}

/// What the controller decided for one slot (for logs and figures).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotRecord {
    /// Slot index `k` (the slot starts at `kΔT`).
    pub slot: u64,
    /// Start time of the slot, s.
    pub time: f64,
    /// State when deciding.
    pub state: VesselState,
    /// Desired velocity, m/s.
    pub vd: [f64; 2],
    /// Desired force, `[X N, Y N, N N·m]`.
    pub td: [f64; 3],
    /// Continuous thrusts `τ*`, N.
    pub thrust_cont: Vec<f64>,
    /// Levels chosen.
    pub levels: Vec<i32>,
    /// Fitted thrusts, N.
    pub thrust: Vec<f64>,
    /// Running impulse errors after the slot, N·s.
    pub impulse_error: Vec<f64>,
    /// LOS cross-track error, m (0 with flow guidance).
    pub cross_track: f64,
}

/// The allocator: a cache outside the serialized state (clarabel's solver is not a value).
#[derive(Default)]
struct AllocatorCache(Option<Allocator>);

impl Clone for AllocatorCache {
    fn clone(&self) -> Self {
        Self(None)
    }
}

impl PartialEq for AllocatorCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for AllocatorCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "AllocatorCache(built)"
        } else {
            "AllocatorCache(empty)"
        })
    }
}

/// A closed-loop run (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    config: SimConfig,
    flow: FlowField,
    memo: FlowMemo,
    /// Flow memory of the preview queries (kept apart so they cannot change `memo`'s choices).
    memo_ahead: FlowMemo,
    /// The planned path being tracked.
    track: TrackedPath,
    /// Segment of `track` the boat is on.
    segment: usize,
    /// The vessel's speed schedule.
    sched: SpeedSchedule,
    /// What the safety layer brakes with (capability, hold law, attainable force).
    stop: safety::StopLaw,
    state: VesselState,
    /// Whole internal steps done.
    ticks: u64,
    /// Time into the current internal step, s (`0 ≤ partial < dt`).
    partial: f64,
    /// `ΔT / dt`.
    slot_ticks: u64,
    /// Slot whose decision has been taken.
    decided: Option<u64>,
    quantizer: OnlineQuantizer,
    thrust: Vec<f64>,
    thrust_cont: Vec<f64>,
    td: [f64; 3],
    vd: [f64; 2],
    cross_track: f64,
    clearance: f64,
    arrived: bool,
    collided: bool,
    /// The safety layer is braking (until the boat has stopped, then it re-plans).
    braking: bool,
    /// Stopped at a cusp and turning on the spot onto the leg after it (until the heading is
    /// within [`ALIGNED`] of it).
    #[serde(default)]
    aligning: bool,
    /// The last cusp of the tracked path the boat has stopped and turned at (index + 1; 0: none).
    #[serde(default)]
    cusp_done: usize,
    /// The escape point ([`Simulation::plan_from_boat`]) the boat, stopped below the floor, has
    /// not yet flown out to.
    #[serde(default)]
    escaping: Option<[f64; 2]>,
    /// The heading held while driving out of the band in a current ([`safety::drive_out`]),
    /// rad: [`safety::drive_out_heading`] of the one the boat had when the escape began.
    #[serde(default)]
    escape_heading: Option<f64>,
    /// The clearance when the escape began, m (a certified escape may lose no more than
    /// [`ESCAPE_LOSS`] of it).
    #[serde(default)]
    escape_from: Option<f64>,
    /// This slot's escape command was predicted to get out ([`Simulation::escape_gets_out`]),
    /// so the layer's one-slot check is not applied to it.
    #[serde(default)]
    escape_certified: bool,
    /// The current of the last slot decided, `[V_N, V_E]` m/s (re-plans allow for it).
    #[serde(default)]
    current: [f64; 2],
    /// How much wider than `D0` the plan being tracked keeps from the obstacles, m
    /// ([`Simulation::current_margin`] when it was made; 0: planned with `D0`).
    #[serde(default)]
    plan_margin: f64,
    safety_interventions: u64,
    replans: u64,
    /// Pose at the last slot's decision (a braking boat's stop is judged on the slot's mean
    /// motion too).
    #[serde(default)]
    slot_pose: [f64; 3],
    /// Last exact clearance `(position, clearance)` of the contact check (1-Lipschitz bound).
    contact_ref: ([f64; 2], f64),
    /// Moving harbour ([`Simulation::set_vessels`]): vessels as of `vessels_t0`, moving at
    /// constant velocity, seen by the contact check and the safety layer (set again every slot
    /// by their owner).
    #[serde(default)]
    vessels: Vec<crate::traffic::Traffic>,
    /// Time the vessels were set, s.
    #[serde(default)]
    vessels_t0: f64,
    /// Moving harbour ([`Simulation::follow_plan`]): a cap on the tracking speed, m/s.
    #[serde(default)]
    speed_cap: Option<f64>,
    /// Moving harbour: the path tracked is made outside ([`Simulation::follow_plan`]), so the
    /// open-water shortcut along the static flow is off.
    #[serde(default)]
    external: bool,
    #[serde(skip)]
    allocator: AllocatorCache,
}

impl Simulation {
    /// Starts a run at the scenario's start, at rest, heading along the flow there (the
    /// planned path's first step; or `initial_heading`; open loop: towards the goal). The path is planned here for either
    /// guidance; a plan that stalls is flown up to where it stalled, where the boat stops.
    pub fn new(config: SimConfig) -> Result<Self, Error> {
        config.validate()?;
        let mut planner = config.scenario.planner.clone();
        planner.mode = Mode::Surface;
        let start = config.scenario.start_vec();
        let flow = FlowField::new(
            config.scenario.superquadrics(),
            Vec3::new(config.scenario.goal[0], config.scenario.goal[1], 0.0),
            &planner,
        )?;
        let grids: Vec<LevelGrid> = config.fitting.grids(&config.vessel.thrusters)?;
        let n = grids.len();
        // What the thrusters can do on their level grids (the braking the safety layer
        // predicts must be one the fitted thrusts give).
        let limits: Vec<(f64, f64)> = grids.iter().map(LevelGrid::range).collect();
        let cap = Capability::with_limits(&config.vessel, &limits);
        let stop = safety::StopLaw {
            cap,
            hold: safety::HoldGains {
                time: config.fitting.slot,
                omega: guidance::heading_omega(&config.vessel, &config.guidance),
                zeta: config.guidance.heading_zeta,
            },
            attainable: safety::Attainable::new(&config.vessel, &limits, config.allocation_epsilon),
        };
        let quantizer = OnlineQuantizer::new(grids, config.fitting.slot)?;
        let slot_ticks = config.slot_ticks()?;
        let cruise = config
            .guidance
            .speed
            .unwrap_or(config.scenario.planner.speed);
        let sched = SpeedSchedule::new(
            &config.vessel,
            cruise,
            config.guidance.speed_gain,
            &config.guidance.schedule,
        );
        let state = VesselState {
            eta: [start.x, start.y, 0.0],
            nu: [0.0; 3],
        };
        let mut sim = Self {
            config,
            flow,
            memo: FlowMemo::default(),
            memo_ahead: FlowMemo::default(),
            track: TrackedPath::default(),
            segment: 0,
            sched,
            stop,
            state,
            ticks: 0,
            partial: 0.0,
            slot_ticks,
            decided: None,
            quantizer,
            thrust: vec![0.0; n],
            thrust_cont: vec![0.0; n],
            td: [0.0; 3],
            vd: [0.0; 2],
            cross_track: 0.0,
            clearance: 0.0,
            arrived: false,
            collided: false,
            braking: false,
            aligning: false,
            cusp_done: 0,
            escaping: None,
            escape_heading: None,
            escape_from: None,
            escape_certified: false,
            current: [0.0; 2],
            plan_margin: 0.0,
            safety_interventions: 0,
            replans: 0,
            slot_pose: [start.x, start.y, 0.0],
            contact_ref: ([start.x, start.y], f64::NEG_INFINITY),
            vessels: Vec::new(),
            vessels_t0: 0.0,
            speed_cap: None,
            external: false,
            allocator: AllocatorCache(None),
        };
        let g = sim.goal();
        let heading = match (sim.config.initial_heading, sim.config.open_loop) {
            (Some(h), _) => h,
            (None, Some(_)) => (g[1] - start.y).atan2(g[0] - start.x),
            (None, None) => {
                // Along the flow at the start: the planned path's first step.
                let v = sim
                    .flow
                    .velocity(&Vec3::new(start.x, start.y, 0.0), &mut FlowMemo::default());
                if v.x.hypot(v.y) > 1e-12 {
                    v.y.atan2(v.x)
                } else {
                    (g[1] - start.y).atan2(g[0] - start.x)
                }
            }
        };
        if sim.config.open_loop.is_none() {
            sim.plan_from_boat();
        }
        sim.state.eta[2] = heading;
        sim.slot_pose = sim.state.eta;
        sim.replans = 0;
        sim.update_status();
        Ok(sim)
    }

    /// Plans from the boat's position to the goal and tracks the result (a stalled plan up to
    /// where it stalled). Counted in `replans`.
    fn plan_from_boat(&mut self) {
        let p = Vec3::new(self.state.eta[0], self.state.eta[1], 0.0);
        // A boat closer than D0 (stopped by the safety layer, pushed) first backs out of the
        // band: the plan starts where the clearance is D0 again, straight out along the
        // clearance's gradient (a plan from inside the band runs along it, and every stop and
        // re-plan there would let the boat creep closer).
        let escape = self.escape_point(p);
        let from = escape.unwrap_or(p);
        // In a current the boat cannot hold sideways against, plan with `D0` raised by the
        // margin its stops need ([`Simulation::current_margin`]) where that reaches the goal.
        let margin = self.current_margin(self.current);
        let wide = (margin > 0.0)
            .then(|| {
                let mut cfg = self.config.scenario.planner.clone();
                cfg.mode = Mode::Surface;
                cfg.d0 += margin;
                FlowField::new(self.flow.obstacles().to_vec(), self.flow.goal(), &cfg)
                    .ok()
                    .map(|f| f.with_options(self.flow.options().clone()))
            })
            .flatten();
        let (plan, margin) = match wide.map(|f| crate::planner::plan(&f, from)) {
            Some(plan) if plan.reached => (plan, margin),
            _ => (crate::planner::plan(&self.flow, from), 0.0),
        };
        self.plan_margin = margin;
        let mut points: Vec<Vec3> = plan.points;
        if escape.is_some() {
            points.insert(0, p);
        }
        let goal = self.flow.goal();
        if plan.reached && points.last().is_some_and(|q| (q - goal).norm() > 1e-9) {
            points.push(goal);
        }
        let mut clearance = crate::metrics::point_clearances(&points, self.flow.obstacles());
        let mut points: Vec<[f64; 2]> = points.iter().map(|q| [q.x, q.y]).collect();
        if self.config.guidance.cut_detours {
            let flow = &self.flow;
            guidance::cut_detours(
                &mut points,
                &mut clearance,
                self.config.scenario.planner.d0 + margin,
                |q| flow.clearance(&Vec3::new(q[0], q[1], 0.0)),
            );
        }
        self.track = TrackedPath::new(
            points,
            clearance,
            plan.reached,
            &self.sched,
            &self.config.guidance,
        );
        self.segment = 0;
        self.aligning = false;
        self.cusp_done = 0;
        // (Between the floor and the band the boat may manoeuvre, and it goes on along the plan:
        // the Otter, turning out there on the spot, drifted back into the band.)
        let floor = self.config.safety.floor_fraction * self.config.scenario.planner.d0;
        self.escaping = escape
            .filter(|_| self.clearance < floor)
            .map(|q| [q.x, q.y]);
        self.escape_heading = None;
        self.escape_from = None;
        self.replans += 1;
    }

    /// Where a boat at `p` closer than `D0` to an obstacle gets `D0` (+ 1 cm) back, straight
    /// out along the clearance's gradient; `None` beyond `D0`, in contact, or where that
    /// does not gain clearance (between two obstacles closer than `2 D0`).
    fn escape_point(&self, p: Vec3) -> Option<Vec3> {
        let d0 = self.config.scenario.planner.d0;
        let c0 = self.flow.clearance(&p);
        if !(c0 < d0 && c0 > 0.0) {
            return None;
        }
        let g = self.clearance_difference(p);
        let n = g.norm();
        if n < 1e-9 {
            return None;
        }
        let q = p + g * ((d0 + 0.01 - c0) / n);
        (self.flow.clearance(&q) > c0 + 0.5 * (d0 - c0)).then_some(q)
    }

    /// `2h ∇c` at `p`: the clearance's central differences over `h = 1 mm`, m.
    fn clearance_difference(&self, p: Vec3) -> Vec3 {
        let h = 1e-3;
        let dc = |d: Vec3| self.flow.clearance(&(p + d)) - self.flow.clearance(&(p - d));
        Vec3::new(dc(Vec3::new(h, 0.0, 0.0)), dc(Vec3::new(0.0, h, 0.0)), 0.0)
    }

    /// The unit gradient of the clearance at `p`: the way out; `None` where it vanishes.
    fn way_out(&self, p: Vec3) -> Option<[f64; 2]> {
        let g = self.clearance_difference(p);
        let n = g.norm();
        (n >= 1e-9).then(|| [g.x / n, g.y / n])
    }

    /// Moving harbour: tracks `points` (a plan made outside, [`crate::moving::Replanner`],
    /// with each point's `clearance`, m) from now on, heading for `goal`, no faster than
    /// `speed_cap` (m/s). The simulation's own re-plans (after braking, off the path) still
    /// plan around the static obstacles until the next call.
    pub fn follow_plan(
        &mut self,
        points: Vec<[f64; 2]>,
        clearance: Vec<f64>,
        goal: [f64; 2],
        reaches_goal: bool,
        speed_cap: Option<f64>,
    ) -> Result<(), Error> {
        check_finite(|| "plan goal x (m)".into(), goal[0])?;
        check_finite(|| "plan goal y (m)".into(), goal[1])?;
        if points.len() != clearance.len() {
            return Err(Error::Invalid {
                what: "followed plan".into(),
                message: format!("{} points but {} clearances", points.len(), clearance.len()),
            });
        }
        for (k, q) in points.iter().enumerate() {
            check_finite(|| format!("plan point {k} x (m)"), q[0])?;
            check_finite(|| format!("plan point {k} y (m)"), q[1])?;
        }
        if goal != self.goal() {
            self.flow.set_goal(Vec3::new(goal[0], goal[1], 0.0))?;
            self.arrived = false;
        }
        // A plan that goes on along the path being tracked (the same points from some index on:
        // the static backbone, sliced afresh each slot) keeps the segment the boat is on, so a
        // cusp it has been turned past stays behind it.
        let keep = points.first().and_then(|first| {
            let off = self.track.points.iter().position(|q| q == first)?;
            self.segment.checked_sub(off)
        });
        self.track = TrackedPath::new(
            points,
            clearance,
            reaches_goal,
            &self.sched,
            &self.config.guidance,
        );
        self.segment = keep.unwrap_or(0);
        self.cusp_done = 0;
        self.speed_cap = speed_cap;
        self.external = true;
        self.update_arrival();
        Ok(())
    }

    /// Moving harbour: back from [`Simulation::follow_plan`] to the simulation's own plans
    /// (the static flow's shortcut on, no speed cap, no vessels), planning afresh from the boat
    /// to its goal.
    pub fn release_plan(&mut self) {
        self.external = false;
        self.speed_cap = None;
        self.vessels.clear();
        if self.config.open_loop.is_none() && !self.collided {
            self.plan_from_boat();
        }
        self.update_arrival();
    }

    /// The slot about to be decided, when the run stands at a slot boundary (`None` between
    /// boundaries): a host that re-plans every slot ([`Simulation::follow_plan`]) does so here,
    /// before the next [`Simulation::step`] decides the slot's thrusts.
    pub fn pending_slot(&self) -> Option<u64> {
        (self.partial == 0.0 && self.ticks.is_multiple_of(self.slot_ticks))
            .then(|| self.ticks / self.slot_ticks)
    }

    /// Time to the end of the current internal step `dt`, s.
    pub fn until_tick(&self) -> f64 {
        self.config.dt - self.partial
    }

    /// The segment of the tracked path the boat is on (points `k`, `k + 1`).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// Moving harbour: the vessels as of now (each at its position, moving at constant
    /// velocity): contact with one is terminal like contact with an obstacle, and the safety
    /// layer predicts the stop against them.
    pub fn set_vessels(&mut self, vessels: Vec<crate::traffic::Traffic>) {
        self.vessels = vessels;
        self.vessels_t0 = self.time();
    }

    /// Distance from `q` to the nearest vessel's hull at time `t`, m (`+∞` without vessels).
    fn vessel_clearance(&self, q: [f64; 2], t: f64) -> f64 {
        self.vessels
            .iter()
            .map(|v| vessel_distance(v, q, t - self.vessels_t0))
            .fold(f64::INFINITY, f64::min)
    }

    /// Safety interventions so far.
    pub fn safety_interventions(&self) -> u64 {
        self.safety_interventions
    }

    /// Re-plans so far (the initial plan not counted).
    pub fn replans(&self) -> u64 {
        self.replans
    }

    /// The planned path being tracked, with its arc lengths, curvature and speed limits.
    pub fn tracked_path(&self) -> &TrackedPath {
        &self.track
    }

    /// The vessel's speed schedule (cruise speed, usable turn rate, design deceleration).
    pub fn schedule(&self) -> &SpeedSchedule {
        &self.sched
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.ticks as f64 * self.config.dt + self.partial
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The flow field (with the current goal).
    pub fn flow(&self) -> &FlowField {
        &self.flow
    }

    /// The planned path the boat tracks (the latest re-plan; empty in open loop).
    pub fn planned_path(&self) -> &[[f64; 2]] {
        &self.track.points
    }

    /// The online quantiser (levels, running impulse errors, switch counts).
    pub fn quantizer(&self) -> &OnlineQuantizer {
        &self.quantizer
    }

    /// The goal `[x, y]`, m.
    pub fn goal(&self) -> [f64; 2] {
        let g = self.flow.goal();
        [g.x, g.y]
    }

    /// The outputs now.
    pub fn outputs(&self) -> SimOutputs {
        let g = self.goal();
        SimOutputs {
            state: self.state,
            thrust: self.thrust.clone(),
            thrust_cont: self.thrust_cont.clone(),
            td: self.td,
            vd: self.vd,
            clearance: self.clearance,
            distance_to_goal: (self.state.eta[0] - g[0]).hypot(self.state.eta[1] - g[1]),
            arrived: self.arrived,
            collided: self.collided,
            safety_interventions: self.safety_interventions,
            replans: self.replans,
        }
    }

    /// Advances by `h` s (any `h > 0`) with `inputs` held, and returns the outputs.
    pub fn step(&mut self, h: f64, inputs: &SimInputs) -> Result<SimOutputs, Error> {
        self.step_logged(h, inputs, None)
    }

    /// [`Simulation::step`], appending a [`SlotRecord`] to `log` for every slot decided.
    pub fn step_logged(
        &mut self,
        h: f64,
        inputs: &SimInputs,
        mut log: Option<&mut Vec<SlotRecord>>,
    ) -> Result<SimOutputs, Error> {
        check_positive(|| "communication step h (s)".into(), h)?;
        for (i, v) in inputs.current.iter().enumerate() {
            check_finite(|| format!("input current[{i}] (m/s)"), *v)?;
        }
        for (i, v) in inputs.disturbance.iter().enumerate() {
            check_finite(|| format!("input disturbance[{i}]"), *v)?;
        }
        if let Some(g) = inputs.goal {
            check_finite(|| "input goal x (m)".into(), g[0])?;
            check_finite(|| "input goal y (m)".into(), g[1])?;
            if g != self.goal() {
                self.flow.set_goal(Vec3::new(g[0], g[1], 0.0))?;
                self.arrived = false;
                if self.config.open_loop.is_none() && !self.collided {
                    self.plan_from_boat();
                }
            }
        }
        let external = self.config.control == ControlMode::ControllerOnly;
        if external {
            if let Some(m) = inputs.measured {
                for i in 0..3 {
                    check_finite(|| format!("input measured eta[{i}]"), m.eta[i])?;
                    check_finite(|| format!("input measured nu[{i}]"), m.nu[i])?;
                }
                self.state = m;
            }
        }
        let dt = self.config.dt;
        let snap = 1e-9 * dt;
        let mut left = h;
        while left > snap {
            if self.partial == 0.0 && self.ticks.is_multiple_of(self.slot_ticks) {
                let k = self.ticks / self.slot_ticks;
                if self.decided != Some(k) {
                    self.decide(k, inputs, log.as_deref_mut());
                }
            }
            let to_tick = dt - self.partial;
            let (piece, completes) = if left >= to_tick - snap {
                (to_tick, true)
            } else {
                (left, false)
            };
            if !external && !self.collided {
                let tau = self.body_force(inputs);
                let before = self.state;
                self.state = rk4_step(&self.config.vessel, &self.state, tau, inputs.current, piece);
                self.check_contact(&before, piece);
            }
            if completes {
                self.ticks += 1;
                self.partial = 0.0;
                left -= to_tick;
            } else {
                self.partial += piece;
                left = 0.0;
            }
            self.update_arrival();
        }
        self.update_status();
        Ok(self.outputs())
    }

    /// Flies the run one internal step `dt` at a time, with `inputs(t)` at time `t`, until it
    /// arrives, collides or reaches `limit` s, and returns the [`Flight`] (every integration
    /// step checked, segments included).
    pub fn fly(&mut self, limit: f64, inputs: &dyn Fn(f64) -> SimInputs) -> Result<Flight, Error> {
        let d0 = self.config.scenario.planner.d0;
        let dt = self.config.dt;
        let mut o = self.outputs();
        let mut prev = (o.state.eta, o.clearance);
        let mut left = o.clearance >= d0;
        let mut worst = f64::INFINITY;
        let mut at = (self.time(), o.state.eta);
        while self.time() < limit && !o.arrived && !o.collided {
            o = self.step(dt, &inputs(self.time()))?;
            let l = (o.state.eta[0] - prev.0[0]).hypot(o.state.eta[1] - prev.0[1]);
            let c = (0.5 * (o.clearance + prev.1 - l)).min(o.clearance);
            if left && c < worst {
                worst = c;
                at = (self.time(), o.state.eta);
            }
            left |= o.clearance >= d0;
            prev = (o.state.eta, o.clearance);
        }
        Ok(Flight {
            last: o,
            time: self.time(),
            flown_clearance: worst,
            worst_at: at,
        })
    }

    /// `B τ_fitted + disturbance`, body frame.
    fn body_force(&self, inputs: &SimInputs) -> [f64; 3] {
        let f = self.config.vessel.thrusters.generalized_force(&self.thrust);
        [
            f[0] + inputs.disturbance[0],
            f[1] + inputs.disturbance[1],
            f[2] + inputs.disturbance[2],
        ]
    }

    fn update_arrival(&mut self) {
        let g = self.goal();
        let d = (self.state.eta[0] - g[0]).hypot(self.state.eta[1] - g[1]);
        if d <= self.config.scenario.planner.goal_tolerance && !self.collided {
            self.arrived = true;
        }
    }

    fn update_status(&mut self) {
        let p = [self.state.eta[0], self.state.eta[1]];
        self.clearance = self.flow.clearance(&Vec3::new(p[0], p[1], 0.0));
        self.contact_ref = (p, self.clearance);
        let vessel = self.vessel_clearance(p, self.time());
        if self.clearance.min(vessel) < CONTACT && !self.collided {
            // A measured state inside an obstacle (controller only), or the start.
            self.collided = true;
            self.arrived = false;
        }
        self.update_arrival();
    }

    /// Contact is terminal: after an internal step from `before`, if the boat has entered an
    /// obstacle it is put back at the surface on the step's segment (bisection to 0.1 mm), at
    /// rest, and `collided` latches; nothing moves it afterwards. The exact clearance is only
    /// computed when the 1-Lipschitz bound from the last exact one cannot exclude contact.
    /// Vessels ([`Simulation::set_vessels`]) count from the step's time on, moving with it
    /// (`piece` s long).
    fn check_contact(&mut self, before: &VesselState, piece: f64) {
        let p = [self.state.eta[0], self.state.eta[1]];
        let (q, c) = self.contact_ref;
        let t0 = self.time();
        let vessels_clear =
            self.vessels.is_empty() || self.vessel_clearance(p, t0 + piece) >= CONTACT;
        if c - (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-3 && vessels_clear {
            return;
        }
        let at = |t: f64| {
            Vec3::new(
                before.eta[0] + t * (p[0] - before.eta[0]),
                before.eta[1] + t * (p[1] - before.eta[1]),
                0.0,
            )
        };
        let clear = |s: f64| {
            let x = at(s);
            let c = self.flow.clearance(&x);
            if self.vessels.is_empty() {
                c
            } else {
                c.min(self.vessel_clearance([x.x, x.y], t0 + s * piece))
            }
        };
        let c = clear(1.0);
        let lo = (c < CONTACT).then(|| {
            let (mut lo, mut hi) = (0.0, 1.0);
            if clear(0.0) < CONTACT {
                hi = 0.0; // already inside (a start inside is rejected by the scenario's checks)
            }
            let len = (p[0] - before.eta[0]).hypot(p[1] - before.eta[1]);
            while (hi - lo) * len > 1e-4 {
                let mid = 0.5 * (lo + hi);
                if clear(mid) >= 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        });
        self.contact_ref = (p, c);
        let Some(lo) = lo else {
            return;
        };
        let rest = at(lo);
        self.state.eta[0] = rest.x;
        self.state.eta[1] = rest.y;
        self.state.nu = [0.0; 3];
        self.collided = true;
        self.arrived = false;
        self.braking = false;
        self.thrust.iter_mut().for_each(|t| *t = 0.0);
        self.contact_ref = ([rest.x, rest.y], self.flow.clearance(&rest));
    }

    /// The guidance gains the tracking law flies with: the configured ones, turning on the spot
    /// beyond the vessel's [`guidance::spot_turn_angle`] for a drift of
    /// `TURN_DRIFT_PER_D0 · D0`.
    fn tracking_gains(&self) -> GuidanceGains {
        let gg = &self.config.guidance;
        let drift = TURN_DRIFT_PER_D0 * self.config.scenario.planner.d0;
        GuidanceGains {
            spot_turn: guidance::spot_turn_angle(gg, &self.sched, drift),
            ..gg.clone()
        }
    }

    /// The flow's course at `pos` (eq 43) where it leads along the plan, within
    /// [`FLOW_ALONG_PLAN`] of the path's course `chi_p` there (rad); `None` elsewhere. The plan
    /// is not always the streamline the boat is on (a plan from a stall's escape, a plan cut
    /// short, a neighbouring streamline that goes round the other side of an obstacle): there
    /// the flow would take the boat off it, the deviation re-plan, and so on round.
    fn flow_course_along(&mut self, pos: [f64; 2], chi_p: f64) -> Option<f64> {
        let v = self
            .flow
            .sample(&Vec3::new(pos[0], pos[1], 0.0), &mut self.memo)
            .velocity;
        if v.x.hypot(v.y) <= 1e-9 {
            return None;
        }
        let chi = v.y.atan2(v.x);
        (wrap_angle(chi - chi_p).abs() <= FLOW_ALONG_PLAN).then_some(chi)
    }

    /// The guidance's desired force and over-ground velocity for this slot.
    fn guide(&mut self, inputs: &SimInputs) -> ([f64; 3], [f64; 2]) {
        let gg = &self.config.guidance;
        let law = gg.law;
        let (far_clearance, replan_deviation) = (gg.far_clearance, gg.replan_deviation);
        let pos = [self.state.eta[0], self.state.eta[1]];
        let g = self.goal();
        let d_goal = (pos[0] - g[0]).hypot(pos[1] - g[1]);
        let u_now = safety::ground_speed(&self.state);
        let cruise = self.sched.cruise;
        if self.arrived || self.collided {
            let out = guidance::desired_force(
                &self.config.vessel,
                gg,
                &self.state,
                [0.0; 2],
                inputs.current,
                0.0,
            );
            return (out.td, [0.0; 2]);
        }
        if let Some(q) = self.escaping {
            // Out of the band first, straight along the escape leg (the projection and the
            // cusp logic would cut a leg of a few centimetres and run on along the wall).
            let d = (q[0] - pos[0]).hypot(q[1] - pos[1]);
            if d < 0.01 || self.clearance >= self.config.scenario.planner.d0 {
                self.escaping = None;
                self.escape_heading = None;
                self.escape_from = None;
            } else {
                let current = inputs.current;
                let out0 = self
                    .way_out(Vec3::new(pos[0], pos[1], 0.0))
                    .map_or(0.0, |n| n[1].atan2(n[0]));
                let psi0 = *self
                    .escape_heading
                    .get_or_insert_with(|| safety::drive_out_heading(self.state.eta[2], out0));
                let from = *self.escape_from.get_or_insert(self.clearance);
                let modes: &[Escape] = if self.cannot_hold_across(current) {
                    // In a current across a boat without a side thruster: out on the heading
                    // it has, ahead or astern, else turned towards the way out, whichever is
                    // predicted to get out without losing clearance (a spot turn lets the
                    // current set the boat sideways while it turns).
                    let lowest = from - ESCAPE_LOSS.min(0.5 * from);
                    if let Some(m) = [Escape::DriveOut, Escape::Turn]
                        .into_iter()
                        .find(|&m| self.escape_gets_out(m, q, psi0, current, lowest))
                    {
                        self.escape_certified = true;
                        if let Some(out) = self.escape_command(&self.state, m, q, psi0, current) {
                            return out;
                        }
                    }
                    &[Escape::DriveOut, Escape::Turn]
                } else {
                    &[Escape::Turn]
                };
                if let Some(out) = modes
                    .iter()
                    .find_map(|&m| self.escape_command(&self.state, m, q, psi0, current))
                {
                    return out;
                }
            }
        }
        let la_window = 0.5 + u_now;
        let before = self.segment;
        let mut proj = self.track.project(pos, &mut self.segment, la_window);
        // (A path made outside is sliced afresh every slot: its owner handles its cusps.)
        if let Some(j) = (before + 1..=self.segment)
            .rev()
            .find(|&j| self.track.cusp[j] && j + 1 > self.cusp_done && !self.external)
        {
            // Projected past a cusp it has not stopped at: stop and turn there all the same.
            self.aligning = true;
            self.cusp_done = j + 1;
        }
        if let Some(pr) = proj {
            // (The flow's open water only where the flow leads along the plan: elsewhere the
            // boat holds the path, and a deviation re-plans at the full distance. A plan kept
            // wider for a current is held in open water too: the flow's own direction there
            // follows the field of `D0`, back to where that plan went round.)
            let far = law == GuidanceLaw::Flow
                && self.plan_margin == 0.0
                && self.clearance > far_clearance
                && self.flow_course_along(pos, pr.course).is_some();
            let limit = if far {
                0.25 * replan_deviation
            } else {
                replan_deviation
            };
            // (A path made outside is re-made by its owner every slot.)
            if pr.cross_track.abs() > limit && !self.external {
                // Pushed off the path (or, in the flow's open water, drifted onto a neighbouring
                // streamline): plan again from here rather than steer back across anything.
                self.plan_from_boat();
                proj = self.track.project(pos, &mut self.segment, la_window);
            }
        }
        if let Some(pr) = proj {
            // At a cusp (within 10 cm, stopped by the schedule): go on from the leg after it
            // (the nearest point would otherwise stay on the leg that led in).
            if let Some(j) = self.track.cusp_ahead(pr.segment, pr.s, 0.1) {
                if u_now < self.config.safety.stop_speed {
                    self.segment = j + 1;
                    self.aligning = j + 1 > self.cusp_done && !self.external;
                    self.cusp_done = self.cusp_done.max(j + 1);
                    proj = self.track.project(pos, &mut self.segment, la_window);
                }
            }
        }
        let gg = &self.config.guidance;
        let Some(pr) = proj else {
            // No path to follow (a plan of one point): straight at the goal, ramped down.
            let sp = cruise * guidance::arrival_ramp(d_goal, gg.arrival_radius);
            let n = d_goal.max(1e-9);
            let vd = [sp * (g[0] - pos[0]) / n, sp * (g[1] - pos[1]) / n];
            let out = guidance::desired_force(
                &self.config.vessel,
                gg,
                &self.state,
                vd,
                inputs.current,
                0.0,
            );
            return (out.td, vd);
        };
        self.cross_track = pr.cross_track;
        let (u_sched, kappa, clear) =
            self.track
                .schedule(&self.sched, pr.segment, pr.s, u_now, gg.lookahead);
        // Lookahead Δ = T_Δ U, T_Δ at least 4/ω so that the cross-track loop (ė ≈ -U e/Δ) stays
        // well slower than the heading loop; shrunk with the curvature ahead (no more than half
        // the turn radius) and the clearance ahead (no more than twice it); where it shrinks the
        // speed follows, U ≤ ω Δ / 4. A vessel whose turn radius at cruise `R = U_c / r_t` is
        // large (CyberShip II: 4.6 m; the Otter 1.2 m) gets a lookahead of at least
        // `LOOKAHEAD_PER_RADIUS · R` where the path is open and `MIN_LOOKAHEAD_PER_RADIUS · R`
        // near walls: a path-following loop tighter than the hull can turn makes it weave (its
        // sway dies out slowly), and the `U ≤ ω Δ / 4` coupling holds it to a crawl there.
        let om = guidance::heading_omega(&self.config.vessel, gg);
        let radius = self.sched.cruise / self.sched.turn_rate.max(1e-9);
        let la_max = gg.lookahead.max(LOOKAHEAD_PER_RADIUS * radius);
        let la_min = gg
            .min_lookahead
            .max(MIN_LOOKAHEAD_PER_RADIUS * radius)
            .min(la_max);
        let t_la = gg
            .lookahead_time
            .max(4.0 / om)
            .max(LOOKAHEAD_PER_RADIUS / self.sched.turn_rate.max(1e-9));
        let la = (t_la * u_sched.max(0.3 * cruise))
            .clamp(la_min, la_max)
            .min((0.5 / kappa.max(1e-9)).max(la_min))
            .min((2.0 * clear).max(la_min));
        let mut speed = u_sched.min(0.25 * om * la);
        let mut align_course = None;
        if self.aligning {
            // After a cusp: turn on the spot until the heading the law will want at this speed
            // is within `ALIGNED` (a boat that sets off still turning drifts sideways, and a
            // cusp is where the path met an obstacle).
            let c = inputs.current;
            // The course of the leg after the cusp (the projection's own averages over the
            // cusp, half way round).
            let j = self
                .cusp_done
                .saturating_sub(1)
                .min(self.track.points.len() - 1);
            let (a, b) = (
                self.track.points[j],
                self.track.at(j, self.track.s[j] + 0.5),
            );
            let chi = (b[1] - a[1]).atan2(b[0] - a[0]);
            let u = speed.max(0.1);
            let w = [u * chi.cos() - c[0], u * chi.sin() - c[1]];
            let e = wrap_angle(w[1].atan2(w[0]) - self.state.eta[2]);
            let r = self.state.nu[2].abs();
            // (Within twice that once the turn has died out: the fitted thrust's levels leave
            // the heading loop a dead band.)
            if (e.abs() < ALIGNED && r < 0.1) || (e.abs() < 2.0 * ALIGNED && r < 0.03) {
                self.aligning = false;
            } else {
                speed = 0.0;
                // (The heading it will want, crabbed into the current: at zero speed the law
                // turns the boat to the course it is given and holds it over ground.)
                align_course = Some(w[1].atan2(w[0]));
            }
        }
        if let Some(cap) = self.speed_cap {
            speed = speed.min(cap);
        }
        if self.track.reaches_goal {
            speed = speed.min(cruise * guidance::arrival_ramp(d_goal, gg.arrival_radius).max(0.15));
        }
        let mut course = pr.course - (pr.cross_track / la).atan();
        let preview = gg.preview;
        if gg.law == GuidanceLaw::Flow
            && !self.external
            && self.plan_margin == 0.0
            && self.clearance > gg.far_clearance
            && clear > gg.far_clearance
        {
            // Open water: the artificial fluid's own direction at the boat (eq 43), where it
            // leads along the plan.
            if let Some(chi) = self.flow_course_along(pos, pr.course) {
                course = chi;
            }
        }
        if let Some(chi) = align_course {
            course = chi;
        }
        // Yaw-rate feed-forward r_d = U κ at `preview` m ahead of the boat's projection.
        let mut j = pr.segment;
        while j + 1 < self.track.points.len() && self.track.s[j] < pr.s + preview {
            j += 1;
        }
        let r_ff = (u_now * self.track.curvature[j]).clamp(-0.5, 0.5);
        let out = guidance::track_force(
            &self.config.vessel,
            &self.tracking_gains(),
            &self.state,
            course,
            speed,
            inputs.current,
            r_ff,
        );
        (out.td, [speed * course.cos(), speed * course.sin()])
    }

    /// Whether the predicted stop under the generalized force `tau` enters the safety band
    /// (see [`crate::safety`]): below `band` from an obstacle, or for a boat already inside the
    /// band, closer than it is now. Vessels ([`Simulation::set_vessels`]) count at their
    /// predicted positions, those the boat is heading towards only (braking cannot help against
    /// one that closes on a boat that is not: that is the planner's part).
    fn stop_enters_band(&self, tau: [f64; 3], current: [f64; 2]) -> bool {
        let cfg = &self.config;
        let d0 = cfg.scenario.planner.d0;
        // In a current across the boat a vessel that cannot push sideways drifts while the hold
        // law turns it in line (no stop can avoid that): the band is lowered by that drift,
        // `|V_c| (π/2 / r_t + m22/d22)`, but never below `D0/2`.
        let drift = self.unavoidable_drift(current);
        let lowest = (0.5 * d0).min(cfg.safety.floor_fraction * d0);
        let band = (cfg.safety.band_fraction * d0 - drift).max(lowest);
        let floor = (cfg.safety.floor_fraction * d0 - drift).max(lowest);
        let c0 = self.clearance;
        let need = if c0 > band {
            band
        } else if c0 > floor + 1e-3 {
            floor
        } else {
            c0 - 1e-3
        };
        let mut r = ([self.state.eta[0], self.state.eta[1]], c0);
        let mut enters = false;
        let (now, boat) = (self.time(), [self.state.eta[0], self.state.eta[1]]);
        let vb = crate::moving_run::ground_velocity(&self.state);
        let ahead: Vec<(&crate::traffic::Traffic, f64)> = self
            .vessels
            .iter()
            .filter(|v| {
                let c = v.position_at(now - self.vessels_t0);
                (c[0] - boat[0]) * vb[0] + (c[1] - boat[1]) * vb[1] > 0.0
            })
            .map(|v| {
                let d = vessel_distance(v, boat, now - self.vessels_t0);
                (v, if d > band { band } else { d - 1e-3 })
            })
            .collect();
        let n1 = (cfg.fitting.slot / cfg.safety.step).ceil().max(1.0);
        let h1 = cfg.fitting.slot / n1;
        let mut visit = 0.0;
        let steer = self.path_course().map(|(k, s0)| {
            let track = &self.track;
            move |d: f64| track.course_at(k, s0 + d)
        });
        safety::predict_stop(
            &cfg.vessel,
            &self.stop,
            &cfg.safety,
            &self.state,
            tau,
            current,
            cfg.fitting.slot,
            steer.as_ref().map(|f| f as &dyn Fn(f64) -> f64),
            |q| {
                // The time of this predicted point (one slot in n1 steps, then `step` each).
                visit += 1.0;
                let tq = now - self.vessels_t0
                    + if visit <= n1 {
                        visit * h1
                    } else {
                        cfg.fitting.slot + (visit - n1) * cfg.safety.step
                    };
                if ahead
                    .iter()
                    .any(|(v, need_v)| vessel_distance(v, q, tq) < *need_v)
                {
                    enters = true;
                    return false;
                }
                if r.1 - (q[0] - r.0[0]).hypot(q[1] - r.0[1]) > need {
                    return true;
                }
                let c = self.flow.clearance(&Vec3::new(q[0], q[1], 0.0));
                r = (q, c);
                if c < need {
                    enters = true;
                    return false;
                }
                true
            },
        );
        enters
    }

    /// The escape's desired force and over-ground velocity for a boat in state `s`, in
    /// `current` (m/s): turned towards the escape point `q` (m) and out to it, or driven out on
    /// the heading `psi0` (rad) along the clearance's gradient; at `U_e = min(U_c, sqrt(2 a_d
    /// d))`, the schedule's stopping speed for `d` the distance to `q` (turned) or the
    /// clearance still to gain to `D0` (driven out). `None` where [`safety::drive_out`] does
    /// not apply.
    fn escape_command(
        &self,
        s: &VesselState,
        mode: Escape,
        q: [f64; 2],
        psi0: f64,
        current: [f64; 2],
    ) -> Option<([f64; 3], [f64; 2])> {
        let pos = [s.eta[0], s.eta[1]];
        let cruise = self.sched.cruise;
        match mode {
            Escape::DriveOut => {
                // Out along the clearance's gradient where the boat is (the escape point lies
                // straight out from where it stopped; driving out on its heading, the boat
                // passes beside it), at the stopping speed for the clearance still to gain.
                let p = Vec3::new(pos[0], pos[1], 0.0);
                let n = self.way_out(p)?;
                let left =
                    (self.config.scenario.planner.d0 + 0.01 - self.flow.clearance(&p)).max(0.0);
                let speed = cruise.min((2.0 * self.sched.decel * left).sqrt());
                safety::drive_out(
                    &self.config.vessel,
                    &self.stop.cap,
                    s,
                    current,
                    &self.stop.hold,
                    n,
                    speed,
                    psi0,
                    cruise,
                )
            }
            Escape::Turn => {
                let d = (q[0] - pos[0]).hypot(q[1] - pos[1]);
                let chi = (q[1] - pos[1]).atan2(q[0] - pos[0]);
                let speed = cruise.min((2.0 * self.sched.decel * d).sqrt());
                let out = guidance::track_force(
                    &self.config.vessel,
                    &self.tracking_gains(),
                    s,
                    chi,
                    speed,
                    current,
                    0.0,
                );
                Some((out.td, [speed * chi.cos(), speed * chi.sin()]))
            }
        }
    }

    /// Whether the escape `mode` is predicted to get the boat out: the vessel model (RK4, the
    /// known current) under the escape's own command, re-evaluated every slot `ΔT` and held
    /// for it, as the allocation gives it ([`safety::Attainable`]), until the clearance is `D0`
    /// again or the escape point is reached, within the layer's horizon, never closer than
    /// `lowest` (m) to an obstacle on the way (checked every prediction step).
    fn escape_gets_out(
        &self,
        mode: Escape,
        q: [f64; 2],
        psi0: f64,
        current: [f64; 2],
        lowest: f64,
    ) -> bool {
        let cfg = &self.config;
        let d0 = cfg.scenario.planner.d0;
        let slot = cfg.fitting.slot;
        let n1 = (slot / cfg.safety.step).ceil().max(1.0);
        let h1 = slot / n1;
        let clear = |s: &VesselState| self.flow.clearance(&Vec3::new(s.eta[0], s.eta[1], 0.0));
        let mut st = self.state;
        let mut t = 0.0;
        while t < cfg.safety.horizon {
            let c = clear(&st);
            if c >= d0 || (q[0] - st.eta[0]).hypot(q[1] - st.eta[1]) < 0.01 {
                return true;
            }
            let Some((td, _)) = self.escape_command(&st, mode, q, psi0, current) else {
                return false;
            };
            let f = self.stop.attainable.force(td);
            for _ in 0..n1 as usize {
                st = rk4_step(&cfg.vessel, &st, f, current, h1);
                if clear(&st) < lowest {
                    return false;
                }
            }
            t += slot;
        }
        false
    }

    /// The drift no stop can avoid in `current` (m/s, NED) for a vessel that cannot push
    /// sideways against it, while the hold law turns it in line: `|V_c| (π/2 / r_t + m22/d22)`,
    /// m (a quarter turn at the usable turn rate, then the sway's lag); 0 otherwise.
    fn unavoidable_drift(&self, current: [f64; 2]) -> f64 {
        let p = &self.config.vessel;
        if self.cannot_hold_across(current) {
            current[0].hypot(current[1])
                * (std::f64::consts::FRAC_PI_2 / self.sched.turn_rate.max(1e-6) + p.m22 / p.d22)
        } else {
            0.0
        }
    }

    /// How much wider than `D0` a plan keeps in `current` (m/s, NED), m: the unavoidable drift
    /// of a stop ([`Simulation::unavoidable_drift`]), so that the boat stopped anywhere on the
    /// plan still keeps `D0` (and a gap narrower than `2 (D0 + drift)` across the current is
    /// gone round, not threaded: every stop in it drifts onto the downstream side). Measured
    /// on the paper scene in the 0.3 m/s cross current + push (Otter, drift 0.85 m): the
    /// (0,10) start threaded the 1 m gap between obstacles 6 and 7 and, stopped in it, touched
    /// (flow and LOS); planned with the drift it arrives from all four starts.
    fn current_margin(&self, current: [f64; 2]) -> f64 {
        self.unavoidable_drift(current)
    }

    /// Whether the vessel cannot push sideways against `current` (m/s, NED) with its side
    /// thrust: `Y_max < d22 |V_c|` (the Otter has no side thruster at all).
    fn cannot_hold_across(&self, current: [f64; 2]) -> bool {
        self.stop.cap.max_sway < self.config.vessel.d22 * current[0].hypot(current[1])
    }

    /// Whether the slot's command `cont` (continuous thrusts, N) lets the predicted stop enter
    /// the band: predicted with the thrusts the quantiser will really hold in the slot
    /// ([`OnlineQuantizer::peek`]) and the known external force.
    fn command_enters_band(&self, cont: &[f64], inputs: &SimInputs) -> bool {
        let f = self
            .config
            .vessel
            .thrusters
            .generalized_force(&self.quantizer.peek(cont));
        let d = inputs.disturbance;
        self.stop_enters_band([f[0] + d[0], f[1] + d[1], f[2] + d[2]], inputs.current)
    }

    /// Where the boat is on the tracked path, `(segment, arc length m)`, when it is within
    /// [`GuidanceGains::replan_deviation`] of it (the safety layer brakes along the path there).
    fn path_course(&self) -> Option<(usize, f64)> {
        if self.config.open_loop.is_some() {
            return None;
        }
        let mut k = self.segment;
        let u = safety::ground_speed(&self.state);
        let pr = self
            .track
            .project([self.state.eta[0], self.state.eta[1]], &mut k, 0.5 + u)?;
        (pr.cross_track.abs() <= self.config.guidance.replan_deviation)
            .then_some((pr.segment, pr.s))
    }

    fn allocate(&mut self, td: [f64; 3]) -> Vec<f64> {
        if self.allocator.0.is_none() {
            // The configuration was validated, so building the allocator cannot fail; if it
            // did, zero thrust is the safe answer.
            self.allocator.0 = Allocator::new(
                &self.config.vessel.thrusters,
                self.config.allocation_epsilon,
            )
            .ok();
        }
        match self.allocator.0.as_mut() {
            Some(a) => a.allocate(td).thrust,
            None => vec![0.0; self.thrust.len()],
        }
    }

    /// The controller's decision for slot `k`: guidance (or the open-loop force), allocation,
    /// the safety layer's check of the predicted stop (braking instead, and re-planning once
    /// stopped), then the quantiser.
    fn decide(&mut self, k: u64, inputs: &SimInputs, log: Option<&mut Vec<SlotRecord>>) {
        self.current = inputs.current;
        if self.config.open_loop.is_none()
            && !self.external
            && !self.arrived
            && !self.collided
            && (self.current_margin(inputs.current) - self.plan_margin).abs() > PLAN_MARGIN_STEP
        {
            // The current has changed what a plan must keep: plan again from here.
            self.plan_from_boat();
        }
        self.escape_certified = false;
        let (mut td, mut vd) = match self.config.open_loop {
            Some(td) if !self.collided => (td, [0.0; 2]),
            _ => self.guide(inputs),
        };
        let mut cont = self.allocate(td);
        let safety_on = self.config.safety.enabled && !self.collided;
        // (A certified escape has been predicted over its whole way out, where the one-slot
        // check would reject its first turn for a millimetre; only without moving vessels,
        // which that prediction does not see.)
        let certified = std::mem::take(&mut self.escape_certified) && self.vessels.is_empty();
        if safety_on
            && !self.braking
            && !self.arrived
            && !certified
            && self.command_enters_band(&cont, inputs)
        {
            self.braking = true;
            self.safety_interventions += 1;
        }
        if self.braking {
            let c = inputs.current;
            // Stopped now, or on average over the last slot (the fitted levels can leave a
            // held boat rocking about a point faster than `stop_speed`).
            let (q, slot) = (self.slot_pose, self.config.fitting.slot);
            let e = &self.state.eta;
            let moved = (e[0] - q[0]).hypot(e[1] - q[1]) / slot;
            let turned = wrap_angle(e[2] - q[2]) / slot;
            let stopped = safety::is_stopped(&self.config.safety, &self.state, c)
                || (safety::ground_speed(&self.state) < 2.0 * self.config.safety.stop_speed
                    && safety::is_held(&self.config.safety, moved, turned, e[2], c));
            if stopped && self.config.open_loop.is_none() {
                // Stopped: plan again from here and go on (the next slot checks the new command).
                self.braking = false;
                self.plan_from_boat();
                (td, vd) = self.guide(inputs);
                cont = self.allocate(td);
            } else {
                let course = self
                    .path_course()
                    .map(|(k, s0)| self.track.course_at(k, s0));
                td = safety::brake_force(
                    &self.config.vessel,
                    &self.stop.cap,
                    &self.state,
                    c,
                    &self.stop.hold,
                    course,
                );
                vd = [0.0; 2];
                cont = self.allocate(td);
            }
        }
        if self.collided && self.config.control == ControlMode::Boat {
            td = [0.0; 3];
            vd = [0.0; 2];
            cont = vec![0.0; cont.len()];
        }
        self.quantizer.step(&cont);
        self.thrust = self.quantizer.forces();
        if self.collided && self.config.control == ControlMode::Boat {
            self.thrust.iter_mut().for_each(|t| *t = 0.0);
        }
        self.slot_pose = self.state.eta;
        self.thrust_cont = cont;
        self.td = td;
        self.vd = vd;
        self.decided = Some(k);
        if let Some(log) = log {
            log.push(SlotRecord {
                slot: k,
                time: k as f64 * self.config.fitting.slot,
                state: self.state,
                vd,
                td,
                thrust_cont: self.thrust_cont.clone(),
                levels: self.quantizer.levels().to_vec(),
                thrust: self.thrust.clone(),
                impulse_error: self.quantizer.errors().to_vec(),
                cross_track: self.cross_track,
            });
        }
    }
}

/// Distance from `q` to vessel `v`'s hull `t` s after it was seen, m (negative inside).
fn vessel_distance(v: &crate::traffic::Traffic, q: [f64; 2], t: f64) -> f64 {
    match v.waterline_at(t) {
        Some(wl) => crate::distance::shortest_distance_2d(&wl, q, None).distance,
        None => f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_water() -> Scenario {
        Scenario::from_toml_str(
            "start = [0.0, 0.0, 0.0]\ngoal = [30.0, 10.0, 0.0]\n",
            "<inline>",
        )
        .unwrap()
    }

    fn one_obstacle() -> Scenario {
        Scenario::from_toml_str(
            "start = [0.0, 0.0, 0.0]\ngoal = [30.0, 0.5, 0.0]\n[[obstacles]]\nshape = \"sphere\"\ncenter = [15.0, 0.0, 0.0]\naxes = [4.0, 4.0, 4.0]\nexponents = [1.0, 1.0, 1.0]\n",
            "<inline>",
        )
        .unwrap()
    }

    fn run(sim: &mut Simulation, h: f64, limit: f64) -> (f64, f64) {
        let mut min_c = f64::INFINITY;
        while sim.time() < limit {
            let o = sim.step(h, &SimInputs::default()).unwrap();
            min_c = min_c.min(o.clearance);
            if o.arrived {
                break;
            }
        }
        (sim.time(), min_c)
    }

    #[test]
    fn reaches_the_goal_in_open_water() {
        let cfg = SimConfig::new(open_water(), VesselParams::otter()).unwrap();
        let mut sim = Simulation::new(cfg).unwrap();
        let (t, _) = run(&mut sim, 0.1, 200.0);
        let o = sim.outputs();
        assert!(o.arrived, "not arrived after {t} s: {o:?}");
        // 31.6 m at 1 m/s, plus acceleration and the arrival ramp.
        assert!(t > 31.0 && t < 45.0, "t = {t}");
        let grids = sim.quantizer().grids().to_vec();
        for (f, g) in o.thrust.iter().zip(&grids) {
            let l = f / g.quantum();
            assert!(
                (l - l.round()).abs() < 1e-9,
                "fitted thrust {f} off the grid"
            );
        }
    }

    #[test]
    fn goes_round_an_obstacle_without_touching_it() {
        for law in [GuidanceLaw::Flow, GuidanceLaw::Los] {
            let mut cfg = SimConfig::new(one_obstacle(), VesselParams::otter()).unwrap();
            cfg.guidance.law = law;
            let mut sim = Simulation::new(cfg).unwrap();
            let (t, min_c) = run(&mut sim, 0.1, 200.0);
            let o = sim.outputs();
            assert!(o.arrived && !o.collided, "{law:?}: t = {t}, {o:?}");
            assert!(min_c > 0.0, "{law:?}: min clearance {min_c}");
        }
    }

    #[test]
    fn serialized_run_continues_identically() {
        let cfg = SimConfig::new(one_obstacle(), VesselParams::otter()).unwrap();
        let mut a = Simulation::new(cfg).unwrap();
        for _ in 0..57 {
            a.step(0.1, &SimInputs::default()).unwrap();
        }
        let json = serde_json::to_string(&a).unwrap();
        let mut b: Simulation = serde_json::from_str(&json).unwrap();
        let mut c = a.clone();
        assert_eq!(a, b);
        let inputs = SimInputs {
            current: [0.1, -0.05],
            disturbance: [5.0, 2.0, 1.0],
            ..SimInputs::default()
        };
        for k in 0..80 {
            let h = if k % 3 == 0 { 0.07 } else { 0.1 };
            let oa = a.step(h, &inputs).unwrap();
            let ob = b.step(h, &inputs).unwrap();
            let oc = c.step(h, &inputs).unwrap();
            assert_eq!(oa, ob, "step {k}");
            assert_eq!(oa, oc, "step {k}");
        }
        assert_eq!(a.time(), b.time());
    }

    #[test]
    fn variable_steps_agree_with_fixed_steps() {
        // Steps that land on the dt grid give the same trajectory however they are chunked.
        let cfg = SimConfig::new(open_water(), VesselParams::otter()).unwrap();
        let mut a = Simulation::new(cfg.clone()).unwrap();
        let mut b = Simulation::new(cfg.clone()).unwrap();
        for _ in 0..100 {
            a.step(0.1, &SimInputs::default()).unwrap();
        }
        for _ in 0..25 {
            b.step(0.4, &SimInputs::default()).unwrap();
        }
        let (sa, sb) = (a.outputs().state, b.outputs().state);
        for i in 0..3 {
            assert!((sa.eta[i] - sb.eta[i]).abs() < 1e-9, "{sa:?} {sb:?}");
        }
        // Off-grid steps: still deterministic and close.
        let mut c = Simulation::new(cfg.clone()).unwrap();
        let mut d = Simulation::new(cfg).unwrap();
        for _ in 0..100 {
            c.step(0.0999, &SimInputs::default()).unwrap();
            d.step(0.0999, &SimInputs::default()).unwrap();
        }
        assert_eq!(c.outputs(), d.outputs());
        assert!((c.time() - 9.99).abs() < 1e-9);
        assert!((c.outputs().state.eta[0] - a.outputs().state.eta[0]).abs() < 0.1);
    }

    #[test]
    fn controller_only_uses_the_measured_state() {
        let mut cfg = SimConfig::new(open_water(), VesselParams::otter()).unwrap();
        cfg.control = ControlMode::ControllerOnly;
        let mut sim = Simulation::new(cfg).unwrap();
        let m = VesselState {
            eta: [5.0, 5.0, 0.0],
            nu: [0.0; 3],
        };
        let o = sim
            .step(
                0.1,
                &SimInputs {
                    measured: Some(m),
                    ..SimInputs::default()
                },
            )
            .unwrap();
        assert_eq!(o.state, m, "nothing integrated");
        // Goal to the east-north-east, boat heading north: it turns to starboard (positive N).
        assert!(o.td[2] > 0.0, "{o:?}");
        assert!(o.thrust.iter().any(|&t| t != 0.0));
    }

    #[test]
    fn a_new_goal_retargets() {
        let cfg = SimConfig::new(open_water(), VesselParams::otter()).unwrap();
        let mut sim = Simulation::new(cfg).unwrap();
        let inputs = SimInputs {
            goal: Some([-20.0, 0.0]),
            ..SimInputs::default()
        };
        let mut o = sim.outputs();
        for _ in 0..600 {
            o = sim.step(0.1, &inputs).unwrap();
            if o.arrived {
                break;
            }
        }
        assert!(o.arrived, "{o:?}");
        assert!((o.state.eta[0] + 20.0).abs() < 1.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let cfg = SimConfig::new(open_water(), VesselParams::otter()).unwrap();
        let mut sim = Simulation::new(cfg.clone()).unwrap();
        assert!(sim.step(0.0, &SimInputs::default()).is_err());
        assert!(sim.step(f64::NAN, &SimInputs::default()).is_err());
        let e = sim
            .step(
                0.1,
                &SimInputs {
                    current: [f64::NAN, 0.0],
                    ..SimInputs::default()
                },
            )
            .unwrap_err();
        assert!(e.to_string().contains("current[0]"), "{e}");
        let mut bad = cfg;
        bad.dt = 0.03;
        assert!(Simulation::new(bad)
            .unwrap_err()
            .to_string()
            .contains("whole multiple"));
    }
}

#[cfg(test)]
mod safety_layer {
    use super::*;

    /// Full thrust straight at a sphere of radius 3 m whose surface is 12 m ahead.
    fn ram(vessel: VesselParams, safety: bool) -> (Simulation, f64) {
        let sc = Scenario::from_toml_str(
            "start = [0.0, 0.0, 0.0]\ngoal = [30.0, 0.0, 0.0]\n[[obstacles]]\nshape = \"sphere\"\ncenter = [15.0, 0.0, 0.0]\naxes = [3.0, 3.0, 3.0]\nexponents = [1.0, 1.0, 1.0]\n",
            "<inline>",
        )
        .unwrap();
        let full = Capability::of(&vessel).max_surge;
        let mut cfg = SimConfig::new(sc, vessel).unwrap();
        cfg.open_loop = Some([full, 0.0, 0.0]);
        cfg.safety.enabled = safety;
        let dt = cfg.dt;
        let mut sim = Simulation::new(cfg).unwrap();
        let mut min_c = f64::INFINITY;
        let mut n = 0;
        while sim.time() < 120.0 {
            let o = sim.step(dt, &SimInputs::default()).unwrap();
            min_c = min_c.min(o.clearance);
            if o.safety_interventions != n {
                n = o.safety_interventions;
                eprintln!("intervention at t {:.2}: {:?}", sim.time(), o.state);
            }
        }
        (sim, min_c)
    }

    #[test]
    fn the_layer_stops_a_boat_driven_at_an_obstacle_outside_the_band() {
        for v in [VesselParams::otter(), VesselParams::cybership2()] {
            let name = v.name.clone();
            let (sim, min_c) = ram(v, true);
            let o = sim.outputs();
            eprintln!(
                "{name}: at rest {:?}, clearance {:.3} m (least {min_c:.3}), interventions {}",
                o.state.eta, o.clearance, o.safety_interventions
            );
            assert!(!o.collided, "{name}: {o:?}");
            assert!(min_c >= 0.25, "{name}: entered the D0/2 band: {min_c}");
            assert!(o.safety_interventions >= 1);
            assert!(
                safety::ground_speed(&o.state) < 0.05,
                "{name}: still moving {o:?}"
            );
        }
    }

    #[test]
    fn without_the_layer_contact_is_terminal_at_the_surface() {
        let (mut sim, _) = ram(VesselParams::otter(), false);
        let o = sim.outputs();
        assert!(o.collided && !o.arrived, "{o:?}");
        assert_eq!(o.safety_interventions, 0);
        // At rest on the surface (x = 12 m), not beyond it.
        assert!(o.clearance.abs() < 1e-3, "clearance {}", o.clearance);
        assert!((o.state.eta[0] - 12.0).abs() < 1e-3, "{:?}", o.state.eta);
        assert_eq!(o.state.nu, [0.0; 3]);
        // Nothing moves it afterwards, not even a current or a push.
        let later = sim
            .step(
                5.0,
                &SimInputs {
                    current: [0.3, 0.0],
                    disturbance: [100.0, 0.0, 0.0],
                    ..SimInputs::default()
                },
            )
            .unwrap();
        assert_eq!(later.state.eta, o.state.eta);
        assert!(later.collided && !later.arrived);
    }
}

#[cfg(test)]
mod paper_scene {
    use super::*;

    const SCENES: [(&str, &str); 4] = [
        ("(0,0)", include_str!("../../scenarios/paper-table2.toml")),
        (
            "(12,0)",
            include_str!("../../scenarios/paper-start-12-0.toml"),
        ),
        (
            "(0,10)",
            include_str!("../../scenarios/paper-start-0-10.toml"),
        ),
        (
            "(36,-2)",
            include_str!("../../scenarios/paper-start-36-m2.toml"),
        ),
    ];

    /// Flies `cfg` to its time limit ([`Simulation::fly`]): the outputs at the end, the flown
    /// clearance and the time.
    pub(crate) fn fly(cfg: SimConfig, inputs: &dyn Fn(f64) -> SimInputs) -> (SimOutputs, f64, f64) {
        let limit = cfg.time_limit;
        let f = Simulation::new(cfg).unwrap().fly(limit, inputs).unwrap();
        (f.last, f.flown_clearance, f.time)
    }

    #[test]
    fn otter_keeps_d0_from_all_four_starts() {
        for law in [GuidanceLaw::Flow, GuidanceLaw::Los] {
            for (name, text) in SCENES {
                let sc = Scenario::from_toml_str(text, name).unwrap();
                let d0 = sc.planner.d0;
                let mut cfg = SimConfig::new(sc, VesselParams::otter()).unwrap();
                cfg.guidance.law = law;
                let (o, worst, t) = fly(cfg, &|_| SimInputs::default());
                eprintln!(
                    "{law:?} {name}: arrived {} in {t:.1} s, flown clearance {worst:.3} m, interventions {}, replans {}",
                    o.arrived, o.safety_interventions, o.replans
                );
                assert!(o.arrived && !o.collided, "{law:?} from {name}: {o:?}");
                assert!(
                    worst >= d0 - 0.05,
                    "{law:?} from {name}: flown clearance {worst} < D0 - 0.05"
                );
            }
        }
    }

    #[test]
    fn a_cross_current_and_a_push_are_flown_without_contact() {
        // 0.3 m/s across the path (towards the north-west, the path runs north-east) and a 2 s
        // push of 150 N to starboard (at 31 s, and moved to 21 s and 41 s): no contact, the goal
        // reached, the boat re-plans (for the current and from where it was pushed to), and the
        // flown track keeps the D0/2 the safety layer keeps in such a current (D0 − 0.05 cannot
        // be expected after the push: it sets the Otter about 1.8 m sideways, and 20 ms later
        // at 31.02 s (0,0) comes to 0.409 m). From (0,0) and from (0,10), whose start lies on
        // obstacle 7 and whose plan in still water threads the 1 m gap between obstacles 6 and 7
        // (D0 from both): stopped in that gap, the current set the boat onto obstacle 7
        // (contact at 45.7 s before plans allowed for the stop's drift).
        for law in [GuidanceLaw::Flow, GuidanceLaw::Los] {
            for (name, text) in [SCENES[0], SCENES[2]] {
                for push in [21.0, 31.0, 41.0] {
                    let sc = Scenario::from_toml_str(text, name).unwrap();
                    let d0 = sc.planner.d0;
                    let mut cfg = SimConfig::new(sc, VesselParams::otter()).unwrap();
                    cfg.guidance.law = law;
                    cfg.time_limit *= 2.0;
                    let (o, worst, t) =
                        fly(cfg, &|t| SimInputs::cross_current_and_push(t + 31.0 - push));
                    eprintln!(
                        "{law:?} {name}, push at {push} s: arrived {} in {t:.1} s, flown clearance {worst:.3} m, interventions {}, replans {}",
                        o.arrived, o.safety_interventions, o.replans
                    );
                    assert!(o.arrived && !o.collided, "{law:?} {name} {push}: {o:?}");
                    assert!(
                        worst >= 0.5 * d0,
                        "{law:?} {name} {push}: flown clearance {worst}"
                    );
                    assert!(
                        o.replans >= 1,
                        "{law:?} {name} {push}: the current and the push were not re-planned: {o:?}"
                    );
                }
            }
        }
    }
}
