//! The model variables: one table, held against `modelDescription/modelDescription.xml`.
//!
//! The XML is the interface's source of truth; [`VARIABLES`] is its image in Rust. The test in
//! [`crate::description`] compares them attribute by attribute (name, value reference, type,
//! causality, variability, initial, start, unit) and checks `ModelStructure`, so any drift
//! fails `cargo test -p rescue-fmu`.
//!
//! Value references are unique across types, so a call with the wrong type is detected.

/// The FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real` (f64).
    Real,
    /// `fmi2Integer` (i32).
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

impl VarType {
    /// The element name in modelDescription.xml.
    pub fn xml_name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the user before initialization.
    Parameter,
    /// Set by the master at communication points.
    Input,
    /// Computed by the FMU.
    Output,
}

impl Causality {
    /// The attribute value in modelDescription.xml.
    pub fn xml_name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// FMI variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization.
    Fixed,
    /// Changes only at communication points (non-Real outputs).
    Discrete,
    /// Changes continuously in time.
    Continuous,
}

impl Variability {
    /// The attribute value in modelDescription.xml.
    pub fn xml_name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// The start value is the value.
    Exact,
    /// Computed by the FMU during initialization.
    Calculated,
}

impl Initial {
    /// The attribute value in modelDescription.xml.
    pub fn xml_name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

/// Every variable of the model, by meaning.
#[allow(missing_docs)] // each is documented by its `description` in modelDescription.xml
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Var {
    Scenario,
    Vessel,
    ControlMode,
    Mode,
    Rho0,
    Sigma0,
    D0,
    Lambda0,
    Speed,
    Levels,
    Slot,
    Gamma,
    X0,
    Y0,
    Psi0,
    Dt,
    GoalX,
    GoalY,
    CurrentX,
    CurrentY,
    DisturbanceX,
    DisturbanceY,
    DisturbanceN,
    XMeas,
    YMeas,
    PsiMeas,
    UMeas,
    VMeas,
    RMeas,
    X,
    Y,
    Psi,
    U,
    V,
    R,
    Thrust1,
    Thrust2,
    Thrust3,
    ThrustCont1,
    ThrustCont2,
    ThrustCont3,
    TdX,
    TdY,
    TdN,
    VdX,
    VdY,
    Clearance,
    DistanceToGoal,
    Arrived,
    Collided,
    SafetyInterventions,
    Replans,
    ObstacleClearance,
    TargetX,
    TargetY,
    TargetVx,
    TargetVy,
    /// Moving obstacle `k` (0-based; `obstacle_{k+1}_*` in the XML), one of its fields.
    Obstacle(u8, ObstacleField),
}

/// The number of moving obstacles the FMU takes as inputs (`obstacle_1_*` .. `obstacle_8_*`).
pub const MAX_OBSTACLES: usize = 8;

/// One field of a moving obstacle's inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObstacleField {
    /// `obstacle_k_x`, m.
    X,
    /// `obstacle_k_y`, m.
    Y,
    /// `obstacle_k_vx`, m/s.
    Vx,
    /// `obstacle_k_vy`, m/s.
    Vy,
    /// `obstacle_k_radius`, m.
    Radius,
    /// `obstacle_k_active`.
    Active,
}

/// One row of the table: what modelDescription.xml says about a variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variable {
    /// What the variable means to the FMU.
    pub var: Var,
    /// The variable's name.
    pub name: &'static str,
    /// Its value reference.
    pub vr: u32,
    /// Its type.
    pub ty: VarType,
    /// Its causality.
    pub causality: Causality,
    /// Its variability.
    pub variability: Variability,
    /// Its `initial` attribute, if the XML gives one.
    pub initial: Option<Initial>,
    /// Its start value as written in the XML.
    pub start: Option<&'static str>,
    /// Its unit.
    pub unit: Option<&'static str>,
}

