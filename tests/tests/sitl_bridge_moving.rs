//! Scripted moving-harbour runs: `rescue sitl`'s boat with a moving scenario (its traffic, the
//! drifting person and the current simulated, published as AIS_VESSEL and the person's
//! AIS-SART) and `rescue bridge` (the traffic and the target from that AIS, re-planned online)
//! in this process over UDP on 127.0.0.1 (ports chosen by the OS), the boat booting as strictly
//! as an ArduPilot Rover SITL and sped up.
//!
//! Judged from the boat's own truth (`sitl::harbour`): the boat came within the scenario's goal
//! tolerance of the drifting person (the bridge estimates them from the AIS-SART's reports, a
//! minute apart, and meets them only where its stated error bound leaves room: see
//! `gcs::moving`), or of a fixed goal (below the autopilot's WP_RADIUS: in GUIDED the bridge
//! steers past it and holds the boat once there), never within D0 of any
//! vessel's hull at any instant (a lower bound over each 0.01 s physics step, both moving) nor
//! of an obstacle, no collision. The times the bridge gives the beacon's reports are checked
//! against the sitl's (within the error the bridge assumes of them).
//! Both controls: thruster control (the moving pilot's path flown by `gcs::track`) and mission
//! control (GUIDED, SET_POSITION_TARGET_GLOBAL_INT at ≥ 2 Hz of vehicle time, no mission):
//! head-on, crossing from starboard, overtaking and the harbour mouth, each in both.

use std::path::PathBuf;

use rescue_bridge::cmd::bridge::{load_scenario, prepare, Args};
use rescue_bridge::gcs::harness::{start_sitl, SitlOptions};
use rescue_bridge::gcs::run::drive;
use rescue_bridge::gcs::session::{Control, ThrusterOutput, Until};

/// Simulated seconds per wall second: GUIDED targets every 50 ms of wall time are 2.5 Hz of
/// vehicle time at 8×; thruster control decides every 0.2 s of vehicle time, at most 4×.
fn speedup(control: Control) -> f64 {
    match control {
        Control::Mission => 8.0,
        Control::Thrusters => 4.0,
    }
}

/// The bridge's arrive radius (a target at rest; the scenario's goal tolerance counts for the
/// drifting person and the scenario's goal), m.
const ARRIVE: f64 = 2.0;

fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}"))
}

fn args(scenario: PathBuf, vehicle: String, control: Control) -> Args {
    Args {
        scenario,
        vehicle,
        home: Some(SitlOptions::loopback(1.0).home),
        control,
        gcs: None,
        until: Until::Arrived,
        timeout: 240.0,
        rate: 20.0,
        thruster_output: ThrusterOutput::Auto,
        arrive_radius: ARRIVE,
        margin: rescue_bridge::gcs::waypoints::TRACKING_TOLERANCE_M,
        ais_margin: 1.0,
        summary: None,
        quiet: true,
        signing: Default::default(),
    }
}

