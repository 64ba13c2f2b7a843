//! What the bridge knows about the vehicle: identity from its heartbeat, link state, and the
//! latest telemetry, updated by a pure [`VehicleView::on_message`].
//!
//! **Frames.** The bridge keeps its own frame: local NED about its *datum* (the plan's home:
//! `--home`, or the vehicle's first HOME_POSITION), set with [`VehicleView::set_datum`]. Every
//! position is converted into it on the WGS-84 ellipsoid: GLOBAL_POSITION_INT directly, and
//! LOCAL_POSITION_NED only together with GPS_GLOBAL_ORIGIN, because an ArduPilot's local frame
//! is about its EKF origin, which is neither home nor the SITL's `--home` (4.7 m away in the
//! measured motorboat runs). Without a datum, or a LOCAL_POSITION_NED without an origin, or a
//! GLOBAL_POSITION_INT at latitude and longitude 0 (what ArduPilot sends before its EKF has a
//! position), there is no position.

use std::time::Duration;

use mavlink::dialects::ardupilotmega::{
    EkfStatusFlags, GpsFixType, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
};
use mavlink::MavHeader;

use crate::geo::{Geodetic, LocalFrame};

/// Rover custom modes (ArduPilot numbering; `rescue sitl` uses the same).
pub mod mode {
    /// MANUAL.
    pub const MANUAL: u32 = 0;
    /// HOLD: stop and stay.
    pub const HOLD: u32 = 4;
    /// AUTO: follow the mission.
    pub const AUTO: u32 = 10;
    /// GUIDED.
    pub const GUIDED: u32 = 15;
    /// INITIALISING: an ArduPilot Rover still booting.
    pub const INITIALISING: u32 = 16;

    /// The mode's name.
    pub fn name(mode: u32) -> String {
        match mode {
            MANUAL => "MANUAL".into(),
            HOLD => "HOLD".into(),
            AUTO => "AUTO".into(),
            GUIDED => "GUIDED".into(),
            INITIALISING => "INITIALISING".into(),
            other => format!("mode {other}"),
        }
    }
}

/// A link is lost after this long without a heartbeat: 3.5 periods of the 1 Hz heartbeat, as
/// QGroundControl (exactly 3 periods trips on two lost beats when the sender's period runs a few
/// milliseconds long).
pub const LINK_TIMEOUT: Duration = Duration::from_millis(3500);

/// State of the link to the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// No heartbeat seen yet.
    Waiting,
    /// Heartbeats arriving.
    Up,
    /// No heartbeat for [`LINK_TIMEOUT`].
    Lost,
}

impl std::fmt::Display for LinkState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LinkState::Waiting => "waiting",
            LinkState::Up => "up",
            LinkState::Lost => "LOST",
        })
    }
}

/// Identity of the vehicle, from its first heartbeat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Identity {
    /// System id.
    pub system_id: u8,
    /// Component id of the autopilot.
    pub component_id: u8,
    /// Autopilot family (decides the home slot and the thruster message).
    pub autopilot: MavAutopilot,
    /// Vehicle type.
    pub mavtype: MavType,
}

impl Identity {
    /// ArduPilot keeps home in mission slot 0; PX4 and others have no home slot.
    pub fn has_home_slot(&self) -> bool {
        self.autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
    }
}

/// Which message a position came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum PositionSource {
    /// No position yet.
    #[default]
    None,
    /// GLOBAL_POSITION_INT, converted about the datum.
    Global,
    /// LOCAL_POSITION_NED about GPS_GLOBAL_ORIGIN, converted about the datum.
    LocalAboutOrigin,
}

/// Latest telemetry in the bridge's frame: local NED about the datum (x north, y east, metres;
/// ψ from north, rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Position north of the datum, m.
    pub x: f64,
    /// Position east, m.
    pub y: f64,
    /// Velocity north, m/s.
    pub vx: f64,
    /// Velocity east, m/s.
    pub vy: f64,
    /// Heading ψ, rad (ATTITUDE.yaw).
    pub psi: f64,
    /// Yaw rate r, rad/s.
    pub r: f64,
    /// Vehicle clock of the last position, s.
    pub time_s: f64,
    /// Whether a position (in the bridge's frame) has arrived.
    pub has_position: bool,
    /// Whether an ATTITUDE has arrived.
    pub has_attitude: bool,
    /// Positions received (in the bridge's frame).
    pub position_count: u64,
    /// Where the last position came from.
    pub source: PositionSource,
    /// Bridge clock of the last position.
    pub position_at: Option<Duration>,
    /// Bridge clock of the last ATTITUDE.
    pub attitude_at: Option<Duration>,
}

