//! Scripted SITL runs: `rescue bridge`'s session against the simulated boat of `rescue sitl`,
//! both in this process, over UDP on 127.0.0.1 (ports chosen by the OS).
//!
//! Every boat here boots as strictly as an ArduPilot Rover SITL (`rescue_bridge::sitl::boot`:
//! CALIBRATING, arming refused until 23 s and AUTO until 42 s of simulated time, an EKF origin
//! 4.7 m from home that LOCAL_POSITION_NED is about, streams reset to 1 Hz at the end of boot);
//! the speed-up keeps the boot to a few seconds of wall time.
//!
//! - both controls reach the goal without a collision, with the bridge started during the boot,
//!   after it, and before the vehicle is up; thruster control (the bridge's own speed and
//!   heading loops on a boat it identifies) also keeps D0 − 0.05 m and the scenario's speed, on
//!   the Otter and on the sitl's fast motorboat (`--vessel vessels/motorboat.toml`);
//! - the bridge's picture of the boat is in its own frame (not LOCAL_POSITION_NED read as about
//!   home), and the stream-rate reset at the end of boot is noticed and asked again;
//! - a lossy relay between them (20 % dropped, duplicates, reordering) still completes the
//!   upload;
//! - the boat killed and restarted mid-run: the bridge recovers and finishes;
//! - random bytes injected on the link crash neither side.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rescue_bridge::cmd::bridge::{prepare, Args};
use rescue_bridge::gcs::harness::{start_sitl, SitlHandle, SitlOptions};
use rescue_bridge::gcs::run::{drive, Outcome};
use rescue_bridge::gcs::session::{Control, ThrusterOutput, Until};
use rescue_bridge::sitl::boot::BootConfig;
use rescue_bridge::sitl::vehicle::Steering;
use tokio::net::UdpSocket;

/// Simulated seconds per wall second in these runs.
const SPEEDUP: f64 = 8.0;

fn scenario_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-table2.toml")
}

fn args(vehicle: String, control: Control, until: Until) -> Args {
    Args {
        scenario: scenario_path(),
        vehicle,
        home: Some(SitlOptions::loopback(1.0).home),
        control,
        gcs: None,
        until,
        timeout: 120.0,
        rate: 20.0,
        thruster_output: ThrusterOutput::Auto,
        arrive_radius: 2.0,
        margin: rescue_bridge::gcs::waypoints::TRACKING_TOLERANCE_M,
        ais_margin: 1.0,
        summary: None,
        quiet: true,
        signing: Default::default(),
    }
}

async fn boat(speedup: f64) -> SitlHandle {
    boat_with(SitlOptions::loopback(speedup)).await
}

async fn boat_with(opts: SitlOptions) -> SitlHandle {
    let a = args(String::new(), Control::Mission, Until::Arrived);
    let scenario = rescue_bridge::cmd::bridge::load_scenario(&a.scenario).expect("scenario");
    start_sitl(&scenario, None, None, &opts)
        .await
        .expect("sitl starts")
}

async fn run_bridge(a: Args) -> Outcome {
    let p = prepare(&a).expect("prepare");
    drive(p.session, &p.driver, None).await.expect("drive")
}

fn assert_arrived_clear(o: &Outcome) {
    let r = &o.report;
    assert!(r.until_met && r.arrived, "{r:#?}\nevents {:#?}", o.events);
    assert!(!r.collided, "{r:#?}");
    assert!(r.min_clearance_m.unwrap() > 0.0, "{r:#?}");
    assert_track_in_one_frame(o);
}

/// Thruster control (the bridge's own loops on an identified boat, `gcs::track`) and mission
/// control (the mission's speeds, `gcs::corner`) keep the planned clearance: never closer than D0 − 0.05 m to an obstacle (the rules of "the boat is as
/// safe as its plan"), and never faster over ground than the scenario's speed C (+ 5 cm/s),
/// measured over ≥ 0.5 s of vehicle time along the bridge's track.
fn assert_kept_d0_and_c(o: &Outcome) {
    assert_arrived_clear(o);
    let s = rescue_bridge::cmd::bridge::load_scenario(&scenario_path()).unwrap();
    let (d0, c) = (s.planner.d0, s.planner.speed);
    let r = &o.report;
    let min = r.min_clearance_m.unwrap();
    assert!(
        min >= d0 - 0.05,
        "came to {min:.3} m of an obstacle (D0 = {d0} m)"
    );
    let mut top: f64 = 0.0;
    let mut j = 0;
    for i in 0..o.track.len() {
        while j < i && o.track[i].vehicle_t_s - o.track[j].vehicle_t_s > 0.5 {
            j += 1;
        }
        let (a, b) = (&o.track[j.saturating_sub(1)], &o.track[i]);
        let dt = b.vehicle_t_s - a.vehicle_t_s;
        if (0.5..2.0).contains(&dt) {
            top = top.max((b.x - a.x).hypot(b.y - a.y) / dt);
        }
    }
    assert!(
        top <= c + 0.05,
        "{top:.2} m/s over ground, the scenario's speed is {c} m/s"
    );
}

