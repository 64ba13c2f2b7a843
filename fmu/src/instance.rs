//! The safe FMU instance: the FMI 2.0 Co-Simulation state machine around a
//! [`rescue_core::sim::Simulation`]. It knows nothing of pointers; `ffi` turns C calls into
//! calls of these methods.
//!
//! Every method checks that it is allowed in the current state ("Illegal call sequence"
//! otherwise), logs what went wrong, and follows the Reference FMUs: a method returning
//! [`Status::Error`] leaves the instance in [`State::Terminated`] (from where fmi2Reset,
//! fmi2SetFMUstate, fmi2Get* and fmi2FreeInstance still work), [`Status::Fatal`] in
//! [`State::StartAndEnd`].

use crate::fmi::{Func, State, Status, StatusKind};
use crate::logger::{LogSink, Logger};
use crate::model::{self, Base, GoalIssue, Inputs, Overrides, Report, Resources, VarKey};
use crate::variables::{self, Causality, ObstacleField, Var, VarType, Variable, MAX_THRUSTERS};
use rescue_core::moving::{MovingConfig, Replan};
use rescue_core::moving_run::{step_vessel_clearance, Aim, Pilot};
use rescue_core::sim::{SimOutputs, Simulation};
use serde::{Deserialize, Serialize};

/// Relative tolerance when comparing the master's communication point with the FMU's time.
const TIME_TOLERANCE: f64 = 1e-9;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= TIME_TOLERANCE * a.abs().max(b.abs()).max(1.0)
}

/// Changes of the goal input (`goal_x`, `goal_y`) smaller than this, m, are not a new goal:
/// the simulation keeps heading for the goal it was last given until the input has moved at
/// least this far from it (in the water plane). One retarget at most per communication step.
pub const GOAL_TOLERANCE: f64 = 1e-3;

/// The boat holds station instead of heading for the goal input: at the start when the
/// simulation was built with a goal at the start or inside an obstacle, or where it was when
/// the goal moved into an obstacle. The simulation's goal is `at` meanwhile.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Hold {
    /// Where the boat holds `[x, y]`, m.
    at: [f64; 2],
    /// The goal input counts as reached (a goal at the start), for the `arrived` output.
    arrived: bool,
}

/// The `obstacle_clearance` output while no moving obstacle is active, m.
pub const NO_OBSTACLE_CLEARANCE: f64 = 1e9;

/// The moving-harbour host: re-planning every control slot around the moving obstacles and
/// towards a drifting person ([`Pilot`]), on while an obstacle is active or the person moves.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Moving {
    /// Over the static obstacles of the built simulation.
    pilot: Pilot,
    /// The last communication step ran the moving host (its plan is being tracked).
    on: bool,
    /// The slot last re-planned at its boundary.
    planned: Option<u64>,
    /// The plan being tracked.
    plan: Option<Replan>,
    /// The boat has reached the person (latched until the person is reported elsewhere).
    arrived: bool,
    /// Least space-time distance to an active obstacle's hull over the last step, m.
    clearance: f64,
}

/// Everything an FMU state holds: the model's whole state, serializable.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelData {
    state: State,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    scenario_source: String,
    vessel_source: String,
    base: Option<Base>,
    base_problem: Option<String>,
    overrides: Overrides,
    inputs: Inputs,
    sim: Option<Simulation>,
    sim_dirty: bool,
    last_successful_time: f64,
    terminate_requested: bool,
    /// The heading the simulation started with (along the flow unless `psi0` was set), rad.
    initial_heading: Option<f64>,
    /// The goal the simulation was last given from the inputs `[x, y]`, m (see
    /// [`GOAL_TOLERANCE`]).
    goal_applied: Option<[f64; 2]>,
    /// Holding station instead of heading for `goal_applied`.
    hold: Option<Hold>,
    /// The moving-harbour host (built with the simulation).
    moving: Option<Moving>,
}

impl ModelData {
    fn new(res: &Resources) -> Self {
        let (base, base_problem) = match model::load_base("", "", res) {
            Ok(b) => (Some(b), None),
            Err(e) => (None, Some(e)),
        };
        Self {
            state: State::Instantiated,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            scenario_source: String::new(),
            vessel_source: String::new(),
            base,
            base_problem,
            overrides: Overrides::default(),
            inputs: Inputs::default(),
            sim: None,
            sim_dirty: true,
            last_successful_time: 0.0,
            terminate_requested: false,
            initial_heading: None,
            goal_applied: None,
            hold: None,
            moving: None,
        }
    }

    /// The FMI state this snapshot was taken in.
    pub fn state(&self) -> State {
        self.state
    }
}

/// A value being set, for messages and checks.
#[derive(Clone, Copy, Debug)]
enum Value<'a> {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    Str(&'a str),
}

impl Value<'_> {
    fn ty(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::Str(_) => VarType::String,
        }
    }
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    name: String,
    logger: Logger,
    resources: Resources,
    data: ModelData,
    outputs: Option<SimOutputs>,
}

type Res<T> = Result<T, Status>;

