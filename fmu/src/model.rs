//! From the FMU's parameters and files to a [`rescue_core::sim::Simulation`].
//!
//! The FMU reads files (scenario and vessel TOML); the core only parses text. A parameter left
//! unset takes its value from the loaded scenario, vessel and [`SimConfig::new`]'s defaults, so
//! reading a parameter always answers the value the simulation uses.

use crate::variables::{Var, MAX_OBSTACLES};
use rescue_core::error::Error;
use rescue_core::flow::{FlowField, FlowMemo};
use rescue_core::moving::{round_vessel, Vessel};
use rescue_core::scenario::{Mode, Scenario};
use rescue_core::sim::{ControlMode, SimConfig, SimInputs, SimOutputs};
use rescue_core::vessel::{VesselParams, VesselState};
use rescue_core::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The default scenario, relative to the FMU's `resources/` directory.
pub const DEFAULT_SCENARIO: &str = "scenarios/paper-table2.toml";
/// The default vessel, relative to the FMU's `resources/` directory.
pub const DEFAULT_VESSEL: &str = "vessels/otter.toml";

/// Where the FMU finds its `resources/` directory, or why it cannot.
#[derive(Clone, Debug, Default)]
pub struct Resources {
    /// The decoded `fmuResourceLocation`.
    pub dir: Option<PathBuf>,
    /// Why there is no directory (NULL or undecodable location).
    pub problem: Option<String>,
}

/// A `scenario` or `vessel` parameter is TOML text rather than a path if it holds a newline
/// or an `=`.
pub fn is_inline(source: &str) -> bool {
    source.contains('\n') || source.contains('=')
}

/// The scenario and vessel as loaded, before parameter overrides.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Base {
    /// `SimConfig::new(scenario, vessel)`.
    pub config: SimConfig,
    /// Where the scenario came from (a path or "scenario parameter").
    pub scenario_origin: String,
    /// Where the vessel came from.
    pub vessel_origin: String,
}

fn read(path: &Path, what: &str) -> Result<String, String> {
    std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read the {what} file {}: {e}", path.display()))
}

/// The first of `candidates` that exists, or an error listing them all.
fn find(candidates: &[PathBuf], what: &str, given: &str) -> Result<PathBuf, String> {
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            let tried: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
            format!(
                "{what} file {given:?} not found (tried {})",
                tried.join(", ")
            )
        })
}

fn relative_candidates(given: &str, bases: &[Option<&Path>]) -> Vec<PathBuf> {
    let p = Path::new(given);
    if p.is_absolute() {
        return vec![p.to_path_buf()];
    }
    let mut out = vec![p.to_path_buf()];
    for b in bases.iter().flatten() {
        out.push(b.join(p));
    }
    out
}

