//! The boot phase of the simulated boat, as strict as an ArduPilot Rover SITL boat where a
//! ground station can tell (measured against ArduPilot Rover 4.x, `--model motorboat`, speed-up
//! 1; times are simulated seconds since boot):
//!
//! | from | what the boat does |
//! |---|---|
//! | 0 | HEARTBEAT `MAV_STATE_CALIBRATING`, custom_mode 16 (INITIALISING); the mission store is not up: MISSION_COUNT gets MISSION_ACK `MAV_MISSION_NO_SPACE` and STATUSTEXT "Only 0 items are supported"; mode changes fail; EKF_STATUS_REPORT says `EKF_UNINITIALIZED`; GPS has no fix; GLOBAL_POSITION_INT carries latitude/longitude 0; no LOCAL_POSITION_NED |
//! | [`BootConfig::calibrating_s`] (5 s) | STANDBY in HOLD; mission store up; EKF has attitude only (`EKF_CONST_POS_MODE`) |
//! | [`BootConfig::home_s`] (7 s) | GPS 3-D fix; home set where the boat is then (HOME_POSITION; before it, a request for it fails) |
//! | [`BootConfig::origin_s`] (20 s) | EKF origin set where the boat is then: GPS_GLOBAL_ORIGIN sent, LOCAL_POSITION_NED from now on **about that origin** (not about home), GLOBAL_POSITION_INT with the position, EKF relative position |
//! | [`BootConfig::arm_s`] (23 s) | arming accepted (before: MAV_RESULT_FAILED and "PreArm: Accels/Gyros inconsistent") |
//! | [`BootConfig::ekf_gps_s`] (42 s) | the EKF uses GPS (`EKF_POS_HORIZ_ABS`): AUTO, GUIDED and RTL accepted (before: FAILED and "Flight mode change failed"); **every stream interval set by MAV_CMD_SET_MESSAGE_INTERVAL so far goes back to its default** (ArduPilot Rover's: 1 Hz) |
//!
//! While booting (until [`BootConfig::origin_s`]) the boat drifts at [`BootConfig::drift_ned`]
//! (default 0.2345 m/s south, 0.0275 m/s east, so the EKF origin lies 4.69 m south and 0.55 m
//! east of where the boat started, the offset measured in ArduPilot's motorboat runs; home, set
//! at 7 s, lies 3.1 m from the origin). The drift stops short of an obstacle.
//!
//! [`BootConfig::quick`] is the old behaviour (`rescue sitl --quick-boot`): ready at once,
//! origin = home = the `--home` point, no drift, the simulator's own faster stream defaults.

use crate::link::dialect::EkfStatusFlags;

/// Timing and drift of the boot phase (simulated seconds since boot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootConfig {
    /// Until then: CALIBRATING, mode 16, mission store down, mode changes fail.
    pub calibrating_s: f64,
    /// GPS 3-D fix and home set (where the boat is then).
    pub home_s: f64,
    /// EKF origin set (where the boat is then); LOCAL_POSITION_NED about it from then on.
    pub origin_s: f64,
    /// Arming accepted from then.
    pub arm_s: f64,
    /// EKF uses GPS: AUTO, GUIDED, RTL accepted, streams reset to their defaults.
    pub ekf_gps_s: f64,
    /// Drift while booting (until `origin_s`), NED m/s.
    pub drift_ned: [f64; 2],
    /// Stream defaults of an ArduPilot Rover (1 Hz) instead of the simulator's faster ones.
    pub ardupilot_rates: bool,
}

impl Default for BootConfig {
    fn default() -> Self {
        Self::ardupilot()
    }
}

impl BootConfig {
    /// The strict default, ArduPilot Rover SITL's boot as measured (see the module doc).
    pub fn ardupilot() -> Self {
        Self {
            calibrating_s: 5.0,
            home_s: 7.0,
            origin_s: 20.0,
            arm_s: 23.0,
            ekf_gps_s: 42.0,
            drift_ned: [-0.2345, 0.0275],
            ardupilot_rates: true,
        }
    }

    /// No boot phase (`--quick-boot`): ready at once, origin = home, no drift.
    pub fn quick() -> Self {
        Self {
            calibrating_s: 0.0,
            home_s: 0.0,
            origin_s: 0.0,
            arm_s: 0.0,
            ekf_gps_s: 0.0,
            drift_ned: [0.0, 0.0],
            ardupilot_rates: false,
        }
    }

    /// Whether this is the quick boot (nothing to wait for).
    pub fn is_quick(&self) -> bool {
        self.ekf_gps_s <= 0.0 && self.arm_s <= 0.0 && self.calibrating_s <= 0.0
    }