impl Instance {
    /// fmi2Instantiate. `guid` must be this FMU's; `resource_location` is the percent-encoded
    /// file URI of `resources/` (or `None`). A failure is logged through `sink` and returned.
    pub fn new(
        name: &str,
        guid: &str,
        resource_location: Option<&str>,
        sink: LogSink,
        logging_on: bool,
    ) -> Result<Self, String> {
        let mut logger = Logger::new(sink, logging_on);
        let fail = |logger: &mut Logger, msg: String| {
            logger.log(Status::Error, &format!("fmi2Instantiate: {msg}"));
            Err(msg)
        };
        if name.is_empty() {
            return fail(&mut logger, "missing instance name".into());
        }
        if guid != crate::GUID {
            return fail(
                &mut logger,
                format!(
                    "wrong GUID {guid:?}: this is {} with GUID {:?} (is the modelDescription.xml from another FMU?)",
                    crate::MODEL_IDENTIFIER,
                    crate::GUID
                ),
            );
        }
        let resources = match resource_location.map(crate::uri::resource_dir) {
            Some(Ok(dir)) => Resources {
                dir: Some(dir),
                problem: None,
            },
            Some(Err(e)) => Resources {
                dir: None,
                problem: Some(e),
            },
            None => Resources {
                dir: None,
                problem: Some("fmuResourceLocation is NULL".into()),
            },
        };
        if let Some(p) = &resources.problem {
            logger.log(
                Status::Warning,
                &format!("fmi2Instantiate: {p}; the default scenario is unavailable"),
            );
        }
        let data = ModelData::new(&resources);
        let mut inst = Self {
            name: name.to_string(),
            logger,
            resources,
            data,
            outputs: None,
        };
        let origin = inst.data.base.as_ref().map(|b| b.scenario_origin.clone());
        inst.logger.event(|| match origin {
            Some(o) => format!("instantiated; default scenario {o}"),
            None => "instantiated without a default scenario".into(),
        });
        Ok(inst)
    }

    /// The instance name given to fmi2Instantiate.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The current FMI state.
    pub fn state(&self) -> State {
        self.data.state
    }

    /// The FMU's current time, s.
    pub fn time(&self) -> f64 {
        self.data.time
    }

    /// Logs `msg` as an error of `func`, moves to Terminated and returns [`Status::Error`].
    pub fn error(&mut self, func: Func, msg: &str) -> Status {
        self.logger
            .log(Status::Error, &format!("{}: {msg}", func.name()));
        if self.data.state != State::StartAndEnd {
            self.data.state = State::Terminated;
        }
        Status::Error
    }

    /// A panic or other internal failure caught at the boundary: logs it, and the instance
    /// can only be freed from now on.
    pub fn fatal(&mut self, func: Func, msg: &str) -> Status {
        self.data.state = State::StartAndEnd;
        self.logger.log(
            Status::Fatal,
            &format!(
                "{}: internal error: {msg}; the instance can only be freed",
                func.name()
            ),
        );
        Status::Fatal
    }

    fn enter(&mut self, func: Func) -> Res<()> {
        if func.allowed_in(self.data.state) {
            Ok(())
        } else {
            let msg = format!(
                "Illegal call sequence: not allowed in state {:?}",
                self.data.state
            );
            Err(self.error(func, &msg))
        }
    }

