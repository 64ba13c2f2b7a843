//! Scenario files (TOML): start, goal, planner settings and obstacles.
//!
//! ```toml
//! name = "Qi & Ke, Table 2"
//! start = [0.0, 0.0, 0.0]      # NED, m
//! goal = [40.0, 40.0, 0.0]
//! vessel = "../vessels/otter.toml"   # optional, resolved by the caller relative to this file
//! [planner]                    # every key optional; defaults below
//! mode = "surface"             # "surface" (z stays 0, the boat) | "3d" (the paper's figures)
//! field = "paper"              # "paper" (h = D*/D0) | "ifds" (h = F, Wang et al. 2015)
//! speed = 1.0                  # C, m/s
//! step = 0.1                   # shortest integration step, s (steps grow with clearance)
//! rho0 = 1.0                   # repulsive parameter ρ0
//! sigma0 = 1.0                 # tangential parameter σ0
//! d0 = 0.5                     # minimum permitted distance D0, m
//! lambda0 = 0.1                # saturation threshold λ0 (eq 42)
//! goal_tolerance = 0.5         # m
//! max_steps = 100000
//! spacing = 0.1                # output points at most this far apart, m (0: the raw steps)
//! [[obstacles]]
//! shape = "sphere"             # a label
//! center = [20.0, 20.0, 0.0]   # m
//! axes = [3.9, 3.9, 3.9]       # a, b, c in m
//! exponents = [1.0, 1.0, 1.0]  # d, e, f
//! ```
//!
//! Unknown keys are errors. The core never reads files: callers pass the text and its origin
//! (a file name) for messages.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_positive, Error};
use crate::obstacle::Superquadric;
use crate::traffic::{CurrentSpec, TargetSpec, Traffic, TrafficSpec};
use crate::Vec3;

/// The planning space.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// The water surface: every vector stays in the plane `z = 0`; obstacles act through their
    /// waterline cross-section. The boat's mode and the default.
    #[default]
    #[serde(rename = "surface")]
    Surface,
    /// Full 3-D, as the paper's figures.
    #[serde(rename = "3d")]
    ThreeD,
}

/// The reading of the perturbation matrix's distance `h` (method.md §2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FieldKind {
    /// `h = D*/D0` with `ρ = ρ0·exp(1/(1-h))` (eqs 41-44, corrected).
    #[default]
    #[serde(rename = "paper")]
    Paper,
    /// `h = F(ξ)` (eq 56's Γ) with exponents `1/ρ`, `ρ = ρ0·exp(1 - 1/(d_o d_g))`: published IFDS.
    #[serde(rename = "ifds")]
    Ifds,
}

impl std::str::FromStr for Mode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "surface" => Ok(Mode::Surface),
            "3d" => Ok(Mode::ThreeD),
            _ => Err(Error::Unknown {
                what: "mode".into(),
                value: s.into(),
                expected: "surface, 3d".into(),
            }),
        }
    }
}

impl std::str::FromStr for FieldKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "paper" => Ok(FieldKind::Paper),
            "ifds" => Ok(FieldKind::Ifds),
            _ => Err(Error::Unknown {
                what: "field".into(),
                value: s.into(),
                expected: "paper, ifds".into(),
            }),
        }
    }
}

/// Planner settings, the `[planner]` table. Every key is optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Planning space (default surface).
    pub mode: Mode,
    /// Field reading (default paper).
    pub field: FieldKind,
    /// Flow speed `C`, m/s (default 1).
    pub speed: f64,
    /// Shortest integration step `Δt`, s (default 0.1): the step where the streamline turns
    /// fastest; elsewhere steps grow with the clearance (see [`crate::planner`]).
    pub step: f64,
    /// Repulsive parameter `ρ0` (default 1).
    pub rho0: f64,
    /// Tangential parameter `σ0` (default 1).
    pub sigma0: f64,
    /// Minimum permitted distance `D0`, m (default 0.5).
    pub d0: f64,
    /// Saturation threshold `λ0` of eq 42 (default 0.1). `λ0 ≥ 1` with unit `v_T` means λ is
    /// never saturated.
    pub lambda0: f64,
    /// Distance at which the goal counts as reached, m (default 0.5).
    pub goal_tolerance: f64,
    /// Integration step limit (default 100000).
    pub max_steps: usize,
    /// Largest distance between consecutive output points, m (default 0.1, the path every host
    /// has seen: one point per 0.1 m); each integration step is cut into equal pieces no longer
    /// than this, so the output is the same polyline. `0` gives the integration steps as they
    /// are.
    pub spacing: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Surface,
            field: FieldKind::Paper,
            speed: 1.0,
            step: 0.1,
            rho0: 1.0,
            sigma0: 1.0,
            d0: 0.5,
            lambda0: 0.1,
            goal_tolerance: 0.5,
            max_steps: 100_000,
            spacing: 0.1,
        }
    }
}