    /// Checks the order of the phases and the drift. Errors name the offending value.
    pub fn validate(&self) -> Result<(), String> {
        let t = [
            ("calibrating", self.calibrating_s),
            ("home", self.home_s),
            ("origin", self.origin_s),
            ("arm", self.arm_s),
            ("ekf-gps", self.ekf_gps_s),
        ];
        for (name, v) in t {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "boot {name} time {v} s: must be a finite number ≥ 0"
                ));
            }
        }
        if !(self.calibrating_s <= self.home_s && self.home_s <= self.origin_s) {
            return Err(format!(
                "boot times must keep calibrating ({}) ≤ home ({}) ≤ origin ({})",
                self.calibrating_s, self.home_s, self.origin_s
            ));
        }
        if !self
            .drift_ned
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 5.0)
        {
            return Err(format!(
                "boot drift {:?} m/s: must be finite and at most 5 m/s",
                self.drift_ned
            ));
        }
        Ok(())
    }

    /// Scales every boot time by `k` (a shorter boot for a test).
    pub fn scaled(mut self, k: f64) -> Self {
        self.calibrating_s *= k;
        self.home_s *= k;
        self.origin_s *= k;
        self.arm_s *= k;
        self.ekf_gps_s *= k;
        self
    }
}

/// Where the boot stands at a simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum BootPhase {
    /// CALIBRATING, mode 16, mission store down.
    Calibrating,
    /// Up, no GPS fix yet.
    NoFix,
    /// GPS fix and home; no EKF origin yet.
    Fix,
    /// EKF origin set, relative position; the EKF does not use GPS yet.
    Origin,
    /// Ready: the EKF uses GPS.
    Ready,
}

impl BootConfig {
    /// The phase at simulated time `t` (s).
    pub fn phase(&self, t: f64) -> BootPhase {
        if t < self.calibrating_s {
            BootPhase::Calibrating
        } else if t < self.home_s {
            BootPhase::NoFix
        } else if t < self.origin_s {
            BootPhase::Fix
        } else if t < self.ekf_gps_s {
            BootPhase::Origin
        } else {
            BootPhase::Ready
        }
    }
}