    fn done(r: Res<()>) -> Status {
        match r {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        Self::done(self.enter(Func::SetDebugLogging).and_then(|()| {
            self.logger
                .set_debug_logging(on, categories)
                .map_err(|e| self.error(Func::SetDebugLogging, &e))
        }))
    }

    /// fmi2SetupExperiment (the tolerance is not used: the model has fixed steps).
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Status {
        let f = Func::SetupExperiment;
        Self::done(self.enter(f).and_then(|()| {
            if !start_time.is_finite() {
                return Err(self.error(f, &format!("startTime = {start_time} is not finite")));
            }
            if let Some(stop) = stop_time {
                if stop.is_nan() || stop < start_time {
                    return Err(self.error(
                        f,
                        &format!("stopTime = {stop} is before startTime = {start_time}"),
                    ));
                }
            }
            self.data.start_time = start_time;
            self.data.time = start_time;
            self.data.last_successful_time = start_time;
            self.data.stop_time = stop_time;
            Ok(())
        }))
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> Status {
        Self::done(self.enter(Func::EnterInitializationMode).map(|()| {
            self.data.state = State::InitializationMode;
        }))
    }

    /// fmi2ExitInitializationMode: builds the simulation from the parameters. fmi2Warning
    /// (logged) when the goal lies inside an obstacle: the boat holds until it is moved out.
    pub fn exit_initialization_mode(&mut self) -> Status {
        let f = Func::ExitInitializationMode;
        let status = Self::done(self.enter(f).and_then(|()| {
            self.ensure_sim(f)?;
            self.data.state = State::StepComplete;
            Ok(())
        }));
        match status {
            Status::Ok => self.holding_unreachable(),
            other => other,
        }
    }

    /// fmi2Warning while the boat holds because the goal cannot be reached, else fmi2OK.
    fn holding_unreachable(&self) -> Status {
        match &self.data.hold {
            Some(h) if !h.arrived => Status::Warning,
            _ => Status::Ok,
        }
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Status {
        Self::done(self.enter(Func::Terminate).map(|()| {
            self.data.state = State::Terminated;
        }))
    }

    /// fmi2Reset: back to the state right after fmi2Instantiate (logging switches are kept).
    pub fn reset(&mut self) -> Status {
        Self::done(self.enter(Func::Reset).map(|()| {
            self.data = ModelData::new(&self.resources);
            self.outputs = None;
            self.logger.event(|| "reset".into());
        }))
    }

    /// Builds the simulation if it does not exist or a parameter changed since.
    fn ensure_sim(&mut self, f: Func) -> Res<()> {
        if self.data.sim.is_some() && !self.data.sim_dirty {
            return Ok(());
        }
        let Some(base) = self.data.base.as_ref() else {
            let why = self
                .data
                .base_problem
                .clone()
                .unwrap_or_else(|| "no scenario loaded".into());
            return Err(self.error(f, &why));
        };
        let origin = base.scenario_origin.clone();
        let goal = Self::requested_goal(&self.data);
        let built = model::build_config(base, &self.data.overrides, Some(goal)).and_then(
            |(config, issue)| {
                let start = [config.scenario.start[0], config.scenario.start[1]];
                let pilot = Pilot::new(&config.scenario, MovingConfig::default())
                    .map_err(|e| e.to_string())?;
                Ok((
                    Simulation::new(config).map_err(|e| e.to_string())?,
                    pilot,
                    issue,
                    start,
                ))
            },
        );
        let (sim, pilot, issue, start) =
            built.map_err(|e| self.error(f, &format!("cannot build the simulation: {e}")))?;
        let traffic = sim.config().scenario.traffic.len();
        let outputs = sim.outputs();
        if outputs.thrust.len() > MAX_THRUSTERS {
            let msg = format!(
                "the vessel has {} thrusters; this FMU exposes at most {MAX_THRUSTERS}",
                outputs.thrust.len()
            );
            return Err(self.error(f, &msg));
        }
        self.logger
            .event(|| format!("simulation built from {origin}"));
        if traffic > 0 {
            self.logger.event(|| {
                format!(
                    "the scenario's {traffic} [[traffic]] vessel(s) are not moved by the FMU: drive them through the obstacle_k_* inputs"
                )
            });
        }
        let at = format!("({:.3}, {:.3}) m", start[0], start[1]);
        self.data.hold = match issue {
            None => None,
            Some(GoalIssue::AtStart) => {
                self.logger
                    .event(|| format!("the goal is the start {at}: holding station there"));
                Some(Hold {
                    at: start,
                    arrived: true,
                })
            }
            Some(GoalIssue::Unreachable(why)) => {
                self.logger.log(
                    Status::Warning,
                    &format!(
                        "{}: {why}; the boat holds at {at} until the goal is moved out",
                        f.name()
                    ),
                );
                Some(Hold {
                    at: start,
                    arrived: false,
                })
            }
        };
        self.data.goal_applied = Some(goal);
        self.data.initial_heading = Some(outputs.state.eta[2]);
        self.data.sim = Some(sim);
        self.data.moving = Some(Moving {
            pilot,
            on: false,
            planned: None,
            plan: None,
            arrived: false,
            clearance: NO_OBSTACLE_CLEARANCE,
        });
        self.data.sim_dirty = false;
        self.outputs = Some(outputs);
        Ok(())
    }

    /// Looks up every value reference, checks its type, and that it can be set now.
    fn check_refs(&mut self, f: Func, vrs: &[u32], ty: VarType, setting: bool) -> Res<()> {
        for (i, vr) in vrs.iter().enumerate() {
            let Some(v) = variables::lookup(*vr) else {
                return Err(self.error(
                    f,
                    &format!("vr[{i}] = {vr} is not a value reference of this FMU"),
                ));
            };
            if v.ty != ty {
                let msg = format!(
                    "vr[{i}] = {vr} is {} ({}), not a {}",
                    v.name,
                    v.ty.xml_name(),
                    ty.xml_name()
                );
                return Err(self.error(f, &msg));
            }
            if setting {
                self.check_settable(f, v)?;
            }
        }
        Ok(())
    }

    fn check_settable(&mut self, f: Func, v: &Variable) -> Res<()> {
        match v.causality {
            Causality::Output => {
                Err(self.error(f, &format!("{} is an output and cannot be set", v.name)))
            }
            Causality::Parameter
                if !matches!(
                    self.data.state,
                    State::Instantiated | State::InitializationMode
                ) =>
            {
                let msg = format!(
                    "{} is a fixed parameter: it can only be set before fmi2ExitInitializationMode",
                    v.name
                );
                Err(self.error(f, &msg))
            }
            _ => Ok(()),
        }
    }

    fn set_values<'v>(
        &mut self,
        f: Func,
        ty: VarType,
        vrs: &[u32],
        values: impl Iterator<Item = Value<'v>> + Clone,
    ) -> Status {
        Self::done(self.enter(f).and_then(|()| {
            self.check_refs(f, vrs, ty, true)?;
            for (i, (vr, value)) in vrs.iter().zip(values.clone()).enumerate() {
                if let Value::Real(x) = value {
                    let v = variables::lookup(*vr);
                    let name = v.map_or("?", |v| v.name);
                    if !x.is_finite() {
                        return Err(self.error(
                            f,
                            &format!("value[{i}] for {name} is {x}: not a finite number"),
                        ));
                    }
                    if matches!(
                        v.map(|v| v.var),
                        Some(Var::Obstacle(_, ObstacleField::Radius))
                    ) && x <= 0.0
                    {
                        return Err(self.error(
                            f,
                            &format!("value[{i}] for {name} is {x}: a radius must be > 0 m"),
                        ));
                    }
                }
            }
            for (vr, value) in vrs.iter().zip(values) {
                let v = variables::lookup(*vr).map(|v| v.var);
                if let Some(var) = v {
                    debug_assert_eq!(value.ty(), ty);
                    self.set_one(f, var, value)?;
                }
            }
            Ok(())
        }))
    }

    fn set_one(&mut self, f: Func, var: Var, value: Value<'_>) -> Res<()> {
        let r = self.apply(var, value);
        r.map_err(|e| self.error(f, &e))
    }

    fn apply(&mut self, var: Var, value: Value<'_>) -> Result<(), String> {
        let d = &mut self.data;
        match (var, value) {
            (Var::Scenario | Var::Vessel, Value::Str(s)) => {
                let (scenario, vessel) = if var == Var::Scenario {
                    (s, d.vessel_source.as_str())
                } else {
                    (d.scenario_source.as_str(), s)
                };
                let base = model::load_base(scenario, vessel, &self.resources)?;
                let origin = base.scenario_origin.clone();
                if var == Var::Scenario {
                    d.scenario_source = s.to_string();
                } else {
                    d.vessel_source = s.to_string();
                }
                d.base = Some(base);
                d.base_problem = None;
                d.sim_dirty = true;
                self.logger
                    .event(|| format!("loaded scenario from {origin}"));
            }
            (Var::Mode, Value::Str(s)) => {
                d.overrides.mode = model::parse_mode(s)?;
                d.sim_dirty = true;
            }
            (Var::ControlMode, Value::Integer(k)) => {
                if !(0..=1).contains(&k) {
                    return Err(format!(
                        "control_mode = {k}: expected 0 (boat) or 1 (controller only)"
                    ));
                }
                d.overrides.control_mode = k;
                d.sim_dirty = true;
            }
            (Var::Levels, Value::Integer(k)) => {
                if k < 1 {
                    return Err(format!("levels = {k}: must be at least 1"));
                }
                d.overrides.levels = Some(k);
                d.sim_dirty = true;
            }
            (Var::GoalX | Var::GoalY, Value::Real(x)) => {
                let mut goal = Self::effective_goal(d);
                goal[usize::from(var == Var::GoalY)] = x;
                if d.inputs.goal != Some(goal) {
                    d.inputs.goal = Some(goal);
                    // Before the run the goal sets the initial heading; in it, fmi2DoStep
                    // takes it (GOAL_TOLERANCE).
                    if d.state != State::StepComplete {
                        d.sim_dirty = true;
                    }
                }
            }
            (Var::TargetX | Var::TargetY | Var::TargetVx | Var::TargetVy, Value::Real(x)) => {
                let now = d.time;
                let mut r = d.inputs.target.map_or_else(
                    || Report {
                        position: Self::effective_goal(d),
                        velocity: [0.0; 2],
                        time: now,
                    },
                    |r| r.rebased(now),
                );
                match var {
                    Var::TargetX => r.position[0] = x,
                    Var::TargetY => r.position[1] = x,
                    Var::TargetVx => r.velocity[0] = x,
                    _ => r.velocity[1] = x,
                }
                // Reported away from where it was going to be: another person, not arrived.
                let tolerance = d
                    .sim
                    .as_ref()
                    .map_or(0.0, |s| s.config().scenario.planner.goal_tolerance);
                if let (Some(old), Some(m)) = (d.inputs.target, d.moving.as_mut()) {
                    let p = old.position_at(now);
                    if (p[0] - r.position[0]).hypot(p[1] - r.position[1]) > tolerance {
                        m.arrived = false;
                    }
                }
                d.inputs.target = Some(r);
                if d.state != State::StepComplete {
                    d.sim_dirty = true;
                }
            }
            (Var::Obstacle(k, field), value) => {
                let now = d.time;
                let o = &mut d.inputs.obstacles[usize::from(k)];
                o.report = o.report.rebased(now);
                match (field, value) {
                    (ObstacleField::X, Value::Real(x)) => o.report.position[0] = x,
                    (ObstacleField::Y, Value::Real(x)) => o.report.position[1] = x,
                    (ObstacleField::Vx, Value::Real(x)) => o.report.velocity[0] = x,
                    (ObstacleField::Vy, Value::Real(x)) => o.report.velocity[1] = x,
                    (ObstacleField::Radius, Value::Real(x)) => o.radius = x,
                    (ObstacleField::Active, Value::Boolean(b)) => o.active = b,
                    _ => return Err(format!("{var:?} cannot be set from {value:?}")),
                }
            }
            (Var::CurrentX, Value::Real(x)) => d.inputs.current[0] = x,
            (Var::CurrentY, Value::Real(x)) => d.inputs.current[1] = x,
            (Var::DisturbanceX, Value::Real(x)) => d.inputs.disturbance[0] = x,
            (Var::DisturbanceY, Value::Real(x)) => d.inputs.disturbance[1] = x,
            (Var::DisturbanceN, Value::Real(x)) => d.inputs.disturbance[2] = x,
            (Var::XMeas, Value::Real(x)) => d.inputs.measured[0] = x,
            (Var::YMeas, Value::Real(x)) => d.inputs.measured[1] = x,
            (Var::PsiMeas, Value::Real(x)) => d.inputs.measured[2] = x,
            (Var::UMeas, Value::Real(x)) => d.inputs.measured[3] = x,
            (Var::VMeas, Value::Real(x)) => d.inputs.measured[4] = x,
            (Var::RMeas, Value::Real(x)) => d.inputs.measured[5] = x,
            (Var::Gamma, Value::Real(x)) if x < 0.0 => {
                return Err(format!("gamma = {x}: must be >= 0 (0 = automatic)"));
            }
            (Var::Dt | Var::Slot | Var::Speed, Value::Real(x)) if x <= 0.0 => {
                return Err(format!("{} = {x}: must be > 0", variables::of(var).name));
            }
            (var, Value::Real(x)) => match VarKey::of(var) {
                Some(key) => {
                    d.overrides.set_real(key, x);
                    d.sim_dirty = true;
                }
                None => return Err(format!("{var:?} cannot be set")),
            },
            (var, _) => return Err(format!("{var:?} cannot be set")),
        }
        Ok(())
    }

    /// Back from the moving host to the static closed loop (no obstacle active, the person not
    /// moving): the simulation plans again itself, and the goal is taken afresh.
    fn leave_moving(&mut self, t: f64) {
        let d = &mut self.data;
        let (Some(m), Some(sim)) = (d.moving.as_mut(), d.sim.as_mut()) else {
            return;
        };
        if !m.on {
            return;
        }
        m.on = false;
        m.planned = None;
        m.plan = None;
        m.clearance = NO_OBSTACLE_CLEARANCE;
        sim.release_plan();
        d.goal_applied = None;
        self.logger.event(|| {
            format!("t = {t:.3} s: no moving obstacle active and the person still: static planning")
        });
    }

    /// The `target_*` inputs: as last set, else the goal at rest.
    fn target_input(d: &ModelData) -> Report {
        d.inputs.target.unwrap_or(Report {
            position: Self::effective_goal(d),
            velocity: [0.0; 2],
            time: d.time,
        })
    }

    /// The goal the boat heads for now: the person where they are (once a `target_*` input
    /// was set), else the goal inputs ([`Self::effective_goal`]).
    fn requested_goal(d: &ModelData) -> [f64; 2] {
        match d.inputs.target {
            Some(r) => r.position_at(d.time),
            None => Self::effective_goal(d),
        }
    }

    /// The goal inputs: the last goal set, else the scenario's.
    fn effective_goal(d: &ModelData) -> [f64; 2] {
        if let Some(g) = d.inputs.goal {
            return g;
        }
        d.base.as_ref().map_or(
            [
                start_value(Var::GoalX).unwrap_or(0.0),
                start_value(Var::GoalY).unwrap_or(0.0),
            ],
            |b| model::base_goal(&b.config),
        )
    }

    /// Outputs need the simulation; in initialization mode it is built on demand.
    fn need_outputs(&mut self, f: Func, required: bool) -> Res<()> {
        if self.data.state == State::InitializationMode {
            self.ensure_sim(f)?;
        }
        if required && self.outputs.is_none() {
            return Err(self.error(
                f,
                "outputs are not available: the simulation was never built",
            ));
        }
        Ok(())
    }

    fn get_values<T>(
        &mut self,
        f: Func,
        ty: VarType,
        vrs: &[u32],
        out: &mut [T],
        mut read: impl FnMut(&Self, &Variable) -> Option<T>,
    ) -> Status {
        Self::done(self.enter(f).and_then(|()| {
            self.check_refs(f, vrs, ty, false)?;
            // Outputs, and the initial heading taken along the flow, need the simulation.
            let var_of = |vr: &u32| variables::lookup(*vr).map(|v| (v.causality, v.var));
            let outputs = vrs
                .iter()
                .any(|vr| matches!(var_of(vr), Some((Causality::Output, _))));
            let heading = vrs
                .iter()
                .any(|vr| matches!(var_of(vr), Some((_, Var::Psi0))));
            if outputs || heading {
                self.need_outputs(f, outputs)?;
            }
            for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
                let v = variables::lookup(*vr).ok_or(Status::Error)?;
                match read(self, v) {
                    Some(x) => *slot = x,
                    None => return Err(self.error(f, &format!("{} cannot be read", v.name))),
                }
            }
            Ok(())
        }))
    }

    fn real_value(&self, v: &Variable) -> Option<f64> {
        let d = &self.data;
        if v.causality == Causality::Output {
            let out = self.outputs.as_ref()?;
            if v.var == Var::ObstacleClearance {
                return Some(
                    d.moving
                        .as_ref()
                        .map_or(NO_OBSTACLE_CLEARANCE, |m| m.clearance),
                );
            }
            if let (Var::DistanceToGoal, Some(_), Some(g)) = (v.var, &d.hold, d.goal_applied) {
                // Holding: the distance to the goal input, not to where the boat holds.
                return Some((out.state.eta[0] - g[0]).hypot(out.state.eta[1] - g[1]));
            }
            return model::output_real(out, v.var);
        }
        Some(match v.var {
            Var::GoalX => Self::effective_goal(d)[0],
            Var::GoalY => Self::effective_goal(d)[1],
            Var::TargetX => Self::target_input(d).position[0],
            Var::TargetY => Self::target_input(d).position[1],
            Var::TargetVx => Self::target_input(d).velocity[0],
            Var::TargetVy => Self::target_input(d).velocity[1],
            Var::Obstacle(k, field) => {
                let o = &d.inputs.obstacles[usize::from(k)];
                match field {
                    ObstacleField::X => o.report.position[0],
                    ObstacleField::Y => o.report.position[1],
                    ObstacleField::Vx => o.report.velocity[0],
                    ObstacleField::Vy => o.report.velocity[1],
                    ObstacleField::Radius => o.radius,
                    ObstacleField::Active => return None,
                }
            }
            Var::CurrentX => d.inputs.current[0],
            Var::CurrentY => d.inputs.current[1],
            Var::DisturbanceX => d.inputs.disturbance[0],
            Var::DisturbanceY => d.inputs.disturbance[1],
            Var::DisturbanceN => d.inputs.disturbance[2],
            Var::XMeas => d.inputs.measured[0],
            Var::YMeas => d.inputs.measured[1],
            Var::PsiMeas => d.inputs.measured[2],
            Var::UMeas => d.inputs.measured[3],
            Var::VMeas => d.inputs.measured[4],
            Var::RMeas => d.inputs.measured[5],
            Var::Psi0 => d
                .overrides
                .real(VarKey::Psi0)
                .or(d.initial_heading)
                .or_else(|| d.base.as_ref().and_then(|b| b.config.initial_heading))
                .or_else(|| start_value(Var::Psi0))?,
            var => {
                let key = VarKey::of(var)?;
                match (d.overrides.real(key), &d.base) {
                    (Some(x), _) => x,
                    (None, Some(b)) => model::base_real(&b.config, key),
                    (None, None) => start_value(var)?,
                }
            }
        })
    }

    fn integer_value(&self, v: &Variable) -> Option<i32> {
        let d = &self.data;
        match v.var {
            Var::ControlMode => Some(d.overrides.control_mode),
            Var::Levels => d
                .overrides
                .levels
                .or_else(|| d.base.as_ref().map(|b| model::base_levels(&b.config)))
                .or_else(|| start_value(Var::Levels).map(|x| x as i32)),
            _ => model::output_integer(self.outputs.as_ref()?, v.var),
        }
    }

    fn bool_value(&self, v: &Variable) -> Option<bool> {
        match (v.var, &self.data.hold) {
            (Var::Obstacle(k, ObstacleField::Active), _) => {
                Some(self.data.inputs.obstacles[usize::from(k)].active)
            }
            (Var::Arrived, Some(h)) => Some(h.arrived),
            _ => model::output_bool(self.outputs.as_ref()?, v.var),
        }
    }

    fn string_value(&self, v: &Variable) -> Option<String> {
        let d = &self.data;
        match v.var {
            Var::Scenario => Some(d.scenario_source.clone()),
            Var::Vessel => Some(d.vessel_source.clone()),
            Var::Mode => Some(
                d.overrides
                    .mode
                    .or_else(|| d.base.as_ref().map(|b| model::base_mode(&b.config)))
                    .map_or(String::new(), |m| model::mode_name(m).to_string()),
            ),
            _ => None,
        }
    }

    /// fmi2GetReal.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        self.get_values(Func::GetReal, VarType::Real, vrs, out, Self::real_value)
    }

