//! Figures 2-11: A* with its closed and open nodes, ant colony paths and best-fitness curves,
//! and our paths through the Table 2 scene (3-D and top views, the trap pocket, λ0, starts).

use std::fmt::Write as _;

use indicatif::ProgressBar;
use rescue_core::baselines::{
    aco_plan, astar_plan, AcoConfig, CellSceneSpec, GridParams, Heuristic,
};
use rescue_core::flow::FieldOptions;
use rescue_core::metrics::path_metrics;
use rescue_core::obstacle::Superquadric;
use rescue_core::scenario::{Mode, PlannerConfig, Scenario};
use rescue_core::Vec3;

use super::draw::{oblique_view, plot_err, top_view, Layer, Series, Window, PALETTE};
use super::report::Report;
use super::table1::{grid_params, Run};
use super::table1_planner;
use super::timing::{median_time, Repeats};
use super::{Options, ReproduceError};
use crate::output::OutputDir;
use crate::plot;

/// Progress-bar steps taken by [`all`].
pub const STAGES: u64 = 7;

/// The paper's scene (Table 2), shipped in `scenarios/`.
pub const TABLE2: (&str, &str) = (
    "scenarios/paper-table2.toml",
    include_str!("../../../scenarios/paper-table2.toml"),
);

/// The scenes of Figs 9-11 (other starts), shipped in `scenarios/`.
pub const STARTS: [(&str, &str); 3] = [
    (
        "scenarios/paper-start-12-0.toml",
        include_str!("../../../scenarios/paper-start-12-0.toml"),
    ),
    (
        "scenarios/paper-start-0-10.toml",
        include_str!("../../../scenarios/paper-start-0-10.toml"),
    ),
    (
        "scenarios/paper-start-36-m2.toml",
        include_str!("../../../scenarios/paper-start-36-m2.toml"),
    ),
];

/// Loads a shipped scenario.
pub fn scenario((origin, text): (&str, &str)) -> Result<Scenario, ReproduceError> {
    Ok(Scenario::from_toml_str(text, origin)?)
}

