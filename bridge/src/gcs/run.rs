//! The async driver of a [`Session`]: owns the vehicle link (and the ground-station link),
//! feeds the session, sends what it asks, routes between vehicle and ground station, beats the
//! bridge's heartbeat, draws progress.
//!
//! One task runs the loop below; each link's receive loop is the link's own task
//! ([`crate::link::Link`]). Every wait has a timeout: the run ends at `timeout` whatever happens.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use serde::Serialize;
use tokio::sync::watch;
use tokio::time::{Instant, MissedTickBehavior};

use super::session::{Event, PlanInfo, Session, SessionReport, TrackPoint};
use super::upload::{MissionUpload, UploadConfig, UploadError, UploadStats, UploadStatus};
use crate::link::signing::SigningKey;
use crate::link::{Link, LinkCounts, LinkError, LinkOptions};

use super::component::BridgeComponent;
pub use super::component::BRIDGE_COMPONENT_ID;

/// How the driver runs.
#[derive(Clone, Debug)]
pub struct DriverOptions {
    /// Vehicle address (`udpout:127.0.0.1:14550`, `tcpout:…`, `udpin:…`).
    pub vehicle: String,
    /// Ground-station address, if any.
    pub gcs: Option<String>,
    /// Command and tick rate, Hz (≥ 10).
    pub rate_hz: f64,
    /// Whole-run limit.
    pub timeout: Duration,
    /// Draw the progress line (on a terminal).
    pub progress: bool,
    /// Print events (stderr).
    pub print_events: bool,
    /// The bridge's system id towards the vehicle (a ground station's: 255, which ArduPilot
    /// takes RC overrides from).
    pub system_id: u8,
    /// The bridge's component id (MAV_COMP_ID_MISSIONPLANNER 190).
    pub component_id: u8,
    /// MAVLink 2 signing of both links (the vehicle's is link 0, the ground station's link 1).
    pub signing: Option<SigningKey>,
}

impl DriverOptions {
    /// Defaults for a vehicle address.
    pub fn new(vehicle: impl Into<String>) -> Self {
        Self {
            vehicle: vehicle.into(),
            gcs: None,
            rate_hz: 20.0,
            timeout: Duration::from_secs(300),
            progress: true,
            print_events: true,
            system_id: 255,
            component_id: 190,
            signing: None,
        }
    }
}

/// Statistics of the command loop's period, s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PeriodStats {
    /// Ticks measured.
    pub count: usize,
    /// Nominal period, s.
    pub nominal_s: f64,
    /// Mean period, s.
    pub mean_s: f64,
    /// Median |period - nominal|, s.
    pub jitter_p50_s: f64,
    /// 99th percentile of |period - nominal|, s.
    pub jitter_p99_s: f64,
    /// Largest |period - nominal|, s.
    pub jitter_max_s: f64,
}