const fn param(
    var: Var,
    name: &'static str,
    vr: u32,
    ty: VarType,
    start: &'static str,
    unit: Option<&'static str>,
) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Some(Initial::Exact),
        start: Some(start),
        unit,
    }
}

const fn input(
    var: Var,
    name: &'static str,
    vr: u32,
    start: &'static str,
    unit: &'static str,
) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty: VarType::Real,
        causality: Causality::Input,
        variability: Variability::Continuous,
        initial: None,
        start: Some(start),
        unit: Some(unit),
    }
}

const fn bool_input(var: Var, name: &'static str, vr: u32) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty: VarType::Boolean,
        causality: Causality::Input,
        variability: Variability::Discrete,
        initial: None,
        start: Some("false"),
        unit: None,
    }
}

const fn output(var: Var, name: &'static str, vr: u32, unit: &'static str) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty: VarType::Real,
        causality: Causality::Output,
        variability: Variability::Continuous,
        initial: Some(Initial::Calculated),
        start: None,
        unit: Some(unit),
    }
}

const fn flag(var: Var, name: &'static str, vr: u32) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty: VarType::Boolean,
        causality: Causality::Output,
        variability: Variability::Discrete,
        initial: Some(Initial::Calculated),
        start: None,
        unit: None,
    }
}

const fn counter(var: Var, name: &'static str, vr: u32) -> Variable {
    Variable {
        var,
        name,
        vr,
        ty: VarType::Integer,
        causality: Causality::Output,
        variability: Variability::Discrete,
        initial: Some(Initial::Calculated),
        start: None,
        unit: None,
    }
}

use VarType::{Integer, Real, String as Str};

