//! `rescue demo`: the paper's scene flown end to end in one process over loopback.
//!
//! Plans the scene (Qi & Ke, Table 2), starts the simulated boat of `rescue sitl` on
//! `127.0.0.1` (a port the OS picks), runs the bridge in mission control (the boat's autopilot
//! follows the uploaded waypoints in AUTO), then against a fresh boat in thruster control (the
//! bridge closes the loop itself: flow → T_d → allocation → fitting), and writes
//! `top.svg` (planned path, waypoints and both tracks over the obstacles' waterlines),
//! `distance.svg` (distance to the goal over time) and `summary.json` into `--out`.
//! Local frame NED: x north, y east, metres.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use plotters::prelude::*;
use rescue_core::scenario::Scenario;
use rescue_core::vessel::VesselParams;
use serde::Serialize;

use crate::cmd::bridge::{prepare_scenario, summary_text, Args as BridgeArgs};
use crate::gcs::harness::{start_sitl, SitlOptions};
use crate::gcs::plan::{MarginReport, PlannedPath};
use crate::gcs::run::{drive, Outcome};
use crate::gcs::session::{Control, ThrusterOutput, Until};
use crate::output::OutputDir;
use crate::plot;

/// The paper's scene, shipped in the binary so `rescue demo` runs from anywhere.
const PAPER_SCENE: &str = include_str!("../../../scenarios/paper-table2.toml");
/// The vessel the scene names (`../vessels/otter.toml`).
const PAPER_VESSEL: &str = include_str!("../../../vessels/otter.toml");

/// Arguments of `rescue demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Output directory (written all-or-nothing).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Simulated seconds per wall second for the boat (thruster control decides every 0.2 s of
    /// simulated time: keep `rate / speedup ≥ 5`).
    #[arg(long, default_value_t = 4.0)]
    pub speedup: f64,
    /// Thruster command rate of the thruster-control run, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub rate: f64,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// One run of the demo.
#[derive(Debug, Serialize)]
struct RunSummary<'a> {
    control: Control,
    /// The boat's own least clearance from the obstacles (its centre after every physics step
    /// of `rescue sitl`), m: the truth the bridge's `min_clearance_m` is measured against.
    boat_min_clearance_m: Option<f64>,
    #[serde(flatten)]
    outcome: &'a Outcome,
}

/// The demo's summary.json.
#[derive(Debug, Serialize)]
struct DemoSummary<'a> {
    scenario: &'a str,
    planned_length_m: f64,
    planned_points: usize,
    planned_min_clearance_m: f64,
    planning_time_s: f64,
    waypoints: Vec<[f64; 2]>,
    min_segment_clearance_m: f64,
    /// Where the mission run's legs keep D0 + margin, and where not.
    margin: MarginReport,
    speedup: f64,
    mission: RunSummary<'a>,
    thrusters: RunSummary<'a>,
    all_met: bool,
    wall_time_s: f64,
}

fn bridge_args(control: Control, rate: f64, quiet: bool) -> BridgeArgs {
    BridgeArgs {
        scenario: PathBuf::from("scenarios/paper-table2.toml"),
        vehicle: String::new(),
        home: Some(SitlOptions::loopback(1.0).home),
        control,
        gcs: None,
        until: Until::Arrived,
        timeout: 120.0,
        rate,
        thruster_output: ThrusterOutput::ActuatorTarget,
        arrive_radius: 2.0,
        margin: crate::gcs::waypoints::TRACKING_TOLERANCE_M,
        ais_margin: 1.0,
        summary: None,
        quiet,
        signing: Default::default(),
    }
}

/// One run: the plan, the mission's margin report, the bridge's outcome, the boat's own least
/// clearance.
type Flown = (PlannedPath, MarginReport, Outcome, Option<f64>);

/// One bridge run against a fresh in-process boat.
async fn fly(
    scenario: &Scenario,
    vessel: &VesselParams,
    args: &Args,
    control: Control,
) -> Result<Flown, String> {
    let mut b = bridge_args(control, args.rate, args.quiet);
    let prepared = prepare_scenario(&b, scenario.clone(), Some(vessel.clone()))?;
    let towards = prepared.planned.waypoints.first().copied();
    let sitl = start_sitl(
        scenario,
        Some(vessel.clone()),
        towards,
        &SitlOptions::loopback(args.speedup),
    )
    .await?;
    b.vehicle = sitl.vehicle_address();
    let mut driver = prepared.driver;
    driver.vehicle = b.vehicle.clone();
    if !args.quiet {
        eprintln!(
            "rescue demo: {} control against the simulated boat at {}",
            match control {
                Control::Mission => "mission",
                Control::Thrusters => "thruster",
            },
            sitl.local_addr
        );
    }
    let outcome = drive(prepared.session, &driver, None)
        .await
        .map_err(|e| e.to_string());
    let boat = sitl.stop().await;
    let outcome = outcome?;
    let margin = prepared
        .margin
        .lock()
        .map_or_else(|e| e.into_inner().clone(), |m| m.clone());
    println!("{}", summary_text(&b, &prepared.planned, &margin, &outcome));
    let truth = boat.and_then(|b| b.min_clearance);
    if let Some(c) = truth {
        println!("  boat          its own least clearance {c:.2} m (every physics step)");
    }
    Ok((prepared.planned, margin, outcome, truth))
}