impl PeriodStats {
    /// Statistics of the intervals between consecutive `ticks`.
    pub fn from_ticks(ticks: &[Duration], nominal: Duration) -> Self {
        let periods: Vec<f64> = ticks
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]).as_secs_f64())
            .collect();
        if periods.is_empty() {
            return Self::default();
        }
        let nominal_s = nominal.as_secs_f64();
        let mut dev: Vec<f64> = periods.iter().map(|p| (p - nominal_s).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let q = |f: f64| dev[((dev.len() - 1) as f64 * f).round() as usize];
        Self {
            count: periods.len(),
            nominal_s,
            mean_s: periods.iter().sum::<f64>() / periods.len() as f64,
            jitter_p50_s: q(0.5),
            jitter_p99_s: q(0.99),
            jitter_max_s: *dev.last().unwrap_or(&0.0),
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The session's report.
    pub report: SessionReport,
    /// The boat's track from telemetry (local NED about the bridge's datum).
    pub track: Vec<TrackPoint>,
    /// The plan the mission was made from (from where the boat was when the vehicle was
    /// ready), if one was made.
    pub plan: Option<PlanInfo>,
    /// The mission's waypoints, local NED about the datum, m (empty before it was made).
    pub mission_waypoints: Vec<[f64; 2]>,
    /// Every event.
    pub events: Vec<Event>,
    /// Counters of the vehicle link (received, bad packets skipped, …).
    #[serde(skip)]
    pub vehicle_link: LinkCounts,
    /// Bad packets skipped on the vehicle link.
    pub bad_packets: u64,
    /// Messages routed from the vehicle to the ground station and back.
    pub routed: (u64, u64),
    /// The command loop's period.
    pub period: PeriodStats,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}

fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// Opens `address` as link `link_id`, signed when `signing` is given.
async fn open(
    address: &str,
    signing: &Option<SigningKey>,
    link_id: u8,
) -> Result<(Link, tokio::sync::mpsc::Receiver<crate::link::Incoming>), LinkError> {
    let parsed: crate::link::Address = address.parse()?;
    let options = LinkOptions {
        signing: signing.clone(),
        link_id,
    };
    Link::open_with(parsed, options).await
}

/// An event as the bridge prints it on stderr.
fn event_line(e: &Event) -> String {
    format!(
        "[{:7.2} s] {}{}",
        e.t_s,
        if e.warning { "warning: " } else { "" },
        e.text
    )
}

/// Waits for the next frame on an optional channel (forever when there is none).
async fn next<T>(rx: &mut Option<tokio::sync::mpsc::Receiver<T>>) -> Option<T> {
    match rx.as_mut() {
        Some(rx) => rx.recv().await,
        None => std::future::pending().await,
    }
}

fn progress_bar(enabled: bool) -> ProgressBar {
    let pb = if enabled {
        ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    pb
}

/// Runs `session` against the vehicle until it finishes, `timeout` passes, or `shutdown`
/// turns true. Errors only when a link cannot be opened.
pub async fn drive(
    mut session: Session,
    opts: &DriverOptions,
    mut shutdown: Option<watch::Receiver<bool>>,
) -> Result<Outcome, LinkError> {
    let (vehicle, mut vrx) = open(&opts.vehicle, &opts.signing, 0).await?;
    let (gcs, mut grx) = match &opts.gcs {
        Some(a) => {
            let (l, rx) = open(a, &opts.signing, 1).await?;
            (Some(l), Some(rx))
        }
        None => (None, None),
    };
    // frames the dialect cannot decode are forwarded as they are, both ways
    let mut vehicle_raw = vehicle.take_unparsed();
    let mut gcs_raw = gcs.as_ref().and_then(Link::take_unparsed);
    let mut component = BridgeComponent::new();
    let (sys, comp) = (opts.system_id, opts.component_id);
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz.clamp(1.0, 1000.0));
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut beat = tokio::time::interval(Duration::from_secs(1));
    beat.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let pb = progress_bar(opts.progress);
    let mut ticks: Vec<Duration> = Vec::new();
    let mut events: Vec<Event> = Vec::new();
    let mut routed = (0u64, 0u64);

    loop {
        let now = start.elapsed();
        let mut out: Vec<MavMessage> = Vec::new();
        tokio::select! {
            biased;
            changed = async {
                match shutdown.as_mut() {
                    Some(rx) => rx.wait_for(|v| *v).await.map(|_| ()),
                    None => std::future::pending().await,
                }
            } => {
                let why = if changed.is_ok() { "stopped by the user" } else { "shutdown" };
                out = session.abort(now, why);
            }
            _ = tick.tick() => {
                ticks.push(start.elapsed());
                if now >= opts.timeout {
                    out = session.abort(now, &format!("timed out after {:.0} s", opts.timeout.as_secs_f64()));
                } else {
                    out = session.on_tick(now);
                }
                let p = session.progress(now);
                let mut msg = format!("link {} | {}", p.link, p.stage);
                if let Some((a, n)) = p.upload {
                    msg.push_str(&format!(" | item {a}/{n}"));
                }
                msg.push_str(&format!(" | waypoint {}/{}", p.waypoint.0, p.waypoint.1));
                if let Some(d) = p.distance_to_goal {
                    msg.push_str(&format!(" | {d:.1} m to go"));
                }
                pb.set_message(msg);
                pb.tick();
            }
            _ = beat.tick() => {
                vehicle.send(sys, comp, &heartbeat()).await;
                if let Some(g) = &gcs {
                    let vsys = session.vehicle().identity.map_or(1, |i| i.system_id);
                    g.send(vsys, BRIDGE_COMPONENT_ID, &component.heartbeat()).await;
                }
            }
            Some(u) = next(&mut vehicle_raw) => {
                if let Some(g) = &gcs {
                    let s = u.header.system_id.min(255) as u8;
                    if g.send_raw(s, u.header.component_id, &u.raw).await > 0 {
                        routed.0 += 1;
                    }
                }
            }
            Some(u) = next(&mut gcs_raw) => {
                let s = u.header.system_id.min(255) as u8;
                if vehicle.send_raw(s, u.header.component_id, &u.raw).await > 0 {
                    routed.1 += 1;
                }
            }
            Some(inc) = vrx.recv() => {
                out = session.on_message(now, &inc.header, &inc.message);
                if let Some(g) = &gcs {
                    let s = inc.header.system_id.min(255) as u8;
                    if g.send(s, inc.header.component_id, &inc.message).await > 0 {
                        routed.0 += 1;
                    }
                }
            }
            Some(inc) = async {
                match grx.as_mut() {
                    Some(rx) => rx.recv().await,
                    None => std::future::pending().await,
                }
            } => {
                // the person at the ground station wins: the session reads what they decide
                out = session.on_operator(now, &inc.message);
                // what is addressed to the bridge itself (a new target) stays here, answered
                let replies = session.take_gcs_replies();
                if let Some(g) = &gcs {
                    let vsys = session.vehicle().identity.map_or(1, |i| i.system_id);
                    for m in &replies {
                        g.send(vsys, BRIDGE_COMPONENT_ID, m).await;
                    }
                }
                let s = inc.header.system_id.min(255) as u8;
                if !super::component::for_bridge(&inc.message)
                    && vehicle.send(s, inc.header.component_id, &inc.message).await > 0
                {
                    routed.1 += 1;
                }
            }
        }
        for m in &out {
            vehicle.send(sys, comp, m).await;
        }
        let new_events = session.take_events();
        if !new_events.is_empty() {
            let vsys = session.vehicle().identity.map_or(1, |i| i.system_id);
            for e in &new_events {
                if opts.print_events {
                    pb.suspend(|| eprintln!("{}", event_line(e)));
                }
                if let Some(g) = &gcs {
                    for m in component.statustext(e) {
                        g.send(vsys, BRIDGE_COMPONENT_ID, &m).await;
                    }
                }
            }
            events.extend(new_events);
        }
        if session.finished() {
            break;
        }
    }
    pb.finish_and_clear();
    // let the last messages (zero thrust, HOLD) leave before the link is dropped
    tokio::time::sleep(Duration::from_millis(20)).await;
    let counts = vehicle.counts();
    // the ground-station link drops unsigned and badly signed frames as the vehicle link does;
    // its counts go out as the run's last event (the summary's `signing` line is the vehicle's)
    if let (Some(g), Some(_)) = (&gcs, &opts.signing) {
        let c = g.counts();
        let e = Event {
            t_s: start.elapsed().as_secs_f64(),
            warning: c.unsigned + c.bad_signature + c.replayed > 0,
            text: format!(
                "ground-station link: signing rejected {} unsigned, {} badly signed, {} replayed",
                c.unsigned, c.bad_signature, c.replayed
            ),
        };
        if opts.print_events {
            eprintln!("{}", event_line(&e));
        }
        events.push(e);
    }
    Ok(Outcome {
        report: session.report().clone(),
        track: session.track().to_vec(),
        plan: session.plan_info().cloned(),
        mission_waypoints: session.mission().local.clone(),
        events,
        vehicle_link: counts,
        bad_packets: counts.bad,
        routed,
        period: PeriodStats::from_ticks(&ticks, period),
        elapsed_s: start.elapsed().as_secs_f64(),
    })
}

/// Uploads `items` over an open `link` (its incoming channel `rx`) to `target` = (system,
/// component), as [`MissionUpload`] says, from `own` = (system, component). Returns the
/// counters and the time from MISSION_COUNT to the accepting MISSION_ACK. Used by the
/// benchmark; a bridge run does the same inside its [`Session`].
pub async fn upload_mission(
    link: &Link,
    rx: &mut tokio::sync::mpsc::Receiver<crate::link::Incoming>,
    items: Vec<mavlink::dialects::ardupilotmega::MISSION_ITEM_INT_DATA>,
    target: (u8, u8),
    own: (u8, u8),
    cfg: UploadConfig,
) -> Result<(UploadStats, Duration), UploadError> {
    let start = Instant::now();
    let mut up = MissionUpload::new(items, target.0, target.1, cfg).from_system(own.0);
    for m in up.start(start.elapsed()) {
        link.send(own.0, own.1, &m).await;
    }
    while !up.finished() {
        let now = start.elapsed();
        let wait = up
            .next_deadline()
            .map_or(Duration::from_millis(100), |d| d.saturating_sub(now));
        let out = match tokio::time::timeout(wait, rx.recv()).await {
            Ok(Some(inc)) => up.on_message(start.elapsed(), &inc.header, &inc.message),
            Ok(None) => break,
            Err(_) => up.on_tick(start.elapsed()),
        };
        for m in out {
            link.send(own.0, own.1, &m).await;
        }
    }
    match up.status() {
        UploadStatus::Done => Ok((up.stats(), start.elapsed())),
        UploadStatus::Failed(e) => Err(e.clone()),
        _ => Err(UploadError::Timeout {
            restarts: 0,
            items: up.items().len(),
            highest_asked: up.highest_asked(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_stats_of_a_jittery_clock() {
        let ms = Duration::from_millis;
        let ticks = [ms(0), ms(50), ms(100), ms(160), ms(200), ms(250)];
        let s = PeriodStats::from_ticks(&ticks, ms(50));
        assert_eq!(s.count, 5);
        assert!((s.mean_s - 0.05).abs() < 1e-12);
        assert!((s.jitter_max_s - 0.010).abs() < 1e-12);
        assert!((s.jitter_p99_s - 0.010).abs() < 1e-12);
        assert_eq!(s.jitter_p50_s, 0.0);
        assert_eq!(PeriodStats::from_ticks(&[], ms(50)).count, 0);
    }
}
