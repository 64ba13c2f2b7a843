//! `rescue bridge`: plan a scenario, upload the mission to a MAVLink vehicle, and fly it (the
//! autopilot in AUTO, or the bridge driving the thrusters itself).
//!
//! Local frame NED (x north, y east, metres) about the home point; waypoints go to the vehicle as
//! WGS-84 latitude/longitude.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;
use rescue_core::Vec3;
use tokio::sync::watch;

use crate::gcs::corner::{speed_plan, with_speeds};
use crate::gcs::moving::{MovingSession, PictureConfig};
use crate::gcs::plan::{mission_plan, plan_waypoints, MarginReport, PlannedPath};
use crate::gcs::run::{drive, DriverOptions, Outcome};
use crate::gcs::session::{
    Control, MissionSource, PlanInfo, Session, SessionConfig, ThrustController, ThrusterOutput,
    Until,
};
use crate::gcs::track::{ResponseMap, TrackController};
use crate::gcs::waypoints::DecimateConfig;
use crate::geo::Geodetic;

/// Arguments of `rescue bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Scenario file (TOML): start, goal, planner settings, obstacles.
    pub scenario: PathBuf,
    /// The vehicle's MAVLink address: udpout:HOST:PORT (vehicle listens), udpin:HOST:PORT (we
    /// listen), tcpout:HOST:PORT, tcpin:HOST:PORT.
    #[arg(long, default_value = "udpout:127.0.0.1:14550")]
    pub vehicle: String,
    /// Home (origin of the local NED frame), `LAT,LON[,ALT]` in degrees and metres. Without it the
    /// vehicle's HOME_POSITION is used.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_home)]
    pub home: Option<Geodetic>,
    /// Who steers: the autopilot in AUTO (mission) or the bridge (thrusters).
    #[arg(long, value_enum, default_value_t = Control::Mission)]
    pub control: Control,
    /// A ground station address: it sees the vehicle through the bridge, and the bridge's own
    /// STATUSTEXT (e.g. udpout:127.0.0.1:14551 for a station listening there).
    #[arg(long)]
    pub gcs: Option<String>,
    /// Success condition: the mission accepted, or the boat at the goal.
    #[arg(long, value_enum, default_value_t = Until::Arrived)]
    pub until: Until,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 300.0)]
    pub timeout: f64,
    /// Thruster command rate in thruster control, Hz (≥ 10).
    #[arg(long, default_value_t = 20.0)]
    pub rate: f64,
    /// Message for thruster commands (auto: RC_CHANNELS_OVERRIDE for ArduPilot,
    /// SET_ACTUATOR_CONTROL_TARGET otherwise).
    #[arg(long, value_enum, default_value_t = ThrusterOutput::Auto)]
    pub thruster_output: ThrusterOutput,
    /// Distance to the goal that counts as arrived, m (at least the scenario's goal tolerance).
    #[arg(long, default_value_t = 2.0)]
    pub arrive_radius: f64,
    /// The autopilot's tracking tolerance, m (how far off a leg it may fly, corner cuts
    /// included): the mission is planned with the obstacles inflated by it (the planner keeps
    /// D0 plus this, so a gap narrower than 2 (D0 + margin) is gone round, not threaded) and
    /// every leg keeps D0 plus this from every obstacle surface; where the planner finds no
    /// such way it plans with D0, the mission keeps the planned points where the path passes
    /// closer, and the plan line says so with the numbers. The default is ArduPilot Rover's
    /// motorboat's measured 0.3 m with slack.
    #[arg(long, default_value_t = crate::gcs::waypoints::TRACKING_TOLERANCE_M)]
    pub margin: f64,
    /// A moving scenario: added to each AIS vessel's radius (its dimensions), m.
    #[arg(long, default_value_t = 1.0)]
    pub ais_margin: f64,
    /// Write the run's summary (report, track, events) as JSON here.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// No progress line and no event lines (the summary is still printed).
    #[arg(long)]
    pub quiet: bool,
    /// MAVLink 2 signing of the vehicle link (link id 0) and the ground-station link (1).
    #[command(flatten)]
    pub signing: super::SigningArgs,
}