impl Telemetry {
    /// Body-frame velocities (u surge, v sway), m/s: ν = R(ψ)ᵀ η̇ (eq 10).
    pub fn body_velocity(&self) -> (f64, f64) {
        let (s, c) = self.psi.sin_cos();
        (self.vx * c + self.vy * s, -self.vx * s + self.vy * c)
    }
}

/// The vehicle as seen from the bridge.
#[derive(Clone, Debug, Default)]
pub struct VehicleView {
    /// Identity, once a heartbeat arrived.
    pub identity: Option<Identity>,
    /// Time of the last heartbeat (caller's clock).
    pub last_heartbeat: Option<Duration>,
    /// Heartbeats received.
    pub heartbeats: u64,
    /// Custom mode of the last heartbeat.
    pub custom_mode: u32,
    /// Armed flag of the last heartbeat.
    pub armed: bool,
    /// Telemetry.
    pub telemetry: Telemetry,
    /// Current mission item (MISSION_CURRENT.seq).
    pub mission_current: Option<u16>,
    /// Mission items without home (MISSION_CURRENT.total).
    pub mission_total: Option<u16>,
    /// Highest MISSION_ITEM_REACHED seq.
    pub reached: Option<u16>,
    /// STATUSTEXTs received (severity, text).
    pub statustexts: Vec<(u8, String)>,
    /// The vehicle reported a collision in a STATUSTEXT.
    pub collision_reported: bool,
    /// Home from HOME_POSITION (the latest; the vehicle may move it, e.g. when arming).
    pub home: Option<Geodetic>,
    /// HEARTBEAT.system_status of the last heartbeat.
    pub system_status: Option<MavState>,
    /// GPS_RAW_INT.fix_type of the last GPS_RAW_INT.
    pub gps_fix: Option<GpsFixType>,
    /// EKF_STATUS_REPORT.flags of the last report (ArduPilot).
    pub ekf_flags: Option<EkfStatusFlags>,
    /// The EKF origin from GPS_GLOBAL_ORIGIN: what LOCAL_POSITION_NED is about.
    pub origin: Option<Geodetic>,
    /// The bridge's datum (see the module doc).
    pub datum: Option<Geodetic>,
    /// Positions dropped: LOCAL_POSITION_NED without an origin, GLOBAL_POSITION_INT at 0, 0,
    /// either before a datum.
    pub positions_dropped: u64,
    /// Parameter values the vehicle sent (PARAM_VALUE), by name.
    pub params: std::collections::BTreeMap<String, f64>,
}

impl VehicleView {
    /// Whether the vehicle says it is still booting: system status UNINIT, BOOT or CALIBRATING,
    /// or an ArduPilot's mode INITIALISING.
    pub fn booting(&self) -> bool {
        matches!(
            self.system_status,
            Some(
                MavState::MAV_STATE_UNINIT
                    | MavState::MAV_STATE_BOOT
                    | MavState::MAV_STATE_CALIBRATING
            )
        ) || (self.identity.is_some_and(|id| id.has_home_slot())
            && self.custom_mode == mode::INITIALISING)
    }

    /// Sets the bridge's datum: every position from now on is about it.
    pub fn set_datum(&mut self, datum: Geodetic) {
        self.datum = Some(datum);
    }

    /// The latest STATUSTEXT, if any.
    pub fn last_text(&self) -> Option<&str> {
        self.statustexts.last().map(|(_, t)| t.as_str())
    }

    fn set_position(&mut self, now: Duration, ne: [f64; 2], vel: [f64; 2], time_boot_ms: u32) {
        let src = &mut self.telemetry;
        src.x = ne[0];
        src.y = ne[1];
        src.vx = vel[0];
        src.vy = vel[1];
        src.time_s = f64::from(time_boot_ms) / 1000.0;
        src.has_position = true;
        src.position_count += 1;
        src.position_at = Some(now);
    }