/// Loads the scenario and vessel named by the parameters (text, a path, or empty for the
/// defaults in `resources/`).
pub fn load_base(scenario: &str, vessel: &str, res: &Resources) -> Result<Base, String> {
    let res_dir = res.dir.as_deref();
    let (text, origin, scenario_dir) = if scenario.trim().is_empty() {
        let dir = res_dir.ok_or_else(|| {
            format!(
                "parameter scenario is empty and the default resources/{DEFAULT_SCENARIO} cannot be found: {}",
                res.problem.as_deref().unwrap_or("no resource location")
            )
        })?;
        let path = dir.join(DEFAULT_SCENARIO);
        (
            read(&path, "scenario")?,
            path.display().to_string(),
            path.parent().map(Path::to_path_buf),
        )
    } else if is_inline(scenario) {
        (scenario.to_string(), "scenario parameter".to_string(), None)
    } else {
        let path = find(
            &relative_candidates(scenario, &[res_dir]),
            "scenario",
            scenario,
        )?;
        (
            read(&path, "scenario")?,
            path.display().to_string(),
            path.parent().map(Path::to_path_buf),
        )
    };
    let scenario_value =
        Scenario::from_toml_str(&text, &origin).map_err(|e| format!("scenario: {e}"))?;

    let (vessel_value, vessel_origin) = if !vessel.trim().is_empty() {
        if is_inline(vessel) {
            let v = VesselParams::from_toml_str(vessel, "vessel parameter")
                .map_err(|e| format!("vessel: {e}"))?;
            (v, "vessel parameter".to_string())
        } else {
            let path = find(&relative_candidates(vessel, &[res_dir]), "vessel", vessel)?;
            let o = path.display().to_string();
            let v = VesselParams::from_toml_str(&read(&path, "vessel")?, &o)
                .map_err(|e| format!("vessel: {e}"))?;
            (v, o)
        }
    } else if let Some(named) = scenario_value.vessel.as_deref() {
        // A scenario's `vessel = "vessels/otter.toml"` is relative to the scenario file, or to
        // the folder above it (the repository layout), or to resources/.
        let up = scenario_dir.as_deref().and_then(Path::parent);
        let bases = [scenario_dir.as_deref(), up, res_dir];
        let mut candidates = relative_candidates(named, &bases);
        if !Path::new(named).is_absolute() {
            candidates.remove(0); // never the process's working directory for a file's reference
        }
        let path = find(&candidates, "vessel", named).map_err(|e| format!("{origin}: {e}"))?;
        let o = path.display().to_string();
        let v = VesselParams::from_toml_str(&read(&path, "vessel")?, &o)
            .map_err(|e| format!("vessel: {e}"))?;
        (v, o)
    } else if let Some(path) = res_dir
        .map(|d| d.join(DEFAULT_VESSEL))
        .filter(|p| p.is_file())
    {
        let o = path.display().to_string();
        let v = VesselParams::from_toml_str(&read(&path, "vessel")?, &o)
            .map_err(|e| format!("vessel: {e}"))?;
        (v, o)
    } else {
        (VesselParams::otter(), "built-in Otter USV".to_string())
    };
    let config = SimConfig::new(scenario_value, vessel_value).map_err(|e| e.to_string())?;
    Ok(Base {
        config,
        scenario_origin: origin,
        vessel_origin,
    })
}

/// Parameter values that were set, overriding the loaded scenario, vessel and defaults.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Overrides {
    /// `mode`.
    pub mode: Option<Mode>,
    /// Real parameters by variable.
    pub reals: Vec<(VarKey, f64)>,
    /// `levels`.
    pub levels: Option<i32>,
    /// `control_mode` (0 boat, 1 controller only).
    pub control_mode: i32,
}

/// A Real parameter, for [`Overrides`] (serializable mirror of the parameter `Var`s).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum VarKey {
    Rho0,
    Sigma0,
    D0,
    Lambda0,
    Speed,
    Slot,
    Gamma,
    X0,
    Y0,
    Psi0,
    Dt,
}

impl VarKey {
    /// The key of a Real parameter, `None` for any other variable.
    pub fn of(var: Var) -> Option<Self> {
        Some(match var {
            Var::Rho0 => VarKey::Rho0,
            Var::Sigma0 => VarKey::Sigma0,
            Var::D0 => VarKey::D0,
            Var::Lambda0 => VarKey::Lambda0,
            Var::Speed => VarKey::Speed,
            Var::Slot => VarKey::Slot,
            Var::Gamma => VarKey::Gamma,
            Var::X0 => VarKey::X0,
            Var::Y0 => VarKey::Y0,
            Var::Psi0 => VarKey::Psi0,
            Var::Dt => VarKey::Dt,
            _ => return None,
        })
    }
}

impl Overrides {
    /// The overriding value of `key`, if set.
    pub fn real(&self, key: VarKey) -> Option<f64> {
        self.reals.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
    }

    /// Sets `key` to `value`.
    pub fn set_real(&mut self, key: VarKey, value: f64) {
        match self.reals.iter_mut().find(|(k, _)| *k == key) {
            Some(slot) => slot.1 = value,
            None => self.reals.push((key, value)),
        }
    }
}

/// The value of Real parameter `key` in `config` (before overrides); NaN for an initial
/// heading that the simulation will take along the flow.
pub fn base_real(config: &SimConfig, key: VarKey) -> f64 {
    let p = &config.scenario.planner;
    match key {
        VarKey::Rho0 => p.rho0,
        VarKey::Sigma0 => p.sigma0,
        VarKey::D0 => p.d0,
        VarKey::Lambda0 => p.lambda0,
        VarKey::Speed => p.speed,
        VarKey::Slot => config.fitting.slot,
        VarKey::Gamma => config.fitting.gamma.unwrap_or(0.0),
        VarKey::X0 => config.scenario.start[0],
        VarKey::Y0 => config.scenario.start[1],
        VarKey::Psi0 => config.initial_heading.unwrap_or(f64::NAN),
        VarKey::Dt => config.dt,
    }
}

