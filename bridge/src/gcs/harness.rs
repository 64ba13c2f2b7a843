//! The simulated boat (`crate::sitl`) run in-process on loopback, for `rescue demo`, the
//! scripted SITL tests and the benchmarks: a scenario's start and obstacles, a link bound on
//! `127.0.0.1`, a handle to stop it (and learn what it saw).

use std::net::SocketAddr;
use std::time::Duration;

use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;
use rescue_core::Vec3;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

use crate::geo::Geodetic;
use crate::link::{Link, LinkError};
use crate::sitl::boot::BootConfig;
use crate::sitl::harbour::Harbour;
use crate::sitl::mission::RequestStyle;
use crate::sitl::plant::VesselState;
use crate::sitl::server::{merge, serve, ServeOptions, ServeSummary};
use crate::sitl::vehicle::{Steering, Superquadrics, Vehicle, VehicleConfig};

/// How to run the in-process boat.
#[derive(Debug, Clone)]
pub struct SitlOptions {
    /// Link address; port 0 picks a free port.
    pub listen: String,
    /// Home (origin of local NED).
    pub home: Geodetic,
    /// Simulated seconds per wall second.
    pub speedup: f64,
    /// Which request message the boat asks mission items with.
    pub request_style: RequestStyle,
    /// Print the boat's events on stdout.
    pub print_events: bool,
    /// Simulated seconds before the boat has a position fix (arming and AUTO refused until
    /// then, as ArduPilot does before its EKF is ready).
    pub ekf_delay: f64,
    /// The boot phase: strict ([`BootConfig::ardupilot`]) unless a test says otherwise.
    pub boot: BootConfig,
    /// How RC override reaches the thrusters ([`Steering`]): skid unless a test says otherwise.
    pub steering: Steering,
}

impl SitlOptions {
    /// A boat on `udpin:127.0.0.1:0` at the sitl's default home.
    pub fn loopback(speedup: f64) -> Self {
        Self {
            listen: "udpin:127.0.0.1:0".into(),
            home: crate::cmd::sitl::DEFAULT_HOME
                .parse()
                .expect("the default home parses"),
            speedup,
            request_style: RequestStyle::Legacy,
            print_events: false,
            ekf_delay: 0.0,
            boot: BootConfig::ardupilot(),
            steering: Steering::Skid,
        }
    }
}

/// A running in-process boat.
#[derive(Debug)]
pub struct SitlHandle {
    /// The bound address of its link.
    pub local_addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<ServeSummary>,
}

impl SitlHandle {
    /// The address a bridge uses to reach the boat (`udpout:…` for a `udpin` boat).
    pub fn vehicle_address(&self) -> String {
        format!("udpout:{}", self.local_addr)
    }

    /// Stops the boat (its link closes) and returns its summary.
    pub async fn stop(mut self) -> Option<ServeSummary> {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        tokio::time::timeout(Duration::from_secs(5), &mut self.task)
            .await
            .ok()
            .and_then(Result::ok)
    }
}

/// The boat's start: the scenario's start, heading along the first leg towards `towards`.
pub fn start_state(scenario: &Scenario, towards: Option<Vec3>) -> VesselState {
    let s = scenario.start_vec();
    let t = towards.unwrap_or_else(|| scenario.goal_vec());
    VesselState {
        eta: [s.x, s.y, (t.y - s.y).atan2(t.x - s.x)],
        nu: [0.0; 3],
    }
}

/// Starts the boat of `scenario` (start, obstacles, and a moving scenario's harbour: traffic,
/// person, current, AIS; `vessel`, default the Otter) with `opts`,
/// heading towards `towards` (default the goal).
pub async fn start_sitl(
    scenario: &Scenario,
    vessel: Option<VesselParams>,
    towards: Option<Vec3>,
    opts: &SitlOptions,
) -> Result<SitlHandle, String> {
    let mut cfg = VehicleConfig::new(opts.home);
    cfg.mission.request_style = opts.request_style;
    cfg.ekf_delay = opts.ekf_delay;
    cfg.boot = opts.boot;
    cfg.steering = opts.steering;
    if let Some(v) = vessel {
        cfg.params = v;
    }
    let (sysid, compid) = (cfg.system_id, cfg.component_id);
    let mut vehicle =
        Vehicle::new(cfg, start_state(scenario, towards)).map_err(|e| e.to_string())?;
    vehicle.set_obstacles(Box::new(Superquadrics(scenario.superquadrics())));
    if let Some(h) = Harbour::from_scenario(scenario).map_err(|e| e.to_string())? {
        vehicle.set_harbour(h);
    }
    let (link, rx) = Link::open(&opts.listen)
        .await
        .map_err(|e: LinkError| e.to_string())?;
    let local_addr = link.local_addr();
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let serve_opts = ServeOptions {
        speedup: opts.speedup,
        duration: None,
        status_every: None,
        print_events: opts.print_events,
    };
    let task = tokio::spawn(async move {
        let shutdown = async move {
            let _ = stop_rx.await;
        };
        serve(
            vehicle,
            vec![link],
            merge(vec![rx]),
            serve_opts,
            shutdown,
            sysid,
            compid,
        )
        .await
    });
    Ok(SitlHandle {
        local_addr,
        stop: Some(stop_tx),
        task,
    })
}