fn parse_home(s: &str) -> Result<Geodetic, String> {
    s.parse::<Geodetic>().map_err(|e| e.to_string())
}

/// Whether `scenario` moves: traffic, a person in the water or a current (the moving harbour).
pub fn is_moving(scenario: &Scenario) -> bool {
    !scenario.traffic.is_empty()
        || scenario.target.is_some()
        || scenario.current_velocity() != [0.0, 0.0]
}

/// A scenario read from a file, with its file's directory (for the vessel path).
pub fn load_scenario(path: &Path) -> Result<Scenario, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read scenario {}: {e}", path.display()))?;
    Scenario::from_toml_str(&text, &path.display().to_string()).map_err(|e| e.to_string())
}

/// Everything a bridge run needs, prepared from the arguments (planning included).
pub struct Prepared {
    /// The scenario.
    pub scenario: Scenario,
    /// Its path and waypoints.
    pub planned: PlannedPath,
    /// The session to drive.
    pub session: Session,
    /// Driver options.
    pub driver: DriverOptions,
    /// The margin report of the latest plan: of the scenario's start first, then of the plan
    /// made from where the boat is once the vehicle is ready.
    pub margin: Arc<Mutex<MarginReport>>,
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared")
            .field("scenario", &self.scenario.name)
            .field("waypoints", &self.planned.waypoints.len())
            .finish_non_exhaustive()
    }
}

/// The vessel a scenario names (its path relative to the scenario file), or the Otter.
pub fn load_vessel(scenario: &Scenario, scenario_path: &Path) -> Result<VesselParams, String> {
    let Some(rel) = &scenario.vessel else {
        return Ok(VesselParams::otter());
    };
    let p = scenario_path.parent().unwrap_or(Path::new(".")).join(rel);
    let text = std::fs::read_to_string(&p).map_err(|e| {
        format!(
            "cannot read vessel file {} (named by {}): {e}",
            p.display(),
            scenario_path.display()
        )
    })?;
    VesselParams::from_toml_str(&text, &p.display().to_string()).map_err(|e| e.to_string())
}

/// Plans and builds the session for `args` (reads the scenario and its vessel file).
pub fn prepare(args: &Args) -> Result<Prepared, String> {
    let scenario = load_scenario(&args.scenario)?;
    let vessel = match args.control {
        Control::Thrusters => Some(load_vessel(&scenario, &args.scenario)?),
        Control::Mission => None,
    };
    prepare_scenario(args, scenario, vessel)
}

