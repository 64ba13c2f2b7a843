//! `rescue sitl`: a simulated boat on the vessel model that MAVLink ground stations connect to.
//!
//! ```text
//! rescue sitl [SCENARIO] --listen udpin:127.0.0.1:14550 [--listen tcpin:127.0.0.1:5760]
//!             [--home LAT,LON[,ALT]] [--speedup K] [--sysid N] [--vessel FILE]
//!             [--steering skid|regular] [--mission-request legacy|int] [--quick-boot]
//!             [--duration S] [--quiet]
//! rescue sitl [SCENARIO] --json-physics 127.0.0.1:9002 [--vessel FILE] [--duration S]
//! ```
//! With `--json-physics` the command is instead the physics backend of an ArduPilot SITL
//! started with `--model JSON:127.0.0.1`: servo packets in, JSON state out, in lock-step
//! (see [`crate::sitl::json_physics`]); ArduPilot then speaks MAVLink itself.
//! With a SCENARIO the boat starts at the scenario's start (local NED about home, bow towards
//! the goal), runs the scenario's vessel, and collides with its obstacles.
//! Prints one line per link first (`listening on udp 127.0.0.1:PORT`, `listening on tcp …`),
//! then events and a status line every 5 s; a summary line at the end.

use std::process::ExitCode;
use std::time::Duration;

use std::path::{Path, PathBuf};

use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;

use crate::geo::Geodetic;
use crate::link::{Link, LinkOptions};
use crate::sitl::boot::BootConfig;
use crate::sitl::harbour::Harbour;
use crate::sitl::json_physics::{self, JsonPhysics};
use crate::sitl::mission::RequestStyle;
use crate::sitl::plant::VesselState;
use crate::sitl::server::{self, ServeOptions};
use crate::sitl::vehicle::{Steering, Superquadrics, Vehicle, VehicleConfig};

/// Default home: a spot on Lake Zurich (latitude, longitude in degrees, altitude m AMSL).
pub const DEFAULT_HOME: &str = "47.2610,8.6660,406";

/// Arguments of `rescue sitl`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML): start pose, vessel and obstacles. Without one the boat starts at
    /// home, heading north, on open water.
    pub scenario: Option<PathBuf>,
    /// Where ground stations connect: `udpin:HOST:PORT`, `tcpin:HOST:PORT` (or `udpout:`,
    /// `tcpout:` to reach out). Repeat for several links. Port 0 picks a free port; the bound
    /// address is printed as `listening on udp 127.0.0.1:PORT`.
    #[arg(long, default_value = "udpin:127.0.0.1:14550")]
    pub listen: Vec<String>,
    /// Home and origin of the local NED frame: `LAT,LON[,ALT]` (degrees, metres).
    #[arg(long, allow_hyphen_values = true, default_value = DEFAULT_HOME)]
    pub home: String,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    pub speedup: f64,
    /// MAVLink system id of the boat.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// Which message asks for mission items during an upload: `legacy` MISSION_REQUEST
    /// (ArduPilot) or `int` MISSION_REQUEST_INT (PX4).
    #[arg(long, value_enum, default_value_t = RequestStyle::Legacy)]
    pub mission_request: RequestStyle,
    /// Stop after this many wall-clock seconds (default: run until interrupted).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Simulated seconds after boot before GPS has a fix; until then arming and AUTO are
    /// refused with TEMPORARILY_REJECTED (an ArduPilot SITL needs about 40 s).
    #[arg(long, default_value_t = 0.0)]
    pub ekf_delay: f64,
    /// No boot phase: ready at once, EKF origin = home = `--home`, no drift, faster stream
    /// defaults (the behaviour before the strict boot). By default the boat boots as an
    /// ArduPilot Rover SITL does: CALIBRATING, NO_SPACE for an early upload, arming refused
    /// until 23 s and AUTO until 42 s (simulated), an EKF origin 4.7 m from home, 1 Hz streams.
    #[arg(long)]
    pub quick_boot: bool,
    /// Vessel file (TOML), instead of the scenario's (default: the Otter).
    #[arg(long)]
    pub vessel: Option<PathBuf>,
    /// How RC override steers: `skid` (SERVO1/3_FUNCTION 73/74, the side pair's differential)
    /// or `regular` (26/70, a rudder as on ArduPilot's motorboat: the steering is mirrored
    /// while the throttle is negative, as ArduPilot Rover does).
    #[arg(long, value_enum, default_value_t = Steering::Skid)]
    pub steering: Steering,
    /// Serve as the physics backend of an ArduPilot SITL (`--model JSON:<ip>`) on this UDP
    /// address (ArduPilot sends to port 9002), instead of speaking MAVLink.
    #[arg(long, value_name = "ADDR")]
    pub json_physics: Option<String>,
    /// Print only the link lines and the summary.
    #[arg(long)]
    pub quiet: bool,
    /// MAVLink 2 signing of every link (each its own link id: 0, 1, ... in `--listen` order).
    #[command(flatten)]
    pub signing: super::SigningArgs,
}

