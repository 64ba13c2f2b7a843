//! Benchmarks of the bridge on loopback against the in-process simulated boat (`rescue sitl`):
//!
//! - `upload_100_waypoints`: MISSION_COUNT → 101 requests/items (home slot + 100 waypoints) →
//!   MISSION_ACK over UDP on 127.0.0.1, the boat asking with MISSION_REQUEST as ArduPilot does
//!   (target ≤ 100 ms median);
//! - the thruster-command loop's period at 20 Hz during a thruster-control run: mean and the
//!   p50/p99/max of |period − 50 ms| (printed after criterion's report).
//!
//! `cargo bench -p rescue-bridge --bench bridge`

use std::time::Duration;

use criterion::Criterion;
use rescue_bridge::cmd::bridge::{prepare_scenario, Args};
use rescue_bridge::gcs::harness::{start_sitl, SitlOptions};
use rescue_bridge::gcs::mission::{home_item, mission_items, waypoint_item};
use rescue_bridge::gcs::run::{drive, upload_mission};
use rescue_bridge::gcs::session::{Control, ThrusterOutput, Until};
use rescue_bridge::gcs::upload::UploadConfig;
use rescue_bridge::link::{Link, Message};
use rescue_bridge::sitl::boot::BootConfig;
use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;

const SCENE: &str = include_str!("../../scenarios/paper-table2.toml");

fn scenario() -> Scenario {
    Scenario::from_toml_str(SCENE, "paper-table2.toml").expect("scene")
}

fn bench_upload(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    // the benchmark measures the upload and the loop, not the boat's boot
    let mut opts = SitlOptions::loopback(1.0);
    opts.boot = BootConfig::quick();
    let home = opts.home;
    let (sitl, link, mut rx) = rt.block_on(async {
        let sitl = start_sitl(&scenario(), None, None, &opts)
            .await
            .expect("sitl");
        let (link, mut rx) = Link::open(&sitl.vehicle_address()).await.expect("link");
        // introduce ourselves and wait for the boat's heartbeat
        loop {
            link.send(255, 190, &heartbeat()).await;
            if let Ok(Some(m)) = tokio::time::timeout(Duration::from_millis(300), rx.recv()).await {
                if matches!(m.message, Message::HEARTBEAT(_)) {
                    break;
                }
            }
        }
        (sitl, link, rx)
    });
    let waypoints: Vec<_> = (0..100)
        .map(|i| waypoint_item(home.lat_e7() + 100 * i, home.lon_e7() + 50 * i))
        .collect();
    let items = mission_items(
        home_item(home.lat_e7(), home.lon_e7(), home.alt_m),
        &waypoints,
        true,
    );
    c.bench_function("upload_100_waypoints", |b| {
        b.iter_custom(|iters| {
            rt.block_on(async {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    while rx.try_recv().is_ok() {} // drop telemetry queued meanwhile
                    let (_, dt) = upload_mission(
                        &link,
                        &mut rx,
                        items.clone(),
                        (1, 1),
                        (255, 190),
                        UploadConfig::default(),
                    )
                    .await
                    .expect("upload");
                    total += dt;
                }
                total
            })
        })
    });
    rt.block_on(async {
        drop(link);
        sitl.stop().await;
    });
}

fn heartbeat() -> Message {
    use rescue_bridge::link::dialect::*;
    Message::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// Runs thruster control at 20 Hz against the boat and prints the period figures. The boat
/// runs on its own runtime thread, as it would in its own process.
fn thruster_loop_jitter() {
    let s = scenario();
    let (addr_tx, addr_rx) = std::sync::mpsc::channel();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let boat_scene = s.clone();
    let boat = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("boat runtime");
        rt.block_on(async move {
            let mut opts = SitlOptions::loopback(4.0);
            opts.boot = BootConfig::quick();
            let sitl = start_sitl(&boat_scene, None, None, &opts)
                .await
                .expect("sitl");
            addr_tx.send(sitl.vehicle_address()).expect("address");
            let _ = stop_rx.await;
            sitl.stop().await;
        })
    });
    let vehicle = addr_rx.recv().expect("boat address");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("bridge runtime");
    let args = Args {
        scenario: "paper-table2.toml".into(),
        vehicle,
        home: Some(SitlOptions::loopback(1.0).home),
        control: Control::Thrusters,
        gcs: None,
        until: Until::Arrived,
        timeout: 30.0,
        rate: 20.0,
        thruster_output: ThrusterOutput::ActuatorTarget,
        arrive_radius: 2.0,
        margin: 1.5,
        ais_margin: 1.0,
        summary: None,
        quiet: true,
        signing: Default::default(),
    };
    let p = prepare_scenario(&args, s, Some(VesselParams::otter())).expect("prepare");
    let out = rt
        .block_on(drive(p.session, &p.driver, None))
        .expect("drive");
    let _ = stop_tx.send(());
    let _ = boat.join();
    let p = out.period;
    println!(
        "thruster_loop_20hz: {} periods, {} commands, arrived {}, mean {:.3} ms, |period-50 ms| p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        p.count,
        out.report.thruster_commands,
        out.report.arrived,
        p.mean_s * 1e3,
        p.jitter_p50_s * 1e3,
        p.jitter_p99_s * 1e3,
        p.jitter_max_s * 1e3
    );
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(30)
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    bench_upload(&mut c);
    c.final_summary();
    thruster_loop_jitter();
}
