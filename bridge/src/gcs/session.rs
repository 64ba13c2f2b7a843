//! One bridge run against one vehicle, as a pure state machine: the mission-control and
//! thruster-control flows, link loss and recovery.
//!
//! The driver (`gcs::run`) feeds every message from the vehicle to [`Session::on_message`] and
//! calls [`Session::on_tick`] at the command rate; both return the messages to send to the
//! vehicle. Human-readable events (also sent to a ground station as STATUSTEXT) are drained with
//! [`Session::take_events`].
//!
//! Flow: wait for the vehicle's heartbeat → wait until it is ready ([`super::ready`]: booted, a
//! 3-D fix, the EKF's position, home, a position in the bridge's frame; asking for home, the EKF
//! origin and the streams meanwhile) → plan from where the boat is → upload the mission (an
//! upload refused as NO_SPACE or DENIED is "not yet": asked again, a bounded number of times)
//! → arm → set the mode (AUTO for
//! mission control, MANUAL for thruster control; retried while the autopilot refuses) → run:
//! follow the autopilot's progress, or close the loop from telemetry and stream thruster commands
//! → at the goal, stop (zero thrust, HOLD). No heartbeat for [`LINK_TIMEOUT`]: zero thrust and
//! HOLD (best effort), then on the vehicle's return resume: if it still holds our mission, set the
//! mode again; if it lost it (a restart), upload again.

use std::time::Duration;

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavResult, MavSeverity, PositionTargetTypemask,
    AIS_VESSEL_DATA, COMMAND_ACK_DATA, MISSION_ITEM_INT_DATA, PARAM_REQUEST_READ_DATA,
    RC_CHANNELS_OVERRIDE_DATA, SET_ACTUATOR_CONTROL_TARGET_DATA,
    SET_POSITION_TARGET_GLOBAL_INT_DATA,
};

/// SET_POSITION_TARGET_* `type_mask` of a position only: velocity, acceleration, yaw and yaw
/// rate ignored, x, y and z used (0x0DF8).
pub const POSITION_ONLY: u16 = 0x0DF8;
use mavlink::MavHeader;
use rescue_core::Vec3;
use serde::Serialize;

use super::command::{CommandConfig, CommandRequest, CommandStatus};
use super::component::{operator_action, OperatorAction};
use super::corner::WpNav;
use super::mission::mission_items;
use super::moving::{AisUpdate, MovingSession, Source};
use super::rates::{RateMonitor, RateRequest};
use super::upload::{MissionUpload, UploadConfig, UploadError, UploadStats, UploadStatus};
use super::vehicle::{mode, LinkState, VehicleView, LINK_TIMEOUT};
use crate::geo::Geodetic;

/// Message ids of the streams the bridge asks for.
pub mod stream {
    /// GPS_GLOBAL_ORIGIN.
    pub const GPS_GLOBAL_ORIGIN: u32 = 49;
    /// ATTITUDE.
    pub const ATTITUDE: u32 = 30;
    /// LOCAL_POSITION_NED.
    pub const LOCAL_POSITION_NED: u32 = 32;
    /// GLOBAL_POSITION_INT.
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// HOME_POSITION.
    pub const HOME_POSITION: u32 = 242;

    /// The message's name.
    pub fn name(id: u32) -> String {
        match id {
            GPS_GLOBAL_ORIGIN => "GPS_GLOBAL_ORIGIN".into(),
            ATTITUDE => "ATTITUDE".into(),
            LOCAL_POSITION_NED => "LOCAL_POSITION_NED".into(),
            GLOBAL_POSITION_INT => "GLOBAL_POSITION_INT".into(),
            HOME_POSITION => "HOME_POSITION".into(),
            other => format!("message {other}"),
        }
    }
}

/// The parameters an ArduPilot's RC override goes through, read by name like [`WpNav::PARAMS`]:
/// the steering and throttle dead zones (µs about trim 1500), the functions of servo outputs
/// 1 and 3 (26 ground steering and 70 throttle on a regular-steering rover or boat, 73/74
/// throttle left/right on a skid-steering one) and how it reads pilot steering while reversing.
pub const RC_PARAMS: [&str; 5] = [
    "RC1_DZ",
    "RC3_DZ",
    "SERVO1_FUNCTION",
    "SERVO3_FUNCTION",
    "PILOT_STEER_TYPE",
];

/// Whether an ArduPilot Rover in MANUAL turns the RC steering round while the throttle is
/// negative, as read in its source: the pilot input is mirrored when the throttle input is
/// negative (Mode::get_pilot_input, PILOT_STEER_TYPE 0 default or 2 "reversed when backing
/// up") and again when the slew-limited throttle's sign differs from the input's
/// (Mode::get_pilot_desired_steering_and_throttle); a regular-steering vehicle's output
/// mirrors it once more when the throttle is negative (AP_MotorsUGV::output_regular, "reverse
/// steering direction when backing up"). Net, with the default: a **skid-steering** vehicle's
/// motors get the steering mirrored, a regular-steering one's rudder (the motorboat) gets it
/// as sent; with PILOT_STEER_TYPE 3 ("unchanged") the other way round. Unread parameters:
/// Rover's defaults (SERVO1 26, SERVO3 70, PILOT_STEER_TYPE 0). Two-paddle input
/// (PILOT_STEER_TYPE 1) is not what the bridge sends.
pub fn mirrors_when_reversing(param: impl Fn(&str) -> Option<f64>) -> bool {
    let unchanged = param("PILOT_STEER_TYPE").unwrap_or(0.0) == 3.0;
    skid_steering(&param) != unchanged
}

/// Whether an ArduPilot Rover turns the steering of this RC override round
/// ([`mirrors_when_reversing`]): its throttle `chan3` µs is below trim − dead zone `dz3`,
/// i.e. negative after the dead zone (RC_Channel::pwm_to_angle_dz).
pub fn steering_mirrored(param: impl Fn(&str) -> Option<f64>, chan3: u16, dz3: f64) -> bool {
    f64::from(chan3) < 1500.0 - dz3 && mirrors_when_reversing(param)
}

/// Whether an ArduPilot Rover steers by skid (a servo output with throttle left 73 and one
/// with throttle right 74 among SERVO1/SERVO3_FUNCTION; unread: Rover's defaults 26 and 70,
/// regular steering).
pub fn skid_steering(param: impl Fn(&str) -> Option<f64>) -> bool {
    let f1 = param("SERVO1_FUNCTION").unwrap_or(26.0);
    let f3 = param("SERVO3_FUNCTION").unwrap_or(70.0);
    let has = |f: f64| f1 == f || f3 == f;
    has(73.0) && has(74.0)
}

/// Who steers the boat.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Control {
    /// Upload the mission and let the autopilot fly it in AUTO.
    Mission,
    /// Close the loop in the bridge and stream thruster commands.
    Thrusters,
}

/// When a run counts as successful.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Until {
    /// The vehicle accepted the mission.
    Uploaded,
    /// The boat reached the goal (within the scenario's goal tolerance).
    Arrived,
}

/// Which message carries thruster commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ThrusterOutput {
    /// RC_CHANNELS_OVERRIDE for ArduPilot, SET_ACTUATOR_CONTROL_TARGET otherwise.
    Auto,
    /// SET_ACTUATOR_CONTROL_TARGET, group 0, controls 0..n = thrusters in [-1, 1].
    ActuatorTarget,
    /// RC_CHANNELS_OVERRIDE, ch1 steering, ch3 throttle (PWM 1500 ± 400 µs).
    RcOverride,
}

/// A thruster command from the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustCommand {
    /// Each thruster's thrust as a fraction of its limit, in [-1, 1].
    pub thrusters: Vec<f64>,
    /// Throttle in [-1, 1]: with `yaw`, the skid-steer mix that gives `thrusters` best.
    pub surge: f64,
    /// Steering in [-1, 1] (positive turns to starboard): the differential part of that mix.
    pub yaw: f64,
}

/// A closed-loop thruster controller: telemetry in, thruster command out.
pub trait ThrustController: Send + std::fmt::Debug {
    /// The command for the measured state at vehicle time `time_s` (s): position η = [x north m,
    /// y east m, ψ rad], body velocity ν = [u m/s, v m/s, r rad/s].
    fn command(&mut self, time_s: f64, eta: [f64; 3], nu: [f64; 3]) -> ThrustCommand;
    /// Forgets internal state (the vehicle restarted; its clock went back).
    fn reset(&mut self);
}

/// Settings of a session.
#[derive(Clone, Debug)]
pub struct SessionConfig {
    /// Who steers.
    pub control: Control,
    /// When the run counts as met.
    pub until: Until,
    /// Thruster message choice.
    pub output: ThrusterOutput,
    /// Goal, local NED (north, east), m.
    pub goal: [f64; 2],
    /// Distance to the goal that counts as arrived, m.
    pub goal_tolerance: f64,
    /// Upload timing.
    pub upload: UploadConfig,
    /// Command timing.
    pub command: CommandConfig,
    /// Pause before asking again after the autopilot refused to arm or change mode.
    pub retry_pause: Duration,
    /// How long to wait for MISSION_CURRENT after the vehicle returns before re-uploading.
    pub resync_wait: Duration,
    /// The bridge's own system id (acks addressed to other systems are not ours).
    pub own_system: u8,
    /// The bridge's datum (`--home`): the origin of its local frame. None: the vehicle's first
    /// HOME_POSITION.
    pub datum: Option<Geodetic>,
    /// Rate of the feedback streams thruster control asks for, Hz of vehicle time.
    pub feedback_hz: f64,
    /// Thruster control does not close the loop on a position or attitude older than this
    /// (bridge time): it holds the boat (zero thrust) and says so.
    pub stale_after: Duration,
    /// ... nor on positions delivered at less than this, Hz of vehicle time.
    pub min_feedback_hz: f64,
    /// An upload the vehicle refuses as not ready (NO_SPACE, DENIED) is asked again after this
    /// pause ...
    pub not_ready_pause: Duration,
    /// ... at most this many times.
    pub not_ready_retries: u32,
}

impl SessionConfig {
    /// Defaults for `control` and `until` with the goal and its tolerance.
    pub fn new(control: Control, until: Until, goal: [f64; 2], goal_tolerance: f64) -> Self {
        Self {
            control,
            until,
            output: ThrusterOutput::Auto,
            goal,
            goal_tolerance,
            upload: UploadConfig::default(),
            command: CommandConfig::default(),
            retry_pause: Duration::from_millis(1000),
            resync_wait: Duration::from_millis(2500),
            own_system: 255,
            datum: None,
            feedback_hz: 20.0,
            stale_after: Duration::from_millis(500),
            min_feedback_hz: 4.0,
            not_ready_pause: Duration::from_secs(2),
            not_ready_retries: 15,
        }
    }
}

/// The mission to fly: items (without a home slot) and where they are locally.
#[derive(Clone, Debug)]
pub struct MissionPlan {
    /// ArduPilot's home slot item.
    pub home: MISSION_ITEM_INT_DATA,
    /// The waypoints, in order (the start is not one; the goal is the last).
    pub waypoints: Vec<MISSION_ITEM_INT_DATA>,
    /// The waypoints in local NED (north, east), m.
    pub local: Vec<[f64; 2]>,
}

/// The planned path behind a mission (for the summary).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlanInfo {
    /// Where the plan starts (the boat's position when it was made), local NED m.
    pub start: [f64; 2],
    /// The path's points, local NED m.
    pub points: Vec<[f64; 2]>,
    /// Its length, m.
    pub length_m: f64,
    /// The smallest clearance of the waypoint segments, m.
    pub min_segment_clearance_m: f64,
}

/// Builds the mission once the vehicle is ready: from the datum (`--home`, or the vehicle's
/// HOME_POSITION), where the boat is then (local NED about the datum, m) and the autopilot's
/// waypoint navigation as read from its parameters ([`WpNav`]; ArduPilot's defaults for what it
/// did not send). An error (the planner cannot reach the goal from there) ends the run.
pub type MissionBuilder = Box<
    dyn FnMut(Geodetic, [f64; 2], &WpNav) -> Result<(MissionPlan, Option<PlanInfo>), String> + Send,
>;

/// Where the mission comes from.
pub enum MissionSource {
    /// Built already (home given).
    Ready(MissionPlan),
    /// Built once the vehicle is ready, from the datum and the boat's position.
    FromHome(MissionBuilder),
}

impl std::fmt::Debug for MissionSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MissionSource::Ready(p) => f.debug_tuple("Ready").field(p).finish(),
            MissionSource::FromHome(_) => f.write_str("FromHome(..)"),
        }
    }
}

/// A message the bridge wants shown (terminal, and STATUSTEXT to a ground station).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Bridge clock, s.
    pub t_s: f64,
    /// Warning (true) or information.
    pub warning: bool,
    /// The text.
    pub text: String,
}