async fn fly(name: &str, control: Control) {
    let path = scenario_path(name);
    let scenario = load_scenario(&path).expect("scenario");
    let d0 = scenario.planner.d0;
    let k = speedup(control);
    let sitl = start_sitl(&scenario, None, None, &SitlOptions::loopback(k))
        .await
        .expect("sitl starts");
    let p = prepare(&args(path, sitl.vehicle_address(), control)).expect("prepare");
    let o = drive(p.session, &p.driver, None).await.expect("drive");
    let s = sitl.stop().await.expect("sitl summary");
    let r = &o.report;
    let m = r.moving.clone().expect("a moving run");
    let truth = s.harbour.expect("the boat's harbour");
    let vessel = truth.min_vessel_clearance.unwrap_or(f64::INFINITY);
    let person = truth.min_target_distance.expect("distance to the person");
    let stat = s.min_clearance.unwrap_or(f64::INFINITY);
    // the drifting person and the fixed goal alike: the scenario's goal tolerance (not the
    // bridge's arrive radius, which is larger)
    let within = scenario.planner.goal_tolerance;
    assert!(within < ARRIVE);
    let arrived_at = o
        .events
        .iter()
        .find(|e| e.text.starts_with("arrived"))
        .map(|e| e.text.clone());
    println!(
        "{name} {control:?}: until met {}, arrived at {:.1} s (bridge), truth: closest to the \
         person/goal {person:.2} m, least distance to a vessel {vessel:.2} m, to an obstacle \
         {stat:.2} m, collision {:?}; AIS {} reports, {} tracks dropped, {} re-plans ({} \
         blocked, {} waiting for the beacon, {} meetings missed), {} GUIDED targets, {} thruster commands, sim \
         {:.1} s; beacon reports timed {:.3?} s, sent at {:.3?} s; {arrived_at:?}",
        r.until_met,
        r.arrival_time_s.unwrap_or(f64::NAN),
        s.collision,
        m.ais_reports,
        m.tracks_dropped,
        m.replans,
        m.blocked,
        m.waits,
        m.missed_meetings,
        m.guided_targets,
        r.thruster_commands,
        s.sim_time,
        m.person_fixes_s,
        truth.sart_reports_s,
    );
    for e in o.events.iter().filter(|e| {
        e.text.starts_with("waiting")
            || e.text.starts_with("meeting")
            || e.text.starts_with("arrived")
    }) {
        println!("  {:.1} s: {}", e.t_s, e.text);
    }
    assert!(r.until_met && r.arrived, "{r:#?}\nevents {:#?}", o.events);
    assert_eq!(s.collision, None, "{:#?}", o.events);
    assert!(
        person <= within,
        "closest to the person/goal {person:.3} m > {within} m"
    );
    // each beacon report as the bridge timed it, against when the sitl sent it
    for &(f, dt) in &m.person_fixes_s {
        let sent = truth
            .sart_reports_s
            .iter()
            .copied()
            .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
            .expect("the sitl sent the beacon's reports");
        assert!(
            (f - sent).abs() <= dt,
            "beacon report timed {f:.3} s, sent at {sent:.3} s: off by more than its {dt:.3} s"
        );
    }
    assert!(
        vessel >= d0,
        "came to {vessel:.3} m of a vessel (D0 = {d0} m)"
    );
    assert!(
        stat >= d0,
        "came to {stat:.3} m of an obstacle (D0 = {d0} m)"
    );
    assert!(m.ais_reports > 0 && m.ais_refused == 0, "{m:?}");
    match control {
        Control::Mission => {
            assert_eq!(r.mission_items, 0, "no mission in a moving run");
            let driving = o
                .events
                .iter()
                .find(|e| e.text.starts_with("GUIDED"))
                .expect("steered in GUIDED")
                .t_s;
            let vehicle_s = (r.arrival_time_s.unwrap() - driving) * k;
            assert!(
                m.guided_targets as f64 >= 2.0 * vehicle_s,
                "{} targets in {vehicle_s:.1} s of vehicle time",
                m.guided_targets
            );
        }
        Control::Thrusters => assert!(r.thruster_commands > 0),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn head_on_in_mission_control() {
    fly("moving-head-on.toml", Control::Mission).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn head_on_in_thruster_control() {
    fly("moving-head-on.toml", Control::Thrusters).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn harbour_mouth_in_mission_control() {
    fly("moving-harbour-mouth.toml", Control::Mission).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn harbour_mouth_in_thruster_control() {
    fly("moving-harbour-mouth.toml", Control::Thrusters).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crossing_from_starboard_in_mission_control() {
    fly("moving-crossing-starboard.toml", Control::Mission).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crossing_from_starboard_in_thruster_control() {
    fly("moving-crossing-starboard.toml", Control::Thrusters).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overtaking_in_mission_control() {
    fly("moving-overtaking.toml", Control::Mission).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overtaking_in_thruster_control() {
    fly("moving-overtaking.toml", Control::Thrusters).await;
}
