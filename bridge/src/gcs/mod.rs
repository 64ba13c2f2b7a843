//! The ground-station side: what `rescue bridge` does to a vehicle.
//!
//! # Layout
//! - [`upload`]: the mission upload client, a pure steppable state machine (both request
//!   messages, retries, timeouts).
//! - [`command`]: `COMMAND_LONG` with retries and acks (arm, set mode), a pure state machine.
//! - [`component`]: the bridge as its own MAVLink component (heartbeat, chunked STATUSTEXT)
//!   and what an operator's messages mean (the operator wins).
//! - [`vehicle`]: the vehicle as seen from the bridge: identity, link state, telemetry.
//! - [`waypoints`]: path → waypoints whose segments stay clear of obstacles.
//! - [`mission`]: mission items (waypoints, the home slot).
//! - [`plan`]: scenario → planned path → waypoints → mission items about home.
//! - [`moving`]: a moving scenario: the traffic and the person from AIS (`AIS_VESSEL`, the
//!   AIS-SART), the core's online re-planner among them.
//! - [`ready`]: is the vehicle ready (booted, fix, EKF position, home, a position)?
//! - [`rates`]: are the asked-for streams delivered (measured on the vehicle's clock)?
//! - [`session`]: one run as a pure state machine: mission and thruster control, link loss.
//! - [`thrusters`]: thruster control from telemetry with the core's controller (flow → T_d →
//!   allocation → fitting).
//! - [`run`]: the async driver: links, routing to a ground station, heartbeat, progress.
//! - [`harness`]: the simulated boat in-process on loopback (demo, tests, benches).
pub mod command;
pub mod component;
pub mod corner;
pub mod harness;
pub mod mission;
pub mod moving;
pub mod plan;
pub mod rates;
pub mod ready;
pub mod run;
pub mod session;
pub mod thrusters;
pub mod track;
pub mod upload;
pub mod vehicle;
pub mod waypoints;
