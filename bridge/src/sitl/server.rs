//! The async loop of the simulated boat: one task owns the [`Vehicle`] and its links, feeds it
//! incoming messages and the clock, and sends what it returns.
//!
//! Simulated time advances `speedup` times as fast as wall time, in fixed physics steps.
//! Protocol timers (mission retries, input timeouts) run on wall time, because the peers do.

use std::io::Write;
use std::net::SocketAddr;
use std::time::Duration;

use tokio::sync::mpsc;
use tokio::time::{Instant, MissedTickBehavior};

use super::vehicle::Vehicle;
use crate::link::frame::RawMessage;
use crate::link::{Incoming, Link, Message};

/// How the server runs.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Simulated seconds per wall-clock second.
    pub speedup: f64,
    /// Stop after this much wall time (None: until interrupted).
    pub duration: Option<Duration>,
    /// Print a status line this often (wall time); None: never.
    pub status_every: Option<Duration>,
    /// Print events (mode changes, arming, uploads, reached items, collisions).
    pub print_events: bool,
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self {
            speedup: 1.0,
            duration: None,
            status_every: Some(Duration::from_secs(5)),
            print_events: true,
        }
    }
}

/// What a run ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeSummary {
    /// Simulated time, s.
    pub sim_time: f64,
    /// Final local NED position, m.
    pub position: [f64; 2],
    /// Distance travelled, m.
    pub distance: f64,
    /// The obstacle hit, if any.
    pub collision: Option<String>,
    /// The least clearance of the boat's centre from the obstacles, after every physics step, m.
    pub min_clearance: Option<f64>,
    /// A moving scenario's truth (least distance to a vessel, to the person), if there is one.
    pub harbour: Option<super::harbour::HarbourTruth>,
    /// Messages received on all links.
    pub received: u64,
    /// Bad packets counted on all links.
    pub bad: u64,
    /// Frames dropped by the signature check on all links: unsigned, wrong signature, replayed.
    pub rejected: (u64, u64, u64),
}

/// Wall-clock step of the loop.
const TICK: Duration = Duration::from_millis(5);
/// Longest wall-time gap simulated in one go, five ticks. A host too loaded to run the loop
/// every tick slows the simulated clock instead of running the boat on old commands for a long
/// stretch of simulated time (a 250 ms stall was a second of open-loop driving at speed-up 4),
/// as ArduPilot's SITL, whose clock advances by its own loop's steps, runs slower than its
/// speed-up on a slow host.
const MAX_GAP: Duration = Duration::from_millis(25);

/// Merges the incoming channels of several links into one.
pub fn merge<T: Send + 'static>(receivers: Vec<mpsc::Receiver<T>>) -> mpsc::Receiver<T> {
    let (tx, rx) = mpsc::channel(crate::link::INCOMING_CAPACITY);
    for mut r in receivers {
        let tx = tx.clone();
        tokio::spawn(async move {
            while let Some(m) = r.recv().await {
                if tx.send(m).await.is_err() {
                    break;
                }
            }
        });
    }
    rx
}

async fn send_all(links: &[Link], sysid: u8, compid: u8, messages: &[Message]) {
    for m in messages {
        for l in links {
            l.send(sysid, compid, m).await;
        }
    }
}

async fn send_all_raw(links: &[Link], sysid: u8, compid: u8, messages: &[RawMessage]) {
    for m in messages {
        for l in links {
            l.send_raw(sysid, compid, m).await;
        }
    }
}

