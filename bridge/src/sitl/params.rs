//! The simulated boat's parameters, as ArduPilot Rover (boat frame) names and types them.
//!
//! ArduPilot sends every parameter as a float holding its value ("cast", not the byte-wise
//! encoding PX4 uses) and gives the real type in `param_type`: SYSID_THISMAV is INT16,
//! FRAME_CLASS INT8, ARMING_CHECK INT32, WP_RADIUS REAL32. MAVSDK's `get_param_int` checks that
//! type. A PARAM_SET of a known name is answered with PARAM_VALUE holding the value now in
//! force (rounded to the type, clamped to its range: the ground station sees what was stored);
//! a name ArduPilot does not know gets no answer at all (`GCS_MAVLINK::handle_param_set` and
//! the PARAM_REQUEST_READ handler return silently), and neither does this boat. Non-finite
//! values leave the parameter unchanged. The values the boat acts on (WP_RADIUS, WP_SPEED,
//! RC_OVERRIDE_TIME) are read by the vehicle after each change.

use crate::link::dialect::{MavParamType, PARAM_VALUE_DATA};
use crate::link::Message;

/// One parameter: name, type, value and its permitted range.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The name (at most 16 characters).
    pub name: &'static str,
    /// The MAVLink type.
    pub kind: MavParamType,
    /// The value (for integer types, an integer).
    pub value: f64,
    /// Smallest value accepted.
    pub min: f64,
    /// Largest value accepted.
    pub max: f64,
}

const fn p(name: &'static str, kind: MavParamType, value: f64, min: f64, max: f64) -> Param {
    Param {
        name,
        kind,
        value,
        min,
        max,
    }
}

use MavParamType::{
    MAV_PARAM_TYPE_INT16 as I16, MAV_PARAM_TYPE_INT32 as I32, MAV_PARAM_TYPE_INT8 as I8,
    MAV_PARAM_TYPE_REAL32 as F32,
};