/// Runs `rescue demo`.
pub fn run(args: Args) -> ExitCode {
    if !(args.speedup > 0.0 && args.speedup <= 50.0) {
        eprintln!(
            "rescue demo: --speedup {}: must be in (0, 50]",
            args.speedup
        );
        return ExitCode::from(super::EXIT_BAD_INPUT);
    }
    if !(args.rate >= 10.0 && args.rate <= 200.0) {
        eprintln!(
            "rescue demo: --rate {} Hz: must be within 10..=200",
            args.rate
        );
        return ExitCode::from(super::EXIT_BAD_INPUT);
    }
    let out = match OutputDir::create(&args.out) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("rescue demo: cannot create {}: {e}", args.out.display());
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let scenario = match Scenario::from_toml_str(PAPER_SCENE, "scenarios/paper-table2.toml") {
        Ok(s) => s,
        Err(e) => {
            eprintln!("rescue demo: {e}");
            return ExitCode::FAILURE;
        }
    };
    let vessel = match VesselParams::from_toml_str(PAPER_VESSEL, "vessels/otter.toml") {
        Ok(v) => v,
        Err(e) => {
            eprintln!("rescue demo: {e}");
            return ExitCode::FAILURE;
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("rescue demo: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let t0 = std::time::Instant::now();
    let runs = rt.block_on(async {
        let m = fly(&scenario, &vessel, &args, Control::Mission).await?;
        // let the first boat's socket close before the second one binds its own
        tokio::time::sleep(Duration::from_millis(50)).await;
        let t = fly(&scenario, &vessel, &args, Control::Thrusters).await?;
        Ok::<_, String>((m, t))
    });
    let ((planned, margin, mission, mission_truth), (_, _, thrusters, thrusters_truth)) = match runs
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rescue demo: {e}");
            return ExitCode::FAILURE;
        }
    };
    let all_met = mission.report.until_met && thrusters.report.until_met;
    let summary = DemoSummary {
        scenario: &scenario.name,
        planned_length_m: planned.plan.metrics.length,
        planned_points: planned.plan.points.len(),
        planned_min_clearance_m: planned.plan.metrics.min_clearance,
        planning_time_s: planned.plan.metrics.planning_time_s,
        waypoints: planned.waypoints.iter().map(|p| [p.x, p.y]).collect(),
        min_segment_clearance_m: planned.min_segment_clearance,
        margin,
        speedup: args.speedup,
        mission: RunSummary {
            control: Control::Mission,
            boat_min_clearance_m: mission_truth,
            outcome: &mission,
        },
        thrusters: RunSummary {
            control: Control::Thrusters,
            boat_min_clearance_m: thrusters_truth,
            outcome: &thrusters,
        },
        all_met,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    let written = (|| -> Result<PathBuf, String> {
        let top = top_view(&scenario, &planned, &mission, &thrusters)?;
        out.write("top.svg", top).map_err(|e| e.to_string())?;
        let dist = distance_plot(&scenario, &mission, &thrusters)?;
        out.write("distance.svg", dist).map_err(|e| e.to_string())?;
        let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
        out.write("summary.json", json).map_err(|e| e.to_string())?;
        out.commit().map_err(|e| e.to_string())
    })();
    match written {
        Ok(dir) => println!(
            "rescue demo: {} in {:.1} s; wrote {}/top.svg, distance.svg, summary.json",
            if all_met {
                "both runs reached the goal"
            } else {
                "NOT all runs reached the goal"
            },
            t0.elapsed().as_secs_f64(),
            dir.display()
        ),
        Err(e) => {
            eprintln!("rescue demo: cannot write {}: {e}", args.out.display());
            return ExitCode::FAILURE;
        }
    }
    if all_met {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn plot_err(e: impl std::fmt::Display) -> String {
    format!("plot: {e}")
}

/// Top view (x north up, y east right): obstacle waterlines, planned path, waypoints, tracks.
fn top_view(
    scenario: &Scenario,
    planned: &PlannedPath,
    mission: &Outcome,
    thrusters: &Outcome,
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (s, g) = (scenario.start_vec(), scenario.goal_vec());
        let (mut lo, mut hi) = ([s.x.min(g.x), s.y.min(g.y)], [s.x.max(g.x), s.y.max(g.y)]);
        for o in scenario.superquadrics() {
            lo = [
                lo[0].min(o.center.x - o.axes.x),
                lo[1].min(o.center.y - o.axes.y),
            ];
            hi = [
                hi[0].max(o.center.x + o.axes.x),
                hi[1].max(o.center.y + o.axes.y),
            ];
        }
        let pad = 3.0;
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * pad;
        let (x0, y0) = (lo[0] - pad, lo[1] - pad);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{}: planned vs flown (NED, m)", scenario.name),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            // horizontal axis east (y), vertical axis north (x)
            .build_cartesian_2d(y0..y0 + span, x0..x0 + span)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("east y (m)")
            .y_desc("north x (m)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(plot_err)?;
        for (i, o) in scenario.superquadrics().iter().enumerate() {
            if let Some(e) = o.cross_section(0.0) {
                let pts: Vec<(f64, f64)> = e.outline(120).iter().map(|p| (p[1], p[0])).collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        pts.clone(),
                        RGBColor(200, 200, 200).mix(0.6),
                    )))
                    .map_err(plot_err)?;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        pts,
                        BLACK.stroke_width(1),
                    )))
                    .map_err(plot_err)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{i}"),
                        (o.center.y, o.center.x),
                        ("sans-serif", 12),
                    )))
                    .map_err(plot_err)?;
            }
        }
        let path: Vec<(f64, f64)> = planned.plan.points.iter().map(|p| (p.y, p.x)).collect();
        chart
            .draw_series(LineSeries::new(path, BLUE.stroke_width(2)))
            .map_err(plot_err)?
            .label("planned (flow field)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        let mut wps: Vec<(f64, f64)> = vec![(s.y, s.x)];
        wps.extend(planned.waypoints.iter().map(|p| (p.y, p.x)));
        chart
            .draw_series(LineSeries::new(wps.clone(), BLUE.mix(0.5).stroke_width(1)))
            .map_err(plot_err)?;
        chart
            .draw_series(wps.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
            .map_err(plot_err)?
            .label(format!("waypoints ({})", planned.waypoints.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
        for (o, color, name) in [
            (mission, RGBColor(220, 120, 0), "mission control (AUTO)"),
            (thrusters, RGBColor(0, 150, 60), "thruster control (bridge)"),
        ] {
            let track: Vec<(f64, f64)> = o.track.iter().map(|t| (t.y, t.x)).collect();
            chart
                .draw_series(LineSeries::new(track, color.stroke_width(2)))
                .map_err(plot_err)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .draw_series([
                Cross::new((s.y, s.x), 6, BLACK.stroke_width(2)),
                Cross::new((g.y, g.x), 6, RED.stroke_width(2)),
            ])
            .map_err(plot_err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Distance to the goal over the bridge's clock for both runs.
fn distance_plot(
    scenario: &Scenario,
    mission: &Outcome,
    thrusters: &Outcome,
) -> Result<String, String> {
    let g = scenario.goal_vec();
    let series = |o: &Outcome| -> Vec<(f64, f64)> {
        let t0 = o.track.first().map_or(0.0, |t| t.t_s);
        o.track
            .iter()
            .map(|t| (t.t_s - t0, (t.x - g.x).hypot(t.y - g.y)))
            .collect()
    };
    plot::line_chart(
        "distance to the goal (wall clock of the bridge)",
        "t (s)",
        "distance (m)",
        &[
            plot::Series {
                label: "mission control",
                points: series(mission),
                color: RGBColor(220, 120, 0),
                steps: false,
            },
            plot::Series {
                label: "thruster control",
                points: series(thrusters),
                color: RGBColor(0, 150, 60),
                steps: false,
            },
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gcs::plan::plan_waypoints;
    use crate::gcs::session::TrackPoint;
    use crate::gcs::waypoints::DecimateConfig;

    fn outcome(track: Vec<TrackPoint>) -> Outcome {
        Outcome {
            report: Default::default(),
            track,
            plan: None,
            mission_waypoints: Vec::new(),
            events: Vec::new(),
            vehicle_link: Default::default(),
            bad_packets: 0,
            routed: (0, 0),
            period: Default::default(),
            elapsed_s: 0.0,
        }
    }

    #[test]
    fn figures_draw_obstacles_paths_and_tracks() {
        let s = Scenario::from_toml_str(PAPER_SCENE, "paper-table2.toml").unwrap();
        let planned = plan_waypoints(&s, &DecimateConfig::default()).unwrap();
        let track: Vec<TrackPoint> = planned
            .plan
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| TrackPoint {
                t_s: i as f64 * 0.1,
                vehicle_t_s: i as f64 * 0.1,
                x: p.x,
                y: p.y,
                psi: 0.0,
            })
            .collect();
        let (m, t) = (outcome(track.clone()), outcome(track));
        let top = top_view(&s, &planned, &m, &t).unwrap();
        assert!(top.starts_with("<svg") && top.contains("polyline"));
        assert!(top.contains("mission control (AUTO)") && top.contains("waypoints ("));
        // one outline per obstacle, with its index as a label
        assert!(top.matches("<polygon").count() >= s.obstacles.len());
        let d = distance_plot(&s, &m, &t).unwrap();
        assert!(d.contains("thruster control"));
    }
}