fn v(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn repeats(opts: &Options) -> Repeats {
    if opts.quick {
        Repeats::QUICK
    } else {
        Repeats::REPORT
    }
}

/// Our planner's whole call with the default field options (exact, no culling).
pub fn ours(
    obstacles: &[Superquadric],
    start: Vec3,
    goal: Vec3,
    cfg: &PlannerConfig,
    rep: Repeats,
) -> Result<Run, ReproduceError> {
    Ok(super::table1::ours(
        obstacles,
        start,
        goal,
        cfg,
        &FieldOptions::default(),
        rep,
    )?)
}

/// A row of a figure's path table.
fn path_row(s: &mut String, name: &str, r: &Run) {
    let m = r.metrics.unwrap_or_default();
    let height = r.path.iter().map(|p| -p.z).fold(0.0f64, f64::max);
    let _ = writeln!(
        s,
        "| {name} | {} | {} | {:.2} | {:.3} | {:.3} | {:.2} | {:.3} |",
        if r.found { "yes" } else { "no" },
        m.steps.max(r.path.len().saturating_sub(1)),
        m.length,
        m.smoothness,
        m.min_clearance,
        height,
        r.time_s * 1e3,
    );
}

const PATH_TABLE: &str = "| path | reached | steps | length m | smoothness Σk² | min clearance m | max height above water m | planning time ms |\n|---|---|---:|---:|---:|---:|---:|---:|\n";

/// Window of the Table 2 scene.
fn table2_window() -> Window {
    Window {
        x_min: -3.0,
        x_max: 43.0,
        y_min: -5.0,
        y_max: 45.0,
    }
}

/// Height of the 3-D views, m above water.
const HEIGHT: f64 = 14.0;

/// Draws Figs 2-11 into `report` and `out`.
pub fn all(
    opts: &Options,
    report: &mut Report,
    out: &OutputDir,
    bar: &ProgressBar,
) -> Result<(), ReproduceError> {
    bar.set_message("Fig 2: A* closed and open nodes");
    let t = std::time::Instant::now();
    fig2(opts, report, out)?;
    report.stage("Fig 2", t.elapsed().as_secs_f64());
    bar.inc(1);
    bar.set_message("Figs 3-5: ant colony");
    let t = std::time::Instant::now();
    figs3to5(opts, report, out)?;
    report.stage("Figs 3-5", t.elapsed().as_secs_f64());
    bar.inc(1);
    let table2 = scenario(TABLE2)?;
    bar.set_message("Fig 6: Table 2 scene");
    let t = std::time::Instant::now();
    fig6(opts, &table2, report, out)?;
    report.stage("Fig 6", t.elapsed().as_secs_f64());
    bar.inc(1);
    bar.set_message("Fig 7: trap pocket");
    let t = std::time::Instant::now();
    fig7(opts, &table2, report, out)?;
    report.stage("Fig 7", t.elapsed().as_secs_f64());
    bar.inc(1);
    bar.set_message("Fig 8: saturation");
    let t = std::time::Instant::now();
    fig8(opts, &table2, report, out)?;
    report.stage("Fig 8", t.elapsed().as_secs_f64());
    bar.inc(1);
    bar.set_message("Figs 9-11: other starts");
    let t = std::time::Instant::now();
    figs9to11(opts, report, out)?;
    report.stage("Figs 9-11", t.elapsed().as_secs_f64());
    bar.inc(2);
    Ok(())
}

fn fig2(opts: &Options, report: &mut Report, out: &OutputDir) -> Result<(), ReproduceError> {
    let count = 200;
    let scene = CellSceneSpec {
        cell: opts.cell,
        ..CellSceneSpec::table1(count, 0)
    }
    .draw()?;
    let (start, goal) = super::table1::ends();
    let params = grid_params(opts.astar_cell, opts.d0);
    let (grid, r) = astar_plan(&scene.obstacles, &start, &goal, &params, Heuristic::Octile)?;
    let o = super::table1::ours(
        &scene.obstacles,
        start,
        goal,
        &table1_planner(opts.d0, opts.step),
        &FieldOptions {
            cull_radius: opts.cull,
            ..FieldOptions::default()
        },
        Repeats::QUICK,
    )?;
    let pos = |ids: &[usize]| ids.iter().map(|i| grid.position(*i)).collect::<Vec<_>>();
    let layers = vec![
        Layer::Dots {
            label: "obstacle (blocked) nodes".into(),
            points: pos(&grid.blocked_nodes()),
            color: RGBColor(0, 0, 0),
            radius: 2,
        },
        Layer::Dots {
            label: format!("closed nodes ({})", r.closed.len()),
            points: pos(&r.closed),
            color: RGBColor(220, 40, 40),
            radius: 2,
        },
        Layer::Dots {
            label: format!("open nodes ({})", r.open.len()),
            points: pos(&r.open),
            color: RGBColor(60, 190, 60),
            radius: 2,
        },
        Layer::Line {
            label: format!("A* path ({:.2} m)", r.cost),
            points: r.path.clone(),
            color: RGBColor(0, 140, 0),
            width: 2,
        },
        Layer::Line {
            label: format!("ours ({:.2} m)", o.length()),
            points: o.path.clone(),
            color: PALETTE[1],
            width: 1,
        },
        Layer::Marks {
            points: vec![start, goal],
        },
    ];
    let svg = top_view(
        "Fig 2: A* with closed and open nodes, 200 obstacle nodes",
        Window::around(&[start, goal], 1.5),
        &[],
        &layers,
    )?;
    let mut s = String::from("## Fig 2: A* path with its closed and open nodes\n\n");
    let _ = writeln!(
        s,
        "200 obstacle nodes (seed 0, obstacle cell {} m), A* grid {} m, D0 = {} m: black = \
         blocked nodes, red = closed, green = open, green line = A* path; blue = our path on \
         the same scene for comparison. A* closed {} and left {} open of {} nodes.\n",
        opts.cell,
        opts.astar_cell,
        opts.d0,
        r.closed.len(),
        r.open.len(),
        grid.len()
    );
    s.push_str(&report.figure(
        out,
        "fig02_astar_nodes.svg",
        &svg,
        "Fig 2: A* closed (red) and open (green) nodes, 200 obstacle nodes",
    )?);
    report.section(s);
    Ok(())
}

fn plot_series(v: &[Series]) -> Vec<plot::Series<'_>> {
    v.iter()
        .map(|c| plot::Series {
            label: &c.label,
            points: c
                .points
                .iter()
                .copied()
                .filter(|p| p.1.is_finite())
                .collect(),
            color: c.color,
            steps: false,
        })
        .collect()
}