/// The range an integer type can hold.
fn type_range(kind: MavParamType) -> (f64, f64) {
    match kind {
        MavParamType::MAV_PARAM_TYPE_INT8 => (-128.0, 127.0),
        MavParamType::MAV_PARAM_TYPE_UINT8 => (0.0, 255.0),
        MavParamType::MAV_PARAM_TYPE_INT16 => (-32768.0, 32767.0),
        MavParamType::MAV_PARAM_TYPE_UINT16 => (0.0, 65535.0),
        MavParamType::MAV_PARAM_TYPE_INT32 => (-2_147_483_648.0, 2_147_483_647.0),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

fn is_integer(kind: MavParamType) -> bool {
    !matches!(
        kind,
        MavParamType::MAV_PARAM_TYPE_REAL32 | MavParamType::MAV_PARAM_TYPE_REAL64
    )
}

/// The parameter table (sorted by name, as ArduPilot lists them to a ground station).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamTable {
    params: Vec<Param>,
}

impl ParamTable {
    /// Rover's boat defaults for system `sysid` with the given waypoint radius (m), cruise
    /// speed (m/s) and RC override timeout (s): the set ground stations read at connect
    /// (identity and frame, arming, failsafes, navigation, mode switch, outputs, telemetry
    /// rates, mission).
    pub fn rover_boat(sysid: u8, wp_radius: f64, wp_speed: f64, rc_override_s: f64) -> Self {
        let inf = f64::INFINITY;
        let mut params = vec![
            p("SYSID_THISMAV", I16, f64::from(sysid), 1.0, 255.0),
            p("SYSID_MYGCS", I16, 255.0, 1.0, 255.0),
            p("MAV_GCS_SYSID", I16, 255.0, 1.0, 255.0),
            p("FORMAT_VERSION", I16, 16.0, 0.0, 32767.0),
            p("FRAME_CLASS", I8, 2.0, 0.0, 3.0), // 2: boat
            p("FRAME_TYPE", I8, 0.0, 0.0, 3.0),
            p("ARMING_CHECK", I32, 1.0, 0.0, 2_147_483_647.0),
            p("ARMING_REQUIRE", I8, 1.0, 0.0, 2.0),
            p("ARMING_RUDDER", I8, 2.0, 0.0, 2.0),
            p("FS_ACTION", I8, 2.0, 0.0, 6.0),
            p("FS_GCS_ENABLE", I8, 0.0, 0.0, 2.0),
            p("FS_THR_ENABLE", I8, 1.0, 0.0, 2.0),
            p("FS_TIMEOUT", F32, 1.5, 1.0, 100.0),
            p("FS_CRASH_CHECK", I8, 0.0, 0.0, 2.0),
            p("INITIAL_MODE", I8, 4.0, 0.0, 16.0),
            p("MODE_CH", I8, 8.0, 0.0, 16.0),
            p("MODE1", I8, 0.0, 0.0, 16.0),
            p("MODE2", I8, 4.0, 0.0, 16.0),
            p("MODE3", I8, 10.0, 0.0, 16.0),
            p("MODE4", I8, 15.0, 0.0, 16.0),
            p("MODE5", I8, 11.0, 0.0, 16.0),
            p("MODE6", I8, 0.0, 0.0, 16.0),
            p("WP_RADIUS", F32, wp_radius, 0.1, 100.0),
            p("WP_SPEED", F32, wp_speed, 0.1, 5.0),
            p("WP_OVERSHOOT", F32, 2.0, 0.0, 10.0),
            p("WP_ACCEL", F32, 0.0, 0.0, 100.0),
            p("WP_JERK", F32, 0.0, 0.0, 100.0),
            p("TURN_RADIUS", F32, 0.9, 0.0, 100.0),
            p("ATC_ACCEL_MAX", F32, 1.0, 0.0, 10.0),
            p("ATC_DECEL_MAX", F32, 0.0, 0.0, 10.0),
            p("ATC_TURN_MAX_G", F32, 0.6, 0.1, 10.0),
            p("WP_PIVOT_ANGLE", I16, 60.0, 0.0, 360.0),
            p("CRUISE_SPEED", F32, wp_speed, 0.0, 100.0),
            p("CRUISE_THROTTLE", I8, 50.0, 0.0, 100.0),
            p("LOIT_RADIUS", F32, 2.0, 0.0, 20.0),
            p("LOIT_TYPE", I8, 0.0, 0.0, 2.0),
            p("RTL_SPEED", F32, 0.0, 0.0, 100.0),
            p("TURN_MAX_G", F32, 0.6, 0.1, 10.0),
            p("PILOT_STEER_TYPE", I8, 0.0, 0.0, 3.0),
            p("RC_OVERRIDE_TIME", F32, rc_override_s, -1.0, 120.0),
            p("RC1_DZ", I16, 30.0, 0.0, 200.0),
            p("RC3_DZ", I16, 30.0, 0.0, 200.0),
            p("MIS_OPTIONS", I16, 0.0, 0.0, 32767.0),
            p("MIS_RESTART", I8, 0.0, 0.0, 1.0),
            p("MIS_DONE_BEHAVE", I8, 0.0, 0.0, 3.0),
            p("AHRS_EKF_TYPE", I8, 3.0, 0.0, 11.0),
            p("EK3_ENABLE", I8, 1.0, 0.0, 1.0),
            p("GPS_TYPE", I8, 1.0, 0.0, 25.0),
            p("BATT_MONITOR", I8, 4.0, 0.0, 30.0),
            p("BRD_SAFETY_DEFLT", I8, 0.0, 0.0, 1.0),
            p("MOT_PWM_TYPE", I8, 0.0, 0.0, 8.0),
            p("SERVO1_FUNCTION", I16, 73.0, -1.0, 200.0), // ThrottleLeft
            p("SERVO2_FUNCTION", I16, 0.0, -1.0, 200.0),
            p("SERVO3_FUNCTION", I16, 74.0, -1.0, 200.0), // ThrottleRight
            p("SR0_POSITION", I16, 4.0, 0.0, 50.0),
            p("SR0_EXTRA1", I16, 4.0, 0.0, 50.0),
            p("SR0_EXTRA2", I16, 4.0, 0.0, 50.0),
            p("SR0_EXTRA3", I16, 1.0, 0.0, 50.0),
            p("SR0_EXT_STAT", I16, 1.0, 0.0, 50.0),
            p("SCHED_LOOP_RATE", I16, 50.0, 50.0, 400.0),
            p("LOG_BITMASK", I32, 65535.0, 0.0, inf),
            p("STAT_RUNTIME", I32, 0.0, 0.0, inf),
        ];
        for q in &mut params {
            let (lo, hi) = type_range(q.kind);
            q.min = q.min.max(lo);
            q.max = q.max.min(hi);
        }
        params.sort_by(|a, b| a.name.cmp(b.name));
        Self { params }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// The index of `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|q| q.name == name)
    }

    /// The parameter at `index`.
    pub fn get(&self, index: usize) -> Option<&Param> {
        self.params.get(index)
    }

    /// The value of `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.index(name).map(|i| self.params[i].value)
    }

    /// Sets `index` to `value` as ArduPilot stores it: non-finite values are ignored, integers
    /// rounded, then clamped to the parameter's range. Returns the value now in force.
    pub fn set(&mut self, index: usize, value: f64) -> Option<f64> {
        let q = self.params.get_mut(index)?;
        if value.is_finite() {
            let v = if is_integer(q.kind) {
                value.round()
            } else {
                value
            };
            q.value = v.clamp(q.min, q.max);
        }
        Some(q.value)
    }

    /// Sets `name` without a ground station (the vehicle's own changes).
    pub fn set_by_name(&mut self, name: &str, value: f64) {
        if let Some(i) = self.index(name) {
            self.set(i, value);
        }
    }

    /// The PARAM_VALUE for `index` (the value as a float, its type in `param_type`).
    pub fn message(&self, index: usize) -> Option<Message> {
        let q = self.params.get(index)?;
        Some(Message::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: q.value as f32,
            param_count: self.params.len() as u16,
            param_index: index as u16,
            param_id: q.name.into(),
            param_type: q.kind,
        }))
    }
}