fn set_base_real(config: &mut SimConfig, key: VarKey, value: f64) {
    let p = &mut config.scenario.planner;
    match key {
        VarKey::Rho0 => p.rho0 = value,
        VarKey::Sigma0 => p.sigma0 = value,
        VarKey::D0 => p.d0 = value,
        VarKey::Lambda0 => p.lambda0 = value,
        VarKey::Speed => p.speed = value,
        VarKey::Slot => config.fitting.slot = value,
        VarKey::Gamma => config.fitting.gamma = (value > 0.0).then_some(value),
        VarKey::X0 => config.scenario.start[0] = value,
        VarKey::Y0 => config.scenario.start[1] = value,
        VarKey::Psi0 => config.initial_heading = Some(value),
        VarKey::Dt => config.dt = value,
    }
}

/// `levels` in `config`.
pub fn base_levels(config: &SimConfig) -> i32 {
    i32::try_from(config.fitting.levels).unwrap_or(i32::MAX)
}

/// The planner space of `config`.
pub fn base_mode(config: &SimConfig) -> Mode {
    config.scenario.planner.mode
}

/// The parameter text of a planner space.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Surface => "surface",
        Mode::ThreeD => "3d",
    }
}

/// Parses the `mode` parameter; empty means "the scenario's" (`None`).
pub fn parse_mode(text: &str) -> Result<Option<Mode>, String> {
    match text.trim().to_ascii_lowercase().as_str() {
        "" => Ok(None),
        "surface" => Ok(Some(Mode::Surface)),
        "3d" => Ok(Some(Mode::ThreeD)),
        _ => Err(format!("mode = {text:?}: expected \"surface\" or \"3d\"")),
    }
}

/// The scenario's goal in the water plane.
pub fn base_goal(config: &SimConfig) -> [f64; 2] {
    [config.scenario.goal[0], config.scenario.goal[1]]
}

/// Why the requested goal cannot be the simulation's goal when it is built; the boat then holds
/// station at its start (see [`build_config`]).
#[derive(Clone, Debug, PartialEq)]
pub enum GoalIssue {
    /// The goal is the start: the boat holds station there and has arrived.
    AtStart,
    /// The goal lies inside an obstacle (the message names it): the boat holds, not arrived.
    Unreachable(String),
}

/// The heading the simulation takes at the start of `config` when the goal is `target`: along
/// the flow there, as [`rescue_core::sim::Simulation::new`] does; `None` where the flow
/// vanishes (the target is the start).
fn heading_towards(config: &SimConfig, target: [f64; 2]) -> Option<f64> {
    let mut planner = config.scenario.planner.clone();
    planner.mode = Mode::Surface;
    let flow = FlowField::new(
        config.scenario.superquadrics(),
        Vec3::new(target[0], target[1], 0.0),
        &planner,
    )
    .ok()?;
    let s = config.scenario.start;
    let v = flow.velocity(&Vec3::new(s[0], s[1], 0.0), &mut FlowMemo::default());
    (v.x.hypot(v.y) > 1e-12).then(|| v.y.atan2(v.x))
}