fn figs3to5(opts: &Options, report: &mut Report, out: &OutputDir) -> Result<(), ReproduceError> {
    let table2 = scenario(TABLE2)?;
    let obstacles = table2.superquadrics();
    // The paper's Fig 3 ends, (0, 20, 0) → (19, 2, 0), on the Table 2 scene's waterline.
    let (start, goal) = (Vec3::new(0.0, 20.0, 0.0), Vec3::new(19.0, 2.0, 0.0));
    let cell = if opts.quick { 1.0 } else { 0.5 };
    let d0 = table2.planner.d0;
    let params = GridParams {
        min: Vec3::new(-2.0, -2.0, 0.0),
        max: Vec3::new(42.0, 42.0, 0.0),
        cell,
        d0,
        three_d: false,
    };
    let ants: &[usize] = if opts.quick { &[5, 20] } else { &[5, 20, 60] };
    let iterations = if opts.quick { 15 } else { 60 };
    let rep = repeats(opts);
    let mut layers = Vec::new();
    let mut curves_it = Vec::new();
    let mut curves_best = Vec::new();
    let mut s = String::from("## Figs 3-5: ant colony paths and best-fitness curves\n\n");
    let _ = writeln!(
        s,
        "Table 2 scene at the waterline (surface, z = 0), from (0, 20, 0) to (19, 2, 0) as in \
         the paper's Fig 3; ant colony grid {cell} m, obstacles grown by D0 = {d0} m, {iterations} \
         iterations, α = 1, β = 4, ρ = 0.3, Q = 10, seed 1. Fitness = path length (m, smaller is \
         better). Fig 4 shows the best ant of each iteration, Fig 5 the best so far.\n"
    );
    s.push_str(PATH_TABLE);
    for (k, &n) in ants.iter().enumerate() {
        let cfg = AcoConfig {
            ants: n,
            iterations,
            seed: 1,
            ..AcoConfig::default()
        };
        let t = median_time(
            rep,
            || (),
            |_| aco_plan(&obstacles, &start, &goal, &params, &cfg),
        );
        let (_, r) = t.value?;
        let found = r.status.found();
        let run = Run {
            found,
            time_s: t.median_s,
            metrics: found.then(|| path_metrics(&r.path, &obstacles)),
            path: r.path.clone(),
        };
        path_row(&mut s, &format!("ant colony, {n} ants"), &run);
        let color = PALETTE[(k + 2) % PALETTE.len()];
        layers.push(Layer::Line {
            label: format!("{n} ants ({:.2} m)", r.cost),
            points: r.path,
            color,
            width: 2,
        });
        let series = |y: &[f64]| {
            y.iter()
                .enumerate()
                .map(|(i, v)| ((i + 1) as f64, *v))
                .collect::<Vec<_>>()
        };
        curves_it.push(Series {
            label: format!("{n} ants"),
            points: series(&r.iteration_best),
            whiskers: None,
            color,
            markers: false,
        });
        curves_best.push(Series {
            label: format!("{n} ants"),
            points: series(&r.best_so_far),
            whiskers: None,
            color,
            markers: false,
        });
    }
    let cfg = PlannerConfig {
        mode: Mode::Surface,
        ..table2.planner.clone()
    };
    let o = ours(&obstacles, start, goal, &cfg, rep)?;
    path_row(&mut s, "ours (surface)", &o);
    layers.push(Layer::Line {
        label: format!("ours ({:.2} m)", o.length()),
        points: o.path.clone(),
        color: PALETTE[0],
        width: 2,
    });
    layers.push(Layer::Marks {
        points: vec![start, goal],
    });
    s.push('\n');
    let w = Window {
        x_min: -2.0,
        x_max: 24.0,
        y_min: -3.0,
        y_max: 26.0,
    };
    let svg = top_view(
        "Fig 3: ant colony paths (0,20,0) → (19,2,0)",
        w,
        &obstacles,
        &layers,
    )?;
    s.push_str(&report.figure(
        out,
        "fig03_aco_paths.svg",
        &svg,
        &format!("Fig 3: ant colony paths for several ant counts ({cell} m grid) and ours"),
    )?);
    for (title, file, caption, curves) in [
        (
            "Fig 4: best fitness of each iteration",
            "fig04_aco_iteration_best.svg",
            "Fig 4: best individual fitness (path length) of each iteration, per ant count",
            &curves_it,
        ),
        (
            "Fig 5: best fitness so far",
            "fig05_aco_best_so_far.svg",
            "Fig 5: best fitness found so far, per ant count",
            &curves_best,
        ),
    ] {
        let svg = plot::line_chart(title, "iteration", "path length, m", &plot_series(curves))
            .map_err(plot_err(title))?;
        s.push_str(&report.figure(out, file, &svg, caption)?);
    }
    report.section(s);
    Ok(())
}