    /// fmi2GetInteger.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values(
            Func::GetInteger,
            VarType::Integer,
            vrs,
            out,
            Self::integer_value,
        )
    }

    /// fmi2GetBoolean.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        self.get_values(
            Func::GetBoolean,
            VarType::Boolean,
            vrs,
            out,
            Self::bool_value,
        )
    }

    /// fmi2GetString.
    pub fn get_string(&mut self, vrs: &[u32], out: &mut [String]) -> Status {
        self.get_values(
            Func::GetString,
            VarType::String,
            vrs,
            out,
            Self::string_value,
        )
    }

    /// fmi2SetReal: non-finite values are rejected.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        self.set_values(
            Func::SetReal,
            VarType::Real,
            vrs,
            values.iter().map(|x| Value::Real(*x)),
        )
    }

    /// fmi2SetInteger.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            Func::SetInteger,
            VarType::Integer,
            vrs,
            values.iter().map(|x| Value::Integer(*x)),
        )
    }

    /// fmi2SetBoolean.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        self.set_values(
            Func::SetBoolean,
            VarType::Boolean,
            vrs,
            values.iter().map(|b| Value::Boolean(*b)),
        )
    }

    /// fmi2SetString.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        self.set_values(
            Func::SetString,
            VarType::String,
            vrs,
            values.iter().map(|x| Value::Str(x)),
        )
    }

    /// The `arrived` output: the simulation's, or the hold's while holding.
    fn arrived(&self) -> bool {
        match (&self.data.hold, &self.outputs) {
            (Some(h), _) => h.arrived,
            (None, Some(out)) => out.arrived,
            (None, None) => false,
        }
    }

    /// The goal to hand to the simulation for the step from `t` (`None`: it keeps its own), and
    /// the step's status.
    ///
    /// The goal input is taken when it has moved at least [`GOAL_TOLERANCE`] from the goal last
    /// taken (once per step at most, logged as `retargeted to goal (x, y) m`). While the goal
    /// lies inside an obstacle the boat holds where it was when the goal moved there (fmi2Warning
    /// and a log line on each such change of goal), and sets off once it is moved out.
    fn take_goal(&mut self, t: f64) -> (Option<[f64; 2]>, Status) {
        let requested = Self::requested_goal(&self.data);
        let d = &mut self.data;
        let changed = d
            .goal_applied
            .is_none_or(|g| (requested[0] - g[0]).hypot(requested[1] - g[1]) >= GOAL_TOLERANCE);
        if !changed && d.hold.is_none() {
            return (None, Status::Ok);
        }
        let goal = match d.goal_applied {
            Some(g) if !changed => g,
            _ => requested,
        };
        d.goal_applied = Some(goal);
        let Some(sim) = d.sim.as_ref() else {
            return (None, Status::Ok);
        };
        match model::goal_problem(sim.flow(), goal) {
            None => {
                d.hold = None;
                if changed {
                    self.logger.event(|| {
                        format!(
                            "t = {t:.3} s: retargeted to goal ({:.3}, {:.3}) m",
                            goal[0], goal[1]
                        )
                    });
                }
                (Some(goal), Status::Ok)
            }
            Some(why) => {
                let held = match &d.hold {
                    Some(h) if !h.arrived => Some(h.at),
                    _ => None,
                };
                let boat = self
                    .outputs
                    .as_ref()
                    .map_or(goal, |o| [o.state.eta[0], o.state.eta[1]]);
                let at = held.unwrap_or(boat);
                d.hold = Some(Hold { at, arrived: false });
                if changed || held.is_none() {
                    self.logger.log(
                        Status::Warning,
                        &format!(
                            "fmi2DoStep: t = {t:.3} s: {why}; the boat holds at ({:.3}, {:.3}) m until the goal is moved out",
                            at[0], at[1]
                        ),
                    );
                    (Some(at), Status::Warning)
                } else {
                    (Some(at), Status::Ok)
                }
            }
        }
    }

    /// fmi2DoStep: advances from `t` by `h` seconds. fmi2Warning (logged) on the step at
    /// which the goal moves into an obstacle.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        let f = Func::DoStep;
        let step = self.enter(f).and_then(|()| {
            let now = self.data.time;
            if !t.is_finite() || !close(t, now) {
                let msg = format!("currentCommunicationPoint = {t:.17} but the FMU is at t = {now:.17}");
                return Err(self.error(f, &msg));
            }
            if !h.is_finite() || h <= 0.0 {
                return Err(self.error(f, &format!("communicationStepSize = {h} must be > 0")));
            }
            let next = t + h;
            if let Some(stop) = self.data.stop_time {
                if next > stop && !close(next, stop) {
                    let msg = format!("a step from t = {t} by h = {h} ends at {next}, past stopTime = {stop}");
                    return Err(self.error(f, &msg));
                }
            }
            let was_arrived = self.arrived();
            let moving = self.data.inputs.target.is_some_and(|r| r.moving())
                || self.data.inputs.obstacles.iter().any(|o| o.active);
            let (goal, status) = if moving {
                self.data.hold = None;
                (None, Status::Ok)
            } else {
                self.leave_moving(t);
                self.take_goal(t)
            };
            let goal_inputs = Self::effective_goal(&self.data);
            let Some(sim) = self.data.sim.as_mut() else {
                return Err(self.error(f, "no simulation (internal)"));
            };
            let inputs = self.data.inputs.sim_inputs(sim.config().control, goal);
            // The simulation fails only before it advances (bad inputs), and a state that
            // overflowed cannot be continued: either way the outputs stay at time t.
            let before = self.outputs.take();
            let stepped = if moving {
                fly_moving(&mut self.data, h, &inputs, goal_inputs)
            } else {
                sim.step(h, &inputs).map_err(|e| e.to_string())
            };
            let result = match stepped {
                Ok(out) if model::outputs_finite(&out) => Ok(out),
                Ok(out) => Err(format!(
                    "the boat's state became non-finite (eta = {:?}, nu = {:?}): the inputs drive it out of range",
                    out.state.eta, out.state.nu
                )),
                Err(e) => Err(e),
            };
            match result {
                Ok(out) => {
                    let was_collided = before.is_some_and(|o| o.collided);
                    self.data.time = next;
                    let out = patch_outputs(&self.data, out);
                    let (d, collided, c) = (out.distance_to_goal, out.collided, out.clearance);
                    self.outputs = Some(out);
                    if self.arrived() && !was_arrived {
                        self.logger
                            .event(|| format!("t = {next}: arrived ({d:.3} m from the goal)"));
                    }
                    if collided && !was_collided {
                        self.logger.log(
                            Status::Warning,
                            &format!("fmi2DoStep: t = {next}: the boat is inside an obstacle (clearance {c:.3} m)"),
                        );
                    }
                    self.data.last_successful_time = next;
                    Ok(status)
                }
                Err(why) => {
                    self.outputs = before;
                    self.data.last_successful_time = t;
                    self.data.terminate_requested = true;
                    self.data.state = State::StepFailed;
                    self.logger.log(
                        Status::Discard,
                        &format!(
                            "fmi2DoStep: the step from t = {t} by h = {h} cannot be completed: {why}; last successful time {t}"
                        ),
                    );
                    Err(Status::Discard)
                }
            }
        });
        match step {
            Ok(status) => status,
            Err(status) => status,
        }
    }

    /// fmi2CancelStep: steps are synchronous, so there is never one to cancel.
    pub fn cancel_step(&mut self) -> Status {
        Self::done(self.enter(Func::CancelStep))
    }

    /// fmi2GetDirectionalDerivative, fmi2SetRealInputDerivatives and
    /// fmi2GetRealOutputDerivatives: not provided (the capability flags say so).
    pub fn unsupported(&mut self, f: Func, flag: &str) -> Status {
        Self::done(
            self.enter(f)
                .and_then(|()| Err(self.error(f, &format!("not supported by this FMU ({flag})")))),
        )
    }

    fn status_query(&mut self, f: Func, kind: Option<StatusKind>) -> Res<StatusKind> {
        self.enter(f)?;
        match kind {
            Some(k) => Ok(k),
            None => Err(self.error(f, "unknown fmi2StatusKind")),
        }
    }

    fn not_this_status(&mut self, f: Func, kind: StatusKind) -> Status {
        self.logger.log(
            Status::Discard,
            &format!(
                "{}: {kind:?} is not available: no step is pending or was discarded",
                f.name()
            ),
        );
        Status::Discard
    }

    /// fmi2GetStatus: nothing is ever pending.
    pub fn get_status(&mut self, kind: Option<StatusKind>) -> Result<Status, Status> {
        let f = Func::GetStatus;
        let k = self.status_query(f, kind)?;
        match k {
            StatusKind::DoStepStatus if self.data.state == State::StepFailed => Ok(Status::Discard),
            StatusKind::DoStepStatus => Ok(Status::Ok),
            other => Err(self.not_this_status(f, other)),
        }
    }

    /// fmi2GetRealStatus: `fmi2LastSuccessfulTime`.
    pub fn get_real_status(&mut self, kind: Option<StatusKind>) -> Result<f64, Status> {
        let f = Func::GetRealStatus;
        match self.status_query(f, kind)? {
            StatusKind::LastSuccessfulTime => Ok(self.data.last_successful_time),
            other => Err(self.not_this_status(f, other)),
        }
    }

    /// fmi2GetIntegerStatus: nothing to report.
    pub fn get_integer_status(&mut self, kind: Option<StatusKind>) -> Result<i32, Status> {
        let f = Func::GetIntegerStatus;
        let k = self.status_query(f, kind)?;
        Err(self.not_this_status(f, k))
    }

    /// fmi2GetBooleanStatus: `fmi2Terminated` is true after a discarded step.
    pub fn get_boolean_status(&mut self, kind: Option<StatusKind>) -> Result<bool, Status> {
        let f = Func::GetBooleanStatus;
        match self.status_query(f, kind)? {
            StatusKind::Terminated => Ok(self.data.terminate_requested),
            other => Err(self.not_this_status(f, other)),
        }
    }

    /// fmi2GetStringStatus: nothing to report.
    pub fn get_string_status(&mut self, kind: Option<StatusKind>) -> Result<String, Status> {
        let f = Func::GetStringStatus;
        let k = self.status_query(f, kind)?;
        Err(self.not_this_status(f, k))
    }

    /// fmi2GetFMUstate: a copy of the whole model state.
    pub fn get_fmu_state(&mut self) -> Result<ModelData, Status> {
        self.enter(Func::GetFMUstate)?;
        Ok(self.data.clone())
    }

    /// fmi2SetFMUstate: restores a copy (the FMI state included).
    pub fn set_fmu_state(&mut self, state: &ModelData) -> Status {
        let f = Func::SetFMUstate;
        Self::done(self.enter(f).and_then(|()| {
            if state.state == State::StartAndEnd {
                return Err(self.error(f, "the FMU state was taken after a fatal error"));
            }
            self.data = state.clone();
            self.outputs = self
                .data
                .sim
                .as_ref()
                .map(|s| patch_outputs(&self.data, s.outputs()));
            Ok(())
        }))
    }

    /// Checks that a state-handling call (Free, Serialize, ...) is allowed now.
    pub fn check_state_call(&mut self, f: Func) -> Status {
        Self::done(self.enter(f))
    }

    /// fmi2SerializeFMUstate's bytes for `state`.
    pub fn serialize_state(&mut self, f: Func, state: &ModelData) -> Result<Vec<u8>, Status> {
        self.enter(f)?;
        crate::snapshot::encode(state, crate::GUID).map_err(|e| self.error(f, &e))
    }

    /// fmi2DeSerializeFMUstate: a state from bytes.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<ModelData, Status> {
        let f = Func::DeSerializeFMUstate;
        self.enter(f)?;
        crate::snapshot::decode(bytes, crate::GUID).map_err(|e| self.error(f, &e))
    }
}

