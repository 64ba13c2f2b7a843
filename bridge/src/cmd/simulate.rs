//! `rescue simulate`: plan, then fly the modelled boat along the flow (guidance, QP allocation,
//! constant-thrust fitting, 3-DOF dynamics) and write the run's files.
//!
//! The run drives [`Simulation::step`] with a fixed communication step `--dt` (default 0.1 s)
//! from `t = 0` with no current and no disturbance, exactly as the FMU is driven by a master
//! with the same step: the two produce the same trajectory.
//!
//! Files in `--out` (default `out/simulate`, replaced as a whole when the run completes):
//! - `trajectory.csv`: `t, x, y, psi, u, v, r, clearance` at every communication step
//!   (s, m, m, rad, m/s, m/s, rad/s, m);
//! - `thrust.csv`: one row per slot `ΔT` (the controller's decisions): `t`, `T_d` (`Td_X` N,
//!   `Td_Y` N, `Td_N` N·m), the continuous allocation `tau_cont_<thruster>` (N) and the fitted
//!   `tau_fit_<thruster>` (N);
//! - `switching-law.json` and `switching-law.txt`: per thruster `ΔT`, `N`, `F̂`, `γ`, the switches
//!   `(t, F)` and the per-arc impulse errors of the law that was flown (the online quantiser) and
//!   of the paper's offline fit (eqs 15-40) of the same ideal profile, each also as the paper's
//!   `S = {...}` (eq 57);
//! - `summary.json`: reached, time, min clearance of the actual track, max cross-track error
//!   from the planned path, max impulse error, switches, energy `∫|F|dt`;
//! - `trajectory.svg` (obstacles, planned path, actual track) and `thrust-fit.svg` (the paper's
//!   Fig 12 per thruster: the ideal thrust as a curve, the fitted levels as bars).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plotters::prelude::*;
use rescue_core::fitting::{evaluate_law, fit_thrust, paper_form, LevelGrid, ThrustFit};
use rescue_core::guidance::{distance_to_polyline, GuidanceLaw};
use rescue_core::planner::plan;
use rescue_core::scenario::Scenario;
use rescue_core::sim::{SimConfig, SimInputs, Simulation, SlotRecord};
use rescue_core::vessel::VesselParams;
use rescue_core::Vec3;
use serde::Serialize;

use crate::output::OutputDir;
use crate::plot::{self, Marker, Track};

/// Arguments of `rescue simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML). Its `vessel` key, if any, is a vessel file relative to it.
    pub scenario: PathBuf,
    /// Vessel file (TOML), overriding the scenario's (default: the Otter, vessels/otter.toml).
    #[arg(long)]
    pub vessel: Option<PathBuf>,
    /// Guidance: "flow" follows the artificial fluid's velocity at the boat, "los" follows the
    /// planned path by line of sight.
    #[arg(long, default_value = "flow", value_parser = parse_law)]
    pub control: GuidanceLaw,
    /// Communication step, s: the run is driven by steps of this length (as an FMU master would).
    #[arg(long, default_value_t = 0.1)]
    pub dt: f64,
    /// Thrust levels N per direction (default 10).
    #[arg(long)]
    pub levels: Option<u32>,
    /// Shortest switching interval ΔT, s (default 0.2; a whole multiple of 0.02 s).
    #[arg(long)]
    pub slot: Option<f64>,
    /// Impulse compensation threshold γ, N·s (default F̂ΔT/(2N) per thruster).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Give up after this simulated time, s (default 60 s + 4 × straight distance / speed).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Output directory, replaced as a whole when the run completes.
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
    /// Test only: switch the safety layer off (shows what it prevents).
    #[arg(long, hide = true)]
    pub no_safety: bool,
    /// Test only: fly a constant desired force `X,Y,N` (N, N, N·m) instead of the guidance,
    /// starting towards the goal (drives the boat at whatever lies in between).
    #[arg(long, hide = true, value_parser = parse_force)]
    pub open_loop: Option<Force>,
}

/// A generalized force `[X N, Y N, N N·m]` from `X,Y,N`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force(pub [f64; 3]);

fn parse_force(s: &str) -> Result<Force, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, n] if v.iter().all(|f| f.is_finite()) => Ok(Force([x, y, n])),
        _ => Err(format!("expected three finite numbers X,Y,N, got {s:?}")),
    }
}

