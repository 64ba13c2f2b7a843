//! Thruster control from telemetry: the core's closed loop without its boat.
//!
//! A [`rescue_core::sim::Simulation`] in [`ControlMode::ControllerOnly`] takes the measured
//! state (from LOCAL_POSITION_NED and ATTITUDE) and gives, every fitting slot `ΔT` of vehicle
//! time, the desired force `T_d` from the flow (eq 43), its allocation to the thrusters (eq 14)
//! and the constant-thrust fitting onto the level grid (eqs 15-40). The fitted thrusts go out as
//! fractions of each thruster's limit (SET_ACTUATOR_CONTROL_TARGET) or, for an ArduPilot
//! autopilot, as throttle and steering on RC_CHANNELS_OVERRIDE, fitted so that the autopilot's
//! skid-steer mix gives the same thruster levels ([`CoreController`]'s `throttle_steering`).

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
        let n = vessel.thrusters.thrusters.len();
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
            decisions: 0,
            max_speed,
        })
    }

    fn to_command(&self, thrust: &[f64]) -> ThrustCommand {
        let th = &self.vessel.thrusters.thrusters;
        let thrusters: Vec<f64> = thrust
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
        let (surge, yaw) = self.throttle_steering(&thrusters);
        ThrustCommand {
            thrusters,
            surge,
            yaw,
        }
    }

    /// Throttle and steering whose skid-steer mix gives the fitted levels `levels` (fractions of
    /// each thruster's limit) as closely as it can, by least squares.
    ///
    /// The mix (an autopilot's MANUAL mode on a boat frame, and `rescue sitl`'s RC path) drives
    /// every thruster that pushes forward at `throttle` and every one with a yaw arm at
    /// `± steering`: level_i = a_i·throttle + b_i·steering with a_i = sign(B₁ᵢ), b_i = sign(B₃ᵢ).
    /// Matching the levels, not `X`/`X_max` and `N`/`N_max`, keeps what the core asked for when
    /// reverse thrust is weaker than forward: a spot turn (X = 0) then goes out as steering
    /// alone on levels the fitting chose, not as a yaw moment that pushes the boat forward.
    fn throttle_steering(&self, levels: &[f64]) -> (f64, f64) {
        let sign = |c: f64| if c.abs() > 1e-9 { c.signum() } else { 0.0 };
        let (mut aa, mut ab, mut bb, mut al, mut bl) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (t, l) in self.vessel.thrusters.thrusters.iter().zip(levels) {
            let c = t.column();
            let (a, b) = (sign(c[0]), sign(c[2]));
            aa += a * a;
            ab += a * b;
            bb += b * b;
            al += a * l;
            bl += b * l;
        }
        let det = aa * bb - ab * ab;
        let (throttle, steering) = if det.abs() > 1e-9 {
            ((bb * al - ab * bl) / det, (aa * bl - ab * al) / det)
        } else {
            // one of the two has no thruster of its own: each on its own
            (al / aa.max(1e-9), bl / bb.max(1e-9))
        };
        (throttle.clamp(-1.0, 1.0), steering.clamp(-1.0, 1.0))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> CoreController {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/paper-table2.toml"
        ))
        .unwrap();
        let scenario = Scenario::from_toml_str(&text, "paper-table2.toml").unwrap();
        CoreController::new(scenario, VesselParams::otter()).unwrap()
    }

    /// The skid-steer mix of `rescue sitl` and an autopilot's MANUAL mode (eq 13's layout:
    /// centre, port, starboard; port has the positive yaw arm).
    fn mix(throttle: f64, steering: f64) -> [f64; 3] {
        [throttle, throttle + steering, throttle - steering].map(|l| l.clamp(-1.0, 1.0))
    }

    #[test]
    fn throttle_and_steering_give_back_the_fitted_levels() {
        let c = controller();
        for (t, s) in [
            (0.0, 0.6),
            (-0.4, 0.3),
            (0.5, -0.5),
            (1.0, 0.0),
            (-0.2, -0.7),
        ] {
            let (t2, s2) = c.throttle_steering(&mix(t, s));
            assert!(
                (t2 - t).abs() < 1e-12 && (s2 - s).abs() < 1e-12,
                "{t} {s}: {t2} {s2}"
            );
        }
        // a spot turn (X = 0, N = 65.8 N·m): its mix pushes the boat by 1.8 N and turns it by
        // 59 N·m; throttle X/X_max = 0 and steering N/N_max = 0.70 would push it by +37 N
        // (reverse thrust is weaker than forward)
        let th = VesselParams::otter().thrusters;
        let thrust = [-33.3, 100.0, -66.7];
        let fitted = th.generalized_force(&thrust);
        let cmd = c.to_command(&thrust);
        let levels = mix(cmd.surge, cmd.yaw);
        let flown: Vec<f64> = levels
            .iter()
            .zip(&th.thrusters)
            .map(|(l, t)| {
                if *l >= 0.0 {
                    l * t.max_forward
                } else {
                    l * t.max_reverse
                }
            })
            .collect();
        let flown = th.generalized_force(&flown);
        assert!((flown[0] - fitted[0]).abs() < 5.0, "{fitted:?} {flown:?}");
        assert!(flown[2] > 0.8 * fitted[2], "{fitted:?} {flown:?}");
    }
}
