//! Is the vehicle ready to be given a mission and driven? A pure check of what the bridge has
//! seen ([`VehicleView`]), as ArduPilot's boot makes necessary (see `crate::sitl::boot` for the
//! measured sequence): a booted system status and mode, a 3-D GPS fix, the EKF's absolute
//! position estimate (ArduPilot's EKF_STATUS_REPORT), the home position, and a position in the
//! bridge's frame. A bridge that acts before all of these gets NO_SPACE for its upload, PreArm
//! refusals, a refused AUTO, and positions about the wrong point.

use mavlink::dialects::ardupilotmega::{EkfStatusFlags, GpsFixType, MavState};

use super::vehicle::{mode, VehicleView};

/// EKF flags the bridge needs: attitude, horizontal velocity, absolute horizontal position.
pub fn ekf_needed() -> EkfStatusFlags {
    EkfStatusFlags::EKF_ATTITUDE
        | EkfStatusFlags::EKF_VELOCITY_HORIZ
        | EkfStatusFlags::EKF_POS_HORIZ_ABS
}

/// EKF flags that mean its position is not to be used.
pub fn ekf_bad() -> EkfStatusFlags {
    EkfStatusFlags::EKF_UNINITIALIZED
        | EkfStatusFlags::EKF_CONST_POS_MODE
        | EkfStatusFlags::EKF_GPS_GLITCHING
}

/// What the vehicle still lacks, in words (empty: ready).
pub fn missing(view: &VehicleView) -> Vec<String> {
    let Some(id) = view.identity else {
        return vec!["a heartbeat".into()];
    };
    let mut out = Vec::new();
    if view.booting() {
        out.push(format!(
            "the end of its boot (status {:?}, {})",
            view.system_status.unwrap_or(MavState::MAV_STATE_UNINIT),
            mode::name(view.custom_mode)
        ));
    }
    match view.gps_fix {
        Some(f) if f as u32 >= GpsFixType::GPS_FIX_TYPE_3D_FIX as u32 => {}
        Some(f) => out.push(format!("a 3-D GPS fix (GPS_RAW_INT says {f:?})")),
        None => out.push("a 3-D GPS fix (no GPS_RAW_INT yet)".into()),
    }
    if id.has_home_slot() {
        match view.ekf_flags {
            Some(f) if f.contains(ekf_needed()) && !f.intersects(ekf_bad()) => {}
            Some(f) => out.push(format!(
                "the EKF's position estimate (EKF_STATUS_REPORT flags {:#06x})",
                f.bits()
            )),
            None => out.push("the EKF's position estimate (no EKF_STATUS_REPORT yet)".into()),
        }
    }
    if view.home.is_none() {
        out.push("the home position (HOME_POSITION)".into());
    }
    if !view.telemetry.has_position {
        out.push(if view.datum.is_some() {
            "a position (GLOBAL_POSITION_INT, or LOCAL_POSITION_NED with GPS_GLOBAL_ORIGIN)".into()
        } else {
            "a datum for the bridge's frame (--home or HOME_POSITION)".into()
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavMessage, MavModeFlag, MavType, EKF_STATUS_REPORT_DATA,
        GLOBAL_POSITION_INT_DATA, GPS_RAW_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA,
    };
    use mavlink::MavHeader;
    use std::time::Duration;

    #[test]
    fn ardupilot_is_ready_only_with_everything() {
        let mut v = VehicleView::default();
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let t = Duration::ZERO;
        assert_eq!(missing(&v), vec!["a heartbeat".to_string()]);
        let hb = |status, custom_mode| {
            MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode,
                mavtype: MavType::MAV_TYPE_SURFACE_BOAT,
                autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                system_status: status,
                mavlink_version: 3,
            })
        };
        v.on_message(t, &h, &hb(MavState::MAV_STATE_CALIBRATING, 16));
        let m = missing(&v);
        assert_eq!(m.len(), 5, "{m:?}");
        assert!(
            m[0].contains("boot") && m[0].contains("INITIALISING"),
            "{m:?}"
        );
        // what a booting ArduPilot answers is not kept (RC3_DZ read 0 there, 30 after)
        let dz = |value| {
            MavMessage::PARAM_VALUE(mavlink::dialects::ardupilotmega::PARAM_VALUE_DATA {
                param_value: value,
                param_count: 1,
                param_index: 0,
                param_id: "RC3_DZ".into(),
                param_type: mavlink::dialects::ardupilotmega::MavParamType::MAV_PARAM_TYPE_INT16,
            })
        };
        v.on_message(t, &h, &dz(0.0));
        assert_eq!(v.params.get("RC3_DZ"), None);
        v.on_message(t, &h, &hb(MavState::MAV_STATE_STANDBY, mode::HOLD));
        v.on_message(t, &h, &dz(30.0));
        assert_eq!(v.params.get("RC3_DZ"), Some(&30.0));
        v.on_message(
            t,
            &h,
            &MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                ..Default::default()
            }),
        );
        let home = Geodetic::new(-35.363261, 149.165230, 584.0).unwrap();
        v.on_message(
            t,
            &h,
            &MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                latitude: home.lat_e7(),
                longitude: home.lon_e7(),
                ..Default::default()
            }),
        );
        v.set_datum(home);
        v.on_message(
            t,
            &h,
            &MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                lat: home.lat_e7(),
                lon: home.lon_e7(),
                ..Default::default()
            }),
        );
        // the EKF has a relative position only: not yet
        let ekf = |flags| {
            MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                flags,
                ..Default::default()
            })
        };
        v.on_message(
            t,
            &h,
            &ekf(EkfStatusFlags::EKF_ATTITUDE
                | EkfStatusFlags::EKF_VELOCITY_HORIZ
                | EkfStatusFlags::EKF_POS_HORIZ_REL),
        );
        let m = missing(&v);
        assert_eq!(m.len(), 1, "{m:?}");
        assert!(m[0].contains("EKF"), "{m:?}");
        v.on_message(t, &h, &ekf(ekf_needed()));
        assert!(missing(&v).is_empty(), "{:?}", missing(&v));
        v.on_message(
            t,
            &h,
            &ekf(ekf_needed() | EkfStatusFlags::EKF_GPS_GLITCHING),
        );
        assert_eq!(missing(&v).len(), 1);
    }
}