/// The outputs as the FMU reports them: while the moving host heads for a person, the distance
/// to the goal is the distance to the person where they are now, and `arrived` is the host's
/// latch (within the goal tolerance of the person).
fn patch_outputs(d: &ModelData, mut out: SimOutputs) -> SimOutputs {
    if let (Some(m), Some(r)) = (&d.moving, d.inputs.target) {
        if m.on {
            let p = r.position_at(d.time);
            out.distance_to_goal = (out.state.eta[0] - p[0]).hypot(out.state.eta[1] - p[1]);
            out.arrived = m.arrived;
        }
    }
    out
}

/// One communication step `h` of the moving host (see [`Moving`]): at every control-slot
/// boundary (and when it takes over) the vessels are the active obstacles where their inputs put
/// them now, the aim is the meeting point with the person (intercept) or `goal_inputs`, and the
/// plan is handed to the simulation's tracking; the slot is flown in internal steps `dt`, each
/// measured in space-time against the obstacles and checked for arrival at the person.
fn fly_moving(
    d: &mut ModelData,
    h: f64,
    inputs: &rescue_core::sim::SimInputs,
    goal_inputs: [f64; 2],
) -> Result<SimOutputs, String> {
    let (Some(sim), Some(m)) = (d.sim.as_mut(), d.moving.as_mut()) else {
        return Err("no simulation (internal)".into());
    };
    let cfg = sim.config();
    let (dt, d0) = (cfg.dt, cfg.scenario.planner.d0);
    let tolerance = cfg.scenario.planner.goal_tolerance;
    let snap = 1e-9 * dt;
    let end = sim.time() + h;
    let active: Vec<_> = d.inputs.obstacles.iter().filter(|o| o.active).collect();
    let clock: Vec<_> = active.iter().map(|o| o.vessel_on_clock()).collect();
    let target = d.inputs.target;
    m.clearance = f64::INFINITY;
    let mut out = sim.outputs();
    loop {
        let left = end - sim.time();
        if left <= snap {
            break;
        }
        let now = d.start_time + sim.time();
        let slot = sim.pending_slot();
        if !m.on || (slot.is_some() && slot != m.planned) {
            if let Some(prev) = &m.plan {
                m.pilot.tracked(sim, prev);
            }
            let vessels: Vec<_> = active.iter().map(|o| o.vessel_now(now)).collect();
            let boat = [out.state.eta[0], out.state.eta[1]];
            let (aim, drifting) = match target {
                Some(r) => (
                    Pilot::aim(sim, Aim::Intercept, boat, r.position_at(now), r.velocity),
                    r.moving(),
                ),
                None => (goal_inputs, false),
            };
            let plan = m.pilot.replan(sim, aim, &vessels);
            if !out.collided {
                m.pilot
                    .follow(sim, &plan, aim, drifting && !m.arrived)
                    .map_err(|e| e.to_string())?;
            }
            sim.set_vessels(vessels);
            m.plan = Some(plan);
            m.planned = slot;
            m.on = true;
        }
        let piece = sim.until_tick().min(left);
        let a = (now, [out.state.eta[0], out.state.eta[1]]);
        out = sim.step(piece, inputs).map_err(|e| e.to_string())?;
        let b = (now + piece, [out.state.eta[0], out.state.eta[1]]);
        if !clock.is_empty() {
            m.clearance = m.clearance.min(step_vessel_clearance(a, b, &clock, d0));
        }
        if let Some(r) = target {
            let p = r.position_at(b.0);
            if (b.1[0] - p[0]).hypot(b.1[1] - p[1]) <= tolerance && !out.collided {
                m.arrived = true;
            }
        }
    }
    if clock.is_empty() {
        m.clearance = NO_OBSTACLE_CLEARANCE;
    }
    Ok(out)
}

/// The XML start value of a variable as a number.
fn start_value(var: Var) -> Option<f64> {
    variables::of(var).start?.parse().ok()
}