/// The configuration of the simulation: the loaded base with every override applied, heading
/// for `goal` (`None`: the scenario's).
///
/// Any goal is accepted. A goal the scenario could not start with (at the start, or inside an
/// obstacle) comes back as a [`GoalIssue`]: the configuration then carries a stand-in goal
/// that passes the scenario's checks (the scenario file's own goal, else a point near the
/// start), the initial heading is the one the requested goal gives (else the scenario's goal;
/// north if neither has a flow at the start), and the caller holds the boat at the start
/// until the goal can be taken. Everything else that is wrong (a start inside an obstacle,
/// bad parameters) is an error.
pub fn build_config(
    base: &Base,
    o: &Overrides,
    goal: Option<[f64; 2]>,
) -> Result<(SimConfig, Option<GoalIssue>), String> {
    let mut config = base.config.clone();
    config.control = match o.control_mode {
        0 => ControlMode::Boat,
        1 => ControlMode::ControllerOnly,
        other => {
            return Err(format!(
                "control_mode = {other}: expected 0 (boat) or 1 (controller only)"
            ))
        }
    };
    if let Some(mode) = o.mode {
        config.scenario.planner.mode = mode;
    }
    for (key, value) in &o.reals {
        set_base_real(&mut config, *key, *value);
    }
    if let Some(levels) = o.levels {
        config.fitting.levels = u32::try_from(levels)
            .ok()
            .filter(|l| *l >= 1)
            .ok_or_else(|| format!("levels = {levels}: must be at least 1"))?;
    }
    let scenario_goal = base_goal(&base.config);
    let requested = goal.unwrap_or(scenario_goal);
    config.scenario.goal[..2].copy_from_slice(&requested);
    let bad = |e: &dyn std::fmt::Display| format!("scenario ({}): {e}", base.scenario_origin);
    let issue = match config.scenario.validate() {
        Ok(()) => return Ok((config, None)),
        Err(Error::GoalIsStart(_)) => GoalIssue::AtStart,
        Err(Error::InsideObstacle {
            which,
            index,
            label,
            f,
            ..
        }) if which == "goal" => GoalIssue::Unreachable(inside(requested, index, &label, f)),
        Err(e) => return Err(bad(&e)),
    };
    if config.initial_heading.is_none() {
        config.initial_heading = Some(
            heading_towards(&config, requested)
                .or_else(|| heading_towards(&config, scenario_goal))
                .unwrap_or(0.0),
        );
    }
    let s = config.scenario.start;
    let ring = (0..16).map(|k| {
        let (r, a) = (
            if k < 8 { 1.0 } else { 5.0 },
            f64::from(k) * std::f64::consts::FRAC_PI_4,
        );
        [s[0] + r * a.cos(), s[1] + r * a.sin()]
    });
    let mut last = None;
    for stand_in in std::iter::once(scenario_goal).chain(ring) {
        config.scenario.goal[..2].copy_from_slice(&stand_in);
        match config.scenario.validate() {
            Ok(()) => return Ok((config, Some(issue))),
            Err(e) => last = Some(e),
        }
    }
    Err(bad(&format!(
        "no stand-in goal near the start passes the scenario's checks ({})",
        last.map_or_else(String::new, |e| e.to_string())
    )))
}

/// The current inputs of the FMU.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// `goal_x`, `goal_y` as last set (m); `None` = the scenario's goal.
    pub goal: Option<[f64; 2]>,
    /// `current_x`, `current_y`, m/s.
    pub current: [f64; 2],
    /// `disturbance_X`, `_Y` (N), `_N` (N·m).
    pub disturbance: [f64; 3],
    /// `x_meas, y_meas, psi_meas, u_meas, v_meas, r_meas`.
    pub measured: [f64; 6],
    /// `target_x, _y, _vx, _vy` once any was set (`None`: the goal inputs are the goal).
    #[serde(default)]
    pub target: Option<Report>,
    /// `obstacle_k_*`, k = 1..[`MAX_OBSTACLES`].
    #[serde(default)]
    pub obstacles: [ObstacleInput; MAX_OBSTACLES],
}

/// A moving thing as the master last reported it: where it was at `time` and its velocity over
/// ground; between reports the FMU moves it at that velocity (dead reckoning, as for AIS).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Position `[north, east]` at `time`, m.
    pub position: [f64; 2],
    /// Velocity over ground `[north, east]`, m/s.
    pub velocity: [f64; 2],
    /// The FMU time of the report, s.
    pub time: f64,
}

impl Report {
    /// Where it is at FMU time `t`, m.
    pub fn position_at(&self, t: f64) -> [f64; 2] {
        let dt = t - self.time;
        [
            self.position[0] + self.velocity[0] * dt,
            self.position[1] + self.velocity[1] * dt,
        ]
    }

    /// The same motion reported afresh at `t` (so that changing one component keeps the rest).
    pub fn rebased(&self, t: f64) -> Self {
        Self {
            position: self.position_at(t),
            velocity: self.velocity,
            time: t,
        }
    }