impl Event {
    /// MAVLink severity of the event.
    pub fn severity(&self) -> MavSeverity {
        if self.warning {
            MavSeverity::MAV_SEVERITY_WARNING
        } else {
            MavSeverity::MAV_SEVERITY_INFO
        }
    }
}

/// One telemetry sample of the boat's track.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackPoint {
    /// Bridge clock, s.
    pub t_s: f64,
    /// The vehicle's clock of the sample (`time_boot_ms`), s.
    pub vehicle_t_s: f64,
    /// North of the bridge's datum, m.
    pub x: f64,
    /// East, m.
    pub y: f64,
    /// Heading, rad.
    pub psi: f64,
}

/// Where the run stands, for the progress line.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Link state.
    pub link: LinkState,
    /// Stage name.
    pub stage: &'static str,
    /// Distance to the goal, m, once a position arrived.
    pub distance_to_goal: Option<f64>,
    /// Current waypoint (1-based, without home) and their number.
    pub waypoint: (u16, u16),
    /// During an upload: highest item asked and items in all.
    pub upload: Option<(u16, u16)>,
}

/// The outcome of a run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SessionReport {
    /// The `--until` condition was met.
    pub until_met: bool,
    /// The vehicle accepted the mission (at least once).
    pub uploaded: bool,
    /// The boat came within the goal tolerance.
    pub arrived: bool,
    /// A collision was seen (vehicle STATUSTEXT, or telemetry inside an obstacle).
    pub collided: bool,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// Duration of the first successful upload, s.
    pub upload_time_s: Option<f64>,
    /// Uploads started.
    pub uploads_started: u32,
    /// Uploads accepted.
    pub uploads_done: u32,
    /// Counters of the last upload.
    pub upload_stats: UploadStats,
    /// Items in the uploaded mission (with a home slot where there is one).
    pub mission_items: usize,
    /// Waypoints (without home).
    pub waypoints: usize,
    /// Times the link was lost.
    pub link_losses: u32,
    /// Times the vehicle came back after a loss.
    pub link_recoveries: u32,
    /// Times the autopilot refused a mode change or arming.
    pub refusals: u32,
    /// Thruster commands sent.
    pub thruster_commands: u64,
    /// RC overrides whose steering (ch1) was sent mirrored because the throttle (ch3) was
    /// below the dead zone on an ArduPilot that turns it round then ([`steering_mirrored`]).
    pub steering_mirrored: u64,
    /// Smallest clearance of the telemetry track to an obstacle, m.
    pub min_clearance_m: Option<f64>,
    /// Closest approach to the goal, m.
    pub min_distance_to_goal_m: Option<f64>,
    /// Bridge clock at arrival, s.
    pub arrival_time_s: Option<f64>,
    /// Which thruster message was used.
    pub thruster_output: Option<ThrusterOutput>,
    /// Bridge clock when the vehicle was first ready, s.
    pub ready_time_s: Option<f64>,
    /// Uploads the vehicle refused as not ready (NO_SPACE, DENIED), asked again.
    pub not_ready_uploads: u32,
    /// Stream requests repeated because a stream was delivered short.
    pub rate_requests_repeated: u32,
    /// Times thruster control held the boat on stale or slow feedback.
    pub stale_holds: u32,
    /// Positions the bridge could not place in its frame (no datum, no origin, 0/0).
    pub positions_dropped: u64,
    /// Where the boat was when the plan was made, local NED about the datum, m.
    pub plan_start: Option<[f64; 2]>,
    /// A moving scenario: AIS, re-plans, GUIDED targets.
    pub moving: Option<super::moving::MovingReport>,
}

#[derive(Debug)]
enum Stage {
    WaitVehicle,
    /// Waiting until the vehicle is ready; next requests at, next "waiting for" note at.
    Readying(Duration, Duration),
    Upload(Box<MissionUpload>, Duration),
    /// The vehicle refused the upload as not ready; upload again at.
    RetryUpload(Duration),
    Arm(Option<CommandRequest>, Duration),
    Mode(Option<CommandRequest>, Duration),
    Run,
    /// A person at a ground station took control: the bridge sends nothing to the vehicle until
    /// they start the mission again.
    Operator,
    Lost,
    Resync(Duration),
    Finished,
}

impl Stage {
    fn name(&self) -> &'static str {
        match self {
            Stage::WaitVehicle => "waiting for vehicle",
            Stage::Readying(..) => "waiting until the vehicle is ready",
            Stage::Upload(..) => "uploading",
            Stage::RetryUpload(_) => "vehicle not ready for the mission",
            Stage::Arm(..) => "arming",
            Stage::Mode(..) => "setting mode",
            Stage::Run => "running",
            Stage::Operator => "operator in control",
            Stage::Lost => "link lost",
            Stage::Resync(_) => "resyncing",
            Stage::Finished => "finished",
        }
    }
}

/// A clearance function: distance from a local NED point to the nearest obstacle, m.
pub type ClearanceFn = Box<dyn Fn(&Vec3) -> f64 + Send>;

/// One bridge run (see the module doc).
pub struct Session {
    cfg: SessionConfig,
    plan: MissionPlan,
    builder: Option<MissionBuilder>,
    controller: Option<Box<dyn ThrustController>>,
    clearance: Option<ClearanceFn>,
    view: VehicleView,
    stage: Stage,
    events: Vec<Event>,
    track: Vec<TrackPoint>,
    report: SessionReport,
    last_vehicle_time: f64,
    output: Option<ThrusterOutput>,
    run_since: Duration,
    /// The link was lost in the middle of an upload: whatever the vehicle holds on its return
    /// was never acknowledged to us, so upload again.
    upload_cut: bool,
    /// The wanted streams and their delivered rates.
    rates: RateMonitor,
    /// After a link loss: once ready again, resynchronise instead of planning.
    resuming: bool,
    /// Thruster control is holding the boat on stale feedback.
    holding: bool,
    /// STATUSTEXTs seen when the current command was sent (a refusal quotes the newer ones).
    texts_mark: usize,
    /// The planned path behind the mission, when the builder made one.
    plan_info: Option<PlanInfo>,
    /// What the operator did to take control, and when, while they have it.
    operator: Option<(String, Duration)>,
    /// A moving scenario ([`Session::set_moving`]): traffic and person from AIS, re-planned
    /// online; mission control steers in GUIDED instead of uploading a mission.
    moving: Option<Box<MovingSession>>,
    /// Replies to the ground station (acks of what it asked the bridge itself).
    gcs_out: Vec<MavMessage>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("stage", &self.stage)
            .field("report", &self.report)
            .finish_non_exhaustive()
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

impl Session {
    /// A session flying `plan`. Thruster control needs a `controller`; `clearance` (optional)
    /// watches the telemetry track for collisions.
    pub fn new(
        cfg: SessionConfig,
        mission: MissionSource,
        controller: Option<Box<dyn ThrustController>>,
        clearance: Option<ClearanceFn>,
    ) -> Self {
        let (plan, builder) = match mission {
            MissionSource::Ready(p) => (p, None),
            MissionSource::FromHome(b) => (
                MissionPlan {
                    home: Default::default(),
                    waypoints: Vec::new(),
                    local: Vec::new(),
                },
                Some(b),
            ),
        };
        let report = SessionReport {
            waypoints: plan.waypoints.len(),
            ..Default::default()
        };
        let fb = cfg.feedback_hz;
        let wanted: Vec<(u32, f64)> = match cfg.control {
            // the bridge's own picture of the boat (collisions, arrival)
            Control::Mission => vec![(stream::GLOBAL_POSITION_INT, 5.0)],
            Control::Thrusters => vec![
                (stream::GLOBAL_POSITION_INT, fb),
                (stream::LOCAL_POSITION_NED, fb),
                (stream::ATTITUDE, fb),
            ],
        };
        let rates = RateMonitor::new(&wanted);
        Self {
            cfg,
            plan,
            builder,
            controller,
            clearance,
            view: VehicleView::default(),
            stage: Stage::WaitVehicle,
            events: Vec::new(),
            track: Vec::new(),
            report,
            last_vehicle_time: f64::NEG_INFINITY,
            output: None,
            run_since: Duration::ZERO,
            upload_cut: false,
            rates,
            resuming: false,
            holding: false,
            texts_mark: 0,
            plan_info: None,
            operator: None,
            moving: None,
            gcs_out: Vec::new(),
        }
    }

    /// Makes this a moving-scenario run (see [`super::moving`]): AIS from both links becomes
    /// the traffic and the person, the boat re-plans online; mission control steers the vehicle
    /// in GUIDED with SET_POSITION_TARGET_GLOBAL_INT (no mission is uploaded), thruster control
    /// streams the moving pilot's commands.
    pub fn set_moving(&mut self, moving: MovingSession) {
        if self.cfg.control == Control::Mission {
            // GUIDED needs a fresh position for every target, more often than AUTO's picture
            self.rates = RateMonitor::new(&[(stream::GLOBAL_POSITION_INT, 10.0)]);
        }
        self.report.moving = Some(moving.report());
        self.moving = Some(Box::new(moving));
    }

    /// The moving part of the run, if it is one.
    pub fn moving(&self) -> Option<&MovingSession> {
        self.moving.as_deref()
    }

    /// Drains the replies to the ground station (COMMAND_ACKs of commands addressed to the
    /// bridge's component).
    pub fn take_gcs_replies(&mut self) -> Vec<MavMessage> {
        std::mem::take(&mut self.gcs_out)
    }

    /// The planned path behind the mission, once planned from where the boat was.
    pub fn plan_info(&self) -> Option<&PlanInfo> {
        self.plan_info.as_ref()
    }

    /// The vehicle as seen so far.
    pub fn vehicle(&self) -> &VehicleView {
        &self.view
    }

    /// The mission (empty until home is known when built from the vehicle's home).
    pub fn mission(&self) -> &MissionPlan {
        &self.plan
    }

    /// The report so far.
    pub fn report(&self) -> &SessionReport {
        &self.report
    }

    /// The boat's track from telemetry.
    pub fn track(&self) -> &[TrackPoint] {
        &self.track
    }

    /// True once the run is over (met or failed).
    pub fn finished(&self) -> bool {
        matches!(self.stage, Stage::Finished)
    }

    /// Drains the events since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// Where the run stands.
    pub fn progress(&self, now: Duration) -> Progress {
        let t = &self.view.telemetry;
        let total = self.plan.waypoints.len() as u16;
        let offset = u16::from(self.has_home_slot());
        let current = self
            .view
            .mission_current
            // a vehicle may report any seq (65535 overflowed here: found by the bridge_session
            // fuzz target)
            .map(|c| c.saturating_sub(offset).saturating_add(1))
            .unwrap_or(0)
            .min(total);
        Progress {
            link: self.view.link(now),
            stage: self.stage.name(),
            distance_to_goal: t.has_position.then(|| self.distance_to_goal()),
            waypoint: (current, total),
            upload: match &self.stage {
                Stage::Upload(up, _) => Some((
                    up.highest_asked().map_or(0, |h| h + 1),
                    up.items().len() as u16,
                )),
                _ => None,
            },
        }
    }

    fn has_home_slot(&self) -> bool {
        self.view.identity.is_some_and(|i| i.has_home_slot())
    }

    /// The goal now and how near its estimate counts as arrived: the scenario's goal, or in a
    /// moving run the person as the bridge predicts them ([`MovingSession::goal`]).
    fn goal_now(&self, now: Duration) -> ([f64; 2], f64) {
        match &self.moving {
            Some(m) => m.goal(now, self.cfg.goal_tolerance),
            None => (self.cfg.goal, self.cfg.goal_tolerance),
        }
    }

    fn distance_to_goal_at(&self, now: Duration) -> f64 {
        let t = &self.view.telemetry;
        let g = self.goal_now(now).0;
        (t.x - g[0]).hypot(t.y - g[1])
    }

    fn distance_to_goal(&self) -> f64 {
        let t = &self.view.telemetry;
        let now = t.position_at.unwrap_or_default();
        self.distance_to_goal_at(now)
    }

    fn event(&mut self, now: Duration, warning: bool, text: impl Into<String>) {
        let text = text.into();
        tracing::info!(t = secs(now), warning, %text, "bridge event");
        self.events.push(Event {
            t_s: secs(now),
            warning,
            text,
        });
    }

    fn target(&self) -> (u8, u8) {
        self.view
            .identity
            .map_or((1, 1), |i| (i.system_id, i.component_id))
    }

    fn run_mode(&self) -> u32 {
        match self.cfg.control {
            Control::Mission if self.moving.is_some() => mode::GUIDED,
            Control::Mission => mode::AUTO,
            Control::Thrusters => mode::MANUAL,
        }
    }

    fn finish(&mut self, now: Duration, met: bool, failure: Option<String>) {
        self.report.until_met = met;
        if let Some(f) = &failure {
            self.event(now, true, f.clone());
        }
        self.report.failure = failure;
        self.stage = Stage::Finished;
    }

