//! The simulated boat as a pure, steppable state machine: modes, arming, commands, thruster
//! inputs, mission following, collisions and telemetry. No sockets and no clocks: the server
//! feeds it messages and time ([`Vehicle::handle`], [`Vehicle::step`],
//! [`Vehicle::due_telemetry`]) and sends what it returns.
//!
//! It behaves like ArduPilot Rover in its boat frame where a ground station can tell:
//! HEARTBEAT type SURFACE_BOAT, autopilot ARDUPILOTMEGA, Rover custom modes, COMMAND_ACK for
//! every command, seq 0 of the mission is home, MISSION_CURRENT and MISSION_ITEM_REACHED.
//! Thrusters (1 centre, 2 port, 3 starboard; eq 13) take, in MANUAL and GUIDED:
//! SET_ACTUATOR_CONTROL_TARGET (group 0, controls 0..2 in [-1, 1] of each thruster's limit)
//! and MAV_CMD_DO_SET_ACTUATOR (param1..3), which win over RC_CHANNELS_OVERRIDE (ch1 steering,
//! ch3 throttle, PWM 1100..1900 about 1500). Direct inputs expire after
//! [`VehicleConfig::actuator_timeout`] and [`VehicleConfig::rc_timeout`] of wall time; then the
//! thrusters go back to neutral.

// Ground stations still send the superseded request commands (GET_HOME_POSITION, ...).
#![allow(deprecated)]

use std::time::Duration;

use super::boot::{ekf_status_flags, BootConfig, BootPhase};
use super::harbour::Harbour;
use super::mission::{self, MissionConfig, MissionEvent, MissionServer, Partner};
use super::params::{self, ParamTable};
use super::plant::{self, VesselParams, VesselState};
use super::telemetry::{can_send, ids, IntervalResult, Scheduler, ARDUPILOT_STREAMS};
use crate::gcs::corner::{blend, WpNav};
use crate::geo::{Geodetic, LocalFrame};
use crate::link::dialect::*;
use crate::link::frame::{self, statustext_chunks, RawMessage};
use crate::link::Message;

/// Rover custom modes (HEARTBEAT.custom_mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Thrusters from the pilot or a companion (RC override, actuator commands).
    Manual,
    /// Thrusters off; the boat coasts to a stop.
    Hold,
    /// Follow the uploaded mission.
    Auto,
    /// Return to home, then hold.
    Rtl,
    /// Go to a point set by SET_POSITION_TARGET_* or MAV_CMD_DO_REPOSITION; without one, direct
    /// thruster commands are honoured as in MANUAL.
    Guided,
}

impl Mode {
    /// The Rover custom mode number.
    pub fn number(self) -> u32 {
        match self {
            Mode::Manual => 0,
            Mode::Hold => 4,
            Mode::Auto => 10,
            Mode::Rtl => 11,
            Mode::Guided => 15,
        }
    }

    /// From a Rover custom mode number (the supported ones).
    pub fn from_number(n: u32) -> Option<Mode> {
        Some(match n {
            0 => Mode::Manual,
            4 => Mode::Hold,
            10 => Mode::Auto,
            11 => Mode::Rtl,
            15 => Mode::Guided,
            _ => return None,
        })
    }

    /// The name ground stations show.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Manual => "MANUAL",
            Mode::Hold => "HOLD",
            Mode::Auto => "AUTO",
            Mode::Rtl => "RTL",
            Mode::Guided => "GUIDED",
        }
    }
}

/// Something the boat can run into, in the local NED frame.
pub trait Obstacles: std::fmt::Debug + Send {
    /// The label of an obstacle that contains the point `p` (NED, m), if any.
    fn hit(&self, p: [f64; 3]) -> Option<String>;

    /// Distance from `p` (NED, m) to the nearest obstacle surface, m, where known.
    fn clearance(&self, _p: [f64; 3]) -> Option<f64> {
        None
    }
}

/// The scenario's superquadric obstacles (eq 56): the boat's centre is inside where `F < 1`.
#[derive(Debug, Clone)]
pub struct Superquadrics(pub Vec<rescue_core::obstacle::Superquadric>);

impl Obstacles for Superquadrics {
    fn hit(&self, p: [f64; 3]) -> Option<String> {
        let p = rescue_core::Vec3::from(p);
        self.0
            .iter()
            .enumerate()
            .find(|(_, o)| o.value(&p) < 1.0)
            .map(|(i, o)| {
                if o.label.is_empty() {
                    format!("obstacle {i}")
                } else {
                    format!("obstacle {i} ({})", o.label)
                }
            })
    }

    fn clearance(&self, p: [f64; 3]) -> Option<f64> {
        Some(rescue_core::metrics::clearance(
            &self.0,
            &rescue_core::Vec3::from(p),
            &mut Vec::new(),
        ))
    }
}

/// Settings of the simulated boat.
#[derive(Debug, Clone)]
pub struct VehicleConfig {
    /// MAVLink system id.
    pub system_id: u8,
    /// MAVLink component id (1: autopilot).
    pub component_id: u8,
    /// The vessel model.
    pub params: VesselParams,
    /// Home, the origin of the local NED frame.
    pub home: Geodetic,
    /// Water current, NED m/s.
    pub current_ned: [f64; 2],
    /// Waypoint acceptance radius (WP_RADIUS), m.
    pub wp_radius: f64,
    /// Cruise speed in AUTO, GUIDED, RTL (WP_SPEED), m/s.
    pub wp_speed: f64,
    /// Gains of the core's safe tracking law in AUTO, GUIDED and RTL
    /// ([`plant::autopilot_gains`], [`plant::Follower`]: along the legs ahead, largest lookahead
    /// Δ = 2 m). Its `speed` is not used: the cruise speed is [`Self::wp_speed`].
    pub guidance: plant::GuidanceGains,
    /// RC override falls back to neutral after this long without a refresh (wall time).
    pub rc_timeout: Duration,
    /// Actuator commands fall back to zero after this long without a refresh (wall time).
    pub actuator_timeout: Duration,
    /// Physics step, s of simulated time.
    pub dt: f64,
    /// Mission protocol settings.
    pub mission: MissionConfig,
    /// Simulated seconds after boot before the position estimate is ready: until then GPS
    /// reports no fix and arming, AUTO, GUIDED and RTL are refused with
    /// TEMPORARILY_REJECTED, as an ArduPilot SITL refuses AUTO for its first ~40 s.
    pub ekf_delay: f64,
    /// The boot phase ([`super::boot`]): [`BootConfig::quick`] here (a pure state machine ready
    /// at once); `rescue sitl` and the in-process harness use the strict
    /// [`BootConfig::ardupilot`] unless told `--quick-boot`.
    pub boot: BootConfig,
    /// How RC override reaches the thrusters (SERVO1/SERVO3_FUNCTION).
    pub steering: Steering,
}

/// How an ArduPilot Rover's MANUAL mode turns RC steering (ch1) and throttle (ch3) into
/// outputs, told apart by the servo functions it announces (SERVO1_FUNCTION, SERVO3_FUNCTION).
/// Either way the steering reaches the side pair's differential; whether it is turned round
/// while the throttle is negative follows ArduPilot
/// ([`crate::gcs::session::mirrors_when_reversing`], with the boat's PILOT_STEER_TYPE).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Steering {
    /// Skid steering (73 throttle left, 74 throttle right, the rover-skid frame): throttle
    /// and steering mixed into the motors, the steering mirrored while the throttle is
    /// negative (PILOT_STEER_TYPE 0: "reversed when backing up"), also when the boat still
    /// moves ahead, braking.
    #[default]
    Skid,
    /// Regular steering (26 ground steering, 70 throttle; ArduPilot's motorboat): the
    /// steering goes to a rudder as sent (ArduPilot's mirrorings of the pilot input and of
    /// its regular output cancel).
    Regular,
}

impl Steering {
    /// SERVO1_FUNCTION and SERVO3_FUNCTION of this frame.
    pub fn servo_functions(self) -> [f64; 2] {
        match self {
            Steering::Skid => [73.0, 74.0],
            Steering::Regular => [26.0, 70.0],
        }
    }
}

impl VehicleConfig {
    /// Defaults for the Otter model at `home`.
    pub fn new(home: Geodetic) -> Self {
        Self {
            system_id: 1,
            component_id: 1,
            params: VesselParams::otter(),
            home,
            current_ned: [0.0, 0.0],
            wp_radius: 2.0,
            wp_speed: 2.0,
            guidance: plant::autopilot_gains(2.0),
            rc_timeout: Duration::from_secs(3),
            actuator_timeout: Duration::from_secs(1),
            dt: 0.01,
            mission: MissionConfig::default(),
            ekf_delay: 0.0,
            boot: BootConfig::quick(),
            steering: Steering::Skid,
        }
    }
}

/// What the autopilot's [`plant::Follower`] follows.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Following {
    /// The mission's legs from where AUTO (re)started; kept while its items are reached in
    /// order, dropped when the mission, the current item or the mode change.
    Mission,
    /// One leg, from → to (GUIDED, RTL).
    Leg([f64; 2], [f64; 2]),
}

/// The polyline `points` (legs flown at `speeds`) with each inner corner replaced by the
/// target path ArduPilot's waypoint navigation blends round it ([`crate::gcs::corner::blend`]
/// with the boat's `WP_*`, `TURN_RADIUS`, `ATC_*` parameters and the mission's speeds); a blend
/// that would
/// overlap the one before on a short leg is left out (the corner kept).
fn blended(nav: &WpNav, points: &[[f64; 2]], speeds: &[f64]) -> Vec<[f64; 2]> {
    let mut out = vec![points[0]];
    let mut used = 0.0; // length of the leg into this corner taken by the blend before
    for k in 1..points.len() {
        let (a, b) = (points[k - 1], points[k]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let Some(&c) = points.get(k + 1) else {
            out.push(b);
            break;
        };
        let v_in = speeds.get(k - 1).copied().unwrap_or(nav.speed);
        let v_out = speeds.get(k).copied().unwrap_or(v_in);
        let curve = blend(nav, a, b, c, v_in, v_out);
        let reach =
            |p: Option<&[f64; 2]>, q: [f64; 2]| p.map_or(0.0, |p| (p[0] - q[0]).hypot(p[1] - q[1]));
        let before = reach(curve.first(), b);
        if curve.is_empty() || before + used > len {
            out.push(b);
            used = 0.0;
        } else {
            used = reach(curve.last(), b);
            out.extend(curve);
        }
    }
    out
}

/// Whether `command` is a navigation item the autopilot drives to.
fn has_position_nav(command: MavCmd) -> bool {
    matches!(
        command,
        MavCmd::MAV_CMD_NAV_WAYPOINT
            | MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH
            | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
            | MavCmd::MAV_CMD_NAV_LOITER_TIME
    )
}

/// HEARTBEAT.custom_mode while an ArduPilot Rover initialises.
pub const INITIALISING: u32 = 16;

/// The most thrusters a boat may have (SET_ACTUATOR_CONTROL_TARGET carries 8 controls).
pub const MAX_THRUSTERS: usize = 8;

/// Thruster levels in [-1, 1] of each thruster's limit; entries past the layout's count are 0.
type Levels = [f64; MAX_THRUSTERS];
const ZERO: Levels = [0.0; MAX_THRUSTERS];

#[derive(Debug, Clone, Copy, PartialEq)]
struct Timed<T> {
    value: T,
    at_wall: Duration,
}

/// The state of mission execution.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AutoState {
    /// The current item's seq (0 = none started yet).
    current: u16,
    /// Where the current leg starts (local NED), m.
    leg_start: [f64; 2],
    /// Holding at a reached waypoint until this simulated time, s.
    hold_until: Option<f64>,
    /// All items done.
    complete: bool,
    /// Any item started since the upload.
    started: bool,
    /// AUTO has just (re)started and no navigation item runs yet: a boat loiters then, and a
    /// `DO_CHANGE_SPEED` sets the loiter's speed, not the mission's (ArduPilot Rover).
    loitering: bool,
}