fn parse_law(s: &str) -> Result<GuidanceLaw, String> {
    s.parse().map_err(|e: rescue_core::Error| e.to_string())
}

/// The vessel of a run: `--vessel`, else the scenario's `vessel` key (relative to the scenario
/// file), else the Otter.
pub fn resolve_vessel(
    scenario_path: &Path,
    scenario: &Scenario,
    vessel: Option<&Path>,
) -> Result<VesselParams, String> {
    let path = match (vessel, &scenario.vessel) {
        (Some(v), _) => v.to_path_buf(),
        (None, Some(rel)) => scenario_path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(rel),
        (None, None) => return Ok(VesselParams::otter()),
    };
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{origin}: {e}"))?;
    VesselParams::from_toml_str(&text, &origin).map_err(|e| e.to_string())
}

/// One row of `trajectory.csv`.
#[derive(Debug, Clone, Copy)]
struct Row {
    t: f64,
    eta: [f64; 3],
    nu: [f64; 3],
    clearance: f64,
}

/// The run, ready to be written.
#[derive(Debug)]
struct Run {
    scenario: Scenario,
    config: SimConfig,
    rows: Vec<Row>,
    slots: Vec<SlotRecord>,
    planned: Vec<Vec3>,
    reached: bool,
    collided: bool,
    safety_interventions: u64,
    replans: u64,
    end_time: f64,
    switch_counts: Vec<u64>,
    grids: Vec<LevelGrid>,
}

/// Builds the configuration from the arguments.
fn configure(args: &Args) -> Result<SimConfig, String> {
    let scenario = super::plan::load_scenario(&args.scenario, None, None, None, None)?;
    let vessel = resolve_vessel(&args.scenario, &scenario, args.vessel.as_deref())?;
    let origin = args.scenario.display().to_string();
    let mut cfg = SimConfig::new(scenario, vessel).map_err(|e| format!("{origin}: {e}"))?;
    cfg.guidance.law = args.control;
    if let Some(n) = args.levels {
        cfg.fitting.levels = n;
    }
    if let Some(s) = args.slot {
        cfg.fitting.slot = s;
    }
    if args.gamma.is_some() {
        cfg.fitting.gamma = args.gamma;
    }
    if let Some(t) = args.time_limit {
        cfg.time_limit = t;
    }
    cfg.safety.enabled = !args.no_safety;
    cfg.open_loop = args.open_loop.map(|f| f.0);
    cfg.validate().map_err(|e| e.to_string())?;
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(format!(
            "--dt must be a positive number of seconds, got {}",
            args.dt
        ));
    }
    Ok(cfg)
}

/// Runs the simulation with communication step `h` until arrival or the time limit.
fn simulate(cfg: SimConfig, h: f64) -> Result<Run, String> {
    let scenario = cfg.scenario.clone();
    let mut sim = Simulation::new(cfg.clone()).map_err(|e| e.to_string())?;
    let planned: Vec<Vec3> = if sim.planned_path().is_empty() {
        plan(sim.flow(), scenario.start_vec()).points
    } else {
        sim.planned_path()
            .iter()
            .map(|p| Vec3::new(p[0], p[1], 0.0))
            .collect()
    };
    let o = sim.outputs();
    let mut rows = vec![Row {
        t: 0.0,
        eta: o.state.eta,
        nu: o.state.nu,
        clearance: o.clearance,
    }];
    let mut slots = Vec::new();
    let inputs = SimInputs::default();
    let mut o = o;
    let mut k: u64 = 0;
    // Contact is terminal: the boat rests where it touched, the run ends there.
    while !o.arrived && !o.collided && sim.time() < cfg.time_limit - 1e-9 {
        o = sim
            .step_logged(h, &inputs, Some(&mut slots))
            .map_err(|e| e.to_string())?;
        k += 1;
        rows.push(Row {
            t: k as f64 * h,
            eta: o.state.eta,
            nu: o.state.nu,
            clearance: o.clearance,
        });
    }
    Ok(Run {
        scenario,
        config: cfg,
        rows,
        slots,
        planned,
        reached: o.arrived && !o.collided,
        collided: o.collided,
        safety_interventions: o.safety_interventions,
        replans: o.replans,
        end_time: sim.time(),
        switch_counts: sim.quantizer().switch_counts().to_vec(),
        grids: sim.quantizer().grids().to_vec(),
    })
}