    /// Ends the run from outside (the driver's timeout or Ctrl-C): stops the boat.
    pub fn abort(&mut self, now: Duration, why: &str) -> Vec<MavMessage> {
        if self.finished() {
            return Vec::new();
        }
        // the operator is in control: stopping the boat is theirs to do
        let out = if self.operator.is_some() {
            Vec::new()
        } else {
            self.stop_messages(now)
        };
        self.finish(now, false, Some(why.to_string()));
        out
    }

    /// The streams the bridge needs (thruster control: its feedback at
    /// [`SessionConfig::feedback_hz`]; mission control: its own picture of the boat), asked
    /// with MAV_CMD_SET_MESSAGE_INTERVAL, and asked again while delivered short
    /// ([`super::rates`]; the acks are not waited for).
    fn rate_requests(&mut self, now: Duration) -> Vec<MavMessage> {
        let due = self.rates.due(now);
        self.report.rate_requests_repeated = self.rates.repeats;
        let (sys, comp) = self.target();
        let mut out = Vec::new();
        for RateRequest {
            id,
            hz,
            delivered_hz,
        } in due
        {
            if let Some(d) = delivered_hz {
                self.event(
                    now,
                    true,
                    format!(
                        "{} delivered at {d:.1} Hz, asked {hz:.0} Hz: asking again",
                        stream::name(id)
                    ),
                );
            }
            out.extend(
                CommandRequest::new(
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    [id as f32, (1e6 / hz) as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
                    sys,
                    comp,
                    self.cfg.command,
                )
                .start(now),
            );
        }
        out
    }

    /// While waiting for readiness: ask for what the vehicle does not stream by itself (home,
    /// the EKF origin an ArduPilot's LOCAL_POSITION_NED is about).
    fn readiness_requests(&self, now: Duration) -> Vec<MavMessage> {
        let (sys, comp) = self.target();
        let mut ids = Vec::new();
        if self.view.home.is_none() {
            ids.push(stream::HOME_POSITION);
        }
        let ardupilot = self.view.identity.is_some_and(|i| i.has_home_slot());
        if ardupilot && self.view.origin.is_none() {
            ids.push(stream::GPS_GLOBAL_ORIGIN);
        }
        let mut out: Vec<MavMessage> = ids
            .into_iter()
            .flat_map(|id| {
                CommandRequest::new(
                    MavCmd::MAV_CMD_REQUEST_MESSAGE,
                    [id as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    sys,
                    comp,
                    self.cfg.command,
                )
                .start(now)
            })
            .collect();
        if ardupilot {
            // how its waypoint navigation cuts corners (gcs::corner): asked by name, an
            // unknown name gets no answer
            // and the RC dead zones and servo functions its RC override goes through
            for name in WpNav::PARAMS.into_iter().chain(RC_PARAMS) {
                if !self.view.params.contains_key(name) {
                    out.push(MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                        param_index: -1,
                        target_system: sys,
                        target_component: comp,
                        param_id: name.into(),
                    }));
                }
            }
        }
        out
    }

    /// Readiness: ask, check, note what is missing every 10 s; once ready, plan from where
    /// the boat is and upload (or, after a link loss, resynchronise).
    fn step_readying(&mut self, now: Duration) -> Vec<MavMessage> {
        let Stage::Readying(next_ask, next_note) = &mut self.stage else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let ask = now >= *next_ask;
        if ask {
            *next_ask = now + Duration::from_secs(2);
        }
        let note = now >= *next_note;
        if note {
            *next_note = now + Duration::from_secs(10);
        }
        if ask {
            out.extend(self.readiness_requests(now));
        }
        if self.view.datum.is_none() {
            if let Some(home) = self.view.home {
                self.view.set_datum(home);
                self.event(
                    now,
                    false,
                    format!("home {home}: the bridge's frame is about it"),
                );
            }
        }
        let missing = super::ready::missing(&self.view);
        if missing.is_empty() {
            out.extend(self.on_ready(now));
        } else if note {
            self.event(
                now,
                false,
                format!("waiting for the vehicle: {}", missing.join("; ")),
            );
        }
        out
    }

    fn on_ready(&mut self, now: Duration) -> Vec<MavMessage> {
        let t = self.view.telemetry;
        let here = [t.x, t.y];
        self.report.ready_time_s.get_or_insert(secs(now));
        self.event(
            now,
            false,
            format!(
                "vehicle ready: boat at N {:.2} E {:.2} m ({:?}); EKF origin {}",
                here[0],
                here[1],
                t.source,
                self.view
                    .origin
                    .map_or("not sent".to_string(), |o| o.to_string())
            ),
        );
        if self.resuming {
            self.resuming = false;
            self.stage = Stage::Resync(now);
            return Vec::new();
        }
        if self.moving.is_some() {
            // no mission: the boat is steered online from where it is
            self.report.plan_start = Some(here);
            return self.start_arm(now);
        }
        if let Some(mut b) = self.builder.take() {
            let datum = self.view.datum.expect("ready implies a datum");
            let params = &self.view.params;
            let nav = WpNav::from_params(|n| params.get(n).copied());
            let read: Vec<String> = WpNav::PARAMS
                .iter()
                .filter_map(|n| params.get(*n).map(|v| format!("{n} {v}")))
                .collect();
            self.event(
                now,
                false,
                format!(
                    "autopilot waypoint navigation: {} of {} parameters read ({}); corner radius \
                     {:.2} m, accel {:.2} m/s², jerk {:.2} m/s³",
                    read.len(),
                    WpNav::PARAMS.len(),
                    if read.is_empty() {
                        "ArduPilot's defaults".to_string()
                    } else {
                        read.join(", ")
                    },
                    nav.corner_radius(),
                    nav.accel,
                    nav.jerk
                ),
            );
            match b(datum, here, &nav) {
                Ok((plan, info)) => {
                    self.report.waypoints = plan.waypoints.len();
                    self.report.plan_start = Some(here);
                    self.plan = plan;
                    self.plan_info = info;
                }
                Err(e) => {
                    self.finish(
                        now,
                        false,
                        Some(format!(
                            "cannot plan from where the boat is (N {:.2} E {:.2}): {e}",
                            here[0], here[1]
                        )),
                    );
                    return Vec::new();
                }
            }
        }
        self.start_upload(now)
    }

    fn start_upload(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.operator.is_some() {
            // the operator took control before the upload began (found by the bridge_session
            // fuzz target): it starts on hand-back
            self.stage = Stage::Operator;
            return Vec::new();
        }
        let (sys, comp) = self.target();
        let items = mission_items(
            self.plan.home.clone(),
            &self.plan.waypoints,
            self.has_home_slot(),
        );
        self.report.mission_items = items.len();
        self.report.uploads_started += 1;
        self.upload_cut = false;
        let mut up =
            MissionUpload::new(items, sys, comp, self.cfg.upload).from_system(self.cfg.own_system);
        let out = up.start(now);
        let n = up.items().len();
        self.event(now, false, format!("uploading {n} mission items"));
        self.stage = Stage::Upload(Box::new(up), now);
        out
    }

    fn start_arm(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.operator.is_some() {
            self.stage = Stage::Operator;
            return Vec::new();
        }
        if self.view.armed {
            return self.start_mode(now);
        }
        self.stage = Stage::Arm(None, now);
        self.step_arm(now)
    }

    fn start_mode(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.view.custom_mode == self.run_mode() && self.view.armed {
            return self.start_run(now);
        }
        self.stage = Stage::Mode(None, now);
        self.step_mode(now)
    }

    fn start_run(&mut self, now: Duration) -> Vec<MavMessage> {
        self.holding = false;
        let what = match self.cfg.control {
            Control::Mission if self.moving.is_some() => {
                "GUIDED: steering with position targets from the online re-plan"
            }
            Control::Mission => "AUTO: following the mission",
            Control::Thrusters => "driving the thrusters",
        };
        self.event(now, false, what);
        self.stage = Stage::Run;
        self.run_since = now;
        Vec::new()
    }

    fn step_arm(&mut self, now: Duration) -> Vec<MavMessage> {
        self.step_command(now)
    }

    fn step_mode(&mut self, now: Duration) -> Vec<MavMessage> {
        self.step_command(now)
    }

    /// Arm or mode change: (re)send the command when due, follow its ack, pause and ask again
    /// after a refusal.
    fn step_command(&mut self, now: Duration) -> Vec<MavMessage> {
        enum Next {
            Wait(Vec<MavMessage>),
            Accepted,
            Refused(CommandStatus),
        }
        let target_mode = self.run_mode();
        let (sys, comp) = self.target();
        let cfg = self.cfg.command;
        let pause = self.cfg.retry_pause;
        let own = self.cfg.own_system;
        let (is_arm, slot, retry_at) = match &mut self.stage {
            Stage::Arm(c, r) => (true, c, r),
            Stage::Mode(c, r) => (false, c, r),
            _ => return Vec::new(),
        };
        let next = match slot {
            None if now >= *retry_at => {
                let c = if is_arm {
                    CommandRequest::arm(true, sys, comp, cfg)
                } else {
                    CommandRequest::set_mode(target_mode, sys, comp, cfg)
                };
                let mut c = c.from_system(own);
                let out = c.start(now);
                *slot = Some(c);
                self.texts_mark = self.view.statustexts.len();
                Next::Wait(out)
            }
            None => Next::Wait(Vec::new()),
            Some(c) => {
                let out = c.on_tick(now);
                match c.status() {
                    CommandStatus::Pending => Next::Wait(out),
                    CommandStatus::Acked(MavResult::MAV_RESULT_ACCEPTED) => Next::Accepted,
                    other => {
                        *slot = None;
                        *retry_at = now + pause;
                        Next::Refused(other)
                    }
                }
            }
        };
        let what = if is_arm {
            "arming".to_string()
        } else {
            format!("mode {}", mode::name(target_mode))
        };
        match next {
            Next::Wait(out) => out,
            Next::Accepted if is_arm => {
                // the ack is authoritative; the next heartbeat will say the same
                self.view.armed = true;
                self.event(now, false, "armed");
                self.start_mode(now)
            }
            Next::Accepted => {
                self.view.custom_mode = target_mode;
                self.event(now, false, format!("{what} accepted"));
                self.start_run(now)
            }
            Next::Refused(status) => {
                self.report.refusals += 1;
                let mut why = match status {
                    CommandStatus::Acked(r) => format!("{r:?}"),
                    _ => "no answer".to_string(),
                };
                // the vehicle's reason (ArduPilot: "PreArm: ...", "Flight mode change failed")
                let said: Vec<&str> = self
                    .view
                    .statustexts
                    .iter()
                    .skip(self.texts_mark)
                    .map(|(_, t)| t.as_str())
                    .collect();
                if !said.is_empty() {
                    why.push_str(&format!(": \"{}\"", said.join("\"; \"")));
                }
                self.event(now, true, format!("{what} refused ({why}); retrying"));
                Vec::new()
            }
        }
    }

    /// Messages that stop the boat: zero thrust (thruster control) and HOLD.
    fn stop_messages(&mut self, now: Duration) -> Vec<MavMessage> {
        let mut out = Vec::new();
        if self.cfg.control == Control::Thrusters {
            out.extend(self.thrust_message(now, &self.zero_command()));
        }
        let (sys, comp) = self.target();
        if self.view.identity.is_some() {
            let mut hold = CommandRequest::set_mode(mode::HOLD, sys, comp, self.cfg.command);
            out.extend(hold.start(now));
        }
        out
    }

    fn zero_command(&self) -> ThrustCommand {
        ThrustCommand {
            thrusters: vec![0.0; 8],
            surge: 0.0,
            yaw: 0.0,
        }
    }

    fn resolved_output(&mut self) -> ThrusterOutput {
        if let Some(o) = self.output {
            return o;
        }
        let o = match self.cfg.output {
            ThrusterOutput::Auto => {
                if self.has_home_slot() {
                    ThrusterOutput::RcOverride
                } else {
                    ThrusterOutput::ActuatorTarget
                }
            }
            other => other,
        };
        self.output = Some(o);
        self.report.thruster_output = Some(o);
        o
    }