/// The simulated boat.
#[derive(Debug)]
pub struct Vehicle {
    cfg: VehicleConfig,
    frame: LocalFrame,
    state: VesselState,
    thrust_levels: Levels,
    thrusters: usize,
    allocator: plant::Allocator,
    mode: Mode,
    armed: bool,
    sim_time: f64,
    mission: MissionServer,
    auto: AutoState,
    telemetry: Scheduler,
    params: ParamTable,
    rc: Option<Timed<(f64, f64)>>,
    actuators: Option<Timed<Levels>>,
    guided_target: Option<[f64; 2]>,
    /// The path follower of the legs being flown, and what it follows.
    follower: Option<(Following, plant::Follower)>,
    obstacles: Option<Box<dyn Obstacles>>,
    /// A moving scenario's traffic, person and current ([`super::harbour`]).
    harbour: Option<Harbour>,
    collided: Option<String>,
    outbox: Vec<Message>,
    log: Vec<String>,
    distance_travelled: f64,
    min_clearance: Option<f64>,
    boot: BootState,
    statustext_id: u16,
}

/// What the boot phase has set so far (see [`super::boot`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct BootState {
    /// Home (HOME_POSITION, the mission's seq 0, RTL's target): local NED about the `--home`
    /// point, and geodetic. Set where the boat is at [`BootConfig::home_s`].
    home: Option<([f64; 2], Geodetic)>,
    /// EKF origin (GPS_GLOBAL_ORIGIN; LOCAL_POSITION_NED is about it), likewise, set where the
    /// boat is at [`BootConfig::origin_s`].
    origin: Option<([f64; 2], Geodetic)>,
    /// The last phase seen by [`Vehicle::step`] (transitions send their messages once).
    phase: BootPhase,
}

/// An RC pulse (1100-1900 µs about 1500) as -1..1 with ArduPilot's dead zone `dz` µs about the
/// trim (`RCn_DZ`, 30 on Rover's steering and throttle): `RC_Channel::pwm_to_angle_dz` maps
/// `trim + dz .. max` onto `0 .. 1`, and a pulse within `dz` of the trim to 0.
fn pwm_to_unit(pwm: u16, dz: f64) -> f64 {
    let d = f64::from(pwm) - 1500.0;
    let dz = dz.clamp(0.0, 399.0);
    if d.abs() <= dz {
        return 0.0;
    }
    (d.signum() * (d.abs() - dz) / (400.0 - dz)).clamp(-1.0, 1.0)
}

/// The custom mode number of DO_SET_MODE's param1 (base mode) and param2 (custom mode): the
/// base mode must have MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, the custom mode must be a whole
/// number in u32 (NaN, -1 or 2.5 are refused, never read as 0 = MANUAL).
pub fn mode_params(base: f32, custom: f32) -> Result<u32, String> {
    let whole = |v: f32| v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f32;
    if !whole(base) || (base as u32) & 1 == 0 {
        return Err(format!("base mode {base} has no custom mode flag"));
    }
    if !whole(custom) {
        return Err(format!("mode {custom} is not a mode number"));
    }
    Ok(custom as u32)
}

impl Vehicle {
    /// A disarmed boat in HOLD at `start` (local NED about `cfg.home`). Fails when the vessel's
    /// thrusters cannot be allocated (or there are more than [`MAX_THRUSTERS`]).
    pub fn new(cfg: VehicleConfig, start: VesselState) -> Result<Self, rescue_core::Error> {
        cfg.params.validate(&cfg.params.name)?;
        cfg.guidance.validate()?;
        let thrusters = cfg.params.thrusters.len();
        if thrusters > MAX_THRUSTERS {
            return Err(rescue_core::Error::Invalid {
                what: format!("vessel {} thrusters", cfg.params.name),
                message: format!(
                    "{thrusters} thrusters; the simulated boat drives at most {MAX_THRUSTERS}"
                ),
            });
        }
        let allocator = plant::Allocator::new(
            &cfg.params.thrusters,
            rescue_core::allocation::DEFAULT_EPSILON,
        )?;
        cfg.boot
            .validate()
            .map_err(|message| rescue_core::Error::Invalid {
                what: "boot phase".into(),
                message,
            })?;
        let frame = LocalFrame::new(cfg.home);
        let quick = cfg.boot.is_quick();
        let at_home = ([0.0, 0.0], cfg.home);
        let boot = BootState {
            home: quick.then_some(at_home),
            origin: quick.then_some(at_home),
            phase: if quick {
                BootPhase::Ready
            } else {
                BootPhase::Calibrating
            },
        };
        let telemetry = if cfg.boot.ardupilot_rates {
            Scheduler::with_streams(ARDUPILOT_STREAMS)
        } else {
            Scheduler::new()
        };
        let mut params = ParamTable::rover_boat(
            cfg.system_id,
            cfg.wp_radius,
            cfg.wp_speed,
            cfg.rc_timeout.as_secs_f64(),
        );
        let [f1, f3] = cfg.steering.servo_functions();
        params.set_by_name("SERVO1_FUNCTION", f1);
        params.set_by_name("SERVO3_FUNCTION", f3);
        let mission = MissionServer::new(
            MissionConfig {
                system_id: cfg.system_id,
                component_id: cfg.component_id,
                ..cfg.mission
            },
            cfg.home.lat_e7(),
            cfg.home.lon_e7(),
            cfg.home.alt_m as f32,
        );
        Ok(Self {
            frame,
            state: start,
            thrust_levels: ZERO,
            thrusters,
            allocator,
            mode: Mode::Hold,
            armed: false,
            sim_time: 0.0,
            mission,
            auto: AutoState {
                current: 0,
                leg_start: [start.eta[0], start.eta[1]],
                hold_until: None,
                complete: false,
                started: false,
                loitering: false,
            },
            telemetry,
            params,
            rc: None,
            actuators: None,
            guided_target: None,
            follower: None,
            obstacles: None,
            harbour: None,
            collided: None,
            outbox: Vec::new(),
            log: Vec::new(),
            distance_travelled: 0.0,
            min_clearance: None,
            boot,
            statustext_id: 0,
            cfg,
        })
    }

    /// Sets what the boat can collide with.
    pub fn set_obstacles(&mut self, obstacles: Box<dyn Obstacles>) {
        self.obstacles = Some(obstacles);
    }

    /// Sets the moving harbour around the boat: its traffic collides with the boat and is
    /// published as AIS, its current carries the boat, its clock starts at the first arming.
    pub fn set_harbour(&mut self, harbour: Harbour) {
        self.harbour = Some(harbour);
    }

    /// The moving harbour, if there is one.
    pub fn harbour(&self) -> Option<&Harbour> {
        self.harbour.as_ref()
    }

    /// The vessel state (local NED about home).
    pub fn state(&self) -> &VesselState {
        &self.state
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the thrusters are armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Simulated time since start, s.
    pub fn sim_time(&self) -> f64 {
        self.sim_time
    }

    /// The mission store.
    pub fn mission(&self) -> &MissionServer {
        &self.mission
    }

    /// The current mission item (0 before the mission starts) and whether all are done.
    pub fn mission_progress(&self) -> (u16, bool) {
        (self.auto.current, self.auto.complete)
    }

    /// The obstacle the boat hit, if it did.
    pub fn collision(&self) -> Option<&str> {
        self.collided.as_deref()
    }

    /// Thruster levels in [-1, 1] of each thruster's limit, as applied now.
    pub fn thrust_levels(&self) -> &[f64] {
        &self.thrust_levels[..self.thrusters]
    }

    /// Distance travelled through the water, m.
    pub fn distance_travelled(&self) -> f64 {
        self.distance_travelled
    }

    /// The least clearance of the boat's centre from the obstacles so far, m, taken after every
    /// physics step (`None` without obstacles that know their distance).
    pub fn min_clearance(&self) -> Option<f64> {
        self.min_clearance
    }

    /// The local frame.
    pub fn frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// Human-readable events since the last call (mode changes, arming, uploads, ...).
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }

    /// A STATUSTEXT to every ground station (in MAVLink 2 chunks when longer than 50
    /// characters) and a log line.
    fn say(&mut self, severity: MavSeverity, text: String) {
        self.statustext_id = self.statustext_id.wrapping_add(1).max(1);
        self.outbox
            .extend(statustext_chunks(severity, &text, self.statustext_id));
        self.log.push(text);
    }

    fn sim_duration(&self) -> Duration {
        Duration::from_secs_f64(self.sim_time.max(0.0))
    }

    fn time_boot_ms(&self) -> u32 {
        (self.sim_time * 1000.0) as u32
    }

    fn targets_us(&self, system: u8, component: u8) -> bool {
        (system == 0 || system == self.cfg.system_id)
            && (component == 0 || component == self.cfg.component_id)
    }

    // ---------------------------------------------------------------- inputs

