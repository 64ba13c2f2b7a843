//! # rescue-bridge
//!
//! The `rescue` command, the MAVLink bridge and the SITL-style boat simulator.
//!
//! # Layout
//! - [`ais`]: AIS over MAVLink (AIS_VESSEL as an ArduPilot forwards it; AIS-SART; reporting
//!   intervals).
//! - [`cmd`]: one module per `rescue` subcommand (`plan`, `simulate`, `sitl`, `bridge`, `demo`,
//!   `reproduce`), each with its clap `Args` and a `run` returning the process exit code.
//! - [`gcs`]: the ground-station side of the bridge: mission upload, commands, waypoints,
//!   mission and thruster control.
//! - [`geo`]: WGS-84 geodetic coordinates and the local NED frame about a home point.
//! - [`link`]: MAVLink links over UDP and TCP (address strings, a receive loop that never dies).
//! - [`output`]: output directories written all-or-nothing.
//! - [`sitl`]: the SITL-style simulated boat behind `rescue sitl` (vehicle, mission server,
//!   telemetry, physics).
//! - [`plot`]: SVG figures (top and side views of obstacles and tracks, time series).
//! - [`reproduce`]: the paper's evaluation (Table 1, Figures 2-12) behind `rescue reproduce`.
#![warn(missing_docs)]

pub mod ais;
pub mod cmd;
pub mod gcs;
pub mod geo;
pub mod link;
pub mod output;
pub mod plot;
pub mod reproduce;
pub mod sitl;