fn print_line(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// The status line printed every few seconds.
pub fn status_line(v: &Vehicle) -> String {
    let s = v.state();
    let (cur, done) = v.mission_progress();
    let speed = s.nu[0].hypot(s.nu[1]);
    format!(
        "t={:.1}s {} {} N {:.1} E {:.1} hdg {:.0} speed {:.2} m/s item {}/{}{}",
        v.sim_time(),
        v.mode().name(),
        if v.armed() { "armed" } else { "disarmed" },
        s.eta[0],
        s.eta[1],
        s.eta[2].to_degrees().rem_euclid(360.0),
        speed,
        cur,
        v.mission().total(),
        if done { " (complete)" } else { "" },
    )
}

/// Runs the boat on `links` until `shutdown` resolves or `opts.duration` has passed.
pub async fn serve(
    mut vehicle: Vehicle,
    links: Vec<Link>,
    mut incoming: mpsc::Receiver<Incoming>,
    opts: ServeOptions,
    shutdown: impl std::future::Future<Output = ()>,
    sysid: u8,
    compid: u8,
) -> ServeSummary {
    let mut unparsed = merge(links.iter().filter_map(Link::take_unparsed).collect());
    let start = Instant::now();
    let mut last = start;
    let mut next_status = opts.status_every.map(|d| start + d);
    let mut tick = tokio::time::interval(TICK);
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    tokio::pin!(shutdown);
    let speedup = if opts.speedup.is_finite() && opts.speedup > 0.0 {
        opts.speedup
    } else {
        1.0
    };
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            maybe = incoming.recv() => {
                let Some(inc) = maybe else { break };
                let from_sys = u8::try_from(inc.header.system_id).unwrap_or(u8::MAX);
                if from_sys == sysid && inc.header.component_id == compid {
                    continue; // our own messages looped back by a router
                }
                let now = start.elapsed();
                let out = vehicle.handle(now, (from_sys, inc.header.component_id), &inc.message);
                send_all(&links, sysid, compid, &out).await;
            }
            Some(u) = unparsed.recv() => {
                let from_sys = u8::try_from(u.header.system_id).unwrap_or(u8::MAX);
                let now = start.elapsed();
                let (out, raw) =
                    vehicle.handle_unparsed(now, (from_sys, u.header.component_id), &u.raw);
                send_all(&links, sysid, compid, &out).await;
                send_all_raw(&links, sysid, compid, &raw).await;
            }
            _ = tick.tick() => {
                let now_i = Instant::now();
                let gap = now_i.duration_since(last).min(MAX_GAP);
                last = now_i;
                let now = start.elapsed();
                let out = vehicle.step(now, gap.as_secs_f64() * speedup);
                send_all(&links, sysid, compid, &out).await;
                let tel = vehicle.due_telemetry(now);
                send_all(&links, sysid, compid, &tel).await;
                if let Some(t) = next_status {
                    if now_i >= t {
                        print_line(&status_line(&vehicle));
                        next_status = opts.status_every.map(|d| now_i + d);
                    }
                }
                if let Some(d) = opts.duration {
                    if now >= d {
                        break;
                    }
                }
            }
        }
        if opts.print_events {
            for line in vehicle.take_log() {
                print_line(&line);
            }
        } else {
            vehicle.take_log();
        }
    }
    let counts = links
        .iter()
        .map(Link::counts)
        .fold((0, 0, (0, 0, 0)), |a, c| {
            (
                a.0 + c.received,
                a.1 + c.bad,
                (
                    a.2 .0 + c.unsigned,
                    a.2 .1 + c.bad_signature,
                    a.2 .2 + c.replayed,
                ),
            )
        });
    let s = vehicle.state();
    ServeSummary {
        sim_time: vehicle.sim_time(),
        position: [s.eta[0], s.eta[1]],
        distance: vehicle.distance_travelled(),
        collision: vehicle.collision().map(str::to_string),
        min_clearance: vehicle.min_clearance(),
        harbour: vehicle.harbour().map(|h| h.truth()),
        received: counts.0,
        bad: counts.1,
        rejected: counts.2,
    }
}

/// The line announcing a link: `listening on udp 127.0.0.1:PORT` and the like.
pub fn announce(link: &Link) -> String {
    let addr: SocketAddr = link.local_addr();
    match link.address() {
        crate::link::Address::UdpIn(_) => format!("listening on udp {addr}"),
        crate::link::Address::TcpIn(_) => format!("listening on tcp {addr}"),
        crate::link::Address::UdpOut(a) => format!("sending to udp {a} from {addr}"),
        crate::link::Address::TcpOut(a) => format!("connecting to tcp {a}"),
    }
}