    /// Link state at `now`.
    pub fn link(&self, now: Duration) -> LinkState {
        match self.last_heartbeat {
            None => LinkState::Waiting,
            Some(t) if now.saturating_sub(t) >= LINK_TIMEOUT => LinkState::Lost,
            Some(_) => LinkState::Up,
        }
    }

    /// Feeds one received message. Messages from systems other than the vehicle's are
    /// ignored once the vehicle is known; the first heartbeat from a vehicle (not a GCS) fixes
    /// the identity. Returns true for a vehicle heartbeat.
    pub fn on_message(&mut self, now: Duration, header: &MavHeader, msg: &MavMessage) -> bool {
        if let Some(id) = self.identity {
            if header.system_id != u32::from(id.system_id) {
                return false;
            }
        }
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                if hb.mavtype == MavType::MAV_TYPE_GCS
                    || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
                {
                    return false;
                }
                if self.identity.is_none() {
                    self.identity = Some(Identity {
                        system_id: header.system_id.min(255) as u8,
                        component_id: header.component_id,
                        autopilot: hb.autopilot,
                        mavtype: hb.mavtype,
                    });
                }
                self.last_heartbeat = Some(now);
                self.heartbeats += 1;
                self.custom_mode = hb.custom_mode;
                self.armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                self.system_status = Some(hb.system_status);
                return true;
            }
            _ if self.identity.is_none() => {}
            MavMessage::LOCAL_POSITION_NED(p) => match (self.datum, self.origin) {
                (Some(datum), Some(origin)) => {
                    let g = LocalFrame::new(origin).to_geodetic([p.x.into(), p.y.into(), 0.0]);
                    let ne = LocalFrame::new(datum).to_ned(&g);
                    let vel = [p.vx.into(), p.vy.into()];
                    self.set_position(now, [ne[0], ne[1]], vel, p.time_boot_ms);
                    self.telemetry.source = PositionSource::LocalAboutOrigin;
                }
                _ => self.positions_dropped += 1,
            },
            MavMessage::GLOBAL_POSITION_INT(p) => match self.datum {
                Some(datum) if p.lat != 0 || p.lon != 0 => {
                    let ne = LocalFrame::new(datum).to_ned_surface_e7(p.lat, p.lon);
                    let vel = [f64::from(p.vx) / 100.0, f64::from(p.vy) / 100.0];
                    self.set_position(now, ne, vel, p.time_boot_ms);
                    self.telemetry.source = PositionSource::Global;
                }
                _ => self.positions_dropped += 1,
            },
            MavMessage::ATTITUDE(a) => {
                self.telemetry.psi = a.yaw.into();
                self.telemetry.r = a.yawspeed.into();
                self.telemetry.has_attitude = true;
                self.telemetry.attitude_at = Some(now);
            }
            MavMessage::GPS_RAW_INT(g) => self.gps_fix = Some(g.fix_type),
            // a booting ArduPilot answers before its setup has set every default (RC1_DZ and
            // RC3_DZ read 0 there, 30 once its RC input is set up): not kept, asked again
            MavMessage::PARAM_VALUE(v) if v.param_value.is_finite() && !self.booting() => {
                let name = crate::sitl::params::param_name(&v.param_id);
                self.params.insert(name, f64::from(v.param_value));
            }
            MavMessage::EKF_STATUS_REPORT(e) => self.ekf_flags = Some(e.flags),
            MavMessage::GPS_GLOBAL_ORIGIN(o) => {
                self.origin = Some(Geodetic::from_e7(o.latitude, o.longitude, o.altitude));
            }
            MavMessage::MISSION_CURRENT(c) => {
                self.mission_current = Some(c.seq);
                self.mission_total = Some(c.total);
            }
            MavMessage::HOME_POSITION(h) => {
                self.home = Some(Geodetic::from_e7(h.latitude, h.longitude, h.altitude));
            }
            MavMessage::MISSION_ITEM_REACHED(r) => {
                self.reached = Some(self.reached.map_or(r.seq, |s| s.max(r.seq)));
            }
            MavMessage::STATUSTEXT(s) => {
                let text = String::from_utf8_lossy(&s.text[..])
                    .trim_end_matches('\0')
                    .to_string();
                if text.to_ascii_lowercase().contains("collision") {
                    self.collision_reported = true;
                }
                self.statustexts.push((s.severity as u8, text));
            }
            _ => {}
        }
        false
    }

    /// Forgets per-session vehicle state (after a restart of the vehicle).
    pub fn reset_mission_state(&mut self) {
        self.mission_current = None;
        self.mission_total = None;
        self.reached = None;
        // a restarted vehicle sets a new EKF origin
        self.origin = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{MavState, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA};

    fn hb(autopilot: MavAutopilot, mavtype: MavType, armed: bool) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: mode::AUTO,
            mavtype,
            autopilot,
            base_mode: if armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                    | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            } else {
                MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            },
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn hdr(sys: u32) -> MavHeader {
        MavHeader {
            system_id: sys,
            component_id: 1,
            sequence: 0,
        }
    }

    #[test]
    fn identity_link_state_and_filtering() {
        let mut v = VehicleView::default();
        let s = Duration::from_secs;
        assert_eq!(v.link(s(0)), LinkState::Waiting);
        // a GCS heartbeat does not make a vehicle
        assert!(!v.on_message(
            s(0),
            &hdr(255),
            &hb(
                MavAutopilot::MAV_AUTOPILOT_INVALID,
                MavType::MAV_TYPE_GCS,
                false
            )
        ));
        assert!(v.identity.is_none());
        assert!(v.on_message(
            s(1),
            &hdr(1),
            &hb(
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                MavType::MAV_TYPE_SURFACE_BOAT,
                true
            )
        ));
        let id = v.identity.unwrap();
        assert!(id.has_home_slot());
        assert!(v.armed);
        assert_eq!(v.custom_mode, mode::AUTO);
        // the last heartbeat at 1 s: up until LINK_TIMEOUT after it
        assert_eq!(
            v.link(s(1) + LINK_TIMEOUT - Duration::from_millis(1)),
            LinkState::Up
        );
        assert_eq!(v.link(s(1) + LINK_TIMEOUT), LinkState::Lost);
        // other systems ignored
        let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            x: 3.0,
            y: 4.0,
            ..Default::default()
        });
        v.on_message(s(2), &hdr(7), &pos);
        assert!(!v.telemetry.has_position);
        // a local position means nothing without the origin it is about
        v.on_message(s(2), &hdr(1), &pos);
        assert!(!v.telemetry.has_position);
        let home = Geodetic::new(47.0, 8.0, 400.0).unwrap();
        v.set_datum(home);
        v.on_message(s(2), &hdr(1), &pos);
        assert!(!v.telemetry.has_position);
        assert_eq!(v.positions_dropped, 2);
        // an origin 10 m north of the datum: (3, 4) about it is (13, 4) about the datum
        let origin = LocalFrame::new(home).to_geodetic([10.0, 0.0, 0.0]);
        let o = MavMessage::GPS_GLOBAL_ORIGIN(
            mavlink::dialects::ardupilotmega::GPS_GLOBAL_ORIGIN_DATA {
                latitude: origin.lat_e7(),
                longitude: origin.lon_e7(),
                altitude: origin.alt_mm(),
                time_usec: 0,
            },
        );
        v.on_message(s(2), &hdr(1), &o);
        v.on_message(s(2), &hdr(1), &pos);
        let t = v.telemetry;
        assert!(
            (t.x - 13.0).abs() < 0.02 && (t.y - 4.0).abs() < 0.02,
            "{t:?}"
        );
        assert_eq!(t.source, PositionSource::LocalAboutOrigin);
        // GLOBAL_POSITION_INT at 0, 0 is "no position yet"
        let zero = MavMessage::GLOBAL_POSITION_INT(Default::default());
        v.on_message(s(3), &hdr(1), &zero);
        assert_eq!(v.telemetry.source, PositionSource::LocalAboutOrigin);
    }

    #[test]
    fn px4_has_no_home_slot_and_body_velocity_rotates() {
        let id = Identity {
            system_id: 1,
            component_id: 1,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            mavtype: MavType::MAV_TYPE_SURFACE_BOAT,
        };
        assert!(!id.has_home_slot());
        let t = Telemetry {
            vx: 0.0,
            vy: 2.0,
            psi: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        let (u, v) = t.body_velocity();
        assert!(
            (u - 2.0).abs() < 1e-12 && v.abs() < 1e-12,
            "heading east, moving east"
        );
    }
}