impl PlannerConfig {
    /// Checks every number.
    pub fn validate(&self) -> Result<(), Error> {
        check_positive(|| "planner.speed".into(), self.speed)?;
        check_positive(|| "planner.step".into(), self.step)?;
        check_positive(|| "planner.rho0".into(), self.rho0)?;
        check_positive(|| "planner.sigma0".into(), self.sigma0)?;
        check_positive(|| "planner.d0".into(), self.d0)?;
        check_positive(|| "planner.lambda0".into(), self.lambda0)?;
        check_positive(|| "planner.goal_tolerance".into(), self.goal_tolerance)?;
        check_finite(|| "planner.spacing".into(), self.spacing)?;
        if self.spacing < 0.0 {
            return Err(Error::OutOfRange {
                what: "planner.spacing".into(),
                value: self.spacing,
                expected: ">= 0 m (0: the integration steps as they are)".into(),
            });
        }
        if self.max_steps == 0 {
            return Err(Error::NotPositive {
                what: "planner.max_steps".into(),
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// One `[[obstacles]]` entry: a superquadric (eq 56).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// A label ("sphere", "cylinder", "cone", ...).
    #[serde(default = "default_shape")]
    pub shape: String,
    /// Centre `(x0, y0, z0)`, m, NED.
    pub center: [f64; 3],
    /// Semi-axes `(a, b, c)`, m.
    pub axes: [f64; 3],
    /// Exponents `(d, e, f)`.
    pub exponents: [f64; 3],
}

fn default_shape() -> String {
    "obstacle".into()
}

impl ObstacleSpec {
    /// The obstacle as a [`Superquadric`].
    pub fn superquadric(&self) -> Superquadric {
        Superquadric::new(
            self.shape.clone(),
            Vec3::from(self.center),
            Vec3::from(self.axes),
            Vec3::from(self.exponents),
        )
    }
}

/// A planning scenario: the TOML file's contents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A name for reports.
    #[serde(default)]
    pub name: String,
    /// Start `(x, y, z)`, m, NED.
    pub start: [f64; 3],
    /// Goal `(x, y, z)`, m, NED. May be left out when a `[target]` is given: the goal is then
    /// the person's position at `t = 0` (and follows them).
    #[serde(default = "missing_goal")]
    pub goal: [f64; 3],
    /// Vessel file (path, resolved by the caller relative to the scenario file), optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vessel: Option<String>,
    /// Planner settings.
    #[serde(default)]
    pub planner: PlannerConfig,
    /// The obstacles, in file order (errors name their 0-based index).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// A uniform current, `[current]` (see [`crate::traffic`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentSpec>,
    /// The person in the water, `[target]`: the goal follows them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetSpec>,
    /// Moving vessels, `[[traffic]]`, numbered from 0 in file order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub traffic: Vec<TrafficSpec>,
}

/// The sentinel of a goal left out of the file (NaN, never a valid goal).
fn missing_goal() -> [f64; 3] {
    [f64::NAN; 3]
}

impl Scenario {
    /// Parses and validates a scenario; `origin` (a file name) prefixes error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, Error> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| Error::Parse {
            origin: origin.to_string(),
            message: toml_message(text, &e),
        })?;
        s.goal_from_target().map_err(|message| Error::Parse {
            origin: origin.to_string(),
            message,
        })?;
        s.validate().map_err(|e| Error::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        Ok(s)
    }

    /// Fills a goal left out of the file from the `[target]`; refuses a goal that is neither
    /// given nor implied, and one that contradicts the target.
    fn goal_from_target(&mut self) -> Result<(), String> {
        let given = !self.goal.iter().all(|g| g.is_nan());
        match (&self.target, given) {
            (None, false) => {
                Err("missing `goal` (or a [target] whose position is the goal)".into())
            }
            (None, true) => Ok(()),
            (Some(t), false) => {
                self.goal = [t.position[0], t.position[1], 0.0];
                Ok(())
            }
            (Some(t), true) => {
                if (self.goal[0] - t.position[0]).abs() > 1e-9
                    || (self.goal[1] - t.position[1]).abs() > 1e-9
                {
                    Err(format!(
                        "goal {:?} differs from [target] position {:?}: the goal follows the \
                         target, give one of them",
                        self.goal, t.position
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The traffic, validated and ready to move (see [`crate::traffic::Traffic`]).
    pub fn traffic(&self) -> Result<Vec<Traffic>, Error> {
        self.traffic
            .iter()
            .enumerate()
            .map(|(k, t)| t.build(k))
            .collect()
    }

    /// The current's velocity, m/s `[north, east]` (zero without a `[current]`).
    pub fn current_velocity(&self) -> [f64; 2] {
        self.current.as_ref().map_or([0.0, 0.0], |c| c.velocity)
    }

    /// The scenario as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The obstacles as superquadrics.
    pub fn superquadrics(&self) -> Vec<Superquadric> {
        self.obstacles
            .iter()
            .map(ObstacleSpec::superquadric)
            .collect()
    }

    /// Start as a vector (in surface mode with `z = 0`).
    pub fn start_vec(&self) -> Vec3 {
        self.project(Vec3::from(self.start))
    }

    /// Goal as a vector (in surface mode with `z = 0`).
    pub fn goal_vec(&self) -> Vec3 {
        self.project(Vec3::from(self.goal))
    }

    fn project(&self, mut p: Vec3) -> Vec3 {
        if self.planner.mode == Mode::Surface {
            p.z = 0.0;
        }
        p
    }

    /// Checks every number, the obstacles, and that start and goal are free and distinct.
    ///
    /// A start exactly on an obstacle's surface (`F = 1`, as the paper's (0, 10, 0) on obstacle
    /// 8) is accepted: the planner's field pushes it out. Strictly inside (`F < 1 - 1e-9`) is an
    /// error naming the obstacle.
    pub fn validate(&self) -> Result<(), Error> {
        for i in 0..3 {
            check_finite(|| format!("start[{i}]"), self.start[i])?;
            check_finite(|| format!("goal[{i}]"), self.goal[i])?;
        }
        self.planner.validate()?;
        self.validate_moving()?;
        for (k, o) in self.obstacles.iter().enumerate() {
            for i in 0..3 {
                check_finite(
                    || format!("obstacle {k} ({}) center[{i}]", o.shape),
                    o.center[i],
                )?;
                check_positive(
                    || format!("obstacle {k} ({}) axes[{i}]", o.shape),
                    o.axes[i],
                )?;
                check_positive(
                    || format!("obstacle {k} ({}) exponents[{i}]", o.shape),
                    o.exponents[i],
                )?;
            }
        }
        let (start, goal) = (self.start_vec(), self.goal_vec());
        if (start - goal).norm() <= 1e-9 {
            return Err(Error::GoalIsStart(self.goal));
        }
        for (which, p) in [("start", start), ("goal", goal)] {
            for (k, o) in self.obstacles.iter().enumerate() {
                let f = o.superquadric().value(&p);
                if f < 1.0 - 1e-9 {
                    return Err(Error::InsideObstacle {
                        which: which.into(),
                        point: [p.x, p.y, p.z],
                        index: k,
                        label: o.shape.clone(),
                        f,
                    });
                }
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Checks `[current]`, `[target]` and every `[[traffic]]` entry.
    fn validate_moving(&self) -> Result<(), Error> {
        if let Some(c) = &self.current {
            for i in 0..2 {
                check_finite(|| format!("current.velocity[{i}]"), c.velocity[i])?;
            }
        }
        if let Some(t) = &self.target {
            for i in 0..2 {
                check_finite(|| format!("target.position[{i}]"), t.position[i])?;
                check_finite(|| format!("target.leeway[{i}]"), t.leeway[i])?;
            }
        }
        self.traffic().map(|_| ())
    }
}

/// The TOML error with its line and column.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().to_string();
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before
                .rfind('\n')
                .map_or(before.len(), |i| before.len() - i - 1)
                + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "start = [0.0, 0.0, 0.0]\ngoal = [40.0, 40.0, 0.0]\n";

    #[test]
    fn defaults_apply() {
        let s = Scenario::from_toml_str(MIN, "min.toml").unwrap();
        assert_eq!(s.planner, PlannerConfig::default());
        assert!(s.obstacles.is_empty());
    }

    #[test]
    fn unknown_keys_are_rejected_with_line() {
        let e = Scenario::from_toml_str(&format!("{MIN}[planner]\nsped = 2.0\n"), "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.toml") && e.contains("line 4") && e.contains("sped"),
            "{e}"
        );
    }

    #[test]
    fn bad_numbers_name_the_obstacle() {
        let t = format!(
            "{MIN}[[obstacles]]\ncenter=[1.0,1.0,0.0]\naxes=[1.0,1.0,1.0]\nexponents=[1.0,1.0,1.0]\n\
             [[obstacles]]\nshape=\"cone\"\ncenter=[9.0,9.0,0.0]\naxes=[1.0,-1.0,1.0]\nexponents=[1.0,1.0,1.0]\n"
        );
        let e = Scenario::from_toml_str(&t, "b.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("obstacle 1 (cone) axes[1]") && e.contains("-1"),
            "{e}"
        );
        let t = format!(
            "{MIN}[[obstacles]]\ncenter=[1.0,1.0,0.0]\naxes=[1.0,1.0,1.0]\nexponents=[0.0,1.0,1.0]\n"
        );
        let e = Scenario::from_toml_str(&t, "b.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("exponents[0]"), "{e}");
        let t = "start = [nan, 0.0, 0.0]\ngoal = [1.0, 1.0, 0.0]\n";
        let e = Scenario::from_toml_str(t, "n.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("start[0]") && e.contains("NaN"), "{e}");
    }

    #[test]
    fn start_inside_and_goal_equal_start() {
        let t = format!(
            "{MIN}[[obstacles]]\ncenter=[40.0,40.0,0.0]\naxes=[2.0,2.0,2.0]\nexponents=[1.0,1.0,1.0]\n"
        );
        let e = Scenario::from_toml_str(&t, "g.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("goal") && e.contains("obstacle 0"), "{e}");
        let t = "start = [1.0, 1.0, 0.0]\ngoal = [1.0, 1.0, 0.0]\n";
        assert!(Scenario::from_toml_str(t, "s.toml")
            .unwrap_err()
            .to_string()
            .contains("equals start"));
    }

    #[test]
    fn modes_parse() {
        let t = format!("{MIN}[planner]\nmode = \"3d\"\nfield = \"ifds\"\n");
        let s = Scenario::from_toml_str(&t, "m.toml").unwrap();
        assert_eq!(s.planner.mode, Mode::ThreeD);
        assert_eq!(s.planner.field, FieldKind::Ifds);
        assert!(
            Scenario::from_toml_str(&format!("{MIN}[planner]\nmode = \"air\"\n"), "m").is_err()
        );
    }

    const MOVING: &str = r#"
start = [0.0, 0.0, 0.0]
[current]
velocity = [0.0, 0.3]
[target]
position = [40.0, 10.0]
leeway = [0.05, 0.0]
[[traffic]]
shape = "ferry"
center = [20.0, 60.0, 0.0]
axes = [6.0, 6.0, 3.0]
exponents = [1.0, 1.0, 1.0]
velocity = [0.0, -1.5]
[[traffic]]
center = [30.0, 0.0, 0.0]
axes = [3.0, 3.0, 2.0]
exponents = [1.0, 1.0, 1.0]
waypoints = [[30.0, 20.0]]
speed = 1.0
"#;

    #[test]
    fn moving_harbour_keys_parse_and_the_goal_follows_the_target() {
        let s = Scenario::from_toml_str(MOVING, "moving.toml").unwrap();
        assert_eq!(s.goal, [40.0, 10.0, 0.0], "goal from the target");
        assert_eq!(s.current_velocity(), [0.0, 0.3]);
        let traffic = s.traffic().unwrap();
        assert_eq!(traffic.len(), 2);
        assert_eq!(traffic[0].position_at(2.0), [20.0, 57.0]);
        assert_eq!(traffic[1].position_at(5.0), [30.0, 5.0]);
        // The round trip keeps everything.
        let back = Scenario::from_toml_str(&s.to_toml_string(), "back.toml").unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn moving_harbour_errors_name_the_file_and_entry() {
        let e = Scenario::from_toml_str("start = [0.0, 0.0, 0.0]\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml") && e.contains("missing `goal`"), "{e}");
        let both = MOVING.replace("[current]", "goal = [1.0, 2.0, 0.0]\n[current]");
        let e = Scenario::from_toml_str(&both, "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("differs from [target]"), "{e}");
        let bad = MOVING.replace("speed = 1.0", "speed = 0.0");
        let e = Scenario::from_toml_str(&bad, "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml") && e.contains("traffic 1 speed"), "{e}");
        let both_motions = MOVING.replace("speed = 1.0", "speed = 1.0\nvelocity = [1.0, 0.0]");
        let e = Scenario::from_toml_str(&both_motions, "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("traffic 1 motion"), "{e}");
        let unknown = MOVING.replace("leeway", "leeeway");
        let e = Scenario::from_toml_str(&unknown, "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 7"), "{e}");
    }
}