/// Plans `scenario` and builds the session for `args` (`args.scenario` is not read; `vessel` is
/// the model thruster control computes with, default the Otter).
pub fn prepare_scenario(
    args: &Args,
    scenario: Scenario,
    vessel: Option<VesselParams>,
) -> Result<Prepared, String> {
    if !(args.rate >= 10.0 && args.rate <= 200.0) {
        return Err(format!("--rate {} Hz: must be within 10..=200", args.rate));
    }
    if !(args.timeout > 0.0 && args.timeout.is_finite()) {
        return Err(format!(
            "--timeout {}: must be a positive number of seconds",
            args.timeout
        ));
    }
    if !(args.arrive_radius > 0.0 && args.arrive_radius.is_finite()) {
        return Err(format!(
            "--arrive-radius {}: must be positive",
            args.arrive_radius
        ));
    }
    if !(args.margin >= 0.0 && args.margin.is_finite()) {
        return Err(format!("--margin {}: must be ≥ 0", args.margin));
    }
    if !(args.ais_margin >= 0.0 && args.ais_margin.is_finite()) {
        return Err(format!("--ais-margin {}: must be ≥ 0", args.ais_margin));
    }
    let moving = is_moving(&scenario);
    if moving && args.control == Control::Mission && args.until == Until::Uploaded {
        return Err(format!(
            "scenario {:?} moves (traffic, a person or a current): mission control steers the \
             boat in GUIDED and uploads no mission, so --until uploaded cannot be met; use \
             --until arrived",
            scenario.name
        ));
    }
    if !args.vehicle.is_empty() {
        // a bad address is bad input: say so before planning
        args.vehicle
            .parse::<crate::link::Address>()
            .map_err(|e| format!("--vehicle: {e}"))?;
    }
    if let Some(g) = &args.gcs {
        g.parse::<crate::link::Address>()
            .map_err(|e| format!("--gcs: {e}"))?;
    }
    let cfg = DecimateConfig {
        margin: args.margin,
        ..Default::default()
    };
    let planned = plan_waypoints(&scenario, &cfg)?;
    let goal = scenario.goal_vec();
    let tolerance = args.arrive_radius.max(scenario.planner.goal_tolerance);
    let mut scfg = SessionConfig::new(args.control, args.until, [goal.x, goal.y], tolerance);
    scfg.output = args.thruster_output;
    scfg.own_system = DriverOptions::new("").system_id;
    scfg.datum = args.home;
    scfg.feedback_hz = args.rate;
    // the plan starts where the boat is once the vehicle is ready (about the datum)
    let to_plan = scenario.clone();
    let margin = Arc::new(Mutex::new(planned.margin.clone()));
    let latest = Arc::clone(&margin);
    let mission = MissionSource::FromHome(Box::new(move |datum, at, nav| {
        let mut s = to_plan.clone();
        s.start = [at[0], at[1], s.start[2]];
        let p = plan_waypoints(&s, &cfg)?;
        if let Ok(mut m) = latest.lock() {
            *m = p.margin.clone();
        }
        let info = PlanInfo {
            start: at,
            points: p.plan.points.iter().map(|q| [q.x, q.y]).collect(),
            length_m: p.plan.metrics.length,
            min_segment_clearance_m: p.min_segment_clearance,
        };
        // ArduPilot's S-curves cut the corners: the legs' speeds keep its target path as clear
        // as the legs, at most the scenario's speed C (gcs::corner)
        let start = p
            .path
            .first()
            .copied()
            .unwrap_or(Vec3::new(at[0], at[1], 0.0));
        let mut pts = vec![[start.x, start.y]];
        pts.extend(p.waypoints.iter().map(|w| [w.x, w.y]));
        let z = start.z;
        // never faster than the autopilot's own WP_SPEED either
        let speeds = speed_plan(
            nav,
            &pts,
            s.planner.speed.min(nav.speed),
            p.margin.need_m,
            z,
            &|q: &Vec3| p.field.clearance(q),
        );
        Ok((
            with_speeds(
                mission_plan(datum, &[&[start][..], &p.waypoints].concat()),
                &speeds,
            ),
            Some(info),
        ))
    }));
    let track = match args.control {
        Control::Thrusters if moving => Some(TrackController::new(
            &scenario,
            ResponseMap::generic(),
            &vessel.clone().unwrap_or_else(VesselParams::otter),
        )?),
        _ => None,
    };
    let controller: Option<Box<dyn ThrustController>> = match args.control {
        Control::Thrusters if moving => None, // the moving pilot's tracking (gcs::moving)
        // the vessel file only says how the actuators are wired; what they do to the boat is
        // identified while driving (gcs::track)
        // its reference planned with the obstacles inflated by --margin, as the mission's
        Control::Thrusters => Some(Box::new(
            TrackController::new(
                &scenario,
                ResponseMap::generic(),
                &vessel.unwrap_or_else(VesselParams::otter),
            )?
            .with_margin(&scenario, args.margin)?,
        )),
        Control::Mission => None,
    };
    let field = planned.field.clone();
    let clearance = Box::new(move |p: &Vec3| field.clearance(p));
    let mut session = Session::new(scfg, mission, controller, Some(clearance));
    if moving {
        let cfg = PictureConfig {
            margin_m: args.ais_margin,
            ..PictureConfig::default()
        };
        session.set_moving(MovingSession::new(&scenario, cfg, track)?);
        session.note(
            Duration::ZERO,
            format!(
                "moving scenario {:?}: traffic and the person from AIS (vessels: radius from \
                 their dimensions + {:.1} m; the AIS-SART is the target), re-planned online; {}",
                scenario.name,
                args.ais_margin,
                match args.control {
                    Control::Mission => "GUIDED position targets, no mission upload",
                    Control::Thrusters => "thruster commands streamed",
                }
            ),
        );
    }
    session.note(
        Duration::ZERO,
        format!(
            "plan {:?}: {} waypoints over {:.1} m to ({:.1}, {:.1}), min segment clearance {:.2} m; {}",
            scenario.name,
            planned.waypoints.len(),
            planned.plan.metrics.length,
            goal.x,
            goal.y,
            planned.min_segment_clearance,
            planned.margin.text()
        ),
    );
    let mut driver = DriverOptions::new(args.vehicle.clone());
    driver.signing = args.signing.key()?;
    driver.gcs = args.gcs.clone();
    driver.rate_hz = args.rate;
    driver.timeout = Duration::from_secs_f64(args.timeout);
    driver.progress = !args.quiet;
    driver.print_events = !args.quiet;
    Ok(Prepared {
        scenario,
        planned,
        session,
        driver,
        margin,
    })
}

