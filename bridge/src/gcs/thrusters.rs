//! Thruster control from telemetry: the core's closed loop without its boat.
//!
//! A [`rescue_core::sim::Simulation`] in [`ControlMode::ControllerOnly`] takes the measured
//! state (from LOCAL_POSITION_NED and ATTITUDE) and gives, every fitting slot `ΔT` of vehicle
//! time, the desired force `T_d` from the flow (eq 43), its allocation to the thrusters (eq 14)
//! and the constant-thrust fitting onto the level grid (eqs 15-40). The fitted thrusts go out as
//! fractions of each thruster's limit (SET_ACTUATOR_CONTROL_TARGET) or, for an ArduPilot
//! autopilot, as throttle (surge force `X` over its largest value) and steering (yaw moment `N`
//! over its largest value) on RC_CHANNELS_OVERRIDE.

use rescue_core::scenario::Scenario;
use rescue_core::sim::{ControlMode, SimConfig, SimInputs, Simulation};
use rescue_core::vessel::{VesselParams, VesselState};

use super::session::{ThrustCommand, ThrustController};

/// The core's controller driven by telemetry.
#[derive(Debug, Clone)]
pub struct CoreController {
    fresh: Simulation,
    sim: Simulation,
    vessel: VesselParams,
    last_time: Option<f64>,
    last: ThrustCommand,
    /// Largest surge force the thrusters can give, N.
    max_surge: f64,
    /// Largest yaw moment the thrusters can give, N·m.
    max_yaw: f64,
    /// Thrust commands computed.
    pub decisions: u64,
    /// The scenario's speed C, m/s: the throttle is never asked for at or above it.
    max_speed: f64,
}

/// Over the last this many m/s below the scenario's speed the forward throttle is ramped down
/// to zero ([`CoreController`]'s speed governor).
pub const SPEED_RAMP: f64 = 0.3;

impl CoreController {
    /// A controller flying `scenario` with the model `vessel`.
    pub fn new(scenario: Scenario, vessel: VesselParams) -> Result<Self, String> {
        let max_speed = scenario.planner.speed;
        let mut cfg = SimConfig::new(scenario, vessel.clone()).map_err(|e| e.to_string())?;
        cfg.control = ControlMode::ControllerOnly;
        let sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
        let th = &vessel.thrusters.thrusters;
        let max_surge: f64 = th
            .iter()
            .map(|t| {
                let c = t.column()[0];
                if c >= 0.0 {
                    c * t.max_forward
                } else {
                    -c * t.max_reverse
                }
            })
            .sum();
        let max_yaw: f64 = th
            .iter()
            .map(|t| t.column()[2].abs() * t.max_forward.max(t.max_reverse))
            .sum();
        let n = th.len();
        Ok(Self {
            fresh: sim.clone(),
            sim,
            vessel,
            last_time: None,
            last: ThrustCommand {
                thrusters: vec![0.0; n],
                surge: 0.0,
                yaw: 0.0,
            },
            max_surge: max_surge.max(1e-9),
            max_yaw: max_yaw.max(1e-9),
            decisions: 0,
            max_speed,
        })
    }

    fn to_command(&self, thrust: &[f64]) -> ThrustCommand {
        let th = &self.vessel.thrusters.thrusters;
        let thrusters = thrust
            .iter()
            .zip(th)
            .map(|(f, t)| {
                let lim = if *f >= 0.0 {
                    t.max_forward
                } else {
                    t.max_reverse
                };
                if lim > 0.0 {
                    (f / lim).clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let tau = self.vessel.thrusters.generalized_force(thrust);
        ThrustCommand {
            thrusters,
            surge: (tau[0] / self.max_surge).clamp(-1.0, 1.0),
            yaw: (tau[2] / self.max_yaw).clamp(-1.0, 1.0),
        }
    }
}

impl ThrustController for CoreController {
    fn command(&mut self, time_s: f64, eta: [f64; 3], nu: [f64; 3]) -> ThrustCommand {
        let h = match self.last_time {
            // the first call decides the first slot
            None => self.sim.config().dt,
            Some(t) => time_s - t,
        };
        if h.is_nan() || h <= 1e-6 {
            return self.last.clone(); // no new telemetry since the last call
        }
        self.last_time = Some(time_s);
        let inputs = SimInputs {
            measured: Some(VesselState { eta, nu }),
            ..Default::default()
        };
        // a long gap (the link was down) is not integrated as one step of the controller
        match self.sim.step(h.min(1.0), &inputs) {
            Ok(out) => {
                self.decisions += 1;
                self.last = self.to_command(&out.thrust);
                // speed governor on the measured surge speed: the throttle (what an autopilot's
                // MANUAL mode passes to a motor of unknown strength) is never asked for at or
                // above the scenario's speed, ramped down over the last SPEED_RAMP m/s
                let cap = ((self.max_speed - nu[0]) / SPEED_RAMP).clamp(0.0, 1.0);
                if self.last.surge > 0.0 {
                    self.last.surge *= cap;
                }
            }
            Err(e) => {
                tracing::warn!(error = %e, "controller step failed; zero thrust");
                self.last = self.to_command(&vec![0.0; self.last.thrusters.len()]);
            }
        }
        self.last.clone()
    }

    fn reset(&mut self) {
        self.sim = self.fresh.clone();
        self.last_time = None;
    }
}