#[derive(Debug, Serialize)]
struct Summary {
    reached: bool,
    collided: bool,
    safety_interventions: u64,
    replans: u64,
    time_s: f64,
    min_clearance: f64,
    max_cross_track: f64,
    max_impulse_error: f64,
    max_running_impulse_error: f64,
    switches: u64,
    energy: f64,
    control: GuidanceLaw,
    vessel: String,
    communication_step_s: f64,
    slot_s: f64,
    levels: u32,
}

#[derive(Debug, Serialize)]
struct ArcJson {
    t0: f64,
    t1: f64,
    sign: i8,
    ideal_ns: f64,
    fitted_ns: f64,
    error_ns: f64,
    compensations: u32,
    within_gamma: bool,
}

#[derive(Debug, Serialize)]
struct LawJson {
    switches: Vec<[f64; 2]>,
    arcs: Vec<ArcJson>,
    max_arc_error_ns: f64,
    within_gamma: bool,
    energy_ns: f64,
    s: String,
}

#[derive(Debug, Serialize)]
struct ThrusterLawJson {
    label: String,
    full_scale_n: f64,
    levels: u32,
    min_level: i32,
    max_level: i32,
    slot_s: f64,
    gamma_ns: f64,
    max_running_error_ns: f64,
    applied: LawJson,
    offline_fit: LawJson,
}

#[derive(Debug, Serialize)]
struct SwitchingLawJson {
    start: [f64; 3],
    goal: [f64; 3],
    note: &'static str,
    thrusters: Vec<ThrusterLawJson>,
}

fn law_json(f: &ThrustFit, start: [f64; 3], goal: [f64; 3]) -> LawJson {
    let sw = f.switches();
    LawJson {
        switches: sw.iter().map(|s| [s.time, s.force]).collect(),
        arcs: f
            .arcs
            .iter()
            .map(|a| ArcJson {
                t0: f.t0 + a.start_slot as f64 * f.slot,
                t1: f.t0 + a.end_slot as f64 * f.slot,
                sign: a.sign,
                ideal_ns: a.ideal_impulse,
                fitted_ns: a.fitted_impulse,
                error_ns: a.impulse_error,
                compensations: a.compensations,
                within_gamma: a.within_gamma,
            })
            .collect(),
        max_arc_error_ns: f.max_impulse_error(),
        within_gamma: f.within_gamma(),
        energy_ns: f.energy(),
        s: paper_form(start, goal, &sw),
    }
}

/// The applied and offline laws of each thruster.
fn laws(run: &Run) -> Result<Vec<(ThrustFit, ThrustFit, f64)>, String> {
    let slot = run.config.fitting.slot;
    let n = run.grids.len();
    (0..n)
        .map(|i| {
            let grid = &run.grids[i];
            let gamma = run.config.fitting.gamma_for(grid);
            let ideal: Vec<f64> = run.slots.iter().map(|s| s.thrust_cont[i] * slot).collect();
            let levels: Vec<i32> = run.slots.iter().map(|s| s.levels[i]).collect();
            let applied =
                evaluate_law(&ideal, &levels, grid, slot, 0.0, gamma).map_err(|e| e.to_string())?;
            let offline = fit_thrust(&ideal, grid, slot, 0.0, gamma).map_err(|e| e.to_string())?;
            let running = run
                .slots
                .iter()
                .map(|s| s.impulse_error[i].abs())
                .fold(0.0, f64::max);
            Ok((applied, offline, running))
        })
        .collect()
}

/// `thrust.csv`: one row per slot `ΔT` (`t`, `T_d`, `tau_cont_<label>`, `tau_fit_<label>`), for a
/// static or a moving run.
pub(super) fn thrust_csv(labels: &[String], slots: &[SlotRecord]) -> String {
    let mut csv = String::from("t,Td_X,Td_Y,Td_N");
    for l in labels {
        let _ = write!(csv, ",tau_cont_{l}");
    }
    for l in labels {
        let _ = write!(csv, ",tau_fit_{l}");
    }
    csv.push('\n');
    for s in slots {
        let _ = write!(csv, "{},{},{},{}", s.time, s.td[0], s.td[1], s.td[2]);
        for v in &s.thrust_cont {
            let _ = write!(csv, ",{v}");
        }
        for v in &s.thrust {
            let _ = write!(csv, ",{v}");
        }
        csv.push('\n');
    }
    csv
}