fn bad_input(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("rescue sitl: {msg}");
    ExitCode::from(super::EXIT_BAD_INPUT)
}

/// Runs `rescue sitl`.
pub fn run(args: Args) -> ExitCode {
    let home: Geodetic = match args.home.parse() {
        Ok(h) => h,
        Err(e) => return bad_input(format!("--home: {e}")),
    };
    if !(args.speedup.is_finite() && args.speedup > 0.0 && args.speedup <= 1000.0) {
        return bad_input(format!(
            "--speedup must be in (0, 1000], got {}",
            args.speedup
        ));
    }
    if !(args.ekf_delay.is_finite() && args.ekf_delay >= 0.0) {
        return bad_input(format!("--ekf-delay must be ≥ 0 s, got {}", args.ekf_delay));
    }
    if args.sysid == 0 {
        return bad_input("--sysid must be 1..=255, got 0");
    }
    let duration = match args.duration {
        None => None,
        Some(d) if d.is_finite() && d > 0.0 => Some(Duration::from_secs_f64(d)),
        Some(d) => return bad_input(format!("--duration must be positive, got {d}")),
    };
    let signing = match args.signing.key() {
        Ok(k) => k,
        Err(e) => return bad_input(e),
    };
    let mut addresses = Vec::new();
    for a in &args.listen {
        match a.parse::<crate::link::Address>() {
            Ok(addr) => addresses.push(addr),
            Err(e) => return bad_input(format!("--listen: {e}")),
        }
    }
    let scenario = match &args.scenario {
        None => None,
        Some(path) => match read_scenario(path) {
            Ok(s) => Some(s),
            Err(e) => return bad_input(e),
        },
    };
    let vessel_path = args.vessel.clone().or_else(|| {
        let (s, path) = (scenario.as_ref()?, args.scenario.as_ref()?);
        let v = s.vessel.as_ref()?;
        Some(path.parent().unwrap_or(Path::new(".")).join(v))
    });
    let params = match &vessel_path {
        None => VesselParams::otter(),
        Some(p) => match std::fs::read_to_string(p)
            .map_err(|e| format!("cannot read vessel file {}: {e}", p.display()))
            .and_then(|text| {
                VesselParams::from_toml_str(&text, &p.display().to_string())
                    .map_err(|e| e.to_string())
            }) {
            Ok(v) => v,
            Err(e) => return bad_input(e),
        },
    };
    let mut cfg = VehicleConfig::new(home);
    cfg.system_id = args.sysid;
    cfg.mission.request_style = args.mission_request;
    cfg.params = params;
    cfg.ekf_delay = args.ekf_delay;
    cfg.steering = args.steering;
    cfg.boot = if args.quick_boot {
        BootConfig::quick()
    } else {
        BootConfig::ardupilot()
    };
    let start = match &scenario {
        None => VesselState::default(),
        Some(s) => VesselState {
            eta: [
                s.start[0],
                s.start[1],
                (s.goal[1] - s.start[1]).atan2(s.goal[0] - s.start[0]),
            ],
            nu: [0.0; 3],
        },
    };
    if let Some(addr) = &args.json_physics {
        let addr: std::net::SocketAddr = match addr.parse() {
            Ok(a) => a,
            Err(e) => {
                return bad_input(format!("--json-physics {addr:?}: {e} (expected HOST:PORT)"))
            }
        };
        let mut physics = JsonPhysics::new(cfg.params.clone(), start);
        if let Some(s) = &scenario {
            physics.set_obstacles(Box::new(Superquadrics(s.superquadrics())));
        }
        return run_json_physics(physics, addr, duration, args.quiet);
    }
    let mut vehicle = match Vehicle::new(cfg, start) {
        Ok(v) => v,
        Err(e) => return bad_input(e),
    };
    if let Some(s) = &scenario {
        vehicle.set_obstacles(Box::new(Superquadrics(s.superquadrics())));
        match Harbour::from_scenario(s) {
            Ok(Some(h)) => vehicle.set_harbour(h),
            Ok(None) => {}
            Err(e) => return bad_input(e),
        }
    }

    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rescue sitl: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let vessel_name = vessel_path
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "otter".into());
    let scenario_name = args
        .scenario
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "none".into());
    runtime.block_on(async move {
        let mut links = Vec::new();
        let mut receivers = Vec::new();
        for (i, addr) in addresses.into_iter().enumerate() {
            let options = LinkOptions {
                signing: signing.clone(),
                link_id: i as u8,
            };
            match Link::open_with(addr, options).await {
                Ok((link, rx)) => {
                    println!("{}", server::announce(&link));
                    links.push(link);
                    receivers.push(rx);
                }
                Err(e) => {
                    eprintln!("rescue sitl: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        let signed = signing.is_some();
        if signed {
            println!("signing: MAVLink 2 signing on every link; unsigned frames are dropped");
        }
        if !args.quiet {
            println!(
                "boat: sysid {} home {} speedup {} vessel {} scenario {} boot {} (Ctrl-C to stop)",
                args.sysid,
                home,
                args.speedup,
                vessel_name,
                scenario_name,
                if args.quick_boot {
                    "quick"
                } else {
                    "ardupilot"
                }
            );
        }
        let incoming = server::merge(receivers);
        let opts = ServeOptions {
            speedup: args.speedup,
            duration,
            status_every: (!args.quiet).then_some(Duration::from_secs(5)),
            print_events: !args.quiet,
        };
        let summary =
            server::serve(vehicle, links, incoming, opts, interrupted(), args.sysid, 1).await;
        let harbour = summary.harbour.as_ref().map_or(String::new(), |h| {
            let m = |v: Option<f64>| v.map_or("-".into(), |d| format!("{d:.2} m"));
            format!(
                ", least distance to a vessel {}, to the person (or goal) {}",
                m(h.min_vessel_clearance),
                m(h.min_target_distance)
            )
        });
        println!(
            "summary: sim {:.1} s, at N {:.1} E {:.1}, travelled {:.1} m, collision {}{harbour}, \
             messages in {}, bad packets {}{}",
            summary.sim_time,
            summary.position[0],
            summary.position[1],
            summary.distance,
            summary.collision.as_deref().unwrap_or("none"),
            summary.received,
            summary.bad,
            if signed {
                format!(
                    ", signing rejected {} (unsigned {}, bad signature {}, replayed {})",
                    summary.rejected.0 + summary.rejected.1 + summary.rejected.2,
                    summary.rejected.0,
                    summary.rejected.1,
                    summary.rejected.2
                )
            } else {
                String::new()
            }
        );
        ExitCode::SUCCESS
    })
}

fn read_scenario(path: &Path) -> Result<Scenario, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read scenario {}: {e}", path.display()))?;
    Scenario::from_toml_str(&text, &path.display().to_string()).map_err(|e| e.to_string())
}

fn run_json_physics(
    mut physics: JsonPhysics,
    addr: std::net::SocketAddr,
    duration: Option<Duration>,
    quiet: bool,
) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rescue sitl: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    runtime.block_on(async move {
        let socket = match tokio::net::UdpSocket::bind(addr).await {
            Ok(s) => s,
            Err(e) => {
                eprintln!("rescue sitl: cannot bind {addr}: {e}");
                return ExitCode::FAILURE;
            }
        };
        match socket.local_addr() {
            Ok(a) => println!("json physics on udp {a}"),
            Err(e) => {
                eprintln!("rescue sitl: {e}");
                return ExitCode::FAILURE;
            }
        }
        let shutdown = async {
            match duration {
                Some(d) => {
                    tokio::select! {
                        _ = tokio::time::sleep(d) => {}
                        _ = interrupted() => {}
                    }
                }
                None => interrupted().await,
            }
        };
        let stats = json_physics::serve(&mut physics, socket, shutdown, |e| {
            if !quiet {
                println!("{e}");
            }
        })
        .await;
        let s = physics.state();
        println!(
            "summary: sim {:.1} s, {} frames, {} bad packets, {} resets, at N {:.1} E {:.1}, collision {}",
            physics.time(),
            stats.frames,
            stats.bad,
            physics.resets,
            s.eta[0],
            s.eta[1],
            physics.collision().unwrap_or("none")
        );
        ExitCode::SUCCESS
    })
}

/// Resolves on Ctrl-C or SIGTERM, so that the summary is printed either way.
async fn interrupted() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}