/// All variables, in the order of modelDescription.xml (value references ascending).
pub const VARIABLES: &[Variable] = &[
    param(Var::Scenario, "scenario", 1, Str, "", None),
    param(Var::Vessel, "vessel", 2, Str, "", None),
    param(Var::ControlMode, "control_mode", 3, Integer, "0", None),
    param(Var::Mode, "mode", 4, Str, "surface", None),
    param(Var::Rho0, "rho0", 5, Real, "1", None),
    param(Var::Sigma0, "sigma0", 6, Real, "1", None),
    param(Var::D0, "d0", 7, Real, "0.5", Some("m")),
    param(Var::Lambda0, "lambda0", 8, Real, "0.1", None),
    param(Var::Speed, "speed", 9, Real, "1", Some("m/s")),
    param(Var::Levels, "levels", 10, Integer, "10", None),
    param(Var::Slot, "slot", 11, Real, "0.2", Some("s")),
    param(Var::Gamma, "gamma", 12, Real, "0", Some("N.s")),
    param(Var::X0, "x0", 13, Real, "0", Some("m")),
    param(Var::Y0, "y0", 14, Real, "0", Some("m")),
    param(
        Var::Psi0,
        "psi0",
        15,
        Real,
        "0.6284714707842621",
        Some("rad"),
    ),
    param(Var::Dt, "dt", 16, Real, "0.02", Some("s")),
    input(Var::GoalX, "goal_x", 50, "40", "m"),
    input(Var::GoalY, "goal_y", 51, "40", "m"),
    input(Var::CurrentX, "current_x", 52, "0", "m/s"),
    input(Var::CurrentY, "current_y", 53, "0", "m/s"),
    input(Var::DisturbanceX, "disturbance_X", 54, "0", "N"),
    input(Var::DisturbanceY, "disturbance_Y", 55, "0", "N"),
    input(Var::DisturbanceN, "disturbance_N", 56, "0", "N.m"),
    input(Var::XMeas, "x_meas", 57, "0", "m"),
    input(Var::YMeas, "y_meas", 58, "0", "m"),
    input(Var::PsiMeas, "psi_meas", 59, "0", "rad"),
    input(Var::UMeas, "u_meas", 60, "0", "m/s"),
    input(Var::VMeas, "v_meas", 61, "0", "m/s"),
    input(Var::RMeas, "r_meas", 62, "0", "rad/s"),
    output(Var::X, "x", 100, "m"),
    output(Var::Y, "y", 101, "m"),
    output(Var::Psi, "psi", 102, "rad"),
    output(Var::U, "u", 103, "m/s"),
    output(Var::V, "v", 104, "m/s"),
    output(Var::R, "r", 105, "rad/s"),
    output(Var::Thrust1, "thrust_1", 106, "N"),
    output(Var::Thrust2, "thrust_2", 107, "N"),
    output(Var::Thrust3, "thrust_3", 108, "N"),
    output(Var::ThrustCont1, "thrust_cont_1", 109, "N"),
    output(Var::ThrustCont2, "thrust_cont_2", 110, "N"),
    output(Var::ThrustCont3, "thrust_cont_3", 111, "N"),
    output(Var::TdX, "Td_X", 112, "N"),
    output(Var::TdY, "Td_Y", 113, "N"),
    output(Var::TdN, "Td_N", 114, "N.m"),
    output(Var::VdX, "vd_x", 115, "m/s"),
    output(Var::VdY, "vd_y", 116, "m/s"),
    output(Var::Clearance, "clearance", 117, "m"),
    output(Var::DistanceToGoal, "distance_to_goal", 118, "m"),
    flag(Var::Arrived, "arrived", 119),
    flag(Var::Collided, "collided", 120),
    counter(Var::SafetyInterventions, "safety_interventions", 121),
    counter(Var::Replans, "replans", 122),
    output(Var::ObstacleClearance, "obstacle_clearance", 123, "m"),
    input(Var::TargetX, "target_x", 200, "40", "m"),
    input(Var::TargetY, "target_y", 201, "40", "m"),
    input(Var::TargetVx, "target_vx", 202, "0", "m/s"),
    input(Var::TargetVy, "target_vy", 203, "0", "m/s"),
    input(
        Var::Obstacle(0, ObstacleField::X),
        "obstacle_1_x",
        210,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(0, ObstacleField::Y),
        "obstacle_1_y",
        211,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(0, ObstacleField::Vx),
        "obstacle_1_vx",
        212,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(0, ObstacleField::Vy),
        "obstacle_1_vy",
        213,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(0, ObstacleField::Radius),
        "obstacle_1_radius",
        214,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(0, ObstacleField::Active),
        "obstacle_1_active",
        215,
    ),
    input(
        Var::Obstacle(1, ObstacleField::X),
        "obstacle_2_x",
        220,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(1, ObstacleField::Y),
        "obstacle_2_y",
        221,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(1, ObstacleField::Vx),
        "obstacle_2_vx",
        222,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(1, ObstacleField::Vy),
        "obstacle_2_vy",
        223,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(1, ObstacleField::Radius),
        "obstacle_2_radius",
        224,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(1, ObstacleField::Active),
        "obstacle_2_active",
        225,
    ),
    input(
        Var::Obstacle(2, ObstacleField::X),
        "obstacle_3_x",
        230,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(2, ObstacleField::Y),
        "obstacle_3_y",
        231,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(2, ObstacleField::Vx),
        "obstacle_3_vx",
        232,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(2, ObstacleField::Vy),
        "obstacle_3_vy",
        233,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(2, ObstacleField::Radius),
        "obstacle_3_radius",
        234,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(2, ObstacleField::Active),
        "obstacle_3_active",
        235,
    ),
    input(
        Var::Obstacle(3, ObstacleField::X),
        "obstacle_4_x",
        240,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(3, ObstacleField::Y),
        "obstacle_4_y",
        241,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(3, ObstacleField::Vx),
        "obstacle_4_vx",
        242,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(3, ObstacleField::Vy),
        "obstacle_4_vy",
        243,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(3, ObstacleField::Radius),
        "obstacle_4_radius",
        244,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(3, ObstacleField::Active),
        "obstacle_4_active",
        245,
    ),
    input(
        Var::Obstacle(4, ObstacleField::X),
        "obstacle_5_x",
        250,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(4, ObstacleField::Y),
        "obstacle_5_y",
        251,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(4, ObstacleField::Vx),
        "obstacle_5_vx",
        252,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(4, ObstacleField::Vy),
        "obstacle_5_vy",
        253,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(4, ObstacleField::Radius),
        "obstacle_5_radius",
        254,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(4, ObstacleField::Active),
        "obstacle_5_active",
        255,
    ),
    input(
        Var::Obstacle(5, ObstacleField::X),
        "obstacle_6_x",
        260,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(5, ObstacleField::Y),
        "obstacle_6_y",
        261,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(5, ObstacleField::Vx),
        "obstacle_6_vx",
        262,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(5, ObstacleField::Vy),
        "obstacle_6_vy",
        263,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(5, ObstacleField::Radius),
        "obstacle_6_radius",
        264,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(5, ObstacleField::Active),
        "obstacle_6_active",
        265,
    ),
    input(
        Var::Obstacle(6, ObstacleField::X),
        "obstacle_7_x",
        270,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(6, ObstacleField::Y),
        "obstacle_7_y",
        271,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(6, ObstacleField::Vx),
        "obstacle_7_vx",
        272,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(6, ObstacleField::Vy),
        "obstacle_7_vy",
        273,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(6, ObstacleField::Radius),
        "obstacle_7_radius",
        274,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(6, ObstacleField::Active),
        "obstacle_7_active",
        275,
    ),
    input(
        Var::Obstacle(7, ObstacleField::X),
        "obstacle_8_x",
        280,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(7, ObstacleField::Y),
        "obstacle_8_y",
        281,
        "0",
        "m",
    ),
    input(
        Var::Obstacle(7, ObstacleField::Vx),
        "obstacle_8_vx",
        282,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(7, ObstacleField::Vy),
        "obstacle_8_vy",
        283,
        "0",
        "m/s",
    ),
    input(
        Var::Obstacle(7, ObstacleField::Radius),
        "obstacle_8_radius",
        284,
        "1",
        "m",
    ),
    bool_input(
        Var::Obstacle(7, ObstacleField::Active),
        "obstacle_8_active",
        285,
    ),
];

