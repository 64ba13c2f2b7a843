//! `rescue plan`: plan a path through a scenario and write `path.json`, `path.csv`, `path.svg`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use rescue_core::flow::FlowField;
use rescue_core::metrics::point_clearances;
use rescue_core::planner::{plan, Plan};
use rescue_core::scenario::{FieldKind, Mode, Scenario};
use rescue_core::Vec3;
use serde::Serialize;

use crate::gcs::plan::{mission_from_plan, plan_for_autopilot, MarginReport, PlannedPath};
use crate::gcs::waypoints::DecimateConfig;
use crate::output::OutputDir;
use crate::plot::{self, Marker, Track};

/// Arguments of `rescue plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML): start, goal, `[planner]` settings, `[[obstacles]]`.
    pub scenario: PathBuf,
    /// Override the start, "X,Y,Z" in metres (NED: x north, y east, z down).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_point)]
    pub start: Option<[f64; 3]>,
    /// Override the goal, "X,Y,Z" in metres (NED).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_point)]
    pub goal: Option<[f64; 3]>,
    /// Planning space: "surface" keeps the boat at z = 0 (default: the scenario's, else surface);
    /// "3d" plans in space like the paper's figures.
    #[arg(long, value_parser = parse_mode)]
    pub mode: Option<Mode>,
    /// Field reading: "paper" (h = D*/D0) or "ifds" (h = F, published IFDS).
    #[arg(long, value_parser = parse_field)]
    pub field: Option<FieldKind>,
    /// Output directory, replaced as a whole when the run succeeds.
    #[arg(long, default_value = "out/plan")]
    pub out: PathBuf,
    /// The autopilot's tracking tolerance for the mission `rescue bridge` would upload, m
    /// (as `rescue bridge --margin`): `path.json` gets its waypoints, planned with the
    /// obstacles inflated by it, and where its legs keep D0 plus this from the obstacles
    /// (surface mode, a plan that reaches the goal).
    #[arg(long, default_value_t = crate::gcs::waypoints::TRACKING_TOLERANCE_M)]
    pub margin: f64,
}

/// Parses "X,Y,Z" (metres).
pub fn parse_point(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z (three numbers), got {s:?}"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|e| format!("{p:?} is not a number: {e}"))?;
        if !o.is_finite() {
            return Err(format!("{p:?} is not finite"));
        }
    }
    Ok(out)
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse().map_err(|e: rescue_core::Error| e.to_string())
}

fn parse_field(s: &str) -> Result<FieldKind, String> {
    s.parse().map_err(|e: rescue_core::Error| e.to_string())
}

/// A stall as written to `path.json`.
#[derive(Debug, Serialize)]
struct StallJson {
    at: [f64; 3],
    reason: String,
    /// The obstacles (indices into the scenario's list) enclosing the start or the goal when
    /// no D0-clear path exists; empty otherwise.
    enclosing: Vec<usize>,
}

/// The mission of a plan in `path.json`.
#[derive(Debug, Serialize)]
struct MissionJson {
    /// Waypoints, start left out, goal last (NED m).
    waypoints: Vec<[f64; 2]>,
    /// Per leg (leg k ends at waypoint k): whether it keeps D0 + margin, its certified bound.
    legs: Vec<LegJson>,
    /// Where the margin holds and where not.
    margin: MarginReport,
}

/// One leg of the mission in `path.json`.
#[derive(Debug, Serialize)]
struct LegJson {
    holds: bool,
    bound: f64,
    path_min: f64,
}

/// `path.json`.
#[derive(Debug, Serialize)]
struct PathJson {
    reached: bool,
    stall: Option<StallJson>,
    steps: usize,
    length: f64,
    smoothness: f64,
    min_clearance: f64,
    mean_clearance: f64,
    planning_time_s: f64,
    escapes: usize,
    /// The mission `rescue bridge` would upload (surface mode, goal reached).
    mission: Option<MissionJson>,
    mode: Mode,
    field: FieldKind,
    start: [f64; 3],
    goal: [f64; 3],
    points: Vec<[f64; 3]>,
}

/// Reads and validates a scenario file, with the command-line overrides applied.
pub fn load_scenario(
    path: &std::path::Path,
    start: Option<[f64; 3]>,
    goal: Option<[f64; 3]>,
    mode: Option<Mode>,
    field: Option<FieldKind>,
) -> Result<Scenario, String> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{origin}: {e}"))?;
    let mut s = Scenario::from_toml_str(&text, &origin).map_err(|e| e.to_string())?;
    if let Some(p) = start {
        s.start = p;
    }
    if let Some(g) = goal {
        s.goal = g;
    }
    if let Some(m) = mode {
        s.planner.mode = m;
    }
    if let Some(f) = field {
        s.planner.field = f;
    }
    s.validate().map_err(|e| format!("{origin}: {e}"))?;
    Ok(s)
}