/// The name in a PARAM_* message's 16-byte id (NUL-padded, not always NUL-terminated).
pub fn param_name(id: &[u8; 16]) -> String {
    let end = id.iter().position(|&b| b == 0).unwrap_or(16);
    String::from_utf8_lossy(&id[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_ranges_and_rounding() {
        let mut t = ParamTable::rover_boat(1, 2.0, 2.0, 3.0);
        assert!(t.len() >= 40);
        let names: Vec<&str> = (0..t.len()).map(|i| t.get(i).unwrap().name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        for n in &names {
            assert!(n.len() <= 16, "{n}");
        }
        let sysid = t.index("SYSID_THISMAV").unwrap();
        assert_eq!(
            t.get(sysid).unwrap().kind,
            MavParamType::MAV_PARAM_TYPE_INT16
        );
        let fc = t.index("FRAME_CLASS").unwrap();
        assert_eq!(t.get(fc).unwrap().kind, MavParamType::MAV_PARAM_TYPE_INT8);
        assert_eq!(t.value("FRAME_CLASS"), Some(2.0));
        let r = t.index("WP_RADIUS").unwrap();
        assert_eq!(t.set(r, 3.25), Some(3.25));
        assert_eq!(t.set(r, f64::NAN), Some(3.25), "NaN leaves it");
        assert_eq!(t.set(r, 1e9), Some(100.0), "clamped");
        let m = t.index("MODE1").unwrap();
        assert_eq!(t.set(m, 9.6), Some(10.0), "integers are rounded");
        assert_eq!(t.set(m, -5.0), Some(0.0));
        let Some(Message::PARAM_VALUE(v)) = t.message(sysid) else {
            panic!()
        };
        assert_eq!(param_name(&v.param_id), "SYSID_THISMAV");
        assert_eq!((v.param_value, v.param_count as usize), (1.0, t.len()));
        assert_eq!(param_name(b"ABCDEFGHIJKLMNOP"), "ABCDEFGHIJKLMNOP");
    }
}
