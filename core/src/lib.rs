//! # rescue-core
//!
//! Pure numerics for a water-rescue boat, after Qi & Ke, "Fast Path Planning for On-Water
//! Automatic Rescue Intelligent Robot Based on Constant Thrust Artificial Fluid Method".
//! No I/O, no async, no FFI: the FMU (`rescue-fmu`) and the bridge (`rescue-bridge`) both wrap it.
//!
//! **Frame.** One local frame everywhere: NED. `x` points north, `y` east, `z` down, heading `ψ`
//! is measured from north towards east. Positions are metres, velocities m/s, times s.
//! The water surface is `z = 0`.
//!
//! # Layout
//! - [`error`]: the crate's error type.
//! - [`obstacle`]: superquadric obstacles (eq 56), `F`, `∇F`, the parametric surface (eq 1).
//! - [`distance`]: the shortest distance `D*` and its foot point (eqs 2-9), damped Gauss-Newton.
//! - [`flow`]: the artificial-fluid flow field (eqs 41-53): "which velocity here?".
//! - [`planner`]: streamline integration, goal stop, stall and loop detection, trap escape.
//! - [`metrics`]: path length, smoothness, clearance.
//! - [`scenario`]: the TOML scenario format.
//! - [`vessel`]: the 3-DOF vessel model (eqs 10-12) and RK4 integration.
//! - [`thrusters`]: thruster layouts and the configuration matrix `B` (eq 13).
//! - [`allocation`]: box-constrained QP thrust allocation (eq 14) with clarabel.
//! - [`guidance`]: from the flow (or LOS) to the desired force and moment `T_d`.
//! - [`fitting`]: constant-thrust fitting (eqs 15-40, 54, 57) and the online quantiser.
//! - [`safety`]: what the vessel can do, the speed schedule, the stopping-distance safety layer.
//! - [`sim`]: a closed-loop run as a plain value that can be stepped, copied and serialized.
//! - [`harbour`]: seeded cluttered harbour scenes, the test and benchmark distribution.
//! - [`traffic`]: the moving harbour: current, the drifting person, traffic, intercept, COLREG
//!   encounters, space-time clearance.
//! - [`moving`]: the moving harbour's planner: a flow field that knows the traffic's
//!   velocities, space-time re-planning every slot, the COLREG starboard alteration.
//! - [`moving_run`]: a closed-loop rescue in a moving harbour (re-plan every slot, safe
//!   tracking, space-time contact and clearance).
//! - [`baselines`]: A* and ant colony planners on an occupancy grid (§5.1).
#![warn(missing_docs)]

pub mod allocation;
pub mod baselines;
pub mod distance;
pub mod error;
pub mod fitting;
pub mod flow;
pub mod guidance;
pub mod harbour;
pub mod metrics;
pub mod moving;
pub mod moving_run;
pub mod obstacle;
pub mod planner;
pub mod safety;
pub mod scenario;
pub mod sim;
pub mod thrusters;
pub mod traffic;
pub mod vessel;

pub use error::Error;

/// A point or vector in the local NED frame, metres (or m/s).
pub type Vec3 = nalgebra::Vector3<f64>;