/// The thrusters' labels as CSV column suffixes.
pub(super) fn thruster_labels(vessel: &rescue_core::vessel::VesselParams) -> Vec<String> {
    vessel
        .thrusters
        .thrusters
        .iter()
        .map(|t| t.label.replace([',', ' '], "_"))
        .collect()
}

fn write_run(out: &OutputDir, run: &Run) -> Result<Summary, String> {
    let io = |e: std::io::Error| format!("{}: {e}", out.path().display());
    let labels = thruster_labels(&run.config.vessel);

    let mut csv = String::from("t,x,y,psi,u,v,r,clearance\n");
    for r in &run.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            r.t, r.eta[0], r.eta[1], r.eta[2], r.nu[0], r.nu[1], r.nu[2], r.clearance
        );
    }
    out.write("trajectory.csv", csv).map_err(io)?;

    out.write("thrust.csv", thrust_csv(&labels, &run.slots))
        .map_err(io)?;

    let start = run.scenario.start_vec();
    let goal = run.scenario.goal_vec();
    let (start, goal) = ([start.x, start.y, start.z], [goal.x, goal.y, goal.z]);
    let laws = laws(run)?;
    let mut thrusters = Vec::new();
    let mut text = String::new();
    for (i, (applied, offline, running)) in laws.iter().enumerate() {
        let g = &run.grids[i];
        let label = run.config.vessel.thrusters.thrusters[i].label.clone();
        let tl = ThrusterLawJson {
            label: label.clone(),
            full_scale_n: g.full_scale,
            levels: g.levels,
            min_level: g.min_level,
            max_level: g.max_level,
            slot_s: run.config.fitting.slot,
            gamma_ns: applied.gamma,
            max_running_error_ns: *running,
            applied: law_json(applied, start, goal),
            offline_fit: law_json(offline, start, goal),
        };
        let _ = writeln!(
            text,
            "thruster {i} ({label}): ΔT = {} s, N = {}, F̂ = {} N, γ = {:.4} N·s",
            run.config.fitting.slot, g.levels, g.full_scale, applied.gamma
        );
        let _ = writeln!(text, "  flown (online quantiser):  {}", tl.applied.s);
        let _ = writeln!(text, "  offline fit (eqs 15-40):   {}\n", tl.offline_fit.s);
        thrusters.push(tl);
    }
    let law = SwitchingLawJson {
        start,
        goal,
        note: "times in s, forces in N, impulses in N·s; 'applied' is the law flown (online error-diffusion quantiser), 'offline_fit' the paper's impulse-compensation fit (eqs 15-40) of the same ideal thrust profile; S as eq 57 with slot multiples of ΔT",
        thrusters,
    };
    out.write(
        "switching-law.json",
        serde_json::to_string_pretty(&law).map_err(|e| e.to_string())?,
    )
    .map_err(io)?;
    out.write("switching-law.txt", text).map_err(io)?;

    let planned2: Vec<[f64; 2]> = run.planned.iter().map(|p| [p.x, p.y]).collect();
    let slot = run.config.fitting.slot;
    let end = run.end_time;
    let energy: f64 = run
        .slots
        .iter()
        .map(|s| {
            let dur = (end - s.time).clamp(0.0, slot);
            s.thrust.iter().map(|f| f.abs()).sum::<f64>() * dur
        })
        .sum();
    let summary = Summary {
        reached: run.reached,
        collided: run.collided,
        safety_interventions: run.safety_interventions,
        replans: run.replans,
        time_s: run.end_time,
        min_clearance: run
            .rows
            .iter()
            .map(|r| r.clearance)
            .fold(f64::INFINITY, f64::min),
        max_cross_track: run
            .rows
            .iter()
            .map(|r| distance_to_polyline(&planned2, [r.eta[0], r.eta[1]]))
            .fold(0.0, f64::max),
        max_impulse_error: laws
            .iter()
            .map(|(a, _, _)| a.max_impulse_error())
            .fold(0.0, f64::max),
        max_running_impulse_error: laws.iter().map(|l| l.2).fold(0.0, f64::max),
        switches: run.switch_counts.iter().sum(),
        energy,
        control: run.config.guidance.law,
        vessel: run.config.vessel.name.clone(),
        communication_step_s: if run.rows.len() > 1 {
            run.rows[1].t
        } else {
            0.0
        },
        slot_s: slot,
        levels: run.config.fitting.levels,
    };
    out.write(
        "summary.json",
        serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?,
    )
    .map_err(io)?;

    let track: Vec<Vec3> = run
        .rows
        .iter()
        .map(|r| Vec3::new(r.eta[0], r.eta[1], 0.0))
        .collect();
    let obstacles = run.scenario.superquadrics();
    let title = format!(
        "{}: {} in {:.1} s, min clearance {:.2} m",
        if run.scenario.name.is_empty() {
            "simulate"
        } else {
            &run.scenario.name
        },
        if run.reached {
            "reached"
        } else {
            "NOT reached"
        },
        run.end_time,
        summary.min_clearance
    );
    let tracks = [
        Track {
            label: "planned path",
            points: &run.planned,
            color: plot::COLORS[0],
            width: 1,
        },
        Track {
            label: "actual track",
            points: &track,
            color: plot::COLORS[1],
            width: 2,
        },
    ];
    let markers = [
        Marker {
            label: "start",
            at: run.scenario.start_vec(),
            color: plot::COLORS[2],
        },
        Marker {
            label: "goal",
            at: run.scenario.goal_vec(),
            color: plot::COLORS[3],
        },
    ];
    let svg = plot::top_view(&title, &obstacles, &tracks, &markers)?;
    out.write("trajectory.svg", svg).map_err(io)?;
    out.write("thrust-fit.svg", thrust_fit_svg(run)?)
        .map_err(io)?;
    Ok(summary)
}