/// The number of thrusters the FMU exposes (`thrust_1..3`, `thrust_cont_1..3`).
pub const MAX_THRUSTERS: usize = 3;

/// The variable with value reference `vr`, if any.
pub fn lookup(vr: u32) -> Option<&'static Variable> {
    VARIABLES
        .binary_search_by_key(&vr, |v| v.vr)
        .ok()
        .map(|i| &VARIABLES[i])
}

/// The variable called `name`, if any.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// The table row of `var`.
///
/// # Panics
/// Never for a `Var` listed in [`VARIABLES`] (every one is; a unit test checks it).
pub fn of(var: Var) -> &'static Variable {
    VARIABLES
        .iter()
        .find(|v| v.var == var)
        .expect("every Var is in VARIABLES")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn value_references_ascend_and_names_are_unique() {
        for w in VARIABLES.windows(2) {
            assert!(
                w[0].vr < w[1].vr,
                "{} and {} out of order",
                w[0].name,
                w[1].name
            );
        }
        let names: HashSet<_> = VARIABLES.iter().map(|v| v.name).collect();
        assert_eq!(names.len(), VARIABLES.len());
        let vars: HashSet<_> = VARIABLES.iter().map(|v| v.var).collect();
        assert_eq!(vars.len(), VARIABLES.len());
    }

    #[test]
    fn lookup_finds_every_variable_and_nothing_else() {
        for v in VARIABLES {
            assert_eq!(lookup(v.vr).map(|x| x.name), Some(v.name));
            assert_eq!(by_name(v.name).map(|x| x.vr), Some(v.vr));
            assert_eq!(of(v.var).vr, v.vr);
        }
        assert!(lookup(0).is_none());
        assert!(lookup(17).is_none());
        assert!(lookup(u32::MAX).is_none());
    }
}