    /// Whether it moves (faster than 1 mm/s).
    pub fn moving(&self) -> bool {
        self.velocity[0].hypot(self.velocity[1]) > 1e-3
    }
}

/// One moving obstacle's inputs (`obstacle_k_*`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObstacleInput {
    /// Position and velocity as last set.
    pub report: Report,
    /// Radius of the round hull, m.
    pub radius: f64,
    /// `obstacle_k_active`.
    pub active: bool,
}

impl Default for ObstacleInput {
    fn default() -> Self {
        Self {
            report: Report::default(),
            radius: 1.0,
            active: false,
        }
    }
}

impl ObstacleInput {
    /// The obstacle as a vessel seen at FMU time `t`: there, moving at its velocity, times from
    /// `t` on (what the re-planner and the safety layer take).
    pub fn vessel_now(&self, t: f64) -> Vessel {
        round_vessel(
            self.report.position_at(t),
            self.report.velocity,
            self.radius,
        )
    }

    /// The obstacle as a vessel on the FMU's clock (its position at FMU time `t` is
    /// `position_at(t)`), for space-time clearance between two FMU times.
    pub fn vessel_on_clock(&self) -> Vessel {
        round_vessel(
            self.report.position_at(0.0),
            self.report.velocity,
            self.radius,
        )
    }
}

impl Inputs {
    /// The inputs of one step of the simulation, handing it `goal` (`None`: keep its goal).
    pub fn sim_inputs(&self, control: ControlMode, goal: Option<[f64; 2]>) -> SimInputs {
        let m = self.measured;
        SimInputs {
            goal,
            current: self.current,
            disturbance: self.disturbance,
            measured: match control {
                ControlMode::Boat => None,
                ControlMode::ControllerOnly => Some(VesselState {
                    eta: [m[0], m[1], m[2]],
                    nu: [m[3], m[4], m[5]],
                }),
            },
        }
    }
}

fn inside(goal: [f64; 2], index: usize, label: &str, f: f64) -> String {
    format!(
        "goal ({:.3}, {:.3}) m lies inside obstacle {index} ({label}): F = {f:.6} < 1",
        goal[0], goal[1]
    )
}

/// Why `goal` cannot be a goal in `flow`'s scene (inside an obstacle, as
/// [`Scenario::validate`] has it), if it cannot.
pub fn goal_problem(flow: &FlowField, goal: [f64; 2]) -> Option<String> {
    let p = Vec3::new(goal[0], goal[1], 0.0);
    flow.obstacles().iter().enumerate().find_map(|(k, o)| {
        let f = o.value(&p);
        (f < 1.0 - 1e-9).then(|| inside(goal, k, &o.label, f))
    })
}

/// Whether every number in `out` is finite.
pub fn outputs_finite(out: &SimOutputs) -> bool {
    let s = &out.state;
    s.eta
        .iter()
        .chain(&s.nu)
        .chain(&out.thrust)
        .chain(&out.thrust_cont)
        .chain(&out.td)
        .chain(&out.vd)
        .all(|x| x.is_finite())
}

/// The value of a Real output.
pub fn output_real(out: &SimOutputs, var: Var) -> Option<f64> {
    let s = &out.state;
    let thrust = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(0.0);
    Some(match var {
        Var::X => s.eta[0],
        Var::Y => s.eta[1],
        Var::Psi => s.eta[2],
        Var::U => s.nu[0],
        Var::V => s.nu[1],
        Var::R => s.nu[2],
        Var::Thrust1 => thrust(&out.thrust, 0),
        Var::Thrust2 => thrust(&out.thrust, 1),
        Var::Thrust3 => thrust(&out.thrust, 2),
        Var::ThrustCont1 => thrust(&out.thrust_cont, 0),
        Var::ThrustCont2 => thrust(&out.thrust_cont, 1),
        Var::ThrustCont3 => thrust(&out.thrust_cont, 2),
        Var::TdX => out.td[0],
        Var::TdY => out.td[1],
        Var::TdN => out.td[2],
        Var::VdX => out.vd[0],
        Var::VdY => out.vd[1],
        Var::Clearance => out.clearance,
        Var::DistanceToGoal => out.distance_to_goal,
        _ => return None,
    })
}