/// The EKF_STATUS_REPORT flags in `phase`.
pub fn ekf_status_flags(phase: BootPhase) -> EkfStatusFlags {
    use EkfStatusFlags as F;
    let relative = F::EKF_ATTITUDE
        | F::EKF_VELOCITY_HORIZ
        | F::EKF_VELOCITY_VERT
        | F::EKF_POS_HORIZ_REL
        | F::EKF_PRED_POS_HORIZ_REL;
    match phase {
        BootPhase::Calibrating => F::EKF_UNINITIALIZED,
        BootPhase::NoFix | BootPhase::Fix => F::EKF_ATTITUDE | F::EKF_CONST_POS_MODE,
        BootPhase::Origin => relative,
        BootPhase::Ready => {
            relative | F::EKF_POS_HORIZ_ABS | F::EKF_POS_VERT_ABS | F::EKF_PRED_POS_HORIZ_ABS
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_in_order_and_the_documented_origin_offset() {
        let b = BootConfig::ardupilot();
        b.validate().unwrap();
        assert_eq!(b.phase(0.0), BootPhase::Calibrating);
        assert_eq!(b.phase(6.0), BootPhase::NoFix);
        assert_eq!(b.phase(10.0), BootPhase::Fix);
        assert_eq!(b.phase(30.0), BootPhase::Origin);
        assert_eq!(b.phase(42.0), BootPhase::Ready);
        // the drift over the time to the origin is the measured offset (-4.69, +0.55) m
        let off = [b.drift_ned[0] * b.origin_s, b.drift_ned[1] * b.origin_s];
        assert!((off[0] + 4.69).abs() < 1e-9 && (off[1] - 0.55).abs() < 1e-9);
        let q = BootConfig::quick();
        assert!(q.is_quick() && !b.is_quick());
        assert_eq!(q.phase(0.0), BootPhase::Ready);
        assert!(ekf_status_flags(BootPhase::Ready).contains(EkfStatusFlags::EKF_POS_HORIZ_ABS));
        assert!(!ekf_status_flags(BootPhase::Origin).contains(EkfStatusFlags::EKF_POS_HORIZ_ABS));
        let mut bad = b;
        bad.home_s = 30.0;
        assert!(bad.validate().unwrap_err().contains("home (30)"));
    }

    /// The strict boat, driven as a ground station would, shows each phase.
    #[test]
    #[allow(deprecated)]
    fn the_strict_boat_boots_as_ardupilot_does() {
        use crate::geo::{Geodetic, LocalFrame};
        use crate::link::dialect::*;
        use crate::link::Message;
        use crate::sitl::plant::VesselState;
        use crate::sitl::telemetry::ids;
        use crate::sitl::vehicle::{Vehicle, VehicleConfig, INITIALISING};
        use std::time::Duration;

        let home = Geodetic::new(-35.363261, 149.165230, 584.0).unwrap();
        let mut cfg = VehicleConfig::new(home);
        cfg.boot = BootConfig::ardupilot();
        let mut v = Vehicle::new(cfg, VesselState::default()).unwrap();
        let gcs = (255, 190);
        let wall = |t: f64| Duration::from_secs_f64(t);
        let cmd = |command, p1: f32, p2: f32| {
            Message::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: p1,
                param2: p2,
                command,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            })
        };
        let ack = |out: &[Message]| {
            out.iter()
                .find_map(|m| match m {
                    Message::COMMAND_ACK(a) => Some(a.result),
                    _ => None,
                })
                .unwrap()
        };
        let text = |out: &[Message]| {
            out.iter()
                .filter_map(|m| match m {
                    Message::STATUSTEXT(s) => Some(
                        String::from_utf8_lossy(&s.text[..])
                            .trim_end_matches('\0')
                            .to_string(),
                    ),
                    _ => None,
                })
                .collect::<Vec<_>>()
                .join("|")
        };
        let arm = cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0);
        let auto = cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 10.0);
        // calibrating: heartbeat, NO_SPACE for a mission, nothing local
        let Some(Message::HEARTBEAT(hb)) = v.build(ids::HEARTBEAT) else {
            panic!()
        };
        assert_eq!(hb.system_status, MavState::MAV_STATE_CALIBRATING);
        assert_eq!(hb.custom_mode, INITIALISING);
        let out = v.handle(
            wall(0.0),
            gcs,
            &Message::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 3,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        );
        assert!(out.iter().any(|m| matches!(m, Message::MISSION_ACK(a)
            if a.mavtype == MavMissionResult::MAV_MISSION_NO_SPACE)));
        assert_eq!(text(&out), "Only 0 items are supported");
        assert!(v.build(ids::LOCAL_POSITION_NED).is_none());
        assert!(v.build(ids::HOME_POSITION).is_none());
        let Some(Message::GLOBAL_POSITION_INT(g)) = v.build(ids::GLOBAL_POSITION_INT) else {
            panic!()
        };
        assert_eq!((g.lat, g.lon), (0, 0));
        // a 20 Hz request made while booting
        let out = v.handle(
            wall(0.0),
            gcs,
            &cmd(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, 32.0, 50_000.0),
        );
        assert_eq!(ack(&out), MavResult::MAV_RESULT_ACCEPTED);
        // 10 s: home set, arming still refused with a PreArm text
        let mut msgs = Vec::new();
        for k in 0..100 {
            msgs.extend(v.step(wall(k as f64 * 0.1), 0.1));
        }
        assert!(msgs.iter().any(|m| matches!(m, Message::HOME_POSITION(_))));
        let out = v.handle(wall(10.0), gcs, &arm);
        assert_eq!(ack(&out), MavResult::MAV_RESULT_FAILED);
        assert!(text(&out).starts_with("PreArm: "), "{}", text(&out));
        // 30 s: origin set where the boat drifted to; LOCAL_POSITION_NED about it
        for k in 100..300 {
            msgs.extend(v.step(wall(k as f64 * 0.1), 0.1));
        }
        let Some(Message::GPS_GLOBAL_ORIGIN(o)) = v.build(ids::GPS_GLOBAL_ORIGIN) else {
            panic!()
        };
        let frame = LocalFrame::new(home);
        let on = frame.to_ned_surface_e7(o.latitude, o.longitude);
        assert!(
            (on[0] + 4.69).abs() < 0.05 && (on[1] - 0.55).abs() < 0.05,
            "{on:?}"
        );
        let Some(Message::LOCAL_POSITION_NED(l)) = v.build(ids::LOCAL_POSITION_NED) else {
            panic!()
        };
        assert!(l.x.abs() < 0.01 && l.y.abs() < 0.01, "at the origin: {l:?}");
        let Some(Message::HOME_POSITION(h)) = v.build(ids::HOME_POSITION) else {
            panic!()
        };
        let hn = frame.to_ned_surface_e7(h.latitude, h.longitude);
        assert!(
            (hn[0] - on[0]).hypot(hn[1] - on[1]) > 2.0,
            "home {hn:?} origin {on:?}"
        );
        assert_eq!(
            ack(&v.handle(wall(30.0), gcs, &arm)),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let out = v.handle(wall(30.0), gcs, &auto);
        assert_eq!(ack(&out), MavResult::MAV_RESULT_FAILED);
        assert!(text(&out).contains("Flight mode change failed"));
        // 45 s: the EKF uses GPS; the 20 Hz request made while booting is forgotten
        for k in 300..450 {
            msgs.extend(v.step(wall(k as f64 * 0.1), 0.1));
        }
        let Some(Message::EKF_STATUS_REPORT(e)) = v.build(ids::EKF_STATUS_REPORT) else {
            panic!()
        };
        assert!(e.flags.contains(EkfStatusFlags::EKF_POS_HORIZ_ABS));
        let mut n = 0;
        for k in 0..100 {
            let t = 45.0 + k as f64 * 0.1;
            v.step(wall(t), 0.1);
            n += v
                .due_telemetry(wall(t))
                .iter()
                .filter(|m| matches!(m, Message::LOCAL_POSITION_NED(_)))
                .count();
        }
        assert!((9..=11).contains(&n), "1 Hz after the reset: {n} in 10 s");
    }
}