fn perr(e: impl std::fmt::Display) -> String {
    format!("plot: {e}")
}

/// The paper's Fig 12 per thruster: the ideal (continuous, allocated) thrust as a red curve and
/// the fitted levels as blue bars, one panel per thruster.
fn thrust_fit_svg(run: &Run) -> Result<String, String> {
    let n = run.grids.len();
    let slot = run.config.fitting.slot;
    let (w, ph) = (1000u32, 260u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, ph * n as u32 + 40)).into_drawing_area();
        root.fill(&WHITE).map_err(perr)?;
        let root = root
            .titled(
                "Constant-thrust fitting (Fig 12): ideal thrust (red), fitted levels (blue)",
                ("sans-serif", 18),
            )
            .map_err(perr)?;
        let panels = root.split_evenly((n.max(1), 1));
        let t_end = run.slots.last().map_or(slot, |s| s.time + slot);
        for (i, area) in panels.iter().enumerate().take(n) {
            let g = &run.grids[i];
            let (lo, hi) = g.range();
            let label = &run.config.vessel.thrusters.thrusters[i].label;
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!(
                        "thruster {i} ({label}): levels {}..{} × {:.2} N",
                        g.min_level,
                        g.max_level,
                        g.quantum()
                    ),
                    ("sans-serif", 14),
                )
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..t_end, (lo * 1.08 - 1.0)..(hi * 1.08 + 1.0))
                .map_err(perr)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc("thrust (N)")
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(perr)?;
            let blue = RGBColor(60, 110, 200);
            chart
                .draw_series(run.slots.iter().filter(|s| s.thrust[i] != 0.0).map(|s| {
                    Rectangle::new(
                        [(s.time, 0.0), (s.time + slot, s.thrust[i])],
                        blue.mix(0.55).filled(),
                    )
                }))
                .map_err(perr)?;
            let mut curve = Vec::with_capacity(2 * run.slots.len());
            for s in &run.slots {
                curve.push((s.time, s.thrust_cont[i]));
                curve.push((s.time + slot, s.thrust_cont[i]));
            }
            chart
                .draw_series(LineSeries::new(curve, RED.stroke_width(2)))
                .map_err(perr)?;
        }
        root.present().map_err(perr)?;
    }
    Ok(svg)
}