/// The value of an Integer output (counts saturate at `i32::MAX`).
pub fn output_integer(out: &SimOutputs, var: Var) -> Option<i32> {
    let n = match var {
        Var::SafetyInterventions => out.safety_interventions,
        Var::Replans => out.replans,
        _ => return None,
    };
    Some(i32::try_from(n).unwrap_or(i32::MAX))
}

/// The value of a Boolean output.
pub fn output_bool(out: &SimOutputs, var: Var) -> Option<bool> {
    match var {
        Var::Arrived => Some(out.arrived),
        Var::Collided => Some(out.collided),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = "name = \"t\"\nstart = [0.0, 0.0, 0.0]\ngoal = [20.0, 5.0, 0.0]\n\
        vessel = \"../boats/mine.toml\"\n[planner]\nrho0 = 2.5\n\
        [[obstacles]]\nshape = \"sphere\"\ncenter = [10.0, 2.0, 0.0]\naxes = [2.0, 2.0, 2.0]\nexponents = [1.0, 1.0, 1.0]\n";

    fn layout(dir: &Path, vessel: Option<&str>) -> PathBuf {
        std::fs::create_dir_all(dir.join("scenes")).unwrap();
        std::fs::create_dir_all(dir.join("boats")).unwrap();
        let s = dir.join("scenes/s.toml");
        std::fs::write(&s, SCENE).unwrap();
        if let Some(v) = vessel {
            std::fs::write(dir.join("boats/mine.toml"), v).unwrap();
        }
        s
    }

    #[test]
    fn a_scenarios_vessel_is_found_beside_it_and_parameters_default_to_it() {
        let dir = tempfile::tempdir().unwrap();
        let s = layout(dir.path(), Some(rescue_core::vessel::OTTER_TOML));
        let base = load_base(s.to_str().unwrap(), "", &Resources::default()).unwrap();
        assert!(
            base.vessel_origin.ends_with("mine.toml"),
            "{}",
            base.vessel_origin
        );
        assert_eq!(base_real(&base.config, VarKey::Rho0), 2.5);
        assert_eq!(base_goal(&base.config), [20.0, 5.0]);
        let mut o = Overrides::default();
        o.set_real(VarKey::Rho0, 3.0);
        o.set_real(VarKey::Y0, -1.0);
        let (c, issue) = build_config(&base, &o, Some([20.0, 6.0])).unwrap();
        assert_eq!(issue, None);
        assert_eq!(c.scenario.planner.rho0, 3.0);
        assert_eq!(c.scenario.start[1], -1.0);
        assert_eq!(c.scenario.goal[..2], [20.0, 6.0]);
        o.set_real(VarKey::X0, 10.0);
        o.set_real(VarKey::Y0, 2.0);
        let err = build_config(&base, &o, None).unwrap_err();
        assert!(err.contains("inside obstacle 0"), "{err}");
    }

    #[test]
    fn a_missing_or_broken_vessel_names_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let s = layout(dir.path(), None);
        let err = load_base(s.to_str().unwrap(), "", &Resources::default()).unwrap_err();
        assert!(
            err.contains("s.toml")
                && err.contains("../boats/mine.toml")
                && err.contains("not found"),
            "{err}"
        );
        let s = layout(dir.path(), Some("name = \"x\"\nm11 = \"heavy\"\n"));
        let err = load_base(s.to_str().unwrap(), "", &Resources::default()).unwrap_err();
        assert!(err.contains("mine.toml"), "{err}");
    }

    #[test]
    fn inline_text_is_told_from_a_path() {
        assert!(is_inline("name = \"x\""));
        assert!(is_inline("a\nb"));
        assert!(!is_inline("/home/me/scenes/s.toml"));
        assert!(!is_inline("scenarios/paper-table2.toml"));
        let base = load_base(
            SCENE
                .replace("vessel = \"../boats/mine.toml\"\n", "")
                .as_str(),
            "",
            &Resources::default(),
        )
        .unwrap();
        assert_eq!(base.scenario_origin, "scenario parameter");
        assert_eq!(base.vessel_origin, "built-in Otter USV");
        assert_eq!(parse_mode(" 3D "), Ok(Some(Mode::ThreeD)));
        assert_eq!(parse_mode(""), Ok(None));
        assert!(parse_mode("air").is_err());
    }
}