/// The summary printed at the end of a run (`margin`: the report of the mission flown).
pub fn summary_text(
    args: &Args,
    planned: &PlannedPath,
    margin: &MarginReport,
    o: &Outcome,
) -> String {
    let r = &o.report;
    let yes = |b: bool| if b { "yes" } else { "no" };
    let mut s = String::new();
    let until = match args.until {
        Until::Uploaded => "uploaded",
        Until::Arrived => "arrived",
    };
    let control = match args.control {
        Control::Mission => "mission",
        Control::Thrusters => "thruster",
    };
    s.push_str(&format!(
        "rescue bridge: {} ({control} control, until {until})\n",
        if r.until_met { "MET" } else { "NOT MET" },
    ));
    match &o.plan {
        Some(p) => s.push_str(&format!(
            "  plan          from N {:.2} E {:.2} (where the boat was): {} points, {:.1} m, \
             {} waypoints, min segment clearance {:.2} m\n",
            p.start[0],
            p.start[1],
            p.points.len(),
            p.length_m,
            r.waypoints,
            p.min_segment_clearance_m
        )),
        None => s.push_str(&format!(
            "  plan          (from the scenario's start) {} points, {:.1} m, {} waypoints, \
             min segment clearance {:.2} m\n",
            planned.plan.points.len(),
            planned.plan.metrics.length,
            planned.waypoints.len(),
            planned.min_segment_clearance
        )),
    }
    if args.control == Control::Mission {
        s.push_str(&format!("  margin        {}\n", margin.text()));
    }
    s.push_str(&format!(
        "  mission       {} items, uploaded {} ({} of {} uploads), first in {}\n",
        r.mission_items,
        yes(r.uploaded),
        r.uploads_done,
        r.uploads_started,
        r.upload_time_s
            .map_or("-".into(), |t| format!("{:.1} ms", t * 1e3))
    ));
    s.push_str(&format!(
        "  arrived       {}{}\n",
        yes(r.arrived),
        r.min_distance_to_goal_m.map_or(String::new(), |d| format!(
            ", closest {d:.2} m from the goal"
        ))
    ));
    s.push_str(&format!(
        "  collision     {}{}\n",
        yes(r.collided),
        r.min_clearance_m
            .map_or(String::new(), |c| format!(", min clearance {c:.2} m"))
    ));
    s.push_str(&format!(
        "  link          {} losses, {} recoveries, {} bad packets skipped, {} refusals\n",
        r.link_losses, r.link_recoveries, o.bad_packets, r.refusals
    ));
    if r.thruster_commands > 0 {
        s.push_str(&format!(
            "  thrusters     {} commands via {}, period {:.1} ms, jitter p99 {:.2} ms\n",
            r.thruster_commands,
            match r.thruster_output {
                Some(ThrusterOutput::RcOverride) => "RC_CHANNELS_OVERRIDE",
                _ => "SET_ACTUATOR_CONTROL_TARGET",
            },
            o.period.mean_s * 1e3,
            o.period.jitter_p99_s * 1e3
        ));
    }
    if args.gcs.is_some() {
        s.push_str(&format!(
            "  gcs           {} messages to the ground station, {} from it\n",
            o.routed.0, o.routed.1
        ));
    }
    if args.signing.signing_key.is_some() || args.signing.signing_passphrase.is_some() {
        let c = &o.vehicle_link;
        s.push_str(&format!(
            "  signing       on; vehicle link rejected {} unsigned, {} badly signed, {} replayed\n",
            c.unsigned, c.bad_signature, c.replayed
        ));
    }
    if let Some(f) = &r.failure {
        s.push_str(&format!("  stopped       {f}\n"));
    }
    s.push_str(&format!("  time          {:.1} s\n", o.elapsed_s));
    s
}