    /// Handles one incoming message from `from` at wall time `now_wall`; returns what to send.
    pub fn handle(&mut self, now_wall: Duration, from: Partner, msg: &Message) -> Vec<Message> {
        if let Some(out) = self.refuse_while_booting(from, msg) {
            return out;
        }
        let reply = self.mission.handle(now_wall, from, msg);
        let mut out = reply.messages;
        if let Some(ev) = reply.event {
            self.on_mission_event(ev);
        }
        match msg {
            Message::COMMAND_LONG(c) if self.targets_us(c.target_system, c.target_component) => {
                let params = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                let result = self.command(now_wall, c.command, params, None, &mut out);
                out.push(self.ack(c.command, result, from));
            }
            Message::COMMAND_INT(c) if self.targets_us(c.target_system, c.target_component) => {
                let params = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                let result = self.command(now_wall, c.command, params, Some((c.x, c.y)), &mut out);
                out.push(self.ack(c.command, result, from));
            }
            Message::SET_MODE(m) if m.target_system == self.cfg.system_id => {
                let _ = self.set_mode_number(m.custom_mode);
            }
            Message::MISSION_SET_CURRENT(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                let moved = self.set_current(m.seq);
                out.extend(moved.then(|| self.mission_current()));
            }
            Message::RC_CHANNELS_OVERRIDE(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                self.rc_override(now_wall, m.chan1_raw, m.chan3_raw);
            }
            Message::SET_ACTUATOR_CONTROL_TARGET(m)
                if self.targets_us(m.target_system, m.target_component) && m.group_mlx == 0 =>
            {
                let c = m.controls;
                if c[..self.thrusters].iter().all(|v| v.is_finite()) {
                    let mut value = ZERO;
                    for i in 0..self.thrusters {
                        value[i] = f64::from(c[i]).clamp(-1.0, 1.0);
                    }
                    self.actuators = Some(Timed {
                        value,
                        at_wall: now_wall,
                    });
                }
            }
            Message::SET_POSITION_TARGET_LOCAL_NED(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                let offset = |x: f32, y: f32| [f64::from(x), f64::from(y)];
                let here = [self.state.eta[0], self.state.eta[1]];
                let (s, c) = self.state.eta[2].sin_cos();
                let target = match m.coordinate_frame {
                    // about the EKF origin, as LOCAL_POSITION_NED
                    MavFrame::MAV_FRAME_LOCAL_NED => self.boot.origin.map(|o| {
                        let d = offset(m.x, m.y);
                        [o.0[0] + d[0], o.0[1] + d[1]]
                    }),
                    MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
                        let d = offset(m.x, m.y);
                        Some([here[0] + d[0], here[1] + d[1]])
                    }
                    MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => {
                        let d = offset(m.x, m.y);
                        Some([here[0] + c * d[0] - s * d[1], here[1] + s * d[0] + c * d[1]])
                    }
                    _ => None,
                };
                self.position_target(
                    "SET_POSITION_TARGET_LOCAL_NED",
                    m.type_mask.bits(),
                    target.filter(|t| t[0].is_finite() && t[1].is_finite()),
                );
            }
            Message::SET_POSITION_TARGET_GLOBAL_INT(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                let global = matches!(
                    m.coordinate_frame,
                    MavFrame::MAV_FRAME_GLOBAL
                        | MavFrame::MAV_FRAME_GLOBAL_INT
                        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
                        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT
                        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
                );
                // ArduPilot's check_latlng: |lat| ≤ 90°, |lon| ≤ 180°
                let valid = m.lat_int.unsigned_abs() <= 900_000_000
                    && m.lon_int.unsigned_abs() <= 1_800_000_000;
                let target = valid.then(|| self.frame.to_ned_surface_e7(m.lat_int, m.lon_int));
                if global {
                    self.position_target(
                        "SET_POSITION_TARGET_GLOBAL_INT",
                        m.type_mask.bits(),
                        target,
                    );
                }
            }
            Message::PARAM_REQUEST_LIST(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                out.extend((0..self.params.len()).filter_map(|i| self.param_message(i)));
            }
            Message::PARAM_REQUEST_READ(m)
                if self.targets_us(m.target_system, m.target_component) =>
            {
                // an unknown name or index gets no answer, as from ArduPilot
                let idx = if m.param_index >= 0 {
                    Some(m.param_index as usize)
                } else {
                    self.params.index(&params::param_name(&m.param_id))
                };
                out.extend(idx.and_then(|i| self.param_message(i)));
            }
            Message::PARAM_SET(m) if self.targets_us(m.target_system, m.target_component) => {
                out.extend(self.param_set(&params::param_name(&m.param_id), m.param_value));
            }
            _ => {}
        }
        out.append(&mut self.outbox);
        out
    }

    /// A GUIDED position target, read as ArduPilot Rover reads SET_POSITION_TARGET_*: nothing
    /// outside GUIDED; `type_mask` with any of the position bits (x, y, z: 0x7) set means "no
    /// position" (so a target that ignores only z is not a position target); one without any
    /// acceleration-ignore bit (0x1C0) is refused with "Ignoring …; set ACC_IGNORE in mask";
    /// `target` is `None` for a position Rover would refuse (latitude or longitude out of range,
    /// a local frame before the EKF origin is set). Velocity, heading and turn-rate targets are
    /// not flown by this boat.
    fn position_target(&mut self, what: &str, type_mask: u16, target: Option<[f64; 2]>) {
        if self.mode != Mode::Guided {
            return;
        }
        let pos_ignore = type_mask & 0x7 != 0;
        let acc_ignore = type_mask & 0x1C0 != 0;
        if !pos_ignore && target.is_none() {
            return;
        }
        if !acc_ignore {
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Ignoring {what}; set ACC_IGNORE in mask"),
            );
            return;
        }
        if pos_ignore {
            self.log
                .push(format!("{what} without a position: not flown by this boat"));
            return;
        }
        if let Some(t) = target {
            self.guided_target = Some(t);
            self.auto.leg_start = [self.state.eta[0], self.state.eta[1]];
        }
    }

    fn ack(&self, command: MavCmd, result: MavResult, to: Partner) -> Message {
        Message::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: to.0,
            target_component: to.1,
        })
    }

    fn rc_override(&mut self, now_wall: Duration, ch1: u16, ch3: u16) {
        // 0 releases the channel, 65535 (and 0 in MAVLink 1's meaning) leaves it unchanged
        let prev = self.rc.map(|t| t.value).unwrap_or((0.0, 0.0));
        let dz = |n: &str| self.params.value(n).unwrap_or(0.0);
        let steer = match ch1 {
            0 => 0.0,
            u16::MAX => prev.0,
            p => pwm_to_unit(p, dz("RC1_DZ")),
        };
        let throttle = match ch3 {
            0 => 0.0,
            u16::MAX => prev.1,
            p => pwm_to_unit(p, dz("RC3_DZ")),
        };
        if ch1 == 0 && ch3 == 0 {
            self.rc = None;
        } else {
            self.rc = Some(Timed {
                value: (steer, throttle),
                at_wall: now_wall,
            });
        }
    }

    fn on_mission_event(&mut self, ev: MissionEvent) {
        self.follower = None;
        match ev {
            MissionEvent::Replaced { count } => {
                self.auto = AutoState {
                    current: 0,
                    leg_start: [self.state.eta[0], self.state.eta[1]],
                    hold_until: None,
                    complete: false,
                    started: false,
                    loitering: false,
                };
                self.say(
                    MavSeverity::MAV_SEVERITY_INFO,
                    format!("Mission: {} items received", count.saturating_sub(1)),
                );
                if self.mode == Mode::Auto {
                    self.start_mission(1);
                }
            }
            MissionEvent::Cleared => {
                self.auto.current = 0;
                self.auto.complete = false;
                self.auto.started = false;
                self.say(MavSeverity::MAV_SEVERITY_INFO, "Mission cleared".into());
                if self.mode == Mode::Auto {
                    self.set_mode(Mode::Hold);
                }
            }
            MissionEvent::UploadCancelled => self.say(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Mission upload cancelled".into(),
            ),
        }
    }

    fn set_mode(&mut self, mode: Mode) {
        if mode != self.mode {
            self.follower = None;
            self.mode = mode;
            self.log.push(format!("mode {}", mode.name()));
        }
        if mode != Mode::Guided {
            self.guided_target = None;
        }
        if matches!(mode, Mode::Guided | Mode::Rtl) {
            self.auto.leg_start = [self.state.eta[0], self.state.eta[1]];
        }
    }

    /// Switches mode; AUTO needs a mission.
    /// Whether the position estimate is ready (see [`VehicleConfig::ekf_delay`]).
    pub fn position_ready(&self) -> bool {
        self.sim_time >= self.cfg.ekf_delay
    }

    fn not_ready(&mut self, what: &str) -> MavResult {
        self.say(
            MavSeverity::MAV_SEVERITY_WARNING,
            format!("{what}: waiting for position estimate"),
        );
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    }

    fn set_mode_number(&mut self, n: u32) -> MavResult {
        let Some(mode) = Mode::from_number(n) else {
            return MavResult::MAV_RESULT_UNSUPPORTED;
        };
        let phase = self.boot_phase();
        if phase == BootPhase::Calibrating
            || (matches!(mode, Mode::Auto | Mode::Guided | Mode::Rtl) && phase < BootPhase::Ready)
        {
            return self.boot_refusal("Flight mode change failed");
        }
        if let Some(label) = self.collided.clone() {
            if matches!(mode, Mode::Auto | Mode::Guided | Mode::Rtl) {
                self.say(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!(
                        "Flight mode change to {} failed: collided with {label}; reboot to clear",
                        mode.name()
                    ),
                );
                return MavResult::MAV_RESULT_FAILED;
            }
        }
        if matches!(mode, Mode::Auto | Mode::Guided | Mode::Rtl) && !self.position_ready() {
            return self.not_ready(mode.name());
        }
        if mode == Mode::Auto {
            if self.mission.total() == 0 {
                self.say(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    "AUTO refused: no mission".into(),
                );
                return MavResult::MAV_RESULT_FAILED;
            }
            let resume = if self.auto.current == 0 || self.auto.complete {
                1
            } else {
                self.auto.current
            };
            self.set_mode(Mode::Auto);
            self.start_mission(resume);
            return MavResult::MAV_RESULT_ACCEPTED;
        }
        self.set_mode(mode);
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn set_current(&mut self, seq: u16) -> bool {
        if seq == 0 || seq > self.mission.total() {
            return false;
        }
        self.start_mission(seq);
        true
    }

    fn start_mission(&mut self, seq: u16) {
        self.follower = None;
        self.auto.current = seq;
        self.auto.complete = false;
        self.auto.hold_until = None;
        self.auto.started = true;
        self.auto.leg_start = [self.state.eta[0], self.state.eta[1]];
        self.auto.loitering = true;
        self.skip_non_nav();
        self.auto.loitering = false;
    }

    /// Advances over items that are not navigation targets (DO_* commands are applied here).
    fn skip_non_nav(&mut self) {
        loop {
            let Some(item) = self
                .mission
                .items()
                .get(self.auto.current as usize)
                .cloned()
            else {
                if self.auto.started && !self.auto.complete {
                    self.auto.complete = true;
                    self.say(MavSeverity::MAV_SEVERITY_INFO, "Mission complete".into());
                }
                return;
            };
            match item.command {
                MavCmd::MAV_CMD_NAV_WAYPOINT
                | MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH
                | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
                | MavCmd::MAV_CMD_NAV_LOITER_TIME => return,
                MavCmd::MAV_CMD_DO_CHANGE_SPEED if item.param2 > 0.0 && item.param2.is_finite() => {
                    let v = f64::from(item.param2).min(5.0);
                    self.say(MavSeverity::MAV_SEVERITY_INFO, format!("speed: {v:.1} m/s"));
                    if self.auto.loitering {
                        self.auto.current += 1;
                        continue;
                    }
                    self.cfg.wp_speed = v;
                    // as ArduPilot: the leg under way takes the new speed at once
                    if let Some((Following::Mission, f)) = &self.follower {
                        let f =
                            f.with_speed(&self.cfg.params, &self.cfg.guidance, self.cfg.wp_speed);
                        self.follower = Some((Following::Mission, f));
                    }
                }
                _ => {}
            }
            self.auto.current += 1;
        }
    }

    fn command(
        &mut self,
        now_wall: Duration,
        command: MavCmd,
        p: [f32; 7],
        xy_int: Option<(i32, i32)>,
        out: &mut Vec<Message>,
    ) -> MavResult {
        use MavResult::*;
        if let Some(result) = self.collided_gate(command, &p) {
            return result;
        }
        match command {
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                if p[0] == 1.0 && self.sim_time < self.cfg.boot.arm_s {
                    self.boot_refusal("PreArm: Accels/Gyros inconsistent")
                } else if p[0] == 1.0 && !self.position_ready() {
                    self.not_ready("PreArm")
                } else if p[0] == 1.0 {
                    if !self.armed {
                        self.armed = true;
                        self.say(MavSeverity::MAV_SEVERITY_INFO, "Throttle armed".into());
                        if let Some(h) = self.harbour.as_mut().filter(|h| !h.started()) {
                            h.start(self.sim_time);
                            self.log.push(format!(
                                "harbour: scenario clock starts at {:.1} s",
                                self.sim_time
                            ));
                        }
                    }
                    MAV_RESULT_ACCEPTED
                } else if p[0] == 0.0 {
                    if self.armed {
                        self.armed = false;
                        self.say(MavSeverity::MAV_SEVERITY_INFO, "Throttle disarmed".into());
                    }
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_DO_SET_MODE => match mode_params(p[0], p[1]) {
                Ok(n) => self.set_mode_number(n),
                Err(why) => {
                    self.say(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("Mode change refused: {why}"),
                    );
                    MAV_RESULT_DENIED
                }
            },
            MavCmd::MAV_CMD_MISSION_START => {
                if self.boot_phase() < BootPhase::Ready {
                    return self.boot_refusal("Flight mode change failed");
                }
                if !self.position_ready() {
                    return self.not_ready("Mission start");
                }
                if self.mission.total() == 0 {
                    self.say(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Mission start refused: no mission".into(),
                    );
                    return MAV_RESULT_FAILED;
                }
                let first = (p[0] as u16).clamp(1, self.mission.total());
                self.set_mode(Mode::Auto);
                self.start_mission(first);
                MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT => {
                if self.set_current(p[0] as u16) {
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => self.set_mode_number(Mode::Rtl.number()),
            MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                if p[1] > 0.0 && p[1].is_finite() {
                    self.cfg.wp_speed = f64::from(p[1]).min(5.0);
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_DO_SET_ACTUATOR => {
                // NaN leaves a thruster as it is (if its last command is still fresh)
                let mut levels = self
                    .actuators
                    .filter(|t| now_wall.saturating_sub(t.at_wall) <= self.cfg.actuator_timeout)
                    .map(|t| t.value)
                    .unwrap_or(ZERO);
                if p[6] != 0.0 {
                    return MAV_RESULT_DENIED; // only actuator set 1 (index 0) exists
                }
                for (i, l) in levels.iter_mut().enumerate().take(self.thrusters.min(6)) {
                    if p[i].is_finite() {
                        *l = f64::from(p[i]).clamp(-1.0, 1.0);
                    }
                }
                self.actuators = Some(Timed {
                    value: levels,
                    at_wall: now_wall,
                });
                MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_DO_REPOSITION => {
                if self.boot_phase() < BootPhase::Ready {
                    return self.boot_refusal("Flight mode change failed");
                }
                if !self.position_ready() {
                    return self.not_ready("GUIDED");
                }
                let target = match xy_int {
                    Some((x, y)) => self.frame.to_ned_surface_e7(x, y),
                    None => {
                        let g = Geodetic {
                            lat_deg: f64::from(p[4]),
                            lon_deg: f64::from(p[5]),
                            alt_m: self.cfg.home.alt_m,
                        };
                        let n = self.frame.to_ned(&g);
                        [n[0], n[1]]
                    }
                };
                if !(target[0].is_finite() && target[1].is_finite()) {
                    return MAV_RESULT_DENIED;
                }
                self.set_mode(Mode::Guided);
                self.guided_target = Some(target);
                MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                match self
                    .telemetry
                    .set_interval(p[0] as u32, p[1], self.sim_duration())
                {
                    IntervalResult::Accepted => MAV_RESULT_ACCEPTED,
                    IntervalResult::Unsupported => MAV_RESULT_UNSUPPORTED,
                    IntervalResult::Denied => MAV_RESULT_DENIED,
                }
            }
            MavCmd::MAV_CMD_REQUEST_MESSAGE => match self.build(p[0] as u32) {
                Some(m) => {
                    out.push(m);
                    MAV_RESULT_ACCEPTED
                }
                // a message the boat has, but not yet (home, origin before they are set)
                None if can_send(p[0] as u32) => MAV_RESULT_FAILED,
                None => MAV_RESULT_UNSUPPORTED,
            },
            MavCmd::MAV_CMD_GET_HOME_POSITION => {
                out.extend(self.build(ids::HOME_POSITION));
                MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                out.extend(self.build(ids::AUTOPILOT_VERSION));
                MAV_RESULT_ACCEPTED
            }
            _ => MAV_RESULT_UNSUPPORTED,
        }
    }

    // ---------------------------------------------------------------- boot

    /// The boot phase now.
    pub fn boot_phase(&self) -> BootPhase {
        self.cfg.boot.phase(self.sim_time)
    }

    /// Home in local NED about the `--home` point (that point until home is set).
    pub fn home_ned(&self) -> [f64; 2] {
        self.boot.home.map_or([0.0, 0.0], |h| h.0)
    }

    /// The EKF origin (local NED about the `--home` point, geodetic), once set.
    pub fn ekf_origin(&self) -> Option<([f64; 2], Geodetic)> {
        self.boot.origin
    }

    fn boot_refusal(&mut self, text: &str) -> MavResult {
        self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text.to_string());
        MavResult::MAV_RESULT_FAILED
    }

    /// While the mission store is not up (calibrating), an upload is refused as ArduPilot
    /// refuses it: MISSION_ACK NO_SPACE and "Only 0 items are supported".
    fn refuse_while_booting(&mut self, from: Partner, msg: &Message) -> Option<Vec<Message>> {
        let Message::MISSION_COUNT(c) = msg else {
            return None;
        };
        if self.boot_phase() != BootPhase::Calibrating
            || c.count == 0
            || !self.targets_us(c.target_system, c.target_component)
        {
            return None;
        }
        self.say(
            MavSeverity::MAV_SEVERITY_WARNING,
            "Only 0 items are supported".into(),
        );
        let mut out = vec![Message::MISSION_ACK(MISSION_ACK_DATA {
            target_system: from.0,
            target_component: from.1,
            mavtype: MavMissionResult::MAV_MISSION_NO_SPACE,
            mission_type: c.mission_type,
            opaque_id: 0,
        })];
        out.append(&mut self.outbox);
        Some(out)
    }

    fn here(&self) -> ([f64; 2], Geodetic) {
        ([self.state.eta[0], self.state.eta[1]], self.position())
    }

    /// The boot's transitions, once each: home, origin, the EKF using GPS (streams reset).
    fn boot_step(&mut self) {
        let phase = self.boot_phase();
        if phase <= self.boot.phase {
            return;
        }
        self.boot.phase = phase;
        if phase >= BootPhase::Fix && self.boot.home.is_none() {
            let here = self.here();
            self.boot.home = Some(here);
            self.mission
                .set_home(here.1.lat_e7(), here.1.lon_e7(), here.1.alt_m as f32);
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                "GPS 1: detected u-blox".into(),
            );
            self.outbox.extend(self.build(ids::HOME_POSITION));
        }
        if phase >= BootPhase::Origin && self.boot.origin.is_none() {
            self.boot.origin = Some(self.here());
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                "EKF3 IMU0 origin set".into(),
            );
            self.outbox.extend(self.build(ids::GPS_GLOBAL_ORIGIN));
        }
        if phase == BootPhase::Ready {
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                "EKF3 IMU0 is using GPS".into(),
            );
            // the vehicle's streams start: intervals asked for while booting are forgotten
            self.telemetry.reset_to_defaults(self.sim_duration());
        }
    }

    /// The drift while booting (until the EKF origin is set), stopped short of an obstacle.
    fn boot_drift(&mut self, h: f64) {
        let d = self.cfg.boot.drift_ned;
        if self.armed || self.boot.origin.is_some() || (d[0] == 0.0 && d[1] == 0.0) {
            return;
        }
        let next = [self.state.eta[0] + d[0] * h, self.state.eta[1] + d[1] * h];
        let blocked = self
            .obstacles
            .as_ref()
            .is_some_and(|o| o.hit([next[0], next[1], 0.0]).is_some());
        if !blocked {
            self.state.eta[0] = next[0];
            self.state.eta[1] = next[1];
        }
    }

    /// After a collision the boat stays stopped until it is rebooted: arming and the moving
    /// modes are refused with the reason (as ArduPilot refuses with "Arm: ..."), and
    /// MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (param1 1 or 3, disarmed) clears the collision.
    /// Returns the result when this decides the command.
    fn collided_gate(&mut self, command: MavCmd, p: &[f32; 7]) -> Option<MavResult> {
        use MavResult::*;
        if command == MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN {
            if !(p[0] == 1.0 || p[0] == 3.0) {
                return Some(MAV_RESULT_UNSUPPORTED);
            }
            if self.armed {
                self.say(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    "Reboot refused: disarm first".into(),
                );
                return Some(MAV_RESULT_FAILED);
            }
            self.reboot();
            return Some(MAV_RESULT_ACCEPTED);
        }
        let label = self.collided.clone()?;
        let what = match command {
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM if p[0] == 1.0 => "Arm",
            MavCmd::MAV_CMD_MISSION_START => "Mission start",
            MavCmd::MAV_CMD_DO_REPOSITION => "GUIDED",
            _ => return None,
        };
        self.say(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            format!("{what}: collided with {label}; reboot to clear"),
        );
        Some(MAV_RESULT_FAILED)
    }

    /// What a reboot of the autopilot does to the simulated boat: the collision is cleared, the
    /// thrusters disarmed, HOLD, inputs dropped, the mission (kept) back at its start.
    fn reboot(&mut self) {
        self.say(MavSeverity::MAV_SEVERITY_INFO, "Rebooting".into());
        if let Some(label) = self.collided.take() {
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Collision with {label} cleared"),
            );
        }
        self.armed = false;
        self.set_mode(Mode::Hold);
        self.rc = None;
        self.actuators = None;
        self.follower = None;
        self.auto = AutoState {
            current: 0,
            leg_start: [self.state.eta[0], self.state.eta[1]],
            hold_until: None,
            complete: false,
            started: false,
            loitering: false,
        };
    }

    /// Answers a frame the dialect could not decode (an unknown enum value): a COMMAND_LONG or
    /// COMMAND_INT with a command id it does not know gets COMMAND_ACK UNSUPPORTED with that id
    /// (as ArduPilot answers any command it has no handler for); a mission item with an unknown
    /// frame or command gets the mission server's refusal. Returns typed and raw replies.
    pub fn handle_unparsed(
        &mut self,
        now_wall: Duration,
        from: Partner,
        raw: &RawMessage,
    ) -> (Vec<Message>, Vec<RawMessage>) {
        let mut out = Vec::new();
        let mut raw_out = Vec::new();
        match raw.msgid {
            frame::ids::COMMAND_LONG | frame::ids::COMMAND_INT => {
                // COMMAND_LONG: command u16 at 28, targets at 30, 31; COMMAND_INT: the same
                let (command, ts, tc) = (raw.u16_at(28), raw.u8_at(30), raw.u8_at(31));
                if self.targets_us(ts, tc) {
                    self.log.push(format!("command {command} unsupported"));
                    raw_out.push(RawMessage::command_ack(
                        command,
                        MavResult::MAV_RESULT_UNSUPPORTED,
                        from,
                    ));
                }
            }
            frame::ids::MISSION_ITEM | frame::ids::MISSION_ITEM_INT => {
                let reply = self.mission.handle_unparsed_item(now_wall, from, raw);
                out.extend(reply.messages);
                if let Some(ev) = reply.event {
                    self.on_mission_event(ev);
                }
            }
            _ => {}
        }
        out.append(&mut self.outbox);
        (out, raw_out)
    }

    // ---------------------------------------------------------------- parameters

    /// PARAM_VALUE of parameter `index` as the vehicle answers it now, to a PARAM_REQUEST_READ
    /// and a PARAM_REQUEST_LIST alike: as an ArduPilot Rover answers before its RC input is set
    /// up (measured: RC1_DZ and RC3_DZ read 0 while booting, Rover's 30 after).
    fn param_message(&self, index: usize) -> Option<Message> {
        let mut reply = self.params.message(index);
        if let Some(Message::PARAM_VALUE(v)) = &mut reply {
            let name = params::param_name(&v.param_id);
            if self.boot_phase() == BootPhase::Calibrating
                && matches!(name.as_str(), "RC1_DZ" | "RC3_DZ")
            {
                v.param_value = 0.0;
            }
        }
        reply
    }

    /// The parameter table.
    pub fn params(&self) -> &ParamTable {
        &self.params
    }

    /// PARAM_SET: stores the value (as [`ParamTable::set`] does), applies the ones the boat
    /// acts on, and answers with the value now in force; an unknown name gets no answer.
    fn param_set(&mut self, name: &str, value: f32) -> Option<Message> {
        let Some(i) = self.params.index(name) else {
            self.log
                .push(format!("PARAM_SET of unknown parameter {name:?} ignored"));
            return None;
        };
        let v = self.params.set(i, f64::from(value))?;
        match name {
            "WP_RADIUS" => self.cfg.wp_radius = v,
            "WP_SPEED" => self.cfg.wp_speed = v,
            "RC_OVERRIDE_TIME" if v > 0.0 => self.cfg.rc_timeout = Duration::from_secs_f64(v),
            _ => {}
        }
        self.params.message(i)
    }

    // ---------------------------------------------------------------- physics

    /// Advances the protocol timers (wall time) and the boat by `sim_dt` seconds of simulated
    /// time in fixed physics steps; returns what to send (reached items, status texts, retries).
    pub fn step(&mut self, now_wall: Duration, sim_dt: f64) -> Vec<Message> {
        let reply = self.mission.tick(now_wall);
        let mut out = reply.messages;
        if let Some(ev) = reply.event {
            self.on_mission_event(ev);
        }
        let mut remaining = sim_dt.max(0.0);
        while remaining > 1e-12 {
            let h = remaining.min(self.cfg.dt);
            self.physics_step(now_wall, h);
            self.boot_step();
            remaining -= h;
        }
        if let Some(harbour) = self.harbour.as_mut() {
            self.outbox
                .extend(harbour.due_ais(self.sim_time, &self.frame));
        }
        out.append(&mut self.outbox);
        out
    }

    fn direct_levels(&self, now_wall: Duration) -> Option<Levels> {
        if let Some(a) = self.actuators {
            if now_wall.saturating_sub(a.at_wall) <= self.cfg.actuator_timeout {
                return Some(a.value);
            }
        }
        let rc = self.rc?;
        if now_wall.saturating_sub(rc.at_wall) > self.cfg.rc_timeout {
            return None;
        }
        let (mut steer, throttle) = rc.value;
        let params = &self.params;
        if throttle < 0.0 && crate::gcs::session::mirrors_when_reversing(|n| params.value(n)) {
            steer = -steer;
        }
        // throttle on every thruster that pushes forward, steering as a differential on those
        // with a yaw moment arm (eq 13: the side pair)
        let mut levels = ZERO;
        for (i, t) in self.cfg.params.thrusters.thrusters.iter().enumerate() {
            let [surge, _, moment] = t.column();
            let turn = if moment.abs() > 1e-9 {
                steer * moment.signum()
            } else {
                0.0
            };
            levels[i] = (throttle * surge.signum() * f64::from(u8::from(surge.abs() > 1e-9))
                + turn)
                .clamp(-1.0, 1.0);
        }
        Some(levels)
    }

    fn levels_of(&self, thrusts: &[f64]) -> Levels {
        let mut levels = ZERO;
        for (i, t) in self.cfg.params.thrusters.thrusters.iter().enumerate() {
            let f = thrusts.get(i).copied().unwrap_or(0.0);
            levels[i] = if f >= 0.0 {
                f / t.max_forward
            } else if t.max_reverse > 0.0 {
                f / t.max_reverse
            } else {
                0.0
            };
        }
        levels
    }

    fn thrusts_of(&self, levels: &Levels) -> Vec<f64> {
        self.cfg
            .params
            .thrusters
            .thrusters
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let l = levels[i].clamp(-1.0, 1.0);
                if l >= 0.0 {
                    l * t.max_forward
                } else {
                    l * t.max_reverse
                }
            })
            .collect()
    }

    /// The thruster levels the autopilot commands now.
    fn control(&mut self, now_wall: Duration) -> Levels {
        if !self.armed || self.collided.is_some() {
            return ZERO;
        }
        let pos = [self.state.eta[0], self.state.eta[1]];
        match self.mode {
            Mode::Hold => ZERO,
            Mode::Manual => self.direct_levels(now_wall).unwrap_or(ZERO),
            Mode::Guided => match self.guided_target {
                Some(t) if (t[0] - pos[0]).hypot(t[1] - pos[1]) > self.cfg.wp_radius => {
                    self.go_to(self.auto.leg_start, t)
                }
                Some(_) => ZERO,
                None => self.direct_levels(now_wall).unwrap_or(ZERO),
            },
            Mode::Rtl => {
                let home = self.home_ned();
                if (pos[0] - home[0]).hypot(pos[1] - home[1]) > self.cfg.wp_radius {
                    self.go_to(self.auto.leg_start, home)
                } else {
                    self.set_mode(Mode::Hold);
                    self.say(MavSeverity::MAV_SEVERITY_INFO, "Reached home".into());
                    ZERO
                }
            }
            Mode::Auto => self.auto_control(pos),
        }
    }

    /// Thruster levels that follow the leg `from → to` (the core's safe tracking law,
    /// [`plant::Follower`], then the allocation).
    fn go_to(&mut self, from: [f64; 2], to: [f64; 2]) -> Levels {
        let key = Following::Leg(from, to);
        if self.follower.as_ref().is_none_or(|(k, _)| *k != key) {
            let f = plant::Follower::new(
                &self.cfg.params,
                &self.cfg.guidance,
                &[from, to],
                self.cfg.wp_speed,
            );
            self.follower = Some((key, f));
        }
        self.follow()
    }

    /// Thruster levels of the follower in place.
    fn follow(&mut self) -> Levels {
        let Some((_, f)) = self.follower.as_mut() else {
            return ZERO;
        };
        let td = f.force(&self.cfg.params, &self.cfg.guidance, &self.state);
        let thrust = self.allocator.allocate(td).thrust;
        self.levels_of(&thrust)
    }

    /// Where the mission item `item` goes (local NED, m); `pos` for a loiter here.
    fn item_target(&self, item: &MISSION_ITEM_INT_DATA, pos: [f64; 2]) -> [f64; 2] {
        match item.command {
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => self.home_ned(),
            _ if mission::is_global_frame(item.frame) => {
                self.frame.to_ned_surface_e7(item.x, item.y)
            }
            MavCmd::MAV_CMD_NAV_LOITER_UNLIM | MavCmd::MAV_CMD_NAV_LOITER_TIME
                if item.x == 0 && item.y == 0 =>
            {
                pos
            }
            _ => [f64::from(item.x), f64::from(item.y)], // local frames carry metres
        }
    }

    /// Thruster levels along the mission's legs: the current leg (from its start to `target`)
    /// and the waypoints after it, up to the first item that stops the boat (a hold, a loiter,
    /// RTL) or the last, so that the follower's schedule slows down before the turns ahead.
    fn follow_mission(&mut self, target: [f64; 2]) -> Levels {
        if !matches!(self.follower, Some((Following::Mission, _))) {
            let mut points = vec![self.auto.leg_start, target];
            let mut speeds = vec![self.cfg.wp_speed];
            let items = self.mission.items();
            let current = items.get(self.auto.current as usize);
            let stops = |it: &MISSION_ITEM_INT_DATA| {
                it.command != MavCmd::MAV_CMD_NAV_WAYPOINT || it.param1 > 0.0
            };
            if current.is_some_and(|it| !stops(it)) {
                let mut speed = self.cfg.wp_speed;
                for it in items.iter().skip(self.auto.current as usize + 1) {
                    if it.command == MavCmd::MAV_CMD_DO_CHANGE_SPEED
                        && it.param2 > 0.0
                        && it.param2.is_finite()
                    {
                        speed = f64::from(it.param2).min(5.0);
                    }
                    if !has_position_nav(it.command) {
                        continue; // DO_* items in between
                    }
                    points.push(self.item_target(it, target));
                    speeds.push(speed);
                    if stops(it) {
                        break;
                    }
                }
            }
            // ArduPilot's S-curves blend the legs at every waypoint it does not stop at: the
            // boat's target leaves each corner inside (gcs::corner::blend)
            let nav = WpNav::from_params(|n| self.params.value(n));
            let points = blended(&nav, &points, &speeds);
            let f = plant::Follower::new(
                &self.cfg.params,
                &self.cfg.guidance,
                &points,
                self.cfg.wp_speed,
            );
            self.follower = Some((Following::Mission, f));
        }
        self.follow()
    }

    fn auto_control(&mut self, pos: [f64; 2]) -> Levels {
        if self.auto.complete || self.auto.current == 0 {
            return ZERO;
        }
        if let Some(until) = self.auto.hold_until {
            if self.sim_time < until {
                return ZERO;
            }
            self.auto.hold_until = None;
            self.advance(pos);
            return ZERO;
        }
        let Some(item) = self
            .mission
            .items()
            .get(self.auto.current as usize)
            .cloned()
        else {
            self.skip_non_nav();
            return ZERO;
        };
        let target = self.item_target(&item, pos);
        let dist = (target[0] - pos[0]).hypot(target[1] - pos[1]);
        // reached: inside the radius, or past the end of the leg
        let leg = [
            target[0] - self.auto.leg_start[0],
            target[1] - self.auto.leg_start[1],
        ];
        let leg_len = leg[0].hypot(leg[1]);
        let passed = leg_len > self.cfg.wp_radius
            && ((pos[0] - target[0]) * leg[0] + (pos[1] - target[1]) * leg[1]) / leg_len > 0.0
            && dist < 3.0 * self.cfg.wp_radius;
        if dist <= self.cfg.wp_radius || passed {
            let seq = self.auto.current;
            self.outbox
                .push(Message::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA {
                    seq,
                }));
            self.say(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Reached waypoint #{seq} dist {dist:.0}m"),
            );
            let hold = match item.command {
                MavCmd::MAV_CMD_NAV_LOITER_UNLIM => f64::INFINITY,
                MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_NAV_LOITER_TIME => {
                    f64::from(item.param1).max(0.0)
                }
                _ => 0.0,
            };
            if hold > 0.0 {
                self.auto.hold_until = Some(self.sim_time + hold);
                return ZERO;
            }
            self.advance(target);
            return ZERO;
        }
        self.follow_mission(target)
    }

    fn advance(&mut self, leg_start: [f64; 2]) {
        self.auto.current += 1;
        self.auto.leg_start = leg_start;
        self.skip_non_nav();
    }

    fn physics_step(&mut self, now_wall: Duration, h: f64) {
        let levels = self.control(now_wall);
        self.thrust_levels = levels;
        let thrusts = self.thrusts_of(&levels);
        let tau = self.cfg.params.thrusters.generalized_force(&thrusts);
        let before = self.state;
        let current = self
            .harbour
            .as_ref()
            .map_or(self.cfg.current_ned, |w| w.current(self.sim_time));
        let after = plant::rk4_step(&self.cfg.params, &before, tau, current, h);
        if !after
            .eta
            .iter()
            .chain(after.nu.iter())
            .all(|v| v.is_finite())
        {
            // never let a numerical blow-up reach the ground station
            self.state.nu = [0.0; 3];
            self.say(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "Physics diverged; boat stopped".into(),
            );
            return;
        }
        self.state = after;
        self.boot_drift(h);
        self.distance_travelled +=
            (after.eta[0] - before.eta[0]).hypot(after.eta[1] - before.eta[1]);
        let t_before = self.sim_time;
        self.sim_time += h;
        let vessel_hit = self.harbour.as_mut().and_then(|w| {
            w.step(
                (t_before, [before.eta[0], before.eta[1]]),
                (self.sim_time, [self.state.eta[0], self.state.eta[1]]),
            )
        });
        if let Some(c) = self
            .obstacles
            .as_ref()
            .and_then(|o| o.clearance([after.eta[0], after.eta[1], 0.0]))
        {
            self.min_clearance = Some(self.min_clearance.map_or(c, |m| m.min(c)));
        }
        if self.collided.is_none() {
            let hit = self
                .obstacles
                .as_ref()
                .and_then(|o| o.hit([after.eta[0], after.eta[1], 0.0]))
                .or(vessel_hit);
            if let Some(label) = hit {
                // stop at the last free position
                self.state = VesselState {
                    eta: before.eta,
                    nu: [0.0; 3],
                };
                self.collided = Some(label.clone());
                self.armed = false;
                self.set_mode(Mode::Hold);
                self.say(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    // STATUSTEXT holds 50 characters: keep the label and the place
                    format!(
                        "COLLISION {label} N {:.1} E {:.1}",
                        before.eta[0], before.eta[1]
                    ),
                );
            }
        }
    }

    // ---------------------------------------------------------------- telemetry

    /// Telemetry due now (simulated clock for the streams, wall clock for HEARTBEAT).
    pub fn due_telemetry(&mut self, now_wall: Duration) -> Vec<Message> {
        let ids = self.telemetry.due(self.sim_duration(), now_wall);
        ids.into_iter().filter_map(|id| self.build(id)).collect()
    }

    fn position(&self) -> Geodetic {
        let mut g = self
            .frame
            .to_geodetic([self.state.eta[0], self.state.eta[1], 0.0]);
        g.alt_m = self.cfg.home.alt_m;
        g
    }

    fn velocity_ned(&self) -> [f64; 2] {
        let [_, _, psi] = self.state.eta;
        let [u, v, _] = self.state.nu;
        let (s, c) = psi.sin_cos();
        [
            c * u - s * v, // ν is over ground (the core's model)
            s * u + c * v,
        ]
    }

    fn heading_deg(&self) -> f64 {
        self.state.eta[2].to_degrees().rem_euclid(360.0)
    }

    /// The MISSION_CURRENT message.
    pub fn mission_current(&self) -> Message {
        let total = self.mission.total();
        let state = if total == 0 {
            MissionState::MISSION_STATE_NO_MISSION
        } else if self.auto.complete {
            MissionState::MISSION_STATE_COMPLETE
        } else if !self.auto.started {
            MissionState::MISSION_STATE_NOT_STARTED
        } else if self.mode == Mode::Auto {
            MissionState::MISSION_STATE_ACTIVE
        } else {
            MissionState::MISSION_STATE_PAUSED
        };
        Message::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: self.auto.current,
            total,
            mission_state: state,
            mission_mode: u8::from(self.mode == Mode::Auto),
            mission_id: 0,
            fence_id: 0,
            rally_points_id: 0,
        })
    }

    /// Builds the message with id `id` from the current state, if the boat sends it.
    pub fn build(&self, id: u32) -> Option<Message> {
        let t_ms = self.time_boot_ms();
        let vel = self.velocity_ned();
        let speed = vel[0].hypot(vel[1]);
        let pos = self.position();
        Some(match id {
            ids::HEARTBEAT => {
                let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
                if self.armed {
                    base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
                }
                if matches!(self.mode, Mode::Auto | Mode::Guided | Mode::Rtl) {
                    base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
                }
                if self.mode == Mode::Auto {
                    base |= MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED;
                }
                let calibrating = self.boot_phase() == BootPhase::Calibrating;
                Message::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: if calibrating {
                        INITIALISING
                    } else {
                        self.mode.number()
                    },
                    mavtype: MavType::MAV_TYPE_SURFACE_BOAT,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                    base_mode: base,
                    system_status: if calibrating {
                        MavState::MAV_STATE_CALIBRATING
                    } else if self.collided.is_some() {
                        MavState::MAV_STATE_CRITICAL
                    } else if self.armed {
                        MavState::MAV_STATE_ACTIVE
                    } else {
                        MavState::MAV_STATE_STANDBY
                    },
                    mavlink_version: 3,
                })
            }
            ids::SYS_STATUS => {
                let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
                    | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
                    | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
                    | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
                    | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                    | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY
                    | MavSysStatusSensor::MAV_SYS_STATUS_AHRS
                    // ArduPilot reports its pre-arm checks here (healthy: armable), and
                    // MAVSDK's health.is_armable reads it
                    | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
                let mut health = sensors;
                if !(self.position_ready()
                    && self.collided.is_none()
                    && self.sim_time >= self.cfg.boot.arm_s)
                {
                    health.remove(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK);
                }
                Message::SYS_STATUS(SYS_STATUS_DATA {
                    onboard_control_sensors_present: sensors,
                    onboard_control_sensors_enabled: sensors,
                    // no fence is present, and none is breached (MAVProxy reads this bit)
                    onboard_control_sensors_health: health
                        | MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE,
                    load: 100,
                    voltage_battery: 12_600,
                    current_battery: -1,
                    battery_remaining: 100,
                    ..SYS_STATUS_DATA::DEFAULT
                })
            }
            ids::SYSTEM_TIME => Message::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec: std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.as_micros() as u64)
                    .unwrap_or(0),
                time_boot_ms: t_ms,
            }),
            ids::GPS_RAW_INT => Message::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: (self.sim_time * 1e6) as u64,
                lat: pos.lat_e7(),
                lon: pos.lon_e7(),
                alt: pos.alt_mm(),
                eph: 80,
                epv: 120,
                vel: (speed * 100.0).round() as u16,
                cog: ((vel[1].atan2(vel[0]).to_degrees().rem_euclid(360.0)) * 100.0) as u16,
                fix_type: if self.position_ready() && self.boot_phase() >= BootPhase::Fix {
                    GpsFixType::GPS_FIX_TYPE_3D_FIX
                } else {
                    GpsFixType::GPS_FIX_TYPE_NO_FIX
                },
                satellites_visible: 12,
                ..GPS_RAW_INT_DATA::DEFAULT
            }),
            ids::ATTITUDE => Message::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t_ms,
                roll: 0.0,
                pitch: 0.0,
                yaw: plant::wrap_angle(self.state.eta[2]) as f32,
                rollspeed: 0.0,
                pitchspeed: 0.0,
                yawspeed: self.state.nu[2] as f32,
            }),
            ids::LOCAL_POSITION_NED => Message::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: t_ms,
                // about the EKF origin, which is not home (and none is sent before it is set)
                x: (self.state.eta[0] - self.boot.origin?.0[0]) as f32,
                y: (self.state.eta[1] - self.boot.origin?.0[1]) as f32,
                z: 0.0,
                vx: vel[0] as f32,
                vy: vel[1] as f32,
                vz: 0.0,
            }),
            // before the EKF has a position, ArduPilot sends latitude and longitude 0
            ids::GLOBAL_POSITION_INT if self.boot.origin.is_none() => {
                Message::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: t_ms,
                    hdg: ((self.heading_deg() * 100.0).round() as u16) % 36_000,
                    ..GLOBAL_POSITION_INT_DATA::DEFAULT
                })
            }
            ids::GLOBAL_POSITION_INT => Message::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: t_ms,
                lat: pos.lat_e7(),
                lon: pos.lon_e7(),
                alt: pos.alt_mm(),
                relative_alt: 0,
                vx: (vel[0] * 100.0).round() as i16,
                vy: (vel[1] * 100.0).round() as i16,
                vz: 0,
                hdg: ((self.heading_deg() * 100.0).round() as u16) % 36_000,
            }),
            ids::SERVO_OUTPUT_RAW => {
                let pwm = |l: f64| (1500.0 + 500.0 * l.clamp(-1.0, 1.0)).round() as u16;
                // thruster i on servo output i + 1; outputs past the layout are unused (0)
                let l = self.thrust_levels;
                let n = self.thrusters;
                let out = |i: usize| if i < n { pwm(l[i]) } else { 0 };
                Message::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                    time_usec: (self.sim_time * 1e6) as u32,
                    servo1_raw: out(0),
                    servo2_raw: out(1),
                    servo3_raw: out(2),
                    servo4_raw: out(3),
                    servo5_raw: out(4),
                    servo6_raw: out(5),
                    servo7_raw: out(6),
                    servo8_raw: out(7),
                    port: 0,
                    ..SERVO_OUTPUT_RAW_DATA::DEFAULT
                })
            }
            ids::MISSION_CURRENT => self.mission_current(),
            ids::VFR_HUD => Message::VFR_HUD(VFR_HUD_DATA {
                airspeed: speed as f32,
                groundspeed: speed as f32,
                alt: self.cfg.home.alt_m as f32,
                climb: 0.0,
                heading: self.heading_deg().round() as i16 % 360,
                throttle: (self.thrust_levels().iter().map(|l| l.abs()).sum::<f64>()
                    / self.thrusters.max(1) as f64
                    * 100.0)
                    .round() as u16,
            }),
            ids::HOME_POSITION => {
                let (ned, home) = self.boot.home?;
                // the home point's offset from the EKF origin, as ArduPilot fills x, y
                let origin = self.boot.origin.map_or(ned, |o| o.0);
                Message::HOME_POSITION(HOME_POSITION_DATA {
                    latitude: home.lat_e7(),
                    longitude: home.lon_e7(),
                    altitude: home.alt_mm(),
                    x: (ned[0] - origin[0]) as f32,
                    y: (ned[1] - origin[1]) as f32,
                    q: [1.0, 0.0, 0.0, 0.0],
                    time_usec: (self.sim_time * 1e6) as u64,
                    ..HOME_POSITION_DATA::DEFAULT
                })
            }
            ids::GPS_GLOBAL_ORIGIN => {
                let (_, o) = self.boot.origin?;
                Message::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
                    latitude: o.lat_e7(),
                    longitude: o.lon_e7(),
                    altitude: o.alt_mm(),
                    time_usec: (self.sim_time * 1e6) as u64,
                })
            }
            ids::EKF_STATUS_REPORT => {
                let phase = if self.position_ready() {
                    self.boot_phase()
                } else {
                    self.boot_phase().min(BootPhase::Fix)
                };
                let ready = phase == BootPhase::Ready;
                Message::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                    flags: ekf_status_flags(phase),
                    velocity_variance: if ready { 0.05 } else { 1.0 },
                    pos_horiz_variance: if ready { 0.03 } else { 1.0 },
                    pos_vert_variance: 0.05,
                    compass_variance: 0.02,
                    terrain_alt_variance: 0.0,
                    airspeed_variance: 0.0,
                })
            }
            ids::AUTOPILOT_VERSION => Message::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
                capabilities: MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2,
                flight_sw_version: 0x0001_0000,
                uid: 0x5245_5343_5545, // "RESCUE"
                ..AUTOPILOT_VERSION_DATA::DEFAULT
            }),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::{
        MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA,
    };

    const GCS: Partner = (255, 190);

    fn boat() -> Vehicle {
        Vehicle::new(
            VehicleConfig::new(Geodetic::new(47.2610, 8.6660, 406.0).unwrap()),
            VesselState::default(),
        )
        .expect("the Otter boat")
    }

    fn cmd(command: MavCmd, p: [f32; 7]) -> Message {
        Message::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        })
    }

    /// The vehicle's answer to a PARAM_REQUEST_READ of `name`.
    fn read_param(v: &mut Vehicle, name: &str) -> Vec<Message> {
        v.handle(
            Duration::ZERO,
            GCS,
            &Message::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: name.into(),
            }),
        )
    }

    /// The vehicle's answer to a PARAM_REQUEST_LIST.
    fn list_params(v: &mut Vehicle) -> Vec<Message> {
        v.handle(
            Duration::ZERO,
            GCS,
            &Message::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
            }),
        )
    }

    fn ack_result(out: &[Message], command: MavCmd) -> MavResult {
        out.iter()
            .find_map(|m| match m {
                Message::COMMAND_ACK(a) if a.command == command => Some(a.result),
                _ => None,
            })
            .expect("a COMMAND_ACK")
    }

    /// Uploads waypoints at local NED points through the mission protocol.
    fn upload(v: &mut Vehicle, points: &[[f64; 2]]) {
        let frame = *v.frame();
        let mut items = vec![mission::waypoint(0, 0, 0, 0.0)];
        for (i, p) in points.iter().enumerate() {
            let g = frame.to_geodetic([p[0], p[1], 0.0]);
            items.push(mission::waypoint(i as u16 + 1, g.lat_e7(), g.lon_e7(), 0.0));
        }
        let mut out = v.handle(
            Duration::ZERO,
            GCS,
            &Message::MISSION_COUNT(MISSION_COUNT_DATA {
                count: items.len() as u16,
                target_system: 1,
                target_component: 1,
                ..MISSION_COUNT_DATA::DEFAULT
            }),
        );
        loop {
            let seq = out.iter().find_map(|m| match m {
                Message::MISSION_REQUEST(r) => Some(r.seq),
                Message::MISSION_REQUEST_INT(r) => Some(r.seq),
                _ => None,
            });
            let Some(seq) = seq else { break };
            let mut it: MISSION_ITEM_INT_DATA = items[seq as usize].clone();
            it.target_system = 1;
            it.target_component = 1;
            out = v.handle(Duration::ZERO, GCS, &Message::MISSION_ITEM_INT(it));
        }
        assert!(
            out.iter().any(|m| matches!(m, Message::MISSION_ACK(_))),
            "{out:?}"
        );
        assert_eq!(v.mission().total() as usize, points.len());
    }

    /// Runs `seconds` of simulated time at 20 ms wall per 100 ms sim; returns reached seqs.
    fn run(v: &mut Vehicle, wall: &mut Duration, seconds: f64) -> Vec<u16> {
        let mut reached = Vec::new();
        for _ in 0..(seconds / 0.1) as usize {
            *wall += Duration::from_millis(20);
            for m in v.step(*wall, 0.1) {
                if let Message::MISSION_ITEM_REACHED(r) = m {
                    reached.push(r.seq);
                }
            }
        }
        reached
    }

    #[test]
    fn heartbeat_says_boat_and_mode() {
        let mut v = boat();
        let hb = v.due_telemetry(Duration::ZERO);
        let Some(Message::HEARTBEAT(h)) = hb.first() else {
            panic!("{hb:?}")
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_SURFACE_BOAT);
        assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        assert_eq!(h.custom_mode, 4);
        assert!(!h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 0.0, 0., 0., 0., 0., 0.]),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let Some(Message::HEARTBEAT(h)) = v.build(ids::HEARTBEAT) else {
            panic!()
        };
        assert_eq!(h.custom_mode, 0);
        assert!(h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        // unknown mode, unknown command: refused but acknowledged
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 99.0, 0., 0., 0., 0., 0.]),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_UNSUPPORTED
        );
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_FLIGHTTERMINATION, [1.0; 7]),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_FLIGHTTERMINATION),
            MavResult::MAV_RESULT_UNSUPPORTED
        );
    }

    #[test]
    fn auto_is_refused_without_mission_and_follows_one() {
        let mut v = boat();
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 10.0, 0., 0., 0., 0., 0.]),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_FAILED
        );
        assert_eq!(v.mode(), Mode::Hold);
        let wps = [[30.0, 0.0], [30.0, 30.0], [0.0, 30.0]];
        upload(&mut v, &wps);
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 10.0, 0., 0., 0., 0., 0.]),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let mut wall = Duration::ZERO;
        let reached = run(&mut v, &mut wall, 200.0);
        assert_eq!(reached, vec![1, 2, 3]);
        assert_eq!(v.mission_progress(), (4, true));
        let p = v.state().eta;
        assert!((p[0] - 0.0).hypot(p[1] - 30.0) < 6.0, "{p:?}");
        let Message::MISSION_CURRENT(mc) = v.mission_current() else {
            panic!()
        };
        assert_eq!(mc.mission_state, MissionState::MISSION_STATE_COMPLETE);
        assert_eq!(mc.total, 3);
    }

    #[test]
    fn actuator_and_rc_inputs_with_timeouts() {
        let mut v = boat();
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 0.0, 0., 0., 0., 0., 0.]),
        );
        let mut wall = Duration::ZERO;
        let mut controls = [0.0f32; 8];
        controls[..3].copy_from_slice(&[0.5, 0.5, 0.5]);
        let act = Message::SET_ACTUATOR_CONTROL_TARGET(SET_ACTUATOR_CONTROL_TARGET_DATA {
            time_usec: 0,
            controls,
            group_mlx: 0,
            target_system: 1,
            target_component: 1,
        });
        for _ in 0..50 {
            v.handle(wall, GCS, &act);
            run(&mut v, &mut wall, 0.2);
        }
        // 3 × 0.5 × 119.7 N against d11 = 77.55: u → 2.3 m/s
        let u = v.state().nu[0];
        assert!((u - 3.0 * 0.5 * 119.7 / 77.55).abs() < 0.1, "u = {u}");
        assert_eq!(v.thrust_levels(), [0.5, 0.5, 0.5]);
        // stop refreshing: after the 1 s timeout the thrusters are neutral
        wall += Duration::from_millis(1500);
        run(&mut v, &mut wall, 0.1);
        assert_eq!(v.thrust_levels(), [0.0; 3]);
        // RC override: full right steering, neutral throttle
        let rc = Message::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
            chan1_raw: 1900,
            chan3_raw: 1500,
            target_system: 1,
            target_component: 1,
            ..RC_CHANNELS_OVERRIDE_DATA::DEFAULT
        });
        v.handle(wall, GCS, &rc);
        run(&mut v, &mut wall, 0.1);
        assert_eq!(v.thrust_levels(), [0.0, 1.0, -1.0]);
        assert!(v.state().nu[2] > 0.0, "turning to starboard");
        wall += Duration::from_secs(4);
        run(&mut v, &mut wall, 0.1);
        assert_eq!(v.thrust_levels(), [0.0; 3], "RC override timed out");
        // DO_SET_ACTUATOR works too; HOLD ignores direct inputs
        let out = v.handle(
            wall,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_DO_SET_ACTUATOR,
                [-1.0, 0.0, f32::NAN, 0., 0., 0., 0.],
            ),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_ACTUATOR),
            MavResult::MAV_RESULT_ACCEPTED
        );
        run(&mut v, &mut wall, 0.1);
        assert_eq!(v.thrust_levels(), [-1.0, 0.0, 0.0]);
        let Some(Message::SERVO_OUTPUT_RAW(s)) = v.build(ids::SERVO_OUTPUT_RAW) else {
            panic!()
        };
        assert_eq!((s.servo1_raw, s.servo2_raw), (1000, 1500));
        v.handle(
            wall,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 0., 0., 0., 0., 0.]),
        );
        run(&mut v, &mut wall, 0.1);
        assert_eq!(v.thrust_levels(), [0.0; 3]);
    }

    #[derive(Debug)]
    struct Wall;
    impl Obstacles for Wall {
        fn hit(&self, p: [f64; 3]) -> Option<String> {
            (p[0] > 10.0).then(|| "wall".to_string())
        }
    }

    #[test]
    fn collision_stops_the_boat_and_is_reported() {
        let mut v = boat();
        v.set_obstacles(Box::new(Wall));
        upload(&mut v, &[[40.0, 0.0]]);
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]),
        );
        assert_eq!(v.mode(), Mode::Auto);
        let mut wall = Duration::ZERO;
        let mut texts = Vec::new();
        for _ in 0..300 {
            wall += Duration::from_millis(20);
            for m in v.step(wall, 0.1) {
                if let Message::STATUSTEXT(t) = m {
                    texts.push(t.text.to_str().unwrap_or("").to_string());
                }
            }
        }
        assert_eq!(v.collision(), Some("wall"));
        assert!(
            texts.iter().any(|t| t.contains("COLLISION wall")),
            "{texts:?}"
        );
        assert!(v.state().eta[0] <= 10.0 && v.state().nu == [0.0; 3]);
        assert!(!v.armed());
        assert_eq!(v.mode(), Mode::Hold);
    }

    #[test]
    fn guided_reposition_and_rtl() {
        let mut v = boat();
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        let target = v.frame().to_geodetic([-20.0, 15.0, 0.0]);
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &Message::COMMAND_INT(COMMAND_INT_DATA {
                command: MavCmd::MAV_CMD_DO_REPOSITION,
                x: target.lat_e7(),
                y: target.lon_e7(),
                param1: -1.0,
                target_system: 1,
                target_component: 1,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                ..COMMAND_INT_DATA::DEFAULT
            }),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_REPOSITION),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(v.mode(), Mode::Guided);
        let mut wall = Duration::ZERO;
        run(&mut v, &mut wall, 60.0);
        let p = v.state().eta;
        assert!((p[0] + 20.0).hypot(p[1] - 15.0) < 4.0, "{p:?}");
        v.handle(
            wall,
            GCS,
            &cmd(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]),
        );
        run(&mut v, &mut wall, 60.0);
        let p = v.state().eta;
        assert!(p[0].hypot(p[1]) < 4.0, "{p:?}");
        assert_eq!(v.mode(), Mode::Hold);
    }

    fn position_target(lat_e7: i32, lon_e7: i32, type_mask: u16, frame: MavFrame) -> Message {
        Message::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: lat_e7,
            lon_int: lon_e7,
            type_mask: PositionTargetTypemask::from_bits_truncate(type_mask),
            coordinate_frame: frame,
            target_system: 1,
            target_component: 1,
            ..SET_POSITION_TARGET_GLOBAL_INT_DATA::DEFAULT
        })
    }

    #[test]
    fn guided_takes_position_targets_as_rover_does() {
        let mut v = boat();
        let mut wall = Duration::ZERO;
        let here = v.frame().to_geodetic([30.0, -10.0, 0.0]);
        // position only: velocity, acceleration, yaw and yaw rate ignored (0xDF8)
        let good = position_target(
            here.lat_e7(),
            here.lon_e7(),
            0x0DF8,
            MavFrame::MAV_FRAME_GLOBAL_INT,
        );
        // outside GUIDED a target is dropped without a word
        v.handle(wall, GCS, &good);
        assert_eq!(v.guided_target, None);
        v.handle(
            wall,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        v.handle(
            wall,
            GCS,
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 15.0, 0., 0., 0., 0., 0.]),
        );
        assert_eq!(v.mode(), Mode::Guided);
        // z ignored too (0xDFC): ArduPilot reads any position bit as "no position"
        v.handle(
            wall,
            GCS,
            &position_target(
                here.lat_e7(),
                here.lon_e7(),
                0x0DFC,
                MavFrame::MAV_FRAME_GLOBAL_INT,
            ),
        );
        assert_eq!(v.guided_target, None);
        // acceleration not masked out: refused with ArduPilot's text
        let out = v.handle(
            wall,
            GCS,
            &position_target(
                here.lat_e7(),
                here.lon_e7(),
                0x0C38,
                MavFrame::MAV_FRAME_GLOBAL_INT,
            ),
        );
        assert!(
            texts(&out).contains("Ignoring SET_POSITION_TARGET_GLOBAL_INT; set ACC_IGNORE in mask"),
            "{}",
            texts(&out)
        );
        assert_eq!(v.guided_target, None);
        // a local frame, or a latitude beyond 90°: dropped
        v.handle(
            wall,
            GCS,
            &position_target(
                here.lat_e7(),
                here.lon_e7(),
                0x0DF8,
                MavFrame::MAV_FRAME_LOCAL_NED,
            ),
        );
        v.handle(
            wall,
            GCS,
            &position_target(
                900_000_001,
                here.lon_e7(),
                0x0DF8,
                MavFrame::MAV_FRAME_GLOBAL_INT,
            ),
        );
        assert_eq!(v.guided_target, None);
        // the good one is flown, in every global frame
        for f in [
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            MavFrame::MAV_FRAME_GLOBAL_INT,
        ] {
            v.handle(
                wall,
                GCS,
                &position_target(here.lat_e7(), here.lon_e7(), 0x0DF8, f),
            );
            let t = v.guided_target.unwrap();
            assert!((t[0] - 30.0).hypot(t[1] + 10.0) < 0.01, "{t:?}");
        }
        run(&mut v, &mut wall, 60.0);
        let p = v.state().eta;
        assert!((p[0] - 30.0).hypot(p[1] + 10.0) < 3.0, "{p:?}");
        // LOCAL_NED is about the EKF origin (here: home); LOCAL_OFFSET_NED about the boat
        v.handle(
            wall,
            GCS,
            &Message::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                x: 5.0,
                y: 6.0,
                type_mask: PositionTargetTypemask::from_bits_truncate(0x0DF8),
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                target_system: 1,
                target_component: 1,
                ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
            }),
        );
        assert_eq!(v.guided_target, Some([5.0, 6.0]));
        v.handle(
            wall,
            GCS,
            &Message::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
                x: 1.0,
                y: 0.0,
                type_mask: PositionTargetTypemask::from_bits_truncate(0x0DF8),
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_OFFSET_NED,
                target_system: 1,
                target_component: 1,
                ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
            }),
        );
        let t = v.guided_target.unwrap();
        assert!(
            (t[0] - p[0] - 1.0).abs() < 0.1 && (t[1] - p[1]).abs() < 0.1,
            "{t:?} {p:?}"
        );
    }

    #[test]
    fn traffic_moves_from_arming_is_published_as_ais_and_a_contact_stops_the_boat() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/moving-head-on.toml"
        );
        let sc = rescue_core::scenario::Scenario::from_toml_str(
            &std::fs::read_to_string(path).unwrap(),
            path,
        )
        .unwrap();
        let mut v = boat();
        v.set_harbour(Harbour::from_scenario(&sc).unwrap().unwrap());
        let mut wall = Duration::ZERO;
        let ais = |out: &[Message]| {
            out.iter()
                .filter(|m| matches!(m, Message::AIS_VESSEL(_)))
                .count()
        };
        // before arming the ferry is moored where the scenario has it
        wall += Duration::from_millis(10);
        let out = v.step(wall, 0.01);
        assert_eq!(ais(&out), 1);
        let mut n = 0;
        for _ in 0..2000 {
            wall += Duration::from_millis(10);
            n += ais(&v.step(wall, 0.01));
        }
        assert_eq!(n, 0, "moored: every 3 min");
        // arming starts the clock: the ferry reports at once, under way
        v.handle(
            wall,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        wall += Duration::from_millis(10);
        let out = v.step(wall, 0.01);
        let Some(Message::AIS_VESSEL(r)) = out.iter().find(|m| matches!(m, Message::AIS_VESSEL(_)))
        else {
            panic!("no AIS at the start")
        };
        assert_eq!(
            r.navigational_status,
            AisNavStatus::AIS_NAV_STATUS_UNDER_WAY
        );
        assert_eq!(r.COG, 18_000);
        // the boat waits at home, 50 m south of the ferry's start: hit after (50 - 3) s
        let mut said = String::new();
        for _ in 0..5000 {
            wall += Duration::from_millis(10);
            said.push_str(&texts(&v.step(wall, 0.01)));
            if v.collision().is_some() {
                break;
            }
        }
        assert_eq!(v.collision(), Some("vessel 0 (ferry)"));
        assert!(said.contains("COLLISION vessel 0 (ferry)"), "{said}");
        assert!(
            (v.sim_time() - 20.0 - 47.0).abs() < 0.05,
            "{}",
            v.sim_time()
        );
        assert!(!v.armed());
        assert!(v.harbour().unwrap().truth().min_vessel_clearance.unwrap() < 0.0);
    }

    #[test]
    fn arming_and_auto_wait_for_the_position_estimate() {
        let mut cfg = VehicleConfig::new(Geodetic::new(47.2610, 8.6660, 406.0).unwrap());
        cfg.ekf_delay = 5.0;
        let mut v = Vehicle::new(cfg, VesselState::default()).unwrap();
        upload(&mut v, &[[20.0, 0.0]]);
        let arm = cmd(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0., 0., 0., 0., 0., 0.],
        );
        let auto = cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 10.0, 0., 0., 0., 0., 0.]);
        let out = v.handle(Duration::ZERO, GCS, &arm);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
        );
        let out = v.handle(Duration::ZERO, GCS, &auto);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
        );
        let Some(Message::GPS_RAW_INT(g)) = v.build(ids::GPS_RAW_INT) else {
            panic!()
        };
        assert_eq!(g.fix_type, GpsFixType::GPS_FIX_TYPE_NO_FIX);
        let mut wall = Duration::ZERO;
        run(&mut v, &mut wall, 6.0);
        let out = v.handle(wall, GCS, &arm);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let out = v.handle(wall, GCS, &auto);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_ACCEPTED
        );
    }

    #[test]
    fn message_interval_and_requests() {
        let mut v = boat();
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [32.0, 20_000.0, 0., 0., 0., 0., 0.],
            ),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                [242.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        assert!(out
            .iter()
            .any(|m| matches!(m, Message::HOME_POSITION(h) if h.latitude == 472_610_000)));
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                [148.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        assert!(out
            .iter()
            .any(|m| matches!(m, Message::AUTOPILOT_VERSION(_))));
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                [12345.0, 0., 0., 0., 0., 0., 0.],
            ),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_REQUEST_MESSAGE),
            MavResult::MAV_RESULT_UNSUPPORTED
        );
        // params
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &Message::PARAM_SET(PARAM_SET_DATA {
                param_value: 3.5,
                target_system: 1,
                target_component: 1,
                param_id: "WP_RADIUS".into(),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
        );
        assert!(matches!(&out[0], Message::PARAM_VALUE(p) if p.param_value == 3.5));
    }

    #[test]
    fn bad_mode_numbers_are_refused_not_read_as_manual() {
        let mut v = boat();
        for (base, custom, want) in [
            (1.0, f32::NAN, MavResult::MAV_RESULT_DENIED),
            (1.0, -1.0, MavResult::MAV_RESULT_DENIED),
            (1.0, 2.5, MavResult::MAV_RESULT_DENIED),
            (1.0, f32::INFINITY, MavResult::MAV_RESULT_DENIED),
            (f32::NAN, 0.0, MavResult::MAV_RESULT_DENIED),
            (0.0, 0.0, MavResult::MAV_RESULT_DENIED),
            (1.0, 99.0, MavResult::MAV_RESULT_UNSUPPORTED),
        ] {
            let out = v.handle(
                Duration::ZERO,
                GCS,
                &cmd(
                    MavCmd::MAV_CMD_DO_SET_MODE,
                    [base, custom, 0., 0., 0., 0., 0.],
                ),
            );
            assert_eq!(
                ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
                want,
                "{base} {custom}"
            );
            assert_eq!(v.mode(), Mode::Hold, "{base} {custom}");
        }
        assert_eq!(mode_params(1.0, 10.0), Ok(10));
    }

    #[test]
    fn unknown_command_ids_are_acked_unsupported_with_their_id() {
        let mut v = boat();
        for id in [0u16, 1, 12345, 65535] {
            let mut raw = RawMessage::from_message(&cmd(MavCmd::MAV_CMD_NAV_WAYPOINT, [0.0; 7]));
            raw.payload.resize(33, 0);
            raw.payload[28..30].copy_from_slice(&id.to_le_bytes());
            let (typed, acks) = v.handle_unparsed(Duration::ZERO, GCS, &raw);
            assert!(typed.is_empty(), "{typed:?}");
            assert_eq!(acks.len(), 1);
            assert_eq!(
                (acks[0].u16_at(0), acks[0].u8_at(2)),
                (id, 3),
                "UNSUPPORTED"
            );
            // addressed to another system: no answer
            raw.payload[30] = 9;
            assert!(v.handle_unparsed(Duration::ZERO, GCS, &raw).1.is_empty());
        }
    }

    fn texts(out: &[Message]) -> String {
        out.iter()
            .filter_map(|m| match m {
                Message::STATUSTEXT(t) => Some(t.text.to_str().unwrap_or("").to_string()),
                _ => None,
            })
            .collect::<Vec<_>>()
            .join("")
    }

    #[test]
    fn a_collided_boat_refuses_arm_and_auto_until_rebooted() {
        let mut v = boat();
        v.set_obstacles(Box::new(Wall));
        upload(&mut v, &[[40.0, 0.0]]);
        let arm = cmd(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0., 0., 0., 0., 0., 0.],
        );
        v.handle(Duration::ZERO, GCS, &arm);
        v.handle(
            Duration::ZERO,
            GCS,
            &cmd(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]),
        );
        let mut wall = Duration::ZERO;
        run(&mut v, &mut wall, 30.0);
        assert_eq!(v.collision(), Some("wall"));
        let out = v.handle(wall, GCS, &arm);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
            MavResult::MAV_RESULT_FAILED
        );
        assert!(
            texts(&out).contains("Arm: collided with wall"),
            "{}",
            texts(&out)
        );
        let auto = cmd(MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 10.0, 0., 0., 0., 0., 0.]);
        let out = v.handle(wall, GCS, &auto);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_DO_SET_MODE),
            MavResult::MAV_RESULT_FAILED
        );
        let out = v.handle(wall, GCS, &cmd(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]));
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_MISSION_START),
            MavResult::MAV_RESULT_FAILED
        );
        assert!(!v.armed() && v.mode() == Mode::Hold);
        // reboot: accepted, the collision cleared, arming works again
        let reboot = cmd(
            MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
            [1.0, 0., 0., 0., 0., 0., 0.],
        );
        let out = v.handle(wall, GCS, &reboot);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(v.collision(), None);
        let out = v.handle(wall, GCS, &arm);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
            MavResult::MAV_RESULT_ACCEPTED
        );
        // armed: a reboot is refused
        let out = v.handle(wall, GCS, &reboot);
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN),
            MavResult::MAV_RESULT_FAILED
        );
    }

    #[test]
    fn dead_zones_read_zero_while_calibrating_by_read_and_by_list() {
        let mut cfg = VehicleConfig::new(Geodetic::new(47.2610, 8.6660, 406.0).unwrap());
        cfg.boot = BootConfig::ardupilot();
        let mut v = Vehicle::new(cfg, VesselState::default()).unwrap();
        let dead_zones = |v: &mut Vehicle| {
            let read = ["RC1_DZ", "RC3_DZ"].map(|name| match read_param(v, name).as_slice() {
                [Message::PARAM_VALUE(p)] => p.param_value,
                other => panic!("{name}: {other:?}"),
            });
            let list = list_params(v);
            let listed = ["RC1_DZ", "RC3_DZ"].map(|name| {
                list.iter()
                    .find_map(|m| match m {
                        Message::PARAM_VALUE(p) if params::param_name(&p.param_id) == name => {
                            Some(p.param_value)
                        }
                        _ => None,
                    })
                    .unwrap_or_else(|| panic!("{name} not listed"))
            });
            (read, listed)
        };
        assert_eq!(v.boot_phase(), BootPhase::Calibrating);
        assert_eq!(dead_zones(&mut v), ([0.0; 2], [0.0; 2]));
        for k in 0..60 {
            v.step(Duration::from_secs_f64(k as f64 * 0.1), 0.1);
        }
        assert!(v.boot_phase() > BootPhase::Calibrating);
        assert_eq!(dead_zones(&mut v), ([30.0; 2], [30.0; 2]));
    }

    #[test]
    fn parameters_carry_their_ardupilot_types() {
        let mut v = boat();
        let out = read_param(&mut v, "SYSID_THISMAV");
        let Some(Message::PARAM_VALUE(p)) = out.first() else {
            panic!("{out:?}")
        };
        assert_eq!(p.param_type, MavParamType::MAV_PARAM_TYPE_INT16);
        assert_eq!(p.param_value, 1.0);
        assert!(
            read_param(&mut v, "NO_SUCH_PARAM").is_empty(),
            "no answer, as ArduPilot"
        );
        let list = list_params(&mut v);
        assert_eq!(list.len(), v.params().len());
        assert!(list.len() >= 40);
        // a set is answered with the value in force; WP_SPEED drives the boat
        let set = |v: &mut Vehicle, name: &str, value: f32| {
            v.handle(
                Duration::ZERO,
                GCS,
                &Message::PARAM_SET(PARAM_SET_DATA {
                    param_value: value,
                    target_system: 1,
                    target_component: 1,
                    param_id: name.into(),
                    param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                }),
            )
        };
        let out = set(&mut v, "WP_SPEED", 1.5);
        assert!(matches!(&out[0], Message::PARAM_VALUE(p) if p.param_value == 1.5));
        assert_eq!(v.cfg.wp_speed, 1.5);
        let out = set(&mut v, "MODE1", 10.4);
        assert!(matches!(&out[0], Message::PARAM_VALUE(p)
            if p.param_value == 10.0 && p.param_type == MavParamType::MAV_PARAM_TYPE_INT8));
        let out = set(&mut v, "WP_RADIUS", f32::NAN);
        assert!(matches!(&out[0], Message::PARAM_VALUE(p) if p.param_value == 2.0));
        assert!(set(&mut v, "NO_SUCH_PARAM", 1.0).is_empty());
    }

    /// Regression (vehicle fuzz target): SET_MESSAGE_INTERVAL of 3e38 µs panicked in
    /// `Duration::from_secs_f64` and killed the boat.
    #[test]
    fn a_huge_message_interval_is_denied_not_a_panic() {
        let mut v = boat();
        let out = v.handle(
            Duration::ZERO,
            GCS,
            &cmd(
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [33.0, 3e38, 0., 0., 0., 0., 0.],
            ),
        );
        assert_eq!(
            ack_result(&out, MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL),
            MavResult::MAV_RESULT_DENIED
        );
    }
}