/// Our path in the scenario's mode and (except with `--quick`: 3-D planning takes seconds) in
/// the other mode.
fn both_modes(opts: &Options, cfg: &PlannerConfig) -> Vec<(String, PlannerConfig)> {
    let mut v = vec![(mode_name(cfg.mode).to_string(), cfg.clone())];
    if opts.quick {
        return v;
    }
    let other = match cfg.mode {
        Mode::Surface => Mode::ThreeD,
        Mode::ThreeD => Mode::Surface,
    };
    v.push((
        mode_name(other).to_string(),
        PlannerConfig {
            mode: other,
            ..cfg.clone()
        },
    ));
    v
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Surface => "surface",
        Mode::ThreeD => "3-D",
    }
}

/// Top and oblique views of several paths through a scene, with the path table.
#[allow(clippy::too_many_arguments)]
fn scene_figure(
    report: &mut Report,
    out: &OutputDir,
    stem: &str,
    title: &str,
    obstacles: &[Superquadric],
    runs: &[(String, Run)],
    marks: Vec<Vec3>,
    s: &mut String,
) -> Result<(), ReproduceError> {
    s.push_str(PATH_TABLE);
    for (name, r) in runs {
        path_row(s, name, r);
    }
    s.push('\n');
    let tracks: Vec<plot::Track<'_>> = runs
        .iter()
        .enumerate()
        .map(|(k, (name, r))| plot::Track {
            label: name,
            points: &r.path,
            color: PALETTE[k % PALETTE.len()],
            width: 2,
        })
        .collect();
    let labels = ["start", "goal"];
    let markers: Vec<plot::Marker<'_>> = marks
        .iter()
        .enumerate()
        .map(|(k, p)| plot::Marker {
            label: labels.get(k).copied().unwrap_or(""),
            at: *p,
            color: RGBColor(0, 0, 0),
        })
        .collect();
    let top_title = format!("{title}: top view");
    let svg =
        plot::top_view(&top_title, obstacles, &tracks, &markers).map_err(plot_err(&top_title))?;
    s.push_str(&report.figure(
        out,
        &format!("{stem}_top.svg"),
        &svg,
        &format!("{title}, top view (waterline sections, obstacles numbered from 0)"),
    )?);
    let paths: Vec<(String, Vec<Vec3>, RGBColor)> = runs
        .iter()
        .enumerate()
        .map(|(k, (name, r))| (name.clone(), r.path.clone(), PALETTE[k % PALETTE.len()]))
        .collect();
    let svg = oblique_view(
        &format!("{title}: 3-D view"),
        table2_window(),
        HEIGHT,
        obstacles,
        &paths,
    )?;
    s.push_str(&report.figure(
        out,
        &format!("{stem}_3d.svg"),
        &svg,
        &format!("{title}, 3-D view (above-water halves of the obstacles, height −z up)"),
    )?);
    Ok(())
}