/// Writes `value` as pretty JSON to `path` atomically (temporary file, then rename).
pub fn write_json_atomic(path: &Path, value: &impl serde::Serialize) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(|e| format!("cannot create {}: {e}", d.display()))?;
    }
    let tmp = path.with_extension(format!("partial-{}", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The JSON summary of a run.
#[derive(Debug, serde::Serialize)]
pub struct SummaryJson<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Control.
    pub control: Control,
    /// Until.
    pub until: Until,
    /// The planned path, NED m.
    pub planned: Vec<[f64; 2]>,
    /// The waypoints, NED m.
    pub waypoints: Vec<[f64; 2]>,
    /// Where the mission's legs keep D0 + margin, and where not.
    pub margin: MarginReport,
    /// The run.
    #[serde(flatten)]
    pub outcome: &'a Outcome,
}

/// Runs `rescue bridge`.
pub fn run(args: Args) -> ExitCode {
    let prepared = match prepare(&args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("rescue bridge: {e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("rescue bridge: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let Prepared {
        scenario,
        planned,
        session,
        driver,
        margin,
    } = prepared;
    if !args.quiet {
        eprintln!(
            "rescue bridge: {:?}: {} waypoints over {:.1} m; vehicle {}",
            scenario.name,
            planned.waypoints.len(),
            planned.plan.metrics.length,
            driver.vehicle
        );
    }
    let outcome = rt.block_on(async {
        let (tx, rx) = watch::channel(false);
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                let _ = tx.send(true);
            }
        });
        drive(session, &driver, Some(rx)).await
    });
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            eprintln!("rescue bridge: {e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let margin = margin
        .lock()
        .map_or_else(|e| e.into_inner().clone(), |m| m.clone());
    print!("{}", summary_text(&args, &planned, &margin, &outcome));
    if let Some(path) = &args.summary {
        let json = SummaryJson {
            scenario: &scenario.name,
            control: args.control,
            until: args.until,
            planned: match &outcome.plan {
                Some(p) => p.points.clone(),
                None => planned.plan.points.iter().map(|p| [p.x, p.y]).collect(),
            },
            waypoints: if outcome.mission_waypoints.is_empty() {
                planned.waypoints.iter().map(|p| [p.x, p.y]).collect()
            } else {
                outcome.mission_waypoints.clone()
            },
            margin,
            outcome: &outcome,
        };
        if let Err(e) = write_json_atomic(path, &json) {
            eprintln!("rescue bridge: {e}");
            return ExitCode::FAILURE;
        }
    }
    if outcome.report.until_met {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