fn arr(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Writes `path.json`, `path.csv` and `path.svg` for a plan (and its mission) into `out`.
pub fn write_plan(
    out: &OutputDir,
    s: &Scenario,
    p: &Plan,
    mission: Option<&PlannedPath>,
) -> Result<(), String> {
    let obstacles = s.superquadrics();
    let json = PathJson {
        reached: p.reached,
        stall: p.stall.as_ref().map(|st| StallJson {
            at: arr(&st.at),
            reason: st.reason.clone(),
            enclosing: st.enclosing.clone(),
        }),
        steps: p.metrics.steps,
        length: p.metrics.length,
        smoothness: p.metrics.smoothness,
        min_clearance: p.metrics.min_clearance,
        mean_clearance: p.metrics.mean_clearance,
        planning_time_s: p.metrics.planning_time_s,
        escapes: p.escapes,
        mission: mission.map(|m| MissionJson {
            waypoints: m.waypoints.iter().map(|w| [w.x, w.y]).collect(),
            legs: m
                .decimation
                .legs
                .iter()
                .map(|l| LegJson {
                    holds: l.holds,
                    bound: l.bound,
                    path_min: l.path_min,
                })
                .collect(),
            margin: m.margin.clone(),
        }),
        mode: s.planner.mode,
        field: s.planner.field,
        start: arr(&s.start_vec()),
        goal: arr(&s.goal_vec()),
        points: p.points.iter().map(arr).collect(),
    };
    let io = |e: std::io::Error| format!("{}: {e}", out.path().display());
    out.write(
        "path.json",
        serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )
    .map_err(io)?;
    let mut csv = String::from("x,y,z,clearance\n");
    for (x, c) in p.points.iter().zip(point_clearances(&p.points, &obstacles)) {
        let _ = writeln!(csv, "{},{},{},{}", x.x, x.y, x.z, c);
    }
    out.write("path.csv", csv).map_err(io)?;
    let title = format!(
        "{}: {} ({:?}/{:?}), {:.1} m",
        if s.name.is_empty() { "plan" } else { &s.name },
        if p.reached { "reached" } else { "not reached" },
        s.planner.mode,
        s.planner.field,
        p.metrics.length
    );
    let track = [Track {
        label: "planned path",
        points: &p.points,
        color: plot::COLORS[0],
        width: 2,
    }];
    let mut markers = vec![
        Marker {
            label: "start",
            at: s.start_vec(),
            color: plot::COLORS[2],
        },
        Marker {
            label: "goal",
            at: s.goal_vec(),
            color: plot::COLORS[1],
        },
    ];
    if let Some(st) = &p.stall {
        markers.push(Marker {
            label: "stall",
            at: st.at,
            color: plot::COLORS[4],
        });
    }
    let mut svg = plot::top_view(&title, &obstacles, &track, &markers)?;
    if s.planner.mode == Mode::ThreeD {
        // Side view beside the top view: two SVGs nested in one document.
        let side = plot::side_view("side view", &obstacles, &track)?;
        svg = combine_vertical(&svg, 760, 760, &side, 900, 420);
    }
    out.write("path.svg", svg).map_err(io)?;
    Ok(())
}

/// Stacks two SVG documents vertically in one.
fn combine_vertical(a: &str, aw: u32, ah: u32, b: &str, bw: u32, bh: u32) -> String {
    let strip = |s: &str| {
        s.trim_start_matches(|c| c != '<').replacen(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>",
            "",
            1,
        )
    };
    let w = aw.max(bw);
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{}\">\n<g>{}</g>\n<g transform=\"translate(0,{ah})\">{}</g>\n</svg>\n",
        ah + bh,
        strip(a),
        strip(b)
    )
}

/// Runs `rescue plan`: exit 0 when reached, 1 when not (stall reported), 2 on bad input.
pub fn run(args: Args) -> ExitCode {
    let s = match load_scenario(&args.scenario, args.start, args.goal, args.mode, args.field) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("rescue plan: {e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let field = match FlowField::from_scenario(&s) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("rescue plan: {}: {e}", args.scenario.display());
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    if !(args.margin >= 0.0 && args.margin.is_finite()) {
        eprintln!("rescue plan: --margin {}: must be ≥ 0", args.margin);
        return ExitCode::from(super::EXIT_BAD_INPUT);
    }
    let p = plan(&field, s.start_vec());
    let mission = (p.reached && s.planner.mode == Mode::Surface).then(|| {
        let cfg = DecimateConfig {
            margin: args.margin,
            ..Default::default()
        };
        let (wide, planned_d0) = plan_for_autopilot(&s, &field, args.margin);
        let mut m = mission_from_plan(&s, field.clone(), wide, &cfg);
        m.margin.planned_d0_m = planned_d0;
        m
    });
    let result = OutputDir::create(&args.out)
        .map_err(|e| format!("{}: {e}", args.out.display()))
        .and_then(|out| {
            write_plan(&out, &s, &p, mission.as_ref())?;
            out.commit()
                .map_err(|e| format!("{}: {e}", args.out.display()))
        });
    match result {
        Ok(dir) => {
            // A closed stdout (`| head`) must not turn into a panic.
            let mut stdout = std::io::stdout().lock();
            let _ = writeln!(
                stdout,
                "{}: {} in {} steps, length {:.2} m, smoothness {:.4}, min clearance {:.3} m, mean clearance {:.3} m, planned in {:.3} ms",
                args.scenario.display(),
                if p.reached { "reached" } else { "NOT reached" },
                p.metrics.steps,
                p.metrics.length,
                p.metrics.smoothness,
                p.metrics.min_clearance,
                p.metrics.mean_clearance,
                p.metrics.planning_time_s * 1e3
            );
            if let Some(m) = &mission {
                let _ = writeln!(
                    stdout,
                    "mission: {} waypoints; {}",
                    m.waypoints.len(),
                    m.margin.text()
                );
            }
            if let Some(st) = &p.stall {
                let _ = writeln!(
                    stdout,
                    "stall at ({:.3}, {:.3}, {:.3}): {}",
                    st.at.x, st.at.y, st.at.z, st.reason
                );
            }
            super::wrote(
                &mut stdout,
                &dir,
                "path.json, path.csv, path.svg",
                p.reached,
            )
        }
        Err(e) => {
            eprintln!("rescue plan: {e}");
            ExitCode::from(super::EXIT_BAD_INPUT)
        }
    }
}