fn fig6(
    opts: &Options,
    sc: &Scenario,
    report: &mut Report,
    out: &OutputDir,
) -> Result<(), ReproduceError> {
    let obstacles = sc.superquadrics();
    let (start, goal) = (v(sc.start), v(sc.goal));
    let mut runs = Vec::new();
    for (name, cfg) in both_modes(opts, &sc.planner) {
        runs.push((
            format!("ours, {name}"),
            ours(&obstacles, start, goal, &cfg, repeats(opts))?,
        ));
    }
    let mut s = String::from("## Fig 6: our path through the Table 2 scene from (0, 0, 0)\n\n");
    let _ = writeln!(
        s,
        "`{}` (ρ0 = σ0 = {}, D0 = {} m, λ0 = {}, Δt = {} s), goal (40, 40, 0); the scenario's \
         mode ({}){}. No grid is involved.\n",
        TABLE2.0,
        sc.planner.rho0,
        sc.planner.d0,
        sc.planner.lambda0,
        sc.planner.step,
        mode_name(sc.planner.mode),
        if opts.quick {
            ""
        } else {
            " and the other mode"
        },
    );
    scene_figure(
        report,
        out,
        "fig06_table2",
        "Fig 6: planned path from (0,0,0)",
        &obstacles,
        &runs,
        vec![start, goal],
        &mut s,
    )?;
    report.section(s);
    Ok(())
}

/// Start of Fig 7: beside the notch where obstacles 3 and 7 of Table 2 overlap at the waterline,
/// with the goal straight across obstacle 3.
pub const TRAP_START: [f64; 3] = [18.4, 24.5, 0.0];

fn fig7(
    opts: &Options,
    sc: &Scenario,
    report: &mut Report,
    out: &OutputDir,
) -> Result<(), ReproduceError> {
    let obstacles = sc.superquadrics();
    let (start, goal) = (v(TRAP_START), v(sc.goal));
    let cell = if opts.quick { 1.0 } else { 0.5 };
    let d0 = sc.planner.d0;
    let rep = repeats(opts);
    let grid_run = |three_d: bool| -> Result<Run, ReproduceError> {
        let params = GridParams {
            min: Vec3::new(-2.0, -2.0, if three_d { -HEIGHT } else { 0.0 }),
            max: Vec3::new(42.0, 42.0, 0.0),
            cell,
            d0,
            three_d,
        };
        let t = median_time(
            Repeats {
                max: rep.max.min(5),
                ..rep
            },
            || (),
            |_| astar_plan(&obstacles, &start, &goal, &params, Heuristic::Octile),
        );
        let (_, r) = t.value?;
        let found = r.status.found();
        Ok(Run {
            found,
            time_s: t.median_s,
            metrics: found.then(|| path_metrics(&r.path, &obstacles)),
            path: r.path,
        })
    };
    let shortest = grid_run(true)?;
    let flat = grid_run(false)?;
    let climb = shortest.path.iter().map(|p| -p.z).fold(0.0f64, f64::max);
    let cfg = PlannerConfig {
        mode: Mode::Surface,
        ..sc.planner.clone()
    };
    let surface = ours(&obstacles, start, goal, &cfg, rep)?;
    let mut s =
        String::from("## Fig 7: the trap pocket: shortest 3-D path vs our surface path\n\n");
    let _ = writeln!(
        s,
        "Start ({}, {}, {}) beside the notch where obstacles 3 and 7 of Table 2 (labelled 2 and \
         6 in the top views, which number from 0) overlap at the waterline, goal (40, 40, 0) \
         straight across obstacle 3. The paper's blue curve, the 3-D shortest \
         path, is here 3-D A* on a {cell} m grid from z = −{HEIGHT} m (above the water) to \
         z = 0, 26-connected, obstacles grown by D0 = {d0} m: {}. Our surface path (the paper's \
         red curve) stays on the water and goes round{}. For reference, A* on the same {cell} m \
         grid restricted to the water plane: {}.\n",
        TRAP_START[0],
        TRAP_START[1],
        TRAP_START[2],
        if shortest.found {
            format!(
                "it climbs to {climb:.1} m above the water, over the obstacles, which a boat \
                 cannot do"
            )
        } else {
            "no path found".to_string()
        },
        if surface.found {
            format!(" ({:.2} m)", surface.length())
        } else {
            ", but did not reach the goal".to_string()
        },
        if flat.found {
            format!("{:.2} m", flat.length())
        } else {
            "no path at this grid spacing".to_string()
        },
    );
    scene_figure(
        report,
        out,
        "fig07_trap",
        "Fig 7: trap pocket",
        &obstacles,
        &[
            ("ours, surface".into(), surface),
            (format!("3-D shortest (A*, {cell} m grid)"), shortest),
            (format!("surface A* ({cell} m grid)"), flat),
        ],
        vec![start, goal],
        &mut s,
    )?;
    report.section(s);
    Ok(())
}