/// Runs `rescue simulate`: exit 0 when the boat reached the goal without touching an obstacle,
/// 1 when it did not (the files are written all the same), 2 on bad input (nothing written).
pub fn run(args: Args) -> ExitCode {
    let cfg = match configure(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rescue simulate: {e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    if super::simulate_moving::is_moving(&cfg.scenario) {
        return super::simulate_moving::run(&args, cfg);
    }
    let run = match simulate(cfg, args.dt) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rescue simulate: {}: {e}", args.scenario.display());
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let result = OutputDir::create(&args.out)
        .map_err(|e| format!("{}: {e}", args.out.display()))
        .and_then(|out| {
            let s = write_run(&out, &run)?;
            let dir = out
                .commit()
                .map_err(|e| format!("{}: {e}", args.out.display()))?;
            Ok((s, dir))
        });
    match result {
        Ok((s, dir)) => {
            println!(
                "{}: {} in {:.1} s ({:?} guidance, {}), min clearance {:.3} m, max cross-track {:.3} m, {} safety interventions, {} re-plans, {} switches, max arc impulse error {:.3} N·s, energy {:.0} N·s",
                args.scenario.display(),
                if s.reached { "reached" } else { "NOT reached" },
                s.time_s,
                s.control,
                s.vessel,
                s.min_clearance,
                s.max_cross_track,
                s.safety_interventions,
                s.replans,
                s.switches,
                s.max_impulse_error,
                s.energy
            );
            if s.collided {
                println!(
                    "the boat touched an obstacle and rests there (clearance {:.3} m): not reached",
                    s.min_clearance
                );
            }
            super::wrote(
                &mut std::io::stdout(),
                &dir,
                "trajectory.csv, thrust.csv, switching-law.json, switching-law.txt, summary.json, trajectory.svg, thrust-fit.svg",
                s.reached && !s.collided,
            )
        }
        Err(e) => {
            eprintln!("rescue simulate: {e}");
            ExitCode::from(super::EXIT_BAD_INPUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
        p
    }

    const SCENE: &str = "name = \"one rock\"\nstart = [0.0, 0.0, 0.0]\ngoal = [20.0, 0.3, 0.0]\nvessel = \"boats/otter.toml\"\n[[obstacles]]\nshape = \"sphere\"\ncenter = [10.0, 0.0, 0.0]\naxes = [3.0, 3.0, 3.0]\nexponents = [1.0, 1.0, 1.0]\n";

    fn args(scenario: PathBuf, out: PathBuf) -> Args {
        Args {
            scenario,
            vessel: None,
            control: GuidanceLaw::Flow,
            dt: 0.1,
            levels: None,
            slot: None,
            gamma: None,
            time_limit: None,
            out,
            no_safety: false,
            open_loop: None,
        }
    }

    #[test]
    fn writes_every_file_and_matches_a_direct_run() {
        let tmp = tempfile::tempdir().unwrap();
        write(
            tmp.path(),
            "boats/otter.toml",
            rescue_core::vessel::OTTER_TOML,
        );
        let sc = write(tmp.path(), "scenes/rock.toml", SCENE);
        // The vessel key is relative to the scenario file.
        assert!(configure(&args(sc.clone(), tmp.path().join("o"))).is_err());
        let sc = write(tmp.path(), "rock.toml", SCENE);
        let out = tmp.path().join("out/sim");
        let code = run(args(sc.clone(), out.clone()));
        assert_eq!(code, ExitCode::SUCCESS);
        for f in [
            "trajectory.csv",
            "thrust.csv",
            "switching-law.json",
            "switching-law.txt",
            "summary.json",
            "trajectory.svg",
            "thrust-fit.svg",
        ] {
            assert!(out.join(f).exists(), "{f}");
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["reached"], true);
        assert!(summary["min_clearance"].as_f64().unwrap() > 0.0);
        assert!(summary["switches"].as_u64().unwrap() > 0);
        // The trajectory equals a direct drive of the core with h = 0.1.
        let cfg = configure(&args(sc, out.clone())).unwrap();
        let mut sim = Simulation::new(cfg).unwrap();
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().skip(1).collect();
        for (k, line) in lines.iter().enumerate().skip(1).take(150) {
            let o = sim.step(0.1, &SimInputs::default()).unwrap();
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            assert!((v[0] - k as f64 * 0.1).abs() < 1e-9);
            assert!((v[1] - o.state.eta[0]).abs() < 1e-12 && (v[2] - o.state.eta[1]).abs() < 1e-12);
        }
        let law: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("switching-law.json")).unwrap())
                .unwrap();
        let s = law["thrusters"][0]["applied"]["s"].as_str().unwrap();
        assert!(s.starts_with("S = {[0, 0, 0]; [20, 0.3, 0]; ("), "{s}");
        let header = std::fs::read_to_string(out.join("thrust.csv")).unwrap();
        assert!(header.starts_with(
            "t,Td_X,Td_Y,Td_N,tau_cont_centre,tau_cont_port,tau_cont_starboard,tau_fit_centre"
        ));
    }

    #[test]
    fn contact_is_terminal_and_the_safety_layer_prevents_it() {
        let tmp = tempfile::tempdir().unwrap();
        write(
            tmp.path(),
            "boats/otter.toml",
            rescue_core::vessel::OTTER_TOML,
        );
        let sc = write(tmp.path(), "rock.toml", SCENE);
        let summary = |out: &Path| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap()
        };
        let last_row = |out: &Path| -> Vec<f64> {
            let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
            let line = csv.lines().last().unwrap().to_string();
            line.split(',').map(|x| x.parse().unwrap()).collect()
        };
        // Full thrust at the rock (surface 7 m ahead) with the layer off: contact, exit 1, the
        // boat at rest on the surface.
        let out = tmp.path().join("off");
        let mut a = args(sc.clone(), out.clone());
        a.no_safety = true;
        a.open_loop = Some(parse_force("359.1,0,0").unwrap());
        a.time_limit = Some(30.0);
        assert_eq!(run(a), ExitCode::from(1));
        let s = summary(&out);
        assert_eq!(s["collided"], true);
        assert_eq!(s["reached"], false);
        let r = last_row(&out);
        assert!(
            r[7].abs() < 1e-3,
            "rests at the surface: clearance {}",
            r[7]
        );
        assert!((r[1] - 7.0).abs() < 1e-2 && r[4] == 0.0, "{r:?}");
        assert!(s["min_clearance"].as_f64().unwrap() > -1e-3);
        // The same with the layer on: it brakes outside the D0/2 band and counts it.
        let out = tmp.path().join("on");
        let mut a = args(sc, out.clone());
        a.open_loop = Some(parse_force("359.1,0,0").unwrap());
        a.time_limit = Some(30.0);
        assert_eq!(run(a), ExitCode::from(1), "not reached: it stopped");
        let s = summary(&out);
        assert_eq!(s["collided"], false);
        assert!(s["safety_interventions"].as_u64().unwrap() >= 1);
        assert!(s["min_clearance"].as_f64().unwrap() >= 0.25, "{s}");
        assert!(parse_force("1,2").is_err() && parse_force("1,x,3").is_err());
    }

    #[test]
    fn bad_input_writes_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let sc = write(tmp.path(), "rock.toml", SCENE);
        let out = tmp.path().join("out");
        // The scenario's vessel file is missing.
        assert_eq!(
            run(args(sc.clone(), out.clone())),
            ExitCode::from(super::super::EXIT_BAD_INPUT)
        );
        assert!(!out.exists());
        let mut a = args(sc, out.clone());
        a.vessel = Some(write(
            tmp.path(),
            "v.toml",
            &rescue_core::vessel::OTTER_TOML.replace("d11 = 77.55", "d11 = -1"),
        ));
        let e = configure(&a).unwrap_err();
        assert!(e.contains("v.toml") && e.contains("d11"), "{e}");
        a.vessel = None;
        write(
            tmp.path(),
            "boats/otter.toml",
            rescue_core::vessel::OTTER_TOML,
        );
        a.dt = 0.0;
        assert!(configure(&a).unwrap_err().contains("--dt"));
        assert_eq!(run(a), ExitCode::from(super::super::EXIT_BAD_INPUT));
        assert!(!out.exists());
    }
}