/// The strict boat drifts while booting and sets its EKF origin where it then is: the
/// documented offset from home. The bridge plans from where the boat is, in its own frame
/// about `--home` (= the boat's `--home` here).
fn origin_offset() -> [f64; 2] {
    let b = BootConfig::ardupilot();
    [b.drift_ned[0] * b.origin_s, b.drift_ned[1] * b.origin_s]
}

/// Fails when the bridge reads LOCAL_POSITION_NED as about home: its plan would then start at
/// home (local (0, 0) at the origin) instead of 4.7 m south of it, and its track would jump by
/// the origin's offset between GLOBAL_POSITION_INT and LOCAL_POSITION_NED samples.
fn assert_track_in_one_frame(o: &Outcome) {
    let start = o
        .report
        .plan_start
        .expect("planned from where the boat was");
    let want = origin_offset();
    assert!(
        (start[0] - want[0]).hypot(start[1] - want[1]) < 0.15,
        "plan start {start:?}: the boat sat at the EKF origin {want:?} (about home)"
    );
    // consecutive samples (of either message) at most 3 m/s apart in the vehicle's time
    let jump = o
        .track
        .windows(2)
        .filter(|w| (w[1].vehicle_t_s - w[0].vehicle_t_s).abs() < 2.0)
        .map(|w| {
            (w[1].x - w[0].x).hypot(w[1].y - w[0].y)
                - 3.0 * (w[1].vehicle_t_s - w[0].vehicle_t_s).abs()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        jump < 0.5,
        "the track jumps {jump:.2} m further than the boat can move between samples"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mission_control_started_during_boot_reaches_the_goal_without_collision() {
    // the bridge starts while the boat calibrates: it waits until the boat is ready
    let sitl = boat(SPEEDUP).await;
    let o = run_bridge(args(
        sitl.vehicle_address(),
        Control::Mission,
        Until::Arrived,
    ))
    .await;
    let summary = sitl.stop().await.expect("sitl summary");
    assert_arrived_clear(&o);
    assert_eq!(summary.collision, None);
    assert!(o.report.upload_time_s.unwrap() < 5.0);
    // the bridge waited until the boat was ready instead of racing its boot
    assert_eq!(o.report.refusals, 0, "{:#?}", o.events);
    assert_eq!(o.report.not_ready_uploads, 0, "{:#?}", o.events);
    assert!(o.track.len() > 20);
    let ready = o.report.ready_time_s.unwrap();
    let boot_wall = BootConfig::ardupilot().ekf_gps_s / SPEEDUP;
    assert!(
        ready >= boot_wall * 0.9,
        "ready at {ready:.1} s, before the boot's {boot_wall:.1} s of wall time"
    );
}

/// Waits until a boat started now at `speedup` has booted, plus a second.
async fn after_boot(speedup: f64) {
    let boot = BootConfig::ardupilot().ekf_gps_s / speedup;
    tokio::time::sleep(Duration::from_secs_f64(boot + 1.0)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mission_control_started_after_boot_reaches_the_goal_without_collision() {
    let sitl = boat(SPEEDUP).await;
    after_boot(SPEEDUP).await;
    let o = run_bridge(args(
        sitl.vehicle_address(),
        Control::Mission,
        Until::Arrived,
    ))
    .await;
    let summary = sitl.stop().await.expect("sitl summary");
    // the boat's autopilot blends the legs at its waypoints as ArduPilot's S-curves do: the
    // mission's speeds (DO_CHANGE_SPEED, at most C) keep the cut corners as clear as the legs
    assert_kept_d0_and_c(&o);
    assert!(summary.min_clearance.unwrap() >= 0.45, "{summary:?}");
    // it read how the boat's waypoint navigation cuts corners (PARAM_REQUEST_READ)
    assert!(
        o.events
            .iter()
            .any(|e| e.text.contains("8 of 8 parameters read")),
        "{:#?}",
        o.events
    );
    assert_eq!(summary.collision, None);
    assert_eq!(o.report.refusals, 0, "{:#?}", o.events);
}

/// A free UDP port on 127.0.0.1 (bound, then released for the boat to take).
async fn free_port() -> u16 {
    let s = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    s.local_addr().unwrap().port()
}

/// The bridge first, talking to nobody; the boat comes up 1.5 s later on that port.
async fn bridge_before_vehicle(control: Control, speedup: f64) -> (Outcome, Option<String>) {
    let port = free_port().await;
    let a = args(format!("udpout:127.0.0.1:{port}"), control, Until::Arrived);
    let bridge = tokio::spawn(run_bridge(a));
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let mut opts = SitlOptions::loopback(speedup);
    opts.listen = format!("udpin:127.0.0.1:{port}");
    let sitl = boat_with(opts).await;
    let o = bridge.await.expect("bridge task");
    let summary = sitl.stop().await.expect("sitl summary");
    (o, summary.collision)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mission_control_started_before_the_vehicle_is_up_reaches_the_goal() {
    let (o, collision) = bridge_before_vehicle(Control::Mission, SPEEDUP).await;
    assert_arrived_clear(&o);
    assert_eq!(collision, None);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thruster_control_started_before_the_vehicle_is_up_reaches_the_goal() {
    let (o, collision) = bridge_before_vehicle(Control::Thrusters, THRUSTER_SPEEDUP).await;
    assert_kept_d0_and_c(&o);
    assert_eq!(collision, None);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thruster_control_started_after_boot_reaches_the_goal() {
    let sitl = boat(THRUSTER_SPEEDUP).await;
    after_boot(THRUSTER_SPEEDUP).await;
    let o = run_bridge(args(
        sitl.vehicle_address(),
        Control::Thrusters,
        Until::Arrived,
    ))
    .await;
    let summary = sitl.stop().await.expect("sitl summary");
    assert_kept_d0_and_c(&o);
    assert_eq!(summary.collision, None);
}

/// Thruster control decides every 0.2 s of simulated time; at 20 Hz the boat may run at most 4×.
const THRUSTER_SPEEDUP: f64 = 4.0;

async fn thruster_run(output: ThrusterOutput) -> Outcome {
    let sitl = boat(THRUSTER_SPEEDUP).await;
    let mut a = args(sitl.vehicle_address(), Control::Thrusters, Until::Arrived);
    a.thruster_output = output;
    let o = run_bridge(a).await;
    let summary = sitl.stop().await.expect("sitl summary");
    assert_eq!(summary.collision, None);
    o
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thruster_control_with_actuator_targets_reaches_the_goal_without_collision() {
    let o = thruster_run(ThrusterOutput::ActuatorTarget).await;
    assert_kept_d0_and_c(&o);
    let r = &o.report;
    assert_eq!(r.thruster_output, Some(ThrusterOutput::ActuatorTarget));
    // started during boot: the 20 Hz requests were forgotten when the boat's streams started
    // (1 Hz); the bridge noticed and asked again, and drove on 20 Hz feedback
    assert!(r.rate_requests_repeated >= 1, "{:#?}", o.events);
    let driving_from = o
        .events
        .iter()
        .find(|e| e.text.contains("driving"))
        .unwrap()
        .t_s;
    let end = r.arrival_time_s.unwrap();
    let samples = o
        .track
        .iter()
        .filter(|p| p.t_s >= driving_from + 2.0)
        .count() as f64;
    let hz = samples / (end - driving_from - 2.0);
    assert!(
        hz >= 20.0 * THRUSTER_SPEEDUP / 4.0,
        "{hz:.1} positions per second of wall time while driving"
    );
    // streamed at ≥ 10 Hz while driving
    let driving_s = r.arrival_time_s.unwrap()
        - o.events
            .iter()
            .find(|e| e.text.contains("driving"))
            .unwrap()
            .t_s;
    assert!(
        r.thruster_commands as f64 >= 10.0 * driving_s,
        "{} commands in {driving_s:.1} s",
        r.thruster_commands
    );
    assert!(o.period.mean_s < 0.1, "{:?}", o.period);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thruster_control_with_rc_override_for_ardupilot_reaches_the_goal() {
    // auto: the boat announces ArduPilot, so the bridge steers with RC_CHANNELS_OVERRIDE
    let o = thruster_run(ThrusterOutput::Auto).await;
    assert_kept_d0_and_c(&o);
    assert_eq!(o.report.thruster_output, Some(ThrusterOutput::RcOverride));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thruster_control_of_the_fast_motorboat_keeps_d0_and_the_scenario_speed() {
    // `rescue sitl --vessel vessels/motorboat.toml --steering regular`: 8 m/s at full
    // throttle, five times the Otter's; the bridge is not told (it identifies the boat while
    // driving). Regular steering as ArduPilot's motorboat: ch1 reaches the rudder as sent,
    // also while braking (the bridge reads SERVO1/3_FUNCTION and does not mirror it)
    let a = args(String::new(), Control::Mission, Until::Arrived);
    let scenario = rescue_bridge::cmd::bridge::load_scenario(&a.scenario).expect("scenario");
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../vessels/motorboat.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let hull = rescue_core::vessel::VesselParams::from_toml_str(&text, "motorboat.toml").unwrap();
    let mut opts = SitlOptions::loopback(THRUSTER_SPEEDUP);
    opts.steering = Steering::Regular;
    let sitl = start_sitl(&scenario, Some(hull), None, &opts)
        .await
        .expect("sitl starts");
    let o = run_bridge(args(
        sitl.vehicle_address(),
        Control::Thrusters,
        Until::Arrived,
    ))
    .await;
    let summary = sitl.stop().await.expect("sitl summary");
    eprintln!(
        "motorboat: {} of {} RC overrides with ch1 mirrored, min clearance {:?} m",
        o.report.steering_mirrored, o.report.thruster_commands, o.report.min_clearance_m
    );
    assert_kept_d0_and_c(&o);
    assert_eq!(o.report.steering_mirrored, 0, "a rudder gets ch1 as sent");
    assert_eq!(summary.collision, None);
}

/// What the relay does to each datagram.
#[derive(Clone, Copy, Debug)]
struct Faults {
    drop: f64,
    duplicate: f64,
    reorder: f64,
    /// Probability of sending a datagram of random bytes before a real one.
    junk: f64,
}

#[derive(Debug, Default)]
struct RelayCounts {
    forwarded: AtomicU64,
    dropped: AtomicU64,
    duplicated: AtomicU64,
    reordered: AtomicU64,
    junk: AtomicU64,
    /// Dropped MISSION_ITEM_INT datagrams from the bridge (the vehicle has to ask for them again).
    dropped_items: AtomicU64,
}

/// The message id of a datagram holding one MAVLink 2 (or 1) frame.
fn mavlink_msgid(d: &[u8]) -> Option<u32> {
    match d {
        [0xFD, _, _, _, _, _, _, a, b, c, ..] => Some(u32::from_le_bytes([*a, *b, *c, 0])),
        [0xFE, _, _, _, _, id, ..] => Some(u32::from(*id)),
        _ => None,
    }
}

/// MISSION_ITEM_INT.
const MISSION_ITEM_INT_ID: u32 = 73;

/// A UDP relay on 127.0.0.1 between a bridge (which sends to the returned address) and the
/// boat at `upstream`, applying `faults` both ways. Stops when the test's runtime ends.
async fn relay(upstream: SocketAddr, faults: Faults, seed: u64) -> (SocketAddr, Arc<RelayCounts>) {
    let front = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let back = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let addr = front.local_addr().unwrap();
    let counts = Arc::new(RelayCounts::default());
    let c = counts.clone();
    tokio::spawn(async move {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut bridge: Option<SocketAddr> = None;
        // one held-back datagram per direction, released after the next one (reordering)
        let mut held: [Option<Vec<u8>>; 2] = [None, None];
        let (mut b1, mut b2) = (vec![0u8; 65536], vec![0u8; 65536]);
        loop {
            let (dir, data) = tokio::select! {
                r = front.recv_from(&mut b1) => match r {
                    Ok((n, from)) => { bridge = Some(from); (0usize, b1[..n].to_vec()) }
                    Err(_) => continue,
                },
                r = back.recv_from(&mut b2) => match r {
                    Ok((n, _)) => (1usize, b2[..n].to_vec()),
                    Err(_) => continue,
                },
            };
            let mut out: Vec<Vec<u8>> = Vec::new();
            if rng.gen_bool(faults.junk) {
                let len = rng.gen_range(1..280);
                let mut junk: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
                if rng.gen_bool(0.5) {
                    junk[0] = 0xFD; // looks like a MAVLink 2 frame start
                }
                out.push(junk);
                c.junk.fetch_add(1, Ordering::Relaxed);
            }
            if rng.gen_bool(faults.drop) {
                c.dropped.fetch_add(1, Ordering::Relaxed);
                if dir == 0 && mavlink_msgid(&data) == Some(MISSION_ITEM_INT_ID) {
                    c.dropped_items.fetch_add(1, Ordering::Relaxed);
                }
            } else if held[dir].is_none() && rng.gen_bool(faults.reorder) {
                held[dir] = Some(data);
                c.reordered.fetch_add(1, Ordering::Relaxed);
            } else {
                out.push(data.clone());
                if rng.gen_bool(faults.duplicate) {
                    out.push(data);
                    c.duplicated.fetch_add(1, Ordering::Relaxed);
                }
                if let Some(h) = held[dir].take() {
                    out.push(h);
                }
            }
            for d in out {
                c.forwarded.fetch_add(1, Ordering::Relaxed);
                let _ = match (dir, bridge) {
                    (0, _) => back.send_to(&d, upstream).await,
                    (_, Some(b)) => front.send_to(&d, b).await,
                    (_, None) => Ok(0),
                };
            }
        }
    });
    (addr, counts)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lossy_relay_still_completes_the_upload() {
    let sitl = boat(SPEEDUP).await;
    let faults = Faults {
        drop: 0.2,
        duplicate: 0.1,
        reorder: 0.1,
        junk: 0.0,
    };
    let (addr, counts) = relay(sitl.local_addr, faults, 5).await;
    let mut a = args(format!("udpout:{addr}"), Control::Mission, Until::Uploaded);
    // a mission that keeps the planned points in narrow passages has some 30 items
    a.timeout = 90.0;
    let o = run_bridge(a).await;
    sitl.stop().await.expect("sitl summary");
    let r = &o.report;
    assert!(r.until_met && r.uploaded, "{r:#?}\nevents {:#?}", o.events);
    assert!(counts.dropped.load(Ordering::Relaxed) > 0);
    assert!(counts.duplicated.load(Ordering::Relaxed) > 0);
    assert!(counts.reordered.load(Ordering::Relaxed) > 0);
    // a dropped item never reached the vehicle, which has to ask for it again: then the
    // bridge sent more items than the mission has (when only requests or acks were dropped,
    // the vehicle re-asks and the bridge answers each item once)
    assert!(
        counts.dropped_items.load(Ordering::Relaxed) == 0
            || r.upload_stats.items_sent as usize > r.mission_items,
        "lost items were asked again and answered: {:?}, {counts:?}",
        r.upload_stats
    );
    eprintln!(
        "upload under faults: {:?}, {:?}, events {:?}",
        r.upload_stats, counts, o.events
    );
}

async fn restart_mid_run(control: Control, speedup: f64) {
    let sitl = boat(speedup).await;
    let port = sitl.local_addr.port();
    let a = args(sitl.vehicle_address(), control, Until::Arrived);
    let bridge = tokio::spawn(run_bridge(a));
    // let the boat boot and get under way, then kill it
    after_boot(speedup).await;
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let first = sitl.stop().await.expect("sitl summary");
    assert!(first.distance > 1.0, "the boat was moving: {first:?}");
    // longer than the bridge's link timeout
    tokio::time::sleep(rescue_bridge::gcs::vehicle::LINK_TIMEOUT + Duration::from_millis(1500))
        .await;
    let mut opts = SitlOptions::loopback(speedup);
    opts.listen = format!("udpin:127.0.0.1:{port}");
    let scenario = rescue_bridge::cmd::bridge::load_scenario(&scenario_path()).unwrap();
    let mut second = None;
    for _ in 0..50 {
        match start_sitl(&scenario, None, None, &opts).await {
            Ok(h) => {
                second = Some(h);
                break;
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    }
    let second = second.expect("the boat restarts on the same port");
    let o = bridge.await.expect("bridge task");
    second.stop().await.expect("second sitl summary");
    assert_arrived_clear(&o);
    let r = &o.report;
    assert!(r.link_losses >= 1 && r.link_recoveries >= 1, "{r:#?}");
    assert!(
        r.uploads_done >= 2,
        "uploaded again to the fresh boat: {r:#?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn boat_killed_and_restarted_mid_run_the_bridge_recovers_and_finishes() {
    restart_mid_run(Control::Mission, SPEEDUP).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn boat_restarted_under_thruster_control_the_bridge_recovers_and_finishes() {
    restart_mid_run(Control::Thrusters, THRUSTER_SPEEDUP).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn random_bytes_on_the_link_crash_neither_side() {
    let sitl = boat(SPEEDUP).await;
    let faults = Faults {
        drop: 0.0,
        duplicate: 0.0,
        reorder: 0.0,
        junk: 0.3,
    };
    let (addr, counts) = relay(sitl.local_addr, faults, 11).await;
    let o = run_bridge(args(
        format!("udpout:{addr}"),
        Control::Mission,
        Until::Arrived,
    ))
    .await;
    let summary = sitl.stop().await.expect("the boat survived and reports");
    assert_arrived_clear(&o);
    assert!(counts.junk.load(Ordering::Relaxed) > 20);
    assert!(
        o.bad_packets > 0,
        "the bridge skipped junk: {}",
        o.bad_packets
    );
    assert!(summary.bad > 0, "the boat skipped junk: {summary:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_ground_station_sees_the_vehicle_through_the_bridge_both_ways() {
    use rescue_bridge::link::{dialect, Link, Message};
    let sitl = boat(SPEEDUP).await;
    let (gcs, mut grx) = Link::open("udpin:127.0.0.1:0").await.unwrap();
    let mut a = args(sitl.vehicle_address(), Control::Mission, Until::Arrived);
    a.gcs = Some(format!("udpout:{}", gcs.local_addr()));
    let bridge = tokio::spawn(run_bridge(a));
    let (mut vehicle_hb, mut bridge_text, mut acked) = (0, Vec::new(), false);
    let mut bridge_hb = 0;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    while tokio::time::Instant::now() < deadline
        && !(vehicle_hb >= 2 && bridge_hb >= 1 && !bridge_text.is_empty() && acked)
    {
        let Ok(Some(m)) = tokio::time::timeout(Duration::from_millis(200), grx.recv()).await else {
            continue;
        };
        match &m.message {
            Message::HEARTBEAT(h) if m.header.system_id == 1 && m.header.component_id == 191 => {
                // the bridge's own component
                assert_eq!(h.mavtype, dialect::MavType::MAV_TYPE_ONBOARD_CONTROLLER);
                bridge_hb += 1;
            }
            Message::HEARTBEAT(h) if m.header.system_id == 1 => {
                assert_eq!(h.mavtype, dialect::MavType::MAV_TYPE_SURFACE_BOAT);
                vehicle_hb += 1;
                if vehicle_hb == 1 {
                    // the station asks the vehicle something, through the bridge
                    let ask = Message::COMMAND_LONG(dialect::COMMAND_LONG_DATA {
                        command: dialect::MavCmd::MAV_CMD_REQUEST_MESSAGE,
                        param1: 148.0, // AUTOPILOT_VERSION
                        target_system: 1,
                        target_component: 1,
                        ..Default::default()
                    });
                    gcs.send(250, 190, &ask).await;
                }
            }
            Message::STATUSTEXT(t) if m.header.component_id == 191 => {
                bridge_text.push(
                    String::from_utf8_lossy(&t.text[..])
                        .trim_end_matches('\0')
                        .to_string(),
                );
            }
            Message::COMMAND_ACK(ack)
                if ack.command == dialect::MavCmd::MAV_CMD_REQUEST_MESSAGE =>
            {
                acked = true;
            }
            _ => {}
        }
    }
    let o = bridge.await.unwrap();
    sitl.stop().await;
    assert!(vehicle_hb >= 2, "vehicle heartbeats routed to the station");
    assert!(bridge_hb >= 1, "the bridge's component beats");
    assert!(
        bridge_text.iter().any(|t| t.starts_with("bridge: ")),
        "the bridge's own STATUSTEXT: {bridge_text:?}"
    );
    assert!(
        acked,
        "the station's command reached the vehicle and its ack came back"
    );
    assert!(o.routed.0 > 0 && o.routed.1 > 0, "{:?}", o.routed);
    assert_arrived_clear(&o);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn upload_and_arrive_over_tcp_with_a_px4_style_request() {
    // the boat asks with MISSION_REQUEST_INT (as PX4 does) and serves TCP
    let mut opts = SitlOptions::loopback(SPEEDUP);
    opts.listen = "tcpin:127.0.0.1:0".into();
    opts.request_style = rescue_bridge::sitl::mission::RequestStyle::Int;
    let sitl = boat_with(opts).await;
    let o = run_bridge(args(
        format!("tcpout:{}", sitl.local_addr),
        Control::Mission,
        Until::Arrived,
    ))
    .await;
    sitl.stop().await.expect("sitl summary");
    assert_arrived_clear(&o);
}
