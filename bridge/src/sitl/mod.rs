//! The SITL-style simulated boat behind `rescue sitl`: a vessel model that MAVLink ground
//! stations (pymavlink, MAVProxy, QGroundControl) and the bridge connect to.
//!
//! # Layout
//! - [`mission`]: the vehicle side of the mission protocol, a pure steppable state machine.
//! - [`vehicle`]: the boat as a pure state machine: modes, arming, commands, thruster inputs,
//!   mission following, collisions, telemetry messages.
//! - [`boot`]: the boot phase, as strict as an ArduPilot Rover's (CALIBRATING, NO_SPACE, PreArm
//!   refusals, an EKF origin that is not home, stream rates reset at the end of boot).
//! - [`harbour`]: a moving scenario's traffic, person and current around the boat (truth,
//!   collisions) and their AIS (`AIS_VESSEL`, the person's AIS-SART).
//! - [`params`]: the parameter table, with ArduPilot Rover's names and types.
//! - [`telemetry`]: which stream is due when (MAV_CMD_SET_MESSAGE_INTERVAL).
//! - [`plant`]: the autopilot's law on the core's vessel model, guidance and allocation.
//! - [`json_physics`]: the vessel model as the physics of an ArduPilot SITL (`--model JSON`).
//! - [`server`]: the async loop that ties the vehicle to its links and the clock (`--speedup`).

pub mod boot;
pub mod harbour;
pub mod json_physics;
pub mod mission;
pub mod params;
pub mod plant;
pub mod server;
pub mod telemetry;
pub mod vehicle;