fn fig8(
    opts: &Options,
    sc: &Scenario,
    report: &mut Report,
    out: &OutputDir,
) -> Result<(), ReproduceError> {
    let obstacles = sc.superquadrics();
    let (start, goal) = (v(sc.start), v(sc.goal));
    let mut runs = Vec::new();
    for (name, base) in both_modes(opts, &sc.planner) {
        for (lname, l) in [("1/3", 1.0 / 3.0), ("1/9", 1.0 / 9.0)] {
            let cfg = PlannerConfig {
                lambda0: l,
                ..base.clone()
            };
            runs.push((
                format!("{name}, λ0 = {lname}"),
                ours(&obstacles, start, goal, &cfg, repeats(opts))?,
            ));
        }
    }
    let mut s = String::from("## Fig 8: saturation λ0 = 1/3 vs 1/9\n\n");
    s.push_str(
        "Table 2 scene from (0, 0, 0), our planner with the saturation threshold λ0 of eq 42 at \
         1/3 and 1/9 (in both modes unless --quick); everything else as in the scenario. No \
         grid is involved.\n\n",
    );
    scene_figure(
        report,
        out,
        "fig08_saturation",
        "Fig 8: saturation λ0",
        &obstacles,
        &runs,
        vec![start, goal],
        &mut s,
    )?;
    report.section(s);
    Ok(())
}

fn figs9to11(opts: &Options, report: &mut Report, out: &OutputDir) -> Result<(), ReproduceError> {
    for (k, file) in STARTS.iter().enumerate() {
        let sc = scenario(*file)?;
        let obstacles = sc.superquadrics();
        let (start, goal) = (v(sc.start), v(sc.goal));
        let mut runs = Vec::new();
        for (name, cfg) in both_modes(opts, &sc.planner) {
            runs.push((
                format!("ours, {name}"),
                ours(&obstacles, start, goal, &cfg, repeats(opts))?,
            ));
        }
        let n = 9 + k;
        let title = format!(
            "Fig {n}: planned path from ({}, {}, {})",
            sc.start[0], sc.start[1], sc.start[2]
        );
        let mut s = format!("## {title}\n\n");
        let start_clearance = rescue_core::metrics::clearance(&obstacles, &start, &mut Vec::new());
        let _ = writeln!(
            s,
            "`{}`, goal (40, 40, 0), the scenario's mode ({}){}. The start's clearance is {:.3} \
             m{}. No grid is involved.\n",
            file.0,
            mode_name(sc.planner.mode),
            if opts.quick { "" } else { " and the other" },
            start_clearance,
            if start_clearance < sc.planner.d0 {
                format!(
                    ", less than D0 = {} m: the path's minimum clearance is that of its start",
                    sc.planner.d0
                )
            } else {
                String::new()
            },
        );
        scene_figure(
            report,
            out,
            &format!("fig{n:02}_start"),
            &title,
            &obstacles,
            &runs,
            vec![start, goal],
            &mut s,
        )?;
        report.section(s);
    }
    Ok(())
}

use plotters::style::RGBColor;