    fn thrust_message(&mut self, now: Duration, c: &ThrustCommand) -> Option<MavMessage> {
        self.view.identity?;
        let (sys, comp) = self.target();
        let msg = match self.resolved_output() {
            ThrusterOutput::RcOverride => {
                // 1500 ± 400 µs, the usual RC range (1100-1900), outside an ArduPilot's dead
                // zone about 1500 (RCn_DZ, read; Rover's default 30 µs on steering and
                // throttle): it maps 1500 + dz .. 1900 onto 0 .. 1, so a command f ≠ 0 is
                // sent as 1500 ± (dz + |f| (400 - dz)) and not lost in the dead zone
                let ardupilot = self.has_home_slot();
                let dz = |n: &str| {
                    if ardupilot {
                        self.view
                            .params
                            .get(n)
                            .copied()
                            .unwrap_or(30.0)
                            .clamp(0.0, 399.0)
                    } else {
                        0.0
                    }
                };
                let pwm = |f: f64, dz: f64| {
                    let f = f.clamp(-1.0, 1.0);
                    if f.abs() < 1e-4 {
                        1500
                    } else {
                        (1500.0 + f.signum() * (dz + f.abs() * (400.0 - dz))).round() as u16
                    }
                };
                let dz3 = dz("RC3_DZ");
                let chan3_raw = pwm(c.surge, dz3);
                let mut chan1_raw = pwm(c.yaw, dz("RC1_DZ"));
                let params = &self.view.params;
                if ardupilot && steering_mirrored(|n| params.get(n).copied(), chan3_raw, dz3) {
                    // the autopilot mirrors it back: the rudder gets what was meant
                    chan1_raw = 3000 - chan1_raw;
                    self.report.steering_mirrored += 1;
                }
                MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
                    chan1_raw,
                    chan2_raw: u16::MAX, // UINT16_MAX: leave this channel alone
                    chan3_raw,
                    chan4_raw: u16::MAX,
                    chan5_raw: u16::MAX,
                    chan6_raw: u16::MAX,
                    chan7_raw: u16::MAX,
                    chan8_raw: u16::MAX,
                    target_system: sys,
                    target_component: comp,
                    ..Default::default()
                })
            }
            _ => {
                let mut controls = [0f32; 8];
                for (dst, src) in controls.iter_mut().zip(&c.thrusters) {
                    *dst = src.clamp(-1.0, 1.0) as f32;
                }
                MavMessage::SET_ACTUATOR_CONTROL_TARGET(SET_ACTUATOR_CONTROL_TARGET_DATA {
                    time_usec: now.as_micros() as u64,
                    controls,
                    group_mlx: 0,
                    target_system: sys,
                    target_component: comp,
                })
            }
        };
        self.report.thruster_commands += 1;
        Some(msg)
    }

    /// Feeds one message from the vehicle. Returns messages to send to the vehicle.
    pub fn on_message(
        &mut self,
        now: Duration,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Vec<MavMessage> {
        let was = self.view.link(now);
        let positions = self.view.telemetry.position_count;
        let heartbeat = self.view.on_message(now, header, msg);
        let mut out = Vec::new();
        if self.view.identity.is_none() || header.system_id != u32::from(self.target().0) {
            return out;
        }
        self.report.positions_dropped = self.view.positions_dropped;
        let stamped = match msg {
            MavMessage::GLOBAL_POSITION_INT(p) => {
                Some((stream::GLOBAL_POSITION_INT, p.time_boot_ms))
            }
            MavMessage::LOCAL_POSITION_NED(p) => Some((stream::LOCAL_POSITION_NED, p.time_boot_ms)),
            MavMessage::ATTITUDE(a) => Some((stream::ATTITUDE, a.time_boot_ms)),
            _ => None,
        };
        if let Some((id, ms)) = stamped {
            self.rates.on_message(now, id, f64::from(ms) / 1000.0);
        }
        if self.view.telemetry.position_count > positions {
            self.on_position(now);
        }
        if let MavMessage::AIS_VESSEL(a) = msg {
            self.on_ais(now, a, Source::Vehicle);
        }
        if heartbeat && was == LinkState::Lost {
            self.report.link_recoveries += 1;
            self.event(now, false, "vehicle is back");
        }
        match &mut self.stage {
            Stage::WaitVehicle if heartbeat => {
                let id = self.view.identity.expect("identity set by a heartbeat");
                self.event(
                    now,
                    false,
                    format!(
                        "vehicle {} ({:?}, {:?}); home slot: {}",
                        id.system_id,
                        id.autopilot,
                        id.mavtype,
                        if id.has_home_slot() { "yes" } else { "no" }
                    ),
                );
                if let Some(d) = self.cfg.datum {
                    self.view.set_datum(d);
                }
                self.stage = Stage::Readying(now, now);
                out = self.on_tick_stage(now);
            }
            Stage::Upload(up, started) => {
                let started = *started;
                out = up.on_message(now, header, msg);
                out.extend(self.after_upload_step(now, started));
            }
            Stage::Arm(Some(c), _) | Stage::Mode(Some(c), _) => {
                c.on_message(now, header, msg);
                out = self.on_tick_stage(now);
            }
            Stage::Lost if heartbeat => {
                // a restarted vehicle boots again: wait until it is ready, then resynchronise
                self.view.reset_mission_state();
                self.rates.reset();
                self.resuming = true;
                self.stage = Stage::Readying(now, now + Duration::from_secs(10));
            }
            Stage::Operator if heartbeat => {
                // the operator started the run mode themselves (e.g. AUTO from the RC switch);
                // heartbeats sent before their action may still be in flight
                let since = self.operator.as_ref().map_or(now, |o| o.1);
                if self.cfg.control == Control::Mission
                    && now >= since + Duration::from_millis(1500)
                    && self.view.custom_mode == self.run_mode()
                    && self.view.armed
                {
                    out = self.operator_handed_back(now);
                }
            }
            _ => {}
        }
        out
    }

    fn after_upload_step(&mut self, now: Duration, started: Duration) -> Vec<MavMessage> {
        let Stage::Upload(up, _) = &self.stage else {
            return Vec::new();
        };
        self.report.upload_stats = up.stats();
        match up.status().clone() {
            UploadStatus::Done => {
                let dt = secs(now.saturating_sub(started));
                self.report.uploaded = true;
                self.report.uploads_done += 1;
                self.report.upload_time_s.get_or_insert(dt);
                let n = up.items().len();
                self.event(
                    now,
                    false,
                    format!("mission accepted: {n} items in {dt:.3} s"),
                );
                if self.cfg.until == Until::Uploaded {
                    self.finish(now, true, None);
                    Vec::new()
                } else {
                    self.start_arm(now)
                }
            }
            UploadStatus::Failed(UploadError::Rejected(r))
                if matches!(
                    r,
                    MavMissionResult::MAV_MISSION_NO_SPACE | MavMissionResult::MAV_MISSION_DENIED
                ) && self.report.not_ready_uploads < self.cfg.not_ready_retries =>
            {
                // ArduPilot's mission store is not up while it boots ("Only 0 items are
                // supported"); a second uploader is DENIED: not a verdict, ask again later
                self.report.not_ready_uploads += 1;
                let said = self
                    .view
                    .last_text()
                    .map_or(String::new(), |t| format!(", \"{t}\""));
                let pause = self.cfg.not_ready_pause;
                self.event(
                    now,
                    true,
                    format!(
                        "vehicle refused the mission ({r:?}{said}): not ready yet, \
                         uploading again in {:.0} s ({}/{})",
                        pause.as_secs_f64(),
                        self.report.not_ready_uploads,
                        self.cfg.not_ready_retries
                    ),
                );
                self.stage = Stage::RetryUpload(now + pause);
                Vec::new()
            }
            UploadStatus::Failed(e) => {
                let tries = if self.report.not_ready_uploads > 0 {
                    format!(
                        " (after {} refusals as not ready)",
                        self.report.not_ready_uploads
                    )
                } else {
                    String::new()
                };
                self.finish(
                    now,
                    false,
                    Some(format!("mission upload failed: {e}{tries}")),
                );
                Vec::new()
            }
            _ => Vec::new(),
        }
    }

    fn on_position(&mut self, now: Duration) {
        let t = self.view.telemetry;
        if t.time_s < self.last_vehicle_time - 0.5 {
            // the vehicle's clock went back: it restarted
            if let Some(c) = self.controller.as_mut() {
                c.reset();
            }
            if let Some(tc) = self.moving.as_mut().and_then(|m| m.pilot.track.as_mut()) {
                tc.reset();
            }
        }
        if let Some(m) = self.moving.as_mut() {
            m.clock.sample(now, t.time_s);
            m.picture.on_sample(t.time_s);
            m.watch(now, [t.x, t.y]);
        }
        let went_back = t.time_s < self.last_vehicle_time - 0.5;
        let gap = t.time_s - self.last_vehicle_time;
        self.last_vehicle_time = t.time_s;
        let prev = self.track.last().copied();
        self.track.push(TrackPoint {
            t_s: secs(now),
            vehicle_t_s: t.time_s,
            x: t.x,
            y: t.y,
            psi: t.psi,
        });
        let d = self.distance_to_goal();
        let r = &mut self.report;
        r.min_distance_to_goal_m = Some(r.min_distance_to_goal_m.map_or(d, |m: f64| m.min(d)));
        if let Some(f) = &self.clearance {
            // the track between two samples is the straight line between them (the boat cannot
            // jump): a run whose track crossed an obstacle between samples collided too; not
            // across a restart or a long gap (link loss), where the boat may have been moved
            let here = Vec3::new(t.x, t.y, 0.0);
            let mut c = f(&here);
            if let Some(p) = prev.filter(|_| !went_back && gap <= 2.0) {
                let from = Vec3::new(p.x, p.y, 0.0);
                let n = ((here - from).norm() / 0.05).ceil().min(2000.0) as usize;
                for k in 1..n {
                    c = c.min(f(&(from + (here - from) * (k as f64 / n as f64))));
                }
            }
            r.min_clearance_m = Some(r.min_clearance_m.map_or(c, |m: f64| m.min(c)));
            if c < 0.0 && !r.collided {
                r.collided = true;
                self.event(
                    now,
                    true,
                    format!(
                        "collision: boat inside an obstacle at ({:.1}, {:.1})",
                        t.x, t.y
                    ),
                );
            }
        }
    }

    fn on_tick_stage(&mut self, now: Duration) -> Vec<MavMessage> {
        match &mut self.stage {
            Stage::Readying(..) => self.step_readying(now),
            Stage::RetryUpload(at) if now >= *at => self.start_upload(now),
            Stage::Upload(up, started) => {
                let started = *started;
                let mut out = up.on_tick(now);
                out.extend(self.after_upload_step(now, started));
                out
            }
            Stage::Arm(..) => self.step_arm(now),
            Stage::Mode(..) => self.step_mode(now),
            _ => Vec::new(),
        }
    }

    /// Advances the clock (call at the command rate, ≥ 10 Hz). Returns messages to send.
    pub fn on_tick(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.finished() {
            return Vec::new();
        }
        if (self.view.collision_reported || self.report.collided) && !self.report.arrived {
            self.report.collided = true;
            let out = if self.operator.is_some() {
                Vec::new() // the operator is in control
            } else {
                self.stop_messages(now)
            };
            self.finish(now, false, Some("collision reported; run stopped".into()));
            return out;
        }
        let link = self.view.link(now);
        let active = !matches!(
            self.stage,
            Stage::WaitVehicle | Stage::Readying(..) | Stage::Lost | Stage::Operator
        ) || (self.resuming && matches!(self.stage, Stage::Readying(..)));
        if active && link == LinkState::Lost {
            self.report.link_losses += 1;
            self.event(
                now,
                true,
                format!(
                    "link lost: no heartbeat for {} s; zero thrust, HOLD",
                    LINK_TIMEOUT.as_secs_f64()
                ),
            );
            // not over the operator's head (found by the bridge_session fuzz target: the link
            // was lost in a readiness stage after the operator took control)
            let out = if self.operator.is_some() {
                Vec::new()
            } else {
                self.stop_messages(now)
            };
            self.upload_cut = matches!(self.stage, Stage::Upload(..));
            self.stage = Stage::Lost;
            return out;
        }
        let mut out = if matches!(self.stage, Stage::WaitVehicle | Stage::Lost) {
            Vec::new()
        } else {
            self.rate_requests(now)
        };
        out.extend(self.on_tick_stage(now));
        match self.stage {
            // keep the thrusters at zero in case the vehicle hears us, unless the operator has
            // control (found by the bridge_session fuzz target: the link came back, the operator
            // took control while the vehicle readied again, and the link was lost again)
            Stage::Lost if self.cfg.control == Control::Thrusters && self.operator.is_none() => {
                out.extend(self.thrust_message(now, &self.zero_command()));
            }
            Stage::Arm(..) | Stage::Mode(..) if self.cfg.control == Control::Thrusters => {
                out.extend(self.thrust_message(now, &self.zero_command()));
            }
            Stage::Resync(since) => out.extend(self.step_resync(now, since)),
            Stage::Run => out.extend(self.step_run(now)),
            _ => {}
        }
        out
    }

    /// Feeds one message a ground station sends to the vehicle through the bridge (see
    /// [`super::component`]): the operator wins. Returns messages to send to the vehicle.
    pub fn on_operator(&mut self, now: Duration, msg: &MavMessage) -> Vec<MavMessage> {
        if self.finished() || self.view.identity.is_none() {
            return Vec::new();
        }
        if let MavMessage::AIS_VESSEL(a) = msg {
            self.on_ais(now, a, Source::GroundStation);
            return Vec::new();
        }
        if self.bridge_command(now, msg) {
            return Vec::new();
        }
        let Some(action) = operator_action(msg, self.target().0, self.run_mode()) else {
            return Vec::new();
        };
        match action {
            OperatorAction::TookControl(what) => {
                self.operator_took_control(now, format!("operator: {what}"));
                Vec::new()
            }
            OperatorAction::HandBack if self.operator.is_some() => self.operator_handed_back(now),
            OperatorAction::HandBack => Vec::new(),
            OperatorAction::ReplacedMission
                if self.cfg.control == Control::Mission
                    && self.cfg.until == Until::Arrived
                    && self.report.uploaded =>
            {
                self.operator = Some(("operator: new mission".into(), now));
                self.finish(
                    now,
                    false,
                    Some(
                        "the operator uploaded or cleared a mission: --until arrived can no \
                         longer be met with the bridge's mission"
                            .into(),
                    ),
                );
                Vec::new()
            }
            OperatorAction::ReplacedMission => Vec::new(),
        }
    }

    /// Adds an information event (shown on the terminal and sent to ground stations).
    pub fn note(&mut self, now: Duration, text: impl Into<String>) {
        self.event(now, false, text);
    }

    /// Whether a person at a ground station has control (the bridge commands nothing).
    pub fn operator_in_control(&self) -> bool {
        self.operator.is_some()
    }

    fn operator_took_control(&mut self, now: Duration, what: String) {
        // from any stage that sends the vehicle anything: an upload under way is abandoned
        // too (it starts again on hand-back), and a lost link is not recovered over the
        // operator's head
        let active = matches!(
            self.stage,
            Stage::Upload(..)
                | Stage::Arm(..)
                | Stage::Mode(..)
                | Stage::Run
                | Stage::Lost
                | Stage::Resync(_)
        );
        let first = self.operator.is_none();
        self.operator = Some((what.clone(), now));
        if active {
            self.stage = Stage::Operator;
        }
        if first {
            self.event(
                now,
                true,
                format!(
                    "{what}: the operator has control; the bridge stops commanding until the \
                     mission is started again (MISSION_START or {})",
                    mode::name(self.run_mode())
                ),
            );
        }
    }

    fn operator_handed_back(&mut self, now: Duration) -> Vec<MavMessage> {
        self.operator = None;
        self.event(
            now,
            false,
            "the operator started the mission again; resuming",
        );
        match self.stage {
            // an upload the operator interrupted (or never acknowledged) starts again
            Stage::Operator if self.moving.is_some() => self.start_arm(now),
            Stage::Operator if !self.report.uploaded || self.upload_cut => self.start_upload(now),
            Stage::Operator => self.start_arm(now),
            _ => Vec::new(),
        }
    }

    fn step_resync(&mut self, now: Duration, since: Duration) -> Vec<MavMessage> {
        if self.moving.is_some() {
            self.event(now, false, "vehicle is back; steering it again");
            return self.start_arm(now);
        }
        let want = self.plan.waypoints.len() as u16;
        if self.upload_cut {
            // the vehicle may hold as many items as ours (the upload got through, its ACK did
            // not), or part of an older mission: only an acknowledged upload counts
            self.event(
                now,
                true,
                "the link was lost during the upload; uploading again",
            );
            return self.start_upload(now);
        }
        match self.view.mission_total {
            Some(total) if total == want => {
                self.event(now, false, "vehicle still holds the mission; resuming");
                self.start_arm(now)
            }
            Some(_) => {
                self.event(now, true, "vehicle lost the mission; uploading again");
                self.start_upload(now)
            }
            None if now.saturating_sub(since) >= self.cfg.resync_wait => {
                self.event(
                    now,
                    true,
                    "no mission state from the vehicle; uploading again",
                );
                self.start_upload(now)
            }
            None => Vec::new(),
        }
    }

    fn step_run(&mut self, now: Duration) -> Vec<MavMessage> {
        let t = self.view.telemetry;
        let (goal, within) = self.goal_now(now);
        let arrived = t.has_position && self.distance_to_goal_at(now) <= within;
        if arrived {
            self.report.arrived = true;
            self.report.arrival_time_s = Some(secs(now));
            let d = self.distance_to_goal_at(now);
            let what = match self
                .moving
                .as_ref()
                .map(|m| m.picture.person(m.clock.now(now).unwrap_or(0.0)))
            {
                Some(Some((_, _, u))) => format!(
                    "the person (predicted at N {:.1} E {:.1}, AIS error ≤ {u:.2} m)",
                    goal[0], goal[1]
                ),
                _ => "the goal".to_string(),
            };
            self.event(now, false, format!("arrived: {d:.2} m from {what}"));
            let out = self.stop_messages(now);
            // a run whose track crossed an obstacle is never met
            let met = self.cfg.until == Until::Arrived && !self.report.collided;
            self.finish(now, met, None);
            return out;
        }
        // the autopilot left the mode (e.g. a restart without the link noticing): set it again;
        // only heartbeats sent well after the mode change count (older ones may be in flight)
        let fresh = self
            .view
            .last_heartbeat
            .is_some_and(|t| t >= self.run_since + Duration::from_millis(500));
        if fresh && (self.view.custom_mode != self.run_mode() || !self.view.armed) {
            let what = format!(
                "vehicle now {} and {} without the bridge asking",
                mode::name(self.view.custom_mode),
                if self.view.armed { "armed" } else { "disarmed" }
            );
            self.operator_took_control(now, what);
            return Vec::new();
        }
        if self.cfg.control == Control::Mission {
            return self.steer_guided(now);
        }
        if let Some(why) = self.feedback_problem(now) {
            if !self.holding {
                self.holding = true;
                self.report.stale_holds += 1;
                self.event(
                    now,
                    true,
                    format!("{why}: not closing the loop on it; holding the boat (zero thrust)"),
                );
            }
            return self
                .thrust_message(now, &self.zero_command())
                .into_iter()
                .collect();
        }
        if self.holding {
            self.holding = false;
            self.event(now, false, "feedback fresh again: closing the loop");
        }
        if self.moving.is_some() {
            self.replan(now);
        }
        let (u, v) = t.body_velocity();
        let cmd = match (
            self.controller.as_mut(),
            self.moving.as_mut().and_then(|m| m.pilot.track.as_mut()),
        ) {
            (_, Some(c)) => c.command(t.time_s, [t.x, t.y, t.psi], [u, v, t.r]),
            (Some(c), None) => c.command(t.time_s, [t.x, t.y, t.psi], [u, v, t.r]),
            (None, None) => self.zero_command(),
        };
        self.thrust_message(now, &cmd).into_iter().collect()
    }

    /// A moving run: drops stale tracks and re-plans when a slot of vehicle time has passed,
    /// from the boat's latest position. Returns whether it re-planned.
    fn replan(&mut self, now: Duration) -> bool {
        let t = self.view.telemetry;
        let Some(m) = self.moving.as_mut() else {
            return false;
        };
        let Some(vnow) = m.clock.now(now) else {
            return false;
        };
        let gone = m.picture.prune(vnow);
        let due = t.has_position && m.pilot.due(vnow);
        if due {
            m.pilot.replan(vnow, [t.x, t.y], [t.vx, t.vy], &m.picture);
        }
        let news = m.pilot.news();
        self.report.moving = Some(m.report());
        if let Some(n) = news {
            self.event(now, false, n);
        }
        for g in gone {
            self.event(
                now,
                true,
                format!(
                    "AIS {} {}: no report for {:.0} s, dropped",
                    if g.sart { "AIS-SART" } else { "vessel" },
                    g.mmsi,
                    vnow - g.at_s
                ),
            );
        }
        due
    }

    /// Mission control in a moving run: GUIDED position targets from every re-plan
    /// ([`super::moving::MovingPilot::carrot`]), the scenario's speed with DO_CHANGE_SPEED (again
    /// every 5 s: its ack is not waited for). Holds the last target while positions are stale.
    fn steer_guided(&mut self, now: Duration) -> Vec<MavMessage> {
        if self.moving.is_none() {
            return Vec::new();
        }
        let (sys, comp) = self.target();
        let mut out = Vec::new();
        let fresh = self
            .view
            .telemetry
            .position_at
            .is_some_and(|a| now.saturating_sub(a) <= self.cfg.stale_after);
        let speed = self.moving.as_ref().map_or(1.0, |m| m.pilot.cruise());
        let Some(m) = self.moving.as_mut() else {
            return out;
        };
        if m.speed_sent
            .is_none_or(|t| now >= t + Duration::from_secs(5))
        {
            m.speed_sent = Some(now);
            out.extend(
                CommandRequest::new(
                    MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                    [1.0, speed as f32, -1.0, 0.0, 0.0, 0.0, 0.0],
                    sys,
                    comp,
                    self.cfg.command,
                )
                .start(now),
            );
        }
        if !fresh || !self.replan(now) {
            return out;
        }
        let Some(datum) = self.view.datum else {
            return out;
        };
        let Some(m) = self.moving.as_mut() else {
            return out;
        };
        let Some(c) = m.pilot.carrot() else {
            return out;
        };
        let g = crate::geo::LocalFrame::new(datum).to_geodetic([c[0], c[1], 0.0]);
        m.targets_sent += 1;
        out.push(MavMessage::SET_POSITION_TARGET_GLOBAL_INT(
            SET_POSITION_TARGET_GLOBAL_INT_DATA {
                time_boot_ms: (m.clock.now(now).unwrap_or(0.0) * 1000.0) as u32,
                lat_int: g.lat_e7(),
                lon_int: g.lon_e7(),
                alt: 0.0,
                // a position only: velocity, acceleration, yaw and yaw rate ignored (not z:
                // ArduPilot reads any position bit as "no position")
                type_mask: PositionTargetTypemask::from_bits_truncate(POSITION_ONLY),
                target_system: sys,
                target_component: comp,
                coordinate_frame: MavFrame::MAV_FRAME_GLOBAL,
                ..Default::default()
            },
        ));
        self.report.moving = Some(m.report());
        out
    }

    /// An AIS_VESSEL from `source`: into the picture (a bad one is counted, and said once).
    fn on_ais(&mut self, now: Duration, a: &AIS_VESSEL_DATA, source: Source) {
        let Some(datum) = self.view.datum else {
            return; // no frame yet to place it in
        };
        let Some(m) = self.moving.as_mut() else {
            return;
        };
        let vnow = m.clock.now(now).unwrap_or(0.0);
        let frame = crate::geo::LocalFrame::new(datum);
        let refused_before = m.picture.refused;
        let r = m.picture.on_ais(vnow, &frame, a, source);
        self.report.moving = Some(m.report());
        match r {
            Ok(AisUpdate::New(t)) => {
                let what = if t.sart {
                    "AIS-SART (the person)".to_string()
                } else {
                    format!(
                        "vessel {}, hull radius {:.0} m",
                        t.name.as_deref().unwrap_or("(no name)"),
                        t.radius_m
                    )
                };
                let sog = t.velocity[0].hypot(t.velocity[1]);
                self.event(
                    now,
                    false,
                    format!(
                        "AIS {} {what} at N {:.1} E {:.1}, {sog:.2} m/s{}",
                        t.mmsi,
                        t.position[0],
                        t.position[1],
                        match source {
                            Source::Vehicle => "",
                            Source::GroundStation => " (from the ground station)",
                        }
                    ),
                );
            }
            Ok(_) => {}
            Err(e) if refused_before == 0 => {
                self.event(now, true, format!("{e}; ignored (said once)"));
            }
            Err(_) => {}
        }
    }

    /// A message a ground station addressed to the bridge's own component: a new target
    /// (SET_POSITION_TARGET_GLOBAL_INT, or DO_REPOSITION as COMMAND_INT or COMMAND_LONG, acked).
    /// Returns false when the message is not for the bridge.
    fn bridge_command(&mut self, now: Duration, msg: &MavMessage) -> bool {
        use super::component::BRIDGE_COMPONENT_ID as ME;
        let (lat_e7, lon_e7, ack) = match msg {
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) if m.target_component == ME => {
                if m.type_mask.bits() & 0x7 != 0 {
                    return true; // no position: nothing to take
                }
                (m.lat_int, m.lon_int, None)
            }
            MavMessage::COMMAND_INT(c) if c.target_component == ME => {
                if c.command != MavCmd::MAV_CMD_DO_REPOSITION {
                    self.ack_gcs(c.command, MavResult::MAV_RESULT_UNSUPPORTED);
                    return true;
                }
                (c.x, c.y, Some(c.command))
            }
            MavMessage::COMMAND_LONG(c) if c.target_component == ME => {
                if c.command != MavCmd::MAV_CMD_DO_REPOSITION {
                    self.ack_gcs(c.command, MavResult::MAV_RESULT_UNSUPPORTED);
                    return true;
                }
                let e7 = |d: f32| {
                    if d.is_finite() {
                        (f64::from(d) * 1e7).round().clamp(-2e9, 2e9) as i32
                    } else {
                        i32::MAX
                    }
                };
                (e7(c.param5), e7(c.param6), Some(c.command))
            }
            _ => return false,
        };
        let valid = lat_e7.unsigned_abs() <= 900_000_000 && lon_e7.unsigned_abs() <= 1_800_000_000;
        let result = match (self.moving.is_some(), self.view.datum, valid) {
            (false, _, _) => MavResult::MAV_RESULT_UNSUPPORTED,
            (_, _, false) => MavResult::MAV_RESULT_DENIED,
            (_, None, _) => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            (true, Some(datum), true) => {
                let p = crate::geo::LocalFrame::new(datum).to_ned_surface_e7(lat_e7, lon_e7);
                if let Some(m) = self.moving.as_mut() {
                    m.picture.set_operator_target(p);
                }
                self.event(
                    now,
                    false,
                    format!(
                        "ground station set the target at N {:.1} E {:.1}",
                        p[0], p[1]
                    ),
                );
                MavResult::MAV_RESULT_ACCEPTED
            }
        };
        if let Some(c) = ack {
            self.ack_gcs(c, result);
        }
        true
    }

    fn ack_gcs(&mut self, command: MavCmd, result: MavResult) {
        self.gcs_out.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            ..Default::default()
        }));
    }

    /// Why the thruster loop must not close on the feedback now, if it must not: no position
    /// or attitude yet, one older than [`SessionConfig::stale_after`], or positions delivered
    /// at less than [`SessionConfig::min_feedback_hz`] (after the first rate window).
    fn feedback_problem(&self, now: Duration) -> Option<String> {
        let t = &self.view.telemetry;
        let age = |at: Option<Duration>| at.map(|a| now.saturating_sub(a));
        match (age(t.position_at), age(t.attitude_at)) {
            (None, _) => return Some("no position yet".into()),
            (_, None) => return Some("no attitude yet".into()),
            (Some(p), Some(a)) if p.max(a) > self.cfg.stale_after => {
                return Some(format!(
                    "feedback stale (position {:.2} s, attitude {:.2} s old)",
                    p.as_secs_f64(),
                    a.as_secs_f64()
                ))
            }
            _ => {}
        }
        if now.saturating_sub(self.run_since) < super::rates::WINDOW {
            return None;
        }
        let hz = [stream::GLOBAL_POSITION_INT, stream::LOCAL_POSITION_NED]
            .iter()
            .filter_map(|&id| self.rates.delivered_hz(id, now))
            .fold(0.0, f64::max);
        (hz < self.cfg.min_feedback_hz).then(|| {
            format!(
                "positions at {hz:.1} Hz (need at least {:.0} Hz)",
                self.cfg.min_feedback_hz
            )
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(deprecated)]
    use super::*;
    use crate::gcs::mission::{home_item, waypoint_item};
    use mavlink::dialects::ardupilotmega::{
        GpsFixType, MavAutopilot, MavCmd, MavMissionResult, MavMissionType, MavModeFlag, MavState,
        MavType, ATTITUDE_DATA, COMMAND_ACK_DATA, EKF_STATUS_REPORT_DATA, GLOBAL_POSITION_INT_DATA,
        GPS_RAW_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA,
        MISSION_ACK_DATA, MISSION_CURRENT_DATA, MISSION_REQUEST_DATA,
    };

    /// A scripted vehicle: serves the mission protocol, acks commands (refusing AUTO a few
    /// times), and moves towards the goal when armed in AUTO or driven.
    #[derive(Debug)]
    struct FakeVehicle {
        autopilot: MavAutopilot,
        count: Option<u16>,
        next_request: u16,
        mission_len: Option<u16>,
        armed: bool,
        mode: u32,
        auto_refusals: u32,
        pos: [f64; 2],
        thrust_msgs: Vec<MavMessage>,
        silent: bool,
        /// Stores an uploaded mission but its MISSION_ACK gets lost.
        lose_acks: bool,
        /// Refuses this many uploads with NO_SPACE (its mission store not up yet).
        no_space: u32,
    }

    impl FakeVehicle {
        fn new(autopilot: MavAutopilot) -> Self {
            Self {
                autopilot,
                count: None,
                next_request: 0,
                mission_len: None,
                armed: false,
                mode: mode::HOLD,
                auto_refusals: 2,
                pos: [0.0, 0.0],
                thrust_msgs: Vec::new(),
                silent: false,
                lose_acks: false,
                no_space: 0,
            }
        }

        fn hdr() -> MavHeader {
            MavHeader {
                system_id: 1,
                component_id: 1,
                sequence: 0,
            }
        }

        fn heartbeat(&self) -> MavMessage {
            let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
            if self.armed {
                base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
            }
            MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: self.mode,
                mavtype: MavType::MAV_TYPE_SURFACE_BOAT,
                autopilot: self.autopilot,
                base_mode: base,
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            })
        }

        fn home() -> Geodetic {
            Geodetic::from_e7(123_456_789, 98_765_432, 5000)
        }

        fn home_slot(&self) -> u16 {
            u16::from(self.autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA)
        }

        fn handle(&mut self, msg: &MavMessage) -> Vec<MavMessage> {
            if self.silent {
                return Vec::new();
            }
            match msg {
                MavMessage::MISSION_COUNT(_) if self.no_space > 0 => {
                    self.no_space -= 1;
                    vec![
                        MavMessage::STATUSTEXT(mavlink::dialects::ardupilotmega::STATUSTEXT_DATA {
                            severity: MavSeverity::MAV_SEVERITY_WARNING,
                            text: "Only 0 items are supported".into(),
                            id: 0,
                            chunk_seq: 0,
                        }),
                        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                            target_system: 255,
                            target_component: 190,
                            mavtype: MavMissionResult::MAV_MISSION_NO_SPACE,
                            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                            opaque_id: 0,
                        }),
                    ]
                }
                MavMessage::MISSION_COUNT(c) => {
                    self.count = Some(c.count);
                    self.next_request = 0;
                    vec![self.request(0)]
                }
                MavMessage::MISSION_ITEM_INT(i) => {
                    let Some(n) = self.count else {
                        return Vec::new();
                    };
                    assert_eq!(i.seq, self.next_request, "answered what was asked");
                    self.next_request += 1;
                    if self.next_request == n {
                        self.mission_len = Some(n);
                        self.count = None;
                        if self.lose_acks {
                            return Vec::new();
                        }
                        vec![MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                            target_system: 255,
                            target_component: 190,
                            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                            opaque_id: 0,
                        })]
                    } else {
                        vec![self.request(self.next_request)]
                    }
                }
                MavMessage::COMMAND_LONG(c) => {
                    let mut extra = Vec::new();
                    let result = match c.command {
                        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                            self.armed = c.param1 == 1.0;
                            MavResult::MAV_RESULT_ACCEPTED
                        }
                        MavCmd::MAV_CMD_DO_SET_MODE => {
                            let m = c.param2 as u32;
                            if m == mode::AUTO && self.auto_refusals > 0 {
                                self.auto_refusals -= 1;
                                MavResult::MAV_RESULT_TEMPORARILY_REJECTED
                            } else if m == mode::AUTO && self.mission_len.is_none() {
                                MavResult::MAV_RESULT_FAILED
                            } else {
                                self.mode = m;
                                MavResult::MAV_RESULT_ACCEPTED
                            }
                        }
                        MavCmd::MAV_CMD_REQUEST_MESSAGE if c.param1 == 242.0 => {
                            extra.push(MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                                latitude: 123_456_789,
                                longitude: 98_765_432,
                                altitude: 5000,
                                ..Default::default()
                            }));
                            MavResult::MAV_RESULT_ACCEPTED
                        }
                        _ => MavResult::MAV_RESULT_UNSUPPORTED,
                    };
                    let mut out = vec![MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                        command: c.command,
                        result,
                        ..Default::default()
                    })];
                    out.extend(extra);
                    out
                }
                MavMessage::SET_ACTUATOR_CONTROL_TARGET(_)
                | MavMessage::RC_CHANNELS_OVERRIDE(_) => {
                    self.thrust_msgs.push(msg.clone());
                    Vec::new()
                }
                _ => Vec::new(),
            }
        }

        fn request(&self, seq: u16) -> MavMessage {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            })
        }

        /// One 100 ms step of the world: telemetry out.
        fn step(&mut self, t: Duration, goal: [f64; 2]) -> Vec<MavMessage> {
            if self.silent {
                return Vec::new();
            }
            let driving = self.armed
                && (self.mode == mode::AUTO
                    || (self.mode == mode::MANUAL && !self.thrust_msgs.is_empty()));
            if driving {
                let d = [goal[0] - self.pos[0], goal[1] - self.pos[1]];
                let n = d[0].hypot(d[1]).max(1e-9);
                let s = (1.0f64).min(n); // 10 m/s for a quick test
                self.pos[0] += d[0] / n * s;
                self.pos[1] += d[1] / n * s;
            }
            let here = crate::geo::LocalFrame::new(Self::home()).to_geodetic([
                self.pos[0],
                self.pos[1],
                0.0,
            ]);
            let mut out = vec![
                // about an EKF origin the vehicle never names: the bridge must not use it
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: t.as_millis() as u32,
                    x: self.pos[0] as f32 + 100.0,
                    y: self.pos[1] as f32,
                    ..Default::default()
                }),
                MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: t.as_millis() as u32,
                    lat: here.lat_e7(),
                    lon: here.lon_e7(),
                    ..Default::default()
                }),
                MavMessage::ATTITUDE(ATTITUDE_DATA::default()),
            ];
            if t.as_millis().is_multiple_of(500) {
                out.push(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                    fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                    ..Default::default()
                }));
                if self.home_slot() == 1 {
                    out.push(MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                        flags: crate::gcs::ready::ekf_needed(),
                        ..Default::default()
                    }));
                }
            }
            if t.as_millis().is_multiple_of(1000) {
                out.push(self.heartbeat());
                if let Some(n) = self.mission_len {
                    out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                        seq: 1,
                        total: n - self.home_slot(),
                        ..Default::default()
                    }));
                }
            }
            out
        }
    }

    #[derive(Debug)]
    struct Constant;
    impl ThrustController for Constant {
        fn command(&mut self, _: f64, _: [f64; 3], _: [f64; 3]) -> ThrustCommand {
            ThrustCommand {
                thrusters: vec![0.5, 0.5, 0.0],
                surge: 0.5,
                yaw: -0.25,
            }
        }
        fn reset(&mut self) {}
    }

    fn plan() -> MissionPlan {
        MissionPlan {
            home: home_item(0, 0, 0.0),
            waypoints: vec![
                waypoint_item(10, 0),
                waypoint_item(20, 0),
                waypoint_item(30, 0),
            ],
            local: vec![[10.0, 0.0], [20.0, 0.0], [30.0, 0.0]],
        }
    }

    /// Runs session and vehicle together in 100 ms steps for at most `secs`; `script` may
    /// change the vehicle at each step.
    /// A mission-control session with the test plan, no thruster law, no clearance oracle.
    fn mission_session(until: Until, goal: [f64; 2]) -> Session {
        Session::new(
            SessionConfig::new(Control::Mission, until, goal, 1.0),
            MissionSource::Ready(plan()),
            None,
            None,
        )
    }

    fn run(
        s: &mut Session,
        v: &mut FakeVehicle,
        goal: [f64; 2],
        secs: u64,
        mut script: impl FnMut(Duration, &mut FakeVehicle),
    ) {
        run_from(s, v, goal, 0, secs, |t, _, v| {
            script(t, v);
            Vec::new()
        })
    }

    /// As [`run`], from second `from` on; `script` also sees the session and returns what it
    /// sends to the vehicle (an operator's messages, through the bridge).
    fn run_from(
        s: &mut Session,
        v: &mut FakeVehicle,
        goal: [f64; 2],
        from: u64,
        secs: u64,
        mut script: impl FnMut(Duration, &mut Session, &mut FakeVehicle) -> Vec<MavMessage>,
    ) {
        for k in from * 10..(from + secs) * 10 {
            let t = Duration::from_millis(100 * k);
            let mut to_vehicle = script(t, s, v);
            let mut inbox = v.step(t, goal);
            to_vehicle.extend(s.on_tick(t));
            for _ in 0..50 {
                for m in inbox.drain(..) {
                    to_vehicle.extend(s.on_message(t, &FakeVehicle::hdr(), &m));
                }
                for m in to_vehicle.drain(..) {
                    inbox.extend(v.handle(&m));
                }
                if inbox.is_empty() {
                    break;
                }
            }
            if s.finished() {
                return;
            }
        }
    }

    /// A moving mission-control session over the harbour-mouth scenario, its datum given, that
    /// has heard the vehicle's heartbeat.
    fn moving_session() -> (Session, crate::geo::LocalFrame) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/moving-harbour-mouth.toml"
        );
        let sc = rescue_core::scenario::Scenario::from_toml_str(
            &std::fs::read_to_string(path).unwrap(),
            path,
        )
        .unwrap();
        let datum = Geodetic::new(47.261, 8.666, 406.0).unwrap();
        let mut cfg = SessionConfig::new(Control::Mission, Until::Arrived, [52.0, 18.0], 2.0);
        cfg.datum = Some(datum);
        let mut s = Session::new(cfg, MissionSource::Ready(plan()), None, None);
        s.set_moving(
            MovingSession::new(&sc, crate::gcs::moving::PictureConfig::default(), None).unwrap(),
        );
        let v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        s.on_message(Duration::ZERO, &FakeVehicle::hdr(), &v.heartbeat());
        (s, crate::geo::LocalFrame::new(datum))
    }

    fn ack_of(s: &mut Session) -> Vec<MavResult> {
        s.take_gcs_replies()
            .iter()
            .filter_map(|m| match m {
                MavMessage::COMMAND_ACK(a) => Some(a.result),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_ground_station_sets_the_target_at_the_bridges_component() {
        use crate::gcs::component::{for_bridge, BRIDGE_COMPONENT_ID as ME};
        use mavlink::dialects::ardupilotmega::{COMMAND_INT_DATA, COMMAND_LONG_DATA};
        let (mut s, frame) = moving_session();
        assert_eq!(s.run_mode(), mode::GUIDED);
        let t = Duration::from_secs(1);
        let g = frame.to_geodetic([60.0, 25.0, 0.0]);
        // DO_REPOSITION as COMMAND_INT to component 191: the target, acked, not the operator
        let int = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            x: g.lat_e7(),
            y: g.lon_e7(),
            frame: MavFrame::MAV_FRAME_GLOBAL,
            target_system: 1,
            target_component: ME,
            ..Default::default()
        });
        assert!(for_bridge(&int));
        assert!(s.on_operator(t, &int).is_empty());
        assert_eq!(ack_of(&mut s), vec![MavResult::MAV_RESULT_ACCEPTED]);
        assert!(!s.operator_in_control());
        let (p, drift, u) = s.moving().unwrap().picture.person(0.0).unwrap();
        assert!((p[0] - 60.0).hypot(p[1] - 25.0) < 0.01, "{p:?}");
        assert_eq!((drift, u), ([0.0, 0.0], 0.0));
        // as COMMAND_LONG (degrees in param5/6); out of range: DENIED, the target unchanged
        let long = |lat: f32, lon: f32| {
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_DO_REPOSITION,
                param5: lat,
                param6: lon,
                target_system: 1,
                target_component: ME,
                ..Default::default()
            })
        };
        let g2 = frame.to_geodetic([70.0, 30.0, 0.0]);
        s.on_operator(t, &long(g2.lat_deg as f32, g2.lon_deg as f32));
        assert_eq!(ack_of(&mut s), vec![MavResult::MAV_RESULT_ACCEPTED]);
        let p = s.moving().unwrap().picture.person(0.0).unwrap().0;
        assert!((p[0] - 70.0).hypot(p[1] - 30.0) < 1.0, "{p:?}"); // f32 degrees: ~0.5 m
        for bad in [long(95.0, 8.0), long(f32::NAN, 8.0)] {
            s.on_operator(t, &bad);
            assert_eq!(ack_of(&mut s), vec![MavResult::MAV_RESULT_DENIED]);
        }
        // another command for the bridge: UNSUPPORTED
        s.on_operator(
            t,
            &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
                target_system: 1,
                target_component: ME,
                ..Default::default()
            }),
        );
        assert_eq!(ack_of(&mut s), vec![MavResult::MAV_RESULT_UNSUPPORTED]);
        assert!(!s.operator_in_control());
        // SET_POSITION_TARGET_GLOBAL_INT: to the bridge a target (no ack exists), with a
        // position bit set nothing
        let target = |comp: u8, mask: u16| {
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
                lat_int: g.lat_e7(),
                lon_int: g.lon_e7(),
                type_mask: PositionTargetTypemask::from_bits_truncate(mask),
                coordinate_frame: MavFrame::MAV_FRAME_GLOBAL,
                target_system: 1,
                target_component: comp,
                ..Default::default()
            })
        };
        s.on_operator(t, &target(ME, POSITION_ONLY | 0x4));
        let p = s.moving().unwrap().picture.person(0.0).unwrap().0;
        assert!((p[0] - 70.0).hypot(p[1] - 30.0) < 1.0);
        s.on_operator(t, &target(ME, POSITION_ONLY));
        let p = s.moving().unwrap().picture.person(0.0).unwrap().0;
        assert!((p[0] - 60.0).hypot(p[1] - 25.0) < 0.01);
        assert!(s.take_gcs_replies().is_empty());
        // the same to the autopilot: the operator steers the boat
        s.on_operator(t, &target(1, POSITION_ONLY));
        assert!(s.operator_in_control());
        // without a moving scenario the bridge has no target to set: UNSUPPORTED
        let mut plain = mission_session(Until::Arrived, [30.0, 0.0]);
        let v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        plain.on_message(Duration::ZERO, &FakeVehicle::hdr(), &v.heartbeat());
        plain.on_operator(t, &int);
        assert_eq!(ack_of(&mut plain), vec![MavResult::MAV_RESULT_UNSUPPORTED]);
    }

    #[test]
    fn ais_from_either_link_builds_the_picture_and_bad_reports_are_counted() {
        use crate::ais::AisReport;
        use mavlink::dialects::ardupilotmega::AisNavStatus;
        let (mut s, frame) = moving_session();
        let t = Duration::from_secs(1);
        let report = |mmsi: u32, at: [f64; 2]| {
            AisReport {
                mmsi,
                position: frame.to_geodetic([at[0], at[1], 0.0]),
                cog_deg: Some(90.0),
                sog_mps: Some(1.0),
                heading_deg: Some(90.0),
                turn_rate_dps: Some(0.0),
                dimensions_m: Some([4.0, 4.0, 2.0, 2.0]),
                nav_status: AisNavStatus::AIS_NAV_STATUS_UNDER_WAY,
                name: Some("tug".into()),
                high_accuracy: true,
                age_s: 0.0,
            }
            .to_message()
        };
        s.on_message(
            t,
            &FakeVehicle::hdr(),
            &MavMessage::AIS_VESSEL(report(269_000_001, [30.0, 0.0])),
        );
        s.on_operator(t, &MavMessage::AIS_VESSEL(report(269_000_002, [40.0, 0.0])));
        let mut sart = report(970_000_001, [50.0, 0.0]);
        sart.flags
            .remove(mavlink::dialects::ardupilotmega::AisFlags::AIS_FLAGS_VALID_DIMENSIONS);
        s.on_operator(t, &MavMessage::AIS_VESSEL(sart));
        let mut bad = report(269_000_003, [0.0, 0.0]);
        bad.lat = 0;
        bad.lon = 0;
        s.on_message(t, &FakeVehicle::hdr(), &MavMessage::AIS_VESSEL(bad.clone()));
        s.on_message(t, &FakeVehicle::hdr(), &MavMessage::AIS_VESSEL(bad));
        let m = s.moving().unwrap();
        assert_eq!(m.picture.tracks().len(), 3);
        assert_eq!(m.picture.vessels(0.0).len(), 2);
        let (p, drift, _) = m.picture.person(0.0).unwrap();
        assert!(
            (p[0] - 50.0).abs() < 0.2 && (drift[1] - 0.97).abs() < 0.02,
            "{p:?} {drift:?}"
        );
        assert_eq!(m.picture.refused, 2);
        let said = s.take_events();
        assert_eq!(
            said.iter()
                .filter(|e| e.text.contains("no usable position"))
                .count(),
            1
        );
        assert!(said
            .iter()
            .any(|e| e.text.contains("(from the ground station)")));
        // a drifting person: within the scenario's goal tolerance (0.5 m, not the bridge's 2 m)
        // less the estimate's error bound and the telemetry's grid
        let (_, within) = s.goal_now(t);
        let bound = s.moving().unwrap().picture.person(0.0).unwrap().2;
        let grid = crate::gcs::moving::TELEMETRY_GRID_M;
        assert!(
            bound > 0.0 && (within - (0.5 - bound - grid)).abs() < 1e-9,
            "{within}"
        );
    }

    #[test]
    fn mission_control_uploads_arms_retries_auto_and_arrives() {
        let goal = [30.0, 0.0];
        let mut s = Session::new(
            SessionConfig::new(Control::Mission, Until::Arrived, goal, 1.0),
            MissionSource::Ready(plan()),
            None,
            Some(Box::new(|p: &Vec3| 100.0 - p.y.abs())),
        );
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        run(&mut s, &mut v, goal, 60, |_, _| {});
        let r = s.report();
        assert!(r.until_met && r.arrived && r.uploaded, "{r:?}");
        assert_eq!(v.mission_len, Some(4), "home slot + 3 waypoints");
        assert_eq!(r.refusals, 2, "AUTO refused twice, then accepted");
        assert_eq!(v.mode, mode::HOLD, "HOLD at the goal");
        assert!(!r.collided);
        assert!(r.min_clearance_m.unwrap() > 99.0);
        assert!(s.track().len() > 10);
        let events: Vec<String> = s.take_events().into_iter().map(|e| e.text).collect();
        assert!(events.iter().any(|e| e.contains("refused")), "{events:?}");
    }

    #[test]
    fn no_space_while_booting_is_not_yet_and_the_upload_is_asked_again() {
        let goal = [30.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.no_space = 2;
        run(&mut s, &mut v, goal, 60, |_, _| {});
        let r = s.report();
        assert!(r.until_met && r.arrived, "{r:?}");
        assert_eq!(r.not_ready_uploads, 2);
        assert_eq!((r.uploads_started, r.uploads_done), (3, 1));
        let events: Vec<String> = s.take_events().into_iter().map(|e| e.text).collect();
        assert!(
            events
                .iter()
                .any(|e| e.contains("NO_SPACE") && e.contains("Only 0 items are supported")),
            "{events:?}"
        );
        // bounded: a vehicle that never takes a mission ends the run with a clear message
        let mut s = mission_session(Until::Uploaded, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.no_space = u32::MAX;
        run(&mut s, &mut v, goal, 60, |_, _| {});
        let r = s.report();
        assert!(!r.until_met);
        let f = r.failure.clone().unwrap();
        assert!(f.contains("NO_SPACE") && f.contains("15 refusals"), "{f}");
    }

    #[test]
    fn a_track_crossing_an_obstacle_between_samples_is_never_met() {
        // a thin wall across the route at x = 15.5: no sample (1 m apart) lies inside it
        let goal = [30.0, 0.0];
        let mut s = Session::new(
            SessionConfig::new(Control::Mission, Until::Arrived, goal, 1.0),
            MissionSource::Ready(plan()),
            None,
            Some(Box::new(|p: &Vec3| (p.x - 15.5).abs() - 0.1)),
        );
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 60, |_, _| {});
        let r = s.report();
        assert!(r.collided && !r.until_met, "{r:?}");
        assert!(r.min_clearance_m.unwrap() < 0.0);
        assert!(s.track().iter().all(|p| (p.x - 15.5).abs() > 0.1));
    }

    #[test]
    fn px4_gets_no_home_slot_and_until_uploaded_stops_there() {
        let goal = [30.0, 0.0];
        let homes = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let seen = homes.clone();
        let mut s = Session::new(
            SessionConfig::new(Control::Mission, Until::Uploaded, goal, 1.0),
            MissionSource::FromHome(Box::new(move |h, _at, _nav| {
                seen.lock().unwrap().push(h);
                Ok((plan(), None))
            })),
            None,
            None,
        );
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_PX4);
        run(&mut s, &mut v, goal, 10, |_, _| {});
        assert!(s.report().until_met);
        assert_eq!(v.mission_len, Some(3));
        let homes = homes.lock().unwrap();
        assert_eq!(homes.len(), 1, "built once, from the vehicle's home");
        assert_eq!(
            (homes[0].lat_e7(), homes[0].lon_e7()),
            (123_456_789, 98_765_432)
        );
        assert!(!v.armed, "until uploaded: nothing else");
    }

    #[test]
    fn link_loss_stops_then_resumes_after_a_restart() {
        let goal = [30.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 60, |t, v| {
            let ms = t.as_millis();
            if ms == 1500 {
                v.silent = true; // the vehicle dies
            }
            if ms == 6000 {
                // ... and comes back as a fresh boot: no mission, disarmed, at the start
                *v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
                v.auto_refusals = 0;
            }
        });
        let r = s.report();
        assert!(r.until_met, "{r:?}");
        assert_eq!(r.link_losses, 1);
        assert_eq!(r.link_recoveries, 1);
        assert_eq!(r.uploads_done, 2, "uploaded again after the restart");
    }

    #[test]
    fn link_loss_during_the_upload_uploads_again() {
        let goal = [30.0, 0.0];
        let mut s = mission_session(Until::Uploaded, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        // the vehicle stores the mission, but its ACK is lost, then the link goes
        v.lose_acks = true;
        run(&mut s, &mut v, goal, 60, |t, v| {
            let ms = t.as_millis();
            if ms == 1500 {
                v.silent = true;
            }
            if ms == 6000 {
                v.silent = false;
                v.lose_acks = false;
            }
        });
        let r = s.report();
        // it reports as many items as ours, but no upload was acknowledged: upload again
        assert!(r.until_met && r.uploaded, "{r:?}");
        assert_eq!(
            (r.link_losses, r.uploads_started, r.uploads_done),
            (1, 2, 1)
        );
        assert!(!v.armed, "until uploaded: nothing else");
    }

    #[test]
    fn link_loss_without_restart_resumes_without_upload() {
        let goal = [30.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 60, |t, v| {
            let ms = t.as_millis();
            if ms == 1500 {
                v.silent = true;
            }
            if ms == 6000 {
                v.silent = false; // the link comes back; the vehicle kept its mission
            }
        });
        let r = s.report();
        assert!(r.until_met, "{r:?}");
        assert_eq!((r.link_losses, r.uploads_done), (1, 1));
    }

    #[test]
    fn thruster_control_streams_the_right_message() {
        for (autopilot, rc) in [
            (MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA, true),
            (MavAutopilot::MAV_AUTOPILOT_PX4, false),
        ] {
            let goal = [30.0, 0.0];
            let mut s = Session::new(
                SessionConfig::new(Control::Thrusters, Until::Arrived, goal, 1.0),
                MissionSource::Ready(plan()),
                Some(Box::new(Constant)),
                None,
            );
            let mut v = FakeVehicle::new(autopilot);
            run(&mut s, &mut v, goal, 60, |_, _| {});
            assert!(s.report().until_met, "{:?}", s.report());
            assert_eq!(v.mode, mode::HOLD);
            let driven: Vec<_> = v
                .thrust_msgs
                .iter()
                .map(|m| match m {
                    MavMessage::RC_CHANNELS_OVERRIDE(o) if rc => (o.chan1_raw, o.chan3_raw),
                    MavMessage::SET_ACTUATOR_CONTROL_TARGET(a) if !rc => (
                        (a.controls[0] * 1000.0) as u16,
                        (a.controls[2] * 1000.0) as u16,
                    ),
                    other => panic!("unexpected {other:?} for {autopilot:?}"),
                })
                .collect();
            // surge 0.5, yaw -0.25; on ArduPilot outside its 30 µs RC dead zone (its default:
            // the fake vehicle sends no RCn_DZ): 1500 ± (30 + |f| 370)
            let want = if rc { (1378, 1715) } else { (500, 0) };
            assert!(driven.contains(&want), "{autopilot:?}: {driven:?}");
            let last = *driven.last().unwrap();
            let zero = if rc { (1500, 1500) } else { (0, 0) };
            assert_eq!(last, zero, "stopped at the goal");
        }
    }

    #[test]
    fn steering_is_sent_mirrored_where_ardupilot_turns_it_round() {
        let params = |f1: f64, f3: f64, pilot: Option<f64>| {
            move |n: &str| match n {
                "SERVO1_FUNCTION" => Some(f1),
                "SERVO3_FUNCTION" => Some(f3),
                "PILOT_STEER_TYPE" => pilot,
                _ => None,
            }
        };
        // skid steering (73 / 74, either way round), PILOT_STEER_TYPE default: mirrored once
        // the throttle input is negative, i.e. below 1500 - dz; at 1470 it is still 0
        for skid in [params(73.0, 74.0, None), params(74.0, 73.0, Some(2.0))] {
            assert!(steering_mirrored(skid, 1469, 30.0));
            assert!(!steering_mirrored(skid, 1470, 30.0));
            assert!(!steering_mirrored(skid, 1700, 30.0));
        }
        assert!(steering_mirrored(params(73.0, 74.0, Some(0.0)), 1200, 0.0));
        // regular steering (the motorboat, and Rover's defaults when nothing was read): the
        // two mirrorings of the pilot input and the one of output_regular cancel
        assert!(!steering_mirrored(params(26.0, 70.0, None), 1100, 30.0));
        assert!(!steering_mirrored(|_: &str| None, 1100, 30.0));
        // one skid motor is not skid steering
        assert!(!steering_mirrored(params(73.0, 70.0, None), 1100, 30.0));
        // PILOT_STEER_TYPE 3 (unchanged when backing up): only output_regular mirrors
        assert!(steering_mirrored(params(26.0, 70.0, Some(3.0)), 1100, 30.0));
        assert!(!steering_mirrored(
            params(73.0, 74.0, Some(3.0)),
            1100,
            30.0
        ));
    }

    fn operator_command(command: MavCmd, p1: f32, p2: f32) -> MavMessage {
        MavMessage::COMMAND_LONG(mavlink::dialects::ardupilotmega::COMMAND_LONG_DATA {
            command,
            param1: p1,
            param2: p2,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    }

    #[test]
    fn the_operator_wins_hold_holds_until_the_mission_is_started_again() {
        let goal = [300.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 10, |_, _| {});
        assert_eq!(s.progress(Duration::from_secs(10)).stage, "running");
        // the operator sends HOLD through the bridge: the session reads it, the vehicle obeys
        let hold = operator_command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, mode::HOLD as f32);
        let mut sent_hold = false;
        let mut commanded = 0;
        run_from(&mut s, &mut v, goal, 10, 40, |t, s, v| {
            if !sent_hold {
                sent_hold = true;
                let out = s.on_operator(t, &hold);
                v.handle(&hold);
                return out;
            }
            // nothing the bridge sends may change the mode or arm while the operator has it
            let out = s.on_tick(t);
            commanded += out.len();
            for m in &out {
                v.handle(m);
            }
            Vec::new()
        });
        assert_eq!(commanded, 0, "the bridge kept commanding");
        assert_eq!(v.mode, mode::HOLD, "HOLD must hold");
        assert!(!s.finished() && s.operator_in_control());
        assert_eq!(
            s.progress(Duration::from_secs(50)).stage,
            "operator in control"
        );
        let events: Vec<String> = s.take_events().into_iter().map(|e| e.text).collect();
        assert!(
            events
                .iter()
                .any(|e| e.contains("operator: HOLD") && e.contains("stops commanding")),
            "{events:?}"
        );
        // MISSION_START hands back: the bridge sets AUTO again and the boat arrives
        let start = operator_command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0);
        let mut started = false;
        run_from(&mut s, &mut v, goal, 50, 60, |t, s, _| {
            if started {
                return Vec::new();
            }
            started = true;
            s.on_operator(t, &start)
        });
        assert!(
            s.report().until_met && s.report().arrived,
            "{:?}",
            s.report()
        );
    }

    #[test]
    fn a_mode_change_not_asked_by_the_bridge_is_the_operator_s_and_a_new_mission_ends_the_run() {
        let goal = [300.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 10, |_, _| {});
        // the RC switch (no message through the bridge): the heartbeat says MANUAL
        run_from(&mut s, &mut v, goal, 10, 10, |t, _, v| {
            if t == Duration::from_secs(10) {
                v.mode = mode::MANUAL;
            }
            Vec::new()
        });
        assert_eq!(v.mode, mode::MANUAL, "not set back to AUTO");
        assert!(s.operator_in_control());
        // the operator uploads another mission: the bridge's goal is out of reach
        let count =
            MavMessage::MISSION_COUNT(mavlink::dialects::ardupilotmega::MISSION_COUNT_DATA {
                count: 2,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            });
        assert!(s.on_operator(Duration::from_secs(21), &count).is_empty());
        assert!(s.finished() && !s.report().until_met);
        assert!(s
            .report()
            .failure
            .as_deref()
            .unwrap()
            .contains("can no longer be met"));
        // the end of the run sends no HOLD over the operator's head
        assert!(s.abort(Duration::from_secs(22), "timeout").is_empty());
    }

    /// Regression (bridge_session fuzz target): the operator took control, the link was then
    /// lost, and the bridge sent HOLD over the operator's head.
    #[test]
    fn nothing_is_sent_while_the_operator_has_control_not_even_on_link_loss() {
        let goal = [300.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        v.auto_refusals = 0;
        run(&mut s, &mut v, goal, 10, |_, _| {});
        let t0 = Duration::from_secs(10);
        let hold = operator_command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, mode::HOLD as f32);
        assert!(s.on_operator(t0, &hold).is_empty());
        for k in 1..100 {
            let out = s.on_tick(t0 + Duration::from_millis(100 * k)); // the link goes quiet
                                                                      // telemetry requests (SET_MESSAGE_INTERVAL) may go on; no mode, arm or HOLD
            let commands: Vec<_> = out
                .iter()
                .filter(|m| {
                    !matches!(m, MavMessage::COMMAND_LONG(c)
                    if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
                        || c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE)
                })
                .collect();
            assert!(
                commands.is_empty(),
                "commanded while the operator has control: {commands:?}"
            );
        }
        assert!(s.operator_in_control() && !s.finished());
    }

    /// Regression (bridge_session fuzz target): in thruster control the link was lost, came
    /// back, the operator took control while the vehicle readied again, and the link was lost
    /// again: the lost-link stage kept streaming zero thrust over the operator's head.
    #[test]
    fn no_zero_thrust_on_a_second_link_loss_under_the_operator() {
        let goal = [300.0, 0.0];
        let mut s = Session::new(
            SessionConfig::new(Control::Thrusters, Until::Arrived, goal, 1.0),
            MissionSource::Ready(plan()),
            Some(Box::new(Constant)),
            None,
        );
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_PX4);
        let hold = operator_command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, mode::HOLD as f32);
        let (mut back, mut took) = (false, false);
        run_from(&mut s, &mut v, goal, 0, 40, |t, s, v| {
            let secs = t.as_secs_f64();
            // silent from 10 s on (lost at 13.5 s); one heartbeat at 15 s of a vehicle booting
            // again brings the link back, the bridge waits for it to be ready, the operator
            // takes control meanwhile, and the link is lost again at 18.5 s
            v.silent = secs >= 10.0;
            if !back && secs >= 15.0 {
                back = true;
                let mut hb = v.heartbeat();
                if let MavMessage::HEARTBEAT(h) = &mut hb {
                    h.system_status = mavlink::dialects::ardupilotmega::MavState::MAV_STATE_BOOT;
                }
                return s.on_message(t, &FakeVehicle::hdr(), &hb);
            }
            if back && !took && secs >= 15.5 {
                took = true;
                return s.on_operator(t, &hold);
            }
            Vec::new()
        });
        assert!(took && s.operator_in_control(), "{:?}", s.report());
        assert!(s.report().link_losses >= 2, "{:?}", s.report());
        let t0 = Duration::from_secs(40);
        for k in 0..50 {
            let out = s.on_tick(t0 + Duration::from_millis(100 * k));
            let commands: Vec<_> = out
                .iter()
                .filter(|m| {
                    !matches!(m, MavMessage::COMMAND_LONG(c)
                    if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
                        || c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE)
                })
                .collect();
            assert!(
                commands.is_empty(),
                "commanded while the operator has control: {commands:?}"
            );
        }
    }

    /// Regression (bridge_session fuzz target): MISSION_CURRENT seq 65535 overflowed the
    /// progress line's waypoint number.
    #[test]
    fn progress_survives_any_mission_current_seq() {
        let mut s = mission_session(Until::Arrived, [30.0, 0.0]);
        let mut hb = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_PX4);
        hb.mission_len = Some(3);
        let t = Duration::from_secs(1);
        s.on_message(t, &FakeVehicle::hdr(), &hb.heartbeat());
        let cur = MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: u16::MAX,
            total: 3,
            ..Default::default()
        });
        s.on_message(t, &FakeVehicle::hdr(), &cur);
        assert_eq!(
            s.progress(t).waypoint.0,
            3,
            "clamped to the plan's waypoints"
        );
    }

    /// Regression (bridge_session fuzz target): the operator took control before the upload
    /// began, and the bridge still uploaded its mission once the vehicle was ready.
    #[test]
    fn no_upload_starts_while_the_operator_has_control() {
        let goal = [30.0, 0.0];
        let mut s = mission_session(Until::Arrived, goal);
        let mut v = FakeVehicle::new(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
        let hold = operator_command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, mode::HOLD as f32);
        let mut took = false;
        run_from(&mut s, &mut v, goal, 0, 20, |t, s, _| {
            if !took && s.vehicle().identity.is_some() {
                took = true;
                return s.on_operator(t, &hold);
            }
            Vec::new()
        });
        assert!(took && s.operator_in_control());
        assert_eq!(v.mission_len, None, "uploaded over the operator's head");
        let start = operator_command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0);
        let out = s.on_operator(Duration::from_secs(20), &start);
        assert!(
            out.iter()
                .any(|m| matches!(m, MavMessage::MISSION_COUNT(_))),
            "handed back: the upload starts: {out:?}"
        );
    }
}
